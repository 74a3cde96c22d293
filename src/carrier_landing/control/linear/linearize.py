"""The linearisation of the one model at trim, continuous and discrete, for the linear baselines.

Jacobians of :func:`~carrier_landing.aircraft.model.longitudinal_derivatives` (the only copy
of Eq. 1) by central differences::

    d(delta x)/dt = A delta x + B delta u + E delta W,
    A = df/dx,  B = df/du,  E = df/dW   at (x*, u*, W*),

with ``x = [x, h, u, w, theta, q]``, ``u = [delta_e, delta_t]`` and the inertial wind
``W = [W_x, W_h]``. The step of coordinate ``i`` is ``1e-5 max(1, |x_i|)``; the truncation
error of the central difference is ``O(step^2)`` (about 1e-9 relative here) and the round-off
``O(eps / step)`` (about 1e-11); ``tests/test_linearize.py`` checks the result against
CasADi's exact derivatives of the same function.

The discrete model holds the control (and the wind) over a period ``dt`` (zero-order hold)::

    delta x_{k+1} = A_d delta x_k + B_d delta u_k + E_d delta W_k,
    [A_d  B_d  E_d] = first block row of expm([[A, B, E], [0, 0, 0]] dt).

**Air-relative velocities.** In a constant wind the air-relative body velocities
``u_r = u - u_W(theta)``, ``w_r = w - w_W(theta)`` (:func:`~carrier_landing.aircraft.model.
air_data`) obey the still-air equations exactly: the ``-q w`` term and the rotation of the
wind's body components with ``theta`` cancel, and the aerodynamics see only ``u_r, w_r``.
The position then moves with the air mass plus the wind, ``(x_dot, h_dot) = kin(u_r, w_r,
theta) + (W_x, W_h)``. So for a controller whose state holds ``u_r, w_r`` (what the linear
baselines do, from the sensed wind), the still-air ``A, B`` apply unchanged and the wind
enters only the two kinematic rows, with the identity (:data:`AIR_RELATIVE_WIND_INPUT`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from scipy.linalg import expm
from scipy.optimize import brentq

from carrier_landing.aircraft.model import inertial_velocity, longitudinal_derivatives
from carrier_landing.aircraft.state import NUM_CONTROLS, NUM_STATES, H, X

RELATIVE_STEP = 1e-5

# How the wind enters the air-relative state (see the module docstring): the kinematic rows.
AIR_RELATIVE_WIND_INPUT = np.zeros((NUM_STATES, 2))
AIR_RELATIVE_WIND_INPUT[X, 0] = 1.0
AIR_RELATIVE_WIND_INPUT[H, 1] = 1.0
AIR_RELATIVE_WIND_INPUT.flags.writeable = False


class Linearization(NamedTuple):
    """The model linearised at ``(state, control, wind)``, continuous and discrete.

    Attributes:
        state, control, wind: the operating point (``wind = (W_x, W_h)``).
        a, b, e: continuous Jacobians ``df/dx`` (6 x 6), ``df/du`` (6 x 2), ``df/dW`` (6 x 2).
        dt: the hold period of the discrete model, s.
        a_d, b_d, e_d: the zero-order-hold discretisation over ``dt``.
    """

    state: np.ndarray
    control: np.ndarray
    wind: np.ndarray
    a: np.ndarray
    b: np.ndarray
    e: np.ndarray
    dt: float
    a_d: np.ndarray
    b_d: np.ndarray
    e_d: np.ndarray


def _derivative(params, state, control, wind) -> np.ndarray:
    return np.array(longitudinal_derivatives(state, control, wind[0], wind[1], params))


def _central(fn, point: np.ndarray) -> np.ndarray:
    """Columns ``(fn(p + h e_i) - fn(p - h e_i)) / 2h`` of the Jacobian of ``fn`` at ``point``."""
    point = np.asarray(point, dtype=float)
    columns = []
    for i in range(point.size):
        h = RELATIVE_STEP * max(1.0, abs(point[i]))
        step = np.zeros(point.size)
        step[i] = h
        columns.append((fn(point + step) - fn(point - step)) / (2.0 * h))
    return np.column_stack(columns)


def jacobians(params, state, control, wind=(0.0, 0.0)) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(A, B, E)``: the Jacobians of Eq. (1) in the state, the control and the wind.

    Args:
        params: :class:`~carrier_landing.aircraft.parameters.AircraftParams`.
        state: ``[x, h, u, w, theta, q]``; control: ``[delta_e, delta_t]``;
        wind: ``(W_x, W_h)`` inertial, m/s.
    """
    state = np.asarray(state, dtype=float)
    control = np.asarray(control, dtype=float)
    wind = np.asarray(wind, dtype=float)
    a = _central(lambda s: _derivative(params, s, control, wind), state)
    b = _central(lambda c: _derivative(params, state, c, wind), control)
    e = _central(lambda w: _derivative(params, state, control, w), wind)
    return a, b, e


def zero_order_hold(a: np.ndarray, b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """``(A_d, B_d)`` of ``x' = A x + B u`` with ``u`` held over ``dt``:
    ``A_d = e^{A dt}``, ``B_d = int_0^dt e^{A s} ds B`` (one matrix exponential)."""
    a = np.atleast_2d(np.asarray(a, dtype=float))
    b = np.asarray(b, dtype=float).reshape(a.shape[0], -1)
    n, m = b.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n] = a
    block[:n, n:] = b
    phi = expm(block * dt)
    return phi[:n, :n], phi[:n, n:]


def linearize(params, state, control, dt: float, wind=(0.0, 0.0)) -> Linearization:
    """The continuous Jacobians at ``(state, control, wind)`` and their ZOH discretisation."""
    state = np.array(state, dtype=float)
    control = np.array(control, dtype=float)
    wind = np.array(wind, dtype=float)
    if state.shape != (NUM_STATES,) or control.shape != (NUM_CONTROLS,) or wind.shape != (2,):
        raise ValueError(
            f"state, control and wind must have shapes (6,), (2,), (2,); got {state.shape}, "
            f"{control.shape}, {wind.shape}"
        )
    if not dt > 0.0:
        raise ValueError(f"dt must be > 0; got {dt}")
    a, b, e = jacobians(params, state, control, wind)
    a_d, be_d = zero_order_hold(a, np.hstack([b, e]), dt)
    return Linearization(state, control, wind, a, b, e, float(dt), a_d, be_d[:, :2], be_d[:, 2:])


def linearize_at_trim(params, trim_point, dt: float) -> Linearization:
    """:func:`linearize` at a :class:`~carrier_landing.aircraft.trim.TrimPoint` in still air
    (position 0; no derivative depends on ``x`` or ``h``)."""
    return linearize(params, trim_point.state(), trim_point.control(), dt)


# States of the glide-path model (:func:`glide_path_model`), before the actuator states.
E_H, U_R, W_R, THETA_DEV, Q_DEV = range(5)
GLIDE_PATH_STATES = ("e_h_m", "u_r_mps", "w_r_mps", "theta_rad", "q_radps")


class GlidePathModel(NamedTuple):
    """The aircraft about trim in the coordinates the linear baselines feed back.

    State (deviations from trim): ``e_h`` (height above the deck-compensated glide slope of
    Eq. 7), the air-relative ``u_r, w_r``, ``theta``, ``q``, then one state per actuator
    with a lag (the deflection or throttle the actuator has reached), in the order of
    ``state_names``. Input: the commanded ``delta_e, delta_t`` minus trim. Disturbance
    ``d`` (m/s) adds to ``de_h/dt``::

        de_h/dt = h_dot + tan(gamma_ref) x_dot - z_d_dot
                = c_rate . state + drift + (W_h + tan(gamma_ref) W_x) - z_d_dot,

    so ``d = drift + W_h + tan(gamma_ref) W_x - z_d_dot`` with ``drift`` the rate at which
    the trimmed aircraft leaves the slope in still air (0 when the trim flies the slope's
    own angle; the ``trim-on-slope`` trim flies a shallower air path in a headwind and
    lands on the slope only with the wind).

    Attributes:
        state_names: the state's names.
        a, b, g: continuous ``x' = A x + B v + G d``.
        dt: hold period; a_d, b_d, g_d: the zero-order-hold discretisation.
        c_rate: ``de_h/dt`` less the disturbance, as a row over the state.
        c_airspeed: the airspeed deviation (m/s), a row over the state.
        c_alpha: the angle-of-attack deviation (rad), a row over the state.
        c_flight_path: the air-relative flight-path-angle deviation (rad), a row.
        drift_mps: ``h_dot + tan(gamma_ref) x_dot`` at trim in still air.
        linearization: the model's Jacobians at the trim (:class:`Linearization`).
    """

    state_names: tuple[str, ...]
    a: np.ndarray
    b: np.ndarray
    g: np.ndarray
    dt: float
    a_d: np.ndarray
    b_d: np.ndarray
    g_d: np.ndarray
    c_rate: np.ndarray
    c_airspeed: np.ndarray
    c_alpha: np.ndarray
    c_flight_path: np.ndarray
    drift_mps: float
    linearization: Linearization


def glide_path_model(
    params, trim_point, tan_gamma_ref: float, dt: float, actuators=None
) -> GlidePathModel:
    """The glide-path model of :class:`GlidePathModel` at ``trim_point``.

    Args:
        params: the controller's aircraft model.
        trim_point: :class:`~carrier_landing.aircraft.trim.TrimPoint`.
        tan_gamma_ref: ``tan(-gamma_ref)`` of the glide slope (positive descending).
        dt: control period.
        actuators: ``ActuatorDynamics`` (``ControllerSetup.actuators``) or ``None``: a
            channel with a time constant ``T > 0`` gets a state ``d' = (v - d) / T`` (the
            elevator's rate limit is not linear and is left out).
    """
    lin = linearize_at_trim(params, trim_point, dt)
    cols = [2, 3, 4, 5]  # u, w, theta, q: x and h drive nothing
    rate = lin.a[H] + tan_gamma_ref * lin.a[X]
    n_air = 5
    a_air = np.zeros((n_air, n_air))
    a_air[E_H, 1:] = rate[cols]
    a_air[1:, 1:] = lin.a[np.ix_(cols, cols)]
    b_air = np.zeros((n_air, NUM_CONTROLS))
    b_air[1:] = lin.b[cols]
    names = list(GLIDE_PATH_STATES)
    lags = (0.0, 0.0)
    if actuators is not None:
        lags = (actuators.elevator_time_constant_s, actuators.throttle_time_constant_s)
    lagged = [j for j in range(NUM_CONTROLS) if lags[j] > 0.0]
    n = n_air + len(lagged)
    a = np.zeros((n, n))
    a[:n_air, :n_air] = a_air
    b = np.zeros((n, NUM_CONTROLS))
    for j in range(NUM_CONTROLS):
        if j in lagged:
            s = n_air + lagged.index(j)
            a[:n_air, s] = b_air[:, j]
            a[s, s] = -1.0 / lags[j]
            b[s, j] = 1.0 / lags[j]
            names.append(("delta_e_act_rad", "delta_t_act")[j])
        else:
            b[:n_air, j] = b_air[:, j]
    g = np.zeros((n, 1))
    g[E_H, 0] = 1.0
    a_d, bg_d = zero_order_hold(a, np.hstack([b, g]), dt)

    u0, w0 = trim_point.u_mps, trim_point.w_mps
    v0 = math.hypot(u0, w0)
    c_airspeed = np.zeros(n)
    c_airspeed[U_R], c_airspeed[W_R] = u0 / v0, w0 / v0
    c_alpha = np.zeros(n)
    c_alpha[U_R], c_alpha[W_R] = -w0 / v0**2, u0 / v0**2
    c_flight_path = -c_alpha  # gamma = theta - alpha
    c_flight_path[THETA_DEV] = 1.0
    c_rate = a[E_H].copy()
    x_dot, h_dot = inertial_velocity(trim_point.state())
    return GlidePathModel(
        tuple(names), a, b, g, float(dt), a_d, bg_d[:, :NUM_CONTROLS], bg_d[:, NUM_CONTROLS:],
        c_rate, c_airspeed, c_alpha, c_flight_path, float(h_dot + tan_gamma_ref * x_dot), lin,
    )  # fmt: skip


# Linear analysis shared by the linear baselines.


class LoopMargins(NamedTuple):
    """Stability margins of the loop broken at ``loop`` with the others closed.

    ``gain_margin_db``: ``-20 log10 |L|`` at the phase crossover nearest 0 dB (negative: a
    gain-reduction margin), ``inf`` when the phase never crosses -180 deg; ``phase_margin_deg``:
    ``180 + angle L`` at the gain crossover with the smallest ``|PM|``;
    ``stability_margin``: the smallest ``|1 + L|`` (the inverse of the peak sensitivity);
    every crossing's margin listed too.
    """

    loop: str
    gain_margin_db: float
    phase_crossover_radps: float
    phase_margin_deg: float
    gain_crossover_radps: float
    stability_margin: float
    gain_margins_db: tuple[float, ...]
    phase_margins_deg: tuple[float, ...]


def margins_report(margins) -> dict[str, float]:
    """``{loop}_gain_margin_db``, ``_phase_crossover_radps``, ``_phase_margin_deg``,
    ``_gain_crossover_radps``, ``_stability_margin`` of each :class:`LoopMargins`."""
    fields = ("gain_margin_db", "phase_crossover_radps", "phase_margin_deg",
              "gain_crossover_radps", "stability_margin")  # fmt: skip
    return {f"{m.loop}_{f}": float(getattr(m, f)) for m in margins for f in fields}


def frequency_response(system, omega_radps, dt: float) -> np.ndarray:
    """``C (zI - A)^-1 B + D`` at ``z = exp(j omega dt)``, shape ``(len(omega), outputs,
    inputs)``."""
    a, b, c, d = system
    z = np.exp(1j * np.atleast_1d(omega_radps) * dt)
    eye = np.eye(a.shape[0])
    x = np.linalg.solve(z[:, None, None] * eye - a, np.broadcast_to(b, (z.size, *b.shape)))
    return c @ x + d


def stability_margins(loop_fn, omega_max: float, omega_min: float = 1e-3,
                      points: int = 4000, loop: str = "") -> LoopMargins:  # fmt: skip
    """Gain and phase margins of ``L = loop_fn(omega)`` on ``[omega_min, omega_max]``:
    crossings found on a log grid, then refined by Brent's method on ``loop_fn`` itself;
    the smallest ``|1 + L|`` on the grid."""
    grid = np.geomspace(omega_min, omega_max, points)
    response = loop_fn(grid)

    def at(w: float) -> complex:
        return complex(loop_fn(np.array([w]))[0])

    def crossings(fn, values) -> list[float]:
        idx = np.nonzero(np.diff(np.sign(values)))[0]
        return [brentq(fn, grid[i], grid[i + 1]) for i in idx]

    gain_w = crossings(lambda w: abs(at(w)) - 1.0, np.abs(response) - 1.0)
    phase_w = [w for w in crossings(lambda w: at(w).imag, response.imag) if at(w).real < 0]
    pms = [float(np.degrees(np.angle(at(w))) % 360.0 - 180.0) for w in gain_w]
    gms = [float(-20.0 * np.log10(abs(at(w)))) for w in phase_w]
    i_gm = int(np.argmin(np.abs(gms))) if gms else -1
    i_pm = int(np.argmin(np.abs(pms))) if pms else -1
    return LoopMargins(
        loop,
        gms[i_gm] if gms else math.inf,
        phase_w[i_gm] if gms else math.nan,
        pms[i_pm] if pms else math.inf,
        gain_w[i_pm] if pms else math.nan,
        float(np.min(np.abs(1.0 + response))),
        tuple(gms),
        tuple(pms),
    )
