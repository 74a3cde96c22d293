"""The comparison: every controller x wind x both scenarios, on common random
numbers, with paired differences against ``capf-improved``.

One campaign directory holds it all (``carrier_landing.campaign``: resumable, run ``i`` of
every controller in a scenario and wind meets the same sea, gusts and sensor noise), with
its ``report.html``; this script then writes the Markdown tables for ``docs/comparison.md``
(one per scenario: success with Wilson intervals, landing error and RMSE with the paired
differences and their intervals, touchdown dispersion, ``n_z``, control total variation,
step time; the definitions are in ``docs/comparison.md``'s method section).

Run (the full comparison; hours on two cores with nmpc-ipopt and mppi in it)::

    .venv/bin/python benchmarks/comparison.py --runs 100 --workers 2

Interrupted, the same command resumes where it stopped. ``--controllers`` defaults to every
built-in controller of the registry; ``--config`` applies a scenario file on top of both
named scenarios (e.g. a short approach to try the script).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import pandas as pd

from carrier_landing.campaign.campaign import WIND_NAMES, parse_list, run_campaign
from carrier_landing.campaign.compare import INTERVALS, REFERENCE
from carrier_landing.campaign.report import markdown_report, table4, write_report
from carrier_landing.campaign.store import load_spec, read_campaign
from carrier_landing.config import load_scenario
from carrier_landing.config.loading import SCENARIOS
from carrier_landing.control.registry import CONTROLLER_KINDS, resolve_factory
from carrier_landing.errors import CarrierLandingError, ConfigError
from carrier_landing.output import write_text

DEFAULT_WINDS = "light,moderate,severe"


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--controllers",
        default=",".join(CONTROLLER_KINDS),
        help="comma-separated controllers (default: every built-in)",
    )
    parser.add_argument("--winds", default=DEFAULT_WINDS, help="comma-separated wind scales")
    parser.add_argument(
        "--scenarios", default=",".join(SCENARIOS), help="comma-separated named scenarios"
    )
    parser.add_argument("--runs", type=int, default=100, help="runs per cell")
    parser.add_argument("--seed", type=int, default=2024, help="campaign seed")
    parser.add_argument("--out", default="results/comparison", help="campaign directory")
    parser.add_argument("--workers", type=int, default=2, help="Dask workers (0: serial)")
    parser.add_argument("--config", default=None, help="scenario TOML on top of each scenario")
    parser.add_argument(
        "--interval",
        default="bca",
        choices=INTERVALS,
        help="interval of the paired differences: BCa bootstrap or Student t",
    )
    parser.add_argument(
        "--merge",
        default=None,
        help="comma-separated campaign directories of one seed to report together (flies "
        "nothing; e.g. the cheap controllers at 100 runs and the slow ones at fewer); "
        "DIR=NAME+NAME takes only those controllers of DIR",
    )
    parser.add_argument(
        "--markdown",
        default=None,
        help="where to write the tables (default: OUT/comparison_tables.md)",
    )
    return parser.parse_args(argv)  # fmt: skip


KEY = ["scenario", "controller", "wind", "run"]


def merged_runs(directories: list[str], seed: int) -> tuple[pd.DataFrame, dict]:
    """The runs of several campaign directories flown with ``seed`` (common random numbers
    across them), refused when a seed differs or a run appears in two of them."""
    frames, spec = [], {}
    for entry in directories:
        directory, _, only = entry.partition("=")
        spec = load_spec(directory)
        if int(spec.get("seed", -1)) != seed:
            raise ConfigError(
                f"--merge: {directory!r} was flown with seed {spec.get('seed')!r}, not {seed}; "
                "only campaigns of one seed share their disturbances"
            )
        runs = read_campaign(directory)
        if "scenario" not in runs.columns or runs["scenario"].isna().any():
            raise ConfigError(f"--merge: {directory!r} has runs without a scenario")
        if only:
            names = only.split("+")
            missing = sorted(set(names) - set(runs["controller"]))
            if missing:
                raise ConfigError(f"--merge: {directory!r} has no runs of {', '.join(missing)}")
            runs = runs[runs["controller"].isin(names)]
        frames.append(runs)
    runs = pd.concat(frames, ignore_index=True)
    twice = runs.duplicated(KEY, keep=False)
    if twice.any():
        first = runs.loc[twice, KEY].iloc[0].tolist()
        raise ConfigError(f"--merge: run {first} is in more than one directory")
    counts = runs.groupby(["scenario", "controller", "wind"]).size()
    low, high = int(counts.min()), int(counts.max())
    merged = {
        **spec,
        "seed": seed,
        "controllers": list(dict.fromkeys(runs["controller"])),
        "winds": list(dict.fromkeys(runs["wind"])),
        "runs": str(low) if low == high else f"{low}-{high}",
        "merged_from": list(directories),
    }
    return runs, merged


def comparison_markdown(runs: pd.DataFrame, seed: int, interval: str, command: str) -> str:
    """The Markdown tables of a comparison campaign, one per scenario, with how they were
    made (the command and the statistic of the intervals)."""
    table = table4(runs, seed=seed, interval=interval)
    method = "BCa bootstrap (Student t below 20 pairs)" if interval == "bca" else "Student t"
    head = (
        f"Made by `{command}`. Paired differences: controller minus {REFERENCE}, over the "
        f"runs both landed, 95 % {method} interval; success: Wilson 95 % interval.\n\n"
    )
    return head + markdown_report(table)


def _write_tables(runs: pd.DataFrame, args, command: str, directory: Path) -> Path:
    """Print the comparison tables and write them to ``--markdown`` (default: into the
    campaign directory); returns where."""
    text = comparison_markdown(runs, args.seed, args.interval, command)
    path = Path(args.markdown) if args.markdown else directory / "comparison_tables.md"
    write_text(text, path)
    print(text)
    return path


def _merge(args, command: str) -> int:
    try:
        runs, spec = merged_runs(parse_list(args.merge, None, "--merge"), args.seed)
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        report = write_report(out, runs, spec)
    except CarrierLandingError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    path = _write_tables(runs, args, command, out)
    print(f"wrote {path} (report: {report[-1]})")
    return 0


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    command = "python benchmarks/comparison.py " + " ".join(argv if argv is not None
                                                           else sys.argv[1:])  # fmt: skip
    if args.merge:
        return _merge(args, command.strip())
    try:
        controllers = parse_list(args.controllers, None, "--controllers")
        for name in controllers:
            resolve_factory(name)  # an unknown name is one line, before anything runs
        winds = parse_list(args.winds, WIND_NAMES, "--winds")
        names = parse_list(args.scenarios, tuple(SCENARIOS), "--scenarios")
        scenarios = [load_scenario(args.config, name) for name in names]
        start = time.perf_counter()
        result = run_campaign(
            scenarios, controllers, winds, args.runs, args.seed, args.out, args.workers
        )
    except CarrierLandingError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    path = _write_tables(read_campaign(result.directory), args, command.strip(), result.directory)
    print(f"wrote {path} ({time.perf_counter() - start:.0f} s; report: {result.report[-1]})")
    return 1 if result.errors else 0


if __name__ == "__main__":
    sys.exit(main())
