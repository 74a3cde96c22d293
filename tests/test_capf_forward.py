"""The forward stage's variant is fixed when the kernel is compiled (``capf_forward``):
settings of a stage-variant class (``capf_types.kernel_settings``) build only that
variant's code into the kernel, flags that disagree with the class are refused, and a
controller given new settings solves with them.

What the kernel holds is read from its compiled code in Numba's cache (the object code
names every function linked into it), not from the dispatch code's own description.
"""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np
import pytest

from capf_oracles import make_controller, observe, start_state
from carrier_landing.control.capf_kernel import capf_kernel
from carrier_landing.control.capf_types import (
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


def test_the_default_controller_s_kernel_holds_only_the_serial_vectorised_stage():
    """Built for every variant at once, a landing's first compile took 121 s against 74 s;
    the object code shows which stages the kernel was built with."""
    controller = make_controller(20, 0.05, 1.0)
    assert type(controller._kernel_settings) is CapfSettingsSerialVector
    code = _cached_kernel_code(CapfSettingsSerialVector)
    present = {name for name in ALL_CODE if name in code}
    assert present == VARIANT_CODE[CapfSettingsSerialVector]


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


def test_settings_of_other_sizes_are_refused_before_the_kernel_runs():
    controller = make_controller(40, 0.05, 1.0)
    controller.settings = controller.settings._replace(num_particles=80)
    with pytest.raises(ValueError, match=r"settings: .*needs shape .*build a new CapfController"):
        controller.step(observe(start_state(2.0), np.zeros(9)))
