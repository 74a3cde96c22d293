"""The ``acls-pid`` baseline against independent answers: its loops rebuilt from the design
model and the gains with python-control (tests only) have the margins the design asked
for and reports; the controller flies the designed linear law; a rising deck raises the
commanded path; the commands respect the hard limits; it lands."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from carrier_landing.aircraft.model import air_data
from carrier_landing.aircraft.parameters import ActuatorLimits, get_preset
from carrier_landing.aircraft.state import THETA, H, Q, U, W, X
from carrier_landing.aircraft.trim import trim
from carrier_landing.config import AclsConfig, ControllerConfig
from carrier_landing.control.interface import ControllerSetup, Observation, frozen
from carrier_landing.control.linear.acls import AclsPid
from carrier_landing.control.linear.acls_design import (
    AclsSpec,
    check_design,
    closed_loop,
    design_acls,
    lead_response,
    with_lead,
)
from carrier_landing.control.linear.linearize import E_H, Q_DEV, LoopMargins
from carrier_landing.control.problem import build_problem, input_violation
from carrier_landing.guidance.glide_slope import glide_slope_height
from linear_baselines import assert_config_is_the_spec, short_approach_summary
from loop_sweep import sweep_margins

DT = 0.02


class Lags:
    elevator_time_constant_s = 0.028
    elevator_rate_limit_radps = 3.49
    throttle_time_constant_s = 0.1


CASES = [("paper", None), ("silver-fox", Lags())]


def _setup(preset_name="paper", actuators=None) -> ControllerSetup:
    preset = get_preset(preset_name)
    point = trim(preset.params, preset.reference_speed_mps, preset.glide_slope_deg)
    problem = build_problem(ControllerConfig(), preset, point, ActuatorLimits(), DT)
    return ControllerSetup("acls-pid", DT, problem, preset.params, point, ActuatorLimits(),
                           np.random.default_rng(0), None, actuators)  # fmt: skip


def _design(preset_name="paper", actuators=None, spec=AclsSpec()):
    s = _setup(preset_name, actuators)
    return design_acls(s.aircraft, s.trim, s.problem.tan_gamma_ref, DT, spec, actuators)


# Which connection each break leaves open: (the two closed connections, input, output).
_BREAKS = {
    "elevator": ([["plant.dt", "apc.dt_c"], ["eps.hc_used", "glide.hc"]], "plant.de", "de.de_c"),
    "throttle": ([["plant.de", "de.de_c"], ["eps.hc_used", "glide.hc"]], "plant.dt", "apc.dt_c"),
    "climb_command": (
        [["plant.de", "de.de_c"], ["plant.dt", "apc.dt_c"]],
        "eps.hc_used",
        "glide.hc",
    ),
}
_ALWAYS = [
    ["glide.e", "plant.e"],
    ["eps.edot", "plant.edot"],
    ["q_gain.q", "plant.q"],
    ["path_pi.eps", "eps.eps"],
    ["de.de_q", "q_gain.de_q"],
    ["de.de_pi", "path_pi.de_pi"],
    ["apc.v", "plant.v"],
]


def _loops(design):
    """The three loops at their breaks (``L = -T(in -> out)``), assembled by python-control
    from the plant (the design model's ZOH matrices, outputs q, e_h, e_h_dot, V) and the
    controller written as transfer functions in ``z``:
    ``delta_e = K_q q - (K_hdot + K_i dt / (z - 1)) eps``, ``eps = -K_h e_h - e_h_dot``,
    ``delta_t = -(K_V + K_Vi dt / (z - 1)) a z / (z - 1 + a) V``."""
    m, g = design.model, design.gains
    rows = np.zeros((4, m.a_d.shape[0]))
    rows[0, Q_DEV], rows[1, E_H] = 1.0, 1.0
    rows[2], rows[3] = m.c_rate, m.c_airspeed
    z = control.tf([1, 0], [1], DT)
    a_f = 1 - math.exp(-DT / g.airspeed_filter_s)
    systems = [
        control.ss(m.a_d, m.b_d, rows, np.zeros((4, 2)), DT, name="plant",
                   inputs=["de", "dt"], outputs=["q", "e", "edot", "v"]),
        control.ss([], [], [], [[-g.k_h]], DT, name="glide", inputs=["e"], outputs=["hc"]),
        control.summing_junction(inputs=["hc_used", "-edot"], output="eps", dt=DT, name="eps"),
        control.ss([], [], [], [[g.k_q]], DT, name="q_gain", inputs=["q"], outputs=["de_q"]),
        control.tf2ss(g.k_hdot + g.k_i * DT / (z - 1), name="path_pi", inputs=["eps"],
                      outputs=["de_pi"]),
        control.summing_junction(inputs=["de_q", "-de_pi"], output="de_c", dt=DT, name="de"),
        control.tf2ss(-(g.k_v + g.k_vi * DT / (z - 1)) * a_f * z / (z - (1 - a_f)), name="apc",
                      inputs=["v"], outputs=["dt_c"]),
    ]  # fmt: skip
    loops = {}
    for name, (closed, inp, out) in _BREAKS.items():
        through = control.interconnect(
            systems, connections=_ALWAYS + closed, inplist=[inp], outlist=[out]
        )
        loops[name] = -through
    return loops


@pytest.mark.parametrize(("name", "lags"), CASES)
def test_the_loops_have_the_designed_margins(name, lags):
    """The loops python-control assembles, swept by numpy: the margins the design reports,
    each meeting the requirements; python-control's own phase margin and crossover agree.
    (Its gain margins are not used: on these type-2 loops, whose phase hovers near -180
    deg at low frequency where |L| ~ 1e8, both its 'poly' and 'frd' methods report
    crossings the frequency response does not have.)"""
    design = _design(name, lags)
    spec = design.spec
    reported = {m.loop: m for m in design.margins}
    loops = _loops(design)
    for loop_name, loop in loops.items():
        mine = reported[loop_name]
        pms, gms, disk = sweep_margins(loop, DT)
        np.testing.assert_allclose(np.sort(pms), np.sort(mine.phase_margins_deg), atol=0.01)
        np.testing.assert_allclose(np.sort(gms), np.sort(mine.gain_margins_db), atol=0.01)
        assert disk == pytest.approx(mine.stability_margin, abs=1e-3)
        assert np.all(np.abs(gms) >= spec.min_gain_margin_db)
        assert np.all(pms >= spec.min_phase_margin_deg)
        # On a dense grid of its own (its default grid's interpolation was 0.7 deg off).
        response = control.frd(loop, np.logspace(-3, np.log10(np.pi / DT), 20_000))
        _, pm, _, _, wgc, _ = control.stability_margins(response)
        assert pm == pytest.approx(mine.phase_margin_deg, abs=0.05)
        assert wgc == pytest.approx(mine.gain_crossover_radps, rel=1e-3)
    # What was asked for, where it was asked (the loop-at-a-time breaks, all else closed).
    assert reported["elevator"].gain_crossover_radps == pytest.approx(
        spec.flight_path_crossover_radps, rel=1e-6
    )
    assert reported["elevator"].phase_margin_deg == pytest.approx(
        spec.flight_path_phase_margin_deg, abs=1e-4
    )
    assert reported["climb_command"].gain_crossover_radps == pytest.approx(
        spec.glide_slope_crossover_radps, rel=1e-6
    )
    assert reported["throttle"].gain_crossover_radps == pytest.approx(
        spec.apc_crossover_radps, rel=1e-6
    )
    assert reported["throttle"].phase_margin_deg == pytest.approx(
        spec.apc_phase_margin_deg, abs=1e-4
    )
    assert design.gains.k_q > 0.0  # the pitch-rate damping the phase margin needed
    poles = control.poles(control.feedback(loops["elevator"], 1, sign=-1))
    assert np.max(np.abs(poles)) < 1.0


def test_a_spec_the_airframe_cannot_meet_is_rejected():
    """A flight-path crossover near the sample rate leaves no margin: a clear error."""
    with pytest.raises(ValueError, match="loop broken at the elevator|unstable"):
        _design(spec=AclsSpec(flight_path_crossover_radps=30.0, glide_slope_crossover_radps=9.0))
    assert check_design(_design()) == []


def _observation(setup, xi, last, step, deck, wind=(0.0, 0.0)):
    """The nonlinear state whose glide-path coordinates are ``xi`` (still air)."""
    t, p = setup.trim, setup.problem
    state = t.state(-600.0 + step * DT * t.u_mps, 0.0)
    state[H] = glide_slope_height(state[X], deck[0], p) + xi[E_H]
    state[U] += xi[1]
    state[W] += xi[2]
    state[THETA] += xi[3]
    state[Q] = xi[4]
    return Observation(step, step * DT, frozen(state), frozen(deck), float(deck[0]), wind[0],
                       wind[1], frozen(last))  # fmt: skip


def test_the_controller_flies_the_designed_linear_law():
    """From a small perturbation, the controller's commands on the linear model equal the
    designed closed loop's (the integrators and the airspeed filter included) to second
    order in the perturbation."""
    setup = _setup()
    ctrl = AclsPid(setup)
    design = ctrl.design
    a, b, c, d = closed_loop(design.model, design.gains, None)
    n = design.model.a_d.shape[0]
    scale = 1e-3
    xi = np.array([0.5, 0.3, -0.2, 0.004, 0.01]) * scale
    # The airspeed filter starts at the first airspeed, as the controller's does.
    big = np.concatenate([xi, [0.0, design.model.c_airspeed @ xi, 0.0]])
    last = setup.trim.control()
    deck = np.zeros(ctrl.horizon + 1)
    worst = 0.0
    for k in range(200):
        command, _ = ctrl.step(_observation(setup, big[:n], last, k, deck))
        # The linear controller's commands at this closed-loop state.
        linear = big @ _command_rows(design, n)
        worst = max(worst, float(np.max(np.abs(command - setup.trim.control() - linear))))
        last = command
        big = a @ big
    assert worst < 1e-4 * scale  # second order: ~ (1e-3)^2 relative to commands of ~1e-3


def _command_rows(design, n):
    """The rows of the closed loop's (delta_e, delta_t) over its state (no break)."""
    g, m = design.gains, design.model
    size = n + 3
    eps = np.zeros(size)
    eps[E_H] = -g.k_h
    eps[:n] -= m.c_rate
    de = -g.k_hdot * eps
    de[Q_DEV] += g.k_q
    de[n] -= g.k_i
    a_f = 1 - math.exp(-DT / g.airspeed_filter_s)
    v_f = np.zeros(size)
    v_f[n + 1] = 1 - a_f
    v_f[:n] += a_f * m.c_airspeed
    dt_row = -g.k_v * v_f
    dt_row[n + 2] -= g.k_vi
    return np.column_stack([de, dt_row])


@pytest.mark.parametrize(("name", "lags"), CASES)
def test_a_rising_deck_raises_the_commanded_path(name, lags):
    """On the slope at trim, a deck term rising at 0.3 m/s makes the ACLS command a climb
    (elevator below trim), a sinking one a descent, as much (linear)."""
    setup = _setup(name, lags)
    trim_de = setup.trim.delta_e
    commands = {}
    for label, rate in (("flat", 0.0), ("rising", 0.3), ("sinking", -0.3)):
        ctrl = AclsPid(setup)
        deck = np.array([0.0, rate * DT])
        commands[label], info = ctrl.step(_observation(setup, np.zeros(5), setup.trim.control(),
                                                       0, deck))  # fmt: skip
        assert info["acls_climb_error_mps"] == pytest.approx(rate, abs=1e-9)
    assert commands["flat"][0] == pytest.approx(trim_de, abs=1e-12)
    assert commands["rising"][0] < trim_de - 1e-4
    assert commands["rising"][0] - trim_de == pytest.approx(trim_de - commands["sinking"][0])


def test_commands_stay_inside_the_hard_limits_and_integrators_do_not_wind_up():
    """Held 300 m below the slope the law drives the elevator to full nose-up within the
    increment bound, and the path integral never grows while it does (conditional
    integration); 0.1 m below, unsaturated, it integrates ``dt eps = dt K_h 0.1``."""
    setup = _setup()
    ctrl = AclsPid(setup)
    last = setup.trim.control()
    deck = np.zeros(2)
    low = np.array([-300.0, 0.0, 0.0, 0.0, 0.0])
    for k in range(500):
        command, _ = ctrl.step(_observation(setup, low, last, k, deck))
        assert input_violation(command, last, setup.problem) == 0.0
        last = command
        if last[0] == setup.limits.delta_e_min:
            break
    assert last[0] == setup.limits.delta_e_min
    assert ctrl._climb_integral == 0.0  # saturated and pushing further all along: frozen
    small = AclsPid(setup)
    small.step(_observation(setup, low / 3000, setup.trim.control(), 0, deck))
    assert small._climb_integral == pytest.approx(DT * small.gains.k_h * 0.1)  # unsaturated


def test_the_controllers_deck_lead_is_the_designs():
    """A sinusoidal deck term through the controller's DMC lead, with a lead forced on
    (the design chooses none on these airframes): after the transient, ``z_f`` and its
    rate are the design model's ``lead_response`` times the deck (amplitude and phase)."""
    setup = _setup()
    ctrl = AclsPid(setup)
    gains = with_lead(ctrl.gains, 0.6, 4.0)
    ctrl.use_gains(gains)
    omega, steps = 0.6, 3000
    t = np.arange(steps + 1) * DT
    deck = np.sin(omega * t)
    out = np.array([ctrl._deck_term(deck[k : k + 2]) for k in range(steps)])
    z_f, rate_f = lead_response(gains, omega, DT)
    tail = slice(steps - 500, steps)
    expected_z = np.imag(z_f * np.exp(1j * omega * t[:steps]))
    expected_rate = np.imag(rate_f * np.exp(1j * omega * t[:steps]))
    np.testing.assert_allclose(out[tail, 0], expected_z[tail], atol=1e-9)
    np.testing.assert_allclose(out[tail, 1], expected_rate[tail], atol=1e-9)
    assert abs(z_f) == pytest.approx(2.0, rel=0.01)  # sqrt(ratio) at the centre frequency
    assert math.degrees(np.angle(z_f)) == pytest.approx(36.9, abs=0.3)  # asin(3 / 5)


def test_the_config_section_is_the_spec():
    """``[controller.acls]`` has exactly the design's fields, with the same defaults, and
    ``ControllerConfig`` carries it."""
    assert_config_is_the_spec(AclsConfig, AclsSpec, "acls")


@pytest.mark.parametrize("scenario", ["paper", "realistic"])
def test_acls_lands_a_short_approach(scenario):
    short_approach_summary(scenario, "acls-pid")


def _margins(loop, gms, pms):
    return LoopMargins(loop, min(gms, key=abs), 1.0, min(pms, key=abs), 1.0, 0.5, gms, pms)


def test_margins_just_under_the_requirements_are_rejected():
    """With the 6 dB / 45 deg of the spec required, a loop with a 4 dB (or -4 dB) gain
    margin, or a 40 deg phase margin, is rejected and named; 6.5 dB / 46 deg pass."""
    design = _design()
    spec = design.spec
    assert (spec.min_gain_margin_db, spec.min_phase_margin_deg) == (6.0, 45.0)
    ok = _margins("elevator", (6.5, -7.0), (46.0, 70.0))
    assert check_design(design._replace(margins=(ok,))) == []
    for bad in (
        _margins("elevator", (4.0, 12.0), (60.0,)),
        _margins("elevator", (-4.0, 12.0), (60.0,)),
        _margins("elevator", (5.9,), (60.0,)),
        _margins("elevator", (10.0,), (40.0, 60.0)),
        _margins("elevator", (10.0,), (44.9,)),
    ):
        problems = check_design(design._replace(margins=(ok, bad)))
        assert len(problems) == 1
        assert "loop broken at the elevator" in problems[0]
    unstable = design._replace(margins=(ok,), closed_loop_spectral_radius=1.01)
    assert any("unstable" in p for p in check_design(unstable))


def test_the_airspeed_filter_step_response_is_exact():
    """A 2 m/s airspeed step after the first sample: the filtered airspeed (from the APC's
    reported error) rises as ``1 - exp(-k dt / T_V)``, the exact first-order lag, not
    its Euler approximation ``1 - (1 - dt / T_V)^k``."""
    setup = _setup()
    ctrl = AclsPid(setup)
    t_v = ctrl.gains.airspeed_filter_s
    last = setup.trim.control()
    deck = np.zeros(2)
    step = 2.0
    v_ref = setup.problem.speed_ref_mps
    seen = []
    for k in range(40):
        obs = _observation(setup, np.zeros(5), last, k, deck)
        if k == 0:
            v0 = air_data(obs.state, 0.0, 0.0)[0]
        else:
            state = np.array(obs.state)
            scale = (v0 + step) / v0
            state[U] *= scale
            state[W] *= scale
            obs = obs._replace(state=frozen(state))
            assert air_data(obs.state, 0.0, 0.0)[0] == pytest.approx(v0 + step, rel=1e-12)
        _, info = ctrl.step(obs)
        seen.append(info["acls_airspeed_error_mps"] + v_ref)
    k = np.arange(40)
    expected = v0 + step * (1.0 - np.exp(-k * DT / t_v))
    np.testing.assert_allclose(seen, expected, rtol=0, atol=1e-9)
