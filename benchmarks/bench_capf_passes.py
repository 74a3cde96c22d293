"""Benchmark: the CAPF forward stage's SIMD passes timed alone, and the polynomial forms.

1. One RK4 substep and one cost-and-barrier pass over the lanes of a real solve
   (``capf-improved``, N = 50, H = 8, the state of ``bench_capf.py``), each in a compiled
   loop of 2000 repetitions, best of 7, minus the copy that restores the lanes.
2. The same polynomial (``vecmath``'s exp coefficients) in Horner's form and in the form
   ``vecmath`` uses (Estrin's, its first term in Horner's), in a SIMD loop whose every
   iteration waits on the last (a chain of polynomials, as the model's evaluations are):
   the ratio is the latency the form saves (``docs/performance.md``, tenth session).

Run: ``.venv/bin/python benchmarks/bench_capf_passes.py``
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
from numba import njit

sys.path.insert(0, str(Path(__file__).parent))

import bench_capf  # noqa: E402
from carrier_landing import vecmath as vm  # noqa: E402
from carrier_landing.control import capf_stage as cs  # noqa: E402
from carrier_landing.control.capf.controller import CapfController  # noqa: E402
from carrier_landing.control.capf.types import whole_lane_blocks  # noqa: E402


def captured_arguments():
    """The kernel's arguments of a real step (settings, problem, aircraft, inputs, workspace)."""
    captured = {}
    step = CapfController.step

    def grab(self, observation):
        kernel = self._kernel

        def keep(*args):
            captured["args"] = args
            return kernel(*args)

        self._kernel = keep
        try:
            return step(self, observation)
        finally:
            self._kernel = kernel

    CapfController.step = grab
    try:
        bench_capf._time_case("capf-improved", 50, 8, "genealogy", 5)
    finally:
        CapfController.step = step
    return captured["args"]


def _captured_solve():
    """Settings, problem, aircraft and workspace of a real step (the lanes hold its last
    stage)."""
    s, problem, aircraft, _, ws = captured_arguments()
    return s, problem, aircraft, ws


@njit(fastmath=cs.FASTMATH, error_model="numpy")
def _rk4(lanes, lanes0, reps, wind_x, wind_h, aircraft, h, padded):
    for _ in range(reps):
        lanes[:, :] = lanes0
        cs._rk4_lanes(lanes, 0, padded, wind_x, wind_h, aircraft, h)


@njit(fastmath=cs.FASTMATH, error_model="numpy")
def _cost(s, problem, aircraft, lanes, lanes0, reps, padded, wind_x, wind_h):
    for _ in range(reps):
        lanes[:, :] = lanes0
        cs._cost_lanes(s, problem, aircraft, lanes, 0, padded, 0.0, wind_x, wind_h)


@njit(fastmath=cs.FASTMATH, error_model="numpy")
def _copy(lanes, lanes0, reps):
    for _ in range(reps):
        lanes[:, :] = lanes0


# The same coefficients all in Horner's form: every term but the last "leading".
_horner = vm._polynomial(vm._EXP, leading=len(vm._EXP) - 1)


def _chain(polynomial):
    @njit(fastmath=cs.FASTMATH, error_model="numpy")
    def run(x, reps):
        for _ in range(reps):
            for i in range(x.shape[0]):
                value = x[i]
                for _ in range(8):  # each evaluation waits on the last
                    value = 0.3 * polynomial(value) - 0.35
                x[i] = value

    return run


def _best_us(call, reps=2000, rounds=7):
    call(1)
    best = np.inf
    for _ in range(rounds):
        start = time.perf_counter()
        call(reps)
        best = min(best, (time.perf_counter() - start) / reps * 1e6)
    return best


def main() -> None:
    s, problem, aircraft, ws = _captured_solve()
    padded = whole_lane_blocks(s.num_particles)
    lanes0 = ws.lanes.copy()
    lanes = lanes0.copy()
    h = problem.dt / s.substeps
    wx, wh = -12.0, 0.5
    copy = _best_us(lambda r: _copy(lanes, lanes0, r))
    rk4 = _best_us(lambda r: _rk4(lanes, lanes0, r, wx, wh, aircraft, h, padded)) - copy
    cost = _best_us(lambda r: _cost(s, problem, aircraft, lanes, lanes0, r, padded, wx, wh)) - copy
    print(f"CAPF passes alone, N = {s.num_particles} ({padded} lanes), one stage:")
    print(f"  RK4 substep (4 model evaluations) {rk4:6.2f} us")
    print(f"  cost and barrier pass             {cost:6.2f} us")
    x = np.linspace(-0.3, 0.3, 256)
    chains = {name: _chain(p) for name, p in (("horner", _horner), ("estrin", vm._EXP_POLY))}
    horner = _best_us(lambda r: chains["horner"](x.copy(), r), reps=200)
    estrin = _best_us(lambda r: chains["estrin"](x.copy(), r), reps=200)
    print("exp's polynomial, 8 dependent evaluations a value, 256 values (SIMD loop):")
    print(f"  Horner's form  {horner:7.2f} us")
    print(f"  vecmath's form {estrin:7.2f} us   ({horner / estrin:.2f}x faster)")


if __name__ == "__main__":
    main()
