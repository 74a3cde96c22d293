"""``lqr-bound``: the LQI given chosen parts of the truth. Its wind preview against a batch
least-squares solution of the same LQ problem, the wind's jump against the air data's own
derivative, every switch off against the causal ``lqr`` (the same landing), and what each
switch hands it."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

import carrier_landing as cl
from carrier_landing.aircraft.model import air_data
from carrier_landing.aircraft.parameters import ActuatorLimits, get_preset
from carrier_landing.aircraft.trim import trim
from carrier_landing.config import (
    ControllerConfig,
    LqrBoundConfig,
    LqrConfig,
    named_scenario,
    with_overrides,
)
from carrier_landing.control.interface import ControllerSetup, Observation
from carrier_landing.control.linear.linearize import U_R, W_R
from carrier_landing.control.linear.lqr import Lqr
from carrier_landing.control.linear.lqr_bound import LqrBound, state_preview_gains, wind_jump
from carrier_landing.control.problem import build_problem
from carrier_landing.control.registry import is_non_causal
from carrier_landing.errors import ControllerError
from carrier_landing.simulation.loop import information
from carrier_landing.simulation.setup import build_run
from linear_baselines import batch_first_move

DT = 0.02


class Lags:
    elevator_time_constant_s = 0.028
    elevator_rate_limit_radps = 3.49
    throttle_time_constant_s = 0.1


def _setup(settings, truth):
    preset = get_preset("silver-fox")
    point = trim(preset.params, preset.reference_speed_mps, preset.glide_slope_deg)
    problem = build_problem(ControllerConfig(), preset, point, ActuatorLimits(), DT)
    return ControllerSetup("lqr-bound", DT, problem, preset.params, point, ActuatorLimits(),
                           np.random.default_rng(0), settings, Lags(), truth)  # fmt: skip


def _bound(preview_steps=50, truth=object(), **switches) -> LqrBound:
    return LqrBound(_setup(LqrBoundConfig(preview_steps=preview_steps, **switches), truth))


def test_the_state_preview_gains_are_the_batch_optimum():
    """``-K x0 - sum_j M_j e_j`` is the first move of the LQ problem with any known
    disturbance vectors ``e_j`` over the preview and none after."""
    d = _bound().design
    rng = np.random.default_rng(11)
    nx, steps = d.a.shape[0], 40
    x0 = rng.normal(0.0, 0.1, nx)
    e = np.zeros((140, nx))
    e[:steps] = rng.normal(0.0, 0.05, (steps, nx))
    expected = -d.k @ x0 - np.einsum("jcn,jn->c", state_preview_gains(d, steps), e[:steps])
    np.testing.assert_allclose(batch_first_move(d, x0, e), expected, rtol=1e-7, atol=1e-10)


def test_the_wind_feedforward_is_the_optimum_for_the_previewed_wind():
    """The command from a previewed wind equals the batch optimum for the disturbances that
    wind makes over the preview (``G`` times the change of ``W_h + tan(gamma_ref) W_x``
    from now, ``J dW`` at each change), plus the last previewed wind held after it (the
    one the jumps reached) through the causal design's own tail gain ``K_inf - sum_j K_j``."""
    bound = _bound(preview_steps=30)
    d, tan = bound.design, bound.problem.tan_gamma_ref
    rng = np.random.default_rng(5)
    wind = np.cumsum(rng.normal(0.0, 0.2, (31, 2)), axis=0)  # now, then 30 steps
    kinematic = wind[:, 1] + tan * wind[:, 0]
    jump = wind_jump(bound.trim.theta_rad, d.a.shape[0])
    e = np.zeros((120, d.a.shape[0]))
    e[:30] = d.g[:, 0] * (kinematic[:30] - kinematic[0])[:, None] + np.diff(wind, axis=0) @ jump.T
    tail = (d.k_inf - d.preview.sum(axis=0)) * (kinematic[30] - kinematic[0])
    expected = batch_first_move(d, np.zeros(d.a.shape[0]), e) - tail
    np.testing.assert_allclose(-bound._wind_feedforward(wind), expected, rtol=1e-7, atol=1e-10)


def test_the_wind_jump_is_the_air_datas_derivative():
    theta = 0.07
    state = np.array([0.0, 0.0, 28.0, 2.0, theta, 0.0])
    jump = wind_jump(theta, 8)
    for channel, (dx, dh) in enumerate(((1e-6, 0.0), (0.0, 1e-6))):
        _, _, u0, w0 = air_data(state, 0.0, 0.0)
        _, _, u1, w1 = air_data(state, dx, dh)
        np.testing.assert_allclose([jump[U_R, channel], jump[W_R, channel]],
                                   [(u1 - u0) / 1e-6, (w1 - w0) / 1e-6], atol=1e-8)  # fmt: skip
    assert np.count_nonzero(jump) == 4  # only the air-relative velocities move


def _short(overrides=None):
    short = {"environment.wind.scale": "moderate", "initial_x_m": -300.0}
    base = with_overrides(named_scenario("realistic"), short)
    return with_overrides(base, {f"controller.lqr_bound.{k}": v
                                 for k, v in (overrides or {}).items()})  # fmt: skip


OFF = {"true_state": False, "true_deck": False, "true_wind": False}


def test_every_switch_off_is_the_causal_lqr():
    causal = cl.simulate(_short(), seed=3, controller="lqr").summary
    bound = cl.simulate(_short(OFF), seed=3, controller="lqr-bound").summary
    assert bound["status"] == causal["status"] == "landed"
    assert bound["landing_error_m"] == causal["landing_error_m"]
    assert bound["rmse_m"] == causal["rmse_m"]


def test_the_true_state_removes_the_navigation_error():
    """The realistic navigation's biases set much of the causal error; the true state alone
    takes most of it away (four seeds of a short approach; docs/comparison.md: the state's
    part of the gap)."""
    rmse = {}
    for name, switches in (("measured", OFF), ("true", {**OFF, "true_state": True})):
        flights = [cl.simulate(_short(switches), seed=s, controller="lqr-bound").summary
                   for s in range(1, 5)]  # fmt: skip
        assert all(f["status"] == "landed" for f in flights)
        rmse[name] = np.mean([f["rmse_m"] for f in flights])
    assert rmse["true"] < 0.6 * rmse["measured"]


@pytest.mark.parametrize(
    ("switches", "expected"),
    [
        (OFF, ("measured", "air-data", "predicted")),
        ({**OFF, "true_state": True}, ("true", "air-data", "predicted")),
        ({**OFF, "true_deck": True}, ("measured", "air-data", "true")),
        ({**OFF, "true_wind": True}, ("measured", "true", "predicted")),
        ({}, ("true", "true", "true")),
    ],
)
def test_information_names_the_truths_it_reads(switches, expected):
    info = information(build_run(_short(switches), 1, "lqr-bound"))
    assert (info["state"], info["wind"], info["deck"]) == expected
    assert info["preview_s"] == pytest.approx(1.0)


def test_it_is_a_bound_and_needs_the_truth():
    assert is_non_causal("lqr-bound")
    with pytest.raises(ControllerError, match="non-causal"):
        _bound(truth=None)


class _Truth:
    """A truth preview whose answers are set by the test; it keeps what it was asked."""

    def __init__(self, state, deck_term, wind):
        self.step, self.state = 5, state
        self._answer = SimpleNamespace(deck_term_m=deck_term, wind=wind)
        self.asked = []

    def preview(self, path, state):
        self.asked.append((path.copy(), state.copy()))
        return self._answer


def _observation(state, deck, wind, last):
    return Observation(5, 0.1, state, deck, float("nan"), wind[0], wind[1], last)


def test_what_the_bound_is_told_is_what_the_causal_lqr_would_do_with_it():
    """A bound told the deck and the wind (held over the preview) commands what the causal
    LQR commands when its deck prediction and air data happen to be those truths; the
    preview is asked along the measured state's straight path when the state is not
    told; and a wind that changes over the preview moves the command by the batch LQ
    optimum's first move for the disturbances it makes (its sign included)."""
    n = 50
    settings = LqrBoundConfig(preview_steps=n, true_deck=True, true_wind=True, true_state=False)
    bound = LqrBound(_setup(settings, object()))
    point, problem = bound.trim, bound.problem
    measured = point.state(-300.0, 300.0 * problem.tan_gamma_ref + 0.1)  # 0.1 m high
    true_state = measured + np.array([0.0, -0.05, 0.05, 0.0, 0.0, 0.0])
    rng = np.random.default_rng(2)
    deck_true = 0.05 * np.sin(np.arange(n + 1) * 0.07)
    held = np.tile([0.1, 0.05], (n + 1, 1))
    last = point.control()
    obs = _observation(measured, np.zeros(n + 1), (0.2, -0.1), last)
    truth = _Truth(true_state, deck_true, held)
    bound = LqrBound(_setup(settings, truth))
    causal = Lqr(_setup(LqrConfig(preview_steps=n), None))
    told, _ = bound.step(obs)
    expected, _ = causal.step(obs._replace(deck_prediction_m=deck_true, wind_x_mps=0.1,
                                           wind_h_mps=0.05))  # fmt: skip
    np.testing.assert_allclose(told, expected, rtol=0, atol=1e-12)
    assert np.any(np.abs(told - causal_first(obs, n)) > 1e-6)  # the truths mattered
    path, state = truth.asked[0]
    np.testing.assert_array_equal(state, measured)  # not the true state
    u, w, theta = measured[2], measured[3], measured[4]
    x_dot, h_dot = u * np.cos(theta) + w * np.sin(theta), u * np.sin(theta) - w * np.cos(theta)
    j = np.arange(1, n + 1) * DT
    np.testing.assert_allclose(path[:, 0], measured[0] + x_dot * j, rtol=1e-12)
    np.testing.assert_allclose(path[:, 1], measured[1] + h_dot * j, rtol=1e-12)
    # A wind changing over the preview: the command moves by the batch optimum's move.
    wind = (
        held
        + np.cumsum(rng.normal(0.0, 0.01, (n + 1, 2)), axis=0) * (np.arange(n + 1) > 0)[:, None]
    )
    varying = LqrBound(_setup(settings, _Truth(true_state, deck_true, wind)))
    moved, _ = varying.step(obs)
    d, tan = bound.design, problem.tan_gamma_ref
    kinematic = wind[:, 1] + tan * wind[:, 0]
    e = np.zeros((120, d.a.shape[0]))
    jump = wind_jump(point.theta_rad, d.a.shape[0])
    e[:n] = d.g[:, 0] * (kinematic[:n] - kinematic[0])[:, None] + np.diff(wind, axis=0) @ jump.T
    tail = (d.k_inf - d.preview.sum(axis=0)) * (kinematic[n] - kinematic[0])
    np.testing.assert_allclose(moved - told, batch_first_move(d, np.zeros(d.a.shape[0]), e) - tail,
                               rtol=1e-7, atol=1e-10)  # fmt: skip
    assert np.max(np.abs(moved - told)) > 1e-4


def causal_first(obs, n):
    return Lqr(_setup(LqrConfig(preview_steps=n), None)).step(obs)[0]
