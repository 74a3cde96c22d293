"""The forward stage's variant is fixed when the kernel is compiled (``capf_forward``):
settings of a stage-variant class (``capf_types.kernel_settings``) build only that
variant's code into the kernel, flags that disagree with the class are refused, and a
controller given new settings solves with them.

What the kernel holds is read from its compiled code in Numba's cache (the object code
names every function linked into it), not from the dispatch code's own description.
"""

from __future__ import annotations

import pickle
import re
from pathlib import Path

import numpy as np
import pytest

from capf_oracles import PROBLEM, make_controller, observe, start_state
from carrier_landing.control.capf.kernel import capf_kernel
from carrier_landing.control.capf.types import (
    OUTPUT_BEST,
    STAGE_VARIANT_OF,
    CapfSettings,
    CapfSettingsParallelParticles,
    CapfSettingsParallelVector,
    CapfSettingsSerialParticles,
    CapfSettingsSerialVector,
    kernel_settings,
)

# Functions of each variant's stage as they are named in the kernel's object code.
VARIANT_CODE = {
    CapfSettingsSerialVector: {b"vector_stage"},
    CapfSettingsParallelVector: {b"vector_stage", b"_forward_stage_vector_parallel"},
    CapfSettingsSerialParticles: {b"particle_stage"},
    CapfSettingsParallelParticles: {b"particle_stage", b"_forward_stage_parallel"},
}
ALL_CODE = set().union(*VARIANT_CODE.values())


@pytest.mark.parametrize("parallel", [False, True])
@pytest.mark.parametrize("vectorised", [False, True])
def test_kernel_settings_are_the_same_values_in_their_variant_s_class(parallel, vectorised):
    settings = make_controller(20, 0.05, 1.0, parallel=parallel).settings
    settings = settings._replace(vectorised=vectorised)
    variant = kernel_settings(settings)
    assert STAGE_VARIANT_OF[type(variant)] == (parallel, vectorised)
    assert isinstance(variant, CapfSettings) and type(settings) is CapfSettings
    assert tuple(variant) == tuple(settings) and variant._asdict() == settings._asdict()
    again = pickle.loads(pickle.dumps(variant))
    assert type(again) is type(variant) and again == variant


def _cached_kernel_code(settings_class) -> bytes:
    """The object code of the kernel compiled for ``settings_class``, from Numba's cache
    (loaded or written by this process when a controller was built)."""
    [sig] = [s for s in capf_kernel.signatures if s[0].instance_class is settings_class]
    cache_file = capf_kernel._cache._cache_file
    overloads = cache_file._load_index()
    [name] = [name for key, name in overloads.items() if key[0] == sig]
    return Path(cache_file._cache_path, name).read_bytes()


@pytest.mark.parametrize("parallel", [False, True])
@pytest.mark.parametrize("vectorised", [True, False])
def test_each_variant_s_kernel_holds_only_its_own_stage(parallel, vectorised):
    """Built for every variant at once, a landing's first run took 106.7 s against 72.3 s;
    the object code shows which stages the kernel was built with (a parallel variant that
    ran the serial loop would lack its prange function)."""
    controller = make_controller(20, 0.05, 1.0, parallel=parallel)
    controller.settings = controller.settings._replace(vectorised=vectorised)
    controller.step(observe(start_state(2.0), np.zeros(9)))
    variant = type(controller._kernel_settings)
    assert STAGE_VARIANT_OF[variant] == (parallel, vectorised)
    code = _cached_kernel_code(variant)
    assert {name for name in ALL_CODE if name in code} == VARIANT_CODE[variant]


def _first_argument_types(code: bytes) -> dict[str, str]:
    """Each compiled function of the kernel -> the name of its first argument's type, from
    Numba's mangled environment symbols: ``NumbaEnv``, the qualified name's parts and then
    the ABI tags (``B`` each) as length-prefixed strings, ``E``, the arguments' types."""
    found = {}
    for match in re.finditer(rb"NumbaEnv", code):
        pos, parts = match.end(), []

        def token(pos):
            digits = re.match(rb"\d+", code[pos:]).group()
            start = pos + len(digits)
            return code[start : start + int(digits)].decode(), start + int(digits)

        while code[pos : pos + 1].isdigit():
            part, pos = token(pos)
            parts.append(part)
        while code[pos : pos + 1] == b"B":
            _, pos = token(pos + 1)
        if code[pos : pos + 1] == b"E" and code[pos + 1 : pos + 2].isdigit():
            argument, _ = token(pos + 1)
            found[".".join(parts)] = argument.split("_28")[0]
    return found


def test_the_kernel_s_helpers_are_compiled_for_plain_settings():
    """Only the variant's own choice sees its class; every other helper takes plain
    CapfSettings, so a process flying several variants compiles them once."""
    make_controller(20, 0.05, 1.0)
    types = _first_argument_types(_cached_kernel_code(CapfSettingsSerialVector))
    own_class = {name for name, t in types.items() if t == "CapfSettingsSerialVector"}
    assert own_class == {
        "carrier_landing.control.capf.kernel.capf_kernel",
        "carrier_landing.control.capf.types.plain_settings",
        "carrier_landing.control.capf.forward._check_variant",
        "carrier_landing.control.capf.forward._one_variant._3clocals_3e.stage",
    }
    for helper in ("capf_kernel._resample_stage", "capf_kernel._write_diagnostics",
                   "capf_stage.vector_stage", "capf_stage._cost_lanes"):  # fmt: skip
        assert types[f"carrier_landing.control.{helper}"] == "CapfSettings"


def test_flags_that_disagree_with_their_class_are_refused():
    controller = make_controller(20, 0.05, 1.0)
    observation = observe(start_state(2.0), np.zeros(9))
    controller.step(observation)
    wrong = controller._kernel_settings._replace(parallel=True)
    assert type(wrong) is CapfSettingsSerialVector  # namedtuple's _replace keeps the class
    controller._kernel_settings = wrong
    with pytest.raises(ValueError, match="stage variant"):
        controller.step(observation)


def test_a_step_after_settings_are_assigned_solves_with_them():
    """Assigned settings reach the kernel: the same control as a controller built with them
    from the same seed (the best particle's moves, not the mean); an assigned variant is
    the one the kernel is resolved for."""
    observation = observe(start_state(2.0), np.zeros(9))
    assigned = make_controller(40, 0.05, 1.0, seed=3)
    assigned.settings = assigned.settings._replace(output=OUTPUT_BEST)
    built = make_controller(40, 0.05, 1.0, seed=3, output="best")
    untouched = make_controller(40, 0.05, 1.0, seed=3)
    u_assigned, _ = assigned.step(observation)
    np.testing.assert_array_equal(u_assigned, built.step(observation)[0])
    assert not np.allclose(u_assigned, untouched.step(observation)[0], rtol=0, atol=1e-9)
    assigned.settings = assigned.settings._replace(vectorised=False)
    assigned.step(observation)
    assert type(assigned._kernel_settings) is CapfSettingsSerialParticles


@pytest.mark.parametrize("sizes", [{"num_particles": 80}, {"horizon": 6}, {"control_horizon": 3}])
def test_settings_of_other_sizes_are_refused_before_anything_is_drawn(sizes):
    controller = make_controller(40, 0.05, 1.0, seed=5)
    state = controller.rng.bit_generator.state
    controller.settings = controller.settings._replace(**sizes)
    deck = np.zeros(controller.horizon + 1)
    with pytest.raises(ValueError, match=r"settings: .*needs shape .*build a new CapfController"):
        controller.step(observe(start_state(2.0), deck))
    assert controller.rng.bit_generator.state == state


def test_assigned_traditional_settings_saturate_as_a_built_traditional_controller():
    """The traditional method's soft limits: what it returns is saturated to the hard
    ones, whether its settings came at construction or were assigned."""
    problem = PROBLEM._replace(delta_e_max=PROBLEM.delta_e_trim - 0.05)
    last = np.array([problem.delta_e_max - 0.01, PROBLEM.delta_t_trim])
    observation = observe(start_state(), np.zeros(9), last)
    built = make_controller(200, 0.02, 1.0, improved=False, seed=4, problem=problem)
    assigned = make_controller(200, 0.02, 1.0, improved=True, seed=4, problem=problem)
    assigned.settings = built.settings
    u_built, _ = built.step(observation)
    u_assigned, _ = assigned.step(observation)
    assert built.workspace.control[0] > problem.delta_e_max + 0.01  # the soft estimate
    assert u_assigned[0] == problem.delta_e_max
    np.testing.assert_array_equal(u_assigned, u_built)


def test_assigned_settings_with_an_inexact_paired_barrier_are_refused():
    controller = make_controller(40, 0.05, 1.0)
    inexact = controller.settings._replace(paired_state_barrier=True, barrier_beta=1e-3)
    with pytest.raises(ValueError, match="paired"):  # as a constructor refuses them
        type(controller)(inexact, PROBLEM, controller.aircraft, np.random.default_rng(0))
    controller.settings = inexact
    with pytest.raises(ValueError, match="paired"):
        controller.step(observe(start_state(2.0), np.zeros(9)))
