"""FFBSm and genealogy against the exact smoothing marginal of a near-linear-Gaussian
virtual system: per-step moves, state jitter, inactive constraints.

The answer is computed without sequential Monte Carlo (``capf_oracles.
first_move_marginal_mean``: Gaussian conditioning on the finite-difference quadratic model
of the path likelihood, corrected by plain importance sampling). The tolerance is a
t-interval over independent repetitions of the CAPF (different seeds), combined with the
oracle's own standard error; nothing is taken from the implementation's diagnostics.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import t as student_t

from capf_oracles import TRIM, WIND, first_move_marginal_mean, make_controller, start_state

HORIZON = 4
STD = (0.03, 0.1)
JITTER = (0.01, 0.01, 0.025, 0.025, 2.5e-4, 2.5e-3)
TEMPERATURE = 10.0
REPETITIONS = 8
X0 = start_state(dh=0.3)


@pytest.fixture(scope="module")
def marginals():
    smooth = first_move_marginal_mean(X0, STD, JITTER, HORIZON, TEMPERATURE, samples=60_000)
    filtered = first_move_marginal_mean(
        X0, STD, JITTER, HORIZON, TEMPERATURE, stages=1, samples=60_000, seed=1
    )
    # The importance-sampling correction is small: the quadratic model is close.
    assert smooth[2] > 0.5 * 60_000 and filtered[2] > 0.5 * 60_000
    return smooth, filtered


def _first_move_increments(smoother, threshold, resampling, n=2000):
    out = []
    for seed in range(REPETITIONS):
        c = make_controller(
            n, STD, TEMPERATURE, smoother, threshold, seed=100 + seed, horizon=HORIZON,
            control_horizon=HORIZON, jitter=JITTER, resampling=resampling,
        )  # fmt: skip
        u, info = c.step(X0, np.zeros(HORIZON + 1), WIND)
        assert info["fallback"] == 0.0
        out.append((u[0] - TRIM.control()[0]) / STD[0])
        if threshold == 1.0:
            assert info["num_resamples"] == HORIZON - 1  # Algorithm 1: every step but the last
    return np.array(out)


@pytest.mark.parametrize(
    "smoother, threshold, resampling",
    [
        ("ffbsm", 0.0, "systematic"),
        ("ffbsm", 1.0, "systematic"),
        ("ffbsm", 1.0, "multinomial"),
        ("genealogy", 1.0, "systematic"),
    ],
)
def test_first_move_is_the_smoothing_marginal_mean(marginals, smoother, threshold, resampling):
    (smooth, smooth_se, _), (filtered, _, _) = marginals
    est = _first_move_increments(smoother, threshold, resampling)
    se = np.sqrt(est.var(ddof=1) / REPETITIONS + smooth_se**2)
    q = student_t.ppf(0.9995, REPETITIONS - 1)
    assert abs(est.mean() - smooth) < q * se, (est.mean(), smooth, se)
    # The test can tell smoothing from filtering (a smoother without its transition density
    # returns the filtering weights of the first step).
    assert abs(smooth - filtered) > 2 * q * se
