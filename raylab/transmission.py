"""The transmission pass: what a transparent hit lets through, in three modes of realism.

A hit on a material with transparency ``t < 1`` shows ``t·I_t + (1 − t)·I_behind`` (the course's
blend), where ``I_t`` is the surface's own lighting and ``I_behind`` is, by mode:

- ``blend``: the ray continued straight on (the course's approximation: what lies behind is
  projected onto the transparent surface), through any number of transparent surfaces;
- ``snell``: the ray bent at every interface by Snell's law ``r sin θ = r' sin θ'``
  (``raylab.shading.transparency.refract``), reflected where total internal reflection happens;
- ``fresnel``: both the reflected and the refracted ray, weighted by the dielectric Fresnel
  reflectance ``R`` and transmittance ``T = 1 − R`` (exact, or Schlick's approximation).

So blend and Snell differ only in the geometry of the path. Which way a ray crosses an interface
comes from the geometric side of the hit (``d · ng < 0``: entering the object, whose winding
gives ``ng`` outward), so meshes with consistent winding work whatever their vertex normals
say. The index outside every object is ``render.medium_ior`` (objects are not treated as nested
media: a ray leaving an object returns to the surrounding medium).

Depth limit: after ``render.max_depth`` transmission bounces the path stops and the background
colour stands in for ``I_behind`` (never NaN). Per-channel ``ior`` (dispersion) traces one path
per RGB channel.
"""

from __future__ import annotations

import numpy as np

from raylab.shading.transparency import fresnel, reflect, refract
from raylab.trace import offset_origins

__all__ = ["transmitted"]


def _ior_table(frame, channel):
    """(objects, 2 sides) index of refraction for ``channel`` (None: the first/only value)."""
    rows = []
    for obj in frame.objects:
        row = []
        for ior in obj.ior:
            values = np.atleast_1d(np.asarray(ior, dtype=np.float64))
            row.append(values[channel if (channel is not None and values.size == 3) else 0])
        rows.append(row)
    return np.asarray(rows, dtype=np.float64)


def _dispersive(frame, geom):
    return any(np.atleast_1d(np.asarray(i)).size == 3 and len(set(np.atleast_1d(i))) > 1
               for g in np.unique(geom) for i in frame.objects[g].ior)


def _continue(frame, origins_p, ng, error, directions, kind, depth, channel):
    from raylab.render import _radiance

    origins = offset_origins(origins_p, ng, directions, error)
    hits = frame.tracer.intersect(origins, directions, kind=kind, threads=frame.ray_threads)
    return _radiance(frame, directions, hits, depth + 1, channel=channel)


def transmitted(frame, hits, directions, idx, depth, channel=None):
    """Colour behind the transparent hits ``idx`` (m, 3), by the plan's transmission mode."""
    mode = frame.plan.transmission
    p = hits.position[idx]
    ng = hits.ng[idx]
    error = hits.error[idx]
    d = directions[idx]
    d = d / np.linalg.norm(d, axis=-1, keepdims=True)
    if mode == "blend":
        return _continue(frame, p, ng, error, d, "transmission", depth, channel)
    if channel is None and _dispersive(frame, hits.geom[idx]):
        out = np.empty((idx.size, 3))
        for c in range(3):
            out[:, c] = transmitted(frame, hits, directions, idx, depth, channel=c)[:, c]
        return out
    side = (np.einsum("ij,ij->i", d, ng) > 0).astype(np.int64)
    ior = _ior_table(frame, channel)[hits.geom[idx], side]
    eta = ior / frame.scene.render.medium_ior  # n_back / n_front of the outward normal ng
    bent, tir = refract(d, ng, eta)
    if mode == "snell":
        out = np.empty((idx.size, 3))
        for mask, kind in ((~tir, "refraction"), (tir, "reflection")):
            sel = np.flatnonzero(mask)
            if sel.size:
                out[sel] = _continue(frame, p[sel], ng[sel], error[sel], bent[sel], kind, depth, channel)
        return out
    # fresnel: R · L_reflected + T · L_refracted
    cos_i = -np.einsum("ij,ij->i", d, ng)
    r, t = fresnel(cos_i, eta, method=frame.scene.render.fresnel)
    out = r[:, None] * _continue(frame, p, ng, error, reflect(d, ng), "reflection", depth, channel)
    sel = np.flatnonzero((~tir) & (t > 0))
    if sel.size:
        out[sel] += t[sel, None] * _continue(
            frame, p[sel], ng[sel], error[sel], bent[sel], "refraction", depth, channel
        )
    return out
