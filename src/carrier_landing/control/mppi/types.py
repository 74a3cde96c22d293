"""The data of the MPPI kernel: its smoothing modes, settings, inputs, workspace and info
fields (:mod:`.kernel` takes them as NamedTuples and writes its diagnostics into
``workspace.info`` at the indices of :data:`MPPI_INFO`)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from carrier_landing.control.sampling import INPUTS_HARD

# Smoothing filters of the updated sequence (MppiSettings.smoothing).
SMOOTHING_NONE = 0
SMOOTHING_SAVITZKY_GOLAY = 1  # quadratic 5-point (-3, 12, 17, 12, -3) / 35
SMOOTHING_MOVING_AVERAGE = 2  # 5-point mean
SMOOTHINGS = {
    "none": SMOOTHING_NONE,
    "savitzky-golay": SMOOTHING_SAVITZKY_GOLAY,
    "moving-average": SMOOTHING_MOVING_AVERAGE,
}
# Past applied controls the 5-point filters are padded with.
SMOOTHING_HISTORY = 2


class MppiInfoIndex(NamedTuple):
    """Where each diagnostic sits in ``workspace.info`` (see :data:`MPPI_INFO`).

    Attributes:
        ess: effective sample size ``1 / sum w^2`` of the weights.
        min_cost: lowest total cost ``min S``.
        expected_cost: weighted mean of the path costs ``sum_t J_t``.
        max_state_margin: largest state margin along the lowest-``S`` rollout (positive:
            violated).
        clipped_fraction: fraction of the sampled moves the projection changed.
        temperature: the ``lambda`` of this iteration.
        fallback: 1.0 when no sample had a finite cost and ``u_{k-1}`` was returned.
    """

    ess: int
    min_cost: int
    expected_cost: int
    max_state_margin: int
    clipped_fraction: int
    temperature: int
    fallback: int


MPPI_INFO = MppiInfoIndex(*range(len(MppiInfoIndex._fields)))
MPPI_INFO_NAMES: tuple[str, ...] = MppiInfoIndex._fields


class MppiSettings(NamedTuple):
    """Kernel settings (see :class:`carrier_landing.config.models.MppiConfig` for the meanings).

    ``input_constraints`` is always ``INPUTS_HARD`` (every sample is projected); it is a
    field because the shared rollout reads it. ``smoothing`` takes a ``SMOOTHING_*``;
    ``paired_state_barrier`` as the CAPF's (:class:`~.capf_types.CapfSettings`).
    """

    num_samples: int
    horizon: int
    substeps: int
    sampling_std_e: float
    sampling_std_t: float
    control_cost_weight: float
    smoothing: int
    barrier_alpha: float
    barrier_beta: float
    barrier_sigma: float
    input_constraints: int = INPUTS_HARD
    parallel: bool = False
    paired_state_barrier: bool = False


class MppiInputs(NamedTuple):
    """What one iteration reads (the kernel writes none of it).

    Attributes:
        temperature: ``lambda``.
        state: observed state ``x_k``, ``(6,)``.
        last_control: ``u_{k-1}``, ``(2,)``.
        history: the last applied controls ``u_{k-2}, u_{k-1}``, ``(2, 2)`` (smoothing).
        deck_prediction: deck heave predicted at ``k .. k+H``, ``(H+1,)``.
        wind_x: horizontal wind (m/s), held over the horizon.
        wind_h: vertical wind (m/s, up), held over the horizon.
        nominal: the warm-started sequence ``U``, ``(H, 2)``.
        noise: standard normals ``z``, ``(K, H, 2)``.
    """

    temperature: float
    state: np.ndarray
    last_control: np.ndarray
    history: np.ndarray
    deck_prediction: np.ndarray
    wind_x: float
    wind_h: float
    nominal: np.ndarray
    noise: np.ndarray


class MppiWorkspace(NamedTuple):
    """Preallocated arrays of one iteration (:func:`allocate_mppi_workspace`).

    Attributes:
        samples: the projected sequences ``v``, ``(K, H, 2)``.
        perturbations: ``eps = v - U``, ``(K, H, 2)``.
        states: the rollouts ``x_k .. x_{k+H}``, ``(K, H+1, 6)``.
        path_costs: ``sum_t J_t``, ``(K,)``.
        penalties: ``sum_t sum phi(g)^2``, ``(K,)``.
        total_costs: ``S``, ``(K,)``.
        clipped: moves of each sample changed by the projection, ``(K,)``.
        weights: normalised weights ``w``, ``(K,)``.
        updated: the updated (smoothed, projected) sequence, ``(H, 2)``.
        padded: the smoothing filter's padded sequence, ``(H + 4, 2)``.
        info: the diagnostics (:data:`MPPI_INFO`).
        control: the control of the iteration, ``(2,)``.
    """

    samples: np.ndarray
    perturbations: np.ndarray
    states: np.ndarray
    path_costs: np.ndarray
    penalties: np.ndarray
    total_costs: np.ndarray
    clipped: np.ndarray
    weights: np.ndarray
    updated: np.ndarray
    padded: np.ndarray
    info: np.ndarray
    control: np.ndarray


def allocate_mppi_workspace(num_samples: int, horizon: int) -> MppiWorkspace:
    """Zeroed workspace arrays for ``num_samples`` sequences over ``horizon`` steps."""
    k, h = num_samples, horizon
    return MppiWorkspace(
        samples=np.zeros((k, h, 2)),
        perturbations=np.zeros((k, h, 2)),
        states=np.zeros((k, h + 1, 6)),
        path_costs=np.zeros(k),
        penalties=np.zeros(k),
        total_costs=np.zeros(k),
        clipped=np.zeros(k),
        weights=np.zeros(k),
        updated=np.zeros((h, 2)),
        padded=np.zeros((h + 2 * SMOOTHING_HISTORY, 2)),
        info=np.zeros(len(MPPI_INFO_NAMES)),
        control=np.zeros(2),
    )
