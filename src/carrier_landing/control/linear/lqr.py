"""``lqr``: a linear-quadratic regulator with integral action and deck preview (LQI).

**Model.** :func:`~carrier_landing.control.linear.linearize.glide_path_model` at the run's trim,
discretised by zero-order hold over ``dt`` (with the run's actuator lags as states where it
has them), augmented with the integral of the glide-path error and the last command::

    xi_{k+1}     = A_d xi_k + B_d v_k + G_d d_k      xi = [e_h, u_r, w_r, theta, q, (lags)]
    iota_{k+1}   = iota_k + dt e_h,k                 integral of the height error (m s)
    v_prev_{k+1} = v_k                               the command, for the increment cost

with ``v`` the command minus trim and ``d`` the disturbance of ``de_h/dt`` (the model's
drift, the wind's ``W_h + tan(gamma_ref) W_x`` and the deck's ``-z_d_dot``).

**Cost** per step, the NMPC's weights of :mod:`carrier_landing.control.problem` on the
linearised outputs (so the LQR minimises the quadratic approximation of the cost the NMPCs
minimise, over an infinite horizon), plus the integral::

    q_h e_h^2 + q_V dV^2 + q_gamma dgamma^2 + q_q q^2 + r_e dde^2 + r_t ddt^2
      + s_e (v_e - v_prev_e)^2 + s_t (v_t - v_prev_t)^2 + q_I iota^2,   q_I = q_h w_I^2

(``dV``, ``dgamma``: the airspeed and air-path angle rows of the model; ``w_I``, the
frequency below which the integral outweighs the proportional error,
``integral_frequency_radps``). The increment terms are a cross-weighted LQR (``N``);
:func:`scipy.linalg.solve_discrete_are` gives ``P`` and ``K = (R + B'PB)^-1 (B'PA + N')``.

**Feedforward** (the optimal LQ response to a known disturbance sequence; e.g. Anderson &
Moore, *Optimal Control*, 1990, ch. 4): with ``A_c = A - BK`` and ``L = (R + B'PB)^-1``::

    v_k = -K X_k - sum_{j=0}^{N-1} K_j d_deck,k+j - K_inf d_const,
    K_j = L B' (A_c')^j P G,        K_inf = sum_{j>=0} K_j = L B' (I - A_c')^-1 P G,

the deck term over the ``preview_steps`` of ``Observation.deck_prediction_m`` (``d_deck,j
= -(z_{j+1} - z_j) / dt``, nothing beyond the preview) and the rest (drift and sensed wind)
held, as the NMPCs hold the wind over their horizon. Then
:func:`~carrier_landing.control.problem.project_control`, the one projection onto the
actuator limits.

**What it sees.** The measured state; the air-relative ``u_r, w_r`` from the sensed wind
(:func:`~carrier_landing.aircraft.model.air_data`; in a constant wind they obey the
still-air equations exactly, :mod:`carrier_landing.control.linear.linearize`); the reference's
deck term; its own actuator states, propagated from its commands by the design model's
lag rows (the servo's rate limit left out).
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import NamedTuple

import numpy as np
from scipy.linalg import solve_discrete_are

from carrier_landing.aircraft.model import air_data
from carrier_landing.aircraft.state import NUM_CONTROLS, THETA, H, Q, X
from carrier_landing.control.interface import ControllerSetup, Knowledge, Observation
from carrier_landing.control.linear.linearize import (
    E_H,
    GLIDE_PATH_STATES,
    Q_DEV,
    GlidePathModel,
    LoopMargins,
    frequency_response,
    glide_path_model,
    margins_report,
    stability_margins,
)
from carrier_landing.control.problem import project_control
from carrier_landing.guidance.glide_slope import glide_slope_height


class LqrSpec(NamedTuple):
    """``[controller.lqr]`` (:class:`carrier_landing.config.LqrConfig`: same fields)."""

    integral_frequency_radps: float = 0.2
    preview_steps: int = 50
    wind_feedforward: bool = True
    actuator_model: bool = True


class LqrDesign(NamedTuple):
    """The augmented model, weights, gains and what they give.

    Attributes:
        model: the glide-path model (its states, then ``iota``, ``v_prev_e``, ``v_prev_t``).
        a, b, g: the augmented discrete model ``X+ = A X + B v + G d``.
        q, r, n: the weights (``X'QX + v'Rv + 2 X'N v``).
        p: the Riccati solution; k: the feedback gain ``v = -K X``, shape ``(2, len(X))``.
        preview: ``K_j``, shape ``(preview_steps, 2)``; k_inf: ``K_inf`` (2,).
        spectral_radius: of ``A - BK``.
        preview_tail: ``|sum_{j >= N} K_j| / |K_inf|`` (largest channel): the preview's
            share the horizon leaves out.
        margins: loop-at-a-time margins at the elevator and the throttle.
    """

    spec: LqrSpec
    model: GlidePathModel
    a: np.ndarray
    b: np.ndarray
    g: np.ndarray
    q: np.ndarray
    r: np.ndarray
    n: np.ndarray
    p: np.ndarray
    k: np.ndarray
    preview: np.ndarray
    k_inf: np.ndarray
    spectral_radius: float
    preview_tail: float
    margins: tuple[LoopMargins, ...]


def augmented_model(model: GlidePathModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(A, B, G)`` of ``X = [xi, iota, v_prev]`` (module docstring)."""
    n = model.a_d.shape[0]
    size = n + 1 + NUM_CONTROLS
    a = np.zeros((size, size))
    a[:n, :n] = model.a_d
    a[n, n] = 1.0
    a[n, E_H] = model.dt
    b = np.zeros((size, NUM_CONTROLS))
    b[:n] = model.b_d
    b[n + 1 :] = np.eye(NUM_CONTROLS)
    g = np.zeros((size, 1))
    g[:n] = model.g_d
    return a, b, g


def weights(model: GlidePathModel, problem, integral_frequency_radps: float):
    """``(Q, R, N)`` of the cost in the module docstring, from ``problem``'s NMPC weights."""
    n = model.a_d.shape[0]
    size = n + 1 + NUM_CONTROLS
    p = problem
    q = np.zeros((size, size))
    q[E_H, E_H] = p.q_height
    q[:n, :n] += p.q_speed * np.outer(model.c_airspeed, model.c_airspeed)
    q[:n, :n] += p.q_gamma * np.outer(model.c_flight_path, model.c_flight_path)
    q[Q_DEV, Q_DEV] += p.q_pitch_rate
    q[n, n] = p.q_height * integral_frequency_radps**2
    s = np.diag([p.s_delta_e, p.s_delta_t])
    q[n + 1 :, n + 1 :] = s
    r = np.diag([p.r_delta_e, p.r_delta_t]) + s
    cross = np.zeros((size, NUM_CONTROLS))
    cross[n + 1 :] = -s
    return q, r, cross


def loop_margins(a, b, k, dt: float, channel: int, name: str) -> LoopMargins:
    """Margins of ``v = -K X`` broken at input ``channel`` (the other channel closed)."""
    keep = np.ones(NUM_CONTROLS, dtype=bool)
    keep[channel] = False
    a_c = a - b[:, keep] @ k[keep]
    system = (a_c, b[:, [channel]], -k[[channel]], np.zeros((1, 1)))

    def loop(omega):
        return -frequency_response(system, omega, dt)[:, 0, 0]

    return stability_margins(loop, 0.999 * math.pi / dt, loop=name)


def design_lqr(params, trim_point, problem, dt: float, spec: LqrSpec, actuators=None) -> LqrDesign:
    """The LQI of the module docstring at ``trim_point``."""
    model = glide_path_model(
        params, trim_point, problem.tan_gamma_ref, dt, actuators if spec.actuator_model else None
    )
    a, b, g = augmented_model(model)
    q, r, cross = weights(model, problem, spec.integral_frequency_radps)
    p = solve_discrete_are(a, b, q, r, s=cross)
    gram = r + b.T @ p @ b
    k = np.linalg.solve(gram, b.T @ p @ a + cross.T)
    a_c = a - b @ k
    radius = float(np.max(np.abs(np.linalg.eigvals(a_c))))
    if not radius < 1.0:
        raise ValueError(f"lqr design: the closed loop is unstable (spectral radius {radius})")
    lbt = np.linalg.solve(gram, b.T)
    preview = np.empty((spec.preview_steps, NUM_CONTROLS))
    m = p @ g[:, 0]
    for j in range(spec.preview_steps):
        preview[j] = lbt @ m
        m = a_c.T @ m
    k_inf = lbt @ np.linalg.solve(np.eye(a.shape[0]) - a_c.T, p @ g[:, 0])
    tail = k_inf - preview.sum(axis=0)
    preview_tail = float(np.max(np.abs(tail) / np.maximum(np.abs(k_inf), 1e-300)))
    margins = tuple(
        loop_margins(a, b, k, dt, channel, name)
        for channel, name in enumerate(("elevator", "throttle"))
    )
    return LqrDesign(spec, model, a, b, g, q, r, cross, p, k, preview, k_inf, radius,
                     preview_tail, margins)  # fmt: skip


def spec_from_settings(settings) -> LqrSpec:
    """The :class:`LqrSpec` of ``[controller.lqr]`` (``None``: the defaults)."""
    if settings is None:
        return LqrSpec()
    return LqrSpec(**{name: getattr(settings, name) for name in LqrSpec._fields})


_design = lru_cache(maxsize=64)(design_lqr)  # one design per trim, problem, spec, actuators


class Lqr:
    """The LQI baseline (module docstring); ``setup.settings`` is ``[controller.lqr]``."""

    # The integral of the path error; the lags as design states unless the spec drops them
    # (set per design in __init__).
    knowledge = Knowledge(actuator_model=True, integral=True)

    info_names = ("lqr_integral_ms", "lqr_preview_delta_e_rad", "lqr_wind_delta_e_rad")

    def __init__(self, setup: ControllerSetup):
        self.problem = setup.problem
        self.dt_s = setup.dt_s
        self.trim = setup.trim
        self._trim_control = setup.trim.control()
        self.design = _design(
            setup.aircraft,
            setup.trim,
            setup.problem,
            setup.dt_s,
            spec_from_settings(setup.settings),
            setup.actuators,
        )
        d = self.design
        self.knowledge = Knowledge(actuator_model=d.spec.actuator_model, integral=True)
        self.horizon = d.spec.preview_steps
        self._n = d.model.a_d.shape[0]
        self._lag_rows = slice(len(GLIDE_PATH_STATES), self._n)
        self.reset(setup.trim.control())

    def design_report(self) -> dict:
        """Gains, closed-loop radius, preview tail and margins (plain numbers)."""
        d = self.design
        names = (*d.model.state_names, "iota_ms", "v_prev_delta_e", "v_prev_delta_t")
        out = {
            f"k_{channel}_{state}": float(d.k[i, j])
            for i, channel in enumerate(("delta_e", "delta_t"))
            for j, state in enumerate(names)
        }
        out["k_inf_delta_e"], out["k_inf_delta_t"] = (float(v) for v in d.k_inf)
        out["spectral_radius"] = d.spectral_radius
        out["preview_tail"] = d.preview_tail
        out.update(margins_report(d.margins))
        return out

    def reset(self, initial_control: np.ndarray) -> None:
        del initial_control  # every observation carries the last command
        self._integral = 0.0
        self._lags = np.zeros(self._n - len(GLIDE_PATH_STATES))

    def state(self, observation: Observation) -> np.ndarray:
        """The augmented state ``X`` of this observation (deviations from trim)."""
        s, t, p = observation.state, self.trim, self.problem
        _, _, u_r, w_r = air_data(s, observation.wind_x_mps, observation.wind_h_mps)
        e_h = s[H] - glide_slope_height(s[X], observation.deck_prediction_m[0], p)
        last = observation.last_control - self._trim_control
        return np.concatenate(
            [[e_h, u_r - t.u_mps, w_r - t.w_mps, s[THETA] - t.theta_rad, s[Q]], self._lags,
             [self._integral], last]
        )  # fmt: skip

    def step(
        self, observation: Observation, feedforward: np.ndarray | None = None
    ) -> tuple[np.ndarray, dict[str, float]]:
        """The command for ``observation``; ``feedforward``, a command (minus trim) from a
        disturbance the design does not see, is subtracted (``lqr-bound``'s wind preview)."""
        d, p, dt = self.design, self.problem, self.dt_s
        x = self.state(observation)
        # d_deck,j = -(z_{j+1} - z_j) / dt over the preview; the rest of d held.
        deck_disturbance = -np.diff(observation.deck_prediction_m[: d.spec.preview_steps + 1]) / dt
        preview = d.preview[: deck_disturbance.size].T @ deck_disturbance
        held = d.model.drift_mps
        if d.spec.wind_feedforward:
            held += observation.wind_h_mps + p.tan_gamma_ref * observation.wind_x_mps
        v = -d.k @ x - preview - d.k_inf * held
        if feedforward is not None:
            v = v - feedforward
        command = self._trim_control + v
        limited = np.array(project_control(command[0], command[1], *observation.last_control, p))
        lags = self._lag_rows
        self._lags = d.model.a_d[lags, lags] @ self._lags + d.model.b_d[lags] @ (
            limited - self._trim_control
        )
        # Conditional integration: not while a saturated channel would be pushed further.
        push = -d.k[:, self._n] * dt * x[E_H]
        clipped = limited != command
        if not np.any(clipped & ((command > limited) == (push > 0.0))):
            self._integral += dt * x[E_H]
        info = {
            "lqr_integral_ms": float(self._integral),
            "lqr_preview_delta_e_rad": float(-preview[0]),
            "lqr_wind_delta_e_rad": float(-d.k_inf[0] * held),
        }
        return limited, info


def build_lqr(setup: ControllerSetup) -> Lqr:
    """``lqr``: LQI with deck preview."""
    return Lqr(setup)
