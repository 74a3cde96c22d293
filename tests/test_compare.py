"""The comparison statistics (carrier_landing.campaign.compare) against answers known
independently: Student's paired t interval from its formula and on Student's own sleep
data (the interval R's ``t.test(..., paired = TRUE)`` prints), Wilson intervals from the
1927 closed form, pairing by run index whatever the row order, and means, extremes and
counts computed by hand over the runs each statistic is defined on."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from scipy.stats import norm

from carrier_landing.campaign.compare import compare, landed_values, paired_differences
from carrier_landing.campaign.stats import (
    bootstrap_mean_interval,
    paired_t_interval,
    wilson_interval,
)

# Student (1908) / Cushny & Peebles: extra hours of sleep with two drugs, ten patients
# (R's ``sleep`` data). ``t.test(extra ~ group, sleep, paired = TRUE)``: mean difference
# 1.58 h, 95 % CI 0.7001142 to 2.4598858 (drug 2 minus drug 1).
SLEEP_1 = [0.7, -1.6, -0.2, -1.2, -0.1, 3.4, 3.7, 0.8, 0.0, 2.0]
SLEEP_2 = [1.9, 0.8, 1.1, 0.1, -0.1, 4.4, 5.5, 1.6, 4.6, 3.4]
SLEEP_CI = (0.7001142, 2.4598858)
T975 = {4: 2.7764451052, 9: 2.2621571628}  # tabulated t quantiles, 97.5 %, 10 places
Z95 = 1.959963984540054


def _wilson(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """E. B. Wilson (1927), closed form, no continuity correction."""
    p = k / n
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


def _run(scenario, controller, wind, run, status="landed", **values):
    row = {"scenario": scenario, "controller": controller, "wind": wind, "run": run}
    row["status"] = status
    row.update(values)
    return row


def _cell(table, scenario, controller, wind):
    row = table[
        (table["scenario"] == scenario)
        & (table["controller"] == controller)
        & (table["wind"] == wind)
    ]
    assert len(row) == 1
    return row.iloc[0]


def test_paired_t_interval_is_the_formula():
    mean, low, high = paired_t_interval(np.array([1.0, 2.0, 3.0, 4.0, 5.0]))
    half = T975[4] * math.sqrt(2.5) / math.sqrt(5)  # s^2 = 10 / 4
    assert (mean, low, high) == pytest.approx((3.0, 3.0 - half, 3.0 + half), rel=1e-9)
    one = paired_t_interval(np.array([2.0, np.inf]))  # non-finite values dropped first
    assert one[0] == 2.0 and math.isnan(one[1]) and math.isnan(one[2])
    assert paired_t_interval(np.array([0.25, 0.25, 0.25])) == (0.25, 0.25, 0.25)
    assert all(math.isnan(v) for v in paired_t_interval(np.array([np.nan])))


def test_the_paired_t_interval_of_students_sleep_data_is_rs():
    d = np.array(SLEEP_2) - np.array(SLEEP_1)
    mean, low, high = paired_t_interval(d)
    assert mean == pytest.approx(1.58, abs=1e-12)
    assert (low, high) == pytest.approx(SLEEP_CI, abs=1e-7)
    half = T975[9] * np.std(d, ddof=1) / math.sqrt(10)
    assert high - low == pytest.approx(2 * half, rel=1e-9)


def _sleep_campaign(shuffle: bool) -> pd.DataFrame:
    """capf-improved flies drug 1's numbers, capf drug 2's (+5 m so they are errors),
    as landing errors; the RMSE differences are all exactly 0.01 m."""
    rows = []
    for r, (a, b) in enumerate(zip(SLEEP_1, SLEEP_2, strict=True)):
        rmse = 0.1 * (r + 1) ** 2  # varies a lot from run to run: only pairing removes it
        rows.append(_run("paper", "capf-improved", "light", r, landing_error_m=a + 5, rmse_m=rmse))
        rows.append(_run("paper", "capf", "light", r, landing_error_m=b + 5, rmse_m=rmse + 0.01))
    frame = pd.DataFrame(rows)
    return frame.sample(frac=1.0, random_state=4) if shuffle else frame


@pytest.mark.parametrize("shuffle", [False, True])
def test_compare_pairs_by_run_index_whatever_the_row_order(shuffle):
    table = compare(_sleep_campaign(shuffle), interval="t")
    capf = _cell(table, "paper", "capf", "light")
    assert capf["pairs"] == 10
    assert capf["landing_error_diff_m"] == pytest.approx(1.58, abs=1e-12)
    low, high = capf["landing_error_diff_ci_low_m"], capf["landing_error_diff_ci_high_m"]
    assert (low, high) == pytest.approx(SLEEP_CI, abs=1e-7)
    # Every pair differs by exactly 0.01 m: no spread left once paired (unpaired, the
    # run-to-run spread of 0.1 to 10 m would make the interval metres wide).
    rmse = capf[["rmse_diff_m", "rmse_diff_ci_low_m", "rmse_diff_ci_high_m"]]
    assert list(rmse) == pytest.approx([0.01, 0.01, 0.01], abs=1e-12)
    bca = _cell(compare(_sleep_campaign(shuffle)), "paper", "capf", "light")
    assert bca["rmse_diff_ci_high_m"] - bca["rmse_diff_ci_low_m"] < 1e-12
    assert bca["landing_error_diff_ci_low_m"] < 1.58 < bca["landing_error_diff_ci_high_m"]
    ref = _cell(table, "paper", "capf-improved", "light")
    assert math.isnan(ref["pairs"]) and math.isnan(ref["landing_error_diff_m"])


def test_pairs_need_both_landed_and_never_cross_scenarios_or_winds():
    rows = []
    for r, (ref_status, mine_status) in enumerate(
        [("landed", "landed"), ("crashed", "landed"), ("landed", "wave_off"), ("landed", "landed")]
    ):
        rows.append(_run("paper", "capf-improved", "light", r, ref_status, landing_error_m=0.5))
        rows.append(_run("paper", "lqr", "light", r, mine_status, landing_error_m=0.75 + r))
        # The same controller and runs in the realistic scenario and in severe wind, whose
        # own reference flew nothing: no pairs at all.
        rows.append(_run("realistic", "lqr", "light", r, landing_error_m=9.0))
        rows.append(_run("paper", "lqr", "severe", r, landing_error_m=9.0))
    rows.append(_run("realistic", "capf-improved", "severe", 0, landing_error_m=0.0))
    runs = pd.DataFrame(rows)
    table = compare(runs)
    lqr = _cell(table, "paper", "lqr", "light")
    assert lqr["pairs"] == 2  # runs 0 and 3
    assert lqr["landing_error_diff_m"] == pytest.approx(((0.25) + (3.25)) / 2, rel=1e-12)
    pd.testing.assert_series_equal(
        paired_differences(
            runs[(runs.controller == "lqr") & (runs.wind == "light") & (runs.scenario == "paper")],
            runs[(runs.controller == "capf-improved") & (runs.wind == "light")],
            "landing_error_m",
        ),
        pd.Series([0.25, 3.25], index=pd.Index([0, 3], name="run")),
        check_names=False,
    )
    for scenario, wind in (("realistic", "light"), ("paper", "severe")):
        cell = _cell(table, scenario, "lqr", wind)
        assert math.isnan(cell["pairs"]) and math.isnan(cell["landing_error_diff_m"])


def test_counts_success_and_wilson_interval_by_hand():
    statuses = ["landed"] * 97 + ["wave_off", "crashed", "diverged", "error", "timeout"]
    runs = pd.DataFrame([_run("paper", "mppi", "severe", r, s) for r, s in enumerate(statuses)])
    cell = _cell(compare(runs), "paper", "mppi", "severe")
    counts = ["runs", "errors", "landed", "wave_offs", "crashes", "other_failures"]
    assert list(cell[counts]) == [102, 1, 97, 1, 1, 2]
    assert cell["success_rate"] == pytest.approx(97 / 101, rel=1e-12)
    assert (cell["success_ci_low"], cell["success_ci_high"]) == pytest.approx(
        _wilson(97, 101), rel=1e-9
    )


def test_dispersion_over_landings_loads_controls_and_times_over_flown_runs():
    def run(r, status, td, nz, nz_min, nz_max, tv_e, tv_t, mean_ms, p95_ms, max_ms):
        return _run(
            "realistic", "acls-pid", "moderate", r, status,
            landing_error_m=0.5, rmse_m=0.25, touchdown_dispersion_m=td, n_z_std_g=nz,
            n_z_min_g=nz_min, n_z_max_g=nz_max, control_total_variation_delta_e_rad=tv_e,
            control_total_variation_delta_t=tv_t, step_time_mean_ms=mean_ms,
            step_time_p95_ms=p95_ms, step_time_max_ms=max_ms,
        )  # fmt: skip

    runs = pd.DataFrame(
        [
            run(0, "landed", 1.0, 0.25, 0.5, 1.5, 2.0, 10.0, 1.0, 2.0, 5.0),
            run(1, "landed", -3.0, 0.5, 0.75, 1.25, 4.0, 20.0, 3.0, 4.0, 6.0),
            run(2, "wave_off", 50.0, 1.0, -0.5, 2.5, 6.0, 60.0, 5.0, 9.0, 7.0),
            # An errored run's numbers never count, however extreme.
            run(3, "error", 99.0, 9.0, -9.0, 9.0, 99.0, 99.0, 99.0, 99.0, 99.0),
        ]
    )
    cell = _cell(compare(runs), "realistic", "acls-pid", "moderate")
    # Touchdown point over the two landings: mean -1, sd |1 - (-3)| / sqrt(2).
    assert cell["touchdown_dispersion_mean_m"] == pytest.approx(-1.0, rel=1e-12)
    assert cell["touchdown_dispersion_std_m"] == pytest.approx(4 / math.sqrt(2), rel=1e-12)
    # Over the three flown runs (wave-off included).
    assert cell["n_z_std_mean_g"] == pytest.approx(1.75 / 3, rel=1e-12)
    assert (cell["n_z_min_g"], cell["n_z_max_g"]) == (-0.5, 2.5)
    assert cell["control_tv_delta_e_mean_rad"] == pytest.approx(4.0, rel=1e-12)
    assert cell["control_tv_delta_t_mean"] == pytest.approx(30.0, rel=1e-12)
    assert cell["step_time_mean_ms"] == pytest.approx(3.0, rel=1e-12)
    assert cell["step_time_p95_ms"] == pytest.approx(5.0, rel=1e-12)
    assert cell["step_time_max_ms"] == 7.0
    assert cell["rmse_mean_m"] == 0.25 and math.isnan(cell["pairs"])  # no reference flew


def test_a_cells_interval_does_not_move_when_a_controller_is_added():
    rng = np.random.default_rng(2)
    rows = []
    for r in range(30):
        base = rng.normal(1.0, 0.3)
        rows.append(_run("paper", "capf-improved", "light", r, landing_error_m=base))
        rows.append(_run("paper", "capf", "light", r, landing_error_m=base + rng.normal(0.1, 0.05)))
    two = pd.DataFrame(rows)
    extra = pd.DataFrame([_run("paper", "lqr", "light", r, landing_error_m=2.0) for r in range(30)])
    cols = ["landing_error_diff_ci_low_m", "landing_error_diff_ci_high_m"]
    alone = _cell(compare(two, seed=5), "paper", "capf", "light")[cols]
    more = _cell(compare(pd.concat([extra, two]), seed=5), "paper", "capf", "light")[cols]
    assert list(alone) == list(more)
    other_seed = _cell(compare(two, seed=6), "paper", "capf", "light")[cols]
    assert list(other_seed) != list(alone)  # the seed does reach the resamples


def test_an_unknown_interval_is_refused():
    with pytest.raises(ValueError, match="interval must be one of bca, t; got 'normal'"):
        compare(pd.DataFrame([_run("paper", "capf", "light", 0)]), interval="normal")


@pytest.mark.parametrize(("level", "z"), [(0.90, 1.6449), (0.99, 2.5758)])
def test_wilson_interval_at_other_levels_is_the_closed_form(level, z):
    """The level reaches the interval: the 1927 closed form with the tabulated z (4
    places, so a relative 1e-4), clearly apart from the 95 % interval."""
    for k, n in ((0, 12), (3, 17), (81, 263), (40, 40)):
        got = wilson_interval(k, n, level)
        assert got == pytest.approx(_wilson(k, n, z), rel=1e-4, abs=1e-6)
        assert got != pytest.approx(_wilson(k, n), rel=1e-2)  # not the 95 % interval


def _bca(values, means, level):
    """Efron & Tibshirani (1993, ch. 14): z0 = Phi^-1(share of bootstrap means below the
    sample mean), acceleration from the jackknife means, then the bootstrap means'
    quantiles at Phi(z0 + (z0 + z_a) / (1 - a (z0 + z_a)))."""
    n = values.size
    z0 = norm.ppf(np.mean(means < values.mean()))
    jack = (values.sum() - values) / (n - 1)
    d = jack.mean() - jack
    a = np.sum(d**3) / (6.0 * np.sum(d**2) ** 1.5)
    za = norm.ppf([(1 - level) / 2, (1 + level) / 2])
    return np.quantile(means, norm.cdf(z0 + (z0 + za) / (1 - a * (z0 + za))))


@pytest.mark.parametrize("level", [0.95, 0.90])
def test_bootstrap_interval_is_bca_on_a_skewed_sample(level):
    """30 exponential draws, 20 000 resamples drawn here as ``scipy.stats.bootstrap``
    draws them (``rng.integers(0, n, (batch, n))``, batches of 1000, the same seed): the
    interval equals the BCa of those resamples, computed here, and lies far from their
    percentile interval."""
    values = np.random.default_rng(4).exponential(1.0, 30)
    n, resamples = values.size, 20_000
    draws = np.random.default_rng(11)
    means = np.concatenate(
        [values[draws.integers(0, n, (1000, n))].mean(axis=1) for _ in range(resamples // 1000)]
    )
    low, high = _bca(values, means, level)
    p_low, p_high = np.quantile(means, [(1 - level) / 2, (1 + level) / 2])
    tolerance = 1e-3 * (high - low)
    assert min(abs(p_low - low), abs(p_high - high)) > 20 * tolerance  # power to tell
    mean, got_low, got_high = bootstrap_mean_interval(
        values, np.random.default_rng(11), resamples, level
    )
    assert mean == pytest.approx(values.mean(), rel=1e-12)
    assert (got_low, got_high) == pytest.approx((low, high), abs=tolerance)


def test_the_success_interval_follows_the_requested_level():
    """``compare(level=0.8)`` gives the Wilson interval at 80 % (z = 1.2816), not 95 %."""
    rows = [{"scenario": "paper", "controller": "capf-improved", "wind": "light", "run": i,
             "status": "landed" if i < 7 else "crashed", "landing_error_m": 0.01,
             "rmse_m": 0.02} for i in range(10)]  # fmt: skip
    table = compare(pd.DataFrame(rows), level=0.8)
    z, n, p = 1.2815516, 10, 0.7
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    assert table["success_ci_low"].iloc[0] == pytest.approx(centre - half, abs=1e-6)
    assert table["success_ci_high"].iloc[0] == pytest.approx(centre + half, abs=1e-6)


def test_the_carrier_count_is_counted_over_the_flown_passes():
    """Ten passes: 6 traps (wires 3, 3, 2, 3, 4, 1), 2 bolters, 1 wave-off, 1 ramp strike,
    and an errored run left out: rates over 10 with the 1927 Wilson interval; wire shares
    of the 6 traps; the clearance over the runs that crossed the ramp."""
    outcomes = ["trap"] * 6 + ["bolter"] * 2 + ["wave_off", "ramp_strike"]
    wires = [3, 3, 2, 3, 4, 1, 0, 0, 0, 0]
    clearance = [4.2, 4.4, 4.0, 4.3, 4.6, 3.9, 4.8, 5.0, float("nan"), -0.2]
    rows = [
        _run("realistic", "capf-improved", "severe", i, outcome=o, wire=w,
             hook_ramp_clearance_m=c)
        for i, (o, w, c) in enumerate(zip(outcomes, wires, clearance, strict=True))
    ]  # fmt: skip
    rows.append(_run("realistic", "capf-improved", "severe", 10, status="error"))
    cell = _cell(compare(pd.DataFrame(rows)), "realistic", "capf-improved", "severe")
    assert (cell["trap_count"], cell["bolter_count"], cell["wave_off_count"]) == (6, 2, 1)
    assert (cell["ramp_strike_count"], cell["hard_landing_count"]) == (1, 0)
    assert cell["trap_rate"] == pytest.approx(0.6)
    low, high = _wilson(6, 10)
    assert (cell["trap_ci_low"], cell["trap_ci_high"]) == (pytest.approx(low), pytest.approx(high))
    low, high = _wilson(0, 10)
    assert cell["hard_landing_ci_high"] == pytest.approx(high) and cell["hard_landing_ci_low"] == 0
    shares = [cell[f"wire_{w}_share"] for w in range(1, 5)]
    assert shares == pytest.approx([1 / 6, 1 / 6, 3 / 6, 1 / 6])
    assert cell["ramp_clearance_mean_m"] == pytest.approx(np.nanmean(clearance))
    assert cell["ramp_clearance_min_m"] == -0.2


def test_a_campaign_stored_before_the_carrier_count_has_none():
    cell = _cell(compare(pd.DataFrame([_run("paper", "capf", "light", 0)])), "paper", "capf",
                 "light")  # fmt: skip
    assert math.isnan(cell["trap_rate"]) and math.isnan(cell["wire_3_share"])


@pytest.mark.parametrize("pairs", [10, 25])
def test_a_bootstrap_interval_needs_twenty_pairs_below_them_it_is_students(pairs):
    """10 pairs: the paired t interval of the differences, by its formula; 25 pairs: not
    that (the BCa bootstrap's, which is asymmetric about the mean here)."""
    rng = np.random.default_rng(pairs)
    diffs = rng.exponential(0.01, pairs)  # skewed: the two intervals differ
    rows = []
    for i, d in enumerate(diffs):
        rows.append(_run("paper", "capf-improved", "light", i, landing_error_m=0.1, rmse_m=0.1))
        rows.append(_run("paper", "capf", "light", i, landing_error_m=0.1 + d, rmse_m=0.1))
    cell = _cell(compare(pd.DataFrame(rows)), "paper", "capf", "light")
    mean, low, high = paired_t_interval(diffs)
    t_like = (cell["landing_error_diff_ci_low_m"], cell["landing_error_diff_ci_high_m"])
    if pairs < 20:
        assert t_like == (pytest.approx(low, rel=1e-9), pytest.approx(high, rel=1e-9))
    else:
        assert t_like != (pytest.approx(low, rel=1e-3), pytest.approx(high, rel=1e-3))
    assert cell["landing_error_diff_m"] == pytest.approx(mean)


def test_landed_values_are_in_run_order_and_nan_unless_landed():
    runs = pd.DataFrame(
        [
            _run("paper", "lqr", "light", 3, rmse_m=0.3),
            _run("paper", "lqr", "light", 0, rmse_m=0.1),
            _run("paper", "lqr", "light", 1, "wave_off", rmse_m=0.2),
        ]
    )
    # Run 2 was not flown, run 1 waved off, run 4 is past the last flown.
    np.testing.assert_array_equal(
        landed_values(runs, "rmse_m", 5), [0.1, np.nan, np.nan, 0.3, np.nan]
    )
