"""Benchmark: campaign throughput (landings per minute) serial, 1 and 2 Dask workers.

``capf-improved`` landings of the default scenario (the full approach from x = -2500 m,
about 40 s of flight, 2000+ control steps each) in moderate wind, into a temporary
campaign directory; each configuration in the same run. Also prints the client's peak
resident memory, which stays flat in the number of runs because every finished run is
streamed to disk.

Target: 1000 landings in at most 3 minutes with 2 workers (>= 333 per minute).

Run: ``.venv/bin/python benchmarks/bench_campaign.py [--runs 1000] [--workers 0 1 2]``
(``--workers 2`` alone times the target's configuration; 0 is the serial loop).
"""

from __future__ import annotations

import argparse
import resource
import tempfile
import time
from pathlib import Path

from carrier_landing.campaign.campaign import run_campaign
from carrier_landing.config import ScenarioConfig


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--runs", type=int, default=1000)
    parser.add_argument(
        "--workers", type=int, nargs="+", default=[0, 1, 2], choices=[0, 1, 2],
        help="executors to time: 0 serial, 1 or 2 Dask workers (default: all three)",
    )  # fmt: skip
    args = parser.parse_args()
    labels = {0: "serial (in-process)", 1: "dask, 1 worker", 2: "dask, 2 workers"}
    scenario = ScenarioConfig()
    print(f"capf-improved landings, moderate wind, {args.runs} runs per configuration")
    print(
        f"{'executor':18s} {'time':>9s} {'landings/min':>13s} {'vs first':>10s} "
        f"{'client peak RSS':>16s}"
    )
    first_rate = None
    with tempfile.TemporaryDirectory() as tmp:
        for workers in sorted(set(args.workers)):
            label = labels[workers]
            start = time.perf_counter()
            result = run_campaign(
                scenario,
                ["capf-improved"],
                ["moderate"],
                args.runs,
                1,
                Path(tmp) / label.replace(" ", "_"),
                workers=workers,
                log=lambda _: None,
            )
            elapsed = time.perf_counter() - start
            rate = result.runs_done / elapsed * 60.0
            first_rate = first_rate or rate
            rss_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
            print(
                f"{label:18s} {elapsed:7.1f} s {rate:13.0f} {rate / first_rate:9.2f}x "
                f"{rss_mb:13.0f} MB",
                flush=True,
            )
    print("(RSS is the peak so far of this process: it includes the earlier executors' runs;")
    print(" 'vs first' is the rate over the first executor timed.)")


if __name__ == "__main__":
    main()
