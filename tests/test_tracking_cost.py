"""``tracking_cost``: the shared problem's stage cost on the true flight, against the cost
written out term by term (height above Eq. 7's slope on the true deck weighted by the
ACLS compensation schedule, airspeed, inertial flight path, pitch rate, control and its
increments)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from carrier_landing.aircraft.parameters import ActuatorLimits, get_preset
from carrier_landing.aircraft.trim import trim
from carrier_landing.config import ControllerConfig, named_scenario, with_overrides
from carrier_landing.control.problem import build_problem
from carrier_landing.guidance.deck_compensation import DeckCompensation
from carrier_landing.simulation.loop import fly
from carrier_landing.simulation.metrics import tracking_cost
from carrier_landing.simulation.setup import build_run

STATES = ["x_m", "h_m", "u_mps", "w_mps", "theta_rad", "q_radps"]


def _weight(schedule, x, x_dot) -> float:
    """The compensation weight written out: a smooth step in the time to go."""
    if schedule.mode == "always":
        return 1.0
    t_go = (schedule.x_land_m - x) / max(x_dot, 1e-3)
    s = min(max((schedule.engage_time_s - t_go) / schedule.blend_time_s, 0.0), 1.0)
    return s * s * (3.0 - 2.0 * s)


def _by_hand(frame: pd.DataFrame, p, schedule) -> float:
    total = []
    for k in range(len(frame) - 1):
        r, c, prev = frame.iloc[k + 1], frame.iloc[k], frame.iloc[max(k - 1, 0)]
        st, ct = math.sin(r.theta_rad), math.cos(r.theta_rad)
        x_dot = r.u_mps * ct + r.w_mps * st
        h_dot = r.u_mps * st - r.w_mps * ct
        u_air = r.u_mps - (r.wind_x_mps * ct + r.wind_h_mps * st)
        w_air = r.w_mps - (r.wind_x_mps * st - r.wind_h_mps * ct)
        deck = _weight(schedule, r.x_m, x_dot) * r.deck_heave_m
        e_h = r.h_m - ((p.x_land_m - r.x_m) * p.tan_gamma_ref + deck)
        e_v = math.hypot(u_air, w_air) - p.speed_ref_mps
        e_g = math.atan2(h_dot, x_dot) - p.gamma_ref_rad
        de, dt = c.delta_e_cmd_rad - p.delta_e_trim, c.delta_t_cmd - p.delta_t_trim
        ie = c.delta_e_cmd_rad - prev.delta_e_cmd_rad
        it = c.delta_t_cmd - prev.delta_t_cmd
        total.append(p.q_height * e_h**2 + p.q_speed * e_v**2 + p.q_gamma * e_g**2
                     + p.q_pitch_rate * r.q_radps**2 + p.r_delta_e * de**2
                     + p.r_delta_t * dt**2 + p.s_delta_e * ie**2 + p.s_delta_t * it**2)  # fmt: skip
    return float(np.mean(total))


def test_the_cost_is_the_stage_cost_written_out():
    preset = get_preset("paper")
    point = trim(preset.params, preset.reference_speed_mps, preset.glide_slope_deg)
    p = build_problem(ControllerConfig(), preset, point, ActuatorLimits(), 0.02)
    rng = np.random.default_rng(2)
    n = 6
    frame = pd.DataFrame({
        "x_m": -350.0 + 0.6 * np.arange(n), "h_m": 30.0 + rng.normal(0, 0.5, n),
        "u_mps": 30.0 + rng.normal(0, 1, n), "w_mps": rng.normal(1, 0.5, n),
        "theta_rad": rng.normal(0.02, 0.02, n), "q_radps": rng.normal(0, 0.05, n),
        "delta_e_cmd_rad": point.delta_e + rng.normal(0, 0.02, n),
        "delta_t_cmd": point.delta_t + rng.normal(0, 0.05, n),
        "wind_x_mps": rng.normal(-5, 1, n), "wind_h_mps": rng.normal(0, 1, n),
        "deck_heave_m": rng.normal(0, 0.3, n),
    })  # fmt: skip
    # 350 m out at 30 m/s: 11.7 s to go, inside the ACLS schedule's 2.5 s blend.
    acls = DeckCompensation("acls", 0.0, 12.5, 2.5)
    assert 0.05 < _weight(acls, frame.x_m[3], 30.0) < 0.5
    for schedule in (acls, DeckCompensation("always", 0.0, 12.5, 2.5)):
        expected = _by_hand(frame, p, schedule)
        assert tracking_cost(frame, p, schedule) == pytest.approx(expected, rel=1e-12)
    assert tracking_cost(frame.iloc[:1], p, acls) is None


def test_a_flown_run_reports_the_cost_of_its_own_trajectory():
    scenario = with_overrides(named_scenario("realistic"), {"initial_x_m": -450.0})
    run = build_run(scenario, 4, "lqr")
    assert run.deck_compensation.mode == "acls"
    flight = fly(run)
    expected = _by_hand(flight.data, run.problem, run.deck_compensation)
    assert flight.summary["tracking_cost"] == pytest.approx(expected, rel=1e-9)
