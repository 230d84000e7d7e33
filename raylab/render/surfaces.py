"""Surfaces: the colour of each hit, by its object's shading mode, with the flat and Gouraud caches.

Where lighting is evaluated, per shading mode (the course's three models plus a reference):

- ``flat``: once per face, at its centroid, with the face normal (``GL_FLAT``);
- ``gouraud``: once per vertex seen in the frame, with the vertex normals, interpolated with the
  hit's barycentrics (``GL_SMOOTH``);
- ``phong``: per hit, with the interpolated and renormalised vertex normal;
- ``exact``: per hit, on the true primitive: a sphere is traced as the true sphere
  (:mod:`raylab.trace.spheres`: its hit and normal are already exact); other primitives' mesh
  hits are moved along their rays onto the analytic surface
  (``shading.interpolation.exact_surface_points``), with the analytic normal there.

Flat and Gouraud lighting is computed once per frame for what is seen (the object's
``cache``), so a face or vertex seen by many hits is lit once. With compiled kernels, the Phong
hits of every object side of a band are lit in one call, and the flat and shadowed Gouraud ones
looked up side by side; each batch casts its shadow rays together (a frame of 59 objects made
about 70 calls per band object by object). Each light's direct term is then multiplied by its
shadow visibility (:mod:`raylab.render.shadows`).

The numpy statements (``*_numpy``) and their compiled twins (``*_compiled``) sit side by side;
a frame picks one set (``raylab.render.frame.Execution``).
"""

from __future__ import annotations

import math

import numpy as np

from raylab.jit import njit
from raylab import numerics
from raylab.numerics import JIT, check3, maximum_scalar, unit
from raylab.render.geometry import transform_points
from raylab.render.shadows import count_lit, shadow_source
from raylab.scene.geometry import Sphere
from raylab.shading.interpolation import (BISECTIONS, BRACKET_DOUBLINGS, NEWTON_ITERATIONS,
                                          exact_surface_points)
from raylab.trace import OFFSET_GAMMA, error_bound

__all__ = [
    "barycentric_rows",
    "base_colour",
    "exact_points_compiled",
    "exact_points_numpy",
    "face_centroids",
    "face_centroids_compiled",
    "face_centroids_numpy",
    "gouraud_terms_compiled",
    "gouraud_terms_numpy",
    "group_hits",
    "lighting_compiled",
    "lighting_numpy",
    "shade_compiled",
    "shade_grouped",
    "shade_numpy",
    "sphere_surface_points",
]


# ---------------------------------------------------------------------------------------
# Lighting at points
# ---------------------------------------------------------------------------------------
def base_colour(frame, obj, side):
    """``e_cm + a_cs · a_cm`` of one object side (3,) float64, computed once per frame."""
    key = ("base", side)
    if key not in obj.cache:
        mat = obj.materials[side]
        obj.cache[key] = np.asarray(mat.emission[:3]) + frame.model_ambient * np.asarray(mat.ambient[:3])
    return obj.cache[key]


def lighting_numpy(frame, obj, side, points, normals, wo, *, rows=None, normal_sign=1.0, wo_from_rays=False):
    """Unshadowed lighting at ``points[rows]`` (all points by default), every active light.

    ``normals`` (m, 3): unit normals of the points lit, used as ``normal_sign · normals``;
    ``wo``: (3,) or one row per point, indexed like ``points``; with ``wo_from_rays`` it holds
    ray directions and the viewer direction is ``−unit(direction)``.

    Returns ``(base, direct, lit)``: ``base`` (m, 3) float64, the emission, the scene ambient
    and every light's ambient term; ``direct`` (L, m, 3) each light's diffuse + specular term in
    the shading precision (``render.precision``); ``lit`` (L, m) where a channel of ``direct``
    is > 0 (where a shadow ray can change the colour).

    The numpy model functions (``shading.opengl.light_terms``) light by light;
    :func:`lighting_compiled` is the same in one compiled call, tested equal to it.
    """
    from raylab.shading.opengl import light_terms

    lights = [frame.lights[li] for li in frame.active]
    material = obj.materials[side]
    wo = np.asarray(wo, dtype=np.float64)
    if rows is not None:
        points = points[rows]
        wo = wo[rows] if wo.ndim == 2 else wo
    if wo_from_rays:
        wo = -unit(wo)
    dt = frame.dtype
    p, n = points.astype(dt), (normal_sign * normals).astype(dt)
    wo = np.broadcast_to(wo, p.shape).astype(dt)
    base = np.broadcast_to(base_colour(frame, obj, side), p.shape).copy()
    direct = np.empty((len(lights),) + p.shape, dtype=dt)
    for k, light in enumerate(lights):
        amb, dif, spe = light_terms(p, n, wo, light, material, **obj.methods)
        base += amb
        direct[k] = dif + spe
    return base, direct, numerics.any_positive(direct)


def lighting_compiled(frame, obj, side, points, normals, wo, *, rows=None, normal_sign=1.0, wo_from_rays=False):
    """:func:`lighting_numpy` in one numba kernel (``shading.kernels.lighting_compiled``)."""
    from raylab.shading.kernels import lighting_compiled as light_points

    return light_points(points, normals, wo, [frame.lights[li] for li in frame.active], obj.materials[side],
                        base_colour(frame, obj, side), dtype=frame.dtype, rows=rows, normal_sign=normal_sign,
                        wo_from_rays=wo_from_rays, **obj.methods)


# ---------------------------------------------------------------------------------------
# The flat and Gouraud caches (per frame)
# ---------------------------------------------------------------------------------------
def face_centroids_numpy(vertices, faces, index):
    """The centroids of faces ``index``, where flat shading lights a face: (m, 3) float64."""
    return vertices[faces[index]].mean(axis=1)


def face_centroids_compiled(vertices, faces, index):
    """:func:`face_centroids_numpy` in one pass (:func:`face_centroids`), without the (m, 3, 3) gather."""
    points = np.empty((index.size, 3))
    face_centroids(vertices, faces, index, points)
    return points


def _cached_lighting(frame, obj, side, kind, seen):
    """Per-vertex (Gouraud) or per-face (flat) lighting, computed once per frame for what is seen
    (``seen``: vertex or face indices, any shape, repeats allowed)."""
    with frame.cache_lock:
        todo, points, normals = _cache_todo(frame, obj, side, kind, seen)
        if todo.size:
            b, d, _ = frame.execution.lighting(frame, obj, side, points, normals, frame.viewer(points))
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
    else:
        points = frame.execution.face_centroids(obj.vertices, obj.faces, todo)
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
            runs = [LightingGroup(todo.size, obj.materials[side], tuple(base_colour(frame, obj, side)), 1.0,
                                  **obj.methods) for obj, side, kind, todo, _, _ in pending]
            base, direct, _ = lighting_compiled_groups(
                points, np.concatenate([p[5] for p in pending]), frame.viewer(points),
                [frame.lights[li] for li in frame.active], runs, dtype=frame.dtype)
            lo = 0
            for obj, side, kind, todo, _, _ in pending:
                _cache_fill(obj, side, kind, todo, base[lo:lo + todo.size], direct[:, lo:lo + todo.size])
                lo += todo.size
        return [obj.cache[(kind, side)][1:] for obj, side, kind, _ in requests]


def _barycentric_weights(hits, sel):
    """(m, 3) weights ``(1 − u − v, u, v)`` of the hits ``sel`` for their face's three vertices."""
    return np.stack([1 - hits.u[sel] - hits.v[sel], hits.u[sel], hits.v[sel]], axis=1)


def gouraud_terms_numpy(obj, hits, sel, base_v, direct_v):
    """Per-vertex ``base_v`` (V, 3) and ``direct_v`` (L, V, 3) interpolated at the hits ``sel``
    with their barycentrics: ``(base (m, 3), direct (L, m, 3))``."""
    tri = obj.faces[hits.prim[sel]]
    w = _barycentric_weights(hits, sel)[:, :, None]
    base = np.sum(base_v[tri] * w, axis=1)
    direct = np.stack([np.sum(dv[tri] * w, axis=1) for dv in direct_v]) if len(direct_v) else \
        np.empty((0, sel.size, 3))
    return base, direct


def gouraud_terms_compiled(obj, hits, sel, base_v, direct_v):
    """:func:`gouraud_terms_numpy` row by row (:func:`barycentric_rows`), without the (m, 3, 3)
    temporaries."""
    base = np.empty((sel.size, 3))
    direct = np.empty((len(direct_v), sel.size, 3))
    for k, values in enumerate((base_v, *direct_v)):
        barycentric_rows(values, obj.faces, hits.prim, hits.u, hits.v, sel, base if k == 0 else direct[k - 1])
    return base, direct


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
        base, direct = frame.execution.gouraud_terms(obj, hits, sel, base_v, direct_v)
    else:  # flat
        local_face = hits.prim[sel].astype(np.int64)
        base_f, direct_f = cached or _cached_lighting(frame, obj, side, "face", local_face)
        base = base_f[local_face]
        direct = direct_f[:, local_face]
    return base, direct, numerics.any_positive(direct)


# ---------------------------------------------------------------------------------------
# Exact shading: the hit moved onto the analytic surface
# ---------------------------------------------------------------------------------------
def exact_points_numpy(analytic, p_obj, d_obj):
    """Object-space hits ``p_obj`` moved along their rays ``d_obj`` onto the analytic surface."""
    return exact_surface_points(analytic, p_obj, d_obj)


def exact_points_compiled(analytic, p_obj, d_obj):
    """:func:`exact_points_numpy`, for a sphere in one compiled pass (:func:`sphere_surface_points`)."""
    if not isinstance(analytic, Sphere):
        return exact_surface_points(analytic, p_obj, d_obj)
    refined = np.empty_like(p_obj)
    sphere_surface_points(p_obj, np.ascontiguousarray(d_obj), float(analytic.radius), NEWTON_ITERATIONS, refined)
    return refined


# ---------------------------------------------------------------------------------------
# Shading hits
# ---------------------------------------------------------------------------------------
def shade_numpy(frame, hits, directions, idx, out, view=None):
    """Surface colour I_t (clamped lighting) of hits ``idx``, written to ``out[idx]`` (float64, or
    the float32 image rows), object by object and side by side."""
    two_side = frame.scene.light_model.two_side
    geom = hits.geom[idx]
    back_facing = numerics.dot(directions[idx], hits.ng[idx]) > 0 if two_side else None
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


def shade_compiled(frame, hits, directions, idx, out, view=None):
    """:func:`shade_numpy` with the hits grouped in one pass without the GIL (:func:`group_hits`, a
    counting sort), the Phong groups lit in one call and the flat and shadowed Gouraud ones looked
    up side by side, bit for bit what object by object gives."""
    shade_grouped(frame, hits, directions, idx, out, view, _shade_phong_groups)


def shade_grouped(frame, hits, directions, idx, out, view, shade_phong):
    """:func:`shade_compiled` with its Phong groups handed to ``shade_phong(frame, hits,
    directions, groups, out, view)`` (``groups``: (object, side, rows)): the fused band pipeline
    (``raylab.render.fused``) lights and shadows them in one compiled call."""
    two_side = frame.scene.light_model.two_side
    order = np.empty(idx.size, np.int64)
    starts = np.empty(2 * len(frame.objects) + 1, np.int64)
    group_hits(idx, hits.geom, len(frame.objects), two_side, np.ascontiguousarray(directions), hits.ng, order, starts)
    phong, cached = [], []  # batched: Phong's terms come in the shading dtype, the caches' in float64
    shadows = any(frame.plan.lights[li].shadows for li in frame.active)
    for group in np.flatnonzero(starts[1:] > starts[:-1]):
        oi, side = divmod(int(group), 2)
        obj, rows = frame.objects[oi], order[starts[group]:starts[group + 1]]
        if obj.shading == "phong":
            phong.append((obj, side, rows))
        elif obj.shading == "flat" or (obj.shading == "gouraud" and shadows):
            cached.append((obj, side, rows))
        else:
            _shade_object(frame, obj, side, hits, directions, rows, out, view)
    if phong:
        shade_phong(frame, hits, directions, phong, out, view)
    if cached:
        _shade_cached_groups(frame, hits, directions, cached, out)


def _shade_phong_groups(frame, hits, directions, groups, out, view=None):
    """Phong hits of several object sides (``groups``: (object, side, rows)) lit in one compiled
    call, their shadow rays cast in one batch per light: what ``_shade_object`` gives group by
    group, bit for bit, without its per-object calls."""
    from raylab.shading.kernels import LightingGroup, lighting_compiled_groups

    two_side = frame.scene.light_model.two_side
    local_viewer = frame.scene.light_model.local_viewer
    sel = groups[0][2] if len(groups) == 1 else np.concatenate([rows for _, _, rows in groups])
    normals = frame.tracer.shading_normals(hits, sel)
    runs = [LightingGroup(rows.size, obj.materials[side], tuple(base_colour(frame, obj, side)),
                          -1.0 if (side == 1 and two_side) else 1.0, **obj.methods) for obj, side, rows in groups]
    base, direct, lit = lighting_compiled_groups(
        hits.position, normals, (directions if view is None else view) if local_viewer else frame.backward,
        [frame.lights[li] for li in frame.active], runs, dtype=frame.dtype, rows=sel, wo_from_rays=local_viewer)
    frame.execution.shadowed_colour(frame, base, direct, lit, *shadow_source(frame, hits, directions, sel), sel, out)


def _shade_cached_groups(frame, hits, directions, groups, out):
    """Flat and shadowed Gouraud hits of several object sides (``groups``: (object, side, rows)):
    each side's cached terms, then one shadowed sum, with one batch of shadow rays per light."""
    cached = _cached_lighting_many(frame, [_cache_request(obj, side, hits, rows) for obj, side, rows in groups])
    terms = [_cached_terms(frame, obj, side, hits, rows, lit) for (obj, side, rows), lit in zip(groups, cached)]
    sel = np.concatenate([rows for _, _, rows in groups])
    base = np.concatenate([t[0] for t in terms])
    direct = np.concatenate([t[1] for t in terms], axis=1)
    lit = np.concatenate([t[2] for t in terms], axis=1)
    frame.execution.shadowed_colour(frame, base, direct, lit, *shadow_source(frame, hits, directions, sel), sel, out)


def _shade_object(frame, obj, side, hits, directions, sel, out, view=None):
    """Colour of the hits ``sel`` of one object side, written to ``out[sel]``; ``view`` (n, 3):
    the local viewer's rays (``p − eye``) where they are not ``directions`` (``radiance``)."""
    sign = -1.0 if (side == 1 and frame.scene.light_model.two_side) else 1.0
    shadows = [frame.plan.lights[li].shadows for li in frame.active]  # gouraud without any: GL's order
    local_viewer = frame.scene.light_model.local_viewer
    # shadow rays leave from ``source`` (points, geometric normals, error bounds) at rows ``rows``
    source, rows = shadow_source(frame, hits, directions, sel)
    if obj.shading == "phong" or (obj.shading == "exact" and obj.exact_primitive):
        # phong: the interpolated vertex normal; traced as the true sphere: the hit is on it, its normal exact
        normals = frame.tracer.shading_normals(hits, sel) if obj.shading == "phong" else hits.ng[sel]
        base, direct, lit = frame.execution.lighting(
            frame, obj, side, hits.position, normals,
            (directions if view is None else view) if local_viewer else frame.backward, rows=sel,
            normal_sign=sign, wo_from_rays=local_viewer)
    elif obj.shading == "exact":  # on the true primitive: the mesh hit moved along the ray, its normal
        p_obj = transform_points(obj.object_from_world, hits.position[sel])
        d_obj = directions[sel] @ obj.object_from_world[:3, :3].T
        p_obj = frame.execution.exact_points(obj.analytic, p_obj, d_obj)
        points = transform_points(np.linalg.inv(obj.object_from_world), p_obj)
        normals = unit(obj.analytic.normal(p_obj).astype(np.float64) @ obj.normal_matrix.T)
        # shadow rays leave the true surface too (the inscribed mesh would shadow its own facets),
        # pushed past the mesh where it rises above that surface (the torus's saddle: speckles)
        source = (points, normals,
                  error_bound(points, hits.error[sel] / OFFSET_GAMMA, frame.tracer.shift) + obj.mesh_rise)
        rows = np.arange(sel.size)
        base, direct, lit = frame.execution.lighting(
            frame, obj, side, points, normals,
            (directions[sel] if view is None else points - frame.eye) if local_viewer else frame.backward,
            normal_sign=sign, wo_from_rays=local_viewer)
    elif obj.shading == "gouraud" and not any(shadows):  # GL: clamp at the vertices, then interpolate
        tri = obj.faces[hits.prim[sel]]
        base_v, direct_v = _cached_lighting(frame, obj, side, "vertex", tri)
        colour_v = np.clip(base_v + direct_v.sum(axis=0), 0.0, 1.0)
        out[sel] = np.einsum("nkc,nk->nc", colour_v[tri], _barycentric_weights(hits, sel))
        count_lit(frame, numerics.any_positive(frame.execution.gouraud_terms(obj, hits, sel, base_v, direct_v)[1]))
        return
    else:  # flat, or gouraud with shadows
        base, direct, lit = _cached_terms(frame, obj, side, hits, sel)
    frame.execution.shadowed_colour(frame, base, direct, lit, source, rows, sel, out)


# ---------------------------------------------------------------------------------------
# Compiled twins (each runs its numpy statement's operations in its order: bit for bit, tested)
# ---------------------------------------------------------------------------------------
@njit(**JIT)
def group_hits(idx, geom, n_objects, two_side, directions, ng, order, starts):
    """The hit rows ``idx`` grouped by object and side, as :func:`shade_numpy` splits them:
    group ``2 · geom + back`` with ``back = numerics.dot(direction, ng) > 0`` when ``two_side``
    (else 0). ``order`` (m,) receives the rows group by group, each group in the order of ``idx``
    (a stable counting sort, as ``np.flatnonzero`` of each group's mask gives them);
    ``starts`` (2 · n_objects + 1,) the group boundaries."""
    check3(directions)
    check3(ng)
    m = idx.shape[0]
    groups = 2 * n_objects
    counts = np.zeros(groups, np.int64)
    key = np.empty(m, np.int64)
    for i in range(m):
        r = idx[i]
        back = 0
        if two_side:
            d = directions[r, 0] * ng[r, 0] + directions[r, 1] * ng[r, 1] + directions[r, 2] * ng[r, 2]
            back = 1 if d > 0 else 0
        k = 2 * geom[r] + back
        key[i] = k
        counts[k] += 1
    starts[0] = 0
    for g in range(groups):
        starts[g + 1] = starts[g] + counts[g]
    fill = starts[:groups].copy()
    for i in range(m):
        k = key[i]
        order[fill[k]] = idx[i]
        fill[k] += 1


@njit(**JIT)
def barycentric_rows(values, faces, prim, u, v, rows, out):
    """``out[i] = w0 x0 + w1 x1 + w2 x2``: per-vertex ``values`` (V, 3) interpolated at hit
    ``rows[i]`` (its face ``prim``, barycentrics ``u``, ``v``; ``w0 = 1 − u − v``), summed in
    that order: ``np.sum(values[faces[prim]] * w[..., None], axis=1)``, Gouraud's interpolation."""
    check3(values)
    check3(out)
    for i in range(rows.shape[0]):
        r = rows[i]
        f = prim[r]
        a = u[r]
        b = v[r]
        c = 1.0 - a - b
        i0 = faces[f, 0]
        i1 = faces[f, 1]
        i2 = faces[f, 2]
        out[i, 0] = c * values[i0, 0] + a * values[i1, 0] + b * values[i2, 0]
        out[i, 1] = c * values[i0, 1] + a * values[i1, 1] + b * values[i2, 1]
        out[i, 2] = c * values[i0, 2] + a * values[i1, 2] + b * values[i2, 2]


@njit(**JIT)
def face_centroids(vertices, faces, index, out):
    """``out[i]`` = the centroid of face ``index[i]``, ``(v0 + v1 + v2) / 3`` summed in that order:
    ``vertices[faces[index]].mean(axis=1)``, where flat shading lights a face."""
    check3(vertices)
    check3(out)
    for i in range(index.shape[0]):
        f = index[i]
        i0 = faces[f, 0]
        i1 = faces[f, 1]
        i2 = faces[f, 2]
        out[i, 0] = (vertices[i0, 0] + vertices[i1, 0] + vertices[i2, 0]) / 3.0
        out[i, 1] = (vertices[i0, 1] + vertices[i1, 1] + vertices[i2, 1]) / 3.0
        out[i, 2] = (vertices[i0, 2] + vertices[i1, 2] + vertices[i2, 2]) / 3.0


@njit(inline="always", **JIT)
def _sphere_slope(px, py, pz, dx, dy, dz):
    """``Sphere.normal(p) · d``: ``raylab.scene.shape.unit_rows(p, (0, 1, 0))`` (scaled by the largest
    component, the zero vector's fallback), then ``numerics.dot``, in their operation order."""
    scale = maximum_scalar(maximum_scalar(abs(px), abs(py)), abs(pz))
    zero = scale == 0.0
    s = 1.0 if zero else scale
    x, y, z = px / s, py / s, pz / s
    length = math.sqrt(x * x + y * y + z * z)
    ln = 1.0 if zero else length
    ux, uy, uz = x / ln, y / ln, z / ln
    if zero:
        ux, uy, uz = 0.0, 1.0, 0.0
    return ux * dx + uy * dy + uz * dz


@njit(**JIT)
def sphere_surface_points(p0, d, radius, iterations, out):
    """``shading.interpolation.exact_surface_points`` for a ``Sphere`` of ``radius`` (object space):
    Newton on ``f = |p| − r`` along each unit ray, bracketed and bisected where it does not converge
    (:func:`_sphere_bracketed_root`), the mesh point kept where that finds no root either.
    The numpy statement's operations in its order, row by row (bit for bit; tested)."""
    check3(p0)
    check3(d)
    check3(out)
    for i in range(p0.shape[0]):
        x0, y0, z0 = p0[i, 0], p0[i, 1], p0[i, 2]
        dx, dy, dz = d[i, 0], d[i, 1], d[i, 2]
        dl = math.sqrt(dx * dx + dy * dy + dz * dz)
        dx, dy, dz = dx / dl, dy / dl, dz / dl
        scale = maximum_scalar(maximum_scalar(abs(x0), abs(y0)), abs(z0)) + 1e-300
        t = 0.0
        for _ in range(iterations):
            px, py, pz = x0 + t * dx, y0 + t * dy, z0 + t * dz
            f = math.sqrt(px * px + py * py + pz * pz) - radius
            slope = _sphere_slope(px, py, pz, dx, dy, dz)
            t = t - (f / slope if abs(slope) > 1e-3 else 0.0)
        px, py, pz = x0 + t * dx, y0 + t * dy, z0 + t * dz
        f = abs(math.sqrt(px * px + py * py + pz * pz) - radius)
        if not (f <= 1e-9 * scale and abs(t) <= 0.5 * scale):  # bracketed and bisected instead
            t = _sphere_bracketed_root(x0, y0, z0, dx, dy, dz, radius, scale)
            px, py, pz = x0 + t * dx, y0 + t * dy, z0 + t * dz
            f = abs(math.sqrt(px * px + py * py + pz * pz) - radius)
        if f <= 1e-9 * scale and abs(t) <= 0.5 * scale:
            out[i, 0], out[i, 1], out[i, 2] = px, py, pz
        else:
            out[i, 0], out[i, 1], out[i, 2] = x0, y0, z0


@njit(inline="always", **JIT)
def _sign(x):
    """``np.sign`` of one float: NaN for NaN."""
    return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else (0.0 if x == 0.0 else x))


@njit(inline="always", **JIT)
def _sphere_distance(x0, y0, z0, dx, dy, dz, t, radius):
    px, py, pz = x0 + t * dx, y0 + t * dy, z0 + t * dz
    return math.sqrt(px * px + py * py + pz * pz) - radius


@njit(**JIT)
def _sphere_bracketed_root(x0, y0, z0, dx, dy, dz, radius, scale):
    """``shading.interpolation._bracketed_roots`` of one ray on a sphere, in its operations'
    order: the far end at ``t = f(0)·2^k``, then the bisections; 0 where no sign change is found."""
    f0 = math.sqrt(x0 * x0 + y0 * y0 + z0 * z0) - radius
    s0 = _sign(f0)
    far = 0.0
    found = False
    for k in range(BRACKET_DOUBLINGS):
        trial = f0 * 2.0**k
        if not (abs(trial) <= 0.5 * scale and f0 != 0.0):
            break
        if _sign(_sphere_distance(x0, y0, z0, dx, dy, dz, trial, radius)) != s0:
            far = trial
            found = True
            break
    if not found:
        return 0.0
    lo, hi = 0.0, far
    for _ in range(BISECTIONS):
        mid = 0.5 * (lo + hi)
        if _sign(_sphere_distance(x0, y0, z0, dx, dy, dz, mid, radius)) == s0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)
