"""Accuracy against the horizon and the sample count: why a sampling NMPC does not gain
from a longer horizon where a solved one does.

Each cell is a controller at a horizon ``H``, a number of moves ``H_c`` and (for the
sampling controllers) a sample count ``N``, flown on the same ``--runs`` landings
(realistic scenario, ``--wind``, seed 2024: the comparison's runs 0 .. RUNS-1). Printed per
cell: landed, RMSE, landing error and the tracking cost (the objective every controller is
asked to minimise: a method that gets *worse in its own objective* at a longer horizon is
failing to solve its problem, not trading accuracy for something the cost prefers), each
with the paired difference against the controller's own default cell (95 % t interval
over the runs both landed).

Run: ``.venv/bin/python benchmarks/horizon_sweep.py --runs 30``
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from carrier_landing.campaign.campaign import run_campaign
from carrier_landing.campaign.compare import landed_values
from carrier_landing.campaign.stats import paired_t_interval
from carrier_landing.campaign.store import read_campaign
from carrier_landing.config import load_scenario, with_overrides
from carrier_landing.errors import CarrierLandingError
from carrier_landing.output import write_text

# (label, controller, section, settings); the first cell of a controller is its reference.
CELLS = [
    ("capf-improved H8 Hc1 N50", "capf-improved", "capf_improved", {}),
    ("capf-improved H25 Hc4 N50", "capf-improved", "capf_improved",
     {"horizon": 25, "control_horizon": 4}),
    ("capf-improved H25 Hc4 N200", "capf-improved", "capf_improved",
     {"horizon": 25, "control_horizon": 4, "num_particles": 200}),
    ("mppi H8 N50", "mppi", "mppi", {}),
    ("mppi H25 N50", "mppi", "mppi", {"horizon": 25}),
    ("mppi H25 N200", "mppi", "mppi", {"horizon": 25, "num_samples": 200}),
    ("nmpc-sqp H8 Hc1", "nmpc-sqp", "nmpc_sqp", {"horizon": 8, "control_horizon": 1}),
    ("nmpc-sqp H25 Hc4", "nmpc-sqp", "nmpc_sqp", {}),
]  # fmt: skip
METRICS = (("rmse_m", 1000.0, "{:.1f}"), ("landing_error_m", 1000.0, "{:.1f}"),
           ("tracking_cost", 1.0, "{:.3f}"))  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=30)
    parser.add_argument("--wind", default="moderate")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", default="results/horizon_sweep")
    args = parser.parse_args(argv)
    start = time.perf_counter()
    base = load_scenario(None, "realistic")
    flown, reference = {}, {}
    try:
        for label, controller, section, settings in CELLS:
            scenario = with_overrides(base, {f"controller.{section}.{k}": v
                                             for k, v in settings.items()})  # fmt: skip
            folder = Path(args.out) / label.replace(" ", "_")
            run_campaign(scenario, [controller], [args.wind], args.runs, 2024, folder,
                         args.workers, log=lambda _: None)  # fmt: skip
            flown[label] = read_campaign(folder)
            reference.setdefault(controller, label)
    except CarrierLandingError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    lines = [f"Realistic scenario, {args.wind} wind, {args.runs} runs per cell, seed 2024. "
             "Δ: paired difference against the controller's first cell, 95 % t interval.",
             "", "| cell | landed | RMSE [mm] (Δ) | landing error [mm] (Δ) | tracking cost (Δ) | "
             "step ms |", "|---|---:|---:|---:|---:|---:|"]  # fmt: skip
    for label, controller, _, _ in CELLS:
        runs, ref = flown[label], flown[reference[controller]]
        cells = []
        for metric, scale, fmt in METRICS:
            mine = landed_values(runs, metric, args.runs)
            theirs = landed_values(ref, metric, args.runs)
            text = fmt.format(scale * np.nanmean(mine))
            if label != reference[controller]:
                mean, low, high = (scale * v for v in paired_t_interval(mine - theirs))
                text += f" ({fmt.format(mean)} [{fmt.format(low)}, {fmt.format(high)}])"
            cells.append(text)
        landed = int((runs["status"] == "landed").sum())
        step = runs["step_time_mean_ms"].astype(float).mean()
        lines.append(f"| {label} | {landed}/{len(runs)} | {' | '.join(cells)} | {step:.2f} |")
    text = "\n".join(lines) + f"\n\n({time.perf_counter() - start:.0f} s)\n"
    write_text(text, Path(args.out) / "horizon_sweep.md")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
