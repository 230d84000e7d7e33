"""The rays handed to Embree, and the one rule that makes any ray safe to cast.

Embree must never see a NaN, and a degenerate ray must report a miss rather than a hit at some
arbitrary point. The rule (:func:`ray_or_null`): a ray whose direction is zero or not finite,
whose origin is not finite, or whose ``tfar <= 0`` or NaN, is replaced by the *null ray*:
``tfar = 0`` from a point outside the scene's bounds, so it reaches nothing. Both packings call
it: :func:`pack_rays` (the float32 copy the embreex backend and the recorded batches take) and
the packet kernels, which apply it to each lane as they pack it (``raylab.trace.packets``).

Both take the rays in world coordinates and hand Embree the traced frame's
(``raylab.trace.rebase``): each origin has the tracer's ``shift`` subtracted in float64 before it
is rounded to float32 (``float32(o − shift)``; directions and ``tfar`` do not change). A shift of
0 gives the very bits of a plain rounding.
"""

from __future__ import annotations

import math

import numpy as np

from raylab.jit import njit
from raylab.numerics import JIT, check3

__all__ = ["float32_rays", "pack_rays", "ray_or_null", "tracer_rays"]


def tracer_rays(origins, directions, tfar):
    """The rays as the packet kernels read them, without a pass over them: directions
    (n, 3) and origins (n, 3) or one shared (1, 3) row, float32 or float64 as given
    (C-contiguous), tfar (n,) float32 or float64 or None. The packets round them to float32
    and make degenerate rays null rays while packing, as :func:`float32_rays` does in its pass."""
    directions = np.asarray(directions).reshape(-1, 3)
    if directions.dtype not in (np.float32, np.float64):
        directions = directions.astype(np.float64)
    n = directions.shape[0]
    origins = np.asarray(origins)
    if origins.dtype not in (np.float32, np.float64):
        origins = origins.astype(np.float64)
    origins = origins.reshape(1, 3) if (origins.ndim == 1 or origins.shape[0] == 1) else origins.reshape(-1, 3)
    if origins.shape[0] not in (1, n):
        raise ValueError(f"{origins.shape[0]} origins for {n} directions")
    if tfar is not None:
        tfar = np.asarray(tfar)
        if tfar.dtype not in (np.float32, np.float64) or tfar.shape != (n,):
            tfar = np.broadcast_to(np.asarray(tfar, dtype=np.float64), (n,))
        tfar = np.ascontiguousarray(tfar)
    return np.ascontiguousarray(origins), np.ascontiguousarray(directions), tfar


def float32_rays(origins, directions, tfar, null_origin, shift):
    """float32 C-contiguous rays ``(origins (n, 3), directions (n, 3), tfar (n,))`` in the traced
    frame (origins ``float32(o − shift)``, ``shift`` (3,) float64), each degenerate ray made the
    null ray from ``null_origin`` (:func:`ray_or_null`), in one compiled pass (:func:`pack_rays`)
    over :func:`tracer_rays`' arrays."""
    origins, directions, tfar = tracer_rays(origins, directions, tfar)
    n = directions.shape[0]
    o32 = np.empty((n, 3), np.float32)
    d32 = np.empty((n, 3), np.float32)
    t32 = np.empty(n, np.float32)
    pack_rays(origins, 0 if origins.shape[0] == 1 else 1, directions,
              np.zeros(1) if tfar is None else tfar, tfar is not None, null_origin, shift, o32, d32, t32)
    return o32, d32, t32


@njit(**JIT)
def _finite3(x, y, z):
    return math.isfinite(x) & math.isfinite(y) & math.isfinite(z)


@njit(inline="always", **JIT)
def ray_or_null(ox, oy, oz, dx, dy, dz, tf, null_origin):
    """The float32 ray ``(ox, oy, oz, dx, dy, dz, tf)``, or the null ray where it is degenerate
    (non-finite or zero direction, non-finite origin, ``tf <= 0`` or NaN): from ``null_origin``
    (outside the scene), direction +z, ``tfar = 0``, so it reaches nothing. The one statement of
    the rule: ``pack_rays`` and the packet kernels (``raylab.trace.packets``) both call it."""
    ok = _finite3(ox, oy, oz) & _finite3(dx, dy, dz) & ((dx != 0) | (dy != 0) | (dz != 0)) & (tf > 0)
    zero = np.float32(0)
    if ok:
        return ox, oy, oz, dx, dy, dz, tf
    return null_origin[0], null_origin[1], null_origin[2], zero, zero, np.float32(1), zero


@njit(inline="always", **JIT)
def _pack_ray(ox, oy, oz, dx, dy, dz, tf, null_origin, i, o32, d32, t32):
    """Store float32 ray ``i``, or the null ray where it is degenerate (``ray_or_null``)."""
    o32[i, 0], o32[i, 1], o32[i, 2], d32[i, 0], d32[i, 1], d32[i, 2], t32[i] = ray_or_null(
        ox, oy, oz, dx, dy, dz, tf, null_origin)


@njit(**JIT)
def pack_rays(origins, origin_step, directions, tfar, tfar_given, null_origin, shift, o32, d32, t32):
    """float32 rays for Embree, origins in the traced frame (``float32(o − shift)``); a degenerate
    ray (non-finite or zero direction, non-finite origin, tfar <= 0 or NaN) becomes a null ray
    from ``null_origin`` (outside the scene, traced frame), direction +z, tfar 0: it reaches
    nothing. The origin, direction and tfar are rounded to float32 first, then tested.
    ``origin_step`` is 0 when every ray shares ``origins[0]``."""
    check3(origins)
    check3(directions)
    check3(o32)
    check3(d32)
    n = directions.shape[0]
    inf = np.float32(np.inf)
    if n == 0:
        return
    if origin_step == 0:  # one origin: its rounding is invariant
        sx = np.float32(origins[0, 0] - shift[0])
        sy = np.float32(origins[0, 1] - shift[1])
        sz = np.float32(origins[0, 2] - shift[2])
        for i in range(n):
            _pack_ray(sx, sy, sz, np.float32(directions[i, 0]), np.float32(directions[i, 1]),
                      np.float32(directions[i, 2]), np.float32(tfar[i]) if tfar_given else inf, null_origin, i,
                      o32, d32, t32)
    else:
        for i in range(n):
            _pack_ray(np.float32(origins[i, 0] - shift[0]), np.float32(origins[i, 1] - shift[1]),
                      np.float32(origins[i, 2] - shift[2]),
                      np.float32(directions[i, 0]), np.float32(directions[i, 1]), np.float32(directions[i, 2]),
                      np.float32(tfar[i]) if tfar_given else inf, null_origin, i, o32, d32, t32)
