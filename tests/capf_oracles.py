"""Independent answers for the CAPF tests: direct rollouts of the virtual system.

Nothing here calls the CAPF kernel. The target of the CAPF (``docs/control.md`` section 2)
is the posterior of the virtual estimation problem::

    log p(moves) = log prior(moves) - sum_t J_t / lambda - sum_t sum_j phi(g_j)^2 / (2 sigma^2)

(the stage cost is scaled by the temperature, the constraint-aware barrier is not). The
functions below evaluate the two sums by rolling out the one model, so that quadrature,
Gaussian conditioning or plain importance sampling can give the posterior independently.
"""

from __future__ import annotations

import numpy as np

from carrier_landing.aircraft.integrate import rk4_tuple
from carrier_landing.aircraft.parameters import get_preset
from carrier_landing.aircraft.trim import trim
from carrier_landing.config import CapfConfig, ScenarioConfig
from carrier_landing.control.capf.controller import CapfController, build_capf_settings
from carrier_landing.control.interface import Observation, frozen
from carrier_landing.control.problem import build_problem, stage_cost_and_margins
from carrier_landing.kernel_cache import njit

PRESET = get_preset("paper")
LIMITS = ScenarioConfig().actuators.limits()
TRIM = trim(PRESET.params, 69.69, -3.5, LIMITS)
PROBLEM = build_problem(ScenarioConfig().controller, PRESET, TRIM, LIMITS, 0.02)
WIND = (-11.0, 0.3)
BARRIER = (10.0, 10.0, 0.1)  # alpha, beta, sigma_eta: the CapfConfig defaults


@njit(cache=True)
def barrier_square(g, alpha, beta):
    """``phi(g)^2`` of the paper's Eq. 33, ``phi = ln(1 + exp(beta g)) / alpha``, written here
    without the kernel's shortcut (it sets ``phi^2`` to 0 below ``beta g = -8``, a change of
    less than 1.2e-7 / alpha^2 that no test here can see)."""
    z = beta * g
    phi = (max(z, 0.0) + np.log1p(np.exp(-abs(z)))) / alpha
    return phi * phi


def observe(state, deck_prediction, last_control=None, wind=WIND):
    """The observation a controller is stepped with: the state, the deck prediction, the
    wind and the last applied control (trim unless given)."""
    last = TRIM.control() if last_control is None else last_control
    return Observation(
        step=0,
        time_s=0.0,
        state=frozen(state),
        deck_prediction_m=frozen(deck_prediction),
        deck_observation_m=float("nan"),
        wind_x_mps=float(wind[0]),
        wind_h_mps=float(wind[1]),
        last_control=frozen(last),
    )


def start_state(dh=1.0):
    """Trimmed on the glide slope 1000 m out, ``dh`` above it, in the steady headwind."""
    x = TRIM.state(-1000.0, 1000.0 * np.tan(np.radians(3.5)) + dh)
    x[2] += WIND[0] * np.cos(x[4])
    x[3] += WIND[0] * np.sin(x[4])
    return x


@njit(cache=True)
def held_move_sums(x0, ue, ut, u_prev, deck, wind_x, wind_h, aircraft, problem, horizon, a, b):
    """``(sum J_t, sum phi^2)`` of one move held over the horizon, by direct rollout."""
    s = (x0[0], x0[1], x0[2], x0[3], x0[4], x0[5])
    cost_sum = 0.0
    barrier_sum = 0.0
    prev = (u_prev[0], u_prev[1])
    for t in range(horizon):
        s = rk4_tuple(s, (ue, ut), wind_x, wind_h, aircraft, problem.dt, 1)
        cost, margins = stage_cost_and_margins(
            s, (ue, ut), prev, deck[t + 1], wind_x, wind_h, problem
        )
        for g in margins:
            barrier_sum += barrier_square(g, a, b)
        cost_sum += cost
        prev = (ue, ut)
    return cost_sum, barrier_sum


def held_move_neg_log_likelihood(x0, u, u_prev, deck, temperature, horizon=8):
    """``sum J_t / lambda + sum phi^2 / (2 sigma^2)`` of a held move ``u``."""
    a, b, sigma = BARRIER
    c, p = held_move_sums(
        x0, u[0], u[1], u_prev, deck, WIND[0], WIND[1], PRESET.params, PROBLEM, horizon, a, b
    )
    return c / temperature + 0.5 * p / (sigma * sigma)


def _quadrature(x0, u_prev, lo, hi, std, temperature, horizon, points, scaled):
    deck = np.zeros(horizon + 1)
    a, b, sigma = BARRIER
    ge = np.linspace(lo[0], hi[0], points)
    gt = np.linspace(lo[1], hi[1], points)
    log_p = np.empty((points, points))
    for i, ue in enumerate(ge):
        for j, ut in enumerate(gt):
            c, p = held_move_sums(
                x0, ue, ut, u_prev, deck, WIND[0], WIND[1], PRESET.params, PROBLEM, horizon, a, b
            )
            barrier = 0.5 * p / (sigma * sigma)
            if scaled:
                barrier /= temperature
            ne = (ue - u_prev[0]) / std[0]
            nt = (ut - u_prev[1]) / std[1]
            log_p[i, j] = -0.5 * (ne * ne + nt * nt) - c / temperature - barrier
    w = np.exp(log_p - log_p.max())
    w /= w.sum()
    edge_mass = w[0].sum() + w[-1].sum() + w[:, 0].sum() + w[:, -1].sum()
    ue, ut = ge[:, None], gt[None, :]
    mean = np.array([(w * ue).sum(), (w * ut).sum()])
    sd = np.sqrt([(w * (ue - mean[0]) ** 2).sum(), (w * (ut - mean[1]) ** 2).sum()])
    return mean, sd, edge_mass


def posterior_by_quadrature(
    x0, std, temperature, horizon=8, points=161, barrier_scaled_by_temperature=False
):
    """Posterior mean and std of the held move (incremental Gaussian prior around trim) by
    2-D quadrature: a grid over +-8 prior std, then grids over +-10 posterior std around
    the mean until the mean moves by less than 1 % of the posterior std. Returns
    ``(mean, sd, edge_mass)``. ``barrier_scaled_by_temperature`` gives the *wrong* target
    (the barrier divided by lambda too), used to show that a test tells the two apart."""
    std = np.broadcast_to(np.asarray(std, dtype=float), (2,))
    u_prev = TRIM.control()
    args = (std, temperature, horizon, points, barrier_scaled_by_temperature)
    mean, sd, edge = _quadrature(x0, u_prev, u_prev - 8 * std, u_prev + 8 * std, *args)
    for _ in range(6):
        new, sd_new, edge = _quadrature(x0, u_prev, mean - 10 * sd, mean + 10 * sd, *args)
        moved = np.abs(new - mean).max() / sd_new.min()
        mean, sd = new, sd_new
        if moved < 0.01:
            break
    return mean, sd, edge


def make_controller(
    n,
    std,
    temperature,
    smoother="genealogy",
    threshold=0.0,
    seed=0,
    horizon=8,
    control_horizon=1,
    jitter=(0.0,) * 6,
    improved=True,
    resampling="systematic",
    output="mean",
    target_ess_fraction=None,
    problem=PROBLEM,
    parallel=False,
    held_importance_sampling=True,
    substeps=1,
):
    """A CAPF controller on the shared problem (or ``problem``), reset to the trim control
    (step it with :func:`observe`); on one core unless ``parallel`` (the test workers use
    both cores already, and the parallel kernel is compiled only where a test needs it)."""
    std = np.broadcast_to(np.asarray(std, dtype=float), (2,))
    cfg = CapfConfig(
        num_particles=n,
        horizon=horizon,
        control_horizon=control_horizon,
        substeps=substeps,
        smoother=smoother,
        resampling=resampling,
        resample_threshold=threshold,
        output=output,
        sampling_std_delta_e_rad=float(std[0]),
        sampling_std_delta_t=float(std[1]),
        temperature=temperature,
        target_ess_fraction=target_ess_fraction,
        state_jitter=jitter,
    )
    c = CapfController(
        build_capf_settings(cfg, improved, problem)._replace(
            held_importance_sampling=held_importance_sampling
        ),
        problem,
        PRESET.params,
        np.random.default_rng(seed),
        cfg.state_jitter,
        temperature,
        target_ess_fraction,
        parallel,
    )
    c.reset(TRIM.control())
    return c


@njit(cache=True)
def per_step_path_neg_log_likelihood(
    z, x0, u_prev, std, jitter, stages, temperature, aircraft, problem, wind_x, wind_h, a, b, sigma
):
    """Negative log-likelihood of a path of the virtual system with a move at every step.

    ``z`` holds 8 standard normals per step ``t``: the move increments ``(n_e, n_t)``
    (``u_t = u_{t-1} + std n``, the improved method's random walk) and the state jitter
    ``eps_t`` (``x~_t = x_t + jitter eps_t``, then ``x_{t+1} = RK4(x~_t, u_t)``). Sums the
    first ``stages`` stages of ``J_t / lambda + sum phi^2 / (2 sigma^2)``.
    """
    x = (x0[0], x0[1], x0[2], x0[3], x0[4], x0[5])
    pe = u_prev[0]
    pt = u_prev[1]
    total = 0.0
    for t in range(stages):
        k = 8 * t
        ue = pe + std[0] * z[k]
        ut = pt + std[1] * z[k + 1]
        xt = (
            x[0] + jitter[0] * z[k + 2],
            x[1] + jitter[1] * z[k + 3],
            x[2] + jitter[2] * z[k + 4],
            x[3] + jitter[3] * z[k + 5],
            x[4] + jitter[4] * z[k + 6],
            x[5] + jitter[5] * z[k + 7],
        )
        x = rk4_tuple(xt, (ue, ut), wind_x, wind_h, aircraft, problem.dt, 1)
        cost, margins = stage_cost_and_margins(x, (ue, ut), (pe, pt), 0.0, wind_x, wind_h, problem)
        pen = 0.0
        for g in margins:
            pen += barrier_square(g, a, b)
        total += cost / temperature + 0.5 * pen / (sigma * sigma)
        pe = ue
        pt = ut
    return total


def first_move_marginal_mean(
    x0, std, jitter, horizon, temperature, stages=None, samples=200_000, seed=0
):
    """Mean of the first move's standardised increments ``n_0 = (n_e, n_t)`` under the
    virtual system's posterior given the first ``stages`` stages (all ``horizon`` by
    default: the smoothing marginal; 1: the filtering marginal at the first step).

    Two independent steps, neither of them sequential Monte Carlo: the Gaussian (Laplace)
    approximation from a finite-difference gradient and Hessian at ``z = 0``, then plain
    importance sampling with that Gaussian as the proposal, which removes the approximation's
    error. Returns ``(mean, standard_error, ess)``, the first two of length 2 (elevator,
    throttle).
    """
    stages = horizon if stages is None else stages
    std = np.asarray(std, dtype=float)
    jitter = np.asarray(jitter, dtype=float)
    a, b, sigma = BARRIER
    u_prev = TRIM.control()
    d = 8 * horizon

    def phi(z):
        return per_step_path_neg_log_likelihood(
            z, x0, u_prev, std, jitter, stages, temperature, PRESET.params, PROBLEM,
            WIND[0], WIND[1], a, b, sigma,
        )  # fmt: skip

    h = 1e-3
    eye = np.eye(d) * h
    grad = np.array([(phi(eye[i]) - phi(-eye[i])) / (2 * h) for i in range(d)])
    hess = np.empty((d, d))
    for i in range(d):
        for j in range(i, d):
            v = (
                phi(eye[i] + eye[j]) - phi(eye[i] - eye[j])
                - phi(-eye[i] + eye[j]) + phi(-eye[i] - eye[j])
            ) / (4 * h * h)  # fmt: skip
            hess[i, j] = hess[j, i] = v
    precision = np.eye(d) + hess
    cov = np.linalg.inv(precision)
    mean = -cov @ grad
    chol = np.linalg.cholesky(cov)
    rng = np.random.default_rng(seed)
    e = rng.standard_normal((samples, d))
    z = mean + e @ chol.T
    log_q = -0.5 * np.sum(e * e, axis=1)
    log_p = -0.5 * np.sum(z * z, axis=1) - np.array([phi(row) for row in z])
    lw = log_p - log_q
    w = np.exp(lw - lw.max())
    w /= w.sum()
    n0 = z[:, :2]
    m = np.sum(w[:, None] * n0, axis=0)
    ess = 1.0 / float(np.sum(w * w))
    se = np.sqrt(np.sum((w * w)[:, None] * (n0 - m) ** 2, axis=0))
    return m, se, ess
