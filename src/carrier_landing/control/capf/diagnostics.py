"""The diagnostics of a CAPF solve (:class:`.types.InfoIndex`), written after the control."""

from __future__ import annotations

import numpy as np
from numba.extending import register_jitable

from carrier_landing.control.capf.types import INFO
from carrier_landing.control.problem import control_violation, state_margins
from carrier_landing.smc import effective_sample_size
from carrier_landing.vecmath import INLINE_OPTIONS


@register_jitable(**INLINE_OPTIONS)
def write_diagnostics(s, problem, inputs, ws, ess_min, num_resamples):
    """The diagnostics (:class:`.types.InfoIndex`) of a solve that did not fall back."""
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
    info[INFO.hard_violation] = violation(problem, inputs, ws)


@register_jitable(**INLINE_OPTIONS)
def violation(problem, inputs, ws):
    """How far ``ws.control`` exceeds the hard input limits after the last control."""
    u_prev = inputs.last_control
    return control_violation(ws.control[0], ws.control[1], u_prev[0], u_prev[1], problem)
