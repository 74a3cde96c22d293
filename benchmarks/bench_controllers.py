"""Benchmark: per-step solve time of every controller at several horizons, in one run.

Each case flies the first 5 s (250 control steps) of a moderate-wind approach from
x = -1000 m in the closed loop (warm starts as in a real landing) and reports the median,
95th percentile and maximum of the controller's step time, and the ratio of each median to
the ``capf-improved`` median at the same horizon. Same seed for every case (common random
numbers).

Run: ``.venv/bin/python benchmarks/bench_controllers.py [--horizons 8,20,50]``
"""

from __future__ import annotations

import argparse

from carrier_landing.config import ScenarioConfig, with_overrides
from carrier_landing.simulation.loop import simulate

CONTROLLERS = ("capf-improved", "capf", "mppi", "nmpc-rti", "nmpc-ipopt")
KEYS = {
    "capf-improved": "capf_improved",
    "capf": "capf",
    "mppi": "mppi",
    "nmpc-rti": "nmpc",
    "nmpc-ipopt": "nmpc",
}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--horizons", default="8,20,50")
    args = parser.parse_args()
    horizons = [int(h) for h in args.horizons.split(",")]
    print("Per-step controller time, closed loop, 250 steps, moderate wind, 2-core machine")
    print(
        f"{'controller':14s} {'H':>3s} {'median':>10s} {'p95':>10s} {'max':>10s} "
        f"{'vs capf-improved':>17s}"
    )  # noqa: E501
    for h in horizons:
        medians = {}
        for kind in CONTROLLERS:
            s = with_overrides(
                ScenarioConfig(),
                {
                    "environment.wind.scale": "moderate",
                    "initial_x_m": -1000.0,
                    "duration_s": 5.0,
                    f"controller.{KEYS[kind]}.horizon": h,
                },
            )
            st = simulate(s, seed=1, controller=kind).summary["step_time_ms"]
            medians[kind] = st["p50"]
            ratio = st["p50"] / medians["capf-improved"]
            print(
                f"{kind:14s} {h:3d} {st['p50']:7.3f} ms {st['p95']:7.3f} ms "
                f"{st['max']:7.3f} ms {ratio:16.1f}x",
                flush=True,
            )


if __name__ == "__main__":
    main()
