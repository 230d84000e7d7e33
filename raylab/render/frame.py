"""Frame setup: everything one render needs in world space, its counters, and how it executes.

A :class:`Frame` is built once per render from the scene, its plan and its geometry: the
objects' world meshes with their GL materials (``Material.gl``) and model methods, the lights in
world space (:func:`raylab.scene.lights.resolve_lights`), the viewer, the transparency and index
tables, and the frame's own counters (hits, lights' shadow tests, the
:class:`raylab.trace.RayLog` of the rays cast). Bands get a view of it with their own counters
and timer (:meth:`Frame.for_band`), merged back at the end.

It also chooses, once, how the per-hit passes run (:class:`Execution`): the numpy statements or
their compiled twins (``render.kernels``), so no pass tests the option again.
"""

from __future__ import annotations

import copy
import sys
import threading
import weakref
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from raylab import numerics, runtime
from raylab.jit import njit
from raylab.numerics import JIT, check3, unit
from raylab.plan import face_materials, make_plan
from raylab.render import fused, shadows, spectral, surfaces, transmission
from raylab.render.geometry import exact_sphere
from raylab.render.timer import StageTimer
from raylab.scene.geometry import mesh_rise
from raylab.scene.lights import resolve_lights
from raylab.shading.dispersion import Dispersion
from raylab.trace import RayLog

__all__ = ["COMPILED", "EXECUTIONS", "FUSED", "FUSED_SUM", "NUMPY", "PASS_OWNERS", "SETUP_CACHE_SIZE", "Execution", "Frame",
           "SceneObject", "clear_setup_cache", "fill_background_compiled", "fill_background_numpy", "fill_misses"]


# ---------------------------------------------------------------------------------------
# The background under misses
# ---------------------------------------------------------------------------------------
@njit(**JIT)
def fill_misses(hit, value, out):
    """``out[~hit] = value`` ((n, 3) rows, ``value`` (3,)): the rows of hits are left for the
    shading to write, so the background is not written under every hit first."""
    check3(out)
    for i in range(hit.shape[0]):
        if not hit[i]:
            out[i, 0] = value[0]
            out[i, 1] = value[1]
            out[i, 2] = value[2]


def fill_background_numpy(hit, background, out):
    """The background in every row of ``out`` ((n, 3), or None: a new float64 array); the
    shading then overwrites the hits' rows."""
    if out is None:
        return np.broadcast_to(background, (hit.shape[0], 3)).copy()
    out[...] = background
    return out


def fill_background_compiled(hit, background, out):
    """The background under the misses only (``fill_misses``): the shading writes every hit."""
    out = np.empty((hit.shape[0], 3)) if out is None else out
    fill_misses(hit, background, out)
    return out


# ---------------------------------------------------------------------------------------
# How the per-hit passes execute
# ---------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Execution:
    """The per-hit passes of one way of running a frame (``render.kernels``). Each compiled
    pass is tested equal to its numpy statement, so the choice changes the speed, not the image
    (beyond the rounding the tests allow)."""

    name: str
    fill_background: Callable  # (hit, background, out | None) -> (n, 3) out
    shade: Callable  # (frame, hits, directions, idx, out, view) -> None: out[idx] = surface colours
    lighting: Callable  # (frame, obj, side, points, normals, wo, *, rows, normal_sign, wo_from_rays)
    face_centroids: Callable  # (vertices, faces, index) -> (m, 3) points where flat shading lights
    gouraud_terms: Callable  # (obj, hits, sel, base_v, direct_v) -> (base, direct) at the hits
    exact_points: Callable  # (analytic, p_obj, d_obj) -> points moved onto the analytic surface
    shadowed_sum: Callable  # (base, direct, visibility, out, sel) -> None
    media_after_interface: Callable  # (stacks, geom, leaving) -> (enclosing, crossed)
    refract: Callable  # (d, ng, eta) -> (bent, tir)
    shadowed_colour: Callable  # (frame, base, direct, lit, source, rows, sel, out) -> None: the shadowed sum


#: Which module owns each pass; a pass's two executions are named ``<pass>_numpy`` and
#: ``<pass>_compiled`` there (the numpy statement beside its compiled twin).
PASS_OWNERS = {
    "fill_background": __name__,
    "shade": surfaces.__name__,
    "lighting": surfaces.__name__,
    "face_centroids": surfaces.__name__,
    "gouraud_terms": surfaces.__name__,
    "exact_points": surfaces.__name__,
    "shadowed_sum": shadows.__name__,
    "media_after_interface": transmission.__name__,
    "refract": transmission.__name__,
    "shadowed_colour": shadows.__name__,
}


def _execution(name):
    return Execution(name=name, **{p: getattr(sys.modules[owner], f"{p}_{name}") for p, owner in PASS_OWNERS.items()})


NUMPY = _execution("numpy")
COMPILED = _execution("compiled")
EXECUTIONS = {e.name: e for e in (NUMPY, COMPILED)}
#: The compiled passes with the fused band pipeline's shadowed sum (:mod:`raylab.render.fused`,
#: its first step): what a covered frame runs where ``fused.covers_shading`` says no (the same image).
FUSED_SUM = replace(COMPILED, name="fused-sum", shadowed_colour=fused.shadowed_colour_fused)
#: The fused band pipeline: the Phong hits lit, shadowed and summed in one compiled call per band
#: (``fused.shade_fused``), the other shading modes' sums as in ``FUSED_SUM``: what a frame of
#: ``kernels = "compiled"`` runs where ``fused.covers`` and ``fused.covers_shading`` it (the same image).
FUSED = replace(FUSED_SUM, name="fused", shade=fused.shade_fused)


# ---------------------------------------------------------------------------------------
# The frame
# ---------------------------------------------------------------------------------------
@dataclass
class SceneObject:
    """One object as a frame shades it: world mesh, materials per side, methods, its caches."""

    vertices: np.ndarray  # world (V, 3)
    faces: np.ndarray  # (F, 3) local vertex indices
    vertex_normals: np.ndarray  # world unit (V, 3)
    face_normals: np.ndarray  # world unit (F, 3)
    object_from_world: np.ndarray
    normal_matrix: np.ndarray
    analytic: object
    shading: str
    methods: dict
    materials: tuple  # (front GLMaterial, back GLMaterial)
    transparency: tuple  # (front t, back t)
    ior: tuple  # (front, back): float or (3,) tuple
    exact_primitive: bool = False  # traced as its true sphere (hits on it are exact: trace.spheres)
    mesh_rise: float = 0.0  # exact shading: how far the mesh rises above the analytic surface (world)
    cache: dict = field(default_factory=dict)  # this frame's flat / Gouraud lighting (surfaces)


def _channel_iors(ior) -> tuple:
    """One index per RGB channel: a number thrice, three as given, a dispersion law's ``rgb()``."""
    if isinstance(ior, (int, float)):
        return (ior,) * 3
    return ior.rgb() if isinstance(ior, Dispersion) else tuple(ior)


#: Frame setups :meth:`Frame.for_scene` keeps (least recently used dropped first): the objects,
#: materials, plan and lights of a scene in world space, about 0.4 ms of a warm frame's fixed cost
#: (benchmarks/README.md, "Fixed cost per frame").
SETUP_CACHE_SIZE = 4

_setup_cache: OrderedDict = OrderedDict()  # (id(scene), id(geometry)) -> (weak scene, weak geometry, Frame)
_setup_lock = threading.Lock()


def clear_setup_cache() -> None:
    """Forget the frame setups :meth:`Frame.for_scene` keeps."""
    with _setup_lock:
        _setup_cache.clear()


#: A frame's stability counters, zeroed in each band and wavelength view and added back
#: (:meth:`Frame.add_counts`): transmitted rays stopped by max_depth (background instead),
#: refraction events (Snell, Fresnel) that were TIR, Fresnel hits past the split depth (the weaker
#: branch not cast), interface events the medium stack contradicts (transmission.continuations).
_STABILITY_COUNTERS = ("depth_limit_fallbacks", "total_internal_reflections", "fresnel_branches_cut",
                       "inconsistent_media")


class Frame:
    """Everything one render needs, in world space, plus its counters."""

    def __init__(self, scene, geometry, record_rays=None, timer=None):
        self.scene = scene
        self.timer = timer or StageTimer()  # the calling thread's
        self.plan = make_plan(scene)
        self.plan_record, self.plan_summary = self.plan.as_dict(), self.plan.summary()  # for the stats, once
        self.dtype = np.float32 if scene.render.precision == "float32" else np.float64
        self.kernels = EXECUTIONS[scene.render.kernels]  # the option's execution (FUSED per frame: _start)
        with self.timer("setup"):
            self.objects = []
            model = scene.light_model
            for obj, world in zip(scene.objects, geometry.meshes):
                front, back = face_materials(scene, obj)
                self.objects.append(
                    SceneObject(
                        vertices=world.vertices,
                        faces=world.faces,
                        vertex_normals=world.vertex_normals,
                        face_normals=world.face_normals,
                        object_from_world=world.object_from_world,
                        normal_matrix=world.normal_matrix,
                        analytic=obj.shape.analytic,
                        shading=obj.shading,
                        methods=dict(
                            specular_method=obj.specular or model.specular,
                            attenuation_method=obj.attenuation or model.attenuation,
                            spot_method=obj.spot or model.spot,
                            diffuse_method=obj.diffuse or model.diffuse,
                        ),
                        materials=(front.gl, back.gl),
                        transparency=(float(front.transparency), float(back.transparency)),
                        ior=(front.ior, back.ior),
                        exact_primitive=exact_sphere(obj),
                        mesh_rise=(mesh_rise(obj.shape.analytic, obj.shape.vertices, obj.shape.faces,
                                             np.linalg.inv(world.object_from_world))
                                   if obj.shading == "exact" else 0.0),
                    )
                )
            # per object and side (front, back): transparency t and the index of refraction per RGB
            self.transparency = np.array([o.transparency for o in self.objects], dtype=np.float64).reshape(-1, 2)
            self.sided_transparency = bool(np.any(self.transparency[:, 0] != self.transparency[:, 1]))
            self.ior_rgb = np.array(  # a float, three (Material checks it), or a law n(λ) at its C, e, F lines
                [[_channel_iors(ior) for ior in o.ior] for o in self.objects], dtype=np.float64,
            ).reshape(-1, 2, 3)
            self.dispersive = np.any(self.ior_rgb != self.ior_rgb[..., :1], axis=(1, 2))  # per object
            # per object: shadow rays leave from the vertices' tangent planes (render.shadow_origin;
            # None: from the hits), on smooth-shaded meshes (raylab.render.shadows.shadow_source)
            self.tangent_plane_objects = (
                np.array([o.shading in ("gouraud", "phong") for o in self.objects], dtype=bool)
                if scene.render.shadow_origin == "tangent-planes" else None)
            # the spectral path (raylab.render.spectral): which objects split a ray per wavelength,
            # every object's index at each wavelength, the rays those paths cast, the rows split
            self.spectral = spectral.sampling(self.plan.wavelengths) if self.plan.wavelengths else None
            names = set(self.plan.spectral_objects)
            self.spectral_objects = np.array([o.name in names for o in scene.objects], dtype=bool)
            lam = () if self.spectral is None else self.spectral.wavelengths
            self.ior_spectral = np.array(
                [[[spectral.index_at(ior, w) for w in lam] for ior in o.ior] for o in self.objects], dtype=np.float64,
            ).reshape(len(self.objects), 2, len(lam))
            self.tracer = geometry.tracer  # shared (cached between renders): never written to
            self.lights = resolve_lights(scene)
            self.active = [i for i, lp in enumerate(self.plan.lights) if lp.enabled]
            cam = scene.camera
            self.eye = np.asarray(cam.position, dtype=np.float64)
            self.backward = -cam.basis()[2]
            # GL's local viewer looks from p toward the eye-space origin, even under glOrtho (spec
            # §2.14.1: VP_e = normalize(−p_e)): not along −d when the rays are parallel
            self.view_from_eye = cam.orthographic and model.local_viewer
            self.model_ambient = np.asarray(model.ambient[:3], dtype=np.float64)
            self.background = np.asarray(scene.background, dtype=np.float64)
            self.fused_lights = fused.fused_lights(self)  # None: the fused path does not cover the scene
            self.fused_shading = fused.fused_shading(self)  # None: nor its shading step
            self._start(record_rays)

    def _start(self, record_rays):
        """This frame's own state, fresh: its counters, its ray logs, the objects' per-frame
        lighting caches (what :meth:`for_scene` must not share between frames)."""
        self.ray_log = RayLog(recording=record_rays)  # this frame's rays, shared by its bands
        self.spectral_rays = RayLog(recording=record_rays)
        self.spectral_samples = 0
        self.spectral_primary = None  # a band's list of the camera-ray rows split at their first hit
        self.lit_hits = [0] * len(self.lights)
        self.shadow_tested = [0] * len(self.lights)
        self.hits = 0
        self._zero_stability_counters()
        self.ray_threads = None  # threads per ray batch (None: the tracer's)
        if fused.covers(self):  # once per frame
            self.execution = FUSED if fused.covers_shading(self) else FUSED_SUM
        else:
            self.execution = self.kernels
        self.cache_lock = threading.Lock()
        for obj in self.objects:
            obj.cache = {}

    @classmethod
    def for_scene(cls, scene, geometry, record_rays=None, timer=None) -> "Frame":
        """``Frame(scene, geometry, ...)``, its setup paid once per scene and geometry: the last
        ``SETUP_CACHE_SIZE`` setups are kept (by identity: a Scene is frozen, and an entry holds
        weak references to the scene and the geometry, so a new object never finds an old
        entry) and copied with fresh counters, ray logs and lighting caches (:meth:`_start`)."""
        timer = timer or StageTimer()
        key = (id(scene), id(geometry))
        with _setup_lock:
            entry = _setup_cache.get(key)
            if entry is not None and entry[0]() is scene and entry[1]() is geometry:
                _setup_cache.move_to_end(key)
                template = entry[2]
            else:
                template = None
        if template is None:
            template = cls(scene, geometry, timer=timer)  # its setup seconds booked to this frame
            with _setup_lock:
                _setup_cache[key] = (weakref.ref(scene), weakref.ref(geometry), template)
                while len(_setup_cache) > SETUP_CACHE_SIZE:
                    _setup_cache.popitem(last=False)
        with timer("setup"):
            frame = copy.copy(template)
            frame.objects = [copy.copy(obj) for obj in template.objects]
            frame.timer = timer
            frame._start(record_rays)
        return frame

    def for_band(self, ray_threads=1) -> "Frame":
        """A view of this frame for bands run on the calling thread: own timer (that thread's) and
        counters; ``ray_threads`` per ray batch (1: the bands themselves run in parallel; None:
        the tracer's)."""
        band = copy.copy(self)
        band.timer = StageTimer()
        band.lit_hits = [0] * len(self.lights)
        band.shadow_tested = [0] * len(self.lights)
        band.hits = band.spectral_samples = 0
        band._zero_stability_counters()
        band.ray_threads = ray_threads
        return band

    def merge(self, band: "Frame") -> None:
        """Add a band context's counters and stage seconds (thread-seconds) into this frame."""
        for stage, seconds in band.timer.seconds.items():
            self.timer.seconds[stage] = self.timer.seconds.get(stage, 0.0) + seconds
        self.lit_hits = [a + b for a, b in zip(self.lit_hits, band.lit_hits)]
        self.shadow_tested = [a + b for a, b in zip(self.shadow_tested, band.shadow_tested)]
        self.hits += band.hits
        self.add_counts(band)
        self.spectral_samples += band.spectral_samples

    def at_wavelength(self, k: int) -> "Frame":
        """A view of this (band) frame that refracts at wavelength ``k`` of ``self.spectral``: every
        index the one at ``λ_k`` (the three channels alike, so no RGB split), no further spectral
        split, its rays logged in ``spectral_rays``, its stability counters from 0 (added back by
        :meth:`add_counts`); timer, lights' counters and caches shared."""
        view = copy.copy(self)
        view.ior_rgb = np.repeat(self.ior_spectral[:, :, k:k + 1], 3, axis=2)
        view.dispersive = np.zeros_like(self.dispersive)
        view.spectral_objects = np.zeros_like(self.spectral_objects)
        view.ray_log = self.spectral_rays
        view._zero_stability_counters()
        return view

    def _zero_stability_counters(self) -> None:
        """This view's :data:`_STABILITY_COUNTERS` from 0."""
        for name in _STABILITY_COUNTERS:
            setattr(self, name, 0)

    def add_counts(self, view: "Frame") -> None:
        """Add a band's or wavelength view's :data:`_STABILITY_COUNTERS` into this frame."""
        for name in _STABILITY_COUNTERS:
            setattr(self, name, getattr(self, name) + getattr(view, name))

    def viewer(self, points, directions=None):
        """Unit ``wo`` at ``points``: toward the ray origin (local viewer) or ``(0,0,1)``-eye."""
        if not self.scene.light_model.local_viewer:
            return np.broadcast_to(self.backward, points.shape)
        if directions is not None:
            return -unit(directions)
        return unit(self.eye - points)

    def hit_transparency(self, hits, directions, idx):
        """Transparency t of the material on the side each hit ``idx`` sees (1 = opaque)."""
        if not self.sided_transparency:  # front and back alike: the side needs no dot product
            return self.transparency[hits.geom[idx], 0]
        back = numerics.dot(directions[idx], hits.ng[idx]) > 0
        return self.transparency[hits.geom[idx], back.astype(np.int64)]


runtime.register_cache("frame setup", clear_setup_cache)
