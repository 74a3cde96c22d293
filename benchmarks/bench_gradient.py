"""The routes to a fast gradient NMPC, measured in one run: IPOPT (the reference solver),
CasADi's generic SQP real-time iteration and the condensed SQP (``nmpc-sqp``), at the
paper's horizon (8 steps, one move) and a long one (25 steps, 4 moves; 50 steps, 5 moves).

Each setting flies the same landings (realistic scenario, moderate wind, seeds 1..RUNS of a
shortened approach). Printed per setting: the status of each run, the mean and 95th
percentile of the controller's step time (its own clock, ``step_time_ms``), the fallbacks,
the mean landing error and RMSE, and the step time as a ratio to IPOPT's at the same
horizon (in this run, on this machine: only ratios travel).

Run: ``.venv/bin/python benchmarks/bench_gradient.py [--runs 3] [--x0 -1000]``
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import carrier_landing as cl

SETTINGS = [
    ("nmpc-ipopt", "nmpc", 8, 1),
    ("nmpc-rti", "nmpc", 8, 1),
    ("nmpc-sqp", "nmpc_sqp", 8, 1),
    ("nmpc-ipopt", "nmpc", 25, 4),
    ("nmpc-rti", "nmpc", 25, 4),
    ("nmpc-sqp", "nmpc_sqp", 25, 4),
    ("nmpc-sqp", "nmpc_sqp", 50, 5),
]


def fly(controller: str, section: str, horizon: int, moves: int, runs: int, x0: float):
    scenario = cl.with_overrides(
        cl.load_scenario(None, "realistic"),
        {"environment.wind.scale": "moderate", "initial_x_m": x0,
         f"controller.{section}.horizon": horizon,
         f"controller.{section}.control_horizon": moves},
    )  # fmt: skip
    rows = []
    for seed in range(1, runs + 1):
        s = cl.simulate(scenario, seed=seed, controller=controller).summary
        rows.append(s)
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--x0", type=float, default=-1000.0, help="initial x, m")
    args = parser.parse_args()
    reference: dict[int, float] = {}
    print("| controller | H / moves | statuses | step ms mean / p95 | ratio to IPOPT | "
          "landing error mm | RMSE mm |")  # fmt: skip
    print("|---|---|---|---|---|---|---|")
    start = time.perf_counter()
    for controller, section, horizon, moves in SETTINGS:
        rows = fly(controller, section, horizon, moves, args.runs, args.x0)
        mean = np.mean([r["step_time_ms"]["mean"] for r in rows])
        p95 = np.mean([r["step_time_ms"]["p95"] for r in rows])
        if controller == "nmpc-ipopt":
            reference[horizon] = mean
        ratio = mean / reference[horizon] if horizon in reference else float("nan")
        landed = [r for r in rows if r["status"] == "landed"]
        error = np.mean([r["landing_error_m"] for r in landed]) * 1e3 if landed else np.nan
        rmse = np.mean([r["rmse_m"] for r in landed]) * 1e3 if landed else np.nan
        statuses = ", ".join(r["status"] for r in rows)
        print(f"| {controller} | {horizon} / {moves} | {statuses} | {mean:.2f} / {p95:.2f} | "
              f"{ratio:.2f} | {error:.1f} | {rmse:.1f} |")  # fmt: skip
    print(f"({time.perf_counter() - start:.0f} s)")


if __name__ == "__main__":
    main()
