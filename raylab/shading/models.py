"""The course's illumination models as pure numpy functions.

One function per model, named after the model (``lambert``, ``specular_phong``,
``specular_blinn_phong``, ``attenuation_opengl``, ``spot_cone``, ...), and a
dispatcher with a method table on top of each family (``specular`` /
``SPECULAR_METHODS``, ``attenuation`` / ``ATTENUATION_METHODS``, ``spot`` /
``SPOT_METHODS``).

Conventions (pbrt's names):

- ``ns`` is the unit shading normal, ``wi`` the unit direction from the surface
  point **to** the light, ``wo`` the unit direction from the point to the viewer;
  spot functions take ``wl``, the unit direction **from** the light to the point.
  Vectors are on the last axis, ``(..., 3)``, any leading axes, broadcast together.
- Factors are returned per point, shape ``(...)``.
- dtype: if every array input (``ndarray`` or numpy scalar) is float32 the result is
  float32; otherwise it is float64. Python numbers, lists and tuples are "weak":
  they adopt the dtype of the arrays (so ``shininess=32.0`` keeps float32 float32).
- Non-finite inputs: no exception and no warning escapes. A NaN in an input may
  give NaN (or may be masked by a clamp); a result is never NaN where no input was
  NaN. A vector with infinite components is read as its limit direction (the unit
  vector of ``sign(v)`` over the infinite components), so ``(inf, 0, 0)`` acts as
  ``(1, 0, 0)`` instead of giving ``inf * 0 = NaN`` in a dot product. Finite vectors
  are used as given (never silently renormalised) unless a function says it
  normalises.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from raylab.vectors import dot, max_abs

__all__ = [
    "ATTENUATION_METHODS",
    "SPECULAR_METHODS",
    "SPOT_METHODS",
    "ambient",
    "attenuation",
    "attenuation_clamped_polynomial",
    "attenuation_inverse_square",
    "attenuation_none",
    "attenuation_opengl",
    "lambert",
    "reflect",
    "specular",
    "specular_blinn_phong",
    "specular_phong",
    "spot",
    "spot_cone",
    "spot_opengl",
]


# --------------------------------------------------------------------------- helpers
def _float_dtype(*xs) -> np.dtype:
    """The house dtype rule: float32 if every array input is float32, else float64.

    Python scalars, lists and tuples are weak (they adopt the arrays' dtype); with no
    array input at all the result is float64.
    """
    seen = False
    for x in xs:
        if isinstance(x, (np.ndarray, np.generic)):
            seen = True
            if x.dtype != np.float32:
                return np.dtype(np.float64)
    return np.dtype(np.float32) if seen else np.dtype(np.float64)


def _as(x, dtype: np.dtype) -> np.ndarray:
    return np.asarray(x, dtype=dtype)


def _limit_direction(v: np.ndarray) -> np.ndarray:
    """Replace each vector holding an infinite component by its limit direction.

    ``v`` with infinite components is read as ``lim_{t->inf}`` of a vector whose
    infinite components grow like ``t``: the unit vector of ``sign(v) * isinf(v)``.
    Finite vectors (and vectors with a NaN) are returned unchanged. The whole-array
    test keeps the common all-finite case free of extra work.
    """
    inf = np.isinf(v)
    if not inf.any():
        return v
    rows = inf.any(axis=-1, keepdims=True) & ~np.isnan(v).any(axis=-1, keepdims=True)
    lim = np.where(inf, np.sign(v), 0).astype(v.dtype)
    lim = lim / np.sqrt(np.sum(lim * lim, axis=-1, keepdims=True, dtype=v.dtype)).clip(min=1)
    return np.where(rows, lim, v)


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Dot product over the last axis, broadcasting; infinite vectors as limit directions."""
    a = _limit_direction(a)
    b = _limit_direction(b)
    with np.errstate(over="ignore", invalid="ignore"):
        return dot(a, b)


def _normalize(v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit vector and length of ``v`` (..., 3), without overflow, NaN only from NaN.

    Scales by the largest component before squaring (no overflow or underflow for any
    finite vector); a zero vector gives the zero vector and length 0; a vector with an
    infinite component gives its limit direction and length inf.

    Returns
    -------
    unit : (..., 3) ndarray, same dtype as ``v``
    length : (...) ndarray
    """
    m = max_abs(v)[..., None]  # per column (numpy's length-3 reductions are slow), NaN propagating
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        u = np.where(m > 0, v / np.where(m > 0, m, 1), 0).astype(v.dtype)
        u = np.where(np.isinf(m), np.where(np.isinf(v), np.sign(v), 0), u).astype(v.dtype)
        r = np.sqrt(dot(u, u))[..., None]  # in u's dtype, the components added in order
        unit = np.where(r > 0, u / np.where(r > 0, r, 1), 0).astype(v.dtype)
        length = np.where(np.isinf(m), np.inf, m * r)[..., 0].astype(v.dtype)
    return unit, length


def _pow_clamped(base: np.ndarray, exponent: np.ndarray) -> np.ndarray:
    """``base ** exponent`` for ``base >= 0`` with C's ``pow`` conventions, no warnings.

    ``0 ** 0 = 1`` (C99 / GLSL ``pow``), ``0 ** e = 0`` for ``e > 0``, ``0 ** e = inf``
    for ``e < 0`` (an exponent outside the documented range), ``1 ** e = 1``.

    The bases are cosines: a rounded dot product of unit vectors can exceed 1 by a few ulps
    (float32: 1 + 2^-23), which a large exponent amplifies past 1 (1.0000001^1e4 = 1.001), so
    the base is clamped to <= 1 first and the factor stays in [0, 1].
    """
    with np.errstate(divide="ignore", over="ignore", invalid="ignore", under="ignore"):
        return np.power(np.minimum(base, base.dtype.type(1)), exponent)


def _cos_deg(angle_deg: np.ndarray) -> np.ndarray:
    """``cos`` of an angle in degrees, exact at 0°, 90° and 180° (1, 0, -1).

    Computed as ``sin(radians(90 - angle))``: ``np.cos(np.pi / 2)`` is ``6.1e-17``,
    which would put the boundary of a 90° cone on the wrong side.
    """
    return np.sin(np.deg2rad(90.0 - angle_deg))


# --------------------------------------------------------------------------- diffuse
def lambert(ns, wi):
    """Lambert's cosine factor ``max(ns·wi, 0)``.

    Parameters
    ----------
    ns : (..., 3) float array_like
        Unit shading normal.
    wi : (..., 3) float array_like
        Unit direction from the surface point to the light.

    Returns
    -------
    (...) ndarray
        The diffuse factor, in [0, 1] for unit inputs; dtype by the house rule.

    Notes
    -----
    ``I_d = k_d I_p max(N·L, 0)``: multiply by the material's diffuse coefficient
    and the light's intensity per RGB channel. The clamp is OpenGL's ``⊙`` operator
    (OpenGL 2.1 spec §2.14.1): a light behind the surface contributes nothing.
    Inputs are used as given (not renormalised).

    References
    ----------
    Lambert (1760), *Photometria*; the course, "Réflexion diffuse";
    OpenGL 2.1 specification §2.14.1.

    Examples
    --------
    >>> float(lambert([0, 0, 1], [0, 0.8660254037844386, 0.5]))
    0.5
    """
    dtype = _float_dtype(ns, wi)
    return np.maximum(_dot(_as(ns, dtype), _as(wi, dtype)), dtype.type(0))


def reflect(w, n):
    """Mirror of ``w`` about ``n``: ``2 (n·w) n - w``.

    Parameters
    ----------
    w : (..., 3) float array_like
        Direction leaving the surface (e.g. ``wi``, towards the light).
    n : (..., 3) float array_like
        Unit normal.

    Returns
    -------
    (..., 3) ndarray
        The reflected direction, also leaving the surface; unit if ``w`` and ``n`` are.

    Notes
    -----
    This is Phong's ``R``: with ``w = L`` it gives the ideal reflection direction of the
    light. Both ``w`` and the result point away from the surface (pbrt's convention,
    not GLSL's ``reflect(I, N) = I - 2 (N·I) N`` whose ``I`` points towards the surface).

    References
    ----------
    Phong (1975), Illumination for computer generated pictures, CACM 18(6).

    Examples
    --------
    >>> reflect([1.0, 0.0, 1.0], [0.0, 0.0, 1.0]).tolist()
    [-1.0, 0.0, 1.0]
    """
    dtype = _float_dtype(w, n)
    w = _limit_direction(_as(w, dtype))
    n = _limit_direction(_as(n, dtype))
    with np.errstate(over="ignore", invalid="ignore"):
        return (2 * _dot(n, w))[..., None] * n - w


# --------------------------------------------------------------------------- specular
def specular_phong(ns, wi, wo, shininess):
    """Phong specular factor ``max(R·wo, 0)^shininess``, ``R = reflect(wi, ns)``.

    Parameters
    ----------
    ns : (..., 3) float array_like
        Unit shading normal.
    wi : (..., 3) float array_like
        Unit direction to the light.
    wo : (..., 3) float array_like
        Unit direction to the viewer.
    shininess : float or (...) array_like
        Exponent ``n``, >= 0 (OpenGL's ``GL_SHININESS`` range is 0..128).

    Returns
    -------
    (...) ndarray
        The specular factor in [0, 1]; exactly 0 wherever ``ns·wi <= 0``.

    Notes
    -----
    ``I_s = k_s I_p max(R·V, 0)^n`` (the course, "Réflexion spéculaire - Phong").
    The factor is zero wherever ``ns·wi <= 0`` whatever ``n`` (OpenGL's ``f_i``,
    spec §2.14.1), so ``0^0`` never lights a back face. Where ``ns·wi > 0``,
    ``0^0 := 1`` (C / GLSL ``pow(0, 0) = 1``): with ``shininess = 0`` a lit face gets
    the full specular colour, as OpenGL gives it.

    Since ``R·wo = 2 (n·wi)(n·wo) - wi·wo``, the factor is symmetric in ``wi`` and
    ``wo`` when both lie in the hemisphere of ``ns``.

    References
    ----------
    Phong (1975), Illumination for computer generated pictures, CACM 18(6).

    Examples
    --------
    >>> float(specular_phong([0, 0, 1], [0, 0, 1], [0, 0, 1], 32.0))
    1.0
    """
    dtype = _float_dtype(ns, wi, wo, shininess)
    ns, wi, wo = (_limit_direction(_as(v, dtype)) for v in (ns, wi, wo))
    shininess = _as(shininess, dtype)
    cos_theta_i = _dot(ns, wi)
    cos_r = np.maximum(_dot(reflect(wi, ns), wo), dtype.type(0))
    return np.where(cos_theta_i > 0, _pow_clamped(cos_r, shininess), dtype.type(0))


def specular_blinn_phong(ns, wi, wo, shininess):
    """Blinn-Phong specular factor ``max(ns·h, 0)^shininess``, ``h = normalize(wi + wo)``.

    Parameters
    ----------
    ns : (..., 3) float array_like
        Unit shading normal.
    wi : (..., 3) float array_like
        Unit direction to the light.
    wo : (..., 3) float array_like
        Unit direction to the viewer.
    shininess : float or (...) array_like
        Exponent, >= 0 (OpenGL: 0..128).

    Returns
    -------
    (...) ndarray
        The specular factor in [0, 1]. Exactly 0 where ``ns·wi <= 0`` and where
        ``wi + wo = 0`` (``h`` undefined).

    Notes
    -----
    This is OpenGL's specular term ``f_i (n ⊙ ĥ_i)^{s_rm}`` (OpenGL 2.1 spec
    §2.14.1, ``ĥ_i`` the normalised ``VP_pli + VP_e``): to match OpenGL with
    ``GL_LIGHT_MODEL_LOCAL_VIEWER`` false, pass ``wo = (0, 0, 1)`` in eye space.
    Zero wherever ``ns·wi <= 0`` whatever the exponent (GL's ``f_i``); ``0^0 := 1``
    where ``ns·wi > 0`` (GLSL ``pow``). ``h`` is normalised here, so the result does
    not change when ``wi`` and ``wo`` are scaled by the same positive factor.
    Symmetric in ``wi`` and ``wo`` when both lie in the hemisphere of ``ns``.

    References
    ----------
    Blinn (1977), Models of light reflection for computer synthesized pictures,
    SIGGRAPH; the course, "Réflexion spéculaire - Blinn".

    Examples
    --------
    >>> round(float(specular_blinn_phong([0, 0, 1], [0, 0.6, 0.8], [0, 0, 1], 2.0)), 12)
    0.9
    """
    dtype = _float_dtype(ns, wi, wo, shininess)
    ns, wi, wo = (_limit_direction(_as(v, dtype)) for v in (ns, wi, wo))
    shininess = _as(shininess, dtype)
    cos_theta_i = _dot(ns, wi)
    with np.errstate(over="ignore", invalid="ignore"):
        h, length = _normalize(wi + wo)
    cos_h = np.maximum(_dot(ns, h), dtype.type(0))
    lit = (cos_theta_i > 0) & (length > 0)
    return np.where(lit, _pow_clamped(cos_h, shininess), dtype.type(0))


#: Specular models by name, for :func:`specular` and scene configs.
SPECULAR_METHODS: dict[str, Callable] = {
    "phong": specular_phong,
    "blinn-phong": specular_blinn_phong,
}


def specular(ns, wi, wo, shininess, method="blinn-phong"):
    """Specular factor by the model named ``method`` (see ``SPECULAR_METHODS``).

    Parameters
    ----------
    ns, wi, wo : (..., 3) float array_like
        Unit shading normal, direction to the light, direction to the viewer.
    shininess : float or (...) array_like
        Exponent, >= 0 (OpenGL: 0..128).
    method : {"blinn-phong", "phong"}
        ``"blinn-phong"`` (OpenGL's) or ``"phong"``.

    Returns
    -------
    (...) ndarray
        See :func:`specular_blinn_phong` and :func:`specular_phong`.

    Raises
    ------
    ValueError
        Unknown ``method``.

    Examples
    --------
    >>> float(specular([0, 0, 1], [0, 0, 1], [0, 0, 1], 8.0, method="phong"))
    1.0
    """
    return _method(SPECULAR_METHODS, method, "specular")(ns, wi, wo, shininess)


# --------------------------------------------------------------------------- attenuation
def _distance(d, *coefficients) -> tuple[np.ndarray, np.dtype]:
    dtype = _float_dtype(d, *coefficients)
    return np.abs(_as(d, dtype)), dtype


def _term(k: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``k * x`` with ``0 * inf := 0``: a zero coefficient (or a zero power of d) kills the term."""
    with np.errstate(invalid="ignore", over="ignore"):
        return np.where((k == 0) | (x == 0), k.dtype.type(0), k * x)


def attenuation_none(d):
    """No attenuation: 1 at every distance.

    Parameters
    ----------
    d : float or (...) array_like
        Distance from the point to the light (unused except for its shape and dtype).

    Returns
    -------
    (...) ndarray
        Ones, NaN where ``d`` is NaN.

    Examples
    --------
    >>> attenuation_none([0.0, 2.0, float("inf")]).tolist()
    [1.0, 1.0, 1.0]
    """
    d, dtype = _distance(d)
    return np.where(np.isnan(d), d, dtype.type(1))


def attenuation_inverse_square(d):
    """Physical attenuation ``1 / d²``.

    Parameters
    ----------
    d : float or (...) array_like
        Distance to the light, >= 0 (the sign is ignored: ``|d|`` is used).

    Returns
    -------
    (...) ndarray
        ``1 / d²``; ``+inf`` at ``d = 0`` (the limit, as IEEE arithmetic in an OpenGL
        program would give: callers that need a finite value clamp, or use the course's
        clamped polynomial), 0 at ``d = inf``; no warning.

    Notes
    -----
    The course, "Atténuation de la lumière en fonction de la distance":
    ``f_att = 1 / d²``, which it notes varies little for distant lights.

    Examples
    --------
    >>> attenuation_inverse_square([0.5, 2.0, float("inf")]).tolist()
    [4.0, 0.25, 0.0]
    """
    d, dtype = _distance(d)
    with np.errstate(divide="ignore", over="ignore"):
        return dtype.type(1) / (d * d)


def attenuation_opengl(d, kc=1.0, kl=0.0, kq=0.0):
    """OpenGL's attenuation ``1 / (kc + kl d + kq d²)``, not clamped.

    Parameters
    ----------
    d : float or (...) array_like
        Distance ``||VP_pli||`` from the vertex to the light, >= 0 (``|d|`` is used).
    kc, kl, kq : float or (...) array_like
        ``GL_CONSTANT_ATTENUATION`` (default 1), ``GL_LINEAR_ATTENUATION`` (0),
        ``GL_QUADRATIC_ATTENUATION`` (0); each >= 0.

    Returns
    -------
    (...) ndarray
        The factor; may exceed 1 (OpenGL does not clamp it). ``+inf`` where the
        denominator is 0 (``kc = 0`` at ``d = 0``); 0 where it is infinite.

    Notes
    -----
    OpenGL 2.1 spec §2.14.1: ``att_i = 1 / (k0i + k1i ||VP_pli|| + k2i ||VP_pli||²)``
    for a positional light; directional lights (``w = 0``) are not attenuated
    (``att_i = 1``): the renderer does not call this function for them. A term with a
    zero coefficient is 0 even at ``d = inf`` (``0 · inf := 0``, the limit at fixed
    coefficient), so the default ``(1, 0, 0)`` gives exactly 1 at every distance.

    References
    ----------
    OpenGL 2.1 specification §2.14.1; the course, "Spécifier le facteur d'atténuation".

    Examples
    --------
    >>> attenuation_opengl([0.0, 1.0, 2.0], 2.0, 1.0, 0.5).tolist()
    [0.5, 0.2857142857142857, 0.16666666666666666]
    """
    d, dtype = _distance(d, kc, kl, kq)
    kc, kl, kq = (_as(k, dtype) for k in (kc, kl, kq))
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        denominator = kc + _term(kl, d) + _term(kq, d * d)
        return dtype.type(1) / denominator


def attenuation_clamped_polynomial(d, c1=1.0, c2=0.0, c3=0.0):
    """The course's attenuation ``min(1 / (c1 + c2 d + c3 d²), 1)``.

    Parameters
    ----------
    d : float or (...) array_like
        Distance to the light, >= 0 (``|d|`` is used).
    c1, c2, c3 : float or (...) array_like
        Constants >= 0.

    Returns
    -------
    (...) ndarray
        The factor in [0, 1]; 1 where the denominator is 0.

    Notes
    -----
    The course, "Atténuation de la lumière": a compromise between ``1/d²`` (too
    little variation far away) and no attenuation; the clamp keeps a light near the
    surface from amplifying it. Same ``0 · inf := 0`` rule as :func:`attenuation_opengl`.

    References
    ----------
    Foley, van Dam, Feiner, Hughes, *Computer Graphics: Principles and Practice*,
    2nd ed., §16.1.3 (the course's source for this formula).

    Examples
    --------
    >>> attenuation_clamped_polynomial([0.0, 1.0, 3.0], 0.5, 0.5, 0.0).tolist()
    [1.0, 1.0, 0.5]
    """
    raw = attenuation_opengl(d, c1, c2, c3)
    return np.minimum(raw, raw.dtype.type(1))


#: Attenuation models by name, for :func:`attenuation` and scene configs. "none" and
#: "inverse-square" take ``d`` only; the other two take ``(d, c1|kc, c2|kl, c3|kq)``.
ATTENUATION_METHODS: dict[str, Callable] = {
    "none": attenuation_none,
    "inverse-square": attenuation_inverse_square,
    "clamped-polynomial": attenuation_clamped_polynomial,
    "opengl": attenuation_opengl,
}
_DISTANCE_ONLY = ("none", "inverse-square")


def attenuation(d, method="opengl", constant=1.0, linear=0.0, quadratic=0.0):
    """Distance attenuation by the model named ``method`` (see ``ATTENUATION_METHODS``).

    Parameters
    ----------
    d : float or (...) array_like
        Distance from the point to a positional light, >= 0.
    method : {"opengl", "clamped-polynomial", "inverse-square", "none"}
        ``"opengl"``: ``1/(kc + kl d + kq d²)``; ``"clamped-polynomial"``: the course's
        ``min(1/(c1 + c2 d + c3 d²), 1)``; ``"inverse-square"``: ``1/d²``; ``"none"``: 1.
    constant, linear, quadratic : float or (...) array_like
        The polynomial's coefficients, GL's ``GL_CONSTANT/LINEAR/QUADRATIC_ATTENUATION``
        (defaults 1, 0, 0); they are the course's ``c1, c2, c3`` for
        ``"clamped-polynomial"`` and are ignored by the other two methods.

    Returns
    -------
    (...) ndarray
        See the per-method functions.

    Raises
    ------
    ValueError
        Unknown ``method``.

    Examples
    --------
    >>> float(attenuation(2.0, method="inverse-square"))
    0.25
    """
    f = _method(ATTENUATION_METHODS, method, "attenuation")
    if method in _DISTANCE_ONLY:
        # The coefficients are ignored, but still take part in the dtype rule.
        return f(_as(d, _float_dtype(d, constant, linear, quadratic)))
    return f(d, constant, linear, quadratic)


# --------------------------------------------------------------------------- spot
def _spot_cosine(wl, spot_direction, exponent, cutoff_deg):
    dtype = _float_dtype(wl, spot_direction, exponent, cutoff_deg)
    wl = _as(wl, dtype)
    axis, _ = _normalize(_as(spot_direction, dtype))
    cos_gamma = _dot(wl, axis)
    cutoff = np.clip(_as(cutoff_deg, dtype), 0, 180)
    return cos_gamma, _as(exponent, dtype), cutoff, _cos_deg(cutoff).astype(dtype), dtype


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
    cos_gamma, exponent, cutoff, cos_cutoff, dtype = _spot_cosine(wl, spot_direction, exponent, cutoff_deg)
    inside = cos_gamma >= cos_cutoff
    value = _pow_clamped(np.maximum(cos_gamma, dtype.type(0)), exponent)
    return np.where(cutoff == 180, dtype.type(1), np.where(inside, value, dtype.type(0)))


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
    cos_gamma, exponent, cutoff, cos_cutoff, dtype = _spot_cosine(wl, spot_direction, exponent, cutoff_deg)
    value = _pow_clamped(np.maximum(cos_gamma, dtype.type(0)), exponent)
    return np.where(cos_gamma > cos_cutoff, value, dtype.type(0))


#: Spot models by name, for :func:`spot` and scene configs.
SPOT_METHODS: dict[str, Callable] = {
    "opengl": spot_opengl,
    "cone": spot_cone,
}


def spot(wl, spot_direction, exponent=0.0, cutoff_deg=180.0, method="opengl"):
    """Spot factor by the model named ``method`` (see ``SPOT_METHODS``).

    Parameters
    ----------
    wl : (..., 3) float array_like
        Unit direction from the light to the point.
    spot_direction : (3,) or (..., 3) float array_like
        Spot axis (normalised by the functions).
    exponent : float or (...) array_like
        ``GL_SPOT_EXPONENT`` / the course's ``c``.
    cutoff_deg : float or (...) array_like
        ``GL_SPOT_CUTOFF`` / the course's ``δ``, degrees.
    method : {"opengl", "cone"}
        ``"opengl"``: :func:`spot_opengl`; ``"cone"``: the course's :func:`spot_cone`.

    Returns
    -------
    (...) ndarray
        The factor in [0, 1].

    Raises
    ------
    ValueError
        Unknown ``method``.

    Examples
    --------
    >>> float(spot([1, 0, 0], [0, 0, -1], 0.0, 180.0))
    1.0
    """
    return _method(SPOT_METHODS, method, "spot")(wl, spot_direction, exponent, cutoff_deg)


# --------------------------------------------------------------------------- ambient
def ambient(k_a, i_a):
    """Ambient term ``k_a I_a``, per RGB channel.

    Parameters
    ----------
    k_a : (..., 3) float array_like
        Material ambient reflectance (``GL_AMBIENT`` of the material), linear RGB.
    i_a : (..., 3) float array_like
        Ambient light intensity (``GL_LIGHT_MODEL_AMBIENT`` or a light's ``GL_AMBIENT``).

    Returns
    -------
    (..., 3) ndarray
        ``k_a * i_a``; ``0 · inf := 0`` (no light or no reflectance gives no light).

    References
    ----------
    The course, "Lumière (monochrome) réfléchie en un point": ``I = k_a I_a + ...``.

    Examples
    --------
    >>> ambient([0.2, 0.2, 0.2], [1.0, 0.5, 0.0]).tolist()
    [0.2, 0.1, 0.0]
    """
    dtype = _float_dtype(k_a, i_a)
    k_a, i_a = np.broadcast_arrays(_as(k_a, dtype), _as(i_a, dtype))
    return _term(k_a, i_a)


# --------------------------------------------------------------------------- dispatch
def _method(table: dict[str, Callable], method: str, family: str) -> Callable:
    try:
        return table[method]
    except (KeyError, TypeError):
        raise ValueError(
            f"unknown {family} method {method!r}; expected one of {', '.join(map(repr, table))}"
        ) from None
