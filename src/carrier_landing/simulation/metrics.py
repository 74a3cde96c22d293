"""The metrics of a flown run, from its per-step log (``docs/landing.md``).

* ``landing_error_m``: ``|h - z_d|`` where the aircraft crosses the ideal landing point;
* ``touchdown_dispersion_m``: first-contact ``x`` minus ``x_d``;
* ``rmse_m``: RMS height error to the true deck-compensated glide slope (Eq. 7) over the
  last ``final_window_s`` before ``x_d`` (before the end of the run if ``x_d`` was not reached);
* ``sink_rate_mps``: descent rate relative to the deck at first contact;
* loads (:func:`load_metrics`): normal load factor ``n_z`` std, min and max, the
  fraction of the elevator's power above 2 Hz, RMS elevator rate and pitch acceleration;
* the carrier's count (:func:`carrier_metrics`): the outcome of the pass, the wire caught
  and the hook-to-ramp clearance;
* ``tracking_cost``: the shared NMPC problem's stage cost
  (:func:`~carrier_landing.control.problem.stage_cost_and_margins`: height, speed and
  flight-path errors, pitch rate, control and its increments, with the scenario's weights)
  evaluated on the true flight, the true deck term (the true deck weighted by the run's
  deck-motion compensation schedule), the true wind and the commands, mean per control
  step: the one objective every controller is asked to minimise, and the benchmark's
  score of a flight beside its carrier outcome (``docs/comparison.md``);
* hard-constraint violation (the inputs, Eqs. 13-14) and soft violation (the largest
  normalised state margin, Eqs. 15-21) over the run; control total variation; step times.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from scipy.signal import periodogram

from carrier_landing.aircraft.model import inertial_velocity
from carrier_landing.aircraft.state import STATE_NAMES, X
from carrier_landing.control.problem import stage_cost_and_margins
from carrier_landing.environment.ship import ShipGeometry, wire_engaged
from carrier_landing.guidance.deck_compensation import DeckCompensation, weights_at
from carrier_landing.kernel_cache import njit
from carrier_landing.simulation.schema import Outcome, Status


def _num(value) -> float | None:
    return None if value is None or not np.isfinite(value) else float(value)


def rms_final_error(data: pd.DataFrame, t_land: float, window_s: float) -> float:
    """RMS of ``height_error_m`` over ``[t_end - window_s, t_end]``."""
    t = data["time_s"].to_numpy()
    t_end = t_land if np.isfinite(t_land) else (t[-1] if len(t) else 0.0)
    window = (t >= t_end - window_s) & (t <= t_end)
    errors = data.loc[window, "height_error_m"].to_numpy()
    return float(np.sqrt(np.mean(errors**2))) if errors.size else float("nan")


def total_variation(values: np.ndarray) -> float:
    """``sum |u_{k+1} - u_k|``."""
    return float(np.sum(np.abs(np.diff(values)))) if values.size > 1 else 0.0


def step_time_stats(solve_times_s: np.ndarray) -> dict[str, float | None]:
    """Mean, median, 95th percentile and maximum of the controller's step times, in ms."""
    times_ms = solve_times_s[np.isfinite(solve_times_s)] * 1e3
    if not times_ms.size:
        return {"mean": None, "p50": None, "p95": None, "max": None}
    return {
        "mean": _num(times_ms.mean()),
        "p50": _num(np.percentile(times_ms, 50)),
        "p95": _num(np.percentile(times_ms, 95)),
        "max": _num(times_ms.max()),
    }


# Elevator activity above this frequency is dither, not guidance (the approach's
# glide-path and speed modes are below 1 Hz; the short period of the paper's airframe ~9 Hz).
DITHER_FREQUENCY_HZ = 2.0


def power_fraction_above(values: np.ndarray, dt_s: float, frequency_hz: float) -> float:
    """Fraction of the (mean-removed) signal's power above ``frequency_hz`` (periodogram)."""
    if values.size < 4 or not np.all(np.isfinite(values)):
        return float("nan")
    if np.ptp(values) <= 1e-12 * max(1.0, float(np.abs(values).max())):
        return 0.0  # constant: no power at all (the periodogram would show round-off)
    f, power = periodogram(values, fs=1.0 / dt_s, detrend="constant")
    total = power[f > 0].sum()
    return float(power[f > frequency_hz].sum() / total) if total > 0 else 0.0


def load_metrics(data: pd.DataFrame, dt_s: float) -> dict[str, float | None]:
    """Loads and ride quality over the run: normal load factor spread and extremes, the
    elevator's power above 2 Hz (dither), RMS elevator rate and pitch acceleration."""
    n_z = data["n_z_g"].to_numpy()
    n_z = n_z[np.isfinite(n_z)]
    rate = data["elevator_rate_radps"].to_numpy()
    q_dot = data["pitch_accel_radps2"].to_numpy()
    finite = n_z.size > 0
    return {
        "n_z_std_g": _num(n_z.std()) if finite else None,
        "n_z_min_g": _num(n_z.min()) if finite else None,
        "n_z_max_g": _num(n_z.max()) if finite else None,
        "elevator_power_above_2hz": _num(
            power_fraction_above(data["delta_e_rad"].to_numpy(), dt_s, DITHER_FREQUENCY_HZ)
        ),
        "elevator_rate_rms_radps": _num(np.sqrt(np.nanmean(rate**2))) if rate.size else None,
        "pitch_accel_rms_radps2": _num(np.sqrt(np.nanmean(q_dot**2))) if q_dot.size else None,
    }


@njit(cache=True)
def _stage_costs(states, commands, deck_m, wind, problem):
    """Stage cost of each step: the state reached (row ``k + 1``) with command ``k`` after
    command ``k - 1`` (the first command after itself: no increment)."""
    out = np.empty(states.shape[0] - 1)
    for k in range(out.size):
        previous = commands[k - 1] if k > 0 else commands[0]
        out[k] = stage_cost_and_margins(states[k + 1], commands[k], previous, deck_m[k + 1],
                                        wind[k + 1, 0], wind[k + 1, 1], problem)[0]  # fmt: skip
    return out


def tracking_cost(data: pd.DataFrame, problem, schedule: DeckCompensation) -> float | None:
    """The mean stage cost of the flight (module docstring); ``None`` below two steps. The
    reference is the one the controllers are asked to track: the glide slope with the true
    deck weighted by the run's deck-motion compensation schedule at the true range and
    closing speed (0 far out in an ACLS schedule, ``guidance/deck_compensation.py``)."""
    if len(data) < 2:
        return None
    states = np.ascontiguousarray(data[list(STATE_NAMES)].to_numpy(float))
    commands = np.ascontiguousarray(data[["delta_e_cmd_rad", "delta_t_cmd"]].to_numpy(float))
    wind = np.ascontiguousarray(data[["wind_x_mps", "wind_h_mps"]].to_numpy(float))
    x_dot, _ = inertial_velocity(states.T)
    weights = weights_at(schedule, states[:, X], x_dot)
    deck = np.ascontiguousarray(weights * data["deck_heave_m"].to_numpy(float))
    return _num(np.mean(_stage_costs(states, commands, deck, wind, problem)))


def landing_metrics(data: pd.DataFrame, touchdown, solve_times_s: np.ndarray, window_s: float):
    """The metric fields of a summary from the log and the touchdown monitor's events."""
    miss = touchdown.miss_at_land
    soft = data["state_margin_max"].to_numpy()
    soft = soft[np.isfinite(soft)]
    hard = float(np.nanmax(data["hard_violation"].fillna(0.0))) if len(data) else 0.0
    return {
        "landing_error_m": _num(abs(miss)) if np.isfinite(miss) else None,
        "vertical_miss_m": _num(miss),
        "touchdown_dispersion_m": _num(touchdown.contact_x - touchdown.limits.x_land_m),
        "rmse_m": _num(rms_final_error(data, touchdown.t_land, window_s)),
        "sink_rate_mps": _num(touchdown.contact_sink),
        "hard_constraint_violation": hard,
        "soft_constraint_violation": float(max(0.0, soft.max())) if soft.size else 0.0,
        "control_total_variation": {
            "delta_e_rad": total_variation(data["delta_e_rad"].to_numpy()),
            "delta_t": total_variation(data["delta_t"].to_numpy()),
        },
        "step_time_ms": step_time_stats(solve_times_s),
        "num_steps": int(len(data)),
    }


_UNENDED = (Status.TIMEOUT, Status.DIVERGED, Status.SOLVER_FAILED, Status.ERROR)


def pass_outcome(status: Status, touchdown, ship: ShipGeometry, waved_off: bool) -> Outcome:
    """The carrier's name for a pass, by the first rule that holds: a ramp strike
    (below the ramp as it passed it, or contact aft of it); without contact, a wave-off (the
    monitor's), a crash, a bolter (flew past the wires) or no end; with contact, no end, a
    hard landing (sink rate above the gear limit), a crash (any other crash), else the
    wire the hook caught (a trap) or a bolter; a wave-off whose hook touched the landing
    area counts by its wire too."""
    clearance = touchdown.ramp_clearance
    contact = touchdown.contact_x - touchdown.limits.x_land_m
    if clearance < 0.0 or contact < ship.ramp_x_m:  # nan compares False
        return Outcome.RAMP_STRIKE
    if not math.isfinite(contact):
        if waved_off:
            return Outcome.WAVE_OFF
        if status == Status.CRASHED:
            return Outcome.CRASH
        return Outcome.BOLTER if status == Status.WAVE_OFF else Outcome.NONE
    if status in _UNENDED:
        return Outcome.NONE
    if touchdown.contact_sink > touchdown.limits.max_sink_rate_mps:
        return Outcome.HARD_LANDING
    if status == Status.CRASHED:
        return Outcome.CRASH
    return Outcome.BOLTER if wire_engaged(ship, contact).bolter else Outcome.TRAP


def carrier_metrics(status: Status, touchdown, ship: ShipGeometry, waved_off: bool) -> dict:
    """The summary's ``outcome``, ``wire`` (1-based, 0: none) and hook-to-ramp clearance."""
    outcome = pass_outcome(status, touchdown, ship, waved_off)
    contact = touchdown.contact_x - touchdown.limits.x_land_m
    wire = wire_engaged(ship, contact).wire if outcome == Outcome.TRAP else 0
    return {
        "outcome": str(outcome),
        "wire": int(wire),
        "hook_ramp_clearance_m": _num(touchdown.ramp_clearance),
    }
