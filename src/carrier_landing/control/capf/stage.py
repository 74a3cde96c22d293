"""The forward stage of the CAPF kernel (step 2 of :mod:`.capf_kernel`): every particle
moved from horizon step ``t`` to ``t + 1`` and weighted.

One particle's stage is :func:`_draw_moves` (the parent, the jittered parent state, the
move drawn and projected, or held), the horizon step of
:func:`~carrier_landing.control.rollout.stage_transition` (RK4 of the one model, the stage
cost and the barrier penalty) and :func:`_record_steps` (the state, path cost, genealogy
and log-weight); the first and the last run over a range of particles.
:func:`.capf_forward.forward_stage` runs it in one of these ways (the variant fixed when the
kernel is compiled), with the same arithmetic per particle:

* ``settings.vectorised`` (the default): in passes over ``workspace.lanes``, one row per
  quantity and one column per particle: the moves (a scalar loop, indexed by parent), each
  RK4 substep, the cost and the barrier's terms (:func:`_cost_lanes`: a term that vanishes
  for every particle of the pass is left out) (loops LLVM compiles to SIMD code, 4
  particles at a time with AVX2 and 8 with AVX-512, which the passes ask for with
  :func:`~carrier_landing.vecmath.wide_vectors`; their maths is
  :mod:`carrier_landing.vecmath`'s, without a library call or a branch), the
  bookkeeping (scalar); with ``settings.parallel`` in chunks of
  :data:`.capf_forward._CHUNK` particles on all cores;
* otherwise particle by particle (the reference path), on one core or all.

``tests/test_capf_vector.py`` checks that the paths agree to round-off,
``tests/test_capf_cost_pass.py`` the cost pass's terms against Eq. 33 summed directly, and
``tests/test_capf_controller.py`` that serial and parallel agree: to the last bit on the
particle-by-particle path (one compiled body), to round-off on the vectorised one (its
serial loop and parallel chunks end up compiled into different callers, where fast-math
may fuse a multiply-add differently).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba.extending import register_jitable

from carrier_landing.aircraft.integrate import rk4_tuple
from carrier_landing.control.capf.types import (
    NUM_MARGIN_PAIRS,
    PRIOR_INCREMENTAL,
    whole_lane_blocks,
)
from carrier_landing.control.problem import load_penalty, project_control, stage_cost_and_margins
from carrier_landing.control.rollout import (
    barrier_square,
    barrier_vanishes,
    finished_cost,
    input_barrier,
    larger_of_pairs,
    stage_cost_penalty,
    stage_transition,
    store_column,
)
from carrier_landing.control.sampling import INPUTS_HARD, INPUTS_SOFT
from carrier_landing.vecmath import FASTMATH as FASTMATH  # the kernels' flags, re-exported
from carrier_landing.vecmath import INLINE_OPTIONS, compiled_apart, wide_vectors


class StageScales(NamedTuple):
    """Constants of one solve shared by every particle."""

    inv_temperature: float
    inv_two_sigma2: float
    use_jitter: bool


# Rows of ``workspace.lanes`` in the vectorised stage: the state (0-5), the move (6-7),
# the parent's move (8-9), the stage cost (10), the barrier penalty (11) and the larger
# margin of each pair of state margins (12 on, capf_types.LANE_ROWS in all).
_LANE_CONTROL = 6
_LANE_PREVIOUS = 8
_LANE_COST = 10
_LANE_PENALTY = 11
_LANE_PAIRS = 12


@register_jitable(**INLINE_OPTIONS)
def _draw_moves(s, problem, inputs, ws, t, use_jitter, start, stop):
    """The first half of the stage ``t -> t + 1`` of particles ``start .. stop-1``: each
    one's jittered parent state into ``ws.jittered_states[t + 1, j]``, its move ``u_t``
    (drawn and projected, or held) into ``ws.raw_controls`` / ``ws.controls``, and the
    state, move and parent's move into ``ws.lanes`` (the rows of :func:`vector_stage`).

    One loop over a range of particles, with the arrays taken out of the workspace once: in
    a per-particle call each array argument costs an atomic reference-count increment and
    decrement (a third of the step time when the stage was written that way).
    """
    X, XT, UC, UR = ws.states, ws.jittered_states, ws.controls, ws.raw_controls
    resampled, lanes = ws.resampled, ws.lanes
    jitter, noise_x, noise_u = inputs.jitter, inputs.noise_x, inputs.noise_u
    move = t < s.control_horizon
    for j in range(start, stop):
        p = resampled[t, j]
        pu_e = UC[t, p, 0]
        pu_t = UC[t, p, 1]
        if use_jitter:
            for d in range(6):
                XT[t + 1, j, d] = X[t, p, d] + jitter[d] * noise_x[t, j, d]
        else:
            for d in range(6):
                XT[t + 1, j, d] = X[t, p, d]
        if move:
            if s.prior == PRIOR_INCREMENTAL:
                ue = pu_e + s.sampling_std_e * noise_u[t, j, 0]
                ut = pu_t + s.sampling_std_t * noise_u[t, j, 1]
            else:
                ue = s.prior_mean_e + s.sampling_std_e * noise_u[t, j, 0]
                ut = s.prior_mean_t + s.sampling_std_t * noise_u[t, j, 1]
            UR[t + 1, j, 0] = ue
            UR[t + 1, j, 1] = ut
            if s.input_constraints == INPUTS_HARD:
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
        lanes[_LANE_CONTROL, j] = ue
        lanes[_LANE_CONTROL + 1, j] = ut
        lanes[_LANE_PREVIOUS, j] = pu_e
        lanes[_LANE_PREVIOUS + 1, j] = pu_t


@register_jitable(**INLINE_OPTIONS)
def _record_steps(ws, t, scales, start, stop):
    """The second half of the stage of particles ``start .. stop-1``, from ``ws.lanes``
    (the state reached, the stage cost and the penalty): the state, the path cost, the
    genealogy and the stage's log-weight ``log w_p - J_t / lambda - penalty / (2 sigma^2)``
    (arrays taken out of the workspace once, as in :func:`_draw_moves`)."""
    X, costs, parents, roots = ws.states, ws.path_costs, ws.parents, ws.roots
    resampled, lanes, lw, lw_new = ws.resampled, ws.lanes, ws.log_weights, ws.new_log_weights
    inv_temperature, inv_two_sigma2 = scales.inv_temperature, scales.inv_two_sigma2
    for j in range(start, stop):
        p = resampled[t, j]
        for d in range(6):
            X[t + 1, j, d] = lanes[d, j]
        cost = lanes[_LANE_COST, j]
        costs[t + 1, j] = costs[t, p] + cost
        parents[t + 1, j] = p
        roots[t + 1, j] = j if t == 0 else roots[t, p]
        lw_new[j] = lw[p] - cost * inv_temperature - lanes[_LANE_PENALTY, j] * inv_two_sigma2


def particle_stage(s, problem, aircraft, inputs, ws, t, j, scales):
    """Move particle ``j`` from horizon step ``t`` to ``t + 1`` and weight it (the body of
    the scalar serial and the parallel forward stage): :func:`_draw_moves`, the horizon
    step of :func:`~carrier_landing.control.rollout.stage_transition` on that one particle,
    and :func:`_record_steps`, through column ``j`` of ``ws.lanes``."""
    compiled_apart()
    _draw_moves(s, problem, inputs, ws, t, scales.use_jitter, j, j + 1)
    lanes = ws.lanes
    nxt, cost, penalty = stage_transition(
        s,
        problem,
        aircraft,
        ws.jittered_states[t + 1, j],
        (lanes[_LANE_CONTROL, j], lanes[_LANE_CONTROL + 1, j]),
        (lanes[_LANE_PREVIOUS, j], lanes[_LANE_PREVIOUS + 1, j]),
        inputs.deck_prediction[t + 1],
        inputs.wind_x,
        inputs.wind_h,
    )
    for d in range(6):
        lanes[d, j] = nxt[d]
    lanes[_LANE_COST, j] = cost
    lanes[_LANE_PENALTY, j] = penalty
    _record_steps(ws, t, scales, j, j + 1)


@register_jitable(**INLINE_OPTIONS)
def vector_stage(s, problem, aircraft, inputs, ws, t, scales, start, stop):
    """The forward stage of particles ``start .. stop-1`` with the model and the cost
    vectorised across particles: the same arithmetic as :func:`particle_stage` per
    particle, in passes over ``workspace.lanes`` (one row per quantity, one column per
    particle) that LLVM turns into SIMD code: the moves (scalar: indexed by parent), each
    RK4 substep, the cost and penalty, the bookkeeping (scalar)."""
    lanes = ws.lanes
    _draw_moves(s, problem, inputs, ws, t, scales.use_jitter, start, stop)
    # Whole SIMD blocks: the columns past ``stop`` (up to a multiple of LANE_BLOCK, within
    # the padded width) copy column ``start`` and are computed and ignored, so that no
    # particle goes through the slow scalar remainder of the vector loop.
    padded = min(lanes.shape[1], start + whole_lane_blocks(stop - start))
    for j in range(stop, padded):
        for r in range(_LANE_PENALTY + 1):
            lanes[r, j] = lanes[r, start]
    h = problem.dt / s.substeps
    for _ in range(s.substeps):
        _rk4_lanes(lanes, start, padded, inputs.wind_x, inputs.wind_h, aircraft, h)
    deck = inputs.deck_prediction[t + 1]
    _cost_lanes(s, problem, aircraft, lanes, start, padded, deck, inputs.wind_x, inputs.wind_h)
    _record_steps(ws, t, scales, start, stop)


@register_jitable
def _rk4_lanes(lanes, start, stop, wind_x, wind_h, aircraft, h):
    """One RK4 substep of length ``h`` of particles ``start .. stop-1``, in place (a SIMD
    loop)."""
    wide_vectors()
    for i in range(stop - start):
        j = np.uint64(start + i)  # unsigned: no negative-index wraparound (it stops SIMD)
        state = (lanes[0, j], lanes[1, j], lanes[2, j], lanes[3, j], lanes[4, j], lanes[5, j])
        control = (lanes[_LANE_CONTROL, j], lanes[_LANE_CONTROL + 1, j])
        nxt = rk4_tuple(state, control, wind_x, wind_h, aircraft, h, 1)
        # Written out: with a loop over d the vectorised body is bypassed at run time
        # (3x slower, although packed code is still emitted).
        lanes[0, j] = nxt[0]
        lanes[1, j] = nxt[1]
        lanes[2, j] = nxt[2]
        lanes[3, j] = nxt[3]
        lanes[4, j] = nxt[4]
        lanes[5, j] = nxt[5]


@register_jitable(**INLINE_OPTIONS)
def _column(lanes, j):
    """The state, the move and the parent's move in column ``j`` of the lanes."""
    state = (lanes[0, j], lanes[1, j], lanes[2, j], lanes[3, j], lanes[4, j], lanes[5, j])
    control = (lanes[_LANE_CONTROL, j], lanes[_LANE_CONTROL + 1, j])
    return state, control, (lanes[_LANE_PREVIOUS, j], lanes[_LANE_PREVIOUS + 1, j])


@register_jitable
def _cost_lanes(s, problem, aircraft, lanes, start, stop, deck_heave_m, wind_x, wind_h):
    """The stage cost and barrier penalty of particles ``start .. stop-1`` at the state
    reached (the terms of :func:`~carrier_landing.control.rollout.stage_cost_penalty`).

    With ``paired_state_barrier`` (the default), in SIMD passes over the lanes: the cost and
    the larger margin of each pair (:func:`_cost_pair_lanes`); then each pair's barrier
    term, skipped where it vanishes for every particle of the range (its ``phi^2`` would be
    exactly 0 for each: the bits of the passes without the skip, round-off from the one-pass
    form); then the soft input limits' terms. In the approach only the speed pair usually
    counts (docs/performance.md). Otherwise in one pass over ``stage_cost_penalty``.
    """
    if not s.paired_state_barrier:
        _cost_penalty_lanes(s, problem, aircraft, lanes, start, stop, deck_heave_m, wind_x, wind_h)
        return
    _cost_pair_lanes(problem, lanes, start, stop, deck_heave_m, wind_x, wind_h)
    if problem.q_load > 0.0:
        _add_load_penalty(problem, aircraft, lanes, start, stop, wind_x, wind_h)
    for r in range(_LANE_PAIRS, _LANE_PAIRS + NUM_MARGIN_PAIRS):
        if _barrier_counts(lanes, r, start, stop, s.barrier_beta):
            _add_barrier_term(lanes, r, start, stop, s.barrier_alpha, s.barrier_beta)
    if s.input_constraints == INPUTS_SOFT:
        _add_input_barrier(s, problem, lanes, start, stop)


@register_jitable
def _cost_penalty_lanes(s, problem, aircraft, lanes, start, stop, deck_heave_m, wind_x, wind_h):
    """The stage cost and barrier penalty in one SIMD loop over
    :func:`~carrier_landing.control.rollout.stage_cost_penalty` (every margin's term)."""
    wide_vectors()
    for i in range(stop - start):
        j = np.uint64(start + i)  # unsigned: no negative-index wraparound (it stops SIMD)
        state, control, previous = _column(lanes, j)
        cost, penalty = stage_cost_penalty(
            s, problem, aircraft, state, control, previous, deck_heave_m, wind_x, wind_h
        )
        lanes[_LANE_COST, j] = cost
        lanes[_LANE_PENALTY, j] = penalty


@register_jitable
def _cost_pair_lanes(problem, lanes, start, stop, deck_heave_m, wind_x, wind_h):
    """The stage cost and the larger margin of each pair of state margins into the lanes,
    the penalty row set to 0 (a SIMD loop over the terms of
    :func:`~carrier_landing.control.rollout.stage_cost_margins` but the load penalty: in
    this loop LLVM would compute that for every particle even with ``q_load`` = 0, ~5 us a
    solve); the cost ``inf`` where not finite (finished again after the load penalty: the
    same as finishing once, since that penalty is never -inf)."""
    wide_vectors()
    for i in range(stop - start):
        j = np.uint64(start + i)
        state, control, previous = _column(lanes, j)
        cost, margins = stage_cost_and_margins(
            state, control, previous, deck_heave_m, wind_x, wind_h, problem
        )
        lanes[_LANE_COST, j] = finished_cost(cost)
        lanes[_LANE_PENALTY, j] = 0.0
        store_column(lanes, _LANE_PAIRS, j, larger_of_pairs(margins))


@register_jitable
def _add_load_penalty(problem, aircraft, lanes, start, stop, wind_x, wind_h):
    """Add the soft load-factor limit to the cost row and finish the cost (``inf`` where
    not finite), as :func:`~carrier_landing.control.rollout.stage_cost_margins` does."""
    wide_vectors()
    for i in range(stop - start):
        j = np.uint64(start + i)
        state, control, _ = _column(lanes, j)
        load = load_penalty(state, control, wind_x, wind_h, aircraft, problem)
        lanes[_LANE_COST, j] = finished_cost(lanes[_LANE_COST, j] + load)


@register_jitable
def _barrier_counts(lanes, row, start, stop, beta):
    """How many particles' margins in ``lanes[row]`` have a barrier term that does not
    vanish (:func:`~carrier_landing.control.rollout.barrier_vanishes`; a NaN counts)."""
    count = 0
    for i in range(stop - start):
        j = np.uint64(start + i)
        count += 0 if barrier_vanishes(lanes[row, j], beta) else 1
    return count


@register_jitable
def _add_barrier_term(lanes, row, start, stop, alpha, beta):
    """Add the barrier term of the margins in ``lanes[row]`` to the penalty row (SIMD)."""
    wide_vectors()
    for i in range(stop - start):
        j = np.uint64(start + i)
        lanes[_LANE_PENALTY, j] += barrier_square(lanes[row, j], alpha, beta)


@register_jitable
def _add_input_barrier(s, problem, lanes, start, stop):
    """Add the soft input limits' terms (:func:`~carrier_landing.control.rollout.input_barrier`)
    to the penalty row (SIMD)."""
    wide_vectors()
    for i in range(stop - start):
        j = np.uint64(start + i)
        _, control, previous = _column(lanes, j)
        lanes[_LANE_PENALTY, j] += input_barrier(s, problem, control, previous)
