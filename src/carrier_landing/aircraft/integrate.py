"""Fixed-step fourth-order Runge-Kutta integration of the model (Numba kernels).

The wind and the control are held constant over one step (zero-order hold). A step of
length ``dt`` is taken as ``substeps`` classical RK4 steps of ``dt / substeps``; the
plant's short-period mode is fast (|lambda| about 59 rad/s for the ``paper`` preset), so
the default of two substeps at ``dt = 0.02 s`` keeps ``|lambda| h`` near 0.6, well inside
RK4's region of accuracy (see ``tests/test_integrate.py`` and ``docs/models.md``).
"""

from __future__ import annotations

import numpy as np
from numba.extending import register_jitable

from carrier_landing.aircraft.model import longitudinal_derivatives
from carrier_landing.kernel_cache import njit
from carrier_landing.vecmath import INLINE_OPTIONS

DEFAULT_SUBSTEPS = 2


@register_jitable(**INLINE_OPTIONS)
def _shifted(s, k, a):
    """The 6-tuple ``s + a * k`` (no heap allocation inside kernels)."""
    return (
        s[0] + a * k[0],
        s[1] + a * k[1],
        s[2] + a * k[2],
        s[3] + a * k[3],
        s[4] + a * k[4],
        s[5] + a * k[5],
    )


@register_jitable(**INLINE_OPTIONS)
def rk4_tuple(state, control, wind_x, wind_h, params, dt, substeps):
    """Advance a state tuple by ``dt`` with ``substeps`` RK4 steps; returns a 6-tuple."""
    h = dt / substeps
    s = (state[0], state[1], state[2], state[3], state[4], state[5])
    for _ in range(substeps):
        k1 = longitudinal_derivatives(s, control, wind_x, wind_h, params)
        k2 = longitudinal_derivatives(_shifted(s, k1, 0.5 * h), control, wind_x, wind_h, params)
        k3 = longitudinal_derivatives(_shifted(s, k2, 0.5 * h), control, wind_x, wind_h, params)
        k4 = longitudinal_derivatives(_shifted(s, k3, h), control, wind_x, wind_h, params)
        s = (
            s[0] + h / 6.0 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
            s[1] + h / 6.0 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
            s[2] + h / 6.0 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]),
            s[3] + h / 6.0 * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3]),
            s[4] + h / 6.0 * (k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4]),
            s[5] + h / 6.0 * (k1[5] + 2.0 * k2[5] + 2.0 * k3[5] + k4[5]),
        )
    return s


@njit(cache=True, error_model="numpy")
def rk4_step(state, control, wind_x, wind_h, params, dt, substeps, out):
    """Advance ``state`` (length-6 array) by ``dt``; the result is written into ``out``.

    ``out`` may be the same array as ``state``.
    """
    s = rk4_tuple(state, control, wind_x, wind_h, params, dt, substeps)
    for i in range(6):
        out[i] = s[i]


@njit(cache=True, error_model="numpy")
def rk4_rollout(state0, controls, wind, params, dt, substeps, out):
    """Integrate from ``state0`` under a control sequence and a wind sequence.

    Args:
        state0: initial state, shape ``(6,)``.
        controls: shape ``(n, 2)``, control held over step ``k``.
        wind: shape ``(n, 2)``, inertial wind ``(W_x, W_h)`` held over step ``k``.
        params: aircraft parameters.
        dt: step length, s.
        substeps: RK4 substeps per step.
        out: shape ``(n + 1, 6)``; row 0 receives ``state0``.
    """
    n = controls.shape[0]
    for i in range(6):
        out[0, i] = state0[i]
    for k in range(n):
        s = rk4_tuple(out[k], controls[k], wind[k, 0], wind[k, 1], params, dt, substeps)
        for i in range(6):
            out[k + 1, i] = s[i]


def simulate_open_loop(
    state0: np.ndarray,
    controls: np.ndarray,
    params,
    dt: float,
    substeps: int = DEFAULT_SUBSTEPS,
    wind: np.ndarray | None = None,
) -> np.ndarray:
    """Convenience wrapper around :func:`rk4_rollout`; returns the ``(n + 1, 6)`` states."""
    controls = np.ascontiguousarray(controls, dtype=np.float64)
    if controls.ndim != 2 or controls.shape[1] != 2:
        raise ValueError(f"controls must have shape (n, 2); got {controls.shape}")
    n = controls.shape[0]
    if wind is None:
        wind = np.zeros((n, 2))
    wind = np.ascontiguousarray(wind, dtype=np.float64)
    if wind.shape != (n, 2):
        raise ValueError(f"wind must have shape ({n}, 2); got {wind.shape}")
    if dt <= 0 or substeps < 1:
        raise ValueError(f"dt must be > 0 and substeps >= 1; got dt={dt}, substeps={substeps}")
    out = np.empty((n + 1, 6))
    rk4_rollout(np.asarray(state0, dtype=np.float64), controls, wind, params, dt, substeps, out)
    return out
