"""The named scenarios and the start on the reference.

``trim-on-slope``: in a steady headwind ``W`` the air path ``ga`` that flies the ground
path ``gg`` at airspeed ``V`` satisfies ``V sin(ga - gg) = -W sin(gg)``; the run then starts
with the inertial velocity along the glide slope and the airspeed at the reference, and a
trim-holding aircraft in that steady wind stays on the slope (an equilibrium).
"""

from __future__ import annotations

import math
import textwrap

import numpy as np
import pytest

import carrier_landing as cl
from carrier_landing.aircraft.model import air_data, inertial_velocity
from carrier_landing.config import SCENARIOS, with_overrides
from carrier_landing.errors import ConfigError
from carrier_landing.simulation.setup import air_path_angle_deg, build_run


def test_air_path_angle_solves_the_velocity_triangle():
    ga = air_path_angle_deg(-3.5, 28.4, -10.0)
    gg = math.radians(-3.5)
    vx = 28.4 * math.cos(math.radians(ga)) - 10.0
    vh = 28.4 * math.sin(math.radians(ga))
    assert math.atan2(vh, vx) == pytest.approx(gg, abs=1e-12)
    assert -3.5 < ga < 0.0  # a headwind makes the air path shallower
    assert air_path_angle_deg(-3.5, 28.4, 0.0) == pytest.approx(-3.5, abs=1e-12)


def _steady(initial_condition, speed=12.0):
    return with_overrides(
        cl.load_scenario(None, "realistic"),
        {
            "initial_condition": initial_condition,
            "environment.wind.steady_speed_mps": speed,
            "environment.ship.speed_mps": 0.0,  # the wind over deck is the natural wind
            "environment.ship.wind_over_deck_mps": None,
            "environment.wind.turbulence": "off",
            "environment.airwake.enabled": False,
            "environment.deck.wave_height_m": 0.0,
            "sensors.wind": "true",
            "sensors.wind_noise_std_mps": 0.0,
            "initial_x_m": -400.0,
        },
    )


def test_the_run_starts_on_the_slope_at_the_reference_airspeed():
    run = build_run(_steady("trim-on-slope"), 1, "hold-trim")
    x_dot, h_dot = inertial_velocity(run.initial_state)
    assert math.degrees(math.atan2(h_dot, x_dot)) == pytest.approx(-3.5, abs=1e-9)
    airspeed = air_data(run.initial_state, -12.0, 0.0)[0]
    assert airspeed == pytest.approx(run.reference_speed_mps, rel=1e-9)
    # The paper's reading trims relative to the air mass: the ground path is steeper.
    old = build_run(_steady("trim"), 1, "hold-trim")
    x_dot, h_dot = inertial_velocity(old.initial_state)
    assert math.degrees(math.atan2(h_dot, x_dot)) < -3.9


def test_holding_that_trim_in_the_steady_wind_flies_the_slope():
    d = cl.simulate(_steady("trim-on-slope"), seed=1, controller="hold-trim").data
    far = d[d["x_m"] < -20.0]
    assert len(far) > 500
    assert np.abs(far["height_error_m"]).max() < 1e-9  # an equilibrium
    # Trimmed relative to the air mass, the aircraft leaves the slope at once (below it:
    # the ground path is steeper), and the wave-off monitor of this scenario ends the run.
    drift = cl.simulate(_steady("trim"), seed=1, controller="hold-trim").data
    assert drift["height_error_m"].iloc[100] < -1.0


def test_named_scenarios_and_files_on_top(tmp_path):
    realistic = cl.load_scenario(None, "realistic")
    assert realistic.scenario == "realistic"
    for dotted, value in SCENARIOS["realistic"].items():
        node = realistic
        for key in dotted.split("."):
            node = getattr(node, key)
        assert node == value, dotted
    assert cl.load_scenario(None) == cl.load_scenario(None, "paper")
    assert cl.load_scenario(None).aircraft.preset == "paper"
    toml = tmp_path / "s.toml"
    toml.write_text('scenario = "realistic"\n[environment.wind]\nscale = "light"\n')
    s = cl.load_scenario(toml)
    assert s.scenario == "realistic" and s.aircraft.preset == "silver-fox"
    assert s.environment.wind.scale == "light" and s.environment.deck.model == "sea"
    # The option wins over the file's key; the file's other keys still apply.
    s = cl.load_scenario(toml, "paper")
    assert s.aircraft.preset == "paper" and s.environment.wind.scale == "light"
    with pytest.raises(ConfigError, match="scenario must be one of paper, realistic"):
        cl.load_scenario(None, "lab")
    toml.write_text(textwrap.dedent('scenario = "realistic"\n[sensors]\nwnd = "true"\n'))
    with pytest.raises(ConfigError, match="sensors.wnd: unknown key"):
        cl.load_scenario(toml)


def test_the_summary_names_the_scenario():
    s = cl.simulate(_steady("trim-on-slope"), seed=1, controller="hold-trim").summary
    assert s["scenario"] == "realistic" and s["aircraft"] == "silver-fox"
