"""One CAPF-NMPC solve: the paper's Algorithm 1, in the order it runs.

The virtual estimation problem and the readings of the paper chosen here are stated in
:mod:`carrier_landing.control.capf.controller` and ``docs/control.md`` section 2. One call
of :func:`capf_kernel` solves at control step ``k`` with ``N`` particles over the horizon
``t = k .. k+H``; the lines of Algorithm 1 are, in this module:

* line 4, ``for t = k .. k+H``: the loop of :func:`capf_kernel` over the stages, after
  :func:`_start_particles` put every particle at the measured state with ``u_{k-1}``;
* line 5, sample (Eq. 30): :func:`_draw_moves` draws the move ``u_t`` at ``t < H_c``,
  ``u_{t-1} + N(0, sigma^2)`` (``capf-improved``) or i.i.d. around trim (``capf``); after
  the last move the control is held; the parent's state is jittered, ``x~_t = x_t + eps``
  (Eq. 9's process noise, zero by default);
* line 7, constrain (Eq. 36): with hard inputs the move is projected onto the
  box-and-increment set in :func:`_draw_moves`, before the state is propagated, so that
  every particle's state follows the control it would apply;
* line 6, the kinetic recursion (Eq. 9): :func:`_propagate`, ``x_{t+1} = RK4(x~_t, u_t)``
  of the one model (``aircraft/model.py``);
* line 8, weights (Eq. 35): :func:`_weigh`, the stage cost ``J_t`` and the barrier penalty
  ``sum phi(g)^2`` (Eqs. 33-34) at the state reached, and the log-weight
  ``log w_p - J_t / lambda - sum phi(g)^2 / (2 sigma_eta^2)`` with the genealogy;
* line 9, resample: :func:`_resample_stage`, systematic or multinomial when the effective
  sample size falls below ``resample_threshold * N``, never after the last stage, and not
  where nothing random is left to draw (:func:`resampling_can_help`: after the last move
  without jitter every path is deterministic, and the weights are accumulated instead,
  exact importance sampling of the drawn moves);
* backward smoothing: :func:`_smooth_first_moves`, by genealogy (a first move's weight is
  the total final weight of its descendants) or FFBSm (Eqs. 26-28, :mod:`.ffbsm`);
* line 12, the estimate (Eq. 29, the paper's Eq. 20 in the NMPC's terms):
  :func:`_write_control`, the smoothed mean of the first moves or the best one;
  :func:`.diagnostics.write_diagnostics` writes the solve's diagnostics.

If every weight is zero or non-finite the kernel returns the last control and sets
``fallback``. It takes the settings, the inputs and the preallocated workspace
(:mod:`.types`) and allocates nothing but the sorted uniforms of multinomial resampling.

How the stage runs: lines 5-8 work on ``workspace.lanes``, one row per quantity (the state,
the move, the parent's move, the cost, the penalty) and one column per particle, in passes
that LLVM compiles to SIMD code (four particles an instruction with AVX2), with
:mod:`carrier_landing.vecmath`'s branch-free maths. The cost and penalty are those of
:func:`~carrier_landing.control.rollout.stage_cost_penalty` (MPPI's too), summed pass by
pass (:mod:`.lanes`). :func:`capf_kernel_parallel` is the same body (:func:`_algorithm_1`)
with the stage in chunks of particles on all cores. Both are compiled with
:data:`~carrier_landing.vecmath.FASTMATH` (no ``nnan`` / ``ninf``: ``isfinite`` holds).
"""

from __future__ import annotations

import numpy as np
from numba import prange
from numba.extending import register_jitable

from carrier_landing.aircraft.integrate import rk4_tuple
from carrier_landing.control.capf.diagnostics import violation, write_diagnostics
from carrier_landing.control.capf.ffbsm import ffbsm_backward_step
from carrier_landing.control.capf.lanes import (
    CONTROL,
    COST,
    LANE_BLOCK,
    PENALTY,
    PREVIOUS,
    cost_and_penalty,
    whole_lane_blocks,
)
from carrier_landing.control.capf.types import (
    INFO,
    OUTPUT_MEAN,
    PRIOR_INCREMENTAL,
    RESAMPLING_SYSTEMATIC,
    SMOOTHER_GENEALOGY,
    StageScales,
)
from carrier_landing.control.problem import project_control
from carrier_landing.control.sampling import INPUTS_HARD
from carrier_landing.kernel_cache import compiled_as, njit
from carrier_landing.smc import (
    effective_sample_size,
    multinomial_resample,
    normalize_log_weights,
    systematic_resample,
)
from carrier_landing.vecmath import FASTMATH, INLINE_OPTIONS


def _algorithm_1(stage):
    """The solve with the forward stage ``stage`` (the serial :func:`forward_stage` over
    every particle, or :func:`_stage_in_chunks`): one body for both compiled kernels."""

    def solve(settings, problem, aircraft, inputs, workspace):
        s, ws = settings, workspace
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
        for t in range(s.horizon):  # Algorithm 1, line 4
            stage(s, problem, aircraft, inputs, ws, t, scales)
            log_norm = normalize_log_weights(ws.new_log_weights, ws.scratch)
            if log_norm == -np.inf:
                # Every particle infeasible or non-finite: keep the previous control.
                ws.control[0] = inputs.last_control[0]
                ws.control[1] = inputs.last_control[1]
                ws.info[:] = 0.0
                ws.info[INFO.temperature] = inputs.temperature
                ws.info[INFO.fallback] = 1.0
                ws.info[INFO.hard_violation] = violation(problem, inputs, ws)
                return
            ess = effective_sample_size(ws.scratch)
            if ess < ess_min:
                ess_min = ess
            if _resample_stage(s, inputs, ws, t, log_norm, ess, use_jitter):  # line 9
                num_resamples += 1
        _smooth_first_moves(s, problem, ws, use_jitter, inputs.jitter)  # backward smoothing
        _write_control(s, problem, inputs, ws)  # line 12
        write_diagnostics(s, problem, inputs, ws, ess_min, num_resamples)

    return solve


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


@register_jitable(**INLINE_OPTIONS)
def forward_stage(s, problem, aircraft, inputs, ws, t, scales, start, stop):
    """Lines 5-8 of Algorithm 1 for particles ``start .. stop-1``: each particle moved from
    horizon step ``t`` to ``t + 1`` and weighted."""
    _draw_moves(s, problem, inputs, ws, t, scales.use_jitter, start, stop)  # lines 5, 7
    # Whole SIMD blocks: the columns past ``stop`` (up to a whole block, within the padded
    # width) copy column ``start`` and are computed and ignored, so that no particle goes
    # through the scalar remainder of a vector loop.
    lanes = ws.lanes
    padded = min(lanes.shape[1], start + whole_lane_blocks(stop - start))
    for j in range(stop, padded):
        for r in range(PENALTY + 1):
            lanes[r, j] = lanes[r, start]
    _propagate(s, problem, aircraft, inputs, lanes, start, padded)  # line 6
    _weigh(s, problem, aircraft, inputs, ws, t, scales, start, stop, padded)  # line 8


@register_jitable(**INLINE_OPTIONS)
def _draw_moves(s, problem, inputs, ws, t, use_jitter, start, stop):
    """Lines 5 and 7: each particle's parent (after resampling) and its jittered state into
    ``ws.jittered_states[t + 1, j]``, its move ``u_t`` (drawn and, with hard inputs,
    projected onto the box-and-increment set; or held after the last move) into
    ``ws.raw_controls`` / ``ws.controls``, and the state, move and parent's move into the
    lanes' rows."""
    X, XT, UC, UR = ws.states, ws.jittered_states, ws.controls, ws.raw_controls
    resampled, lanes = ws.resampled, ws.lanes
    jitter, noise_x, noise_u = inputs.jitter, inputs.noise_x, inputs.noise_u
    move = t < s.control_horizon
    for j in range(start, stop):
        p = resampled[t, j]
        pu_e = UC[t, p, 0]
        pu_t = UC[t, p, 1]
        for d in range(6):
            x = X[t, p, d]
            XT[t + 1, j, d] = x + jitter[d] * noise_x[t, j, d] if use_jitter else x
        if move:
            if s.prior == PRIOR_INCREMENTAL:  # Eq. 30: a random walk from the parent's move
                ue = pu_e + s.sampling_std_e * noise_u[t, j, 0]
                ut = pu_t + s.sampling_std_t * noise_u[t, j, 1]
            else:  # the traditional prior, i.i.d. around trim
                ue = s.prior_mean_e + s.sampling_std_e * noise_u[t, j, 0]
                ut = s.prior_mean_t + s.sampling_std_t * noise_u[t, j, 1]
            UR[t + 1, j, 0] = ue
            UR[t + 1, j, 1] = ut
            if s.input_constraints == INPUTS_HARD:  # Eq. 36
                ue, ut = project_control(ue, ut, pu_e, pu_t, problem)
        else:
            ue = pu_e
            ut = pu_t
            UR[t + 1, j, 0] = ue
            UR[t + 1, j, 1] = ut
        UC[t + 1, j, 0] = ue
        UC[t + 1, j, 1] = ut
        for d in range(6):
            lanes[d, j] = XT[t + 1, j, d]
        lanes[CONTROL, j] = ue
        lanes[CONTROL + 1, j] = ut
        lanes[PREVIOUS, j] = pu_e
        lanes[PREVIOUS + 1, j] = pu_t


@register_jitable
def _propagate(s, problem, aircraft, inputs, lanes, start, stop):
    """Line 6 (Eq. 9): ``x_{t+1} = RK4(x~_t, u_t)`` with the control and the wind held, in
    ``s.substeps`` substeps, for the lanes' columns ``start .. stop-1`` in place (a SIMD
    loop per substep)."""
    h = problem.dt / s.substeps
    wind_x, wind_h = inputs.wind_x, inputs.wind_h
    for _ in range(s.substeps):
        for i in range(stop - start):
            j = np.uint64(start + i)  # unsigned: no negative-index wraparound (it stops SIMD)
            state = (lanes[0, j], lanes[1, j], lanes[2, j], lanes[3, j], lanes[4, j], lanes[5, j])
            control = (lanes[CONTROL, j], lanes[CONTROL + 1, j])
            nxt = rk4_tuple(state, control, wind_x, wind_h, aircraft, h, 1)
            # Written out: with a loop over d the vectorised body is bypassed at run time.
            lanes[0, j] = nxt[0]
            lanes[1, j] = nxt[1]
            lanes[2, j] = nxt[2]
            lanes[3, j] = nxt[3]
            lanes[4, j] = nxt[4]
            lanes[5, j] = nxt[5]


@register_jitable(**INLINE_OPTIONS)
def _weigh(s, problem, aircraft, inputs, ws, t, scales, start, stop, padded):
    """Line 8 (Eqs. 33-35): the stage cost and the barrier penalty at the state reached
    (:func:`.lanes.cost_and_penalty`), then for each particle its state, path cost,
    genealogy and the stage's log-weight
    ``log w_p - J_t / lambda - sum phi(g)^2 / (2 sigma_eta^2)``."""
    lanes = ws.lanes
    deck = inputs.deck_prediction[t + 1]  # the deck predicted for the step reached
    cost_and_penalty(s, problem, aircraft, lanes, start, padded, deck, inputs.wind_x,
                     inputs.wind_h)  # fmt: skip
    X, costs, parents, roots = ws.states, ws.path_costs, ws.parents, ws.roots
    resampled, lw, lw_new = ws.resampled, ws.log_weights, ws.new_log_weights
    inv_temperature, inv_two_sigma2 = scales.inv_temperature, scales.inv_two_sigma2
    for j in range(start, stop):
        p = resampled[t, j]
        for d in range(6):
            X[t + 1, j, d] = lanes[d, j]
        cost = lanes[COST, j]
        costs[t + 1, j] = costs[t, p] + cost
        parents[t + 1, j] = p
        roots[t + 1, j] = j if t == 0 else roots[t, p]
        lw_new[j] = lw[p] - cost * inv_temperature - lanes[PENALTY, j] * inv_two_sigma2


_OPTIONS = {"error_model": "numpy", "fastmath": FASTMATH}

# Particles per task of the parallel stage, and the stage compiled apart for it: whole
# SIMD blocks, so that a chunk's padding columns never reach the next chunk's particles.
CHUNK = 64
assert CHUNK % LANE_BLOCK == 0
_forward_stage_call = njit(error_model="numpy", fastmath=FASTMATH)(forward_stage)


@njit(cache=True, parallel=True, error_model="numpy", fastmath=FASTMATH)
def _stage_in_chunks(s, problem, aircraft, inputs, ws, t, scales):
    """:func:`forward_stage` in chunks of :data:`CHUNK` particles on all cores (round-off
    apart from the serial stage, which fast-math may fuse differently)."""
    n = s.num_particles
    for c in prange((n + CHUNK - 1) // CHUNK):
        start = c * CHUNK
        stop = min(n, start + CHUNK)
        _forward_stage_call(s, problem, aircraft, inputs, ws, t, scales, start, stop)


# The two kernels' stages: plain functions (a factory-made kernel is cached under a digest
# of what it closes over, which must be the same in every process).
@register_jitable(**INLINE_OPTIONS)
def _stage_serial(s, problem, aircraft, inputs, ws, t, scales):
    forward_stage(s, problem, aircraft, inputs, ws, t, scales, 0, s.num_particles)


@register_jitable(**INLINE_OPTIONS)
def _stage_parallel(s, problem, aircraft, inputs, ws, t, scales):
    _stage_in_chunks(s, problem, aircraft, inputs, ws, t, scales)


capf_kernel = compiled_as(
    _algorithm_1(_stage_serial),
    "capf_kernel",
    """One CAPF solve (module docstring), the particles on one core: the control into
    ``workspace.control``, the diagnostics into ``workspace.info``.

    Args:
        settings: :class:`~carrier_landing.control.capf.types.CapfSettings`.
        problem: the shared :class:`~carrier_landing.control.problem.ProblemParams`.
        aircraft: the controller's aircraft model parameters.
        inputs: :class:`~carrier_landing.control.capf.types.CapfInputs` of this solve.
        workspace: :class:`~carrier_landing.control.capf.types.CapfWorkspace` sized for
            ``settings``.
    """,
    **_OPTIONS,
)
capf_kernel_parallel = compiled_as(
    _algorithm_1(_stage_parallel),
    "capf_kernel_parallel",
    """:func:`capf_kernel` with the forward stage in chunks of particles on all cores (the
    controller's choice where ``settings.parallel``).""",
    **_OPTIONS,
)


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
    """Line 9: store the normalised weights of stage ``t + 1`` and resample if the ESS is
    low and resampling can help (:func:`resampling_can_help`). Returns whether it did."""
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
    """Backward smoothing: the smoothed weights of the first moves (the particle set at
    ``t = 1``) into ``ws.smoothed``, by genealogy or by the FFBSm backward pass."""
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
    """Line 12: the smoothed mean of the first moves (Eq. 29) or the best one."""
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
