"""NumPy's PCG64 stepped inside compiled code (carrier_landing.pcg64): every number and
the generator's state afterwards are NumPy's own, checked against NumPy's Generator."""

from __future__ import annotations

import copy
import gc
import itertools
import pickle
import sys

import numpy as np
import pytest
from numba.core.errors import TypingError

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


def test_the_view_keeps_its_generator_alive():
    """The view holds a reference to its generator (the memory it reads is the
    generator's), and lets it go with the view."""
    rng = np.random.default_rng(1)
    before = sys.getrefcount(rng)
    words = pcg64.state_words(rng)
    assert sys.getrefcount(rng) == before + 1
    del words
    gc.collect()
    assert sys.getrefcount(rng) == before


def test_what_the_fills_would_get_wrong_is_refused():
    """NumPy refuses a float32 or an integer ``out``; so do the fills (a typing error),
    and a read-only or non-C-ordered ``out``, words that are strided, read-only or of
    another size than four."""
    rng = np.random.default_rng(2)
    words = pcg64.state_words(rng)
    fills = (pcg64.fill_standard_normal, pcg64.fill_uniform)
    wrong_outs = [np.empty(3, np.float32), np.empty(3, np.int64), np.empty((3, 2), order="F"),
                  _read_only(np.empty(3))]  # fmt: skip
    for fill, out in itertools.product(fills, wrong_outs):
        with pytest.raises(TypingError):
            fill(words, out)
    strided = np.zeros(8, np.uint64)[::2]
    for bad in (strided, _read_only(np.zeros(4, np.uint64))):
        with pytest.raises(TypingError):
            pcg64.fill_standard_normal(bad, np.empty(3))
    for call in (lambda w: pcg64.fill_uniform(w, np.empty(3)), pcg64.next_uint64,
                 pcg64.next_double):  # fmt: skip
        with pytest.raises(ValueError, match="4 state words"):
            call(np.zeros(2, np.uint64))
    assert rng.bit_generator.state == np.random.default_rng(2).bit_generator.state


def _read_only(array):
    array.setflags(write=False)
    return array


def test_a_generator_subclass_gets_no_view():
    class Drawing(np.random.Generator):
        def standard_normal(self, *args, **kwargs):
            return 0.0

    assert pcg64.state_words(Drawing(np.random.PCG64(1))) is None


def test_a_words_view_follows_a_generator_given_another_bit_generator():
    rng = np.random.default_rng(1)
    view = pcg64.WordsView()
    first = view(rng)
    rng.__init__(np.random.PCG64(2))  # the same Generator object, another bit generator
    words = view(rng)
    assert not np.shares_memory(words, first)
    assert np.shares_memory(words, pcg64.state_words(rng))


def _state_before(output: int, increment: int) -> int:
    """The PCG64 state whose next step outputs ``output`` (the new state's high word has
    its top six bits zero, so XSL-RR does not rotate: low = output ^ high)."""
    high = 0x0123456789ABCDEF
    after = high << 64 | (output ^ high)
    return ((after - increment) * pow(pcg64.MULTIPLIER, -1, 1 << 128)) % (1 << 128)


@pytest.mark.parametrize("layer", [0, 1, 2, 77, 128, 254, 255])
def test_normals_at_the_edges_of_the_rectangles_are_numpys(layer):
    """Draws whose magnitude is the layer's bound, one below and one above it, with
    either sign (the accept test's comparison, the wedge and the tail decided at its
    edge), from states made to give them: NumPy's numbers, then the same stream."""
    bound = int(_KI[layer])
    for magnitude, sign in itertools.product((bound - 1, bound, bound + 1, 0), (0, 1)):
        magnitude = min(max(magnitude, 0), _MANTISSA)
        output = layer | sign << 8 | magnitude << 9
        ours, numpys = _pair(3)
        state = numpys.bit_generator.state
        state["state"]["state"] = _state_before(output, state["state"]["inc"])
        numpys.bit_generator.state = state
        ours.bit_generator.state = state
        assert numpys.bit_generator.random_raw() == output  # the state made gives it
        numpys.bit_generator.state = state
        out = np.empty(3)
        pcg64.fill_standard_normal(pcg64.state_words(ours), out)
        np.testing.assert_array_equal(out, numpys.standard_normal(3))
        assert ours.bit_generator.state == numpys.bit_generator.state
