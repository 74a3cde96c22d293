"""The deck-compensated glide slope, paper Eq. (7), written once for every user.

``h_ref(x) = (x_d - x) tan(gamma_ref) + z_d``: the straight line through the ideal landing
point ``x_d``, raised by the deck heave ``z_d`` (measured, or predicted by the
reference-trajectory module). With ``z_d = 0`` it is the undisturbed slope the run starts on.
The NMPC cost, the wave-off monitor and the metrics all call :func:`glide_slope_height`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from numba.extending import register_jitable

from carrier_landing.vecmath import INLINE_OPTIONS


class GlideSlope(NamedTuple):
    """The line of Eq. (7): landing point ``x_d`` and ``tan(gamma_ref)`` (``gamma_ref < 0``
    descends, so ``tan_gamma_ref > 0`` here as in the paper's ``tan(-gamma)`` reading).

    :class:`~carrier_landing.control.problem.ProblemParams` carries the same two fields,
    so either can be passed where a glide slope is expected.
    """

    x_land_m: float
    tan_gamma_ref: float

    @classmethod
    def from_degrees(cls, glide_slope_deg: float, x_land_m: float = 0.0) -> GlideSlope:
        """The slope descending at ``glide_slope_deg`` (negative, e.g. -3.5) onto ``x_d``."""
        return cls(x_land_m, math.tan(-math.radians(glide_slope_deg)))


@register_jitable(**INLINE_OPTIONS)
def glide_slope_height(x_m, deck_heave_m, slope):
    """Deck-compensated glide slope, paper Eq. (7): ``(x_d - x) tan(gamma) + z_d``.

    The line is continued past the landing point (below the deck) rather than levelled
    off: a carrier approach has no flare, and a level reference beyond ``x_d`` would make a
    controller whose horizon reaches past ``x_d`` flare early.
    """
    return (slope.x_land_m - x_m) * slope.tan_gamma_ref + deck_heave_m
