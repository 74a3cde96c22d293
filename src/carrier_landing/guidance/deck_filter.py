"""The deck particle filter's compiled kernels (paper Section 3.1): one bootstrap update
(propagate, weight, resample) and a series of them, the
weighted mean and its propagation by ``A_d``. The predictors that call them are in
:mod:`carrier_landing.guidance.predictors`."""

from __future__ import annotations

import math

import numpy as np

from carrier_landing.kernel_cache import njit
from carrier_landing.smc import effective_sample_size, normalize_log_weights, systematic_resample
from carrier_landing.vecmath import FASTMATH


@njit(cache=True, error_model="numpy")
def propagate_mean(a_d, mean, steps, out):
    """Heave of ``A_d^j mean`` for ``j = 0..steps`` (sums in index order)."""
    n = mean.shape[0]
    m = mean.copy()
    nxt = np.empty(n)
    out[0] = m[0]
    for j in range(1, steps + 1):
        for i in range(n):
            acc = a_d[i, 0] * m[0]
            for c in range(1, n):
                acc += a_d[i, c] * m[c]
            nxt[i] = acc
        m[:] = nxt
        out[j] = m[0]
    return out


# A weight below this counts as this (in the log domain: its logarithm), so that a
# particle far from every observation so far can still come back.
WEIGHT_FLOOR = 1e-300
_LOG_WEIGHT_FLOOR = math.log(WEIGHT_FLOOR)


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def propagate_two(particles, a_d, l_d, noise):
    """``x <- A_d x + L_d eta`` for every particle of a 2-state model (Eq. 4's step),
    written out so that the loop vectorises; the sums in index order."""
    a00, a01, a10, a11 = a_d[0, 0], a_d[0, 1], a_d[1, 0], a_d[1, 1]
    l00, l01, l10, l11 = l_d[0, 0], l_d[0, 1], l_d[1, 0], l_d[1, 1]
    for i in range(particles.shape[0]):
        x0, x1, e0, e1 = particles[i, 0], particles[i, 1], noise[i, 0], noise[i, 1]
        particles[i, 0] = a00 * x0 + a01 * x1 + l00 * e0 + l01 * e1
        particles[i, 1] = a10 * x0 + a11 * x1 + l10 * e0 + l11 * e1


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def propagate_columns(particles, a_d, l_d, noise, tmp):
    """``x <- A_d x + L_d eta`` for every particle of a model of any order, one state
    component at a time over all particles (the inner loops run over particles and
    vectorise); the sums in index order, through ``tmp``."""
    n, dim = particles.shape
    for r_ in range(dim):
        a0 = a_d[r_, 0]
        for i in range(n):
            tmp[i, r_] = a0 * particles[i, 0]
        for c in range(1, dim):
            a = a_d[r_, c]
            for i in range(n):
                tmp[i, r_] += a * particles[i, c]
        for c in range(dim):
            l_rc = l_d[r_, c]
            for i in range(n):
                tmp[i, r_] += l_rc * noise[i, c]
    particles[:] = tmp


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def pf_update(particles, log_weights, weights, a_d, l_d, noise, observation, obs_var,
               uniform, idx, tmp):  # fmt: skip
    """Propagate, weight and (when ESS < N/2) resample the deck particles in place.

    The filter's state is the normalised log-weights (``log_weights``), kept between
    updates so that no logarithm is taken per particle; ``weights`` are their exponentials
    (``smc.normalize_log_weights``, vectorised). A likelihood that leaves no weight finite
    (a NaN observation) leaves the particles equally weighted."""
    n = particles.shape[0]
    half_precision = 0.5 / obs_var
    if particles.shape[1] == 2:
        propagate_two(particles, a_d, l_d, noise)
    else:
        propagate_columns(particles, a_d, l_d, noise, tmp)
    for i in range(n):  # the Gaussian likelihood of the heave (vectorised)
        r = observation - particles[i, 0]
        log_weights[i] = max(log_weights[i], _LOG_WEIGHT_FLOOR) - half_precision * (r * r)
    log_total = normalize_log_weights(log_weights, weights)
    if not (log_total > -np.inf and log_total < np.inf):
        _equal_weights(log_weights, weights)
        return
    for i in range(n):
        log_weights[i] -= log_total
    if effective_sample_size(weights) < 0.5 * n:
        systematic_resample(weights, uniform, idx)
        for i in range(n):
            for c in range(particles.shape[1]):
                tmp[i, c] = particles[idx[i], c]
        particles[:] = tmp
        _equal_weights(log_weights, weights)


@njit(cache=True, error_model="numpy")
def _equal_weights(log_weights, weights):
    """Every particle weighted ``1 / N`` (after resampling, or when no weight is finite)."""
    n = weights.shape[0]
    weights[:] = 1.0 / n
    log_weights[:] = -math.log(n)


@njit(cache=True, error_model="numpy")
def pf_series(particles, log_weights, weights, a_d, l_d, noise, observations, obs_var,
              uniforms, idx, tmp):  # fmt: skip
    """:func:`pf_update` with each of ``observations`` in turn (the pre-roll), update ``k``
    with the propagation noise ``noise[k]`` and the resampling uniform ``uniforms[k]``."""
    for k in range(observations.shape[0]):
        pf_update(particles, log_weights, weights, a_d, l_d, noise[k], observations[k],
                  obs_var, uniforms[k], idx, tmp)  # fmt: skip


@njit(cache=True, error_model="numpy")
def weighted_mean(weights, particles, out):
    """``sum_i w_i x_i`` (summed in particle order)."""
    for c in range(particles.shape[1]):
        acc = 0.0
        for i in range(particles.shape[0]):
            acc += weights[i] * particles[i, c]
        out[c] = acc
    return out


@njit(cache=True, error_model="numpy")
def pf_predict(weights, particles, a_d, steps, out):
    """The heave of ``A_d^j`` times the weighted mean, ``j = 0..steps``, into ``out``
    (returns nothing: a returned array would be boxed at every call)."""
    mean = weighted_mean(weights, particles, np.empty(particles.shape[1]))
    propagate_mean(a_d, mean, steps, out)
