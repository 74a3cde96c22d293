"""The rollout of sampled controls over the horizon and its cost: one definition shared by
the sampling controllers (the CAPF kernel and MPPI).

A horizon step of any sampled control (:func:`stage_transition`) is: the RK4 step of the
one model (``aircraft/model.py``, Eq. 1) from the state with the control held, the stage
cost of :mod:`carrier_landing.control.problem` at the state reached (plus the soft
load-factor limit when ``q_load > 0``), and the constraint penalty ``sum phi(g)^2`` of the
softplus barrier (Eq. 33) over the state margins, and over the input margins too when the
input limits are soft. :func:`rollout_sequence` chains it over a whole control sequence
(MPPI's rollout of one perturbed sequence). The CAPF calls :func:`stage_transition` once per
particle and stage, not :func:`rollout_sequence`: between two stages its particles are
resampled, so a particle's path is only known stage by stage.

The ``settings`` argument is any NamedTuple with the fields ``substeps``,
``barrier_alpha``, ``barrier_beta``, ``paired_state_barrier``
(:func:`paired_state_barrier_exact`) and ``input_constraints`` (``INPUTS_SOFT`` or
``INPUTS_HARD`` of :mod:`carrier_landing.control.sampling`): the CAPF's and MPPI's
settings both have them, and Numba compiles one specialisation for each.
"""

from __future__ import annotations

import math

import numpy as np
from numba.extending import register_jitable

from carrier_landing import vecmath as vm
from carrier_landing.aircraft.integrate import rk4_tuple
from carrier_landing.control.problem import (
    input_margins,
    load_penalty,
    stage_cost_and_margins,
    state_margins,
)
from carrier_landing.control.sampling import INPUTS_SOFT
from carrier_landing.smc import softplus_barrier
from carrier_landing.vecmath import INLINE_OPTIONS

# beta g below this: barrier_square gives 0.
BARRIER_CUTOFF = -8.0


@register_jitable(**INLINE_OPTIONS)
def barrier_vanishes(g, beta):
    """Whether :func:`barrier_square` gives exactly 0 at margin ``g``: ``beta g < -8``."""
    return beta * g < BARRIER_CUTOFF


@register_jitable(**INLINE_OPTIONS)
def barrier_square(g, alpha, beta):
    """``phi(g)^2`` of the softplus barrier (Eq. 33), set to 0 where ``beta g < -8``.

    There ``phi^2 < 1.2e-7 / alpha^2`` (a change below 1e-6 in a log-weight with the default
    ``sigma_eta``): nothing that moves a weight. ``phi`` is computed for every margin and
    0 selected below the threshold (no branch, so that a loop over particles vectorises).
    """
    phi = softplus_barrier(g, alpha, beta)
    return 0.0 if barrier_vanishes(g, beta) else phi * phi


@register_jitable(**INLINE_OPTIONS)
def barrier_sum(margins, alpha, beta):
    """``sum phi(g)^2`` over a tuple of margins (:func:`barrier_square` of each)."""
    total = 0.0
    for g in margins:
        total += barrier_square(g, alpha, beta)
    return total


@register_jitable(**INLINE_OPTIONS)
def paired_barrier_sum(margins, alpha, beta):
    """``sum phi(g)^2`` over the larger margin of each pair ``(g_0, g_1), (g_2, g_3), ...``
    of a tuple of an even number of margins (exact where
    :func:`paired_state_barrier_exact`)."""
    total = 0.0
    for i in range(0, len(margins), 2):
        total += barrier_square(max(margins[i], margins[i + 1]), alpha, beta)
    return total


def paired_state_barrier_exact(problem, beta: float) -> bool:
    """Whether the state margins' barrier may be taken from the larger margin of each pair.

    The state margins (:func:`~carrier_landing.control.problem.state_margins`) come in
    pairs on one quantity, an upper and a lower limit: ``g_up + g_low = -c`` with ``c >= 0``
    the pair's spread, whatever the state. The smaller margin of a pair is then at most
    ``-c / 2``, so when ``beta c / 2 > 8`` its :func:`barrier_square` is exactly 0 and
    ``sum phi(g)^2`` is the sum over the larger margins alone (half the exponentials).
    True when that holds for every pair, checked on the margins themselves at two states
    (a margin that is not of this form makes it False, and the full sum is used).
    """
    states = ((0.0, 0.0, 20.0, 1.0, 0.05, 0.1), (-500.0, 30.0, 35.0, -2.0, -0.2, -0.3))
    sums = []
    for state in states:
        margins = state_margins(state, -5.0, 1.0, problem)
        if len(margins) % 2:
            return False
        sums.append([margins[i] + margins[i + 1] for i in range(0, len(margins), 2)])
    # With a relative slack of 1e-9 over the cut-off, the margins' round-off (~1e-16) cannot
    # bring the smaller margin of a pair back above it.
    return all(
        math.isclose(a, b, rel_tol=1e-12, abs_tol=1e-12)
        and beta * -a / 2.0 > -BARRIER_CUTOFF * (1.0 + 1e-9)
        for a, b in zip(*sums, strict=True)
    )


def check_paired_state_barrier(settings, problem, builder: str) -> None:
    """Refuse settings whose ``paired_state_barrier`` is set where the pairs are not exact
    for ``problem`` and ``settings.barrier_beta`` (say, settings built for another problem,
    or a ``barrier_beta`` replaced afterwards): a clear ``ValueError`` naming ``builder``."""
    if settings.paired_state_barrier and not paired_state_barrier_exact(
        problem, settings.barrier_beta
    ):
        raise ValueError(
            f"settings.paired_state_barrier is True, but taking the larger margin of each "
            f"pair is not exact with barrier_beta = {settings.barrier_beta!r} for this "
            f"problem's limits (it needs beta x half of every band > 8); build the settings "
            f"with {builder}(...) for this problem, or set paired_state_barrier=False"
        )


@register_jitable(**INLINE_OPTIONS)
def stage_cost_margins(
    problem, aircraft, state, control, previous_control, deck_heave_m, wind_x, wind_h
):
    """The cost of a horizon step at the state it reached and that state's margins:
    ``(J_t, margins)``, ``J_t`` with the soft load-factor limit when ``q_load > 0`` and
    ``inf`` where not finite, the margins those of
    :func:`~carrier_landing.control.problem.state_margins` (arguments as
    :func:`stage_transition`, ``state`` = ``x_{t+1}``)."""
    cost, margins = stage_cost_and_margins(
        state, control, previous_control, deck_heave_m, wind_x, wind_h, problem
    )
    if problem.q_load > 0.0:
        cost += load_penalty(state, control, wind_x, wind_h, aircraft, problem)
    return finished_cost(cost), margins


@register_jitable(**INLINE_OPTIONS)
def finished_cost(cost):
    """A stage cost as the weights take it: ``inf`` where it is not finite (the test of
    :func:`carrier_landing.vecmath.isfinite`, which fast-math cannot fold away)."""
    return cost if vm.isfinite(cost) else np.inf


@register_jitable(**INLINE_OPTIONS)
def input_barrier(settings, problem, control, previous_control):
    """``sum phi(g)^2`` over the input margins (the soft input limits of the traditional
    CAPF; :func:`~carrier_landing.control.problem.input_margins`)."""
    margins = input_margins(control, previous_control, problem)
    return barrier_sum(margins, settings.barrier_alpha, settings.barrier_beta)


@register_jitable(**INLINE_OPTIONS)
def stage_cost_penalty(
    settings, problem, aircraft, state, control, previous_control, deck_heave_m, wind_x, wind_h
):
    """The cost and barrier penalty of a horizon step at the state it reached:
    ``(J_t, sum phi(g)^2)`` (arguments as :func:`stage_transition`, ``state`` = ``x_{t+1}``):
    :func:`stage_cost_margins`, then the barrier over the state margins (the larger of each
    pair where ``settings.paired_state_barrier``) and, with soft inputs, :func:`input_barrier`.
    The CAPF's stage sums the same terms pass by pass (``capf.lanes.cost_and_penalty``).
    """
    cost, margins = stage_cost_margins(
        problem, aircraft, state, control, previous_control, deck_heave_m, wind_x, wind_h
    )
    alpha, beta = settings.barrier_alpha, settings.barrier_beta
    if settings.paired_state_barrier:  # exact then (paired_state_barrier_exact)
        penalty = paired_barrier_sum(margins, alpha, beta)
    else:
        penalty = barrier_sum(margins, alpha, beta)
    if settings.input_constraints == INPUTS_SOFT:
        penalty += input_barrier(settings, problem, control, previous_control)
    return cost, penalty


@register_jitable(**INLINE_OPTIONS)
def stage_transition(
    settings, problem, aircraft, state, control, previous_control, deck_heave_m, wind_x, wind_h
):
    """One horizon step of a sampled control: ``(x_{t+1}, J_t, sum phi(g)^2)``.

    Args:
        settings: the fields named in the module docstring.
        problem: the shared :class:`~carrier_landing.control.problem.ProblemParams`.
        aircraft: the controller's aircraft model parameters.
        state: ``x_t`` (a 6-array or 6-tuple).
        control: ``u_t = (delta_e, delta_t)``, held over the step (a 2-tuple).
        previous_control: ``u_{t-1}`` (a 2-tuple), for the increment cost and margins.
        deck_heave_m: the predicted deck heave at ``t + 1``.
        wind_x: horizontal wind (m/s), held.
        wind_h: vertical wind (m/s, up), held.

    Returns:
        The state reached (a 6-tuple), the stage cost ``J_t`` at it (``inf`` where not
        finite) and the barrier penalty ``sum phi(g)^2`` of its margins
        (:func:`stage_cost_penalty`).
    """
    nxt = rk4_tuple(state, control, wind_x, wind_h, aircraft, problem.dt, settings.substeps)
    cost, penalty = stage_cost_penalty(
        settings, problem, aircraft, nxt, control, previous_control, deck_heave_m, wind_x, wind_h
    )
    return nxt, cost, penalty


@register_jitable
def rollout_sequence(
    settings, problem, aircraft, state, controls, previous_control, deck, wind_x, wind_h, states
):
    """Roll a control sequence out over the horizon: ``(sum_t J_t, sum_t sum phi(g)^2)``.

    Args:
        settings, problem, aircraft: as :func:`stage_transition`.
        state: the start ``x_k``, shape ``(6,)``.
        controls: the moves ``u_k .. u_{k+H-1}``, shape ``(H, 2)``, each held one step.
        previous_control: ``u_{k-1}``, shape ``(2,)``.
        deck: predicted deck heave at ``k .. k+H``, shape ``(H+1,)``.
        wind_x, wind_h: the wind (m/s), held over the horizon.
        states: written with ``x_k .. x_{k+H}``, shape ``(H+1, 6)``.
    """
    for d in range(6):
        states[0, d] = state[d]
    prev = (previous_control[0], previous_control[1])
    cost_sum = 0.0
    penalty_sum = 0.0
    for t in range(controls.shape[0]):
        control = (controls[t, 0], controls[t, 1])
        nxt, cost, penalty = stage_transition(
            settings, problem, aircraft, states[t], control, prev, deck[t + 1], wind_x, wind_h
        )
        for d in range(6):
            states[t + 1, d] = nxt[d]
        cost_sum += cost
        penalty_sum += penalty
        prev = control
    return cost_sum, penalty_sum
