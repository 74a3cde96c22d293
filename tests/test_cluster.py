"""A campaign through a Dask cluster started the way a user starts one on several machines:
``dask scheduler`` and two ``dask worker`` processes from the command line on 127.0.0.1,
then ``carrier-landing campaign --scheduler ADDRESS`` (``docs/performance.md``, "Beyond one
machine"). The rows must equal those of a serial run of the same campaign: the same seed
gives the same numbers wherever a run is flown.
"""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from carrier_landing.campaign.campaign import read_campaign
from carrier_landing.campaign.runner import WORKER_CONFIG, WORKER_ENVIRONMENT

BIN = Path(sys.executable).parent


def _machine_column(name: str) -> bool:
    """Columns that depend on where and how fast a run was flown, not on what was flown."""
    return name.startswith("step_time") or name == "wall_time_s"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _dask(*args: str, cwd: Path) -> subprocess.Popen:
    """A ``dask`` command as the recipe of ``docs/performance.md`` starts it (with the
    environment of WORKER_ENVIRONMENT: no profiler, the local cluster's monitoring periods)."""
    dask = shutil.which("dask", path=str(BIN)) or "dask"
    env = {**os.environ, **WORKER_ENVIRONMENT}
    return subprocess.Popen(
        [dask, *args], cwd=cwd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )


# Dask's defaults: tick 20 ms, system monitor 500 ms, memory monitor 100 ms.
_MONITOR_MS = {"tick": 1000, "monitor": 5000, "memory_monitor": 1000}


def _periods_of(keys: tuple[str, ...]):
    """A function giving the periods (ms) of a Dask server's callbacks named in ``keys``:
    a nested function, which ``client.run`` sends by value (the workers cannot import this
    test module)."""

    def periods(server) -> dict[str, float]:
        return {k: v.callback_time for k, v in server.periodic_callbacks.items() if k in keys}

    return periods


# The periods of the monitoring callbacks that WORKER_CONFIG sets.
_callback_ms = _periods_of(tuple(_MONITOR_MS))


def _worker_periods(client) -> list[dict[str, float]]:
    """:func:`_callback_ms` of every worker (``client.run`` hands the worker to a
    parameter named ``dask_worker``)."""
    return list(client.run(lambda dask_worker: _callback_ms(dask_worker)).values())


@pytest.fixture
def command_line_cluster(tmp_path):
    """``dask scheduler`` + two ``dask worker`` processes, each with one thread."""
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    scheduler = _dask("scheduler", "--host", "127.0.0.1", "--port", str(port),
                      "--no-dashboard", cwd=tmp_path)  # fmt: skip
    workers = [
        _dask("worker", address, "--nthreads", "1", "--no-dashboard", cwd=tmp_path)
        for _ in range(2)
    ]
    try:
        from dask.distributed import Client

        deadline = time.monotonic() + 90
        while True:
            try:
                with Client(address, timeout="10s") as client:
                    client.wait_for_workers(2, timeout=60)
                    periods = _worker_periods(client)
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.5)
        assert periods == [_MONITOR_MS, _MONITOR_MS]  # the recipe's environment took
        yield address
    finally:
        for proc in (*workers, scheduler):
            proc.terminate()
        for proc in (*workers, scheduler):
            proc.wait(timeout=30)


def _campaign(out: Path, *extra: str) -> subprocess.CompletedProcess:
    args = ["campaign", "--controllers", "capf-improved,hold-trim", "--winds", "light",
            "--runs", "2", "--seed", "11", "--out", str(out), *extra]  # fmt: skip
    config = out.parent / "short.toml"
    config.write_text("initial_x_m = -300.0\n")
    return subprocess.run(
        [str(BIN / "carrier-landing"), *args, "--config", str(config)],
        capture_output=True, text=True, timeout=600,
    )  # fmt: skip


def _rows(directory: Path):
    rows = read_campaign(directory)
    keep = [c for c in rows.columns if not _machine_column(c)]
    return rows[keep].sort_values(["controller", "wind", "run"]).reset_index(drop=True)


def test_a_command_line_cluster_flies_the_same_rows_as_a_serial_run(tmp_path, command_line_cluster):
    cluster = _campaign(tmp_path / "cluster", "--scheduler", command_line_cluster)
    assert cluster.returncode == 0, cluster.stderr
    serial = _campaign(tmp_path / "serial", "--workers", "0")
    assert serial.returncode == 0, serial.stderr
    a, b = _rows(tmp_path / "cluster"), _rows(tmp_path / "serial")
    assert len(a) == 4
    assert set(a.loc[a["controller"] == "capf-improved", "status"]) == {"landed"}
    pd.testing.assert_frame_equal(a, b, check_exact=True)


@pytest.mark.slow
def test_the_local_clusters_workers_run_without_the_profiler_even_after_a_restart():
    """The nannies pass on the configuration of the moment: a worker they restart gets
    WORKER_CONFIG too (no profiler, the monitoring callbacks at its periods), as do the
    scheduler and the nannies in this process; the client's own configuration is back
    afterwards."""
    import dask
    import dask.distributed  # noqa: F401 (registers the distributed configuration)

    from carrier_landing.campaign.runner import local_client

    def profiling():
        return dask.config.get("distributed.worker.profile.enabled")

    keys = list(WORKER_CONFIG)
    before = [dask.config.get(key) for key in keys]
    with local_client(2) as client:
        for _ in range(2):
            assert list(client.run(profiling).values()) == [False, False]
            # The worker's own memory monitor too ("memory_monitor" in both).
            assert _worker_periods(client) == [_MONITOR_MS, _MONITOR_MS]
            client.restart()
        scheduler = client.run_on_scheduler(lambda dask_scheduler: _callback_ms(dask_scheduler))
        assert scheduler == {"tick": 1000, "monitor": 5000}
        for nanny in client.cluster.workers.values():
            assert _callback_ms(nanny) == _MONITOR_MS
    assert [dask.config.get(key) for key in keys] == before


def test_the_worker_environment_spells_the_worker_config():
    """The environment variables of the cluster recipe give a fresh Dask configuration
    the values of WORKER_CONFIG (Dask's own parsing of DASK_* variables)."""
    import dask

    config = dask.config.collect(paths=[], env=WORKER_ENVIRONMENT)
    for key, value in WORKER_CONFIG.items():
        assert dask.config.get(key, config=config) == value, key
