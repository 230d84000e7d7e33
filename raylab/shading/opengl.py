"""The full OpenGL 1.x fixed-function lighting equation (OpenGL 2.1 spec §2.14.1).

:class:`GLLight` and :class:`GLMaterial` hold ``glLight`` / ``glMaterial`` parameters
under GL's own names with GL's defaults; :func:`light_terms` evaluates one light's
bracket of the equation, already multiplied by attenuation and spot; and
:func:`opengl_lighting` sums them into the colour OpenGL computes for a vertex, so a
user can check an OpenGL program against it. Every model it uses (Lambert, the
specular lobes, attenuation, spot) is the one in :mod:`raylab.shading.models`; this
module only assembles them.

NaN rule of :func:`opengl_lighting`: a NaN in a point's data (its position, normal or
``visibility``) makes every channel of that point's colour NaN (RGB and alpha), and no other
point's; it is never lost in a clamp or a normalisation (a NaN position once gave a zero light
vector, hence a finite colour). :func:`light_terms` is the terms' statement, the twin of the
compiled kernels (``shading.kernels``): its NaN follows the models' rule (NaN only from NaN,
possibly masked by a clamp), and :func:`nan_where_input_nan` is the rule to apply on top. An
infinite component is the limit direction of the models (:mod:`raylab.shading.models`). The parameters, which are the same for every point
(:class:`GLLight`, :class:`GLMaterial`, ``model_ambient``), are checked when given: finite,
the right length and type, or ``ValueError`` naming the parameter.

Frames: :func:`opengl_lighting` works in **eye space** (viewer at the origin looking
down ``-z``), like GL, which transforms ``GL_POSITION`` and ``GL_SPOT_DIRECTION`` by
the modelview matrix current at the ``glLight`` call. :func:`light_terms` works in any
one frame in which the points, normals, ``wo`` and the light are all expressed.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from raylab.numerics import as_dtype, dot_limited, float_dtype, normalize, normalize3, term
from raylab.shading.attenuation import ATTENUATION
from raylab.shading.models import ambient, attenuation, diffuse, specular
from raylab.shading.specular import SPECULAR
from raylab.shading.specular.ggx import roughness_from_exponent
from raylab.shading.spot import SPOT, spot_constants

__all__ = ["GLLight", "GLMaterial", "LightConstants", "light_terms", "nan_where_input_nan", "opengl_lighting"]


def _floats(name: str, value, n: int) -> tuple[float, ...]:
    if isinstance(value, (tuple, list)) and all(isinstance(v, (int, float)) for v in value):
        values = tuple(float(v) for v in value)  # the common case, without numpy's ~10 us per call
    else:
        values = tuple(float(v) for v in np.asarray(value, dtype=np.float64).reshape(-1))
    if len(values) != n:
        raise ValueError(f"{name} must have {n} components, got {value!r}")
    if not all(math.isfinite(v) for v in values):
        raise ValueError(f"{name} must be finite, got {value!r}")
    return values


class LightConstants(NamedTuple):
    """A light's quantities that do not depend on the point, in one working precision: what the
    lighting equation and its kernels read instead of the GL parameters (``GLLight.constants``).

    ``towards``: a directional light's unit ``L = normalize(x, y, z)``, or a positional light's
    point ``(x, y, z) / w`` (divided in float64, then rounded); ``axis``, ``cos_cutoff``,
    ``not_a_spot``: the spot's, by :func:`raylab.shading.spot.spot_constants`. The vectors are
    read-only.
    """

    towards: np.ndarray  # (3,)
    axis: np.ndarray  # (3,)
    cos_cutoff: np.floating  # a scalar of the dtype
    not_a_spot: bool


@functools.lru_cache(maxsize=1024)
def _cutoff_constants(cutoff_deg: float, dtype: np.dtype) -> tuple[np.floating, bool]:
    """``cos(cutoff)`` and ``not_a_spot`` of a cutoff, by :func:`~raylab.shading.spot.spot_constants`
    (cached: scenes repeat a few cutoffs, and numpy's 0-d calls cost tens of µs)."""
    _, cos_cutoff, not_a_spot = spot_constants((0.0, 0.0, 1.0), cutoff_deg, dtype)
    return cos_cutoff, bool(not_a_spot)


def _light_constants(light: "GLLight", dtype: np.dtype) -> LightConstants:
    """The constants of ``light`` in ``dtype``, bit for bit what the array statement gives
    (``normalize`` of the dtype-rounded vectors, the point divided in float64 then rounded, the
    cutoff by :func:`~raylab.shading.spot.spot_constants`), on 3-vectors without array overhead."""
    x, y, z, w = light.position
    if light.is_directional:
        towards = normalize3((x, y, z), dtype)
    else:
        with np.errstate(over="ignore"):  # a point beyond the dtype's range is infinite, as before
            towards = np.array((x / w, y / w, z / w), dtype=dtype)  # float64 quotients, then rounded
        towards.flags.writeable = False
    cos_cutoff, not_a_spot = _cutoff_constants(light.spot_cutoff_deg, dtype)
    return LightConstants(towards, normalize3(light.spot_direction, dtype), cos_cutoff, not_a_spot)


def nan_where_input_nan(terms, *vectors, scalars=()):
    """``terms`` (each (..., k)) with every channel NaN where a point's vectors (..., 3) or
    per-point ``scalars`` (...) hold a NaN: :func:`opengl_lighting`'s NaN rule."""
    nan = np.zeros((), dtype=bool)
    for v in vectors:
        nan = nan | np.isnan(v).any(axis=-1)
    for s in scalars:
        nan = nan | np.isnan(s)
    if not nan.any():
        return terms
    return tuple(np.where(nan[..., None], t.dtype.type(np.nan), t) for t in terms)


def _typed(name: str, value, kind):
    if not isinstance(value, kind):
        raise ValueError(f"{name} must be a {kind.__name__}, got {type(value).__name__}: {value!r}"[:200])
    return value


@dataclass(frozen=True)
class GLLight:
    """One OpenGL light source: the ``glLight`` parameters, GL names, ``GL_LIGHT0`` defaults.

    Parameters
    ----------
    ambient : (4,) float, default (0, 0, 0, 1)
        ``GL_AMBIENT``, RGBA intensity of the light's ambient term.
    diffuse : (4,) float, default (1, 1, 1, 1)
        ``GL_DIFFUSE``. GL's default for ``GL_LIGHT0``; lights 1..7 default to
        ``(0, 0, 0, 1)`` in GL — pass that explicitly to mimic them.
    specular : (4,) float, default (1, 1, 1, 1)
        ``GL_SPECULAR`` (same remark as ``diffuse`` for lights 1..7).
    position : (4,) float, default (0, 0, 1, 0)
        ``GL_POSITION`` (x, y, z, w). ``w = 0``: a directional light, ``(x, y, z)`` is the
        direction *towards* the light (normalised, as GL does); ``w != 0``: a positional
        light at ``(x, y, z) / w``. The default is a directional light shining down ``-z``.
    spot_direction : (3,) float, default (0, 0, -1)
        ``GL_SPOT_DIRECTION``, normalised when used (GL normalises it too).
    spot_exponent : float, default 0
        ``GL_SPOT_EXPONENT``, in [0, 128].
    spot_cutoff_deg : float, default 180
        ``GL_SPOT_CUTOFF`` in degrees, in [0, 90] or exactly 180 (not a spot).
    constant_attenuation, linear_attenuation, quadratic_attenuation : float, default 1, 0, 0
        ``GL_CONSTANT/LINEAR/QUADRATIC_ATTENUATION`` (``kc, kl, kq``), each >= 0.

    Attributes
    ----------
    spot : bool
        ``spot_cutoff_deg != 180``: the spot factor is evaluated (the planner reads it).
    constants(dtype) : LightConstants
        The light's point-independent quantities in float32 or float64 (``L`` or the light's
        point, the unit spot axis, ``cos(cutoff)``), computed once, when the light is made: the
        numpy statement (:func:`light_terms`) and the kernels read them, not the degrees.

    Raises
    ------
    ValueError
        A parameter GL would reject (``GL_INVALID_VALUE``): wrong length, non-finite,
        exponent outside [0, 128], cutoff outside [0, 90] ∪ {180}, negative attenuation (the
        rules of the spot and attenuation registries, ``SPOT.parameters``,
        ``ATTENUATION.parameters``).

    References
    ----------
    OpenGL 2.1 specification §2.14.1, table 2.11 (defaults); the course's
    ``glLight`` table.
    """

    ambient: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    diffuse: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    specular: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    position: tuple[float, float, float, float] = (0.0, 0.0, 1.0, 0.0)
    spot_direction: tuple[float, float, float] = (0.0, 0.0, -1.0)
    spot_exponent: float = 0.0
    spot_cutoff_deg: float = 180.0
    constant_attenuation: float = 1.0
    linear_attenuation: float = 0.0
    quadratic_attenuation: float = 0.0
    spot: bool = field(init=False, repr=False, compare=False)
    _constants: tuple = field(init=False, repr=False, compare=False)  # (float32, float64) LightConstants

    def __post_init__(self):
        for name, n in (("ambient", 4), ("diffuse", 4), ("specular", 4), ("position", 4), ("spot_direction", 3)):
            object.__setattr__(self, name, _floats(name, getattr(self, name), n))
        # the parameter rules of the spot and attenuation models (their registries')
        for family in (SPOT, ATTENUATION):
            for name in family.parameters:
                object.__setattr__(self, name, family.check(name, getattr(self, name)))
        object.__setattr__(self, "spot", self.spot_cutoff_deg != 180.0)
        constants = tuple(_light_constants(self, np.dtype(t)) for t in (np.float32, np.float64))
        object.__setattr__(self, "_constants", constants)

    def constants(self, dtype) -> LightConstants:
        """The light's point-independent quantities in ``dtype`` (float32 or float64)."""
        return self._constants[np.dtype(dtype) == np.float64]

    @property
    def is_directional(self) -> bool:
        """True when ``position`` has ``w = 0`` (GL's directional light)."""
        return self.position[3] == 0.0


@dataclass(frozen=True)
class GLMaterial:
    """An OpenGL material: the ``glMaterial`` parameters, GL names and defaults.

    Parameters
    ----------
    ambient : (4,) float, default (0.2, 0.2, 0.2, 1)
        ``GL_AMBIENT`` reflectance, RGBA.
    diffuse : (4,) float, default (0.8, 0.8, 0.8, 1)
        ``GL_DIFFUSE`` reflectance; its alpha is the alpha of the lit colour. The default
        is the OpenGL spec's (table 2.11); the course's table gives 1.0, which is wrong.
    specular : (4,) float, default (0, 0, 0, 1)
        ``GL_SPECULAR`` reflectance.
    emission : (4,) float, default (0, 0, 0, 1)
        ``GL_EMISSION``, RGBA.
    shininess : float, default 0
        ``GL_SHININESS``, the specular exponent, >= 0. GL accepts [0, 128] only
        (``GL_INVALID_VALUE`` beyond); raylab accepts larger exponents (the course's own
        example uses 1000), so check the range yourself when mirroring a GL program.
    roughness : float or None, default None
        GGX ``α`` (read by the ``ggx`` specular model only, not a GL parameter); None: the
        roughness of ``shininess``, ``√(2/(n+2))`` (:func:`~raylab.shading.specular.ggx.roughness_from_exponent`).
    ior, extinction : float, default 1, 0
        The complex index ``ior + i·extinction`` of the surface for ``ggx``'s Fresnel factor
        (``extinction = inf``: a perfect conductor).

    Raises
    ------
    ValueError
        Wrong length, non-finite value, or a parameter outside its rule (the specular family's
        :attr:`~raylab.shading.registry.Family.parameters`).

    References
    ----------
    OpenGL 2.1 specification §2.14.1, table 2.11.
    """

    ambient: tuple[float, float, float, float] = (0.2, 0.2, 0.2, 1.0)
    diffuse: tuple[float, float, float, float] = (0.8, 0.8, 0.8, 1.0)
    specular: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    emission: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)
    shininess: float = 0.0
    roughness: float | None = None
    ior: float = 1.0
    extinction: float = 0.0

    def __post_init__(self):
        for name in ("ambient", "diffuse", "specular", "emission"):
            object.__setattr__(self, name, _floats(name, getattr(self, name), 4))
        for name in ("shininess", "ior", "extinction"):
            object.__setattr__(self, name, SPECULAR.check(name, getattr(self, name)))
        roughness = float(roughness_from_exponent(self.shininess)) if self.roughness is None else self.roughness
        object.__setattr__(self, "roughness", SPECULAR.check("roughness", roughness))


class _MaterialArrays(NamedTuple):
    """A material as arrays broadcastable against the points (per-point for two-sided lighting)."""

    ambient: np.ndarray  # (..., 4)
    diffuse: np.ndarray  # (..., 4)
    specular: np.ndarray  # (..., 4)
    emission: np.ndarray  # (..., 4)
    shininess: np.ndarray  # (...)
    roughness: np.ndarray  # (...)
    ior: np.ndarray  # (...)
    extinction: np.ndarray  # (...)


def _material_arrays(front: GLMaterial, back: GLMaterial, use_back: np.ndarray | None, dtype) -> _MaterialArrays:
    """The material per point: ``back`` where ``use_back`` (bool (...)), else ``front``."""
    fields = []
    for name in _MaterialArrays._fields:
        f = np.asarray(getattr(front, name), dtype=dtype)
        if use_back is not None and back is not front:
            b = np.asarray(getattr(back, name), dtype=dtype)
            mask = use_back[..., None] if f.ndim == 1 else use_back
            f = np.where(mask, b, f)
        fields.append(f)
    return _MaterialArrays(*fields)


def _light_terms(p, n, wo, light: GLLight, mat: _MaterialArrays, specular_method, attenuation_method, spot_method,
                 diffuse_method="lambert"):
    """:func:`light_terms` on arrays already of one dtype; ``mat`` may vary per point."""
    dtype = p.dtype
    constants = light.constants(dtype)
    if light.is_directional:
        wi = constants.towards
        att = np.ones(p.shape[:-1], dtype=dtype)
    else:
        wi, d = normalize(constants.towards - p)
        att = attenuation(
            d,
            method=attenuation_method,
            constant=light.constant_attenuation,
            linear=light.linear_attenuation,
            quadratic=light.quadratic_attenuation,
        )
    spot_factor = SPOT.get(spot_method).factor(dot_limited(-wi, constants.axis), as_dtype(light.spot_exponent, dtype),
                                               constants.cos_cutoff, constants.not_a_spot)
    scale = term(np.asarray(att, dtype=dtype), np.asarray(spot_factor, dtype=dtype))[..., None]
    cos_theta_i = diffuse(n, wi, method=diffuse_method)[..., None]
    f_spec = specular(n, wi, wo, mat.shininess, method=specular_method, roughness=mat.roughness, ior=mat.ior,
                      extinction=mat.extinction)[..., None]
    light_ambient, light_diffuse, light_specular = (
        np.asarray(c[:3], dtype=dtype) for c in (light.ambient, light.diffuse, light.specular)
    )
    ambient_rgb = term(scale, ambient(mat.ambient[..., :3], light_ambient))
    diffuse_rgb = term(term(scale, cos_theta_i), ambient(mat.diffuse[..., :3], light_diffuse))
    specular_rgb = term(term(scale, f_spec), ambient(mat.specular[..., :3], light_specular))
    shape = np.broadcast_shapes(p.shape, n.shape, np.shape(wo))
    return tuple(np.broadcast_to(t, shape) for t in (ambient_rgb, diffuse_rgb, specular_rgb))


def light_terms(
    points,
    normals,
    wo,
    light: GLLight,
    material: GLMaterial,
    *,
    specular_method: str = "blinn-phong",
    attenuation_method: str = "opengl",
    spot_method: str = "opengl",
    diffuse_method: str = "lambert",
):
    """One light's contribution to the OpenGL equation, split into its three terms.

    Parameters
    ----------
    points : (..., 3) float array_like
        Surface points, in the frame of the light's ``position`` and ``spot_direction``.
    normals : (..., 3) float array_like
        Unit shading normals, same frame; used as given (like GL with unit normals or
        ``GL_NORMALIZE``; GL does not renormalise otherwise).
    wo : (..., 3) or (3,) float array_like
        Unit direction from each point to the viewer (GL: ``VP_e``, or ``(0, 0, 1)`` in eye
        space when ``GL_LIGHT_MODEL_LOCAL_VIEWER`` is false).
    light : GLLight
    material : GLMaterial
    specular_method : str
        A name of ``models.SPECULAR_METHODS``; ``"blinn-phong"`` is GL's ``(n ⊙ ĥ)^{s_rm}``
        with ``ĥ = normalize(L + wo)``.
    attenuation_method : {"opengl", "clamped-polynomial", "inverse-square", "none"}
        Used for positional lights only; the light's ``kc, kl, kq`` are its coefficients.
    spot_method : {"opengl", "cone"}
        ``"opengl"``: GL's spot effect; ``"cone"``: the course's ``cos^c γ`` with the
        light's ``spot_exponent`` as ``c`` and ``spot_cutoff_deg`` as ``δ``.
    diffuse_method : {"lambert", "lambert-physical"}
        GL's ``max(N·L, 0)`` or the Lambert BRDF's ``max(N·L, 0)/π`` (``models.DIFFUSE_METHODS``).

    Returns
    -------
    ambient_rgb, diffuse_rgb, specular_rgb : (..., 3) ndarray
        ``att·spot·a_cli·a_cm``, ``att·spot·max(L·n, 0)·d_cli·d_cm`` and
        ``att·spot·f_spec·s_cli·s_cm`` (RGB; alphas are not used). Their sum is the light's
        term in the sum of :func:`opengl_lighting`; a renderer multiplies the last two
        (not the ambient one) by a shadow visibility. dtype: float32 if the points,
        normals and ``wo`` are float32, else float64.

    Notes
    -----
    - Directional light (``w = 0``): ``L = normalize(x, y, z)``, ``att = 1`` (GL
      attenuates positional lights only); the spot effect still applies, with
      ``v = -L`` (GL does the same).
    - Positional light: ``P = (x, y, z) / w``, ``L = normalize(P - p)``, ``d = |P - p|``,
      ``att = attenuation(d, method, kc, kl, kq)``, spot with ``v = -L``.
    - A point exactly at the light (``d = 0``): ``L`` is undefined and is taken as the
      zero vector, so the diffuse and specular terms are 0 and the spot test sees
      ``v·d = 0``. The ambient term is ``att(0)·spot·a_cli·a_cm``: with GL's default
      ``kc = 1`` it is finite; with ``kc = 0`` (or ``"inverse-square"``) ``att`` is
      ``+inf`` and the ambient term is ``+inf`` where ``a_cli·a_cm > 0`` (what IEEE
      arithmetic gives in GL), 0 elsewhere. Products use ``0·inf := 0``, so no NaN is
      created.

    References
    ----------
    OpenGL 2.1 specification §2.14.1 (Lighting Operation).
    """
    dtype = float_dtype(points, normals, wo)
    p = np.asarray(points, dtype=dtype)
    n = np.asarray(normals, dtype=dtype)
    wo = np.asarray(wo, dtype=dtype)
    _typed("light", light, GLLight)
    mat = _material_arrays(_typed("material", material, GLMaterial), material, None, dtype)
    return _light_terms(p, n, wo, light, mat, specular_method, attenuation_method, spot_method, diffuse_method)


def opengl_lighting(
    points,
    normals,
    lights: Sequence[GLLight],
    front: GLMaterial,
    back: GLMaterial | None = None,
    *,
    model_ambient=(0.2, 0.2, 0.2, 1.0),
    local_viewer: bool = False,
    two_side: bool = False,
    front_facing=None,
    clamp: bool = True,
    specular_method: str = "blinn-phong",
    attenuation_method: str = "opengl",
    spot_method: str = "opengl",
    visibility=None,
    diffuse_method: str = "lambert",
):
    """The colour OpenGL's fixed-function lighting gives a vertex (OpenGL 2.1 spec §2.14.1).

    Parameters
    ----------
    points : (..., 3) float array_like
        Eye-space positions (viewer at the origin, looking down ``-z``).
    normals : (..., 3) float array_like
        Eye-space normals (what GL has after the inverse-transpose modelview and, if enabled,
        ``GL_NORMALIZE``); used as given, like GL: a normal that is not unit scales the
        diffuse and specular dot products (GL_NORMALIZE off; see ``numerics.pow_clamped``).
    lights : sequence of GLLight
        The enabled lights, positions and spot directions in eye space. Any number.
    front : GLMaterial
        The front material (``GL_FRONT``).
    back : GLMaterial, optional
        The back material (``GL_BACK``), used only with ``two_side``; default ``front``.
    model_ambient : (4,) float, default (0.2, 0.2, 0.2, 1)
        ``GL_LIGHT_MODEL_AMBIENT`` (``a_cs``), four finite numbers.
    local_viewer : bool, default False
        ``GL_LIGHT_MODEL_LOCAL_VIEWER``: False: ``VP_e = (0, 0, 1)``; True:
        ``VP_e = normalize(-p)`` (the zero vector for a point at the eye).
    two_side : bool, default False
        ``GL_LIGHT_MODEL_TWO_SIDE``: where ``front_facing`` is False, light with ``back``
        and the flipped normal ``-n``. When False, every point uses ``front`` and the
        normal as given, whichever way it faces (GL).
    front_facing : (...) bool array_like, optional
        Which points belong to front-facing primitives; default all True.
    clamp : bool, default True
        Clamp RGBA to [0, 1] as GL clamps vertex colours (``GL_CLAMP_VERTEX_COLOR``
        true, the default). False returns the raw sum.
    specular_method, attenuation_method, spot_method, diffuse_method : str
        Model variants (see :func:`light_terms`); the defaults are OpenGL's.
    visibility : sequence of (...) float array_like, optional
        One factor per light in [0, 1] (shadow rays), multiplying that light's diffuse and
        specular terms (not its ambient term). Not part of GL; default 1.

    Returns
    -------
    (..., 4) ndarray
        Linear RGBA. dtype: float32 if ``points`` and ``normals`` are float32, else float64.

    Raises
    ------
    ValueError
        ``model_ambient`` not four finite numbers, ``visibility`` outside [0, 1] or of another
        length than ``lights``, a light that is not a :class:`GLLight`, a material that is not a
        :class:`GLMaterial`. (A NaN in the points' data is no error: it gives NaN in every
        channel of those points, the module's NaN rule.)

    Notes
    -----
    OpenGL 2.1 spec §2.14.1 (Lighting Operation), the colour equation, term by term::

        c = e_cm                                    emission            (GL_EMISSION)
          + a_cm * a_cs                             global ambient      (GL_AMBIENT x
                                                                          GL_LIGHT_MODEL_AMBIENT)
          + Σ_i (att_i)(spot_i) [ a_cm * a_cli      light ambient       (GL_AMBIENT x GL_AMBIENT)
                                + (n ⊙ VP_pli) d_cm * d_cli          diffuse (Lambert)
                                + f_i (n ⊙ ĥ_i)^{s_rm} s_cm * s_cli ] specular (Blinn-Phong)

    with ``u ⊙ v = max(u·v, 0)``, ``VP_pli`` the unit vector from the vertex to light i
    (``L``), ``ĥ_i = normalize(VP_pli + VP_e)`` (``VP_e = (0, 0, 1)`` unless local viewer),
    ``f_i = 1`` if ``n·VP_pli > 0`` else 0 (so ``0^0`` never lights a back face),
    ``att_i = 1 / (k0i + k1i ||VP_pli|| + k2i ||VP_pli||²)`` for a positional light and 1
    for a directional one, ``spot_i = (P_pliV ⊙ ŝ_dli)^{s_rli}`` inside the cone, 0
    outside, 1 for cutoff 180 (see :func:`raylab.shading.models.spot_opengl`). The alpha
    of ``c`` is the alpha of ``d_cm`` (the material's diffuse alpha). Each term is
    evaluated by :func:`light_terms` and the functions of :mod:`raylab.shading.models`.

    GL's defaults: ``GL_LIGHT_MODEL_AMBIENT = (0.2, 0.2, 0.2, 1)``, local viewer and
    two-side false; material ambient ``(0.2, 0.2, 0.2, 1)``, diffuse ``(0.8, 0.8, 0.8, 1)``,
    specular and emission ``(0, 0, 0, 1)``, shininess 0; ``GL_LIGHT0`` as in
    :class:`GLLight`.

    Not modelled: ``GL_COLOR_MATERIAL``, ``GL_SEPARATE_SPECULAR_COLOR`` (the secondary
    colour), colour-index lighting. GL evaluates the equation per vertex; here it is
    evaluated at whatever points are passed (vertices for Gouraud, hits for Phong).

    References
    ----------
    Segal & Akeley, *The OpenGL Graphics System: A Specification*, version 2.1 (2006),
    §2.14.1 and table 2.11; the course, "Éclairage selon OpenGL".

    Examples
    --------
    >>> rgba = opengl_lighting([0.0, 0.0, -5.0], [0.0, 0.0, 1.0], [GLLight()], GLMaterial())
    >>> rgba.round(6).tolist()
    [0.84, 0.84, 0.84, 1.0]
    """
    dtype = float_dtype(points, normals)
    p = np.asarray(points, dtype=dtype)
    n = np.asarray(normals, dtype=dtype)
    shape = np.broadcast_shapes(p.shape, n.shape)
    lights = [_typed(f"lights[{i}]", light, GLLight) for i, light in enumerate(lights)]
    _typed("front", front, GLMaterial)
    back = front if back is None else _typed("back", back, GLMaterial)
    a_cs = np.asarray(_floats("model_ambient", model_ambient, 4)[:3], dtype=dtype)

    if front_facing is None:
        use_back = None
    else:
        use_back = ~np.broadcast_to(np.asarray(front_facing, dtype=bool), shape[:-1])
    if two_side and use_back is not None:
        n = np.where(use_back[..., None], -n, n)
        mat = _material_arrays(front, back, use_back, dtype)
    else:
        mat = _material_arrays(front, front, None, dtype)

    if local_viewer:
        wo, _ = normalize(-p)
    else:
        wo = np.asarray((0.0, 0.0, 1.0), dtype=dtype)

    if visibility is not None and len(visibility) != len(lights):
        raise ValueError(f"visibility has {len(visibility)} entries for {len(lights)} lights")
    if visibility is not None:
        visibility = [np.asarray(v, dtype=dtype) for v in visibility]
        if any(((v < 0) | (v > 1)).any() for v in visibility):
            raise ValueError("visibility must lie in [0, 1] (1: the light is unoccluded)")

    rgb = mat.emission[..., :3] + ambient(mat.ambient[..., :3], a_cs)
    rgb = np.broadcast_to(rgb, shape).copy()
    for i, light in enumerate(lights):  # loop over lights, not over points
        amb, diff, spec = _light_terms(p, n, wo, light, mat, specular_method, attenuation_method, spot_method,
                                       diffuse_method)
        direct = diff + spec
        if visibility is not None:
            v = visibility[i][..., None]  # converted to dtype above
            direct = term(np.broadcast_to(v, direct.shape), direct)
        with np.errstate(over="ignore"):
            rgb += amb + direct

    alpha = np.broadcast_to(mat.diffuse[..., 3], shape[:-1])[..., None]
    rgba = np.concatenate([rgb, alpha.astype(dtype)], axis=-1)
    if clamp:
        rgba = np.clip(rgba, dtype.type(0), dtype.type(1))
    (rgba,) = nan_where_input_nan((rgba,), p, n, scalars=visibility or ())
    return rgba
