"""Benchmark: landings alone and two processes side by side, and the collector's share.

Each process flies ``--landings`` campaign runs (``campaign.runner.run_one``, the default
scenario, ``capf-improved``, moderate wind) after one to warm up, and prints the median and
mean time of a landing and the time Python's cyclic collector took per landing (gc
callbacks). The script runs one such process alone, then two at once (the two cores of a
2-worker campaign, or of two pytest-xdist workers), then one that freezes its heap after
its warm-up (``campaign.runner.freeze_long_lived_objects``, as a campaign worker does). A
process that wastes the other core (spinning threads) shows as the side-by-side median
above the one alone (``docs/performance.md``).

Run: ``.venv/bin/python benchmarks/bench_side_by_side.py [--landings 12]``
"""

from __future__ import annotations

import argparse
import gc
import subprocess
import sys
import time

import numpy as np


def fly(landings: int, offset: int, freeze: bool) -> str:
    from carrier_landing.campaign.runner import freeze_long_lived_objects, run_one
    from carrier_landing.config import ScenarioConfig

    data = ScenarioConfig().model_dump(mode="json")
    run_one(data, "capf-improved", "moderate", 0, 1)  # compile or load the kernels
    if freeze:
        freeze_long_lived_objects()  # what a campaign worker does after its first run
    spent = {"gc": 0.0, "start": 0.0}

    def timed(phase, _info):
        if phase == "start":
            spent["start"] = time.perf_counter()
        else:
            spent["gc"] += time.perf_counter() - spent["start"]

    gc.callbacks.append(timed)
    times = []
    for i in range(landings):
        start = time.perf_counter()
        run_one(data, "capf-improved", "moderate", offset + i + 1, 1)
        times.append(time.perf_counter() - start)
    ms = np.array(times) * 1e3
    return (
        f"median {np.median(ms):5.0f} ms, mean {ms.mean():5.0f} ms, "
        f"collector {spent['gc'] / landings * 1e3:5.1f} ms a landing"
    )


def _child(landings: int, offset: int, freeze: bool) -> subprocess.Popen:
    args = [sys.executable, __file__, "--child", str(offset), "--landings", str(landings)]
    return subprocess.Popen(args + (["--freeze"] if freeze else []), stdout=subprocess.PIPE,
                            text=True)  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--landings", type=int, default=12)
    parser.add_argument("--child", type=int, default=None, help=argparse.SUPPRESS)
    parser.add_argument("--freeze", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child is not None:
        print(fly(args.landings, args.child, args.freeze), flush=True)
        return
    print(f"capf-improved landings, moderate wind, {args.landings} per process")
    cases = [("one process alone", [(0, False)]), ("two side by side", [(0, False), (100, False)]),
             ("one alone, heap frozen", [(0, True)])]  # fmt: skip
    for label, children in cases:
        procs = [_child(args.landings, offset, freeze) for offset, freeze in children]
        for i, proc in enumerate(procs):
            out, _ = proc.communicate()
            print(f"  {label:24s} [{i}] {out.strip()}")


if __name__ == "__main__":
    main()
