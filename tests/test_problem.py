"""The NMPC problem (paper Eqs. 7, 10-21, 36) against hand computations.

The functions of ``control/problem.py`` are ``register_jitable``: called from Python they
run as plain Python, so these tests check the very code the kernels compile. Every expected
value is computed here from the equations as ``docs/control.md`` writes them, with states
built so that each term is known (no wind: air-relative = body velocities).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize

from carrier_landing.aircraft.parameters import get_preset
from carrier_landing.aircraft.trim import trim
from carrier_landing.config import ScenarioConfig, with_overrides
from carrier_landing.control.problem import (
    INPUT_MARGIN_NAMES,
    STATE_MARGIN_NAMES,
    build_problem,
    control_violation_compiled,
    input_margins,
    input_violation,
    project_control,
    stage_cost_and_margins,
    state_margins,
)
from carrier_landing.guidance.glide_slope import glide_slope_height
from carrier_landing.kernel_cache import njit

PRESET = get_preset("paper")
WEIGHTS = {
    "height": 3.0,
    "speed": 5.0,
    "flight_path": 7.0,
    "pitch_rate": 11.0,
    "delta_e": 13.0,
    "delta_t": 17.0,
    "delta_e_rate": 19.0,
    "delta_t_rate": 23.0,
}
SCENARIO = with_overrides(
    ScenarioConfig(),
    {
        **{f"controller.weights.{k}": v for k, v in WEIGHTS.items()},
        "controller.constraints.u_max_mps": 90.0,
        "controller.constraints.w_max_mps": 12.0,
        "controller.constraints.alpha_min_deg": -8.0,
        "controller.constraints.alpha_max_deg": 11.0,
        "controller.constraints.theta_min_deg": -15.0,
        "controller.constraints.theta_max_deg": 18.0,
        "controller.constraints.q_max_radps": 0.8,
        # Different step limits per channel, so that a swap of the two cannot pass.
        "actuators.delta_e_step_max_rad": 0.25,
        "actuators.delta_t_step_max": 0.35,
    },
)
LIMITS = SCENARIO.actuators.limits()
TRIM = trim(PRESET.params, PRESET.reference_speed_mps, PRESET.glide_slope_deg, LIMITS)
X_LAND = 7.0
P = build_problem(SCENARIO.controller, PRESET, TRIM, LIMITS, 0.02, x_land_m=X_LAND)


def test_build_problem_maps_the_configuration():
    g = math.radians(-3.5)
    assert P.gamma_ref_rad == pytest.approx(g, rel=1e-15)
    assert P.tan_gamma_ref == pytest.approx(math.tan(3.5 * math.pi / 180), rel=1e-15)
    assert P.speed_ref_mps == 69.69 and P.x_land_m == X_LAND and P.dt == 0.02
    assert (P.q_height, P.q_speed, P.q_gamma, P.q_pitch_rate) == (3.0, 5.0, 7.0, 11.0)
    assert (P.r_delta_e, P.r_delta_t, P.s_delta_e, P.s_delta_t) == (13.0, 17.0, 19.0, 23.0)
    assert (P.delta_e_trim, P.delta_t_trim) == (TRIM.delta_e, TRIM.delta_t)
    assert (P.delta_e_min, P.delta_e_max) == (LIMITS.delta_e_min, LIMITS.delta_e_max)
    assert (P.delta_t_min, P.delta_t_max) == (LIMITS.delta_t_min, LIMITS.delta_t_max)
    assert (P.delta_e_step_max, P.delta_t_step_max) == (0.25, 0.35)
    assert (P.u_max_mps, P.w_max_mps, P.q_max_radps) == (90.0, 12.0, 0.8)
    np.testing.assert_allclose(
        [P.alpha_min_rad, P.alpha_max_rad, P.theta_min_rad, P.theta_max_rad],
        np.radians([-8.0, 11.0, -15.0, 18.0]),
        rtol=1e-15,
    )


def test_glide_slope_eq7():
    """``h_ref = (x_d - x) tan(3.5 deg) + z_d``: 1000 m before x_d = 7 m, deck 0.4 m up."""
    expected = (7.0 + 1000.0) * math.tan(math.radians(3.5)) + 0.4
    assert glide_slope_height(-1000.0, 0.4, P) == pytest.approx(expected, rel=1e-14)
    # Continued below the deck past the landing point (no flare).
    assert glide_slope_height(57.0, 0.0, P) == pytest.approx(-50 * math.tan(math.radians(3.5)))


def _state(x, h, u, w, theta, q):
    return np.array([x, h, u, w, theta, q], dtype=float)


def test_stage_cost_term_by_term():
    """Each term of the cost on a state where its error is known in closed form."""
    theta = 0.05
    gamma = math.radians(-3.5)
    speed = 72.0
    # Body velocities of a flight path at gamma + 0.01 rad with airspeed 72 m/s, no wind.
    path = gamma + 0.01
    u = speed * math.cos(theta - path)
    w = speed * math.sin(theta - path)
    x = -500.0
    h_ref = (X_LAND - x) * math.tan(math.radians(3.5)) + 0.3
    state = _state(x, h_ref + 0.25, u, w, theta, 0.2)
    control = (TRIM.delta_e + 0.02, TRIM.delta_t - 0.1)
    previous = (TRIM.delta_e + 0.05, TRIM.delta_t - 0.04)
    expected = (
        3.0 * 0.25**2
        + 5.0 * (72.0 - 69.69) ** 2
        + 7.0 * 0.01**2
        + 11.0 * 0.2**2
        + 13.0 * 0.02**2
        + 17.0 * 0.1**2
        + 19.0 * 0.03**2
        + 23.0 * 0.06**2
    )
    cost, _ = stage_cost_and_margins(state, control, previous, 0.3, 0.0, 0.0, P)
    assert cost == pytest.approx(expected, rel=1e-9)


def test_speed_error_is_airspeed_in_wind():
    """In a steady headwind of 10 m/s the cost's speed error is the airspeed's: an aircraft
    flying 59.69 m/s over the ground into it has zero speed error."""
    theta = 0.0
    gs = 59.69
    state = _state(-500.0, (X_LAND + 500) * math.tan(math.radians(3.5)), gs, 0.0, theta, 0.0)
    control = (TRIM.delta_e, TRIM.delta_t)
    cost, _ = stage_cost_and_margins(state, control, control, 0.0, -10.0, 0.0, P)
    # Only the flight-path error remains: level flight, gamma = 0 against -3.5 deg.
    assert cost == pytest.approx(7.0 * math.radians(3.5) ** 2, rel=1e-9)


@pytest.mark.parametrize(
    "index, value, expected",
    [
        (2, 99.0, (99.0 - 90.0) / 90.0),  # u_max, in units of the limit
        (2, -95.0, (95.0 - 90.0) / 90.0),  # u_min
        (3, 13.0, (13.0 - 12.0) / 12.0),  # w_max
        (3, -14.0, (14.0 - 12.0) / 12.0),  # w_min
        (4, 0.4, (0.4 - math.radians(18.0)) / 0.1),  # theta_max, in units of 0.1 rad
        (4, -0.3, (math.radians(-15.0) + 0.3) / 0.1),  # theta_min
        (5, 1.0, (1.0 - 0.8) / 0.8),  # q_max, in units of the limit
        (5, -1.2, (1.2 - 0.8) / 0.8),  # q_min
    ],
)
def test_state_margin_values(index, value, expected):
    state = _state(-500.0, 30.0, 60.0, 2.0, 0.0, 0.0)
    state[index] = value
    margins = dict(zip(STATE_MARGIN_NAMES, state_margins(state, 0.0, 0.0, P), strict=True))
    name = {
        (2, True): "u_max",
        (2, False): "u_min",
        (3, True): "w_max",
        (3, False): "w_min",
        (4, True): "theta_max",
        (4, False): "theta_min",
        (5, True): "q_max",
        (5, False): "q_min",
    }[(index, value > 0)]
    assert margins[name] == pytest.approx(expected, rel=1e-12)
    assert margins[name] > 0.0  # violated
    # The other velocity, pitch and rate margins hold (alpha moves with u and w).
    others = [v for k, v in margins.items() if k != name and not k.startswith("alpha")]
    assert max(others) < 0.0


@pytest.mark.parametrize("alpha_deg", [13.0, -9.5, 4.0])
def test_alpha_margins_are_air_relative(alpha_deg):
    """The alpha constraint (Eqs. 19-21) on the air-relative angle: a vertical gust of
    +3 m/s (up) raises alpha by atan(3/60) at theta = 0."""
    a = math.radians(alpha_deg)
    state = _state(-500.0, 30.0, 60.0 * math.cos(a), 60.0 * math.sin(a), 0.0, 0.0)
    m = dict(zip(STATE_MARGIN_NAMES, state_margins(state, 0.0, 0.0, P), strict=True))
    assert m["alpha_max"] == pytest.approx((a - math.radians(11.0)) / 0.1, rel=1e-12)
    assert m["alpha_min"] == pytest.approx((math.radians(-8.0) - a) / 0.1, rel=1e-12)
    # An updraft of 3 m/s: body w relative to the air grows by 3 m/s at theta = 0.
    gust = dict(zip(STATE_MARGIN_NAMES, state_margins(state, 0.0, 3.0, P), strict=True))
    alpha_gust = math.atan2(60.0 * math.sin(a) + 3.0, 60.0 * math.cos(a))
    assert gust["alpha_max"] == pytest.approx((alpha_gust - math.radians(11.0)) / 0.1)
    _, margins = stage_cost_and_margins(
        state, (0.1, 0.7), (0.1, 0.7), 0.0, 0.0, 3.0, P
    )  # the cost evaluation returns the same margins
    assert margins == state_margins(state, 0.0, 3.0, P)


def test_input_margins_values():
    p = P
    control = (p.delta_e_max + 0.01, p.delta_t_min - 0.02)
    previous = (p.delta_e_max - 0.35, p.delta_t_min + 0.4)
    m = dict(zip(INPUT_MARGIN_NAMES, input_margins(control, previous, p), strict=True))
    assert m["delta_e_max"] == pytest.approx(0.01)
    assert m["delta_e_min"] == pytest.approx(p.delta_e_min - control[0])
    assert m["delta_t_max"] == pytest.approx(control[1] - p.delta_t_max)
    assert m["delta_t_min"] == pytest.approx(0.02)
    assert m["delta_e_step_up"] == pytest.approx(0.36 - 0.25)
    assert m["delta_e_step_down"] == pytest.approx(-0.36 - 0.25)
    assert m["delta_t_step_up"] == pytest.approx(-0.42 - 0.35)
    assert m["delta_t_step_down"] == pytest.approx(0.42 - 0.35)
    assert input_violation(np.array(control), np.array(previous), p) == pytest.approx(0.11)
    inside = (p.delta_e_trim, p.delta_t_trim)
    assert input_violation(np.array(inside), np.array(inside), p) == 0.0
    # Round-off of u_prev + tau is not a violation; 1e-9 is.
    edge = np.array([inside[0] + p.delta_e_step_max + 1e-13, inside[1]])
    assert input_violation(edge, np.array(inside), p) == 0.0
    over = np.array([inside[0] + p.delta_e_step_max + 1e-9, inside[1]])
    assert input_violation(over, np.array(inside), p) == pytest.approx(1e-9, rel=1e-3)


@settings(max_examples=300, deadline=None)
@given(
    st.lists(
        st.one_of(st.floats(-2.0, 2.0), st.sampled_from([math.nan, math.inf, -math.inf])),
        min_size=4,
        max_size=4,
    )
)
def test_the_compiled_violation_is_the_largest_margin_above_round_off(values):
    """``control_violation_compiled`` (the check the loop and the CAPF's kernel compile in)
    against
    the margins' own maximum: the largest positive margin, 0 below round-off, NaN margins
    (a non-finite command) left out."""
    de, dt, pe, pt = values
    margins = [g for g in input_margins((de, dt), (pe, pt), P) if not math.isnan(g)]
    worst = max([0.0, *margins])
    expected = worst if worst > 1e-12 else 0.0
    assert control_violation_compiled(de, dt, pe, pt, P) == expected
    assert input_violation(np.array([de, dt]), np.array([pe, pt]), P) == expected


def test_a_violation_of_exactly_the_round_off_is_none():
    """At exactly ``ROUND_OFF`` (1e-12, a box top of 0 and a command of 1e-12) the
    violation is 0; one binary step above it, it is the margin."""
    p = P._replace(delta_e_max=0.0)
    assert control_violation_compiled(1e-12, p.delta_t_trim, 0.0, p.delta_t_trim, p) == 0.0
    above = np.nextafter(1e-12, 1.0)
    assert control_violation_compiled(above, p.delta_t_trim, 0.0, p.delta_t_trim, p) == above


def _projection_by_optimisation(v, prev):
    """Euclidean projection onto the box-and-increment set by a bounded minimiser."""
    p = P
    lo = [max(p.delta_e_min, prev[0] - 0.25), max(p.delta_t_min, prev[1] - 0.35)]
    hi = [min(p.delta_e_max, prev[0] + 0.25), min(p.delta_t_max, prev[1] + 0.35)]
    res = minimize(
        lambda u: float(np.sum((u - v) ** 2)),
        np.clip(np.array(prev, dtype=float), lo, hi),
        bounds=list(zip(lo, hi, strict=True)),
        method="L-BFGS-B",
        options={"ftol": 1e-15, "gtol": 1e-12},
    )
    return res.x


@given(
    ve=st.floats(-3, 3),
    vt=st.floats(-2, 3),
    pe=st.floats(-1, 1),
    pt=st.floats(0, 1),
)
@settings(max_examples=200, deadline=None)
def test_projection_eq36_is_the_nearest_feasible_point(ve, vt, pe, pt):
    got = np.array(project_control(ve, vt, pe, pt, P))
    expected = _projection_by_optimisation(np.array([ve, vt]), (pe, pt))
    np.testing.assert_allclose(got, expected, atol=1e-7)
    m = input_margins(tuple(got), (pe, pt), P)
    assert max(m) <= 1e-12


def test_projection_from_outside_the_box_goes_to_the_nearest_box_point():
    """A previous control outside the box (possible after a fault) leaves the increment set
    and the box disjoint; the projection then returns the box point nearest the previous
    control, per channel."""
    p = P
    prev = (p.delta_e_max + 0.5, p.delta_t_min - 0.4)
    got = project_control(0.0, 0.5, prev[0], prev[1], p)
    assert got == (p.delta_e_max, p.delta_t_min)
    # The other side of each box: below the elevator box, above the throttle box.
    prev = (p.delta_e_min - 0.5, p.delta_t_max + 0.4)
    got = project_control(0.0, 0.5, prev[0], prev[1], p)
    assert got == (p.delta_e_min, p.delta_t_max)


@njit(cache=True)
def _problem_in_a_kernel(state, control, previous, deck, wind_x, wind_h, problem):
    cost, margins = stage_cost_and_margins(state, control, previous, deck, wind_x, wind_h, problem)
    return (
        cost,
        margins,
        state_margins(state, wind_x, wind_h, problem),
        input_margins(control, previous, problem),
        project_control(control[0] + 0.5, control[1] - 0.5, previous[0], previous[1], problem),
        glide_slope_height(state[0], deck, problem),
    )


def test_the_problem_compiles_inside_kernels():
    """The definitions are shared with the Numba kernels: compiled they give what they give
    in Python (parity of one code, checked because a kernel could not inline them else)."""
    state = (-500.0, 33.0, 70.0, 3.0, 0.05, 0.1)
    control, previous = (0.12, 0.65), (0.1, 0.7)
    args = (state, control, previous, 0.3, -8.0, 0.5, P)
    compiled = _problem_in_a_kernel(*args)
    python = _problem_in_a_kernel.py_func(*args)
    for a, b in zip(compiled, python, strict=True):
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-13)


def test_margin_counts_match_the_margins():
    from carrier_landing.control.problem import NUM_STATE_MARGINS

    state = (-500.0, 33.0, 70.0, 3.0, 0.05, 0.1)
    assert NUM_STATE_MARGINS == len(STATE_MARGIN_NAMES) == len(state_margins(state, 0, 0, P))
    assert len(INPUT_MARGIN_NAMES) == len(input_margins((0.1, 0.7), (0.1, 0.7), P))
