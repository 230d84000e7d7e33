"""The renderer: runs a plan over bands of rows, through ``trace`` and ``shading``, into a Render.

Per band of pixel rows: primary rays (``camera_rays``) are cast; each hit is shaded by its
object's shading mode (flat / Gouraud / Phong / exact), each light's direct term is multiplied by
its shadow-ray visibility where that term is non-zero; transparent hits continue through the
transmission pass of the plan (blend, Snell or Fresnel). The image is the mean of the samples
of each pixel, in linear RGB.

Where lighting is evaluated, per shading mode (the course's three models plus a reference):

- ``flat``: once per face, at its centroid, with the face normal (``GL_FLAT``);
- ``gouraud``: once per vertex seen in the frame, with the vertex normals, interpolated with the
  hit's barycentrics (``GL_SMOOTH``);
- ``phong``: per hit, with the interpolated and renormalised vertex normal;
- ``exact``: per hit, on the true primitive: the hit moved along its ray onto the analytic
  surface (``shading.interpolation.exact_surface_points``), with the analytic normal there.

Shadows: visibility is a per-pixel factor multiplied into each light's direct (diffuse +
specular) term, in every mode, from a shadow ray cast at the exact hit point; the light's ambient
term is never shadowed. With shadows off (``render.shadows = false``) the image is OpenGL's
fixed-function result, and Gouraud then clamps at the vertices exactly as GL does.
"""

from __future__ import annotations

import copy
import itertools
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass, field, replace

import numba
import numpy as np

from raylab import _geometry_kernels as kernels
from raylab import _kernel_load, vectors
from raylab.plan import make_plan
from raylab.scene.camera import camera_rays
from raylab.scene_geometry import (  # SceneGeometry and clear_geometry_cache are re-exported
    SceneGeometry,
    _borrowed_geometry,
    _geometry_key,
    _transform_points,
    _unit,
    clear_geometry_cache,
)
from raylab.scene.geometry import Sphere
from raylab.shading.interpolation import NEWTON_ITERATIONS, exact_surface_points
from raylab.trace import OFFSET_GAMMA, error_bound, offset_origins

__all__ = ["Render", "SceneGeometry", "clear_geometry_cache", "count_nonfinite_pixels", "render", "resolve_lights"]

_kernel_load.install()  # numba compiler time is measured from here on (see _Timer)

#: The stage numba's one-time costs are booked to (``raylab._kernel_load``): loading or compiling a
#: kernel signature the process has not used yet, starting numba's thread pool.
KERNEL_LOAD = "kernel_load"

#: Bands per worker thread when the band height is automatic: enough to even out bands that
#: see more of the scene than others (measured on scene (a) at 512x512: 2 -> 1.4-1.7x two
#: threads over one, 4 -> 1.6-1.8x).
BANDS_PER_WORKER = 4

#: The same when the frame transmits light (blend, Snell, Fresnel): each band then pays its
#: transmission levels' per-call work, down to the last few rays, so fewer bands win (scene (b),
#: the glass sphere, on two threads, interleaved: 512² 124-130 -> 101-105 ms with 2 instead of 4,
#: 111-114 ms with 1; 1024² 388 -> 331 ms).
TRANSMISSION_BANDS_PER_WORKER = 2

#: Keep memory a frame frees for the next one instead of returning it to the system (glibc's
#: mmap and trim thresholds, process-wide, set by the first render; see ``raylab._memory``:
#: about 31,000 page faults per 1024x1024 frame without it). Set to False before rendering to
#: leave the C library's defaults alone.
KEEP_FREED_MEMORY = True

#: Fewest rays in a band when the band height is automatic: a band's Python work holds the GIL,
#: and two workers on tiny bands wait on each other's (a 64x64 frame took 15 ms on two threads in
#: bands of 512 rays, 3.4 ms on one).
MIN_BAND_RAYS = 16384

#: One sample per pixel and no transmission: hits are shaded straight into the float32 image
#: rows (each colour rounded once, as copying the float64 buffer into the image rounds it), which
#: saves a float64 colour buffer and its copy per band (4-10% of a scene (a) frame, measured
#: interleaved). False sends them through the float64 buffer (tests compare the two).
_SHADE_INTO_IMAGE = True

#: With compiled kernels, the Phong hits of every object side of a band are lit in one call, and
#: the flat and shadowed Gouraud ones looked up side by side; each batch casts its shadow rays
#: together (``_shade_phong_groups``, ``_shade_cached_groups``). False shades them object by object
#: (tests compare the two).
_BATCH_GROUPS = True


@dataclass
class Render:
    """A rendered frame: linear RGB image, auxiliary buffers and statistics.

    ``image`` is (H, W, 3) float32 linear RGB; ``depth`` (H, W) is the primary hit distance
    of each pixel's first sample (inf on a miss); ``object_id`` (H, W) its object index (−1 on a
    miss); ``stats`` is a JSON-serialisable dict (rays per kind, hits, lights, plan), and:

    - ``seconds``: wall-clock seconds per stage on the frame's critical path, ``other`` and
      ``total`` included, so that the stages add up to ``total`` (a report's stage bars must add
      up to the frame they show). The calling thread's stages outside the bands (``setup``: frame
      set-up and the BVH build), plus the bands' stages: all of them where bands run one after the
      other, those of the worker that finished last where they run in parallel (that worker ends
      the band phase). ``kernel_load``: numba's one-time costs (a kernel signature loaded from its
      cache or compiled for the first time in the process, its thread pool started), taken out of
      whichever stage they fell in; always present, 0.0 on a warm frame. ``other`` = ``total`` −
      the stages: time between stages (hand-offs, buffer copies, statistics).
    - ``thread_seconds``: the same stages (no ``other``, no ``total``) summed over every thread
      that ran them: CPU-side thread-seconds, more than ``total`` when bands run in parallel.
    - ``stability``: counted, never assumed. ``nonfinite_pixels``: pixels with a NaN or infinite
      channel (a frame with any raises, so 0 in a returned Render); ``depth_limit_fallbacks``:
      transmitted rays (one per sample, and per channel path through dispersive glass) stopped by
      ``render.max_depth``, the background standing in for what lies behind;
      ``total_internal_reflections``: refraction events (Snell, Fresnel) that were total internal
      reflection.
    - ``plan_summary``: the plan in one line (``Plan.summary``).
    """

    image: np.ndarray
    depth: np.ndarray
    object_id: np.ndarray
    stats: dict = field(default_factory=dict)
    tracer: object = None


# ---------------------------------------------------------------------------------------
# Frame setup
# ---------------------------------------------------------------------------------------
def resolve_lights(scene):
    """World-space ``GLLight`` of every light, following its attachment.

    GL transforms ``GL_POSITION`` by the modelview matrix current at ``glLight`` time (and
    ``GL_SPOT_DIRECTION`` by its upper 3x3): ``attach = "camera"`` means eye space (the light
    moves with the viewer), ``"object:NAME"`` that object's space, ``"world"`` the world.
    """
    by_name = {o.name: o for o in scene.objects}
    world = []
    for light in scene.lights:
        if light.attach == "world":
            matrix = np.eye(4)
        elif light.attach == "camera":
            matrix = scene.camera.world_from_eye()
        else:
            matrix = by_name[light.attach.removeprefix("object:")].world_from_object
        gl = light.gl
        position = matrix @ np.asarray(gl.position, dtype=np.float64)
        if gl.position[3] != 0.0:
            position = np.append(position[:3] / position[3], 1.0)
        direction = matrix[:3, :3] @ np.asarray(gl.spot_direction, dtype=np.float64)
        world.append(replace(gl, position=tuple(position), spot_direction=tuple(_unit(direction))))
    return world


@dataclass
class _Object:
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
    cache: dict = field(default_factory=dict)


class _Timer:
    """Exclusive seconds per stage on one thread: time spent in a nested stage is not counted in the
    outer one, and time spent in numba's compiler (``_kernel_load.compiler_clock``) is booked to
    ``KERNEL_LOAD``, whether it falls in a stage or between stages, never to the stage around it.
    Time between stages is not booked (the frame's "other"). One timer per thread: the compiler
    clock it reads is the calling thread's."""

    def __init__(self):
        self.seconds: dict[str, float] = {}
        self._stack: list[str] = []
        self._since = time.perf_counter()  # the last mark
        self._clock = _kernel_load.compiler_clock()  # this thread's
        self._compiler = self._clock[0]

    def _mark(self):
        """Book the time since the last mark: numba's compiler seconds to KERNEL_LOAD, the rest to
        the running stage (none between stages)."""
        now, compiler = time.perf_counter(), self._clock[0]
        loading = compiler - self._compiler
        if self._stack:
            self.seconds[self._stack[-1]] = self.seconds.get(self._stack[-1], 0.0) + (now - self._since - loading)
        if loading:
            self.seconds[KERNEL_LOAD] = self.seconds.get(KERNEL_LOAD, 0.0) + loading
        self._since, self._compiler = now, compiler

    @contextmanager
    def __call__(self, stage):
        self._mark()
        self._stack.append(stage)
        try:
            yield
        finally:
            self._mark()
            self._stack.pop()

    @contextmanager
    def lent(self):
        """Other timers time this thread meanwhile (the band contexts): what they book is not
        booked here again."""
        self._mark()
        try:
            yield
        finally:
            self._since, self._compiler = time.perf_counter(), self._clock[0]


class _Frame:
    """Everything one render needs, in world space, plus its counters."""

    def __init__(self, scene, geometry, record_rays=None, timer=None):
        self.scene = scene
        self.timer = timer or _Timer()  # the calling thread's
        self.plan = make_plan(scene)
        self.dtype = np.float32 if scene.render.precision == "float32" else np.float64
        with self.timer("setup"):
            self.objects = []
            model = scene.light_model
            for obj, world in zip(scene.objects, geometry.meshes):
                front, back = obj.material, obj.back_material
                self.objects.append(
                    _Object(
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
                        ),
                        materials=(self._gl_material(front), self._gl_material(back)),
                        transparency=(float(front.transparency), float(back.transparency)),
                        ior=(front.ior, back.ior),
                    )
                )
            # per object and side (front, back): transparency t and the index of refraction per RGB
            self.transparency = np.array([o.transparency for o in self.objects], dtype=np.float64).reshape(-1, 2)
            self.sided_transparency = bool(np.any(self.transparency[:, 0] != self.transparency[:, 1]))
            self.ior_rgb = np.array(  # an ior is a float or three (Material checks it); no numpy per object
                [[(ior,) * 3 if isinstance(ior, (int, float)) else tuple(ior) for ior in o.ior] for o in self.objects],
                dtype=np.float64,
            ).reshape(-1, 2, 3)
            self.dispersive = np.any(self.ior_rgb != self.ior_rgb[..., :1], axis=(1, 2))  # per object
            self.tracer = geometry.tracer
            self.tracer.rays = {}
            self.tracer.recording = record_rays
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
            self.lit_hits = [0] * len(self.lights)
            self.shadow_tested = [0] * len(self.lights)
            self.hits = 0
            self.depth_limit_fallbacks = 0  # transmitted rays stopped by max_depth (background instead)
            self.total_internal_reflections = 0  # refraction events (Snell, Fresnel) that were TIR
            self.ray_threads = None  # threads per ray batch (None: the tracer's)
            self.cache_lock = threading.Lock()

    def for_band(self, ray_threads=1) -> "_Frame":
        """A view of this frame for bands run on the calling thread: own timer (that thread's) and
        counters; ``ray_threads`` per ray batch (1: the bands themselves run in parallel; None:
        the tracer's)."""
        band = copy.copy(self)
        band.timer = _Timer()
        band.lit_hits = [0] * len(self.lights)
        band.shadow_tested = [0] * len(self.lights)
        band.hits = band.depth_limit_fallbacks = band.total_internal_reflections = 0
        band.ray_threads = ray_threads
        return band

    def merge(self, band: "_Frame") -> None:
        """Add a band context's counters and stage seconds (thread-seconds) into this frame."""
        for stage, seconds in band.timer.seconds.items():
            self.timer.seconds[stage] = self.timer.seconds.get(stage, 0.0) + seconds
        self.lit_hits = [a + b for a, b in zip(self.lit_hits, band.lit_hits)]
        self.shadow_tested = [a + b for a, b in zip(self.shadow_tested, band.shadow_tested)]
        self.hits += band.hits
        self.depth_limit_fallbacks += band.depth_limit_fallbacks
        self.total_internal_reflections += band.total_internal_reflections

    def _gl_material(self, material):
        gl = material.to_gl()
        if not self.plan.specular:
            gl = replace(gl, specular=(0.0, 0.0, 0.0, gl.specular[3]))
        return gl

    # -- viewer --------------------------------------------------------------------------
    def viewer(self, points, directions=None):
        """Unit ``wo`` at ``points``: toward the ray origin (local viewer) or ``(0,0,1)``-eye."""
        if not self.scene.light_model.local_viewer:
            return np.broadcast_to(self.backward, points.shape)
        if directions is not None:
            return -_unit(directions)
        return _unit(self.eye - points)


# ---------------------------------------------------------------------------------------
# Lighting at points
# ---------------------------------------------------------------------------------------
def _base_colour(frame, obj, side):
    """``e_cm + a_cs · a_cm`` of one object side (3,) float64, computed once per frame."""
    key = ("base", side)
    if key not in obj.cache:
        mat = obj.materials[side]
        obj.cache[key] = np.asarray(mat.emission[:3]) + frame.model_ambient * np.asarray(mat.ambient[:3])
    return obj.cache[key]


def _lighting(frame, obj, side, points, normals, wo, *, rows=None, normal_sign=1.0, wo_from_rays=False):
    """Unshadowed lighting at ``points[rows]`` (all points by default), every active light.

    ``normals`` (m, 3): unit normals of the points lit, used as ``normal_sign · normals``;
    ``wo``: (3,) or one row per point, indexed like ``points``; with ``wo_from_rays`` it holds
    ray directions and the viewer direction is ``−unit(direction)``.

    Returns ``(base, direct, lit)``: ``base`` (m, 3) float64, the emission, the scene ambient
    and every light's ambient term; ``direct`` (L, m, 3) each light's diffuse + specular term in
    the shading precision (``render.precision``); ``lit`` (L, m) where a channel of ``direct``
    is > 0 (where a shadow ray can change the colour).

    ``render.kernels = "compiled"`` runs the numba kernel (``shading.kernels.lighting_compiled``),
    tested equal to the numpy model functions (``shading.opengl.light_terms``) that ``"numpy"``
    runs here light by light.
    """
    lights = [frame.lights[li] for li in frame.active]
    material = obj.materials[side]
    base_colour = _base_colour(frame, obj, side)
    if frame.scene.render.kernels == "compiled":
        from raylab.shading.kernels import lighting_compiled

        return lighting_compiled(points, normals, wo, lights, material, base_colour, dtype=frame.dtype, rows=rows,
                                 normal_sign=normal_sign, wo_from_rays=wo_from_rays, **obj.methods)
    from raylab.shading.opengl import light_terms

    wo = np.asarray(wo, dtype=np.float64)
    if rows is not None:
        points = points[rows]
        wo = wo[rows] if wo.ndim == 2 else wo
    if wo_from_rays:
        wo = -_unit(wo)
    dt = frame.dtype
    p, n = points.astype(dt), (normal_sign * normals).astype(dt)
    wo = np.broadcast_to(wo, p.shape).astype(dt)
    base = np.broadcast_to(base_colour, p.shape).copy()
    direct = np.empty((len(lights),) + p.shape, dtype=dt)
    for k, light in enumerate(lights):
        amb, dif, spe = light_terms(p, n, wo, light, material, **obj.methods)
        base += amb
        direct[k] = dif + spe
    return base, direct, vectors.any_positive(direct)


def _cached_lighting(frame, obj, side, kind, seen):
    """Per-vertex (Gouraud) or per-face (flat) lighting, computed once per frame for what is seen
    (``seen``: vertex or face indices, any shape, repeats allowed)."""
    with frame.cache_lock:
        return _cached_lighting_locked(frame, obj, side, kind, seen)


def _cached_lighting_locked(frame, obj, side, kind, seen):
    todo, points, normals = _cache_todo(frame, obj, side, kind, seen)
    if todo.size:
        b, d, _ = _lighting(frame, obj, side, points, normals, frame.viewer(points))
        _cache_fill(obj, side, kind, todo, b, d)
    return obj.cache[(kind, side)][1:]


def _cache_todo(frame, obj, side, kind, seen):
    """The vertices or faces of ``seen`` not lit yet this frame (sorted, each once, as np.unique
    would give them, without a sort), with the points and signed normals to light them at."""
    key = (kind, side)
    count = obj.vertices.shape[0] if kind == "vertex" else obj.faces.shape[0]
    if key not in obj.cache:
        obj.cache[key] = (
            np.zeros(count, bool),
            np.zeros((count, 3)),
            np.zeros((len(frame.active), count, 3)),
        )
    done = obj.cache[key][0]
    wanted = np.zeros(count, bool)
    wanted[seen.ravel()] = True
    todo = np.flatnonzero(wanted & ~done)
    if not todo.size:
        return todo, None, None
    sign = -1.0 if (side == 1 and frame.scene.light_model.two_side) else 1.0
    if kind == "vertex":
        points = obj.vertices[todo]
        normals = sign * obj.vertex_normals[todo]
    elif frame.scene.render.kernels == "compiled":
        points = np.empty((todo.size, 3))
        kernels.face_centroids(obj.vertices, obj.faces, todo, points)
        normals = sign * obj.face_normals[todo]
    else:
        points = obj.vertices[obj.faces[todo]].mean(axis=1)
        normals = sign * obj.face_normals[todo]
    return todo, points, normals


def _cache_fill(obj, side, kind, todo, base, direct):
    done, base_all, direct_all = obj.cache[(kind, side)]
    base_all[todo] = base
    direct_all[:, todo] = direct
    done[todo] = True


def _cached_lighting_many(frame, requests):
    """``_cached_lighting`` of several ``(object, side, kind, seen)`` at once (compiled kernels):
    what no request has lit yet, every object's points in one ``lighting_compiled_groups`` call,
    bit for bit what the calls one by one give. Returns each request's ``(base, direct)``."""
    from raylab.shading.kernels import LightingGroup, lighting_compiled_groups

    with frame.cache_lock:
        pending = [(obj, side, kind, *_cache_todo(frame, obj, side, kind, seen)) for obj, side, kind, seen in requests]
        pending = [p for p in pending if p[3].size]
        if pending:
            points = np.concatenate([p[4] for p in pending])
            runs = [LightingGroup(todo.size, obj.materials[side], tuple(_base_colour(frame, obj, side)), 1.0,
                                  **obj.methods) for obj, side, kind, todo, _, _ in pending]
            base, direct, _ = lighting_compiled_groups(
                points, np.concatenate([p[5] for p in pending]), frame.viewer(points),
                [frame.lights[li] for li in frame.active], runs, dtype=frame.dtype)
            lo = 0
            for obj, side, kind, todo, _, _ in pending:
                _cache_fill(obj, side, kind, todo, base[lo:lo + todo.size], direct[:, lo:lo + todo.size])
                lo += todo.size
        return [obj.cache[(kind, side)][1:] for obj, side, kind, _ in requests]


def _shadow_visibility(frame, points, ng, error, light, index):
    """Visibility in [0, 1] of ``light`` from the points ``index`` (1: unoccluded), (m,): float64,
    or bool (True: unoccluded) in a scene without transparent objects.

    Opaque occluders block the light; each transparent surface crossed (t < 1) scales it by
    ``1 − t``, so a closed glass object passes ``(1 − t)²`` (entering and leaving), the same rule
    in every transmission mode. Origins are pushed past the hit's error bound
    along ``ng``, on the light's side; the ray stops short of a positional light by the light
    position's own error bound.
    """
    position = np.asarray(light.position[:3], dtype=np.float64)
    if light.position[3] == 0.0:
        points, ng, error = points[index], ng[index], error[index]
        directions = np.broadcast_to(_unit(position), points.shape)
        origins = offset_origins(points, ng, directions, error)
        tfar = np.full(points.shape[0], np.inf)
    else:  # compiled: origins pushed past the error bound, stopping short of the light
        n = index.shape[0]
        # float32 origins where only Embree reads them (it casts float32: the same rounding, half the
        # memory); the walk through transparent occluders continues from them in float64
        origins = np.empty((n, 3), np.float64 if frame.plan.transparent_objects else np.float32)
        directions, tfar = np.empty((n, 3), np.float32), np.empty(n, np.float32)
        kernels.shadow_rays(np.ascontiguousarray(points), np.ascontiguousarray(ng), np.ascontiguousarray(error),
                            np.asarray(index, dtype=np.int64), position, max(abs(float(x)) for x in position),
                            OFFSET_GAMMA, origins, directions, tfar)
    occluded = frame.tracer.occluded(origins, directions, tfar=tfar, kind="shadow", threads=frame.ray_threads)
    if not frame.plan.transparent_objects:
        return ~occluded
    # only segments that meet something are walked surface by surface (an any-hit query first)
    vis = np.ones(occluded.shape[0])
    blocked = np.flatnonzero(occluded)
    if blocked.size:
        vis[blocked] = _transmitted_visibility(frame, origins[blocked], directions[blocked],
                                               np.asarray(tfar)[blocked])
    return vis


def _transmitted_visibility(frame, origins, directions, tfar):
    """Shadow rays through transparent surfaces: visibility ∏ (1 − t_k) over the surfaces crossed,
    0 past an opaque one or past ``max_depth + 1`` transparent surfaces.

    The rays still walking are kept compacted (``who``: their rows), so each step gathers only
    the rays that crossed a transparent surface.
    """
    vis = np.ones(origins.shape[0])
    who = np.arange(origins.shape[0])
    o = np.asarray(origins, dtype=np.float64)
    d = directions
    remaining = np.asarray(tfar, dtype=np.float64)
    for _ in range(frame.scene.render.max_depth + 1):
        if who.size == 0:
            break
        hits = frame.tracer.intersect(o, d, tfar=remaining, kind="shadow", threads=frame.ray_threads)
        idx = np.flatnonzero(hits.hit)
        t_obj = _hit_transparency(frame, hits, d, idx)
        vis[who[idx]] *= 1.0 - t_obj
        keep = idx[t_obj < 1.0]
        keep = keep[vis[who[keep]] > 0]
        d = d[keep]
        new_o = offset_origins(hits.position[keep], hits.ng[keep], d, hits.error[keep])
        travelled = np.einsum("ij,ij->i", new_o - o[keep], d) / np.einsum("ij,ij->i", d, d)
        o, remaining, who = new_o, remaining[keep] - travelled, who[keep]
    else:
        vis[who] = 0.0  # depth limit reached inside a chain of transparent occluders
    return vis


def _hit_transparency(frame, hits, directions, idx):
    """Transparency t of the material on the side each hit ``idx`` sees (1 = opaque)."""
    if not frame.sided_transparency:  # front and back alike: the side needs no dot product
        return frame.transparency[hits.geom[idx], 0]
    back = vectors.dot(directions[idx], hits.ng[idx]) > 0
    return frame.transparency[hits.geom[idx], back.astype(np.int64)]


# ---------------------------------------------------------------------------------------
# Shading hits
# ---------------------------------------------------------------------------------------
def _shade(frame, hits, directions, idx, out, view=None):
    """Surface colour I_t (clamped lighting) of hits ``idx``, written to ``out[idx]`` (float64, or
    the float32 image rows), object by object and side by side."""
    two_side = frame.scene.light_model.two_side
    if frame.scene.render.kernels == "compiled":  # one pass, without the GIL (a counting sort)
        order = np.empty(idx.size, np.int64)
        starts = np.empty(2 * len(frame.objects) + 1, np.int64)
        kernels.group_hits(idx, hits.geom, len(frame.objects), two_side, np.ascontiguousarray(directions),
                           hits.ng, order, starts)
        phong, cached = [], []  # batched: Phong's terms come in the shading dtype, the caches' in float64
        shadows = any(frame.plan.lights[li].shadows for li in frame.active)
        for group in np.flatnonzero(starts[1:] > starts[:-1]):
            oi, side = divmod(int(group), 2)
            obj, rows = frame.objects[oi], order[starts[group]:starts[group + 1]]
            if obj.shading == "phong" and _BATCH_GROUPS:
                phong.append((obj, side, rows))
            elif (obj.shading == "flat" or (obj.shading == "gouraud" and shadows)) and _BATCH_GROUPS:
                cached.append((obj, side, rows))
            else:
                _shade_object(frame, obj, side, hits, directions, rows, out, view)
        if phong:
            _shade_phong_groups(frame, hits, directions, phong, out, view)
        if cached:
            _shade_cached_groups(frame, hits, cached, out)
        return
    geom = hits.geom[idx]  # the numpy statement
    back_facing = vectors.dot(directions[idx], hits.ng[idx]) > 0 if two_side else None
    for oi in np.flatnonzero(np.bincount(geom, minlength=len(frame.objects))):
        obj = frame.objects[oi]
        in_obj = geom == oi
        for side in (0, 1):
            if two_side:
                sel = np.flatnonzero(in_obj & (back_facing == bool(side)))
            elif side == 0:
                sel = np.flatnonzero(in_obj)
            else:
                continue
            if sel.size:
                _shade_object(frame, obj, side, hits, directions, idx[sel], out, view)


def _shade_phong_groups(frame, hits, directions, groups, out, view=None):
    """Phong hits of several object sides (``groups``: (object, side, rows)) lit in one compiled
    call, their shadow rays cast in one batch per light: what ``_shade_object`` gives group by
    group, bit for bit, without its per-object calls (a frame of 59 objects made ~70 per band)."""
    from raylab.shading.kernels import LightingGroup, lighting_compiled_groups

    two_side = frame.scene.light_model.two_side
    local_viewer = frame.scene.light_model.local_viewer
    sel = groups[0][2] if len(groups) == 1 else np.concatenate([rows for _, _, rows in groups])
    normals = frame.tracer.shading_normals(hits, sel)
    runs = [LightingGroup(rows.size, obj.materials[side], tuple(_base_colour(frame, obj, side)),
                          -1.0 if (side == 1 and two_side) else 1.0, **obj.methods) for obj, side, rows in groups]
    base, direct, lit = lighting_compiled_groups(
        hits.position, normals, (directions if view is None else view) if local_viewer else frame.backward,
        [frame.lights[li] for li in frame.active], runs, dtype=frame.dtype, rows=sel, wo_from_rays=local_viewer)
    _shadowed_colour(frame, base, direct, lit, (hits.position, hits.ng, hits.error), sel, sel, out)


def _barycentric_weights(hits, sel):
    """(m, 3) weights ``(1 − u − v, u, v)`` of the hits ``sel`` for their face's three vertices."""
    return np.stack([1 - hits.u[sel] - hits.v[sel], hits.u[sel], hits.v[sel]], axis=1)


def _shade_object(frame, obj, side, hits, directions, sel, out, view=None):
    """Colour of the hits ``sel`` of one object side, written to ``out[sel]``; ``view`` (n, 3):
    the local viewer's rays (``p − eye``) where they are not ``directions`` (``_radiance``)."""
    sign = -1.0 if (side == 1 and frame.scene.light_model.two_side) else 1.0
    shadows = [frame.plan.lights[li].shadows for li in frame.active]  # gouraud without any: GL's order
    local_viewer = frame.scene.light_model.local_viewer
    # shadow rays leave from ``source`` (points, geometric normals, error bounds) at rows ``rows``
    source, rows = (hits.position, hits.ng, hits.error), sel
    if obj.shading == "phong":
        normals = frame.tracer.shading_normals(hits, sel)
        base, direct, lit = _lighting(frame, obj, side, hits.position, normals,
                                      (directions if view is None else view) if local_viewer else frame.backward, rows=sel,
                                      normal_sign=sign, wo_from_rays=local_viewer)
    elif obj.shading == "exact":  # on the true primitive: the analytic point along the ray, its normal
        p_obj = _transform_points(obj.object_from_world, hits.position[sel])
        d_obj = directions[sel] @ obj.object_from_world[:3, :3].T
        if frame.scene.render.kernels == "compiled" and isinstance(obj.analytic, Sphere):
            refined = np.empty_like(p_obj)
            kernels.sphere_surface_points(p_obj, np.ascontiguousarray(d_obj), float(obj.analytic.radius),
                                          NEWTON_ITERATIONS, refined)
            p_obj = refined
        else:
            p_obj = exact_surface_points(obj.analytic, p_obj, d_obj)
        points = _transform_points(np.linalg.inv(obj.object_from_world), p_obj)
        normals = _unit(obj.analytic.normal(p_obj).astype(np.float64) @ obj.normal_matrix.T)
        # shadow rays leave the true surface too (the inscribed mesh would shadow its own facets)
        source = (points, normals, error_bound(points, hits.error[sel] / OFFSET_GAMMA))
        rows = np.arange(sel.size)
        base, direct, lit = _lighting(frame, obj, side, points, normals,
                                      (directions[sel] if view is None else points - frame.eye) if local_viewer
                                      else frame.backward,
                                      normal_sign=sign, wo_from_rays=local_viewer)
    elif obj.shading == "gouraud" and not any(shadows):  # GL: clamp at the vertices, then interpolate
        tri = obj.faces[hits.prim[sel]]
        base_v, direct_v = _cached_lighting(frame, obj, side, "vertex", tri)
        colour_v = np.clip(base_v + direct_v.sum(axis=0), 0.0, 1.0)
        out[sel] = np.einsum("nkc,nk->nc", colour_v[tri], _barycentric_weights(hits, sel))
        return
    else:  # flat, or gouraud with shadows
        base, direct, lit = _cached_terms(frame, obj, side, hits, sel)
    _shadowed_colour(frame, base, direct, lit, source, rows, sel, out)


def _cache_request(obj, side, hits, sel):
    """What flat or Gouraud shading of the hits ``sel`` needs lit: ``(object, side, kind, seen)``."""
    if obj.shading == "gouraud":
        return obj, side, "vertex", obj.faces[hits.prim[sel]]
    return obj, side, "face", hits.prim[sel].astype(np.int64)


def _cached_terms(frame, obj, side, hits, sel, cached=None):
    """Flat or Gouraud ``(base, direct, lit)`` at the hits ``sel``: the per-face or per-vertex
    lighting (``_cached_lighting``, or ``cached`` when given) looked up or interpolated with the
    hits' barycentrics."""
    if obj.shading == "gouraud":
        tri = obj.faces[hits.prim[sel]]
        base_v, direct_v = cached or _cached_lighting(frame, obj, side, "vertex", tri)
        if frame.scene.render.kernels == "compiled":  # the sums below, without the (m, 3, 3) temporaries
            base = np.empty((sel.size, 3))
            direct = np.empty((len(direct_v), sel.size, 3))
            for k, values in enumerate((base_v, *direct_v)):
                kernels.barycentric_rows(values, obj.faces, hits.prim, hits.u, hits.v, sel,
                                         base if k == 0 else direct[k - 1])
        else:
            w = _barycentric_weights(hits, sel)[:, :, None]
            base = np.sum(base_v[tri] * w, axis=1)
            direct = np.stack([np.sum(dv[tri] * w, axis=1) for dv in direct_v]) if len(direct_v) else \
                np.empty((0, sel.size, 3))
    else:  # flat
        local_face = hits.prim[sel].astype(np.int64)
        base_f, direct_f = cached or _cached_lighting(frame, obj, side, "face", local_face)
        base = base_f[local_face]
        direct = direct_f[:, local_face]
    return base, direct, vectors.any_positive(direct)


def _shade_cached_groups(frame, hits, groups, out):
    """Flat and shadowed Gouraud hits of several object sides (``groups``: (object, side, rows)):
    each side's cached terms, then one shadowed sum, with one batch of shadow rays per light."""
    cached = _cached_lighting_many(frame, [_cache_request(obj, side, hits, rows) for obj, side, rows in groups])
    terms = [_cached_terms(frame, obj, side, hits, rows, lit) for (obj, side, rows), lit in zip(groups, cached)]
    sel = np.concatenate([rows for _, _, rows in groups])
    base = np.concatenate([t[0] for t in terms])
    direct = np.concatenate([t[1] for t in terms], axis=1)
    lit = np.concatenate([t[2] for t in terms], axis=1)
    _shadowed_colour(frame, base, direct, lit, (hits.position, hits.ng, hits.error), sel, sel, out)


def _shadowed_colour(frame, base, direct, lit, source, rows, sel, out):
    """``out[sel] = clip(base + Σ_l v_l · direct_l, 0, 1)``: each light's direct term times its
    shadow visibility, from shadow rays cast at ``source`` (points, geometric normals, error
    bounds) rows ``rows`` where the term can light (``lit``)."""
    shadows = [frame.plan.lights[li].shadows for li in frame.active]
    visibility = np.ones(direct.shape[:2], dtype=direct.dtype)
    for k, li in enumerate(frame.active):
        if shadows[k]:
            need = np.flatnonzero(lit[k])
            frame.shadow_tested[li] += need.size
            if need.size:
                with frame.timer("shadow"):
                    vis = _shadow_visibility(frame, *source, frame.lights[li], rows[need])
                kernels.put_rows(vis, need, visibility[k])  # visibility[k, need] = vis, without the GIL
                frame.lit_hits[li] += int(np.count_nonzero(vis))
        else:
            frame.lit_hits[li] += int(np.count_nonzero(lit[k]))
    if frame.scene.render.kernels == "compiled":
        from raylab.shading.kernels import shadowed_sum_compiled

        shadowed_sum_compiled(base, direct, visibility, out, sel)
        return
    colour = base  # the numpy statement: clip(base + Σ_l v_l · direct_l, 0, 1), v_l · direct_l in its dtype
    for k in range(direct.shape[0]):
        colour = colour + direct[k] * visibility[k][:, None]
    out[sel] = np.clip(colour, 0.0, 1.0)


# ---------------------------------------------------------------------------------------
# Radiance along rays (surface colour + transmission)
# ---------------------------------------------------------------------------------------
def _radiance(frame, directions, hits, depth, channel=None, media=None, out=None):
    """Colour seen along rays with closest ``hits``: background on a miss, else the blend.

    ``out``: an (n, 3) array to write the colours into (the image's rows, float32, where the
    frame has one sample per pixel and no transmission: the colours are rounded once, as the
    float64 buffer would be when copied into the image); a new float64 array by default.
    """
    n = directions.shape[0]
    if frame.scene.render.kernels == "compiled":  # the background under the misses only: _shade writes every hit
        out = np.empty((n, 3)) if out is None else out
        kernels.fill_misses(hits.hit, frame.background, out)
    elif out is None:
        out = np.broadcast_to(frame.background, (n, 3)).copy()
    else:
        out[...] = frame.background
    idx = np.flatnonzero(hits.hit)
    frame.hits += idx.size if depth == 0 else 0
    if idx.size == 0:
        return out
    with frame.timer("shading"):
        # primary hits of an orthographic camera see a local viewer at the eye, not along -d
        _shade(frame, hits, directions, idx, out, hits.position - frame.eye if depth == 0 and frame.view_from_eye else None)
    if frame.plan.transmission is None:
        return out
    t = _hit_transparency(frame, hits, directions, idx)
    through = np.flatnonzero(t < 1.0)
    if through.size == 0:
        return out
    if depth >= frame.plan.max_depth:
        behind = np.broadcast_to(frame.background, (through.size, 3))  # documented fallback
        frame.depth_limit_fallbacks += through.size
    else:
        with frame.timer("transmission"):
            from raylab.transmission import transmitted

            behind = transmitted(frame, hits, directions, idx[through], depth, channel, media)
    tt = t[through][:, None]
    out[idx[through]] = tt * out[idx[through]] + (1.0 - tt) * behind  # out[idx] holds the surface colour
    return out


# ---------------------------------------------------------------------------------------
# Entry point
# ---------------------------------------------------------------------------------------
def count_nonfinite_pixels(image) -> int:
    """Pixels of ``image`` (..., channels) with a NaN or infinite channel, counted exactly (one
    pass to see whether any value is non-finite; the per-pixel count only then)."""
    image = np.asarray(image)
    finite = np.isfinite(image)
    if finite.all():
        return 0
    return int(np.count_nonzero(~finite.all(axis=-1)))


def _stage_order(seconds):
    """Stage seconds with ``KERNEL_LOAD`` last and always present (0.0 when nothing was loaded)."""
    out = {stage: value for stage, value in seconds.items() if stage != KERNEL_LOAD}
    out[KERNEL_LOAD] = seconds.get(KERNEL_LOAD, 0.0)
    return out


def render(scene, *, threads=None, backend=None, geometry=None, record_rays=None, keep_tracer=False) -> Render:
    """Render ``scene`` (a :class:`raylab.config.Scene`) and return a :class:`Render`.

    ``geometry``: a :class:`SceneGeometry` of the same objects, to reuse its Embree scene
    (then ``threads`` and ``backend`` are the geometry's); ``record_rays``: a list that receives
    every ray batch cast (see ``Tracer.recording``); ``keep_tracer``: keep the Embree scene open in
    ``Render.tracer`` (benchmarks re-cast the recorded rays; that scene is built for this call
    and never cached). Without ``geometry``, the Embree scene of the same objects (same shapes,
    transforms, threads and backend) is reused from the last renders
    (``raylab.scene_geometry.GEOMETRY_CACHE_SIZE``);
    ``stats["geometry"]`` says whether it was built or reused, and the build seconds.
    """
    start = time.perf_counter()
    timer = _Timer()  # this thread's stages, from the frame's start
    if KEEP_FREED_MEMORY:
        from raylab._memory import keep_freed_memory

        keep_freed_memory()
    if not _kernel_load.threads_started():
        with timer(KERNEL_LOAD):
            _kernel_load.start_threads()
    options = scene.render
    threads = threads or options.threads or None
    numba.set_num_threads(min(threads or numba.config.NUMBA_NUM_THREADS, numba.config.NUMBA_NUM_THREADS))
    backend = backend or options.backend
    if geometry is not None:
        if geometry.key != _geometry_key(scene):
            raise ValueError("render(geometry=...) was built for other objects or transforms")
        return _render(scene, geometry, timer, start, "given", 0.0, record_rays, keep_tracer)
    building = time.perf_counter()
    if keep_tracer:  # the caller closes a kept tracer: never a cached one
        with timer("setup"):
            geometry = SceneGeometry(scene, threads=threads, backend=backend)
        return _render(scene, geometry, timer, start, "built", time.perf_counter() - building, record_rays,
                       keep_tracer)
    with ExitStack() as borrowed:
        with timer("setup"):  # the BVH build, or the geometry cache's look-up
            geometry, cached = borrowed.enter_context(_borrowed_geometry(scene, threads, backend))
        build_seconds = 0.0 if cached else time.perf_counter() - building
        return _render(scene, geometry, timer, start, "cached" if cached else "built", build_seconds, record_rays,
                       False)


_band_pools: dict = {}
_band_pools_lock = threading.Lock()


def _band_pool(workers):
    """The thread pool bands run on, one per worker count, kept for the process (starting two
    threads per frame cost 3-4 ms)."""
    with _band_pools_lock:
        if workers not in _band_pools:
            _band_pools[workers] = ThreadPoolExecutor(workers, thread_name_prefix="raylab-band")
        return _band_pools[workers]


def _render(scene, geometry, timer, start, source, build_seconds, record_rays, keep_tracer) -> Render:
    """:func:`render` once the geometry is chosen (``source``: built, cached or given); ``timer``:
    the calling thread's, running since ``start`` (the build is in its "setup")."""
    options = scene.render
    frame = _Frame(scene, geometry, record_rays, timer)
    cam = scene.camera
    image = np.zeros((cam.height, cam.width, 3), dtype=np.float32)
    depth = np.full((cam.height, cam.width), np.inf, dtype=np.float32)
    object_id = np.full((cam.height, cam.width), -1, dtype=np.int32)
    band = options.band_rows or (1 << 17) // (cam.width * cam.spp)
    workers = frame.tracer.threads
    if workers > 1 and not options.band_rows:  # at least BANDS_PER_WORKER bands per worker
        per_worker = BANDS_PER_WORKER if frame.plan.transmission is None else TRANSMISSION_BANDS_PER_WORKER
        band = min(band, -(-cam.height // (per_worker * workers)))
        band = max(band, -(-MIN_BAND_RAYS // (cam.width * cam.spp)))  # but none too small
    band = max(4, band - band % 4)  # whole 4x4 packet tiles
    bands = [slice(row, min(row + band, cam.height)) for row in range(0, cam.height, band)]

    def run(rows, ctx):
        with ctx.timer("camera"):
            eye, dirs = camera_rays(cam, rows, seed=options.seed)
            samples, nrows, width = dirs.shape[:3]
            flat_dirs = dirs.reshape(-1, 3)
        with ctx.timer("primary"):
            hits = ctx.tracer.intersect(eye.reshape(-1, 3), flat_dirs, kind="primary", tile_width=width,
                                        threads=ctx.ray_threads)  # one shared eye, or an origin per ray (orthographic)
        if samples == 1 and frame.plan.transmission is None and _SHADE_INTO_IMAGE:  # shaded in place
            pixels = image.reshape(-1, 3)  # a view: the image is C-contiguous, and so is a slice of its rows
            _radiance(ctx, flat_dirs, hits, 0, out=pixels[rows.start * width:rows.stop * width])
        else:
            colour = _radiance(ctx, flat_dirs, hits, 0).reshape(samples, nrows, width, 3)
            image[rows] = colour[0] if samples == 1 else colour.mean(axis=0)
        depth[rows] = hits.t.reshape(samples, nrows, width)[0]
        object_id[rows] = hits.geom.reshape(samples, nrows, width)[0]
        return ctx

    small = workers > 1 and not options.band_rows and cam.width * cam.height * cam.spp < MIN_BAND_RAYS * workers
    band_workers = 1 if (small or len(bands) == 1) else workers
    with frame.timer.lent():  # the band contexts time this thread meanwhile
        if small:  # too small to share: the kernels' and the packets' thread launches cost more than they save
            threads_before = numba.get_num_threads()
            numba.set_num_threads(1)
            try:
                contexts = [run(rows, frame.for_band()) for rows in bands]
            finally:
                numba.set_num_threads(threads_before)
            critical = contexts  # one after the other: all on the critical path
        elif workers == 1 or len(bands) == 1:
            ctx = frame.for_band(ray_threads=None)
            for rows in bands:
                run(rows, ctx)
            contexts = critical = [ctx]
        else:  # bands in parallel; numpy and the kernels release the GIL, Embree runs per band
            tasks = itertools.count()  # next() is atomic under the GIL

            def work():
                """Bands pulled in turn, on one kernel thread (thread-local), into one band context;
                the calling thread is a worker too (one submit per other worker, not one per band)."""
                threads_before = numba.get_num_threads()
                numba.set_num_threads(1)
                ctx = frame.for_band()
                try:
                    for k in tasks:
                        if k >= len(bands):
                            break
                        run(bands[k], ctx)
                finally:
                    numba.set_num_threads(threads_before)
                ctx.finished = time.perf_counter()
                return ctx

            futures = [_band_pool(workers - 1).submit(work) for _ in range(workers - 1)]
            try:
                contexts = [work()]
            finally:
                contexts += [f.result() for f in futures]  # never return while a worker still writes
            critical = [max(contexts, key=lambda c: c.finished)]  # the band phase ends with it
    frame.tracer.recording = None
    wall = dict(frame.timer.seconds)  # this thread outside the bands (setup, kernel_load), then the bands'
    for ctx in critical:
        for stage, seconds in ctx.timer.seconds.items():
            wall[stage] = wall.get(stage, 0.0) + seconds
    for ctx in contexts:
        frame.merge(ctx)
    nonfinite = count_nonfinite_pixels(image)
    if nonfinite:
        raise FloatingPointError(f"render produced {nonfinite} non-finite pixel(s): this is a bug")
    rays = {"primary": 0, "shadow": 0, "transmission": 0, "refraction": 0, "reflection": 0}
    rays.update(frame.tracer.rays)
    stats = {
        "width": cam.width,
        "height": cam.height,
        "spp": cam.spp,
        "threads": frame.tracer.threads,
        "bands": len(bands),  # bands of rows, run on band_workers threads at once
        "band_workers": band_workers,
        "backend": frame.tracer.backend,
        "precision": options.precision,
        "rays": rays,
        "rays_total": int(sum(rays.values())),
        "hits": int(frame.hits),
        "lights": [
            {"name": lp.name, "shadow_rays_needed": int(frame.shadow_tested[i]), "lit_hits": int(frame.lit_hits[i])}
            for i, lp in enumerate(frame.plan.lights)
        ],
        "seconds": None,  # below, once the frame's wall clock stops
        "thread_seconds": _stage_order(frame.timer.seconds),
        "stability": {
            "nonfinite_pixels": nonfinite,
            "depth_limit_fallbacks": int(frame.depth_limit_fallbacks),
            "total_internal_reflections": int(frame.total_internal_reflections),
        },
        # "built": the Embree scene was built for this frame (its seconds are in "setup");
        # "cached": reused from an earlier render of the same objects; "given": render(geometry=...)
        "geometry": {"source": source, "build_seconds": build_seconds},
        "plan": frame.plan.as_dict(),
        "plan_summary": frame.plan.summary(),
    }
    seconds = _stage_order(wall)
    total = time.perf_counter() - start
    seconds["other"] = total - sum(seconds.values())  # by construction: the stages add up to the total
    seconds["total"] = total
    stats["seconds"] = seconds
    return Render(image=image, depth=depth, object_id=object_id, stats=stats,
                  tracer=frame.tracer if keep_tracer else None)
