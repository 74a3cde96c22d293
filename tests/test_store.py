"""Result files: permissions from the umask, flushed to disk before and after the rename,
leftovers of interrupted writes removed on resume, broken run files flown again, and
output folders that a failing command leaves as it found them."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from carrier_landing import output
from carrier_landing.campaign.campaign import run_campaign
from carrier_landing.campaign.store import ROW_SCHEMA, RunStore
from carrier_landing.config import ScenarioConfig, with_overrides
from carrier_landing.errors import ConfigError
from carrier_landing.output import (
    TEMP_NAME,
    OutputFolder,
    current_umask,
    write_json,
    write_parquet,
    write_text,
)
from carrier_landing.simulation.schema import TIMING_FIELDS


@pytest.fixture
def umask():
    """Set the process umask for one test and restore it afterwards."""
    saved = os.umask(0o022)
    os.umask(saved)
    yield lambda mask: os.umask(mask)
    os.umask(saved)


def _mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


@pytest.mark.parametrize("mask, expected", [(0o022, 0o644), (0o077, 0o600), (0o002, 0o664)])
def test_result_files_get_the_permissions_of_the_umask(tmp_path, umask, mask, expected):
    umask(mask)
    write_json({"a": 1}, tmp_path / "a.json")
    write_text("x", tmp_path / "a.txt")
    write_parquet(pd.DataFrame({"x": [1.0]}), tmp_path / "a.parquet")
    RunStore(tmp_path / "c").write(
        {"scenario": "paper", "controller": "capf", "wind": "light", "run": 0}
    )
    files = [tmp_path / n for n in ("a.json", "a.txt", "a.parquet")]
    files.append(tmp_path / "c" / "runs" / "paper__capf__light__000000.parquet")
    assert {f.name: _mode(f) for f in files} == {f.name: expected for f in files}


def test_the_umask_is_read_without_changing_it(umask):
    umask(0o027)
    assert current_umask() == 0o027
    assert os.umask(0o022) == 0o027  # still what it was


def test_atomic_write_flushes_the_file_then_renames_then_flushes_the_folder(tmp_path, monkeypatch):
    events = []
    real_fsync, real_replace = os.fsync, os.replace

    def fsync(fd):
        events.append(("fsync", os.readlink(f"/proc/self/fd/{fd}")))
        real_fsync(fd)

    def replace(src, dst):
        events.append(("replace", str(src)))
        real_replace(src, dst)

    if not Path("/proc/self/fd").is_dir():
        pytest.skip("needs /proc to name the flushed descriptors")
    monkeypatch.setattr(output.os, "fsync", fsync)
    monkeypatch.setattr(output.os, "replace", replace)
    write_json({"a": 1}, tmp_path / "a.json")
    assert [e[0] for e in events] == ["fsync", "replace", "fsync"]
    temporary = Path(events[0][1])
    assert temporary.parent == tmp_path and TEMP_NAME.match(temporary.name)
    assert events[1][1] == str(temporary)
    assert events[2][1] == str(tmp_path)


def test_the_leftover_pattern_matches_the_names_the_writer_uses(tmp_path):
    names = []

    def write(tmp):
        names.append(Path(tmp).name)
        Path(tmp).write_text("x")

    for name in ("campaign.json", "capf__light__000001.parquet", "table4.md", "a.b.c"):
        output._atomic(tmp_path / name, write)
    matches = [TEMP_NAME.match(n) for n in names]
    assert all(matches)
    assert [m["target"] for m in matches] == [
        "campaign.json",
        "capf__light__000001.parquet",
        "table4.md",
        "a.b.c",
    ]


def _scenario():
    return with_overrides(
        ScenarioConfig(), {"initial_x_m": -250.0, "environment.wind.scale": "calm"}
    )


def _rows(directory: Path) -> pd.DataFrame:
    frame = pd.read_parquet(directory / "runs")
    frame = frame.sort_values(["controller", "wind", "run"]).reset_index(drop=True)
    return frame.drop(columns=list(TIMING_FIELDS))


def test_resume_removes_leftovers_and_flies_broken_or_errored_runs_again(tmp_path):
    common = dict(controllers=["capf-improved"], winds=["calm"], runs=6, seed=4)
    out = tmp_path / "campaign"
    run_campaign(_scenario(), out=out, log=lambda _: None, **common)
    expected = _rows(out)  # the uninterrupted campaign
    runs = out / "runs"
    name = "paper__capf-improved__calm__{:06d}.parquet".format
    # 1: truncated; 2: empty; 3: the row of run 0 under run 3's name; 4: another schema;
    # 5: a run that ended in error. Run 0 is intact.
    data = (runs / name(1)).read_bytes()
    (runs / name(1)).write_bytes(data[: len(data) // 2])
    (runs / name(2)).write_bytes(b"")
    (runs / name(3)).write_bytes((runs / name(0)).read_bytes())
    other = pq.read_table(runs / name(4)).drop(["seed"])
    pq.write_table(other, runs / name(4))
    row = pq.read_table(runs / name(5)).to_pylist()[0]
    row.update(status="error", error="RuntimeError: transient", landing_error_m=None)
    pq.write_table(pa.Table.from_pylist([row], ROW_SCHEMA), runs / name(5))
    # Leftovers of interrupted atomic writes, and files that only look alike.
    leftovers = [out / ".campaign.json.k2j_3h4g.tmp", runs / f".{name(1)}.abcdefgh.tmp"]
    keep = [
        out / "notes.tmp",
        out / ".hidden.tmp",
        runs / ".x.ABCDEFGH.tmp",
        out / ".table4.md.abcdefgh.tmp.bak",
    ]
    for path in leftovers + keep:
        path.write_text("partial")
    (out / ".dir.abcdefgh.tmp").mkdir()

    log = []
    result = run_campaign(_scenario(), out=out, log=log.append, **common)
    assert "6 runs, 1 already done, 5 to run, 1 of them again after an error" in "\n".join(log)
    assert result.runs_done == 5 and result.errors == 0
    assert not any(p.exists() for p in leftovers)
    assert all(p.exists() for p in keep) and (out / ".dir.abcdefgh.tmp").is_dir()
    pd.testing.assert_frame_equal(_rows(out), expected)


def test_a_failing_command_removes_the_folder_it_created(tmp_path):
    target = tmp_path / "a" / "b" / "c"
    with pytest.raises(RuntimeError), OutputFolder(target) as folder:
        write_text("x", folder.file("summary.json"))
        raise RuntimeError("late failure")
    assert not (tmp_path / "a").exists()


def test_a_failing_command_keeps_a_folder_and_files_that_were_there(tmp_path):
    target = tmp_path / "results"
    target.mkdir()
    (target / "notes.txt").write_text("mine")
    (target / "summary.json").write_text("old")
    with pytest.raises(RuntimeError), OutputFolder(target) as folder:
        write_text("new", folder.file("summary.json"))  # existed: not ours to delete
        write_text("x", folder.file("trajectory.parquet"))
        raise RuntimeError("late failure")
    assert sorted(p.name for p in target.iterdir()) == ["notes.txt", "summary.json"]
    assert (target / "notes.txt").read_text() == "mine"


def test_a_successful_command_keeps_what_it_wrote(tmp_path):
    with OutputFolder(tmp_path / "new") as folder:
        write_text("x", folder.file("a.txt"))
    assert (tmp_path / "new" / "a.txt").read_text() == "x"


def test_report_leaves_out_a_broken_run_file_with_a_warning(tmp_path):
    """``carrier-landing report`` on a folder whose run file was cut short (a crash of the
    machine): the readable runs are reported, the broken one is named, no traceback."""
    import subprocess
    import sys

    out = tmp_path / "campaign"
    common = dict(controllers=["capf-improved"], winds=["calm"], runs=2, seed=4)
    run_campaign(_scenario(), out=out, log=lambda _: None, **common)
    broken = out / "runs" / "paper__capf-improved__calm__000001.parquet"
    broken.write_bytes(broken.read_bytes()[:40])
    exe = Path(sys.executable).parent / "carrier-landing"
    proc = subprocess.run([exe, "report", str(out)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert "Traceback" not in proc.stderr
    assert str(broken) in proc.stderr and "left out" in proc.stderr
    table = pd.read_csv(out / "table4.csv")
    assert table.loc[0, "runs"] == 1


def _row(scenario, controller, wind, run, status="landed", **values) -> dict:
    return {"scenario": scenario, "controller": controller, "wind": wind, "run": run,
            "status": status, "seed": 7 + run, **values}  # fmt: skip


def test_run_files_are_named_by_scenario_and_both_scenarios_keep_their_runs(tmp_path):
    store = RunStore(tmp_path)
    for scenario in ("paper", "realistic"):
        for run in range(2):
            store.write(_row(scenario, "my_mod:Ctl", "light", run, landing_error_m=run))
    names = sorted(p.name for p in (tmp_path / "runs").iterdir())
    assert names == [
        f"{s}__my%5Fmod%3ACtl__light__{r:06d}.parquet"
        for s in ("paper", "realistic")
        for r in range(2)
    ]
    assert store.done() == {(s, "my_mod:Ctl", "light", r) for s in ("paper", "realistic")
                            for r in range(2)}  # fmt: skip
    frame = store.read_all()
    assert list(frame["scenario"]) == ["paper", "paper", "realistic", "realistic"]
    with pytest.raises(ValueError, match=r"lacks its key fields \['scenario'\]"):
        store.write({"controller": "capf", "wind": "light", "run": 0})
    # A file whose row names another scenario than its file name is no run of that name.
    (tmp_path / "runs" / names[0]).rename(tmp_path / "runs" / names[0].replace("paper", "zz"))
    assert ("zz", "my_mod:Ctl", "light", 0) not in store.done()
    assert store.discarded and store.discarded[0].name.startswith("zz__")


def _legacy_campaign(directory: Path) -> None:
    """A directory of the one-scenario layout, as the earlier version wrote it: a spec with
    a ``scenario`` table, run files ``<controller>__<wind>__<run>.parquet``, an errored
    run without a scenario name."""
    (directory / "runs").mkdir(parents=True)
    spec = {"controllers": ["capf-improved", "hold-trim"], "winds": ["calm"], "runs": 2,
            "seed": 4, "scenario": {"scenario": "paper", "initial_x_m": -250.0}}  # fmt: skip
    write_json(spec, directory / "campaign.json")
    rows = [
        _row("paper", "capf-improved", "calm", 0, landing_error_m=0.01, rmse_m=0.02),
        _row("paper", "capf-improved", "calm", 1, landing_error_m=0.03, rmse_m=0.02),
        _row("paper", "hold-trim", "calm", 0, landing_error_m=0.11, rmse_m=0.2),
        _row(None, "hold-trim", "calm", 1, "error", error="RuntimeError: x"),
    ]
    for row in rows:
        path = directory / "runs" / f"{row['controller']}__calm__{row['run']:06d}.parquet"
        table = pa.Table.from_pylist([{k: row.get(k) for k in ROW_SCHEMA.names}], ROW_SCHEMA)
        pq.write_table(table, path)


def test_a_directory_of_the_earlier_layout_is_reported_but_not_resumed(tmp_path):
    import subprocess
    import sys

    from carrier_landing.campaign.store import read_campaign

    out = tmp_path / "old"
    _legacy_campaign(out)
    frame = read_campaign(out)
    assert list(frame["scenario"]) == ["paper"] * 4
    assert list(frame["status"]) == ["landed", "landed", "landed", "error"]
    exe = Path(sys.executable).parent / "carrier-landing"
    proc = subprocess.run([exe, "report", str(out)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    table = pd.read_csv(out / "table4.csv")
    assert list(table["runs"]) == [2, 2] and list(table["errors"]) == [0, 1]
    assert table.loc[1, "landing_error_diff_m"] == pytest.approx(0.1, rel=1e-12)  # run 0
    before = sorted(p.name for p in (out / "runs").iterdir())
    with pytest.raises(ConfigError, match="layout 1.*carrier-landing report.*new --out"):
        run_campaign(_scenario(), ["capf-improved"], ["calm"], 2, 4, out, log=lambda _: None)
    assert sorted(p.name for p in (out / "runs").iterdir()) == before


def test_a_spec_of_an_unknown_layout_is_one_clear_line(tmp_path):
    import subprocess
    import sys

    out = tmp_path / "future"
    out.mkdir()
    write_json({"layout": 3, "scenarios": {}}, out / "campaign.json")
    exe = Path(sys.executable).parent / "carrier-landing"
    proc = subprocess.run([exe, "report", str(out)], capture_output=True, text=True)
    assert proc.returncode == 2
    assert "has layout 3" in proc.stderr and "allowed: 2" in proc.stderr
    assert "Traceback" not in proc.stderr and sorted(p.name for p in out.iterdir()) == [
        "campaign.json"
    ]
