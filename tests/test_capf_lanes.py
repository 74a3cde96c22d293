"""The CAPF stage's cost pass over the lanes (``capf.lanes.cost_and_penalty``): the stage cost and
the barrier penalty summed term by term, a pair's term left out only where it vanishes for
every particle of the pass.

The expected penalty is Eq. 33 summed over every state margin (and the input margins
with soft inputs) by the oracle of ``capf_oracles``, which has no cut-off and no pairing:
the kernel's cut-off drops terms below ``1.2e-7 / alpha^2 = 1.2e-9`` each (18 margins at
most, so 2.2e-8 in all); a term left out wrongly is 1e-6 to 1e-2 in the states below.
"""

from __future__ import annotations

import numpy as np
import pytest

from capf_oracles import PRESET, PROBLEM, WIND, barrier_square, make_controller, start_state
from carrier_landing.control.capf.lanes import LANE_ROWS, cost_and_penalty
from carrier_landing.control.problem import input_margins, state_margins
from carrier_landing.control.rollout import barrier_sum, stage_cost_penalty
from carrier_landing.kernel_cache import njit
from carrier_landing.vecmath import FASTMATH

ALPHA, BETA = 14.0, 10.0  # alpha > beta: either taken for the other in a pass shows
N = 16
CUT_OFF_SLACK = 18 * 1.2e-9


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def _compiled_pass(settings, problem, aircraft, lanes, start, stop, wind_x, wind_h):
    cost_and_penalty(settings, problem, aircraft, lanes, start, stop, 0.0, wind_x, wind_h)


def _cost_pass(settings, lanes, n, wind_x, wind_h, problem=PROBLEM, start=0):
    _compiled_pass(settings, problem, PRESET.params, lanes, start, n, wind_x, wind_h)


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def _compiled_columns(settings, problem, aircraft, lanes, n, wind_x, wind_h, out):
    for j in range(n):
        state = (lanes[0, j], lanes[1, j], lanes[2, j], lanes[3, j], lanes[4, j], lanes[5, j])
        control = (lanes[6, j], lanes[7, j])
        previous = (lanes[8, j], lanes[9, j])
        out[0, j], out[1, j] = stage_cost_penalty(
            settings, problem, aircraft, state, control, previous, 0.0, wind_x, wind_h
        )
    return out


def _column_by_column(settings, lanes, n, wind_x, wind_h, out, problem=PROBLEM):
    """``stage_cost_penalty`` of each column on its own (the particle-by-particle path)."""
    return _compiled_columns(settings, problem, PRESET.params, lanes, n, wind_x, wind_h, out)


def _oracle_penalty(lanes, j, soft, beta=BETA):
    state = tuple(lanes[:6, j])
    margins = list(state_margins(state, *WIND, PROBLEM))
    if soft:
        margins += input_margins(tuple(lanes[6:8, j]), tuple(lanes[8:10, j]), PROBLEM)
    return sum(barrier_square(g, ALPHA, beta) for g in margins)


def _lanes(columns):
    """Lanes holding ``columns`` (state, control, previous control) and garbage in every
    row the pass must write (the cost, the penalty, the pairs' rows)."""
    lanes = np.full((LANE_ROWS, N), 123.0)
    for j, (x, u, previous) in enumerate(columns):
        lanes[:6, j], lanes[6:8, j], lanes[8:10, j] = x, u, previous
    return lanes


def _approach(n=N):
    """States near the glide slope at the trim control: only the speed and heave-velocity
    pairs' terms count (u at ~0.7 of its limit, w at ~0.3)."""
    trim = (PROBLEM.delta_e_trim, PROBLEM.delta_t_trim)
    return [(start_state(0.2 * j - 1.0), trim, trim) for j in range(n)]


def _slow(n=N):
    """States at 10 m/s, level and still: every pair's term vanishes (beta g < -8)."""
    trim = (PROBLEM.delta_e_trim, PROBLEM.delta_t_trim)
    return [(np.array([-500.0, 30.0, 10.0, 0.0, 0.0, 0.0]), trim, trim) for _ in range(n)]


def _with(columns, j, **changes):
    """``columns`` with state components of column ``j`` changed (by index name)."""
    index = dict(u=2, w=3, theta=4, q=5)
    x, u, previous = columns[j]
    x = x.copy()
    for name, value in changes.items():
        x[index[name]] = value
    columns = list(columns)
    columns[j] = (x, u, previous)
    return columns


CASES = {
    "approach": _approach(),
    "every term vanishing": _slow(),
    "one particle near the pitch-rate limit": _with(_approach(), 3, q=0.9),
    "one particle near the pitch limit, another past the heave-velocity limit": _with(
        _with(_approach(), 6, theta=0.33), 11, w=16.0
    ),
    "one slow particle among approaching ones": _with(_slow(), 9, u=70.0, q=-0.95),
    "the first particle alone near the pitch-rate limit": _with(_approach(), 0, q=0.9),
    "the last particle alone near the pitch limit": _with(_approach(), N - 1, theta=0.33),
    "slow, at 30 m/s: the speed term small but counting": [
        (x + [0.0, 0.0, 20.0, 0.0, 0.0, 0.0], u, p) for x, u, p in _slow()
    ],
}


def _settings(improved=True, paired=True):
    settings = make_controller(N, (0.02, 0.04), 2.0, improved=improved).settings
    assert settings.paired_state_barrier and settings.barrier_beta == BETA
    return settings._replace(paired_state_barrier=paired, barrier_alpha=ALPHA)


@pytest.mark.parametrize("improved", [True, False], ids=["hard inputs", "soft inputs"])
@pytest.mark.parametrize("paired", [True, False], ids=["paired", "every margin"])
@pytest.mark.parametrize("name", list(CASES))
def test_the_cost_pass_sums_every_term_that_counts(name, paired, improved):
    settings = _settings(improved, paired)
    columns = CASES[name]
    if not improved:  # soft inputs: one move past the elevator's box, one past its step
        trim = columns[0][1]
        columns = list(columns)
        columns[2] = (columns[2][0], (PROBLEM.delta_e_max + 0.01, trim[1]), trim)
        columns[5] = (columns[5][0], (trim[0] + 2 * PROBLEM.delta_e_step_max, trim[1]), trim)
    lanes = _lanes(columns)
    alone = _column_by_column(settings, lanes, N, *WIND, np.empty((2, N)))
    _cost_pass(settings, lanes, N, *WIND)
    np.testing.assert_allclose(lanes[10], alone[0], rtol=1e-13)
    expected = [_oracle_penalty(lanes, j, soft=not improved) for j in range(N)]
    np.testing.assert_allclose(lanes[11], expected, rtol=1e-12, atol=CUT_OFF_SLACK)
    np.testing.assert_allclose(lanes[11], alone[1], rtol=1e-13, atol=1e-300)
    if name == "every term vanishing" and improved:
        assert np.all(lanes[11] == 0.0)  # not the garbage left in the row


def test_a_pass_over_part_of_the_columns_counts_and_writes_only_those():
    """A pass over columns 3 .. 12 (a parallel chunk's range): the terms counted there
    alone (a particle near the pitch-rate limit at column 2, outside, adds no term
    inside; one near the pitch limit at column 12, the range's last, does), nothing
    written outside."""
    settings = _settings()
    lanes = _lanes(_with(_with(_slow(), 2, u=70.0, q=0.9), 12, u=70.0, theta=0.33))
    lanes[12:] = -1e3  # pairs' rows outside the range: a margin whose term would vanish
    before = lanes.copy()
    _cost_pass(settings, lanes, 13, *WIND, start=3)
    inside = np.arange(N)
    inside = (inside >= 3) & (inside < 13)
    np.testing.assert_array_equal(lanes[:, ~inside], before[:, ~inside])
    expected = [_oracle_penalty(lanes, j, soft=False) for j in range(3, 13)]
    np.testing.assert_allclose(lanes[11, inside], expected, rtol=1e-12, atol=CUT_OFF_SLACK)
    assert lanes[11, 12] > 1e-4 and np.all(lanes[11, 3:12] == 0.0)


def test_where_the_pairs_are_not_exact_every_margin_counts():
    """With beta = 2 the smaller margin of a pair has a term of its own (paired_state_barrier
    is then False): the pass must sum all ten, not the larger of each pair."""
    settings = _settings()._replace(barrier_beta=2.0, paired_state_barrier=False)
    lanes = _lanes(_with(_approach(), 3, q=0.9))
    _cost_pass(settings, lanes, N, *WIND)
    expected = [_oracle_penalty(lanes, j, soft=False, beta=2.0) for j in range(N)]
    np.testing.assert_allclose(lanes[11], expected, rtol=1e-12, atol=CUT_OFF_SLACK)
    larger_only = [  # what the pairs would give: measurably less
        sum(barrier_square(max(m[i], m[i + 1]), ALPHA, 2.0) for i in range(0, 10, 2))
        for m in (state_margins(tuple(lanes[:6, j]), *WIND, PROBLEM) for j in range(N))
    ]
    assert np.all(np.asarray(expected) - larger_only > 1e-6)


@pytest.mark.parametrize("q_load", [0.0, 50.0], ids=["no load limit", "soft load limit"])
def test_a_particle_whose_state_is_not_a_number_gets_a_nan_penalty(q_load):
    """A NaN margin counts as a term that does not vanish: that particle's penalty is NaN
    and its cost infinite (as the particle-by-particle path gives), the others' unchanged."""
    settings = _settings()
    problem = PROBLEM._replace(q_load=q_load)
    lanes = _lanes(_slow())
    reference = lanes.copy()
    lanes[5, 4] = np.nan
    _cost_pass(settings, lanes, N, *WIND, problem)
    _cost_pass(settings, reference, N, *WIND, problem)
    assert np.isnan(lanes[11, 4]) and lanes[10, 4] == np.inf
    others = np.arange(N) != 4
    np.testing.assert_array_equal(lanes[10:12, others], reference[10:12, others])
    assert np.all(reference[11] == 0.0)


def test_the_soft_load_limit_enters_the_cost():
    """With ``q_load > 0`` the cost pass adds the load-factor penalty in a loop of its own:
    the costs equal ``stage_cost_penalty``'s column by column, and where the load factor
    leaves its band they exceed the costs without it (heave velocities of +10 and -6 m/s:
    load factors of ~26 and ~-8 g, far outside the band of -0.5 .. 2.5 g), nowhere else."""
    settings = _settings()
    columns = _with(_with(_approach(), 3, w=10.0), 8, w=-6.0)
    loaded = PROBLEM._replace(q_load=50.0)
    lanes, plain = _lanes(columns), _lanes(columns)
    alone = _column_by_column(settings, lanes, N, *WIND, np.empty((2, N)), loaded)
    _cost_pass(settings, lanes, N, *WIND, loaded)
    _cost_pass(settings, plain, N, *WIND)
    np.testing.assert_allclose(lanes[10], alone[0], rtol=1e-13)
    np.testing.assert_array_equal(lanes[11], plain[11])
    extra = lanes[10] - plain[10]
    assert extra[3] > 1.0 and extra[8] > 1.0
    assert np.all(extra[[0, 1, 2, 4, 5]] == 0.0)


@njit(cache=True, error_model="numpy")
def _barrier_sums(margins10, margins12, alpha, beta):
    return (
        barrier_sum((margins10[0],), alpha, beta),
        barrier_sum((margins10[0], margins10[1], margins10[2], margins10[3], margins10[4],
                     margins10[5], margins10[6], margins10[7], margins10[8], margins10[9]),
                    alpha, beta),
        barrier_sum((margins12[0], margins12[1], margins12[2], margins12[3], margins12[4],
                     margins12[5], margins12[6], margins12[7], margins12[8], margins12[9],
                     margins12[10], margins12[11]), alpha, beta),
    )  # fmt: skip


def test_barrier_sum_adds_every_margin():
    """The sum against Eq. 33 summed term by term (``capf_oracles``), for tuples
    of 1, 10 and 12 margins: margins where beta g >= -7 (no shortcut) and far below."""
    rng = np.random.default_rng(5)
    m10, m12 = rng.uniform(-0.7, 0.5, 10), rng.uniform(-0.7, 0.5, 12)
    m12[[3, 8]] = -5.0  # phi^2 ~ 1e-45: the shortcut's zero is exact to the test
    alpha, beta = 10.0, 10.0
    got = _barrier_sums(m10, m12, alpha, beta)
    expected = [sum(barrier_square(g, alpha, beta) for g in m) for m in (m10[:1], m10, m12)]
    np.testing.assert_allclose(got, expected, rtol=1e-13)
