"""Exact discretisation of linear stochastic systems (Van Loan's method).

For ``dx = A x dt + B dW`` with unit-intensity white noise, the sampled system is
``x[k+1] = A_d x[k] + e[k]``, ``e ~ N(0, Q_d)``, with
``A_d = expm(A dt)`` and ``Q_d = int_0^dt expm(A s) B B^T expm(A^T s) ds``. Both come out
of one matrix exponential (C. F. Van Loan, "Computing integrals involving the matrix
exponential", IEEE TAC 23(3), 1978).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from scipy.linalg import expm, solve_continuous_lyapunov


def discretize_exact(a: np.ndarray, b: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(A_d, Q_d)`` for ``dx = A x dt + B dW`` sampled every ``dt`` seconds
    (new arrays at each call; the discretisation itself is computed once per system)."""
    a = np.atleast_2d(np.asarray(a, dtype=float))
    b = np.asarray(b, dtype=float).reshape(a.shape[0], -1)
    a_d, q_d = _discretized(a.tobytes(), b.tobytes(), a.shape[0], float(dt))
    return a_d.copy(), q_d.copy()


# Every run of a campaign discretises the same deck model twice (the sea and the deck
# filter's model): computed once per system. Besides the time, ``expm``'s LAPACK call
# wakes OpenBLAS's worker threads, which then spin on the other core, time a second worker
# process (or test process) running beside it loses (docs/performance.md).
@lru_cache(maxsize=64)
def _discretized(a_bytes: bytes, b_bytes: bytes, n: int, dt: float):
    a = np.frombuffer(a_bytes).reshape(n, n)
    b = np.frombuffer(b_bytes).reshape(n, -1)
    m = np.zeros((2 * n, 2 * n))
    m[:n, :n] = -a
    m[:n, n:] = b @ b.T
    m[n:, n:] = a.T
    e = expm(m * dt)
    # A contiguous copy, not the transposed view: an array's layout is part of a compiled
    # kernel's signature, and a pickle would turn the view into a contiguous array (an
    # unpickled run would then call a kernel compiled apart, not always to the same bits).
    a_d = np.ascontiguousarray(e[n:, n:].T)
    q_d = a_d @ e[:n, n:]
    a_d.flags.writeable = False
    q_d = 0.5 * (q_d + q_d.T)
    q_d.flags.writeable = False
    return a_d, q_d


def stationary_covariance(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solve ``A P + P A^T + B B^T = 0`` for the stationary covariance ``P`` (a new array
    at each call; solved once per system, as :func:`discretize_exact` discretises: a run's
    build asks for it six times)."""
    a = np.atleast_2d(np.asarray(a, dtype=float))
    b = np.asarray(b, dtype=float).reshape(a.shape[0], -1)
    return _stationary(a.tobytes(), b.tobytes(), a.shape[0]).copy()


@lru_cache(maxsize=64)
def _stationary(a_bytes: bytes, b_bytes: bytes, n: int) -> np.ndarray:
    a = np.frombuffer(a_bytes).reshape(n, n)
    b = np.frombuffer(b_bytes).reshape(n, -1)
    p = solve_continuous_lyapunov(a, -b @ b.T)
    p = 0.5 * (p + p.T)
    p.flags.writeable = False
    return p
