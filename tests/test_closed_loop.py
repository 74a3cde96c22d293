"""Closed-loop landings: reproducibility, common random numbers, metrics, end to end."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from carrier_landing.cli import app
from carrier_landing.config import ScenarioConfig, with_overrides
from carrier_landing.simulation.loop import simulate

TIMING = ["solve_time_s"]


def _short(wind="severe", **extra):
    # Start 600 m out so the tests stay quick; everything else is the default scenario.
    return with_overrides(
        ScenarioConfig(), {"environment.wind.scale": wind, "initial_x_m": -600.0, **extra}
    )


def test_same_seed_gives_identical_trajectories():
    a = simulate(_short(), seed=5)
    b = simulate(_short(), seed=5)
    pd.testing.assert_frame_equal(a.data.drop(columns=TIMING), b.data.drop(columns=TIMING))
    assert a.summary["landing_error_m"] == b.summary["landing_error_m"]


def test_controllers_meet_the_same_disturbances():
    a = simulate(_short(), seed=8, controller="capf-improved")
    b = simulate(_short(), seed=8, controller="capf")
    n = min(len(a.data), len(b.data))
    # The deck does not depend on the aircraft: identical sea for both controllers.
    np.testing.assert_array_equal(a.data["deck_heave_m"][:n], b.data["deck_heave_m"][:n])
    assert a.data["wind_x_mps"].iloc[0] == b.data["wind_x_mps"].iloc[0]


def test_still_air_landing_is_accurate_and_metrics_are_consistent():
    s = _short(
        "calm",
        **{
            "environment.wind.steady_speed_mps": 0.0,
            "environment.wind.turbulence": "off",
            "environment.airwake.enabled": False,
            "environment.deck.wave_height_m": 0.0,
        },
    )
    t = simulate(s, seed=1)
    sm = t.summary
    assert sm["status"] == "landed"
    assert sm["landing_error_m"] < 0.05
    assert abs(sm["touchdown_dispersion_m"]) < 2.0
    # No flare: the relative sink rate is the glide's V sin(3.5 deg) = 4.25 m/s.
    assert sm["sink_rate_mps"] == pytest.approx(69.69 * np.sin(np.radians(3.5)), rel=0.1)
    # RMSE over the final window, recomputed by its definition (docs/landing.md): the
    # 10 s up to the instant x_d is reached, interpolated between the logged steps.
    d = t.data
    x, time_s = d["x_m"].to_numpy(), d["time_s"].to_numpy()
    j = int(np.argmax(x >= 0.0))
    t_land = time_s[j - 1] + (0.0 - x[j - 1]) / (x[j] - x[j - 1]) * 0.02
    window = (time_s >= t_land - 10.0) & (time_s <= t_land)
    assert window.sum() == j  # the whole 8.6 s approach, without the step past x_d
    # The height error is to the deck-compensated glide slope h = -x tan(3.5 deg) + z_d.
    glide = -x * np.tan(np.radians(3.5)) + d["deck_heave_m"].to_numpy()
    np.testing.assert_allclose(d["height_error_m"], d["h_m"] - glide, rtol=0, atol=1e-9)
    assert sm["rmse_m"] == pytest.approx(
        np.sqrt(np.mean(d.loc[window, "height_error_m"] ** 2)), rel=1e-12
    )
    assert sm["hard_constraint_violation"] == 0.0
    assert sm["num_steps"] == len(d)


def test_logged_flight_path_angle_is_the_direction_of_the_logged_motion():
    """``gamma_rad`` against the chord of each step, ``atan2(dh, dx)`` of the logged
    positions (independent of how the loop computes gamma from u, w, theta). At constant
    speed the chord angle is the mean tangent angle over the step, which differs from the
    mean of the two end values by the trapezoid error ``dt^2 gamma'' / 12``; the RMS
    mismatch must stay within twice that estimate from the logged second differences. A
    flight-path angle relative to the air (theta - alpha) misses by the gusts, ~0.08 rad."""
    d = simulate(_short(), seed=5).data
    x, h, gamma = d["x_m"].to_numpy(), d["h_m"].to_numpy(), d["gamma_rad"].to_numpy()
    chord = np.arctan2(np.diff(h), np.diff(x))
    mismatch = chord - 0.5 * (gamma[1:] + gamma[:-1])
    trapezoid = np.sqrt(np.mean(np.diff(gamma, 2) ** 2)) / 12.0
    assert np.sqrt(np.mean(mismatch**2)) < 2.0 * trapezoid
    assert np.max(np.abs(mismatch)) < 0.01
    # In still air the inertial and air-relative paths coincide: theta - alpha = gamma.
    still = simulate(
        _short(
            "calm",
            **{
                "environment.wind.steady_speed_mps": 0.0,
                "environment.wind.turbulence": "off",
                "environment.airwake.enabled": False,
            },
        ),
        seed=5,
    ).data
    np.testing.assert_allclose(
        still["theta_rad"] - still["alpha_rad"], still["gamma_rad"], rtol=0, atol=1e-12
    )


@pytest.mark.slow
def test_severe_landing_end_to_end_from_the_cli(tmp_path):
    result = CliRunner().invoke(
        app,
        [
            "simulate",
            "--controller",
            "capf-improved",
            "--wind",
            "severe",
            "--seed",
            "1",
            "--out",
            str(tmp_path),
        ],
    )
    assert result.exit_code == 0, result.output
    summary = json.loads((tmp_path / "summary.json").read_text())
    for key in (
        "controller",
        "wind",
        "seed",
        "aircraft",
        "status",
        "landing_error_m",
        "touchdown_dispersion_m",
        "rmse_m",
        "sink_rate_mps",
        "hard_constraint_violation",
        "soft_constraint_violation",
        "control_total_variation",
        "step_time_ms",
        "num_steps",
        "config",
        "version",
    ):
        assert key in summary
    assert summary["status"] == "landed"
    assert summary["landing_error_m"] < 0.5
    assert summary["hard_constraint_violation"] == 0.0
    assert set(summary["step_time_ms"]) == {"mean", "p50", "p95", "max"}
    frame = pd.read_parquet(tmp_path / "trajectory.parquet")
    assert len(frame) == summary["num_steps"]
    assert (tmp_path / "landing_capf-improved.png").exists()
    assert (tmp_path / "trajectory_capf-improved.png").exists()


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["--controller", "ilqr"], "ilqr"),
        (["--wind", "storm"], "storm"),
        (["--num-particles", "1"], "num_particles"),
        (["--horizon", "0"], "horizon"),
        (["--seed", "-3"], "seed"),
    ],
)
def test_simulate_bad_input(tmp_path, args, fragment):
    base = ["simulate", "--seed", "1", "--out", str(tmp_path / "o"), "--no-plots"]
    result = CliRunner().invoke(app, base + args)
    assert result.exit_code == 2, result.output
    assert fragment in result.output
    assert not (tmp_path / "o").exists()


def test_the_compiled_true_air_data_is_the_models_in_python():
    """The loop's true air data (one compiled call) are the model's and the problem's
    functions evaluated in Python on NumPy, to the few ulp of the compiled maths, over
    states that put the wind on every side of the aircraft."""
    from carrier_landing.aircraft.model import air_data, inertial_velocity
    from carrier_landing.control.problem import state_margins
    from carrier_landing.simulation.log import true_air_data
    from carrier_landing.simulation.setup import build_run

    problem = build_run(ScenarioConfig(), 1).problem
    rng = np.random.default_rng(8)
    for _ in range(200):
        state = np.array([-1e3, 60.0, *rng.normal([30.0, 2.0, 0.05, 0.0], [8.0, 5.0, 0.4, 0.5])])
        wind_x, wind_h = rng.normal(0.0, 8.0, 2)
        airspeed, alpha, _, _ = air_data(state, wind_x, wind_h)
        expected = (airspeed, alpha, *inertial_velocity(state),
                    max(state_margins(state, wind_x, wind_h, problem)))  # fmt: skip
        got = true_air_data(state, wind_x, wind_h, problem)
        np.testing.assert_allclose(got, expected, rtol=1e-14, atol=1e-14)


def test_warm_up_flies_the_first_steps_and_leaves_no_trace():
    """``warm_up`` (a campaign's client compiles every kernel before its workers start)
    asks the controller for exactly ``steps`` commands and flies them; a run built after
    it from the same seed flies as if it had never happened."""
    from carrier_landing.control.hold import HoldTrim
    from carrier_landing.simulation.loop import warm_up
    from carrier_landing.simulation.setup import build_run

    calls = []

    class Counting(HoldTrim):
        def step(self, observation):
            calls.append(observation.step)
            return super().step(observation)

    scenario = with_overrides(ScenarioConfig(), {"environment.wind.scale": "light"})
    before = simulate(scenario, 3, "hold-trim")
    warm_up(build_run(scenario, 3, Counting), steps=3)
    assert calls == [0, 1, 2]
    after = simulate(scenario, 3, "hold-trim")
    pd.testing.assert_frame_equal(before.data, after.data)
