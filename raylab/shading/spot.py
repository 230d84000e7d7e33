"""The spot models (OpenGL's and the course's), numpy statements and scalar twins.

A spot factor depends on the point through ``cos γ = wl·axis`` only: each model is stated on
that cosine (``factor(cos_gamma, exponent, cos_cutoff, not_a_spot)`` in numpy, and a scalar
compiled function of the same arguments), and its public function (:func:`spot_opengl`,
:func:`spot_cone`) adds the geometry (:func:`spot_constants`). :data:`SPOT` is their registry;
code 0, ``"opengl"``, is the kernels' default. ``raylab.analysis.goniometric_intensity`` draws
the course's diagram with :func:`cone_factor`.
"""

from __future__ import annotations

import numpy as np

from raylab.fastpow import vectorised
from raylab.jit import njit
from raylab.numerics import as_dtype, cos_deg, dot_limited, float_dtype, maximum_scalar, normalize
from raylab.numerics import pow_clamped, pow_clamped_scalar
from raylab.shading.registry import SCALAR_JIT, Family, Parameter, SpotModel

__all__ = ["SPOT", "cone_factor", "opengl_factor", "spot_cone", "spot_constants", "spot_opengl"]


def spot_constants(spot_direction, cutoff_deg, dtype) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """What a spot factor needs beside the point, in ``dtype``: the unit axis (normalised as GL
    does), ``cos(cutoff)`` (the cutoff clipped to [0, 180], exact at 0, 90 and 180 degrees) and
    ``not_a_spot`` (the cutoff is 180: GL's "not a spot"). A light computes them once
    (``GLLight.constants``); the functions below on every call, from their arguments."""
    axis, _ = normalize(as_dtype(spot_direction, dtype))
    cutoff = np.clip(as_dtype(cutoff_deg, dtype), 0, 180)
    return axis, cos_deg(cutoff).astype(dtype), cutoff == 180


def _spot_cosine(wl, spot_direction, exponent, cutoff_deg):
    dtype = float_dtype(wl, spot_direction, exponent, cutoff_deg)
    axis, cos_cutoff, not_a_spot = spot_constants(spot_direction, cutoff_deg, dtype)
    return dot_limited(as_dtype(wl, dtype), axis), as_dtype(exponent, dtype), cos_cutoff, not_a_spot


def opengl_factor(cos_gamma, exponent, cos_cutoff, not_a_spot):
    """OpenGL's spot factor on the cosine ``cos γ = v·d`` (arrays of one dtype); see :func:`spot_opengl`."""
    t = cos_gamma.dtype.type
    value = pow_clamped(np.maximum(cos_gamma, t(0)), exponent)
    return np.where(not_a_spot, t(1), np.where(cos_gamma >= cos_cutoff, value, t(0)))


@njit(**SCALAR_JIT)
def opengl_scalar(cos_gamma, exponent, cos_cutoff, not_a_spot, zero, one):
    """:func:`opengl_factor` at one point. The power is computed at every point and selected where
    it is plain arithmetic (float32, :func:`raylab.fastpow.vectorised`: no branch), only inside
    the cone where it is libm's (float64)."""
    inside = cos_gamma >= cos_cutoff
    value = zero
    if vectorised(one) or inside:
        value = pow_clamped_scalar(maximum_scalar(cos_gamma, zero), exponent, zero, one)
    return one if not_a_spot else (value if inside else zero)


def cone_factor(cos_gamma, exponent, cos_cutoff, not_a_spot=False):
    """The course's spot factor on the cosine ``cos γ`` (arrays of one dtype); see :func:`spot_cone`
    (a 180° cone is still a cone: ``not_a_spot`` is not read)."""
    t = cos_gamma.dtype.type
    value = pow_clamped(np.maximum(cos_gamma, t(0)), exponent)
    return np.where(cos_gamma > cos_cutoff, value, t(0))


@njit(**SCALAR_JIT)
def cone_scalar(cos_gamma, exponent, cos_cutoff, not_a_spot, zero, one):
    """:func:`cone_factor` at one point (a 180° cone is still a cone; the power as in :func:`opengl_scalar`)."""
    inside = cos_gamma > cos_cutoff
    value = zero
    if vectorised(one) or inside:
        value = pow_clamped_scalar(maximum_scalar(cos_gamma, zero), exponent, zero, one)
    return value if inside else zero


def spot_opengl(wl, spot_direction, exponent=0.0, cutoff_deg=180.0):
    """OpenGL's spot effect: 1 if cutoff = 180°, 0 outside the cone, ``max(v·d, 0)^exponent`` inside.

    Parameters
    ----------
    wl : (..., 3) float array_like
        Unit direction from the light to the point (GL's ``P_pli V``).
    spot_direction : (3,) or (..., 3) float array_like
        ``GL_SPOT_DIRECTION`` (default ``(0, 0, -1)``); normalised here, as OpenGL does.
    exponent : float or (...) array_like
        ``GL_SPOT_EXPONENT``, 0..128 (default 0).
    cutoff_deg : float or (...) array_like
        ``GL_SPOT_CUTOFF`` in degrees, 0..90 or 180 (default 180 = not a spot);
        clipped to [0, 180].

    Returns
    -------
    (...) ndarray
        The factor in [0, 1]: exactly 1 where ``cutoff_deg == 180``, exactly 0 outside
        the cone, ``max(v·d, 0)^exponent`` inside (``0^0 := 1``).

    Notes
    -----
    OpenGL 2.1 spec §2.14.1::

        spot_i = (P_pli V ⊙ ŝ_dli)^{s_rli}   if c_rli != 180 and the point is inside
               = 0                            if c_rli != 180 and it is outside
               = 1                            if c_rli = 180

    A point is inside iff ``v·d >= cos(cutoff)``. The course's slide writes the test as
    ``max(v·d, 0) < cos(GL_SPOT_CUTOFF)``, which is inverted (a typo); this follows the
    spec. The test uses the raw ``v·d`` (as Mesa does) rather than the clamped
    ``max(v·d, 0)``: the two differ only at cutoff 90° behind the spot with exponent 0,
    where the clamped test would give ``0^0 = 1`` behind the light. ``cos(cutoff)`` is
    exact at 0°, 90° and 180°: with cutoff 0° only points exactly on the axis are lit;
    with 90° the half-space in front of the spot, its boundary plane included.

    References
    ----------
    OpenGL 2.1 specification §2.14.1; the course, "Éclairage selon OpenGL".

    Examples
    --------
    >>> float(spot_opengl([0, 0, -1], [0, 0, -1], 2.0, 30.0))
    1.0
    >>> float(spot_opengl([1, 0, 0], [0, 0, -1], 2.0, 30.0))
    0.0
    """
    return opengl_factor(*_spot_cosine(wl, spot_direction, exponent, cutoff_deg))


def spot_cone(wl, spot_direction, exponent=0.0, cutoff_deg=180.0):
    """The course's spot: ``cos^c γ`` if ``γ < δ``, else 0.

    Parameters
    ----------
    wl : (..., 3) float array_like
        Unit direction from the light to the point.
    spot_direction : (3,) or (..., 3) float array_like
        Main direction of the spot ``L_N``; normalised here.
    exponent : float or (...) array_like
        Concentration exponent ``c`` >= 0.
    cutoff_deg : float or (...) array_like
        Cone half-angle ``δ`` in degrees, clipped to [0, 180].

    Returns
    -------
    (...) ndarray
        The factor in [0, 1]: ``max(cos γ, 0)^c`` where ``γ < δ`` (strict), exactly 0
        elsewhere.

    Notes
    -----
    The course, "Types de sources lumineuses : projecteur": ``I_s = I_p cos^c γ`` if
    ``γ < δ``, 0 otherwise, with ``cos γ = v·d`` computed as a dot product. ``γ < δ``
    is tested as ``cos γ > cos δ`` (strict, so the cone's boundary is dark, unlike
    OpenGL's). The cosine is clamped at 0 so that a cone wider than 90° stays in
    [0, 1] (``cos^c`` of a negative cosine is undefined for non-integer ``c``). Unlike
    :func:`spot_opengl` there is no "180 = not a spot" case: ``δ = 0`` lights nothing,
    ``δ = 180°`` lights everything but the exact backward direction.

    References
    ----------
    Warn (1983), Lighting controls for synthetic images, SIGGRAPH (the cos^c spot);
    the course, "Types de sources lumineuses : projecteur (spot)".

    Examples
    --------
    >>> round(float(spot_cone([0, 0.6, -0.8], [0, 0, -1], 2.0, 45.0)), 12)
    0.64
    """
    return cone_factor(*_spot_cosine(wl, spot_direction, exponent, cutoff_deg))


#: The spot models, in code order.
SPOT = Family("spot", (
    SpotModel("opengl", spot_opengl, "GL `max(v·d, 0)^e` inside the cutoff, 1 if 180°", "spot, OpenGL",
              scalar=opengl_scalar, factor=opengl_factor),
    SpotModel("cone", spot_cone, "course `cos^c γ` if `γ < δ`", "spot, the course's",
              scalar=cone_scalar, factor=cone_factor),
), parameters=(
    Parameter("spot_exponent", 0.0, 128.0, gl="GL_SPOT_EXPONENT"),
    Parameter("spot_cutoff_deg", 0.0, 90.0, also=(180.0,), gl="GL_SPOT_CUTOFF"),  # 180: not a spot
))
