"""The actuators between the controller's command and the plant.

Hard limits on the command. Each control period the command is limited to the increment
the actuator can make in one period (Eq. 14) and saturated at the travel limits (Eq. 13):
the box-and-increment set of :func:`~carrier_landing.control.problem.project_control`
(the same projection the improved CAPF applies to its particles, Eq. 36), relative to the
previous limited command. A non-finite command channel holds its last value
(:func:`saturate`; the loop calls it compiled, with the hard-violation check, as
:func:`limit_command`).

Dynamics after the limits (``[actuators] elevator``, ``throttle``; :class:`ActuatorDynamics`):

* ``ideal`` (the ``paper`` default): the limited command is the deflection/throttle, held
  over the period.
* elevator ``servo``: a first-order lag with a rate limit,
  ``delta_e' = sat((delta_e_cmd - delta_e) / T, -R, R)``, the model identified for the
  servos of a 12.14 kg VTOL fixed-wing UAV with a 15 in pusher propeller: ``T = 0.028 s``,
  ``R = 3.4907 rad/s`` (200 deg/s) (repository ``bernhardpg/vtol-system-identification``,
  ``final_dynamic_model/parameters/static_parameters.m`` and
  ``models/control_surfaces_model.m``). The paper's 0.3 rad per 0.02 s step is 15 rad/s.
* throttle ``lag``: a first-order lag ``delta_t' = (delta_t_cmd - delta_t) / T_e`` of the
  engine/propeller thrust. Default ``T_e = 0.1 s``, the middle of the 0.05-0.2 s assumed
  for a ~9 kg fixed-wing with a 13-16 in propeller in ``shared/reference/realism.md``
  section 1 (a lead, not a measurement; the PX4/rotors_simulator motor plugin's
  0.0125 s up / 0.025 s down are for small multirotor propellers).

Integration: the actuator states evolve inside the control period. Over each RK4 substep
``h = dt / substeps`` the command is constant, so the actuator ODE is solved *exactly*
(closed form: a rate-limited ramp until ``|e| = T R``, then the exponential) by
:func:`advance_lag`, which also gives the exact mean deflection over the substep; the
plant's RK4 substep holds that mean (:func:`actuator_substeps`). The trajectory logs the
mean actual deflection/throttle over the period (for ``ideal``, the held value).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba.extending import register_jitable

from carrier_landing.control.problem import control_violation, project_control
from carrier_landing.kernel_cache import njit


class ActuatorDynamics(NamedTuple):
    """Actuator dynamics after the hard limits (module docstring); handed to controllers as
    ``ControllerSetup.actuators``.

    Attributes:
        elevator_time_constant_s: servo lag ``T`` (0: ideal elevator).
        elevator_rate_limit_radps: servo rate limit ``R`` (``inf``: none).
        throttle_time_constant_s: engine/propeller lag ``T_e`` (0: ideal throttle).
    """

    elevator_time_constant_s: float = 0.0
    elevator_rate_limit_radps: float = math.inf
    throttle_time_constant_s: float = 0.0

    @property
    def ideal(self) -> bool:
        return self.elevator_time_constant_s == 0.0 and self.throttle_time_constant_s == 0.0


IDEAL = ActuatorDynamics()


@register_jitable
def saturate(c_e, c_t, a_e, a_t, limits):
    """``(delta_e, delta_t, invalid, saturated)``: the command ``c_e, c_t`` limited for one
    period after the applied ``a_e, a_t``.

    ``invalid``: a channel was not a finite number (it holds its applied value);
    ``saturated``: the actuator limited a finite command.
    """
    cmd_e = c_e if math.isfinite(c_e) else a_e
    cmd_t = c_t if math.isfinite(c_t) else a_t
    invalid = cmd_e != c_e or cmd_t != c_t
    de, dt = project_control(cmd_e, cmd_t, a_e, a_t, limits)
    saturated = de != cmd_e or dt != cmd_t
    return de, dt, invalid, saturated


@njit(cache=True, error_model="numpy")
def limit_command(c_e, c_t, a_e, a_t, limits, problem):
    """The loop's limits of one period in one compiled call: :func:`saturate`'s four
    values, then how far the command itself left the problem's hard input constraints
    (:func:`~carrier_landing.control.problem.control_violation`: a NaN channel adds
    nothing to it, an infinite one makes it infinite; :func:`saturate` counts both as
    invalid)."""
    de, dt, invalid, saturated = saturate(c_e, c_t, a_e, a_t, limits)
    return de, dt, invalid, saturated, control_violation(c_e, c_t, a_e, a_t, problem)


def advance_lag(position: float, command: float, time_constant_s: float, rate_limit: float,
                h: float) -> tuple[float, float]:  # fmt: skip
    """Exact solution of ``p' = sat((c - p) / T, -R, R)`` over ``h`` with ``c`` constant:
    ``(p(h), mean of p over [0, h])``. ``T = 0``: ``(c, c)`` (ideal).

    While ``|c - p| > T R`` the rate is saturated (``p`` ramps at ``R``); the ramp lasts
    ``s = (|e0| - T R) / R``; afterwards ``e = c - p`` decays as ``e exp(-t / T)``.
    """
    if time_constant_s <= 0.0:
        return command, command
    error = command - position
    sign = 1.0 if error >= 0.0 else -1.0
    ramp = (
        0.0
        if math.isinf(rate_limit)
        else max(0.0, (abs(error) - time_constant_s * rate_limit) / rate_limit)
    )
    s = min(h, ramp)
    integral = position * s + 0.5 * sign * rate_limit * s * s if s > 0.0 else 0.0
    p = position + sign * rate_limit * s if s > 0.0 else position
    r = h - s
    if r > 0.0:
        e = command - p
        decay = math.exp(-r / time_constant_s)
        integral += command * r - e * time_constant_s * (1.0 - decay)
        p = command - e * decay
    return p, integral / h


def actuator_substeps(dynamics: ActuatorDynamics, position: np.ndarray, command: np.ndarray,
                      dt: float, substeps: int) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """The actuators over one control period: ``(means, end)``, ``means[i]`` the mean
    ``delta_e, delta_t`` over RK4 substep ``i`` (shape ``(substeps, 2)``), ``end`` the
    actuator positions at the end of the period."""
    h = dt / substeps
    means = np.empty((substeps, 2))
    de, dt_ = float(position[0]), float(position[1])
    for i in range(substeps):
        de, means[i, 0] = advance_lag(de, float(command[0]), dynamics.elevator_time_constant_s,
                                      dynamics.elevator_rate_limit_radps, h)  # fmt: skip
        dt_, means[i, 1] = advance_lag(dt_, float(command[1]), dynamics.throttle_time_constant_s,
                                       math.inf, h)  # fmt: skip
    return means, np.array([de, dt_])
