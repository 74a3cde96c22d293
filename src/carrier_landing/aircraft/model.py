"""The longitudinal UAV model, paper Eq. (1), written once.

This module holds the only copy of the equations of motion. The functions are plain
scalar code decorated with :func:`numba.extending.register_jitable`: called from Python
they run as ordinary Python on NumPy (so CasADi can evaluate them on ``SX`` symbols, see
:func:`carrier_landing.control` baselines and ``tests/test_model_parity.py``), and called
from an ``@njit`` kernel Numba compiles them inline. The transcendental functions come
from :mod:`carrier_landing.vecmath`: NumPy's in Python, branch-free polynomials of stated
accuracy in a kernel, so that loops over particles vectorise.

Equations (Beard & McLain 2012, Ch. 4-5, reduced to the longitudinal plane; the paper's
Eq. 1 is this model):

.. math::

    \\dot x &= u\\cos\\theta + w\\sin\\theta, \\qquad
    \\dot h = u\\sin\\theta - w\\cos\\theta \\\\
    \\dot u &= -q w - g\\sin\\theta + \\frac{\\rho V_a^2 S}{2m}\\Big[C_X(\\alpha)
        + C_{X_q}(\\alpha)\\frac{c q}{2V_a} + C_{X_{\\delta_e}}(\\alpha)\\delta_e\\Big]
        + \\frac{\\rho S_{prop} C_{prop}}{2m}\\big[(k_{motor}\\delta_t)^2 - V_a^2\\big] \\\\
    \\dot w &= q u + g\\cos\\theta + \\frac{\\rho V_a^2 S}{2m}\\Big[C_Z(\\alpha)
        + C_{Z_q}(\\alpha)\\frac{c q}{2V_a} + C_{Z_{\\delta_e}}(\\alpha)\\delta_e\\Big] \\\\
    \\dot\\theta &= q, \\qquad
    \\dot q = \\frac{\\rho V_a^2 S c}{2 J_y}\\Big[C_{m_0} + C_{m_\\alpha}\\alpha
        + C_{m_q}\\frac{c q}{2V_a} + C_{m_{\\delta_e}}\\delta_e\\Big]

Wind enters only through the air-relative velocity: the inertial wind ``(W_x, W_h)``
(``W_x`` along +x towards the ship, ``W_h`` up) is rotated into body axes and subtracted
from the body velocities before the airspeed ``V_a`` and the angle of attack ``alpha``
are formed. The paper writes ``alpha = arctan(w/u)`` (no wind); with that reading a wind
could never act on the aircraft, so the air-relative form is used (``docs/models.md``).
"""

from __future__ import annotations

import numpy as np
from numba.extending import register_jitable

from carrier_landing import vecmath as vm
from carrier_landing.aircraft.state import DELTA_E, DELTA_T, THETA, Q, U, W

# Added under the square root of the airspeed so that V_a never vanishes (keeps the
# c q / (2 V_a) terms finite at zero airspeed); 1e-12 m^2/s^2 changes nothing in flight.
_AIRSPEED_FLOOR_SQ = 1e-12


@register_jitable(inline="always")
def body_to_inertial(u, w, cos_theta, sin_theta):
    """Inertial velocity ``(x_dot, h_dot)`` from the body velocities (Eq. 1, first two rows):
    ``x_dot = u cos(theta) + w sin(theta)``, ``h_dot = u sin(theta) - w cos(theta)``."""
    return u * cos_theta + w * sin_theta, u * sin_theta - w * cos_theta


@register_jitable(inline="always")
def inertial_velocity(state):
    """``(x_dot, h_dot)`` of a state (the kinematics of Eq. 1, written once)."""
    theta = state[THETA]
    return body_to_inertial(state[U], state[W], vm.cos(theta), vm.sin(theta))


@register_jitable(inline="always")
def air_data(state, wind_x, wind_h):
    """Airspeed, angle of attack and body-axis air-relative velocities.

    Args:
        state: indexable state in the order of :mod:`carrier_landing.aircraft.state`.
        wind_x: inertial wind along +x (towards the ship), m/s. A headwind is negative.
        wind_h: inertial wind along +h (up), m/s.

    Returns:
        ``(airspeed_mps, alpha_rad, u_rel_mps, w_rel_mps)``.
    """
    theta = state[THETA]
    cos_t = vm.cos(theta)
    sin_t = vm.sin(theta)
    # Wind in body axes (x forward, z towards the belly).
    u_wind = wind_x * cos_t + wind_h * sin_t
    w_wind = wind_x * sin_t - wind_h * cos_t
    u_rel = state[U] - u_wind
    w_rel = state[W] - w_wind
    airspeed = np.sqrt(u_rel * u_rel + w_rel * w_rel + _AIRSPEED_FLOOR_SQ)
    alpha = vm.atan2(w_rel, u_rel)
    return airspeed, alpha, u_rel, w_rel


# The stall blend's exponent is kept at or below this: e^300 squared stays finite, and
# there the blend is 1 to the last bit either way.
_STALL_EXPONENT_MAX = 300.0


@register_jitable(inline="always")
def stall_blend(alpha, params):
    """Beard & McLain's blending function sigma(alpha) between linear and flat-plate lift.

    Beard & McLain write ``(1 + e^{-M(a-a0)} + e^{M(a+a0)}) / ((1 + e^{-M(a-a0)})(1 +
    e^{M(a+a0)}))``. With ``e1, e2`` its two exponentials, ``(1 + e1)(1 + e2) - e1 e2 = 1 +
    e1 + e2``, so it equals ``1 - 1 / ((1 + A)(1 + B))`` with ``A = 1/e1 = e^{M(a-a0)}`` and
    ``B = 1/e2 = e^{-M(a+a0)}``. Their product ``A B = C = e^{-2 M a0}`` does not depend on
    alpha, and the function is even (alpha -> -alpha swaps A and B). With ``E = A`` for
    ``alpha >= 0`` and ``E = B`` below, ``E = e^{M(|a| - a0)}``, ``(1 + A)(1 + B) = (1 +
    E)(E + C) / E`` and

        sigma = 1 - E / ((1 + E)(E + C)),

    the form used here: one exponential of alpha (``C`` is a constant of the parameters)
    and one division. The form before it took two exponentials (in the CAPF's SIMD passes
    each exponential and division counts, ``docs/performance.md``). Every term is
    positive, so nothing cancels but the final ``1 -``, as in the original; near
    ``|alpha| = a0`` the exponent is small, so ``E`` is as accurate there as the original's
    ``B`` (using ``A`` on both sides would put the rounding of ``2 M a0`` into it: 2.2e-15
    off at M = 50, ten times this form's error). The exponent is kept at or below 300
    (``E`` finite, ``sigma = 1`` to the last bit beyond it, the flat plate); ``C`` must not
    underflow, which holds for ``M a0 < 354`` (Table 2's airframe: 23.5).
    """
    m = params.stall_sharpness
    a0 = params.stall_alpha_rad
    e = vm.exp(np.minimum(m * (abs(alpha) - a0), _STALL_EXPONENT_MAX))
    product = vm.exp(-2.0 * m * a0)
    return 1.0 - e / ((1.0 + e) * (e + product))


@register_jitable(inline="always")
def lift_drag_coefficients(alpha, sin_a, cos_a, params):
    """Lift and drag coefficients C_L(alpha), C_D(alpha) (Beard & McLain Eqs. 4.9-4.11).

    ``sin_a`` and ``cos_a`` are ``sin(alpha)`` and ``cos(alpha)``, passed in because the
    model already has them from the air-relative velocity.
    """
    sigma = stall_blend(alpha, params)
    linear_cl = params.cl0 + params.cl_alpha * alpha
    flat_plate = 2.0 * np.sign(alpha) * sin_a * sin_a * cos_a
    cl = (1.0 - sigma) * linear_cl + sigma * flat_plate
    aspect_ratio = params.span_m * params.span_m / params.wing_area_m2
    cd = params.cd_p + linear_cl * linear_cl / (np.pi * params.oswald_efficiency * aspect_ratio)
    return cl, cd


@register_jitable(inline="always")
def _aerodynamics(state, wind_x, wind_h, q, delta_t, p):
    """The aerodynamic and propulsive terms of Eq. (1) shared by the derivatives and the
    load factor (one copy of the force model)."""
    airspeed, alpha, u_rel, w_rel = air_data(state, wind_x, wind_h)
    # alpha = atan2(w_rel, u_rel), so its cosine and sine are the velocity ratios (one
    # division for the three quotients by V_a: divisions are the slowest SIMD operation).
    inv_airspeed = 1.0 / airspeed
    cos_a = u_rel * inv_airspeed
    sin_a = w_rel * inv_airspeed
    cl, cd = lift_drag_coefficients(alpha, sin_a, cos_a, p)
    # Body-axis force coefficients (Beard & McLain Eq. 4.25).
    cx = -cd * cos_a + cl * sin_a
    cx_q = -p.cd_q * cos_a + p.cl_q * sin_a
    cx_de = -p.cd_de * cos_a + p.cl_de * sin_a
    cz = -cd * sin_a - cl * cos_a
    cz_q = -p.cd_q * sin_a - p.cl_q * cos_a
    cz_de = -p.cd_de * sin_a - p.cl_de * cos_a

    rate_term = 0.5 * p.chord_m * q * inv_airspeed
    force_scale = 0.5 * p.air_density_kgpm3 * airspeed * airspeed * p.wing_area_m2 / p.mass_kg
    prop_scale = 0.5 * p.air_density_kgpm3 * p.prop_area_m2 * p.prop_coefficient / p.mass_kg
    motor_speed = p.motor_constant_mps * delta_t
    moment_scale = (
        0.5 * p.air_density_kgpm3 * airspeed * airspeed * p.wing_area_m2 * p.chord_m
    ) / p.inertia_yy_kgm2
    return (alpha, airspeed, rate_term, force_scale, prop_scale, motor_speed, moment_scale,
            cx, cx_q, cx_de, cz, cz_q, cz_de)  # fmt: skip


@register_jitable(inline="always")
def load_factor(state, control, wind_x, wind_h, params):
    """Normal load factor ``n_z`` in g (1 in level flight, positive pulling up): the
    aerodynamic body-z specific force of Eq. (1) over ``-g`` (the thrust acts along body x).

    It is what an accelerometer at the centre of gravity reads along the body's -z axis.
    """
    (_, _, rate_term, force_scale, _, _, _, _, _, _, cz, cz_q, cz_de) = _aerodynamics(
        state, wind_x, wind_h, state[Q], control[DELTA_T], params
    )
    a_z = force_scale * (cz + cz_q * rate_term + cz_de * control[DELTA_E])
    return -a_z / params.gravity_mps2


@register_jitable(inline="always")
def longitudinal_derivatives(state, control, wind_x, wind_h, params):
    """Time derivative of the state, paper Eq. (1) with air-relative aerodynamics.

    Args:
        state: ``[x, h, u, w, theta, q]`` (array, tuple or CasADi vector).
        control: ``[delta_e, delta_t]``.
        wind_x: inertial wind along +x (towards the ship), m/s.
        wind_h: inertial wind along +h (up), m/s.
        params: :class:`~carrier_landing.aircraft.parameters.AircraftParams`.

    Returns:
        Tuple ``(x_dot, h_dot, u_dot, w_dot, theta_dot, q_dot)``.
    """
    u = state[U]
    w = state[W]
    theta = state[THETA]
    q = state[Q]
    delta_e = control[DELTA_E]
    delta_t = control[DELTA_T]
    p = params
    aero = _aerodynamics(state, wind_x, wind_h, q, delta_t, p)
    alpha, airspeed, rate_term, force_scale, prop_scale, motor_speed, moment_scale = aero[:7]
    cx, cx_q, cx_de, cz, cz_q, cz_de = aero[7:]

    cos_t = vm.cos(theta)
    sin_t = vm.sin(theta)
    x_dot, h_dot = body_to_inertial(u, w, cos_t, sin_t)
    u_dot = (
        -q * w
        - p.gravity_mps2 * sin_t
        + force_scale * (cx + cx_q * rate_term + cx_de * delta_e)
        + prop_scale * (motor_speed * motor_speed - airspeed * airspeed)
    )
    w_dot = q * u + p.gravity_mps2 * cos_t + force_scale * (cz + cz_q * rate_term + cz_de * delta_e)
    theta_dot = q
    q_dot = moment_scale * (p.cm0 + p.cm_alpha * alpha + p.cm_q * rate_term + p.cm_de * delta_e)
    return x_dot, h_dot, u_dot, w_dot, theta_dot, q_dot


@register_jitable(inline="always")
def thrust_n(airspeed, delta_t, params):
    """Thrust of the simplified propulsion model, N (may be negative at low throttle)."""
    k = params.motor_constant_mps * delta_t
    return (
        0.5
        * params.air_density_kgpm3
        * params.prop_area_m2
        * params.prop_coefficient
        * (k * k - airspeed * airspeed)
    )
