"""The report of a campaign: ``table4.csv`` (every statistic, machine-readable),
``table4.md`` and ``report.html`` (one table per scenario, headers with units, the paper's
Table 4 beside ours, figures coloured by controller). The statistics are
:func:`carrier_landing.campaign.compare.compare`'s; ``docs/reproduction.md`` says how to
look at the page in a headless browser.
"""

from __future__ import annotations

import base64
import html
import io
from pathlib import Path

import numpy as np
import pandas as pd

from carrier_landing.campaign.compare import CARRIER_COLUMNS, PAIRED_METRICS, REFERENCE, compare
from carrier_landing.campaign.tables import (
    FLEET_FIGURES,
    carrier_columns,
    display_rows,
    has_bound,
    has_carrier_count,
    markdown_carrier_table,
    markdown_summary_table,
    markdown_table,
    scenario_title,
)
from carrier_landing.config.loading import SCENARIOS
from carrier_landing.environment.wind import WIND_SCALE_NAMES
from carrier_landing.output import write_text
from carrier_landing.plots.campaign import (
    BOUND_COLOUR,
    controller_colour,
    is_non_causal,
    order_controllers,
)

# Chen, Xu & Wang (2024), "An Advanced Control Method for Aircraft Carrier Landing of UAV
# Based on CAPF-NMPC", Aerospace 11(8):656, Table 4: landing error and RMSE in m ("nlmpc",
# MATLAB's, is our nmpc-ipopt). The paper flies its own setting only: the paper scenario.
PAPER_TABLE4 = {
    ("nmpc-ipopt", "light"): (0.104, 0.0988),
    ("nmpc-ipopt", "moderate"): (0.0984, 0.1594),
    ("nmpc-ipopt", "severe"): (0.129, 0.373),
    ("capf", "light"): (0.046, 0.0384),
    ("capf", "moderate"): (0.072, 0.0677),
    ("capf", "severe"): (0.058, 0.1017),
    ("capf-improved", "light"): (0.014, 0.0294),
    ("capf-improved", "moderate"): (0.0632, 0.0619),
    ("capf-improved", "severe"): (0.026, 0.0758),
}
PAPER_SCENARIO = "paper"
PAPER_CITATION = (
    "Chen, Xu &amp; Wang (2024), <i>An Advanced Control Method for Aircraft Carrier Landing "
    "of UAV Based on CAPF&ndash;NMPC</i>, Aerospace 11(8):656, Table 4"
)
WIND_ORDER = list(WIND_SCALE_NAMES)
COLUMNS = [
    "scenario", "controller", "wind", "reference",
    "runs", "errors", "landed", "wave_offs", "crashes", "other_failures",
    "success_rate", "success_ci_low", "success_ci_high",
    "landing_error_mean_m", "landing_error_std_m", "rmse_mean_m", "rmse_std_m",
    "paper_landing_error_m", "paper_rmse_m",
    "tracking_cost_mean", "tracking_cost_std",
    "paired_runs", "succeeded_only_controller", "succeeded_only_reference", "mcnemar_p",
    "mcnemar_p_holm", "pairs",
    *(f"{name}_{part}{unit}" for name, (_, unit) in PAIRED_METRICS.items()
      for part in ("pair_mean", "reference_pair_mean", "diff", "diff_ci_low", "diff_ci_high")),
    *(f"{name}_diff_p{holm}" for name in PAIRED_METRICS for holm in ("", "_holm")),
    "touchdown_dispersion_mean_m", "touchdown_dispersion_std_m",
    "n_z_std_mean_g", "n_z_min_median_g", "n_z_max_median_g", "n_z_min_g", "n_z_max_g",
    "control_tv_delta_e_mean_rad", "control_tv_delta_t_mean",
    "step_time_mean_ms", "step_time_p95_ms", "step_time_max_ms",
    "sees",
    *CARRIER_COLUMNS,
]  # fmt: skip


def table4(
    runs: pd.DataFrame, seed: int = 0, reference: str = REFERENCE, interval: str = "bca"
) -> pd.DataFrame:
    """Every statistic of every scenario, controller and wind (:data:`COLUMNS`; the
    definitions: :mod:`carrier_landing.campaign.compare`), with the paper's Table 4 values
    on the paper scenario's rows; ordered by scenario, wind and controller (the report's
    fixed order, a non-causal bound last)."""
    table = compare(runs, reference=reference, seed=seed, interval=interval)
    paper = [
        PAPER_TABLE4.get((c, w), (np.nan, np.nan)) if s == PAPER_SCENARIO else (np.nan, np.nan)
        for s, c, w in table[["scenario", "controller", "wind"]].itertuples(index=False)
    ]
    table["paper_landing_error_m"] = [p[0] for p in paper]
    table["paper_rmse_m"] = [p[1] for p in paper]
    scenario_rank = {s: i for i, s in enumerate([*SCENARIOS, *sorted(set(table["scenario"]))])}
    controller_rank = {c: i for i, c in enumerate(order_controllers(table["controller"]))}
    keys = pd.DataFrame(
        {
            "s": table["scenario"].map(scenario_rank),
            "w": table["wind"].map({w: i for i, w in enumerate(WIND_ORDER)}),
            "c": table["controller"].map(controller_rank),
        }
    )
    order = keys.sort_values(["s", "w", "c"], kind="stable").index
    return table.loc[order, COLUMNS].reset_index(drop=True)


def scenarios_of(table: pd.DataFrame) -> list[str]:
    return list(dict.fromkeys(table["scenario"]))


def markdown_report(table: pd.DataFrame) -> str:
    """``table4.md``: one section and table per scenario."""
    parts = []
    for scenario in scenarios_of(table):
        rows = table[table["scenario"] == scenario]
        parts.append(f"## {scenario_title(scenario)}\n")
        if has_carrier_count(rows) and "tracking_cost_mean" in rows.columns:
            parts.append("### Summary (the verdict's columns)\n")
            parts.append(markdown_summary_table(rows))
            parts.append("### Every column\n")
        parts.append(markdown_table(rows, with_paper=scenario == PAPER_SCENARIO))
        if scenario == PAPER_SCENARIO:
            parts.append("Paper: " + html.unescape(PAPER_CITATION).replace("<i>", "*")
                         .replace("</i>", "*") + " (a single value per cell).\n")  # fmt: skip
        if has_carrier_count(rows):
            parts.append("### What a carrier counts\n")
            parts.append(markdown_carrier_table(rows))
            parts.append(FLEET_FIGURES + "\n")
    return "\n".join(parts)


def _controller_cell(name: str, label: str) -> str:
    bound = is_non_causal(name)
    style = (
        f"background:repeating-linear-gradient(45deg,{BOUND_COLOUR} 0 2px,#fff 2px 4px)"
        if bound
        else f"background:{controller_colour(name)}"
    )
    return f"<span class='sw' style='{style}'></span>{html.escape(label)}"


def _header(cols) -> str:
    """Two header rows: a group over the columns that share it, a lone header over both."""
    top, bottom, i = [], [], 0
    while i < len(cols):
        group = cols[i].group
        if not group:
            top.append(f"<th rowspan='2'>{html.escape(cols[i].sub)}</th>")
            i += 1
            continue
        span = 1
        while i + span < len(cols) and cols[i + span].group == group:
            span += 1
        top.append(f"<th colspan='{span}' class='grp'>{html.escape(group)}</th>")
        bottom.extend(f"<th>{html.escape(c.sub)}</th>" for c in cols[i : i + span])
        i += span
    return f"<tr>{''.join(top)}</tr><tr>{''.join(bottom)}</tr>"


def html_table(table: pd.DataFrame, with_paper: bool, carrier: bool = False) -> str:
    """One scenario's table (``carrier``: its carrier count): a group row per wind, the
    controller's colour beside its name, a non-causal bound in italics on grey (class
    ``bound``)."""
    if carrier:
        cols = carrier_columns()
        rows = [[c.cell(row) for c in cols] for _, row in table.iterrows()]
    else:
        cols, rows = display_rows(table, with_paper)
    keep = [i for i, c in enumerate(cols) if c.sub != "Wind"]
    body, wind = [], None
    for (_, row), cells in zip(table.iterrows(), rows, strict=True):
        if row["wind"] != wind:
            wind = row["wind"]
            body.append(f"<tr class='group'><th colspan='{len(keep)}'>{wind} wind</th></tr>")
        tds = []
        for i in keep:
            text = html.escape(cells[i])
            if cols[i].sub == "Controller":
                text = _controller_cell(row["controller"], cells[i])
            elif cols[i].group.startswith("Δ") and " (" in cells[i]:
                mean, ci = cells[i].split(" (", 1)  # the interval under the mean
                text = f"{html.escape(mean)}<span class='ci'>{html.escape(ci[:-1])}</span>"
            tds.append(f"<td class='{'num' if cols[i].numeric else 'txt'}'>{text}</td>")
        bound = " class='bound'" if is_non_causal(row["controller"]) else ""
        body.append(f"<tr{bound}>{''.join(tds)}</tr>")
    head = _header([cols[i] for i in keep])
    return f"<table><thead>{head}</thead><tbody>{''.join(body)}</tbody></table>"


def _figure_png(fig) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return base64.b64encode(buf.getvalue()).decode("ascii")


def _figures(runs: pd.DataFrame) -> list[tuple[str, str]]:
    """``(caption, base64 PNG)`` of one scenario's figures."""
    from carrier_landing.plots.campaign import (
        plot_cell_metrics,
        plot_step_times,
        plot_touchdown_scatter,
    )

    out = []
    for caption, fn in (
        ("Landing error, RMSE and n_z std per controller and wind (log axes)", plot_cell_metrics),
        ("Touchdown points", plot_touchdown_scatter),
        ("Median step time of each run, all winds (log axis, ms)", plot_step_times),
    ):
        axes = fn(runs)
        out.append((caption, _figure_png(np.asarray(axes).ravel()[0].figure)))
    return out


STYLE = """
body{font-family:system-ui,'DejaVu Sans',sans-serif;margin:1.2em 1.5em;color:#222;
  font-size:14px;max-width:1400px}
h1{font-size:1.5em;margin:.2em 0} h2{font-size:1.2em;margin:1.4em 0 .4em}
.meta,.notes{color:#444;max-width:75em} .notes{font-size:12.5px}
.scroll{overflow-x:auto}
table{border-collapse:collapse;font-size:12px;font-variant-numeric:tabular-nums}
th,td{border-bottom:1px solid #ddd;padding:2px 5px} thead th{background:#eef1f4;
  vertical-align:bottom;text-align:center;font-weight:600;max-width:10em}
thead th.grp{border-bottom:1px solid #aab}
td.num{text-align:right;white-space:nowrap} td.txt{white-space:nowrap}
td .ci{display:block;font-size:11px;color:#666;line-height:1.1}
tr.group th{text-align:left;background:#fafafa;font-weight:600;padding-top:6px}
tr.bound td{font-style:italic;background:#f1f1f1;color:#555}
.sw{display:inline-block;width:.8em;height:.8em;margin-right:.4em;vertical-align:-1px;
  border:1px solid #555}
figure{margin:.8em 0} img{max-width:100%} figcaption{font-size:12.5px;color:#444}
.row{display:flex;flex-wrap:wrap;gap:1em;align-items:flex-start}
"""

NOTES = (
    "Success: landed of the runs flown (errors left out), Wilson 95 % interval, ends "
    "rounded outwards. Landing error, RMSE and touchdown point: over landings. "
    "&Delta;: controller minus {ref}, paired on the run index (the same seed, hence the "
    "same sea, gusts and sensor noise), over the runs both landed, mean and 95 % interval "
    "(BCa bootstrap from 20 pairs, Student's t below). n_z, control total variation (TV) "
    "and step time: over the runs flown (mean over runs; n_z min / max: the lowest and "
    "highest of any run)."
)


CARRIER_NOTES = (
    "Over the runs flown: the boarding rate is traps per pass; each outcome's count with the "
    "Wilson 95 % interval of its rate (docs/landing.md gives the rules); wires as a share "
    "of the traps; the hook (the aircraft's point) over the moving ramp."
)


def _section(name: str, table: pd.DataFrame, runs: pd.DataFrame) -> list[str]:
    rows = table[table["scenario"] == name]
    with_paper = name == PAPER_SCENARIO
    ref = rows["reference"].iloc[0] if len(rows) else REFERENCE
    out = [f"<section id='{html.escape(name)}'><h2>{html.escape(scenario_title(name))}</h2>"]
    out.append(f"<div class='scroll'>{html_table(rows, with_paper)}</div>")
    notes = NOTES.format(ref=html.escape(ref))
    if with_paper:
        notes += f" Paper: {PAPER_CITATION} (one value per cell, no spread given)."
    if has_bound(rows):
        notes += " A controller marked (bound) sees the future deck and gusts: not a competitor."
    out.append(f"<p class='notes'>{notes}</p>")
    if has_carrier_count(rows):
        out.append("<h3>What a carrier counts</h3>")
        out.append(f"<div class='scroll'>{html_table(rows, with_paper, carrier=True)}</div>")
        out.append(f"<p class='notes'>{CARRIER_NOTES} {html.escape(FLEET_FIGURES)}</p>")
    figures = _figures(runs[runs["scenario"] == name]) if len(runs) else []
    for i, (caption, png) in enumerate(figures):
        if i == 1:
            out.append("<div class='row'>")
        out.append(
            f"<figure><img alt='{html.escape(caption)}' src='data:image/png;base64,{png}'/>"
            f"<figcaption>{html.escape(caption)}</figcaption></figure>"
        )
    out.append("</div></section>" if len(figures) > 1 else "</section>")
    return out


def html_report(table: pd.DataFrame, runs: pd.DataFrame, spec: dict) -> str:
    """``report.html``: a header, then per scenario its table, notes and figures."""
    errors = int((runs["status"] == "error").sum()) if len(runs) else 0
    scenarios = scenarios_of(table)
    meta = (
        f"Controllers {html.escape(', '.join(spec.get('controllers', [])))}; winds "
        f"{html.escape(', '.join(spec.get('winds', [])))}; scenarios "
        f"{html.escape(', '.join(scenarios))}; {spec.get('runs')} runs per cell; seed "
        f"{spec.get('seed')}; {len(runs)} runs on disk ({errors} errors)."
    )
    body = [
        "<!doctype html><html lang='en'><head><meta charset='utf-8'>",
        "<meta name='viewport' content='width=device-width'>",
        f"<title>carrier_landing campaign report</title><style>{STYLE}</style></head><body>",
        "<h1>Campaign report</h1>",
        f"<p class='meta'>{meta}</p>",
    ]
    for name in scenarios:
        body.extend(_section(name, table, runs))
    body.append("</body></html>")
    return "\n".join(body)


def write_report(directory: str | Path, runs: pd.DataFrame, spec: dict) -> list[Path]:
    """Write ``table4.csv``, ``table4.md`` and ``report.html`` into the campaign folder."""
    directory = Path(directory)
    if "scenario" not in runs.columns:
        runs = runs.assign(scenario=PAPER_SCENARIO)
    runs = runs.assign(scenario=runs["scenario"].fillna(PAPER_SCENARIO))
    table = table4(runs, seed=int(spec.get("seed") or 0))
    paths = [directory / "table4.csv", directory / "table4.md", directory / "report.html"]
    write_text(table.to_csv(index=False), paths[0])
    write_text(markdown_report(table), paths[1])
    write_text(html_report(table, runs, spec), paths[2])
    return paths
