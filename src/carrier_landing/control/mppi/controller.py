"""MPPI, the sampling MPC baseline, on the same problem as the CAPF (``docs/mppi.md``).

Model predictive path integral control (Williams, Drews, Goldfain, Rehg & Theodorou,
"Aggressive driving with model predictive path integral control", ICRA 2016; Williams et al.,
"Information theoretic MPC for model-based reinforcement learning", ICRA 2017;
"Information-theoretic model predictive control: theory and applications to autonomous
driving", IEEE T-RO 34(6), 2018) keeps a nominal sequence of moves, one per horizon step,
perturbs it ``K`` times with Gaussian noise, rolls every perturbed sequence out and moves the
nominal by the exponentially weighted mean of the perturbations. One iteration per control
step (:func:`~carrier_landing.control.mppi.kernel.mppi_kernel`); the first move is applied
and the sequence is shifted one step left, its last move repeated, to warm-start the next.

What it shares with the CAPF: the problem (stage cost, margins, barrier, projection of
:mod:`carrier_landing.control.problem`), the horizon step of a sampled control
(:func:`~carrier_landing.control.rollout.stage_transition`) and the temperature rule
(:func:`~carrier_landing.control.capf.controller.adapt_temperature`). What differs: a move per step
(the CAPF holds one), white perturbations around a nominal sequence carried from step to
step (the CAPF's random walk starts from ``u_{k-1}`` each step), one weighting at the end of
the horizon (the CAPF weights and resamples stage by stage and smooths the first moves).
"""

from __future__ import annotations

import time

import numpy as np

from carrier_landing.compiled import CompiledCalls, entry_point
from carrier_landing.control.interface import (
    PREDICTIVE_ONLY,
    ControllerSetup,
    Observation,
    copy_observation,
)
from carrier_landing.control.mppi.kernel import mppi_kernel, mppi_kernel_parallel
from carrier_landing.control.mppi.types import (
    MPPI_INFO_NAMES,
    SMOOTHINGS,
    MppiInputs,
    MppiSettings,
    allocate_mppi_workspace,
)
from carrier_landing.control.problem import input_violation
from carrier_landing.control.rollout import check_paired_state_barrier, paired_state_barrier_exact
from carrier_landing.control.sampling import adapt_temperature, uses_threads

__all__ = [
    "MPPI_CONTROLLER_INFO_NAMES",
    "MppiController",
    "build_mppi",
    "build_mppi_settings",
]

# The kernel's diagnostics, then the two the controller adds.
MPPI_CONTROLLER_INFO_NAMES = (*MPPI_INFO_NAMES, "hard_violation", "solve_time_s")


def build_mppi_settings(config, problem, parallel: bool | None = None) -> MppiSettings:
    """Kernel settings from a :class:`carrier_landing.config.models.MppiConfig`.

    Args:
        config: the ``[controller.mppi]`` section of the scenario.
        problem: the shared problem (its limits decide ``paired_state_barrier``).
        parallel: roll the samples out on all cores (default: when
            ``num_samples >= PARALLEL_MIN_PARTICLES``, the CAPF's threshold, and more than one
            thread).
    """
    if parallel is None:
        parallel = uses_threads(config.num_samples)
    return MppiSettings(
        num_samples=config.num_samples,
        horizon=config.horizon,
        substeps=config.substeps,
        sampling_std_e=config.sampling_std_delta_e_rad,
        sampling_std_t=config.sampling_std_delta_t,
        control_cost_weight=config.control_cost_weight,
        smoothing=SMOOTHINGS[config.smoothing],
        barrier_alpha=config.barrier_alpha,
        barrier_beta=config.barrier_beta,
        barrier_sigma=config.barrier_sigma,
        parallel=bool(parallel),
        paired_state_barrier=paired_state_barrier_exact(problem, config.barrier_beta),
    )


class MppiController(CompiledCalls):
    """An MPPI controller (a :class:`~carrier_landing.control.interface.Controller`).

    It owns the nominal sequence (the warm start), the controls applied before the last one
    (the smoothing filter's padding), the temperature and the random stream. The kernel is
    compiled (or loaded from Numba's cache) when the controller is built, on scratch inputs:
    building it draws nothing from ``rng``.

    Args:
        settings: kernel settings (:func:`build_mppi_settings`).
        problem: the shared :class:`~carrier_landing.control.problem.ProblemParams`.
        aircraft: the controller's internal aircraft model parameters.
        rng: the controller's own random stream.
        temperature: initial ``lambda``.
        target_ess_fraction: if set, ``lambda`` is adapted after every step towards this
            effective-sample-size fraction of the ``K`` samples (the CAPF's rule); if
            ``None`` it stays fixed.
    """

    knowledge = PREDICTIVE_ONLY  # no lag states, no integral

    name = "mppi"
    info_names = MPPI_CONTROLLER_INFO_NAMES
    _compiled_calls = ("_kernel", "_fill")  # pickles without them (compiled.CompiledCalls)

    def __init__(
        self,
        settings: MppiSettings,
        problem,
        aircraft,
        rng: np.random.Generator,
        temperature: float = 1.0,
        target_ess_fraction: float | None = None,
    ):
        check_paired_state_barrier(settings, problem, "build_mppi_settings")
        self.settings = settings
        self.problem = problem
        self.aircraft = aircraft
        self.rng = rng
        self.horizon = int(settings.horizon)
        self.initial_temperature = float(temperature)
        self.temperature = self.initial_temperature
        self.target_ess_fraction = target_ess_fraction
        k, h = settings.num_samples, settings.horizon
        self.nominal = np.zeros((h, 2))
        self._history = np.zeros((2, 2))
        self._state = np.zeros(6)
        self._last_control = np.zeros(2)
        self._deck = np.zeros(h + 1)
        self._noise = np.zeros((k, h, 2))
        self.workspace = allocate_mppi_workspace(k, h)
        self.reset(np.array([problem.delta_e_trim, problem.delta_t_trim]))
        self._resolve_calls()

    def _resolve_calls(self) -> None:
        """Run the kernel once on a scratch two-sample, one-step iteration with the argument
        types of a real one: compiled (or loaded) with nothing drawn or changed."""
        p = self.problem
        trim = np.array([p.delta_e_trim, p.delta_t_trim])
        inputs = MppiInputs(
            temperature=1.0,
            state=np.array([0.0, 0.0, p.speed_ref_mps, 0.0, 0.0, 0.0]),
            last_control=trim,
            history=np.array([trim, trim]),
            deck_prediction=np.zeros(2),
            wind_x=0.0,
            wind_h=0.0,
            nominal=np.array([trim]),
            noise=np.zeros((2, 1, 2)),
        )
        scratch = self.settings._replace(num_samples=2, horizon=1)
        kernel = mppi_kernel_parallel if self.settings.parallel else mppi_kernel
        kernel(scratch, p, self.aircraft, inputs, allocate_mppi_workspace(2, 1))
        # Called without the dispatcher's type resolution of the NamedTuples.
        self._kernel = entry_point(kernel, scratch, p, self.aircraft, inputs, self.workspace)

    def reset(self, initial_control: np.ndarray) -> None:
        """Start a run: the nominal sequence holds ``initial_control`` at every step, so do
        the smoothing filter's past controls, and the temperature is back at its initial
        value."""
        self.nominal[:] = np.asarray(initial_control, dtype=float)
        self._history[:] = np.asarray(initial_control, dtype=float)
        self.temperature = self.initial_temperature

    def step(self, observation: Observation) -> tuple[np.ndarray, dict[str, float]]:
        """One MPPI iteration from the observed state, with the observed wind held over the
        horizon, the deck predicted over ``k .. k+H`` and ``observation.last_control`` as
        ``u_{k-1}``; then the warm start is shifted.

        Returns ``(control, info)``; ``info`` maps :attr:`info_names` to floats.
        """
        start = time.perf_counter()
        copy_observation(observation, self._state, self._last_control, self._deck, self.horizon)
        self._history[1] = self._last_control  # (u_{k-2}, u_{k-1})
        self.rng.standard_normal(out=self._noise)
        inputs = MppiInputs(
            temperature=self.temperature,
            state=self._state,
            last_control=self._last_control,
            history=self._history,
            deck_prediction=self._deck,
            wind_x=float(observation.wind_x_mps),
            wind_h=float(observation.wind_h_mps),
            nominal=self.nominal,
            noise=self._noise,
        )
        self._kernel(self.settings, self.problem, self.aircraft, inputs, self.workspace)
        control = self.workspace.control.copy()
        info = dict(zip(MPPI_INFO_NAMES, self.workspace.info.tolist(), strict=True))
        info["hard_violation"] = input_violation(control, self._last_control, self.problem)
        # Warm start: shift left, repeat the last move; u_{k-1} becomes u_{k-2}.
        updated = self.workspace.updated
        self.nominal[:-1] = updated[1:]
        self.nominal[-1] = updated[-1]
        self._history[0] = self._last_control
        if self.target_ess_fraction is not None and info["fallback"] == 0.0:
            fraction = info["ess"] / self.settings.num_samples
            self.temperature = adapt_temperature(
                self.temperature, fraction, self.target_ess_fraction
            )
        info["solve_time_s"] = time.perf_counter() - start
        return control, info


def build_mppi(setup: ControllerSetup) -> MppiController:
    """``mppi``: the factory named in the registry; ``setup.settings`` is the scenario's
    ``[controller.mppi]`` section (:class:`carrier_landing.config.models.MppiConfig`)."""
    cfg = setup.settings
    return MppiController(
        build_mppi_settings(cfg, setup.problem),
        setup.problem,
        setup.aircraft,
        setup.rng,
        cfg.temperature,
        cfg.target_ess_fraction,
    )
