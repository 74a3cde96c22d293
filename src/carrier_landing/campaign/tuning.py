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
counting :data:`FAILURE_COST`. The cost function is the problem's, not a controller's
parameter, so it is not tuned.

**Budget.** ``budget`` candidates of ``runs`` landings each, the same for every controller.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from typing import NamedTuple

import numpy as np
import pandas as pd
from scipy.stats import qmc

from carrier_landing.campaign.runner import run_seed
from carrier_landing.config import ScenarioConfig, with_overrides
from carrier_landing.control.registry import BUILTIN_CONTROLLERS
from carrier_landing.errors import ConfigError
from carrier_landing.simulation.loop import simulate, warm_up
from carrier_landing.simulation.setup import build_run

# A run that does not trap (a wave-off, a bolter, a crash): about 50 times a landed run's
# tracking cost in severe wind; a failed run outweighs any accuracy gained elsewhere.
FAILURE_COST = 100.0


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
SPACES: dict[str, tuple[Parameter, ...]] = {
    "capf-improved": (
        Parameter("num_particles", 20, 200, log=True, integer=True),
        Parameter("horizon", 6, 25, integer=True),
        Parameter("sampling_std_delta_e_rad", 0.003, 0.03, log=True),
        Parameter("sampling_std_delta_t", 0.003, 0.03, log=True),
        Parameter("target_ess_fraction", 0.05, 0.5),
    ),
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
    return float(cost)


def _fly(task) -> tuple[int, int, float, str]:
    data, controller, candidate, run, seed = task
    scenario = ScenarioConfig.model_validate(data)
    summary = simulate(scenario, seed, controller).summary
    return candidate, run, run_cost(summary), str(summary.get("outcome"))


class TuningResult(NamedTuple):
    """The search: each candidate's settings and score, the default's and the best's."""

    controller: str
    history: pd.DataFrame  # one row per candidate: its settings, score, traps
    best: dict
    best_score: float
    default_score: float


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
    warm_up(build_run(scenarios[0], 0, controller))  # the kernels compiled once, here
    tasks = [(s.model_dump(mode="json"), controller, i, r, run_seed(seed, wind, r))
             for i, s in enumerate(scenarios) for r in range(runs)]  # fmt: skip
    costs = np.full((len(trials), runs), np.nan)
    traps = np.zeros(len(trials), dtype=int)
    if workers:
        with ProcessPoolExecutor(workers) as pool:
            results = list(pool.map(_fly, tasks, chunksize=1))
    else:
        results = [_fly(t) for t in tasks]
    for i, r, cost, outcome in results:
        costs[i, r] = cost
        traps[i] += outcome == "trap"
    scores = costs.mean(axis=1)
    history = pd.DataFrame(trials).assign(score=scores, traps=traps, runs=runs)
    best = int(np.argmin(scores))
    log(f"tuning {controller}: default {scores[0]:.4g}, best {scores[best]:.4g} "
        f"(candidate {best} of {len(trials)})")  # fmt: skip
    return TuningResult(controller, history, trials[best], float(scores[best]), float(scores[0]))
