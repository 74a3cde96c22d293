"""What the sampling controllers (the CAPF and MPPI) share besides the rollout: the modes of
the input constraints, the particle count from which a solve uses every core, and the
temperature's adaptation to a target effective sample size."""

from __future__ import annotations

import numba

__all__ = [
    "INPUTS_HARD",
    "INPUTS_SOFT",
    "PARALLEL_MIN_PARTICLES",
    "adapt_temperature",
    "uses_threads",
]

INPUTS_SOFT = 0  # input limits through the barrier, like the state constraints
INPUTS_HARD = 1  # every move projected onto the box-and-increment set (Eq. 36)

# Threads pay off only for large particle sets (a parallel region has a fixed cost of the
# order of the serial step at N = 50; benchmarks/bench_capf.py).
PARALLEL_MIN_PARTICLES = 128


def uses_threads(count: int) -> bool:
    """Whether a solve of ``count`` particles or samples runs on several threads: from
    :data:`PARALLEL_MIN_PARTICLES` on, and only where the calling thread may use more than
    one (a campaign flies each run on one: :func:`~carrier_landing.campaign.runner.
    one_thread`, so that its workers do not contend for the cores)."""
    return count >= PARALLEL_MIN_PARTICLES and numba.get_num_threads() > 1


def adapt_temperature(temperature: float, ess_fraction: float, target: float) -> float:
    """The next ``lambda`` towards a target effective-sample-size fraction:
    ``lambda sqrt(target / max(ESS / N, 1e-3))``, kept in ``[1e-9, 1e9]``.

    It raises ``lambda`` when too few samples carry weight and lowers it otherwise (the
    square root: half the step in ``log lambda`` that would match the ratio at once).
    """
    ratio = target / max(ess_fraction, 1e-3)
    return min(max(temperature * ratio**0.5, 1e-9), 1e9)
