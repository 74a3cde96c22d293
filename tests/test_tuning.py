"""Equal tuning effort (carrier_landing.campaign.tuning): the candidates are the default then
Sobol points inside the box, on the scale asked for; the objective counts a failed run at
its fixed cost; the search picks the lowest score; bad requests are named errors."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy.stats import qmc

from benchmark_scripts import load
from carrier_landing.campaign.tuning import (
    FAILURE_COST,
    SPACES,
    Parameter,
    candidates,
    run_cost,
    section_of,
    tune,
)
from carrier_landing.config import named_scenario, with_overrides
from carrier_landing.errors import ConfigError


def test_a_parameter_maps_the_unit_interval_on_its_scale():
    log = Parameter("n", 10, 1000, log=True, integer=True)
    assert [log.value(u) for u in (0.0, 0.5, 0.999999)] == [10, 100, 1000]
    linear = Parameter("x", 1.0, 3.0)
    assert linear.value(0.25) == pytest.approx(1.5)


@pytest.mark.parametrize("controller", sorted(SPACES))
def test_candidates_are_the_default_then_points_in_the_box(controller):
    trials = candidates(controller, 9, seed=3)
    assert len(trials) == 9
    section = getattr(named_scenario("paper").controller, section_of(controller))
    assert trials[0] == {p.name: getattr(section, p.name) for p in SPACES[controller]}
    for trial in trials:  # the default is inside its own box too
        for p in SPACES[controller]:
            assert p.low <= trial[p.name] <= p.high
    assert candidates(controller, 9, seed=3) == trials  # the seed fixes them
    assert candidates(controller, 9, seed=4)[1:] != trials[1:]


def test_the_points_are_the_scrambled_sobol_sequence():
    space = (Parameter("integral_frequency_radps", 0.0, 1.0), Parameter("preview_steps", 0, 1))
    trials = candidates("lqr", 5, seed=11, space=space)
    sobol = qmc.Sobol(2, scramble=True, seed=np.random.default_rng(11)).random(4)
    got = [[t["integral_frequency_radps"], t["preview_steps"]] for t in trials[1:]]
    np.testing.assert_allclose(np.array(got)[:, 0], sobol[:, 0])
    # a Sobol sequence's 4 first points put one in each quarter of each axis
    assert sorted(int(4 * v) for v in sobol[:, 0]) == [0, 1, 2, 3]


def test_bad_requests_are_named():
    with pytest.raises(ConfigError, match="no search space"):
        candidates("oracle", 4, 0)
    with pytest.raises(ConfigError, match="budget"):
        candidates("lqr", 0, 0)
    with pytest.raises(ConfigError, match="has no"):
        candidates("lqr", 4, 0, space=(Parameter("gain", 0, 1),))
    with pytest.raises(ConfigError, match="built-in"):
        candidates("my.module:Factory", 4, 0, space=(Parameter("gain", 0, 1),))


def test_a_run_that_does_not_trap_costs_the_failure_cost():
    assert run_cost({"outcome": "trap", "tracking_cost": 2.5}) == 2.5
    assert run_cost({"outcome": "wave_off", "tracking_cost": 2.5}) == FAILURE_COST
    assert run_cost({"outcome": "trap", "tracking_cost": None}) == FAILURE_COST
    assert run_cost({"outcome": "trap", "tracking_cost": math.nan}) == FAILURE_COST
    assert run_cost({"outcome": "trap", "tracking_cost": 1213.0}) == FAILURE_COST  # capped


def test_the_search_keeps_the_lowest_confirmed_score():
    """Four candidates on 2 runs; the 3 best flown again on 2 fresh runs; the pick is the
    lowest mean over the 4, and the scores are the means of the runs' costs."""
    short = with_overrides(named_scenario("paper"), {"initial_x_m": -250.0})
    result = tune(short, "lqr", budget=4, runs=2, wind="light", seed=5, log=lambda _: None)
    h = result.history
    assert len(h) == 4 and np.all(np.isfinite(h["score"]))
    finalists = h["confirmed_score"].notna()
    assert set(h.index[finalists]) == set(h["score"].nsmallest(3).index) | {0}
    assert (h.loc[finalists, "runs_flown"] == 4).all() and (
        h.loc[~finalists, "runs_flown"] == 2
    ).all()
    assert result.best_score == h["confirmed_score"].min()
    best_row = h.loc[h["confirmed_score"].idxmin()]
    assert result.best == {k: best_row[k] for k in result.best}
    assert (h["step_time_p95_ms"] > 0).all()


def test_the_scores_are_the_means_of_the_runs_flown_with_fresh_seeds_for_the_confirmation(
    monkeypatch,
):
    """The search against a stand-in for the flights whose every cost is known: a run's
    cost is the candidate's integral frequency plus a term of the seed and the candidate
    (so that the confirmation can reorder the finalists); a candidate with a frequency in
    (0.6, 0.8] waves off on odd seeds, one above 0.8 is over the real-time budget. Every
    score, the pick, the traps and the seeds are then known by hand; on tuning seed 1 the
    default is a finalist and the confirmation changes which finalist wins."""
    from types import SimpleNamespace

    from carrier_landing.campaign import tuning
    from carrier_landing.campaign.runner import run_seed

    flown = []

    def term(f, s):
        return ((s + round(f * 1e6)) % 997) / 300.0

    def fake_simulate(scenario, seed, controller):
        f = scenario.controller.lqr.integral_frequency_radps
        flown.append((seed, scenario.environment.wind.scale))
        summary = {
            "outcome": "wave_off" if 0.6 < f <= 0.8 and seed % 2 else "trap",
            "tracking_cost": f + term(f, seed),
            "step_time_ms": {"p95": 25.0 if f > 0.8 else 1.0},
        }
        return SimpleNamespace(summary=summary)

    monkeypatch.setattr(tuning, "simulate", fake_simulate)
    monkeypatch.setattr(tuning, "warm_up", lambda run: None)
    space = (Parameter("integral_frequency_radps", 0.05, 1.0),
             Parameter("preview_steps", 8, 50, integer=True))  # fmt: skip
    runs, seed, budget = 3, 1, 7
    result = tune(named_scenario("paper"), "lqr", budget, runs, "light", seed,
                  log=lambda _: None, space=space)  # fmt: skip
    trials = candidates("lqr", budget, seed, space)

    def cost(trial, r):
        f, s = trial["integral_frequency_radps"], run_seed(seed, "light", r)
        return FAILURE_COST if 0.6 < f <= 0.8 and s % 2 else f + term(f, s)

    def score(trial, run_indices):
        if trial["integral_frequency_radps"] > 0.8:
            return FAILURE_COST
        return np.mean([cost(trial, r) for r in run_indices])

    search = [score(t, range(runs)) for t in trials]
    finalists = [int(i) for i in np.argsort(search, kind="stable")[:3]]
    confirmed = {i: score(trials[i], range(2 * runs)) for i in finalists}
    best = min(confirmed, key=confirmed.get)
    assert 0 in finalists and best != finalists[0]  # the test's own power
    h = result.history
    np.testing.assert_allclose(h["score"], search, rtol=1e-12)
    for i in range(budget):
        if i in confirmed:
            assert h["confirmed_score"][i] == pytest.approx(confirmed[i], rel=1e-12)
        else:
            assert math.isnan(h["confirmed_score"][i])
    assert result.best == trials[best] and result.best_score == pytest.approx(confirmed[best])
    assert result.default_score == pytest.approx(confirmed[0], rel=1e-12)
    flights = [range(2 * runs) if i in confirmed else range(runs) for i in range(budget)]
    traps = [sum(cost(trials[i], r) < FAILURE_COST for r in flights[i]) for i in range(budget)]
    assert list(h["traps"]) == traps and min(traps) < runs  # wave-offs were counted
    assert max(search) == FAILURE_COST  # and a candidate was over the budget
    # Every run in the wind asked for, the confirmation on seeds the search did not fly.
    assert {wind for _, wind in flown} == {"light"}
    search_seeds = {run_seed(seed, "light", r) for r in range(runs)}
    assert len({s for s, _ in flown} - search_seeds) == runs
    assert len(flown) == budget * runs + 3 * runs
    for i in range(budget):  # every run's cost is kept, nan where it was not flown
        kept = [h[f"cost_run_{r}"][i] for r in range(2 * runs)]
        flown_runs = range(2 * runs) if i in confirmed else range(runs)
        assert [k for k in kept if not math.isnan(k)] == pytest.approx(
            [cost(trials[i], r) for r in flown_runs]
        )


def test_the_default_is_always_confirmed_beside_the_pick(monkeypatch):
    """Every candidate but the default is cheaper: the default is last in the search and
    still flown again on the fresh runs, so that its score and the pick's are over the
    same landings."""
    from types import SimpleNamespace

    from carrier_landing.campaign import tuning

    def fake_simulate(scenario, seed, controller):
        f = scenario.controller.lqr.integral_frequency_radps
        summary = {"outcome": "trap", "tracking_cost": f, "step_time_ms": {"p95": 1.0}}
        return SimpleNamespace(summary=summary)

    monkeypatch.setattr(tuning, "simulate", fake_simulate)
    monkeypatch.setattr(tuning, "warm_up", lambda run: None)
    space = (Parameter("integral_frequency_radps", 0.05, 0.15),)  # all below the default's 0.2
    result = tune(named_scenario("paper"), "lqr", 6, 2, "light", 3, log=lambda _: None,
                  space=space)  # fmt: skip
    h = result.history
    assert h["score"].idxmax() == 0 and h["runs_flown"][0] == 4
    assert result.default_score == pytest.approx(0.2) == h["confirmed_score"][0]
    assert h["confirmed_score"].notna().sum() == 4  # the 3 best and the default


def test_a_candidate_whose_design_is_rejected_fails_without_a_flight(monkeypatch):
    """The best candidate by cost cannot be built (its design is rejected): it scores the
    failure cost, is never flown and says why; a default that cannot be built is an
    error."""
    from types import SimpleNamespace

    from carrier_landing.campaign import tuning
    from carrier_landing.errors import ControllerError

    space = (Parameter("integral_frequency_radps", 0.05, 1.0),)
    trials = candidates("lqr", 5, 2, space)
    cheapest = min(range(1, 5), key=lambda i: trials[i]["integral_frequency_radps"])
    flown = []

    def fake_build(scenario, seed, controller):
        if (
            scenario.controller.lqr.integral_frequency_radps
            == trials[cheapest]["integral_frequency_radps"]
        ):
            raise ControllerError("design rejected: margins")
        return None

    def fake_simulate(scenario, seed, controller):
        f = scenario.controller.lqr.integral_frequency_radps
        flown.append(f)
        summary = {"outcome": "trap", "tracking_cost": f, "step_time_ms": {"p95": 1.0}}
        return SimpleNamespace(summary=summary)

    monkeypatch.setattr(tuning, "build_run", fake_build)
    monkeypatch.setattr(tuning, "simulate", fake_simulate)
    monkeypatch.setattr(tuning, "warm_up", lambda run: None)
    result = tune(named_scenario("paper"), "lqr", 5, 2, "light", 2, log=lambda _: None,
                  space=space)  # fmt: skip
    h = result.history
    assert h["score"][cheapest] == FAILURE_COST and "margins" in h["rejected"][cheapest]
    assert h["runs_flown"][cheapest] == 0
    assert trials[cheapest]["integral_frequency_radps"] not in flown
    others = [t["integral_frequency_radps"] for i, t in enumerate(trials) if i != cheapest]
    assert result.best["integral_frequency_radps"] == min(others)
    monkeypatch.setattr(tuning, "build_run", lambda *a: (_ for _ in ()).throw(
        ControllerError("rejected")))  # fmt: skip
    with pytest.raises(ControllerError, match="rejected"):
        tune(named_scenario("paper"), "lqr", 5, 2, "light", 2, log=lambda _: None, space=space)


def test_the_script_writes_each_search_and_a_tuned_scenario_file(tmp_path, capsys):
    """benchmarks/tune_controllers.py at its smallest, into a folder that does not exist
    yet: the search's CSV and a scenario file the comparison reads back; the comparison's
    own seed is refused as a tuning seed."""
    from carrier_landing.config import load_scenario

    module = load("tune_controllers")
    out = tmp_path / "new" / "tuning"
    argv = ["--controllers", "lqr", "--budget", "2", "--runs", "1", "--wind", "light",
            "--workers", "0", "--out", str(out)]  # fmt: skip
    assert module.main(argv) == 0
    assert (out / "lqr.csv").is_file()
    tuned = load_scenario(out / "tuned.toml", "realistic")
    search = pd.read_csv(out / "lqr.csv")
    best = search.loc[search["confirmed_score"].idxmin()]
    assert tuned.controller.lqr.integral_frequency_radps == pytest.approx(
        best["integral_frequency_radps"], rel=1e-12
    )
    assert tuned.controller.lqr.preview_steps == best["preview_steps"]
    text = (out / "tuned.toml").read_text()
    assert "integral_frequency_radps = " in text  # written, not the default
    capsys.readouterr()
    assert module.main(argv) == 0  # again: the search is read back, nothing flown
    assert "lqr: searched before" in capsys.readouterr().out
    summary = (out / "tuning.md").read_text().splitlines()
    assert summary[2].startswith("| lqr | integral_frequency_radps 0.2, preview_steps 50 |")
    assert (out / "tuned.toml").read_text() == text
    assert module.main([*argv[:-2], "--seed", "2024", "--out", str(tmp_path / "x")]) == 2
    assert "comparison's" in capsys.readouterr().err


def _tuned_vs_default():
    return load("tuned_vs_default")


def test_the_tuned_design_is_paired_with_its_default_on_the_same_runs():
    """A tuned design better by a noisy 0.5 of cost and 10 mm of RMSE on 30 runs, waving
    off none of the 4 its default waved off: the paired differences are those of the runs
    both landed, the McNemar counts the discordant runs, and folders of other seeds are
    refused."""
    from scipy.stats import ttest_rel

    module = _tuned_vs_default()
    rng = np.random.default_rng(4)
    rows = []
    for run in range(30):
        base, cost = 0.15 + 0.02 * rng.standard_normal(), 8.0 + rng.standard_normal()
        for design, shift in (("default", 0.0), ("tuned", 1.0)):
            rows.append({"scenario": "realistic", "controller": "mppi", "wind": "severe",
                         "run": run, "seed": 1000 + run,
                         "status": "wave_off" if design == "default" and run < 4 else "landed",
                         "outcome": "wave_off" if design == "default" and run < 4 else "trap",
                         "rmse_m": base - 0.01 * shift + 0.003 * rng.standard_normal(),
                         "landing_error_m": base, "design": design,
                         "tracking_cost": cost - 0.5 * shift
                         + 0.2 * rng.standard_normal()})  # fmt: skip
    frame = pd.DataFrame(rows)
    default, tuned = (frame[frame.design == d].drop(columns="design") for d in ("default", "tuned"))
    row = module.paired_table(default, tuned).iloc[0]
    both = range(4, 30)
    d = (
        tuned.set_index("run").loc[both, "tracking_cost"]
        - default.set_index("run").loc[both, "tracking_cost"]
    )
    assert row["pairs"] == 26 and row["tracking_cost_diff"] == pytest.approx(d.mean())
    assert row["tracking_cost_diff_p"] == pytest.approx(
        ttest_rel(tuned.set_index("run").loc[both, "tracking_cost"],
                  default.set_index("run").loc[both, "tracking_cost"]).pvalue, rel=1e-9
    )  # fmt: skip
    assert (row["succeeded_only_controller"], row["succeeded_only_reference"]) == (4, 0)
    text = module.markdown(module.paired_table(default, tuned))
    assert "| mppi | severe | 26 | 87 / 100 % | 4 / 0 (p 0.12) |" in text
    with pytest.raises(ConfigError, match="not of one seed"):
        module.paired_table(default, tuned.assign(seed=tuned["seed"] + 1))
