"""The command line: answers, files written, and clear errors (exit code 2, no traceback).

Error paths run the installed command in a subprocess: typer's CliRunner catches every
exception, so a traceback could never show in its output.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest
from typer.testing import CliRunner

from carrier_landing.cli import app
from carrier_landing.environment.disturbances import COLUMNS

runner = CliRunner()
CLI = Path(sys.executable).parent / "carrier-landing"  # the installed command


def _run(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([str(CLI), *args], capture_output=True, text=True, timeout=180, cwd=cwd)


def test_trim_json():
    result = runner.invoke(
        app, ["trim", "--aircraft", "paper", "--speed", "69.69", "--gamma", "-3.5", "--json"]
    )
    assert result.exit_code == 0, result.output
    data = json.loads(result.output)
    for key in ("alpha_rad", "theta_rad", "delta_e", "delta_t", "u_mps", "w_mps", "residual"):
        assert key in data
    assert data["residual"] < 1e-8
    # What the command prints is a steady glide at 69.69 m/s and -3.5 deg: the model's own
    # derivatives vanish there, and the kinematics of the printed u, w, theta give the path.
    from carrier_landing.aircraft.model import longitudinal_derivatives
    from carrier_landing.aircraft.parameters import get_preset

    state = (0.0, 100.0, data["u_mps"], data["w_mps"], data["theta_rad"], 0.0)
    rates = longitudinal_derivatives(
        state, (data["delta_e"], data["delta_t"]), 0.0, 0.0, get_preset("paper").params
    )
    assert max(abs(r) for r in rates[2:]) < 1e-8
    assert math.hypot(data["u_mps"], data["w_mps"]) == pytest.approx(69.69, rel=1e-10)
    assert math.atan2(rates[1], rates[0]) == pytest.approx(math.radians(-3.5), abs=1e-10)


def test_trim_infeasible_is_exit_2_with_message():
    proc = _run("trim", "--speed", "110")
    assert proc.returncode == 2, proc.stderr
    assert "no trim within the actuator limits" in proc.stderr
    assert "delta_t" in proc.stderr  # the actuator that cannot hold the trim
    assert "Traceback" not in proc.stderr


def test_disturbances_writes_parquet_and_figures(tmp_path):
    out = tmp_path / "dist"
    result = runner.invoke(
        app, ["disturbances", "--wind", "all", "--seed", "3", "--duration", "5", "--out", str(out)]
    )
    assert result.exit_code == 0, result.output
    frame = pd.read_parquet(out / "disturbances.parquet")
    required = ["time_s", "x_m", "h_m", *COLUMNS]
    assert all(c in frame.columns for c in required)
    assert sorted(frame["wind"].unique()) == ["light", "moderate", "severe"]
    assert (frame.groupby("wind").size() == 251).all()
    assert (out / "fig5_deck_motion.png").stat().st_size > 0
    for w in ("light", "moderate", "severe"):
        assert (out / f"fig6_wind_{w}.png").exists()


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["disturbances", "--wind", "storm", "--seed", "1", "--out", "OUT"], "storm"),
        (["disturbances", "--wind", "light", "--seed", "-1", "--out", "OUT"], "seed"),
        (
            ["disturbances", "--wind", "light", "--seed", "1", "--out", "OUT", "--duration", "0"],
            "--duration",
        ),
        (["disturbances", "--wind", "light", "--seed", "1", "--out", "FILE"], "directory"),
        (
            [
                "disturbances",
                "--wind",
                "light",
                "--seed",
                "1",
                "--out",
                "OUT",
                "--config",
                "missing.toml",
            ],
            "not found",
        ),
        (["trim", "--aircraft", "f18"], "f18"),
    ],
)
def test_bad_input_exit_2_and_nothing_written(tmp_path, args, fragment):
    file_path = tmp_path / "afile"
    file_path.write_text("x")
    args = [str(tmp_path / "out") if a == "OUT" else a for a in args]
    args = [str(file_path) if a == "FILE" else a for a in args]
    args = [str(tmp_path / a) if a.endswith(".toml") else a for a in args]
    proc = _run(*args, cwd=tmp_path)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert fragment in proc.stderr
    assert "Traceback" not in proc.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]  # nothing written


@pytest.mark.parametrize("existing", [False, True])
def test_simulate_error_after_the_folder_is_made_leaves_nothing_behind(tmp_path, existing):
    """The trim (infeasible for the configured throttle limit: the paper aircraft needs
    delta_t = 0.71 on the -3.5 deg glide) fails after the --out folder is prepared."""
    config = tmp_path / "limits.toml"
    config.write_text("[actuators]\ndelta_t_max = 0.5\n")
    out = tmp_path / "new" / "sim"
    if existing:
        out.mkdir(parents=True)
        (out / "notes.txt").write_text("mine")
    proc = _run("simulate", "--seed", "1", "--config", str(config), "--out", str(out), "--no-plots")
    assert proc.returncode == 2, proc.stdout + proc.stderr
    assert "delta_t" in proc.stderr and "0.5" in proc.stderr
    assert "Traceback" not in proc.stderr
    if existing:
        assert [p.name for p in out.iterdir()] == ["notes.txt"]
    else:
        assert not (tmp_path / "new").exists()


def test_glide_in_still_air_tracks_the_slope(tmp_path):
    cfg = tmp_path / "still.toml"
    cfg.write_text(
        "[environment.wind]\nscale = 'calm'\nsteady_speed_mps = 0.0\nturbulence = 'off'\n"
        "[environment.airwake]\nenabled = false\n"
    )
    result = runner.invoke(
        app, ["glide", "--config", str(cfg), "--out", str(tmp_path / "g"), "--no-plots"]
    )
    assert result.exit_code == 0, result.output
    frame = pd.read_parquet(tmp_path / "g" / "glide_calm.parquet")
    assert frame["height_error_m"].abs().max() < 1e-6
    assert frame["airspeed_mps"].to_numpy() == pytest.approx(69.69, abs=1e-8)


def test_help_does_not_import_numerical_stack():
    code = (
        "import sys; import carrier_landing.cli; "
        "print(','.join(m for m in ('numba', 'numpy', 'pandas', 'matplotlib', 'casadi') "
        "if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
