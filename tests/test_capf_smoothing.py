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

from capf_oracles import (
    TRIM,
    first_move_marginal_mean,
    make_controller,
    observe,
    start_state,
)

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
        u, info = c.step(observe(X0, np.zeros(HORIZON + 1)))
        assert info["fallback"] == 0.0
        out.append((u - TRIM.control()) / np.array(STD))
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
    se = np.sqrt(est.var(axis=0, ddof=1) / REPETITIONS + smooth_se**2)
    q = student_t.ppf(0.9995, REPETITIONS - 1)
    # Both channels (their sampling std differ: a density that mixes them up is seen).
    assert np.all(np.abs(est.mean(axis=0) - smooth) < q * se), (est.mean(axis=0), smooth, se)
    # The test can tell smoothing from filtering (a smoother without its transition density
    # returns the filtering weights of the first step).
    assert abs(smooth[0] - filtered[0]) > 2 * q * se[0]


@pytest.mark.parametrize("moves", [3, 1])
@pytest.mark.parametrize("jitter", [JITTER, (0.0,) * 6, (0.01, 0.0, 0.025, 0.0, 2.5e-4, 0.0)])
def test_ffbsm_weights_are_eqs_26_28_on_the_particle_system(jitter, moves):
    """The backward pass written out from the paper's Eqs. 26-28 (with the index fix of
    docs/control.md) on the particles the forward pass produced: ``W_{t|H}^i = W_t^i sum_j
    W_{t+1|H}^j K(i, j) / sum_l W_t^l K(l, j)``, with ``K(i, j)`` the Gaussian density of
    particle j's jittered state around particle i's state times that of j's *raw* draw around
    i's *projected* move, each channel with its own std. An input box just above trim makes
    the projection move many draws, so raw and projected moves differ. Without jitter the
    state factor is a Dirac: 1 where the jittered state equals the parent's, else 0 (per
    component: a component without jitter is a Dirac factor among Gaussian ones). With one
    move (``moves = 1``) the later steps hold it, and the move factor is a Dirac too: 1
    where particle j holds particle i's move, else 0."""
    from capf_oracles import PROBLEM

    n, horizon, std = 40, 3, np.array([0.02, 0.05])
    narrow = PROBLEM._replace(delta_e_max=TRIM.delta_e + 0.01, delta_t_max=TRIM.delta_t + 0.03)
    c = make_controller(
        n, std, 5.0, "ffbsm", 0.5, seed=8, horizon=horizon, control_horizon=moves,
        jitter=jitter, problem=narrow,
    )  # fmt: skip
    c.step(observe(X0, np.zeros(horizon + 1)))
    ws = c.workspace
    X, XT, UC, UR, LW = ws.states, ws.jittered_states, ws.controls, ws.raw_controls, ws.weights
    assert (UR[1] != UC[1]).any(axis=1).mean() > 0.3
    jitter = np.array(jitter)
    smoothed = LW[horizon].copy()
    for t in range(horizon - 1, 0, -1):
        # log K[l, j]: particle l at t -> particle j at t + 1.
        diff = XT[t + 1][None, :, :] - X[t][:, None, :]
        noisy = jitter > 0.0
        log_state = -0.5 * ((diff[:, :, noisy] / jitter[noisy]) ** 2).sum(axis=2)
        exact = (diff[:, :, ~noisy] == 0.0).all(axis=2)
        log_state = np.where(exact, log_state, -np.inf)
        if t < moves:
            du = (UR[t + 1][None, :, :] - UC[t][:, None, :]) / std
            log_k = log_state - 0.5 * (du**2).sum(axis=2)
        else:  # the move held: particle j's move is particle l's
            held = (UC[t + 1][None, :, :] == UC[t][:, None, :]).all(axis=2)
            log_k = np.where(held, log_state, -np.inf)
        k = np.exp(log_k - log_k.max(axis=0, keepdims=True))
        denom = LW[t] @ k  # sum_l W_t^l K(l, j)
        smoothed = LW[t] * (k @ (smoothed / denom))
        smoothed /= smoothed.sum()
    np.testing.assert_allclose(ws.smoothed, smoothed, rtol=1e-9, atol=1e-14)
