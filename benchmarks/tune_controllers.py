"""Equal tuning effort: the one search of ``carrier_landing.campaign.tuning`` applied to each
controller, on tuning seeds disjoint from the comparison's.

For each controller: ``--budget`` candidates (its default first, then scrambled Sobol
points of its search space), each flown on the same ``--runs`` tuning landings in
``--wind``; the objective is the mean tracking cost, a run that does not trap counting
``FAILURE_COST``. Writes ``OUT/<controller>.csv`` (every candidate and its score) and
``OUT/tuning.md`` (each controller's default and pick with their scores) and
``OUT/tuned.toml``, the best settings of every controller as a scenario file for
``benchmarks/comparison.py --config`` (the evaluation then flies on the comparison's own
seeds, which no candidate saw). A controller whose ``OUT/<controller>.csv`` exists was
searched before: its best is read from it, and nothing is flown again.

Run (``docs/comparison.md`` gives the figures)::

    .venv/bin/python benchmarks/tune_controllers.py --budget 16 --runs 8
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import pandas as pd

from carrier_landing.campaign.campaign import WIND_NAMES, parse_list
from carrier_landing.campaign.tuning import FAILURE_COST, SPACES, section_of, tune
from carrier_landing.config import load_scenario
from carrier_landing.errors import CarrierLandingError, ConfigError
from carrier_landing.output import write_text

EVALUATION_SEED = 2024  # the comparison's campaign seed: never a tuning seed


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--controllers", default=",".join(SPACES))
    parser.add_argument("--budget", type=int, default=16, help="candidates per controller")
    parser.add_argument("--runs", type=int, default=8, help="tuning landings per candidate")
    parser.add_argument("--wind", default="moderate", choices=WIND_NAMES)
    parser.add_argument("--scenario", default="realistic", choices=("paper", "realistic"))
    parser.add_argument("--seed", type=int, default=7, help="the tuning seed")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", default="results/tuning")
    return parser.parse_args(argv)


def best_of(history: pd.DataFrame, controller: str) -> dict:
    """The settings of the lowest confirmed score of a search, as plain numbers."""
    row = history.loc[history["confirmed_score"].idxmin()]
    return {p.name: (int(row[p.name]) if p.integer else float(row[p.name]))
            for p in SPACES[controller]}  # fmt: skip


def toml_text(best: dict[str, dict]) -> str:
    """The tuned settings as a scenario file: one ``[controller.<section>]`` table each."""
    lines = ["# Tuned by benchmarks/tune_controllers.py (docs/comparison.md, Tuning)."]
    for controller, settings in best.items():
        lines += ["", f"[controller.{section_of(controller)}]"]
        lines += [f"{name} = {value!r}" for name, value in settings.items()]
    return "\n".join(lines) + "\n"


def _settings(row, controller: str) -> str:
    return ", ".join(f"{p.name} {row[p.name]:.4g}" for p in SPACES[controller])


def summary_text(histories: dict[str, pd.DataFrame]) -> str:
    """Per controller: the default and the pick, their settings and scores (the search's
    mean over its runs; the confirmed one over twice as many), their paired difference on
    the fresh runs alone (neither was chosen on those), the candidates that failed, and the
    pick's step time."""
    lines = ["| controller | default | its score (confirmed) | tuned | its score (confirmed) "
             "| tuned − default on the fresh runs (mean ± sd) | failed candidates "
             "| tuned step p95, ms |", "|---|---|---:|---|---:|---:|---:|---:|"]  # fmt: skip
    for controller, h in histories.items():
        pick = h.loc[h["confirmed_score"].idxmin()]
        default = h.iloc[0]
        runs = sum(c.startswith("cost_run_") for c in h.columns) // 2
        fresh = [f"cost_run_{r}" for r in range(runs, 2 * runs)]
        d = (pick[fresh] - default[fresh]).astype(float)
        failed = int((h["score"] >= FAILURE_COST).sum())
        lines.append(
            f"| {controller} | {_settings(default, controller)} | {default['score']:.3f} "
            f"({default['confirmed_score']:.3f}) | {_settings(pick, controller)} | "
            f"{pick['score']:.3f} ({pick['confirmed_score']:.3f}) | {d.mean():+.3f} ± "
            f"{d.std(ddof=1):.3f} | {failed} of {len(h)} | {pick['step_time_p95_ms']:.2f} |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    out = Path(args.out)
    start = time.perf_counter()
    try:
        if args.seed == EVALUATION_SEED:
            raise ConfigError(f"--seed {args.seed} is the comparison's: tune on other seeds")
        controllers = parse_list(args.controllers, tuple(SPACES), "--controllers")
        scenario = load_scenario(None, args.scenario)
        out.mkdir(parents=True, exist_ok=True)
        histories = {}
        for controller in controllers:
            path = out / f"{controller}.csv"
            if path.is_file():  # searched before: its search is kept, not flown again
                histories[controller] = pd.read_csv(path, keep_default_na=False,
                                                    na_values=[""])  # fmt: skip
                print(f"{controller}: searched before ({path})")
                continue
            result = tune(scenario, controller, args.budget, args.runs, args.wind, args.seed,
                          args.workers)  # fmt: skip
            write_text(result.history.to_csv(index=False), path)
            histories[controller] = result.history
    except CarrierLandingError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    best = {c: best_of(h, c) for c, h in histories.items()}
    path = out / "tuned.toml"
    write_text(toml_text(best), path)
    write_text(summary_text(histories), out / "tuning.md")
    print(path.read_text())
    print((out / "tuning.md").read_text())
    print(f"wrote {path} ({time.perf_counter() - start:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
