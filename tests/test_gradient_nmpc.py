"""Gradient NMPC baseline (CasADi + IPOPT / RTI) against known answers."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy.optimize import minimize
from typer.testing import CliRunner

from carrier_landing.aircraft.integrate import rk4_tuple
from carrier_landing.aircraft.parameters import get_preset
from carrier_landing.aircraft.trim import trim
from carrier_landing.cli import app
from carrier_landing.config import GradientNmpcConfig, ScenarioConfig, with_overrides
from carrier_landing.control.gradient.nmpc import GradientNMPC
from carrier_landing.control.interface import Observation, frozen
from carrier_landing.control.problem import build_problem, load_penalty, stage_cost_and_margins
from carrier_landing.kernel_cache import njit
from carrier_landing.simulation.loop import simulate

PRESET = get_preset("paper")
LIMITS = ScenarioConfig().actuators.limits()
TRIM = trim(PRESET.params, 69.69, -3.5, LIMITS)
PROBLEM = build_problem(ScenarioConfig().controller, PRESET, TRIM, LIMITS, 0.02)
WIND = (-11.0, 0.3)


def _start(dh):
    x = TRIM.state(-1000.0, 1000.0 * np.tan(np.radians(3.5)) + dh)
    x[2] += WIND[0] * np.cos(x[4])
    x[3] += WIND[0] * np.sin(x[4])
    return x


@njit(cache=True)
def _sequence_cost(x0, controls, u_prev, wind_x, wind_h, aircraft, problem):
    """The NMPC cost of a control sequence by direct single-shooting rollout."""
    s = (x0[0], x0[1], x0[2], x0[3], x0[4], x0[5])
    prev = (u_prev[0], u_prev[1])
    total = 0.0
    for t in range(controls.shape[0]):
        u = (controls[t, 0], controls[t, 1])
        s = rk4_tuple(s, u, wind_x, wind_h, aircraft, problem.dt, 1)
        total += stage_cost_and_margins(s, u, prev, 0.0, wind_x, wind_h, problem)[0]
        if problem.q_load > 0.0:
            total += load_penalty(s, u, wind_x, wind_h, aircraft, problem)
        prev = u
    return total


def _obs(state, prediction, wind, last_control=None):
    """The observation of a measured ``state`` (the trim applied last unless given)."""
    last = TRIM.control() if last_control is None else last_control
    return Observation(0, 0.0, frozen(state), frozen(prediction), np.nan, wind[0], wind[1],
                       frozen(last))  # fmt: skip


def _controller(horizon=8, control_horizon=1, warm_start=True, method="ipopt", problem=PROBLEM):
    cfg = GradientNmpcConfig(
        horizon=horizon, control_horizon=control_horizon, warm_start=warm_start, tolerance=1e-10
    )
    c = GradientNMPC(problem, PRESET.params, cfg, method)
    c.reset(TRIM.control())
    return c


@pytest.mark.parametrize("horizon, control_horizon", [(8, 1), (8, 8)])
def test_nlp_solution_equals_the_unconstrained_optimum(horizon, control_horizon):
    """With no constraint active, the multiple-shooting NLP optimum equals the minimiser of
    the same cost by single-shooting BFGS (for this near-LQ problem near trim)."""
    x0 = _start(0.5 if control_horizon == 1 else 0.05)
    u_prev = TRIM.control()

    def cost(flat):
        moves = flat.reshape(control_horizon, 2)
        seq = np.vstack([moves, np.repeat(moves[-1:], horizon - control_horizon, axis=0)])
        return _sequence_cost(x0, seq, u_prev, WIND[0], WIND[1], PRESET.params, PROBLEM)

    best = minimize(cost, np.tile(u_prev, control_horizon), method="BFGS", options={"gtol": 1e-9}).x
    c = _controller(horizon, control_horizon)
    u, info = c.step(_obs(x0, np.zeros(horizon + 1), WIND))
    assert info["fallback"] == 0.0
    assert info["max_state_margin"] < -1e-3  # no state constraint active
    np.testing.assert_allclose(u, best[:2], atol=1e-5)
    assert abs(u[0] - u_prev[0]) > 1e-3  # a non-trivial answer
    assert info["expected_cost"] == pytest.approx(cost(best), rel=1e-6)


def test_the_soft_load_limit_is_part_of_the_nlp_cost():
    """With the load-factor band tightened to [-0.5, 0.9] g the trimmed glide (n_z =
    cos theta ~ 0.995) is penalised at every stage; the NLP optimum is the quasi-Newton
    minimiser of the same cost plus the penalty, and differs from the optimum without it."""
    band = PROBLEM._replace(q_load=500.0, n_z_max_g=0.9)
    x0, u_prev, horizon = _start(0.5), TRIM.control(), 8

    def cost(flat, problem):
        seq = np.repeat(flat.reshape(1, 2), horizon, axis=0)
        return _sequence_cost(x0, seq, u_prev, WIND[0], WIND[1], PRESET.params, problem)

    # Within the actuator box, as the NLP (an unbounded line search once wandered to a
    # throttle of 8630 where the rollout is no longer finite).
    box = [(PROBLEM.delta_e_min, PROBLEM.delta_e_max), (PROBLEM.delta_t_min, PROBLEM.delta_t_max)]
    options = {"gtol": 1e-10, "ftol": 1e-15}
    best = minimize(cost, u_prev, args=(band,), method="L-BFGS-B", bounds=box, options=options).x
    plain = minimize(
        cost, u_prev, args=(PROBLEM,), method="L-BFGS-B", bounds=box, options=options
    ).x
    assert np.abs(best - plain).max() > 1e-3  # the limit moves the answer
    u, info = _controller(horizon, 1, problem=band).step(_obs(x0, np.zeros(horizon + 1), WIND))
    assert info["fallback"] == 0.0
    np.testing.assert_allclose(u, best, atol=1e-5)
    assert info["expected_cost"] == pytest.approx(cost(best, band), rel=1e-6)


def test_every_constraint_holds_at_the_solution():
    x0 = _start(-25.0)  # far below the slope and pitching up: a state limit becomes active
    x0[5] = 0.6
    c = _controller(12, 4)
    u, info = c.step(_obs(x0, np.zeros(13), WIND))
    assert info["fallback"] == 0.0
    w = c._guess
    params = np.concatenate([x0, TRIM.control(), np.zeros(13), np.tile(WIND, 13)])  # wind per step
    assert c._violation(w, params) < 1e-6
    moves = w[:8].reshape(4, 2)
    steps = np.diff(np.vstack([TRIM.control(), moves]), axis=0)
    assert np.all(np.abs(steps[:, 0]) <= LIMITS.delta_e_step_max + 1e-7)
    tol = 1e-7  # IPOPT relaxes bounds by 1e-8 (bound_relax_factor)
    assert np.all((moves[:, 0] >= -1 - tol) & (moves[:, 0] <= 1 + tol))
    assert np.all((moves[:, 1] >= -tol) & (moves[:, 1] <= 1 + tol))
    # The applied control itself is clipped exactly.
    assert 0.0 <= u[1] <= 1.0
    assert info["max_state_margin"] <= 1e-6
    # The case is a constrained one: some state limit is active at the optimum.
    assert info["max_state_margin"] > -1e-4


def test_warm_start_lowers_the_mean_iteration_count():
    def mean_iterations(warm):
        s = with_overrides(
            ScenarioConfig(),
            {
                "environment.wind.scale": "moderate",
                "duration_s": 4.0,
                "controller.nmpc.warm_start": warm,
            },
        )
        t = simulate(s, seed=3, controller="nmpc-ipopt")
        return t.data["iterations"].mean()

    warm, cold = mean_iterations(True), mean_iterations(False)
    assert warm < 0.8 * cold, (warm, cold)


@pytest.mark.parametrize("kind", ["nmpc-ipopt", "nmpc-rti"])
def test_short_calm_landing(kind):
    s = with_overrides(ScenarioConfig(), {"environment.wind.scale": "calm", "initial_x_m": -500.0})
    t = simulate(s, seed=1, controller=kind)
    assert t.summary["status"] == "landed"
    assert t.summary["landing_error_m"] < 0.1
    assert t.data["fallback"].sum() == 0
    assert t.summary["hard_constraint_violation"] == 0.0


@pytest.mark.slow
def test_severe_landing_with_ipopt_end_to_end(tmp_path):
    """The command line flies IPOPT through a severe-wind landing (the last 800 m of the
    approach; the whole approach is a pinned landing, ``tests/test_pinned.py``)."""
    config = tmp_path / "short.toml"
    config.write_text("initial_x_m = -800.0\n")
    out = tmp_path / "out"
    result = CliRunner().invoke(
        app,
        ["simulate", "--controller", "nmpc-ipopt", "--wind", "severe", "--seed", "2",
         "--config", str(config), "--out", str(out)],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    summary = json.loads((out / "summary.json").read_text())
    assert summary["controller"] == "nmpc-ipopt"
    assert summary["status"] == "landed"
    assert summary["landing_error_m"] < 0.5
    assert (out / "landing_nmpc-ipopt.png").exists()


def test_solver_failure_falls_back_to_the_previous_plan():
    c = _controller()
    x0 = _start(0.0)
    u0, _ = c.step(_obs(x0, np.zeros(9), WIND))
    bad = x0.copy()
    bad[2] = np.nan
    u, info = c.step(_obs(bad, np.zeros(9), WIND, u0))
    assert info["fallback"] == 1.0 and info["failures"] == 1.0
    np.testing.assert_array_equal(u, u0)  # one move per plan: the last control is held
