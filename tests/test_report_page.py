"""The report as a person reads it: human headers with units (no raw column names),
success as a percentage with its Wilson interval as a range (ends from the closed form,
rounded outwards), one precision per column, one table per scenario, the paper's values
only beside the paper scenario, a fixed controller order, one colour per controller in
every figure, ``oracle`` labelled and drawn as a bound, and a step-time axis in ms with
plain tick labels."""

from __future__ import annotations

import math
import re

import numpy as np
import pandas as pd
import pytest
from matplotlib.colors import to_rgb
from scipy.stats import t as student_t

from carrier_landing.campaign.report import COLUMNS, html_report, markdown_report, table4
from carrier_landing.campaign.tables import difference, number, success
from carrier_landing.plots.campaign import (
    PALETTE,
    controller_colour,
    controller_label,
    order_controllers,
    plot_cell_metrics,
    plot_step_times,
    plot_touchdown_scatter,
)

CONTROLLERS = ["oracle", "lqr", "capf-improved", "pkg.mod:Mine"]  # deliberately unordered
ORDER = ["capf-improved", "lqr", "pkg.mod:Mine", "oracle"]  # built-ins, others, bound last


def _runs() -> pd.DataFrame:
    rng = np.random.default_rng(11)
    rows = []
    for scenario in ("realistic", "paper"):
        for wind, scale in (("severe", 4.0), ("light", 1.0)):
            for run in range(12):
                base = rng.lognormal(np.log(0.01 * scale), 0.5)
                for i, c in enumerate(CONTROLLERS):
                    status = "crashed" if (c == "lqr" and run == 0) else "landed"
                    rows.append(
                        {
                            "scenario": scenario, "controller": c, "wind": wind, "run": run,
                            "status": status, "landing_error_m": base * (1 + i),
                            "rmse_m": base * (2 + i), "vertical_miss_m": -base,
                            "touchdown_dispersion_m": rng.normal(0, 0.5),
                            "n_z_std_g": 0.1 * scale * (1 + 0.1 * i),
                            "n_z_min_g": 1 - 0.2 * scale, "n_z_max_g": 1 + 0.3 * scale,
                            "control_total_variation_delta_e_rad": 5.0 + i,
                            "control_total_variation_delta_t": 12.0 * scale,
                            "step_time_mean_ms": 0.4 * 10**i, "step_time_p50_ms": 0.3 * 10**i,
                            "step_time_p95_ms": 0.9 * 10**i, "step_time_max_ms": 2.0 * 10**i,
                        }
                    )  # fmt: skip
    return pd.DataFrame(rows)


@pytest.fixture(scope="module")
def page():
    runs = _runs()
    table = table4(runs, seed=1)
    spec = {"controllers": CONTROLLERS, "winds": ["light", "severe"], "runs": 12, "seed": 1}
    return runs, table, markdown_report(table), html_report(table, runs, spec)


def _html_headers(html: str) -> list[str]:
    heads = re.findall(r"<thead>(.*?)</thead>", html, flags=re.S)
    return [
        re.sub(r"<[^>]+>", "", h) for head in heads for h in re.findall(r"<th[^>]*>.*?</th>", head)
    ]


def _md_tables(md: str) -> list[list[list[str]]]:
    """Each Markdown table as rows of cells (the rule line left out)."""
    tables, current = [], []
    for line in md.splitlines() + [""]:
        if line.startswith("|"):
            if not set(line) <= set("|-: "):
                current.append([c.strip() for c in line.strip().strip("|").split(" | ")])
        elif current:
            tables.append(current)
            current = []
    return tables


def test_headers_are_words_with_units_never_column_names(page):
    _, _, md, html = page
    headers = _html_headers(html) + [h for t in _md_tables(md) for h in t[0]]
    assert headers
    raw = [c for c in COLUMNS if "_" in c]
    for header in headers:
        assert not any(name in header for name in raw), header
        assert "_m" not in header and "ci_low" not in header
    assert "Landing error, mm" in headers and "Success (95 % CI)" in headers


def test_one_table_per_scenario_with_the_paper_only_beside_the_paper_scenario(page):
    _, table, md, html = page
    assert html.count("<table") == 2 and len(_md_tables(md)) == 2
    # Scenarios in their fixed order (paper first) whatever order the runs came in.
    assert html.index("<h2>Paper scenario") < html.index("<h2>Realistic scenario")
    paper, realistic = _md_tables(md)
    assert "Paper landing error, mm" in paper[0] and "Paper RMSE, mm" in paper[0]
    assert not any("Paper" in h for h in realistic[0])
    # In the CSV too: the paper flew its own setting only.
    assert table.loc[table["scenario"] == "realistic", "paper_landing_error_m"].isna().all()
    paper_rows = table[(table["scenario"] == "paper") & (table["controller"] == "capf-improved")]
    assert list(paper_rows["paper_rmse_m"]) == [0.0294, 0.0758]  # light, severe
    assert len(paper) - 1 == len(table[table["scenario"] == "paper"]) == 8
    # capf-improved's paper values in light wind: Table 4's 0.014 m and 0.0294 m.
    row = next(r for r in paper[1:] if r[:2] == ["capf-improved", "light"])
    assert row[paper[0].index("Paper landing error, mm")] == "14.0"
    assert row[paper[0].index("Paper RMSE, mm")] == "29.4"


def test_controllers_in_the_fixed_order_and_oracle_labelled_a_bound(page):
    _, table, md, html = page
    assert order_controllers(CONTROLLERS) == ORDER
    for t in _md_tables(md):
        for wind in ("light", "severe"):
            names = [r[0] for r in t[1:] if r[1] == wind]
            assert names == [controller_label(c) for c in ORDER]
    assert names[-1] == "oracle (bound)"
    assert html.count("oracle (bound)") >= 4  # every row of both tables
    bound_rows = re.findall(r"<tr class='bound'>(.*?)</tr>", html)
    assert len(bound_rows) == 4 and all("oracle (bound)" in r for r in bound_rows)
    assert "sees the future" in html


def test_success_is_a_percentage_with_the_wilson_range_rounded_outwards():
    # 98 of 100 (Wilson 1927, z = 1.96): 0.92999 to 0.99450, shown as whole percent
    # outwards; a naive rounding would say 93.
    z = 1.959963984540054
    p, n = 0.98, 100
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    assert (centre - half, centre + half) == pytest.approx((0.92999, 0.99450), abs=1e-5)
    assert success(p, centre - half, centre + half) == "98 % (92\u2013100)"
    assert success(1.0, 0.963, 1.0) == "100 % (96\u2013100)"
    assert success(float("nan"), 0.1, 0.2) == ""


def test_table_success_cells_are_percentages(page):
    _, _, md, _ = page
    paper = _md_tables(md)[0]
    col = paper[0].index("Success (95 % CI)")
    cells = [r[col] for r in paper[1:]]
    assert all(re.fullmatch(r"\d{1,3} % \(\d{1,3}\u2013\d{1,3}\)", c) for c in cells), cells
    lqr = next(r for r in paper[1:] if r[:2] == ["lqr", "light"])
    assert lqr[col].startswith("92 % (")  # 11 of 12 landed


def test_every_numeric_column_has_one_precision(page):
    _, _, md, _ = page
    for t in _md_tables(md):
        for j, header in enumerate(t[0]):
            if header in ("Controller", "Wind", "Runs") or "Success" in header:
                continue
            decimals = {
                len(x.split(".")[1]) if "." in x else 0
                for r in t[1:]
                for x in re.findall(r"\d+(?:\.\d+)?", r[j])
            }
            assert len(decimals) <= 1, (header, decimals)


def test_number_formats_use_a_real_minus_and_ranges():
    assert number(-0.0123, 3) == "\u22120.012"
    assert number(-0.00001, 1, signed=True) == "0.0"  # rounds to zero: no sign
    assert difference(0.0003, -0.0007, 0.0013, 1, 1000.0) == "+0.3 (\u22120.7 to +1.3)"
    assert difference(0.26, float("nan"), float("nan"), 1) == "+0.3"  # no interval: the mean
    assert difference(float("nan"), 0.0, 1.0, 1) == ""


def _boxes(ax):
    return [p for p in ax.patches if p.get_gid()]


def test_every_figure_draws_each_controller_in_its_one_colour():
    runs = _runs()
    paper = runs[runs["scenario"] == "paper"]
    figures = [
        plot_cell_metrics(paper),
        [plot_touchdown_scatter(paper)],
        [plot_step_times(paper)],
    ]
    seen: dict[str, set] = {c: set() for c in CONTROLLERS}
    for axes in figures:
        for ax in np.atleast_1d(axes):
            for artist in [*_boxes(ax), *ax.collections]:
                gid = artist.get_gid()
                if not gid:
                    continue
                c = gid.split("|")[0]
                if c == "oracle":  # a bound: hatched, black edges
                    edge = artist.get_edgecolor()
                    edge = edge[0] if np.ndim(edge) == 2 else edge
                    if hasattr(artist, "get_hatch") and artist in ax.patches:
                        assert artist.get_hatch() == "///"
                        assert to_rgb(edge) == to_rgb("#000000")
                    continue
                face = artist.get_facecolor()
                face = face[0] if np.ndim(face) == 2 else face
                seen[c].add(tuple(np.round(to_rgb(face), 6)))
    # Each controller in one colour across the figures: a built-in in its palette entry,
    # no two controllers alike.
    for c in CONTROLLERS:
        if c != "oracle":
            assert seen[c] == {tuple(np.round(to_rgb(controller_colour(c)), 6))}, c
    assert seen["lqr"] == {tuple(np.round(to_rgb(PALETTE["lqr"]), 6))}
    assert seen["capf-improved"] == {tuple(np.round(to_rgb(PALETTE["capf-improved"]), 6))}
    assert len({next(iter(seen[c])) for c in CONTROLLERS if c != "oracle"}) == 3
    assert len(set(PALETTE.values())) == len(PALETTE)  # no two built-ins share a colour
    assert [controller_colour(c) for c in PALETTE] == list(PALETTE.values())
    legend = figures[0][0].figure.legends[0]
    assert [t.get_text() for t in legend.get_texts()] == [controller_label(c) for c in ORDER]


def test_the_step_time_axis_is_in_ms_with_plain_tick_labels():
    ax = plot_step_times(_runs())
    ax.figure.canvas.draw()
    labels = [t.get_text() for t in ax.get_yticklabels() if t.get_text()]
    assert "ms" in ax.get_ylabel()
    assert labels and all(re.fullmatch(r"[0-9.]+", s) for s in labels), labels
    assert "0.5" in labels or "1" in labels


def _mm(value_m: float, signed: bool = False) -> str:
    """A length in m as the report shows it: mm at 0.1 mm, a real minus sign."""
    text = f"{value_m * 1e3:+.1f}" if signed else f"{value_m * 1e3:.1f}"
    return text.replace("-", "\u2212")


def test_one_rows_length_cells_are_the_runs_in_mm_by_hand():
    """lqr, realistic scenario, severe wind (run 0 crashed): landing error and RMSE over
    its 11 landings, and the paired differences against capf-improved over the same runs
    with Student's t interval, all from the runs built here, formatted by hand in mm."""
    runs = _runs()
    cell = runs[(runs["scenario"] == "realistic") & (runs["wind"] == "severe")]
    lqr = cell[(cell["controller"] == "lqr") & (cell["status"] == "landed")].set_index("run")
    ref = cell[cell["controller"] == "capf-improved"].set_index("run").loc[lqr.index]
    assert len(lqr) == 11
    le, rmse = lqr["landing_error_m"].to_numpy(), lqr["rmse_m"].to_numpy()
    expected = {
        "Landing error, mm (mean ± sd)": f"{_mm(le.mean())} \u00b1 {_mm(le.std(ddof=1))}",
        "RMSE, mm (mean)": _mm(rmse.mean()),
    }
    for name, column in (("landing error", "landing_error_m"), ("RMSE", "rmse_m")):
        d = lqr[column].to_numpy() - ref[column].to_numpy()
        half = student_t.ppf(0.975, d.size - 1) * d.std(ddof=1) / math.sqrt(d.size)
        ends = f"{_mm(d.mean() - half, True)} to {_mm(d.mean() + half, True)}"
        expected[f"Δ {name} vs capf-improved, mm (95 % CI)"] = f"{_mm(d.mean(), True)} ({ends})"
    table = table4(runs, seed=1, interval="t")
    realistic = _md_tables(markdown_report(table))[1]
    row = next(r for r in realistic[1:] if r[:2] == ["lqr", "severe"])
    got = {h: row[realistic[0].index(h)] for h in expected}
    # A difference that survives Holm's correction over the table is marked "*".
    stats = table[(table["scenario"] == "realistic") & (table["controller"] == "lqr")
                  & (table["wind"] == "severe")].iloc[0]  # fmt: skip
    for name, key in (("landing error", "landing_error"), ("RMSE", "rmse")):
        header = f"Δ {name} vs capf-improved, mm (95 % CI)"
        assert got[header].endswith("*") == (stats[f"{key}_diff_p_holm"] < 0.05)
        got[header] = got[header].removesuffix("*")
    assert got == expected
    # The lengths are centimetres, so m, or an sd left in m, would read differently.
    assert 5 < le.mean() * 1e3 < 500 and 1 < le.std(ddof=1) * 1e3
