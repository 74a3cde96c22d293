"""The bound, factor by factor: what each kind of knowledge is worth, measured apart.

The ``lqr-bound`` (the ``lqr`` given chosen parts of the truth) flies a full two-level
factorial of four factors on common random numbers (run ``i`` of every cell meets the same
sea, gusts and sensor errors, the campaign's seeds):

* ``state``: the true state instead of the measured one;
* ``deck``: the true future deck instead of the predictor's;
* ``wind``: the true wind now and over the preview instead of the told wind held;
* ``horizon``: a preview of ``--long`` steps instead of ``--short`` (the NMPCs' 8).

With every factor off it is the causal ``lqr`` on the NMPCs' information (0.16 s of
predicted deck, the measured state, the told wind). The causal controllers named by
``--controllers`` fly the same runs beside it. Each cell is one campaign folder under
``--out`` (resumable; the same command after an interruption flies what is missing), and
the script prints and writes ``OUT/bound_factorial.md``: per cell the landed rate, RMSE and
landing error; per factor its Shapley part of the gap between the causal LQR and the full
bound, and its main effect, each a mean over the runs with a 95 % interval
(:mod:`carrier_landing.campaign.factorial`); and each causal controller's distance to the
causal LQR, so that the gap from any of them to the bound is split into parts.

Run (``docs/comparison.md`` gives the figures)::

    .venv/bin/python benchmarks/bound_factorial.py --runs 30 --winds moderate,severe
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from carrier_landing.campaign.campaign import WIND_NAMES, parse_list, run_campaign
from carrier_landing.campaign.compare import landed_values
from carrier_landing.campaign.factorial import cells, main_effects, shapley_parts
from carrier_landing.campaign.stats import bootstrap_mean_interval, paired_t_interval
from carrier_landing.campaign.store import read_campaign
from carrier_landing.config import load_scenario, with_overrides
from carrier_landing.errors import CarrierLandingError
from carrier_landing.output import write_text

FACTORS = ("state", "deck", "wind", "horizon")
# column -> (label, display scale, unit)
METRICS = {
    "rmse_m": ("RMSE", 1000.0, "mm"),
    "landing_error_m": ("landing error", 1000.0, "mm"),
    "tracking_cost": ("tracking cost", 1.0, ""),
}
BCA_MIN = 20  # as the comparison: BCa from 20 runs, Student t below


def parse_args(argv: list[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=30, help="runs per cell")
    parser.add_argument("--winds", default="moderate,severe")
    parser.add_argument("--scenario", default="realistic", choices=("paper", "realistic"))
    parser.add_argument("--seed", type=int, default=2024)
    parser.add_argument("--short", type=int, default=8, help="preview steps, horizon off")
    parser.add_argument("--long", type=int, default=50, help="preview steps, horizon on")
    parser.add_argument(
        "--controllers",
        default="capf-improved,mppi",
        help="causal controllers flown beside the factorial ('' for none)",
    )
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", default="results/bound_factorial")
    parser.add_argument(
        "--report-only",
        action="store_true",
        help="fly nothing: report the folders under --out as they are",
    )
    return parser.parse_args(argv)  # fmt: skip


def cell_name(cell) -> str:
    return "+".join(f for f in FACTORS if f in cell) or "none"


def cell_overrides(cell, short: int, long: int) -> dict:
    section = "controller.lqr_bound"
    return {
        f"{section}.true_state": "state" in cell,
        f"{section}.true_deck": "deck" in cell,
        f"{section}.true_wind": "wind" in cell,
        f"{section}.preview_steps": long if "horizon" in cell else short,
    }


def interval(values: np.ndarray, rng: np.random.Generator) -> tuple[float, float, float]:
    values = values[np.isfinite(values)]
    if values.size >= BCA_MIN:
        return bootstrap_mean_interval(values, rng)
    return paired_t_interval(values)


def _shown(triple, scale: float) -> str:
    mean, low, high = (scale * v for v in triple)
    digits = 1 if scale > 1 else 3
    return f"{mean:+.{digits}f} [{low:+.{digits}f}, {high:+.{digits}f}]"


def read(args) -> tuple[dict, pd.DataFrame | None]:
    """The runs of every cell's folder and of the causal folder (``None`` if absent)."""
    out = Path(args.out)
    runs = {cell: read_campaign(out / cell_name(cell)) for cell in cells(FACTORS)}
    causal = read_campaign(out / "causal") if (out / "causal").is_dir() else None
    return runs, causal


def fly(args, log=print) -> tuple[dict, pd.DataFrame | None]:
    """Fly every cell (and the causal controllers); returns cell -> runs, and the causal runs."""
    base = load_scenario(None, args.scenario)
    winds = parse_list(args.winds, WIND_NAMES, "--winds")
    out = Path(args.out)
    runs = {}
    for cell in cells(FACTORS):
        scenario = with_overrides(base, cell_overrides(cell, args.short, args.long))
        folder = out / cell_name(cell)
        log(f"cell {cell_name(cell)}")
        run_campaign(scenario, ["lqr-bound"], winds, args.runs, args.seed, folder, args.workers,
                     log=lambda _: None)  # fmt: skip
        runs[cell] = read_campaign(folder)
    causal = None
    controllers = parse_list(args.controllers, None, "--controllers") if args.controllers else []
    if controllers:
        folder = out / "causal"
        log(f"causal controllers {', '.join(controllers)}")
        run_campaign(base, controllers, winds, args.runs, args.seed, folder, args.workers,
                     log=lambda _: None)  # fmt: skip
        causal = read_campaign(folder)
    return runs, causal


def _column(frame: pd.DataFrame, wind: str, metric: str, runs: int) -> np.ndarray:
    """The metric of runs ``0 .. runs-1`` of ``wind`` (nan where a run did not land)."""
    return landed_values(frame[frame["wind"] == wind], metric, runs)


def report(args, runs: dict, causal: pd.DataFrame | None) -> str:
    winds = parse_list(args.winds, WIND_NAMES, "--winds")
    rng = np.random.default_rng(args.seed)
    lines = [
        f"`lqr-bound` factorial, {args.scenario} scenario, seed {args.seed}, {args.runs} runs "
        f"per cell; horizon: {args.short} -> {args.long} steps. Lengths in mm, the tracking "
        f"cost as it is; intervals 95 %, over the runs every cell landed (BCa from {BCA_MIN} "
        "runs, Student t below). A part or effect is what switching the factor on gains "
        "(positive: the metric falls).",
        "",
    ]
    for wind in winds:
        lines += [f"### {wind} wind", "",
                  "| cell | landed | RMSE [mm] | landing error [mm] | tracking cost |",
                  "|---|---:|---:|---:|---:|"]  # fmt: skip
        values = {m: {c: _column(runs[c], wind, m, args.runs) for c in runs} for m in METRICS}
        for cell in cells(FACTORS):
            landed = int(np.isfinite(values["rmse_m"][cell]).sum())
            lines.append(
                f"| {cell_name(cell)} | {landed}/{args.runs} | "
                f"{1000 * np.nanmean(values['rmse_m'][cell]):.1f} | "
                f"{1000 * np.nanmean(values['landing_error_m'][cell]):.1f} | "
                f"{np.nanmean(values['tracking_cost'][cell]):.3f} |"
            )
        lines.append("")
        for metric, (label, scale, unit) in METRICS.items():
            v = values[metric]
            keep = np.all([np.isfinite(v[c]) for c in v], axis=0)
            v = {c: a[keep] for c, a in v.items()}
            none, full = frozenset(), frozenset(FACTORS)
            gap = interval(v[none] - v[full], rng)
            parts = shapley_parts(v, FACTORS)
            effects = main_effects(v, FACTORS)
            digits = 1 if scale > 1 else 3
            head = f" [{unit}]" if unit else ""
            lines += [
                f"**{label}**, {int(keep.sum())} runs every cell landed: causal LQR "
                f"{scale * v[none].mean():.{digits}f}, full bound "
                f"{scale * v[full].mean():.{digits}f}, gap {_shown(gap, scale)}.",
                "",
                f"| factor | Shapley part of the gap{head} | main effect{head} |",
                "|---|---:|---:|",
            ]
            for f in FACTORS:
                lines.append(f"| {f} | {_shown(interval(parts[f], rng), scale)} | "
                             f"{_shown(interval(effects[f], rng), scale)} |")  # fmt: skip
            if causal is not None:
                lines += ["", f"| controller minus causal LQR{head} (positive: worse) | runs |",
                          "|---|---:|"]  # fmt: skip
                for name in dict.fromkeys(causal["controller"]):
                    y = _column(causal[causal["controller"] == name], wind, metric, args.runs)
                    both = np.isfinite(y) & keep
                    d = interval(y[both] - _column(runs[none], wind, metric, args.runs)[both],
                                 rng)  # fmt: skip
                    lines.append(f"| {name}: {_shown(d, scale)} | {int(both.sum())} |")
            lines.append("")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    args = parse_args(argv)
    start = time.perf_counter()
    try:
        runs, causal = read(args) if args.report_only else fly(args)
    except CarrierLandingError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    text = report(args, runs, causal)
    path = Path(args.out) / "bound_factorial.md"
    write_text(text + f"\n({time.perf_counter() - start:.0f} s)\n", path)
    print(text)
    print(f"wrote {path} ({time.perf_counter() - start:.0f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
