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

BIN = Path(sys.executable).parent


def _machine_column(name: str) -> bool:
    """Columns that depend on where and how fast a run was flown, not on what was flown."""
    return name.startswith("step_time") or name == "wall_time_s"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _dask(*args: str, cwd: Path) -> subprocess.Popen:
    """A ``dask`` command as the recipe of ``docs/performance.md`` starts it (the workers
    without Dask's profiler, as the local cluster's run)."""
    dask = shutil.which("dask", path=str(BIN)) or "dask"
    env = {**os.environ, "DASK_DISTRIBUTED__WORKER__PROFILE__ENABLED": "False"}
    return subprocess.Popen(
        [dask, *args], cwd=cwd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )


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
                break
            except OSError:
                if time.monotonic() > deadline:
                    raise
                time.sleep(0.5)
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
    WORKER_CONFIG too, and the client's own configuration is back afterwards."""
    import dask
    import dask.distributed  # noqa: F401 (registers the distributed configuration)

    from carrier_landing.campaign.runner import local_client

    def profiling():
        return dask.config.get("distributed.worker.profile.enabled")

    before = profiling()
    with local_client(2) as client:
        assert list(client.run(profiling).values()) == [False, False]
        client.restart()
        assert list(client.run(profiling).values()) == [False, False]
    assert profiling() == before
