"""The one model function evaluated by Numba and by CasADi on symbols (HOUSE_STYLE habit 1)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from carrier_landing.aircraft.model import longitudinal_derivatives
from carrier_landing.aircraft.parameters import PRESETS
from carrier_landing.kernel_cache import njit

ca.GlobalOptions.setNumpyMode(1)


@njit(cache=True)
def _numba_model(state, control, wind_x, wind_h, params):
    return longitudinal_derivatives(state, control, wind_x, wind_h, params)


def _casadi_model(params):
    x = ca.SX.sym("x", 6)
    u = ca.SX.sym("u", 2)
    w = ca.SX.sym("w", 2)
    f = ca.vertcat(*longitudinal_derivatives(x, u, w[0], w[1], params))
    return ca.Function("f", [x, u, w], [f])


def test_numba_and_casadi_agree_at_random_points():
    rng = np.random.default_rng(2024)
    for preset in PRESETS.values():
        f = _casadi_model(preset.params)
        for _ in range(200):
            low = np.array([-3000.0, -5.0, 5.0, -15.0, -0.6, -2.0])
            high = np.array([100.0, 200.0, 100.0, 15.0, 0.6, 2.0])
            s = rng.uniform(low, high)
            c = np.array([rng.uniform(-1, 1), rng.uniform(0, 1)])
            wind = rng.normal(0, 6, 2)
            expected = np.array(_numba_model(s, c, wind[0], wind[1], preset.params))
            got = np.asarray(f(s, c, wind)).ravel()
            np.testing.assert_allclose(got, expected, rtol=1e-10, atol=1e-9)


def test_casadi_jacobian_matches_finite_differences():
    preset = PRESETS["paper"]
    x = ca.SX.sym("x", 6)
    u = ca.SX.sym("u", 2)
    f = ca.vertcat(*longitudinal_derivatives(x, u, -10.0, 0.5, preset.params))
    jac = ca.Function("j", [x, u], [ca.jacobian(f, x)])
    s = np.array([-1000.0, 60.0, 69.0, -2.0, -0.08, 0.05])
    c = np.array([0.1, 0.7])
    analytic = np.asarray(jac(s, c))
    fd = np.empty((6, 6))
    base = np.array(_numba_model(s, c, -10.0, 0.5, preset.params))
    for j in range(6):
        ds = s.copy()
        step = 1e-6 * max(1.0, abs(s[j]))
        ds[j] += step
        fd[:, j] = (np.array(_numba_model(ds, c, -10.0, 0.5, preset.params)) - base) / step
    np.testing.assert_allclose(analytic, fd, rtol=1e-4, atol=1e-4)


def test_problem_cost_and_margins_agree_between_numba_and_casadi():
    """The NMPC problem (cost, constraint margins) is also one definition for both uses."""
    from carrier_landing.aircraft.trim import trim
    from carrier_landing.config import ScenarioConfig
    from carrier_landing.control.problem import build_problem, stage_cost_and_margins

    preset = PRESETS["paper"]
    limits = ScenarioConfig().actuators.limits()
    point = trim(preset.params, 69.69, -3.5, limits)
    problem = build_problem(ScenarioConfig().controller, preset, point, limits, 0.02)

    @njit(cache=True)
    def numba_terms(x, u, up, deck, wx, wh, prob):
        c, m = stage_cost_and_margins(x, u, up, deck, wx, wh, prob)
        return c, m

    xs = ca.SX.sym("x", 6)
    us = ca.SX.sym("u", 2)
    ups = ca.SX.sym("up", 2)
    ps = ca.SX.sym("p", 3)
    c, m = stage_cost_and_margins(xs, us, ups, ps[0], ps[1], ps[2], problem)
    f = ca.Function("f", [xs, us, ups, ps], [c, ca.vertcat(*m)])
    rng = np.random.default_rng(5)
    for _ in range(100):
        x = point.state(rng.uniform(-2500, 0), 0.0) + rng.normal(0, [1, 1, 3, 2, 0.05, 0.2])
        x[1] = rng.uniform(0, 150)
        u, up = rng.uniform([-1, 0], [1, 1]), rng.uniform([-1, 0], [1, 1])
        p = np.array([rng.normal(0, 1), rng.normal(-10, 3), rng.normal(0, 1)])
        cn, mn = numba_terms(x, u, up, p[0], p[1], p[2], problem)
        cc, mc = f(x, u, up, p)
        assert float(cc) == pytest.approx(cn, rel=1e-10)
        np.testing.assert_allclose(np.asarray(mc).ravel(), np.array(mn), rtol=1e-10, atol=1e-12)
