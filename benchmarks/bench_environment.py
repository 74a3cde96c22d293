"""Benchmark: a 40 s approach of all disturbances plus 2000 plant RK4 steps.

Prints a table with
* the first call in a fresh process with an empty Numba cache (compilation included),
* the first call in a second fresh process that loads the cache,
* the steady-state time per approach (median of repeats), against the same kernels run
  as plain Python (``.py_func``) in the same run.

Target: under 5 ms per approach after compilation.

Run: ``.venv/bin/python benchmarks/bench_environment.py``
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile

WORKLOAD = r"""
import time, numpy as np
t0 = time.perf_counter()
from carrier_landing.config import ScenarioConfig
from carrier_landing.environment.build import build_environment
from carrier_landing.environment.streams import spawn_streams
from carrier_landing.aircraft.parameters import PRESETS
from carrier_landing.aircraft.trim import trim
from carrier_landing.aircraft.integrate import rk4_rollout
t_import = time.perf_counter() - t0

def workload(env_path_fn, rollout_fn):
    n = 2000
    preset = PRESETS["paper"]
    t0 = time.perf_counter()
    env = build_environment(ScenarioConfig().environment.spec(), 0.02, spawn_streams(1))
    pt = trim(preset.params, 69.69, -3.5)
    x = -2500.0 + 69.69 * 0.02 * np.arange(n)
    h = np.maximum(-x * np.tan(np.radians(3.5)), 0.0)
    out = np.empty((n, 16))
    controls = np.tile(pt.control(), (n, 1))
    states = np.empty((n + 1, 6))
    t1 = time.perf_counter()
    env_path_fn(env, x, h, out)
    t2 = time.perf_counter()
    wind = np.ascontiguousarray(np.stack([out[:, 2], -out[:, 4]], axis=1))
    rollout_fn(pt.state(-2500.0, 152.9), controls, wind, preset.params, 0.02, 2, states)
    t3 = time.perf_counter()
    return t1 - t0, t2 - t1, t3 - t2
"""


def _fresh_process(cache_dir: str) -> tuple[float, float]:
    code = (
        WORKLOAD
        + r"""
from carrier_landing.environment import disturbances as d
def env_path(env, x, h, out):
    env_out = env.sample_path(x, h, np.full_like(x, 69.69)); out[:] = env_out
t1 = time.perf_counter()
workload(env_path, rk4_rollout)
print(t_import, time.perf_counter() - t1)
"""
    )
    env = dict(os.environ, NUMBA_CACHE_DIR=cache_dir)
    res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    if res.returncode != 0:
        raise RuntimeError(res.stderr)
    t_import, t_first = (float(v) for v in res.stdout.split())
    return t_import, t_first


def _steady_state(repeats: int = 30):
    import numpy as np

    namespace: dict = {}
    exec(WORKLOAD, namespace)
    workload = namespace["workload"]
    from carrier_landing.aircraft.integrate import rk4_rollout
    from carrier_landing.environment import disturbances as d

    def env_path(env, x, h, out):
        out[:] = env.sample_path(x, h, np.full_like(x, 69.69))

    def env_path_python(env, x, h, out):
        n = x.shape[0]
        d.environment_path.py_func(
            env.wind,
            env.airwake,
            env._table,
            env._deck_kernel,
            env._state,
            x,
            h,
            np.full(n, 69.69),
            0.0,
            env.dt,
            env._turb.take(n),
            env._wake.take(n),
            env._deck.take(n),
            out,
        )

    workload(env_path, rk4_rollout)  # warm-up
    parts = np.array([workload(env_path, rk4_rollout) for _ in range(repeats)])
    median = np.median(parts, axis=0)
    python_parts = np.array(workload(env_path_python, rk4_rollout.py_func))
    return median, python_parts


def main() -> None:
    with tempfile.TemporaryDirectory() as cache:
        imp1, first = _fresh_process(cache)
        imp2, cached = _fresh_process(cache)
    jit_parts, python_parts = _steady_state()
    jit = jit_parts[1] + jit_parts[2]
    python = python_parts[1] + python_parts[2]
    rows = [
        ("first call, empty cache (compile)", first),
        ("first call, cached kernels", cached),
        ("steady state, Numba (median of 30)", jit),
        ("  of which disturbances (2000 steps)", jit_parts[1]),
        ("  of which plant RK4 (2000 steps)", jit_parts[2]),
        ("  setup (build environment + trim)", jit_parts[0]),
        ("steady state, plain Python baseline", python),
    ]
    print("40 s approach (2000 steps) of all disturbances + 2000 RK4 plant steps (2 substeps)")
    print(f"{'case':40s} {'time':>12s} {'vs Numba':>10s}")
    for name, value in rows:
        print(f"{name:40s} {value * 1e3:9.2f} ms {value / jit:9.1f}x")
    print(f"package import time: {imp1 * 1e3:.0f} ms (fresh), {imp2 * 1e3:.0f} ms (second)")
    print(f"target < 5 ms steady state: {'met' if jit < 5e-3 else 'NOT met'}")


if __name__ == "__main__":
    main()
