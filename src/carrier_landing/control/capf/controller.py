"""NMPC by constraint-aware particle filtering and smoothing (paper Section 4, Alg. 1).

The NMPC problem is read as Bayesian estimation (Askari, Zeng & Fang, arXiv:2205.04497,
the paper's ref. [23]): the control sequence is the hidden signal, the reference is a
virtual measurement and each constraint a virtual measurement ``phi(g) + eta = 0``.
A particle filter runs over the horizon ``t = k .. k+H`` and a smoother reweights the
first moves; the applied control is their smoothed mean (Eq. 29) or the best particle.

The virtual stochastic system (the readings of the paper chosen here, ``docs/control.md``):

* particle at horizon step ``t+1``: ``(x~_t, u_t, x_{t+1})`` with ``x~_t = x_t + eps``
  (optional state jitter ``eps ~ N(0, diag(jitter^2))``, the paper's ``W_t`` of Eq. 9) and
  ``x_{t+1} = f(x~_t, u_t)`` (RK4 of the one model);
* moves at steps ``t < H_c``; after the last move the control is held (``H_c = 1``: one
  move held over the horizon, the paper's Table 3);
* ``capf`` (traditional, ref. [23]): i.i.d. Gaussian prior ``u_t ~ N(u_trim, sigma^2)``;
  every constraint soft, through the softplus barrier of Eq. (33);
* ``capf-improved``: incremental sampling ``u_t = u_{t-1} + N(0, sigma^2)`` with
  ``u_{k-1}`` the control applied last (Eqs. 30-32; a random-walk prior, so no weight
  correction is needed), and hybrid constraints: states soft, controls projected onto the
  box-and-increment set (Eq. 36, closed form);
* likelihood of a stage: ``exp(-J_t / lambda) * exp(-sum phi(g)^2 / (2 sigma_eta^2))``
  with ``J_t`` the stage cost of :mod:`carrier_landing.control.problem` and ``lambda`` a
  temperature (optionally adapted to a target effective sample size of the first moves).

Smoothers: ``genealogy`` (O(N H): a first move's weight is the total final weight of its
descendants) and ``ffbsm`` (O(N^2 H), forward-filtering backward-smoothing, Eqs. 26-28,
with the transition density of the virtual system; with zero jitter and ``H_c = 1`` it
gives the same control as ``genealogy``, the default, which costs less).

Code: one solve is :func:`carrier_landing.control.capf.kernel.capf_kernel` (pure Numba;
its modes, settings, inputs, workspace and info fields are in
:mod:`carrier_landing.control.capf.types`). This module turns a
:class:`~carrier_landing.config.CapfConfig` into kernel settings and holds
:class:`CapfController`, a :class:`~carrier_landing.control.interface.Controller`.
"""

from __future__ import annotations

import time

import numpy as np

from carrier_landing.compiled import CompiledCalls, entry_point
from carrier_landing.control.capf.kernel import (
    capf_kernel,
    capf_kernel_parallel,
    resampling_stages,
)
from carrier_landing.control.capf.types import (
    INFO_NAMES,
    OUTPUTS,
    PRIOR_INCREMENTAL,
    PRIOR_TRIM,
    RESAMPLING,
    SMOOTHERS,
    CapfInputs,
    CapfSettings,
    allocate_workspace,
)
from carrier_landing.control.interface import (
    PREDICTIVE_ONLY,
    ControllerSetup,
    Observation,
    copy_observation,
)
from carrier_landing.control.problem import project_control
from carrier_landing.control.rollout import check_paired_state_barrier, paired_state_barrier_exact
from carrier_landing.control.sampling import (
    INPUTS_HARD,
    INPUTS_SOFT,
    adapt_temperature,
    uses_threads,
)

__all__ = [
    "CONTROLLER_INFO_NAMES",
    "INFO_NAMES",
    "CapfController",
    "CapfSettings",
    "build_capf_settings",
]

# The kernel's diagnostics (the hard-limit excess the last of them), then the step's time.
CONTROLLER_INFO_NAMES = (*INFO_NAMES, "solve_time_s")


def build_capf_settings(
    config, improved: bool, problem, parallel: bool | None = None
) -> CapfSettings:
    """Kernel settings from a :class:`carrier_landing.config.CapfConfig`.

    Args:
        config: the controller's section of the scenario.
        improved: the paper's method (incremental sampling, hard inputs) rather than the
            traditional CAPF (i.i.d. prior around trim, every constraint soft).
        problem: the shared problem (its trim is the traditional prior's mean; its limits
            decide ``paired_state_barrier``).
        parallel: propagate the particles on all cores (default: when
            ``num_particles >= PARALLEL_MIN_PARTICLES`` and more than one thread).
    """
    if parallel is None:
        parallel = uses_threads(config.num_particles)
    return CapfSettings(
        num_particles=config.num_particles,
        horizon=config.horizon,
        control_horizon=config.control_horizon,
        substeps=config.substeps,
        prior=PRIOR_INCREMENTAL if improved else PRIOR_TRIM,
        input_constraints=INPUTS_HARD if improved else INPUTS_SOFT,
        smoother=SMOOTHERS[config.smoother],
        resampling=RESAMPLING[config.resampling],
        output=OUTPUTS[config.output],
        resample_threshold=config.resample_threshold,
        sampling_std_e=config.sampling_std_delta_e_rad,
        sampling_std_t=config.sampling_std_delta_t,
        prior_mean_e=problem.delta_e_trim,
        prior_mean_t=problem.delta_t_trim,
        barrier_alpha=config.barrier_alpha,
        barrier_beta=config.barrier_beta,
        barrier_sigma=config.barrier_sigma,
        parallel=bool(parallel),
        paired_state_barrier=paired_state_barrier_exact(problem, config.barrier_beta),
    )


class CapfController(CompiledCalls):
    """A CAPF-NMPC controller (a :class:`~carrier_landing.control.interface.Controller`):
    the kernel's workspace, the random stream and the temperature.

    The previous control of every solve is the observation's ``last_control``; the only
    state kept from step to step is the adapted temperature (reset by :meth:`reset`). The
    kernel is compiled (or loaded from Numba's cache) when the controller is built, on
    scratch inputs: building it draws nothing from ``rng``.

    Args:
        settings: kernel settings (:func:`build_capf_settings`).
        problem: the shared :class:`~carrier_landing.control.problem.ProblemParams`.
        aircraft: the controller's internal aircraft model parameters.
        rng: the controller's own random stream.
        state_jitter: std of the virtual process noise per state component (Eq. 9).
        temperature: initial ``lambda``.
        target_ess_fraction: if set, ``lambda`` is adapted after every step towards this
            effective-sample-size fraction of the first moves (a multiplicative update).
        parallel: overrides ``settings.parallel`` when given.
    """

    knowledge = PREDICTIVE_ONLY  # no lag states, no integral

    name = "capf"
    info_names = CONTROLLER_INFO_NAMES
    _compiled_calls = ("_kernel",)  # pickles without them (compiled.CompiledCalls)

    def __init__(
        self,
        settings: CapfSettings,
        problem,
        aircraft,
        rng: np.random.Generator,
        state_jitter=(0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
        temperature: float = 1.0,
        target_ess_fraction: float | None = None,
        parallel: bool | None = None,
    ):
        if parallel is not None:
            settings = settings._replace(parallel=bool(parallel))
        self.settings = settings
        self.problem = problem
        self.aircraft = aircraft
        self.rng = rng
        self.horizon = int(settings.horizon)
        self.initial_temperature = float(temperature)
        self.temperature = self.initial_temperature
        self.target_ess_fraction = target_ess_fraction
        self.jitter = np.array(state_jitter, dtype=float)
        self._use_jitter = bool(np.any(self.jitter > 0))
        self.__dict__.update(self._buffers(settings))
        self._resolve_calls()

    def _buffers(self, settings: CapfSettings) -> dict[str, np.ndarray]:
        """The kernel's inputs (copies of the observation, and the random draws, only those
        the solve reads, drawn in this order every step: same seed, same numbers) and its
        workspace, zeroed: the moves' normals ``(min(H_c, H), N, 2)``, the jitter's
        ``(H, N, 6)`` if any jitter, the uniforms of the stages that may resample ``(R, 1)``
        systematic or ``(R, N)`` multinomial."""
        n, h = settings.num_particles, settings.horizon
        rows = resampling_stages(settings, self._use_jitter)
        systematic = settings.resampling == RESAMPLING["systematic"]
        return {
            "_state": np.zeros(6),
            "_last_control": np.zeros(2),
            "_deck": np.zeros(h + 1),
            "_noise_u": np.zeros((min(settings.control_horizon, h), n, 2)),
            "_noise_x": np.zeros((h if self._use_jitter else 0, n, 6)),
            "_uniforms": np.zeros((rows, 1 if systematic else n)),
            "workspace": allocate_workspace(n, h),
        }

    def _check_sizes(self) -> None:
        """Refuse settings whose sizes no longer fit the held arrays (the kernel does not
        check its indices, so it would write past them)."""
        fresh = self._buffers(self.settings)
        workspace = fresh.pop("workspace")
        pairs = [(name, getattr(self, name), need) for name, need in fresh.items()]
        pairs += [
            (f"workspace.{field}", getattr(self.workspace, field), getattr(workspace, field))
            for field in workspace._fields
        ]
        for name, held, need in pairs:
            if held.shape != need.shape:
                raise ValueError(
                    f"settings: sizes changed after the controller was built ({name} needs "
                    f"shape {need.shape}, holds {held.shape}); build a new CapfController"
                )

    def _resolve_calls(self) -> None:
        """Check ``settings`` and derive what the steps read from them, then run the kernel
        once on a scratch two-particle, one-step solve: the argument types of a real solve,
        so the kernel is compiled (or loaded from the cache) and the threads started, with
        no draw from ``rng``. Run when the controller is built or unpickled, and by the
        first step after ``settings`` is assigned, which raises ``ValueError`` here for
        settings a controller could not be built with."""
        p = self.problem
        check_paired_state_barrier(self.settings, p, "build_capf_settings")
        self._check_sizes()
        self._soft_inputs = self.settings.input_constraints == INPUTS_SOFT
        self._resolved_for = self.settings
        scratch = self.settings._replace(num_particles=2, horizon=1, control_horizon=1)
        inputs = CapfInputs(
            temperature=1.0,
            state=np.array([0.0, 0.0, p.speed_ref_mps, 0.0, 0.0, 0.0]),
            last_control=np.array([p.delta_e_trim, p.delta_t_trim]),
            deck_prediction=np.zeros(2),
            wind_x=0.0,
            wind_h=0.0,
            noise_u=np.zeros((1, 2, 2)),
            noise_x=np.zeros((0, 2, 6)),
            uniforms=np.zeros((0, 1)),
            jitter=np.zeros(6),
        )
        kernel = capf_kernel_parallel if self.settings.parallel else capf_kernel
        kernel(scratch, p, self.aircraft, inputs, allocate_workspace(2, 1))
        # Called without the dispatcher's type resolution of the NamedTuples.
        self._kernel = entry_point(kernel, scratch, p, self.aircraft, inputs, self.workspace)

    def reset(self, initial_control: np.ndarray) -> None:
        """Start a run: the temperature goes back to its initial value (the previous
        control of each step comes from the observation, so ``initial_control`` is not
        kept)."""
        self.temperature = self.initial_temperature

    def step(self, observation: Observation) -> tuple[np.ndarray, dict[str, float]]:
        """Solve at the measured state with the deck predicted over ``k .. k+H``, the
        sensed wind held over the horizon and ``observation.last_control`` as ``u_{k-1}``.

        Returns ``(control, info)``; ``info`` maps :attr:`info_names` to floats.
        """
        start = time.perf_counter()
        if self.settings is not self._resolved_for:  # assigned since: checked, resolved
            self._resolve_calls()
        copy_observation(observation, self._state, self._last_control, self._deck, self.horizon)
        rng = self.rng
        rng.standard_normal(out=self._noise_u)
        if self._use_jitter:
            rng.standard_normal(out=self._noise_x)
        if self._uniforms.size:
            rng.random(out=self._uniforms)
        inputs = CapfInputs(
            self.temperature,
            self._state,
            self._last_control,
            self._deck,
            float(observation.wind_x_mps),
            float(observation.wind_h_mps),
            self._noise_u,
            self._noise_x,
            self._uniforms,
            self.jitter,
        )
        ws = self.workspace
        self._kernel(self.settings, self.problem, self.aircraft, inputs, ws)
        ue, ut = ws.control.tolist()
        # Not strict: the workspace's info holds NUM_INFO values by construction.
        info = dict(zip(INFO_NAMES, ws.info.tolist(), strict=False))
        # The traditional method handles the input limits softly, so its estimate may leave
        # them; what it returns is saturated to the hard limits (the amount it exceeded them
        # by, the kernel's ``hard_violation``, is reported as the method's hard-constraint
        # violation).
        if self._soft_inputs:
            pe, pt = self._last_control.tolist()
            ue, ut = project_control(ue, ut, pe, pt, self.problem)
        if self.target_ess_fraction is not None and info["fallback"] == 0.0:
            fraction = info["ess_first_moves"] / self.settings.num_particles
            self.temperature = adapt_temperature(
                self.temperature, fraction, self.target_ess_fraction
            )
        info["solve_time_s"] = time.perf_counter() - start
        return np.array((ue, ut)), info


def _build_capf(setup: ControllerSetup, improved: bool) -> CapfController:
    cfg = setup.settings
    return CapfController(
        build_capf_settings(cfg, improved, setup.problem),
        setup.problem,
        setup.aircraft,
        setup.rng,
        cfg.state_jitter,
        cfg.temperature,
        cfg.target_ess_fraction,
    )


def build_improved_capf(setup: ControllerSetup) -> CapfController:
    """``capf-improved``: incremental sampling and hybrid constraints (Eqs. 30-36);
    ``setup.settings`` is ``[controller.capf_improved]``."""
    return _build_capf(setup, improved=True)


def build_traditional_capf(setup: ControllerSetup) -> CapfController:
    """``capf``: the traditional CAPF of the paper's ref. [23] (every constraint soft);
    ``setup.settings`` is ``[controller.capf]``."""
    return _build_capf(setup, improved=False)
