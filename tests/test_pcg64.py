"""NumPy's PCG64 stepped inside compiled code (carrier_landing.pcg64): every number and
the generator's state afterwards are NumPy's own, checked against NumPy's Generator."""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest

from carrier_landing import pcg64
from carrier_landing.pcg64 import _KI, _MANTISSA

SEEDS = [0, 1, 2024, np.random.SeedSequence(7).spawn(4)[3]]


def _pair(seed):
    """Two generators of the same seed: one drawn through the view, one through NumPy."""
    return (np.random.Generator(np.random.PCG64(seed)) for _ in range(2))


@pytest.mark.parametrize("seed", SEEDS)
def test_the_view_is_the_generators_state(seed):
    rng = np.random.Generator(np.random.PCG64(seed))
    words = pcg64.state_words(rng)
    state = rng.bit_generator.state["state"]
    w = [int(v) for v in words]
    assert (w[1] << 64 | w[0], w[3] << 64 | w[2]) == (state["state"], state["inc"])
    rng.random(3)  # NumPy's draws move the memory the view reads
    assert int(words[1]) << 64 | int(words[0]) == rng.bit_generator.state["state"]["state"]


@pytest.mark.parametrize("seed", SEEDS)
def test_raw_outputs_and_uniforms_are_numpys(seed):
    ours, numpys = _pair(seed)
    words = pcg64.state_words(ours)
    raw = [pcg64.next_uint64(words) for _ in range(1000)]
    assert raw == numpys.bit_generator.random_raw(1000).tolist()
    uniforms = [pcg64.next_double(words) for _ in range(1000)]
    assert uniforms == numpys.random(1000).tolist()
    assert ours.bit_generator.state == numpys.bit_generator.state


def _rejections(seed, draws):
    """How many of the first ``draws`` raw outputs of ``seed`` fall outside their layer's
    rectangle, in the tail layer (0) and in the others (read from the outputs with NumPy,
    as NumPy's ziggurat splits them)."""
    raw = np.random.Generator(np.random.PCG64(seed)).bit_generator.random_raw(draws)
    layer = (raw & np.uint64(0xFF)).astype(np.intp)
    magnitude = (raw >> np.uint64(9)) & np.uint64(_MANTISSA)
    outside = magnitude >= _KI[layer]
    return int(np.sum(outside & (layer == 0))), int(np.sum(outside & (layer > 0)))


@pytest.mark.parametrize("seed", SEEDS)
def test_standard_normals_are_numpys_to_the_bit_tail_and_wedges_included(seed):
    """Two million normals in an (N, 2) array and then in a flat one: NumPy's numbers,
    the stream at the same draw afterwards; the draws took the ziggurat's tail and wedge
    paths (counted from the raw outputs) hundreds and thousands of times."""
    tail, wedge = _rejections(seed, 2_000_000)
    assert tail > 200 and wedge > 10_000
    ours, numpys = _pair(seed)
    words = pcg64.state_words(ours)
    out = np.empty((1_000_000, 2))
    pcg64.fill_standard_normal(words, out)
    np.testing.assert_array_equal(out, numpys.standard_normal((1_000_000, 2)))
    flat = np.empty(1001)
    pcg64.fill_standard_normal(words, flat)
    np.testing.assert_array_equal(flat, numpys.standard_normal(1001))
    assert ours.bit_generator.state == numpys.bit_generator.state
    assert ours.standard_normal(5).tolist() == numpys.standard_normal(5).tolist()


def test_tail_draws_are_beyond_the_last_layer():
    """The tail's values lie beyond the ziggurat's r = 3.654 (and the output above found
    them equal to NumPy's)."""
    ours, numpys = _pair(11)
    words = pcg64.state_words(ours)
    out = np.empty(500_000)
    pcg64.fill_standard_normal(words, out)
    np.testing.assert_array_equal(out, numpys.standard_normal(500_000))
    assert np.sum(np.abs(out) > 3.6541528853610088) > 50


@pytest.mark.parametrize(
    "bit_generator", [np.random.PCG64DXSM, np.random.SFC64, np.random.Philox, np.random.MT19937]
)
def test_other_bit_generators_get_no_view(bit_generator):
    assert pcg64.state_words(np.random.Generator(bit_generator(1))) is None


def test_no_view_of_what_is_not_a_generator():
    assert pcg64.state_words(np.random.RandomState(1)) is None
    assert pcg64.state_words(np.random.PCG64(1)) is None


def test_a_layout_other_than_the_reported_state_gets_no_view(monkeypatch):
    """A build whose 128-bit words are stored high word first (a compiler without 128-bit
    integers) gets no view: here the memory is read that way."""
    rng = np.random.default_rng(3)
    assert pcg64.state_words(rng) is not None
    as_array = np.ctypeslib.as_array
    monkeypatch.setattr(np.ctypeslib, "as_array", lambda obj: as_array(obj)[[1, 0, 3, 2]])
    assert pcg64.state_words(rng) is None


def test_a_words_view_follows_the_generator_it_is_given():
    """The view is kept for the same generator, taken again for another one (``None`` for
    a generator without words), and starts empty when copied or unpickled."""
    first, second = np.random.default_rng(1), np.random.default_rng(2)
    view = pcg64.WordsView()
    words = view(first)
    assert view(first) is words
    assert np.shares_memory(view(second), pcg64.state_words(second))
    assert view(np.random.Generator(np.random.SFC64(1))) is None
    assert np.shares_memory(view(first), pcg64.state_words(first))
    for copied in (copy.deepcopy(view), pickle.loads(pickle.dumps(view)), copy.copy(view)):
        assert copied._rng is None and copied._words is None


def test_uniform_fills_are_numpys():
    ours, numpys = _pair(5)
    words = pcg64.state_words(ours)
    out = np.empty((300, 3))
    pcg64.fill_uniform(words, out)
    np.testing.assert_array_equal(out, numpys.random((300, 3)))
    assert ours.bit_generator.state == numpys.bit_generator.state


def test_without_the_ziggurat_tables_no_view_is_given(monkeypatch):
    """Where Numba does not ship NumPy's tables, every generator draws through NumPy."""
    monkeypatch.setattr(pcg64, "TABLES", False)
    assert pcg64.state_words(np.random.default_rng(1)) is None
