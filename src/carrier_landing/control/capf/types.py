"""The data of the CAPF kernel: its modes, settings, inputs, workspace and info fields.

:func:`carrier_landing.control.capf.kernel.capf_kernel` takes its settings, the inputs of a
solve and its workspace as the NamedTuples below (Numba passes NamedTuples of scalars and
arrays to compiled code) and writes its diagnostics into ``workspace.info`` at the indices
of :data:`INFO`. The kernels compile the mode constants and :data:`INFO` in as constants.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from carrier_landing.control.capf.lanes import LANE_ROWS, whole_lane_blocks

# Modes of the kernel (the integer fields of CapfSettings).
SMOOTHER_GENEALOGY = 0
SMOOTHER_FFBSM = 1
RESAMPLING_SYSTEMATIC = 0
RESAMPLING_MULTINOMIAL = 1
OUTPUT_MEAN = 0
OUTPUT_BEST = 1
PRIOR_TRIM = 0  # i.i.d. Gaussian moves around trim (the traditional CAPF)
PRIOR_INCREMENTAL = 1  # random walk from the parent's move (Eqs. 30-32)


# The names the configuration uses for the string-valued modes.
SMOOTHERS = {"genealogy": SMOOTHER_GENEALOGY, "ffbsm": SMOOTHER_FFBSM}
RESAMPLING = {"systematic": RESAMPLING_SYSTEMATIC, "multinomial": RESAMPLING_MULTINOMIAL}
OUTPUTS = {"mean": OUTPUT_MEAN, "best": OUTPUT_BEST}


class InfoIndex(NamedTuple):
    """Where each diagnostic of a solve sits in ``workspace.info`` (see :data:`INFO`).

    Attributes:
        ess_first_moves: effective sample size of the smoothed first-move weights.
        ess_min: smallest effective sample size of the stage weights.
        distinct_first_moves: first moves whose smoothed weight exceeds 1e-12.
        num_resamples: stages after which the particles were resampled.
        expected_cost: final-weighted mean of the path costs ``sum_t J_t``.
        best_cost: lowest path cost.
        max_state_margin: largest state-constraint margin along the lowest-cost path
            (positive: violated).
        temperature: the ``lambda`` of this solve.
        fallback: 1.0 when every weight vanished and the last control was returned.
        hard_violation: the largest excess of the returned control over the hard input
            limits after ``last_control`` (``problem.control_violation``; 0 with hard
            inputs, where the control is projected; the traditional CAPF's soft estimate
            may exceed them, and its controller saturates it).
    """

    ess_first_moves: int
    ess_min: int
    distinct_first_moves: int
    num_resamples: int
    expected_cost: int
    best_cost: int
    max_state_margin: int
    temperature: int
    fallback: int
    hard_violation: int


INFO = InfoIndex(*range(len(InfoIndex._fields)))
INFO_NAMES: tuple[str, ...] = InfoIndex._fields
NUM_INFO = len(INFO_NAMES)


class CapfSettings(NamedTuple):
    """Kernel settings (see :class:`carrier_landing.config.CapfConfig` for the meanings).

    ``prior``, ``input_constraints``, ``smoother``, ``resampling`` and ``output`` take the
    module's mode constants (``PRIOR_*``, ``INPUTS_*``, ``SMOOTHER_*``, ``RESAMPLING_*``,
    ``OUTPUT_*``); ``parallel`` propagates the particles on all cores;
    ``held_importance_sampling`` skips the resampling that cannot help (no state jitter,
    after the last move, threshold below 1: the weights are accumulated instead, see
    :func:`carrier_landing.control.capf.kernel.resampling_can_help`); ``paired_state_barrier``
    takes the state margins' barrier from the larger margin of each pair, set only where
    that is exact (:func:`~carrier_landing.control.rollout.paired_state_barrier_exact`).
    """

    num_particles: int
    horizon: int
    control_horizon: int
    substeps: int
    prior: int
    input_constraints: int
    smoother: int
    resampling: int
    output: int
    resample_threshold: float
    sampling_std_e: float
    sampling_std_t: float
    prior_mean_e: float
    prior_mean_t: float
    barrier_alpha: float
    barrier_beta: float
    barrier_sigma: float
    parallel: bool = False
    held_importance_sampling: bool = True
    paired_state_barrier: bool = False


class StageScales(NamedTuple):
    """Constants of one solve shared by every particle's stage."""

    inv_temperature: float
    inv_two_sigma2: float
    use_jitter: bool


class CapfInputs(NamedTuple):
    """What one solve reads (the kernel writes none of it).

    Attributes:
        temperature: ``lambda``.
        state: measured state ``x_k``, shape ``(6,)``.
        last_control: control applied over the previous period ``u_{k-1}``, shape ``(2,)``.
        deck_prediction: deck heave predicted at ``k .. k+H``, shape ``(H+1,)``.
        wind_x: horizontal wind (m/s), held over the horizon.
        wind_h: vertical wind (m/s, up), held over the horizon.
        noise_u: standard normals of the moves, ``(min(H_c, H), N, 2)`` (row ``t`` for the
            move at horizon step ``t``; more rows are allowed and ignored).
        noise_x: standard normals of the state jitter, ``(H, N, 6)`` (read only where
            ``jitter > 0``).
        uniforms: uniforms in [0, 1) for resampling, one row per stage that may resample
            (``R`` of :func:`~carrier_landing.control.capf.kernel.resampling_stages`, a
            prefix of the horizon): ``(R, 1)`` for systematic, ``(R, N)`` for multinomial.
        jitter: std of the virtual process noise per state component, ``(6,)``.
    """

    temperature: float
    state: np.ndarray
    last_control: np.ndarray
    deck_prediction: np.ndarray
    wind_x: float
    wind_h: float
    noise_u: np.ndarray
    noise_x: np.ndarray
    uniforms: np.ndarray
    jitter: np.ndarray


class CapfWorkspace(NamedTuple):
    """Preallocated arrays of one solve (:func:`allocate_workspace`); index ``[t, j]`` is
    particle ``j`` at horizon step ``t``.

    Attributes:
        states: ``x_t``, ``(H+1, N, 6)``.
        jittered_states: ``x~_{t-1}``, the state particle ``j`` was propagated from,
            ``(H+1, N, 6)``.
        controls: the (projected) move ``u_{t-1}`` that led to ``x_t``, ``(H+1, N, 2)``.
        raw_controls: that move as drawn, before any projection, ``(H+1, N, 2)``.
        weights: normalised filtering weights, ``(H+1, N)``.
        parents: index of the parent at ``t - 1``, ``(H+1, N)`` int.
        roots: index of the first-move ancestor (at ``t = 1``), ``(H+1, N)`` int.
        path_costs: ``sum`` of the stage costs up to ``t``, ``(H+1, N)``.
        resampled: the particle at ``t`` that particle ``j`` continues from (after
            resampling), ``(H+1, N)`` int.
        log_weights: unnormalised log-weights carried into the next stage, ``(N,)``.
        new_log_weights: log-weights of the stage being built, ``(N,)``.
        smoothed: smoothed weights of the first moves, ``(N,)``.
        smoothed_next: scratch of the backward pass, ``(N,)``.
        scratch: normalised weights / log-kernel scratch, ``(N,)``.
        indices: resampling indices, ``(N,)`` int.
        classes: FFBSm's classes of identical states at one ``t``, ``(3, N)`` int: the
            first (lowest-index) particle of ``j``'s class, or -1 where the state is not
            equal to itself (NaN); the next particle of the class, or -1; the last one
            so far (of a first particle).
        buckets: the hash table that finds the classes, a power of two ``>= 2N`` int.
        info: the diagnostics, ``(len(INFO_NAMES),)`` (:data:`INFO`).
        control: the control of the solve, ``(2,)``.
        lanes: the stage being built, one row per quantity and one column per particle,
            ``(LANE_ROWS, N)`` padded to whole blocks (:mod:`.lanes`).
    """

    states: np.ndarray
    jittered_states: np.ndarray
    controls: np.ndarray
    raw_controls: np.ndarray
    weights: np.ndarray
    parents: np.ndarray
    roots: np.ndarray
    path_costs: np.ndarray
    resampled: np.ndarray
    log_weights: np.ndarray
    new_log_weights: np.ndarray
    smoothed: np.ndarray
    smoothed_next: np.ndarray
    scratch: np.ndarray
    indices: np.ndarray
    classes: np.ndarray
    buckets: np.ndarray
    info: np.ndarray
    control: np.ndarray
    lanes: np.ndarray


def allocate_workspace(num_particles: int, horizon: int) -> CapfWorkspace:
    """Zeroed workspace arrays for ``num_particles`` particles over ``horizon`` steps."""
    n, h = num_particles, horizon
    return CapfWorkspace(
        states=np.zeros((h + 1, n, 6)),
        jittered_states=np.zeros((h + 1, n, 6)),
        controls=np.zeros((h + 1, n, 2)),
        raw_controls=np.zeros((h + 1, n, 2)),
        weights=np.zeros((h + 1, n)),
        parents=np.zeros((h + 1, n), dtype=np.int64),
        roots=np.zeros((h + 1, n), dtype=np.int64),
        path_costs=np.zeros((h + 1, n)),
        resampled=np.zeros((h + 1, n), dtype=np.int64),
        log_weights=np.zeros(n),
        new_log_weights=np.zeros(n),
        smoothed=np.zeros(n),
        smoothed_next=np.zeros(n),
        scratch=np.zeros(n),
        indices=np.zeros(n, dtype=np.int64),
        classes=np.zeros((3, n), dtype=np.int64),
        buckets=np.zeros(1 << (2 * n - 1).bit_length(), dtype=np.int64),
        info=np.zeros(NUM_INFO),
        control=np.zeros(2),
        lanes=np.zeros((LANE_ROWS, whole_lane_blocks(n))),
    )
