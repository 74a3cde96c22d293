"""SMC building blocks: weights, ESS, resampling unbiasedness, the softplus barrier."""

from __future__ import annotations

import math
from decimal import Decimal, localcontext

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from carrier_landing.kernel_cache import njit
from carrier_landing.smc import (
    effective_sample_size,
    multinomial_resample_array,
    normalize_log_weights,
    softplus_barrier,
    systematic_resample_array,
)
from carrier_landing.vecmath import FASTMATH


def test_normalize_log_weights_is_softmax_and_logsumexp():
    lw = np.array([-1000.0, -1001.0, -np.inf, -999.0])
    out = np.zeros(4)
    lse = normalize_log_weights(lw, out)
    finite = lw[np.isfinite(lw)]
    expected = np.exp(finite - finite.max())
    expected /= expected.sum()
    np.testing.assert_allclose(out[[0, 1, 3]], expected, rtol=1e-12)
    assert out[2] == 0.0
    assert lse == pytest.approx(-999.0 + math.log(np.exp(finite + 999.0).sum()))
    assert normalize_log_weights(np.full(3, -np.inf), np.zeros(3)) == -np.inf


def test_effective_sample_size_known_values():
    assert effective_sample_size(np.full(10, 0.1)) == pytest.approx(10.0)
    assert effective_sample_size(np.array([1.0, 0.0, 0.0])) == pytest.approx(1.0)
    assert effective_sample_size(np.array([0.25, 0.75])) == pytest.approx(1.0 / 0.625)
    # No weight at all: no effective sample (0, not the ESS of a single particle).
    assert effective_sample_size(np.zeros(4)) == 0.0


@pytest.mark.parametrize("scheme", ["systematic", "multinomial"])
def test_resampling_is_unbiased(scheme):
    rng = np.random.default_rng(0)
    w = rng.random(7)
    w /= w.sum()
    n, reps = 7, 20_000
    counts = np.zeros(n)
    for _ in range(reps):
        if scheme == "systematic":
            idx = systematic_resample_array(w, rng.random(), n)
        else:
            idx = multinomial_resample_array(w, np.sort(rng.random(n)))
        counts += np.bincount(idx, minlength=n)
    mean = counts / reps
    # E[number of copies of i] = N w_i; Monte Carlo error of the mean < 0.02 here.
    np.testing.assert_allclose(mean, n * w, atol=0.03)


def test_systematic_resampling_keeps_counts_within_one_of_expectation():
    w = np.array([0.5, 0.25, 0.125, 0.125])
    for u in np.linspace(0.0, 0.999, 17):
        counts = np.bincount(systematic_resample_array(w, u, 8), minlength=4)
        assert np.all(np.abs(counts - 8 * w) < 1.0 + 1e-12)


@given(st.floats(-50, 50), st.floats(0.1, 100), st.floats(0.1, 100))
@settings(max_examples=200, deadline=None)
def test_softplus_barrier_matches_definition(s, alpha, beta):
    value = softplus_barrier(s, alpha, beta)
    z = beta * s
    if z < 30:
        assert value == pytest.approx(math.log1p(math.exp(z)) / alpha, rel=1e-12, abs=1e-300)
    assert value >= 0.0
    if s > 0:
        assert value >= beta * s / alpha - 1e-12


def test_log_weights_are_shifted_by_their_maximum_wherever_it_stands():
    """The shift must be the largest finite log-weight, not the last one seen: with the
    maximum first, a shift by the last value would overflow exp() to inf."""
    lw = np.array([-999.0, -1000.0, np.nan, -1.0e4])
    out = np.zeros(4)
    lse = normalize_log_weights(lw, out)
    expected = np.array([1.0, math.exp(-1.0), 0.0, 0.0]) / (1.0 + math.exp(-1.0))
    np.testing.assert_allclose(out, expected, rtol=1e-12, atol=1e-300)
    assert lse == pytest.approx(-999.0 + math.log1p(math.exp(-1.0)))


@pytest.mark.parametrize("scheme", ["systematic", "multinomial"])
def test_resampling_never_indexes_past_the_last_particle(scheme):
    """Weights whose running sum stays below the sampling points (round-off, or a sum short
    of one) must still give ancestors in 0..N-1: the last particle absorbs the remainder."""
    weights = np.array([0.2, 0.3])  # sums to 0.5: every point above 0.5 is past the end
    if scheme == "systematic":
        idx = systematic_resample_array(weights, 0.99, 6)
    else:
        idx = multinomial_resample_array(weights, np.array([0.1, 0.4, 0.6, 0.8, 0.95, 0.999]))
    assert idx.min() >= 0 and idx.max() == 1
    assert np.all(np.diff(idx) >= 0)


@njit(cache=True)
def _blocks_in_a_kernel(lw, g):
    out = np.empty(lw.shape[0])
    lse = normalize_log_weights(lw, out)
    return lse, effective_sample_size(out), softplus_barrier(g, 10.0, 10.0)


def test_building_blocks_compile_inside_kernels():
    """The blocks are meant to be inlined into Numba kernels (the CAPF, the deck particle
    filter): compiled there they give what they give in Python."""
    lw = np.array([-1.0, -2.0, -0.5])
    got = _blocks_in_a_kernel(lw, 0.05)
    out = np.empty(3)
    expected = (
        normalize_log_weights(lw, out),
        effective_sample_size(out),
        softplus_barrier(0.05, 10.0, 10.0),
    )
    np.testing.assert_allclose(got, expected, rtol=1e-14)


@njit(cache=True, fastmath=FASTMATH)
def _normalised_in_a_kernel(lw):
    """The CAPF kernel's use: compiled under its fast-math flags."""
    out = np.full(lw.shape[0], -1.0)
    return normalize_log_weights(lw, out), out


def test_compiled_weights_are_a_softmax_to_a_few_ulp_over_a_wide_spread():
    """Compiled (where the exponentials are ``vecmath.exp``), under the CAPF's fast-math
    flags: the weights against a softmax in 50-digit decimals, for log-weights spread over
    700 nats (weights from 1 down to subnormal) with +inf, -inf and NaN among them (no
    weight for those: an infinite log-weight is not a weight). Each weight has one
    exponential (1 ulp, 2.2e-16), the sum (dominated by the largest term, 1: two
    half-ulps) and a division (half an ulp): rtol 6e-16 where the weight is normal (the
    code's worst here: 2.1e-16)."""
    rng = np.random.default_rng(8)
    lw = np.concatenate([[0.0], -rng.uniform(0.0, 700.0, 60), rng.normal(0.0, 1.0, 3)])
    lw = np.concatenate([lw, [np.inf, -np.inf, np.nan]])
    finite = lw[np.isfinite(lw)]
    # The shifts as the kernel forms them, in double (exp's condition number is |x|: the
    # shift's own rounding would otherwise count, 2e-14 relative at x = -200).
    top = float(finite.max())
    with localcontext(prec=50):
        terms = [Decimal(float(v - top)).exp() for v in finite]
        total = sum(terms)
        expected = np.zeros(lw.size)
        expected[np.isfinite(lw)] = [float(t / total) for t in terms]
        log_total = float(total.ln())
    lse, out = _normalised_in_a_kernel(lw)
    assert np.all(out[~np.isfinite(lw)] == 0.0)
    normal = expected > 1e-300
    np.testing.assert_allclose(out[normal], expected[normal], rtol=6e-16)
    assert lse == pytest.approx(top + log_total, rel=1e-15)
