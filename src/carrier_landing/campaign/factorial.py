"""A gap split into the parts each kind of knowledge is worth: a full two-level factorial
over ``k`` factors, flown on common random numbers, read two ways.

For run ``i`` let ``y_i(S)`` be its metric (RMSE, landing error) when the factors in ``S`` are
switched on (the truth given, the longer horizon taken). The **gap** of the run is
``y_i(none) - y_i(all)``.

* **Main effect** of factor ``f`` (Box, Hunter & Hunter, *Statistics for Experimenters*,
  2005, ch. 5): the mean over the ``2^(k-1)`` settings of the other factors of
  ``y(S) - y(S + f)``: what switching ``f`` on gains, averaged over the rest. Main effects
  do not add up to the gap where the factors interact.
* **Shapley part** of factor ``f`` (Shapley 1953; for an attribution of a difference, e.g.
  Owen, *SIAM/ASA J. Uncertainty Quantification* 2, 2014): the gain of switching ``f`` on,
  averaged over every order in which the ``k`` factors can be switched on::

      phi_f = sum_{S not containing f} |S|! (k - |S| - 1)! / k!  [y(S) - y(S + f)].

  The parts add up to the gap exactly (efficiency) and two factors that play the same role
  get the same part (symmetry), which is what "the gap split into parts" needs.

Both are linear in ``y``, so each run has its own effects and parts; their means over the
runs, with intervals over the runs, are the reported numbers (the runs are independent, the
cells of one run paired).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence

import numpy as np

Cell = frozenset  # the factors switched on
Values = Mapping[Cell, np.ndarray]  # cell -> the metric of each run, run i paired


def cells(factors: Sequence[str]) -> list[Cell]:
    """Every subset of ``factors``, from none to all (``2^k`` cells)."""
    names = list(factors)
    if len(set(names)) != len(names) or not names:
        raise ValueError(f"factors must be distinct names, at least one; got {names!r}")
    return [frozenset(c) for r in range(len(names) + 1) for c in itertools.combinations(names, r)]


def _check(values: Values, factors: Sequence[str]) -> int:
    missing = [sorted(c) for c in cells(factors) if c not in values]
    if missing:
        raise ValueError(f"the factorial needs every cell; missing {missing}")
    sizes = {np.shape(values[c]) for c in cells(factors)}
    if len(sizes) != 1:
        raise ValueError(f"every cell must hold the same runs; got shapes {sorted(sizes)}")
    return len(factors)


def main_effects(values: Values, factors: Sequence[str]) -> dict[str, np.ndarray]:
    """Per run, each factor's main effect as a gain ``y(S) - y(S + f)`` (module docstring).

    Args:
        values: cell -> the metric of each run (arrays of one shape, run ``i`` paired).
        factors: the factor names.
    """
    k = _check(values, factors)
    out = {}
    for f in factors:
        gains = [np.asarray(values[c], float) - np.asarray(values[c | {f}], float)
                 for c in cells(factors) if f not in c]  # fmt: skip
        out[f] = np.mean(gains, axis=0)
    assert len(out) == k
    return out


def shapley_parts(values: Values, factors: Sequence[str]) -> dict[str, np.ndarray]:
    """Per run, each factor's Shapley part of the gap ``y(none) - y(all)`` (module
    docstring); the parts of a run add up to its gap."""
    k = _check(values, factors)
    out = {}
    for f in factors:
        total = 0.0
        for c in cells(factors):
            if f in c:
                continue
            weight = math.factorial(len(c)) * math.factorial(k - len(c) - 1) / math.factorial(k)
            gain = np.asarray(values[c], float) - np.asarray(values[c | {f}], float)
            total = total + weight * gain
        out[f] = np.asarray(total, dtype=float)
    return out
