"""FFBSm's backward step (paper Eqs. 26-28) for the CAPF kernel (:mod:`.kernel`,
the backward smoothing): ``W_{t|H}^i = W_t^i sum_j W_{t+1|H}^j K(i, j) / sum_l W_t^l K(l, j)``.

:func:`ffbsm_backward_step` is what the kernel calls. With state jitter every pair
``(l, j)`` has a density and the full step runs (:func:`_ffbsm_step`, N^2 pairs). Without
it, ``K(l, j)`` is zero unless particle ``l``'s state is the state ``j`` was moved from,
so the sums run over classes of identical states only (:func:`_state_classes`,
:func:`_ffbsm_step_unjittered`): the same numbers up to round-off
(``tests/test_ffbsm_classes.py``).
"""

from __future__ import annotations

import math

import numpy as np
from numba.extending import register_jitable

from carrier_landing import vecmath as vm
from carrier_landing.control.capf.types import PRIOR_INCREMENTAL
from carrier_landing.kernel_cache import njit
from carrier_landing.vecmath import FASTMATH, INLINE_OPTIONS, float_bits


@register_jitable(**INLINE_OPTIONS)
def ffbsm_backward_step(s, problem, t, ws, use_jitter, jitter):
    """One backward step of FFBSm into ``ws.smoothed_next``: without state jitter by the
    classes of identical states (:func:`_ffbsm_step_unjittered`), otherwise, or where that
    declines, over all pairs (:func:`_ffbsm_step`)."""
    if use_jitter or not _ffbsm_step_unjittered(s, t, ws):
        _ffbsm_step(s, problem, t, ws, use_jitter, jitter)


@register_jitable(**INLINE_OPTIONS)
def _same_state(states, a, b):
    for d in range(6):
        if states[a, d] != states[b, d]:
            return False
    return True


@register_jitable
def _state_classes(states, n, classes, buckets):
    """Group particles ``0 .. n-1`` of ``states`` (``(N, 6)``) by identical state (every
    component ``==``): ``classes[0, l]`` is the lowest index of ``l``'s class (-1 where
    ``l``'s state is not equal to itself: NaN), ``classes[1, l]`` the next higher index of
    the class (-1 at its last). In O(N): a hash table (``buckets``, open addressing) on
    ``x``, so only particles whose ``x`` hashes alike are compared (particles of equal
    ``x`` but different states probe one after another: slower, never wrong)."""
    first, following, last = classes[0], classes[1], classes[2]
    mask = buckets.shape[0] - 1
    for b in range(buckets.shape[0]):
        buckets[b] = -1
    for l in range(n):
        following[l] = -1
        first[l] = l
        if not _same_state(states, l, l):
            first[l] = -1
            continue
        x = states[l, 0]
        # Equal x, equal key: +0 and -0 too (their bits differ in the sign only, which
        # the multiply-shift below drops for tables under 2^23 slots; this holds beyond).
        key = float_bits(x) if x != 0.0 else np.int64(0)
        slot = np.int64((np.uint64(key) * np.uint64(0x9E3779B97F4A7C15)) >> np.uint64(40)) & mask
        while buckets[slot] != -1:
            head = buckets[slot]
            if _same_state(states, l, head):
                first[l] = head
                following[last[head]] = l  # l rises, so the class stays in index order
                last[head] = l
                break
            slot = (slot + 1) & mask
        if first[l] == l:
            buckets[slot] = l
            last[l] = l


@register_jitable(**INLINE_OPTIONS)
def _move_log_density(s, UC, UR, t, j, l, move):
    """The move factor of ``log K(l, j)``, up to a constant in ``l``: at a move step, the
    incremental prior's Gaussian of ``j``'s raw draw around ``l``'s move (0 for the i.i.d.
    prior, whose density does not depend on ``l``); after the last move, 0 where ``j``
    holds ``l``'s move and -inf elsewhere."""
    if move:
        if s.prior == PRIOR_INCREMENTAL:
            ze = (UR[t + 1, j, 0] - UC[t, l, 0]) / s.sampling_std_e
            zt = (UR[t + 1, j, 1] - UC[t, l, 1]) / s.sampling_std_t
            return -0.5 * (ze * ze + zt * zt)
        return 0.0
    if UC[t + 1, j, 0] != UC[t, l, 0] or UC[t + 1, j, 1] != UC[t, l, 1]:
        return -np.inf
    return 0.0


@register_jitable(**INLINE_OPTIONS)
def _normalise_smoothed(smoothed, filtered, n):
    """The backward step's weights normalised, or the filtering weights where they sum to
    zero (no particle at ``t`` could have led to a weighted one at ``t + 1``)."""
    total = 0.0
    for i in range(n):
        total += smoothed[i]
    if total > 0.0:
        for i in range(n):
            smoothed[i] /= total
    else:
        for i in range(n):
            smoothed[i] = filtered[i]


@register_jitable(**INLINE_OPTIONS)
def _ffbsm_step_unjittered(s, t, ws):
    """:func:`_ffbsm_step` without state jitter: ``K(l, j)`` is zero unless
    ``x_t^l`` equals ``x~_t^j``, which is the parent's state ``x_t^{p_j}`` copied, so the
    sums over ``l`` run over the parent's class of identical states only
    (:func:`_state_classes`), in index order (``exp(0) = 1`` written as such: the same
    number). The work is the sum over ``j`` of its parent's class size: O(N) when states
    are distinct (the default held moves without resampling), up to N^2 when resampled
    copies fill a class (Algorithm 1's threshold 1 with held moves). The terms left out
    are exact zeros of the full sums, so the result is the same up to round-off (fast-math
    may round the two compiled loops differently: ``tests/test_ffbsm_classes.py``).
    Returns False, with ``ws.smoothed_next`` unfinished, where a ``sw_j / D_j`` is not
    finite, whose zero terms the full sums would turn into NaN: the caller then runs
    :func:`_ffbsm_step`."""
    n = s.num_particles
    UC, UR, LW, resampled = ws.controls, ws.raw_controls, ws.weights, ws.resampled
    sw, sw_next, log_k, classes = ws.smoothed, ws.smoothed_next, ws.scratch, ws.classes
    move = t < s.control_horizon
    _state_classes(ws.states[t], n, classes, ws.buckets)
    first, following = classes[0], classes[1]
    for i in range(n):
        sw_next[i] = 0.0
    for j in range(n):
        head = first[resampled[t, j]]
        if head == -1:
            continue
        top = -np.inf
        l = head
        while l != -1:
            lk = _move_log_density(s, UC, UR, t, j, l, move)
            log_k[l] = lk
            if lk > top:
                top = lk
            l = following[l]
        if top == -np.inf or sw[j] == 0.0:
            continue
        denom = 0.0
        l = head
        while l != -1:
            if log_k[l] == top:  # most classes have one particle: exp(0)
                log_k[l] = 1.0
                denom += LW[t, l]
            elif log_k[l] > -np.inf:
                log_k[l] = math.exp(log_k[l] - top)
                denom += LW[t, l] * log_k[l]
            else:
                log_k[l] = 0.0
            l = following[l]
        if denom <= 0.0:
            continue
        scale = sw[j] / denom
        if not vm.isfinite(scale):
            return False
        l = head
        while l != -1:
            sw_next[l] += LW[t, l] * log_k[l] * scale
            l = following[l]
    _normalise_smoothed(sw_next, LW[t], n)
    return True


@njit(cache=True, error_model="numpy", fastmath=FASTMATH)
def _ffbsm_step(s, problem, t, ws, use_jitter, jitter):
    """One backward step of FFBSm (Eqs. 26-28): ``ws.smoothed_next`` (the set at ``t``)
    from ``ws.smoothed`` (the set at ``t + 1``).

    ``W_{t|H}^i = W_t^i sum_j W_{t+1|H}^j K(i, j) / sum_l W_t^l K(l, j)`` with the virtual
    system's transition density ``K(i, j) = p(x~_t^j | x_t^i) p(u_t^j | u_{t-1}^i)``.
    """
    n = s.num_particles
    X, XT, UC, UR, LW = ws.states, ws.jittered_states, ws.controls, ws.raw_controls, ws.weights
    sw, sw_next, log_k = ws.smoothed, ws.smoothed_next, ws.scratch
    move = t < s.control_horizon
    for i in range(n):
        sw_next[i] = 0.0
    for j in range(n):
        # log K(l, j) for all l, then the normaliser D_j.
        top = -np.inf
        for l in range(n):
            lk = 0.0
            if use_jitter:
                for d in range(6):
                    if jitter[d] > 0.0:
                        z = (XT[t + 1, j, d] - X[t, l, d]) / jitter[d]
                        lk -= 0.5 * z * z
                    elif XT[t + 1, j, d] != X[t, l, d]:
                        lk = -np.inf
            else:
                for d in range(6):
                    if XT[t + 1, j, d] != X[t, l, d]:
                        lk = -np.inf
                        break
            if lk > -np.inf:
                lk += _move_log_density(s, UC, UR, t, j, l, move)
            log_k[l] = lk
            if lk > top:
                top = lk
        if top == -np.inf or sw[j] == 0.0:
            continue
        denom = 0.0
        for l in range(n):
            if log_k[l] > -np.inf:
                log_k[l] = math.exp(log_k[l] - top)
                denom += LW[t, l] * log_k[l]
            else:
                log_k[l] = 0.0
        if denom <= 0.0:
            continue
        scale = sw[j] / denom
        for i in range(n):
            sw_next[i] += LW[t, i] * log_k[i] * scale
    _normalise_smoothed(sw_next, LW[t], n)
