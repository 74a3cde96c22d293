"""Campaigns: Dask LocalCluster, identical results for any worker count, crash-safe resume,
statistics helpers against known values."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from carrier_landing.campaign.campaign import run_campaign
from carrier_landing.campaign.runner import chunks, plan_chunks, run_seed
from carrier_landing.campaign.stats import bootstrap_mean_interval, wilson_interval
from carrier_landing.cli import app
from carrier_landing.config import ScenarioConfig, with_overrides
from carrier_landing.errors import ConfigError
from carrier_landing.simulation.schema import STATUSES, TIMING_FIELDS

TIMING = list(TIMING_FIELDS)
CLI = Path(sys.executable).parent / "carrier-landing"  # the installed command


def _scenario():
    # A short final approach keeps each run around 0.1 s.
    return with_overrides(ScenarioConfig(), {"initial_x_m": -250.0})


def _rows(directory):
    frame = pd.read_parquet(directory / "runs")
    frame = frame.sort_values(["scenario", "controller", "wind", "run"]).reset_index(drop=True)
    return frame.drop(columns=[c for c in TIMING if c in frame.columns])


def test_wilson_interval_known_values():
    # Wilson (1927) / Newcombe (1998) table: 81 of 263 -> (0.2553, 0.3662).
    low, high = wilson_interval(81, 263)
    assert low == pytest.approx(0.2553, abs=1e-4)
    assert high == pytest.approx(0.3662, abs=1e-4)
    # 0 of 10 -> (0, 0.2775); 10 of 10 -> (0.7225, 1).
    assert wilson_interval(0, 10) == pytest.approx((0.0, 0.2775), abs=1e-4)
    assert wilson_interval(10, 10) == pytest.approx((0.7225, 1.0), abs=1e-4)
    with pytest.raises(ValueError):
        wilson_interval(11, 10)


def test_bootstrap_interval_matches_the_normal_theory_for_a_large_sample():
    rng = np.random.default_rng(0)
    values = rng.normal(0.3, 2.0, 4000)
    mean, low, high = bootstrap_mean_interval(values, np.random.default_rng(1), 4000)
    se = values.std(ddof=1) / np.sqrt(values.size)
    assert mean == pytest.approx(values.mean())
    assert low == pytest.approx(mean - 1.96 * se, abs=0.15 * se)
    assert high == pytest.approx(mean + 1.96 * se, abs=0.15 * se)


def test_run_seeds_ignore_the_controller_and_differ_between_runs():
    seeds = {run_seed(7, w, r) for w in ("light", "severe") for r in range(50)}
    assert len(seeds) == 100
    assert run_seed(7, "light", 3) == run_seed(7, "light", 3)


@pytest.mark.slow
def test_a_serial_campaign_and_two_dask_workers_give_identical_results(tmp_path):
    common = dict(
        controllers=["capf-improved", "capf"],
        winds=["light", "severe"],
        runs=3,
        seed=11,
        log=lambda _: None,
    )
    run_campaign(_scenario(), out=tmp_path / "serial", workers=0, **common)
    run_campaign(_scenario(), out=tmp_path / "two", workers=2, **common)
    serial, two = (_rows(tmp_path / d) for d in ("serial", "two"))
    assert len(serial) == 12
    pd.testing.assert_frame_equal(serial, two)
    table = pd.read_csv(tmp_path / "two" / "table4.csv")
    assert set(table["controller"]) == {"capf-improved", "capf"}
    assert (tmp_path / "two" / "report.html").stat().st_size > 10_000


@pytest.mark.slow
def test_campaign_runs_on_a_real_local_cluster(tmp_path):
    """The LocalCluster has a scheduler and worker processes on loopback."""
    from dask.distributed import Client, LocalCluster

    with (
        LocalCluster(
            n_workers=2,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=":0",
        ) as cluster,
        Client(cluster) as client,
    ):
        info = client.scheduler_info()
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        pids = set(client.run(os.getpid).values())
        assert len(info["workers"]) == 2 and os.getpid() not in pids
        run_campaign(
            _scenario(),
            ["capf-improved"],
            ["moderate"],
            4,
            5,
            tmp_path / "c",
            scheduler=cluster.scheduler_address,
            log=lambda _: None,
        )
    assert len(_rows(tmp_path / "c")) == 4


KILL_ARGS = [
    "campaign",
    "--controllers",
    "capf-improved,capf",
    "--winds",
    "light,moderate",
    "--runs",
    "6",
    "--seed",
    "3",
]


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    """The rows of the campaign of ``KILL_ARGS``, run serially without interruption."""
    directory = tmp_path_factory.mktemp("uninterrupted")
    reference = directory / "reference"
    result = CliRunner().invoke(
        app,
        [
            *KILL_ARGS,
            "--workers",
            "0",
            "--out",
            str(reference),
            "--config",
            str(_config(directory)),
        ],
    )
    assert result.exit_code == 0, result.output
    return _rows(reference)


def _kill_mid_campaign(cmd: list[str], runs_dir: Path, at_least: int) -> int:
    """Start ``cmd``, SIGKILL it once ``at_least`` runs are on disk; the runs on disk."""
    proc = subprocess.Popen(
        cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            if runs_dir.exists() and len(list(runs_dir.glob("*.parquet"))) >= at_least:
                break
            time.sleep(0.02)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    finally:
        try:  # the worker processes it leaves behind, in its own process group
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    return len(list(runs_dir.glob("*.parquet")))


@pytest.mark.slow
def test_sigkill_mid_campaign_then_resume_gives_the_uninterrupted_rows(tmp_path, uninterrupted):
    args = [*KILL_ARGS, "--workers", "0"]
    killed = tmp_path / "killed"
    cmd = [str(CLI), *args, "--out", str(killed), "--config", str(_config(tmp_path))]
    runs_dir = killed / "runs"
    partial = _kill_mid_campaign(cmd, runs_dir, 5)
    assert 5 <= partial < 24
    result = CliRunner().invoke(
        app, [*args, "--out", str(killed), "--config", str(_config(tmp_path))]
    )
    assert result.exit_code == 0, result.output
    assert f"{partial} already done" in result.output
    pd.testing.assert_frame_equal(_rows(killed), uninterrupted)
    assert not list(runs_dir.glob(".*tmp"))  # no half-written file is left behind


@pytest.mark.slow
def test_sigkill_of_the_dask_client_then_resume_gives_the_uninterrupted_serial_rows(tmp_path):
    """The client (which holds the scheduler and writes the runs) dies mid-campaign with
    two LocalCluster workers; a Dask resume ends with the rows of a serial campaign."""
    common = dict(controllers=["capf-improved"], winds=["calm"], runs=6, seed=8)
    run_campaign(_scenario(), out=tmp_path / "serial", log=lambda _: None, **common)
    args = ["campaign", "--controllers", "capf-improved", "--winds", "calm", "--runs", "6"]
    args += ["--seed", "8", "--workers", "2", "--config", str(_config(tmp_path))]
    killed = tmp_path / "killed"
    runs_dir = killed / "runs"
    partial = _kill_mid_campaign([str(CLI), *args, "--out", str(killed)], runs_dir, 2)
    assert 2 <= partial < 6
    resumed = subprocess.run(
        [str(CLI), *args, "--out", str(killed)], capture_output=True, text=True, timeout=300
    )
    assert resumed.returncode == 0, resumed.stderr
    assert f"{partial} already done" in resumed.stdout
    assert "(dask)" in resumed.stdout
    pd.testing.assert_frame_equal(_rows(killed), _rows(tmp_path / "serial"))
    assert not list(killed.rglob(".*.tmp"))


def _config(tmp_path):
    path = tmp_path / "short.toml"
    if not path.exists():
        path.write_text("initial_x_m = -250.0\n")
    return path


def test_resume_with_a_different_campaign_is_refused(tmp_path):
    common = dict(winds=["light"], runs=1, seed=1, log=lambda _: None)
    run_campaign(_scenario(), ["capf-improved"], out=tmp_path, **common)
    result = CliRunner().invoke(
        app,
        [
            "campaign",
            "--controllers",
            "capf",
            "--winds",
            "light",
            "--runs",
            "1",
            "--seed",
            "1",
            "--out",
            str(tmp_path),
            "--workers",
            "0",
        ],
    )
    assert result.exit_code == 2
    assert "different campaign" in result.output


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["--controllers", "capf,no-such-controller"], "no-such-controller"),
        (["--scenarios", "paper,storm"], "--scenarios: 'storm' not allowed; choose from paper"),
        (["--scenarios", "paper,paper"], "--scenarios lists a name twice"),
        (["--scenarios", "paper", "--scenario", "realistic"], "--scenario or --scenarios"),
        (["--winds", "storm"], "storm"),
        (["--runs", "0"], "--runs"),
        (["--seed", "-1"], "--seed"),
        (["--workers", "-2"], "--workers"),
    ],
)
def test_campaign_bad_input(tmp_path, args, fragment):
    base = {
        "--controllers": "capf",
        "--winds": "light",
        "--runs": "1",
        "--seed": "1",
        "--workers": "0",
    }
    for i in range(0, len(args), 2):
        base[args[i]] = args[i + 1]
    flat = [x for kv in base.items() for x in kv]
    result = CliRunner().invoke(app, ["campaign", *flat, "--out", str(tmp_path / "o")])
    assert result.exit_code == 2, result.output
    assert fragment in result.output
    assert not (tmp_path / "o").exists()


def test_run_files_share_one_schema_so_the_folder_reads_as_one_table(tmp_path):
    from carrier_landing.campaign.store import RunStore

    store = RunStore(tmp_path)
    store.write(
        {
            "scenario": "paper",
            "controller": "capf",
            "wind": "light",
            "run": 0,
            "status": "landed",
            "landing_error_m": 0.01,
            "waveoff_time_s": None,
            "waveoff_commanded": False,
        }
    )
    store.write(
        {
            "scenario": "paper",
            "controller": "capf",
            "wind": "light",
            "run": 1,
            "status": "wave_off",
            "landing_error_m": None,
            "waveoff_time_s": 12.5,
            "waveoff_commanded": True,
            "error": "",
        }
    )
    frame = pd.read_parquet(tmp_path / "runs")
    assert len(frame) == 2
    assert frame["waveoff_time_s"].isna().sum() == 1
    assert np.isnan(frame.sort_values("run")["landing_error_m"].iloc[1])
    with pytest.raises(ValueError, match="schema"):
        store.write({"scenario": "paper", "controller": "capf", "wind": "light", "run": 2,
                     "bogus": 1})  # fmt: skip


@pytest.mark.parametrize(
    "toml, fragments, existing",
    [
        ("[actuators]\ndelta_t_max = 0.5\n", ["actuators", "delta_t", "[0.0, 0.5]"], False),
        (
            "[environment.airwake]\ntable_file = 'no_such_table.csv'\n",
            ["environment.airwake.table_file", "no_such_table.csv"],
            True,
        ),
    ],
)
def test_campaign_setup_errors_are_found_before_anything_is_written(
    tmp_path, toml, fragments, existing
):
    """An infeasible trim or a missing air-wake table is one message and exit code 2,
    before the first run: no campaign.json, no runs/ folder, no report."""
    config = tmp_path / "bad.toml"
    config.write_text("initial_x_m = -250.0\n" + toml)
    out = tmp_path / "campaign"
    if existing:
        out.mkdir()
    cmd = [str(CLI), "campaign", "--controllers", "capf", "--winds", "light,severe"]
    cmd += ["--runs", "2", "--seed", "1", "--workers", "0"]
    cmd += ["--config", str(config), "--out", str(out)]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    for fragment in fragments:
        assert fragment in proc.stderr
    assert "Traceback" not in proc.stderr
    if existing:
        assert list(out.iterdir()) == []
    else:
        assert not out.exists()


def test_a_controller_that_cannot_be_built_is_refused_before_anything_is_written(tmp_path):
    with pytest.raises(ConfigError, match="'pid'"):
        run_campaign(_scenario(), ["capf", "pid"], ["light"], 1, 1, tmp_path / "c")
    assert not (tmp_path / "c").exists()


def test_chunks_hold_every_task_once_in_order_and_the_last_ones_alone():
    """The campaign's Dask tasks: chunks of a few runs, and the last runs one per task so
    that the workers finish together."""
    tasks = list(range(23))
    sizes = {tail: [len(c) for c in chunks(tasks, 5, tail)] for tail in (0, 4, 30)}
    assert sizes == {0: [5, 5, 5, 5, 3], 4: [5, 5, 5, 4, 1, 1, 1, 1], 30: [1] * 23}
    for tail in sizes:
        assert [t for c in chunks(tasks, 5, tail) for t in c] == tasks
    # What a campaign sends: 1000 runs on 2 workers in eights, the last 4 alone; a given
    # chunk size for every chunk.
    planned = [len(c) for c in plan_chunks(list(range(1000)), 2)]
    assert planned == [8] * 124 + [4] + [1] * 4
    assert [len(c) for c in plan_chunks(list(range(10)), 2, chunk_size=3)] == [3, 3, 3, 1]
    assert [len(c) for c in plan_chunks(list(range(10)), 2, chunk_size=0)] == [1] * 10


INJECT = """
import sys

import carrier_landing.campaign.runner as runner
from carrier_landing.campaign.runner import chunks, plan_chunks, run_seed

real = runner.simulate
bad_seed = run_seed({seed}, {wind!r}, {run})


def simulate(scenario, seed, controller=None, progress=None):
    if seed == bad_seed and controller == {controller!r}:
        raise RuntimeError("injected failure")
    return real(scenario, seed, controller, progress)


runner.simulate = simulate
"""


def test_an_unexpected_exception_in_one_run_is_status_error_and_the_others_go_on(
    tmp_path, monkeypatch
):
    import carrier_landing.campaign.runner as runner

    real = runner.simulate
    bad_seed = run_seed(5, "light", 0)

    def simulate(scenario, seed, controller=None, progress=None):
        if seed == bad_seed and controller == "capf-improved":
            raise RuntimeError("injected failure")
        return real(scenario, seed, controller, progress)

    monkeypatch.setattr(runner, "simulate", simulate)
    log: list[str] = []
    common = dict(controllers=["capf-improved", "capf"], winds=["light"], runs=2, seed=5)
    result = run_campaign(_scenario(), out=tmp_path, log=log.append, **common)
    assert result.runs_done == 4 and result.errors == 1
    rows = pd.read_parquet(tmp_path / "runs").set_index(["controller", "run"]).sort_index()
    bad = rows.loc[("capf-improved", 0)]
    assert bad["status"] == "error"
    assert bad["error"] == "RuntimeError: injected failure"
    assert bad["traceback"].startswith("Traceback") and "injected failure" in bad["traceback"]
    others = rows.drop(index=[("capf-improved", 0)])
    assert set(others["status"]) <= set(STATUSES) - {"error"}
    assert (others["error"] == "").all()
    assert len(others) == 3  # the first run raised; the three after it flew
    table = pd.read_csv(tmp_path / "table4.csv").set_index("controller")
    assert table.loc["capf-improved", "errors"] == 1 and table.loc["capf", "errors"] == 0
    assert table.loc["capf-improved", "runs"] == 2
    assert "1 errors" in log[-1]
    # Resumed without the fault, the errored run (and only it) is flown again.
    monkeypatch.undo()
    result = run_campaign(_scenario(), out=tmp_path, log=lambda _: None, **common)
    assert result.runs_done == 1 and result.errors == 0


@pytest.mark.slow
def test_the_campaign_command_exits_1_when_a_run_raised(tmp_path):
    """The installed command's entry point, with simulate failing for one run."""
    out = tmp_path / "campaign"
    args = ["campaign", "--controllers", "capf-improved,capf", "--winds", "calm", "--runs"]
    args += ["1", "--seed", "2", "--workers", "0", "--out", str(out)]
    args += ["--config", str(_config(tmp_path))]
    code = INJECT.format(seed=2, wind="calm", run=0, controller="capf-improved") + (
        f"from carrier_landing.cli import main\nsys.argv = {[str(CLI), *args]!r}\nmain()\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=180)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "1 of 2 runs raised an unexpected error" in proc.stderr
    assert "Traceback" not in proc.stderr
    rows = pd.read_parquet(out / "runs").set_index("controller")
    assert rows.loc["capf-improved", "status"] == "error"
    assert rows.loc["capf", "status"] != "error"
    # Without the fault, the same command flies the errored run again and exits 0.
    proc = subprocess.run([str(CLI), *args], capture_output=True, text=True, timeout=180)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "1 already done, 1 to run, 1 of them again after an error" in proc.stdout


def test_one_campaign_flies_both_scenarios_on_common_random_numbers(tmp_path):
    """``--scenarios paper,realistic``: every controller, wind and run in each scenario;
    run ``i`` has the same seed for every controller (and the one-scenario seed); the run
    files and the report are keyed by scenario; a resume finds everything done."""
    out = tmp_path / "both"
    args = ["campaign", "--controllers", "capf-improved,hold-trim", "--winds", "light",
            "--runs", "2", "--seed", "9", "--workers", "0", "--scenarios", "paper,realistic",
            "--config", str(_config(tmp_path)), "--out", str(out)]  # fmt: skip
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    assert "8 runs, 0 already done, 8 to run" in result.output
    runs = _rows(out)
    assert len(runs) == 8
    assert sorted(set(runs["scenario"])) == ["paper", "realistic"]
    for key, g in runs.groupby(["scenario", "controller"]):
        assert list(g["seed"]) == [run_seed(9, "light", r) for r in range(2)], key
    names = sorted(p.name for p in (out / "runs").iterdir())
    assert names[0] == "paper__capf-improved__light__000000.parquet"
    assert names[-1] == "realistic__hold-trim__light__000001.parquet"
    # The realistic scenario really is the realistic one (its own aircraft), per run.
    assert set(runs.loc[runs["scenario"] == "realistic", "aircraft"]) == {"silver-fox"}
    assert set(runs.loc[runs["scenario"] == "paper", "aircraft"]) == {"paper"}
    table = pd.read_csv(out / "table4.csv")
    assert list(table["scenario"]) == ["paper", "paper", "realistic", "realistic"]
    html = (out / "report.html").read_text()
    assert html.count("<table") == 4  # per scenario, Table 4 and the carrier's count
    assert html.count("What a carrier counts") == 2
    again = CliRunner().invoke(app, args)
    assert again.exit_code == 0, again.output
    assert "8 runs, 8 already done, 0 to run" in again.output
    # Another set of scenarios is another campaign: refused, naming what differs.
    other = [a if a != "paper,realistic" else "paper" for a in args]
    refused = CliRunner().invoke(app, other)
    assert refused.exit_code == 2 and "differs in: scenarios" in refused.output


def test_scenario_objects_must_be_distinct_named_scenarios(tmp_path):
    with pytest.raises(ConfigError, match="'paper' given twice"):
        run_campaign([_scenario(), _scenario()], ["capf"], ["light"], 1, 1, tmp_path / "c")
    with pytest.raises(ConfigError, match="at least one scenario"):
        run_campaign([], ["capf"], ["light"], 1, 1, tmp_path / "c")
    assert not (tmp_path / "c").exists()
