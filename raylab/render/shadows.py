"""Shadows: each light's direct term times the visibility of that light from the shaded point.

Visibility is a per-pixel factor multiplied into each light's direct (diffuse + specular) term,
in every shading mode, from a shadow ray cast at the exact hit point; the light's ambient term
is never shadowed. With shadows off (``render.shadows = false``) the image is OpenGL's
fixed-function result, and Gouraud then clamps at the vertices exactly as GL does.

Only points where a light's term can change the colour (``lit``: a channel > 0) cast a shadow
ray. Opaque occluders block the light; each transparent surface crossed (t < 1) scales it by
``1 − t``, so a closed glass object passes ``(1 − t)²`` (entering and leaving), the same rule
in every transmission mode.
"""

from __future__ import annotations

import math

import numpy as np

from raylab import numerics
from raylab.jit import njit
from raylab.numerics import JIT, JIT_PART, check3, unit
from raylab.trace import OFFSET_GAMMA, error_bound, offset_origins
from raylab.trace.rebase import shift_error

__all__ = ["count_lit", "light_short", "put_rows", "shadow_ray", "shadow_rays", "shadow_visibility",
           "shadowed_colour", "shadowed_colour_compiled", "shadowed_colour_numpy", "shadowed_sum_compiled",
           "shadowed_sum_numpy", "shadow_source", "tangent_plane_points"]


def tangent_plane_points(vertices, faces, vertex_normals, face, u, v, points):
    """Hanika's terminator-safe shadow-ray origins: ``p' = p − Σ_k b_k min(0, (p − p_k)·n_k) n_k``.

    Parameters
    ----------
    vertices, vertex_normals : (V, 3) float64 — mesh vertices and unit vertex normals.
    faces : (F, 3) int — vertex indices; ``face`` (m,) the face of each hit.
    u, v : (m,) float — the hits' barycentrics (``b = (1 − u − v, u, v)``, Embree's order).
    points : (m, 3) float64 — the hits, on the flat triangles.

    Returns
    -------
    (m, 3) float64: each hit projected onto the tangent plane of each of its triangle's vertices
    (the plane through ``p_k`` normal to ``n_k``) where it lies below it, the projections blended
    by the barycentrics. On a convex patch the flat triangle lies under its vertices' tangent
    planes, so ``p'`` rises toward the smooth surface the vertex normals describe; where the
    patch is concave (``(p − p_k)·n_k > 0``) the point stays.

    Notes
    -----
    Why: a smooth shading normal says "lit" up to the terminator of the smooth surface, while
    the flat facet under it already faces away from the light, so a shadow ray from the facet
    hits the neighbouring facets (the *shadow terminator* artefact). From ``p'`` it clears them.

    References
    ----------
    J. Hanika, "Hacking the shadow terminator", Ray Tracing Gems II, ch. 4 (2021).
    """
    tri = faces[face]
    u = np.asarray(u, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    out = np.array(points, dtype=np.float64, copy=True)
    for k, weight in enumerate((1.0 - u - v, u, v)):
        corner = vertices[tri[:, k]]
        normal = vertex_normals[tri[:, k]]
        below = np.minimum(numerics.dot(points - corner, normal), 0.0)
        out -= (weight * below)[:, None] * normal
    return out


def shadow_source(frame, hits, directions, sel):
    """Where the shadow rays of the hits ``sel`` leave from: ``(points, ng, error), rows`` as
    :func:`shadowed_colour` takes them.

    ``render.shadow_origin = "hit"``: the hits themselves. ``"tangent-planes"``: on objects
    shaded ``gouraud`` or ``phong`` (``frame.tangent_plane_objects``), front-side mesh hits moved
    by :func:`tangent_plane_points`, with an error bound that covers the move's arithmetic too.
    """
    smooth = frame.tangent_plane_objects
    if smooth is None:
        return (hits.position, hits.ng, hits.error), sel
    points = hits.position[sel]
    error = hits.error[sel]
    front = numerics.dot(directions[sel], hits.ng[sel]) < 0.0  # the side the vertex normals face
    move = np.flatnonzero(smooth[hits.geom[sel]] & (hits.face[sel] >= 0) & front)
    if move.size:
        tracer, r = frame.tracer, sel[move]
        points = points.copy()
        points[move] = tangent_plane_points(tracer.vertices, tracer.faces, tracer.vertex_normals, hits.face[r],
                                            hits.u[r], hits.v[r], points[move])
        error = error.copy()
        error[move] = error_bound(points[move], error[move] / OFFSET_GAMMA, tracer.shift)
    return (points, hits.ng[sel], error), np.arange(sel.size)


def shadowed_colour(frame, base, direct, lit, source, rows, sel, out):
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
                    vis = shadow_visibility(frame, *source, frame.lights[li], rows[need])
                put_rows(vis, need, visibility[k])  # visibility[k, need] = vis, without the GIL
                frame.lit_hits[li] += int(np.count_nonzero(vis))
    count_lit(frame, lit, [not s for s in shadows])
    frame.execution.shadowed_sum(base, direct, visibility, out, sel)


#: The shadowed sum's two executions (``Execution.shadowed_colour``) are this path: each takes
#: its own ``shadowed_sum`` from the frame's execution (the fused one: ``raylab.render.fused``).
shadowed_colour_numpy = shadowed_colour_compiled = shadowed_colour


def count_lit(frame, lit, unshadowed=None):
    """Add to ``frame.lit_hits`` the hits each active light lights (``lit`` (lights, m) bool: its
    term has a channel > 0) for the lights without shadow rays (``unshadowed``: a flag per active
    light; None: every one), whose lit hits are all that term lights."""
    for k, li in enumerate(frame.active):
        if unshadowed is None or unshadowed[k]:
            frame.lit_hits[li] += int(np.count_nonzero(lit[k]))


def shadowed_sum_numpy(base, direct, visibility, out, sel):
    """``out[sel] = clip(base + Σ_l v_l · direct_l, 0, 1)``, ``v_l · direct_l`` in its dtype."""
    colour = base
    for k in range(direct.shape[0]):
        colour = colour + direct[k] * visibility[k][:, None]
    out[sel] = np.clip(colour, 0.0, 1.0)


def shadowed_sum_compiled(base, direct, visibility, out, sel):
    """:func:`shadowed_sum_numpy` in one compiled pass (``shading.kernels.shadowed_sum_compiled``)."""
    from raylab.shading.kernels import shadowed_sum_compiled as shadowed_sum

    shadowed_sum(base, direct, visibility, out, sel)


def shadow_visibility(frame, points, ng, error, light, index):
    """Visibility in [0, 1] of ``light`` from the points ``index`` (1: unoccluded), (m,): float64,
    or bool (True: unoccluded) in a scene without transparent objects.

    Origins are pushed past the hit's error bound along ``ng``, on the light's side; the ray
    stops short of a positional light by the light position's own error bound.
    """
    position = np.asarray(light.position[:3], dtype=np.float64)
    shift = frame.tracer.shift
    if light.position[3] == 0.0:
        points, ng, error = points[index], ng[index], error[index]
        directions = np.broadcast_to(unit(position), points.shape)
        origins = offset_origins(points, ng, directions, error)
        tfar = np.full(points.shape[0], np.inf)
    else:  # compiled: origins pushed past the error bound, stopping short of the light
        n = index.shape[0]
        # float32 origins where only Embree reads them in world coordinates (it casts float32: the
        # same rounding, half the memory); the walk through transparent occluders continues from
        # them in float64, exact spheres take them unrounded (a float32 origin could fall back
        # inside the sphere it left), and a shifted tracer rounds them in its traced frame
        exact64 = frame.plan.transparent_objects or len(frame.tracer.spheres) > 0 or shift.any()
        origins = np.empty((n, 3), np.float64 if exact64 else np.float32)
        directions, tfar = np.empty((n, 3), np.float32), np.empty(n, np.float32)
        shadow_rays(np.ascontiguousarray(points), np.ascontiguousarray(ng), np.ascontiguousarray(error),
                    np.asarray(index, dtype=np.int64), position, light_short(position, shift), OFFSET_GAMMA,
                    shift, origins, directions, tfar)
    occluded = frame.tracer.occluded(origins, directions, tfar=tfar, kind="shadow", threads=frame.ray_threads,
                                     log=frame.ray_log)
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
        hits = frame.tracer.intersect(o, d, tfar=remaining, kind="shadow", threads=frame.ray_threads,
                                      log=frame.ray_log)
        idx = np.flatnonzero(hits.hit)
        t_obj = frame.hit_transparency(hits, d, idx)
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


def light_short(position, shift) -> float:
    """``‖L − shift‖∞ + shift_error(shift) / γ`` of a positional light ``L`` ((3,) world): its
    magnitude in the traced frame (``raylab.trace.rebase``) and the float64 rounding of world
    coordinates, the light's share of a shadow ray's stop (:func:`shadow_ray`; ``‖L‖∞`` without
    a shift)."""
    return float(np.max(np.abs(np.asarray(position, dtype=np.float64) - shift))) + shift_error(shift) / OFFSET_GAMMA


@njit(inline="always", **JIT_PART)
def shadow_ray(px, py, pz, nx, ny, nz, e, lx, ly, lz, light_short, gamma, sx, sy, sz):
    """The shadow ray toward a positional light ``L`` from ``p`` (geometric normal ``ng``, error
    bound ``e``), float64 ``(origin, direction, tfar)``: origin = p + sign(ng·(L − p)) · e · ng
    (sign +1 where ng·(L − p) >= 0); direction = L − origin; tfar = 1 − short / |direction| with
    short = γ (light_short + ‖origin − s‖∞), 0 when |direction| <= short, ``s = (sx, sy, sz)`` the
    tracer's shift (the float32 rounding of the segment's end is the traced frame's,
    ``raylab.trace.rebase``; ``light_short`` = ‖L − s‖∞ and the world coordinates' rounding,
    :func:`light_short`). The one statement of the rule: :func:`shadow_rays` and the fused band
    pipeline (``raylab.render.fused``) call it."""
    s = (lx - px) * nx + (ly - py) * ny + (lz - pz) * nz
    push = (1.0 if s >= 0.0 else -1.0) * e
    ox = px + push * nx
    oy = py + push * ny
    oz = pz + push * nz
    dx = lx - ox
    dy = ly - oy
    dz = lz - oz
    ax = abs(ox - sx)
    ay = abs(oy - sy)
    az = abs(oz - sz)
    mag = ax if ax > 0.0 else 0.0  # a NaN component is skipped
    mag = ay if ay > mag else mag
    mag = az if az > mag else mag
    distance = math.sqrt(dx * dx + dy * dy + dz * dz)
    short = gamma * (light_short + mag)
    return ox, oy, oz, dx, dy, dz, (1.0 - short / distance if distance > short else 0.0)


@njit(**JIT)
def shadow_rays(points, ng, error, index, light, light_short, gamma, shift, origins, directions, tfar):
    """Shadow rays toward a positional light from the points ``index`` (:func:`shadow_ray` each,
    the tracer's ``shift``; world origins, directions and tfar out, float32 for Embree or
    float64)."""
    check3(points)
    check3(ng)
    check3(origins)
    check3(directions)
    for i in range(index.shape[0]):
        j = index[i]
        ox, oy, oz, dx, dy, dz, tf = shadow_ray(points[j, 0], points[j, 1], points[j, 2], ng[j, 0], ng[j, 1],
                                                ng[j, 2], error[j], light[0], light[1], light[2], light_short, gamma,
                                                shift[0], shift[1], shift[2])
        origins[i, 0] = ox
        origins[i, 1] = oy
        origins[i, 2] = oz
        directions[i, 0] = dx
        directions[i, 1] = dy
        directions[i, 2] = dz
        tfar[i] = tf


@njit(**JIT)
def put_rows(values, rows, out):
    """``out[rows] = values`` (1-D; numpy's fancy assignment holds the GIL, this does not)."""
    for i in range(rows.shape[0]):
        out[rows[i]] = values[i]
