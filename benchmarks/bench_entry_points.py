"""Benchmark: what calling the per-step kernels without Numba's dispatcher buys a landing.

``carrier_landing.compiled.entry_point`` resolves a kernel's argument types once, when a
run is built, and the loop calls the compiled function directly. This script flies the same
``capf-improved`` landings (default scenario, moderate wind) with the entry points and with
every ``entry_point`` of the package replaced by the dispatcher itself, alternating the two
in rounds in one process, and prints the median landing time of each and their ratio.

Run: ``.venv/bin/python benchmarks/bench_entry_points.py [--rounds 5] [--landings 4]``
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

import carrier_landing as cl
from carrier_landing import compiled

ENTRY_POINT = compiled.entry_point


def _modules_with_entry_points() -> list:
    """The package's modules that call ``entry_point`` (imported by name)."""
    return [
        m
        for name, m in sorted(sys.modules.items())
        if name.startswith("carrier_landing.")
        and getattr(m, "entry_point", None) is ENTRY_POINT
        and m is not compiled
    ]


def _dispatcher(dispatcher, *args):
    return dispatcher


def _fly(scenario, seeds) -> list[float]:
    times = []
    for seed in seeds:
        start = time.perf_counter()
        cl.simulate(scenario, controller="capf-improved", seed=seed)
        times.append(time.perf_counter() - start)
    return times


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--landings", type=int, default=4)
    args = parser.parse_args()
    scenario = cl.with_overrides(cl.load_scenario(None), {"environment.wind.scale": "moderate"})
    _fly(scenario, [0])  # compile or load every kernel
    modules = _modules_with_entry_points()
    times = {"entry points": [], "dispatchers": []}
    for r in range(args.rounds):
        seeds = range(1 + r * args.landings, 1 + (r + 1) * args.landings)
        for label, call in (("entry points", ENTRY_POINT), ("dispatchers", _dispatcher)):
            for m in modules:
                m.entry_point = call
            times[label] += _fly(scenario, seeds)
    for m in modules:
        m.entry_point = ENTRY_POINT
    med = {k: float(np.median(v)) * 1e3 for k, v in times.items()}
    print(f"capf-improved landings, moderate wind, {args.rounds} x {args.landings} each")
    for label, ms in med.items():
        print(f"  {label:13s} median {ms:6.1f} ms a landing")
    print(f"  dispatchers / entry points: {med['dispatchers'] / med['entry points']:.3f}")


if __name__ == "__main__":
    main()
