"""Statistics for campaign reports: Wilson intervals, and bootstrap (BCa) or Student ``t``
intervals of a mean (of paired differences).

They come from SciPy: :func:`scipy.stats.binomtest` (``proportion_ci(method="wilson")``),
:func:`scipy.stats.bootstrap` (``method="BCa"``) and :data:`scipy.stats.t`. The functions
here only fix the conventions for the degenerate samples a campaign can produce, without
warnings.
"""

from __future__ import annotations

import numpy as np
from scipy.stats import binomtest, bootstrap
from scipy.stats import t as student_t

NAN = float("nan")


def wilson_interval(successes: int, trials: int, level: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of a binomial proportion (E. B. Wilson, JASA 22, 1927).

    ``p~ = (p + z^2/2n) / (1 + z^2/n)``, half-width
    ``z sqrt(p(1-p)/n + z^2/4n^2) / (1 + z^2/n)``, without continuity correction, as
    :meth:`scipy.stats.BinomTestResult.proportion_ci` computes it. Returns ``(nan, nan)``
    for no trials.

    Raises:
        ValueError: if ``successes`` is not in ``[0, trials]``.
    """
    if trials <= 0:
        return NAN, NAN
    if not 0 <= successes <= trials:
        raise ValueError(f"successes must be in [0, {trials}]; got {successes}")
    ci = binomtest(int(successes), int(trials)).proportion_ci(
        confidence_level=level, method="wilson"
    )
    return float(ci.low), float(ci.high)


def bootstrap_mean_interval(
    values: np.ndarray, rng: np.random.Generator, resamples: int = 4000, level: float = 0.95
) -> tuple[float, float, float]:
    """Mean and BCa bootstrap interval of the mean (for paired differences).

    Efron's bias-corrected and accelerated interval (Efron & Tibshirani 1993, ch. 14) from
    :func:`scipy.stats.bootstrap`. Non-finite values are dropped first. Returns
    ``(mean, low, high)``; the degenerate samples give, without warnings:

    * no value: ``(nan, nan, nan)``;
    * one value ``x``: ``(x, nan, nan)`` (one value says nothing about the spread);
    * ``n >= 2`` equal values ``x``: ``(x, x, x)`` (every resample has the mean ``x``).
    """
    values, degenerate = _finite_or_degenerate(values)
    if degenerate is not None:
        return degenerate
    result = bootstrap(
        (values,),
        np.mean,
        n_resamples=resamples,
        batch=1000,  # bounds the memory of the resamples and of the jackknife
        confidence_level=level,
        method="BCa",
        rng=rng,
    )
    low, high = result.confidence_interval
    return float(values.mean()), float(low), float(high)


def _finite_or_degenerate(values) -> tuple[np.ndarray, tuple[float, float, float] | None]:
    """The finite values, and the interval of a degenerate sample (none, one value, all
    equal) or ``None`` for a sample that needs the real computation."""
    values = np.asarray(values, dtype=float)
    values = values[np.isfinite(values)]
    if values.size == 0:
        return values, (NAN, NAN, NAN)
    if values.size < 2:
        return values, (float(values[0]), NAN, NAN)
    if np.all(values == values[0]):
        x = float(values[0])
        return values, (x, x, x)
    return values, None


def paired_t_interval(values: np.ndarray, level: float = 0.95) -> tuple[float, float, float]:
    """Mean and Student ``t`` interval of the mean, ``mean +/- t_{n-1} s / sqrt(n)``
    (``s``: the sample standard deviation; for paired differences this is the paired ``t``
    interval, Student 1908). Non-finite values are dropped first. Returns
    ``(mean, low, high)``; the degenerate samples give what
    :func:`bootstrap_mean_interval` gives (no value: all ``nan``; one value ``x``:
    ``(x, nan, nan)``; equal values ``x``: ``(x, x, x)``).
    """
    values, degenerate = _finite_or_degenerate(values)
    if degenerate is not None:
        return degenerate
    mean = float(values.mean())
    half = float(student_t.ppf(0.5 + level / 2, values.size - 1)) * float(
        values.std(ddof=1) / np.sqrt(values.size)
    )
    return mean, mean - half, mean + half
