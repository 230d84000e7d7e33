"""The traced frame: world coordinates shifted so that Embree's float32 keeps the scene's precision.

Embree takes float32 vertices and ray origins, whose spacing grows with their magnitude: at
``|x| = 1e5`` it is ``2⁻⁷ = 0.0078``, and the hit error bound (``raylab.trace.hits``) grows with
it (0.095 there), so a scene of unit size 1e5 from the origin lost in float32 what the same scene
at the origin keeps (a grazing light's shadow moved by the bound over ``tan`` of its elevation,
a sphere's contact point shadowed from inside the sphere). Production renderers trace in a
translated frame for this reason (pbrt-v4 renders in its "camera-world" space, world
coordinates translated to the camera, §5.1.1); here it is centred on the scene's bounds: every
vertex and every ray origin has a per-scene ``shift`` subtracted, in float64, before it is
rounded to float32: ``x_traced = float32(x − shift)``. Hit distances ``t``
and normals do not depend on it (a translation), so only what reaches Embree and the error bounds
of positions (``γ (‖p − shift‖∞ + extent)``, plus :func:`shift_error` for the float64 world
coordinates) see the traced frame; the refinement, the offsets and the shading stay in world
coordinates.

The shift (:func:`traced_shift`) is 0 when the scene's bounds' centre ``c`` lies within its
width ``w`` of the origin (``‖c‖∞ <= w``: rebasing would gain at most a factor 3, and scenes
around the origin keep their bits), else ``c`` rounded to a multiple of ``q``, the power of two
at least ``w``. Then every traced coordinate is at most ``w/2 + q/2 <= q`` (and ``< 1.5 w``)
from 0, and ``x − shift`` is exact in float64 for every coordinate with ``|x| >= 2q`` (both are
multiples of ``ulp(x)``, at most ``q`` unless the scene is narrower than float64's spacing there,
and ``|x − shift| <= q <= |x|/2``), elsewhere within ``2⁻⁵³ |x − shift|``, 2⁻²⁹ of the float32
rounding that follows: a scene moved by a multiple of ``q`` is traced with the float32 numbers of
the scene where it was (but where the float64 sum ``x + move`` itself rounded).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["WORLD_GAMMA", "shift_error", "traced_shift"]

#: Relative error bound of float64 world coordinates (128 ulps, as ``raylab.trace.spheres``):
#: the refinement, the offsets and ``x − shift`` round there, at the scale of ``‖shift‖∞``.
WORLD_GAMMA = 2.0**-46


def traced_shift(low, high) -> np.ndarray:
    """The traced frame's origin, in world coordinates, of a scene with bounds ``[low, high]``
    ((3,) each): 0 where ``‖c‖∞ <= w`` (``c = (low + high)/2``, ``w = ‖high −
    low‖∞``), else ``q · round(c / q)`` with ``q = 2^⌈log₂ w⌉``, (3,) float64 (the module
    docstring has the why)."""
    low = np.asarray(low, dtype=np.float64)
    high = np.asarray(high, dtype=np.float64)
    centre = 0.5 * low + 0.5 * high  # (no overflow at the largest coordinates)
    width = float(np.max(high - low))
    if not (width > 0.0 and math.isfinite(width)) or float(np.max(np.abs(centre))) <= width:
        return np.zeros(3)
    q = 2.0 ** math.ceil(math.log2(width))
    return np.round(centre / q) * q


def shift_error(shift) -> float:
    """``WORLD_GAMMA · ‖shift‖∞``: what a position's error bound adds for the float64 rounding of
    world coordinates, which the traced frame's float32 term (``γ ‖p − shift‖∞``) no longer
    covers once ``‖shift‖∞`` is large beside the scene (2⁻⁴⁶ · 1e9 = 1.4e-5, above the float32
    term of a scene 1e-3 wide). 0 without a shift, where ``γ ‖p‖∞`` covers it."""
    return WORLD_GAMMA * float(np.max(np.abs(shift)))
