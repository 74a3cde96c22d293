"""Where one landing's time goes: ``cProfile`` over whole landings.

Run: ``.venv/bin/python benchmarks/profile_landing.py [--controller capf-improved]
[--scenario paper] [--wind moderate] [--landings 2] [--lines 40]``. One landing is flown
first to compile and warm the kernels; the profile covers the next ``--landings``. Read the
shares (cumulative time of the loop's parts over the total), not the seconds: the profiler
adds its own overhead per Python call.

``--parts`` instead times the loop's parts with ``perf_counter`` (microseconds per control
step, each timer adding ~0.3 us) and compares the per-step kernels called through Numba's
dispatcher with their compiled entries (``carrier_landing.compiled.entry_point``).
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import time
from collections import defaultdict

import numpy as np

import carrier_landing as cl
from carrier_landing.aircraft.integrate import rk4_step
from carrier_landing.compiled import entry_point
from carrier_landing.environment.disturbances import environment_step
from carrier_landing.simulation import loop
from carrier_landing.simulation.log import true_air_data
from carrier_landing.simulation.setup import build_run


def _timed(owner, name, label, totals):
    """Replace ``owner.name`` by a version that adds its time to ``totals[label]``."""
    inner = getattr(owner, name)

    def timed(*args, **kwargs):
        start = time.perf_counter()
        result = inner(*args, **kwargs)
        totals[label] += time.perf_counter() - start
        return result

    setattr(owner, name, timed)


def _median_us(call, args, repeats=5000):
    times = np.empty(repeats)
    for i in range(repeats):
        start = time.perf_counter()
        call(*args)
        times[i] = time.perf_counter() - start
    return float(np.median(times)) * 1e6


def _dispatch(scenario, controller):
    """Median us of three per-step kernels through the dispatcher and as compiled entries."""
    run = build_run(scenario, 3, controller)
    env, state = run.environment, run.initial_state.copy()
    rows = (np.zeros(5), np.zeros(3), np.zeros(env._deck_kernel.noise_width))
    cases = {
        "environment step": (environment_step, (env.wind, env.airwake, env._table,
            env._deck_kernel, env._state.copy(), -2000.0, 100.0, 30.0, 0.0, run.dt_s, *rows,
            np.zeros_like(env._out))),
        "true air data": (true_air_data, (state, -12.0, 0.5, run.problem)),
        "plant RK4 step": (rk4_step, (state.copy(), run.trim.control(), -12.0, 0.5, run.plant,
            run.dt_s, run.substeps, state.copy())),
    }  # fmt: skip
    print(f"{'kernel':18s} {'dispatcher':>11s} {'entry':>8s}")
    for name, (kernel, args) in cases.items():
        direct = entry_point(kernel, *args)
        kernel(*args)
        print(f"{name:18s} {_median_us(kernel, args):8.2f} us "
              f"{_median_us(direct, args):5.2f} us")  # fmt: skip


def parts(scenario, controller: str, landings: int) -> None:
    """Microseconds per control step of the loop's parts over ``landings`` landings."""
    cl.simulate(scenario, seed=1, controller=controller)  # compile and warm
    totals: dict[str, float] = defaultdict(float)
    for owner, name, label in (
        (loop.Flight, "observe", "observe"),
        (loop, "observe_truth", "  environment and true air data"),
        (loop, "_observe", "  sensors, deck filter, observation"),
        (loop, "_command", "controller step and checks"),
        (loop.Flight, "apply", "apply"),
        (loop.StepLog, "record", "  log of the step"),
    ):
        _timed(owner, name, label, totals)
    resolve = loop.Flight._resolve_calls

    def resolve_timed(flight):  # the limits are an entry point of each flight
        resolve(flight)
        _timed(flight, "_limit", "  limits and hard-violation check", totals)

    loop.Flight._resolve_calls = resolve_timed
    steps = 0
    for seed in range(2, 2 + landings):
        run = build_run(scenario, seed, controller)
        _timed(run.predictor, "update", "    deck filter update", totals)
        _timed(run.predictor, "predict", "    deck filter prediction", totals)
        _timed(run.sensors, "state", "    state sensors", totals)
        _timed(run.controller, "step", "  controller.step", totals)
        steps += len(loop.fly(run).data)
    print(f"{controller}: us per control step over {landings} landings ({steps} steps)")
    for label, total in totals.items():
        print(f"{label:38s} {1e6 * total / steps:7.1f}")
    _dispatch(scenario, controller)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--controller", default="capf-improved")
    parser.add_argument("--scenario", default="paper")
    parser.add_argument("--wind", default="moderate")
    parser.add_argument("--landings", type=int, default=2)
    parser.add_argument("--lines", type=int, default=40)
    parser.add_argument("--parts", action="store_true", help="time the loop's parts instead")
    args = parser.parse_args()
    scenario = cl.with_overrides(
        cl.load_scenario(None, args.scenario), {"environment.wind.scale": args.wind}
    )
    if args.parts:
        parts(scenario, args.controller, args.landings)
        return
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
