"""The tracer: one Embree scene over every object, rays in as batches of arrays, hits out.

One Embree scene holds every object (``geomID`` = object index, ``primID`` = triangle index in
that object). Rays go in as batches of arrays and hits come out as arrays, in the order given
(keep primary rays in pixel-tile order: the packet backend packs 4x4 tiles). A backend
(``raylab.trace.backend.Backend``: ``embreex`` or ``packets``) casts; the tracer refines the
answers into :class:`raylab.trace.hits.Hits` the same way for both.

A tracer is shared (the render's geometry cache keeps it between frames, bands cast through it
from several threads), so it holds no per-frame state: what a frame counts and records goes into
the :class:`RayLog` the frame passes with each batch.
"""

from __future__ import annotations

import itertools
import os
import threading
import time
from dataclasses import dataclass, field

import numpy as np

from raylab import runtime
from raylab.trace.backend import COHERENT_KINDS
from raylab.trace.hits import Hits, empty_hits, phong_normals, refine_hits
from raylab.trace.rays import float32_rays, tracer_rays
from raylab.trace.rebase import traced_shift
from raylab.trace.spheres import ExactSpheres, occluded_spheres, sphere_hits

__all__ = ["BACKENDS", "RayLog", "Tracer", "packets_available"]

BACKENDS = ("auto", "packets", "embreex")


def packets_available() -> bool:
    """Whether the packet backend can run here (Embree 4.x library found inside embreex)."""
    try:
        from raylab.trace import packets
    except ImportError:
        return False
    return bool(packets.available())


@dataclass
class RayLog:
    """What one frame cast: rays per kind, and (when ``recording`` is a list) every batch.

    ``recording`` receives each batch as ``(query, origins, directions, tfar, tile_width, kind)``,
    float32 rays as given to Embree (``raylab.trace.rays.float32_rays``: origins in the traced
    frame, less the tracer's ``shift``), so a benchmark can
    re-cast the very same rays (:meth:`Tracer.cast_only`). Bands of one frame log from several
    threads: the counts are taken under a lock.
    """

    rays: dict = field(default_factory=dict)
    recording: list | None = None
    lock: threading.Lock = field(default_factory=threading.Lock, repr=False)

    def count(self, kind: str, n: int) -> None:
        with self.lock:
            self.rays[kind] = self.rays.get(kind, 0) + int(n)


class Tracer:
    """One Embree scene over world-space triangle meshes, with batched, threaded queries.

    Parameters
    ----------
    meshes : list of (vertices (V, 3) float64, faces (F, 3) int[, vertex_normals (V, 3)])
        World-space meshes; the list index is the ``geom`` id reported in hits. Vertex normals,
        when given, serve :meth:`shading_normals` (else the face normal stands in).
    threads : int, optional
        Threads per batch (default: ``os.cpu_count()``).
    backend : {"auto", "packets", "embreex"}
        ``auto`` picks ``packets`` when the Embree 4 library is found, else ``embreex``.
    spheres : list of (geom, world_from_object (4, 4), radius), optional
        Objects traced as exact spheres (:mod:`raylab.trace.spheres`): their meshes (still given,
        at index ``geom``) stay out of the Embree scene, and every ray is intersected with the
        true sphere in float64; the closer of the two hits is reported.

    Attributes
    ----------
    backend : str
        The backend actually used.
    spheres : ExactSpheres
        The exact spheres (empty when none).
    shift : (3,) float64
        The traced frame's origin (:func:`raylab.trace.rebase.traced_shift` of the meshes'
        bounds): Embree holds the vertices and takes the ray origins less it, in float32; the
        queries take and give world coordinates.
    """

    def __init__(self, meshes, *, threads: int | None = None, backend: str = "auto", spheres=()):
        if backend not in BACKENDS:
            raise ValueError(f"backend must be one of {BACKENDS}, not {backend!r}")
        self.threads = max(1, int(threads or os.cpu_count() or 1))
        if backend == "auto":
            backend = "packets" if packets_available() else "embreex"
        self.backend = backend
        self.spheres = ExactSpheres.from_objects(spheres)
        exact = set(self.spheres.geom.tolist())
        vertices, faces, normals, self.face_offset = [], [], [], [0]
        vertex_offset = 0
        meshes = [tuple(m) for m in meshes]
        for geom, mesh in enumerate(meshes):
            v = np.ascontiguousarray(mesh[0], dtype=np.float64)
            f = np.ascontiguousarray(mesh[1], dtype=np.int64)
            if geom in exact:  # traced as the true sphere: no face of it reaches Embree
                f = np.zeros((0, 3), np.int64)
            normals.append(np.asarray(mesh[2], dtype=np.float64) if len(mesh) > 2 else np.zeros_like(v))
            vertices.append(v)
            faces.append(f + vertex_offset)
            vertex_offset += v.shape[0]
            self.face_offset.append(self.face_offset[-1] + f.shape[0])
        self.face_offset = np.asarray(self.face_offset, dtype=np.int64)
        self.vertices = np.concatenate(vertices) if vertices else np.zeros((0, 3))
        self.faces = np.concatenate(faces) if faces else np.zeros((0, 3), np.int64)
        self.vertex_normals = np.concatenate(normals) if normals else np.zeros((0, 3))
        corners = self.vertices[self.faces]  # (F, 3, 3)
        normal = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
        length = np.linalg.norm(normal, axis=-1)
        with np.errstate(invalid="ignore", divide="ignore"):
            self.face_normals = np.where(length[:, None] > 0, normal / length[:, None], 0.0)
        high = self.vertices.max(axis=0) if len(self.vertices) else np.zeros(3)
        low = self.vertices.min(axis=0) if len(self.vertices) else np.zeros(3)
        self.shift = traced_shift(low, high)
        #: where null rays start, in the traced frame: outside the bounds, so that a zero-length ray
        #: touches nothing
        self.null_origin = ((high - self.shift) + np.maximum(1.0, high - low)).astype(np.float32)
        self.face_extent = (
            np.max(np.abs(corners - corners.mean(axis=1, keepdims=True)), axis=(1, 2))
            if len(corners)
            else np.zeros(0)
        )
        #: the object index of each mesh in the Embree scene (its geomID), when that differs from it
        self.mesh_geom = np.array([g for g in range(len(meshes)) if g not in exact], dtype=np.int32)
        float_meshes = [
            (np.ascontiguousarray(np.asarray(meshes[g][0], dtype=np.float64) - self.shift, dtype=np.float32),
             np.ascontiguousarray(meshes[g][1], dtype=np.int32))
            for g in self.mesh_geom
        ]
        if not exact:
            self.mesh_geom = None
        if self.backend == "packets":
            from raylab.trace.packets import PacketBackend as backend_type
        else:
            from raylab.trace.embreex import EmbreexBackend as backend_type
        self._backend = backend_type(float_meshes, threads=self.threads, null_origin=self.null_origin,
                                     shift=self.shift)

    @property
    def engine(self):
        """The :class:`~raylab.trace.backend.Backend` that casts this tracer's rays (``None`` once
        closed): for tests that watch the batches it receives."""
        return getattr(self, "_backend", None)

    # -- queries --------------------------------------------------------------------------
    def _batch(self, query, origins, directions, tfar, tile_width, kind, log):
        """The rays of one query as the backend takes them, counted and recorded in ``log``."""
        rays = self._backend.rays(origins, directions, tfar)
        if log is not None:
            if log.recording is not None:
                recorded = rays if self._backend.float32_copies else float32_rays(origins, directions, tfar,
                                                                                  self.null_origin, self.shift)
                log.recording.append((query, *recorded, tile_width, kind))
            log.count(kind, rays[1].shape[0])
        return rays

    def intersect(self, origins, directions, *, tfar=None, kind: str = "primary", tile_width=None,
                  threads: int | None = None, log: RayLog | None = None, refined: bool = True) -> Hits:
        """Closest hits of rays ``origins + t · directions``, ``0 <= t <= tfar``.

        Parameters
        ----------
        origins : (n, 3) or (3,) float — ray origins, world coordinates (less ``shift``, cast to float32
            for Embree).
        directions : (n, 3) float — directions (need not be unit; ``t`` is in their units).
        tfar : (n,) float, optional — upper bound on ``t`` (default inf).
        kind : str — what the rays are (their counter in ``log``; sets Embree's coherence flag).
        tile_width : int, optional — rays form a row-major image of this width (packets: 4x4 tiles).
        threads : int, optional — threads for this batch (default: the tracer's).
        log : RayLog, optional — the frame's counts (and recording) the batch is added to.
        refined : bool — False: Embree's answers as they come, not refined (a scene without exact
            spheres): ``t``, ``u``, ``v`` float32 (``t`` inf on a miss), ``hit``, ``prim``,
            ``geom``; ``position``, ``ng``, ``face`` and ``error`` None. For a caller that refines
            the hits it reads itself (``raylab.render.fused``, with ``hits.hit_point``).

        Returns
        -------
        Hits
        """
        rays = self._batch("intersect", origins, directions, tfar, tile_width, kind, log)
        n = rays[1].shape[0]
        if n == 0 or self.faces.shape[0] == 0:
            hits = empty_hits(n)
        else:
            t, prim, geom, u, v = self._backend.intersect(rays, tile_width=tile_width, threads=threads,
                                                          coherent=kind in COHERENT_KINDS)
            if self.mesh_geom is not None:  # Embree's geomID -> the object's index
                geom = np.where(prim >= 0, self.mesh_geom[np.maximum(geom, 0)], -1).astype(np.int32)
            if not refined and not len(self.spheres):
                return Hits(t=t, hit=prim >= 0, position=None, ng=None, u=u, v=v, prim=np.asarray(prim, np.int32),
                            geom=np.asarray(geom, np.int32), face=None, error=None)
            hits = refine_hits(t, prim, geom, u, v, self.face_offset, self.faces, self.vertices,
                               self.face_normals, self.face_extent, self.shift)
        if len(self.spheres) and n:
            sphere_hits(self.spheres, *tracer_rays(origins, directions, tfar), hits)
        return hits

    def occluded(self, origins, directions, *, tfar=None, kind: str = "shadow", threads: int | None = None,
                 log: RayLog | None = None) -> np.ndarray:
        """True where something lies on the segment ``origins + t · directions``, ``0 <= t <= tfar``."""
        rays = self._batch("occluded", origins, directions, tfar, None, kind, log)
        n = rays[1].shape[0]
        if n == 0 or self.faces.shape[0] == 0:
            occluded = np.zeros(n, dtype=bool)
        else:
            occluded = self._backend.occluded(rays, threads=threads, coherent=kind in COHERENT_KINDS)
        if len(self.spheres) and n:
            occluded_spheres(self.spheres, *tracer_rays(origins, directions, tfar), occluded)
        return occluded

    def shading_normals(self, hits: Hits, index=None) -> np.ndarray:
        """Interpolated, renormalised vertex normals of ``hits`` (of rows ``index``), (m, 3) float64.

        ``normalize((1 − u − v) n0 + u n1 + v n2)`` with Embree's barycentrics (Phong 1975); the
        face normal where that vanishes (or where the mesh has no vertex normals); zero on misses.
        """
        index = np.arange(len(hits)) if index is None else np.ascontiguousarray(index, dtype=np.int64)
        out = np.empty((index.size, 3))
        phong_normals(self.vertex_normals, self.faces, hits.face, hits.u, hits.v, index, self.face_normals, out)
        return out

    def cast_only(self, batches) -> float:
        """Seconds the backend alone takes to cast recorded ``batches`` (no refinement, no counting).

        Cast the way the backend is fastest on the tracer's threads, as a frame's bands cast them:
        with several batches, each batch on one thread and ``threads`` batches at once (workers
        take the next batch as they finish); a single batch is split over the threads. (Casting
        them one after another, each split over the threads, would flatter a frame's ratio: see
        benchmarks/README.md.) Exact spheres (:mod:`raylab.trace.spheres`) are not the backend's:
        their intersection counts as the tracer's own work in a frame's ratio.
        """
        todo = [b for b in batches if b[2].shape[0] and self.faces.shape[0]]
        workers = min(self.threads, len(todo))
        threads_per_batch = self.threads if workers <= 1 else 1
        tasks = itertools.count()  # next() is atomic under the GIL

        def cast(batch):
            query, o32, d32, tf32, tile_width, kind = batch
            coherent = kind in COHERENT_KINDS
            # the frame's casting path, on rays already float32, safe and in the traced frame: no
            # conversion, no check
            if query == "intersect":
                self._backend.intersect((o32, d32, tf32), tile_width=tile_width, threads=threads_per_batch,
                                        coherent=coherent, recorded=True)
            else:
                self._backend.occluded((o32, d32, tf32), threads=threads_per_batch, coherent=coherent,
                                       recorded=True)

        def worker():
            for k in tasks:
                if k >= len(todo):
                    return
                cast(todo[k])

        start = time.perf_counter()
        if workers <= 1:
            for batch in todo:
                cast(batch)
        else:
            futures = [runtime.thread_pool("cast", workers - 1).submit(worker) for _ in range(workers - 1)]
            worker()
            for f in futures:
                f.result()
        return time.perf_counter() - start

    def close(self) -> None:
        """Release the backend's scene."""
        backend = getattr(self, "_backend", None)
        if backend is not None:
            backend.close()
            self._backend = None
