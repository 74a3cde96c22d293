"""FFBSm without state jitter by classes of identical states
(``capf.ffbsm._ffbsm_step_unjittered``): the same numbers as the backward step over all
N^2 pairs (``_ffbsm_step``) up to round-off.

Without jitter the transition density ``K(l, j)`` is zero unless particle ``l``'s state at
``t`` equals the state particle ``j`` was moved from, so the sums need only the particles
of that class of identical states (``_state_classes``). The classes are checked against a
grouping by brute force, and the backward step against the full one on the particle
systems of real solves: held moves (every state distinct) with and without resampling
(resampled copies of a particle share its state from then on), a move at every stage, an
input box just above trim (the projection makes siblings' moves, and so their states,
identical), the traditional method (i.i.d. prior), and states made NaN or infinite.

Both are compiled with the kernel's fast-math flags, as in the kernel. These let LLVM
round the two differently (a division as a multiplication by the reciprocal, say), so the
tolerance is the bound of a sum of N terms, 4 N machine epsilons relative: a term left
out or counted twice changes a weight by orders of magnitude more.
"""

from __future__ import annotations

import numpy as np
import pytest

from capf_oracles import PROBLEM, TRIM, make_controller, observe, start_state
from carrier_landing.control.capf.ffbsm import (
    _ffbsm_step,
    _ffbsm_step_unjittered,
    _state_classes,
    ffbsm_backward_step,
)
from carrier_landing.control.capf.types import allocate_workspace
from carrier_landing.kernel_cache import njit
from carrier_landing.vecmath import FASTMATH


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def _classes(states, n, classes, buckets):
    _state_classes(states, n, classes, buckets)


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def _both(s, problem, t, ws, fast_out, full_out):
    ws.smoothed_next[:] = np.nan
    done = _ffbsm_step_unjittered(s, t, ws)
    fast_out[:] = ws.smoothed_next
    ws.smoothed_next[:] = np.nan
    _ffbsm_step(s, problem, t, ws, False, np.zeros(6))
    full_out[:] = ws.smoothed_next
    return done


def _brute_force_classes(states):
    """First member and next member of each particle's class, by comparing every pair."""
    n = len(states)
    first = np.full(n, -1)
    following = np.full(n, -1)
    for lo in range(n):
        if not (states[lo] == states[lo]).all():
            continue
        first[lo] = next(m for m in range(lo + 1) if (states[m] == states[lo]).all())
        later = [m for m in range(lo + 1, n) if (states[m] == states[lo]).all()]
        following[lo] = later[0] if later else -1
    return first, following


def test_state_classes_group_identical_states_in_index_order(rng=np.random.default_rng(3)):
    """Planted copies, states equal in x only, +0 and -0, NaN and infinite components."""
    for trial in range(200):
        n = int(rng.integers(1, 60))
        states = rng.normal(size=(n, 6))
        for _ in range(int(rng.integers(0, n))):  # exact copies
            states[rng.integers(n)] = states[rng.integers(n)]
        for _ in range(int(rng.integers(0, 4))):  # same x, another state
            states[rng.integers(n), 0] = states[rng.integers(n), 0]
        if trial % 3 == 0 and n > 1:  # equal states whose x is +0 in one and -0 in the other
            a, b = rng.choice(n, 2, replace=False)
            states[b] = states[a]
            states[a, 0], states[b, 0] = 0.0, -0.0
        if trial % 5 == 0:
            states[rng.integers(n), rng.integers(6)] = np.nan
            states[rng.integers(n), 0] = np.inf
        ws = allocate_workspace(n, 1)
        _classes(states, n, ws.classes, ws.buckets)
        first, following = _brute_force_classes(states)
        np.testing.assert_array_equal(ws.classes[0], first)
        np.testing.assert_array_equal(ws.classes[1], following)


NARROW = PROBLEM._replace(delta_e_max=TRIM.delta_e + 0.01, delta_t_max=TRIM.delta_t + 0.03)
# case: (controller settings, whether some states at t are shared by several particles)
CASES = {
    "held moves": (dict(), False),
    "held moves, resampled copies": (dict(threshold=1.0, held_importance_sampling=False), True),
    "a move at every stage, resampled": (dict(threshold=1.0, control_horizon=8), False),
    "input box just above trim": (dict(threshold=1.0, control_horizon=8, problem=NARROW), True),
    "traditional, i.i.d. prior": (
        dict(improved=False, threshold=1.0, held_importance_sampling=False),
        True,
    ),
    "traditional, a move at every stage": (
        dict(improved=False, threshold=1.0, control_horizon=8),
        False,
    ),
}


def _plant_copy(ws, t, rng):
    """Give particle ``b`` at ``t`` the state of particle ``a`` (and its children their
    starting state), keeping ``b``'s own move: a class whose members' moves differ, where
    the move density (incremental or i.i.d.) and the held-move check decide."""
    a, b = rng.choice(50, 2, replace=False)
    ws.states[t, b] = ws.states[t, a]
    ws.jittered_states[t + 1, ws.resampled[t] == b] = ws.states[t, a]


@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("poison", [None, np.nan, np.inf, "copy"])
def test_unjittered_backward_step_is_the_full_one(case, poison):
    settings, copies = CASES[case]
    c = make_controller(50, (0.02, 0.05), 2.0, "ffbsm", seed=5, **settings)
    shared = 0
    for dh in (1.0, -0.5, 3.0):
        c.step(observe(start_state(dh), np.zeros(c.horizon + 1)))
        ws = c.workspace
        rng = np.random.default_rng(int(10 * dh) + 20)
        for t in range(c.horizon - 1, 0, -1):
            ws.smoothed[:] = rng.dirichlet(np.ones(50))
            if poison == "copy":
                _plant_copy(ws, t, rng)
            elif poison is not None:  # in the state and in its children's starting state
                k, d = rng.integers(50), rng.integers(6)
                ws.states[t, k, d] = poison
                ws.jittered_states[t + 1, ws.resampled[t] == k, d] = poison
            fast, full = np.empty(50), np.empty(50)
            assert _both(c.settings, c.problem, t, ws, fast, full)
            np.testing.assert_allclose(fast, full, rtol=4 * 50 * np.finfo(float).eps, atol=0)
            first = ws.classes[0, :50]
            shared += int(((first >= 0) & (first != np.arange(50))).sum())
    assert (shared > 0) == (copies or poison == "copy")  # classes of several particles


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def _kernel_step(s, problem, t, ws, out):
    ffbsm_backward_step(s, problem, t, ws, False, np.zeros(6))
    out[:] = ws.smoothed_next


def test_a_sum_that_overflows_is_left_to_the_full_step():
    """Where ``sw_j / D_j`` overflows (filtering weights of 1e-310), the zero terms of the
    full sums become NaN (0 x inf): the O(N) step declines, and the kernel's backward step
    is then the full one."""
    c = make_controller(50, (0.02, 0.05), 2.0, "ffbsm", seed=5)
    c.step(observe(start_state(1.0), np.zeros(c.horizon + 1)))
    ws = c.workspace
    ws.weights[3, :] = 1e-310
    ws.smoothed[:] = 1.0 / 50
    fast, full, kernel = np.empty(50), np.empty(50), np.empty(50)
    assert not _both(c.settings, c.problem, 3, ws, fast, full)
    _kernel_step(c.settings, c.problem, 3, ws, kernel)
    np.testing.assert_array_equal(kernel, full)
    assert not np.array_equal(fast, full, equal_nan=True)  # what declining avoids


def test_the_kernel_takes_the_classes_without_jitter_and_the_full_step_with_it():
    """``ffbsm_backward_step`` (what the kernel calls) builds the classes without state
    jitter, and leaves them alone with jitter (every pair then has a density)."""
    c = make_controller(50, (0.02, 0.05), 2.0, "ffbsm", seed=5)
    c.step(observe(start_state(1.0), np.zeros(c.horizon + 1)))
    ws = c.workspace
    out = np.empty(50)
    for jittered, touched in ((False, True), (True, False)):
        ws.classes[:] = -7
        _kernel_step_jitter(c.settings, c.problem, 3, ws, jittered, out)
        assert (ws.classes[0, :50] != -7).any() == touched


@njit(cache=True, fastmath=FASTMATH, error_model="numpy")
def _kernel_step_jitter(s, problem, t, ws, jittered, out):
    ffbsm_backward_step(s, problem, t, ws, jittered, np.full(6, 0.01 if jittered else 0.0))
    out[:] = ws.smoothed_next


def test_no_weight_left_gives_the_filtering_weights():
    """Every smoothed weight at ``t + 1`` zero: the step returns the filtering weights at
    ``t`` (both steps; 0 / 0 would be NaN)."""
    c = make_controller(50, (0.02, 0.05), 2.0, "ffbsm", seed=5)
    c.step(observe(start_state(1.0), np.zeros(c.horizon + 1)))
    ws = c.workspace
    ws.smoothed[:] = 0.0
    fast, full = np.empty(50), np.empty(50)
    assert _both(c.settings, c.problem, 3, ws, fast, full)
    np.testing.assert_array_equal(fast, ws.weights[3])
    np.testing.assert_array_equal(full, ws.weights[3])
