"""The vocabularies of a run's result, declared once: its statuses, the fields of
``summary.json`` and the flat row a campaign stores for it.

The closed loop writes summaries with these fields, the campaign flattens them into rows
with :func:`flatten_summary`, the store derives its Parquet schema from :data:`RUN_ROW`,
and the report reads the same names.
"""

from __future__ import annotations

from enum import StrEnum
from typing import Any


class Status(StrEnum):
    """How a run ended (``docs/landing.md`` gives each rule)."""

    LANDED = "landed"
    WAVE_OFF = "wave_off"
    CRASHED = "crashed"
    DIVERGED = "diverged"
    SOLVER_FAILED = "solver_failed"
    TIMEOUT = "timeout"
    ERROR = "error"  # the controller's step raised (the loop), or anything in a campaign run


STATUSES = tuple(s.value for s in Status)


class Outcome(StrEnum):
    """What a carrier counts of a pass (``docs/landing.md``; the ship's wires and ramp)."""

    TRAP = "trap"  # the hook caught a wire
    BOLTER = "bolter"  # the hook touched down forward of the last wire, or never touched
    WAVE_OFF = "wave_off"  # the wave-off monitor sent the aircraft round before contact
    RAMP_STRIKE = "ramp_strike"  # below the ramp as it passed it, or contact aft of it
    HARD_LANDING = "hard_landing"  # contact sink rate above the gear limit
    CRASH = "crash"  # any other crash (pitch limit, the sea, contact while climbing out)
    NONE = "none"  # the pass did not end (timeout, diverged, solver failed, error)


OUTCOMES = tuple(o.value for o in Outcome)

# The fields of a run summary in their order, with the type of each value (``float``
# values may be ``None``: not defined for this run). A nested field lists its sub-fields and
# the flat column name each gets in a campaign row.
SUMMARY_FIELDS: tuple[tuple[str, Any], ...] = (
    ("controller", str),
    ("wind", str),
    ("seed", int),
    ("scenario", str),
    ("aircraft", str),
    ("status", str),
    ("landing_error_m", float),
    ("vertical_miss_m", float),
    ("touchdown_dispersion_m", float),
    ("rmse_m", float),
    ("tracking_cost", float),  # the shared problem's stage cost on the true flight, mean
    ("sink_rate_mps", float),
    ("hard_constraint_violation", float),
    ("soft_constraint_violation", float),
    (
        "control_total_variation",
        {
            "delta_e_rad": ("control_total_variation_delta_e_rad", float),
            "delta_t": ("control_total_variation_delta_t", float),
        },
    ),
    (
        "step_time_ms",
        {
            "mean": ("step_time_mean_ms", float),
            "p50": ("step_time_p50_ms", float),
            "p95": ("step_time_p95_ms", float),
            "max": ("step_time_max_ms", float),
        },
    ),
    ("num_steps", int),
    (
        "loads",
        {
            name: (name, float)
            for name in (
                "n_z_std_g",
                "n_z_min_g",
                "n_z_max_g",
                "elevator_power_above_2hz",
                "elevator_rate_rms_radps",
                "pitch_accel_rms_radps2",
            )
        },
    ),
    ("config", dict),  # the scenario as flown; kept in summary.json, not in campaign rows
    ("version", str),
    ("steady_wind_mps", float),
    (
        "dispersion",
        {
            name: (f"dispersion_{name}", float)
            for name in (
                "initial_x_offset_m",
                "initial_height_offset_m",
                "initial_speed_offset_mps",
                "mass_factor",
                "inertia_factor",
            )
        },
    ),
    ("outcome", str),
    ("wire", int),  # the wire caught, 1 = the aftmost; 0: none
    ("hook_ramp_clearance_m", float),
    (
        "information",  # what the controller sees (simulation.loop.information)
        {
            "state": ("sees_state", str),
            "wind": ("sees_wind", str),
            "deck": ("sees_deck", str),
            "preview_s": ("sees_preview_s", float),
            "actuator_model": ("sees_actuator_model", bool),
            "integral": ("sees_integral", bool),
        },
    ),
    ("wind_over_deck_mps", float),
    ("ship_speed_mps", float),
    ("waveoff_commanded", bool),
    ("waveoff_time_s", float),
    ("waveoff_time_to_go_s", float),  # the time to go when it was commanded
    ("waveoff_reason", str),
    ("deck_observations_dropped", int),
    ("invalid_controls", int),  # steps whose command had a non-finite channel (held)
    ("saturated_controls", int),  # steps whose finite command the actuators limited
    ("error", str),  # "<type>: <message>" of an exception that ended the run, else ""
)
SUMMARY_KEYS = tuple(name for name, _ in SUMMARY_FIELDS)
NOT_IN_ROWS = ("config",)

# Columns a campaign adds to a flattened summary.
CAMPAIGN_FIELDS: tuple[tuple[str, Any], ...] = (
    ("traceback", str),
    ("wall_time_s", float),
)
KEY_FIELDS = ("controller", "wind", "run")


def _row_fields() -> tuple[tuple[str, Any], ...]:
    fields: list[tuple[str, Any]] = [("controller", str), ("wind", str), ("run", int)]
    for name, kind in SUMMARY_FIELDS:
        if name in NOT_IN_ROWS or name in ("controller", "wind"):
            continue
        if isinstance(kind, dict):
            fields.extend(kind.values())
        else:
            fields.append((name, kind))
    return (*fields, *CAMPAIGN_FIELDS)


# The flat row of one campaign run: column name and type, in the store's order.
RUN_ROW: tuple[tuple[str, Any], ...] = _row_fields()
TIMING_FIELDS = (*(col for col, _ in dict(SUMMARY_FIELDS)["step_time_ms"].values()), "wall_time_s")


def flatten_summary(summary: dict[str, Any]) -> dict[str, Any]:
    """One flat campaign row from a run summary (nested fields by their column names; the
    scenario echo dropped). Raises ``KeyError`` naming a field outside :data:`SUMMARY_FIELDS`."""
    kinds = dict(SUMMARY_FIELDS)
    row: dict[str, Any] = {}
    for key, value in summary.items():
        if key not in kinds:
            raise KeyError(f"summary field {key!r} is not in SUMMARY_FIELDS")
        if key in NOT_IN_ROWS:
            continue
        if isinstance(kinds[key], dict):
            for sub, v in value.items():
                row[kinds[key][sub][0]] = v
        else:
            row[key] = value
    return row
