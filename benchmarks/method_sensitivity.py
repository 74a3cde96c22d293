"""Where the improved CAPF wins over the traditional one, if anywhere.

Paired comparison on common random numbers: for each setting, run ``i`` of ``capf`` and of
``capf-improved`` meet the same sea, gusts and sensor noise (the same seed); the setting is
applied to both methods. Reported per cell: mean landing error and RMSE of each method, the
paired mean difference (improved minus traditional) with a 95 % BCa bootstrap interval over
the runs both landed, landed counts and the elevator total variation.

Settings (``paper`` scenario by default): the paper's (N 50, H 8, one held move), a move per
horizon step (``control_horizon = H``: incremental sampling matters most there), more
particles, the traditional prior's spread halved and doubled (its centre, trim, is the only
centre the traditional method has), resampling at every step and never.

Run: ``.venv/bin/python benchmarks/method_sensitivity.py [--runs 30] [--wind severe]
[--workers 2] [--scenario paper]``.
"""

from __future__ import annotations

import argparse
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np
from scipy.stats import bootstrap

import carrier_landing as cl

METHODS = ("capf", "capf-improved")
CELLS: dict[str, dict] = {
    "paper (N 50, H 8, Hc 1)": {},
    "Hc = H = 8 (a move per step)": {"control_horizon": 8},
    "N 200": {"num_particles": 200},
    "traditional spread x 0.5": {"traditional": {"sampling_std_delta_e_rad": 0.005,
                                                 "sampling_std_delta_t": 0.005}},
    "traditional spread x 2": {"traditional": {"sampling_std_delta_e_rad": 0.02,
                                               "sampling_std_delta_t": 0.02}},
    "resample every step": {"resample_threshold": 1.0},
    "never resample": {"resample_threshold": 0.0},
}  # fmt: skip


def _overrides(setting: dict) -> dict:
    out = {}
    for section in ("capf", "capf_improved"):
        for key, value in setting.items():
            if key != "traditional":
                out[f"controller.{section}.{key}"] = value
    for key, value in setting.get("traditional", {}).items():
        out[f"controller.capf.{key}"] = value
    return out


def fly(args) -> tuple:
    scenario_name, wind, cell, seed = args
    scenario = cl.with_overrides(
        cl.load_scenario(None, scenario_name),
        {"environment.wind.scale": wind, **_overrides(CELLS[cell])},
    )
    out = []
    for method in METHODS:
        s = cl.simulate(scenario, seed=seed, controller=method).summary
        out.append(
            (s["status"] == "landed", s["landing_error_m"] or np.nan, s["rmse_m"] or np.nan,
             s["control_total_variation"]["delta_e_rad"])
        )  # fmt: skip
    return cell, seed, out


def _interval(diff: np.ndarray) -> tuple[float, float]:
    if diff.size < 3 or np.allclose(diff, diff[0]):
        return (float("nan"), float("nan"))
    res = bootstrap((diff,), np.mean, method="BCa", random_state=0, n_resamples=4000)
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def report(cell: str, rows: list) -> str:
    a = np.array([[*r[0], *r[1]] for r in rows], dtype=float)  # trad 0-3, improved 4-7
    both = (a[:, 0] > 0) & (a[:, 4] > 0)
    d_err = a[both, 5] - a[both, 1]
    d_rmse = a[both, 6] - a[both, 2]
    lo, hi = _interval(d_err)
    rlo, rhi = _interval(d_rmse)
    return (
        f"| {cell} | {a[a[:, 0] > 0, 1].mean():.4f} / {a[a[:, 4] > 0, 5].mean():.4f} | "
        f"{d_err.mean():+.4f} [{lo:+.4f}, {hi:+.4f}] | "
        f"{a[a[:, 0] > 0, 2].mean():.4f} / {a[a[:, 4] > 0, 6].mean():.4f} | "
        f"{d_rmse.mean():+.4f} [{rlo:+.4f}, {rhi:+.4f}] | "
        f"{int(a[:, 0].sum())} / {int(a[:, 4].sum())} | "
        f"{a[:, 3].mean():.2f} / {a[:, 7].mean():.2f} |"
    )


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--runs", type=int, default=30)
    parser.add_argument("--wind", default="severe")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--scenario", default="paper")
    parser.add_argument(
        "--skip", default="", help="comma-separated substrings of settings to leave out"
    )
    args = parser.parse_args()
    skip = [t for t in args.skip.split(",") if t]
    cells = [c for c in CELLS if not any(t in c for t in skip)]
    tasks = [(args.scenario, args.wind, c, s) for c in cells for s in range(1, args.runs + 1)]
    start = time.perf_counter()
    results: dict[str, list] = {c: [] for c in cells}
    with ProcessPoolExecutor(args.workers) as pool:
        for cell, _, out in pool.map(fly, tasks, chunksize=1):
            results[cell].append(out)
    print(f"{args.scenario} scenario, {args.wind} wind, {args.runs} paired runs per cell")
    print(
        "| setting | landing error trad / impr [m] | paired diff impr - trad [95 % BCa] | "
        "RMSE trad / impr [m] | paired diff [95 % BCa] | landed trad / impr | "
        "TV delta_e trad / impr [rad] |"
    )
    print("|---|---|---|---|---|---|---|")
    for cell, rows in results.items():
        print(report(cell, rows))
    print(f"({time.perf_counter() - start:.0f} s)")


if __name__ == "__main__":
    main()
