"""The forward stage of the CAPF kernel in one of its four variants (step 2 of
:mod:`.capf_kernel`): vectorised across particles (:func:`.capf_stage.vector_stage`) or
particle by particle (:func:`.capf_stage.particle_stage`), on one core or in chunks on
all (``settings.vectorised``, ``settings.parallel``; :mod:`.capf_stage`'s docstring).

The variant is a compile-time choice: the kernel is compiled for the type of its
settings, and settings of one of :mod:`.capf_types`' stage-variant classes
(:func:`~.capf_types.kernel_settings`, as the CAPF controller passes them) build only that
variant's code into it. Built for plain :class:`~.capf_types.CapfSettings`, the kernel
holds all four and branches on the flags at run time. Compiling all four made a default
landing's first run (an empty Numba cache) take 106.7 s against 72.3 s with one
(``benchmarks/bench_first_compile.py``, ``docs/performance.md``).
"""

from __future__ import annotations

from numba import prange
from numba.extending import overload, register_jitable

from carrier_landing.control.capf.stage import particle_stage, vector_stage
from carrier_landing.control.capf.types import STAGE_VARIANT_OF, plain_settings
from carrier_landing.kernel_cache import njit
from carrier_landing.vecmath import FASTMATH, INLINE_OPTIONS

__all__ = ["forward_stage"]


def forward_stage(s, problem, aircraft, inputs, ws, t, scales):
    """Move and weight every particle from horizon step ``t`` to ``t + 1`` (module
    docstring: vectorised or particle by particle, serial or parallel). Compiled for
    settings of a stage-variant class (:func:`~.capf_types.kernel_settings`), only that
    variant's code is built; for plain :class:`~.capf_types.CapfSettings`, all four."""
    n = s.num_particles
    if s.parallel and s.vectorised:
        _forward_stage_vector_parallel(s, problem, aircraft, inputs, ws, t, scales)
    elif s.parallel:
        _forward_stage_parallel(s, problem, aircraft, inputs, ws, t, scales)
    elif s.vectorised:
        vector_stage(s, problem, aircraft, inputs, ws, t, scales, 0, n)
    else:
        for j in range(n):
            _propagate_particle_call(s, problem, aircraft, inputs, ws, t, j, scales)


@overload(forward_stage, jit_options=INLINE_OPTIONS)
def _forward_stage_overload(s, problem, aircraft, inputs, ws, t, scales):
    # The variant is the settings' class's (a compile-time choice); flags that disagree
    # with it are refused at run time rather than run as the class's variant.
    variant = STAGE_VARIANT_OF.get(getattr(s, "instance_class", None))
    if variant is None:
        return forward_stage
    return _one_variant(*variant)


@register_jitable(**INLINE_OPTIONS)
def _check_variant(s, parallel, vectorised):
    if s.parallel != parallel or s.vectorised != vectorised:
        raise ValueError("the settings' flags are not those of their stage variant's class")


def _one_variant(parallel, vectorised):
    """The forward stage of one variant only, refusing settings whose flags are not its."""
    if parallel and vectorised:

        def stage(s, problem, aircraft, inputs, ws, t, scales):
            _check_variant(s, parallel, vectorised)
            plain = plain_settings(s)
            _forward_stage_vector_parallel(plain, problem, aircraft, inputs, ws, t, scales)

    elif parallel:

        def stage(s, problem, aircraft, inputs, ws, t, scales):
            _check_variant(s, parallel, vectorised)
            plain = plain_settings(s)
            _forward_stage_parallel(plain, problem, aircraft, inputs, ws, t, scales)

    elif vectorised:

        def stage(s, problem, aircraft, inputs, ws, t, scales):
            _check_variant(s, parallel, vectorised)
            plain = plain_settings(s)
            vector_stage(plain, problem, aircraft, inputs, ws, t, scales, 0, plain.num_particles)

    else:

        def stage(s, problem, aircraft, inputs, ws, t, scales):
            _check_variant(s, parallel, vectorised)
            plain = plain_settings(s)
            for j in range(plain.num_particles):
                _propagate_particle_call(plain, problem, aircraft, inputs, ws, t, j, scales)

    return stage


# One compiled body for the serial and the parallel loop (compiled_apart keeps it a
# function of its own, which Numba would otherwise force-inline into the kernel along with
# forward_stage, rounding it differently there under fast-math). Not inline="always":
# in the prange loop Numba 0.68 then gave wrong answers (tests/test_capf.py posterior mean,
# N = 20 000, off by 7 se).
_propagate_particle_call = njit(error_model="numpy", fastmath=FASTMATH)(particle_stage)


@njit(cache=True, parallel=True, error_model="numpy", fastmath=FASTMATH)
def _forward_stage_parallel(s, problem, aircraft, inputs, ws, t, scales):
    for j in prange(s.num_particles):
        _propagate_particle_call(s, problem, aircraft, inputs, ws, t, j, scales)


# The parallel chunks' compiled vectorised stage. The serial stage is compiled into the
# kernel instead (force-inlined, as are forward_stage and the kernel's other per-stage
# helpers): a call of a compiled function counts a reference to every array of the
# NamedTuples it is passed, an atomic increment and decrement each, ~1200 per solve when
# the stage and the resampling were calls (docs/performance.md). The two agree to
# round-off, not always bit for bit.
_forward_stage_vector_call = njit(error_model="numpy", fastmath=FASTMATH)(vector_stage)


# Particles per task of the parallel vectorised stage: few tasks, whole SIMD blocks of
# either width (LANE_BLOCK 4 or 8).
_CHUNK = 64


@njit(cache=True, parallel=True, error_model="numpy", fastmath=FASTMATH)
def _forward_stage_vector_parallel(s, problem, aircraft, inputs, ws, t, scales):
    n = s.num_particles
    for c in prange((n + _CHUNK - 1) // _CHUNK):
        start = c * _CHUNK
        stop = min(n, start + _CHUNK)
        _forward_stage_vector_call(s, problem, aircraft, inputs, ws, t, scales, start, stop)
