"""The branch-free elementary functions of ``carrier_landing.vecmath``: their accuracy
against the C library (NumPy) on dense random grids, and their special values.

The bounds are the measured worst cases over these grids (``docs/performance.md``): exp
1 ulp, sin / cos 2 ulp on |x| <= 1e6 (NaN beyond), atan2 3 ulp, softplus 4 ulp. A wrong
coefficient, reduction constant or quadrant rule moves them by orders of magnitude. Every
check runs in a loop compiled without and with the kernels' fast-math flags: the functions
must keep their IEEE arithmetic inside a fast-math kernel (its reassociation would undo
the compensated reductions).
"""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit

from carrier_landing import vecmath as vm
from carrier_landing.vecmath import FASTMATH

N = 400_000


def _loop(x, y, out):
    for i in range(x.shape[0]):
        out[0, i] = vm.exp(x[i])
        out[1, i] = vm.sin(x[i])
        out[2, i] = vm.cos(x[i])
        out[3, i] = vm.atan2(y[i], x[i])
        out[4, i] = vm.softplus(x[i])


_evaluate = njit(error_model="numpy")(_loop)
_evaluate_fastmath = njit(error_model="numpy", fastmath=FASTMATH)(_loop)


@pytest.fixture(params=["ieee", "fastmath"], autouse=True)
def _kernel(request):
    """Every test of this module runs in both compiled contexts."""
    global _active
    _active = _evaluate if request.param == "ieee" else _evaluate_fastmath
    yield


_active = _evaluate


def _compiled(x, y=None):
    x = np.ascontiguousarray(x, dtype=float)
    y = np.zeros_like(x) if y is None else np.ascontiguousarray(y, dtype=float)
    out = np.empty((5, x.size))
    _active(x, y, out)
    return dict(zip(("exp", "sin", "cos", "atan2", "softplus"), out, strict=True))


def _ulps(value, reference):
    """|value - reference| in units of the reference's last place (subnormal spacing
    below the normal range)."""
    spacing = np.spacing(np.abs(reference))
    return np.max(np.abs(value - reference) / spacing)


def _softplus_reference(z):
    return np.maximum(z, 0.0) + np.log1p(np.exp(-np.abs(z)))


@pytest.fixture(scope="module")
def rng():
    return np.random.default_rng(20261215)


@pytest.mark.parametrize("low, high", [(-1.0, 1.0), (-50.0, 50.0), (-708.0, 709.7)])
def test_exp_within_one_ulp(rng, low, high):
    x = rng.uniform(low, high, N)
    assert _ulps(_compiled(x)["exp"], np.exp(x)) <= 1.0


def test_exp_subnormal_and_overflow_like_the_c_library(rng):
    x = rng.uniform(-745.0, -708.0, N)
    got = _compiled(x)["exp"]
    # Subnormal results: within one subnormal spacing (4.9e-324) of the C library.
    assert np.max(np.abs(got - np.exp(x))) <= 2 * 5e-324
    with np.errstate(over="ignore"):
        special = np.array([709.78, 709.79, 710.0, 1e4, np.inf, -746.0, -1e4, -np.inf, 0.0, -0.0])
        np.testing.assert_array_equal(_compiled(special)["exp"], np.exp(special))
    assert np.isnan(_compiled(np.array([np.nan]))["exp"][0])


@pytest.mark.parametrize("scale", [1.0, 10.0, 1e3, 1e5, vm.SINCOS_MAX])
def test_sin_cos_within_two_ulp(rng, scale):
    x = rng.uniform(-scale, scale, N)
    got = _compiled(x)
    # In ulps of the result, and of 0.5 where the result is below 0.5 in magnitude (near
    # the zeros the C library's own reduction error is absolute, not relative).
    for name, ref in (("sin", np.sin(x)), ("cos", np.cos(x))):
        err = np.abs(got[name] - ref) / np.maximum(np.spacing(np.abs(ref)), np.spacing(0.5))
        assert np.max(err) <= 2.0, name


def test_sin_cos_quadrants_and_special_values():
    k = np.arange(-40, 41)
    x = k * (np.pi / 4)
    got = _compiled(x)
    np.testing.assert_allclose(got["sin"], np.sin(x), rtol=0, atol=4e-15)
    np.testing.assert_allclose(got["cos"], np.cos(x), rtol=0, atol=4e-15)
    special = _compiled(np.array([0.0, -0.0, 1e-300, -1e-310]))
    np.testing.assert_array_equal(special["sin"], [0.0, -0.0, 1e-300, -1e-310])
    assert np.signbit(special["sin"][1])
    np.testing.assert_array_equal(special["cos"], [1.0, 1.0, 1.0, 1.0])
    bad = _compiled(np.array([np.inf, -np.inf, np.nan]))
    assert np.all(np.isnan(bad["sin"])) and np.all(np.isnan(bad["cos"]))
    # Beyond SINCOS_MAX the reduction is not exact: NaN, never a wrong or unbounded value.
    limit = vm.SINCOS_MAX
    beyond = _compiled(np.array([np.nextafter(limit, np.inf), -2 * limit, 1e22, 1e300]))
    assert np.all(np.isnan(beyond["sin"])) and np.all(np.isnan(beyond["cos"]))
    edge = _compiled(np.array([limit, -limit]))
    np.testing.assert_allclose(edge["sin"], np.sin([limit, -limit]), rtol=0, atol=1e-15)


@pytest.mark.parametrize("spread", [0.0, 3.0, 10.0])
def test_atan2_within_three_ulp(rng, spread):
    # Magnitudes over 10^(+-spread), every sign combination, every octant.
    y = rng.standard_normal(N) * 10.0 ** rng.uniform(-spread, spread, N)
    x = rng.standard_normal(N) * 10.0 ** rng.uniform(-spread, spread, N)
    assert _ulps(_compiled(x, y)["atan2"], np.arctan2(y, x)) <= 3.0


def test_atan2_special_values_like_the_c_library():
    values = np.array([0.0, -0.0, 1.0, -1.0, np.inf, -np.inf, 1e308, -1.7e308, 1e-310, 3e-320])
    y, x = (a.ravel() for a in np.meshgrid(values, values))
    got = _compiled(x, y)["atan2"]
    ref = np.arctan2(y, x)
    np.testing.assert_allclose(got, ref, rtol=5e-16, atol=0)
    np.testing.assert_array_equal(np.signbit(got), np.signbit(ref))
    nan = _compiled(np.array([np.nan, 1.0, np.nan]), np.array([1.0, np.nan, np.nan]))["atan2"]
    assert np.all(np.isnan(nan))


@pytest.mark.parametrize("low, high", [(-40.0, 40.0), (-800.0, 800.0), (-1e-6, 1e-6)])
def test_softplus_within_four_ulp(rng, low, high):
    z = rng.uniform(low, high, N)
    assert _ulps(_compiled(z)["softplus"], _softplus_reference(z)) <= 4.0


def test_softplus_special_values():
    z = np.array([np.inf, -np.inf, 0.0, -0.0, 1e308, -1e308])
    np.testing.assert_allclose(_compiled(z)["softplus"], _softplus_reference(z), rtol=4e-16)
    assert np.isnan(_compiled(np.array([np.nan]))["softplus"][0])


def test_python_calls_are_numpy_exactly(rng):
    """Outside a kernel (trim, CasADi, tests) the functions are NumPy's, bit for bit."""
    x, y = rng.uniform(-5, 5, 1000), rng.uniform(-5, 5, 1000)
    np.testing.assert_array_equal(vm.exp(x), np.exp(x))
    np.testing.assert_array_equal(vm.sin(x), np.sin(x))
    np.testing.assert_array_equal(vm.cos(x), np.cos(x))
    np.testing.assert_array_equal(vm.atan2(y, x), np.arctan2(y, x))
    np.testing.assert_array_equal(vm.softplus(x), _softplus_reference(x))


def test_polynomial_coefficients_match_the_series():
    """The interpolated atan / atanh corrections equal their series on their intervals to
    a few ulp of their size (~0.3; the interpolation converged, the conversion to the power
    basis rounds), and the Taylor tables are the series. The corrections are multiplied
    by ``t s`` <= 0.07 in the functions, so this error is a fraction of an ulp there."""
    s = np.linspace(0.0, vm._TAN_PI_8**2, 2001)
    got = np.polynomial.polynomial.polyval(s, vm._ATAN)
    assert np.max(np.abs(got - vm._arc_correction(s, -1.0))) < 2e-15
    s = np.linspace(0.0, 1.0 / 9.0, 2001)
    got = np.polynomial.polynomial.polyval(s, vm._ATANH)
    assert np.max(np.abs(got - vm._arc_correction(s, 1.0))) < 2e-15
    assert vm._EXP[5] == 1.0 / 120.0 and vm._SIN[0] == -1.0 / 6.0 and vm._COS[0] == 1.0 / 24.0


def _polynomial_loop(polynomial):
    """A compiled loop over ``polynomial`` in the module's active context (IEEE or the
    kernels' fast-math flags)."""

    @njit(error_model="numpy", fastmath=FASTMATH if _active is _evaluate_fastmath else False)
    def values(x):
        out = np.empty(x.shape[0])
        for i in range(x.shape[0]):
            out[i] = polynomial(x[i])
        return out

    return values


@pytest.mark.parametrize("leading", [0, 1, 2, 3])
def test_a_polynomial_in_estrins_form_is_the_polynomial(leading):
    """Random coefficients of 5 to 16 terms (``leading`` of them in Horner's form; each of
    the halvings by x^4 and x^8 with a remainder of one to eight terms) on [-1, 1], in a
    loop compiled with and without fast-math, against NumPy's ``polyval`` (Horner's form,
    in long double), to round-off; more than 16 terms are refused (the form names powers
    up to ``x^8``)."""
    rng = np.random.default_rng(leading)
    x = np.linspace(-1.0, 1.0, 101)
    for size in (5, 7, 12, 16):
        c = tuple(float(v) for v in rng.uniform(-1.0, 1.0, size))
        compiled = _polynomial_loop(vm._polynomial(c, leading))
        reference = np.polynomial.polynomial.polyval(x.astype(np.longdouble), c)
        scale = np.polynomial.polynomial.polyval(np.abs(x), np.abs(c))
        assert np.max(np.abs(compiled(x) - reference) / scale) < 1e-14, (size, leading)
    with pytest.raises(ValueError, match="1 to 16"):
        vm._polynomial(tuple(range(17)))


def test_reduction_constants_sum_to_pi_and_ln2():
    """The split constants are exact leading parts: ``k * hi`` exact for |k| < 2^20."""
    for hi, mid, lo, value, bits in (
        (vm._PIO2_HI, vm._PIO2_MID, vm._PIO2_LO, vm._PI / 2, 33),
        (vm._LN2_HI, vm._LN2_MID, vm._LN2_LO, vm._LN2, 32),
    ):
        total = type(value)(hi) + type(value)(mid) + type(value)(lo)
        assert abs(total - value) < type(value)("1e-35")  # ~119 bits
        for part in (hi, mid):
            mantissa = np.frexp(part)[0] * 2.0**bits
            assert mantissa == np.floor(mantissa)


@njit
def _bits_round_trip(x, out):
    for i in range(x.shape[0]):
        out[0, i] = vm.float_bits(x[i])
        out[1, i] = vm.float_bits(vm._float_from_bits(vm.float_bits(x[i])))


def test_float_bits_are_the_ieee_bits():
    """``float_bits`` reads a float64's bits as NumPy's view does (signed zeros, inf, NaN,
    subnormal included) and ``_float_from_bits`` turns them back."""
    x = np.array([0.0, -0.0, 1.0, -2.5, np.inf, -np.inf, np.nan, 5e-324, 1.7e308, -1e-300])
    out = np.empty((2, x.size), dtype=np.int64)
    _bits_round_trip(x, out)
    np.testing.assert_array_equal(out[0], x.view(np.int64))
    np.testing.assert_array_equal(out[1], x.view(np.int64))


@njit(fastmath=FASTMATH, error_model="numpy")
def _finite_of_computed(x, out):
    """``vm.isfinite`` of a value computed under the kernels' flags, in a SIMD loop and
    in a scalar one (the pattern whose ``math.isfinite`` LLVM folded to true)."""
    for i in range(np.uint64(x.shape[0])):
        out[0, i] = vm.isfinite(2.0 * x[i] * x[i] + 1.0)
    for i in range(x.shape[0]):
        c = 2.0 * x[i] * x[i] + 1.0
        out[1, i] = c if vm.isfinite(c) else np.inf


def test_isfinite_holds_under_the_kernels_fast_math_flags():
    """NaN and infinities of a computed value are not finite, every finite value is
    (the largest, the smallest subnormal, signed zeros), in a kernel compiled with the
    kernels' flags; called from Python it is ``math.isfinite``."""
    x = np.array([0.0, -0.0, 1.0, np.nan, np.inf, -np.inf, 5e-324, 1e154, 1e155, -3.0] * 2)
    with np.errstate(over="ignore", invalid="ignore"):
        computed = 2.0 * x * x + 1.0
    out = np.empty((2, x.size))
    _finite_of_computed(x, out)
    np.testing.assert_array_equal(out[0], np.isfinite(computed))
    np.testing.assert_array_equal(out[1], np.where(np.isfinite(computed), computed, np.inf))
    assert [vm.isfinite(v) for v in (1.0, np.nan, -np.inf)] == [True, False, False]
