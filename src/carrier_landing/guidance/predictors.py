"""Deck-motion predictors (paper Section 3.1), all behind one interface.

Each predictor receives one noisy heave observation per control period (``update``) and
predicts the heave at ``k, k+1, ..., k+H`` (``predict``; index 0 is the filtered current
heave). The Kalman and particle filters take their model from the deck
(``deck.predictor_model()``): for the ``paper`` deck the heave filter of Eqs. (3)-(4)
itself, for the ``sea`` deck a 4-state shaping filter fitted to its spectrum
(:mod:`carrier_landing.environment.sea_fit`). Either is linear-Gaussian, discretised
exactly, with the heave as state 0.

* :class:`KalmanDeckPredictor` -- the Kalman filter, optimal for this linear-Gaussian model;
* :class:`ParticleDeckPredictor` -- the paper's particle filter (bootstrap, systematic
  resampling when ESS < N/2); its prediction is the weighted particle mean propagated by
  the model (the minimum-mean-square prediction of the particle approximation);
* :class:`AutoregressiveDeckPredictor` -- least-squares AR(p) on a decimated sliding window
  of observations, iterated forward and interpolated to the control period;
* :class:`NoDeckPrediction` -- predicts a still deck (no compensation).
"""

from __future__ import annotations

import math
import operator

import numpy as np

from carrier_landing.compiled import CompiledCalls, entry_point
from carrier_landing.environment.deck import DeckHeaveModel, LinearDeckModel
from carrier_landing.guidance.deck_filter import (
    pf_predict,
    pf_series,
    pf_update,
    propagate_mean,
    weighted_mean,
)

PredictorModel = DeckHeaveModel | LinearDeckModel
# The pre-roll's noise is drawn in blocks of at most this many values (16 MB).
SERIES_BLOCK_VALUES = 2_000_000


class _Predictor:
    """What every predictor shares: :meth:`update_series`."""

    def update_series(self, observations: np.ndarray) -> None:
        """:meth:`update` with each of ``observations`` in turn (the pre-roll: the ship
        watched before the approach)."""
        for z in observations:
            self.update(float(z))


def _contiguous(matrices):
    """C-contiguous float copies of a model's ``(A_d, L_d)`` where they are not: the
    kernels are compiled for the arrays' layout, and a pickle makes a strided view
    contiguous (an unpickled filter would otherwise call a kernel compiled apart, and a compiled
    variant is not always the same to the last bit)."""
    return tuple(np.ascontiguousarray(m, dtype=float) for m in matrices)


class KalmanDeckPredictor(_Predictor):
    """Kalman filter on the exactly discretised heave model."""

    name = "kf"

    def __init__(self, model: PredictorModel, dt: float, observation_std_m: float):
        self.a_d, l_d = _contiguous(model.discretize(dt))
        self.q_d = l_d @ l_d.T
        self.r = max(observation_std_m, 1e-6) ** 2
        n = self.a_d.shape[0]
        self.mean = np.zeros(n)
        self.cov = model.stationary_covariance() + 1e-12 * np.eye(n)

    def update(self, observation: float | None) -> None:
        """Predict to the new time, then correct (``None``: no observation, predict only)."""
        self.mean = self.a_d @ self.mean
        self.cov = self.a_d @ self.cov @ self.a_d.T + self.q_d
        if observation is None:
            return
        s = self.cov[0, 0] + self.r
        gain = self.cov[:, 0] / s
        self.mean = self.mean + gain * (observation - self.mean[0])
        self.cov = self.cov - np.outer(gain, self.cov[0, :])

    def predict(self, steps: int, out: np.ndarray | None = None) -> np.ndarray:
        out = np.empty(steps + 1) if out is None else out
        return propagate_mean(self.a_d, self.mean, steps, out)


class ParticleDeckPredictor(CompiledCalls, _Predictor):
    """Bootstrap particle filter on the heave model (the paper's predictor).

    Its state: ``particles`` (N x order), their normalised ``log_weights`` (carried from
    update to update) and ``weights`` (their exponentials, which the mean and the
    prediction read); every update writes both.
    """

    name = "pf"
    _compiled_calls = ("_update", "_predict")

    def __init__(
        self,
        model: PredictorModel,
        dt: float,
        observation_std_m: float,
        num_particles: int,
        rng: np.random.Generator,
    ):
        self.a_d, self.l_d = _contiguous(model.discretize(dt))
        self.obs_var = max(observation_std_m, 1e-6) ** 2
        self.rng = rng
        n = self.a_d.shape[0]
        chol = np.linalg.cholesky(model.stationary_covariance() + 1e-12 * np.eye(n))
        self.particles = rng.standard_normal((num_particles, n)) @ chol.T
        self.weights = np.full(num_particles, 1.0 / num_particles)
        self.log_weights = np.full(num_particles, -math.log(num_particles))
        self._noise = np.empty((num_particles, n))
        self._idx = np.empty(num_particles, dtype=np.int64)
        self._tmp = np.empty((num_particles, n))
        self._resolve_calls()

    def _resolve_calls(self) -> None:
        """The kernels of every step, called without the dispatcher's type resolution."""
        self._update = entry_point(
            pf_update, self.particles, self.log_weights, self.weights, self.a_d, self.l_d,
            self._noise, 0.0, 1.0, 0.5, self._idx, self._tmp,
        )  # fmt: skip
        self._predict = entry_point(
            pf_predict, self.weights, self.particles, self.a_d, 1, np.empty(2)
        )

    def update(self, observation: float | None) -> None:
        """Propagate and weight (``None``: no observation, propagate only)."""
        z = 0.0 if observation is None else float(observation)
        variance = np.inf if observation is None else self.obs_var
        self.rng.standard_normal(out=self._noise)
        self._update(self.particles, self.log_weights, self.weights, self.a_d, self.l_d,
                     self._noise, z, variance, self.rng.random(), self._idx, self._tmp)  # fmt: skip

    def update_series(self, observations: np.ndarray) -> None:
        """:meth:`update` with each of ``observations`` in turn, in compiled loops over
        blocks of updates (one block for the default pre-roll): each block's propagation
        noise is drawn first, in one call, then its resampling uniforms."""
        observations = np.ascontiguousarray(observations, dtype=float)
        block = max(1, SERIES_BLOCK_VALUES // self._noise.size)
        for start in range(0, observations.shape[0], block):
            chunk = observations[start : start + block]
            noise = self.rng.standard_normal((chunk.shape[0], *self._noise.shape))
            uniforms = self.rng.random(chunk.shape[0])
            pf_series(self.particles, self.log_weights, self.weights, self.a_d, self.l_d,
                      noise, chunk, self.obs_var, uniforms, self._idx, self._tmp)  # fmt: skip

    @property
    def mean(self) -> np.ndarray:
        return weighted_mean(self.weights, self.particles, np.empty(self.particles.shape[1]))

    def predict(self, steps: int, out: np.ndarray | None = None) -> np.ndarray:
        if out is None:
            out = np.empty(steps + 1)
        elif not (isinstance(out, np.ndarray) and out.dtype == np.float64 and out.ndim == 1
                  and out.flags.c_contiguous and out.flags.writeable):  # fmt: skip
            pf_predict(self.weights, self.particles, self.a_d, steps, out)
            return out
        self._predict(self.weights, self.particles, self.a_d, operator.index(steps), out)
        return out


class AutoregressiveDeckPredictor(_Predictor):
    """Least-squares AR(p) predictor on decimated observations.

    Observations are kept for ``window_s``; every ``step_s`` seconds they are decimated
    (one sample per ``step_s``), an AR(p) model is refitted by least squares, and the
    prediction is iterated on the decimated grid and linearly interpolated to the control
    period. Until ``p + 10`` decimated samples exist it predicts the last observation.
    """

    name = "ar"

    def __init__(self, dt: float, order: int, step_s: float, window_s: float):
        self.dt = dt
        self.order = order
        self.stride = max(1, int(round(step_s / dt)))
        self.capacity = max(int(round(window_s / dt)), self.stride * (order + 12))
        self.history = np.zeros(self.capacity)
        self.count = 0
        self.coef: np.ndarray | None = None
        self._since_fit = 0

    def update(self, observation: float | None) -> None:
        """Store an observation (``None``: the model's own one-step prediction stands in)."""
        if observation is None:
            observation = float(self.predict(1)[1])
        self.history[self.count % self.capacity] = observation
        self.count += 1
        self._since_fit += 1
        if self._since_fit >= self.stride:
            self._since_fit = 0
            self._fit()

    def _recent(self) -> np.ndarray:
        n = min(self.count, self.capacity)
        idx = (self.count - n + np.arange(n)) % self.capacity
        return self.history[idx]

    def _decimated(self) -> np.ndarray:
        recent = self._recent()
        return recent[::-1][:: self.stride][::-1]  # ends exactly at the newest sample

    def _fit(self) -> None:
        y = self._decimated()
        p = self.order
        if y.size < p + 10:
            self.coef = None
            return
        rows = np.lib.stride_tricks.sliding_window_view(y[:-1], p)[:, ::-1]
        target = y[p:]
        self.coef, *_ = np.linalg.lstsq(rows, target, rcond=None)

    def predict(self, steps: int, out: np.ndarray | None = None) -> np.ndarray:
        out = np.empty(steps + 1) if out is None else out
        if self.count == 0:
            out[:] = 0.0
            return out
        last = self.history[(self.count - 1) % self.capacity]
        if self.coef is None:
            out[:] = last
            return out
        y = list(self._decimated()[-self.order :][::-1])
        ahead = int(math.ceil(steps / self.stride)) + 1
        coarse = [last]
        for _ in range(ahead):
            nxt = float(np.dot(self.coef, y[: self.order]))
            coarse.append(nxt)
            y.insert(0, nxt)
        grid = np.arange(len(coarse)) * self.stride
        out[:] = np.interp(np.arange(steps + 1), grid, coarse)
        return out


class NoDeckPrediction(_Predictor):
    """Assumes a still deck at its mean level (no deck-motion compensation)."""

    name = "none"

    def update(self, observation: float | None) -> None:
        del observation

    def predict(self, steps: int, out: np.ndarray | None = None) -> np.ndarray:
        out = np.empty(steps + 1) if out is None else out
        out[:] = 0.0
        return out


PREDICTOR_METHODS = ("pf", "kf", "ar", "none")


def build_predictor(
    method: str,
    deck,
    dt: float,
    observation_std_m: float,
    rng: np.random.Generator,
    num_particles: int = 200,
    ar_order: int = 8,
    ar_step_s: float = 0.25,
    ar_window_s: float = 120.0,
):
    """The deck predictor ``method`` (one of :data:`PREDICTOR_METHODS`).

    ``deck``: the run's deck model (``paper`` or ``sea``); its ``predictor_model()`` is what
    the filters use. ``pf``: particle filter on that model; ``kf``: Kalman filter on the
    same model; ``ar``: autoregressive fit to the recent measurements; ``none``: a still
    deck.
    """
    model = deck.predictor_model() if method in ("kf", "pf") else None
    if method == "kf":
        return KalmanDeckPredictor(model, dt, observation_std_m)
    if method == "pf":
        return ParticleDeckPredictor(model, dt, observation_std_m, num_particles, rng)
    if method == "ar":
        return AutoregressiveDeckPredictor(dt, ar_order, ar_step_s, ar_window_s)
    if method == "none":
        return NoDeckPrediction()
    raise ValueError(
        f"predictor method must be one of {', '.join(PREDICTOR_METHODS)}; got {method!r}"
    )
