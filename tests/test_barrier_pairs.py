"""The state margins' barrier from the larger margin of each pair (``rollout.py``): exact
where the settings say so, and only there."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pytest

import carrier_landing as cl
from capf_oracles import PRESET, PROBLEM, barrier_square
from carrier_landing.control.problem import state_margins
from carrier_landing.control.rollout import paired_state_barrier_exact, stage_cost_penalty
from carrier_landing.control.sampling import INPUTS_HARD
from carrier_landing.kernel_cache import njit
from carrier_landing.simulation.setup import build_run
from carrier_landing.vecmath import FASTMATH

WIND = (-5.0, 1.0)
ALPHA = 10.0


class _Settings(NamedTuple):
    substeps: int
    barrier_alpha: float
    barrier_beta: float
    paired_state_barrier: bool
    input_constraints: int = INPUTS_HARD


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _penalties(settings, problem, aircraft, states, wind_x, wind_h, out):
    """The compiled stage penalty (the kernels' flags) at each state, trim control held."""
    control = (problem.delta_e_trim, problem.delta_t_trim)
    for i in range(states.shape[0]):
        x = states[i]
        state = (x[0], x[1], x[2], x[3], x[4], x[5])
        out[i] = stage_cost_penalty(
            settings, problem, aircraft, state, control, control, 0.0, wind_x, wind_h
        )[1]
    return out


def _states(n, seed=3):
    """States across the feasible set and past every limit: u in +-120 m/s (limit 100),
    w in +-20 (15), theta in +-0.5 rad (0.35), q in +-1.4 rad/s (1)."""
    rng = np.random.default_rng(seed)
    states = np.zeros((n, 6))
    states[:, 0] = rng.uniform(-2000.0, 0.0, n)
    states[:, 1] = rng.uniform(0.0, 150.0, n)
    states[:, 2] = rng.uniform(-120.0, 120.0, n)
    states[:, 3] = rng.uniform(-20.0, 20.0, n)
    states[:, 4] = rng.uniform(-0.5, 0.5, n)
    states[:, 5] = rng.uniform(-1.4, 1.4, n)
    return states


def _penalty(states, beta, paired):
    settings = _Settings(1, ALPHA, beta, paired)
    out = np.empty(states.shape[0])
    return _penalties(settings, PROBLEM, PRESET.params, states, *WIND, out)


def test_the_pairs_are_exact_when_beta_times_the_smallest_half_spread_exceeds_8():
    """By hand: the u, w and q pairs are in units of their limits (half-spread 1), alpha's
    and theta's in units of 0.1 rad (half-spreads (12 + 10) deg / 0.2 rad = 1.92 and
    40 deg / 0.2 rad = 3.49); so the default limits need beta > 8."""
    assert paired_state_barrier_exact(PROBLEM, 10.0)
    assert paired_state_barrier_exact(PROBLEM, 8.01)
    assert not paired_state_barrier_exact(PROBLEM, 7.99)
    # An alpha band of zero width: the two alpha margins sum to 0, never exact.
    closed = PROBLEM._replace(alpha_min_rad=0.0, alpha_max_rad=0.0)
    assert not paired_state_barrier_exact(closed, 1000.0)
    # theta's band alone made narrow: 2 deg wide, half-spread 0.175, beta must exceed 45.8.
    narrow = PROBLEM._replace(theta_min_rad=np.radians(-1.0), theta_max_rad=np.radians(1.0))
    assert not paired_state_barrier_exact(narrow, 45.0)
    assert paired_state_barrier_exact(narrow, 46.5)


def test_the_built_controllers_take_the_pairs_with_the_default_barrier():
    for name in ("capf-improved", "capf", "mppi"):
        run = build_run(cl.ScenarioConfig(), 3, name)
        assert run.controller.settings.paired_state_barrier, name


def test_the_paired_penalty_is_the_sum_over_every_margin():
    """With the default beta: the compiled paired penalty equals the full written-out sum,
    and both equal Eq. 33 summed over all ten margins (``capf_oracles``, no shortcut) to
    the shortcut's 1.2e-7 / alpha^2 per margin; over 3000 states, a third past a limit."""
    states = _states(3000)
    paired = _penalty(states, 10.0, True)
    full = _penalty(states, 10.0, False)
    np.testing.assert_allclose(paired, full, rtol=1e-12, atol=0.0)
    oracle = np.array(
        [sum(barrier_square(g, ALPHA, 10.0) for g in state_margins(x, *WIND, PROBLEM))
         for x in states]
    )  # fmt: skip
    np.testing.assert_allclose(paired, oracle, rtol=1e-9, atol=10 * 1.2e-7 / ALPHA**2)
    assert np.count_nonzero(full > 1e-3) > 600  # the violated states carry the penalty


def test_below_the_condition_the_pairs_would_drop_real_terms():
    """beta 5 on the glide slope: the smaller margin of the pitch-rate pair (q = 0, both at
    -1, beta g = -5) and of the others are above the cut-off, so taking the larger margins
    alone would drop terms 100x the cut-off's own error; the settings builders leave the
    pairs off there, so the full sum is used."""
    assert not paired_state_barrier_exact(PROBLEM, 5.0)
    state = np.array([[-1000.0, 60.0, 69.0, 4.0, -0.01, 0.0]])
    full = _penalty(state, 5.0, False)[0]
    paired = _penalty(state, 5.0, True)[0]
    margins = state_margins(state[0], *WIND, PROBLEM)
    smaller = [min(margins[i], margins[i + 1]) for i in range(0, len(margins), 2)]
    # Those above the cut-off (the full sum sets the others to 0 too).
    dropped = sum(barrier_square(g, ALPHA, 5.0) for g in smaller if 5.0 * g >= -8.0)
    assert dropped > 100 * 1.2e-7 / ALPHA**2
    np.testing.assert_allclose(full - paired, dropped, rtol=1e-6)
    oracle = sum(barrier_square(g, ALPHA, 5.0) for g in margins)
    np.testing.assert_allclose(full, oracle, rtol=1e-9, atol=10 * 1.2e-7 / ALPHA**2)
    cfg = cl.with_overrides(
        cl.ScenarioConfig(),
        {"controller.capf_improved.barrier_beta": 5.0, "controller.mppi.barrier_beta": 5.0},
    )
    for name in ("capf-improved", "mppi"):
        assert not build_run(cfg, 3, name).controller.settings.paired_state_barrier, name


def test_the_condition_keeps_a_slack_over_the_cut_off():
    """At beta x half-width = 8 exactly the smaller margin sits on the cut-off (round-off
    decides its term): not exact; the same within 1e-9 relative."""
    assert not paired_state_barrier_exact(PROBLEM, 8.0)
    assert not paired_state_barrier_exact(PROBLEM, 8.0 * (1.0 + 1e-12))


def test_margins_that_are_not_opposite_pairs_are_never_paired(monkeypatch):
    """The condition is checked on the margins themselves: a pair whose sum depends on the
    state, or an odd number of margins, leaves the pairs off."""
    import carrier_landing.control.rollout as rollout

    def uneven(state, wind_x, wind_h, problem):
        u = state[2]
        return ((u - 100.0) / 100.0, (-2.0 * u - 100.0) / 100.0)

    def odd(state, wind_x, wind_h, problem):
        return ((state[2] - 100.0) / 100.0, (-state[2] - 100.0) / 100.0, -1.0)

    def even(state, wind_x, wind_h, problem):
        return ((state[2] - 100.0) / 100.0, (-state[2] - 100.0) / 100.0)

    monkeypatch.setattr(rollout, "state_margins", even)
    assert rollout.paired_state_barrier_exact(PROBLEM, 10.0)  # the stand-in itself pairs
    monkeypatch.setattr(rollout, "state_margins", uneven)
    assert not rollout.paired_state_barrier_exact(PROBLEM, 1000.0)
    monkeypatch.setattr(rollout, "state_margins", odd)
    assert not rollout.paired_state_barrier_exact(PROBLEM, 1000.0)


def test_a_controller_refuses_pairs_that_its_problem_does_not_allow():
    """Settings built for beta 10 with beta replaced by 5 afterwards: the CAPF and MPPI
    controllers refuse them with an error naming the field and the value."""
    for name in ("capf-improved", "mppi"):
        controller = build_run(cl.ScenarioConfig(), 3, name).controller
        stale = controller.settings._replace(barrier_beta=5.0)
        with pytest.raises(ValueError, match=r"paired_state_barrier.*barrier_beta = 5\.0"):
            type(controller)(stale, controller.problem, controller.aircraft,
                             np.random.default_rng(0))  # fmt: skip
        type(controller)(stale._replace(paired_state_barrier=False), controller.problem,
                         controller.aircraft, np.random.default_rng(0))  # fmt: skip
