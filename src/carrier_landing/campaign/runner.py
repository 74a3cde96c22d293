"""Running a campaign: tasks, per-run seeds (common random numbers), executors.

Run ``i`` of wind scale ``w`` gets the seed ``SeedSequence([S, index(w), i])`` (as a 32-bit
integer, so that ``carrier-landing simulate --seed`` replays it) whatever the controller:
every controller meets the same sea, gusts, air wake, sensor noise and dispersion, and
only its own sampling differs.

Executors: ``workers = 0`` runs serially in this process; ``workers = K >= 1`` starts a
``dask.distributed.LocalCluster`` of K single-threaded worker processes on the loopback
interface; ``scheduler = ADDRESS`` connects to an existing cluster instead. Tasks are sent
in chunks of a few runs so that scheduling overhead stays small; each worker compiles (or
loads from the on-disk cache) the kernels once. Finished runs are written by the client
as their chunks return.

Errors: :func:`check_setup` builds, in the client and before the first run, what every
run needs (the scenario of each wind, the trim within the actuator limits, the problem,
the environment with its air-wake table, the deck predictor and each controller), so a
configuration error is one :class:`~carrier_landing.errors.ConfigError` before anything is
written. Inside a run nothing raises: an unexpected exception becomes the status
``error`` with ``"<type>: <message>"`` in the ``error`` field and the traceback in
``traceback``, and the campaign goes on.
"""

from __future__ import annotations

import logging
import time
import traceback
from collections.abc import Callable, Iterable
from typing import Any

import numpy as np

from carrier_landing.errors import ConfigError

WIND_INDEX = {"calm": 0, "light": 1, "moderate": 2, "severe": 3}
TIMING_FIELDS = (
    "step_time_mean_ms",
    "step_time_p50_ms",
    "step_time_p95_ms",
    "step_time_max_ms",
    "wall_time_s",
)


def run_seed(base_seed: int, wind: str, run: int) -> int:
    """The seed of run ``run`` in ``wind``: independent of the controller."""
    sequence = np.random.SeedSequence([int(base_seed), WIND_INDEX[wind], int(run)])
    return int(sequence.generate_state(1, dtype=np.uint32)[0])


def flatten_summary(summary: dict[str, Any]) -> dict[str, Any]:
    """One flat row from a run summary (nested dicts joined with ``_``; config dropped)."""
    row: dict[str, Any] = {}
    for key, value in summary.items():
        if key == "config":
            continue
        if isinstance(value, dict):
            for sub, v in value.items():
                name = f"step_time_{sub}_ms" if key == "step_time_ms" else f"{key}_{sub}"
                row[name] = v
        else:
            row[key] = value
    return row


def scenario_for_wind(scenario_data: dict, wind: str):
    """The validated scenario of the campaign's runs in ``wind``."""
    from carrier_landing.config import parse_scenario

    data = dict(scenario_data)
    env = dict(data.get("environment", {}))
    env["wind"] = {**env.get("wind", {}), "scale": wind}
    data["environment"] = env
    return parse_scenario(data, source="campaign scenario")


def check_setup(scenario_data: dict, controllers: list[str], winds: list[str]) -> None:
    """Build once what every run of the campaign needs, with the functions the runs use.

    Only the package's own errors are expected here; anything else is a bug and is
    raised as it is.

    Raises:
        ConfigError: naming the field, its value and what is allowed, for the first
            scenario, trim, air-wake table, predictor or controller that cannot be built.
    """
    from carrier_landing.aircraft.parameters import get_preset
    from carrier_landing.aircraft.trim import trim
    from carrier_landing.control.problem import build_problem
    from carrier_landing.environment.build import build_environment
    from carrier_landing.environment.streams import spawn_streams
    from carrier_landing.errors import TrimError
    from carrier_landing.guidance.predictors import build_predictor
    from carrier_landing.simulation.closed_loop import build_controller

    for wind in winds:
        scenario = scenario_for_wind(scenario_data, wind)
        preset = get_preset(scenario.aircraft.preset)
        limits = scenario.actuators.limits()
        try:
            trim_point = trim(
                preset.params, preset.reference_speed_mps, preset.glide_slope_deg, limits
            )
        except TrimError as exc:
            raise ConfigError(
                f"actuators: {exc}; the [actuators] limits delta_e_min_rad, "
                "delta_e_max_rad, delta_t_min and delta_t_max must contain the trim"
            ) from None
        dt = scenario.dt_s
        problem = build_problem(scenario.controller, preset, trim_point, limits, dt)
        streams = spawn_streams(0)
        env = build_environment(scenario.environment, dt, streams)
        build_predictor(
            scenario.predictor, env.deck, dt, scenario.sensors.deck_noise_std_m, streams.sensors
        )
        for controller in controllers:
            build_controller(scenario, controller, problem, preset.params, streams.controller)


def run_one(scenario_data: dict, controller: str, wind: str, run: int, base_seed: int) -> dict:
    """Fly one campaign run; never raises (an unexpected error becomes the status ``error``)."""
    from carrier_landing.simulation.closed_loop import simulate

    seed = run_seed(base_seed, wind, run)
    start = time.perf_counter()
    try:
        scenario = scenario_for_wind(scenario_data, wind)
        row = flatten_summary(simulate(scenario, seed, controller).summary)
        row["error"] = ""
    except Exception as exc:  # noqa: BLE001 - a campaign run never raises
        row = {
            "status": "error",
            "seed": seed,
            "error": f"{type(exc).__name__}: {exc}",
            "traceback": traceback.format_exc(limit=-12),  # the innermost frames
        }
    row.update(controller=controller, wind=wind, run=int(run), seed=seed)
    row["wall_time_s"] = time.perf_counter() - start
    return row


def run_chunk(scenario_data: dict, tasks: list[tuple[str, str, int]], base_seed: int) -> list:
    return [run_one(scenario_data, c, w, r, base_seed) for c, w, r in tasks]


def chunks(tasks: list, size: int) -> Iterable[list]:
    for i in range(0, len(tasks), size):
        yield tasks[i : i + size]


def connect(scheduler: str):
    """A client of the Dask scheduler at ``scheduler``; a clear error within 5 s if none."""
    from dask.distributed import Client

    try:
        return Client(scheduler, timeout="5s")
    except (OSError, TimeoutError, ValueError) as exc:
        raise ConfigError(
            f"--scheduler: cannot reach a Dask scheduler at {scheduler!r} within 5 s ({exc})"
        ) from None


def execute(
    scenario_data: dict,
    tasks: list[tuple[str, str, int]],
    base_seed: int,
    on_result: Callable[[dict], None],
    workers: int = 0,
    scheduler: str | None = None,
    chunk_size: int | None = None,
) -> None:
    """Run ``tasks`` and call ``on_result(row)`` for each finished run, as they finish."""
    if not tasks:
        return
    if scheduler is None and workers == 0:
        for c, w, r in tasks:
            on_result(run_one(scenario_data, c, w, r, base_seed))
        return
    from dask.distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler is not None:
        client = connect(scheduler)
    else:
        cluster = LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=":0",
            silence_logs=logging.ERROR,
        )
        client = Client(cluster)
    try:
        n_workers = max(1, len(client.scheduler_info().get("workers", {})) or workers or 1)
        size = chunk_size or max(1, min(8, len(tasks) // (4 * n_workers) or 1))
        data_future = client.scatter(scenario_data, broadcast=True)
        futures = [
            client.submit(run_chunk, data_future, chunk, base_seed, pure=False)
            for chunk in chunks(tasks, size)
        ]
        for future in as_completed(futures):
            for row in future.result():
                on_result(row)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
