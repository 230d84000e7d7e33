"""The ``embreex`` backend: ``embreex.EmbreeScene.run``, one ``rtcIntersect1`` per ray.

The reference backend: embreex's one-ray traversal, GIL released, the batch split over threads
in chunks. The packet backend (``raylab.trace.packets``) is tested against it hit for hit.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numpy as np

from raylab.trace.rays import float32_rays

__all__ = ["EmbreexBackend"]

#: Fewest rays per thread of a batch (below, a thread's start costs more than it saves).
RAYS_PER_CHUNK = 4096


class EmbreexBackend:
    """An ``embreex`` scene of float32 meshes (``(vertices (V, 3) float32, faces (F, 3) int32)``,
    in the traced frame); ``threads``: the default threads per batch; ``null_origin``: where null
    rays start; ``shift``: the traced frame's origin, subtracted from the rays' (``rebase``)."""

    name = "embreex"
    float32_copies = True  # rays() makes the float32 safe copies a recording keeps

    def __init__(self, meshes, *, threads: int, null_origin: np.ndarray, shift: np.ndarray):
        from embreex import rtcore_scene
        from embreex.mesh_construction import TriangleMesh

        self.threads = threads
        self.null_origin = null_origin
        self.shift = shift
        self._scene = rtcore_scene.EmbreeScene(robust=True)
        self._meshes = [TriangleMesh(self._scene, v, f) for v, f in meshes]
        # Commit now (embreex commits on the first run) so that threads never race it.
        if meshes:
            self._scene.run(np.zeros((1, 3), np.float32), np.ones((1, 3), np.float32), query="OCCLUDED")

    def rays(self, origins, directions, tfar):
        """float32 copies in the traced frame, degenerate rays made null (embreex takes float32
        arrays only)."""
        return float32_rays(origins, directions, tfar, self.null_origin, self.shift)

    def _chunks(self, n: int, threads=None):
        parts = min(threads or self.threads, max(1, n // RAYS_PER_CHUNK))
        bounds = np.linspace(0, n, parts + 1).astype(np.int64)
        return list(zip(bounds[:-1], bounds[1:]))

    def _run(self, rays, occluded, threads):
        origins, directions, tfar = rays
        chunks = self._chunks(origins.shape[0], threads)

        def work(span):
            lo, hi = span
            dists = np.array(tfar[lo:hi], dtype=np.float32)  # run() overwrites it: a copy
            if occluded:
                return self._scene.run(origins[lo:hi], directions[lo:hi], dists, query="OCCLUDED")
            return self._scene.run(origins[lo:hi], directions[lo:hi], dists, output=1)

        if len(chunks) == 1:
            return [work(chunks[0])]
        with ThreadPoolExecutor(len(chunks)) as pool:
            return list(pool.map(work, chunks))

    def intersect(self, rays, *, tile_width=None, threads=None, coherent=True, recorded=False):
        parts = self._run(rays, False, threads)
        keys = ("u", "v", "tfar", "primID", "geomID")
        out = parts[0] if len(parts) == 1 else {k: np.concatenate([p[k] for p in parts]) for k in keys}
        return out["tfar"], out["primID"], out["geomID"], out["u"], out["v"]

    def occluded(self, rays, *, threads=None, coherent=True, recorded=False):
        parts = self._run(rays, True, threads)
        return (parts[0] if len(parts) == 1 else np.concatenate(parts)) == 0

    def close(self) -> None:
        self._scene = None
