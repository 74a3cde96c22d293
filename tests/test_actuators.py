"""The actuators: hard limits on the command, then the elevator servo (first-order lag with
a rate limit) and the engine lag, solved exactly per RK4 substep.

Independent answers: the analytic first-order response ``c + (p0 - c) exp(-t / T)``, the
rate-limited ramp ``p0 + R t`` until ``|c - p| = T R``, and a fine explicit Euler
integration of ``p' = sat((c - p) / T, -R, R)`` (1e-6 s steps).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from carrier_landing.config import ScenarioConfig, with_overrides
from carrier_landing.simulation.actuators import (
    IDEAL,
    ActuatorDynamics,
    actuator_substeps,
    advance_lag,
    limit_command,
)
from carrier_landing.simulation.loop import Flight, fly
from carrier_landing.simulation.setup import build_run

T = 0.028
R = 3.4907


def euler(p0, c, tau, rate, duration, h=1e-6):
    """Fine explicit Euler of the saturated lag; ``(p(duration), mean over [0, duration])``."""
    n = int(round(duration / h))
    p, total = p0, 0.0
    for _ in range(n):
        total += p * h
        p += h * min(rate, max(-rate, (c - p) / tau))
    return p, total / duration


@pytest.mark.parametrize("t", [0.005, 0.01, 0.028, 0.1])
def test_small_step_is_the_analytic_first_order_response(t):
    """A 0.05 rad step is below T R = 0.098 rad: the rate limit never binds."""
    p, mean = advance_lag(0.0, 0.05, T, R, t)
    assert p == pytest.approx(0.05 * (1 - math.exp(-t / T)), abs=1e-12)
    analytic_mean = 0.05 * (1 - T / t * (1 - math.exp(-t / T)))
    assert mean == pytest.approx(analytic_mean, abs=1e-12)


def test_large_step_ramps_at_the_rate_limit_then_decays():
    """A 0.3 rad step: |c - p| / T = 10.7 rad/s > R, so it ramps at R for
    (0.3 - T R) / R = 0.0579 s, then approaches exponentially."""
    c = 0.3
    ramp = (c - T * R) / R
    for t in (0.01, 0.02, 0.05):
        p, _ = advance_lag(0.0, c, T, R, t)
        assert p == pytest.approx(R * t, abs=1e-12)
    for t in (0.07, 0.1, 0.2):
        p, _ = advance_lag(0.0, c, T, R, t)
        assert p == pytest.approx(c - T * R * math.exp(-(t - ramp) / T), abs=1e-12)


@pytest.mark.parametrize("p0, c, duration", [(0.0, 0.3, 0.01), (0.2, -0.1, 0.02),
                                             (0.0, 0.09, 0.01), (-0.05, 0.4, 0.15)])  # fmt: skip
def test_exact_solution_and_mean_agree_with_a_fine_euler_integration(p0, c, duration):
    p, mean = advance_lag(p0, c, T, R, duration)
    p_ref, mean_ref = euler(p0, c, T, R, duration)
    assert p == pytest.approx(p_ref, abs=2e-6)
    assert mean == pytest.approx(mean_ref, abs=2e-6)


def test_the_rate_never_exceeds_the_limit_and_substeps_chain():
    """Two substeps of 0.01 s equal one of 0.02 s; the change per substep is <= R h."""
    dyn = ActuatorDynamics(T, R, 0.1)
    means, end = actuator_substeps(dyn, np.array([0.0, 0.5]), np.array([0.3, 1.0]), 0.02, 2)
    one, _ = advance_lag(0.0, 0.3, T, R, 0.02)
    assert end[0] == pytest.approx(one, abs=1e-14)
    assert end[0] <= R * 0.02 + 1e-12
    assert end[1] == pytest.approx(1.0 - 0.5 * math.exp(-0.02 / 0.1), abs=1e-12)
    assert means.shape == (2, 2) and means[0, 0] < means[1, 0]


def test_ideal_is_the_command():
    assert advance_lag(0.1, 0.4, 0.0, math.inf, 0.01) == (0.4, 0.4)
    assert IDEAL.ideal and not ActuatorDynamics(T, R, 0.0).ideal


class Script:
    """Commands trim, then a step of ``step`` in elevator and throttle from step 5 on."""

    horizon = 0
    info_names = ()

    def __init__(self, step):
        self.step_size = np.array(step)

    def reset(self, initial):
        self.trim = initial.copy()

    def step(self, observation):
        return self.trim + (self.step_size if observation.step >= 5 else 0.0), {}


def _flown(scenario, step, **overrides):
    scenario = with_overrides(scenario, {"initial_x_m": -300.0, "duration_s": 0.6, **overrides})
    return fly(build_run(scenario, 1, Script(step)))


def test_logged_deflection_and_throttle_follow_the_servo_and_engine_in_the_loop(
    still_air_scenario,
):
    """A +0.25 rad elevator and -0.2 throttle command at t = 0.1 s: the command limits let
    the whole step through (increment limit 0.3); the logged deflection at t_k (the start
    of period k) is the exact rate-limited response, the throttle the engine lag."""
    d = _flown(still_air_scenario, (0.25, -0.2), **{"actuators.elevator": "servo",
               "actuators.throttle": "lag"}).data  # fmt: skip
    trim_e, trim_t = d["delta_e_rad"].iloc[0], d["delta_t"].iloc[0]
    t = d["time_s"].to_numpy() - 0.1
    after = t > 1e-9
    ramp = (0.25 - T * R) / R
    expected_e = np.where(t <= ramp, R * t, 0.25 - T * R * np.exp(-(t - ramp) / T))
    np.testing.assert_allclose(d["delta_e_rad"][after] - trim_e, expected_e[after], atol=1e-9)
    expected_t = -0.2 * (1 - np.exp(-t / 0.1))
    np.testing.assert_allclose(d["delta_t"][after] - trim_t, expected_t[after], atol=1e-9)
    assert np.all(np.abs(np.diff(d["delta_e_rad"])) <= R * 0.02 + 1e-12)


def test_hard_limits_still_hold_on_the_command(still_air_scenario):
    """A 0.5 rad step is limited to 0.3 rad on the first period (the increment limit) and
    to 0.5 after; the servo chases the limited command."""
    run = build_run(
        with_overrides(still_air_scenario, {"initial_x_m": -300.0, "actuators.elevator": "servo"}),
        1,
        Script((0.5, 0.0)),
    )
    flight = Flight(run)
    run.controller.reset(flight.applied.copy())
    trim = flight.applied[0]
    limited = []
    for _ in range(8):
        obs = flight.observe()
        flight.apply(*run.controller.step(obs))
        limited.append(flight.applied[0] - trim)
    np.testing.assert_allclose(limited[4:8], [0.0, 0.3, 0.5, 0.5], atol=1e-12)
    assert flight.actual[0] - trim < 0.3  # the servo lags behind the limited command


def test_the_setup_hands_the_actuator_dynamics_to_the_controller(still_air_scenario):
    seen = {}

    def factory(setup):
        seen["actuators"] = setup.actuators
        return Script((0.0, 0.0))

    build_run(still_air_scenario, 1, factory)
    assert seen["actuators"] == IDEAL
    scenario = with_overrides(
        still_air_scenario,
        {"actuators.elevator": "servo", "actuators.throttle": "lag",
         "actuators.throttle_time_constant_s": 0.15},
    )  # fmt: skip
    build_run(scenario, 1, factory)
    assert seen["actuators"] == ActuatorDynamics(0.028, 3.4907, 0.15)


@pytest.mark.parametrize(
    "command",
    [(0.05, 0.55), (0.5, 0.5), (-0.9, 0.95), (1.7, -0.4), (math.nan, 0.6), (0.1, math.inf),
     (-math.inf, math.nan)],
)  # fmt: skip
def test_the_loop_limits_the_command_to_the_box_and_the_increment(command):
    """``limit_command`` (one compiled call per period) against the box-and-increment
    interval written out: each channel clipped to ``[max(u_min, a - tau), min(u_max, a +
    tau)]`` around the applied ``a``, a non-finite channel held at ``a`` (invalid, not
    saturated), and the command's own violation the largest excess over the box or the
    increment (a NaN channel adds none, an infinite one an infinite excess)."""
    run = build_run(ScenarioConfig(), 1)
    lim = run.limits
    assert all(getattr(run.problem, name) == value for name, value in lim._asdict().items())
    applied = (0.1, 0.5)
    bounds = ((lim.delta_e_min, lim.delta_e_max, lim.delta_e_step_max),
              (lim.delta_t_min, lim.delta_t_max, lim.delta_t_step_max))  # fmt: skip
    expected, invalid, saturated, violation = [], False, False, 0.0
    for c, a, (lo, hi, tau) in zip(command, applied, bounds, strict=True):
        if not math.isnan(c):  # an infinite command exceeds the box infinitely
            violation = max(violation, c - hi, lo - c, abs(c - a) - tau)
        if not math.isfinite(c):
            expected.append(a)
            invalid = True
            continue
        limited = min(max(c, max(lo, a - tau)), min(hi, a + tau))
        expected.append(limited)
        saturated = saturated or limited != c
    de, dt, got_invalid, got_saturated, got_violation = limit_command(
        *command, *applied, lim, run.problem
    )
    assert (de, dt) == pytest.approx(expected, abs=1e-15)
    assert (got_invalid, got_saturated) == (invalid, saturated)
    assert got_violation == pytest.approx(violation, abs=1e-12)
