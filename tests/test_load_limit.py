"""The optional soft load-factor limit of the NMPC problem.

``load_penalty = q_load (max(n_z - n_max, 0)^2 + max(n_min - n_z, 0)^2)``: at trim
``n_z = cos(theta)`` (tests/test_loads.py), so the penalty there is known in closed form;
the CAPF adds it to every stage cost (checked on the kernel's own particles against a
second kernel run with the limit off, same draws); CasADi evaluates the same function.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from capf_oracles import PRESET, PROBLEM, TRIM, WIND, make_controller, observe, start_state
from carrier_landing.aircraft.model import load_factor
from carrier_landing.control.problem import load_penalty

BAND = PROBLEM._replace(q_load=40.0, n_z_min_g=-0.5, n_z_max_g=0.6)


def test_penalty_at_trim_is_known():
    state = TRIM.state(-500.0, 30.0)
    excess = math.cos(TRIM.theta_rad) - 0.6
    assert load_penalty(state, TRIM.control(), 0.0, 0.0, PRESET.params, BAND) == pytest.approx(
        40.0 * excess**2, rel=1e-9
    )
    below = PROBLEM._replace(q_load=40.0, n_z_min_g=1.2, n_z_max_g=2.0)
    assert load_penalty(state, TRIM.control(), 0.0, 0.0, PRESET.params, below) == pytest.approx(
        40.0 * (1.2 - math.cos(TRIM.theta_rad)) ** 2, rel=1e-9
    )
    inside = PROBLEM._replace(q_load=40.0)  # [-0.5, 2.5]
    assert load_penalty(state, TRIM.control(), 0.0, 0.0, PRESET.params, inside) == 0.0


def test_casadi_evaluates_the_same_penalty():
    ca.GlobalOptions.setNumpyMode(1)
    x, u = ca.SX.sym("x", 6), ca.SX.sym("u", 2)
    f = ca.Function("p", [x, u], [load_penalty(x, u, *WIND, PRESET.params, BAND)])
    rng = np.random.default_rng(3)
    for _ in range(20):
        s = TRIM.state(-500.0, 30.0) + rng.normal(0, [1, 1, 2, 2, 0.05, 0.3])
        c = TRIM.control() + rng.normal(0, [0.05, 0.05])
        assert float(f(s, c)) == pytest.approx(
            load_penalty(s, c, *WIND, PRESET.params, BAND), rel=1e-12, abs=1e-14
        )


def test_the_capf_adds_the_penalty_of_every_stage():
    kwargs = dict(n=64, std=0.02, temperature=1.0, seed=5, horizon=6)
    on = make_controller(problem=BAND, **kwargs)
    off = make_controller(problem=BAND._replace(q_load=0.0), **kwargs)
    obs = observe(start_state(), np.zeros(7))
    on.step(obs)
    off.step(obs)
    ws_on, ws_off = on.workspace, off.workspace
    # Same draws and no resampling at this threshold: the particles coincide.
    np.testing.assert_array_equal(ws_on.states, ws_off.states)
    added = ws_on.path_costs - ws_off.path_costs
    expected = np.zeros_like(added)
    for t in range(1, 7):
        for j in range(64):
            stage = load_penalty(
                ws_on.states[t, j], ws_on.controls[t, j], *WIND, PRESET.params, BAND
            )
            expected[t, j] = expected[t - 1, j] + stage  # no resampling: parent j
    assert np.abs(expected).max() > 1.0  # the limit is active on these paths
    np.testing.assert_allclose(added, expected, rtol=1e-9, atol=1e-9)
    n_z = load_factor(ws_on.states[1, 0], ws_on.controls[1, 0], *WIND, PRESET.params)
    assert n_z > 0.6
