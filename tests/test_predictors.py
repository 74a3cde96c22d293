"""Deck-motion predictors: PF vs the optimal Kalman filter, AR on a known signal."""

from __future__ import annotations

import copy
import math
import pickle

import numpy as np
import pytest
from scipy.linalg import solve_discrete_are

from carrier_landing.environment.deck import DeckHeaveModel, LinearDeckModel, simulate_deck
from carrier_landing.guidance import predictors
from carrier_landing.guidance.predictors import (
    AutoregressiveDeckPredictor,
    KalmanDeckPredictor,
    NoDeckPrediction,
    ParticleDeckPredictor,
    build_predictor,
)

DT = 0.02


def _errors(predictor, heave, obs, ahead):
    errs = []
    out = np.empty(ahead + 1)
    for k in range(len(obs) - ahead):
        predictor.update(obs[k])
        if k > 500:
            predictor.predict(ahead, out)
            errs.append((out[0] - heave[k], out[-1] - heave[k + ahead]))
    return np.sqrt(np.mean(np.square(errs), axis=0))


def test_particle_filter_matches_kalman_filter_on_linear_gaussian_heave():
    model = DeckHeaveModel(wave_height_m=3.0)
    rng = np.random.default_rng(1)
    heave, _ = simulate_deck(model, DT, 6000, rng)
    obs = heave + 0.05 * rng.standard_normal(heave.size)
    ahead = int(2.0 / DT)
    kf = _errors(KalmanDeckPredictor(model, DT, 0.05), heave, obs, ahead)
    small, large = (
        _errors(
            ParticleDeckPredictor(model, DT, 0.05, n, np.random.default_rng(2)), heave, obs, ahead
        )
        for n in (200, 2000)
    )
    # The KF is optimal for this model (its error is checked against the Riccati equation
    # below): the PF converges to it as N grows, never beats it.
    assert small[0] == pytest.approx(kf[0], rel=0.05)
    assert large[1] == pytest.approx(kf[1], rel=0.05)
    assert small[1] > large[1] >= 0.97 * kf[1]


def _steady_state_error_variances(model, observation_std, ahead):
    """Heave error variances of the optimal filter and of its ``ahead``-step prediction,
    from the discrete algebraic Riccati equation of the exactly discretised model:
    ``P = A P A' - A P H' (H P H' + R)^-1 H P A' + Q`` is the prior covariance (the DARE
    of the dual problem, so ``solve_discrete_are(A', H', Q, R)``), the filtered one is
    ``P - P H' H P / (H P H' + R)``, and ``ahead`` steps of propagation add ``Q`` each."""
    a, l_d = model.discretize(DT)
    q = l_d @ l_d.T
    r = np.array([[observation_std**2]])
    h = np.array([[1.0, 0.0]])
    prior = solve_discrete_are(a.T, h.T, q, r)
    filtered = prior - prior @ h.T @ h @ prior / (prior[0, 0] + r[0, 0])
    predicted = filtered
    for _ in range(ahead):
        predicted = a @ predicted @ a.T + q
    return filtered[0, 0], predicted[0, 0]


def test_kalman_filter_error_is_the_riccati_steady_state_and_beats_echoing():
    """Mean squared filtered and 2 s-ahead heave errors over 10 independent seas, against
    the Riccati steady state (3 standard errors of the mean over the repetitions); the
    filter must also beat a predictor that echoes the last observation (error variance R
    now, much more 2 s ahead) by more than 3 standard errors of the paired difference."""
    model = DeckHeaveModel(wave_height_m=3.0)
    std = 0.05
    ahead = int(2.0 / DT)
    theory = _steady_state_error_variances(model, std, ahead)
    kf_mse, echo_mse = [], []
    out = np.empty(ahead + 1)
    for seed in range(10):
        rng = np.random.default_rng(100 + seed)
        heave, _ = simulate_deck(model, DT, 3000, rng)
        obs = heave + std * rng.standard_normal(heave.size)
        kf = KalmanDeckPredictor(model, DT, std)
        now, later, echo_now, echo_later = [], [], [], []
        for k in range(heave.size - ahead):
            kf.update(obs[k])
            if k < 500:  # the filter starts from the stationary covariance: let it settle
                continue
            now.append(kf.mean[0] - heave[k])
            echo_now.append(obs[k] - heave[k])
            if k % 25 == 0:
                kf.predict(ahead, out)
                later.append(out[-1] - heave[k + ahead])
                echo_later.append(obs[k] - heave[k + ahead])
        kf_mse.append([np.mean(np.square(now)), np.mean(np.square(later))])
        echo_mse.append([np.mean(np.square(echo_now)), np.mean(np.square(echo_later))])
    kf_mse, echo_mse = np.array(kf_mse), np.array(echo_mse)
    n = len(kf_mse)
    for j in (0, 1):
        se = kf_mse[:, j].std(ddof=1) / np.sqrt(n)
        assert abs(kf_mse[:, j].mean() - theory[j]) < 3.0 * se, (j, kf_mse[:, j].mean(), theory)
        gain = echo_mse[:, j] - kf_mse[:, j]
        assert gain.mean() > 3.0 * gain.std(ddof=1) / np.sqrt(n), j
    # The filtered error is well below the observation noise (R = 0.0025 m^2).
    assert theory[0] < 0.6 * std**2


def test_kalman_filter_converges_to_the_truth_without_noise():
    model = DeckHeaveModel(wave_height_m=1.0)
    heave, _ = simulate_deck(model, DT, 3000, np.random.default_rng(4))
    kf = KalmanDeckPredictor(model, DT, 1e-4)
    for z in heave:
        kf.update(z)
    assert kf.mean[0] == pytest.approx(heave[-1], abs=1e-3)


def test_autoregressive_predictor_extrapolates_a_sinusoid_exactly():
    """A pure sinusoid obeys an AR(2) recursion exactly on any sampling grid."""
    t = np.arange(0, 120, DT)
    signal = 1.3 * np.sin(0.6 * t + 0.4)
    ar = AutoregressiveDeckPredictor(DT, order=2, step_s=0.25, window_s=60.0)
    n = 4000
    for z in signal[:n]:
        ar.update(z)
    ahead = int(5.0 / DT)
    pred = ar.predict(ahead)
    truth = signal[n - 1 : n + ahead]
    # Exact at the coarse grid points (every 12 steps = 0.24 s); linear interpolation
    # between them errs by at most h^2 max|f''| / 8 = 0.24^2 * 1.3 * 0.6^2 / 8 = 3.4 mm.
    coarse = np.arange(0, ahead + 1, 12)
    np.testing.assert_allclose(pred[coarse[:-1]], truth[coarse[:-1]], atol=1e-6)
    assert np.max(np.abs(pred - truth)) < (12 * DT) ** 2 * 1.3 * 0.6**2 / 8 + 1e-6


def test_no_prediction_is_a_still_deck():
    p = NoDeckPrediction()
    p.update(1.0)
    assert np.all(p.predict(8) == 0.0)


@pytest.mark.parametrize(
    "method, cls",
    [
        ("kf", KalmanDeckPredictor),
        ("pf", ParticleDeckPredictor),
        ("ar", AutoregressiveDeckPredictor),
        ("none", NoDeckPrediction),
    ],
)
def test_build_predictor_builds_the_configured_method(method, cls):
    from carrier_landing.guidance.predictors import build_predictor

    p = build_predictor(
        method, DeckHeaveModel(wave_height_m=1.0), DT, 0.05, np.random.default_rng(0)
    )
    assert type(p) is cls
    # Without an output buffer, a prediction over k .. k+H has H + 1 values.
    for _ in range(200):
        p.update(0.1)
    assert p.predict(7).shape == (8,)


def test_an_unknown_predictor_method_is_refused_by_name():
    from carrier_landing.guidance.predictors import build_predictor

    with pytest.raises(ValueError, match="one of pf, kf, ar, none; got 'lstm'"):
        build_predictor("lstm", DeckHeaveModel(wave_height_m=1.0), DT, 0.05, None)


def test_kalman_filter_starts_at_the_stationary_distribution():
    model = DeckHeaveModel(wave_height_m=3.0)
    kf = KalmanDeckPredictor(model, DT, 0.05)
    np.testing.assert_allclose(kf.cov, model.stationary_covariance(), rtol=1e-9, atol=1e-11)
    np.testing.assert_array_equal(kf.mean, np.zeros(2))


def test_particle_filter_survives_an_observation_far_from_every_particle():
    """An observation 1 km from every particle (a sensor glitch): every log-weight is below
    -1e8, yet the weights stay finite and normalised (they are shifted by their maximum)."""
    model = DeckHeaveModel(wave_height_m=1.0)
    pf = ParticleDeckPredictor(model, DT, 0.05, 100, np.random.default_rng(1))
    pf.update(1000.0)
    assert np.all(np.isfinite(pf.weights)) and pf.weights.sum() == pytest.approx(1.0)
    assert np.all(np.isfinite(pf.predict(5)))


def test_autoregressive_predictor_fills_a_lost_observation_with_its_own_prediction():
    """On a noise-free sinusoid a lost observation is replaced by the one-step prediction,
    so the history (and the next predictions) stay on the sinusoid."""
    t = np.arange(0, 130.0, DT)
    z = 0.8 * np.sin(2 * np.pi * t / 9.0)
    a = AutoregressiveDeckPredictor(DT, 8, 0.25, 120.0)
    b = AutoregressiveDeckPredictor(DT, 8, 0.25, 120.0)
    for k, v in enumerate(z[:-1]):
        a.update(v)
        b.update(None if k == len(z) - 2 else v)
    np.testing.assert_allclose(b.predict(10), a.predict(10), atol=2e-3)
    assert b.predict(1)[0] == pytest.approx(z[-2], abs=2e-3)


def test_particle_filter_weights_an_unlikely_observation_without_underflow():
    """An observation 16 stationary std above the mean: every log-likelihood is below -1800
    (exp underflows to 0 unless shifted by the largest), yet the filter moves to the top of
    its cloud (the particle nearest the observation carries all the weight)."""
    model = DeckHeaveModel(wave_height_m=1.0)  # heave std 0.25 m
    pf = ParticleDeckPredictor(model, DT, 0.05, 2000, np.random.default_rng(3))
    before = pf.particles[:, 0].copy()
    pf.update(4.0)
    assert pf.predict(0)[0] > np.quantile(before, 0.999)


def test_autoregressive_history_keeps_the_newest_window_in_order():
    a = AutoregressiveDeckPredictor(1.0, 2, 1.0, 20.0)  # one sample a step, 20 kept
    assert a.capacity == 20
    for v in range(1, 6):
        a.update(float(v))
    np.testing.assert_array_equal(a._recent(), [1.0, 2.0, 3.0, 4.0, 5.0])
    for v in range(6, 51):
        a.update(float(v))
    np.testing.assert_array_equal(a._recent(), np.arange(31.0, 51.0))


def test_autoregressive_refits_every_step_s_once_enough_samples_exist(monkeypatch):
    """A refit every ``step_s`` (stride 12 at 0.25 s / 0.02 s): 100 updates, 8 refits; an
    AR(2) is fitted from p + 10 = 12 decimated samples on, not from 11."""
    a = AutoregressiveDeckPredictor(DT, 2, 0.25, 120.0)
    calls = []
    fit = a._fit
    monkeypatch.setattr(a, "_fit", lambda: calls.append(a.count) or fit())
    for k in range(100):
        a.update(math.sin(0.1 * k))
    assert calls == [12 * i for i in range(1, 9)]
    b = AutoregressiveDeckPredictor(1.0, 2, 1.0, 120.0)  # every sample is a decimated one
    for k in range(11):
        b.update(math.sin(0.3 * k))
    assert b.coef is None
    b.update(math.sin(0.3 * 11))
    assert b.coef is not None


def test_autoregressive_window_is_long_enough_for_its_fit():
    """A 1 s window holds 4 decimated samples, too few for an AR(8): the window is extended
    to ``stride (p + 12)`` samples, so the predictor still fits and extrapolates exactly."""
    a = AutoregressiveDeckPredictor(DT, 8, 0.25, 1.0)
    t = np.arange(0, 30.0, DT)
    z = 0.8 * np.sin(2 * np.pi * t / 9.0)
    for v in z[:-10]:
        a.update(v)
    assert a.coef is not None
    np.testing.assert_allclose(a.predict(9), z[-11:-1], atol=5e-3)


def test_particle_filter_draws_independent_process_noise_for_every_particle():
    """From a cloud at rest, one propagation leaves each particle at ``L_d n`` with its own
    two standard normals ``n``: the covariance is ``L_d L_d^T`` and one particle's rate is
    uncorrelated with the next particle's heave (shared draws would correlate them)."""
    model = DeckHeaveModel(wave_height_m=3.0)
    n = 20_000
    pf = ParticleDeckPredictor(model, DT, 0.05, n, np.random.default_rng(4))
    pf.particles[:] = 0.0
    pf.update(None)
    _, l_d = model.discretize(DT)
    z = np.linalg.solve(l_d, pf.particles.T).T  # back to the standard normals
    assert np.all(np.abs(np.cov(z.T) - np.eye(2)) < 5 / np.sqrt(n))
    cross = np.corrcoef(z[:-1, 1], z[1:, 0])[0, 1]
    assert abs(cross) < 5 / np.sqrt(n)


@pytest.mark.parametrize("method", ["kf", "ar", "none"])
def test_a_series_of_updates_is_the_updates_one_by_one(method):
    """``update_series`` (the pre-roll) leaves a deterministic predictor where the same
    observations given one by one leave it, to the last bit (the particle filter's series
    draws its numbers in one block, tested below)."""
    model = DeckHeaveModel(wave_height_m=3.0)
    heave, _ = simulate_deck(model, DT, 1200, np.random.default_rng(2))
    obs = heave + 0.05 * np.random.default_rng(3).standard_normal(heave.size)

    class Deck:
        def predictor_model(self):
            return model

    one, series = (build_predictor(method, Deck(), DT, 0.05, np.random.default_rng(9), 200)
                   for _ in range(2))  # fmt: skip
    for z in obs:
        one.update(z)
    series.update_series(obs)
    steps = 40
    np.testing.assert_array_equal(series.predict(steps), one.predict(steps))


def _pf(seed=21, n=200):
    return ParticleDeckPredictor(DeckHeaveModel(wave_height_m=3.0), DT, 0.05, n,
                                 np.random.default_rng(seed))  # fmt: skip


def test_a_copied_or_unpickled_filter_draws_from_its_own_generator():
    """A deep copy and an unpickled copy of a filter each draw from their own copy of the
    stream: stepped alike, the three stay equal to the bit (a copy that drew through the
    original's generator would move it on, and the original would then differ)."""
    pf = _pf()
    for z in (0.1, -0.2, 0.3):
        pf.update(z)
    copies = [copy.deepcopy(pf), pickle.loads(pickle.dumps(pf))]
    observations = 0.5 * np.sin(0.2 * np.arange(30))
    for other in copies:
        for z in observations:
            other.update(z)
        other.update_series(observations)
    for z in observations:
        pf.update(z)
    pf.update_series(observations)
    for other in copies:
        np.testing.assert_array_equal(other.particles, pf.particles)
        np.testing.assert_array_equal(other.log_weights, pf.log_weights)
        assert other.rng.bit_generator.state == pf.rng.bit_generator.state


def test_a_filter_given_another_generator_draws_from_it():
    """``rng`` assigned after some updates: the next draws come from the new generator
    (the old one stays where it was), as NumPy's would."""
    pf, twin = _pf(), _pf()
    for z in (0.1, -0.2):
        pf.update(z)
        twin.update(z)
    old_rng = pf.rng
    old = old_rng.bit_generator.state
    pf.rng, twin.rng = np.random.default_rng(99), np.random.default_rng(99)
    pf.update(0.4)
    twin.rng.standard_normal(out=twin._noise)  # the draws of an update, made by NumPy
    twin._update(twin.particles, twin.log_weights, twin.weights, twin.a_d, twin.l_d,
                 twin._noise, 0.4, twin.obs_var, twin.rng.random(), twin._idx,
                 twin._tmp)  # fmt: skip
    np.testing.assert_array_equal(pf.particles, twin.particles)
    assert pf.rng.bit_generator.state == twin.rng.bit_generator.state
    assert old_rng.bit_generator.state == old  # the old generator was not drawn from


def test_particle_filter_mean_is_the_weighted_particle_average():
    pf = ParticleDeckPredictor(DeckHeaveModel(wave_height_m=3.0), DT, 0.05, 300,
                               np.random.default_rng(5))  # fmt: skip
    for z in (0.3, 0.1, -0.2):
        pf.update(z)
    expected = np.sum(pf.weights[:, None] * pf.particles, axis=0)
    np.testing.assert_allclose(pf.mean, expected, rtol=1e-13, atol=1e-15)
    a_d, _ = DeckHeaveModel(wave_height_m=3.0).discretize(DT)
    heave = [(np.linalg.matrix_power(a_d, j) @ expected)[0] for j in range(6)]
    np.testing.assert_allclose(pf.predict(5), heave, rtol=1e-12, atol=1e-14)


def _oscillators(order):
    """A stable linear heave model of ``order`` states (coupled damped oscillators, one
    real pole when the order is odd), driven by one white noise."""
    a = np.zeros((order, order))
    for i in range(0, order - 1, 2):
        w = 0.6 + 0.3 * i
        a[i, i + 1] = 1.0
        a[i + 1, i], a[i + 1, i + 1] = -(w**2), -0.1 * w
        if i:
            a[i - 1, i] = 0.2  # the first oscillator driven by the next
    if order % 2:
        a[-1, -1] = -0.5
        a[-2, -1] = 0.3
    b = np.zeros((order, 1))
    b[-1, 0] = 0.4
    return LinearDeckModel(a, b)


def _reference_update(particles, weights, a_d, l_d, noise, z, obs_var, uniform):
    """One bootstrap-filter step written independently in NumPy: propagate, multiply the
    weights by the Gaussian likelihood of the heave (a weight below 1e-300 counted as
    1e-300), normalise, and resample systematically when ESS < N/2."""
    n = particles.shape[0]
    moved = particles @ a_d.T + noise @ l_d.T
    log_w = np.log(np.maximum(weights, 1e-300)) - 0.5 * (z - moved[:, 0]) ** 2 / obs_var
    w = np.exp(log_w - log_w.max())
    w /= w.sum()
    if 1.0 / np.sum(w**2) < 0.5 * n:
        positions = (uniform + np.arange(n)) / n
        ancestors = np.minimum(np.searchsorted(np.cumsum(w), positions, side="right"), n - 1)
        return moved[ancestors], np.full(n, 1.0 / n), True
    return moved, w, False


@pytest.mark.parametrize("bit_generator", [np.random.PCG64, np.random.SFC64])
@pytest.mark.parametrize("order", [2, 3, 4])
def test_particle_filter_update_is_the_bootstrap_step_written_in_numpy(order, bit_generator):
    """Twenty updates of the compiled filter (the 2-state model's written-out propagation,
    or the any-order one) against the same step in NumPy from the same state and the same
    draws (a copy of the stream drawn by NumPy's Generator): particles, weights and
    log-weights to round-off, through steps that resample and steps that do not, with
    observations near and far and lost ones (``None``: the likelihood is flat, the weights
    only carried), from two kinds of bit generator."""
    model = DeckHeaveModel(wave_height_m=3.0) if order == 2 else _oscillators(order)
    rng = np.random.Generator(bit_generator(order))
    pf = ParticleDeckPredictor(model, DT, 0.05, 300, rng)
    # A full noise matrix (every model's own is lower-triangular): each term of L_d counts.
    pf.l_d[:] += 0.2 * np.abs(pf.l_d).max() * np.random.default_rng(10).random(pf.l_d.shape)
    a_d, l_d = pf.a_d.copy(), pf.l_d.copy()
    observations = 0.4 * np.sin(0.3 * np.arange(20)) + np.where(np.arange(20) % 7 == 3, 0.5, 0.0)
    resampled = []
    for k, z in enumerate(observations):
        lost = k % 5 == 4  # a dropout: propagate only
        twin = copy.deepcopy(pf.rng)
        noise = twin.standard_normal(pf.particles.shape)
        uniform = twin.random()
        expected = _reference_update(pf.particles, pf.weights, a_d, l_d, noise, 0.0 if lost else z,
                                     np.inf if lost else pf.obs_var, uniform)  # fmt: skip
        pf.update(None if lost else float(z))
        np.testing.assert_allclose(pf.particles, expected[0], rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(pf.weights, expected[1], rtol=1e-11, atol=1e-300)
        np.testing.assert_allclose(np.exp(pf.log_weights), pf.weights, rtol=1e-13, atol=0)
        resampled.append(expected[2])
    assert any(resampled) and not all(resampled)


def test_particle_filter_weight_floor_lets_a_far_particle_come_back():
    """A particle whose weight fell far below 1e-300 keeps a weight of 1e-300 (the floor).
    When the next observation sits on it and 691.5 nats from the others (equally weighted,
    together 1), it takes the weight ``w = 1e-300 / (1e-300 + e^{-691.5})`` = 0.6725, and
    systematic resampling gives it ``floor(N w)`` or ``ceil(N w)`` of the N places (33 or
    34 of 50); without the floor it would get none."""
    model = DeckHeaveModel(wave_height_m=1.0)
    n, far = 50, -691.5
    pf = ParticleDeckPredictor(model, DT, math.sqrt(-50.0 / far), n, np.random.default_rng(6))
    pf.particles[:] = 0.0
    pf.particles[0, 0] = 10.0
    pf.l_d[:] = 0.0  # no process noise, A_d held: the heave stays where it is set
    pf.a_d[:] = np.eye(2)
    pf.log_weights[:] = math.log(1.0 / (n - 1))
    pf.log_weights[0] = -2000.0  # far below the floor
    pf.weights[:] = np.exp(pf.log_weights)
    pf.update(10.0)  # the others are 10 m off: log-likelihood -691.5 against 0
    w = 1e-300 / (1e-300 + math.exp(far))
    copies = int(np.sum(pf.particles[:, 0] == 10.0))
    assert copies in (math.floor(n * w), math.ceil(n * w)), (copies, n * w)


def test_particle_filter_without_a_finite_likelihood_weights_the_particles_equally():
    """A NaN observation leaves no weight finite: the particles are kept (propagated) and
    weighted equally, never NaN."""
    pf = ParticleDeckPredictor(DeckHeaveModel(wave_height_m=1.0), DT, 0.05, 40,
                               np.random.default_rng(8))  # fmt: skip
    for z in (0.1, 0.2):
        pf.update(z)
    pf.update(math.nan)
    np.testing.assert_array_equal(pf.weights, np.full(40, 1 / 40))
    np.testing.assert_allclose(pf.log_weights, np.full(40, -math.log(40)), rtol=1e-15)
    assert np.all(np.isfinite(pf.particles))


@pytest.mark.parametrize("block", [None, 25])
def test_a_series_is_the_updates_one_by_one_on_its_block_of_draws(block, monkeypatch):
    """The pre-roll (``update_series``) draws a block's propagation noise in one call, then
    its resampling uniforms, and applies the bootstrap update to each observation in turn:
    where single updates given those numbers leave the filter. 60 updates in one block, or
    in blocks of 25, 25 and 10 (a series too long for one block)."""
    series, one = _pf(n=100), _pf(n=100)
    if block is not None:
        monkeypatch.setattr(predictors, "SERIES_BLOCK_VALUES", block * series._noise.size)
    observations = 0.5 * np.sin(0.1 * np.arange(60))
    twin = copy.deepcopy(series.rng)
    noise, uniforms = [], []
    for size in [60] if block is None else [25, 25, 10]:
        noise.append(twin.standard_normal((size, *one.particles.shape)))
        uniforms.append(twin.random(size))
    noise, uniforms = np.concatenate(noise), np.concatenate(uniforms)
    series.update_series(observations)
    for k, z in enumerate(observations):
        one._update(one.particles, one.log_weights, one.weights, one.a_d, one.l_d,
                    noise[k], z, one.obs_var, uniforms[k], one._idx, one._tmp)  # fmt: skip
    np.testing.assert_array_equal(series.particles, one.particles)
    np.testing.assert_array_equal(series.log_weights, one.log_weights)
    assert series.rng.random() == twin.random()  # the stream stands after the block
