"""The whole benchmark in one command, timed part by part: every causal controller at
``--runs`` per cell, the gradient NMPC and every factor of the bound at ``--slow-runs``, in
every wind of both scenarios, on common random numbers (one seed).

Parts (each a resumable campaign folder under ``--out``):

* ``causal``: ``capf-improved``, ``capf``, ``mppi``, ``lqr``, ``acls-pid``;
* ``gradient``: ``nmpc-sqp`` (the condensed SQP, 25 steps and 4 moves);
* ``bound-<cell>``: ``lqr-bound`` with one kind of knowledge given at a time (none, the
  true state, the true deck, the true wind, the long preview) and all of them
  (``benchmarks/bound_factorial.py`` flies the full factorial of one scenario).

Printed: each part's landings and wall time, the total, and the total projected to
``--target-runs`` / ``--target-slow-runs`` (wall time scales with the landings flown).

Run: ``.venv/bin/python benchmarks/full_benchmark.py --runs 100 --slow-runs 30``
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from carrier_landing.campaign.campaign import WIND_NAMES, parse_list, run_campaign
from carrier_landing.config import load_scenario, with_overrides
from carrier_landing.config.loading import SCENARIOS
from carrier_landing.errors import CarrierLandingError

CAUSAL = ["capf-improved", "capf", "mppi", "lqr", "acls-pid"]
GRADIENT = ["nmpc-sqp"]
OFF = {"true_state": False, "true_deck": False, "true_wind": False, "preview_steps": 8}
BOUND_CELLS = {
    "none": {},
    "state": {"true_state": True},
    "deck": {"true_deck": True},
    "wind": {"true_wind": True},
    "horizon": {"preview_steps": 50},
    "all": {"true_state": True, "true_deck": True, "true_wind": True, "preview_steps": 50},
}


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=100, help="runs per causal cell")
    parser.add_argument("--slow-runs", type=int, default=30, help="runs per gradient/bound cell")
    parser.add_argument("--target-runs", type=int, default=100)
    parser.add_argument("--target-slow-runs", type=int, default=30)
    parser.add_argument("--winds", default="light,moderate,severe")
    parser.add_argument("--scenarios", default=",".join(SCENARIOS))
    parser.add_argument("--seed", type=int, default=2024)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", default="results/full_benchmark")
    return parser.parse_args(argv)


def parts(args) -> list[tuple[str, list, list[str], int]]:
    """``(name, scenarios, controllers, runs)`` of every part."""
    names = parse_list(args.scenarios, tuple(SCENARIOS), "--scenarios")
    base = [load_scenario(None, n) for n in names]
    out = [("causal", base, CAUSAL, args.runs), ("gradient", base, GRADIENT, args.slow_runs)]
    for cell, switches in BOUND_CELLS.items():
        overrides = {f"controller.lqr_bound.{k}": v for k, v in {**OFF, **switches}.items()}
        scenarios = [with_overrides(s, overrides) for s in base]
        out.append((f"bound-{cell}", scenarios, ["lqr-bound"], args.slow_runs))
    return out


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    winds = parse_list(args.winds, WIND_NAMES, "--winds")
    total, projected = 0.0, 0.0
    print("| part | landings | wall time [s] | projected [s] |\n|---|---:|---:|---:|")
    try:
        for name, scenarios, controllers, runs in parts(args):
            start = time.perf_counter()
            run_campaign(scenarios, controllers, winds, runs, args.seed, Path(args.out) / name,
                         args.workers, log=lambda _: None)  # fmt: skip
            wall = time.perf_counter() - start
            landings = len(scenarios) * len(controllers) * len(winds) * runs
            target = args.target_runs if name == "causal" else args.target_slow_runs
            total += wall
            projected += wall * target / runs
            print(f"| {name} | {landings} | {wall:.0f} | {wall * target / runs:.0f} |",
                  flush=True)  # fmt: skip
    except CarrierLandingError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(f"| total | | {total:.0f} | {projected:.0f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
