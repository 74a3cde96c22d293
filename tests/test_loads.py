"""Loads and ride quality: the normal load factor, the pitch acceleration,
the elevator rate and their summary, against answers known without the force model.

* At trim the aircraft is unaccelerated, so the aerodynamic normal force carries the
  weight's body-normal component: ``n_z = cos(theta)`` (trim is found by a root finder on the
  full state derivative, not by the load-factor function).
* On a flown trajectory the load factor is the specific force along the body's -z axis:
  ``n_z = -(x'' sin(theta) - (h'' + g) cos(theta)) / g``, with the inertial accelerations
  ``x'', h''`` from second differences of the logged positions (1 ms steps, smooth elevator
  motion, still air: the difference error is ~1e-4 g).
* The fraction of the elevator's power above 2 Hz of a signal made of two sinusoids on
  periodogram bins is ``A2^2 / (A1^2 + A2^2)``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import carrier_landing as cl
from carrier_landing.aircraft.model import load_factor, longitudinal_derivatives
from carrier_landing.aircraft.parameters import get_preset
from carrier_landing.aircraft.state import Q
from carrier_landing.aircraft.trim import trim
from carrier_landing.config import with_overrides
from carrier_landing.simulation.metrics import power_fraction_above


@pytest.mark.parametrize("preset", ["paper", "silver-fox"])
@pytest.mark.parametrize("gamma_deg", [-3.5, 0.0, -6.0])
def test_load_factor_at_trim_is_the_cosine_of_pitch(preset, gamma_deg):
    p = get_preset(preset)
    point = trim(p.params, p.reference_speed_mps, gamma_deg)
    n_z = load_factor(point.state(-100.0, 10.0), point.control(), 0.0, 0.0, p.params)
    assert n_z == pytest.approx(math.cos(point.theta_rad), abs=1e-9)


class Sinusoids:
    """Elevator ``trim + sum a_i sin(2 pi f_i t)``, throttle at trim (no feedback)."""

    horizon = 0
    info_names = ()

    def __init__(self, setup, amplitudes=(0.01,), frequencies=(1.0,)):
        self.trim = np.array([setup.trim.delta_e, setup.trim.delta_t])
        self.parts = list(zip(amplitudes, frequencies, strict=True))

    def reset(self, initial_control):
        pass

    def step(self, observation):
        t = observation.time_s
        extra = sum(a * math.sin(2 * math.pi * f * t) for a, f in self.parts)
        return self.trim + np.array([extra, 0.0]), {}


def _still(still_air_scenario, dt, duration):
    return with_overrides(
        still_air_scenario,
        {
            "dt_s": dt,
            "substeps": 1,
            "duration_s": duration,
            "initial_x_m": -1000.0,
            "predictor.method": "none",
            "predictor.preroll_s": 0.0,
            "actuators.delta_e_step_max_rad": 2.0,
        },
    )


def test_logged_load_factor_is_the_specific_force_along_the_body_axis(still_air_scenario):
    scenario = _still(still_air_scenario, 0.001, 2.0)
    d = cl.simulate(scenario, seed=1, controller=lambda s: Sinusoids(s, (0.01,), (1.5,))).data
    x, h, theta = (d[c].to_numpy() for c in ("x_m", "h_m", "theta_rad"))
    g = get_preset("paper").params.gravity_mps2
    dt = 0.001
    xdd = (x[2:] - 2 * x[1:-1] + x[:-2]) / dt**2
    hdd = (h[2:] - 2 * h[1:-1] + h[:-2]) / dt**2
    th = theta[1:-1]
    expected = -(xdd * np.sin(th) - (hdd + g) * np.cos(th)) / g
    logged = d["n_z_g"].to_numpy()[1:-1]
    assert np.ptp(logged) > 0.3  # the pitching manoeuvre loads the airframe
    np.testing.assert_allclose(logged[5:-5], expected[5:-5], atol=2e-3)


def test_logged_pitch_acceleration_is_the_change_of_the_pitch_rate(still_air_scenario):
    """Over one period the pitch rate changes by ``q_dot dt`` plus what the state's own
    motion adds within the period: the paper airframe pitches at ~1700 rad/s^2 per rad of
    elevator, so the period must be short (0.1 ms) for the forward difference to isolate the
    logged value (the control is held over the period; a central difference would mix in the
    previous period's elevator)."""
    dt = 1e-4
    scenario = _still(still_air_scenario, dt, 0.5)
    d = cl.simulate(scenario, seed=1, controller=lambda s: Sinusoids(s, (0.01,), (1.5,))).data
    q = d["q_radps"].to_numpy()
    forward = (q[1:] - q[:-1]) / dt
    q_dot = d["pitch_accel_radps2"].to_numpy()[:-1]
    scale = np.abs(q_dot).max()
    assert scale > 1.0
    np.testing.assert_allclose(q_dot, forward, atol=0.01 * scale)


def test_elevator_rate_is_the_change_of_the_applied_deflection(still_air_scenario):
    scenario = _still(still_air_scenario, 0.01, 1.0)
    d = cl.simulate(scenario, seed=1, controller=lambda s: Sinusoids(s, (0.02,), (1.0,))).data
    de = d["delta_e_rad"].to_numpy()
    rate = d["elevator_rate_radps"].to_numpy()
    assert rate[0] == 0.0
    np.testing.assert_allclose(rate[1:], np.diff(de) / 0.01, rtol=1e-12)
    # The applied sinusoid's rate: 2 pi f A cos(2 pi f t), to first order in dt.
    t = d["time_s"].to_numpy()[:-1]
    analytic = 2 * math.pi * 0.02 * np.cos(2 * math.pi * (t - 0.005 - 0.01))
    np.testing.assert_allclose(rate[1:-1], analytic[1:], atol=0.01)


def test_power_above_2_hz_of_two_sinusoids_on_periodogram_bins():
    dt, n = 0.02, 1000  # 20 s: bins every 0.05 Hz
    t = np.arange(n) * dt
    a1, a2 = 0.03, 0.01
    signal = 0.1 + a1 * np.sin(2 * np.pi * 0.5 * t) + a2 * np.sin(2 * np.pi * 5.0 * t)
    assert power_fraction_above(signal, dt, 2.0) == pytest.approx(a2**2 / (a1**2 + a2**2))
    assert power_fraction_above(np.full(n, 0.2), dt, 2.0) == 0.0


def test_the_summary_reports_the_loads_of_the_run(still_air_scenario):
    """The elevator's dither fraction from two tones; n_z extremes and spread of the log."""
    scenario = _still(still_air_scenario, 0.02, 20.0)
    parts = ((0.006, 0.005), (0.5, 5.0))
    t = cl.simulate(scenario, seed=1, controller=lambda s: Sinusoids(s, *parts))
    s, d = t.summary["loads"], t.data
    # 1001 rows (the terminal one holds the last value): close to the two-tone answer.
    assert s["elevator_power_above_2hz"] == pytest.approx(
        0.005**2 / (0.006**2 + 0.005**2), abs=0.02
    )
    assert s["n_z_max_g"] == pytest.approx(d["n_z_g"].max())
    assert s["n_z_min_g"] == pytest.approx(d["n_z_g"].min())
    assert s["n_z_std_g"] == pytest.approx(d["n_z_g"].std(ddof=0))
    assert s["n_z_max_g"] > 1.2 and s["n_z_min_g"] < 0.8  # the 5 Hz tone loads the airframe
    q_dot = longitudinal_derivatives(
        tuple(d[c].to_numpy() for c in ("x_m", "h_m", "u_mps", "w_mps", "theta_rad", "q_radps")),
        (d["delta_e_rad"].to_numpy(), d["delta_t"].to_numpy()),
        0.0,
        0.0,
        get_preset("paper").params,
    )[Q]
    assert s["pitch_accel_rms_radps2"] == pytest.approx(np.sqrt(np.mean(q_dot**2)), rel=1e-9)
