"""The paired tests and the multiplicity rule of the comparison tables against answers known
independently: the exact McNemar p-value from binomial sums written out, the paired t test
on Student's sleep data (R's ``t.test(..., paired = TRUE)``: p = 0.002833), Holm's rule on a
worked example, and compare()'s discordant pairs, pair means and Holm columns counted by
hand on a synthetic campaign."""

from __future__ import annotations

from math import comb

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from carrier_landing.campaign.compare import compare
from carrier_landing.campaign.stats import holm, mcnemar_exact, paired_t_pvalue
from carrier_landing.campaign.tables import markdown_table

SLEEP_1 = [0.7, -1.6, -0.2, -1.2, -0.1, 3.4, 3.7, 0.8, 0.0, 2.0]
SLEEP_2 = [1.9, 0.8, 1.1, 0.1, -0.1, 4.4, 5.5, 1.6, 4.6, 3.4]


def _two_sided_binomial(k: int, n: int) -> float:
    """Exact two-sided sign-test p-value, p = 1/2: twice the smaller tail, at most 1."""
    tail = sum(comb(n, i) for i in range(min(k, n - k) + 1)) / 2**n
    return min(1.0, 2 * tail)


@pytest.mark.parametrize(("b", "c"), [(0, 6), (2, 8), (7, 3), (5, 5), (1, 0)])
def test_mcnemar_is_the_binomial_sum(b, c):
    assert mcnemar_exact(b, c) == pytest.approx(_two_sided_binomial(b, b + c), rel=1e-12)


def test_mcnemar_without_discordant_pairs_and_bad_counts():
    assert mcnemar_exact(0, 0) == 1.0
    with pytest.raises(ValueError, match="discordant counts"):
        mcnemar_exact(-1, 3)


def test_paired_t_pvalue_on_students_sleep_data():
    d = np.subtract(SLEEP_2, SLEEP_1)
    assert paired_t_pvalue(d) == pytest.approx(0.002833, abs=5e-7)
    assert np.isnan(paired_t_pvalue(np.array([1.0])))
    assert paired_t_pvalue(np.zeros(4)) == 1.0
    assert paired_t_pvalue(np.full(4, 0.3)) == 0.0  # no spread: a sure difference


def test_holm_on_a_worked_example():
    # sorted 0.005, 0.01, 0.03, 0.04 (m = 4): x4, x3, x2, x1, then the running maximum
    adjusted = holm([0.01, 0.04, 0.03, np.nan, 0.005])
    np.testing.assert_allclose(adjusted, [0.03, 0.06, 0.06, np.nan, 0.02])


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(0.0, 1.0), min_size=1, max_size=30))
def test_holm_bounds_and_order(p):
    p = np.array(p)
    a = holm(p)
    assert np.all(a >= p - 1e-15) and np.all(a <= 1.0)
    assert np.all(a <= np.minimum(1.0, p.size * p) + 1e-15)  # never above Bonferroni
    order = np.argsort(p, kind="stable")
    assert np.all(np.diff(a[order]) >= -1e-15)  # the order of the raw values is kept


def _campaign() -> pd.DataFrame:
    rows = []
    rng = np.random.default_rng(3)
    for run in range(30):
        base = 0.05 + 0.01 * rng.standard_normal()
        ref_status = "wave_off" if run in (5, 6) else "landed"
        ctl_status = "crashed" if run == 3 else "landed"
        if run == 29:
            ctl_status = "error"  # left out of every pair
        for name, status, shift in (("ref", ref_status, 0.0), ("ctl", ctl_status, 0.02)):
            rows.append(
                {
                    "scenario": "paper",
                    "controller": name,
                    "wind": "light",
                    "run": run,
                    "status": status,
                    "landing_error_m": base + shift,
                    "rmse_m": base + shift / 2,
                    "tracking_cost": 1.0 + shift,
                }
            )
    return pd.DataFrame(rows)


def test_compare_counts_the_discordant_pairs_and_pairs_the_means():
    table = compare(_campaign(), reference="ref", interval="t")
    row = table[table["controller"] == "ctl"].iloc[0]
    assert row["paired_runs"] == 29  # run 29 errored
    assert (row["succeeded_only_controller"], row["succeeded_only_reference"]) == (2, 1)
    assert row["mcnemar_p"] == pytest.approx(_two_sided_binomial(2, 3))
    assert row["pairs"] == 26  # 29 minus runs 3, 5, 6
    both = [r for r in range(29) if r not in (3, 5, 6)]
    frame = _campaign().set_index(["controller", "run"])
    mine = frame.loc["ctl"].loc[both, "landing_error_m"].mean()
    theirs = frame.loc["ref"].loc[both, "landing_error_m"].mean()
    assert row["landing_error_pair_mean_m"] == pytest.approx(mine)
    assert row["landing_error_reference_pair_mean_m"] == pytest.approx(theirs)
    assert row["landing_error_diff_m"] == pytest.approx(mine - theirs)
    assert row["tracking_cost_diff"] == pytest.approx(0.02)


def test_holm_columns_take_the_whole_table_as_one_family():
    table = compare(_campaign(), reference="ref", interval="t")
    columns = ["mcnemar_p", "landing_error_diff_p", "rmse_diff_p", "tracking_cost_diff_p"]
    raw = table[columns].to_numpy(float).ravel()
    adjusted = table[[f"{c}_holm" for c in columns]].to_numpy(float).ravel()
    np.testing.assert_allclose(adjusted, holm(raw), equal_nan=True)
    assert np.isfinite(raw).sum() == 4  # one row against the reference: four tests


def test_the_table_marks_what_survives_holm():
    table = compare(_campaign(), reference="ref", interval="t")
    row = table[table["controller"] == "ctl"].iloc[0]
    assert row["landing_error_diff_p_holm"] < 0.05 and row["mcnemar_p_holm"] > 0.05
    for column in (
        "sees",
        "runs",
        "errors",
        "success_rate",
        "success_ci_low",
        "success_ci_high",
        "wave_offs",
        "crashes",
        "other_failures",
    ):
        assert column in table.columns
    text = markdown_table(table.assign(paper_landing_error_m=np.nan, paper_rmse_m=np.nan),
                          with_paper=False)  # fmt: skip
    line = next(t for t in text.splitlines() if t.startswith("| ctl"))
    assert "+20.0 (" in line and ")*" in line  # the landing-error difference, marked
    assert "2 / 1 (p 1)" in line  # the McNemar cell, not marked


def test_a_bolter_lands_but_is_no_success_for_mcnemar():
    """With the carrier's count stored, success is a trap: a landed bolter is discordant."""
    frame = _campaign()
    frame["outcome"] = np.where(frame["status"] == "landed", "trap", "wave_off")
    bolters = (frame["controller"] == "ctl") & frame["run"].isin([10, 11, 12])
    frame.loc[bolters, "outcome"] = "bolter"  # status stays "landed"
    row = compare(frame, reference="ref", interval="t").set_index("controller").loc["ctl"]
    assert (row["succeeded_only_controller"], row["succeeded_only_reference"]) == (2, 4)
    assert row["pairs"] == 26  # the paired metrics stay over the runs both landed


def _noisy_campaign() -> pd.DataFrame:
    """Three controllers on 40 runs with noisy differences: ``ctl`` better by a noisy 20 mm
    and 0.3 of cost, ``twin`` no different, ``waver`` waving off 16 runs the reference
    trapped; the reference errored on run 7 and waved off on runs 5 and 6."""
    rng = np.random.default_rng(8)
    rows = []
    for run in range(40):
        base = 0.1 + 0.02 * rng.standard_normal()
        cost = 5.0 + rng.standard_normal()
        for name, status, shift, noise in (
            ("ref", "error" if run == 7 else "wave_off" if run in (5, 6) else "landed", 0, 0),
            ("ctl", "crashed" if run == 3 else "landed", -0.02, 0.01),
            ("twin", "landed", 0.0, 0.01),
            ("waver", "wave_off" if 10 <= run < 26 else "landed", 0.0, 0.01),
        ):
            e = noise * rng.standard_normal(3)
            rows.append(
                {"scenario": "paper", "controller": name, "wind": "light", "run": run,
                 "status": status, "landing_error_m": base + shift + e[0],
                 "rmse_m": base + shift / 2 + e[1], "tracking_cost": cost + 15 * shift + e[2]}
            )  # fmt: skip
    return pd.DataFrame(rows)


def test_the_p_values_are_scipys_paired_t_over_the_runs_both_landed_and_holm_is_one_family():
    from scipy.stats import ttest_rel

    runs = _noisy_campaign()
    table = compare(runs, reference="ref", interval="t").set_index("controller")
    ref = runs[runs["controller"] == "ref"].set_index("run")
    columns = ["landing_error_m", "rmse_m", "tracking_cost"]
    for name in ("ctl", "twin", "waver"):
        mine = runs[runs["controller"] == name].set_index("run")
        both = [r for r in range(40) if mine.status[r] == ref.status[r] == "landed"]
        assert table.loc[name, "pairs"] == len(both)
        assert table.loc[name, "paired_runs"] == 39  # run 7: the reference's error
        for column, p in zip(columns, ("landing_error", "rmse", "tracking_cost"), strict=True):
            expected = ttest_rel(mine.loc[both, column], ref.loc[both, column]).pvalue
            assert table.loc[name, f"{p}_diff_p"] == pytest.approx(expected, rel=1e-9)
    assert table.loc["ctl", "landing_error_diff_p"] < 1e-6 < table.loc["twin", "rmse_diff_p"]
    assert table.loc["waver", "succeeded_only_reference"] == 16
    # Holm over the whole table, which is not Holm row by row.
    p_columns = ["mcnemar_p", "landing_error_diff_p", "rmse_diff_p", "tracking_cost_diff_p"]
    raw = table[p_columns].to_numpy(float)
    adjusted = table[[f"{c}_holm" for c in p_columns]].to_numpy(float)
    np.testing.assert_allclose(adjusted.ravel(), holm(raw.ravel()), equal_nan=True)
    by_row = np.vstack([holm(r) for r in raw])
    assert not np.allclose(by_row, adjusted, equal_nan=True)


def test_the_summary_table_shows_each_cell_of_its_row():
    from carrier_landing.campaign.tables import markdown_summary_table

    table = compare(_noisy_campaign(), reference="ref", interval="t")
    text = markdown_summary_table(table)
    lines = {t.split(" | ")[0][2:]: t.split(" | ") for t in text.splitlines()[2:]}
    header = text.splitlines()[0].replace("\u00a0", " ").split(" | ")
    ctl = table.set_index("controller").loc["ctl"]

    def cell(controller, title):
        return lines[controller][next(i for i, h in enumerate(header) if h.strip() == title)]

    assert cell("ctl", "RMSE, mm") == f"{1000 * ctl['rmse_mean_m']:.1f}"
    assert cell("ctl", "Landing error, mm") == f"{1000 * ctl['landing_error_mean_m']:.1f}"
    assert cell("ctl", "Tracking cost") == f"{ctl['tracking_cost_mean']:.3f}"
    diff = ctl["tracking_cost_diff"]
    assert cell("ctl", "Δ tracking cost (95 % CI)").startswith(f"−{abs(diff):.3f} (")
    assert cell("ctl", "Δ tracking cost (95 % CI)").endswith(")*")
    assert cell("ctl", "Δ RMSE, mm (95 % CI)").startswith(f"−{1000 * abs(ctl['rmse_diff_m']):.1f}")
    # The wave-offs of `waver` survive Holm (it traps runs 5 and 6, which the reference
    # waved off).
    p = _two_sided_binomial(2, 18)
    assert cell("waver", "Trapped only: this / ref (McNemar p)") == f"2 / 16 (p {p:.2g})*"
    assert cell("twin", "Trapped only: this / ref (McNemar p)") == "2 / 0 (p 0.5)"
