"""Equal tuning effort (carrier_landing.campaign.tuning): the candidates are the default then
Sobol points inside the box, on the scale asked for; the objective counts a failed run at
its fixed cost; the search picks the lowest score; bad requests are named errors."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import qmc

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
    for trial in trials[1:]:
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


def test_the_search_keeps_the_lowest_confirmed_score():
    """Four candidates on 2 runs; the 3 best flown again on 2 fresh runs; the pick is the
    lowest mean over the 4, and the scores are the means of the runs' costs."""
    short = with_overrides(named_scenario("paper"), {"initial_x_m": -250.0})
    result = tune(short, "lqr", budget=4, runs=2, wind="light", seed=5, log=lambda _: None)
    h = result.history
    assert len(h) == 4 and np.all(np.isfinite(h["score"]))
    finalists = h["confirmed_score"].notna()
    assert finalists.sum() == 3
    assert set(h.index[finalists]) == set(h["score"].nsmallest(3).index)
    assert (h.loc[finalists, "runs_flown"] == 4).all() and (
        h.loc[~finalists, "runs_flown"] == 2
    ).all()
    assert result.best_score == h["confirmed_score"].min()
    best_row = h.loc[h["confirmed_score"].idxmin()]
    assert result.best == {k: best_row[k] for k in result.best}
    assert (h["step_time_p95_ms"] > 0).all()


def test_a_candidate_over_the_real_time_budget_scores_the_failure_cost():
    from carrier_landing.campaign.tuning import _scores

    costs = np.array([[1.0, 2.0], [0.5, 0.7]])
    p95 = np.array([[5.0, 6.0], [25.0, 30.0]])  # the second takes more than 20 ms a step
    np.testing.assert_allclose(_scores(costs, p95, 20.0), [1.5, FAILURE_COST])


def test_the_script_writes_each_search_and_a_tuned_scenario_file(tmp_path, capsys):
    """benchmarks/tune_controllers.py at its smallest, into a folder that does not exist
    yet: the search's CSV and a scenario file the comparison reads back; the comparison's
    own seed is refused as a tuning seed."""
    import importlib.util
    from pathlib import Path

    from carrier_landing.config import load_scenario

    script = Path(__file__).resolve().parents[1] / "benchmarks" / "tune_controllers.py"
    spec = importlib.util.spec_from_file_location("tune_controllers", script)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    out = tmp_path / "new" / "tuning"
    argv = ["--controllers", "lqr", "--budget", "2", "--runs", "1", "--wind", "light",
            "--workers", "0", "--out", str(out)]  # fmt: skip
    assert module.main(argv) == 0
    assert (out / "lqr.csv").is_file()
    tuned = load_scenario(out / "tuned.toml", "realistic")
    assert tuned.controller.lqr.integral_frequency_radps > 0
    capsys.readouterr()
    assert module.main([*argv[:-2], "--seed", "2024", "--out", str(tmp_path / "x")]) == 2
    assert "comparison's" in capsys.readouterr().err
