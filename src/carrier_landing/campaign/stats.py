"""Statistics for campaign reports: Wilson intervals, bootstrap (BCa) or Student ``t``
intervals of a mean (of paired differences), the paired tests behind them (exact McNemar
for success, the paired ``t`` test for a metric) and Holm's correction for a family of them.

They come from SciPy: :func:`scipy.stats.binomtest` (``proportion_ci(method="wilson")``,
and the exact McNemar test as a binomial test of the discordant pairs),
:func:`scipy.stats.bootstrap` (``method="BCa"``) and :data:`scipy.stats.t` (the ``t``
interval and the paired ``t`` test's p-value). The functions here fix the conventions for
the degenerate samples a campaign can produce, without warnings; Holm's step-down rule is
written out (SciPy has none; it is four lines).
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


def mcnemar_exact(only_first: int, only_second: int) -> float:
    """Two-sided exact McNemar p-value of paired successes (McNemar 1947): of the
    discordant pairs (one succeeded, the other not), ``only_first`` favour the first; under
    equal success rates each discordant pair favours either with probability 1/2, so the
    p-value is the binomial test's. No discordant pair: 1.

    Raises:
        ValueError: for a negative count.
    """
    if only_first < 0 or only_second < 0:
        raise ValueError(f"discordant counts must be >= 0; got {only_first}, {only_second}")
    n = int(only_first) + int(only_second)
    return 1.0 if n == 0 else float(binomtest(int(only_first), n, 0.5).pvalue)


def paired_t_pvalue(values: np.ndarray) -> float:
    """Two-sided p-value of the paired ``t`` test that the mean difference is 0 (non-finite
    values dropped): ``nan`` below two values, 1 for differences all 0, 0 for equal nonzero
    differences."""
    values, degenerate = _finite_or_degenerate(values)
    if degenerate is not None:
        if values.size < 2:
            return NAN
        return 1.0 if values[0] == 0.0 else 0.0
    sd = float(values.std(ddof=1))
    if sd == 0.0:  # equal to round-off: the statistic is infinite (or 0/0 for zeros)
        return 1.0 if values.mean() == 0.0 else 0.0
    t = float(values.mean()) / (sd / np.sqrt(values.size))
    return float(2.0 * student_t.sf(abs(t), values.size - 1))


def holm(pvalues) -> np.ndarray:
    """Holm's step-down adjusted p-values (Holm 1979): with the ``m`` finite p-values sorted,
    ``p~_(i) = max_{j <= i} min(1, (m - j + 1) p_(j))``; a claim whose adjusted value is
    below ``a`` keeps the family-wise error rate at ``a``. ``nan`` entries stay ``nan`` and
    do not count in ``m``."""
    p = np.asarray(pvalues, dtype=float)
    out = np.full(p.shape, np.nan)
    finite = np.flatnonzero(np.isfinite(p))
    m = finite.size
    if m == 0:
        return out
    order = finite[np.argsort(p[finite], kind="stable")]
    scaled = np.minimum(1.0, (m - np.arange(m)) * p[order])
    out[order] = np.maximum.accumulate(scaled)
    return out
