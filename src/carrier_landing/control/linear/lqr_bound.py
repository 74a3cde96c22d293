"""``lqr-bound``: the LQI of :mod:`~carrier_landing.control.linear.lqr` given chosen parts of
the truth, so that the value of each kind of knowledge can be measured on its own
(``docs/comparison.md``, "The bound, factor by factor").

Non-causal, a bound and never a competitor. Four switches, each one kind of knowledge:

* ``true_state``: the feedback reads the true state instead of the measured state (its
  air-relative velocities still from the told wind, unless ``true_wind``);
* ``true_deck``: the deck term of the reference now and over the preview is the true one
  (:attr:`~carrier_landing.simulation.truth_preview.Preview.deck_term_m`) instead of the
  deck predictor's;
* ``true_wind``: the wind now and over the preview is the true wind instead of the told
  wind held constant;
* ``preview_steps``: how far ahead the feedforward reads (the "horizon" of a controller
  whose feedback horizon is infinite).

With every switch off it is the causal ``lqr`` to the last bit (``tests/test_lqr_bound.py``).

**The wind's feedforward.** The LQR's state holds the air-relative ``u_r, w_r``. A change of
the wind ``dW = W_{k+j+1} - W_{k+j}`` between two steps moves them at once, by minus the
change of the wind's body components at the trim attitude (:func:`~carrier_landing.aircraft.
model.air_data`)::

    d u_r = -(cos theta* dW_x + sin theta* dW_h),   d w_r = -(sin theta* dW_x - cos theta* dW_h),

an impulse ``J dW`` on the augmented state; the wind itself enters ``de_h/dt`` as
``W_h + tan(gamma_ref) W_x`` through ``G``, as in the causal design. The optimal LQ response
to a known disturbance sequence ``e_j`` entering ``X_{j+1} = A X_j + B v_j + e_j`` is
``v_k = -K X_k - sum_j M_j e_{k+j}`` with ``M_j = (R + B'PB)^-1 B' (A_c')^j P`` (the preview
gains of the causal design are ``K_j = M_j G``; Anderson & Moore, *Optimal Control*, 1990,
ch. 4). Beyond the preview the last previewed wind ``W_{k+N}`` (the one the jumps have
carried the state to) is held (``K_inf`` minus what the preview covered) and no further
change is assumed: for a mean-reverting gust the expected wind would instead decay back
to the mean, so a long preview holds a transient (``docs/comparison.md`` measures what the
preview is worth under this assumption).

**The wind's future** depends weakly on the path (the Dryden scales follow the height, the
air wake the range). It is previewed along the straight line from the state the bound
feeds back (the true one only with ``true_state``) at its inertial velocity
(:meth:`~carrier_landing.simulation.truth_preview.TruthPreview.preview`); the deck term's
compensation weights are taken at that state's range and closing speed too, so a cell
without the true state reads nothing of it.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from carrier_landing.aircraft.model import inertial_velocity
from carrier_landing.aircraft.state import NUM_CONTROLS, H, X
from carrier_landing.control.interface import ControllerSetup, Observation
from carrier_landing.control.linear.linearize import U_R, W_R
from carrier_landing.control.linear.lqr import Lqr
from carrier_landing.errors import ControllerError


class Truths(NamedTuple):
    """Which parts of the truth a bound reads (``information`` of its runs)."""

    state: bool
    deck: bool
    wind: bool


def wind_jump(theta_rad: float, size: int) -> np.ndarray:
    """``J`` (``size`` x 2): the impulse of a wind change ``dW = (dW_x, dW_h)`` on the
    augmented state's air-relative velocities at pitch ``theta_rad`` (module docstring)."""
    c, s = math.cos(theta_rad), math.sin(theta_rad)
    jump = np.zeros((size, 2))
    jump[U_R] = -c, -s
    jump[W_R] = -s, c
    return jump


def state_preview_gains(design, steps: int) -> np.ndarray:
    """``M_j = (R + B'PB)^-1 B' (A_c')^j P`` for ``j < steps``, shape ``(steps, 2, n)``."""
    a, b, p, k, r = design.a, design.b, design.p, design.k, design.r
    lbt = np.linalg.solve(r + b.T @ p @ b, b.T)
    a_c_t = (a - b @ k).T
    out = np.empty((steps, NUM_CONTROLS, a.shape[0]))
    m = p.copy()
    for j in range(steps):
        out[j] = lbt @ m
        m = a_c_t @ m
    return out


class LqrBound(Lqr):
    """The LQI with the parts of the truth its settings name (module docstring).

    Args:
        setup: the run's setup; ``setup.truth`` the run's truth preview and
            ``setup.settings`` an :class:`~carrier_landing.config.LqrBoundConfig`.

    Raises:
        ControllerError: when the setup carries no truth (built outside a run).
    """

    non_causal = True  # the loop hands its factory the truth (ControllerSetup.truth)

    def __init__(self, setup: ControllerSetup):
        if setup.truth is None:
            raise ControllerError(
                "controller 'lqr-bound' is non-causal and needs ControllerSetup.truth, the "
                "run's truth preview: build it with build_run or simulate (docs/comparison.md)"
            )
        super().__init__(setup)
        settings = setup.settings
        self.truths = Truths(bool(settings.true_state), bool(settings.true_deck),
                             bool(settings.true_wind))  # fmt: skip
        self._truth = setup.truth
        steps = self.design.spec.preview_steps
        self._jump_gains = np.einsum(
            "jcn,nw->jcw",
            state_preview_gains(self.design, steps),
            wind_jump(self.trim.theta_rad, self.design.a.shape[0]),
        )

    def _path(self, state: np.ndarray) -> np.ndarray:
        """The straight line from ``state`` at its inertial velocity, steps ``k+1 .. k+N``."""
        x_dot, h_dot = inertial_velocity(state)
        j = np.arange(1, self.horizon + 1) * self.dt_s
        path = np.tile(state, (self.horizon, 1))
        path[:, X] += x_dot * j
        path[:, H] += h_dot * j
        return path

    def step(self, observation: Observation) -> tuple[np.ndarray, dict[str, float]]:
        truth, told = self._truth, self.truths
        if truth.step != observation.step:
            raise RuntimeError(
                f"the truth preview is of step {truth.step}, the observation of step "
                f"{observation.step}"
            )
        if not (told.state or told.deck or told.wind):
            return super().step(observation)
        seen = observation._replace(state=truth.state) if told.state else observation
        if not (told.deck or told.wind):
            return super().step(seen)
        # What is not given comes from the measurement: the path the wind is previewed
        # along and the range and speed the deck's compensation weights are taken at.
        preview = truth.preview(self._path(seen.state), seen.state)
        if told.deck:
            seen = seen._replace(deck_prediction_m=preview.deck_term_m)
        if not told.wind:
            return super().step(seen)
        seen = seen._replace(wind_x_mps=preview.wind[0, 0], wind_h_mps=preview.wind[0, 1])
        return super().step(seen, self._wind_feedforward(preview.wind))

    def _wind_feedforward(self, wind: np.ndarray) -> np.ndarray:
        """The command from the previewed wind's changes (rows ``0 .. N`` of the preview:
        now, then the next ``N`` steps), beyond what holding the wind now gives."""
        d, p = self.design, self.problem
        n = d.spec.preview_steps
        kinematic = wind[:, 1] + p.tan_gamma_ref * wind[:, 0]
        change = kinematic[:n] - kinematic[0]
        tail = d.k_inf - d.preview.sum(axis=0)
        jumps = np.diff(wind[: n + 1], axis=0)
        return (
            d.preview.T @ change
            + tail * (kinematic[n] - kinematic[0])
            + np.einsum("jcw,jw->c", self._jump_gains, jumps)
        )


def build_lqr_bound(setup: ControllerSetup) -> LqrBound:
    """``lqr-bound``: the LQI given chosen parts of the truth (non-causal)."""
    return LqrBound(setup)


build_lqr_bound.non_causal = True
