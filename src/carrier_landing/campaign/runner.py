"""Running a campaign: tasks, per-run seeds (common random numbers), executors.

A task is ``(scenario, controller, wind, run)``. Run ``i`` of wind scale ``w`` gets the seed
``SeedSequence([S, index(w), i])`` (as a 32-bit integer, so that ``carrier-landing simulate
--seed`` replays it) whatever the controller and the scenario: in one scenario and wind,
every controller meets the same sea, gusts, air wake, sensor noise and dispersion (common
random numbers), and only its own sampling differs. The two named scenarios turn the same
seed into disturbances of their own models (the realistic sea is another deck model), so
runs pair across controllers within a scenario, not across scenarios. A campaign of one
scenario keeps the seeds of the earlier one-scenario layout.

Executors: ``workers = 0`` runs serially in this process; ``workers = K >= 1`` starts a
``dask.distributed.LocalCluster`` of K single-threaded worker processes on the loopback
interface; ``scheduler = ADDRESS`` connects to an existing cluster instead. Tasks are sent
in chunks of a few runs so that scheduling overhead stays small; each worker compiles (or
loads from the on-disk cache) the kernels once. Finished runs are written by the client
as their chunks return. Every chunk carries the client's import path, so a user's
controller named ``module:Factory`` is imported on the workers from the same directories;
on a remote cluster the module must be installed (or its directory exist) on the workers.

Errors: :func:`check_setup` builds, in the client and before the first run, what every
run needs (the scenario of each wind, the trim within the actuator limits, the problem,
the environment with its air-wake table, the deck predictor and each controller), so a
configuration error is one :class:`~carrier_landing.errors.ConfigError` before anything is
written; it also flies the first steps of each, so every kernel is compiled and cached in
the client before a worker starts (processes that fill one Numba cache at once can corrupt
it: :mod:`carrier_landing.kernel_cache`). Inside a run nothing raises:
an unexpected exception becomes the status ``error`` with ``"<type>: <message>"`` in the
``error`` field and the traceback in ``traceback``, and the campaign goes on.
"""

from __future__ import annotations

import contextlib
import gc
import logging
import os
import sys
import time
import traceback
from collections.abc import Callable, Iterable

import numba
import numpy as np

from carrier_landing.config import parse_scenario
from carrier_landing.environment.wind import WIND_SCALES
from carrier_landing.errors import ConfigError
from carrier_landing.simulation.loop import simulate, warm_up
from carrier_landing.simulation.schema import Status, flatten_summary
from carrier_landing.simulation.setup import build_run

WIND_INDEX = {name: scale.index for name, scale in WIND_SCALES.items()}  # seeds the runs


def run_seed(base_seed: int, wind: str, run: int) -> int:
    """The seed of run ``run`` in ``wind``: independent of the controller."""
    sequence = np.random.SeedSequence([int(base_seed), WIND_INDEX[wind], int(run)])
    return int(sequence.generate_state(1, dtype=np.uint32)[0])


def scenario_for_wind(scenario_data: dict, wind: str):
    """The validated scenario of the campaign's runs in ``wind``."""
    data = dict(scenario_data)
    env = dict(data.get("environment", {}))
    env["wind"] = {**env.get("wind", {}), "scale": wind}
    data["environment"] = env
    return parse_scenario(data, source="campaign scenario")


def check_setup(scenarios: dict[str, dict], controllers: list[str], winds: list[str]) -> None:
    """Build every run the campaign will fly, once per scenario, wind and controller
    (``scenarios``: name -> the scenario's data), with the function the runs use
    (:func:`~carrier_landing.simulation.setup.build_run`), so a configuration error is
    found before the first run; and fly its first steps
    (:func:`~carrier_landing.simulation.loop.warm_up`), so that every kernel is compiled
    and cached here, one signature at a time, before any worker starts.

    Only the package's own errors are expected here; anything else is a bug and is
    raised as it is.

    Raises:
        ConfigError: naming the field, its value and what is allowed, for the first
            scenario, trim, air-wake table, predictor or controller that cannot be built
            (:class:`~carrier_landing.errors.ControllerError` for a controller).
    """
    for scenario_data in scenarios.values():
        for wind in winds:
            scenario = scenario_for_wind(scenario_data, wind)
            for controller in controllers:
                warm_up(build_run(scenario, 0, controller))


def run_one(scenario_data: dict, controller: str, wind: str, run: int, base_seed: int) -> dict:
    """Fly one campaign run of one scenario (its data: ``scenario_data``, whose
    ``scenario`` field names it); never raises (an unexpected error becomes the status
    ``error``)."""
    seed = run_seed(base_seed, wind, run)
    start = time.perf_counter()
    try:
        scenario = scenario_for_wind(scenario_data, wind)
        row = flatten_summary(simulate(scenario, seed, controller).summary)
    except Exception as exc:  # noqa: BLE001 - a campaign run never raises
        row = {
            "status": Status.ERROR.value,
            "seed": seed,
            "error": f"{type(exc).__name__}: {exc}",
            "traceback": traceback.format_exc(limit=-12),  # the innermost frames
        }
    row.update(controller=controller, wind=wind, run=int(run), seed=seed)
    row["scenario"] = scenario_data.get("scenario", "paper")
    row["wall_time_s"] = time.perf_counter() - start
    return row


def importable_paths() -> list[str]:
    """The client's import path (its directories), sent with every chunk so that a
    worker process imports a user's controller module (``module:Factory``) as the
    client did. A directory that does not exist on the worker is skipped there."""
    return [p for p in sys.path if p and os.path.isdir(p)]


Task = tuple[str, str, str, int]  # scenario, controller, wind, run

# The local cluster (its scheduler and nannies in this process, its workers) runs without
# Dask's statistical profiler, which samples the running thread's Python stack, and with its
# monitoring callbacks less often than Dask's defaults: the event-loop tick every 1 s, the
# system monitor every 5 s, the memory monitor every 1 s (``docs/performance.md`` has what
# each costs). Only monitoring changes: no run's numbers (the memory monitor also drives
# spilling, pausing and the nanny's restart of a worker near its memory limit, which then
# react within 1 s). Workers started by
# hand get the same from the environment variables of :data:`WORKER_ENVIRONMENT` (the
# cluster recipe there).
WORKER_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.admin.tick.interval": "1s",
    "distributed.admin.system-monitor.interval": "5s",
    "distributed.worker.memory.monitor-interval": "1s",
}
WORKER_ENVIRONMENT = {
    "DASK_" + key.upper().replace(".", "__").replace("-", "_"): str(value)
    for key, value in WORKER_CONFIG.items()
}


@contextlib.contextmanager
def one_thread():
    """Run the block with Numba's parallel regions on one thread (restored after): a
    campaign's runs are its parallelism, one run per worker process, so a controller's own
    threads would only contend with the other workers for the cores and inflate its step
    time (a sampling controller from ``PARALLEL_MIN_PARTICLES`` on then builds its serial
    kernel, the same numbers to round-off)."""
    previous = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        yield
    finally:
        numba.set_num_threads(previous)


def run_chunk(
    scenarios: dict[str, dict],
    tasks: list[Task],
    base_seed: int,
    paths: list[str] | None = None,
) -> list:
    """Fly ``tasks`` in turn (``scenarios``: name -> the scenario's data)."""
    for path in reversed(paths or []):
        if path not in sys.path and os.path.isdir(path):
            sys.path.insert(0, path)
    rows = []
    with one_thread():
        for s, c, w, r in tasks:
            rows.append(run_one(scenarios[s], c, w, r, base_seed))
            freeze_long_lived_objects()
    return rows


_frozen_pids: set[int] = set()


def freeze_long_lived_objects() -> None:
    """In a worker process, once (after its first run): collect, then move every object
    alive (modules, compiled kernels, Dask's own) to the cyclic collector's permanent
    generation (``gc.freeze``). Without it every ~8th landing met a full collection that
    walked that whole heap (``docs/performance.md``). Objects created later are collected
    as before; a frozen object is still freed when its last reference goes, only a frozen
    reference cycle stays. The serial executor does not call it: there the process is the
    user's (as it is for a cluster of workers in the client's own process,
    ``processes=False``, which would be frozen too)."""
    if os.getpid() in _frozen_pids:  # the pid: a forked child starts afresh
        return
    gc.collect()
    gc.freeze()
    _frozen_pids.add(os.getpid())


def chunks(tasks: list, size: int, tail: int = 0) -> Iterable[list]:
    """``tasks`` in chunks of ``size``, the last ``tail`` of them one by one (so that the
    workers finish together: a chunk of several landings left to the end keeps one worker
    busy while the others wait)."""
    bulk = max(0, len(tasks) - tail)
    for i in range(0, bulk, size):
        yield tasks[i : min(i + size, bulk)]
    for i in range(bulk, len(tasks)):
        yield tasks[i : i + 1]


def plan_chunks(tasks: list, n_workers: int, chunk_size: int | None = None) -> list[list]:
    """The Dask tasks of a campaign: ``chunk_size`` runs each when given (> 0); otherwise
    up to 8 (a quarter of each worker's share at most), and the last ``2 x n_workers``
    runs one per task."""
    if chunk_size is not None and chunk_size > 0:
        return list(chunks(tasks, chunk_size))
    size = min(8, max(1, len(tasks) // (4 * n_workers)))
    return list(chunks(tasks, size, tail=2 * n_workers))


def connect(scheduler: str):
    """A client of the Dask scheduler at ``scheduler``; a clear error within 5 s if none."""
    from dask.distributed import Client

    try:
        return Client(scheduler, timeout="5s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise ConfigError(
            f"--scheduler: cannot reach a Dask scheduler at {scheduler!r} within 5 s ({exc})"
        ) from None


@contextlib.contextmanager
def local_client(workers: int):
    """A client of a new ``LocalCluster`` of ``workers`` single-threaded processes on the
    loopback interface, closed on exit. :data:`WORKER_CONFIG` holds in this process for the
    cluster's whole life, so that the nannies give it to every worker they start, a
    restarted one included (a nanny passes on the configuration of the moment)."""
    import dask
    from dask.distributed import Client, LocalCluster

    with dask.config.set(WORKER_CONFIG):
        cluster = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=":0",
            silence_logs=logging.ERROR,
        )
        try:
            with Client(cluster) as client:
                yield client
        finally:
            cluster.close()


def execute(
    scenarios: dict[str, dict],
    tasks: list[Task],
    base_seed: int,
    on_result: Callable[[dict], None],
    workers: int = 0,
    scheduler: str | None = None,
    chunk_size: int | None = None,
) -> None:
    """Run ``tasks`` (``scenarios``: name -> the scenario's data) and call
    ``on_result(row)`` for each finished run, as they finish. ``chunk_size``: runs per
    Dask task (:func:`plan_chunks`)."""
    if not tasks:
        return
    if scheduler is None and workers == 0:
        with one_thread():  # as a worker flies them: the same kernels, the same numbers
            for s, c, w, r in tasks:
                on_result(run_one(scenarios[s], c, w, r, base_seed))
        return
    from dask.distributed import as_completed

    with connect(scheduler) if scheduler is not None else local_client(workers) as client:
        n_workers = max(1, len(client.scheduler_info().get("workers", {})) or workers or 1)
        data_future = client.scatter(scenarios, broadcast=True)
        paths = importable_paths()
        futures = [
            client.submit(run_chunk, data_future, chunk, base_seed, paths, pure=False)
            for chunk in plan_chunks(tasks, n_workers, chunk_size)
        ]
        for future in as_completed(futures):
            for row in future.result():
                on_result(row)
