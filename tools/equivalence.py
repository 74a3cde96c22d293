"""Paired equivalence check of two source trees: do they fly the same landings within
Monte Carlo error?

A change that moves results by round-off or by new random draws is accepted when, over the
same seeds (common random numbers: run ``i`` meets the same sea and gusts in both trees),
every paired 95 % t interval of ``new - old`` contains 0, for the landing error and the
RMSE of each scenario and wind, and the statuses agree run by run. Then the golden landings
are re-pinned (``tools/pin_summaries.py``).

Run (each tree imported through ``PYTHONPATH``, in its own process)::

    .venv/bin/python tools/equivalence.py fly OLD_TREE/src old.json [--seeds 20]
    .venv/bin/python tools/equivalence.py fly src new.json
    .venv/bin/python tools/equivalence.py compare old.json new.json

(``--first`` and ``--cells`` fly more runs of some cells; ``compare`` takes comma-separated
files on each side.)
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

import numpy as np
from scipy import stats

SCENARIOS = ("paper", "realistic")
WINDS = ("light", "moderate", "severe")
CONTROLLER = "capf-improved"
METRICS = ("landing_error_m", "rmse_m")


def _fly_here(seeds: int, first: int = 0, cells: str = "") -> list[dict]:
    from carrier_landing.campaign.runner import run_one
    from carrier_landing.config import named_scenario

    rows = []
    for scenario in SCENARIOS:
        data = named_scenario(scenario).model_dump(mode="json")
        for wind in WINDS:
            if cells and f"{scenario}/{wind}" not in cells.split(","):
                continue
            for run in range(first, first + seeds):
                row = run_one(data, CONTROLLER, wind, run, 2024)
                keys = ("scenario", "wind", "run", "status", *METRICS)
                rows.append({k: row.get(k) for k in keys})
    return rows


def fly(source: str, out: str, seeds: int, first: int = 0, cells: str = "") -> None:
    """Fly the runs with the package found in ``source`` (a child process)."""
    env = {**os.environ, "PYTHONPATH": os.path.abspath(source)}
    here = os.path.dirname(os.path.abspath(__file__))
    code = (
        f"import json, sys; sys.path.insert(0, {here!r}); import equivalence; "
        f"json.dump(equivalence._fly_here({seeds}, {first}, {cells!r}), open({out!r}, 'w'))"
    )
    subprocess.run([sys.executable, "-c", code], env=env, check=True)


def _rows(paths: str) -> dict:
    """The runs of one or more result files (comma-separated), by scenario, wind, run."""
    rows = [r for path in paths.split(",") for r in json.load(open(path))]
    return {(r["scenario"], r["wind"], r["run"]): r for r in rows}


def compare(old_path: str, new_path: str) -> bool:
    """Print the paired intervals; True where every one contains 0 and statuses agree."""
    old = _rows(old_path)
    new = _rows(new_path)
    ok = True
    print("| scenario | wind | metric | old mean | new mean | paired 95 % interval of new - old |")
    print("|---|---|---|---|---|---|")
    for scenario in SCENARIOS:
        for wind in WINDS:
            keys = sorted(k for k in old if k[:2] == (scenario, wind) and k in new)
            if not keys:
                continue
            same = [old[k]["status"] == new[k]["status"] for k in keys]
            ok &= all(same)
            both = [k for k in keys if old[k]["status"] == new[k]["status"] == "landed"]
            for metric in METRICS:
                a = np.array([old[k][metric] for k in both], dtype=float)
                b = np.array([new[k][metric] for k in both], dtype=float)
                d = b - a
                half = stats.t.ppf(0.975, d.size - 1) * d.std(ddof=1) / np.sqrt(d.size)
                lo, hi = d.mean() - half, d.mean() + half
                ok &= bool(lo <= 0.0 <= hi) or bool(np.all(d == 0.0))
                print(f"| {scenario} | {wind} | {metric} | {a.mean():.4f} | {b.mean():.4f} | "
                      f"{lo:+.4f} .. {hi:+.4f} |")  # fmt: skip
            print(f"<!-- {scenario}/{wind}: {sum(same)}/{len(keys)} statuses agree, "
                  f"{len(both)} landed in both -->")  # fmt: skip
    print("equivalent" if ok else "NOT equivalent")
    return ok


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    f = sub.add_parser("fly")
    f.add_argument("source")
    f.add_argument("out")
    f.add_argument("--seeds", type=int, default=20)
    f.add_argument("--first", type=int, default=0, help="the first run index")
    f.add_argument("--cells", default="", help="only these, e.g. realistic/light,paper/severe")
    c = sub.add_parser("compare")
    c.add_argument("old")
    c.add_argument("new")
    args = parser.parse_args()
    if args.command == "fly":
        fly(args.source, args.out, args.seeds, args.first, args.cells)
    else:
        sys.exit(0 if compare(args.old, args.new) else 1)


if __name__ == "__main__":
    main()
