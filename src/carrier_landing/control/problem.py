"""The NMPC problem of the paper's Eqs. (10)-(21), defined once for every controller.

Cost over the horizon ``t = k+1 .. k+H`` (Eq. 10, with the readings below)::

    J = sum_t  q_h e_h^2 + q_V e_V^2 + q_gamma e_gamma^2 + q_q q^2
             + r_e (delta_e - delta_e_trim)^2 + r_t (delta_t - delta_t_trim)^2
             + s_e (Delta delta_e)^2 + s_t (Delta delta_t)^2

* ``e_h = h - h_ref(x)``: height error to the deck-compensated glide slope of Eq. (7),
  ``h_ref = (x_d - x) tan(gamma_ref) + z_d`` with the predicted deck heave ``z_d`` at that
  horizon step (continued below the deck past the landing point: no flare);
* ``e_V = V_a - V_ref``: airspeed error (the reference is an airspeed by default; see
  ``docs/control.md`` for why not the ground speed);
* ``e_gamma = gamma - gamma_ref``, with ``gamma = atan2(h_dot, x_dot)`` the inertial
  flight-path angle; ``q`` (pitch rate) is damped lightly (an addition: the short period
  is fast and lightly weighted tracking would otherwise excite it).
* Eq. (10) penalises ``||u||_R``; that would pull the throttle towards zero. The control
  cost is on the deviation from trim, plus a cost on the increments.

Constraints (``g <= 0`` is feasible):

* inputs, Eq. (13): ``u_min <= u <= u_max``; increments, Eq. (14): ``|Delta u| <= tau_max``;
  these are the *hard* constraints;
* state box, Eq. (15): pitch and pitch rate limits; velocities, Eqs. (16)-(18):
  ``|u| <= u_max``, ``|w| <= w_max``; angle of attack, Eqs. (19)-(21):
  ``alpha_min <= alpha <= alpha_max`` with ``alpha`` the *air-relative* angle of attack
  (the paper's linear form ``w - u tan(alpha_max) <= 0`` is the same set in still air).
  Each state margin is divided by a scale so that the soft penalty treats them alike.

All functions are scalar NumPy code (``register_jitable``): Numba kernels and CasADi
expressions evaluate the same definitions.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba.extending import register_jitable

from carrier_landing import vecmath as vm
from carrier_landing.aircraft.model import air_data, inertial_velocity, load_factor
from carrier_landing.aircraft.state import DELTA_E, DELTA_T, THETA, H, Q, U, W, X
from carrier_landing.guidance.glide_slope import glide_slope_height
from carrier_landing.kernel_cache import njit
from carrier_landing.vecmath import INLINE_OPTIONS

NUM_STATE_MARGINS = 10
STATE_MARGIN_NAMES = (
    "u_max",
    "u_min",
    "w_max",
    "w_min",
    "alpha_max",
    "alpha_min",
    "theta_max",
    "theta_min",
    "q_max",
    "q_min",
)
INPUT_MARGIN_NAMES = (
    "delta_e_max",
    "delta_e_min",
    "delta_t_max",
    "delta_t_min",
    "delta_e_step_up",
    "delta_e_step_down",
    "delta_t_step_up",
    "delta_t_step_down",
)


class ProblemParams(NamedTuple):
    """Everything the cost and constraints need, as floats (SI units, radians)."""

    dt: float
    x_land_m: float
    tan_gamma_ref: float
    gamma_ref_rad: float
    speed_ref_mps: float
    q_height: float
    q_speed: float
    q_gamma: float
    q_pitch_rate: float
    r_delta_e: float
    r_delta_t: float
    s_delta_e: float
    s_delta_t: float
    delta_e_trim: float
    delta_t_trim: float
    delta_e_min: float
    delta_e_max: float
    delta_t_min: float
    delta_t_max: float
    delta_e_step_max: float
    delta_t_step_max: float
    u_max_mps: float
    w_max_mps: float
    alpha_min_rad: float
    alpha_max_rad: float
    theta_min_rad: float
    theta_max_rad: float
    q_max_radps: float
    # Soft load-factor limit (a cost on n_z outside the band; q_load = 0 leaves it out).
    q_load: float = 0.0
    n_z_min_g: float = -0.5
    n_z_max_g: float = 2.5


@register_jitable(**INLINE_OPTIONS)
def _tracking_from(state, airspeed, deck_heave_m, problem):
    x_dot, h_dot = inertial_velocity(state)
    gamma = vm.atan2(h_dot, x_dot)
    e_h = state[H] - glide_slope_height(state[X], deck_heave_m, problem)
    return e_h, airspeed - problem.speed_ref_mps, gamma - problem.gamma_ref_rad


@register_jitable(**INLINE_OPTIONS)
def _margins_from(state, alpha, problem):
    p = problem
    u = state[U]
    w = state[W]
    theta = state[THETA]
    q = state[Q]
    return (
        (u - p.u_max_mps) / p.u_max_mps,
        (-u - p.u_max_mps) / p.u_max_mps,
        (w - p.w_max_mps) / p.w_max_mps,
        (-w - p.w_max_mps) / p.w_max_mps,
        (alpha - p.alpha_max_rad) / 0.1,
        (p.alpha_min_rad - alpha) / 0.1,
        (theta - p.theta_max_rad) / 0.1,
        (p.theta_min_rad - theta) / 0.1,
        (q - p.q_max_radps) / p.q_max_radps,
        (-q - p.q_max_radps) / p.q_max_radps,
    )


@register_jitable(**INLINE_OPTIONS)
def stage_cost_and_margins(state, control, previous_control, deck_heave_m, wind_x, wind_h, problem):
    """Cost of one horizon step and the normalised state margins (one air-data evaluation).

    The state is the one reached with ``control``; see the module docstring for the terms.
    Margins are ordered as :data:`STATE_MARGIN_NAMES`, ``<= 0`` when feasible: velocity
    margins in units of their limit, angle margins in units of 0.1 rad, the pitch-rate
    margin in units of its limit.
    """
    p = problem
    airspeed, alpha, _, _ = air_data(state, wind_x, wind_h)
    e_h, e_v, e_g = _tracking_from(state, airspeed, deck_heave_m, p)
    de = control[DELTA_E] - p.delta_e_trim
    dt = control[DELTA_T] - p.delta_t_trim
    ie = control[DELTA_E] - previous_control[DELTA_E]
    it = control[DELTA_T] - previous_control[DELTA_T]
    q = state[Q]
    cost = (
        p.q_height * e_h * e_h
        + p.q_speed * e_v * e_v
        + p.q_gamma * e_g * e_g
        + p.q_pitch_rate * q * q
        + p.r_delta_e * de * de
        + p.r_delta_t * dt * dt
        + p.s_delta_e * ie * ie
        + p.s_delta_t * it * it
    )
    return cost, _margins_from(state, alpha, p)


@register_jitable(**INLINE_OPTIONS)
def load_penalty(state, control, wind_x, wind_h, aircraft, problem):
    """The soft load-factor limit: ``q_load (max(n_z - n_max, 0)^2 + max(n_min - n_z, 0)^2)``
    with ``n_z`` from the model's forces (:func:`~carrier_landing.aircraft.model.load_factor`);
    callers add it to the stage cost only when ``q_load > 0``."""
    n_z = load_factor(state, control, wind_x, wind_h, aircraft)
    over = np.fmax(n_z - problem.n_z_max_g, 0.0)
    under = np.fmax(problem.n_z_min_g - n_z, 0.0)
    return problem.q_load * (over * over + under * under)


@register_jitable(**INLINE_OPTIONS)
def state_margins(state, wind_x, wind_h, problem):
    """Normalised state-constraint margins (Eqs. 15-21), ``<= 0`` when feasible."""
    _, alpha, _, _ = air_data(state, wind_x, wind_h)
    return _margins_from(state, alpha, problem)


@register_jitable(**INLINE_OPTIONS)
def input_margins(control, previous_control, problem):
    """Input margins (Eqs. 13-14), ``<= 0`` when feasible, in units of the actuator range."""
    p = problem
    de = control[DELTA_E]
    dt = control[DELTA_T]
    ie = de - previous_control[DELTA_E]
    it = dt - previous_control[DELTA_T]
    return (
        de - p.delta_e_max,
        p.delta_e_min - de,
        dt - p.delta_t_max,
        p.delta_t_min - dt,
        ie - p.delta_e_step_max,
        -ie - p.delta_e_step_max,
        it - p.delta_t_step_max,
        -it - p.delta_t_step_max,
    )


@register_jitable(**INLINE_OPTIONS)
def project_control(delta_e, delta_t, previous_delta_e, previous_delta_t, problem):
    """Euclidean projection onto the box-and-increment set (paper Eq. 36).

    The feasible set of each channel is the interval
    ``[max(u_min, u_prev - tau), min(u_max, u_prev + tau)]``; the set is a box, so the
    projection of Eq. (36) is exact per-component clipping (no Newton iterations needed).
    """
    p = problem
    lo_e = max(p.delta_e_min, previous_delta_e - p.delta_e_step_max)
    hi_e = min(p.delta_e_max, previous_delta_e + p.delta_e_step_max)
    lo_t = max(p.delta_t_min, previous_delta_t - p.delta_t_step_max)
    hi_t = min(p.delta_t_max, previous_delta_t + p.delta_t_step_max)
    if lo_e > hi_e:  # previous control outside the box: nearest box point
        lo_e = hi_e = min(max(previous_delta_e, p.delta_e_min), p.delta_e_max)
    if lo_t > hi_t:
        lo_t = hi_t = min(max(previous_delta_t, p.delta_t_min), p.delta_t_max)
    return min(max(delta_e, lo_e), hi_e), min(max(delta_t, lo_t), hi_t)


# Violations below this are floating-point round-off of ``u_prev + tau`` and the like.
ROUND_OFF = 1e-12


@register_jitable(**INLINE_OPTIONS)
def control_violation(delta_e, delta_t, previous_delta_e, previous_delta_t, problem):
    """Largest violation of the hard input constraints by ``delta_e, delta_t`` after
    ``previous_delta_e, previous_delta_t`` (0 when all hold, up to :data:`ROUND_OFF`; a
    NaN margin counts as holding). The CAPF's kernel computes it for the control it returns,
    the loop inside its own compiled limits
    (:func:`carrier_landing.simulation.actuators.limit_command`);
    :data:`control_violation_compiled` is the compiled check on its own."""
    worst = 0.0
    for g in input_margins((delta_e, delta_t), (previous_delta_e, previous_delta_t), problem):
        if g > worst:
            worst = g
    return worst if worst > ROUND_OFF else 0.0


control_violation_compiled = njit(cache=True, error_model="numpy")(control_violation)


def input_violation(control: np.ndarray, previous_control: np.ndarray, problem) -> float:
    """Largest violation of the hard input constraints (0 when all hold, up to round-off):
    :func:`control_violation` of two 2-vectors."""
    return control_violation(
        float(control[DELTA_E]),
        float(control[DELTA_T]),
        float(previous_control[DELTA_E]),
        float(previous_control[DELTA_T]),
        problem,
    )


def build_problem(
    config, preset, trim_point, limits, dt: float, x_land_m: float = 0.0
) -> ProblemParams:
    """A :class:`ProblemParams` from the controller config, preset, trim and limits."""
    gamma = math.radians(preset.glide_slope_deg)
    return ProblemParams(
        dt=dt,
        x_land_m=x_land_m,
        tan_gamma_ref=math.tan(-gamma),
        gamma_ref_rad=gamma,
        speed_ref_mps=preset.reference_speed_mps,
        q_height=config.weights.height,
        q_speed=config.weights.speed,
        q_gamma=config.weights.flight_path,
        q_pitch_rate=config.weights.pitch_rate,
        r_delta_e=config.weights.delta_e,
        r_delta_t=config.weights.delta_t,
        s_delta_e=config.weights.delta_e_rate,
        s_delta_t=config.weights.delta_t_rate,
        delta_e_trim=trim_point.delta_e,
        delta_t_trim=trim_point.delta_t,
        delta_e_min=limits.delta_e_min,
        delta_e_max=limits.delta_e_max,
        delta_t_min=limits.delta_t_min,
        delta_t_max=limits.delta_t_max,
        delta_e_step_max=limits.delta_e_step_max,
        delta_t_step_max=limits.delta_t_step_max,
        u_max_mps=config.constraints.u_max_mps,
        w_max_mps=config.constraints.w_max_mps,
        alpha_min_rad=math.radians(config.constraints.alpha_min_deg),
        alpha_max_rad=math.radians(config.constraints.alpha_max_deg),
        theta_min_rad=math.radians(config.constraints.theta_min_deg),
        theta_max_rad=math.radians(config.constraints.theta_max_deg),
        q_max_radps=config.constraints.q_max_radps,
        q_load=config.weights.load_factor,
        n_z_min_g=config.constraints.n_z_min_g,
        n_z_max_g=config.constraints.n_z_max_g,
    )
