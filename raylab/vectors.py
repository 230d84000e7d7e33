"""Row-wise helpers for (n, 3) arrays, written per column: numpy's reductions over a length-3
last axis are several times slower than three element-wise operations on the columns."""

from __future__ import annotations

import numpy as np

__all__ = ["any_positive", "dot", "max_abs", "norm", "unit"]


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
