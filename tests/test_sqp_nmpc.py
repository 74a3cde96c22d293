"""``nmpc-sqp``, the condensed SQP, against independent answers: converged, it is the optimum
of the same NLP as IPOPT's multiple shooting (unconstrained and with a state limit active);
its real-time iteration, one QP per step, reaches that optimum over repeated steps; every
hard limit holds; it flies a landing at a long horizon."""

from __future__ import annotations

import numpy as np
import pytest

from carrier_landing.config import ScenarioConfig, SqpNmpcConfig, with_overrides
from carrier_landing.control.gradient.sqp import CondensedSqp
from carrier_landing.simulation.loop import simulate
from test_gradient_nmpc import LIMITS, PRESET, PROBLEM, TRIM, WIND, _controller, _obs, _start


def _sqp(horizon, control_horizon, iterations=60, problem=PROBLEM, **settings):
    config = SqpNmpcConfig(horizon=horizon, control_horizon=control_horizon,
                           sqp_iterations=iterations, step_tolerance=1e-10, **settings)  # fmt: skip
    c = CondensedSqp(problem, PRESET.params, config)
    c.reset(TRIM.control())
    return c


@pytest.mark.parametrize(("horizon", "control_horizon", "dh"), [(8, 1, 0.5), (25, 4, 1.0)])
def test_converged_it_is_ipopts_optimum(horizon, control_horizon, dh):
    """Single shooting and IPOPT's multiple shooting solve one NLP: the same first move."""
    x0 = _start(dh)
    obs = _obs(x0, np.zeros(horizon + 1), WIND)
    reference, ref_info = _controller(horizon, control_horizon).step(obs)
    u, info = _sqp(horizon, control_horizon).step(obs)
    assert info["fallback"] == 0.0 and ref_info["fallback"] == 0.0
    np.testing.assert_allclose(u, reference, atol=2e-6)
    assert info["expected_cost"] == pytest.approx(ref_info["expected_cost"], rel=1e-6)
    assert abs(u[0] - TRIM.delta_e) > 1e-3  # a non-trivial answer


def test_with_a_moving_deck_a_changing_wind_and_the_load_limit_it_is_ipopts_optimum():
    """The deck term and the wind at every stage of the horizon, and the soft load-factor
    band (tightened so that it binds), reach the single-shooting NLP as they reach
    IPOPT's: the same first move, and a different one from a level deck and held wind."""
    horizon, control_horizon = 12, 3
    band = PROBLEM._replace(q_load=500.0, n_z_max_g=0.9)
    k = np.arange(horizon + 1)
    deck = 0.4 * np.sin(0.3 * k)
    wind = np.column_stack([WIND[0] + 0.8 * np.sin(0.5 * k), WIND[1] - 0.6 * np.cos(0.4 * k)])
    x0, last = _start(0.5), TRIM.control()
    reference, ref_info = _controller(horizon, control_horizon, problem=band).solve(
        x0, last, deck, wind
    )
    u, info = _sqp(horizon, control_horizon, problem=band).solve(x0, last, deck, wind)
    assert info["fallback"] == 0.0 and ref_info["fallback"] == 0.0
    np.testing.assert_allclose(u, reference, atol=2e-6)
    assert info["expected_cost"] == pytest.approx(ref_info["expected_cost"], rel=1e-6)
    held = np.tile(wind[0], (horizon + 1, 1))
    for other in (
        _sqp(horizon, control_horizon, problem=band).solve(x0, last, deck * 0.0, wind)[0],
        _sqp(horizon, control_horizon, problem=band).solve(x0, last, deck, held)[0],
        _sqp(horizon, control_horizon).solve(x0, last, deck, wind)[0],
    ):
        assert np.max(np.abs(other - u)) > 1e-4  # each of the three matters here


def test_a_qp_that_fails_keeps_the_last_solved_iterate_or_falls_back_on_the_plan():
    """A QP that does not solve is never taken as a step: with no QP solved at a step the
    command is the previous plan's next move (the shifted plan), and the step says so."""
    sqp = _sqp(12, 3, iterations=1)
    x0, last = _start(0.5), TRIM.control()
    deck, wind = np.zeros(13), np.tile(WIND, (13, 1))
    first, _ = sqp.solve(x0, last, deck, wind)
    plan = sqp._plan.reshape(-1, 2)  # the moves solved at the first step
    u, info = sqp.solve(x0, first, np.full(13, np.nan), wind)  # a deck term no QP solves
    assert info["fallback"] == 1.0 and np.isnan(info["expected_cost"])
    np.testing.assert_allclose(u, plan[1], atol=1e-12)  # the plan's second move


def test_with_a_state_limit_active_it_is_ipopts_optimum():
    x0 = _start(-25.0)  # far below the slope and pitching up (as test_gradient_nmpc)
    x0[5] = 0.6
    obs = _obs(x0, np.zeros(13), WIND)
    reference, ref_info = _controller(12, 4).step(obs)
    u, info = _sqp(12, 4).step(obs)
    assert ref_info["max_state_margin"] > -1e-4  # a limit is active at the optimum
    assert info["slack"] < 1e-8 and info["max_state_margin"] < 1e-6
    np.testing.assert_allclose(u, reference, atol=1e-5)


def test_the_real_time_iteration_converges_over_the_steps():
    """One QP per step from the previous plan: with the same observation repeated (one
    held move, so the shift changes nothing) the iterates reach the converged answer."""
    obs = _obs(_start(0.5), np.zeros(9), WIND)
    converged, _ = _sqp(8, 1).step(obs)
    rti = _sqp(8, 1, iterations=1)
    first, _ = rti.step(obs)
    for _ in range(15):
        u, info = rti.step(obs)
    assert info["iterations"] == 1.0
    assert np.max(np.abs(first - converged)) > 1e-4  # one QP is not the answer
    np.testing.assert_allclose(u, converged, atol=1e-8)


def test_every_hard_limit_holds_far_from_trim():
    x0 = _start(30.0)  # far above the slope: the first moves saturate
    c = _sqp(25, 4, iterations=1)
    last = TRIM.control()
    for _ in range(10):
        u, info = c.step(_obs(x0, np.zeros(26), WIND, last))
        assert info["fallback"] == 0.0
        assert LIMITS.delta_e_min <= u[0] <= LIMITS.delta_e_max
        assert LIMITS.delta_t_min <= u[1] <= LIMITS.delta_t_max
        assert np.all(np.abs(u - last) <= [LIMITS.delta_e_step_max + 1e-12,
                                           LIMITS.delta_t_step_max + 1e-12])  # fmt: skip
        last = u


def test_it_lands_at_a_long_horizon():
    s = with_overrides(ScenarioConfig(), {"environment.wind.scale": "moderate",
                                          "initial_x_m": -500.0})  # fmt: skip
    summary = simulate(s, seed=1, controller="nmpc-sqp").summary
    assert summary["status"] == "landed"
    assert summary["landing_error_m"] < 0.2
    assert summary["hard_constraint_violation"] == 0.0


def test_bad_settings_name_the_field():
    with pytest.raises(ValueError, match="control_horizon"):
        SqpNmpcConfig(horizon=4, control_horizon=5)
    with pytest.raises(ValueError, match="qp_solver"):
        SqpNmpcConfig(qp_solver="gurobi")


def test_a_linearisation_no_move_satisfies_still_gives_a_step():
    """Pitched 29 deg up, beyond the 20 deg limit, which the next step cannot undo: the
    shared slack takes the violation and the QP still solves (no fallback)."""
    x0 = _start(0.0)
    x0[4] = 0.5
    u, info = _sqp(8, 1, iterations=1).step(_obs(x0, np.zeros(9), WIND))
    assert info["fallback"] == 0.0
    assert info["slack"] > 1e-3 and info["max_state_margin"] > 0.0


def test_the_plan_keeps_every_increment_limit():
    """Far above the slope with the elevator's increment limited to 0.01 rad a step: the
    plan's own moves (not only the applied one, which the loop projects anyway) step by
    at most the limit, and reach it."""
    tight = PROBLEM._replace(delta_e_step_max=0.01)
    c = _sqp(25, 4, iterations=1, problem=tight)
    c.step(_obs(_start(30.0), np.zeros(26), WIND))
    moves = np.vstack([TRIM.control(), c._plan.reshape(4, 2)])
    steps = np.abs(np.diff(moves, axis=0))
    assert np.all(steps[:, 0] <= 0.01 + 1e-9)
    assert np.all(steps[:, 1] <= tight.delta_t_step_max + 1e-9)
    assert steps[:, 0].max() > 0.01 - 1e-6  # the limit binds


def test_the_next_step_starts_from_the_plan_shifted():
    c = _sqp(25, 4, iterations=1)
    c.step(_obs(_start(1.0), np.zeros(26), WIND))
    plan = c._plan.reshape(4, 2)
    np.testing.assert_array_equal(c._start(TRIM.control()).reshape(4, 2),
                                  np.vstack([plan[1:], plan[-1:]]))  # fmt: skip
