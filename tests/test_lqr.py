"""The ``lqr`` baseline against independent answers: the discrete Riccati equation's
residual, python-control's ``dlqr`` (tests only), the preview feedforward against a batch
least-squares solution of the same LQ problem over a long horizon, and the deck
feedforward's sign; then it flies."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from carrier_landing.aircraft.parameters import ActuatorLimits, get_preset
from carrier_landing.aircraft.state import THETA, H, U, W, X
from carrier_landing.aircraft.trim import trim
from carrier_landing.config import ControllerConfig, LqrConfig
from carrier_landing.control.interface import ControllerSetup, Observation, frozen
from carrier_landing.control.linear.linearize import E_H
from carrier_landing.control.linear.lqr import Lqr, LqrSpec, design_lqr
from carrier_landing.control.problem import build_problem, input_violation
from carrier_landing.guidance.glide_slope import glide_slope_height
from linear_baselines import assert_config_is_the_spec, batch_first_move, short_approach_summary
from loop_sweep import sweep_margins

DT = 0.02


class Lags:
    elevator_time_constant_s = 0.028
    elevator_rate_limit_radps = 3.49
    throttle_time_constant_s = 0.1


def _setup(preset_name="paper", actuators=None, spec=None) -> ControllerSetup:
    preset = get_preset(preset_name)
    point = trim(preset.params, preset.reference_speed_mps, preset.glide_slope_deg)
    problem = build_problem(ControllerConfig(), preset, point, ActuatorLimits(), DT)
    return ControllerSetup("lqr", DT, problem, preset.params, point, ActuatorLimits(),
                           np.random.default_rng(0), spec, actuators)  # fmt: skip


def _design(preset_name="paper", actuators=None, spec=LqrSpec()):
    s = _setup(preset_name, actuators)
    return design_lqr(s.aircraft, s.trim, s.problem, DT, spec, actuators)


CASES = [("paper", None), ("silver-fox", Lags())]


@pytest.mark.parametrize(("name", "lags"), CASES)
def test_the_gain_solves_the_discrete_riccati_equation(name, lags):
    d = _design(name, lags)
    a, b, q, r, n, p = d.a, d.b, d.q, d.r, d.n, d.p
    gram = r + b.T @ p @ b
    residual = a.T @ p @ a - p - (a.T @ p @ b + n) @ np.linalg.solve(gram, b.T @ p @ a + n.T) + q
    assert np.max(np.abs(residual)) < 1e-8 * np.max(np.abs(p))
    np.testing.assert_allclose(p, p.T, atol=1e-9 * np.max(np.abs(p)))
    assert np.all(np.linalg.eigvalsh((p + p.T) / 2) > 0)
    assert d.spectral_radius < 1.0


@pytest.mark.parametrize(("name", "lags"), CASES)
def test_the_gain_matches_python_control_dlqr(name, lags):
    d = _design(name, lags)
    k, s, eigenvalues = control.dlqr(d.a, d.b, d.q, d.r, d.n)
    np.testing.assert_allclose(d.k, k, rtol=1e-6, atol=1e-9 * np.max(np.abs(k)))
    np.testing.assert_allclose(d.p, s, rtol=1e-6, atol=1e-9 * np.max(np.abs(s)))
    assert d.spectral_radius == pytest.approx(np.max(np.abs(eigenvalues)), rel=1e-9)


def test_the_weights_are_the_nmpc_cost_on_the_linear_outputs():
    """``X' Q X`` at a state with only a height error, an airspeed error and a pitch rate
    is ``q_h e^2 + q_V dV^2 + q_q q^2``; the increment cost ``s (v - v_prev)^2`` appears as
    ``R = r + s`` and ``N = -s`` on the previous command."""
    setup = _setup()
    d = _design()
    p = setup.problem
    n = d.model.a_d.shape[0]
    x = np.zeros(d.a.shape[0])
    x[E_H] = 0.7
    x[4] = 0.05  # q
    x[n] = 2.0  # iota
    cost = x @ d.q @ x
    expected = p.q_height * 0.49 + (p.q_pitch_rate) * 0.0025 + p.q_height * 0.2**2 * 4.0
    assert cost == pytest.approx(expected, rel=1e-12)
    np.testing.assert_allclose(np.diag(d.r), [p.r_delta_e + p.s_delta_e, p.r_delta_t + p.s_delta_t])
    np.testing.assert_allclose(d.n[n + 1 :], -np.diag([p.s_delta_e, p.s_delta_t]))


def test_the_preview_feedforward_is_the_batch_optimum():
    """The first move of ``min sum_{k<T} (x'Qx + u'Ru + 2x'Nu) + x_T' P x_T`` subject to
    ``x+ = Ax + Bu + G d_k`` (stacked and solved by least squares, T = 120 steps), for a
    disturbance sequence over the first 50 steps and nothing after, equals
    ``-K x0 - sum_j K_j d_j``."""
    d = _design("silver-fox", Lags())
    rng = np.random.default_rng(7)
    x0 = rng.normal(0, 0.1, d.a.shape[0])
    disturbance = np.zeros(120)
    disturbance[: d.spec.preview_steps] = rng.normal(0, 0.5, d.spec.preview_steps)
    u = batch_first_move(d, x0, disturbance[:, None] * d.g[:, 0])
    expected = -d.k @ x0 - d.preview.T @ disturbance[: d.spec.preview_steps]
    np.testing.assert_allclose(u, expected, rtol=1e-7, atol=1e-10)
    # The constant-disturbance gain is the sum of the preview gains to infinity.
    assert d.preview_tail < 0.02
    np.testing.assert_allclose(d.k_inf, d.preview.sum(axis=0), rtol=0.02)


def _observation(setup, deck, last=None, step=0, wind=(0.0, 0.0)):
    state = setup.trim.state(-500.0, 500.0 * setup.problem.tan_gamma_ref)
    return Observation(step, step * DT, frozen(state), frozen(deck), float(deck[0]),
                       wind[0], wind[1],
                       frozen(setup.trim.control() if last is None else last))  # fmt: skip


def test_a_rising_deck_raises_the_commanded_path():
    """On the slope at trim, a deck predicted to rise (zero now) makes the LQR pitch up
    (elevator below trim: C_m,de < 0), a sinking one down by as much (linear), and the
    linear model flown with the commands climbs above the slope before the deck moves."""
    setup = _setup()
    ramp = np.linspace(0.0, 0.5, LqrSpec().preview_steps + 1)
    controls = {}
    for name, deck in (("flat", 0 * ramp), ("rising", ramp), ("sinking", -ramp)):
        ctrl = Lqr(setup)
        controls[name], _ = ctrl.step(_observation(setup, deck))
    trim_control = setup.trim.control()
    np.testing.assert_allclose(controls["flat"], trim_control, atol=1e-9)
    assert controls["rising"][0] < trim_control[0] - 1e-4
    d = Lqr(setup).design
    x = np.zeros(d.a.shape[0])
    x = d.a @ x + d.b @ (controls["rising"] - trim_control)
    x = d.a @ x + d.b @ (controls["rising"] - trim_control)
    x = d.a @ x + d.b @ (controls["rising"] - trim_control)
    assert x[E_H] > 0.0  # h - h_ref with the deck still at zero: above the slope
    np.testing.assert_allclose(
        controls["sinking"] - trim_control, trim_control - controls["rising"]
    )


def test_commands_stay_inside_the_hard_limits():
    """Far off the slope the law asks for more than the actuators can give: the command is
    projected onto the box and the increment bound (Eqs. 13-14)."""
    setup = _setup()
    ctrl = Lqr(setup)
    last = setup.trim.control()
    deck = np.zeros(ctrl.horizon + 1)
    for k, offset in enumerate((40.0, -40.0, 40.0)):
        obs = _observation(setup, deck + offset, last, step=k)
        command, _ = ctrl.step(obs)
        assert input_violation(command, last, setup.problem) == 0.0
        assert abs(command[0] - last[0]) == pytest.approx(setup.limits.delta_e_step_max)
        last = command


def test_the_controller_state_is_the_design_state():
    """At trim with a height offset, the controller's state is ``e_h`` alone, and its
    command is ``trim - K[:, e_h] e_h`` (with a flat deck and no wind)."""
    setup = _setup()
    ctrl = Lqr(setup)
    deck = np.full(ctrl.horizon + 1, -0.3)  # 0.3 m below the slope's deck: 0.3 m high
    obs = _observation(setup, deck)
    x = ctrl.state(obs)
    expected = np.zeros_like(x)
    expected[E_H] = 0.3
    np.testing.assert_allclose(x, expected, atol=1e-9)
    command, _ = ctrl.step(obs)
    np.testing.assert_allclose(command, setup.trim.control() - ctrl.design.k[:, E_H] * 0.3,
                               atol=1e-12)  # fmt: skip


def test_the_sensed_wind_is_fed_forward_held():
    """Trimmed in the air mass of a headwind with an updraft (so the air-relative state is
    the trim's), the LQR's command is ``trim - K_inf (W_h + tan(gamma_ref) W_x)``: nose down
    against the net updraft; without wind feed-forward, the trim."""
    setup = _setup()
    deck = np.zeros(LqrSpec().preview_steps + 1)
    wind = (-10.0, 1.5)  # a headwind steepens the inertial path: it partly cancels
    obs = _observation(setup, deck, wind=wind)
    state, theta = np.array(obs.state), setup.trim.theta_rad
    state[U] += wind[0] * math.cos(theta) + wind[1] * math.sin(theta)
    state[W] += wind[0] * math.sin(theta) - wind[1] * math.cos(theta)
    obs = obs._replace(state=frozen(state))
    ctrl = Lqr(setup)
    command, info = ctrl.step(obs)
    held = wind[1] + setup.problem.tan_gamma_ref * wind[0]
    trim_control = setup.trim.control()
    np.testing.assert_allclose(command - trim_control, -ctrl.design.k_inf * held, rtol=1e-7)
    assert command[0] > trim_control[0]  # nose down
    assert info["lqr_wind_delta_e_rad"] == pytest.approx(command[0] - trim_control[0], rel=1e-7)
    quiet = Lqr(setup._replace(settings=LqrSpec(wind_feedforward=False)))
    np.testing.assert_allclose(quiet.step(obs)[0], trim_control, atol=1e-12)


def test_the_actuator_states_follow_the_lags():
    """With lags in the design model, the controller's own actuator states follow its
    commands through ``d+ = e^{-dt/T} d + (1 - e^{-dt/T}) v`` (deviations from trim)."""
    setup = _setup("silver-fox", Lags())
    ctrl = Lqr(setup)
    deck = np.full(ctrl.horizon + 1, -0.5)
    command, _ = ctrl.step(_observation(setup, deck))
    v = command - setup.trim.control()
    decay = np.exp(-DT / np.array([0.028, 0.1]))
    np.testing.assert_allclose(ctrl._lags, (1 - decay) * v, rtol=1e-10)
    x = ctrl.state(_observation(setup, deck, last=command, step=1))
    np.testing.assert_allclose(x[5:7], (1 - decay) * v, rtol=1e-10)


def test_the_config_section_is_the_spec():
    """``[controller.lqr]`` has exactly the design's fields, with the same defaults, and
    ``ControllerConfig`` carries it."""
    assert_config_is_the_spec(LqrConfig, LqrSpec, "lqr")


@pytest.mark.parametrize("scenario", ["paper", "realistic"])
def test_lqr_lands_a_short_approach(scenario):
    summary = short_approach_summary(scenario, "lqr")
    assert math.isfinite(summary["loads"]["n_z_std_g"])


@pytest.mark.parametrize(("name", "lags"), CASES)
def test_the_published_margins_are_the_loops_python_control_builds(name, lags):
    """Each channel's loop rebuilt with python-control: the plant ``X+ = A X + B v`` with
    output ``K X``, the other channel closed by ``v = -K X`` (negative feedback), broken at
    this channel's input, so ``L = [K (zI - A)^-1 B (I + F K (zI - A)^-1 B)^-1]_cc`` with
    ``F`` selecting the other channel. Its numpy-swept margins are the ones
    ``design_report`` publishes; an LQR loop keeps well clear of -1."""
    setup = _setup(name, lags)
    ctrl = Lqr(setup)
    d = ctrl.design
    report = ctrl.design_report()
    plant = control.ss(d.a, d.b, d.k, np.zeros((2, 2)), DT)
    for channel, loop_name in enumerate(("elevator", "throttle")):
        other = np.zeros((2, 2))
        other[1 - channel, 1 - channel] = 1.0
        closed = control.feedback(plant, other, sign=-1)
        loop = closed[channel, channel]
        pms, gms, disk = sweep_margins(loop, DT)
        mine = {m.loop: m for m in d.margins}[loop_name]
        np.testing.assert_allclose(np.sort(pms), np.sort(mine.phase_margins_deg), atol=0.01)
        np.testing.assert_allclose(np.sort(gms), np.sort(mine.gain_margins_db), atol=0.01)
        assert disk == pytest.approx(mine.stability_margin, abs=1e-3)
        assert report[f"{loop_name}_stability_margin"] == pytest.approx(disk, abs=1e-3)
        if pms.size:
            assert report[f"{loop_name}_phase_margin_deg"] == pytest.approx(
                pms[np.argmin(np.abs(pms))], abs=0.01
            )
            _, pm, _, _, wgc, _ = control.stability_margins(loop, method="frd")
            assert pm == pytest.approx(mine.phase_margin_deg, abs=0.5)
            assert wgc == pytest.approx(mine.gain_crossover_radps, rel=0.01)
        assert disk > 0.3


def test_a_trim_off_the_slope_feeds_its_drift_forward():
    """Trimmed 1 deg shallower than the slope, the aircraft at that trim on the slope
    (``e_h = 0``, flat deck, still air) leaves it at ``drift = V sin(gamma_1) + cos(gamma_1)
    V tan(-gamma_0)`` (by hand); the command is ``trim - K_inf drift`` (the held part of
    ``d`` in the module docstring), pitching down (elevator above trim) to stay on."""
    preset = get_preset("paper")
    shallow = trim(preset.params, preset.reference_speed_mps, preset.glide_slope_deg + 1.0)
    problem = build_problem(ControllerConfig(), preset, shallow, ActuatorLimits(), DT)
    setup = ControllerSetup("lqr", DT, problem, preset.params, shallow, ActuatorLimits(),
                            np.random.default_rng(0), None, None)  # fmt: skip
    ctrl = Lqr(setup)
    v, g0 = preset.reference_speed_mps, math.radians(preset.glide_slope_deg)
    g1 = math.radians(preset.glide_slope_deg + 1.0)
    drift = v * math.sin(g1) + math.cos(g1) * v * math.tan(-g0)
    assert drift > 0.5  # climbs away from the slope
    assert ctrl.design.model.drift_mps == pytest.approx(drift, rel=1e-9)
    deck = np.zeros(ctrl.horizon + 1)
    obs = _observation(setup, deck)
    state = np.array(obs.state)
    assert state[H] == pytest.approx(glide_slope_height(state[X], 0.0, problem), abs=1e-9)
    assert state[THETA] == shallow.theta_rad
    np.testing.assert_allclose(ctrl.state(obs), 0.0, atol=1e-9)
    command, _ = ctrl.step(obs)
    expected = shallow.control() - ctrl.design.k_inf * drift
    np.testing.assert_allclose(command, expected, rtol=1e-9, atol=1e-12)
    assert command[0] > shallow.delta_e + 1e-4  # nose down


def test_the_integrator_is_frozen_while_saturated():
    """Held 300 m below the slope the elevator runs to its increment bound and then its
    limit, the integral's push in the same direction: the integral of ``e_h`` stays at
    zero all along; 0.1 m below, unsaturated, one step integrates ``dt e_h``."""
    setup = _setup()
    ctrl = Lqr(setup)
    d = ctrl.design
    n = d.model.a_d.shape[0]
    assert d.k[0, n] < 0.0  # -K iota: a negative integral (below the slope) lowers delta_e
    last = setup.trim.control()
    deck = np.full(ctrl.horizon + 1, 300.0)  # the slope 300 m above the aircraft
    saturated = 0
    for k in range(100):
        command, info = ctrl.step(_observation(setup, deck, last, step=k))
        assert input_violation(command, last, setup.problem) == 0.0
        assert command[0] < last[0] or command[0] == setup.limits.delta_e_min
        saturated += command[0] == setup.limits.delta_e_min
        assert info["lqr_integral_ms"] == 0.0
        last = command
    assert saturated > 10
    small = Lqr(setup)
    command, info = small.step(_observation(setup, deck / 3000.0))
    assert abs(command[0] - setup.trim.delta_e) < setup.limits.delta_e_step_max
    assert info["lqr_integral_ms"] == pytest.approx(-DT * 0.1, rel=1e-9)
