"""Scene configs: TOML in, validated dataclasses out. The only module that knows TOML.

Every problem is a :class:`~raylab.errors.ConfigError` naming the file, the key path
(``objects[2].material.shininess``) and the bad value; unknown keys are errors (they are
usually typos). Units are converted once, here: configs say degrees, code holds matrices.

A scene file has the top-level keys ``name``, ``description``, ``background``, and the tables
``camera``, ``render``, ``light_model``, ``[[lights]]`` and ``[[objects]]``; see
``configs/default.toml`` and the README for every key with its default.
"""

from __future__ import annotations

import inspect
import math
import os
import threading
import tomllib
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from raylab.errors import ConfigError
from raylab.limits import ATTENUATION_MIN, COLOUR_LIMIT, LENGTH_LIMIT, SCALE_MIN
from raylab.scene.camera import PARALLEL_UP, PROJECTIONS, Camera

__all__ = [
    "ATTENUATION_CHOICES",
    "LightModel",
    "Light",
    "RenderOptions",
    "Scene",
    "SceneObject",
    "SHADING_MODES",
    "SPECULAR_CHOICES",
    "SPOT_CHOICES",
    "DIFFUSE_CHOICES",
    "TRANSMISSION_MODES",
    "load_scene",
    "read_toml",
    "scene_from_dict",
]

SHADING_MODES = ("flat", "gouraud", "phong", "exact")
TRANSMISSION_MODES = ("blend", "snell", "fresnel")
BACKEND_CHOICES = ("auto", "packets", "embreex")
PRECISION_CHOICES = ("float32", "float64")
#: where a shadow ray leaves a mesh hit: the hit, or (smooth-shaded meshes) the hit moved onto its
#: vertices' tangent planes (Hanika 2021; raylab.render.shadows.tangent_plane_points)
SHADOW_ORIGINS = ("hit", "tangent-planes")
PROJECTION_CHOICES = PROJECTIONS  # camera.projection


def _family(family: str):
    """A model family's registry (``"specular"``, ``"attenuation"``, ``"spot"``, ``"diffuse"``,
    ``"fresnel"``: :mod:`raylab.shading.registry`), imported when a scene is checked, not with the
    config."""
    from raylab.shading.attenuation import ATTENUATION
    from raylab.shading.diffuse import DIFFUSE
    from raylab.shading.specular import SPECULAR
    from raylab.shading.spot import SPOT
    from raylab.shading.transparency import FRESNEL

    return {"specular": SPECULAR, "attenuation": ATTENUATION, "spot": SPOT, "diffuse": DIFFUSE,
            "fresnel": FRESNEL}[family]


def _model_names(family: str) -> tuple[str, ...]:
    """The valid names of a model family: its registry's."""
    return _family(family).names


_CHOICE_FAMILIES = {"SPECULAR_CHOICES": "specular", "ATTENUATION_CHOICES": "attenuation", "SPOT_CHOICES": "spot",
                    "DIFFUSE_CHOICES": "diffuse", "FRESNEL_CHOICES": "fresnel"}


def __getattr__(name):
    """``SPECULAR_CHOICES``, ``ATTENUATION_CHOICES``, ``SPOT_CHOICES``, ``DIFFUSE_CHOICES``,
    ``FRESNEL_CHOICES``: the registries' names, and ``Light`` (:class:`raylab.scene.lights.Light`),
    looked up on use (importing the config does not import the models and numba)."""
    if name in _CHOICE_FAMILIES:
        return _model_names(_CHOICE_FAMILIES[name])
    if name == "Light":
        from raylab.scene.lights import Light

        return Light
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


#: Bytes per sample the renderer may hold at once for a full frame (image + accumulators).
BYTES_PER_PIXEL = 3 * 4 + 3 * 8


# ---------------------------------------------------------------------------------------
# Dataclasses the rest of raylab speaks
# ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class RenderOptions:
    """How to render: threads, backend, effects switches and precision."""

    threads: int = 0  # 0 = every core
    backend: str = "auto"
    shadows: bool = True
    transmission: str = "blend"
    max_depth: int = 8
    medium_ior: float = 1.0
    fresnel: str = "exact"
    precision: str = "float32"
    seed: int = 0
    band_rows: int = 0  # 0: about 2^17 rays per band
    kernels: str = "compiled"  # "numpy": the model functions themselves (slower, same image)
    shadow_origin: str = "hit"  # or "tangent-planes": Hanika's terminator-safe origin (render.shadows)
    spectral: str | bool = "auto"  # per-wavelength refraction: "auto" (dispersive glass), True, False
    wavelengths: int = 32  # samples over 380-780 nm on the spectral path: 8, 16, 32 or 64 (docs/dispersion.md)


@dataclass(frozen=True)
class LightModel:
    """``glLightModel`` parameters, plus the model variants used by default."""

    ambient: tuple = (0.2, 0.2, 0.2, 1.0)
    local_viewer: bool = False
    two_side: bool = False
    specular: str = "blinn-phong"
    attenuation: str = "opengl"
    spot: str = "opengl"
    diffuse: str = "lambert"  # or "lambert-physical" (k_d/pi: docs/models.md, "Units")


@dataclass(frozen=True)
class SceneObject:
    """A mesh in the scene with its transform, materials and shading mode."""

    name: str
    shape: object  # raylab.scene.geometry.Shape
    world_from_object: np.ndarray
    material: object  # raylab.scene.materials.Material
    back_material: object
    shading: str = "phong"
    specular: str | None = None  # None: the light model's choice
    attenuation: str | None = None
    spot: str | None = None
    diffuse: str | None = None


@dataclass(frozen=True)
class Scene:
    """A validated scene."""

    source: str
    camera: Camera
    objects: tuple
    lights: tuple
    light_model: LightModel = field(default_factory=LightModel)
    background: tuple = (0.0, 0.0, 0.0)
    render: RenderOptions = field(default_factory=RenderOptions)
    name: str = ""

    def with_render(self, **changes) -> "Scene":
        """A copy with some render options changed."""
        return replace(self, render=replace(self.render, **changes))


# ---------------------------------------------------------------------------------------
# Reading values with key paths
# ---------------------------------------------------------------------------------------
_MISSING = object()


def _is_number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool)


class _Table:
    """A TOML table being read: every key read is checked; leftovers are unknown keys."""

    def __init__(self, data, path: str, source: str):
        self.source = source
        self.path = path
        if not isinstance(data, dict):
            raise ConfigError(source, path or "(document)", data, "expected a table")
        self.data = data
        self.seen: set[str] = set()

    def key(self, name: str) -> str:
        return f"{self.path}.{name}" if self.path else name

    def error(self, name: str, value, reason: str) -> ConfigError:
        return ConfigError(self.source, self.key(name), value, reason)

    def has(self, name: str) -> bool:
        return name in self.data

    def raw(self, name: str, default=_MISSING):
        self.seen.add(name)
        if name in self.data:
            return self.data[name]
        if default is _MISSING:
            raise ConfigError(self.source, self.key(name), None, "required key is missing")
        return default

    def number(self, name, default=_MISSING, *, lo=None, hi=None, lo_open=False, hi_open=False, integer=False):
        value = self.raw(name, default)
        if value is default and default is not _MISSING and not self.has(name):
            return value
        return _check_number(self, name, value, lo, hi, lo_open, hi_open, integer)

    def parameter(self, name, default=_MISSING) -> float:
        """A model parameter's number, its type checked here and its rule not: the record it goes
        into (``GLLight``, ``Material``) checks the rule of its family's
        :class:`~raylab.shading.registry.Parameter`, the one check, and :meth:`parameter_error`
        words a refusal with this table's key."""
        value = self.raw(name, default)
        if value is default and default is not _MISSING and not self.has(name):
            return value
        if not _is_number(value):
            raise self.error(name, value, "expected a number")
        return float(value)

    def parameter_error(self, exc) -> ConfigError:
        """The line of a record's :class:`~raylab.shading.registry.ParameterError`: this table's
        key of the parameter, its value, ``must be finite`` (NaN, or an infinity the rule refuses)
        or ``must <the rule>``."""
        finite = math.isfinite(exc.value)
        return self.error(exc.name, exc.value, f"must {exc.rule}" if finite else "must be finite")

    def boolean(self, name, default=_MISSING) -> bool:
        value = self.raw(name, default)
        if not isinstance(value, bool):
            raise self.error(name, value, "expected true or false")
        return value

    def choice(self, name, choices, default=_MISSING) -> str:
        value = self.raw(name, default)
        if not isinstance(value, str) or value not in choices:
            raise self.error(name, value, f"expected one of {', '.join(map(repr, choices))}")
        return value

    def string(self, name, default=_MISSING) -> str:
        value = self.raw(name, default)
        if not isinstance(value, str):
            raise self.error(name, value, "expected a string")
        return value

    def vector(self, name, default=_MISSING, *, sizes=(3,), lo=None, nonzero=False, limit=None):
        value = self.raw(name, default)
        if value is default and not self.has(name):
            return tuple(value)
        if not isinstance(value, list) or len(value) not in sizes or not all(_is_number(x) for x in value):
            want = " or ".join(str(s) for s in sizes)
            raise self.error(name, value, f"expected an array of {want} numbers")
        if not all(math.isfinite(x) for x in value):
            raise self.error(name, value, "numbers must be finite")
        if lo is not None and any(x < lo for x in value):
            raise self.error(name, value, f"components must be >= {lo}")
        if limit is not None and any(abs(x) > limit for x in value):
            raise self.error(name, value, f"components must be within ±{limit:g} (what float32 geometry and "
                                          f"shading represent, raylab.limits)")
        if nonzero and all(x == 0 for x in value):
            raise self.error(name, value, "must not be the zero vector")
        return tuple(float(x) for x in value)

    def color(self, name, default=_MISSING) -> tuple:
        """An RGB or RGBA linear colour, components >= 0; returned as RGBA (alpha default 1)."""
        value = self.vector(name, default, sizes=(3, 4), lo=0.0, limit=COLOUR_LIMIT)
        return tuple(value) + (1.0,) if len(value) == 3 else tuple(value)

    def sub(self, name) -> "_Table":
        return _Table(self.raw(name, {}), self.key(name), self.source)

    def array_of_tables(self, name) -> list["_Table"]:
        value = self.raw(name, [])
        if not isinstance(value, list):
            raise self.error(name, value, "expected an array of tables ([[%s]])" % name)
        return [_Table(item, f"{self.key(name)}[{i}]", self.source) for i, item in enumerate(value)]

    def done(self) -> None:
        for name in self.data:
            if name not in self.seen:
                raise self.error(name, self.data[name], "unknown key")


def _check_number(table, name, value, lo, hi, lo_open, hi_open, integer):
    if integer:
        if not isinstance(value, int) or isinstance(value, bool):
            raise table.error(name, value, "expected an integer")
    elif not _is_number(value):
        raise table.error(name, value, "expected a number")
    if not math.isfinite(value):
        raise table.error(name, value, "must be finite")
    if lo is not None and (value < lo or (lo_open and value == lo)):
        raise table.error(name, value, f"must be {'>' if lo_open else '>='} {lo}")
    if hi is not None and (value > hi or (hi_open and value == hi)):
        raise table.error(name, value, f"must be {'<' if hi_open else '<='} {hi}")
    return int(value) if integer else float(value)


# ---------------------------------------------------------------------------------------
# Files
# ---------------------------------------------------------------------------------------
def read_toml(path) -> dict:
    """Parse a TOML file; a missing, unreadable or malformed file is a ConfigError."""
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except IsADirectoryError:
        raise ConfigError(str(path), "", str(path), "is a directory, not a TOML file") from None
    except FileNotFoundError:
        raise ConfigError(str(path), "", str(path), "no such file") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigError(str(path), "", str(path), f"cannot read: {exc}") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(str(path), "", None, f"malformed TOML: {exc}") from None


def load_scene(path) -> Scene:
    """Read and validate a scene file."""
    path = Path(path)
    return scene_from_dict(read_toml(path), source=str(path), base_dir=path.parent)


# ---------------------------------------------------------------------------------------
# Scene
# ---------------------------------------------------------------------------------------
def scene_from_dict(data: dict, *, source: str = "<scene>", base_dir=".") -> Scene:
    """Validate a scene document (as parsed from TOML) and build the :class:`Scene`.

    Mesh paths are resolved against ``base_dir``. Raises :class:`ConfigError`.
    """
    doc = _Table(data, "", source)
    name = doc.string("name", "")
    doc.string("description", "")
    background = doc.color("background", (0.0, 0.0, 0.0))[:3]
    camera = _camera(doc.sub("camera"))
    render = _render_options(doc.sub("render"))
    light_model = _light_model(doc.sub("light_model"))
    objects = tuple(
        _object(t, i, Path(base_dir)) for i, t in enumerate(doc.array_of_tables("objects"))
    )
    names = [o.name for o in objects]
    for i, o in enumerate(objects):
        if names.index(o.name) != i:
            raise ConfigError(source, f"objects[{i}].name", o.name, "duplicate object name")
    lights = tuple(_light(t, i, set(names)) for i, t in enumerate(doc.array_of_tables("lights")))
    doc.done()
    return Scene(
        source=source,
        camera=camera,
        objects=objects,
        lights=lights,
        light_model=light_model,
        background=background,
        render=render,
        name=name,
    )


def _memory_limit() -> int:
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):  # pragma: no cover - non-POSIX
        return 8 << 30


def _camera(t: _Table) -> Camera:
    """``[camera]``: ``projection`` picks the rays; ``fov_deg`` (default 40) and ``ortho_height``
    (required with ``projection = "orthographic"``) are each checked wherever given and used by
    their own projection only, so a sweep of ``camera.projection`` may keep both in one scene."""
    default = Camera()
    position = t.vector("position", default.position, limit=LENGTH_LIMIT)
    look_at = t.vector("look_at", default.look_at, limit=LENGTH_LIMIT)
    up = t.vector("up", default.up, nonzero=True, limit=LENGTH_LIMIT)
    projection = t.choice("projection", PROJECTION_CHOICES, default.projection)
    fov = t.number("fov_deg", default.fov_deg, lo=0.0, hi=180.0, lo_open=True, hi_open=True)
    if projection == "orthographic" and not t.has("ortho_height"):
        raise t.error("ortho_height", None, "required with projection = 'orthographic' (the view's height, world units)")
    ortho_height = t.number("ortho_height", lo=0.0, lo_open=True, hi=LENGTH_LIMIT) if t.has("ortho_height") else None
    width = t.number("width", default.width, lo=1, integer=True)
    height = t.number("height", default.height, lo=1, integer=True)
    spp = t.number("spp", default.spp, lo=1, hi=4096, integer=True)
    t.done()
    if math.isqrt(spp) ** 2 != spp:
        raise t.error("spp", spp, "samples per pixel must be a perfect square (1, 4, 16, 64, ...)")
    forward = np.subtract(look_at, position)
    if not np.any(forward):
        raise t.error("look_at", list(look_at), "must differ from camera.position")
    if np.linalg.norm(np.cross(forward, up)) <= PARALLEL_UP * np.linalg.norm(forward) * np.linalg.norm(up):
        raise t.error("up", list(up), "must not be parallel to the view direction")
    need = width * height * BYTES_PER_PIXEL
    limit = _memory_limit() // 2
    if need > limit:
        raise t.error(
            "width",
            width,
            f"a {width}x{height} frame needs {need / 2**30:.1f} GiB of buffers, more than the "
            f"{limit / 2**30:.1f} GiB allowed (half of this machine's memory)",
        )
    return Camera(position=position, look_at=look_at, up=up, fov_deg=fov, width=width, height=height, spp=spp,
                  projection=projection, ortho_height=ortho_height)


def _render_options(t: _Table) -> RenderOptions:
    d = RenderOptions()
    options = RenderOptions(
        threads=t.number("threads", d.threads, lo=0, hi=1024, integer=True),
        backend=t.choice("backend", BACKEND_CHOICES, d.backend),
        shadows=t.boolean("shadows", d.shadows),
        transmission=t.choice("transmission", TRANSMISSION_MODES, d.transmission),
        max_depth=t.number("max_depth", d.max_depth, lo=0, hi=64, integer=True),
        medium_ior=t.number("medium_ior", d.medium_ior, lo=0.0, lo_open=True, hi=100.0),
        fresnel=t.choice("fresnel", _model_names("fresnel"), d.fresnel),
        precision=t.choice("precision", PRECISION_CHOICES, d.precision),
        seed=t.number("seed", d.seed, lo=0, integer=True),
        band_rows=t.number("band_rows", d.band_rows, lo=0, hi=1 << 16, integer=True),
        kernels=t.choice("kernels", ("compiled", "numpy"), d.kernels),
        shadow_origin=t.choice("shadow_origin", SHADOW_ORIGINS, d.shadow_origin),
        spectral=_spectral_switch(t, d.spectral),
        wavelengths=_wavelength_count(t, d.wavelengths),
    )
    t.done()
    return options


def _spectral_switch(t: _Table, default):
    """``render.spectral``: true, false or "auto" (only where a dispersive glass is seen)."""
    value = t.raw("spectral", default)
    if not (isinstance(value, bool) or value == "auto"):
        raise t.error("spectral", value, "expected true, false or 'auto'")
    return value


def _wavelength_count(t: _Table, default) -> int:
    """``render.wavelengths``: the spectral path's sample count (stratified over 380–780 nm)."""
    from raylab.render.spectral import WAVELENGTH_COUNTS

    value = t.number("wavelengths", default, integer=True)
    if value not in WAVELENGTH_COUNTS:
        raise t.error("wavelengths", value, f"expected one of {', '.join(map(str, WAVELENGTH_COUNTS))}")
    return value


def _light_model(t: _Table) -> LightModel:
    d = LightModel()
    model = LightModel(
        ambient=t.color("ambient", d.ambient),
        local_viewer=t.boolean("local_viewer", d.local_viewer),
        two_side=t.boolean("two_side", d.two_side),
        specular=t.choice("specular", _model_names("specular"), d.specular),
        attenuation=t.choice("attenuation", _model_names("attenuation"), d.attenuation),
        spot=t.choice("spot", _model_names("spot"), d.spot),
        diffuse=t.choice("diffuse", _model_names("diffuse"), d.diffuse),
    )
    t.done()
    return model


def _light(t: _Table, index: int, object_names: set[str]):
    """``[[lights]]``: a :class:`raylab.scene.lights.Light`, its GL record made (and its derived
    quantities computed) once, here."""
    from raylab.scene.lights import Light
    from raylab.shading.opengl import GLLight
    from raylab.shading.registry import ParameterError

    d = GLLight()
    name = t.string("name", f"light{index}")
    position = t.vector("position", d.position, sizes=(3, 4), limit=LENGTH_LIMIT)
    if len(position) == 3:
        position = position + (1.0,)
    if position[3] != 0.0 and max(abs(x / position[3]) for x in position[:3]) > LENGTH_LIMIT:
        raise t.error("position", list(position), f"the light's point (x, y, z) / w lies beyond ±{LENGTH_LIMIT:g} "
                                                  f"(what float32 geometry represents, raylab.limits)")
    values = dict(
        ambient=t.color("ambient", d.ambient),
        diffuse=t.color("diffuse", d.diffuse),
        specular=t.color("specular", d.specular),
        position=position,
        spot_direction=t.vector("spot_direction", d.spot_direction, nonzero=True, limit=LENGTH_LIMIT),
        spot_exponent=t.parameter("spot_exponent", d.spot_exponent),
        spot_cutoff_deg=t.parameter("spot_cutoff_deg", d.spot_cutoff_deg),
        constant_attenuation=t.parameter("constant_attenuation", d.constant_attenuation),
        linear_attenuation=t.parameter("linear_attenuation", d.linear_attenuation),
        quadratic_attenuation=t.parameter("quadratic_attenuation", d.quadratic_attenuation),
    )
    try:
        gl = GLLight(**values)  # the spot and attenuation rules, checked once: by the record
    except ParameterError as exc:
        raise t.parameter_error(exc) from None
    # the attenuation 1/(kc + kl d + kq d²) is at most 1/kc; without kc, the least other coefficient bounds it
    bounding = ("constant_attenuation",) if gl.constant_attenuation >= ATTENUATION_MIN else (
        "constant_attenuation", "linear_attenuation", "quadratic_attenuation")
    for key in bounding:
        if 0.0 < getattr(gl, key) < ATTENUATION_MIN:
            raise t.error(key, getattr(gl, key), f"must be 0 or >= {ATTENUATION_MIN:g} (1/k bounds the attenuation; "
                                                 f"a smaller k overflows it, raylab.limits)")
    if gl.constant_attenuation == gl.linear_attenuation == gl.quadratic_attenuation == 0.0:
        raise t.error("constant_attenuation", 0.0, "the three attenuation coefficients cannot all be 0")
    attach = t.string("attach", "world")
    if attach not in ("world", "camera"):
        target = attach.removeprefix("object:")
        if not attach.startswith("object:") or target not in object_names:
            raise t.error(
                "attach", attach, "expected 'world', 'camera' or 'object:NAME' with NAME an object's name"
            )
    light = Light(
        name=name,
        gl=gl,
        attach=attach,
        shadows=t.boolean("shadows", True),
        enabled=t.boolean("enabled", True),
    )
    t.done()
    return light


# -- objects ------------------------------------------------------------------------------
_MATERIAL_COLOURS = ("emission", "ambient", "diffuse", "specular")


def _material(t_parent: _Table, name: str, fallback=None):
    from raylab.scene.materials import Material, get_preset
    from raylab.shading.registry import ParameterError

    value = t_parent.raw(name, _MISSING if fallback is None else None)
    if value is None:
        return fallback
    key = t_parent.key(name)
    if isinstance(value, str):
        try:
            return get_preset(value)
        except KeyError:
            raise ConfigError(t_parent.source, key, value, "unknown material preset (see `raylab materials`)") from None
    t = _Table(value, key, t_parent.source)
    base = Material()
    if t.has("preset"):
        preset = t.string("preset")
        try:
            base = get_preset(preset)
        except KeyError:
            raise t.error("preset", preset, "unknown material preset (see `raylab materials`)") from None
    changes = {}
    if t.has("ambient_and_diffuse"):
        both = t.color("ambient_and_diffuse")[:3]
        changes["ambient"] = changes["diffuse"] = both
    for colour in _MATERIAL_COLOURS:
        if t.has(colour):
            changes[colour] = t.color(colour)[:3]
    for name in ("shininess", "roughness", "extinction"):  # the specular family's rules, checked by Material
        if t.has(name):
            changes[name] = t.parameter(name)
    if t.has("transparency"):
        changes["transparency"] = t.number("transparency", lo=0.0, hi=1.0)
    if t.has("ior"):
        changes["ior"] = _ior(t)
    t.done()
    try:
        return replace(base, **changes)
    except ParameterError as exc:  # a parameter its family's rule refuses
        raise t.parameter_error(exc) from None
    except ValueError as exc:  # a combination the Material itself refuses
        raise ConfigError(t.source, t.path, value, str(exc)) from None


def _ior(t: _Table):
    """``ior``: a number, three (one per RGB channel), a glass preset's name (``"N-BK7"``), or a
    dispersion law ``{ model = "sellmeier", B = [...], C = [...] }`` (C in µm²) or
    ``{ model = "cauchy", A = ..., B = ... }`` (B in µm²)."""
    from raylab.shading import dispersion

    ior = t.raw("ior")
    if isinstance(ior, list):
        value = t.vector("ior", sizes=(3,))
        if min(value) <= 0:
            raise t.error("ior", ior, "indices of refraction must be > 0")
        return value
    if isinstance(ior, str):
        try:
            return dispersion.glass(ior)
        except KeyError:
            raise t.error("ior", ior, f"unknown glass; valid names: {', '.join(dispersion.glass_names())}") from None
    if not isinstance(ior, dict):
        return t.number("ior", lo=0.0, lo_open=True, hi=100.0)
    law = t.sub("ior")
    model = law.choice("model", dispersion.DISPERSION_MODELS)
    if model == "sellmeier":
        b, c = (law.raw(k) for k in "BC")
        for key, value in (("B", b), ("C", c)):
            if not (isinstance(value, list) and 1 <= len(value) <= 6 and all(_is_number(x) for x in value)):
                raise law.error(key, value, "expected an array of 1 to 6 numbers")
        b, c = law.vector("B", sizes=(len(b),)), law.vector("C", sizes=(len(c),), lo=0.0)
        if len(b) != len(c):
            raise law.error("C", list(c), f"expected as many C as B ({len(b)})")
        coefficients = (b, c)
    else:
        coefficients = (law.number("A"), law.number("B"))
    law.done()
    try:
        return dispersion.Dispersion(model, coefficients)
    except ValueError as exc:  # the law's own checks: the index over 380-780 nm
        raise t.error("ior", ior, str(exc)) from None


def _rotation_deg(angles) -> np.ndarray:
    """R = Rz · Ry · Rx (rotate about x first, then y, then z; degrees, right-handed)."""
    ax, ay, az = np.radians(angles)
    cx, sx, cy, sy, cz, sz = np.cos(ax), np.sin(ax), np.cos(ay), np.sin(ay), np.cos(az), np.sin(az)
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return rz @ ry @ rx


def _transform(t: _Table) -> np.ndarray:
    translate = t.vector("translate", (0.0, 0.0, 0.0), limit=LENGTH_LIMIT)
    rotate = t.vector("rotate_deg", (0.0, 0.0, 0.0))
    scale_raw = t.raw("scale", 1.0)
    if _is_number(scale_raw):
        scale = (t.number("scale"),) * 3 if t.has("scale") else (1.0,) * 3
    else:
        scale = t.vector("scale")
    if any(s == 0 for s in scale):
        raise t.error("scale", scale_raw, "scale factors must be non-zero")
    if any(not SCALE_MIN <= abs(s) <= LENGTH_LIMIT for s in scale):
        raise t.error("scale", scale_raw, f"scale factors must be within {SCALE_MIN:g}..{LENGTH_LIMIT:g} in magnitude "
                                          f"(what float32 geometry represents, raylab.limits)")
    matrix = np.eye(4)
    matrix[:3, :3] = _rotation_deg(rotate) @ np.diag(scale)
    matrix[:3, 3] = translate
    return matrix


def _check_extent(t: _Table, shape, world_from_object) -> None:
    """The object's world-space vertices within ±LENGTH_LIMIT (raylab.limits), naming what put
    them beyond: the mesh file, the scale, or the translation."""
    lo, hi = shape.vertices.min(axis=0), shape.vertices.max(axis=0)
    corners = np.array([[(lo, hi)[(k >> axis) & 1][axis] for axis in range(3)] for k in range(8)])
    with np.errstate(over="ignore", invalid="ignore"):
        linear = corners @ world_from_object[:3, :3].T  # a linear map's max is at a corner
        extent = float(np.abs(linear).max())
        reach = float(np.abs(linear + world_from_object[:3, 3]).max())
    if extent <= LENGTH_LIMIT and reach <= LENGTH_LIMIT:
        return
    why = f"puts the object's vertices {max(extent, reach):.3g} from the origin, beyond ±{LENGTH_LIMIT:g} " \
          f"(what float32 geometry represents, raylab.limits)"
    if extent > LENGTH_LIMIT and t.has("scale"):
        raise t.error("scale", t.data["scale"], why)
    if extent > LENGTH_LIMIT:
        shape_table = t.data.get("shape", {})
        key = "shape.path" if "path" in shape_table else "shape"
        raise ConfigError(t.source, t.key(key), shape_table.get("path", shape_table), why)
    raise t.error("translate", t.data.get("translate"), why)


def _shape(t: _Table, base_dir: Path):
    from raylab.scene import geometry

    kinds = tuple(geometry.SHAPE_BUILDERS) + ("mesh",)
    kind = t.choice("type", kinds)
    mtl = None
    if kind == "mesh":
        raw_path = t.string("path")
        path = Path(raw_path)
        if not path.is_absolute():
            path = base_dir / path
        t.done()
        try:
            shape, mtl = geometry.load_mesh_file_with_material(path)
        except geometry.GeometryError as exc:
            raise t.error("path", raw_path, str(exc)) from None
        return shape, mtl
    builder = geometry.SHAPE_BUILDERS[kind]
    kwargs = {}
    for pname, param in inspect.signature(builder).parameters.items():
        if not t.has(pname):
            continue
        default = param.default
        if isinstance(default, bool):
            kwargs[pname] = t.boolean(pname)
        elif isinstance(default, int):
            kwargs[pname] = t.number(pname, lo=0, integer=True)
        elif isinstance(default, float):
            kwargs[pname] = t.number(pname, lo=0.0, lo_open=True, hi=LENGTH_LIMIT)
        elif isinstance(default, tuple):
            value = t.raw(pname)
            if _is_number(value):
                kwargs[pname] = (t.number(pname, lo=0.0, lo_open=True, hi=LENGTH_LIMIT),) * len(default)
            else:
                vec = t.vector(pname, sizes=(len(default),), limit=LENGTH_LIMIT)
                if any(x <= 0 for x in vec):
                    raise t.error(pname, list(vec), "sizes must be > 0")
                kwargs[pname] = vec
        elif isinstance(default, str):
            kwargs[pname] = t.string(pname)
    t.done()
    try:
        return _built_shape(kind, tuple(sorted(kwargs.items()))), None
    except geometry.GeometryError as exc:
        raise ConfigError(t.source, t.path, t.data, str(exc)) from None


#: Procedural shapes of up to this many faces are kept (``_built_shape``); larger ones are built
#: each time, so that a sweep of fine meshes does not hold them all.
SHAPE_CACHE_MAX_FACES = 1 << 18
_SHAPE_CACHE_SIZE = 32
_shape_cache: dict = {}
_shape_cache_lock = threading.Lock()


def _built_shape(kind: str, params: tuple):
    """``SHAPE_BUILDERS[kind](**params)``, the same object for the same parameters.

    Shapes are immutable (frozen, read-only arrays), so scenes may share them: an experiment's
    variants then build each mesh once (a sphere of 20k faces takes ~10 ms), and the renderer's
    geometry cache, which knows shapes by identity, reuses one Embree scene across variants that
    differ only in materials, lights or camera. The oldest of ``_SHAPE_CACHE_SIZE`` goes first.
    """
    from raylab.scene import geometry

    key = (kind, params)
    with _shape_cache_lock:
        shape = _shape_cache.pop(key, None)
    if shape is None:  # built outside the lock (a concurrent build of the same shape is harmless)
        shape = geometry.SHAPE_BUILDERS[kind](**dict(params))
        if shape.faces.shape[0] > SHAPE_CACHE_MAX_FACES:
            return shape
    with _shape_cache_lock:
        _shape_cache[key] = shape  # most recent last
        while len(_shape_cache) > _SHAPE_CACHE_SIZE:
            del _shape_cache[next(iter(_shape_cache))]
    return shape


def _object(t: _Table, index: int, base_dir: Path) -> SceneObject:
    from raylab.scene.materials import material_from_mtl

    name = t.string("name", f"object{index}")
    shape, mtl = _shape(t.sub("shape"), base_dir)
    world_from_object = _transform(t)
    _check_extent(t, shape, world_from_object)
    if t.has("material"):
        material = _material(t, "material")
    elif mtl is not None:
        try:
            material = material_from_mtl(mtl)
        except ValueError as exc:  # the OBJ's MTL material: a value the Material refuses
            raise ConfigError(t.source, t.key("shape.path"), t.data["shape"]["path"],
                              f"its MTL material {mtl.get('newmtl', '')!r}: {exc}") from None
        t.raw("material", None)
    else:
        from raylab.scene.materials import Material

        material = Material()
    back = _material(t, "back_material", fallback=material) if t.has("back_material") else material
    t.raw("back_material", None)
    shading = t.choice("shading", SHADING_MODES, "phong")
    if shading == "exact" and shape.analytic is None:
        raise t.error("shading", shading, f"shape '{shape.name}' has no analytic normal; use flat, gouraud or phong")
    lighting = t.sub("lighting")
    specular, attenuation, spot, diffuse = (
        lighting.choice(family, _model_names(family), None) if lighting.has(family) else None
        for family in ("specular", "attenuation", "spot", "diffuse")
    )
    lighting.done()
    t.done()
    return SceneObject(
        name=name,
        shape=shape,
        world_from_object=world_from_object,
        material=material,
        back_material=back,
        shading=shading,
        specular=specular,
        attenuation=attenuation,
        spot=spot,
        diffuse=diffuse,
    )
