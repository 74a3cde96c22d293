"""The comparison table as a person reads it: headers with units, one precision per
column, success as a percentage with its Wilson interval as a range, intervals as ranges,
one table per scenario (Markdown here; HTML in :mod:`carrier_landing.campaign.report`).

Lengths of the landing (landing error, RMSE and their paired differences) are shown in mm
at 0.1 mm, which keeps every digit of the paper's Table 4 (given in m to 0.1 mm); the
touchdown point in m at 0.01 m. Interval ends of a success rate are rounded outwards to
whole percent, so the range shown always contains the interval.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

import pandas as pd

from carrier_landing.campaign.compare import MAX_WIRES
from carrier_landing.plots.campaign import controller_label, is_non_causal

MINUS = "\u2212"  # a typographic minus sign
DASH = "\u2013"  # an en dash: ranges


def _ok(*values) -> bool:
    return all(v is not None and not (isinstance(v, float) and math.isnan(v)) for v in values)


def number(value, decimals: int, signed: bool = False) -> str:
    """``value`` at ``decimals`` places, a real minus sign, ``""`` when missing."""
    if not _ok(value):
        return ""
    text = f"{value:+.{decimals}f}" if signed else f"{value:.{decimals}f}"
    if text.lstrip("+-").strip("0.") == "":  # a value that rounds to zero has no sign
        text = text.lstrip("+-")
    return text.replace("-", MINUS)


def _percent_range(low, high) -> str:
    """``"93-100"``: an interval of a rate in whole percent, ends rounded outwards (so the
    range shown always contains the interval)."""
    return f"{math.floor(low * 100 + 1e-9)}{DASH}{math.ceil(high * 100 - 1e-9)}"


def success(rate, low, high) -> str:
    """``"98 % (93-100)"``: the rate and its interval, ends rounded outwards."""
    if not _ok(rate, low, high):
        return ""
    return f"{rate * 100:.0f} % ({_percent_range(low, high)})"


def mean_sd(mean, sd, decimals: int, scale: float = 1.0) -> str:
    """``"12.1 ± 9.4"`` (the sd left out below two values)."""
    if not _ok(mean):
        return ""
    text = number(mean * scale, decimals)
    return f"{text} \u00b1 {number(sd * scale, decimals)}" if _ok(sd) else text


def difference(mean, low, high, decimals: int, scale: float = 1.0) -> str:
    """``"+0.3 (−0.7 to +1.3)"``: a signed mean and its interval."""
    if not _ok(mean):
        return ""
    text = number(mean * scale, decimals, signed=True)
    if not _ok(low, high):
        return text
    ends = (number(v * scale, decimals, signed=True) for v in (low, high))
    return f"{text} ({' to '.join(ends)})"


def span(low, high, decimals: int) -> str:
    """``"0.62 / 1.41"``: the lowest and the highest."""
    return f"{number(low, decimals)} / {number(high, decimals)}" if _ok(low, high) else ""


def outcomes(row) -> str:
    """``"2 / 0 / 0"``: wave-offs / crashes / other failures (and the errors, if any)."""
    text = f"{row['wave_offs']} / {row['crashes']} / {row['other_failures']}"
    return text + (f"; {row['errors']} errors" if row["errors"] else "")


MM = 1000.0


class Column(NamedTuple):
    """A displayed column: its HTML header (``group`` spans the neighbours that share it;
    ``""``: ``sub`` alone), its Markdown header, the cell of a row, and whether it is a
    number (right-aligned)."""

    group: str
    sub: str
    markdown: str
    cell: Callable[[pd.Series], str]
    numeric: bool = True


def _step_times(r) -> str:
    if not _ok(r["step_time_mean_ms"]):
        return ""
    return f"{number(r['step_time_mean_ms'], 3)} / {number(r['step_time_p95_ms'], 3)}"


def _cell_columns() -> list[Column]:
    """The columns that name a cell: controller, wind and its number of runs."""
    return [
        Column("", "Controller", "Controller", lambda r: controller_label(r["controller"]),
               False),
        Column("", "Wind", "Wind", lambda r: r["wind"], False),
        Column("", "Runs", "Runs", lambda r: str(r["runs"])),
    ]  # fmt: skip


def columns(reference: str, with_paper: bool) -> list[Column]:
    """The displayed columns (the paper's values only where ``with_paper``)."""
    le, rmse, vs = "Landing error, mm", "RMSE, mm", f"Δ vs {reference}, mm (95\u00a0%\u00a0CI)"
    ours = "ours, mean ± sd" if with_paper else "mean ± sd"
    cols = [
        *_cell_columns(),
        Column("", "Success (95\u00a0%\u00a0CI)", "Success (95 % CI)",
               lambda r: success(r["success_rate"], r["success_ci_low"], r["success_ci_high"])),
        Column("", "Wave-off / crash / other", "Wave-off / crash / other", outcomes),
        Column(le, ours, f"{le} ({ours})",
               lambda r: mean_sd(r["landing_error_mean_m"], r["landing_error_std_m"], 1, MM)),
        Column(le, "paper", "Paper landing error, mm",
               lambda r: number(r["paper_landing_error_m"] * MM, 1)),
        Column(rmse, "ours, mean" if with_paper else "mean", f"{rmse} (mean)",
               lambda r: number(r["rmse_mean_m"] * MM, 1)),
        Column(rmse, "paper", "Paper RMSE, mm", lambda r: number(r["paper_rmse_m"] * MM, 1)),
        Column(vs, "landing error", f"Δ landing error vs {reference}, mm (95 % CI)",
               lambda r: paired_cell(r, "landing_error")),
        Column(vs, "RMSE", f"Δ RMSE vs {reference}, mm (95 % CI)",
               lambda r: paired_cell(r, "rmse")),
        Column("Tracking cost", "mean", "Tracking cost (mean)",
               lambda r: number(r["tracking_cost_mean"], 3)),
        Column("Tracking cost", f"Δ vs {reference} (95\u00a0%\u00a0CI)",
               f"Δ tracking cost vs {reference} (95 % CI)",
               lambda r: paired_cell(r, "tracking_cost", "", 1.0, 3)),
        Column("", "Trapped only: this / reference (McNemar p)",
               "Trapped only: this / reference (McNemar p)", trapped_only_cell),
        Column("", "Touchdown x − x_d, m (mean ± sd)", "Touchdown x − x_d, m (mean ± sd)",
               lambda r: mean_sd(r["touchdown_dispersion_mean_m"],
                                 r["touchdown_dispersion_std_m"], 2)),
        Column("n_z, g", "std", "n_z std, g", lambda r: number(r["n_z_std_mean_g"], 3)),
        Column("n_z, g", "min / max, median landing", "n_z min / max (median landing), g",
               lambda r: span(r["n_z_min_median_g"], r["n_z_max_median_g"], 2)),
        Column("Control TV", "elevator, rad", "Elevator TV, rad",
               lambda r: number(r["control_tv_delta_e_mean_rad"], 2)),
        Column("Control TV", "throttle", "Throttle TV",
               lambda r: number(r["control_tv_delta_t_mean"], 1)),
        Column("", "Step time, ms (mean / p95)", "Step time, ms (mean / p95)", _step_times),
        Column("", "Sees", "Sees (state · wind · deck preview · lags · integral)",
               lambda r: r["sees"] if isinstance(r.get("sees"), str) else "", False),
    ]  # fmt: skip
    return [c for c in cols if with_paper or c.sub != "paper"]


# Marks a paired difference or a McNemar test whose Holm-adjusted p-value (the whole table
# one family, carrier_landing.campaign.compare) is below this.
HOLM_LEVEL = 0.05
HOLM_MARK = "*"


def _holm_mark(row, column: str) -> str:
    p = row.get(f"{column}_holm")
    return HOLM_MARK if _ok(p) and p < HOLM_LEVEL else ""


def paired_cell(row, name: str, unit: str = "_m", scale: float = MM, decimals: int = 1) -> str:
    """A row's paired difference of ``name`` with its interval and Holm mark."""
    if row["controller"] == row["reference"]:
        return "reference"
    text = difference(*row[[f"{name}_diff{unit}", f"{name}_diff_ci_low{unit}",
                            f"{name}_diff_ci_high{unit}"]], decimals, scale)  # fmt: skip
    return text + _holm_mark(row, f"{name}_diff_p") if text else text


def display_rows(table: pd.DataFrame, with_paper: bool) -> tuple[list[Column], list[list[str]]]:
    """The displayed columns and the cells of each row of one scenario's table."""
    reference = table["reference"].iloc[0] if len(table) else ""
    cols = columns(reference, with_paper)
    return cols, [[c.cell(row) for c in cols] for _, row in table.iterrows()]


def _markdown(cols: list[Column], rows: list[list[str]]) -> str:
    lines = ["| " + " | ".join(c.markdown for c in cols) + " |"]
    lines.append("|" + "|".join("---:" if c.numeric else "---" for c in cols) + "|")
    for row in rows:
        lines.append("| " + " | ".join(c.replace("|", "\\|") for c in row) + " |")
    return "\n".join(lines) + "\n"


def markdown_table(table: pd.DataFrame, with_paper: bool) -> str:
    """One scenario's rows as a Markdown table (numbers right-aligned)."""
    return _markdown(*display_rows(table, with_paper))


SCENARIO_TITLES = {
    "paper": "Paper scenario (the paper's literal setting)",
    "realistic": "Realistic scenario (docs/landing.md)",
}


def scenario_title(name: str) -> str:
    return SCENARIO_TITLES.get(name, f"Scenario {name}")


def has_bound(table: pd.DataFrame) -> bool:
    return any(is_non_causal(c) for c in table["controller"])


def _outcome(r, name: str) -> str:
    """``"3 (1–9 %)"``: a count and its rate's Wilson interval, ends rounded outwards."""
    count = r[f"{name}_count"]
    if not _ok(count):
        return ""
    return f"{int(count)} ({_percent_range(r[f'{name}_ci_low'], r[f'{name}_ci_high'])} %)"


def _wires(r) -> str:
    shares = [r[f"wire_{w}_share"] for w in range(1, MAX_WIRES + 1)]
    return " / ".join(f"{v * 100:.0f}" for v in shares) if _ok(*shares) else ""


def carrier_columns() -> list[Column]:
    """The carrier's count (the :data:`~carrier_landing.simulation.schema.Outcome` rates,
    the wires, the hook-to-ramp clearance)."""
    return [
        *_cell_columns(),
        Column("", "Boarding rate (95\u00a0%\u00a0CI)", "Boarding rate (95 % CI)",
               lambda r: success(r["trap_rate"], r["trap_ci_low"], r["trap_ci_high"])),
        Column("Passes (95 % CI of the rate)", "bolter", "Bolters",
               lambda r: _outcome(r, "bolter")),
        Column("Passes (95 % CI of the rate)", "wave-off", "Wave-offs",
               lambda r: _outcome(r, "wave_off")),
        Column("Passes (95 % CI of the rate)", "ramp strike", "Ramp strikes",
               lambda r: _outcome(r, "ramp_strike")),
        Column("Passes (95 % CI of the rate)", "hard landing", "Hard landings",
               lambda r: _outcome(r, "hard_landing")),
        Column("Passes (95 % CI of the rate)", "other", "Crashes / no end",
               lambda r: f"{_outcome(r, 'crash')}; {_outcome(r, 'none')}"),
        Column("", "Wires 1 / 2 / 3 / 4, % of traps", "Wires 1 / 2 / 3 / 4, % of traps",
               _wires),
        Column("Hook-to-ramp clearance, m", "mean / lowest", "Hook-to-ramp clearance, m "
               "(mean / lowest)", lambda r: span(r["ramp_clearance_mean_m"],
                                                  r["ramp_clearance_min_m"], 2)),
    ]  # fmt: skip


def has_carrier_count(table: pd.DataFrame) -> bool:
    return "trap_count" in table.columns and table["trap_count"].notna().any()


def markdown_carrier_table(table: pd.DataFrame) -> str:
    """One scenario's carrier count as a Markdown table."""
    cols = carrier_columns()
    return _markdown(cols, [[c.cell(row) for c in cols] for _, row in table.iterrows()])


# Published figures a carrier's count stands beside (docs/landing.md, "The carrier's count").
FLEET_FIGURES = (
    "Fleet figures: F/A-18E/F touchdowns within ±40 ft of the aim point flown by hand and "
    "±18 ft with Precision Landing Mode over 598 approaches (AOPA Pilot, April 2017, p. 65); "
    "F-35C's first sea trials, 102 traps and 1 bolter, most on the 3-wire and none on the "
    "1-wire (reported 14 Nov 2014); 10 ft (3.0 m) of hook-to-ramp clearance is the LSO "
    "NATOPS minimum."
)


def trapped_only_cell(row) -> str:
    """A row's discordant traps (this / the reference) with the McNemar p and Holm mark."""
    if row["controller"] == row["reference"] or not _ok(row.get("mcnemar_p")):
        return ""
    return (f"{row['succeeded_only_controller']:.0f} / {row['succeeded_only_reference']:.0f} "
            f"(p {row['mcnemar_p']:.2g}){_holm_mark(row, 'mcnemar_p')}")  # fmt: skip


def summary_columns(reference: str) -> list[Column]:
    """The verdict's columns: the carrier's success paired, the tracking cost, RMSE and
    landing error with their paired differences (Holm-marked), loads, control activity,
    step time and what the controller sees."""
    ci = "95\u00a0%\u00a0CI"
    return [
        *_cell_columns(),
        Column("", f"Traps ({ci})", "Traps (95 % CI)",
               lambda r: success(r["trap_rate"], r["trap_ci_low"], r["trap_ci_high"])),
        Column("", f"Trapped only: this / {reference} (McNemar p)",
               f"Trapped only: this / {reference} (McNemar p)", trapped_only_cell),
        Column("Tracking cost", "mean", "Tracking cost",
               lambda r: number(r["tracking_cost_mean"], 3)),
        Column("Tracking cost", f"Δ ({ci})", f"Δ tracking cost ({ci})",
               lambda r: paired_cell(r, "tracking_cost", "", 1.0, 3)),
        Column("RMSE, mm", "mean", "RMSE, mm", lambda r: number(r["rmse_mean_m"] * MM, 1)),
        Column("RMSE, mm", f"Δ ({ci})", f"Δ RMSE, mm ({ci})", lambda r: paired_cell(r, "rmse")),
        Column("Landing error, mm", "mean", "Landing error, mm",
               lambda r: number(r["landing_error_mean_m"] * MM, 1)),
        Column("Landing error, mm", f"Δ ({ci})", f"Δ landing error, mm ({ci})",
               lambda r: paired_cell(r, "landing_error")),
        Column("", "n_z std, g", "n_z std, g", lambda r: number(r["n_z_std_mean_g"], 3)),
        Column("", "Elevator TV, rad", "Elevator TV, rad",
               lambda r: number(r["control_tv_delta_e_mean_rad"], 2)),
        Column("", "Step time, ms (mean / p95)", "Step time, ms (mean / p95)", _step_times),
        Column("", "Sees", "Sees", lambda r: r["sees"] if isinstance(r.get("sees"), str) else "",
               False),
    ]  # fmt: skip


def markdown_summary_table(table: pd.DataFrame) -> str:
    """One scenario's rows in the verdict's columns (:func:`summary_columns`)."""
    cols = summary_columns(table["reference"].iloc[0] if len(table) else "")
    return _markdown(cols, [[c.cell(row) for c in cols] for _, row in table.iterrows()])
