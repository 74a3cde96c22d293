"""Sequential Monte Carlo building blocks (HOUSE_STYLE habit 5), usable on their own.

All are Numba-compilable and work in the log domain where weights are formed.
"""

from __future__ import annotations

import math

import numpy as np
from numba.extending import register_jitable

from carrier_landing import vecmath as vm
from carrier_landing.kernel_cache import njit


@register_jitable
def normalize_log_weights(log_weights, out):
    """Write normalised weights ``exp(lw - logsumexp(lw))`` into ``out``.

    Returns ``logsumexp(lw)``; ``-inf`` (and ``out`` untouched) when no weight is finite.
    """
    n = log_weights.shape[0]
    top = -np.inf
    for i in range(n):
        v = log_weights[i]
        if v > top and vm.isfinite(v):
            top = v
    if top == -np.inf:
        return -np.inf
    total = 0.0
    for i in range(n):
        v = log_weights[i]
        e = vm.exp(v - top) if vm.isfinite(v) else 0.0
        out[i] = e
        total += e
    for i in range(n):
        out[i] /= total
    return top + math.log(total)


@register_jitable
def effective_sample_size(weights):
    """``1 / sum(w^2)`` of normalised weights."""
    s = 0.0
    for i in range(weights.shape[0]):
        s += weights[i] * weights[i]
    return 1.0 / s if s > 0.0 else 0.0


@register_jitable
def systematic_resample(weights, uniform, out):
    """Systematic resampling with one uniform draw in [0, 1); ancestor indices into ``out``."""
    n = weights.shape[0]
    m = out.shape[0]
    cumulative = weights[0]
    i = 0
    for j in range(m):
        point = (j + uniform) / m
        while point > cumulative and i < n - 1:
            i += 1
            cumulative += weights[i]
        out[j] = i


@register_jitable
def multinomial_resample(weights, sorted_uniforms, out):
    """Multinomial resampling by inverse CDF of sorted uniforms in [0, 1)."""
    n = weights.shape[0]
    cumulative = weights[0]
    i = 0
    for j in range(out.shape[0]):
        while sorted_uniforms[j] > cumulative and i < n - 1:
            i += 1
            cumulative += weights[i]
        out[j] = i


@register_jitable(**vm.INLINE_OPTIONS)
def softplus_barrier(s, alpha, beta):
    """The paper's Eq. (33), ``phi(s) = ln(1 + exp(beta s)) / alpha``, overflow-safe.

    Near zero for ``s << 0`` (feasible), about ``(beta / alpha) s`` when violated.
    """
    return vm.softplus(beta * s) / alpha


@njit(cache=True)
def systematic_resample_array(weights, uniform, size):
    """Array-returning wrapper of :func:`systematic_resample` (for tests and scripts)."""
    out = np.empty(size, dtype=np.int64)
    systematic_resample(weights, uniform, out)
    return out


@njit(cache=True)
def multinomial_resample_array(weights, sorted_uniforms):
    out = np.empty(sorted_uniforms.shape[0], dtype=np.int64)
    multinomial_resample(weights, sorted_uniforms, out)
    return out
