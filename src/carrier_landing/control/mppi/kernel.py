"""The MPPI kernel: one iteration of model predictive path integral control, pure Numba.

MPPI (Williams et al., ICRA 2017; IEEE T-RO 2018; ``docs/mppi.md``) on the shared problem of
:mod:`carrier_landing.control.problem`. One call of :func:`mppi_kernel`, with the nominal
sequence ``U = (u_k .. u_{k+H-1})`` (a move per horizon step) and ``K`` draws
``z_{k,t} ~ N(0, I)``:

1. *sample*: ``v_t = u_t + Sigma^{1/2} z_t`` (``Sigma = diag(sigma_e^2, sigma_t^2)``),
   projected onto the box-and-increment set around the previous projected move (around the
   last applied control ``u_{k-1}`` at ``t = 0``; Eq. 36, the shared ``project_control``),
   and the perturbation recomputed as ``eps_t = v_t - u_t``;
2. *roll out* each projected sequence from the observed state with the observed wind held
   and the deck prediction (:func:`~carrier_landing.control.rollout.rollout_sequence`, the
   horizon step the CAPF uses too), and total its cost::

       S = sum_t J_t + lambda * (sum_t sum phi(g)^2 / (2 sigma_eta^2)
                                 + gamma * sum_t (u_t - u_trim)^T Sigma^-1 eps_t)

   ``J_t``: the problem's stage cost; the barrier term enters the weights as the CAPF's
   constraint likelihood does (independent of ``lambda``); the last term is MPPI's
   information-theoretic control cost scaled by ``gamma`` (``control_cost_weight``);
3. *weights* ``w = exp(-(S - min S) / lambda) / eta`` (:func:`importance_weights`) and the
   *update* ``U <- U + sum w eps`` (:func:`weighted_update`);
4. optional *smoothing* of the updated sequence, padded with the last two applied controls
   (:func:`smooth_sequence`), then the sequence is projected again (:func:`project_sequence`:
   a convex combination of feasible sequences is feasible, a filter's need not be);
5. the control is the first move of the updated sequence; the updated sequence goes into
   ``workspace.updated`` for the controller to shift into the next warm start.

If no sample has a finite cost the kernel returns ``u_{k-1}``, leaves the sequence as it
was and sets ``fallback``. The kernel allocates nothing.
"""

from __future__ import annotations

import math

import numpy as np
from numba import prange
from numba.extending import register_jitable

from carrier_landing import vecmath as vm
from carrier_landing.control.mppi.types import (
    MPPI_INFO,
    SMOOTHING_NONE,
    SMOOTHING_SAVITZKY_GOLAY,
)
from carrier_landing.control.problem import project_control, state_margins
from carrier_landing.control.rollout import rollout_sequence
from carrier_landing.kernel_cache import compiled_as, njit


@njit(cache=True, error_model="numpy")
def importance_weights(costs, temperature, weights):
    """MPPI's weights ``w_k = exp(-(S_k - rho) / lambda) / eta``, ``rho = min S``, into
    ``weights``; a non-finite ``S_k`` gets weight 0. Returns ``(ess, rho)`` with
    ``ess = 1 / sum w^2``; ``(0, inf)`` (all weights 0) when no cost is finite.

    Subtracting ``rho`` changes nothing in exact arithmetic (it cancels in ``eta``) and keeps
    the largest exponential at 1, so no weight overflows and the best never underflows.
    """
    rho = np.inf
    for k in range(costs.shape[0]):
        if vm.isfinite(costs[k]) and costs[k] < rho:
            rho = costs[k]
    if rho == np.inf:
        weights[:] = 0.0
        return 0.0, np.inf
    eta = 0.0
    for k in range(costs.shape[0]):
        w = math.exp(-(costs[k] - rho) / temperature) if vm.isfinite(costs[k]) else 0.0
        weights[k] = w
        eta += w
    sum_sq = 0.0
    for k in range(costs.shape[0]):
        weights[k] /= eta
        sum_sq += weights[k] * weights[k]
    return 1.0 / sum_sq, rho


@njit(cache=True, error_model="numpy")
def weighted_update(nominal, perturbations, weights, out):
    """MPPI's update ``out_m = nominal_m + sum_k w_k eps_{k,m}`` (``nominal``: ``(M,)``,
    ``perturbations``: ``(K, M)``, ``weights`` normalised); ``out`` may be ``nominal``."""
    for m in range(nominal.shape[0]):
        step = 0.0
        for k in range(weights.shape[0]):
            step += weights[k] * perturbations[k, m]
        out[m] = nominal[m] + step


@njit(cache=True, error_model="numpy")
def project_sequence(sequence, previous_control, problem):
    """Project a move sequence ``(H, 2)`` in place onto the limits, move by move: each onto
    the box-and-increment set around the projected move before it (``previous_control`` at
    ``t = 0``)."""
    prev_e, prev_t = previous_control[0], previous_control[1]
    for t in range(sequence.shape[0]):
        ue, ut = project_control(sequence[t, 0], sequence[t, 1], prev_e, prev_t, problem)
        sequence[t, 0] = ue
        sequence[t, 1] = ut
        prev_e, prev_t = ue, ut


@njit(cache=True, error_model="numpy")
def smooth_sequence(sequence, history, mode, padded):
    """Smooth a move sequence ``(H, 2)`` in place with a 5-point filter: the quadratic
    Savitzky-Golay ``(-3, 12, 17, 12, -3) / 35`` or the plain mean.

    As Nav2's MPPI controller does, the sequence is padded in front with the last applied
    controls ``history = (u_{k-2}, u_{k-1})`` and at the end with its last move repeated, so
    the first move is smoothed against what was flown. ``padded``: ``(H + 4, 2)`` scratch.
    """
    if mode == SMOOTHING_SAVITZKY_GOLAY:
        c = (-3.0 / 35.0, 12.0 / 35.0, 17.0 / 35.0, 12.0 / 35.0, -3.0 / 35.0)
    else:
        c = (0.2, 0.2, 0.2, 0.2, 0.2)
    h = sequence.shape[0]
    for i in range(2):
        padded[0, i] = history[0, i]
        padded[1, i] = history[1, i]
        for t in range(h):
            padded[t + 2, i] = sequence[t, i]
        padded[h + 2, i] = sequence[h - 1, i]
        padded[h + 3, i] = sequence[h - 1, i]
        for t in range(h):
            sequence[t, i] = (
                c[0] * padded[t, i]
                + c[1] * padded[t + 1, i]
                + c[2] * padded[t + 2, i]
                + c[3] * padded[t + 3, i]
                + c[4] * padded[t + 4, i]
            )


@register_jitable
def _sample_and_roll(s, problem, aircraft, inputs, ws, k):
    """Sample ``k``: its projected sequence, rollout and total cost (steps 1-2 of the
    module docstring; the one body of the serial and the parallel loop)."""
    nominal, noise, samples, eps = inputs.nominal, inputs.noise, ws.samples, ws.perturbations
    inv_var_e = 1.0 / (s.sampling_std_e * s.sampling_std_e)
    inv_var_t = 1.0 / (s.sampling_std_t * s.sampling_std_t)
    prev_e, prev_t = inputs.last_control[0], inputs.last_control[1]
    clipped = 0
    control_cost = 0.0
    for t in range(s.horizon):
        ve = nominal[t, 0] + s.sampling_std_e * noise[k, t, 0]
        vt = nominal[t, 1] + s.sampling_std_t * noise[k, t, 1]
        ue, ut = project_control(ve, vt, prev_e, prev_t, problem)
        clipped += (ue != ve) + (ut != vt)
        samples[k, t, 0] = ue
        samples[k, t, 1] = ut
        eps[k, t, 0] = ue - nominal[t, 0]
        eps[k, t, 1] = ut - nominal[t, 1]
        control_cost += (nominal[t, 0] - problem.delta_e_trim) * inv_var_e * eps[k, t, 0]
        control_cost += (nominal[t, 1] - problem.delta_t_trim) * inv_var_t * eps[k, t, 1]
        prev_e, prev_t = ue, ut
    cost, penalty = rollout_sequence(
        s,
        problem,
        aircraft,
        inputs.state,
        samples[k],
        inputs.last_control,
        inputs.deck_prediction,
        inputs.wind_x,
        inputs.wind_h,
        ws.states[k],
    )
    ws.path_costs[k] = cost
    ws.penalties[k] = penalty
    ws.clipped[k] = clipped
    barrier = penalty * 0.5 / (s.barrier_sigma * s.barrier_sigma)
    ws.total_costs[k] = cost + inputs.temperature * (barrier + s.control_cost_weight * control_cost)


# The rollouts on one core and on all: the loop differs, the body is one function.
@njit(cache=True, error_model="numpy")
def _rollouts_serial(s, problem, aircraft, inputs, ws):
    for k in range(s.num_samples):
        _sample_and_roll(s, problem, aircraft, inputs, ws, k)


@njit(cache=True, parallel=True, error_model="numpy")
def _rollouts_parallel(s, problem, aircraft, inputs, ws):
    for k in prange(s.num_samples):
        _sample_and_roll(s, problem, aircraft, inputs, ws, k)


# The rollouts the two kernels are made with: plain functions (a kernel made by a factory is
# cached under a digest of what it closes over, which must not change between processes).
@register_jitable
def _on_one_core(s, problem, aircraft, inputs, ws):
    _rollouts_serial(s, problem, aircraft, inputs, ws)


@register_jitable
def _on_all_cores(s, problem, aircraft, inputs, ws):
    _rollouts_parallel(s, problem, aircraft, inputs, ws)


def _mppi_iteration(rollouts):
    """The iteration with the rollouts ``rollouts`` (on one core or on all): one body for
    both compiled kernels."""

    def iteration(settings, problem, aircraft, inputs, workspace):
        s, ws = settings, workspace
        n, h = s.num_samples, s.horizon
        rollouts(s, problem, aircraft, inputs, ws)
        ess, min_cost = importance_weights(ws.total_costs, inputs.temperature, ws.weights)
        info = ws.info
        info[:] = 0.0
        info[MPPI_INFO.temperature] = inputs.temperature
        if ess == 0.0:
            ws.updated[:] = inputs.nominal
            ws.control[:] = inputs.last_control
            info[MPPI_INFO.fallback] = 1.0
            return
        weighted_update(
            inputs.nominal.reshape(2 * h),
            ws.perturbations.reshape((n, 2 * h)),
            ws.weights,
            ws.updated.reshape(2 * h),
        )
        if s.smoothing != SMOOTHING_NONE:
            smooth_sequence(ws.updated, inputs.history, s.smoothing, ws.padded)
        project_sequence(ws.updated, inputs.last_control, problem)
        ws.control[0] = ws.updated[0, 0]
        ws.control[1] = ws.updated[0, 1]
        best = 0
        expected = 0.0
        clipped = 0.0
        for k in range(n):
            expected += ws.weights[k] * ws.path_costs[k]
            clipped += ws.clipped[k]
            if ws.total_costs[k] == min_cost:
                best = k
        worst = -np.inf
        for t in range(1, h + 1):
            for g in state_margins(ws.states[best, t], inputs.wind_x, inputs.wind_h, problem):
                worst = max(worst, g)
        info[MPPI_INFO.ess] = ess
        info[MPPI_INFO.min_cost] = min_cost
        info[MPPI_INFO.expected_cost] = expected
        info[MPPI_INFO.max_state_margin] = worst
        info[MPPI_INFO.clipped_fraction] = clipped / (2.0 * n * h)
        info[MPPI_INFO.temperature] = inputs.temperature

    return iteration


mppi_kernel = compiled_as(
    _mppi_iteration(_on_one_core),
    "mppi_kernel",
    """One MPPI iteration (module docstring), the samples on one core: the control into
    ``workspace.control``, the updated sequence into ``workspace.updated``, the diagnostics
    into ``workspace.info``.

    Args:
        settings: :class:`.types.MppiSettings`.
        problem: the shared :class:`~carrier_landing.control.problem.ProblemParams`.
        aircraft: the controller's aircraft model parameters.
        inputs: :class:`.types.MppiInputs` of this iteration.
        workspace: :class:`.types.MppiWorkspace` sized for ``settings``.
    """,
    error_model="numpy",
)
mppi_kernel_parallel = compiled_as(
    _mppi_iteration(_on_all_cores),
    "mppi_kernel_parallel",
    """:func:`mppi_kernel` with the rollouts on all cores (the controller's choice where
    ``settings.parallel``).""",
    error_model="numpy",
)
