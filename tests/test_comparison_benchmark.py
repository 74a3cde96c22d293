"""benchmarks/comparison.py at its smallest (two cheap controllers, one wind, two runs,
both scenarios, a short approach): one resumable campaign directory, Markdown tables one
per scenario with the paired differences, bad input refused before anything is written."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pandas as pd

from benchmark_scripts import load
from carrier_landing.campaign.runner import run_seed
from carrier_landing.control.registry import CONTROLLER_KINDS


def _module():
    return load("comparison")


def test_the_default_is_every_built_in_controller_in_both_scenarios():
    args = _module().parse_args([])
    assert args.controllers.split(",") == list(CONTROLLER_KINDS)
    assert args.scenarios == "paper,realistic" and args.winds == "light,moderate,severe"


def test_a_two_run_comparison_writes_one_table_per_scenario_and_resumes(tmp_path, capsys):
    config = tmp_path / "short.toml"
    config.write_text("initial_x_m = -250.0\n")
    out, md = tmp_path / "comparison", tmp_path / "tables.md"
    argv = ["--controllers", "capf-improved,hold-trim", "--winds", "light", "--runs", "2",
            "--seed", "3", "--workers", "0", "--out", str(out), "--config", str(config),
            "--markdown", str(md)]  # fmt: skip
    bench = _module()
    assert bench.main(argv) == 0
    first = capsys.readouterr().out
    assert "8 runs, 0 already done, 8 to run" in first
    text = md.read_text()
    sections = re.findall(r"^## (.*)$", text, flags=re.M)
    assert sections == [
        "Paper scenario (the paper's literal setting)",
        "Realistic scenario (docs/landing.md)",
    ]
    headers = [line for line in text.splitlines() if line.startswith("| Controller")]
    # Per scenario, the verdict's summary, Table 4's every column, what a carrier counts.
    assert len(headers) == 6 and text.count("### What a carrier counts") == 2
    assert text.count("### Summary (the verdict's columns)") == 2
    assert all("Trapped only: this / capf-improved (McNemar p)" in h for h in headers[::3])
    assert all("Δ landing error vs capf-improved, mm (95 % CI)" in h for h in headers[1::3])
    assert all("Boarding rate (95 % CI)" in h for h in headers[2::3])
    rows = [line for line in text.splitlines() if line.startswith("| capf-improved | light")]
    assert len(rows) == 6 and all("| reference |" in r for i, r in enumerate(rows) if i % 3 < 2)
    assert "95 % BCa bootstrap (Student t below 20 pairs) interval" in text and "--runs 2" in text
    # The campaign behind it: both scenarios, common random numbers across controllers.
    runs = pd.concat(pd.read_parquet(p) for p in sorted((out / "runs").iterdir()))
    assert len(runs) == 8
    for _, g in runs.groupby(["scenario", "controller"]):
        assert sorted(g["seed"]) == sorted(run_seed(3, "light", r) for r in range(2))
    assert (out / "report.html").is_file()
    # The same command again: nothing left to fly, the same tables.
    assert bench.main(argv) == 0
    assert "8 runs, 8 already done, 0 to run" in capsys.readouterr().out
    assert md.read_text() == text


def test_bad_input_is_one_line_and_writes_nothing(tmp_path, capsys):
    bench = _module()
    for bad, fragment in (
        (["--scenarios", "paper,storm"], "--scenarios: 'storm' not allowed"),
        (["--controllers", "capf-improved,no-such"], "no-such"),
        (["--winds", "gale"], "--winds: 'gale' not allowed"),
    ):
        out = tmp_path / "c"
        assert bench.main([*bad, "--runs", "1", "--out", str(out), "--workers", "0"]) == 2
        err = capsys.readouterr().err
        assert err.startswith("error: ") and fragment in err and err.count("\n") == 1
        assert not out.exists()


def _short_campaign(tmp_path, name: str, controllers: str, seed: int) -> Path:
    config = tmp_path / "short.toml"
    config.write_text("initial_x_m = -200.0\n")
    out = tmp_path / name
    argv = ["--controllers", controllers, "--winds", "light", "--runs", "2",
            "--scenarios", "paper", "--seed", str(seed), "--workers", "0", "--out", str(out),
            "--config", str(config)]  # fmt: skip
    assert _module().main(argv) == 0
    return out


def test_merged_campaigns_are_reported_together_and_refused_when_they_do_not_pair(tmp_path, capsys):
    a = _short_campaign(tmp_path, "a", "capf-improved", 5)
    b = _short_campaign(tmp_path, "b", "hold-trim", 5)
    c = _short_campaign(tmp_path, "c", "hold-trim", 6)
    bench = _module()
    merged = tmp_path / "merged"
    argv = ["--merge", f"{a},{b}", "--seed", "5", "--out", str(merged)]
    assert bench.main(argv) == 0
    text = (merged / "comparison_tables.md").read_text()
    assert "| capf-improved | light" in text and "| hold-trim | light" in text
    assert (merged / "report.html").is_file()
    runs, spec = bench.merged_runs([str(a), str(b)], 5)
    assert len(runs) == 4
    assert spec["controllers"] == ["capf-improved", "hold-trim"] and spec["runs"] == "2"
    assert "Controllers capf-improved, hold-trim;" in (merged / "report.html").read_text()
    # The same run index of both met the same disturbances: the same seeds.
    seeds = runs.pivot(index="run", columns="controller", values="seed")
    assert (seeds["capf-improved"] == seeds["hold-trim"]).all()
    capsys.readouterr()
    assert bench.main(["--merge", f"{a},{c}", "--seed", "5", "--out", str(tmp_path / "x")]) == 2
    assert "seed 6, not 5" in capsys.readouterr().err
    # DIR=NAME takes only those controllers of a directory; a name it lacks is refused.
    runs, _ = bench.merged_runs([f"{a}=capf-improved", str(b)], 5)
    assert sorted(set(runs["controller"])) == ["capf-improved", "hold-trim"]
    runs, _ = bench.merged_runs([f"{a}=capf-improved"], 5)
    assert set(runs["controller"]) == {"capf-improved"}
    assert bench.main(["--merge", f"{a}=lqr", "--seed", "5", "--out", str(tmp_path / "z")]) == 2
    assert "no runs of lqr" in capsys.readouterr().err
    shutil.copytree(a, tmp_path / "a_copy")  # the same runs under another name
    argv = ["--merge", f"{a},{tmp_path / 'a_copy'}", "--seed", "5", "--out", str(tmp_path / "y")]
    assert bench.main(argv) == 2
    assert "more than one directory" in capsys.readouterr().err
    assert not (tmp_path / "x").exists() and not (tmp_path / "y").exists()
