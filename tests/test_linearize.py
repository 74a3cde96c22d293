"""The linearisation at trim (control/linear/linearize.py) against answers found another way:
CasADi's exact derivatives of the same model function, the closed-form derivatives of the
pitching moment, a nonlinear step of a small perturbation (second-order agreement), the
known zero-order holds of a first-order lag and a double integrator, and the exactness of
the air-relative reading in a constant wind."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from carrier_landing.aircraft.integrate import simulate_open_loop
from carrier_landing.aircraft.model import air_data, longitudinal_derivatives
from carrier_landing.aircraft.parameters import PRESETS
from carrier_landing.aircraft.state import DELTA_E, THETA, H, Q, U, W, X
from carrier_landing.aircraft.trim import trim
from carrier_landing.control.linear.linearize import (
    AIR_RELATIVE_WIND_INPUT,
    E_H,
    THETA_DEV,
    U_R,
    W_R,
    frequency_response,
    glide_path_model,
    jacobians,
    linearize,
    linearize_at_trim,
    stability_margins,
    zero_order_hold,
)

ca.GlobalOptions.setNumpyMode(1)
DT = 0.02


def _trim(name: str):
    preset = PRESETS[name]
    return preset, trim(preset.params, preset.reference_speed_mps, preset.glide_slope_deg)


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_jacobians_match_casadi_exact_derivatives(name):
    preset, point = _trim(name)
    x, u, w = ca.SX.sym("x", 6), ca.SX.sym("u", 2), ca.SX.sym("w", 2)
    f = ca.vertcat(*longitudinal_derivatives(x, u, w[0], w[1], preset.params))
    exact = ca.Function("j", [x, u, w], [ca.jacobian(f, x), ca.jacobian(f, u), ca.jacobian(f, w)])
    # At the trim, and away from it (pitch rate, wind, off-trim controls).
    state_off = point.state(-800.0, 40.0) + np.array([0.0, 0.0, 1.5, -0.7, 0.03, 0.2])
    for state, control, wind in (
        (point.state(), point.control(), (0.0, 0.0)),
        (state_off, point.control() + [0.05, -0.1], (-9.0, 1.2)),
    ):
        a, b, e = jacobians(preset.params, state, control, wind)
        for mine, theirs in zip((a, b, e), exact(state, control, wind), strict=True):
            theirs = np.asarray(theirs)
            np.testing.assert_allclose(mine, theirs, rtol=1e-7, atol=1e-7 * np.abs(theirs).max())


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_pitching_moment_derivatives_have_their_closed_forms(name):
    """At trim ``C_m = 0``, so ``dq'/dx`` is the moment scale times the coefficient's own
    derivative: ``M_de = qbar S c C_m,de / J``, ``M_q = qbar S c C_m,q (c / 2V) / J``,
    ``M_w = qbar S c C_m,alpha (u / V^2) / J``, ``M_u = -qbar S c C_m,alpha (w / V^2) / J``."""
    preset, point = _trim(name)
    p, v = preset.params, point.airspeed_mps
    scale = 0.5 * p.air_density_kgpm3 * v**2 * p.wing_area_m2 * p.chord_m / p.inertia_yy_kgm2
    lin = linearize_at_trim(p, point, DT)
    assert lin.b[Q, DELTA_E] == pytest.approx(scale * p.cm_de, rel=1e-8)
    assert lin.a[Q, Q] == pytest.approx(scale * p.cm_q * p.chord_m / (2 * v), rel=1e-8)
    assert lin.a[Q, W] == pytest.approx(scale * p.cm_alpha * point.u_mps / v**2, rel=1e-7)
    assert lin.a[Q, U] == pytest.approx(-scale * p.cm_alpha * point.w_mps / v**2, rel=1e-6)
    # Kinematics: h' = u sin(theta) - w cos(theta).
    assert lin.a[H, THETA] == pytest.approx(
        point.u_mps * math.cos(point.theta_rad) + point.w_mps * math.sin(point.theta_rad)
    )


def test_the_short_period_is_where_its_derivatives_put_it():
    """The classical short-period approximation ``s^2 - (Z_w + M_q) s + Z_w M_q - M_w u0``
    (Z_w from the lift slope: ``-rho V S (C_L,alpha + C_D) / 2m``) within 3 % of the
    linearisation's fast pair (59 rad/s for ``paper``, docs/models.md)."""
    preset, point = _trim("paper")
    p, v = preset.params, point.airspeed_mps
    cl = p.cl0 + p.cl_alpha * point.alpha_rad
    cd = p.cd_p + cl**2 / (math.pi * p.oswald_efficiency * p.aspect_ratio)
    z_w = -p.air_density_kgpm3 * v * p.wing_area_m2 * (p.cl_alpha + cd) / (2 * p.mass_kg)
    scale = 0.5 * p.air_density_kgpm3 * v**2 * p.wing_area_m2 * p.chord_m / p.inertia_yy_kgm2
    m_q = scale * p.cm_q * p.chord_m / (2 * v)
    m_w = scale * p.cm_alpha / v
    omega_sp = math.sqrt(z_w * m_q - m_w * v)
    lin = linearize_at_trim(p, point, DT)
    fast = max(np.abs(np.linalg.eigvals(lin.a[2:, 2:])))
    assert fast == pytest.approx(omega_sp, rel=0.03)
    assert fast == pytest.approx(59.4, abs=0.5)


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_discrete_model_predicts_a_nonlinear_step_to_second_order(name):
    """``x_{k+1}`` of the ZOH model against the nonlinear model integrated finely over one
    period: the error is quadratic in the perturbation, so relative to the perturbation's
    own effect it halves when the perturbation does."""
    preset, point = _trim(name)
    lin = linearize_at_trim(preset.params, point, DT)
    rng = np.random.default_rng(12)
    direction_x = rng.normal(size=6) * np.array([0.0, 0.0, 1.0, 1.0, 0.02, 0.1])
    direction_u = np.array([0.02, 0.05]) * rng.choice([-1.0, 1.0], 2)
    errors = []
    for eps in (1.0, 0.5, 0.25):
        x0 = point.state() + eps * direction_x
        u0 = point.control() + eps * direction_u
        exact = simulate_open_loop(x0, u0[None, :], preset.params, DT, substeps=200)[1]
        base = simulate_open_loop(point.state(), point.control()[None, :], preset.params, DT,
                                  substeps=200)[1]  # fmt: skip
        linear = base + lin.a_d @ (eps * direction_x) + lin.b_d @ (eps * direction_u)
        errors.append(np.linalg.norm(exact - linear) / np.linalg.norm(linear - base))
    assert errors[-1] < 5e-3  # relative to the linear model's own step
    for big, small in zip(errors, errors[1:], strict=False):
        assert big / small == pytest.approx(2.0, rel=0.1)  # relative error: first order


def test_zero_order_hold_of_known_systems():
    """A first-order lag ``x' = -x / T + u / T`` and a double integrator."""
    t_lag, dt = 0.1, 0.02
    a_d, b_d = zero_order_hold([[-1 / t_lag]], [[1 / t_lag]], dt)
    assert a_d[0, 0] == pytest.approx(math.exp(-dt / t_lag), rel=1e-14)
    assert b_d[0, 0] == pytest.approx(1 - math.exp(-dt / t_lag), rel=1e-13)
    a_d, b_d = zero_order_hold([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]], dt)
    np.testing.assert_allclose(a_d, [[1.0, dt], [0.0, 1.0]], atol=1e-15)
    np.testing.assert_allclose(b_d, [[dt * dt / 2], [dt]], rtol=1e-13)


def test_the_air_relative_state_obeys_still_air_equations_in_a_constant_wind():
    """``d/dt (u_r, w_r, theta, q)`` in a constant wind equals the still-air model at
    ``(u_r, w_r)``; the position moves with the wind added (module docstring)."""
    preset, point = _trim("silver-fox")
    rng = np.random.default_rng(3)
    for _ in range(20):
        wind = rng.normal(0.0, 8.0, 2)
        state = point.state(-500.0, 30.0) + rng.normal(0, 1, 6) * [0, 0, 2, 1, 0.1, 0.3]
        _, _, u_r, w_r = air_data(state, wind[0], wind[1])
        relative = state.copy()
        relative[U], relative[W] = u_r, w_r
        f = np.array(longitudinal_derivatives(state, point.control(), wind[0], wind[1],
                                              preset.params))  # fmt: skip
        # d/dt of u_r = u - u_W(theta): u' - (d u_W / d theta) q, likewise w_r.
        theta, q = state[THETA], state[Q]
        du_w = -wind[0] * math.sin(theta) + wind[1] * math.cos(theta)
        dw_w = wind[0] * math.cos(theta) + wind[1] * math.sin(theta)
        observed = f.copy()
        observed[U] -= du_w * q
        observed[W] -= dw_w * q
        still = np.array(longitudinal_derivatives(relative, point.control(), 0.0, 0.0,
                                                  preset.params))  # fmt: skip
        expected = still + AIR_RELATIVE_WIND_INPUT @ wind
        np.testing.assert_allclose(observed, expected, rtol=1e-10, atol=1e-10)


def test_linearize_checks_its_arguments():
    preset, point = _trim("paper")
    with pytest.raises(ValueError, match="shapes"):
        linearize(preset.params, point.state()[:5], point.control(), DT)
    with pytest.raises(ValueError, match="dt"):
        linearize(preset.params, point.state(), point.control(), 0.0)


def test_glide_path_model_rows():
    """``e_h`` moves as ``h' + tan(gamma_ref) x'``; the airspeed and angle-of-attack rows
    are the derivatives of :func:`air_data` (central differences here); the actuator lag
    rows are ``(v - d) / T``; the drift vanishes when the trim flies the slope's angle."""
    preset, point = _trim("paper")
    tan_g = math.tan(-math.radians(preset.glide_slope_deg))
    model = glide_path_model(preset.params, point, tan_g, DT)
    lin = model.linearization
    np.testing.assert_allclose(model.a[E_H, 1:5], (lin.a[H] + tan_g * lin.a[X])[2:])
    assert model.drift_mps == pytest.approx(0.0, abs=1e-12)
    for row, index in ((model.c_airspeed, 0), (model.c_alpha, 1)):
        for j, col in ((1, U), (2, W)):
            h = 1e-6
            up, down = point.state(), point.state()
            up[col] += h
            down[col] -= h
            expected = (air_data(up, 0.0, 0.0)[index] - air_data(down, 0.0, 0.0)[index]) / (2 * h)
            assert row[j] == pytest.approx(expected, rel=1e-6)

    class Lags:
        elevator_time_constant_s = 0.028
        elevator_rate_limit_radps = 3.49
        throttle_time_constant_s = 0.1

    lagged = glide_path_model(preset.params, point, tan_g, DT, Lags())
    assert lagged.state_names[5:] == ("delta_e_act_rad", "delta_t_act")
    assert lagged.a[5, 5] == pytest.approx(-1 / 0.028) and lagged.b[5, 0] == pytest.approx(
        1 / 0.028
    )
    np.testing.assert_allclose(lagged.a[1:5, 5:], lin.b[2:])  # the aircraft sees the actuators
    assert np.all(lagged.b[:5] == 0.0)
    # A glide trimmed 1 deg shallower than the slope climbs away from it at V sin(1 deg).
    shallow = trim(preset.params, preset.reference_speed_mps, preset.glide_slope_deg + 1.0)
    drift = glide_path_model(preset.params, shallow, tan_g, DT).drift_mps
    v, g0, g1 = preset.reference_speed_mps, math.radians(-3.5), math.radians(-2.5)
    assert drift == pytest.approx(v * math.sin(g1) + math.cos(g1) * v * math.tan(-g0), rel=1e-9)


def test_stability_margins_of_a_known_loop():
    """``L(s) = K / (s (s + 1))``: crossover where ``w^2 (1 + w^2) = K^2``, phase margin
    ``90 deg - atan(w_c)``, no phase crossover (infinite gain margin); with a 0.5 s delay
    the phase crosses -180 deg and the gain margin is ``-20 log10 |L|`` there."""
    k = 2.0

    def loop(omega):
        s = 1j * np.asarray(omega)
        return k / (s * (s + 1.0))

    margins = stability_margins(loop, 100.0)
    w_c = math.sqrt((math.sqrt(1 + 4 * k * k) - 1) / 2)  # |L| = 1
    assert margins.gain_crossover_radps == pytest.approx(w_c, rel=1e-9)
    assert margins.phase_margin_deg == pytest.approx(90 - math.degrees(math.atan(w_c)), rel=1e-9)
    assert margins.gain_margin_db == math.inf
    delayed = stability_margins(lambda w: loop(w) * np.exp(-0.5j * np.asarray(w)), 100.0)
    w180 = delayed.phase_crossover_radps
    assert abs(np.angle(loop(w180) * np.exp(-0.5j * w180))) == pytest.approx(math.pi, abs=1e-9)
    assert delayed.gain_margin_db == pytest.approx(-20 * math.log10(abs(loop(w180))), rel=1e-9)


def test_frequency_response_of_a_first_order_discrete_system():
    """``H(z) = b / (z - a)`` by hand at ``z = e^{j omega dt}`` (not its conjugate: the phase
    lags, ``angle H = -atan2(sin w dt, cos w dt - a)``), and ``C (zI - A)^-1 B + D`` of a
    two-state, two-output system with a feed-through, evaluated entry by entry."""
    a, b, dt = 0.8, 0.3, 0.1
    omega = np.array([0.0, 0.5, 3.0, 20.0, 31.0])
    got = frequency_response((np.array([[a]]), np.array([[1.0]]), np.array([[b]]),
                              np.zeros((1, 1))), omega, dt)  # fmt: skip
    assert got.shape == (omega.size, 1, 1)
    for w, h in zip(omega, got[:, 0, 0], strict=True):
        z = complex(math.cos(w * dt), math.sin(w * dt))
        assert h == pytest.approx(b / (z - a), rel=1e-12)
        if 0.0 < w * dt < math.pi:
            assert h.imag < 0.0  # a low-pass lags
    am = np.array([[0.5, 0.2], [-0.1, 0.9]])
    bm = np.array([[1.0], [0.5]])
    cm = np.array([[1.0, 0.0], [0.3, -2.0]])
    dm = np.array([[0.1], [0.0]])
    got = frequency_response((am, bm, cm, dm), np.array([1.7]), dt)
    z = complex(math.cos(1.7 * dt), math.sin(1.7 * dt))
    det = (z - 0.5) * (z - 0.9) + 0.02  # det(zI - A)
    inv = np.array([[z - 0.9, 0.2], [-0.1, z - 0.5]]) / det
    np.testing.assert_allclose(got[0], cm @ inv @ bm + dm, rtol=1e-12)


def test_stability_margin_is_the_smallest_distance_to_minus_one():
    """``L = 2 e^{-j omega}``: ``|L| = 2`` everywhere, ``|1 + L|^2 = 5 + 4 cos omega``, so the
    smallest ``|1 + L|`` is 1 (at ``omega = pi``, where the phase crosses -180 deg with
    ``|L| = 2``: a gain margin of -6.02 dB) and the largest 3."""
    margins = stability_margins(lambda w: 2.0 * np.exp(-1j * np.asarray(w)), 5.0, points=20000)
    assert margins.stability_margin == pytest.approx(1.0, abs=1e-4)
    assert margins.phase_crossover_radps == pytest.approx(math.pi, rel=1e-9)
    assert margins.gain_margin_db == pytest.approx(-20 * math.log10(2.0), rel=1e-9)
    assert margins.phase_margin_deg == math.inf  # |L| never crosses 1
    # A loop far from -1 at every frequency: |1 + L| = |1 + 0.25 / (1 + j w)| >= 1.
    far = stability_margins(lambda w: 0.25 / (1.0 + 1j * np.asarray(w)), 1e3)
    assert far.stability_margin == pytest.approx(1.0, abs=1e-3)


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_flight_path_row_is_the_derivative_of_gamma(name):
    """``c_flight_path . xi`` is the first-order change of ``gamma = theta - alpha`` with
    ``alpha`` from :func:`air_data` (central differences over ``u_r, w_r, theta``), and the
    other states do not enter."""
    preset, point = _trim(name)
    tan_g = math.tan(-math.radians(preset.glide_slope_deg))
    model = glide_path_model(preset.params, point, tan_g, DT)

    def gamma(state):
        return state[THETA] - air_data(state, 0.0, 0.0)[1]

    expected = np.zeros(model.c_flight_path.size)
    for j, col in ((U_R, U), (W_R, W), (THETA_DEV, THETA)):
        h = 1e-6 * max(1.0, abs(point.state()[col]))
        up, down = point.state(), point.state()
        up[col] += h
        down[col] -= h
        expected[j] = (gamma(up) - gamma(down)) / (2 * h)
    np.testing.assert_allclose(model.c_flight_path, expected, rtol=1e-6, atol=1e-9)
    assert model.c_flight_path[THETA_DEV] == pytest.approx(1.0)
    rng = np.random.default_rng(5)
    xi = rng.normal(0, 1, model.c_flight_path.size) * 1e-4
    state = point.state()
    state[U] += xi[U_R]
    state[W] += xi[W_R]
    state[THETA] += xi[THETA_DEV]
    change = gamma(state) - gamma(point.state())
    assert model.c_flight_path @ xi == pytest.approx(change, rel=1e-3)
