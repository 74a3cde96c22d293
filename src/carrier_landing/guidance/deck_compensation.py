"""When the reference follows the deck: deck-motion compensation as in an ACLS.

The paper feeds the predicted deck heave into the glide slope (Eq. 7) along the whole
approach, so the reference jitters with the sea 2.5 km out. A carrier's automatic landing
system tracks the mean glide path and adds deck-motion compensation only near the ship:
the F/A-18A ACLS adds it about 12.5 s before touchdown (the "10 SEC" discrete of the Mode I
sequence, NAVEDTRA 14030 ch. 9; ``../shared/reference/realism.md`` section 4).

The reference's deck term at horizon step ``t`` is ``w(t_go - t dt) z_pred(t)``, with the
time to go ``t_go = (x_d - x) / x_dot`` from the measured state and the weight

    w = 0 for t_go >= T_engage,   w = 1 for t_go <= T_engage - T_blend,
    w = s^2 (3 - 2 s) between, s = (T_engage - t_go) / T_blend

(a smooth step, so the reference has no jump). ``mode = "always"`` is the paper's reading
(``w = 1`` everywhere).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

COMPENSATION_MODES = ("always", "acls")


class DeckCompensation(NamedTuple):
    """The schedule: ``mode`` (one of :data:`COMPENSATION_MODES`), the landing point, the
    time to go at which compensation starts and how long it takes to phase in."""

    mode: str
    x_land_m: float
    engage_time_s: float
    blend_time_s: float


def smooth_step(s: np.ndarray) -> np.ndarray:
    """``0`` below 0, ``1`` above 1, ``s^2 (3 - 2 s)`` between (C1-continuous)."""
    s = np.clip(s, 0.0, 1.0)
    return s * s * (3.0 - 2.0 * s)


def weights_at(schedule: DeckCompensation, x_m, x_dot_mps, ahead_s=0.0) -> np.ndarray:
    """The weight ``w`` for an aircraft at ``x_m`` closing at ``x_dot_mps``, ``ahead_s``
    later (arrays broadcast: a horizon's steps, or every step of a flown run)."""
    t_go = (schedule.x_land_m - np.asarray(x_m)) / np.maximum(x_dot_mps, 1e-3) - ahead_s
    if schedule.mode == "always":
        return np.ones(np.shape(t_go))
    return smooth_step((schedule.engage_time_s - t_go) / schedule.blend_time_s)


def compensation_weights(
    schedule: DeckCompensation, x_m: float, x_dot_mps: float, dt_s: float, steps: int
) -> np.ndarray:
    """The weight ``w`` at horizon steps ``0 .. steps`` for an aircraft at ``x_m`` closing
    at ``x_dot_mps``."""
    return weights_at(schedule, x_m, x_dot_mps, np.arange(steps + 1) * dt_s)
