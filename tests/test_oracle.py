"""The ``oracle`` bound: it sees exactly the disturbances the plant then meets, seeing them
changes nothing of the run, the per-stage wind of its NMPC is the held-wind problem when
the wind is constant, and with the true future it lands no worse than ``nmpc-ipopt``.

Known answers: the deck heave, wind and true state the loop *logged* at steps
``k .. k+H`` of the same run (the plant's record, not the preview's code); the deck term's
weights recomputed here from the schedule's formula and the logged ground speed and path
angle; a BFGS minimiser of the single-shooting cost for the NLP.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy.optimize import minimize

from carrier_landing.aircraft.integrate import rk4_tuple
from carrier_landing.aircraft.state import STATE_NAMES
from carrier_landing.config import named_scenario, with_overrides
from carrier_landing.config.models import OracleConfig
from carrier_landing.control.gradient.nmpc import GradientNMPC
from carrier_landing.control.gradient.oracle import OracleNMPC
from carrier_landing.control.interface import ControllerSetup
from carrier_landing.control.problem import stage_cost_and_margins
from carrier_landing.control.registry import is_non_causal
from carrier_landing.errors import ConfigError, ControllerError
from carrier_landing.simulation.loop import fly, simulate
from carrier_landing.simulation.setup import build_run
from carrier_landing.simulation.truth_preview import TruthPreview

H = 8
# The realistic scenario (sea deck, air wake of the spec, air-data wind, ACLS deck
# compensation) made short: compensation engages 4 s before the ship, within the run.
SHORT = {
    "environment.wind.scale": "severe",
    "initial_x_m": -140.0,
    "guidance.engage_time_s": 4.0,
    "guidance.blend_time_s": 2.0,
}
QUIET = {
    "sensors.state_noise_std": (0.0,) * 6,
    "sensors.deck_noise_std_m": 0.0,
    "sensors.wind_noise_std_mps": 0.0,
}


def _scenario(name: str, **extra):
    return with_overrides(named_scenario(name), {**SHORT, **extra})


def _peeker(path_of=None, queries=None, non_causal=True):
    """A causal hold-trim controller that, when ``path_of`` is given, queries the truth
    preview each step along ``path_of(k)`` and keeps the answers in ``queries``."""

    class Peeker:
        horizon = H
        info_names = ()

        def __init__(self, setup: ControllerSetup):
            self.truth = setup.truth
            self.u = np.array([setup.trim.delta_e, setup.trim.delta_t])

        def reset(self, initial_control):
            pass

        def step(self, observation):
            if path_of is not None:
                queries[observation.step] = self.truth.preview(path_of(observation.step))
            return self.u.copy(), {}

    Peeker.non_causal = non_causal
    return Peeker


def _states(data: pd.DataFrame) -> np.ndarray:
    return data[list(STATE_NAMES)].to_numpy()


def _wind(data: pd.DataFrame) -> np.ndarray:
    return data[["wind_x_mps", "wind_h_mps"]].to_numpy()


@pytest.mark.parametrize("name", ["paper", "realistic"])
def test_the_preview_on_the_flown_path_is_what_the_plant_meets(name):
    """Asked along the states the plant then flies (logged by a first run of the same
    seed), the preview at step k gives exactly the logged deck heave and wind of steps
    k .. k+H; the true state is the logged one."""
    scenario = _scenario(name, initial_x_m=-140.0 if name == "realistic" else -600.0)
    first = fly(build_run(scenario, 3, _peeker()))
    states = _states(first.data)
    queries = {}
    flown = fly(build_run(scenario, 3, _peeker(lambda k: states[k + 1 : k + 1 + H], queries)))
    pd.testing.assert_frame_equal(flown.data, first.data)  # the queries changed nothing
    n = len(first.data)
    checked = [k for k in queries if k + H < n]
    assert len(checked) > 250
    deck, wind = first.data["deck_heave_m"].to_numpy(), _wind(first.data)
    for k in checked:
        p = queries[k]
        assert p.step == k
        np.testing.assert_array_equal(p.state, states[k])
        np.testing.assert_array_equal(p.deck_m, deck[k : k + H + 1])
        np.testing.assert_array_equal(p.wind, wind[k : k + H + 1])


def _weights(row, scenario, steps: int, dt: float) -> np.ndarray:
    """The ACLS compensation weights written out from the schedule's definition
    (guidance/deck_compensation.py's docstring), with x_dot from the logged ground speed
    and flight-path angle."""
    g = scenario.guidance
    if g.deck_compensation == "always":
        return np.ones(steps + 1)
    x_dot = row["ground_speed_mps"] * math.cos(row["gamma_rad"])
    t_go = (0.0 - row["x_m"]) / x_dot - np.arange(steps + 1) * dt
    s = np.clip((g.engage_time_s - t_go) / g.blend_time_s, 0.0, 1.0)
    return s * s * (3.0 - 2.0 * s)


@pytest.fixture(scope="module")
def oracle_flight():
    """A short realistic oracle run (sensor noise on) with every preview it was given, by
    step; ``calls`` holds, by step, what the oracle handed its NMPC: the observation's
    (measured) state, the wind it rolled the warm-start path out in, and the arguments of
    each solve."""
    scenario = _scenario("realistic")
    run = build_run(scenario, 2, "oracle")
    given = {}
    preview = run.truth_preview.preview
    calls = {}
    oracle, nmpc = run.controller, run.controller._nmpc
    step, warm_start_path, solve = oracle.step, nmpc.warm_start_path, nmpc.solve

    def recorded(path):
        given[run.truth_preview.step] = result = preview(path)
        return result

    def recorded_step(observation):
        calls[observation.step] = {"measured": np.array(observation.state), "solves": []}
        return step(observation)

    def recorded_warm_start(state, last_control, wind):
        calls[run.truth_preview.step]["path_wind"] = np.array(wind, dtype=float)
        return warm_start_path(state, last_control, wind)

    def recorded_solve(state, last_control, deck_m, wind, shift=True):
        arguments = [np.array(a, dtype=float) for a in (state, deck_m, wind)]
        calls[run.truth_preview.step]["solves"].append(arguments)
        return solve(state, last_control, deck_m, wind, shift=shift)

    run.truth_preview.preview = recorded  # the controller holds the same object
    oracle.step, nmpc.warm_start_path, nmpc.solve = (
        recorded_step,
        recorded_warm_start,
        recorded_solve,
    )
    return scenario, run, fly(run), given, calls


def test_the_oracle_is_given_the_deck_and_wind_the_plant_then_meets(oracle_flight):
    """Deck and deck term: exact. Wind: exact now; over the horizon close to what the plant
    met, the preview having been taken along the oracle's own predicted path (the
    path-dependence of the wind; docs/oracle.md). Measured on this run, the largest error
    over the horizon is 1.7 mm/s at the median step, 14 mm/s at the 95th percentile and
    0.17 m/s at worst (5 m before the landing point); the wind now held over the horizon
    misses by 2.85 m/s at the median, and the preview's mean error is 0.14 % of that."""
    scenario, run, flown, given, _ = oracle_flight
    data = flown.data
    assert flown.summary["status"] == "landed"
    assert run.truth_preview is run.controller._truth
    deck, wind, states = data["deck_heave_m"].to_numpy(), _wind(data), _states(data)
    h = run.controller.horizon
    checked = [k for k in given if k + h < len(data)]
    assert len(checked) > 200 and h == OracleConfig().horizon
    errors, held, engaged = [], [], 0
    for k in checked:
        p = given[k]
        np.testing.assert_array_equal(p.state, states[k])
        np.testing.assert_array_equal(p.deck_m, deck[k : k + h + 1])
        weights = _weights(data.iloc[k], scenario, h, run.dt_s)
        engaged += bool(np.any((weights > 0.0) & (weights < 1.0)))
        np.testing.assert_allclose(p.deck_term_m, weights * deck[k : k + h + 1], atol=1e-12)
        np.testing.assert_array_equal(p.wind[0], wind[k])
        errors.append(np.max(np.abs(p.wind[1:] - wind[k + 1 : k + h + 1])))
        held.append(np.max(np.abs(p.wind[0] - wind[k + 1 : k + h + 1])))
    assert engaged > 50  # the blend of the ACLS schedule was exercised
    assert np.median(errors) < 5e-3 and np.percentile(errors, 95) < 0.05
    assert max(errors) < 0.5 and np.mean(errors) < 0.01 * np.mean(held)


def test_the_oracle_hands_its_nmpc_the_true_state_deck_term_and_wind(oracle_flight):
    """What ``OracleNMPC.step`` passes to the solver, checked against the run's log (the
    plant's record): the state is the logged true state, not the noisy measured one; the
    deck is the logged deck heave of steps k .. k+H weighted by the compensation schedule
    (recomputed here), not the raw heave nor shifted by a step; the wind is the preview's
    per-stage wind, close to the logged wind of steps k .. k+H and varying over the horizon,
    not the wind now held. The warm-start path is rolled out in the previous step's wind
    (passed to the solver) shifted by one step, its last value held and row 0 the true wind
    now; at the first step the true wind now held."""
    scenario, run, flown, given, calls = oracle_flight
    data = flown.data
    deck, wind, states = data["deck_heave_m"].to_numpy(), _wind(data), _states(data)
    h = run.controller.horizon
    checked = [k for k in calls if k + h < len(data)]
    assert len(checked) > 200 and checked[0] == 0
    noisy = raw_differs = 0
    errors, held, spread = [], [], []
    for k in checked:
        call = calls[k]
        assert len(call["solves"]) == 1  # preview_passes = 1
        state, deck_arg, wind_arg = call["solves"][0]
        np.testing.assert_array_equal(state, states[k])
        noisy += bool(np.any(call["measured"] != states[k]))
        weights = _weights(data.iloc[k], scenario, h, run.dt_s)
        np.testing.assert_allclose(deck_arg, weights * deck[k : k + h + 1], atol=1e-12)
        raw_differs += bool(np.max(np.abs(deck_arg - deck[k : k + h + 1])) > 1e-3)
        np.testing.assert_array_equal(wind_arg, given[k].wind)
        np.testing.assert_array_equal(wind_arg[0], wind[k])
        errors.append(np.max(np.abs(wind_arg[1:] - wind[k + 1 : k + h + 1])))
        held.append(np.max(np.abs(wind[k] - wind[k + 1 : k + h + 1])))
        spread.append(np.max(np.ptp(wind_arg, axis=0)))
        path_wind = call["path_wind"]
        assert path_wind.shape == (h + 1, 2)
        if k == 0:
            np.testing.assert_array_equal(path_wind, np.tile(wind[0], (h + 1, 1)))
        else:
            previous = calls[k - 1]["solves"][-1][2]
            np.testing.assert_array_equal(path_wind[0], wind[k])
            np.testing.assert_array_equal(path_wind[1:-1], previous[2:])
            np.testing.assert_array_equal(path_wind[-1], previous[-1])
    assert noisy == len(checked)  # the sensors are noisy at every step
    assert raw_differs > 100  # the deck term is not the raw heave
    # the wind varies over the horizon (held, it would miss by far more)
    assert np.median(spread) > 0.5 and np.median(errors) < 0.01 * np.median(held)


def test_querying_the_preview_changes_nothing_of_the_run():
    """A causal controller flies the same run, plant and environment columns alike, whether
    it is given no truth, the truth unqueried, or the truth queried along random paths; the
    environment left after the run is in the same state."""
    scenario = _scenario("realistic")
    rng = np.random.default_rng(0)
    center = np.array([-100.0, 6.0, 28.0, 1.0, 0.0, 0.0])

    def random_path(k):
        return center + rng.normal(size=(H, 6)) * [50.0, 5.0, 3.0, 1.0, 0.1, 0.1]

    runs = [
        build_run(scenario, 5, _peeker(non_causal=False)),
        build_run(scenario, 5, _peeker()),
        build_run(scenario, 5, _peeker(random_path, {})),
    ]
    assert runs[0].truth_preview is None and runs[1].truth_preview is not None
    flown = [fly(run) for run in runs]
    assert len(flown[0].data) > 300
    for other in flown[1:]:
        pd.testing.assert_frame_equal(other.data, flown[0].data)
    after = [run.environment.sample_path(np.linspace(-50.0, 0.0, 50), 3.0, 28.0) for run in runs]
    for other in after[1:]:
        np.testing.assert_array_equal(other, after[0])


def _stage_wind_cost(x0, controls, u_prev, wind, aircraft, problem):
    """Single-shooting cost with the wind of each step: the period t -> t+1 integrates in
    ``wind[t]``, the stage cost at the state reached uses ``wind[t + 1]``."""
    s, prev, total = tuple(x0), tuple(u_prev), 0.0
    for t in range(controls.shape[0]):
        u = (controls[t, 0], controls[t, 1])
        s = rk4_tuple(s, u, wind[t, 0], wind[t, 1], aircraft, problem.dt, 1)
        total += stage_cost_and_margins(s, u, prev, 0.0, wind[t + 1, 0], wind[t + 1, 1], problem)[0]
        prev = u
    return total


WIND_NOW = (-11.0, 0.3)


def _nmpc_and_start():
    run = build_run(named_scenario("paper"), 1, "nmpc-ipopt")
    config = OracleConfig(horizon=H, control_horizon=1)
    nmpc = GradientNMPC(run.problem, run.controller.aircraft, config, "ipopt")
    x0 = run.trim.state(-1000.0, 1000.0 * math.tan(math.radians(3.5)) + 0.5)
    x0[2] += WIND_NOW[0] * math.cos(x0[4])  # trimmed relative to the air mass
    x0[3] += WIND_NOW[0] * math.sin(x0[4])
    return nmpc, x0, run.trim.control(), run


@pytest.mark.parametrize("varying", [False, True])
def test_the_per_stage_wind_nlp_is_the_single_shooting_optimum(varying):
    """A constant wind gives the held-wind optimum (the causal controllers' problem); a
    wind varying over the horizon gives the optimum of the per-stage cost, which differs."""
    nmpc, x0, u_prev, run = _nmpc_and_start()
    held = np.tile(WIND_NOW, (H + 1, 1))
    ramp = held + np.outer(np.linspace(0.0, 1.0, H + 1), [0.5, -0.5])
    wind = ramp if varying else held

    def cost(flat, w):
        seq = np.repeat(flat.reshape(1, 2), H, axis=0)
        return _stage_wind_cost(x0, seq, u_prev, w, run.controller.aircraft, run.problem)

    best = minimize(cost, u_prev, args=(wind,), method="BFGS", options={"gtol": 1e-9}).x
    u, info = nmpc.solve(x0, u_prev, np.zeros(H + 1), wind)
    assert info["fallback"] == 0.0 and info["max_state_margin"] < -1e-3
    np.testing.assert_allclose(u, best, atol=1e-5)
    assert info["expected_cost"] == pytest.approx(cost(best, wind), rel=1e-6)
    if varying:
        held_best = minimize(cost, u_prev, args=(held,), method="BFGS").x
        assert np.max(np.abs(held_best - best)) > 1e-3


def test_with_the_true_future_the_oracle_lands_no_worse_than_nmpc_ipopt():
    """Paper scenario, severe wind, no sensor noise, short approach, two seeds: the
    oracle's landing error and RMSE on each seed are at most nmpc-ipopt's (measured: landing
    error 0.017 / 0.019 m against 0.058 / 0.148 m, RMSE 0.056 / 0.307 m against 0.159 /
    0.345 m)."""
    scenario = with_overrides(
        named_scenario("paper"),
        {"environment.wind.scale": "severe", "initial_x_m": -300.0, **QUIET},
    )
    for seed in (1, 2):
        oracle = simulate(scenario, seed, "oracle").summary
        causal = simulate(scenario, seed, "nmpc-ipopt").summary
        assert oracle["status"] == causal["status"] == "landed"
        assert oracle["landing_error_m"] <= causal["landing_error_m"], seed
        assert oracle["rmse_m"] <= causal["rmse_m"], seed


def test_the_oracle_is_non_causal_and_only_it_is_given_the_truth():
    assert is_non_causal("oracle") and OracleNMPC.non_causal is True
    assert not any(is_non_causal(n) for n in ("nmpc-ipopt", "nmpc-rti", "capf", "hold-trim"))
    scenario = _scenario("paper")
    assert build_run(scenario, 1, "nmpc-ipopt").truth_preview is None
    run = build_run(scenario, 1, "oracle")
    assert isinstance(run.truth_preview, TruthPreview)
    assert run.controller.horizon == OracleConfig().horizon == 16
    seen = {}

    def factory(setup):
        seen["truth"] = setup.truth
        return _peeker(non_causal=False)(setup)

    build_run(scenario, 1, factory)
    assert seen["truth"] is None


def test_the_oracle_refuses_a_setup_without_truth_and_a_stale_preview():
    run = build_run(_scenario("paper"), 1, "nmpc-ipopt")
    setup = ControllerSetup(
        "oracle",
        run.dt_s,
        run.problem,
        run.controller.aircraft,
        run.trim,
        run.limits,
        np.random.default_rng(0),
        OracleConfig(),
    )
    with pytest.raises(ControllerError, match="needs ControllerSetup.truth"):
        OracleNMPC(setup)
    truth = TruthPreview(run.environment, run.deck_compensation, run.dt_s)
    with pytest.raises(RuntimeError, match="no step yet"):
        truth.preview(np.zeros((H, 6)))
    flown = build_run(_scenario("paper"), 1, "oracle")
    fly(flown)  # the run is over: the environment is no longer at the recorded step
    flown.environment.step(0.0, 0.0, 30.0)
    with pytest.raises(RuntimeError, match="query it during the step"):
        flown.truth_preview.preview(np.zeros((H, 6)))


def test_bad_oracle_settings_name_the_field():
    with pytest.raises(ConfigError, match="controller.oracle.horizon"):
        with_overrides(named_scenario("paper"), {"controller.oracle.horizon": 0})
    with pytest.raises(ConfigError, match="controller.oracle.true_state"):
        with_overrides(named_scenario("paper"), {"controller.oracle.true_state": "maybe"})


def test_a_second_preview_pass_changes_the_landing_by_little():
    """Previewing again along the plan just solved (docs/oracle.md: the path-dependence of
    the wind) moves the touchdown height error by well under a centimetre."""
    base = _scenario("paper", initial_x_m=-100.0)
    one = simulate(base, 4, "oracle").summary
    two = simulate(with_overrides(base, {"controller.oracle.preview_passes": 2}), 4, "oracle")
    assert one["status"] == two.summary["status"] == "landed"
    assert abs(one["landing_error_m"] - two.summary["landing_error_m"]) < 5e-3
