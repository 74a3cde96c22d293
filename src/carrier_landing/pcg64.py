"""NumPy's PCG64 generator stepped inside compiled kernels: the same numbers, bit for bit.

Why: the deck particle filter draws 400 standard normals a control step and 1.2 million in
its pre-roll. NumPy's ``Generator.standard_normal`` costs ~11-17 ns a value on the 2-core
machine, a call of it ~1 us more, and a Generator passed to a compiled function costs
~10-15 us a call to unbox; Numba's own Generator methods call the bit generator through a
function pointer and apply the sign by a branch that is mispredicted half the time
(~10 ns a value). Here the generator's state is read and written in place, as four 64-bit
words, by compiled code that steps it with one 128-bit multiply-add, and the normal is
NumPy's ziggurat with a branch-free sign: 3.6-5.5 ns a value (``docs/performance.md``).

What is reproduced, from NumPy's sources (``numpy/random/src/pcg64/pcg64.h``,
``numpy/random/src/distributions/distributions.c``):

* PCG64 (O'Neill's XSL-RR 128/64): ``state <- state * M + inc`` modulo 2^128, output
  ``rotr64(high ^ low, state >> 122)`` of the new state, ``M`` the 128-bit default
  multiplier;
* ``next_double``: the top 53 bits of a 64-bit output times 2^-53 (``Generator.random``);
* ``random_standard_normal``: the 256-layer ziggurat of ``Generator.standard_normal``,
  with its tables (Numba's copy of NumPy's ``ziggurat_constants.h``), its tail (two
  ``log1p`` of uniforms) and its wedge test (``exp``), both through the C library as in
  NumPy.

:func:`state_words` gives the view only for a :class:`numpy.random.PCG64` generator whose
memory holds the state and increment as NumPy's Python-level ``state`` reports them (the
layout of a build with 128-bit integers), and only while Numba ships the ziggurat's
tables; anything else gives ``None``, and callers then draw through NumPy as before.
``tests/test_pcg64.py`` compares millions of draws, the tail and the wedge included, and
the generator's state afterwards, with NumPy's.

The kernels do not take the bit generator's lock: use them on a generator that one object
owns, as each stream of a run is (:mod:`carrier_landing.environment.streams`).
"""

from __future__ import annotations

import ctypes

import numpy as np
from llvmlite import ir
from numba import types, uint64
from numba.extending import intrinsic, overload

from carrier_landing.kernel_cache import njit

try:  # NumPy's ziggurat tables as Numba ships them (for its own Generator methods)
    from numba.np.random._constants import (
        fi_double,
        ki_double,
        wi_double,
        ziggurat_nor_inv_r,
        ziggurat_nor_r,
    )
except ImportError:  # a Numba without them: no view is given, NumPy draws everything
    fi_double = ki_double = wi_double = np.zeros(256)
    ziggurat_nor_inv_r = ziggurat_nor_r = 0.0
TABLES = bool(ki_double.any())

__all__ = [
    "WordsView",
    "fill_standard_normal",
    "fill_uniform",
    "next_double",
    "next_uint64",
    "state_words",
]

# PCG's default 128-bit multiplier (PCG_DEFAULT_MULTIPLIER_HIGH, _LOW in NumPy's pcg64.h).
MULTIPLIER = (2549297995355413924 << 64) | 4865540595714422341
_WORDS = 4  # state low, state high, increment low, increment high
# The ziggurat's tables, typed as the kernel reads them.
_KI = np.ascontiguousarray(ki_double, dtype=np.uint64)
_WI = np.ascontiguousarray(wi_double, dtype=np.float64)
_FI = np.ascontiguousarray(fi_double, dtype=np.float64)
_TAIL_R = float(ziggurat_nor_r)
_TAIL_INV_R = float(ziggurat_nor_inv_r)
_MANTISSA = 0x000FFFFFFFFFFFFF
_TO_DOUBLE = 1.0 / 9007199254740992.0  # 2^-53


def state_words(rng: np.random.Generator) -> np.ndarray | None:
    """A ``uint64`` view of the four words of ``rng``'s PCG64 state (state low, high,
    increment low, high) in the generator's own memory, or ``None`` where ``rng`` is not a
    PCG64 Generator or its memory does not hold them that way.

    The view keeps ``rng`` alive; never pickle or copy it (a copy is not the generator's
    state). A subclass of Generator gets none (it may draw otherwise)."""
    if not (TABLES and type(rng) is np.random.Generator):
        return None
    bit_generator = rng.bit_generator
    if type(bit_generator) is not np.random.PCG64:
        return None
    # ``state_address`` points at NumPy's pcg64_state, whose first member is the address
    # of the {state, increment} pair.
    address = ctypes.c_void_p.from_address(bit_generator.ctypes.state_address).value
    if not address:
        return None
    memory = (ctypes.c_uint64 * _WORDS).from_address(address)
    memory.owner = rng  # the view's base: the generator lives as long as the view
    words = np.ctypeslib.as_array(memory)
    reported = bit_generator.state["state"]
    held = [int(w) for w in words]
    if (held[1] << 64 | held[0], held[3] << 64 | held[2]) != (reported["state"], reported["inc"]):
        return None
    return words


class WordsView:
    """The state words of the generator it is called with (:func:`state_words`), kept
    while it is called with the same generator holding the same bit generator, taken again
    otherwise. A copy or an unpickled view starts empty: a copied view would hold a copy of
    the words, not the state of the copied generator."""

    __slots__ = ("_bit_generator", "_rng", "_words")

    def __init__(self):
        self._rng = self._bit_generator = self._words = None

    def __call__(self, rng) -> np.ndarray | None:
        if rng is not self._rng or rng.bit_generator is not self._bit_generator:
            self._words = state_words(rng)
            self._rng, self._bit_generator = rng, getattr(rng, "bit_generator", None)
        return self._words

    def __reduce__(self):
        return (WordsView, ())


@intrinsic
def _step(typingctx, words):
    """Advance the PCG64 state held in ``words`` by one and return its 64-bit output."""
    if not (
        isinstance(words, types.Array)
        and words.dtype == types.uint64
        and words.ndim == 1
        and words.layout == "C"
        and words.mutable
    ):
        return None  # a typing error: only a view of state_words' kind is stepped
    sig = types.uint64(words)

    def codegen(context, builder, signature, args):
        data = context.make_array(signature.args[0])(context, builder, args[0]).data
        i64, i128 = ir.IntType(64), ir.IntType(128)
        ptrs = [builder.gep(data, [ir.Constant(i64, i)]) for i in range(_WORDS)]

        def wide(low, high):
            low = builder.zext(builder.load(low), i128)
            high = builder.zext(builder.load(high), i128)
            return builder.or_(low, builder.shl(high, ir.Constant(i128, 64)))

        state = wide(ptrs[0], ptrs[1])
        increment = wide(ptrs[2], ptrs[3])
        state = builder.add(builder.mul(state, ir.Constant(i128, MULTIPLIER)), increment)
        low = builder.trunc(state, i64)
        high = builder.trunc(builder.lshr(state, ir.Constant(i128, 64)), i64)
        builder.store(low, ptrs[0])
        builder.store(high, ptrs[1])
        # XSL-RR: rotate (high ^ low) right by the state's top six bits.
        folded = builder.xor(low, high)
        rotation = builder.lshr(high, ir.Constant(i64, 58))
        left = builder.and_(builder.sub(ir.Constant(i64, 0), rotation), ir.Constant(i64, 63))
        return builder.or_(builder.lshr(folded, rotation), builder.shl(folded, left))

    return sig, codegen


@njit(cache=True, inline="always")
def _check_words(words):
    """Refuse words of another size than four (the intrinsic reads and writes four)."""
    if words.size != _WORDS:
        raise ValueError("words must be the 4 state words of pcg64.state_words")


@njit(cache=True, inline="always")
def _uniform(words):
    return np.float64(_step(words) >> uint64(11)) * _TO_DOUBLE


@njit(cache=True)
def next_uint64(words):
    """The generator's next 64-bit output (``bit_generator.random_raw()``)."""
    _check_words(words)
    return _step(words)


@njit(cache=True)
def next_double(words):
    """The next uniform on ``[0, 1)`` (``Generator.random()``)."""
    _check_words(words)
    return _uniform(words)


@njit(cache=True, inline="always")
def _layer_draw(words):
    """One ziggurat draw: ``(layer, magnitude, x, accepted)``, accepted when ``x`` lies
    inside its layer's rectangle (~99 % of draws)."""
    r = _step(words)
    layer = np.intp(r & uint64(0xFF))
    r >>= uint64(8)
    magnitude = (r >> uint64(1)) & uint64(_MANTISSA)
    # The sign bit as a factor of +-1 (exact), not a branch: half of them would be
    # mispredicted.
    sign = 1.0 - 2.0 * np.float64(np.int64(r & uint64(1)))
    x = np.float64(np.int64(magnitude)) * _WI[layer] * sign
    return layer, magnitude, x, magnitude < _KI[layer]


@njit(cache=True)
def _rejected(words, layer, magnitude, x):
    """The rest of a normal whose first draw fell outside its rectangle: the tail or the
    wedge test, then new draws until one is accepted (out of line: it is rare)."""
    while True:
        if layer == 0:  # the tail beyond r
            while True:
                xx = -_TAIL_INV_R * np.log1p(-_uniform(words))
                yy = -np.log1p(-_uniform(words))
                if yy + yy > xx * xx:
                    if (magnitude >> uint64(8)) & uint64(1):
                        return -(_TAIL_R + xx)
                    return _TAIL_R + xx
        wedge = (_FI[layer - 1] - _FI[layer]) * _uniform(words) + _FI[layer]
        if wedge < np.exp(-0.5 * x * x):
            return x
        layer, magnitude, x, accepted = _layer_draw(words)
        if accepted:
            return x


def _check(words, out):
    """Refuse what the fills would get wrong: ``out`` other than a writeable C-ordered
    float64 array (NumPy raises for other dtypes; a compiled fill would convert), and
    words that :func:`_check_words` refuses."""


@overload(_check)
def _check_types(words, out):
    if not (
        isinstance(out, types.Array)
        and out.dtype == types.float64
        and out.layout == "C"
        and out.mutable
    ):
        return None  # a typing error naming _check and the argument types

    def impl(words, out):
        _check_words(words)

    return impl


@njit(cache=True)
def fill_standard_normal(words, out):
    """Fill ``out`` (C order) with the next standard normals, as
    ``rng.standard_normal(out=out)`` does: NumPy's ziggurat (the accepted draw written
    out in the loop; a function with an early return inlined here ran at half the speed)."""
    _check(words, out)
    flat = out.reshape(out.size)
    for i in range(flat.size):
        layer, magnitude, x, accepted = _layer_draw(words)
        if not accepted:
            x = _rejected(words, layer, magnitude, x)
        flat[i] = x


@njit(cache=True)
def fill_uniform(words, out):
    """Fill ``out`` (C order) with the next uniforms on ``[0, 1)``, as
    ``rng.random(out=out)`` does."""
    _check(words, out)
    flat = out.reshape(out.size)
    for i in range(flat.size):
        flat[i] = _uniform(words)
