"""What a ray-casting backend is: the one protocol the tracer casts through.

A backend holds one committed Embree scene of float32 meshes (``geomID`` = the mesh's index in
the list it was built from, ``primID`` = its triangle index) and answers batches of rays as
arrays. It never refines, counts or records: :class:`raylab.trace.Tracer` does that once, for
every backend alike, so two backends are two answers to the same questions (and the tests
hold them together).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

__all__ = ["COHERENT_KINDS", "Backend"]

#: Ray kinds cast with Embree's coherent flag (camera rays and shadow rays kept in image order);
#: scattered batches (refraction, reflection) are faster with the incoherent flag (the figures:
#: benchmarks/README.md).
COHERENT_KINDS = frozenset({"primary", "shadow", "transmission"})


class Backend(Protocol):
    """One Embree scene behind :class:`raylab.trace.Tracer`.

    Its meshes are in the tracer's traced frame (world coordinates less the tracer's ``shift``,
    ``raylab.trace.rebase``). ``rays(origins, directions, tfar)`` gives a batch of world rays as
    this backend casts it (its own conversion to the traced frame; every degenerate ray a null
    ray, ``raylab.trace.rays.ray_or_null``), and ``intersect`` / ``occluded`` take that batch, or,
    with ``recorded=True``, float32 rays already made safe in the traced frame
    (``raylab.trace.rays.float32_rays``: a recorded batch re-cast).
    """

    name: str
    #: True where :meth:`rays` gives float32 copies already made safe (what a recording keeps)
    float32_copies: bool

    def rays(self, origins, directions, tfar) -> tuple:
        """The batch ``(origins, directions, tfar)`` as :meth:`intersect` and :meth:`occluded` take it."""

    def intersect(self, rays, *, tile_width, threads, coherent, recorded=False) -> tuple:
        """Closest hits ``(t, prim, geom, u, v)``: float32 ``t`` (inf on a miss), int32 ids (−1 on
        a miss), float32 barycentrics ``p = (1 − u − v) v0 + u v1 + v v2``."""

    def occluded(self, rays, *, threads, coherent, recorded=False) -> np.ndarray:
        """(n,) bool: True where something lies on the segment ``(0, tfar)``."""

    def close(self) -> None:
        """Release the scene."""
