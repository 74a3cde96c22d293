"""The vectorised forward stage (``CapfSettings.vectorised``, the default) computes what the
particle-by-particle loop computes: for the same draws, the same control, weights, states
and diagnostics to round-off, in every mode of the kernel, serial and in parallel chunks,
for particle counts that do and do not fill whole SIMD blocks.

The particle-by-particle loop is the reference: it is the kernel of the earlier rounds,
whose answers ``test_capf.py`` and ``test_capf_fast.py`` check against quadrature and
direct rollouts.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys

import llvmlite.binding as ll
import numpy as np
import pytest
from numba import njit

from capf_oracles import (
    PRESET,
    PROBLEM,
    TRIM,
    barrier_square,
    make_controller,
    observe,
    start_state,
)
from carrier_landing.control.capf.forward import _CHUNK
from carrier_landing.control.capf.stage import (
    FASTMATH,
    StageScales,
    _cost_lanes,
    _draw_moves,
    _record_steps,
    _rk4_lanes,
)
from carrier_landing.control.capf.types import LANE_BLOCK, CapfInputs, simd_doubles
from carrier_landing.control.rollout import barrier_sum

CASES = {
    "improved, genealogy, jitter, resampling": dict(
        n=50, smoother="genealogy", threshold=0.5, jitter=(0.05, 0.05, 0.02, 0.02, 1e-3, 1e-3)
    ),
    "traditional (soft inputs, i.i.d. prior), FFBSm, N=37, Hc=3": dict(
        n=37, smoother="ffbsm", threshold=0.5, improved=False, control_horizon=3
    ),
    "improved, multinomial, best move, N=13": dict(
        n=13, resampling="multinomial", output="best", threshold=1.0, control_horizon=2
    ),
    "improved, FFBSm with jitter, N=64": dict(
        n=64, smoother="ffbsm", threshold=0.3, jitter=(0.02, 0.02, 0.01, 0.01, 5e-4, 5e-4)
    ),
    "improved, three RK4 substeps, N=21": dict(n=21, threshold=0.5, substeps=3),
}

STEPS = [(start_state(1.0), 0.0), (start_state(-0.5), 0.3), (start_state(2.0), -0.2)]


def _pair(case, **extra):
    kwargs = dict(std=(0.02, 0.04), temperature=2.0, seed=11, **case, **extra)
    vector = make_controller(**kwargs)
    scalar = make_controller(**kwargs)
    scalar.settings = scalar.settings._replace(vectorised=False, parallel=False)
    assert vector.settings.vectorised and not scalar.settings.vectorised
    return vector, scalar


def _fly(controller):
    out = []
    for x0, heave in STEPS:
        deck = heave + 0.1 * np.sin(np.arange(controller.horizon + 1) / 3.0)
        u, info = controller.step(observe(x0, deck, last_control=TRIM.control() + [0.002, 0.0]))
        ws = controller.workspace
        out.append((u, info, ws.weights.copy(), ws.states.copy(), ws.path_costs.copy()))
    return out


@pytest.mark.parametrize("name", list(CASES))
def test_vectorised_stage_equals_the_particle_loop(name):
    vector, scalar = _pair(CASES[name])
    for (u_v, info_v, w_v, x_v, c_v), (u_s, info_s, w_s, x_s, c_s) in zip(
        _fly(vector), _fly(scalar), strict=True
    ):
        np.testing.assert_allclose(u_v, u_s, rtol=0, atol=1e-12)
        np.testing.assert_allclose(x_v, x_s, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(w_v, w_s, rtol=1e-9, atol=1e-12)
        finite = np.isfinite(c_s)
        np.testing.assert_array_equal(finite, np.isfinite(c_v))
        np.testing.assert_allclose(c_v[finite], c_s[finite], rtol=1e-10)
        for key in ("num_resamples", "distinct_first_moves", "fallback"):
            assert info_v[key] == info_s[key], key
        for key in ("ess_first_moves", "ess_min", "expected_cost", "best_cost"):
            assert info_v[key] == pytest.approx(info_s[key], rel=1e-9), key


def test_parallel_vectorised_chunks_equal_the_serial_particle_loop():
    """N = 298 on all cores in SIMD chunks (the last one partial) against the serial loop;
    the last chunk's padding (2 columns with blocks of 4, 6 with blocks of 8) copies its own
    first particle (256), so the chunked path ran."""
    case = dict(n=298, smoother="genealogy", threshold=0.5, jitter=(0.02,) * 4 + (5e-4,) * 2)
    vector, scalar = _pair(case, parallel=True)
    assert vector.settings.parallel
    assert _CHUNK % LANE_BLOCK == 0  # a chunk's padding never reaches the next chunk
    for (u_v, _, w_v, x_v, _), (u_s, _, w_s, x_s, _) in zip(
        _fly(vector), _fly(scalar), strict=True
    ):
        np.testing.assert_allclose(u_v, u_s, rtol=0, atol=1e-12)
        np.testing.assert_allclose(x_v, x_s, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(w_v, w_s, rtol=1e-9, atol=1e-12)
    lanes = vector.workspace.lanes
    padding = lanes.shape[1] - 298
    assert lanes.shape[1] % LANE_BLOCK == 0 and 0 < padding < LANE_BLOCK
    np.testing.assert_array_equal(lanes[:, 298:], np.repeat(lanes[:, 256:257], padding, axis=1))
    assert not np.array_equal(lanes[:6, 256], lanes[:6, 0])


def test_simd_width_from_llvm_feature_strings():
    """The host's own feature map with AVX-512 switched on and off, flattened as Numba
    passes it to LLVM (``+avx512f`` or ``-avx512f`` among every other feature)."""
    features = ll.get_host_cpu_features()
    for avx512, expected in ((True, 8), (False, 4)):
        features["avx512f"] = avx512
        assert simd_doubles(features.flatten()) == expected
    assert simd_doubles("+avx2,-avx512f,+fma") == 4
    assert simd_doubles("+avx512f") == 8 and simd_doubles("") == 4


def test_lane_block_is_the_simd_width_numba_compiles_for():
    """In a fresh interpreter each: the host's features by default (the sign of avx512f as
    LLVM reports it), ``NUMBA_CPU_FEATURES`` when set, and 4 under ``NUMBA_ENABLE_AVX=0``."""
    script = (
        "from carrier_landing.control.capf.types import LANE_BLOCK, target_features; "
        "print(LANE_BLOCK, target_features())"
    )
    host = ll.get_host_cpu_features().get("avx512f", False)
    cases = [
        ({}, 8 if host else 4),
        ({"NUMBA_CPU_FEATURES": "+avx2,+fma"}, 4),
        ({"NUMBA_CPU_FEATURES": "+avx2,-avx512f"}, 4),
        ({"NUMBA_CPU_FEATURES": "+avx2,+avx512f,+avx512dq"}, 8),
        ({"NUMBA_ENABLE_AVX": "0"}, 4),
    ]
    base = {
        k: v for k, v in os.environ.items() if k not in ("NUMBA_CPU_FEATURES", "NUMBA_ENABLE_AVX")
    }
    for extra, expected in cases:
        out = subprocess.run([sys.executable, "-c", script], env={**base, **extra},
                             capture_output=True, text=True, check=True).stdout.split()  # fmt: skip
        assert int(out[0]) == expected, extra
        if not extra:  # the host's whole feature string, not a stand-in
            assert ("+avx512f" if host else "-avx512f") in out[1].split(",")
            assert len(out[1].split(",")) > 20


def test_padding_columns_do_not_leak_into_the_particles():
    """N = 13 fills 16 columns (blocks of 4 or 8): the three padding columns carry copies of
    particle 0 through the stage, and the states recorded are the 13 real columns (no
    resampling and a move per particle, so that every column differs)."""
    vector, _ = _pair(dict(n=13, threshold=0.0))
    _fly(vector)
    ws = vector.workspace
    assert ws.lanes.shape[1] == 16
    assert len({tuple(c) for c in ws.lanes[:6, :13].T}) == 13
    np.testing.assert_array_equal(ws.lanes[:12, 13:], np.repeat(ws.lanes[:12, :1], 3, axis=1))
    np.testing.assert_array_equal(ws.states[vector.horizon], ws.lanes[:6, :13].T)


@njit(error_model="numpy")
def _barrier_sums(margins10, margins12, alpha, beta):
    return (
        barrier_sum((margins10[0],), alpha, beta),
        barrier_sum((margins10[0], margins10[1], margins10[2], margins10[3], margins10[4],
                     margins10[5], margins10[6], margins10[7], margins10[8], margins10[9]),
                    alpha, beta),
        barrier_sum((margins12[0], margins12[1], margins12[2], margins12[3], margins12[4],
                     margins12[5], margins12[6], margins12[7], margins12[8], margins12[9],
                     margins12[10], margins12[11]), alpha, beta),
    )  # fmt: skip


def test_barrier_sum_adds_every_margin():
    """The written-out sum against Eq. 33 summed term by term (``capf_oracles``), for tuples
    of 1, 10 and 12 margins: margins where beta g >= -7 (no shortcut) and far below."""
    rng = np.random.default_rng(5)
    m10, m12 = rng.uniform(-0.7, 0.5, 10), rng.uniform(-0.7, 0.5, 12)
    m12[[3, 8]] = -5.0  # phi^2 ~ 1e-45: the shortcut's zero is exact to the test
    alpha, beta = 10.0, 10.0
    got = _barrier_sums(m10, m12, alpha, beta)
    expected = [sum(barrier_square(g, alpha, beta) for g in m) for m in (m10[:1], m10, m12)]
    np.testing.assert_allclose(got, expected, rtol=1e-13)


@njit(fastmath=FASTMATH, error_model="numpy")
def _rk4_pass(lanes, n, inputs, aircraft):
    _rk4_lanes(lanes, 0, n, inputs.wind_x, inputs.wind_h, aircraft, 0.01)


@njit(fastmath=FASTMATH, error_model="numpy")
def _cost_pass(settings, problem, aircraft, lanes, n, inputs):
    _cost_lanes(settings, problem, aircraft, lanes, 0, n, 0.0, inputs.wind_x, inputs.wind_h)


def test_the_model_and_cost_passes_compile_to_simd_code():
    """Each of the RK4 and cost passes calls no library maths and, on an AVX2 machine, is
    a packed SIMD loop (a pass that falls back to scalar code still passes the tests
    above, only slower: this catches a change that silently stops the vectoriser, such as
    a branch out of the loop, a tuple indexed by a loop variable or a library call); on an
    AVX-512 machine, with 512-bit vectors (the passes call ``vecmath.wide_vectors``)."""
    c = make_controller(16, (0.02, 0.04), 2.0)
    c.step(observe(start_state(1.0), np.zeros(c.horizon + 1)))
    inputs = CapfInputs(1.0, *([np.zeros(1)] * 3), -11.0, 0.3, *([np.zeros((1, 1, 1))] * 2),
                        np.zeros((1, 1)), np.zeros(6))  # fmt: skip
    lanes = c.workspace.lanes.copy()
    _rk4_pass(lanes, 16, inputs, PRESET.params)
    _cost_pass(c.settings, PROBLEM, PRESET.params, lanes, 16, inputs)
    assert np.all(np.isfinite(lanes))
    for compiled in (_rk4_pass, _cost_pass):
        sig = compiled.signatures[0]
        calls = set(re.findall(r"call [^@]*@([A-Za-z_][\w.]*)", compiled.inspect_llvm(sig)))
        libm = {c for c in calls if re.match(r"(llvm\.)?(exp|sin|cos|atan2|log1p)(\.|$)", c)}
        assert not libm, libm
        features = ll.get_host_cpu_features().flatten()
        if "+avx2" in features:
            packed = len(re.findall(r"pd\s+%[yz]mm", compiled.inspect_asm(sig)))
            assert packed > 150, (compiled.__name__, packed)
        if "+avx512f" in features:  # vecmath.wide_vectors: 8 particles per instruction
            wide = len(re.findall(r"pd\s+%zmm", compiled.inspect_asm(sig)))
            assert wide > 150, (compiled.__name__, wide)


@njit(fastmath=FASTMATH, error_model="numpy")
def _bookkeeping(settings, problem, inputs, ws, t, scales, n):
    _draw_moves(settings, problem, inputs, ws, t, scales.use_jitter, 0, n)
    _record_steps(ws, t, scales, 0, n)


def test_the_per_particle_bookkeeping_counts_no_references():
    """The scalar passes of the stage (the moves and the records) take each array out of
    the workspace once, so their loops do no reference counting: an array taken out of a
    NamedTuple inside a per-particle loop (or passed to a per-particle call) costs an
    atomic increment and decrement per particle, a third of the step time when the stage
    was written that way. The answers would be the same, so only the compiled code shows
    it."""
    c = make_controller(16, (0.02, 0.04), 2.0, jitter=(0.01,) * 6)
    c.step(observe(start_state(1.0), np.zeros(c.horizon + 1)))
    inputs = CapfInputs(1.0, c._state, c._last_control, c._deck, -11.0, 0.3, c._noise_u,
                        c._noise_x, c._uniforms, c.jitter)  # fmt: skip
    for use_jitter in (False, True):
        scales = StageScales(1.0, 1.0, use_jitter)
        _bookkeeping(c.settings, PROBLEM, inputs, c.workspace, 0, scales, 16)
    for sig in _bookkeeping.signatures:
        ir = _bookkeeping.inspect_llvm(sig)
        functions = [f for f in ir.split("\ndefine ")[1:] if "_bookkeeping" in f[:300]]
        # The compiled function itself, not its Python or C-callable wrappers.
        body = [f for f in functions if "cpython" not in f[:120] and "cfunc" not in f[:120]]
        assert len(body) == 1
        assert "@NRT_incref" not in body[0] and "@NRT_decref" not in body[0]
