"""A frame from start to finish: the geometry chosen, the frame set up, the bands run, the statistics.

Data flow of :func:`render`: the scene's geometry (built, or reused from the geometry cache,
:mod:`raylab.render.geometry`) → a :class:`raylab.render.frame.Frame` (lights, materials, plan,
the execution chosen once) → bands of rows (:mod:`raylab.render.bands`), each: camera rays →
``Tracer.intersect`` → :func:`raylab.render.radiance.radiance` (surfaces, shadows, transmission)
→ the image rows → one :class:`Render` with the frame's counters and stage seconds.
"""

from __future__ import annotations

import time
from contextlib import ExitStack
from dataclasses import dataclass, field

import numpy as np

from raylab import runtime
from raylab.render import fused
from raylab.render.bands import MIN_BAND_RAYS, band_slices, run_bands
from raylab.render.frame import Frame
from raylab.render.geometry import SceneGeometry, borrowed_geometry, geometry_key
from raylab.render.radiance import radiance
from raylab.render.timer import KERNEL_LOAD, StageTimer, stage_order
from raylab.scene.camera import camera_rays

__all__ = ["Render", "count_nonfinite_pixels", "render"]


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
      reflection; ``fresnel_branches_cut``: Fresnel hits past
      ``raylab.render.transmission.FRESNEL_SPLIT_DEPTH`` whose weaker branch was not cast;
      ``inconsistent_media``: Snell/Fresnel interface events that contradict the ray's medium
      stack (leaving an object it does not hold while it holds another, or entering one it
      holds): coincident or overlapping glass surfaces, where the indices used may be wrong
      (docs/optics.md, "Coincident and overlapping surfaces").
    - ``spectral``: the spectral path (:mod:`raylab.render.spectral`): ``wavelengths`` (0: off),
      ``objects`` traced per wavelength, ``samples`` (camera samples whose transmitted ray met one
      and was traced per wavelength), ``pixels`` (those whose camera ray met one at its first hit:
      ``Render.spectral_mask``; a sample that meets it only behind other glass counts in
      ``samples`` alone), and the ``rays`` per kind those wavelength paths cast (also counted in
      ``rays``), with their ``rays_total``.
    - ``plan_summary``: the plan in one line (``Plan.summary``).
    """

    image: np.ndarray
    depth: np.ndarray
    object_id: np.ndarray
    stats: dict = field(default_factory=dict)
    tracer: object = None
    spectral_mask: np.ndarray | None = None  # (H, W) bool: pixels traced per wavelength (None: no spectral path)


def count_nonfinite_pixels(image) -> int:
    """Pixels of ``image`` (..., channels) with a NaN or infinite channel, counted exactly (one
    pass to see whether any value is non-finite; the per-pixel count only then)."""
    image = np.asarray(image)
    finite = np.isfinite(image)
    if finite.all():
        return 0
    return int(np.count_nonzero(~finite.all(axis=-1)))


def _copy_record(value):
    """A copy of a record of dicts, tuples and lists (``Plan.as_dict``'s), its leaves shared."""
    if isinstance(value, dict):
        return {key: _copy_record(item) for key, item in value.items()}
    if isinstance(value, (tuple, list)):
        return type(value)(_copy_record(item) for item in value)
    return value


def render(scene, *, threads=None, backend=None, geometry=None, record_rays=None, keep_tracer=False) -> Render:
    """Render ``scene`` (a :class:`raylab.config.Scene`) and return a :class:`Render`.

    ``geometry``: a :class:`SceneGeometry` of the same objects, to reuse its Embree scene
    (then ``threads`` and ``backend`` are the geometry's); ``record_rays``: a list that receives
    every ray batch cast (see :class:`raylab.trace.RayLog`); ``keep_tracer``: keep the Embree
    scene open in ``Render.tracer`` (benchmarks re-cast the recorded rays; that scene is built
    for this call and never cached). Without ``geometry``, the Embree scene of the same objects
    (same shapes, transforms, threads and backend) is reused from the last renders
    (``raylab.render.geometry.GEOMETRY_CACHE_SIZE``); ``stats["geometry"]`` says whether it was
    built or reused, and the build seconds.

    Process-wide settings are not changed (see :mod:`raylab.runtime`): numba's thread count on
    the calling thread is set for the call and restored; the allocator is the application's.
    """
    start = time.perf_counter()
    timer = StageTimer()  # this thread's stages, from the frame's start
    if not runtime.numba_threads_started():
        with timer(KERNEL_LOAD):
            runtime.start_numba_threads()
    options = scene.render
    threads = threads or options.threads or None
    backend = backend or options.backend
    with runtime.numba_threads(threads):
        if geometry is not None:
            if geometry.key != geometry_key(scene):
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
                geometry, cached = borrowed.enter_context(borrowed_geometry(scene, threads, backend))
            build_seconds = 0.0 if cached else time.perf_counter() - building
            return _render(scene, geometry, timer, start, "cached" if cached else "built", build_seconds,
                           record_rays, False)


def _render(scene, geometry, timer, start, source, build_seconds, record_rays, keep_tracer) -> Render:
    """:func:`render` once the geometry is chosen (``source``: built, cached or given); ``timer``:
    the calling thread's, running since ``start`` (the build is in its "setup")."""
    options = scene.render
    frame = Frame.for_scene(scene, geometry, record_rays, timer)  # the setup paid once per scene
    cam = scene.camera
    image = np.zeros((cam.height, cam.width, 3), dtype=np.float32)
    depth = np.full((cam.height, cam.width), np.inf, dtype=np.float32)
    object_id = np.full((cam.height, cam.width), -1, dtype=np.int32)
    spectral_mask = None if frame.spectral is None else np.zeros((cam.height, cam.width), dtype=bool)
    workers = frame.tracer.threads
    bands = band_slices(cam, options.band_rows, workers, frame.plan.transmission is not None)

    def run(rows, ctx):
        with ctx.timer("camera"):
            eye, dirs = camera_rays(cam, rows, seed=options.seed)
            samples, nrows, width = dirs.shape[:3]
            flat_dirs = dirs.reshape(-1, 3)
        with ctx.timer("primary"):
            hits = ctx.tracer.intersect(eye.reshape(-1, 3), flat_dirs, kind="primary", tile_width=width,
                                        threads=ctx.ray_threads, log=ctx.ray_log,  # one eye, or one origin per ray
                                        refined=not fused.takes_raw_hits(ctx))  # the fused call refines its own
        if samples == 1 and frame.plan.transmission is None:  # shaded straight into the image rows: each
            # colour rounded once, as copying a float64 buffer into the image would round it
            pixels = image.reshape(-1, 3)  # a view: the image is C-contiguous, and so is a slice of its rows
            radiance(ctx, flat_dirs, hits, 0, out=pixels[rows.start * width:rows.stop * width])
        else:
            if spectral_mask is not None:
                ctx.spectral_primary = []  # the rows the spectral path splits at the camera rays' first hit
            colour = radiance(ctx, flat_dirs, hits, 0).reshape(samples, nrows, width, 3)
            image[rows] = colour[0] if samples == 1 else colour.mean(axis=0)
            if spectral_mask is not None and ctx.spectral_primary:
                split = np.zeros(samples * nrows * width, dtype=bool)
                split[np.concatenate(ctx.spectral_primary)] = True
                spectral_mask[rows] = split.reshape(samples, nrows, width).any(axis=0)
        depth[rows] = hits.t.reshape(samples, nrows, width)[0]
        object_id[rows] = hits.geom.reshape(samples, nrows, width)[0]
        return ctx

    small = workers > 1 and not options.band_rows and cam.width * cam.height * cam.spp < MIN_BAND_RAYS * workers
    with frame.timer.lent():  # the band contexts time this thread meanwhile
        contexts, critical, band_workers = run_bands(frame, bands, run, workers=workers, small=small)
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
    rays.update(frame.ray_log.rays)
    spectral_rays = dict(frame.spectral_rays.rays)
    for kind, n in spectral_rays.items():  # the wavelength paths' rays are the frame's rays too
        rays[kind] = rays.get(kind, 0) + n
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
        "thread_seconds": stage_order(frame.timer.seconds),
        "stability": {
            "nonfinite_pixels": nonfinite,
            "depth_limit_fallbacks": int(frame.depth_limit_fallbacks),
            "total_internal_reflections": int(frame.total_internal_reflections),
            "fresnel_branches_cut": int(frame.fresnel_branches_cut),
            "inconsistent_media": int(frame.inconsistent_media),
        },
        # "built": the Embree scene was built for this frame (its seconds are in "setup");
        # "cached": reused from an earlier render of the same objects; "given": render(geometry=...)
        "geometry": {"source": source, "build_seconds": build_seconds},
        # the spectral path: camera samples (rows of a transmission batch) traced per wavelength,
        # and the rays their wavelength paths cast, per kind (included in "rays" above)
        "spectral": {
            "wavelengths": frame.plan.wavelengths,
            "objects": list(frame.plan.spectral_objects),
            "samples": int(frame.spectral_samples),
            "pixels": 0 if spectral_mask is None else int(np.count_nonzero(spectral_mask)),
            "rays": {kind: int(n) for kind, n in spectral_rays.items()},
            "rays_total": int(sum(spectral_rays.values())),
        },
        "plan": _copy_record(frame.plan_record),  # a copy: the caller may change its stats
        "plan_summary": frame.plan_summary,
    }
    seconds = stage_order(wall)
    total = time.perf_counter() - start
    seconds["other"] = total - sum(seconds.values())  # by construction: the stages add up to the total
    seconds["total"] = total
    stats["seconds"] = seconds
    return Render(image=image, depth=depth, object_id=object_id, stats=stats, spectral_mask=spectral_mask,
                  tracer=frame.tracer if keep_tracer else None)
