"""Equal tuning effort: one procedure, one budget and one objective for every controller
(``docs/comparison.md``, "Tuning").

**Procedure.** A random search over the controller's own settings (:data:`SPACES`), its
points a scrambled Sobol sequence (Owen-scrambled, :class:`scipy.stats.qmc.Sobol`; it covers
the box more evenly than independent draws, Bergstra & Bengio, JMLR 13, 2012, argue random
search is as good as a grid for few parameters that matter). The first candidate is the
controller's default, so the search can only keep or improve on it *on the tuning runs*.
Every candidate flies the same ``runs`` tuning landings, on seeds of their own
(:func:`~carrier_landing.campaign.runner.run_seed` of the tuning seed, never the
evaluation's: the settings chosen are then judged on runs nobody tuned to).

**Objective** (lower is better): the mean over the tuning runs of the run's
``tracking_cost`` (the shared problem's stage cost on the true flight: the height, speed
and flight-path errors and the control activity with the scenario's weights,
:func:`~carrier_landing.simulation.metrics.tracking_cost`), a run that does not trap
counting :data:`FAILURE_COST` (and a trapped run at most that). The cost function is the
problem's, not a controller's parameter, so it is not tuned.

A candidate whose controller cannot be built (its own design checks reject it: an ACLS
whose loops miss the required margins) scores :data:`FAILURE_COST` and is not flown.
A candidate whose step time (the mean over its runs of each run's 95th percentile) exceeds
the control period is outside the real-time budget and scores :data:`FAILURE_COST`.

**Budget.** ``budget`` candidates of ``runs`` landings each, the same for every controller,
then a **confirmation**: the :data:`CONFIRM` best, and the default always, are flown again
on ``runs`` fresh tuning landings (run indices ``runs .. 2 runs - 1`` of the tuning seed)
and the one with the lowest score over all ``2 runs`` is chosen, so that the pick is less
the luck of its first runs, and its score and the default's are over the same landings.
The pick's score is still biased low (it was selected on half of them): the comparison
judges it on its own seeds, which no candidate saw.
The same for every controller: the budget is counted in landings, not in compute (a
sampling controller's landing costs more than an LQR's), and a search space of five
settings is covered more thinly by 16 points than one of two (stated with the results).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from typing import NamedTuple

import numpy as np
import pandas as pd
from scipy.stats import qmc

from carrier_landing.campaign.runner import one_thread, run_seed
from carrier_landing.config import ScenarioConfig, with_overrides
from carrier_landing.control.registry import BUILTIN_CONTROLLERS
from carrier_landing.errors import ConfigError, ControllerError
from carrier_landing.simulation.loop import simulate, warm_up
from carrier_landing.simulation.setup import build_run

# A run that does not trap (a wave-off, a bolter, a crash): 5-15 times a trapped run's
# tracking cost in severe wind (7-18 in the comparison's tables), so that one failed run in
# six outweighs any accuracy gained in the others. A trap never costs more.
FAILURE_COST = 100.0
CONFIRM = 3  # candidates flown again on fresh tuning seeds


class Parameter(NamedTuple):
    """One setting of a controller's section searched over ``[low, high]`` (on a log scale
    where ``log``; rounded to an integer where ``integer``)."""

    name: str
    low: float
    high: float
    log: bool = False
    integer: bool = False

    def value(self, unit: float):
        """The setting at ``unit`` in ``[0, 1)`` of the range."""
        if self.log:
            x = math.exp(math.log(self.low) + unit * (math.log(self.high) - math.log(self.low)))
        else:
            x = self.low + unit * (self.high - self.low)
        return int(round(x)) if self.integer else float(x)


# What each controller's search may move: its own design's settings, never the shared
# problem's weights or limits (docs/comparison.md gives the reasons for each range).
def _capf(spread_low: float, spread_high: float) -> tuple[Parameter, ...]:
    """The CAPF's space: particles, horizon and moves, the move spreads, the target ESS."""
    return (
        Parameter("num_particles", 20, 200, log=True, integer=True),
        Parameter("horizon", 6, 25, integer=True),
        Parameter("control_horizon", 1, 4, integer=True),
        Parameter("sampling_std_delta_e_rad", spread_low, spread_high, log=True),
        Parameter("sampling_std_delta_t", spread_low, spread_high, log=True),
        Parameter("target_ess_fraction", 0.05, 0.5),
    )


SPACES: dict[str, tuple[Parameter, ...]] = {
    # Each range holds the controller's default (0.01 for the improved CAPF's spreads, the
    # traditional's 0.05).
    "capf-improved": _capf(0.003, 0.03),
    "capf": _capf(0.01, 0.1),
    "mppi": (
        Parameter("num_samples", 20, 200, log=True, integer=True),
        Parameter("horizon", 6, 25, integer=True),
        Parameter("sampling_std_delta_e_rad", 0.005, 0.05, log=True),
        Parameter("sampling_std_delta_t", 0.005, 0.05, log=True),
        Parameter("target_ess_fraction", 0.05, 0.5),
    ),
    "lqr": (
        Parameter("integral_frequency_radps", 0.05, 1.0, log=True),
        Parameter("preview_steps", 8, 50, integer=True),
    ),
    "acls-pid": (
        Parameter("flight_path_crossover_radps", 1.5, 6.0, log=True),
        Parameter("glide_slope_crossover_radps", 0.5, 1.5),
        Parameter("apc_crossover_radps", 0.2, 0.6),
    ),
    "nmpc-sqp": (
        Parameter("horizon", 8, 40, integer=True),
        Parameter("control_horizon", 1, 6, integer=True),
        Parameter("sqp_iterations", 1, 2, integer=True),
    ),
}


def section_of(controller: str) -> str:
    """The ``[controller.<section>]`` a built-in controller reads."""
    if controller not in BUILTIN_CONTROLLERS:
        raise ConfigError(f"tuning: controller must be a built-in; got {controller!r}")
    return BUILTIN_CONTROLLERS[controller][1]


def candidates(controller: str, budget: int, seed: int, space=None) -> list[dict]:
    """``budget`` settings to try: the default first, then the scrambled Sobol points
    (``seed`` scrambles them); each a dict ``name -> value``.

    Raises:
        ConfigError: for no space, a budget below 1, or a name the section does not have.
    """
    space = SPACES.get(controller) if space is None else tuple(space)
    if not space:
        raise ConfigError(f"tuning: no search space for {controller!r}; one of {sorted(SPACES)}")
    if budget < 1:
        raise ConfigError(f"tuning: budget must be >= 1; got {budget}")
    section = getattr(ScenarioConfig().controller, section_of(controller))
    unknown = [p.name for p in space if p.name not in type(section).model_fields]
    if unknown:
        raise ConfigError(f"tuning: [controller.{section_of(controller)}] has no {unknown}")
    default = {p.name: getattr(section, p.name) for p in space}
    out = [default]
    if budget > 1:
        sobol = qmc.Sobol(len(space), scramble=True, seed=np.random.default_rng(seed))
        points = sobol.random(2 ** math.ceil(math.log2(budget - 1)))[: budget - 1]
        out += [{p.name: p.value(u) for p, u in zip(space, row, strict=True)} for row in points]
    return out


def with_settings(scenario: ScenarioConfig, controller: str, settings: dict) -> ScenarioConfig:
    """``scenario`` with ``settings`` in the controller's section (validated: a horizon
    below its control horizon, say, is a ConfigError)."""
    section = section_of(controller)
    return with_overrides(scenario, {f"controller.{section}.{k}": v for k, v in settings.items()})


def run_cost(summary: dict) -> float:
    """A tuning run's contribution to the objective (module docstring)."""
    cost = summary.get("tracking_cost")
    if summary.get("outcome") != "trap" or cost is None or not math.isfinite(cost):
        return FAILURE_COST
    return min(float(cost), FAILURE_COST)  # a wild trap is no worse than a failure


def _fly(task) -> tuple[int, int, float, str, float]:
    data, controller, candidate, run, seed = task
    scenario = ScenarioConfig.model_validate(data)
    with one_thread():  # as a campaign flies it
        summary = simulate(scenario, seed, controller).summary
    p95 = (summary.get("step_time_ms") or {}).get("p95")
    return (candidate, run, run_cost(summary), str(summary.get("outcome")),
            float("nan") if p95 is None else float(p95))  # fmt: skip


def _flights(tasks: list, workers: int) -> list:
    if workers:
        with ProcessPoolExecutor(workers) as pool:
            return list(pool.map(_fly, tasks, chunksize=1))
    return [_fly(t) for t in tasks]


class TuningResult(NamedTuple):
    """The search: each candidate's settings and score, the default's and the best's."""

    controller: str
    history: pd.DataFrame  # per candidate: settings, scores, traps, step time, each run's cost
    best: dict
    best_score: float  # over the 2 runs landings of the confirmation
    default_score: float  # the default's, over the same 2 runs landings as the pick's


def tune(scenario: ScenarioConfig, controller: str, budget: int, runs: int, wind: str,
         seed: int, workers: int = 0, log: Callable[[str], None] = print,
         space=None) -> TuningResult:  # fmt: skip
    """Search the controller's settings (module docstring) on ``runs`` tuning landings in
    ``wind``, the seeds ``run_seed(seed, wind, i)``; ``workers`` processes (0: here)."""
    if runs < 1:
        raise ConfigError(f"tuning: runs must be >= 1; got {runs}")
    trials = candidates(controller, budget, seed, space)
    base = with_overrides(scenario, {"environment.wind.scale": wind})
    scenarios = [with_settings(base, controller, t) for t in trials]  # all validated first
    # The default must build (its error stops the search); its run compiles the kernels
    # once, here. Every other candidate is built once to see whether its checks reject it.
    warm_up(build_run(scenarios[0], 0, controller))
    rejected = ["", *_rejected(scenarios[1:], controller)]

    def tasks(candidates_, run_indices):
        return [(scenarios[i].model_dump(mode="json"), controller, i, r, run_seed(seed, wind, r))
                for i in candidates_ if not rejected[i] for r in run_indices]  # fmt: skip

    n = len(trials)
    costs = np.full((n, 2 * runs), np.nan)
    traps = np.zeros(n, dtype=int)
    p95 = np.full((n, 2 * runs), np.nan)

    def record(results):
        for i, r, cost, outcome, step in results:
            costs[i, r], p95[i, r] = cost, step
            traps[i] += outcome == "trap"

    record(_flights(tasks(range(n), range(runs)), workers))
    period_ms = 1000.0 * base.dt_s
    built = np.array([not r for r in rejected])
    search = np.full(n, FAILURE_COST)
    search[built] = _scores(costs[built, :runs], p95[built, :runs], period_ms)
    finalists = [int(i) for i in np.argsort(search, kind="stable")[:CONFIRM]]
    finalists += [] if 0 in finalists else [0]  # the default always: paired with the pick
    record(_flights(tasks(finalists, range(runs, 2 * runs)), workers))
    final = np.full(n, np.nan)
    flown = [i for i in finalists if built[i]]
    final[finalists] = FAILURE_COST  # a finalist not built (every candidate failing)
    final[flown] = _scores(costs[flown], p95[flown], period_ms)
    step_p95 = np.full(n, np.nan)
    step_p95[built] = np.nanmean(p95[built], axis=1)
    history = pd.DataFrame(trials).assign(
        score=search, confirmed_score=final, traps=traps, rejected=rejected,
        runs_flown=np.isfinite(costs).sum(axis=1), step_time_p95_ms=step_p95,
        **{f"cost_run_{r}": costs[:, r] for r in range(2 * runs)},
    )  # fmt: skip
    best = int(np.nanargmin(final))
    default = final[0]
    log(f"tuning {controller}: default {default:.4g}, best {final[best]:.4g} "
        f"(candidate {best} of {n})")  # fmt: skip
    return TuningResult(controller, history, trials[best], float(final[best]), float(default))


def _rejected(scenarios: list[ScenarioConfig], controller: str) -> list[str]:
    """Per candidate, why its controller could not be built ("" where it could): a design
    its own checks reject (an ACLS whose loops miss the required margins, say) is a
    candidate that failed, scored :data:`FAILURE_COST` without a flight."""
    out = []
    for scenario in scenarios:
        try:
            build_run(scenario, 0, controller)
            out.append("")
        except ControllerError as exc:
            out.append(str(exc))
    return out


def _scores(costs: np.ndarray, p95: np.ndarray, period_ms: float) -> np.ndarray:
    """Each candidate's mean cost over its runs; outside the real-time budget (the mean of
    its runs' 95th-percentile step times above the control period): FAILURE_COST."""
    scores = np.nanmean(costs, axis=1)
    return np.where(np.nanmean(p95, axis=1) > period_ms, FAILURE_COST, scores)
