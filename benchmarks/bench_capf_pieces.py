"""Benchmark: what each piece of the CAPF kernel costs a solve, by running it twice.

A compiled copy of the kernel's stage loop (``capf_kernel`` with its helpers, same order,
no fallback) on the arguments of a real step (``capf-improved``, N = 50, H = 8, the state
of ``bench_capf.py``); one piece at a time runs twice per stage, and the time it adds is
that piece's cost. Each figure is the best of 7 rounds of 2000 solves. The pieces repeat
idempotently but for the RK4 pass (a second pass moves the state one more period), whose
cost does not depend on the state to first order. ``docs/performance.md``, twelfth
session of issue 13.

Run: ``.venv/bin/python benchmarks/bench_capf_pieces.py``
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from numba import njit

sys.path.insert(0, str(Path(__file__).parent))

from bench_capf_passes import _best_us, captured_arguments  # noqa: E402
from carrier_landing import smc  # noqa: E402
from carrier_landing.control import capf_kernel as ck  # noqa: E402
from carrier_landing.control import capf_stage as cs  # noqa: E402
from carrier_landing.control.capf.types import whole_lane_blocks  # noqa: E402

PIECES = (
    "moves drawn",
    "padding",
    "RK4 pass",
    "cost and barrier passes",
    "steps recorded",
    "weights normalised, ESS",
    "resampling bookkeeping",
    "smoothing, control, diagnostics",
)


@njit(fastmath=cs.FASTMATH, error_model="numpy")
def _solves(s, problem, aircraft, inputs, ws, twice, reps):
    """``reps`` solves; piece ``i`` of :data:`PIECES` runs ``twice[i]`` times."""
    n = s.num_particles
    for _ in range(reps):
        scales = cs.StageScales(1.0 / inputs.temperature,
                                0.5 / (s.barrier_sigma * s.barrier_sigma), False)  # fmt: skip
        ck._start_particles(s, inputs, ws)
        log_norm, ess = 0.0, float(n)
        for t in range(s.horizon):
            lanes = ws.lanes
            padded = min(lanes.shape[1], whole_lane_blocks(n))
            for _ in range(twice[0]):
                cs._draw_moves(s, problem, inputs, ws, t, False, 0, n)
            for _ in range(twice[1]):
                for j in range(n, padded):
                    for r in range(cs._LANE_PENALTY + 1):
                        lanes[r, j] = lanes[r, 0]
            for _ in range(twice[2]):
                cs._rk4_lanes(lanes, 0, padded, inputs.wind_x, inputs.wind_h, aircraft, problem.dt)
            deck = inputs.deck_prediction[t + 1]
            for _ in range(twice[3]):
                cs._cost_lanes(s, problem, aircraft, lanes, 0, padded, deck, inputs.wind_x,
                               inputs.wind_h)  # fmt: skip
            for _ in range(twice[4]):
                cs._record_steps(ws, t, scales, 0, n)
            for _ in range(twice[5]):
                log_norm = smc.normalize_log_weights(ws.new_log_weights, ws.scratch)
                ess = smc.effective_sample_size(ws.scratch)
            for _ in range(twice[6]):
                ck._resample_stage(s, inputs, ws, t, log_norm, ess, False)
        for _ in range(twice[7]):
            ck._smooth_first_moves(s, problem, ws, False, inputs.jitter)
            ck._write_control(s, problem, inputs, ws)
            ck._write_diagnostics(s, problem, inputs, ws, 1.0, 0)


@njit(fastmath=cs.FASTMATH, error_model="numpy")
def _kernels(s, problem, aircraft, inputs, ws, reps):
    for _ in range(reps):
        ck.capf_kernel(s, problem, aircraft, inputs, ws)


def main() -> None:
    args = captured_arguments()
    s = args[0]
    if s.control_horizon != 1 or not s.held_importance_sampling or np.any(args[3].jitter):
        raise SystemExit("the copy of the stage loop assumes H_c = 1, no jitter, held IS")
    whole = _best_us(lambda r: _kernels(*args, r))
    once = _best_us(lambda r: _solves(*args, np.ones(len(PIECES), np.int64), r))
    print(f"CAPF kernel, N = {s.num_particles}, H = {s.horizon}: {whole:.2f} us a solve "
          f"(the copy of its stage loop: {once:.2f} us)")  # fmt: skip
    print("what each piece adds when it runs twice (us a solve):")
    for i, name in enumerate(PIECES):
        twice = np.ones(len(PIECES), np.int64)
        twice[i] = 2
        extra = _best_us(lambda r, twice=twice: _solves(*args, twice, r)) - once
        print(f"  {name:34s} {extra:6.2f}")


if __name__ == "__main__":
    main()
