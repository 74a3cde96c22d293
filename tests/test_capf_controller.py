"""The CAPF controller as a Controller: its interface, its random stream, and the one
particle body of its serial and parallel forward stages.

The answers the kernel must give are tested in ``test_capf.py`` and
``test_capf_smoothing.py``; these tests pin what the refactor onto the Controller protocol
promises: nothing drawn before the first step, the info names are the info keys, and the
forward stage gives the same numbers on one core and on all.
"""

from __future__ import annotations

import numpy as np
import pytest

from capf_oracles import PRESET, PROBLEM, make_controller, observe, start_state
from carrier_landing.control.capf.controller import INFO_NAMES, CapfController
from carrier_landing.control.interface import Controller, check_controller


@pytest.mark.parametrize("improved", [True, False])
def test_serial_and_parallel_forward_stages_give_the_same_numbers(improved):
    """The forward stage on one core and on all (moves per step, jitter and resampling, so
    that every branch is taken): the integer arrays agree exactly, the others to round-off
    (1e-12): the serial stage and the parallel chunks are compiled into different
    callers, where fast-math may fuse a multiply-add differently."""
    kwargs = dict(
        smoother="ffbsm", threshold=0.8, seed=12, horizon=6, control_horizon=3,
        jitter=(0.01, 0.01, 0.02, 0.02, 1e-4, 1e-3), improved=improved,
    )  # fmt: skip
    serial = make_controller(150, 0.05, 2.0, parallel=False, **kwargs)
    parallel = make_controller(150, 0.05, 2.0, parallel=True, **kwargs)
    assert not serial.settings.parallel and parallel.settings.parallel
    observation = observe(start_state(2.0), np.zeros(7))
    us, info_s = serial.step(observation)
    up, info_p = parallel.step(observation)
    assert info_s["num_resamples"] > 0 and info_s["fallback"] == 0.0
    info_s.pop("solve_time_s"), info_p.pop("solve_time_s")
    np.testing.assert_allclose(us, up, rtol=0, atol=1e-12)
    assert info_s == pytest.approx(info_p, rel=1e-9, abs=1e-12)
    for name, array in serial.workspace._asdict().items():
        other = getattr(parallel.workspace, name)
        if name == "lanes":  # the SIMD padding columns copy a chunk's first particle
            array, other = array[:, :150], other[:, :150]
        if array.dtype.kind == "f":
            np.testing.assert_allclose(array, other, rtol=1e-12, atol=1e-12, err_msg=name)
        else:
            np.testing.assert_array_equal(array, other, err_msg=name)


def test_building_the_controller_draws_nothing_from_its_stream():
    """The kernel is compiled when the controller is built, on scratch inputs: afterwards
    its stream is where a fresh generator of the same seed is, the temperature is the
    initial one, and its first step is that of a controller handed an untouched stream."""
    settings_ = make_controller(64, 0.02, 0.5).settings
    rng = np.random.default_rng(21)
    c = CapfController(settings_, PROBLEM, PRESET.params, rng, temperature=0.5)
    assert rng.bit_generator.state == np.random.default_rng(21).bit_generator.state
    assert c.temperature == 0.5
    reference = CapfController(
        settings_, PROBLEM, PRESET.params, np.random.default_rng(0), temperature=0.5
    )
    reference.rng = np.random.default_rng(21)  # a stream nothing has drawn from
    observation = observe(start_state(), np.zeros(9))
    u, info = c.step(observation)
    u_ref, info_ref = reference.step(observation)
    np.testing.assert_array_equal(u, u_ref)
    info.pop("solve_time_s"), info_ref.pop("solve_time_s")
    assert info == info_ref


def test_controller_interface_and_info_names():
    """The CAPF is a Controller: its info_names are the keys of every info, in order, and
    the kernel's named fields land in the keys of the same name."""
    c = make_controller(32, 0.02, 1e9, threshold=0.0, seed=2)  # flat weights
    check_controller(c, "capf-improved")
    assert isinstance(c, Controller)
    assert c.horizon == 8
    _, info = c.step(observe(start_state(), np.zeros(9)))
    assert tuple(info) == c.info_names
    assert c.info_names == (*INFO_NAMES, "solve_time_s") and INFO_NAMES[-1] == "hard_violation"
    assert info["temperature"] == 1e9 and info["fallback"] == 0.0
    assert info["num_resamples"] == 0 and info["distinct_first_moves"] == 32
    assert info["ess_first_moves"] == pytest.approx(32, rel=1e-3)
    assert info["ess_min"] == pytest.approx(32, rel=1e-3)
    assert 0.0 < info["best_cost"] < info["expected_cost"]
    assert info["hard_violation"] == 0.0 and info["solve_time_s"] > 0.0


def test_a_deck_prediction_of_the_wrong_length_is_refused():
    c = make_controller(16, 0.02, 1.0)
    with pytest.raises(ValueError, match="horizon \\+ 1 = 9"):
        c.step(observe(start_state(), np.zeros(8)))
    with pytest.raises(ValueError, match="horizon \\+ 1 = 9"):
        c.step(observe(start_state(), np.zeros(1)))  # would broadcast silently


def test_the_traditional_method_reports_how_far_its_estimate_left_the_hard_limits():
    """The traditional CAPF treats the input limits softly, so its estimate (the kernel's
    control) may leave them: ``hard_violation`` is that estimate's largest excess over the
    box and the increment after the last control, worked out here by hand; what it returns
    is the estimate projected onto the box-and-increment set. A box whose top lies below
    trim (the prior's mean) makes the estimate leave it."""
    p = PROBLEM._replace(delta_e_max=PROBLEM.delta_e_trim - 0.05)
    c = make_controller(200, 0.02, 1.0, improved=False, seed=4, problem=p)
    last = np.array([p.delta_e_max - 0.01, PROBLEM.delta_t_trim])
    control, info = c.step(observe(start_state(), np.zeros(9), last))
    ue, ut = c.workspace.control
    excess = max(
        ue - p.delta_e_max, p.delta_e_min - ue, ut - p.delta_t_max, p.delta_t_min - ut,
        abs(ue - last[0]) - p.delta_e_step_max, abs(ut - last[1]) - p.delta_t_step_max,
    )  # fmt: skip
    assert excess > 0.01
    assert info["hard_violation"] == pytest.approx(excess, rel=1e-12)
    lo_e, hi_e = max(p.delta_e_min, last[0] - p.delta_e_step_max), p.delta_e_max
    assert control[0] == min(max(ue, lo_e), hi_e) == hi_e


def test_the_hard_violation_is_the_increment_excess_where_that_is_the_largest():
    """With an elevator increment limit of 1e-4 rad the traditional estimate leaves the
    increment set by more than the box: ``hard_violation`` is that increment excess, worked
    out by hand from the estimate and the last control (a kernel that measured the
    increment from the wrong previous control reports another number)."""
    p = PROBLEM._replace(delta_e_step_max=1e-4)
    c = make_controller(200, 0.02, 1.0, improved=False, seed=4, problem=p)
    last = np.array([PROBLEM.delta_e_trim, PROBLEM.delta_t_trim])
    _, info = c.step(observe(start_state(), np.zeros(9), last))
    ue, ut = c.workspace.control
    box = max(ue - p.delta_e_max, p.delta_e_min - ue, ut - p.delta_t_max, p.delta_t_min - ut)
    increment = max(abs(ue - last[0]) - p.delta_e_step_max, abs(ut - last[1]) - p.delta_t_step_max)
    assert increment > max(box, 0.0) + 1e-6
    assert info["hard_violation"] == pytest.approx(increment, rel=1e-12)
