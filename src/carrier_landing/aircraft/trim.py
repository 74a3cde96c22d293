"""Trim: the steady state that flies a given airspeed and flight-path angle.

In still air and with ``q = 0``, a steady descent at airspeed ``V`` and flight-path angle
``gamma`` has ``theta = alpha + gamma``, ``u = V cos(alpha)``, ``w = V sin(alpha)``. The
three unknowns ``(alpha, delta_e, delta_t)`` solve ``u_dot = w_dot = q_dot = 0`` of
Eq. (1); the solution is polished by Newton steps until the residual is at round-off.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.optimize import root

from carrier_landing.aircraft.model import longitudinal_derivatives, thrust_n
from carrier_landing.aircraft.parameters import ActuatorLimits, AircraftParams
from carrier_landing.aircraft.state import NUM_STATES, THETA, H, U, W, X
from carrier_landing.errors import TrimError


@dataclass(frozen=True)
class TrimPoint:
    """A trimmed flight condition (SI units, radians)."""

    airspeed_mps: float
    gamma_rad: float
    alpha_rad: float
    theta_rad: float
    delta_e: float
    delta_t: float
    u_mps: float
    w_mps: float
    thrust_n: float
    residual: float

    def state(self, x_m: float = 0.0, h_m: float = 0.0) -> np.ndarray:
        """The full state vector at position ``(x_m, h_m)``."""
        s = np.zeros(NUM_STATES)
        s[X], s[H], s[U], s[W], s[THETA] = x_m, h_m, self.u_mps, self.w_mps, self.theta_rad
        return s

    def control(self) -> np.ndarray:
        return np.array([self.delta_e, self.delta_t])

    def to_dict(self) -> dict[str, float]:
        return {
            "airspeed_mps": self.airspeed_mps,
            "gamma_rad": self.gamma_rad,
            "alpha_rad": self.alpha_rad,
            "theta_rad": self.theta_rad,
            "delta_e": self.delta_e,
            "delta_t": self.delta_t,
            "u_mps": self.u_mps,
            "w_mps": self.w_mps,
            "thrust_n": self.thrust_n,
            "residual": self.residual,
        }


def _residual(z: np.ndarray, airspeed: float, gamma: float, params: AircraftParams) -> np.ndarray:
    alpha, delta_e, delta_t = z
    state = (0.0, 0.0, airspeed * math.cos(alpha), airspeed * math.sin(alpha), alpha + gamma, 0.0)
    d = longitudinal_derivatives(state, (delta_e, delta_t), 0.0, 0.0, params)
    return np.array([d[U], d[W], d[5]])


def trim(
    params: AircraftParams,
    airspeed_mps: float,
    gamma_deg: float,
    limits: ActuatorLimits | None = None,
) -> TrimPoint:
    """Solve for the trim at ``airspeed_mps`` and flight-path angle ``gamma_deg``.

    Raises:
        TrimError: if the equations have no solution, or the solution needs an elevator
            or throttle outside ``limits`` (a clear error, never a clipped wrong answer).

    A trim found is kept for this process (a frozen result of a pure function: every run
    of a campaign trims the same preset); an error is raised each time.
    """
    limits = limits or ActuatorLimits()
    # The classes of the parameters and of the two numbers, and the sign of a zero angle,
    # are part of the key: lru_cache's keys compare with ==, which takes a tuple of the
    # same values for any class, 60 for 60.0 and -0.0 for 0.0.
    sign = math.copysign(1.0, gamma_deg) if isinstance(gamma_deg, float) else 1.0
    key = (type(params), type(airspeed_mps), type(gamma_deg), params, airspeed_mps, gamma_deg,
           sign, limits)  # fmt: skip
    try:
        hash(key)
    except TypeError:  # unhashable parameters (a subclass holding arrays): solved each call
        return _solve_trim(params, airspeed_mps, gamma_deg, limits)
    return _kept_trim(*key)


@lru_cache(maxsize=128)
def _kept_trim(_p, _v, _g, params, airspeed_mps, gamma_deg, _sign, limits) -> TrimPoint:
    return _solve_trim(params, airspeed_mps, gamma_deg, limits)


def _solve_trim(params, airspeed_mps, gamma_deg, limits) -> TrimPoint:
    """:func:`trim`'s solve."""
    if not math.isfinite(airspeed_mps) or airspeed_mps <= 0.0:
        raise TrimError(f"speed must be a positive finite airspeed in m/s; got {airspeed_mps}")
    if not math.isfinite(gamma_deg) or abs(gamma_deg) >= 90.0:
        raise TrimError(f"gamma must be a finite angle in (-90, 90) deg; got {gamma_deg}")
    gamma = math.radians(gamma_deg)
    sol = root(_residual, x0=np.array([0.0, 0.0, 0.5]), args=(airspeed_mps, gamma, params))
    z = sol.x
    for _ in range(5):  # Newton polish with a finite-difference Jacobian.
        r = _residual(z, airspeed_mps, gamma, params)
        jac = np.empty((3, 3))
        for j in range(3):
            dz = np.zeros(3)
            dz[j] = 1e-7 * max(1.0, abs(z[j]))
            jac[:, j] = (_residual(z + dz, airspeed_mps, gamma, params) - r) / dz[j]
        try:
            z = z - np.linalg.solve(jac, r)
        except np.linalg.LinAlgError:
            break
    residual = float(np.max(np.abs(_residual(z, airspeed_mps, gamma, params))))
    alpha, delta_e, delta_t = (float(v) for v in z)
    if not (np.all(np.isfinite(z)) and residual < 1e-6 and abs(alpha) < 0.5):
        raise TrimError(
            f"no trim found at speed {airspeed_mps} m/s and gamma {gamma_deg} deg "
            f"(residual {residual:.3g}); try a speed or flight-path angle nearer the preset's"
        )
    problems = []
    if not limits.delta_e_min <= delta_e <= limits.delta_e_max:
        problems.append(
            f"delta_e = {delta_e:.4f} rad outside [{limits.delta_e_min}, {limits.delta_e_max}]"
        )
    if not limits.delta_t_min <= delta_t <= limits.delta_t_max:
        problems.append(
            f"delta_t = {delta_t:.4f} outside [{limits.delta_t_min}, {limits.delta_t_max}]"
        )
    if problems:
        raise TrimError(
            f"no trim within the actuator limits at speed {airspeed_mps} m/s and gamma "
            f"{gamma_deg} deg: " + "; ".join(problems)
        )
    return TrimPoint(
        airspeed_mps=float(airspeed_mps),
        gamma_rad=gamma,
        alpha_rad=alpha,
        theta_rad=alpha + gamma,
        delta_e=delta_e,
        delta_t=delta_t,
        u_mps=airspeed_mps * math.cos(alpha),
        w_mps=airspeed_mps * math.sin(alpha),
        thrust_n=float(thrust_n(airspeed_mps, delta_t, params)),
        residual=residual,
    )
