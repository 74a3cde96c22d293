"""Comparing controllers on common random numbers: one row of statistics per scenario,
controller and wind, with paired differences against a reference controller.

Which runs each statistic is over:

* ``runs``: rows of the cell; ``errors``: of them, runs with status ``error`` (an
  unexpected exception, not a controller's failure: left out of every statistic);
  ``wave_offs``, ``crashes`` and ``other_failures`` (diverged, solver failed, timed out)
  count the flown runs that did not land.
* ``success_rate``: ``landed / (runs - errors)`` with the Wilson 95 % interval
  (:func:`~carrier_landing.campaign.stats.wilson_interval`).
* Landing error, RMSE and touchdown dispersion (first contact minus ``x_d``): over the
  landings (mean and sample standard deviation, ``ddof = 1``; ``nan`` below two landings).
* Loads (``n_z`` std: the mean over runs of each run's standard deviation; the lowest
  ``n_z_min_g`` and highest ``n_z_max_g`` of any run), control total variation (mean per
  run) and step time (mean of each run's mean and 95th percentile, the largest maximum):
  over the flown runs (every run but the errored ones, wave-offs included: the aircraft
  felt those loads too).
* The carrier's count (:data:`~carrier_landing.simulation.schema.Outcome`), over the flown
  runs: for each outcome its count and rate with the Wilson 95 % interval (``trap_rate``
  is the boarding rate), the share of traps on each wire, and the hook-to-ramp clearance
  (mean and lowest) of the runs that crossed the ramp. Campaigns stored before the count
  have none (``nan``).
* Success, paired: over every run index both flew (``paired_runs``), the discordant pairs
  (``succeeded_only_controller``: the controller's pass succeeded and the reference's did
  not; ``succeeded_only_reference``: the other way) and the exact McNemar p-value
  (:func:`~carrier_landing.campaign.stats.mcnemar_exact`) that the two succeed equally
  often. A success is what the carrier counts one, a trap, where the runs carry the
  carrier's count (a bolter or a hard landing lands but is no success); ``landed`` for
  runs stored before it.
* Paired differences, controller minus reference, of landing error, RMSE and tracking
  cost: over the run indices where **both** landed; the cell's and the reference's means
  over exactly those pairs (``*_pair_mean``, ``*_reference_pair_mean``: the difference is
  theirs, not that of the cell means over different run sets) and the paired ``t`` test's
  p-value (``*_diff_p``). Run ``i`` of every controller in a scenario and wind
  has the same seed (:func:`~carrier_landing.campaign.runner.run_seed`), hence the same
  sea, gusts and sensor noise, so the difference of run ``i`` removes what the two runs
  share. ``pairs`` counts them. The mean with a 95 % interval: BCa bootstrap by default
  (:func:`~carrier_landing.campaign.stats.bootstrap_mean_interval`, seeded per cell and
  metric, so adding a controller does not move the others' intervals) from
  :data:`BCA_MIN_PAIRS` pairs up, else (or with ``interval="t"``) Student's ``t``
  (:func:`~carrier_landing.campaign.stats.paired_t_interval`). Empty (``nan``) on
  the reference's own rows and where the reference was not flown.
* Multiplicity: every p-value of the table (McNemar and the paired differences of every
  cell) is one family; ``*_p_holm`` is its Holm-adjusted value
  (:func:`~carrier_landing.campaign.stats.holm`). A claim made from the table holds at
  5 % family-wise when its adjusted value is below 0.05; the rest is exploratory.
* Extremes across cells of different run counts are not comparable (the most extreme of
  100 runs is further out than that of 10), so the loads' ``n_z_min_median_g`` and
  ``n_z_max_median_g`` are the median over runs of each run's extreme (what a typical
  landing reaches) and the tables show those; ``n_z_min_g``, ``n_z_max_g`` (the extremes of
  any run) and ``step_time_max_ms`` stay in the frame for cells of equal counts.
"""

from __future__ import annotations

import zlib

import numpy as np
import pandas as pd

from carrier_landing.campaign.stats import (
    bootstrap_mean_interval,
    holm,
    mcnemar_exact,
    paired_t_interval,
    paired_t_pvalue,
    wilson_interval,
)
from carrier_landing.simulation.schema import OUTCOMES, Status

REFERENCE = "capf-improved"
INTERVALS = ("bca", "t")
# name -> (summary column, unit suffix of the table's columns)
PAIRED_METRICS = {
    "landing_error": ("landing_error_m", "_m"),
    "rmse": ("rmse_m", "_m"),
    "tracking_cost": ("tracking_cost", ""),
}
CELL_KEYS = ["scenario", "controller", "wind"]
COUNT_COLUMNS = ["runs", "errors", "landed", "wave_offs", "crashes", "other_failures"]


def _numbers(frame: pd.DataFrame, column: str) -> pd.Series:
    if column not in frame.columns:
        return pd.Series(np.nan, index=frame.index, dtype=float)
    return pd.to_numeric(frame[column], errors="coerce").astype(float)


def _mean_std(values: pd.Series) -> tuple[float, float]:
    values = values.dropna()
    mean = float(values.mean()) if len(values) else np.nan
    return mean, float(values.std(ddof=1)) if len(values) > 1 else np.nan


def landed_values(runs: pd.DataFrame, column: str, n: int) -> np.ndarray:
    """``column`` of one cell's runs ``0 .. n-1`` in run order, nan where a run did not land
    or was not flown (the paired arrays of a factorial or a sweep)."""
    g = runs.set_index("run").reindex(range(n))
    values = _numbers(g, column).to_numpy(float)
    return np.where(g["status"].to_numpy() == Status.LANDED, values, np.nan)


def paired_differences(cell: pd.DataFrame, reference: pd.DataFrame, column: str) -> pd.Series:
    """``column`` of ``cell`` minus that of ``reference`` run by run, over the run indices
    where both landed (indexed by run, in run order; non-finite differences dropped)."""
    mine = cell[cell["status"] == Status.LANDED].set_index("run")
    ref = reference[reference["status"] == Status.LANDED].set_index("run")
    both = mine.index.intersection(ref.index).sort_values()
    d = _numbers(mine.loc[both], column) - _numbers(ref.loc[both], column)
    return d[np.isfinite(d)]


def _counts(g: pd.DataFrame, level: float) -> dict[str, float]:
    status = g["status"]
    n, errors = len(g), int((status == Status.ERROR).sum())
    landed = int((status == Status.LANDED).sum())
    wave_offs = int((status == Status.WAVE_OFF).sum())
    crashes = int((status == Status.CRASHED).sum())
    low, high = wilson_interval(landed, n - errors, level)
    return {
        "runs": n,
        "errors": errors,
        "landed": landed,
        "wave_offs": wave_offs,
        "crashes": crashes,
        "other_failures": n - errors - landed - wave_offs - crashes,
        "success_rate": landed / (n - errors) if n > errors else np.nan,
        "success_ci_low": low,
        "success_ci_high": high,
    }


MAX_WIRES = 4  # wires counted in the table (a ship with more adds nothing to it)
CARRIER_COLUMNS = [
    *(f"{o}{suffix}" for o in OUTCOMES for suffix in ("_count", "_rate", "_ci_low", "_ci_high")),
    *(f"wire_{w}_share" for w in range(1, MAX_WIRES + 1)),
    "ramp_clearance_mean_m",
    "ramp_clearance_min_m",
]


def carrier_counts(flown: pd.DataFrame, level: float) -> dict[str, float]:
    """Each outcome's count and rate (Wilson interval) over ``flown``, the traps' share
    per wire, and the hook-to-ramp clearance's mean and lowest."""
    out: dict[str, float] = {}
    n = len(flown)
    have = "outcome" in flown.columns and n > 0 and flown["outcome"].notna().all()
    for name in OUTCOMES:
        count = int((flown["outcome"] == name).sum()) if have else np.nan
        low, high = wilson_interval(count, n, level) if have else (np.nan, np.nan)
        out[f"{name}_count"] = count
        out[f"{name}_rate"] = count / n if have else np.nan
        out[f"{name}_ci_low"], out[f"{name}_ci_high"] = low, high
    traps = flown[flown["outcome"] == "trap"] if have else flown.iloc[:0]
    wires = _numbers(traps, "wire")
    for w in range(1, MAX_WIRES + 1):
        out[f"wire_{w}_share"] = float((wires == w).mean()) if len(traps) else np.nan
    clearance = _numbers(flown, "hook_ramp_clearance_m").dropna()
    out["ramp_clearance_mean_m"] = float(clearance.mean()) if len(clearance) else np.nan
    out["ramp_clearance_min_m"] = float(clearance.min()) if len(clearance) else np.nan
    return out


def _descriptive(g: pd.DataFrame, level: float) -> dict[str, float]:
    """The statistics of one cell that need no reference."""
    landed = g[g["status"] == Status.LANDED]
    flown = g[g["status"] != Status.ERROR]
    out = _counts(g, level)
    for name, column in (
        ("landing_error", "landing_error_m"),
        ("rmse", "rmse_m"),
        ("touchdown_dispersion", "touchdown_dispersion_m"),
    ):
        out[f"{name}_mean_m"], out[f"{name}_std_m"] = _mean_std(_numbers(landed, column))
    out["tracking_cost_mean"], out["tracking_cost_std"] = _mean_std(
        _numbers(landed, "tracking_cost")
    )
    out["n_z_std_mean_g"] = _numbers(flown, "n_z_std_g").mean()
    out["n_z_min_median_g"] = _numbers(flown, "n_z_min_g").median()
    out["n_z_max_median_g"] = _numbers(flown, "n_z_max_g").median()
    out["n_z_min_g"] = _numbers(flown, "n_z_min_g").min()
    out["n_z_max_g"] = _numbers(flown, "n_z_max_g").max()
    out["control_tv_delta_e_mean_rad"] = _numbers(
        flown, "control_total_variation_delta_e_rad"
    ).mean()
    out["control_tv_delta_t_mean"] = _numbers(flown, "control_total_variation_delta_t").mean()
    out["step_time_mean_ms"] = _numbers(flown, "step_time_mean_ms").mean()
    out["step_time_p95_ms"] = _numbers(flown, "step_time_p95_ms").mean()
    out["step_time_max_ms"] = _numbers(flown, "step_time_max_ms").max()
    out.update(carrier_counts(flown, level))
    out["sees"] = sees(flown)
    return out


def sees(runs: pd.DataFrame) -> str | float:
    """What the cell's controller sees, as one text (``state · wind · preview · lags ·
    integral``); ``nan`` for runs stored before the controllers declared it."""
    if "sees_state" not in runs.columns or not len(runs) or runs["sees_state"].isna().all():
        return np.nan
    r = runs.iloc[0]

    def flag(value, yes: str, no: str) -> str:
        return "?" if value is None or value != value else (yes if value else no)

    preview = r["sees_preview_s"]
    deck = r.get("sees_deck")
    deck = deck if isinstance(deck, str) else ""
    return " · ".join(
        [
            f"{r['sees_state']} state",
            "no wind" if r["sees_wind"] == "none" else f"{r['sees_wind']} wind",
            f"{preview:g} s of {deck} deck" if deck else f"{preview:g} s preview",
            flag(r["sees_actuator_model"], "lags modelled", "no lag model"),
            flag(r["sees_integral"], "integral", "no integral"),
        ]
    )


def _cell_rng(seed: int, key: tuple[str, str, str], metric: str) -> np.random.Generator:
    words = [zlib.crc32(part.encode()) for part in (*key, metric)]
    return np.random.default_rng([int(seed), *words])


# Below this many pairs a bootstrap's resamples say little of the tails: Student's t instead.
BCA_MIN_PAIRS = 20


def _interval(d: pd.Series, method: str, rng: np.random.Generator, level: float):
    if method == "t" or len(d) < BCA_MIN_PAIRS:
        return paired_t_interval(d.to_numpy(), level)
    return bootstrap_mean_interval(d.to_numpy(), rng, level=level)


def _succeeded(g: pd.DataFrame) -> pd.Series:
    """Per flown run (errors left out), by run index: a trap where the carrier's count is
    stored, else landed."""
    flown = g[g["status"] != Status.ERROR].set_index("run")
    if "outcome" in flown.columns and flown["outcome"].notna().all():
        return flown["outcome"] == "trap"
    return flown["status"] == Status.LANDED


def _paired(g, ref, key, seed: int, method: str, level: float) -> dict[str, float]:
    out: dict[str, float] = {
        "pairs": np.nan,
        "paired_runs": np.nan,
        "succeeded_only_controller": np.nan,
        "succeeded_only_reference": np.nan,
        "mcnemar_p": np.nan,
    }
    for name, (_, unit) in PAIRED_METRICS.items():
        for suffix in ("pair_mean", "reference_pair_mean", "diff", "diff_ci_low", "diff_ci_high"):
            out[f"{name}_{suffix}{unit}"] = np.nan
        out[f"{name}_diff_p"] = np.nan
    if ref is None:  # the reference's own row, or a cell the reference did not fly
        return out
    mine, theirs = _succeeded(g), _succeeded(ref)
    both = mine.index.intersection(theirs.index)
    mine, theirs = mine.loc[both].to_numpy(), theirs.loc[both].to_numpy()
    only_mine, only_theirs = int((mine & ~theirs).sum()), int((theirs & ~mine).sum())
    out["paired_runs"] = int(both.size)
    out["succeeded_only_controller"], out["succeeded_only_reference"] = only_mine, only_theirs
    out["mcnemar_p"] = mcnemar_exact(only_mine, only_theirs)
    landed = g[g["status"] == Status.LANDED]["run"].to_numpy()
    out["pairs"] = int(np.isin(landed, ref[ref["status"] == Status.LANDED]["run"]).sum())
    for name, (column, unit) in PAIRED_METRICS.items():
        d = paired_differences(g, ref, column)
        ref_values = _numbers(ref.set_index("run").loc[d.index], column)
        mean, low, high = _interval(d, method, _cell_rng(seed, key, name), level)
        out[f"{name}_pair_mean{unit}"] = float((ref_values + d).mean()) if len(d) else np.nan
        out[f"{name}_reference_pair_mean{unit}"] = float(ref_values.mean()) if len(d) else np.nan
        out[f"{name}_diff{unit}"] = mean
        out[f"{name}_diff_ci_low{unit}"] = low
        out[f"{name}_diff_ci_high{unit}"] = high
        out[f"{name}_diff_p"] = paired_t_pvalue(d.to_numpy())
    return out


P_COLUMNS = ["mcnemar_p", *(f"{name}_diff_p" for name in PAIRED_METRICS)]


def with_holm(table: pd.DataFrame) -> pd.DataFrame:
    """Add ``<p>_holm`` for every p-value column of ``table``: the table is one family."""
    if not len(table):
        return table.assign(**{f"{c}_holm": pd.Series(dtype=float) for c in P_COLUMNS})
    adjusted = holm(table[P_COLUMNS].to_numpy(float).ravel()).reshape(len(table), -1)
    return table.assign(**{f"{c}_holm": adjusted[:, i] for i, c in enumerate(P_COLUMNS)})


def compare(
    runs: pd.DataFrame,
    reference: str = REFERENCE,
    seed: int = 0,
    interval: str = "bca",
    level: float = 0.95,
) -> pd.DataFrame:
    """One row per scenario, controller and wind (module docstring: which runs each
    statistic is over), in the order the cells first appear in ``runs``.

    Args:
        runs: campaign rows (:func:`~carrier_landing.campaign.store.read_campaign`); a
            frame without a ``scenario`` column is taken as one ``paper`` campaign.
        reference: the controller the paired differences are taken against.
        seed: seeds the bootstrap resamples.
        interval: ``"bca"`` (bootstrap) or ``"t"`` (Student) for the paired differences.
        level: the confidence level of every interval.
    """
    if interval not in INTERVALS:
        raise ValueError(f"interval must be one of {', '.join(INTERVALS)}; got {interval!r}")
    if "scenario" not in runs.columns:
        runs = runs.assign(scenario="paper")
    runs = runs.assign(scenario=runs["scenario"].fillna("paper"))
    cells = dict(tuple(runs.groupby(CELL_KEYS, sort=False)))
    rows = []
    for key, g in cells.items():
        ref = cells.get((key[0], reference, key[2]))
        row = dict(zip(CELL_KEYS, key, strict=True))
        row["reference"] = reference
        row.update(_descriptive(g, level))
        if key[1] == reference:
            ref = None
        row.update(_paired(g, ref, key, seed, interval, level))
        rows.append(row)
    return with_holm(pd.DataFrame(rows))
