"""How much of each controller's landing error is the navigation's height bias.

The realistic scenario draws one ship-relative height bias per run (``[sensors]
state_bias_std``, 0.15 m; ``docs/landing.md``), which no sensor the aircraft carries can
tell from its height. A controller that holds its *measured* height on the slope touches
down that bias away from where it aimed: the vertical miss is about ``-b_h``. This script
reads a campaign folder, rebuilds each landed run's sensors from its seed (no flight: the
bias is drawn when the run is built) and, per scenario, controller and wind, fits the
signed vertical miss on the run's height bias (least squares, slope and R^2 with a 95 %
interval on the slope) and sets the landing error beside the floor ``mean |b_h|`` of the
same runs and beside ``mean |miss + b_h|``, the error left once the bias is taken out.

Run (``docs/comparison.md`` gives the figures)::

    .venv/bin/python benchmarks/navigation_floor.py results/own --out results/own/floor.md
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

from carrier_landing.aircraft.state import H
from carrier_landing.campaign.runner import scenario_for_wind
from carrier_landing.campaign.store import load_spec, read_campaign
from carrier_landing.errors import CarrierLandingError
from carrier_landing.output import write_text
from carrier_landing.simulation.schema import Status
from carrier_landing.simulation.setup import build_run


def height_biases(directory: str | Path, runs: pd.DataFrame) -> pd.Series:
    """The ship-relative height bias each run's sensors drew, by row of ``runs``."""
    scenarios = load_spec(directory)["scenarios"]
    cache: dict[tuple[str, str, int], float] = {}
    values = []
    for row in runs.itertuples():
        key = (row.scenario, row.wind, int(row.seed))
        if key not in cache:  # every controller of a wind shares the run's seed
            scenario = scenario_for_wind(scenarios[row.scenario], row.wind)
            run = build_run(scenario, int(row.seed), "hold-trim")
            cache[key] = float(run.sensors.navigation_bias[H])
        values.append(cache[key])
    return pd.Series(values, index=runs.index, name="height_bias_m")


def floor_table(runs: pd.DataFrame) -> pd.DataFrame:
    """Per scenario, controller and wind, over the landed runs: the fit of the signed
    vertical miss on the height bias, the landing error, the bias floor and what is left."""
    rows = []
    landed = runs[runs["status"] == Status.LANDED.value]
    for (scenario, controller, wind), g in landed.groupby(
        ["scenario", "controller", "wind"], sort=False
    ):
        bias, miss = g["height_bias_m"].to_numpy(), g["vertical_miss_m"].to_numpy()
        fit = stats.linregress(bias, miss)
        half = stats.t.ppf(0.975, len(g) - 2) * fit.stderr
        rows.append({
            "scenario": scenario, "controller": controller, "wind": wind, "runs": len(g),
            "landing_error_mm": 1e3 * np.mean(np.abs(miss)),
            "bias_floor_mm": 1e3 * np.mean(np.abs(bias)),
            "without_bias_mm": 1e3 * np.mean(np.abs(miss + bias)),
            "slope": fit.slope, "slope_low": fit.slope - half, "slope_high": fit.slope + half,
            "r_squared": fit.rvalue**2,
        })  # fmt: skip
    return pd.DataFrame(rows)


def markdown(table: pd.DataFrame) -> str:
    lines = [
        "| scenario | controller | wind | landings | landing error [mm] | mean abs. height "
        "bias [mm] | abs. miss + bias [mm] | slope of miss on bias (95 % CI) | R^2 |",
        "|---|---|---|---:|---:|---:|---:|---:|---:|",
    ]
    for r in table.itertuples():
        lines.append(
            f"| {r.scenario} | {r.controller} | {r.wind} | {r.runs} | {r.landing_error_mm:.1f} "
            f"| {r.bias_floor_mm:.1f} | {r.without_bias_mm:.1f} | {r.slope:+.2f} "
            f"({r.slope_low:+.2f} to {r.slope_high:+.2f}) | {r.r_squared:.2f} |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("folder", help="a campaign folder")
    parser.add_argument("--out", help="where to write the Markdown table")
    args = parser.parse_args(argv)
    try:
        runs = read_campaign(args.folder)
        runs["height_bias_m"] = height_biases(args.folder, runs)
    except CarrierLandingError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    text = markdown(floor_table(runs))
    print(text)
    if args.out:
        write_text(text, args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
