"""Elementary functions that compile to branch-free code, so that loops over particles
vectorise: ``exp``, ``sin``, ``cos``, ``atan2`` and ``softplus``.

Why: the pip build of Numba calls the C library for ``exp``, ``sin``, ``cos`` and
``atan2``; a loop that calls a library function is not vectorised by LLVM, and these calls
are most of the cost of a model evaluation (``docs/performance.md``). Each function here
has two implementations:

* called from Python (``trim``, the CasADi baselines on ``SX`` symbols, tests) it is the
  NumPy function (``np.exp`` and so on), so the model's equations stay one piece of code
  that CasADi can trace;
* called from a Numba kernel it is the polynomial approximation below: range reduction,
  a polynomial, a reconstruction by selects (no branch, no call), compiled with IEEE
  semantics of its own whatever the caller's fast-math flags (fused multiply-adds
  allowed; no reassociation, which would undo the reductions) and forced inline into the
  caller's loop.

Every compiled kernel of the package (the plant's RK4 and the controllers' rollouts) uses
the second form, so the plant and every model inside a controller keep evaluating the same
numbers up to these bounds. The largest differences from the C library (via NumPy)
measured on dense random grids, in a kernel compiled with and without fast-math, and
asserted by ``tests/test_vecmath.py``: 1 ulp for ``exp``, 2 ulp for ``sin`` and ``cos``
on ``|x| <= 1e6`` (:data:`SINCOS_MAX`; beyond it they return NaN, where the C library
reduces exactly: the model's angles are a few radians, and a particle with a NaN state
gets weight 0), 3 ulp for ``atan2`` and 4 ulp for ``softplus``. The other special values
(``inf``, ``nan``, signed zeros, subnormal and overflowing results) are the C library's.

The polynomial coefficients are computed here, at import, from the functions' Taylor
series (exp, sin, cos) or by Chebyshev interpolation of a series evaluated to full
precision (atan, and ``log1p`` inside softplus); nothing is copied from a maths library.
"""

from __future__ import annotations

import math
from decimal import Decimal, getcontext

import numpy as np
from llvmlite import ir
from numba import types
from numba.extending import intrinsic, overload, register_jitable

# Compile options of a helper called inside a loop over particles (the model's, the cost's
# and the rollout's helpers): no Python zero-division checks (a check is a branch out of
# the loop, which stops the vectoriser) and LLVM ``alwaysinline`` into the caller. Such a
# helper inherits the caller's fast-math flags.
INLINE_OPTIONS = {"error_model": "numpy", "forceinline": True}
# The particle kernels' fast-math flags (the CAPF's stages, the deck particle filter):
# LLVM fast-math without ``nnan`` / ``ninf``, so that the ``isfinite`` checks and the
# fallbacks still work.
FASTMATH = {"nsz", "arcp", "contract", "afn", "reassoc"}
# The functions of this module: the same, and IEEE arithmetic whatever the caller's flags
# (fast-math's reassociation would undo the compensated reductions: sin(1e5) off by 3e4
# ulp, exp(709.5) = inf), except fused multiply-adds: they keep the reductions exact and
# make the polynomials cheaper (the bounds of the tests hold with and without them).
_IEEE_OPTIONS = {**INLINE_OPTIONS, "fastmath": {"contract"}}
_kernel = register_jitable(**_IEEE_OPTIONS)


@intrinsic
def _float_from_bits(typingctx, bits):
    """Reinterpret an int64 as the float64 with the same bits (no conversion)."""
    sig = types.float64(types.int64)

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())

    return sig, codegen


@intrinsic
def float_bits(typingctx, value):
    """The bits of a float64 as an int64 (no conversion; the inverse of
    :func:`_float_from_bits`)."""
    sig = types.int64(types.float64)

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))

    return sig, codegen


# 1.5 * 2^52: adding it to an integral float |k| < 2^51 puts k in the low bits of the
# sum's mantissa, so k as an integer is the difference of the two bit patterns. A
# float-to-int64 conversion has no vector instruction before AVX-512 (LLVM then converts
# lane by lane); the addition and the integer arithmetic on the bits do.
_ROUNDING_BIAS = 6755399441055744.0
_ROUNDING_BIAS_BITS = int(np.float64(_ROUNDING_BIAS).view(np.int64))


@_kernel
def _pow2(k):
    """``2.0 ** k`` for an integral float ``-1022 <= k <= 1023`` built from its bits."""
    integer = float_bits(k + _ROUNDING_BIAS) - _ROUNDING_BIAS_BITS
    return _float_from_bits((integer + 1023) << 52)


# --- constants ------------------------------------------------------------------------

getcontext().prec = 60
_PI = Decimal("3.14159265358979323846264338327950288419716939937510582097494")
_LN2 = Decimal("0.693147180559945309417232121458176568075500134360255254120680")


def _split(value: Decimal, bits: int) -> tuple[float, float, float]:
    """``value`` as ``hi + mid + lo`` where ``hi`` and ``mid`` keep only their leading
    ``bits`` bits, so that ``k * hi`` and ``k * mid`` are exact for ``|k| < 2**(53-bits)``."""
    parts = []
    rest = value
    for _ in range(2):
        f = float(rest)
        m, e = math.frexp(f)
        part = math.ldexp(math.floor(m * 2.0**bits), e - bits)
        parts.append(part)
        rest -= Decimal(part)
    parts.append(float(rest))
    return parts[0], parts[1], parts[2]


_LN2_HI, _LN2_MID, _LN2_LO = _split(_LN2, 32)
_INV_LN2 = float(1 / _LN2)
_PIO2_HI, _PIO2_MID, _PIO2_LO = _split(_PI / 2, 33)
_TWO_OVER_PI = float(2 / _PI)
# The largest |x| of sin and cos: k = round(x 2/pi) < 2^20, so k * _PIO2_HI (33 bits) and
# k * _PIO2_MID are exact.
SINCOS_MAX = 1.0e6
_PI_F = float(_PI)
_PIO2_F = float(_PI / 2)
_PIO4_F = float(_PI / 4)
_TAN_PI_8 = float(Decimal(2).sqrt() - 1)

# Taylor coefficients: exp r^0..r^13 (|r| <= ln2/2: the first term left out is below
# 5e-18), sin r^3..r^17 and cos r^4..r^16 (|r| <= pi/4: below 1e-19 and 3e-18), well under
# the rounding of the result.
_EXP = tuple(1.0 / math.factorial(k) for k in range(14))
_SIN = tuple((-1.0) ** k / math.factorial(2 * k + 1) for k in range(1, 9))
_COS = tuple((-1.0) ** k / math.factorial(2 * k) for k in range(2, 9))


def _interpolated_power_series(series, upper: float, degree: int) -> tuple[float, ...]:
    """Power-basis coefficients (in ``s``, on ``[0, upper]``) of the Chebyshev interpolant
    of ``series(s)``, a function given by a convergent series evaluated to full precision."""
    cheb = np.polynomial.Chebyshev.interpolate(series, degree, domain=[0.0, upper])
    return tuple(float(c) for c in cheb.convert(kind=np.polynomial.Polynomial).coef)


def _arc_correction(s, sign: float):
    """``(f(t) / t - 1) / s`` with ``s = t^2`` for ``f = atan`` (``sign`` -1) or ``atanh``
    (+1): ``sum_k sign^(k+1) s^k / (2k + 3)``."""
    s = np.asarray(s, dtype=float)
    return sum(sign ** (k + 1) * s**k / (2 * k + 3) for k in range(80))


# atan on |t| <= tan(pi/8) (s <= 0.1716) and atanh on |t| <= 1/3 (s <= 1/9), degrees with
# margin: the tests bound the polynomials against their series (2e-15, mostly the rounding
# of the conversion to the power basis) and the functions' final error.
_ATAN = _interpolated_power_series(lambda s: _arc_correction(s, -1.0), _TAN_PI_8**2, 14)
_ATANH = _interpolated_power_series(lambda s: _arc_correction(s, 1.0), 1.0 / 9.0, 13)


def _estrin(c: tuple[float, ...]):
    """A compiled ``(x, x2, x4, x8) -> c[0] + c[1] x + ...`` in Estrin's form: ``low + x^m
    high`` with ``m`` the largest power of two below ``len(c)``, each half again so."""
    if not 1 <= len(c) <= 16:  # x2, x4, x8: up to 16 terms
        raise ValueError(f"Estrin's form here takes 1 to 16 coefficients; got {len(c)}")
    if len(c) == 1:
        c0 = c[0]
        return _kernel(lambda x, x2, x4, x8: c0)
    if len(c) == 2:
        c0, c1 = c
        return _kernel(lambda x, x2, x4, x8: c0 + c1 * x)
    m = 1 << (len(c) - 1).bit_length() - 1
    low, high = _estrin(c[:m]), _estrin(c[m:])
    if m == 2:
        return _kernel(lambda x, x2, x4, x8: low(x, x2, x4, x8) + x2 * high(x, x2, x4, x8))
    if m == 4:
        return _kernel(lambda x, x2, x4, x8: low(x, x2, x4, x8) + x4 * high(x, x2, x4, x8))
    return _kernel(lambda x, x2, x4, x8: low(x, x2, x4, x8) + x8 * high(x, x2, x4, x8))


def _polynomial(coefficients: tuple[float, ...], leading: int = 0):
    """A compiled ``c[0] + c[1] x + ...`` (the terms as closures over the coefficients, each
    forced inline: a loop over a tuple would compile to a switch, which stops the
    vectoriser): the first ``leading`` terms in Horner's form around the rest in Estrin's.
    Horner's is a chain of one multiply-add per term, each waiting for the last; Estrin's
    longest chain is ~log2 of the degree, and the CAPF's SIMD passes wait on these chains
    (``docs/performance.md``). ``exp``'s polynomial is its whole result, so its first term
    stays in Horner's form: one rounding of ``1 + x E``."""
    inner = _estrin(coefficients[leading:])
    for c in reversed(coefficients[:leading]):
        inner = _horner_step(c, inner)

    def polynomial(x):
        x2 = x * x
        x4 = x2 * x2
        x8 = x4 * x4
        return inner(x, x2, x4, x8)

    return _kernel(polynomial)


def _horner_step(c: float, inner):
    """``c + x * inner``."""
    return _kernel(lambda x, x2, x4, x8: c + x * inner(x, x2, x4, x8))


_EXP_POLY = _polynomial(_EXP, leading=1)
_SIN_POLY = _polynomial(_SIN)
_COS_POLY = _polynomial(_COS)
_ATAN_POLY = _polynomial(_ATAN)
_ATANH_POLY = _polynomial(_ATANH)


# --- the functions ---------------------------------------------------------------------


def exp(x):
    """``e^x`` (NumPy in Python; the branch-free kernel in Numba)."""
    return np.exp(x)


def sin(x):
    """``sin x`` (NumPy in Python; the branch-free kernel in Numba)."""
    return np.sin(x)


def cos(x):
    """``cos x`` (NumPy in Python; the branch-free kernel in Numba)."""
    return np.cos(x)


def atan2(y, x):
    """``atan2(y, x)`` in ``[-pi, pi]`` (NumPy in Python; the branch-free kernel in Numba)."""
    return np.arctan2(y, x)


def softplus(z):
    """``ln(1 + e^z)`` without overflow: ``max(z, 0) + log1p(e^-|z|)``."""
    return np.maximum(z, 0.0) + np.log1p(np.exp(-np.abs(z)))


@_kernel
def _exp_kernel(x):
    # x = k ln2 + r with |r| <= ln2/2 (three-part ln2: k ln2_hi, k ln2_mid exact), then
    # e^x = P(r) 2^k, with 2^k applied as two factors so that results between 2^-1074
    # and 2^-1022 come out subnormal and x > 709.78 overflows to inf, as in the C library.
    xc = min(max(x, -800.0), 800.0)
    k = np.floor(xc * _INV_LN2 + 0.5)
    r = ((xc - k * _LN2_HI) - k * _LN2_MID) - k * _LN2_LO
    half = np.floor(k * 0.5)
    value = _EXP_POLY(r) * _pow2(half) * _pow2(k - half)
    return value if x == x else x


@_kernel
def _sincos_kernel(x):
    # x = k pi/2 + r with |r| <= pi/4 (three-part pi/2), then the quadrant k mod 4 picks
    # (sin, cos) of x among (+-sin r, +-cos r) by selects. Beyond |x| = SINCOS_MAX the
    # products k * pi/2_hi are no longer exact: NaN there (documented), not a wrong value.
    x = x if abs(x) <= SINCOS_MAX else math.nan
    k = np.floor(x * _TWO_OVER_PI + 0.5)
    r = ((x - k * _PIO2_HI) - k * _PIO2_MID) - k * _PIO2_LO
    z = r * r
    s = r + r * z * _SIN_POLY(z)
    s = s if r != 0.0 else r  # sin(-0) = -0
    c = 1.0 - 0.5 * z + z * z * _COS_POLY(z)
    q = k - 4.0 * np.floor(k * 0.25)
    # Odd quadrants swap sin and cos; sin is negative in quadrants 2 and 3, cos in 1 and 2
    # (four selects in all, where choosing each result among four values took three each).
    swap = q == 1.0 or q == 3.0
    first = c if swap else s
    second = s if swap else c
    sin_x = -first if q >= 2.0 else first
    cos_x = -second if (q == 1.0 or q == 2.0) else second
    return sin_x, cos_x


@_kernel
def _atan2_kernel(y, x):
    # t = min/max of |x|, |y| in [0, 1]; above tan(pi/8), atan t = pi/4 + atan((t-1)/(t+1))
    # atan on |t| <= tan(pi/8) as t + t s P(s); then the octant by reflections.
    # One division: (t - 1) / (t + 1) = (small - big) / (small + big).
    ax = abs(x)
    ay = abs(y)
    big = max(ax, ay)
    small = min(ax, ay)
    both_inf = big == math.inf and small == math.inf
    # Scale huge arguments by 2^-4 (exact) so that small + big cannot overflow.
    scale = 0.0625 if big > 1e300 else 1.0
    big = big * scale
    small = small * scale
    upper = small > _TAN_PI_8 * big
    numerator = small - big if upper else small
    denominator = small + big if upper else big
    tr = numerator / denominator if big > 0.0 else 0.0
    tr = 0.0 if both_inf else tr
    s = tr * tr
    a = tr + tr * s * _ATAN_POLY(s)
    a = _PIO4_F + a if upper else a
    a = _PIO2_F - a if ay > ax else a
    # atan2(inf, inf) = pi/4: tr was set to 0 above, put the octant back.
    a = _PIO4_F if both_inf else a
    a = _PI_F - a if math.copysign(1.0, x) < 0.0 else a
    a = math.copysign(a, y)
    return a if (x == x and y == y) else x + y


@_kernel
def _softplus_kernel(z):
    # log1p(u) for u = e^-|z| in (0, 1]: 2 atanh(u / (2 + u)) = 2 t (1 + s Q(s)), s = t^2.
    u = _exp_kernel(-abs(z))
    t = u / (2.0 + u)
    s = t * t
    value = max(z, 0.0) + 2.0 * (t + t * s * _ATANH_POLY(s))
    return value if z == z else z


def _is_real(*args):
    return all(isinstance(a, (types.Float, types.Integer)) for a in args)


@overload(exp, jit_options=_IEEE_OPTIONS)
def _exp_overload(x):
    if _is_real(x):
        return lambda x: _exp_kernel(float(x))
    return None


@overload(sin, jit_options=_IEEE_OPTIONS)
def _sin_overload(x):
    if _is_real(x):
        return lambda x: _sincos_kernel(float(x))[0]
    return None


@overload(cos, jit_options=_IEEE_OPTIONS)
def _cos_overload(x):
    if _is_real(x):
        return lambda x: _sincos_kernel(float(x))[1]
    return None


@overload(atan2, jit_options=_IEEE_OPTIONS)
def _atan2_overload(y, x):
    if _is_real(y, x):
        return lambda y, x: _atan2_kernel(float(y), float(x))
    return None


@overload(softplus, jit_options=_IEEE_OPTIONS)
def _softplus_overload(z):
    if _is_real(z):
        return lambda z: _softplus_kernel(float(z))
    return None


# The exponent field of a float64: all ones for an infinity or a NaN.
_EXPONENT_BITS = 0x7FF0000000000000


def isfinite(x):
    """``math.isfinite(x)``; in a kernel, a test of the exponent bits.

    With the kernels' fast-math flags together (:data:`FASTMATH`, no ``nnan`` or
    ``ninf`` among them), LLVM folded ``math.isfinite`` of a computed value to true: a NaN
    cost passed a finiteness check in the CAPF's cost pass, though none of the flags
    folds it alone (``tests/test_vecmath.py``). An integer test of the bits is out of the
    floating-point flags' reach."""
    return math.isfinite(x)


@overload(isfinite, jit_options=INLINE_OPTIONS)
def _isfinite_overload(x):
    if isinstance(x, types.Float):
        return lambda x: (float_bits(x) & _EXPONENT_BITS) != _EXPONENT_BITS
    return None
