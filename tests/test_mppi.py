"""MPPI (``control/mppi/``) against answers found without it.

* the weighting and update on a scalar problem whose answer is an integral (scipy
  quadrature), within a tolerance from independent Monte Carlo repetitions;
* the controller's control and warm start equal to the importance-weighted mean of its own
  samples, recomputed here: the same draws, projected by a clip written here, rolled out
  with a plain-Python RK4 of ``aircraft/model.py`` and costed with the problem's stage cost
  and a barrier written here;
* determinism for a seed, the hard limits on every sample and the output, the fallback,
  the configuration's errors and a landing.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydantic import ValidationError
from scipy import integrate, special

import carrier_landing as cl
from capf_oracles import PRESET, PROBLEM, TRIM, observe, start_state
from carrier_landing.aircraft.model import load_factor, longitudinal_derivatives
from carrier_landing.config import ScenarioConfig, with_overrides
from carrier_landing.config.models import MppiConfig
from carrier_landing.control.interface import check_controller
from carrier_landing.control.mppi.controller import MppiController, build_mppi_settings
from carrier_landing.control.mppi.kernel import importance_weights, weighted_update
from carrier_landing.control.problem import stage_cost_and_margins
from carrier_landing.errors import ConfigError
from carrier_landing.simulation.setup import build_run

AIRCRAFT = PRESET.params
WIND = (-11.0, 0.3)


# --- (a) the weighting and update against quadrature -------------------------------------


def _cost_1d(u):
    """A known non-quadratic cost of a scalar control (two wells, so the answer is no
    Gaussian formula)."""
    return 2.0 * (u * u - 1.0) ** 2 + 0.5 * u


def _quadrature_mean(mu, sigma, temperature):
    """``int u exp(-J/lambda) N(u; mu, sigma) du / int exp(-J/lambda) N du``."""

    def density(u):
        return math.exp(-_cost_1d(u) / temperature - 0.5 * ((u - mu) / sigma) ** 2)

    lo, hi = mu - 12.0 * sigma, mu + 12.0 * sigma
    num = integrate.quad(lambda u: u * density(u), lo, hi, points=[-1.0, 1.0], limit=200)[0]
    den = integrate.quad(density, lo, hi, points=[-1.0, 1.0], limit=200)[0]
    return num / den


def _mppi_update_1d(mu, sigma, temperature, rng, num_samples, offset=0.0):
    """One MPPI update of a scalar nominal ``mu`` by the package's weighting and update."""
    eps = sigma * rng.standard_normal((num_samples, 1))
    costs = _cost_1d(mu + eps[:, 0]) + offset
    weights = np.zeros(num_samples)
    importance_weights(costs, temperature, weights)
    out = np.zeros(1)
    weighted_update(np.array([mu]), eps, weights, out)
    return out[0]


@pytest.mark.parametrize(("mu", "sigma", "temperature"), [(0.3, 0.8, 0.5), (-0.5, 1.5, 2.0)])
def test_update_is_the_importance_weighted_mean_of_quadrature(mu, sigma, temperature):
    """The mean of independent updates lies within 4 standard errors of the integral; the
    standard error comes from the spread of the repetitions, not from the code. With
    20 000 samples the self-normalised estimate's O(1/K) bias is far below that error."""
    truth = _quadrature_mean(mu, sigma, temperature)
    rng = np.random.default_rng(12)
    reps = np.array([_mppi_update_1d(mu, sigma, temperature, rng, 20_000) for _ in range(40)])
    standard_error = reps.std(ddof=1) / math.sqrt(reps.size)
    assert abs(reps.mean() - truth) < 4.0 * standard_error
    # The test can see a wrong answer: the plain sample mean (lambda -> inf) is far off.
    assert abs(mu - truth) > 20.0 * standard_error


def test_weights_ignore_a_common_cost_offset_however_large():
    """``exp(-(S - min S)/lambda)`` does not change when every cost grows by 1e5 (without
    the subtraction every weight would underflow to 0)."""
    a = _mppi_update_1d(0.3, 0.8, 0.5, np.random.default_rng(3), 500)
    b = _mppi_update_1d(0.3, 0.8, 0.5, np.random.default_rng(3), 500, offset=1e5)
    assert np.isfinite(b) and b == pytest.approx(a, abs=1e-12)


def test_weights_are_the_softmax_and_their_ess():
    costs = np.array([3.0, 1.0, np.inf, 2.5, np.nan])
    weights = np.zeros(5)
    ess, rho = importance_weights(costs, 0.7, weights)
    expected = special.softmax(-np.array([3.0, 1.0, 2.5]) / 0.7)
    np.testing.assert_allclose(weights[[0, 1, 3]], expected, rtol=1e-14)
    assert weights[2] == 0.0 and weights[4] == 0.0 and rho == 1.0
    assert ess == pytest.approx(1.0 / np.sum(expected**2), rel=1e-14)


# --- (b) the controller against its own rollouts, recomputed ------------------------------


def _clip_sequence(seq, previous):
    """Each move clipped onto the box and the increment limit around the move before."""
    p = PROBLEM
    out = np.array(seq, dtype=float)
    prev = np.array(previous, dtype=float)
    lo_box = np.array([p.delta_e_min, p.delta_t_min])
    hi_box = np.array([p.delta_e_max, p.delta_t_max])
    tau = np.array([p.delta_e_step_max, p.delta_t_step_max])
    for t in range(out.shape[0]):
        out[t] = np.clip(out[t], np.maximum(lo_box, prev - tau), np.minimum(hi_box, prev + tau))
        prev = out[t]
    return out


def _rk4(state, control, problem):
    """Plain-Python classical RK4 of the model over one period (one substep)."""

    def f(s):
        return np.array(longitudinal_derivatives(s, control, WIND[0], WIND[1], AIRCRAFT))

    h = problem.dt
    k1 = f(state)
    k2 = f(state + 0.5 * h * k1)
    k3 = f(state + 0.5 * h * k2)
    k4 = f(state + h * k3)
    return state + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def _barrier_sum(margins, cfg):
    """``sum phi(g)^2`` of Eq. 33 with the kernel's documented cut-off (0 for beta g < -8)."""
    total = 0.0
    for g in margins:
        z = cfg.barrier_beta * g
        if z >= -8.0:
            total += (np.logaddexp(0.0, z) / cfg.barrier_alpha) ** 2
    return total


def _path_cost(x0, seq, previous, deck, problem, cfg):
    """``(sum J_t, sum phi^2)`` of one move sequence."""
    x, prev = np.array(x0, dtype=float), tuple(previous)
    cost = penalty = 0.0
    for t in range(seq.shape[0]):
        u = (seq[t, 0], seq[t, 1])
        x = _rk4(x, u, problem)
        j, margins = stage_cost_and_margins(x, u, prev, deck[t + 1], WIND[0], WIND[1], problem)
        n_z = load_factor(x, u, WIND[0], WIND[1], AIRCRAFT)
        j += problem.q_load * (
            max(n_z - problem.n_z_max_g, 0) ** 2 + max(problem.n_z_min_g - n_z, 0) ** 2
        )
        cost, penalty, prev = cost + j, penalty + _barrier_sum(margins, cfg), u
    return cost, penalty


def _expected_iteration(nominal, z, obs, temperature, problem, cfg, history):
    """The updated sequence (smoothed and clipped) and the ESS of one MPPI iteration."""
    sigma = np.array([cfg.sampling_std_delta_e_rad, cfg.sampling_std_delta_t])
    last = np.array(obs.last_control)
    trim = np.array([problem.delta_e_trim, problem.delta_t_trim])
    samples = np.array([_clip_sequence(nominal + sigma * zk, last) for zk in z])
    eps = samples - nominal
    totals = []
    for k in range(len(z)):
        cost, penalty = _path_cost(obs.state, samples[k], last, obs.deck_prediction_m, problem, cfg)
        control_term = np.sum((nominal - trim) / sigma**2 * eps[k])
        barrier = penalty / (2.0 * cfg.barrier_sigma**2)
        totals.append(cost + temperature * (barrier + cfg.control_cost_weight * control_term))
    w = special.softmax(-np.array(totals) / temperature)
    updated = nominal + np.einsum("k,kti->ti", w, eps)
    if cfg.smoothing != "none":
        c = np.array([-3.0, 12.0, 17.0, 12.0, -3.0]) / 35.0
        if cfg.smoothing == "moving-average":
            c = np.full(5, 0.2)
        padded = np.vstack([history, updated, updated[-1], updated[-1]])
        updated = np.array([c @ padded[t : t + 5] for t in range(len(updated))])
    return _clip_sequence(updated, last), 1.0 / np.sum(w**2)


def _controller(cfg, problem=PROBLEM, seed=5):
    return MppiController(
        build_mppi_settings(cfg, problem),
        problem,
        AIRCRAFT,
        np.random.default_rng(seed),
        cfg.temperature,
        cfg.target_ess_fraction,
    )


@pytest.mark.parametrize(
    ("std", "smoothing", "gamma", "temperature", "target"),
    [(0.03, "none", 0.0, 3.0, 0.3), (0.4, "none", 0.5, 3.0, 0.3),
     (0.4, "savitzky-golay", 0.5, 1e4, None), (0.03, "savitzky-golay", 1.0, 3.0, 0.3),
     (0.05, "moving-average", 0.0, 30.0, 0.5)],
)  # fmt: skip
def test_control_is_the_weighted_mean_of_its_rollouts(std, smoothing, gamma, temperature, target):
    """Three iterations: the first from the trim sequence, each next from the update before
    shifted one step (its last move repeated), the temperature fixed or adapted by the
    documented rule. ``std = 0.4`` rad makes the increment limit bind (projection); with
    ``lambda = 1e4`` many clipped samples share the weight."""
    cfg = MppiConfig(
        num_samples=12, horizon=5, sampling_std_delta_e_rad=std, sampling_std_delta_t=std / 2,
        smoothing=smoothing, control_cost_weight=gamma, temperature=temperature,
        target_ess_fraction=target,
    )  # fmt: skip
    problem = PROBLEM._replace(q_load=2.0, n_z_max_g=1.02)  # the load penalty counts too
    ctrl = _controller(cfg, problem)
    draws = np.random.default_rng(5)  # the controller's stream: its only draws
    u0 = TRIM.control()
    ctrl.reset(u0)
    deck = 0.4 * np.sin(0.3 * np.arange(6))
    nominal, history = np.tile(u0, (5, 1)), np.array([u0, u0])
    obs = observe(start_state(1.5), deck, u0, WIND)
    for _ in range(3):
        z = draws.standard_normal((12, 5, 2))
        updated, ess = _expected_iteration(nominal, z, obs, temperature, problem, cfg, history)
        control, info = ctrl.step(obs)
        np.testing.assert_allclose(control, updated[0], rtol=0, atol=1e-10)
        assert info["ess"] == pytest.approx(ess, rel=1e-8)
        assert info["temperature"] == pytest.approx(temperature, rel=1e-12)
        nominal = np.vstack([updated[1:], updated[-1:]])
        np.testing.assert_allclose(ctrl.nominal, nominal, rtol=0, atol=1e-10)
        if target is not None:
            temperature *= math.sqrt(target / max(ess / 12, 1e-3))
        history = np.array([obs.last_control, control])
        obs = observe(
            obs.state + np.array([20.0, -0.5, 0.1, 0.0, 0.001, 0.01]), deck[::-1], control, WIND
        )
    assert ctrl.temperature == pytest.approx(temperature, rel=1e-12)


def test_the_rollouts_on_all_cores_give_the_serial_numbers():
    """150 samples (above the parallel threshold): the kernel with its rollouts on all cores
    gives the serial kernel's control, diagnostics and updated sequence over three
    iterations (one body per sample; the samples' sums are taken in the same order)."""
    cfg = MppiConfig(num_samples=150, horizon=6, sampling_std_delta_e_rad=0.05,
                     sampling_std_delta_t=0.03, smoothing="savitzky-golay")  # fmt: skip
    serial = MppiController(build_mppi_settings(cfg, PROBLEM, parallel=False), PROBLEM,
                            AIRCRAFT, np.random.default_rng(3), cfg.temperature)  # fmt: skip
    parallel = MppiController(build_mppi_settings(cfg, PROBLEM), PROBLEM, AIRCRAFT,
                              np.random.default_rng(3), cfg.temperature)  # fmt: skip
    assert parallel.settings.parallel and not serial.settings.parallel
    obs = observe(start_state(1.5), 0.3 * np.sin(0.3 * np.arange(7)), TRIM.control(), WIND)
    for c in (serial, parallel):
        c.reset(TRIM.control())
    for _ in range(3):
        (us, info_s), (up, info_p) = serial.step(obs), parallel.step(obs)
        info_s.pop("solve_time_s"), info_p.pop("solve_time_s")
        np.testing.assert_allclose(up, us, rtol=0, atol=1e-12)
        assert info_p == pytest.approx(info_s, rel=1e-9, abs=1e-12)
        np.testing.assert_allclose(parallel.nominal, serial.nominal, rtol=0, atol=1e-12)


# --- (c) determinism, (d) limits, fallback, config, flight --------------------------------


def _steps(ctrl, num_steps=4):
    ctrl.reset(TRIM.control())
    out, last = [], TRIM.control()
    for k in range(num_steps):
        control, info = ctrl.step(observe(start_state(1.0 + k), np.zeros(9), last, WIND))
        info.pop("solve_time_s")
        out.append((control, info))
        last = control
    return out


def test_a_seed_gives_the_same_controls_and_another_seed_others():
    a, b, c = (_steps(_controller(MppiConfig(), seed=s)) for s in (9, 9, 10))
    for (ua, ia), (ub, ib) in zip(a, b, strict=True):
        np.testing.assert_array_equal(ua, ub)
        assert ia == ib
    assert not np.array_equal(a[-1][0], c[-1][0])


def _assert_feasible(moves, previous):
    """Moves ``(T, M, 2)`` in the box, each within the increment limit of the one before
    (``previous`` before the first; from outside the box, the nearest box point is allowed)."""
    p, tol = PROBLEM, 1e-12
    lo, hi = np.array([p.delta_e_min, p.delta_t_min]), np.array([p.delta_e_max, p.delta_t_max])
    tau = np.array([p.delta_e_step_max, p.delta_t_step_max])
    prev = previous
    for move in moves:
        assert np.all(move >= lo - tol) and np.all(move <= hi + tol)
        allowed = np.maximum(tau, np.abs(np.clip(prev, lo, hi) - prev))
        assert np.all(np.abs(move - prev) <= allowed + tol)
        prev = move


def test_every_sample_and_the_output_respect_the_hard_limits():
    """Huge exploration noise from controls at and beyond the limits: every sampled move
    and the output lie in the box and within the increment limit of the move before."""
    p, rng = PROBLEM, np.random.default_rng(0)
    cfg = MppiConfig(sampling_std_delta_e_rad=1.0, sampling_std_delta_t=1.0, num_samples=30)
    ctrl = _controller(cfg)
    box = ([p.delta_e_min, p.delta_t_min], [p.delta_e_max, p.delta_t_max])
    for last in ([p.delta_e_max, p.delta_t_min], [-0.9, 0.99], [1.4, -0.2], TRIM.control()):
        last = np.array(last)
        ctrl.reset(np.clip(last, *box))
        obs = observe(start_state(rng.normal(0, 3)), np.zeros(9), last)
        control, info = ctrl.step(obs)
        samples = np.swapaxes(ctrl.workspace.samples, 0, 1)  # (H, K, 2)
        _assert_feasible(samples, np.broadcast_to(last, samples[0].shape))
        _assert_feasible(control[None, None, :], last[None, :])
        assert info["clipped_fraction"] > 0.2
        if np.array_equal(np.clip(last, *box), last):  # from outside, the step may exceed tau
            assert info["hard_violation"] == 0.0


def test_no_finite_cost_falls_back_to_the_last_control():
    ctrl = _controller(MppiConfig())
    ctrl.reset(TRIM.control())
    state = start_state()
    state[2] = np.nan
    last = TRIM.control() + np.array([0.01, -0.02])
    control, info = ctrl.step(observe(state, np.zeros(9), last))
    assert info["fallback"] == 1.0
    np.testing.assert_array_equal(control, last)
    assert ctrl.temperature == 1.0  # not adapted on a fallback


@pytest.mark.parametrize(
    ("key", "value"),
    [("sampling_std_delta_e_rad", 0.0), ("smoothing", "kalman"), ("num_samples", 1),
     ("control_cost_weight", 2.0), ("target_ess_fraction", 1.0)],
)  # fmt: skip
def test_bad_settings_name_the_field(key, value):
    with pytest.raises(ValidationError, match=key):
        MppiConfig(**{key: value})
    with pytest.raises(ConfigError, match=f"controller.mppi.{key}"):
        with_overrides(ScenarioConfig(), {f"controller.mppi.{key}": value})


def test_mppi_flies_a_short_approach_by_name(still_air_scenario):
    scenario = with_overrides(still_air_scenario, {"initial_x_m": -200.0})
    result = cl.simulate(scenario, controller="mppi", seed=3)
    s = result.summary
    assert s["status"] == "landed" and s["hard_constraint_violation"] == 0.0
    assert s["landing_error_m"] < 0.5
    for name in ("ess", "temperature", "min_cost", "fallback", "solve_time_s"):
        assert name in result.data.columns
    assert result.data["fallback"].iloc[:-1].eq(0.0).all()


def test_the_factory_builds_a_controller_with_the_capf_defaults():
    ctrl = build_run(ScenarioConfig(), 1, "mppi").controller
    check_controller(ctrl, "mppi")
    assert ctrl.settings.num_samples == 50 and ctrl.horizon == 8  # CapfConfig's N and H


@pytest.mark.parametrize("gamma", [0.5, 1.0])
def test_the_control_cost_term_moves_the_weights_of_an_offset_nominal(gamma):
    """A nominal held off trim at a high temperature: the path costs barely differ on the
    scale of ``lambda``, so the weights are set by ``gamma (u - u_trim)^T Sigma^-1 eps``
    (``lambda`` cancels in it). The control and the warm start are the recomputed weighted
    mean; the same recomputation with the term's sign flipped gives a clearly different
    control. (The trim-started cases above have ``u - u_trim = 0`` on the first step.)"""
    std, temperature = 0.03, 1e4
    cfg = MppiConfig(
        num_samples=12, horizon=5, sampling_std_delta_e_rad=std, sampling_std_delta_t=std / 2,
        smoothing="none", control_cost_weight=gamma, temperature=temperature,
        target_ess_fraction=None,
    )  # fmt: skip
    ctrl = _controller(cfg)
    draws = np.random.default_rng(5)  # the controller's stream: its only draws
    u0 = TRIM.control()
    ctrl.reset(u0)
    offset = np.array([0.02, -0.01])
    nominal = np.tile(u0 + offset, (5, 1))
    ctrl.nominal[:] = nominal
    deck = 0.4 * np.sin(0.3 * np.arange(6))
    history = np.array([u0, u0])
    obs = observe(start_state(1.5), deck, u0, WIND)
    z = draws.standard_normal((12, 5, 2))
    updated, ess = _expected_iteration(nominal, z, obs, temperature, PROBLEM, cfg, history)
    flipped, ess_flipped = _expected_iteration(
        nominal, z, obs, temperature, PROBLEM,
        cfg.model_copy(update={"control_cost_weight": -gamma}), history,
    )  # fmt: skip
    control, info = ctrl.step(obs)
    np.testing.assert_allclose(control, updated[0], rtol=0, atol=1e-10)
    assert info["ess"] == pytest.approx(ess, rel=1e-8)
    np.testing.assert_allclose(ctrl.nominal, np.vstack([updated[1:], updated[-1:]]), atol=1e-10)
    # The term moves the weights: 1 < ESS < K, and the other sign moves the control by
    # far more than the tolerance above (a sign error cannot pass).
    assert 1.5 < ess < 11.0 and 1.5 < ess_flipped < 11.0
    assert np.max(np.abs(flipped[0] - updated[0])) > 0.1 * std
