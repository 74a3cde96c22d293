"""The stage cost and barrier penalty of the CAPF's particles, pass by pass over the lanes.

The CAPF's forward stage (:mod:`.kernel`) keeps the stage being built in
``workspace.lanes``: one row per quantity, one column per particle. This module names the
rows and computes, for a range of columns, the terms of
:func:`~carrier_landing.control.rollout.stage_cost_penalty` (the cost of a horizon step and
its ``sum phi(g)^2``, the one definition MPPI's rollouts use too) as loops over particles
that LLVM compiles to SIMD code, with :mod:`carrier_landing.vecmath`'s branch-free maths:

* with ``paired_state_barrier`` (the default; set only where it is exact,
  :func:`~carrier_landing.control.rollout.paired_state_barrier_exact`): the cost and the
  larger margin of each pair of state margins in one pass (:func:`_cost_and_pairs`), the
  soft load-factor limit when ``q_load > 0``, then each pair's barrier term, skipped where
  it vanishes for every particle of the range (its ``phi^2`` would be exactly 0 for each),
  then the soft input limits' terms of the traditional CAPF;
* otherwise one pass over :func:`~carrier_landing.control.rollout.stage_cost_penalty`.

``tests/test_capf_lanes.py`` checks the result against ``stage_cost_penalty`` particle by
particle.
"""

from __future__ import annotations

import numpy as np
from numba.extending import register_jitable

from carrier_landing.control.problem import (
    STATE_MARGIN_NAMES,
    load_penalty,
    stage_cost_and_margins,
)
from carrier_landing.control.rollout import (
    barrier_square,
    barrier_vanishes,
    finished_cost,
    input_barrier,
    stage_cost_penalty,
)
from carrier_landing.control.sampling import INPUTS_SOFT
from carrier_landing.vecmath import INLINE_OPTIONS

__all__ = ["CONTROL", "COST", "LANE_BLOCK", "LANE_ROWS", "PENALTY", "PREVIOUS", "PAIRS"]

# Rows of the lanes: the state (0-5), the move (6-7), the parent's move (8-9), the stage
# cost, the barrier penalty and the larger margin of each pair of state margins.
CONTROL = 6
PREVIOUS = 8
COST = 10
PENALTY = 11
PAIRS = 12
# The state margins come in pairs on one quantity (u, w, alpha, theta, q: an upper and a
# lower limit each); _cost_and_pairs writes the five pairs out.
NUM_MARGIN_PAIRS = len(STATE_MARGIN_NAMES) // 2
if NUM_MARGIN_PAIRS != 5:  # pragma: no cover - a guard for whoever adds a margin
    raise ImportError("capf.lanes writes five pairs of state margins; update _cost_and_pairs")
LANE_ROWS = PAIRS + NUM_MARGIN_PAIRS
# Columns come in blocks of four, the doubles of an AVX2 register (on AVX-512 a vector
# loop takes eight and finishes the block in scalar code).
LANE_BLOCK = 4


@register_jitable
def whole_lane_blocks(count):
    """``count`` rounded up to whole :data:`LANE_BLOCK` blocks."""
    return -(-count // LANE_BLOCK) * LANE_BLOCK


@register_jitable(**INLINE_OPTIONS)
def _column(lanes, j):
    """The state, the move and the parent's move in column ``j`` of the lanes."""
    state = (lanes[0, j], lanes[1, j], lanes[2, j], lanes[3, j], lanes[4, j], lanes[5, j])
    control = (lanes[CONTROL, j], lanes[CONTROL + 1, j])
    return state, control, (lanes[PREVIOUS, j], lanes[PREVIOUS + 1, j])


@register_jitable
def cost_and_penalty(s, problem, aircraft, lanes, start, stop, deck_heave_m, wind_x, wind_h):
    """The stage cost into row :data:`COST` and the barrier penalty into row
    :data:`PENALTY` for columns ``start .. stop-1``, at the state in rows 0-5 (module
    docstring)."""
    if not s.paired_state_barrier:
        _cost_penalty_one_pass(s, problem, aircraft, lanes, start, stop, deck_heave_m,
                               wind_x, wind_h)  # fmt: skip
        return
    _cost_and_pairs(problem, lanes, start, stop, deck_heave_m, wind_x, wind_h)
    if problem.q_load > 0.0:
        _add_load_penalty(problem, aircraft, lanes, start, stop, wind_x, wind_h)
    for r in range(PAIRS, PAIRS + NUM_MARGIN_PAIRS):
        if _barrier_counts(lanes, r, start, stop, s.barrier_beta):
            _add_barrier_term(lanes, r, start, stop, s.barrier_alpha, s.barrier_beta)
    if s.input_constraints == INPUTS_SOFT:
        _add_input_barrier(s, problem, lanes, start, stop)


@register_jitable
def _cost_penalty_one_pass(s, problem, aircraft, lanes, start, stop, deck_heave_m, wind_x,
                           wind_h):  # fmt: skip
    """The cost and penalty in one loop over ``stage_cost_penalty`` (every margin's term)."""
    for i in range(stop - start):
        j = np.uint64(start + i)  # unsigned: no negative-index wraparound (it stops SIMD)
        state, control, previous = _column(lanes, j)
        cost, penalty = stage_cost_penalty(
            s, problem, aircraft, state, control, previous, deck_heave_m, wind_x, wind_h
        )
        lanes[COST, j] = cost
        lanes[PENALTY, j] = penalty


@register_jitable
def _cost_and_pairs(problem, lanes, start, stop, deck_heave_m, wind_x, wind_h):
    """The stage cost (``inf`` where not finite) and the larger margin of each pair of
    state margins; the penalty row set to 0. The load penalty is left to its own pass (in
    this loop LLVM would compute it for every particle even with ``q_load = 0``)."""
    for i in range(stop - start):
        j = np.uint64(start + i)
        state, control, previous = _column(lanes, j)
        cost, m = stage_cost_and_margins(
            state, control, previous, deck_heave_m, wind_x, wind_h, problem
        )
        lanes[COST, j] = finished_cost(cost)
        lanes[PENALTY, j] = 0.0
        lanes[PAIRS, j] = max(m[0], m[1])
        lanes[PAIRS + 1, j] = max(m[2], m[3])
        lanes[PAIRS + 2, j] = max(m[4], m[5])
        lanes[PAIRS + 3, j] = max(m[6], m[7])
        lanes[PAIRS + 4, j] = max(m[8], m[9])


@register_jitable
def _add_load_penalty(problem, aircraft, lanes, start, stop, wind_x, wind_h):
    """Add the soft load-factor limit to the cost row and finish the cost (``inf`` where
    not finite; the same as finishing once, since the penalty is never -inf)."""
    for i in range(stop - start):
        j = np.uint64(start + i)
        state, control, _ = _column(lanes, j)
        load = load_penalty(state, control, wind_x, wind_h, aircraft, problem)
        lanes[COST, j] = finished_cost(lanes[COST, j] + load)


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
    """Add the barrier term of the margins in ``lanes[row]`` to the penalty row."""
    for i in range(stop - start):
        j = np.uint64(start + i)
        lanes[PENALTY, j] += barrier_square(lanes[row, j], alpha, beta)


@register_jitable
def _add_input_barrier(s, problem, lanes, start, stop):
    """Add the soft input limits' terms (``rollout.input_barrier``) to the penalty row."""
    for i in range(stop - start):
        j = np.uint64(start + i)
        _, control, previous = _column(lanes, j)
        lanes[PENALTY, j] += input_barrier(s, problem, control, previous)
