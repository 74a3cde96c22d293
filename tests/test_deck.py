"""Deck heave (Eqs. 3-4): discretisation, variance, spectrum, stationarity."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad_vec
from scipy.linalg import expm
from scipy.signal import welch

from carrier_landing.environment import lti
from carrier_landing.environment.deck import DeckHeaveModel, simulate_deck
from carrier_landing.environment.lti import discretize_exact, stationary_covariance


def test_noise_intensity_gives_quarter_wave_height_std():
    for height in (0.2, 1.0, 3.0):
        model = DeckHeaveModel(wave_height_m=height)
        # For g s / (s^2 + a s + d): var = N g^2 / (2 a) = 3 N, so N = H^2 / 48.
        assert model.noise_intensity == pytest.approx(height**2 / 48.0, rel=1e-10)
        assert np.sqrt(model.stationary_covariance()[0, 0]) == pytest.approx(height / 4.0)


G, A_DAMP, D_STIFF = 0.6, 0.06, 0.36  # Eq. (3): g, a, d


def _expm_closed_form(t):
    """``expm(A t)`` for ``A = [[0, 1], [-d, -a]]`` (eigenvalues ``-s +- i w``, ``s = a/2``,
    ``w = sqrt(d - s^2)``): ``e^{-s t} (cos(w t) I + sin(w t) / w (A + s I))``."""
    s = A_DAMP / 2.0
    w = np.sqrt(D_STIFF - s**2)
    a = np.array([[0.0, 1.0], [-D_STIFF, -A_DAMP]])
    return np.exp(-s * t) * (np.cos(w * t) * np.eye(2) + np.sin(w * t) / w * (a + s * np.eye(2)))


@pytest.mark.parametrize("dt", [0.02, 0.5, 3.0])
def test_exact_discretisation_matches_the_closed_form_and_the_integral(dt):
    """A_d against the closed-form exponential (not scipy's expm, not Van Loan), Q_d
    against the defining integral int_0^dt e^{As} B B' e^{A's} ds by adaptive quadrature."""
    a, b = DeckHeaveModel().matrices()
    a_d, q_d = discretize_exact(a, b, dt)
    np.testing.assert_allclose(a_d, _expm_closed_form(dt), rtol=1e-12, atol=1e-15)
    bb = b @ b.T

    def integrand(s):
        e = _expm_closed_form(s)
        return e @ bb @ e.T

    q_ref, _ = quad_vec(integrand, 0.0, dt, epsabs=1e-15, epsrel=1e-12)
    np.testing.assert_allclose(q_d, q_ref, rtol=1e-9, atol=1e-15)


def test_each_system_is_discretised_once_and_every_call_gets_new_arrays(monkeypatch):
    """The discretisation is computed once per ``(A, B, dt)`` (its ``expm`` wakes
    OpenBLAS's threads, which then spin beside a second process), keyed by every input,
    and every call gets arrays of its own: a caller writing into one changes no other."""
    calls = []

    def counted(m):
        calls.append(m.copy())
        return expm(m)

    monkeypatch.setattr(lti, "expm", counted)
    lti._discretized.cache_clear()
    a, b = DeckHeaveModel().matrices()
    first = discretize_exact(a, b, 0.05)
    second = discretize_exact(a.copy(), b.copy(), 0.05)
    assert len(calls) == 1
    for x, y in zip(first, second, strict=True):
        assert x is not y and x.flags.writeable and x.flags.c_contiguous
        np.testing.assert_array_equal(x, y)
    reference = [x.copy() for x in first]
    first[0][:] = 0.0
    first[1][:] = 0.0
    for x, y in zip(discretize_exact(a, b, 0.05), reference, strict=True):
        np.testing.assert_array_equal(x, y)
    # Every input is part of the key: Q_d scales with B B^T (2 B: 4 Q_d, the same A_d);
    # another A or dt is the closed form's (the system of the closed form, dt = 0.3).
    a_d, q_d = discretize_exact(a, 2.0 * b, 0.05)
    np.testing.assert_allclose(q_d, 4.0 * reference[1], rtol=1e-12)
    np.testing.assert_allclose(a_d, reference[0], rtol=1e-13)
    np.testing.assert_allclose(discretize_exact(a, b, 0.3)[0], _expm_closed_form(0.3), rtol=1e-12)
    stiffer = a.copy()
    stiffer[1, 0] -= 0.1
    assert not np.allclose(discretize_exact(stiffer, b, 0.05)[0], reference[0], rtol=1e-3)
    assert len(calls) == 4
    # B's entries, not a summary of them: B's rows swapped (the same sum) give Q_d with
    # its entries swapped; dt one ulp away is another system.
    swapped = discretize_exact(a, b[::-1], 0.05)[1]
    np.testing.assert_allclose(swapped[0, 0], discretize_exact(a, b[::-1].copy(), 0.05)[1][0, 0])
    assert not np.allclose(swapped, reference[1], rtol=1e-6)
    assert len(calls) == 5
    discretize_exact(a, b, np.nextafter(0.05, 1.0))
    assert len(calls) == 6
    # A run discretises two systems (the sea and the deck filter's model) again and again:
    # both stay cached.
    for _ in range(3):
        discretize_exact(a, b, 0.05)
        discretize_exact(stiffer, b, 0.05)
    assert len(calls) == 6


def test_discrete_covariance_is_invariant_under_the_transition():
    """P = A_d P A_d^T + Q_d for the stationary P (exact discretisation, any dt).

    P by hand from A P + P A' + B B' = 0 with B = [g, -g a]': the (1,1) entry gives
    p12 = -g^2 / 2 = -0.18, the (2,2) entry p22 = g^2 (a^2 + d) / (2 a) = 1.0908, and the
    (1,2) entry p11 = (p22 - a p12 - a g^2) / d = 3.0."""
    a, b = DeckHeaveModel().matrices()
    p = stationary_covariance(a, b)
    p12 = -(G**2) / 2.0
    p22 = G**2 * (A_DAMP**2 + D_STIFF) / (2.0 * A_DAMP)
    p11 = (p22 - A_DAMP * p12 - A_DAMP * G**2) / D_STIFF
    np.testing.assert_allclose(p, [[p11, p12], [p12, p22]], rtol=1e-10)
    assert (p11, p12, p22) == pytest.approx((3.0, -0.18, 1.0908))
    for dt in (0.02, 0.5):
        a_d, q_d = discretize_exact(a, b, dt)
        np.testing.assert_allclose(a_d @ p @ a_d.T + q_d, p, rtol=1e-9, atol=1e-12)


@pytest.mark.slow
def test_ensemble_variance_is_stationary_from_the_first_sample():
    model = DeckHeaveModel(wave_height_m=3.0)
    rng = np.random.default_rng(11)
    runs = 3000
    first, last = np.empty(runs), np.empty(runs)
    for i in range(runs):
        z, _ = simulate_deck(model, 0.5, 21, rng)
        first[i], last[i] = z[0], z[-1]
    target = (3.0 / 4.0) ** 2
    # Relative standard error of a variance from 3000 samples: sqrt(2/3000) = 2.6 %.
    assert np.var(first) == pytest.approx(target, rel=0.1)
    assert np.var(last) == pytest.approx(target, rel=0.1)


def test_spectrum_peaks_at_natural_frequency_and_matches_analytic_level():
    model = DeckHeaveModel(wave_height_m=1.0)
    dt = 0.25
    z, rate = simulate_deck(model, dt, 160_000, np.random.default_rng(5))
    f, pxx = welch(z, fs=1.0 / dt, nperseg=4096)
    f0 = np.sqrt(0.36) / (2 * np.pi)
    # Power-weighted centre of the half-power band (argmax alone jitters bin to bin).
    top = pxx > 0.5 * pxx.max()
    peak = np.sum(f[top] * pxx[top]) / np.sum(pxx[top])
    half_width = 0.06 / 2 / (2 * np.pi)  # half-power half-width of the resonance, Hz
    assert peak == pytest.approx(f0, abs=0.3 * half_width)
    assert f[np.argmax(pxx)] == pytest.approx(f0, abs=half_width)
    band = (f > 0.05) & (f < 0.3)
    ratio = pxx[band] / model.one_sided_psd(f[band])
    assert np.median(ratio) == pytest.approx(1.0, abs=0.15)
    assert np.var(z) == pytest.approx(1.0 / 16.0, rel=0.1)
    # The reported rate (x2) has variance 1.0908 N, close to omega0^2 var(z) = 1.08 N.
    assert np.var(rate) == pytest.approx(1.0908 * model.noise_intensity, rel=0.1)


def test_zero_wave_height_gives_a_still_deck():
    z, rate = simulate_deck(DeckHeaveModel(wave_height_m=0.0), 0.02, 100, np.random.default_rng(0))
    assert np.all(z == 0.0) and np.all(rate == 0.0)


def test_the_stationary_covariance_is_solved_once_and_handed_out_as_new_arrays():
    """Every call gives a new writeable array equal to SciPy's Lyapunov solution of the
    system (symmetrised); writing into one changes no later answer."""
    from scipy.linalg import solve_continuous_lyapunov

    a = np.array([[0.0, 1.0], [-0.9, -0.3]])
    b = np.array([0.0, 0.7])
    first = stationary_covariance(a, b)
    expected = solve_continuous_lyapunov(a, -np.outer(b, b))
    np.testing.assert_allclose(first, 0.5 * (expected + expected.T), rtol=1e-13)
    assert first.flags.writeable
    first[:] = 0.0
    second = stationary_covariance(a, b)
    assert second is not first
    np.testing.assert_allclose(second, 0.5 * (expected + expected.T), rtol=1e-13)
    # Another system is solved for itself (A -> 2 A halves P).
    np.testing.assert_allclose(stationary_covariance(2.0 * a, b) * 2.0, second, rtol=1e-12)
