"""Figures of a campaign's runs, and the one palette, order and label of each controller
that every table and figure of a report uses.

A non-causal controller (one that sees the future deck and gusts, e.g. ``oracle``) is a
bound, never a competitor: it is labelled ``"<name> (bound)"``, drawn hatched in black and
ordered last (:func:`is_non_causal`).
"""

from __future__ import annotations

import zlib
from collections.abc import Iterable

import numpy as np
import pandas as pd
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

from carrier_landing.control.registry import is_non_causal  # the report's bound label
from carrier_landing.environment.wind import WIND_SCALE_NAMES
from carrier_landing.plots._axes import new_axes

# The built-in controllers in report order, each with its colour (Okabe & Ito's
# colour-blind-safe set first). Names not listed come after them (by name), in a colour
# picked from FALLBACK_COLOURS by a hash of the name, so it is the same in every figure.
PALETTE: dict[str, str] = {
    "capf-improved": "#0072B2",
    "capf": "#56B4E9",
    "nmpc-ipopt": "#E69F00",
    "nmpc-rti": "#D55E00",
    "acls-pid": "#009E73",
    "lqr": "#CC79A7",
    "mppi": "#8C564B",
    "hold-trim": "#7F7F7F",
    "oracle": "#000000",
}
FALLBACK_COLOURS = ("#17BECF", "#BCBD22", "#9467BD", "#E377C2", "#2F4F4F", "#1F3A93")
BOUND_COLOUR = "#000000"
BOUND_HATCH = "///"


def controller_label(controller: str) -> str:
    """The name shown in tables and legends: ``"oracle (bound)"`` for a non-causal one."""
    return f"{controller} (bound)" if is_non_causal(controller) else controller


def controller_colour(controller: str) -> str:
    """The controller's colour, the same in every figure."""
    if is_non_causal(controller):
        return BOUND_COLOUR
    if controller in PALETTE:
        return PALETTE[controller]
    return FALLBACK_COLOURS[zlib.crc32(controller.encode()) % len(FALLBACK_COLOURS)]


def order_controllers(names: Iterable[str]) -> list[str]:
    """Built-ins in :data:`PALETTE` order, then others by name, non-causal ones last."""
    order = {name: i for i, name in enumerate(PALETTE)}
    return sorted(set(names), key=lambda n: (is_non_causal(n), order.get(n, len(order)), n))


def order_winds(names: Iterable[str]) -> list[str]:
    """Wind scales from calm to severe."""
    present = set(names)
    return [w for w in WIND_SCALE_NAMES if w in present]


def plain_log_axis(ax, axis: str = "y") -> None:
    """A log axis labelled with plain numbers (``0.1, 1, 10``), no ``10^k`` notation."""
    target = ax.yaxis if axis == "y" else ax.xaxis
    target.set_major_locator(LogLocator(base=10.0, subs=(1.0, 2.0, 5.0)))
    target.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    target.set_minor_formatter(NullFormatter())


def _style_box(box, controller: str) -> None:
    box.set_facecolor(controller_colour(controller))
    box.set_alpha(0.85)
    if is_non_causal(controller):
        box.set_hatch(BOUND_HATCH)
        box.set_facecolor("#FFFFFF")
        box.set_edgecolor(BOUND_COLOUR)


def legend_handles(controllers: Iterable[str]) -> list[Patch]:
    """One legend entry per controller in its colour (hatched for a bound)."""
    handles = []
    for c in controllers:
        bound = is_non_causal(c)
        handles.append(
            Patch(
                facecolor="#FFFFFF" if bound else controller_colour(c),
                edgecolor=controller_colour(c),
                hatch=BOUND_HATCH if bound else None,
                label=controller_label(c),
            )
        )
    return handles


FEW_VALUES = 20  # a box of fewer values also shows each value as a dot


def grouped_boxes(
    ax, runs: pd.DataFrame, column: str, controllers, winds, scale: float = 1.0
) -> None:
    """Box plots of ``column`` (times ``scale``): one group per wind, one box per controller
    in its colour, and the values themselves as dots where a box has few. Each box's and
    dots' ``gid`` is ``"<controller>|<wind>"`` (it names them in SVG output)."""
    width = 0.8 / max(1, len(controllers))
    for i, wind in enumerate(winds):
        for j, c in enumerate(controllers):
            cell = runs[(runs["wind"] == wind) & (runs["controller"] == c)]
            if column not in cell.columns:
                continue  # rows of an older schema: nothing to draw
            values = pd.to_numeric(cell[column], errors="coerce").dropna().to_numpy() * scale
            if values.size == 0:
                continue
            position = i - 0.4 + width * (j + 0.5)
            if values.size < FEW_VALUES:
                dots = ax.scatter(
                    np.full(values.size, position), values, s=9, zorder=3,
                    color=controller_colour(c), edgecolors="#222222", linewidths=0.6,
                )  # fmt: skip
                dots.set_gid(f"{c}|{wind}")
            parts = ax.boxplot(
                [values], positions=[position], widths=width * 0.85, patch_artist=True,
                manage_ticks=False, medianprops={"color": "#FFFFFF" if not
                                                 is_non_causal(c) else BOUND_COLOUR},
                flierprops={"markersize": 2.5, "markeredgecolor": controller_colour(c)},
            )  # fmt: skip
            for box in parts["boxes"]:
                _style_box(box, c)
                box.set_gid(f"{c}|{wind}")
    ax.set_xticks(range(len(winds)), [f"{w} wind" for w in winds])
    ax.set_xlim(-0.5, len(winds) - 0.5)
    ax.grid(alpha=0.3, axis="y", which="major")


PANELS = (  # column, title, which runs, scale to the unit of the title
    ("landing_error_m", "Landing error, mm (landings)", "landed", 1000.0),
    ("rmse_m", "RMSE, mm (landings)", "landed", 1000.0),
    ("n_z_std_g", "n_z std, g (flown runs)", "flown", 1.0),
)


def plot_cell_metrics(runs: pd.DataFrame, axes=None):
    """Landing error, RMSE and ``n_z`` std per controller and wind (one scenario's runs):
    three panels of grouped box plots on plain-labelled log axes, one legend."""
    controllers = order_controllers(runs["controller"])
    winds = order_winds(runs["wind"])
    if axes is None:
        axes = new_axes(1, len(PANELS), figsize=(11.0, 3.9), sharex=False)
    axes = np.atleast_1d(axes).ravel()
    for ax, (column, title, which, scale) in zip(axes, PANELS, strict=True):
        subset = runs[runs["status"] == "landed"] if which == "landed" else runs
        flown = subset[subset["status"] != "error"]
        grouped_boxes(ax, flown, column, controllers, winds, scale)
        ax.set_yscale("log")
        plain_log_axis(ax)
        ax.set_title(title, fontsize=10)
    axes[0].figure.legend(
        handles=legend_handles(controllers), loc="outside upper center",
        ncols=min(len(controllers), 10), fontsize=8, frameon=False,
    )  # fmt: skip
    return axes


WIND_MARKERS = dict(zip(WIND_SCALE_NAMES, "o^sDv", strict=False))


def plot_touchdown_scatter(runs: pd.DataFrame, ax=None):
    """Touchdown point (first contact minus ``x_d``) against the signed vertical miss at
    ``x_d``, one colour per controller, one marker per wind; the legend outside."""
    if ax is None:
        ax = new_axes(figsize=(6.2, 3.8))
    controllers, winds = order_controllers(runs["controller"]), order_winds(runs["wind"])
    for c in controllers:
        for wind in winds:
            g = runs[(runs["controller"] == c) & (runs["wind"] == wind)]
            points = ax.scatter(
                pd.to_numeric(g["touchdown_dispersion_m"], errors="coerce"),
                pd.to_numeric(g["vertical_miss_m"], errors="coerce"),
                s=12, marker=WIND_MARKERS.get(wind, "o"), color=controller_colour(c),
                alpha=0.7, label=f"{controller_label(c)}, {wind}",
            )  # fmt: skip
            points.set_gid(f"{c}|{wind}")
    ax.set_xlabel("touchdown point minus x_d, m")
    ax.set_ylabel("vertical miss at x_d, m")
    ax.grid(alpha=0.3)
    markers = [
        Line2D([], [], linestyle="", marker=WIND_MARKERS.get(w, "o"), color="#555555",
               label=f"{w} wind")
        for w in winds
    ]  # fmt: skip
    ax.legend(handles=[*legend_handles(controllers), *markers], fontsize=7, frameon=False,
              loc="center left", bbox_to_anchor=(1.01, 0.5))  # fmt: skip
    return ax


def plot_step_times(runs: pd.DataFrame, ax=None):
    """Each run's median step time, one box per controller, in ms on a log axis with
    plain tick labels (controllers differ by orders of magnitude)."""
    if ax is None:
        ax = new_axes(figsize=(5.4, 3.8))
    controllers = order_controllers(runs["controller"])
    flown = runs[runs["status"] != "error"]
    grouped_boxes(ax, flown.assign(wind="all"), "step_time_p50_ms", controllers, ["all"])
    ax.set_xticks([])
    ax.set_yscale("log")
    plain_log_axis(ax)
    ax.set_ylabel("median step time per run, ms")
    ax.legend(handles=legend_handles(controllers), fontsize=8, loc="center left",
              bbox_to_anchor=(1.01, 0.5), frameon=False)  # fmt: skip
    return ax
