"""Ray casting with Embree: the only package that knows Embree.

Data flow: a batch of rays (arrays) → :class:`Tracer` → a backend casts it
(:mod:`raylab.trace.backend`: ``embreex`` or ``packets``) → the tracer refines the answers into a
:class:`Hits` record (:mod:`raylab.trace.hits`: float64 positions, geometric normals and the
error bound each secondary ray is offset by).

- :mod:`raylab.trace.tracer`: :class:`Tracer` (the meshes, the queries, shading normals, the
  re-cast of recorded rays) and :class:`RayLog` (what one frame cast: counts and recordings);
- :mod:`raylab.trace.backend`: the backend protocol and which ray kinds are coherent;
- :mod:`raylab.trace.embreex`: ``embreex.EmbreeScene.run``, one ``rtcIntersect1`` per ray, split
  over threads (the reference);
- :mod:`raylab.trace.packets`: ``rtcIntersect16`` / ``rtcOccluded16`` from numba kernels on the
  Embree library inside the embreex wheel, tested against the first;
- :mod:`raylab.trace.rays`: the float32 rays Embree takes and the rule that makes any ray safe;
- :mod:`raylab.trace.rebase`: the traced frame, world coordinates less a per-scene shift, where
  Embree's float32 vertices and ray origins keep the scene's precision far from the origin;
- :mod:`raylab.trace.hits`: the hit record, its refinement and the ray offsets;
- :mod:`raylab.trace.spheres`: exact spheres, intersected in float64 beside Embree's meshes (the
  objects shaded ``exact`` whose shape is a sphere), with their own error bound.
"""

from raylab.trace.backend import COHERENT_KINDS, Backend
from raylab.trace.hits import OFFSET_GAMMA, Hits, error_bound, offset_origins
from raylab.trace.tracer import BACKENDS, RayLog, Tracer, packets_available

__all__ = [
    "BACKENDS",
    "COHERENT_KINDS",
    "OFFSET_GAMMA",
    "Backend",
    "Hits",
    "RayLog",
    "Tracer",
    "error_bound",
    "offset_origins",
    "packets_available",
]
