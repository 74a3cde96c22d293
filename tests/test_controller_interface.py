"""A user's own controller flies like a built-in one (docs/api.md).

The controllers below live in a module written to a temporary directory, as a user's would:
they are found by import path (``module:Class``), by an entry point of an installed
distribution, or passed as objects; they fly through ``simulate``, the CLI, a campaign on
Dask worker processes and the report. Still air and a short approach make the outcome
known: holding the trim control flies the trimmed -3.5 deg path onto the landing point
(``tests/test_statuses.py``).
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import carrier_landing as cl
from carrier_landing.aircraft.state import STATE_NAMES
from carrier_landing.config import with_overrides
from carrier_landing.control.interface import Observation, check_controller
from carrier_landing.control.registry import BUILTIN_CONTROLLERS, resolve_factory
from carrier_landing.errors import ControllerError
from carrier_landing.simulation.loop import Flight
from carrier_landing.simulation.setup import build_run

CLI = Path(sys.executable).with_name("carrier-landing")

USER_MODULE = textwrap.dedent(
    """
    import numpy as np


    class Glide:
        '''Holds the trim; keeps every observation it was given.'''

        __slots__ = ("trim", "settings", "seen", "resets")
        horizon = 3
        info_names = ("calls",)

        def __init__(self, setup):
            self.trim = np.array([setup.trim.delta_e, setup.trim.delta_t])
            self.settings = setup.settings
            self.seen = []
            self.resets = []

        def reset(self, initial_control):
            self.resets.append(np.array(initial_control))

        def step(self, observation):
            self.seen.append(observation)
            return self.trim.copy(), {"calls": float(len(self.seen))}


    class Raises(Glide):
        __slots__ = ()

        def step(self, observation):
            if observation.step == 3:
                raise RuntimeError("boom at step 3")
            return Glide.step(self, observation)


    class Writes(Glide):
        '''Tries to write into the observation it was given.'''

        __slots__ = ()

        def step(self, observation):
            observation.state[0] = 0.0
            return Glide.step(self, observation)


    class NoStep:
        horizon = 0
        info_names = ()

        def __init__(self, setup):
            pass

        def reset(self, initial_control):
            pass


    class TakesAColumn(Glide):
        __slots__ = ()
        info_names = ("height_error_m",)


    class BadHorizon(Glide):
        __slots__ = ()
        horizon = -1


    def failing_factory(setup):
        raise KeyError("gain")


    class Wobble(Glide):
        '''Alternates the elevator around trim, so the applied control changes every step.'''

        __slots__ = ()

        def step(self, observation):
            Glide.step(self, observation)
            sign = 1.0 if observation.step % 2 else -1.0
            return self.trim + np.array([0.002 * sign, 0.0]), {"calls": 0.0}


    class ThreeControls(Glide):
        __slots__ = ()

        def step(self, observation):
            return np.array([0.0, 0.5, 1.0]), {}


    class WordyInfo(Glide):
        __slots__ = ()

        def step(self, observation):
            return self.trim.copy(), {"calls": "many"}


    class OwnViolation(Glide):
        '''Reports that its own estimate left the hard limits by 0.7 (NaN at step 3).'''

        __slots__ = ()

        def step(self, observation):
            value = float("nan") if observation.step == 3 else 0.7
            return self.trim.copy(), {"hard_violation": value}


    class NamesAsText(Glide):
        __slots__ = ()
        info_names = "calls"


    NOT_CALLABLE = 3
    """
)


@pytest.fixture
def user_dir(tmp_path, monkeypatch):
    """A directory holding ``user_ctrl.py``, on ``sys.path``."""
    folder = tmp_path / "user"
    folder.mkdir()
    (folder / "user_ctrl.py").write_text(USER_MODULE)
    (folder / "raises_on_import.py").write_text("raise RuntimeError('no licence')\n")
    monkeypatch.syspath_prepend(str(folder))
    for name in ("user_ctrl", "raises_on_import"):
        sys.modules.pop(name, None)
    yield folder
    for name in ("user_ctrl", "raises_on_import"):
        sys.modules.pop(name, None)


@pytest.fixture
def short(still_air_scenario):
    return with_overrides(still_air_scenario, {"initial_x_m": -150.0})


def test_every_builtin_name_builds_a_controller(short):
    for name in BUILTIN_CONTROLLERS:
        run = build_run(short, 1, name)
        check_controller(run.controller, name)  # raises if not a Controller
        assert run.controller_name == name


def test_a_user_controller_by_import_path_flies_and_owns_its_state(user_dir, short):
    run = build_run(short, 1, "user_ctrl:Glide")
    ctrl = run.controller
    t = cl.fly(run)
    s, d = t.summary, t.data
    assert s["status"] == "landed" and s["controller"] == "user_ctrl:Glide"
    assert s["landing_error_m"] < 0.01  # the trimmed path ends on the point
    # reset once, with the trim; one step per recorded row but the terminal one.
    assert len(ctrl.resets) == 1
    np.testing.assert_array_equal(ctrl.resets[0], [run.trim.delta_e, run.trim.delta_t])
    assert len(ctrl.seen) == s["num_steps"] - 1
    assert d["calls"].iloc[:-1].tolist() == list(range(1, s["num_steps"]))


def test_the_observation_is_what_the_aircraft_knows(user_dir, short):
    """Measured (not true) state, the prediction over the controller's horizon, the sensed
    wind, the control applied last; read-only arrays that do not change afterwards."""
    scenario = with_overrides(short, {"sensors.wind_noise_std_mps": 0.3})
    run = build_run(scenario, 3, "user_ctrl:Glide")
    ctrl = run.controller
    d = cl.fly(run).data
    seen: list[Observation] = ctrl.seen
    true_states = d[list(STATE_NAMES)].to_numpy()
    measured = np.array([o.state for o in seen])
    noise = measured - true_states[: len(seen)]
    std = np.asarray(scenario.sensors.state_noise_std)
    # Sensor noise is there and of the configured size (+-20 % over ~100 samples per axis).
    assert np.all(np.abs(noise.std(axis=0) / std - 1.0) < 0.3)
    assert np.allclose(d["measured_h_m"].iloc[: len(seen)], measured[:, 1])
    for k, o in enumerate(seen):
        assert o.step == k and o.time_s == pytest.approx(k * run.dt_s)
        assert o.deck_prediction_m.shape == (ctrl.horizon + 1,)
        assert not o.state.flags.writeable and not o.last_control.flags.writeable
        assert not o.deck_prediction_m.flags.writeable
    # The last control is what the actuators applied on the previous row.
    applied = d[["delta_e_rad", "delta_t"]].to_numpy()
    for k in range(1, len(seen)):
        np.testing.assert_array_equal(seen[k].last_control, applied[k - 1])
    # The sensed wind is the true wind plus noise of the configured size.
    wind_noise = np.array([o.wind_x_mps for o in seen]) - d["wind_x_mps"].iloc[: len(seen)]
    assert abs(wind_noise.std() / 0.3 - 1.0) < 0.3
    # Earlier observations were not overwritten by later steps.
    assert len({o.state[0] for o in seen}) == len(seen)


@pytest.mark.parametrize("mode", ["always", "acls"])
def test_each_observation_holds_arrays_of_its_own(user_dir, short, mode):
    """The observation's arrays share no memory with the flight's arrays nor with another
    step's observation (the loop freezes the arrays it makes each step in place and copies
    the ones it keeps: the prediction, in both deck-compensation modes)."""
    scenario = with_overrides(short, {"guidance.deck_compensation": mode})
    run = build_run(scenario, 3, "user_ctrl:Glide")
    flight = Flight(run)
    run.controller.reset(flight.applied.copy())
    seen = []
    while len(seen) < 6 and (obs := flight.observe()) is not None:
        seen.append(obs)
        command, info = run.controller.step(obs)
        flight.apply(command, info)
    assert len(seen) == 6
    owned = (flight.state, flight.prediction, flight.applied, flight.actual)
    for k, o in enumerate(seen):
        arrays = (o.state, o.deck_prediction_m, o.last_control)
        assert not any(a.flags.writeable for a in arrays)
        for a in arrays:
            assert not any(np.shares_memory(a, b) for b in owned)
            for later in seen[k + 1 :]:
                assert not any(
                    np.shares_memory(a, b)
                    for b in (later.state, later.deck_prediction_m, later.last_control)
                )
    # Earlier deck terms were not overwritten by the later predictions.
    assert len({float(o.deck_prediction_m[1]) for o in seen}) == len(seen)


def test_a_controller_cannot_write_into_its_observation(user_dir, short):
    s = cl.simulate(short, seed=1, controller="user_ctrl:Writes").summary
    assert s["status"] == "error"
    assert s["error"].startswith("ValueError") and "read-only" in s["error"]


def test_an_exception_in_step_ends_the_run_with_status_error(user_dir, short):
    t = cl.simulate(short, seed=1, controller="user_ctrl:Raises")
    s = t.summary
    assert s["status"] == "error" and s["error"] == "RuntimeError: boom at step 3"
    assert s["num_steps"] == 3  # steps 0-2 flown and recorded


def test_options_reach_a_user_controller(user_dir, short):
    scenario = with_overrides(short, {"controller.options": {"gain": 2.0, "name": "pd"}})
    run = build_run(scenario, 1, "user_ctrl:Glide")
    assert run.controller.settings == {"gain": 2.0, "name": "pd"}


def test_a_controller_object_and_a_factory_fly_too(short):
    from carrier_landing.control.hold import HoldTrim

    by_factory = cl.simulate(short, seed=2, controller=HoldTrim).summary
    run = build_run(short, 2, "hold-trim")
    by_object = cl.simulate(short, seed=2, controller=run.controller).summary
    by_name = cl.simulate(short, seed=2, controller="hold-trim").summary
    for s in (by_factory, by_object):
        assert s["landing_error_m"] == by_name["landing_error_m"]
        assert s["status"] == "landed"
    assert by_factory["controller"] == "carrier_landing.control.hold:HoldTrim"


@pytest.mark.parametrize(
    ("name", "fragment"),
    [
        ("no_such_module:X", "cannot import module 'no_such_module'"),
        ("user_ctrl:Missing", "has no attribute 'Missing'"),
        ("user_ctrl:NOT_CALLABLE", "is not callable"),
        ("user_ctrl:NoStep", "lacks step"),
        ("user_ctrl:BadHorizon", "horizon must be an int >= 0"),
        ("user_ctrl:TakesAColumn", "['height_error_m'] are trajectory columns"),
        ("user_ctrl:failing_factory", "building it failed with KeyError"),
        ("pid", "one of capf-improved"),
        ("user_ctrl:", "must be 'module:Factory'"),
        ("user_ctrl:NamesAsText", "info_names must be a tuple of str"),
        ("raises_on_import:X", "importing module 'raises_on_import' raised RuntimeError"),
    ],
)
def test_a_bad_controller_is_one_clear_error_at_setup(user_dir, short, name, fragment):
    with pytest.raises(ControllerError) as info:
        build_run(short, 1, name)
    assert fragment in str(info.value), str(info.value)


def test_an_entry_point_of_an_installed_distribution_names_a_controller(
    user_dir, short, monkeypatch
):
    """A distribution's metadata on sys.path is what ``pip install`` leaves behind;
    ``importlib.metadata`` finds its entry points there."""
    dist = user_dir / "user_controllers-1.0.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: user-controllers\nVersion: 1.0\n")
    (dist / "entry_points.txt").write_text(
        "[carrier_landing.controllers]\nglide-user = user_ctrl:Glide\n"
    )
    factory, section = resolve_factory("glide-user")
    assert factory.__name__ == "Glide" and section == "options"
    s = cl.simulate(short, seed=1, controller="glide-user").summary
    assert s["status"] == "landed" and s["controller"] == "glide-user"
    assert with_overrides(short, {"controller.kind": "glide-user"}).controller.kind == "glide-user"
    with pytest.raises(cl.ConfigError, match="controller.kind"):
        with_overrides(short, {"controller.kind": "glide-usr"})


def _cli(args, cwd):
    return subprocess.run([str(CLI), *args], capture_output=True, text=True, cwd=cwd, timeout=300)


STILL_AIR_TOML = textwrap.dedent(
    """
    initial_x_m = -150.0
    [environment.wind]
    scale = "calm"
    steady_speed_mps = 0.0
    turbulence = "off"
    [environment.airwake]
    enabled = false
    [environment.deck]
    wave_height_m = 0.0
    """
)


def test_the_cli_flies_a_controller_named_by_import_path(user_dir, tmp_path):
    (user_dir / "still.toml").write_text(STILL_AIR_TOML)
    out = tmp_path / "sim"
    args = ["simulate", "--controller", "user_ctrl:Glide", "--wind", "calm", "--seed", "1"]
    args += ["--out", str(out), "--config", "still.toml", "--no-plots"]
    proc = _cli(args, cwd=user_dir)  # the current directory is importable
    assert proc.returncode == 0, proc.stdout + proc.stderr
    summary = json.loads((out / "summary.json").read_text())
    assert summary["controller"] == "user_ctrl:Glide" and summary["status"] == "landed"
    assert summary["config"]["controller"]["kind"] == "user_ctrl:Glide"


@pytest.mark.parametrize(
    ("name", "fragment"),
    [("user_ctrl:NoStep", "lacks step"), ("nowhere:Thing", "cannot import module 'nowhere'")],
)
def test_the_cli_refuses_a_bad_controller_before_anything_is_written(
    user_dir, tmp_path, name, fragment
):
    out = tmp_path / "sim"
    proc = _cli(["simulate", "--controller", name, "--seed", "1", "--out", str(out)], user_dir)
    assert proc.returncode == 2
    assert fragment in proc.stderr and "Traceback" not in proc.stderr
    assert proc.stderr.count("\n") == 1  # one line
    assert not out.exists()
    out = tmp_path / "camp"
    args = ["campaign", "--controllers", f"hold-trim,{name}", "--winds", "calm", "--runs", "1"]
    proc = _cli([*args, "--seed", "1", "--out", str(out), "--workers", "0"], user_dir)
    assert proc.returncode == 2 and fragment in proc.stderr
    assert not out.exists()


def test_a_user_controller_flies_a_campaign_on_dask_workers_and_is_reported(
    user_dir, tmp_path, monkeypatch
):
    """The worker processes import ``user_ctrl`` from the client's import path."""
    monkeypatch.chdir(tmp_path)  # not the module's directory: only sys.path finds it
    scenario = cl.parse_scenario(
        {
            "initial_x_m": -150.0,
            "environment": {
                "wind": {"steady_speed_mps": 0.0, "turbulence": "off"},
                "airwake": {"enabled": False},
                "deck": {"wave_height_m": 0.0},
            },
        }
    )
    result = cl.run_campaign(
        scenario, ["user_ctrl:Glide", "hold-trim"], ["calm"], 2, 4, tmp_path / "c", workers=1
    )
    assert result.runs_done == 4 and result.errors == 0
    runs = result.runs()
    assert set(runs["controller"]) == {"user_ctrl:Glide", "hold-trim"}
    assert (runs["status"] == "landed").all()
    mine = runs[runs["controller"] == "user_ctrl:Glide"].set_index("run")
    theirs = runs[runs["controller"] == "hold-trim"].set_index("run")
    # Both hold the trim on the same seeds: the same landings.
    np.testing.assert_array_equal(mine["landing_error_m"], theirs["landing_error_m"])
    table = pd.read_csv(tmp_path / "c" / "table4.csv")
    assert "user_ctrl:Glide" in set(table["controller"])
    assert "user_ctrl:Glide" in (tmp_path / "c" / "report.html").read_text()
    proc = _cli(["report", str(tmp_path / "c")], cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr


def _free_port() -> int:
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture
def standalone_cluster(tmp_path):
    """A Dask scheduler and one worker started as separate processes (as on a cluster):
    the worker does not inherit this process's ``sys.path``."""
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    flags = ["--no-dashboard"]
    scheduler = subprocess.Popen(
        [sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
         "--port", str(port), *flags],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    worker = subprocess.Popen(
        [sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads", "1",
         "--nworkers", "1", *flags],
        cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    try:
        from dask.distributed import Client

        with Client(address, timeout="30s") as client:
            client.wait_for_workers(1, timeout=60)
        yield address
    finally:
        for proc in (worker, scheduler):
            proc.terminate()
            proc.wait(timeout=30)


def test_a_standalone_worker_imports_the_user_module_from_the_client_path(
    user_dir, tmp_path, short, standalone_cluster
):
    result = cl.run_campaign(
        short, ["user_ctrl:Glide"], ["calm"], 1, 4, tmp_path / "c", scheduler=standalone_cluster
    )
    runs = result.runs()
    assert result.errors == 0, runs["error"].tolist()
    assert runs["status"].tolist() == ["landed"]


def test_the_last_control_is_the_one_applied_over_the_previous_period(user_dir, short):
    run = build_run(short, 1, "user_ctrl:Wobble")
    d = cl.fly(run).data
    seen = run.controller.seen
    applied = d[["delta_e_rad", "delta_t"]].to_numpy()
    assert np.ptp(applied[: len(seen), 0]) > 0.003  # the elevator moves every step
    np.testing.assert_array_equal(seen[0].last_control, [run.trim.delta_e, run.trim.delta_t])
    for k in range(1, len(seen)):
        np.testing.assert_array_equal(seen[k].last_control, applied[k - 1])


def test_deck_and_wind_observations_carry_their_sensor_noise(user_dir, still_air_scenario):
    """Still air and a still deck: what the controller is given is the noise alone."""
    scenario = with_overrides(
        still_air_scenario,
        {"initial_x_m": -300.0, "sensors.wind_noise_std_mps": 0.3, "sensors.deck_noise_std_m": 0.1},
    )
    run = build_run(scenario, 2, "user_ctrl:Glide")
    cl.fly(run)
    seen = run.controller.seen
    deck = np.array([o.deck_observation_m for o in seen])
    wind = np.array([(o.wind_x_mps, o.wind_h_mps) for o in seen])
    assert len(seen) > 200
    assert abs(deck.std() / 0.1 - 1.0) < 0.2 and abs(deck.mean()) < 0.03
    for axis in (0, 1):
        assert abs(wind[:, axis].std() / 0.3 - 1.0) < 0.2, axis
    assert abs(np.corrcoef(wind[:, 0], wind[:, 1])[0, 1]) < 0.2  # independent draws


def test_the_measured_state_is_the_sensor_stream_in_its_documented_order(user_dir, short):
    """Without a preroll the sensors stream's first numbers are: the deck observation (1),
    the state (6), the wind (2) of step 0, then the same for step 1."""
    from carrier_landing.environment.streams import spawn_streams

    scenario = with_overrides(short, {"predictor.preroll_s": 0.0})
    run = build_run(scenario, 9, "user_ctrl:Glide")
    d = cl.fly(run).data
    z = spawn_streams(9).sensors.standard_normal(18)
    std = np.asarray(scenario.sensors.state_noise_std)
    true = d[list(STATE_NAMES)].to_numpy()
    for k in (0, 1):
        expected = true[k] + std * z[9 * k + 1 : 9 * k + 7]
        np.testing.assert_allclose(run.controller.seen[k].state, expected, rtol=0, atol=1e-12)


def test_a_controller_returning_three_controls_or_words_ends_in_error(user_dir, short):
    s = cl.simulate(short, seed=1, controller="user_ctrl:ThreeControls").summary
    assert s["status"] == "error" and "step must return 2 controls" in s["error"]
    s = cl.simulate(short, seed=1, controller="user_ctrl:WordyInfo").summary
    assert s["status"] == "error" and "info['calls'] must be a number; got 'many'" in s["error"]


def test_the_controller_reports_its_own_hard_violation(user_dir, short):
    s = cl.simulate(short, seed=1, controller="user_ctrl:OwnViolation").summary
    assert s["hard_constraint_violation"] == pytest.approx(0.7)  # a NaN step does not hide it


def test_a_nan_throttle_alone_is_held_and_counted(short):
    from carrier_landing.control.hold import HoldTrim

    class NanThrottle(HoldTrim):
        def step(self, observation):
            control, info = super().step(observation)
            control[1] = np.nan
            return control, info

    t = cl.simulate(short, seed=1, controller=NanThrottle)
    assert t.summary["invalid_controls"] == t.summary["num_steps"] - 1
    assert t.data["delta_t"].nunique() == 1


def test_store_file_names_keep_any_controller_name(tmp_path):
    from carrier_landing.campaign.store import RunStore

    store = RunStore(tmp_path / "c")
    names = ["my_mod:Ctl_", "pkg__x:Ctl", "a.b:C__D", "capf-improved"]
    for i, name in enumerate(names):
        store.write(
            {"scenario": "paper", "controller": name, "wind": "light", "run": i,
             "status": "landed"}
        )  # fmt: skip
    assert store.done() == {("paper", n, "light", i) for i, n in enumerate(names)}
    assert not store.discarded
    assert sorted(store.read_all()["controller"]) == sorted(names)


def test_info_given_as_pairs_with_a_word_is_refused_by_name():
    """The loop's conversion of ``info`` reads it once (a one-shot iterable of pairs is
    not used up before the error names the bad value)."""
    from carrier_landing.simulation.loop import _info_floats

    assert _info_floats(iter([("calls", 2), ("ess", np.float32(3.5))])) == {
        "calls": 2.0,
        "ess": 3.5,
    }
    with pytest.raises(TypeError, match=r"info\['calls'\] must be a number; got 'many'"):
        _info_floats(iter([("ess", 1.0), ("calls", "many")]))


def test_info_of_floats_is_taken_as_it_is_and_other_numbers_become_floats():
    """The loop's fast path: a dict of floats (what the built-in controllers return) is
    taken as it is; ints, NumPy scalars and booleans become floats in a new dict."""
    from carrier_landing.simulation.loop import _info_floats

    floats = {"a": 1.5, "b": -0.0}
    assert _info_floats(floats) is floats
    mixed = {"a": 1, "b": np.float64(2.5), "c": True, "d": np.float32(0.25)}
    out = _info_floats(mixed)
    assert out == {"a": 1.0, "b": 2.5, "c": 1.0, "d": 0.25} and out is not mixed
    assert all(type(value) is float for value in out.values())


class _SometimesSilent:
    """Holds trim; leaves its one info key out at step 3."""

    horizon = 2
    info_names = ("calls",)

    def __init__(self, setup):
        self.trim = np.array([setup.trim.delta_e, setup.trim.delta_t])
        self.calls = 0

    def reset(self, initial_control):
        self.calls = 0

    def step(self, observation):
        self.calls += 1
        return self.trim.copy(), ({} if self.calls == 3 else {"calls": float(self.calls)})


def test_an_info_key_left_out_is_logged_as_nan(short):
    """A key the controller leaves out at a step, and every info column of the last row
    (the step the run ended at, where no controller was asked), are NaN in the log."""
    data = cl.simulate(short, seed=2, controller=_SometimesSilent).data
    calls = data["calls"].to_numpy()
    np.testing.assert_array_equal(calls[:5], [1.0, 2.0, np.nan, 4.0, 5.0])
    last = data[["calls", "measured_h_m", "measured_u_mps"]].iloc[-1]
    assert last.isna().all() and len(data) > 10


def test_copy_observation_copies_any_array_like_and_keeps_copytos_casting_rule():
    """Float arrays are assigned, anything else goes through np.copyto: lists and integer
    arrays are copied as values, a complex state is refused as copyto refuses it."""
    from carrier_landing.control.interface import copy_observation

    state, last, deck = np.zeros(6), np.zeros(2), np.zeros(3)
    obs = Observation(0, 0.0, [1, 2, 3, 4, 5, 6], np.arange(3.0), 0.0, 0.0, 0.0,
                      np.array([7, 8]))  # fmt: skip
    copy_observation(obs, state, last, deck, 2)
    np.testing.assert_array_equal(state, np.arange(1.0, 7.0))
    np.testing.assert_array_equal(last, [7.0, 8.0])
    np.testing.assert_array_equal(deck, [0.0, 1.0, 2.0])
    with pytest.raises(TypeError, match="same_kind"):  # a float into an int target
        copy_observation(obs._replace(state=np.full(6, 0.7)), np.zeros(6, dtype=np.int64),
                         last, deck, 2)  # fmt: skip
    complex_state = obs._replace(state=np.full(6, 1.0 + 2.0j))
    with pytest.raises(TypeError, match="same_kind"):
        copy_observation(complex_state, state, last, deck, 2)
    with pytest.raises(ValueError, match="horizon \\+ 1 = 3"):
        copy_observation(obs._replace(deck_prediction_m=[0.0, 1.0]), state, last, deck, 2)


def test_the_step_log_takes_the_first_two_controls_of_whatever_it_is_given():
    from carrier_landing.simulation.log import _pair

    assert _pair(np.array([0.1, 0.7])) == [0.1, 0.7]
    assert _pair(np.array([0.1, 0.7, 9.0])) == [0.1, 0.7]  # as indexing [0], [1] took
    assert _pair([1, 2]) == [1.0, 2.0]
    assert _pair(np.array([1, 2], dtype=np.int32)) == [1.0, 2.0]
