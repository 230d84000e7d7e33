"""The house numerics, each rule written once: row-wise vector helpers, the compiled loops'
options, and the edge-case rules of the shading models in numpy form and compiled form.

Row-wise helpers for ``(n, 3)`` arrays (:func:`dot`, :func:`norm`, :func:`unit`,
:func:`max_abs`, :func:`any_positive`) are written per column: numpy's reductions over a
length-3 last axis are several times slower than three element-wise operations on the columns.
The geometry (rays, normals, transforms) uses them on finite vectors of moderate size.

Every model of :mod:`raylab.shading` is stated twice, as a vectorised numpy function (the
documented statement) and as a small scalar function compiled with numba (what the renderer's
kernels run). Both executions must give the same numbers, NaN and infinity included, so the
few operations where the obvious code would differ between them (or would raise, warn, or lose
float32) are written here once, side by side:

===========================  ===============================  ============================
rule                         numpy (arrays, ``(..., 3)``)     compiled (scalars, numba)
===========================  ===============================  ============================
dtype rule                   :func:`float_dtype`, :func:`as_  (the caller's ``zero``/``one``)
                             dtype`
infinite vector = direction  :func:`limit_direction`          :func:`limit_scalar`
dot product with that rule   :func:`dot_limited`              (plain sum of limited vectors)
robust normalise             :func:`normalize`                :func:`normalize_scalar`
``b ** e``, rounding clamp  :func:`pow_clamped`              :func:`pow_clamped_scalar` (*)
``k·x`` with ``0·inf := 0``  :func:`term`                     :func:`term_scalar`
``np.maximum`` (keeps NaN)   ``np.maximum``                   :func:`maximum_scalar`
``cos`` of degrees, exact    :func:`cos_deg`                  (computed once per call)
===========================  ===============================  ============================

(*) The one rule whose two executions differ beyond rounding order: the compiled float32
power is :mod:`raylab.fastpow`'s (vectorisable, within 0.5 ulp + 1e-6 ulp of the exact power),
numpy's ``np.power`` is numpy's own (float32: within about 1.2 ulp of it), so the two agree to
about 2 ulp of float32, not bit for bit (issue 20 allows a stated, tested tolerance there);
float64 takes libm's ``pow`` in both.

Two normalisations, for two domains: :func:`unit` (``v / |v|``, zero rows stay zero) is the
geometry's, for finite vectors whose squared length does not overflow; :func:`normalize`
(scaled by the largest component first, infinite vectors as limit directions) is the models',
whose inputs may be anything. Why each rule exists is in its docstring. The compiled forms take
the constants ``zero`` and ``one`` from the caller: numba keeps float32 arithmetic float32 only
if every constant is float32, so a kernel reads them from a parameter array of its working dtype.

The compiled loops' house rules (:data:`JIT`, :data:`JIT_PART`, :func:`check3`) are here too:
each compiled twin runs the same formula as a numpy function that stays its statement and its
test reference, element by element in the same order, without ``fastmath`` (no FMA
contraction), so its outputs are bit for bit the numpy statement's (the float32 power (*)
aside). What keeps the loops fast: the three components are unrolled by hand; branches are selects (``a if c else b``) and a
running maximum is ``m = a if a > m else m`` (NaN skipped as by ``if a > m``); invariants are
hoisted (one shared origin, one sub-pixel offset per row get their own loop instead of a
runtime step or a modulo); ``(n, 3)`` arrays are checked to have 3 columns before the loop
(:func:`check3`) so LLVM sees constant strides. Loops are serial unless a batch is large:
numba's parallel launch costs more than most passes (figures: benchmarks/README.md).
"""

from __future__ import annotations

import math

import numpy as np

from raylab.fastpow import pow_scalar
from raylab.jit import njit

__all__ = [
    "JIT",
    "JIT_PART",
    "UNIT_ROUNDING_EPS",
    "any_positive",
    "as_dtype",
    "check3",
    "cos_deg",
    "dot",
    "dot_limited",
    "float_dtype",
    "limit_direction",
    "limit_scalar",
    "max_abs",
    "maximum_scalar",
    "norm",
    "normalize",
    "normalize3",
    "normalize_scalar",
    "pow_clamped",
    "pow_clamped_scalar",
    "term",
    "term_scalar",
    "unit",
]


# --------------------------------------------------------------------------- row-wise helpers
def dot(a, b):
    """Row-wise dot product of (n, 3) arrays -> (n,)."""
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def norm(v):
    """Row-wise Euclidean length of an (n, 3) array -> (n,)."""
    return np.sqrt(dot(v, v))


def unit(v):
    """Row-wise unit vectors ``v / |v|``; zero rows stay zero (no NaN). For finite vectors whose
    squared length does not overflow (the geometry's); :func:`normalize` is the robust rule."""
    length = norm(v)
    safe = np.where(length > 0, length, 1.0)
    return v / safe[..., None]


def max_abs(v):
    """Row-wise ‖v‖∞ of an (n, 3) array -> (n,)."""
    a = np.abs(v)
    return np.maximum(np.maximum(a[..., 0], a[..., 1]), a[..., 2])


def any_positive(v):
    """Row-wise ``any(v > 0)`` of an (n, 3) array -> (n,) bool."""
    return (v[..., 0] > 0) | (v[..., 1] > 0) | (v[..., 2] > 0)


# --------------------------------------------------------------------------- compiled loops
#: numba options of raylab's loops called from Python: cached on disk, GIL released, no
#: ``fastmath`` (no FMA contraction or reassociation, so each element's arithmetic is the numpy
#: statement's, bit for bit) and numpy's error model (a division by zero gives inf or NaN as
#: numpy does, never an exception).
JIT = dict(cache=True, nogil=True, fastmath=False, error_model="numpy")

#: :data:`JIT` without ``cache``: the options of the parts of a cached kernel (the models'
#: scalar functions, the shading kernels' passes), only ever compiled inside a kernel whose cache
#: key covers them (see :mod:`raylab.shading.registry`).
JIT_PART = {key: value for key, value in JIT.items() if key != "cache"}


@njit(**JIT)
def check3(a):
    """Raise unless ``a`` has 3 columns: checked before a loop, it lets LLVM use the constant row
    stride of an (n, 3) array in the caller's loop (the loops are unrolled by hand)."""
    if a.shape[1] != 3:
        raise ValueError("expected (n, 3) arrays")


@njit(**JIT)
def maximum_scalar(x, lo):
    """``np.maximum(x, lo)`` of two scalars: NaN propagates (``max`` would drop it)."""
    return x if (x > lo or x != x) else lo


# --------------------------------------------------------------------------- dtype rule
def float_dtype(*xs) -> np.dtype:
    """The house dtype rule: float32 if every array input is float32, else float64.

    Python scalars, lists and tuples are weak (they adopt the arrays' dtype, so
    ``shininess=32.0`` keeps float32 float32); with no array input at all the result is
    float64. numpy scalars (``np.float32(1)``) count as arrays.

    Examples
    --------
    >>> float_dtype(np.zeros(3, np.float32), 2.0), float_dtype([1.0], 2)
    (dtype('float32'), dtype('float64'))
    """
    seen = False
    for x in xs:
        if isinstance(x, (np.ndarray, np.generic)):
            seen = True
            if x.dtype != np.float32:
                return np.dtype(np.float64)
    return np.dtype(np.float32) if seen else np.dtype(np.float64)


def as_dtype(x, dtype: np.dtype) -> np.ndarray:
    """``x`` as an array of ``dtype`` (no copy when it already is one)."""
    return np.asarray(x, dtype=dtype)


# --------------------------------------------------------------------------- infinite vectors
def limit_direction(v: np.ndarray) -> np.ndarray:
    """Replace each vector holding an infinite component by its limit direction.

    ``v`` with infinite components is read as ``lim_{t->inf}`` of a vector whose infinite
    components grow like ``t``: the unit vector of ``sign(v) * isinf(v)``, so ``(inf, 0, 0)``
    acts as ``(1, 0, 0)`` instead of giving ``inf * 0 = NaN`` in a dot product. Finite vectors
    (and vectors with a NaN) are returned unchanged. The whole-array test keeps the common
    all-finite case free of extra work.
    """
    inf = np.isinf(v)
    if not inf.any():
        return v
    rows = inf.any(axis=-1, keepdims=True) & ~np.isnan(v).any(axis=-1, keepdims=True)
    lim = np.where(inf, np.sign(v), 0).astype(v.dtype)
    lim = lim / np.sqrt(np.sum(lim * lim, axis=-1, keepdims=True, dtype=v.dtype)).clip(min=1)
    return np.where(rows, lim, v)


def dot_limited(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Dot product over the last axis, broadcasting; infinite vectors as limit directions.

    The components are added in order (``x + y + z``), as the compiled kernels add them.
    """
    a = limit_direction(a)
    b = limit_direction(b)
    with np.errstate(over="ignore", invalid="ignore"):
        return dot(a, b)


@njit(**JIT_PART)
def limit_scalar(x, y, z, zero, one):
    """:func:`limit_direction` of one vector ``(x, y, z)``."""
    if not (math.isinf(x) or math.isinf(y) or math.isinf(z)):
        return x, y, z
    if x != x or y != y or z != z:
        return x, y, z
    lx = (one if x > zero else -one) if math.isinf(x) else zero
    ly = (one if y > zero else -one) if math.isinf(y) else zero
    lz = (one if z > zero else -one) if math.isinf(z) else zero
    r = math.sqrt(lx * lx + ly * ly + lz * lz)
    if r < one:
        r = one
    return lx / r, ly / r, lz / r


# --------------------------------------------------------------------------- normalise
def normalize(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit vector and length of ``v`` (..., 3), without overflow, NaN only from NaN.

    Scales by the largest component before squaring (no overflow or underflow for any finite
    vector); a zero vector gives the zero vector and length 0; a vector with an infinite
    component gives its limit direction and length inf; a NaN component gives the zero vector
    and length NaN.

    Returns
    -------
    unit : (..., 3) ndarray, same dtype as ``v``
    length : (...) ndarray

    Examples
    --------
    >>> u, length = normalize(np.array([3e200, 4e200, 0.0]))
    >>> u.tolist(), float(length)
    ([0.6000000000000001, 0.8, 0.0], 5e+200)
    """
    m = max_abs(v)[..., None]  # per column (numpy's length-3 reductions are slow), NaN propagating
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        u = np.where(m > 0, v / np.where(m > 0, m, 1), 0).astype(v.dtype)
        u = np.where(np.isinf(m), np.where(np.isinf(v), np.sign(v), 0), u).astype(v.dtype)
        r = np.sqrt(dot(u, u))[..., None]  # in u's dtype, the components added in order
        unit = np.where(r > 0, u / np.where(r > 0, r, 1), 0).astype(v.dtype)
        length = np.where(np.isinf(m), np.inf, m * r)[..., 0].astype(v.dtype)
    return unit, length


@njit(**JIT_PART)
def normalize_scalar(x, y, z, zero, one):
    """:func:`normalize` of one vector: ``(unit x, unit y, unit z, length)``."""
    ax, ay, az = abs(x), abs(y), abs(z)
    if ax != ax or ay != ay or az != az:
        m = ax + ay + az  # NaN, as np.max gives
    else:
        m = ax
        if ay > m:
            m = ay
        if az > m:
            m = az
    if m > zero:
        ux, uy, uz = x / m, y / m, z / m
    else:
        ux, uy, uz = zero, zero, zero
    if math.isinf(m):
        ux = ((one if x > zero else -one) if math.isinf(x) else zero)
        uy = ((one if y > zero else -one) if math.isinf(y) else zero)
        uz = ((one if z > zero else -one) if math.isinf(z) else zero)
    r = math.sqrt(ux * ux + uy * uy + uz * uz)
    if r > zero:
        ux, uy, uz = ux / r, uy / r, uz / r
    else:
        ux, uy, uz = zero, zero, zero
    length = m * r
    if math.isinf(m):
        length = m
    return ux, uy, uz, length


def normalize3(v, dtype) -> np.ndarray:
    """:func:`normalize`'s unit vector of one 3-vector ``v`` (a sequence) in ``dtype`` (float32
    or float64), read-only, bit for bit, without numpy's per-call cost on 3-element arrays.

    It runs :func:`normalize_scalar`'s statement (the compiled twin of :func:`normalize`) in
    Python, on numpy scalars of ``dtype`` (each operation rounded to it; the square root, done in
    float64, is rounded to float32 by the division that uses it, which is exact: float64 has more
    than 2·24 + 2 bits). A light's constants are made with it (``GLLight``), once per light:
    through the array code a light cost 150-350 µs (benchmarks/README.md, "Scene build").
    """
    dtype = np.dtype(dtype)
    if dtype == np.float64:
        x, y, z = (float(c) for c in v)
        ux, uy, uz, _ = normalize_scalar.py_func(x, y, z, 0.0, 1.0)
    else:
        t = dtype.type
        with np.errstate(all="ignore"):  # as in normalize: float64 beyond float32 is inf, inf / inf is replaced
            x, y, z = (t(c) for c in np.asarray(v, dtype=dtype).tolist())
            ux, uy, uz, _ = normalize_scalar.py_func(x, y, z, t(0), t(1))
    unit = np.array((ux, uy, uz), dtype=dtype)
    unit.flags.writeable = False
    return unit


# --------------------------------------------------------------------------- clamped pow
#: A cosine of unit vectors can exceed 1 by this many machine epsilons of its dtype, from rounding
#: alone: each unit vector's length is within about 2 ε of 1, and the three products and two sums of
#: the dot product add about 3 ε.
UNIT_ROUNDING_EPS = 8


def pow_clamped(base: np.ndarray, exponent: np.ndarray) -> np.ndarray:
    """``base ** exponent`` for ``base >= 0`` with C's ``pow`` conventions, no warnings, and a base
    that rounding alone pushed past 1 taken as 1.

    ``0 ** 0 = 1`` (C99 / GLSL ``pow``), ``0 ** e = 0`` for ``e > 0``, ``0 ** e = inf`` for
    ``e < 0`` (an exponent outside the documented range), ``1 ** e = 1``, ``x ** 0 = 1`` for
    every ``x``, NaN included.

    The bases are cosines: a rounded dot product of unit vectors can exceed 1 by a few ulps
    (float32: 1 + 2^-23), which a large exponent amplifies past 1 (1.0000001^1e4 = 1.001), so a
    base in ``(1, 1 + UNIT_ROUNDING_EPS · ε]`` (ε of its dtype) is taken as 1. A larger base is
    no rounding: it comes from a vector that is not unit (a normal scaled without
    ``GL_NORMALIZE``), and is used as given, as the OpenGL 2.1 spec (§2.14.1) and Mesa use it
    (normal (0, 0, 2) facing GL_LIGHT0: the factor ``2^s``). NaN propagates.
    """
    limit = base.dtype.type(1 + UNIT_ROUNDING_EPS * np.finfo(base.dtype).eps)
    with np.errstate(divide="ignore", over="ignore", invalid="ignore", under="ignore"):
        rounded_unit = (base > 1) & (base <= limit)
        return np.power(np.where(rounded_unit, base.dtype.type(1), base), exponent)


@njit(inline="always", **JIT_PART)  # numba inlines it: LLVM's inliner refuses its size, and a call stays scalar
def pow_clamped_scalar(base, exponent, zero, one):
    """:func:`pow_clamped` of one base: ``1`` for a base in ``(1, 1 + 8 ε]``, else ``base ** exponent``
    by :func:`raylab.fastpow.pow_scalar` (float32: the vectorisable power, within 0.5 ulp + 1e-6
    ulp of the exact power, not numpy's bits; float64: libm's ``pow``), C's conventions
    (``x ** 0 = 1`` for every ``x``, NaN included; NaN propagates).

    No branch: the clamp is a select and the power plain arithmetic in float32, so a loop of
    them vectorises. ε is the machine epsilon of ``one``'s dtype, computed in it
    (``|3 (4/3 − 1) − 1|``, exact in binary IEEE formats; loop invariant).
    """
    three = one + one + one
    eight = three + three + one + one  # UNIT_ROUNDING_EPS, in one's dtype
    limit = one + eight * abs(((one + three) / three - one) * three - one)
    return pow_scalar(one if (base > one and base <= limit) else base, exponent, zero, one)


# --------------------------------------------------------------------------- 0·inf := 0
def term(k: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``k * x`` with ``0 * inf := 0``: a zero coefficient (or a zero power of d) kills the term.

    Every product of the lighting equation is a coefficient times a light quantity; the limit
    of a term whose coefficient is exactly 0 is 0 whatever the other factor, and GL programs
    rely on it (a material without specular reflects no specular light, even at ``att = inf``).
    """
    with np.errstate(invalid="ignore", over="ignore"):
        return np.where((k == 0) | (x == 0), k.dtype.type(0), k * x)


@njit(**JIT_PART)
def term_scalar(k, x, zero):
    """:func:`term` of two scalars."""
    return zero if (k == zero or x == zero) else k * x


# --------------------------------------------------------------------------- angles
def cos_deg(angle_deg: np.ndarray) -> np.ndarray:
    """``cos`` of an angle in degrees, exact at 0°, 90° and 180° (1, 0, -1).

    Computed as ``sin(radians(90 - angle))``: ``np.cos(np.pi / 2)`` is ``6.1e-17``, which would
    put the boundary of a 90° cone on the wrong side.
    """
    return np.sin(np.deg2rad(90.0 - angle_deg))
