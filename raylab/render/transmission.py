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
say. Each ray carries the stack of objects it is inside, so nested glass refracts at every
interface by the ratio of the indices that meet there; outside every object the index is
``render.medium_ior``. A camera placed inside a glass object works too: its rays' first interface
is a leaving one, bent from the glass to what lies outside it.

Depth limit: after ``render.max_depth`` transmission bounces the path stops and the background
colour stands in for ``I_behind`` (never NaN). Per-channel ``ior`` (dispersion) traces one path
per RGB channel.

Counted per frame (``Render.stats["stability"]``): every refraction event that was total internal
reflection (Snell and Fresnel; one per channel path through dispersive glass), and, in
``raylab.render.radiance``, every transmitted ray the depth limit stopped.

The colour along each continued ray is the renderer's radiance again (surface, then
transmission): :func:`transmitted` takes that function as its ``radiance`` argument, so this
module and :mod:`raylab.render.radiance` do not import each other.
"""

from __future__ import annotations

import numba
import numpy as np

from raylab import vectors
from raylab.shading.transparency import fresnel, reflect, refract
from raylab.trace import offset_origins
from raylab.vectors import JIT

__all__ = ["media_after_interface", "media_after_interface_compiled", "media_after_interface_numpy",
           "refract_compiled", "refract_numpy", "transmitted"]


def _ior_table(frame, channel):
    """(objects, 2 sides) index of refraction for ``channel`` (None: the first/only value)."""
    return frame.ior_rgb[:, :, 0 if channel is None else channel]


def _dispersive(frame, geom):
    """Whether any object hit has an index that differs between RGB channels."""
    return bool(frame.dispersive.any() and frame.dispersive[geom].any())


def _continue(frame, origins_p, ng, error, directions, kind, depth, channel, media, radiance):
    origins = offset_origins(origins_p, ng, directions, error)
    hits = frame.tracer.intersect(origins, directions, kind=kind, threads=frame.ray_threads, log=frame.ray_log)
    return radiance(frame, directions, hits, depth + 1, channel=channel, media=media)


def _without(media, geom):
    """The stacks with object ``geom`` (one per row) taken out: what a ray leaving it is in."""
    return np.where(media == geom[:, None], -1, media)


def _top(media):
    """Innermost enclosing object of each stack (its last entry), −1 for the surrounding medium."""
    filled = media >= 0
    last = media.shape[1] - 1 - np.argmax(filled[:, ::-1], axis=1)
    return np.where(filled.any(axis=1), media[np.arange(media.shape[0]), last], -1)


def _with(media, geom):
    """The stacks with ``geom`` pushed on top (entering it): the first free slot after the top."""
    out = media.copy()
    filled = out >= 0
    slot = np.where(filled.any(axis=1), out.shape[1] - np.argmax(filled[:, ::-1], axis=1), 0)
    slot = np.minimum(slot, out.shape[1] - 1)  # full stack (deeper than max_depth): keep innermost
    out[np.arange(out.shape[0]), slot] = geom
    return out


def media_after_interface_numpy(stacks, geom, leaving):
    """``(enclosing, crossed)`` of rays meeting the surface of object ``geom`` (one per row):
    the innermost object enclosing the surface (−1: none), and the stacks after the crossing."""
    outside_stacks = np.where(leaving[:, None], _without(stacks, geom), stacks)
    enclosing = _top(outside_stacks)
    crossed = np.where(leaving[:, None], outside_stacks, _with(stacks, geom))  # after refraction
    return enclosing, crossed


def media_after_interface_compiled(stacks, geom, leaving):
    """:func:`media_after_interface_numpy` in one pass (:func:`media_after_interface`)."""
    enclosing, crossed = np.empty(geom.shape[0], np.int64), np.empty_like(stacks)
    media_after_interface(stacks, geom, leaving, enclosing, crossed)
    return enclosing, crossed


def refract_numpy(d, ng, eta):
    """``shading.transparency.refract``: the bent directions and the total-internal-reflection mask."""
    return refract(d, ng, eta)


def refract_compiled(d, ng, eta):
    """:func:`refract_numpy`'s values, bit for bit, compiled (``shading.kernels.refract_compiled``)."""
    from raylab.shading.kernels import refract_compiled as bend

    return bend(d, ng, eta)


def transmitted(frame, hits, directions, idx, depth, channel=None, media=None, *, radiance):
    """Colour behind the transparent hits ``idx`` (m, 3), by the plan's transmission mode.

    ``radiance(frame, directions, hits, depth, channel=, media=)``: the colour along continued
    rays (``raylab.render.radiance.radiance``).

    ``media`` (n, max_depth + 1) int: per ray, the stack of objects it is inside (innermost
    last, −1 padding; None: all rays in the surrounding medium). Snell and Fresnel bend each ray
    with ``η = n_object / n_outside``, where ``n_outside`` is the index of the innermost object
    enclosing the surface (``render.medium_ior`` when none), so nested glass refracts at every
    interface by the ratio of the two indices that meet there.
    """
    mode = frame.plan.transmission
    p = hits.position[idx]
    ng = hits.ng[idx]
    error = hits.error[idx]
    d = directions[idx]
    d = d / vectors.norm(d)[:, None]
    if mode == "blend":
        return _continue(frame, p, ng, error, d, "transmission", depth, channel, None, radiance)
    if channel is None and _dispersive(frame, hits.geom[idx]):
        out = np.empty((idx.size, 3))
        for c in range(3):
            out[:, c] = transmitted(frame, hits, directions, idx, depth, channel=c, media=media,
                                    radiance=radiance)[:, c]
        return out
    geom = hits.geom[idx].astype(np.int64)
    stacks = (np.full((idx.size, frame.plan.max_depth + 1), -1, np.int64) if media is None else media[idx])
    leaving = np.einsum("ij,ij->i", d, ng) > 0
    table = _ior_table(frame, channel)
    ior = table[geom, leaving.astype(np.int64)]
    enclosing, crossed = frame.execution.media_after_interface(stacks, geom, leaving)
    n_outside = np.where(enclosing >= 0, table[np.maximum(enclosing, 0), 1], frame.scene.render.medium_ior)
    eta = ior / n_outside  # n_back / n_front of the outward normal ng
    bent, tir = frame.execution.refract(d, ng, eta)
    frame.total_internal_reflections += int(np.count_nonzero(tir))  # this level's (and channel's) TIR events
    if mode == "snell":
        out = np.empty((idx.size, 3))
        for mask, kind, after in ((~tir, "refraction", crossed), (tir, "reflection", stacks)):
            sel = np.flatnonzero(mask)
            if sel.size:
                out[sel] = _continue(frame, p[sel], ng[sel], error[sel], bent[sel], kind, depth, channel, after[sel],
                                     radiance)
        return out
    # fresnel: R · L_reflected + T · L_refracted
    cos_i = -np.einsum("ij,ij->i", d, ng)
    r, t = fresnel(cos_i, eta, method=frame.scene.render.fresnel)
    out = np.zeros((idx.size, 3))
    sel = np.flatnonzero(r > 0)  # exact zeros cast nothing (e.g. η = 1: no interface at all)
    if sel.size:
        out[sel] = r[sel, None] * _continue(frame, p[sel], ng[sel], error[sel], reflect(d[sel], ng[sel]),
                                            "reflection", depth, channel, stacks[sel], radiance)
    sel = np.flatnonzero((~tir) & (t > 0))
    if sel.size:
        out[sel] += t[sel, None] * _continue(
            frame, p[sel], ng[sel], error[sel], bent[sel], "refraction", depth, channel, crossed[sel], radiance
        )
    return out


@numba.njit(**JIT)
def media_after_interface(stacks, geom, leaving, enclosing, crossed):
    """The medium stacks of rays meeting the surface of object ``geom`` (one per row).

    The numpy statement (:func:`media_after_interface_numpy`): ``outside = _without(stacks, geom)`` where ``leaving``,
    else ``stacks``; ``enclosing = _top(outside)`` (the innermost object enclosing the surface,
    −1 for none); ``crossed`` = ``outside`` where leaving, else ``_with(stacks, geom)`` (the
    stack after crossing the interface).
    """
    depth = stacks.shape[1]
    for i in range(stacks.shape[0]):
        g = geom[i]
        last = -1
        for k in range(depth):
            v = stacks[i, k]
            if leaving[i] and v == g:
                v = -1
            crossed[i, k] = v
            if v >= 0:
                last = k
        enclosing[i] = crossed[i, last] if last >= 0 else -1
        if not leaving[i]:  # entering: pushed on the first slot after the top (the innermost kept)
            crossed[i, min(last + 1, depth - 1)] = g
