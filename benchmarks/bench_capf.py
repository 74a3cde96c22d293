"""Benchmark: CAPF-NMPC time per control step, and its scaling in N and H.

Each case solves repeatedly from a state on the severe-wind glide slope with the paper
preset (warm, compiled kernels) and reports the median and 95th percentile of the full
``CapfController.step`` (copying the observation, random numbers, kernel, bookkeeping).
Ratios are against the ``capf-improved``, N = 50, H = 8, genealogy case of the same run.

Targets: N = 50, H = 8 at a median of 0.10 ms or less; N = 1000 with the
genealogy smoother under 2 ms.

Run: ``.venv/bin/python benchmarks/bench_capf.py [--quick]``
"""

from __future__ import annotations

import sys
import time

import numpy as np

from carrier_landing.aircraft.parameters import get_preset
from carrier_landing.aircraft.trim import trim
from carrier_landing.config import ScenarioConfig, with_overrides
from carrier_landing.control.capf.controller import CapfController, build_capf_settings
from carrier_landing.control.interface import Observation, frozen
from carrier_landing.control.problem import build_problem


def _time_case(kind: str, n: int, h: int, smoother: str, repeats: int) -> tuple[float, float]:
    key = "capf_improved" if kind == "capf-improved" else "capf"
    s = with_overrides(
        ScenarioConfig(),
        {
            f"controller.{key}.num_particles": n,
            f"controller.{key}.horizon": h,
            f"controller.{key}.smoother": smoother,
        },
    )
    preset = get_preset("paper")
    limits = s.actuators.limits()
    point = trim(preset.params, preset.reference_speed_mps, preset.glide_slope_deg, limits)
    problem = build_problem(s.controller, preset, point, limits, s.dt_s)
    cfg = getattr(s.controller, key)
    ctrl = CapfController(
        build_capf_settings(cfg, kind == "capf-improved", problem),
        problem,
        preset.params,
        np.random.default_rng(0),
        cfg.state_jitter,
        cfg.temperature,
        cfg.target_ess_fraction,
    )
    ctrl.reset(point.control())
    # The same problem every step: on the slope, trim as the last control.
    observation = Observation(
        step=0,
        time_s=0.0,
        state=frozen(point.state(-1000.0, 1000.0 * np.tan(np.radians(3.5)) + 0.3)),
        deck_prediction_m=frozen(np.zeros(h + 1)),
        deck_observation_m=0.0,
        wind_x_mps=-12.0,
        wind_h_mps=0.5,
        last_control=frozen(point.control()),
    )
    for _ in range(3):
        ctrl.step(observation)
    times = np.empty(repeats)
    for i in range(repeats):
        t = time.perf_counter()
        ctrl.step(observation)
        times[i] = time.perf_counter() - t
    return float(np.median(times)), float(np.percentile(times, 95))


def _repeats(n: int, h: int, quick: bool) -> int:
    work = n * h
    base = 60 if quick else 300
    return max(5, min(base, int(base * 400 / work)))


def main() -> None:
    quick = "--quick" in sys.argv
    base, _ = _time_case("capf-improved", 50, 8, "genealogy", _repeats(50, 8, quick))
    print("CAPF-NMPC per-step time (full controller step), paper preset, 2-core machine")
    print(
        f"{'controller':14s} {'smoother':10s} {'N':>5s} {'H':>3s} {'median':>10s} "
        f"{'p95':>10s} {'vs base':>8s} {'vs paper 200 ms':>16s}"
    )  # noqa: E501

    def row(kind, smoother, n, h):
        med, p95 = _time_case(kind, n, h, smoother, _repeats(n, h, quick))
        print(
            f"{kind:14s} {smoother:10s} {n:5d} {h:3d} {med * 1e3:7.3f} ms {p95 * 1e3:7.3f} ms"
            f" {med / base:7.2f}x {0.2 / med:14.0f}x"
        )

    for kind in ("capf-improved", "capf"):
        for smoother in ("genealogy", "ffbsm"):
            row(kind, smoother, 50, 8)
    print("-- scaling in N (H = 8)")
    for smoother in ("genealogy", "ffbsm"):
        for n in (50, 100, 200, 500, 1000, 2000):
            row("capf-improved", smoother, n, 8)
    print("-- scaling in H (N = 50)")
    for smoother in ("genealogy", "ffbsm"):
        for h in (8, 16, 32, 50):
            row("capf-improved", smoother, 50, h)


if __name__ == "__main__":
    main()
