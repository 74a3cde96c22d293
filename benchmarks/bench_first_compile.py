"""A landing's first run on a machine: the kernels compiled into an empty Numba cache.

Run: ``.venv/bin/python benchmarks/bench_first_compile.py [--controller capf-improved]
[--src OTHER/src ...]``. Each source tree (this checkout's ``src`` first, then every
``--src``, for an A/B against another commit's worktree) flies, in a fresh process with an
empty temporary ``NUMBA_CACHE_DIR``: ``build_run`` and a landing (everything compiled),
then the same in a second fresh process on the now-filled cache (everything loaded), then
a second landing in that process (nothing to load). The ratio is the first run's seconds
over the warm landing's of the same tree, measured in the same run.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

_CHILD = """
import json, sys, time
t0 = time.perf_counter()
import carrier_landing as cl
from carrier_landing.simulation.setup import build_run
from carrier_landing.simulation.loop import fly
scenario = cl.load_scenario(None)
t1 = time.perf_counter()
fly(build_run(scenario, 1, sys.argv[1]))
t2 = time.perf_counter()
fly(build_run(scenario, 2, sys.argv[1]))
t3 = time.perf_counter()
print(json.dumps({"import_s": t1 - t0, "first_s": t2 - t1, "second_s": t3 - t2}))
"""


def _fly(src: Path, cache: str, controller: str) -> dict[str, float]:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache, PYTHONPATH=str(src))
    out = subprocess.run([sys.executable, "-c", _CHILD, controller], env=env, check=True,
                         capture_output=True, text=True).stdout  # fmt: skip
    return json.loads(out.splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--controller", default="capf-improved")
    parser.add_argument("--src", type=Path, action="append", default=[],
                        help="another source tree to compare (e.g. a worktree's src)")  # fmt: skip
    args = parser.parse_args()
    for src in [ROOT / "src", *args.src]:
        with tempfile.TemporaryDirectory(prefix="numba-cold-") as cache:
            cold = _fly(src, cache, args.controller)
            warm = _fly(src, cache, args.controller)
        print(
            f"{src}: first landing on an empty cache {cold['first_s']:.1f} s, "
            f"on the filled cache {warm['first_s']:.2f} s, a warm landing "
            f"{warm['second_s']:.2f} s (first / warm = {cold['first_s'] / warm['second_s']:.0f}x)",
            flush=True,
        )


if __name__ == "__main__":
    main()
