"""The CAPF-NMPC kernel: one solve of Algorithm 1 as pure Numba code.

The virtual estimation problem and the readings of the paper chosen here are stated in
:mod:`carrier_landing.control.capf.controller` and ``docs/control.md`` section 2. One call of
:func:`capf_kernel`, for ``N`` particles over the horizon ``t = k .. k+H``:

1. every particle starts at the measured state with the last applied control ``u_{k-1}``;
2. *forward stage* ``t -> t+1`` (:mod:`.capf_stage`; vectorised across particles by
   default, the same arithmetic per particle on every path): the parent's state is
   jittered, ``x~_t = x_t + eps`` (Eq. 9); a move is drawn at ``t < H_c`` (i.i.d. around
   trim, or ``u_{t-1} + N(0, sigma^2)``, Eqs. 30-32) and, with hard inputs, projected onto
   the box-and-increment set (Eq. 36); after the last move the control is held;
   ``x_{t+1} = RK4(x~_t, u_t)`` and the log-weight gains
   ``-J_t / lambda - sum phi(g)^2 / (2 sigma_eta^2)`` (stage cost, Eqs. 33-35), the step and
   its cost those of :func:`~carrier_landing.control.rollout.stage_transition`, the one
   horizon step that MPPI's rollouts use too;
3. the weights are normalised and resampled (systematic or multinomial) when the effective
   sample size falls below ``resample_threshold * N`` (never after the last stage), except
   where nothing random is left to draw (:func:`resampling_can_help`): after the last move
   with no state jitter every particle's path is deterministic, so resampling would only
   copy paths; there the log-weights are accumulated instead (exact importance sampling of
   the drawn moves, with less variance than resampling copies);
4. *smoothing* of the first moves: ``genealogy`` (a first move's weight is the total final
   weight of its descendants) or ``ffbsm`` (the backward pass of Eqs. 26-28,
   :func:`~.capf_ffbsm.ffbsm_backward_step`; without state jitter only the particles of
   identical states enter its sums);
5. the control is the smoothed mean of the first moves (Eq. 29) or the best one, and the
   diagnostics into ``workspace.info`` at the indices of
   :data:`~carrier_landing.control.capf.types.INFO` (with the control's excess over the
   hard input limits, which the controller reports).

If every particle's weight is zero or non-finite the kernel returns the last control and
sets ``fallback``. Everything the kernel touches is passed in (:mod:`.capf_types`): the
``CapfSettings``, the ``CapfInputs`` of the solve and the preallocated ``CapfWorkspace``;
it allocates nothing but the sorted uniforms of multinomial resampling.

Speed (``docs/performance.md``): compiled with :data:`~.capf_stage.FASTMATH` (LLVM
fast-math without ``nnan`` / ``ninf``, so the ``isfinite`` checks still hold); the forward
stage runs as SIMD loops over the particles with :mod:`carrier_landing.vecmath`'s maths.
"""

from __future__ import annotations

import numpy as np
from numba.extending import register_jitable

from carrier_landing.control.capf.ffbsm import ffbsm_backward_step
from carrier_landing.control.capf.forward import forward_stage
from carrier_landing.control.capf.stage import FASTMATH, StageScales
from carrier_landing.control.capf.types import (
    INFO,
    OUTPUT_MEAN,
    RESAMPLING_SYSTEMATIC,
    SMOOTHER_GENEALOGY,
    plain_settings,
)
from carrier_landing.control.problem import control_violation, project_control, state_margins
from carrier_landing.control.sampling import INPUTS_HARD
from carrier_landing.kernel_cache import njit
from carrier_landing.smc import (
    effective_sample_size,
    multinomial_resample,
    normalize_log_weights,
    systematic_resample,
)
from carrier_landing.vecmath import INLINE_OPTIONS


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def capf_kernel(settings, problem, aircraft, inputs, workspace):
    """One CAPF solve (module docstring): the control into ``workspace.control``, the
    diagnostics into ``workspace.info``.

    Args:
        settings: :class:`~carrier_landing.control.capf.types.CapfSettings`.
        problem: the shared :class:`~carrier_landing.control.problem.ProblemParams`.
        aircraft: the controller's aircraft model parameters.
        inputs: :class:`~carrier_landing.control.capf.types.CapfInputs` of this solve.
        workspace: :class:`~carrier_landing.control.capf.types.CapfWorkspace` sized for
            ``settings``.
    """
    # Only the forward stage takes the variant's class (capf_forward); the rest is
    # compiled for plain CapfSettings, the same for every variant.
    s, ws = plain_settings(settings), workspace
    n = s.num_particles
    use_jitter = False
    for d in range(6):
        if inputs.jitter[d] > 0.0:
            use_jitter = True
    scales = StageScales(
        1.0 / inputs.temperature, 0.5 / (s.barrier_sigma * s.barrier_sigma), use_jitter
    )
    _start_particles(s, inputs, ws)
    ess_min = float(n)
    num_resamples = 0
    for t in range(s.horizon):
        forward_stage(settings, problem, aircraft, inputs, ws, t, scales)
        log_norm = normalize_log_weights(ws.new_log_weights, ws.scratch)
        if log_norm == -np.inf:
            # Every particle infeasible or non-finite: keep the previous control.
            ws.control[0] = inputs.last_control[0]
            ws.control[1] = inputs.last_control[1]
            ws.info[:] = 0.0
            ws.info[INFO.temperature] = inputs.temperature
            ws.info[INFO.fallback] = 1.0
            ws.info[INFO.hard_violation] = _violation(problem, inputs, ws)
            return
        ess = effective_sample_size(ws.scratch)
        if ess < ess_min:
            ess_min = ess
        if _resample_stage(s, inputs, ws, t, log_norm, ess, use_jitter):
            num_resamples += 1
    _smooth_first_moves(s, problem, ws, use_jitter, inputs.jitter)
    _write_control(s, problem, inputs, ws)
    _write_diagnostics(s, problem, inputs, ws, ess_min, num_resamples)


@register_jitable(**INLINE_OPTIONS)
def _start_particles(s, inputs, ws):
    """Every particle at the measured state with the last control (horizon step 0)."""
    x0, u_prev = inputs.state, inputs.last_control
    X, UC, costs, lw = ws.states, ws.controls, ws.path_costs, ws.log_weights
    resampled = ws.resampled
    for j in range(s.num_particles):
        for d in range(6):
            X[0, j, d] = x0[d]
        UC[0, j, 0] = u_prev[0]
        UC[0, j, 1] = u_prev[1]
        costs[0, j] = 0.0
        resampled[0, j] = 0
        lw[j] = 0.0


@register_jitable
def resampling_can_help(s, t, use_jitter):
    """Whether resampling the set at horizon step ``t + 1`` can change the solve's law.

    Not after the last stage; and not where no random number is drawn after step ``t + 1``
    (no state jitter and ``t + 1 >= H_c``: every later move is held, every later state a
    deterministic function of the particle's path), when ``held_importance_sampling`` is
    set and the threshold is below 1 (1 asks for Algorithm 1's resampling at every step).
    The uniforms the controller draws cover exactly the stages where this is true, a prefix
    ``t = 0 .. R-1`` of the horizon (:func:`resampling_stages`)."""
    if t + 1 >= s.horizon:
        return False
    if (
        s.held_importance_sampling
        and s.resample_threshold < 1.0
        and not use_jitter
        and t + 1 >= s.control_horizon
    ):
        return False
    return True


def resampling_stages(settings, use_jitter: bool) -> int:
    """How many leading stages may resample (the rows of uniforms a solve needs)."""
    return sum(1 for t in range(settings.horizon) if resampling_can_help(settings, t, use_jitter))


@register_jitable(**INLINE_OPTIONS)
def _resample_stage(s, inputs, ws, t, log_norm, ess, use_jitter):
    """Store the normalised weights of stage ``t + 1`` and resample if the ESS is low and
    resampling can help (:func:`resampling_can_help`). Returns whether it resampled."""
    n = s.num_particles
    weights, resampled, lw, lw_new = ws.weights, ws.resampled, ws.log_weights, ws.new_log_weights
    normalised, idx = ws.scratch, ws.indices
    for j in range(n):
        weights[t + 1, j] = normalised[j]
    if ess < s.resample_threshold * n and resampling_can_help(s, t, use_jitter):
        if s.resampling == RESAMPLING_SYSTEMATIC:
            systematic_resample(normalised, inputs.uniforms[t, 0], idx)
        else:
            multinomial_resample(normalised, np.sort(inputs.uniforms[t]), idx)
        for j in range(n):
            resampled[t + 1, j] = idx[j]
            lw[j] = 0.0
        return True
    for j in range(n):
        resampled[t + 1, j] = j
        lw[j] = lw_new[j] - log_norm
    return False


@register_jitable(**INLINE_OPTIONS)
def _smooth_first_moves(s, problem, ws, use_jitter, jitter):
    """Smoothed weights of the first moves (the particle set at ``t = 1``) into
    ``ws.smoothed``: by genealogy, or by the FFBSm backward pass."""
    n, horizon = s.num_particles, s.horizon
    sw, sw_next, roots, weights = ws.smoothed, ws.smoothed_next, ws.roots, ws.weights
    if s.smoother == SMOOTHER_GENEALOGY:
        for j in range(n):
            sw[j] = 0.0
        for j in range(n):
            sw[roots[horizon, j]] += weights[horizon, j]
    else:
        for j in range(n):
            sw[j] = weights[horizon, j]
        for t in range(horizon - 1, 0, -1):
            ffbsm_backward_step(s, problem, t, ws, use_jitter, jitter)
            for j in range(n):
                sw[j] = sw_next[j]


@register_jitable(**INLINE_OPTIONS)
def _write_control(s, problem, inputs, ws):
    """The smoothed mean of the first moves (Eq. 29) or the best one."""
    n, sw, first = s.num_particles, ws.smoothed, ws.controls[1]
    if s.output == OUTPUT_MEAN:
        ue = 0.0
        ut = 0.0
        for j in range(n):
            ue += sw[j] * first[j, 0]
            ut += sw[j] * first[j, 1]
        if s.input_constraints == INPUTS_HARD:
            # The mean of feasible moves is feasible (a convex set); clipping only removes
            # the round-off of the weighted sum, so the guarantee holds to the last bit.
            u_prev = inputs.last_control
            ue, ut = project_control(ue, ut, u_prev[0], u_prev[1], problem)
        ws.control[0] = ue
        ws.control[1] = ut
    else:
        best = 0
        for j in range(n):
            if sw[j] > sw[best]:
                best = j
        ws.control[0] = first[best, 0]
        ws.control[1] = first[best, 1]


@register_jitable(**INLINE_OPTIONS)
def _write_diagnostics(s, problem, inputs, ws, ess_min, num_resamples):
    """The diagnostics (``capf_types.InfoIndex``) of a solve that did not fall back."""
    n, horizon = s.num_particles, s.horizon
    sw, weights, costs = ws.smoothed, ws.weights, ws.path_costs
    distinct = 0
    for j in range(n):
        if sw[j] > 1e-12:
            distinct += 1
    expected = 0.0
    best_cost = np.inf
    best_final = 0
    for j in range(n):
        expected += weights[horizon, j] * costs[horizon, j]
        if costs[horizon, j] < best_cost:
            best_cost = costs[horizon, j]
            best_final = j
    # Largest state margin along the lowest-cost path.
    worst = -np.inf
    j = best_final
    for t in range(horizon, 0, -1):
        for g in state_margins(ws.states[t, j], inputs.wind_x, inputs.wind_h, problem):
            if g > worst:
                worst = g
        j = ws.parents[t, j]
    info = ws.info
    info[INFO.ess_first_moves] = effective_sample_size(sw)
    info[INFO.ess_min] = ess_min
    info[INFO.distinct_first_moves] = distinct
    info[INFO.num_resamples] = num_resamples
    info[INFO.expected_cost] = expected
    info[INFO.best_cost] = best_cost
    info[INFO.max_state_margin] = worst
    info[INFO.temperature] = inputs.temperature
    info[INFO.fallback] = 0.0
    info[INFO.hard_violation] = _violation(problem, inputs, ws)


@register_jitable(**INLINE_OPTIONS)
def _violation(problem, inputs, ws):
    """How far ``ws.control`` exceeds the hard input limits after the last control."""
    u_prev = inputs.last_control
    return control_violation(ws.control[0], ws.control[1], u_prev[0], u_prev[1], problem)
