"""The power ``x ** n`` of the compiled shading kernels: float32 through float64 ``exp2(n · log2 x)``
in plain arithmetic, so LLVM vectorises the loops that take it (issue 20).

libm's ``powf`` is a scalar call of 5-8.5 ns that keeps every loop around it scalar; the shading
kernels take one or two powers per point and light (the specular value, the spot factor). Here
the power of a float32 base is computed in float64 from the bits of the base, with no call and
no table, so a loop of them runs 8 lanes at a time (figures: benchmarks/README.md, "The
vectorised pow"):

- ``log2 x = e + log(m) / ln 2`` with ``x = m · 2^e``, ``m`` in ``[1/√2, √2)`` read from the bits
  of ``double(x)`` (exact; a float32 subnormal is a normal float64, so subnormal bases need no
  case), and ``log m = 2 atanh(s) = 2 (s + s³/3 + ... + s¹⁷/17)`` with ``s = (m − 1)/(m + 1)``,
  ``|s| <= 0.1716`` (truncation below 1e-15 relative; relative accuracy near ``m = 1`` too);
- ``y = n · log2 x``, clamped to ``[−200, 200]`` (beyond float32's range both ways);
- ``2^y = 2^k · 2^f`` with ``k = rint(y)`` (the 1.5·2⁵² rounding trick), ``f = y − k`` in
  ``[−1/2, 1/2]`` exactly, and ``2^f = Σ_{j<=11} (f ln 2)^j / j!`` (truncation 6e-15);
- rounded once to float32 at the end.

The polynomials run in Horner form with fused multiply-adds (``llvm.fma``, exact: one rounding
per step, the same on every machine). The float64 error of ``y`` is about ``|y| · 1e-15``, and
``|y| <= 150`` wherever the result is a normal float32, so before its last rounding the result is
within about 1e-13 of ``x^n`` relatively: far inside float32's half ulp (3e-8), hence **within
0.5 ulp plus 1e-6 ulp of the exact power**, i.e. correctly rounded except within 1e-6 ulp of a
rounding boundary (tested on seeded random bases in [0, 1] with exponents in [0, 1e4], and on
the edges; libm's ``powf`` is off by up to 0.77 ulp there). Large exponents do not cost accuracy
(the error of ``x^n`` is ``n · ln 2 · δ(log2 x)``, and ``δ`` is float64's).

Exact cases, C99's ``pow`` (and numpy's ``power``) for a base >= 0, with GL's ``0^0 = 1``, which
the models keep: ``x^0 = 1`` for every ``x`` and ``1^n = 1`` for every ``n`` (NaN included),
``0^n = 0`` for ``n > 0`` and ``inf`` for ``n < 0``, ``inf^n = inf`` for ``n > 0`` and ``0`` for
``n < 0``, otherwise a NaN base or exponent gives NaN, and ``±inf`` exponents give C's limits
(``0.5^inf = 0``, ``2^inf = inf``). A negative base gives NaN, also for an integer exponent
(where C gives a value): the models' bases are ``max(cos, 0)``, never negative (``−0`` is a zero).

float64 (the ``precision = "float64"`` reference path) keeps libm's ``pow``: a float64 power in
this form would need double-double arithmetic for the same accuracy, and the reference path is
not the one timed against other renderers. :func:`pow_scalar` picks the statement by the dtype
of its ``one`` (known when the kernel is compiled, so the choice costs nothing).
"""

from __future__ import annotations

import math

import numpy as np

from raylab.jit import intrinsic, njit

__all__ = ["pow_float32", "pow_float32_array", "pow_scalar", "vectorised"]


# --------------------------------------------------------------------------- intrinsics
@intrinsic
def _bits(typingctx, x):
    """The bits of a float64 as an int64 (LLVM ``bitcast``)."""
    from llvmlite import ir
    from numba.core import types

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))

    return types.int64(types.float64), codegen


@intrinsic
def _from_bits(typingctx, b):
    """The float64 whose bits are the int64 ``b``."""
    from llvmlite import ir
    from numba.core import types

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())

    return types.float64(types.int64), codegen


@intrinsic
def _fma(typingctx, a, b, c):
    """``a · b + c`` rounded once (``llvm.fma.f64``)."""
    from numba.core import types

    def codegen(context, builder, signature, args):
        return builder.fma(*args)

    return types.float64(types.float64, types.float64, types.float64), codegen


@intrinsic
def _is_float32(typingctx, x):
    """Whether ``x`` is a float32: a constant of the compiled code (LLVM folds the branch on it)."""
    from numba.core import types

    answer = x == types.float32

    def codegen(context, builder, signature, args):
        return context.get_constant(types.boolean, answer)

    return types.boolean(x), codegen


# --------------------------------------------------------------------------- the constants
_SQRT2 = math.sqrt(2.0)
_INV_LN2 = 1.0 / math.log(2.0)
_ROUND = 1.5 * 2.0**52  # y + _ROUND rounds y to an integer (round to nearest even), |y| < 2^51
_ROUND_BITS = int(np.float64(_ROUND).view(np.int64))
_Y_LIMIT = 200.0  # |n log2 x| beyond which float32's result is 0 or inf (2^-150, 2^128)
# Polynomial coefficients, highest degree first (Horner). log m = 2 s (1 + z q(z)), z = s^2,
# q(z) = 1/3 + z/5 + ... + z^7/17: the series of atanh, 1/(2j + 1) for j = 8..1.
_LOG_SERIES = tuple(1.0 / (2 * j + 1) for j in range(8, 0, -1))
# 2^f = sum_j (ln 2)^j / j! f^j, j = 11..0.
_EXP2_SERIES = tuple(math.log(2.0) ** j / math.factorial(j) for j in range(11, -1, -1))


# --------------------------------------------------------------------------- the power
@njit(inline="always", nogil=True, fastmath=False, error_model="numpy")
def _horner(x, coefficients):
    """``Σ_j c_j x^(d−j)`` for the tuple ``(c_0, ..., c_d)``, highest degree first, one fused
    multiply-add per coefficient (the loop over a constant tuple is unrolled by LLVM)."""
    p = coefficients[0]
    for j in range(1, len(coefficients)):
        p = _fma(x, p, coefficients[j])
    return p


@njit(inline="always", nogil=True, fastmath=False, error_model="numpy")
def pow_float32(x, n):
    """``x ** n`` rounded to float32, for a float32 (or float64) base and exponent: see the module
    for the statement, its accuracy and its exact cases."""
    xd = np.float64(x)
    nd = np.float64(n)
    # -- log2 x = e + log(m)/ln 2, m in [1/sqrt 2, sqrt 2)
    bits = _bits(xd)
    e = ((bits >> 52) & 0x7FF) - 1023
    m = _from_bits((bits & 0x000FFFFFFFFFFFFF) | 0x3FF0000000000000)  # [1, 2)
    high = m > _SQRT2
    m = 0.5 * m if high else m
    e = e + 1 if high else e
    s = (m - 1.0) / (m + 1.0)  # m - 1 and m + 1 exact (Sterbenz; m has 24 bits)
    z = s * s
    s2 = s + s
    log_m = _fma(s2, z * _horner(z, _LOG_SERIES), s2)
    y = nd * _fma(log_m, _INV_LN2, np.float64(e))
    y = -_Y_LIMIT if y < -_Y_LIMIT else y  # NaN stays NaN (replaced below)
    y = _Y_LIMIT if y > _Y_LIMIT else y
    # -- 2^y = 2^k 2^f
    t = y + _ROUND
    k = _bits(t) - _ROUND_BITS
    f = y - (t - _ROUND)  # exact, in [-1/2, 1/2]
    r = _horner(f, _EXP2_SERIES) * _from_bits((k + 1023) << 52)
    # -- the exact cases, as selects (no branch: the loops stay vectorisable)
    r = (0.0 if nd > 0.0 else math.inf) if xd == 0.0 else r
    r = (math.inf if nd > 0.0 else 0.0) if xd == math.inf else r
    r = math.nan if xd < 0.0 else r
    r = xd + nd if (xd != xd or nd != nd) else r  # NaN
    r = 1.0 if (xd == 1.0 or nd == 0.0) else r  # C's 1^n = 1 and x^0 = 1, NaN included
    return np.float32(r)


@njit(inline="always", nogil=True, fastmath=False, error_model="numpy")
def pow_scalar(x, n, zero, one):
    """``x ** n`` in the dtype of ``one`` (``x``, ``n`` and ``zero`` of that dtype): :func:`pow_float32`
    for float32, libm's ``pow`` for float64."""
    if _is_float32(one):
        return pow_float32(x, n)
    if n == zero:  # C's x^0 = 1 (NaN included) without the call: GL's default spot exponent
        return one
    return x ** n


@njit(inline="always", nogil=True, fastmath=False, error_model="numpy")
def vectorised(one):
    """Whether :func:`pow_scalar` is plain arithmetic in ``one``'s dtype (float32), a constant of
    the compiled code: a loop computes such a power everywhere and selects its value (no branch,
    so the loop vectorises), while libm's ``pow`` (float64) is better taken only where it is used."""
    return _is_float32(one)


@njit(nogil=True, fastmath=False, error_model="numpy")
def _pow_loop(x, n, out):
    for i in range(x.shape[0]):
        out[i] = pow_float32(x[i], n[i])


def pow_float32_array(x, n) -> np.ndarray:
    """:func:`pow_float32` element by element (``x`` and ``n`` broadcast, float32 result): the loop
    the tests and the benchmark run.

    Examples
    --------
    >>> pow_float32_array([0.5, 0.0, 1.0, 0.0], [2.0, 3.0, 1e4, 0.0]).tolist()
    [0.25, 0.0, 1.0, 1.0]
    """
    xb, nb = np.broadcast_arrays(np.asarray(x, dtype=np.float32), np.asarray(n, dtype=np.float32))
    xf, nf = np.ascontiguousarray(xb).ravel(), np.ascontiguousarray(nb).ravel()
    out = np.empty(xf.shape, dtype=np.float32)
    _pow_loop(xf, nf, out)
    return out.reshape(xb.shape)
