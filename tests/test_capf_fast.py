"""The CAPF's fast path: resampling skipped where it cannot help, and only the
random numbers a solve reads drawn, in a fixed order.

The importance-sampling answer is recomputed independently: each drawn (projected) move is
rolled out directly by ``capf_oracles.held_move_neg_log_likelihood`` (no CAPF code), and its
weight is ``softmax(-nll)``; the control is the weighted mean of the moves.
"""

from __future__ import annotations

import numpy as np
import pytest

from capf_oracles import (
    PRESET,
    PROBLEM,
    TRIM,
    held_move_neg_log_likelihood,
    make_controller,
    observe,
    start_state,
)
from carrier_landing.control.capf.controller import CapfController
from carrier_landing.control.capf.kernel import resampling_stages

N, TEMPERATURE, HORIZON = 300, 2.0, 8


def _controller(skip, seed=4, jitter=(0.0,) * 6):
    settings = make_controller(N, (0.02, 0.04), TEMPERATURE, "genealogy", 0.5).settings
    settings = settings._replace(held_importance_sampling=skip)
    c = CapfController(
        settings, PROBLEM, PRESET.params, np.random.default_rng(seed), jitter, TEMPERATURE
    )
    c.reset(TRIM.control())
    return c


def test_held_move_without_jitter_is_exact_importance_sampling():
    """Threshold 0.5 with one held move: the skip never resamples, every stage's weights are
    softmax(-nll_t) of the drawn moves and the control is their weighted mean; the same
    solve without the skip resamples (so the test can tell the two apart)."""
    x0, deck, u_prev = start_state(1.0), np.zeros(HORIZON + 1), TRIM.control()
    c = _controller(skip=True)
    u, info = c.step(observe(x0, deck))
    moves = c.workspace.controls[1]
    assert info["num_resamples"] == 0
    for t in range(1, HORIZON + 1):
        nll = np.array(
            [held_move_neg_log_likelihood(x0, m, u_prev, deck, TEMPERATURE, t) for m in moves]
        )
        w = np.exp(-(nll - nll.min()))
        w /= w.sum()
        np.testing.assert_allclose(c.workspace.weights[t], w, rtol=1e-7, atol=1e-12)
    np.testing.assert_allclose(u, w @ moves, rtol=1e-9, atol=1e-12)
    assert info["ess_first_moves"] == pytest.approx(1.0 / np.sum(w * w), rel=1e-7)
    assert info["ess_min"] < 0.5 * N  # the ESS rule would have resampled
    _, info_resampled = _controller(skip=False).step(observe(x0, deck))
    assert info_resampled["num_resamples"] > 0


@pytest.mark.parametrize(
    "control_horizon, jitter, threshold, resampling, expected",
    [
        (1, 0.0, 0.5, "systematic", 0),  # every stage after the held move: skipped
        (3, 0.0, 0.5, "systematic", 2),  # stages after new moves only
        (8, 0.0, 0.5, "systematic", 7),
        (1, 0.01, 0.5, "systematic", 7),  # jitter draws at every stage
        (1, 0.0, 1.0, "multinomial", 7),  # threshold 1: Algorithm 1 as written
    ],
)
def test_uniforms_cover_exactly_the_stages_that_may_resample(
    control_horizon, jitter, threshold, resampling, expected
):
    c = make_controller(
        20, 0.01, 1.0, "genealogy", threshold, horizon=8, control_horizon=control_horizon,
        jitter=(jitter,) * 6, resampling=resampling,
    )  # fmt: skip
    assert resampling_stages(c.settings, jitter > 0) == expected
    assert c._uniforms.shape == (expected, 20 if resampling == "multinomial" else 1)


def test_a_step_draws_only_the_numbers_it_reads_in_the_documented_order():
    """Held move, no jitter, systematic: a step draws N x 2 normals for the moves and
    nothing else, and the drawn moves are ``u_prev + sigma z`` projected, in that order."""
    c = make_controller(40, (0.01, 0.02), 1.0, "genealogy", 0.5, seed=11, horizon=8)
    u_prev = TRIM.control()
    c.step(observe(start_state(), np.zeros(9), u_prev))
    reference = np.random.default_rng(11)
    z = reference.standard_normal((1, 40, 2))
    assert c.rng.bit_generator.state == reference.bit_generator.state
    np.testing.assert_allclose(
        c.workspace.raw_controls[1], u_prev + np.array([0.01, 0.02]) * z[0], rtol=1e-15
    )
