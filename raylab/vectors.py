"""Row-wise helpers for (n, 3) arrays, written per column: numpy's reductions over a length-3
last axis are several times slower than three element-wise operations on the columns.

The compiled loops' house rules (``JIT``, ``check3``, ``maximum``) live here too: one statement
of what every compiled twin of a row-wise numpy statement assumes."""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["JIT", "any_positive", "check3", "dot", "max_abs", "maximum", "norm", "unit"]


def dot(a, b):
    """Row-wise dot product of (n, 3) arrays -> (n,)."""
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def norm(v):
    """Row-wise Euclidean length of an (n, 3) array -> (n,)."""
    return np.sqrt(dot(v, v))


def unit(v):
    """Row-wise unit vectors; zero rows stay zero (no NaN)."""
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


# ---------------------------------------------------------------------------------------
# The same rules inside compiled loops (numba), shared by every module that has such loops
# ---------------------------------------------------------------------------------------
# Each compiled twin runs the same formula as a numpy function that stays its statement and its
# test reference, element by element in the same order, without ``fastmath`` (no FMA
# contraction), so its outputs are bit for bit the numpy statement's. What keeps the loops fast:
# the three components are unrolled by hand; branches are selects (``a if c else b``) and a
# running maximum is ``m = a if a > m else m`` (NaN skipped as by ``if a > m``); invariants are
# hoisted (one shared origin, one sub-pixel offset per row get their own loop instead of a
# runtime step or a modulo); ``(n, 3)`` arrays are checked to have 3 columns before the loop
# (``check3``) so LLVM sees constant strides. Loops are serial unless a batch is large: numba's
# parallel launch costs more than most passes (figures: benchmarks/README.md).
#: numba options of raylab's loops: cached on disk, GIL released, no ``fastmath`` (no FMA
#: contraction, so each element's arithmetic is the numpy statement's, bit for bit) and numpy's
#: error model (a division by zero gives inf or NaN as numpy does, never an exception).
JIT = dict(cache=True, nogil=True, fastmath=False, error_model="numpy")


@numba.njit(**JIT)
def check3(a):
    """Raise unless ``a`` has 3 columns: checked before a loop, it lets LLVM use the constant row
    stride of an (n, 3) array in the caller's loop (the loops are unrolled by hand)."""
    if a.shape[1] != 3:
        raise ValueError("expected (n, 3) arrays")


@numba.njit(**JIT)
def maximum(x, lo):
    """``np.maximum(x, lo)`` of two scalars: NaN propagates (``max`` would drop it)."""
    return x if (x > lo or x != x) else lo
