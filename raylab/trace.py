"""Ray casting with Embree: the only module that knows Embree.

One Embree scene holds every object (``geomID`` = object index, ``primID`` = triangle index in
that object). Rays go in as batches of arrays and hits come out as arrays, in the order given
(keep primary rays in pixel-tile order: the packet backend packs 4x4 tiles).

Two backends sit behind the same calls:

- ``"embreex"``: ``embreex.EmbreeScene.run`` (one ``rtcIntersect1`` per ray, GIL released),
  split over threads;
- ``"packets"``: ``rtcIntersect16`` / ``rtcOccluded16`` from numba kernels on the Embree library
  inside the embreex wheel (``raylab._embree_packets``), tested against the first.

Hits are refined in float64: the position is rebuilt from Embree's barycentrics and the float64
vertices, ``p = (1 − u − v) v0 + u v1 + v v2`` (Embree's convention, pinned by a test), and the
geometric normal is the float64 unit face normal (winding order, counter-clockwise = front).

Self-intersection is bounded, not guessed (Wächter & Binder 2019; pbrt-v4 §6.8.6): a hit
carries an error bound ``ε_p = γ · (‖p‖∞ + extent∞(triangle))`` with ``γ = 16 · 2⁻²⁴``, which
covers the float32 rounding of the origin (``‖p‖∞ · 2⁻²⁴`` per coordinate) and Embree's float32
intersection error, which scales with the vertex coordinates relative to the ray origin
(``γ = 1 · 2⁻²⁴`` already passes the 100,000-ray no-rehit tests at 1e-3, 1 and 1e4 scales and
1e4 from the origin; 16 is the safety margin). A
secondary ray starts at ``p + ε_p · ng`` on the side it leaves from; shadow rays stop
``ε_light`` short of the light. No fixed epsilon appears anywhere.
"""

from __future__ import annotations

import itertools
import os
import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numba
import numpy as np

from raylab.vectors import dot, max_abs

__all__ = [
    "BACKENDS",
    "Hits",
    "OFFSET_GAMMA",
    "Tracer",
    "error_bound",
    "offset_origins",
    "packets_available",
]

BACKENDS = ("auto", "packets", "embreex")

#: Ray kinds cast with Embree's coherent flag (camera rays and shadow rays kept in image order);
#: scattered batches (refraction, reflection) measure faster with the incoherent flag
#: (benchmarks/bench_packets.py: 4.5 vs 2.1 Mrays/s on scattered shadow rays, 1 thread).
COHERENT_KINDS = frozenset({"primary", "shadow", "transmission"})

#: Batches at least this large are refined on numba's threads (below, the launch costs more).
PARALLEL_REFINE_FROM = 1 << 16

#: Relative error bound factor of a hit position (in units of the float32 epsilon 2⁻²⁴).
OFFSET_GAMMA = 16.0 * 2.0**-24


_cast_pools: dict = {}
_cast_pools_lock = threading.Lock()


def _cast_pool(workers: int) -> ThreadPoolExecutor:
    """The extra threads ``Tracer.cast_only`` casts on, kept for the process (one pool per size)."""
    with _cast_pools_lock:
        if workers not in _cast_pools:
            _cast_pools[workers] = ThreadPoolExecutor(workers, thread_name_prefix="raylab-cast")
        return _cast_pools[workers]


def packets_available() -> bool:
    """Whether the packet backend can run here (Embree 4.x library found inside embreex)."""
    try:
        from raylab import _embree_packets
    except ImportError:
        return False
    return bool(_embree_packets.available())


def error_bound(points: np.ndarray, extent: np.ndarray | float) -> np.ndarray:
    """Per-point absolute error bound ``γ (‖p‖∞ + extent)`` of hit positions, (n,) float64."""
    return OFFSET_GAMMA * (max_abs(points) + extent)


def offset_origins(points, ng, directions, bound) -> np.ndarray:
    """Push ``points`` past their error ``bound`` along ``ng``, on the side ``directions`` leave.

    Parameters
    ----------
    points : (n, 3) float64 — hit positions.
    ng : (n, 3) float64 — unit geometric normals (either orientation).
    directions : (n, 3) — directions of the new rays (not necessarily unit).
    bound : (n,) float64 — absolute error bounds (``error_bound``).

    Returns
    -------
    (n, 3) float64 origins ``p + sign(d·ng) · bound · ng``.
    """
    side = np.where(dot(directions, ng) >= 0.0, 1.0, -1.0)
    return points + (side * bound)[:, None] * ng


@dataclass
class Hits:
    """Closest hits of a batch of n rays (arrays in ray order).

    ``hit`` is False on a miss; there ``t = inf``, ``prim = geom = -1`` and the other fields are 0.
    ``position`` and ``ng`` are float64 (refined); ``ng`` is the unit geometric normal following
    the triangle's winding (not flipped toward the ray). ``error`` is the position error bound.
    """

    t: np.ndarray
    hit: np.ndarray
    position: np.ndarray
    ng: np.ndarray
    u: np.ndarray
    v: np.ndarray
    prim: np.ndarray
    geom: np.ndarray
    face: np.ndarray  # global face index (into Tracer.faces), -1 on a miss
    error: np.ndarray

    def __len__(self) -> int:
        return self.t.shape[0]


@dataclass
class _Counters:
    rays: dict = field(default_factory=dict)
    seconds: dict = field(default_factory=dict)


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

    Attributes
    ----------
    rays : dict[str, int]
        Rays cast so far per kind (``primary``, ``shadow``, ``transmission``, ``refraction`` …).
    backend : str
        The backend actually used.
    """

    def __init__(self, meshes, *, threads: int | None = None, backend: str = "auto", recording: list | None = None):
        if backend not in BACKENDS:
            raise ValueError(f"backend must be one of {BACKENDS}, not {backend!r}")
        self.threads = max(1, int(threads or os.cpu_count() or 1))
        if backend == "auto":
            backend = "packets" if packets_available() else "embreex"
        self.backend = backend
        self.rays: dict[str, int] = {}
        #: When a list: every batch cast is appended as (query, origins, directions, tfar, tile_width,
        #: kind), float32 as given to the backend, so a benchmark can re-cast the very same rays.
        self.recording = recording
        self._lock = threading.Lock()
        vertices, faces, normals, self.face_offset = [], [], [], [0]
        vertex_offset = 0
        meshes = [tuple(m) for m in meshes]
        for mesh in meshes:
            v = np.ascontiguousarray(mesh[0], dtype=np.float64)
            f = np.ascontiguousarray(mesh[1], dtype=np.int64)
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
        # where null rays start: outside the bounds, so that a zero-length ray touches nothing
        self._null_origin = (high + np.maximum(1.0, high - low)).astype(np.float32)
        self.face_extent = (
            np.max(np.abs(corners - corners.mean(axis=1, keepdims=True)), axis=(1, 2))
            if len(corners)
            else np.zeros(0)
        )
        self._build([(m[0], m[1]) for m in meshes])

    # -- backends -------------------------------------------------------------------------
    def _build(self, meshes):
        float_meshes = [
            (np.ascontiguousarray(v, dtype=np.float32), np.ascontiguousarray(f, dtype=np.int32))
            for v, f in meshes
        ]
        if self.backend == "packets":
            from raylab._embree_packets import PacketScene

            self._packets = PacketScene(float_meshes, robust=True)
            self._scene = None
        else:
            from embreex import rtcore_scene
            from embreex.mesh_construction import TriangleMesh

            self._packets = None
            self._scene = rtcore_scene.EmbreeScene(robust=True)
            self._meshes = [TriangleMesh(self._scene, v, f) for v, f in float_meshes]
            # Commit now (embreex commits on the first run) so that threads never race it.
            if float_meshes:
                self._scene.run(
                    np.zeros((1, 3), np.float32), np.ones((1, 3), np.float32), query="OCCLUDED"
                )

    def _chunks(self, n: int, threads=None):
        parts = min(threads or self.threads, max(1, n // 4096))
        bounds = np.linspace(0, n, parts + 1).astype(np.int64)
        return list(zip(bounds[:-1], bounds[1:]))

    def _run_embreex(self, origins, directions, tfar, occluded, threads=None):
        chunks = self._chunks(origins.shape[0], threads)

        def work(span):
            lo, hi = span
            dists = np.array(tfar[lo:hi], dtype=np.float32)  # run() overwrites it: a copy
            if occluded:
                return self._scene.run(origins[lo:hi], directions[lo:hi], dists, query="OCCLUDED")
            return self._scene.run(origins[lo:hi], directions[lo:hi], dists, output=1)

        if len(chunks) == 1:
            parts = [work(chunks[0])]
        else:
            with ThreadPoolExecutor(len(chunks)) as pool:
                parts = list(pool.map(work, chunks))
        if occluded:
            return (parts[0] if len(parts) == 1 else np.concatenate(parts)) == 0
        keys = ("u", "v", "tfar", "primID", "geomID")
        out = parts[0] if len(parts) == 1 else {k: np.concatenate([p[k] for p in parts]) for k in keys}
        return out["tfar"], out["primID"], out["geomID"], out["u"], out["v"]

    # -- queries --------------------------------------------------------------------------
    def _as_rays(self, origins, directions, tfar):
        """float32 C-contiguous rays; degenerate rays (zero or non-finite direction, non-finite
        origin, ``tfar <= 0`` or NaN) become a null ray: ``tfar = 0`` from a point outside the
        scene's bounds, so they reach no surface (Embree never sees a NaN) and report a miss / no
        occlusion. ``_tracer_rays`` then one compiled pass (``_geometry_kernels.pack_rays``): the
        embreex backend's input, and the recorded batches'. The packet backend makes the same rays
        while packing, without this pass."""
        from raylab._geometry_kernels import pack_rays

        origins, directions, tfar = self._tracer_rays(origins, directions, tfar)
        n = directions.shape[0]
        o32 = np.empty((n, 3), np.float32)
        d32 = np.empty((n, 3), np.float32)
        t32 = np.empty(n, np.float32)
        pack_rays(origins, 0 if origins.shape[0] == 1 else 1, directions,
                  np.zeros(1) if tfar is None else tfar, tfar is not None, self._null_origin, o32, d32, t32)
        return o32, d32, t32

    def _tracer_rays(self, origins, directions, tfar):
        """The rays as the packet kernels read them, without a pass over them: directions
        (n, 3) and origins (n, 3) or one shared (1, 3) row, float32 or float64 as given
        (C-contiguous), tfar (n,) float32 or float64 or None. The packets round them to float32
        and make degenerate rays null rays while packing, as ``_as_rays`` does in its pass."""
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

    def _batch(self, query, origins, directions, tfar, tile_width, kind):
        """The rays of one query as the backend takes them, counted (and recorded as float32 rays,
        ``_as_rays``, for ``cast_only`` while recording). Packets convert and make them safe while
        packing (``_tracer_rays``); embreex takes ``_as_rays``' float32 copy."""
        rays = (self._tracer_rays if self._packets is not None else self._as_rays)(origins, directions, tfar)
        if self.recording is not None:
            o32, d32, tf32 = self._as_rays(origins, directions, tfar) if self._packets is not None else rays
            self.recording.append((query, o32, d32, tf32, tile_width, kind))  # _run_embreex casts a copy of tfar
        self._count(kind, rays[1].shape[0])
        return rays

    def _count(self, kind: str, n: int) -> None:
        with self._lock:  # bands of one frame may cast from several threads
            self.rays[kind] = self.rays.get(kind, 0) + int(n)

    def intersect(self, origins, directions, *, tfar=None, kind: str = "primary", tile_width=None,
                  threads: int | None = None) -> Hits:
        """Closest hits of rays ``origins + t · directions``, ``0 <= t <= tfar``.

        Parameters
        ----------
        origins : (n, 3) or (3,) float — ray origins (cast to float32 for Embree).
        directions : (n, 3) float — directions (need not be unit; ``t`` is in their units).
        tfar : (n,) float, optional — upper bound on ``t`` (default inf).
        kind : str — counter the rays are added to.
        tile_width : int, optional — rays form a row-major image of this width (packets: 4x4 tiles).
        threads : int, optional — threads for this batch (default: the tracer's).

        Returns
        -------
        Hits
        """
        o, d, tf = self._batch("intersect", origins, directions, tfar, tile_width, kind)
        n = d.shape[0]
        if n == 0 or self.faces.shape[0] == 0:
            return self._empty_hits(n)
        if self._packets is not None:
            t, prim, geom, u, v, _ = self._packets.intersect(
                o, d, tf, tile_width=tile_width, threads=threads or self.threads, coherent=kind in COHERENT_KINDS,
                null_origin=self._null_origin, geometric_normals=False,  # refine takes the face normals
            )
        else:
            t, prim, geom, u, v = self._run_embreex(o, d, tf, occluded=False, threads=threads)
        return self._refine(t, prim, geom, u, v)

    def occluded(self, origins, directions, *, tfar=None, kind: str = "shadow", threads: int | None = None) -> np.ndarray:
        """True where something lies on the segment ``origins + t · directions``, ``0 <= t <= tfar``."""
        o, d, tf = self._batch("occluded", origins, directions, tfar, None, kind)
        n = d.shape[0]
        if n == 0 or self.faces.shape[0] == 0:
            return np.zeros(n, dtype=bool)
        if self._packets is not None:
            return self._packets.occluded(o, d, tf, threads=threads or self.threads,
                                          coherent=kind in COHERENT_KINDS, null_origin=self._null_origin)
        return self._run_embreex(o, d, tf, occluded=True, threads=threads)

    def shading_normals(self, hits: Hits, index=None) -> np.ndarray:
        """Interpolated, renormalised vertex normals of ``hits`` (of rows ``index``), (m, 3) float64.

        ``normalize((1 − u − v) n0 + u n1 + v n2)`` with Embree's barycentrics (Phong 1975); the
        face normal where that vanishes (or where the mesh has no vertex normals); zero on misses.
        """
        from raylab._geometry_kernels import phong_normals

        index = np.arange(len(hits)) if index is None else np.ascontiguousarray(index, dtype=np.int64)
        out = np.empty((index.size, 3))
        phong_normals(self.vertex_normals, self.faces, hits.face, hits.u, hits.v, index, self.face_normals, out)
        return out

    def cast_only(self, batches) -> float:
        """Seconds the backend alone takes to cast recorded ``batches`` (no refinement, no counting).

        Cast the way the backend is fastest on the tracer's threads, as a frame's bands cast them:
        with several batches, each batch on one thread and ``threads`` batches at once (workers
        take the next batch as they finish); a single batch is split over the threads. (Casting
        the batches one after another, each split over two threads, took 1.3-1.4x longer on
        scene (a) at 1024²: that reference would flatter a frame's ratio.)
        """
        import time

        todo = [b for b in batches if b[2].shape[0] and self.faces.shape[0]]
        workers = min(self.threads, len(todo))
        threads_per_batch = self.threads if workers <= 1 else 1
        tasks = itertools.count()  # next() is atomic under the GIL

        def cast(batch):
            query, o32, d32, tf32, tile_width, kind = batch
            coherent = kind in COHERENT_KINDS
            if self._packets is not None:
                # the frame's packing path, on rays already float32 and safe: no conversion, no check
                if query == "intersect":
                    self._packets.intersect(o32, d32, tf32, tile_width=tile_width, threads=threads_per_batch,
                                            coherent=coherent, null_origin=self._null_origin,
                                            geometric_normals=False)
                else:
                    self._packets.occluded(o32, d32, tf32, threads=threads_per_batch, coherent=coherent,
                                           null_origin=self._null_origin)
            else:
                self._run_embreex(o32, d32, tf32, occluded=query == "occluded", threads=threads_per_batch)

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
            futures = [_cast_pool(workers - 1).submit(worker) for _ in range(workers - 1)]
            worker()
            for f in futures:
                f.result()
        return time.perf_counter() - start

    def _empty_hits(self, n: int) -> Hits:
        return Hits(
            t=np.full(n, np.inf),
            hit=np.zeros(n, bool),
            position=np.zeros((n, 3)),
            ng=np.zeros((n, 3)),
            u=np.zeros(n),
            v=np.zeros(n),
            prim=np.full(n, -1, np.int32),
            geom=np.full(n, -1, np.int32),
            face=np.full(n, -1, np.int64),
            error=np.zeros(n),
        )

    def _refine(self, t, prim, geom, u, v) -> Hits:
        from raylab._geometry_kernels import refine, refine_parallel

        n = t.shape[0]
        hits = Hits(
            t=np.empty(n),
            hit=prim >= 0,
            position=np.empty((n, 3)),
            ng=np.empty((n, 3)),
            u=np.empty(n),
            v=np.empty(n),
            prim=np.asarray(prim, dtype=np.int32),
            geom=np.asarray(geom, dtype=np.int32),
            face=np.empty(n, np.int64),
            error=np.empty(n),
        )
        parallel = n >= PARALLEL_REFINE_FROM and numba.get_num_threads() > 1  # (a band: its own thread)
        (refine_parallel if parallel else refine)(
            t, hits.prim, hits.geom, u, v, self.face_offset, self.faces, self.vertices,
            self.face_normals, self.face_extent, OFFSET_GAMMA,
            hits.t, hits.position, hits.ng, hits.u, hits.v, hits.face, hits.error,
        )
        return hits

    def close(self) -> None:
        """Release the backend's scene."""
        if getattr(self, "_packets", None) is not None:
            self._packets.close()
            self._packets = None
        self._scene = None
