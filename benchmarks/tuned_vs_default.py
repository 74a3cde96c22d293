"""Each controller's tuned design against its own default, paired on the comparison's seeds.

The two campaign folders must be of one seed (common random numbers: run ``i`` of a wind is
the same sea, gusts and sensor errors in both). Per controller and wind, over every run
both flew: the traps of each and the exact McNemar test of the discordant pairs; over the
runs both landed: the paired differences tuned minus default of the tracking cost, RMSE
and landing error with 95 % intervals (``carrier_landing.campaign.compare``), Holm over the
whole table (``*``); the loads, the elevator's travel and the step time of each. This is
the only unbiased measure of what the tuning bought: the search chose on tuning seeds, and
its own scores are biased low by the choice.

Run (``docs/comparison.md``, "Tuning")::

    .venv/bin/python benchmarks/tuned_vs_default.py --default results/own \\
        --tuned results/tuned --out results/tuned/tuned_vs_default.md
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import pandas as pd

from carrier_landing.campaign.compare import compare, with_holm
from carrier_landing.campaign.store import read_campaign
from carrier_landing.campaign.tables import number, paired_cell, trapped_only_cell
from carrier_landing.errors import CarrierLandingError, ConfigError
from carrier_landing.output import write_text

TUNED = " tuned"


def paired_table(default: pd.DataFrame, tuned: pd.DataFrame) -> pd.DataFrame:
    """One row per controller and wind flown in both: ``compare`` of the tuned design
    against its default as the reference, Holm over the whole table."""
    rows = []
    for (scenario, controller, wind), mine in tuned.groupby(["scenario", "controller", "wind"]):
        ref = default[(default["scenario"] == scenario) & (default["controller"] == controller)
                      & (default["wind"] == wind)]  # fmt: skip
        if ref.empty:
            continue
        seeds = ref[["run", "seed"]].merge(mine[["run", "seed"]], on="run")
        if (seeds["seed_x"] != seeds["seed_y"]).any():
            raise ConfigError(f"tuned_vs_default: {controller} {wind}: the folders are not of "
                              "one seed (their runs' seeds differ)")  # fmt: skip
        both = pd.concat([ref, mine.assign(controller=controller + TUNED)], ignore_index=True)
        table = compare(both, reference=controller, interval="t")
        row = table[table["controller"] == controller + TUNED].iloc[0].copy()
        reference = table[table["controller"] == controller].iloc[0]
        for column in ("n_z_std_mean_g", "control_tv_delta_e_mean_rad", "step_time_p95_ms",
                       "trap_rate", "sees"):  # fmt: skip
            row[f"default_{column}"] = reference[column]
        rows.append(row)
    if not rows:
        raise ConfigError("tuned_vs_default: no controller and wind flown in both folders")
    return with_holm(pd.DataFrame(rows).reset_index(drop=True))


def markdown(table: pd.DataFrame) -> str:
    lines = [
        "| Controller | Wind | Pairs | Traps, default / tuned | Trapped only: tuned / default "
        "(McNemar p) | Δ tracking cost (95 % CI) | Δ RMSE, mm | Δ landing error, mm | "
        "n_z std, g | Elevator TV, rad | Step p95, ms | Tuned sees |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|",
    ]
    for _, r in table.iterrows():
        lines.append(" | ".join([
            f"| {r['controller'].removesuffix(TUNED)}", r["wind"], f"{r['pairs']:.0f}",
            f"{100 * r['default_trap_rate']:.0f} / {100 * r['trap_rate']:.0f} %",
            trapped_only_cell(r), paired_cell(r, "tracking_cost", "", 1.0, 3),
            paired_cell(r, "rmse"), paired_cell(r, "landing_error"),
            f"{number(r['default_n_z_std_mean_g'], 3)} → {number(r['n_z_std_mean_g'], 3)}",
            f"{number(r['default_control_tv_delta_e_mean_rad'], 2)} → "
            f"{number(r['control_tv_delta_e_mean_rad'], 2)}",
            f"{number(r['default_step_time_p95_ms'], 2)} → {number(r['step_time_p95_ms'], 2)}",
            f"{r['sees'] if isinstance(r['sees'], str) else ''} |",
        ]))  # fmt: skip
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--default", required=True, action="append",
                        help="campaign folder(s) of the default designs")  # fmt: skip
    parser.add_argument("--tuned", required=True, action="append",
                        help="campaign folder(s) of the tuned designs (the same seed)")  # fmt: skip
    parser.add_argument("--out", help="where to write the Markdown table")
    args = parser.parse_args(argv)
    try:
        default = pd.concat([read_campaign(Path(d)) for d in args.default], ignore_index=True)
        tuned = pd.concat([read_campaign(Path(d)) for d in args.tuned], ignore_index=True)
        text = markdown(paired_table(default, tuned))
    except CarrierLandingError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.out:
        write_text(text, Path(args.out))
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
