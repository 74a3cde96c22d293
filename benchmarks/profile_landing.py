"""Where one landing's time goes (issue 13 item 3): ``cProfile`` over whole landings.

Run: ``.venv/bin/python benchmarks/profile_landing.py [--controller capf-improved]
[--scenario paper] [--wind moderate] [--landings 2] [--lines 40]``. One landing is flown
first to compile and warm the kernels; the profile covers the next ``--landings``. Read the
shares (cumulative time of the loop's parts over the total), not the seconds: the profiler
adds its own overhead per Python call.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import time

import carrier_landing as cl


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--controller", default="capf-improved")
    parser.add_argument("--scenario", default="paper")
    parser.add_argument("--wind", default="moderate")
    parser.add_argument("--landings", type=int, default=2)
    parser.add_argument("--lines", type=int, default=40)
    args = parser.parse_args()
    scenario = cl.with_overrides(
        cl.load_scenario(None, args.scenario), {"environment.wind.scale": args.wind}
    )
    cl.simulate(scenario, seed=1, controller=args.controller)  # compile and warm
    profile = cProfile.Profile()
    start = time.perf_counter()
    profile.enable()
    for seed in range(2, 2 + args.landings):
        cl.simulate(scenario, seed=seed, controller=args.controller)
    profile.disable()
    per_landing = (time.perf_counter() - start) / args.landings
    print(f"{args.controller}, {args.scenario}, {args.wind}: {per_landing:.3f} s per landing")
    out = io.StringIO()
    pstats.Stats(profile, stream=out).sort_stats("cumulative").print_stats(args.lines)
    print(out.getvalue())


if __name__ == "__main__":
    main()
