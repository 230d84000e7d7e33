"""Compiled (numba) twins of the renderer's per-hit geometry, for the hot path.

Each kernel runs the same formula as a numpy function that stays its statement and its
test reference:

- ``refine``: ``raylab.trace`` hit refinement, ``p = (1 − u − v) v0 + u v1 + v v2`` in float64,
  ``ng`` the float64 face normal, ``error = γ (‖p‖∞ + extent(face))``;
- ``phong_normals``: ``raylab.shading.interpolation.phong_normals``;
- ``shadow_rays``: the origins, directions and ``tfar`` of shadow rays toward a positional
  light, as ``raylab.render._shadow_visibility`` builds them with ``trace.offset_origins``;
- ``camera_directions``: ``raylab.scene.camera.camera_rays``' directions;
- ``pack_rays``: the float32 rays handed to Embree, degenerate rays made null;
- ``media_after_interface``: ``raylab.transmission``'s medium stacks at an interface;
- ``barycentric_rows``: Gouraud's interpolation of per-vertex colours in ``raylab.render``;
- ``face_centroids``: the points where flat shading lights its faces;
- ``group_hits``: the renderer's split of hits by object and side (``raylab.render._shade``);
  ``put_rows``: ``out[rows] = values``;
- ``sphere_surface_points``: ``raylab.shading.interpolation.exact_surface_points`` on a sphere.

Serial loops (but ``camera_directions`` and ``refine_parallel``): numba's parallel launch costs
more than these passes (measured 8 ms per batch with a busy second core); the ray casting
around them is what runs on both cores.

What keeps the loops fast: the three components are unrolled by hand; branches are selects
(``a if c else b``) and a running maximum is ``m = a if a > m else m`` (``vmaxpd``, NaN skipped
as by ``if a > m``); invariants are hoisted (one shared origin, one sub-pixel offset per row get
their own loop instead of a runtime step or a modulo); ``(n, 3)`` arrays are checked to have 3
columns before the loop (``_check3``) so LLVM sees constant strides. (``shadow_rays`` would
vectorise with numba's internal ``noalias`` flag, about 2 ns per ray faster; that is not worth
depending on numba's compiler internals.) Each element's arithmetic is the plain loop's, in the same order, without
``fastmath`` (no FMA contraction), so outputs are bit for bit those of the plain loops.
``refine`` and ``phong_normals`` stay scalar on purpose: AVX-512 gathers (slow on this CPU's
microcode) made them slower than scalar loads.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from raylab.shading.kernels import _maximum  # np.maximum: NaN propagates


_JIT = dict(cache=True, nogil=True, fastmath=False, error_model="numpy")


@numba.njit(**_JIT)
def _check3(a):
    if a.shape[1] != 3:  # lets LLVM use the constant row stride in the caller's loop
        raise ValueError("expected (n, 3) arrays")


@numba.njit(**_JIT)
def refine(t, prim, geom, u, v, face_offset, faces, vertices, face_normals, face_extent, gamma,
           t_out, position, ng, uu, vv, face_out, error):
    """Refined hits of Embree's answers (the formula is the module docstring's).

    Row ``i`` hits face ``f = face_offset[geom] + prim`` (``prim < 0``: a miss, written
    ``t = inf``, ``face = -1`` and zeros); ``position = (1 − u − v) v0 + u v1 + v v2`` in float64,
    ``ng`` the face normal, ``error = γ (‖position‖∞ + face_extent[f])``.
    """
    n = t.shape[0]
    for i in range(n):
        p = prim[i]
        if p < 0:
            t_out[i] = np.inf
            face_out[i] = -1
            for k in range(3):
                position[i, k] = 0.0
                ng[i, k] = 0.0
            uu[i] = 0.0
            vv[i] = 0.0
            error[i] = 0.0
            continue
        f = face_offset[geom[i]] + p
        a = np.float64(u[i])
        b = np.float64(v[i])
        c = 1.0 - a - b
        i0 = faces[f, 0]
        i1 = faces[f, 1]
        i2 = faces[f, 2]
        mag = 0.0
        for k in range(3):
            x = c * vertices[i0, k] + a * vertices[i1, k] + b * vertices[i2, k]
            position[i, k] = x
            ng[i, k] = face_normals[f, k]
            if abs(x) > mag:
                mag = abs(x)
        t_out[i] = t[i]
        uu[i] = a
        vv[i] = b
        face_out[i] = f
        error[i] = gamma * (mag + face_extent[f])


@numba.njit(**_JIT)
def phong_normals(vertex_normals, faces, face, u, v, rows, face_normals, out):
    """out[i] = normalize((1−u−v) n0 + u n1 + v n2) of hit ``rows[i]`` (its ``face``, ``u``, ``v``),
    or the face normal where that vanishes; zero where ``face < 0`` (a miss)."""
    for i in range(rows.shape[0]):
        r = rows[i]
        f = face[r]
        if f < 0:
            out[i, 0] = 0.0
            out[i, 1] = 0.0
            out[i, 2] = 0.0
            continue
        a = np.float64(u[r])
        b = np.float64(v[r])
        c = 1.0 - a - b
        i0 = faces[f, 0]
        i1 = faces[f, 1]
        i2 = faces[f, 2]
        x = c * vertex_normals[i0, 0] + a * vertex_normals[i1, 0] + b * vertex_normals[i2, 0]
        y = c * vertex_normals[i0, 1] + a * vertex_normals[i1, 1] + b * vertex_normals[i2, 1]
        z = c * vertex_normals[i0, 2] + a * vertex_normals[i1, 2] + b * vertex_normals[i2, 2]
        length = math.sqrt(x * x + y * y + z * z)
        if length > 0:
            out[i, 0] = x / length
            out[i, 1] = y / length
            out[i, 2] = z / length
        else:
            out[i, 0] = face_normals[f, 0]
            out[i, 1] = face_normals[f, 1]
            out[i, 2] = face_normals[f, 2]


@numba.njit(**_JIT)
def shadow_rays(points, ng, error, index, light, light_short, gamma, origins, directions, tfar):
    """Shadow rays toward a positional light from the points ``index`` (float32 out, for Embree).

    origin = p + sign(ng·(L − p)) · error · ng (sign +1 where ng·(L − p) >= 0); direction = L − origin;
    tfar = 1 − short / |direction| with short = γ (‖L‖∞ + ‖origin‖∞), 0 when |direction| <= short.
    """
    _check3(points)
    _check3(ng)
    _check3(origins)
    _check3(directions)
    lx = light[0]
    ly = light[1]
    lz = light[2]
    for i in range(index.shape[0]):
        j = index[i]
        px = points[j, 0]
        py = points[j, 1]
        pz = points[j, 2]
        nx = ng[j, 0]
        ny = ng[j, 1]
        nz = ng[j, 2]
        s = (lx - px) * nx + (ly - py) * ny + (lz - pz) * nz
        push = (1.0 if s >= 0.0 else -1.0) * error[j]
        ox = px + push * nx
        oy = py + push * ny
        oz = pz + push * nz
        dx = lx - ox
        dy = ly - oy
        dz = lz - oz
        origins[i, 0] = ox
        origins[i, 1] = oy
        origins[i, 2] = oz
        directions[i, 0] = dx
        directions[i, 1] = dy
        directions[i, 2] = dz
        ax = abs(ox)
        ay = abs(oy)
        az = abs(oz)
        mag = ax if ax > 0.0 else 0.0  # a NaN component is skipped
        mag = ay if ay > mag else mag
        mag = az if az > mag else mag
        distance = math.sqrt(dx * dx + dy * dy + dz * dz)
        short = gamma * (light_short + mag)
        tfar[i] = 1.0 - short / distance if distance > short else 0.0


@numba.njit(**_JIT)
def _camera_row(s, r, row, offsets, ro, width, height, aspect_tan, tan_half, right, up, forward, out):
    cols = out.shape[2]
    r0, r1, r2 = right[0], right[1], right[2]
    u0, u1, u2 = up[0], up[1], up[2]
    f0, f1, f2 = forward[0], forward[1], forward[2]
    if offsets.shape[2] == 1:  # one offset for the row: y and its terms are invariant
        ox = offsets[s, ro, 0, 0]
        oy = offsets[s, ro, 0, 1]
        y = (1.0 - 2.0 * (row + oy) / height) * tan_half
        yu0, yu1, yu2 = y * u0, y * u1, y * u2
        for c in range(cols):
            x = (2.0 * (c + ox) / width - 1.0) * aspect_tan
            dx = x * r0 + yu0 + f0
            dy = x * r1 + yu1 + f1
            dz = x * r2 + yu2 + f2
            length = math.sqrt(dx * dx + dy * dy + dz * dz)
            out[s, r, c, 0] = dx / length
            out[s, r, c, 1] = dy / length
            out[s, r, c, 2] = dz / length
    else:  # one offset per pixel, or a tile of them repeated across the row (no modulo)
        tile = offsets.shape[2]
        oc = 0
        for c in range(cols):
            ox = offsets[s, ro, oc, 0]
            oy = offsets[s, ro, oc, 1]
            oc = oc + 1 if oc + 1 < tile else 0
            x = (2.0 * (c + ox) / width - 1.0) * aspect_tan
            y = (1.0 - 2.0 * (row + oy) / height) * tan_half
            dx = x * r0 + y * u0 + f0
            dy = x * r1 + y * u1 + f1
            dz = x * r2 + y * u2 + f2
            length = math.sqrt(dx * dx + dy * dy + dz * dz)
            out[s, r, c, 0] = dx / length
            out[s, r, c, 1] = dy / length
            out[s, r, c, 2] = dz / length


@numba.njit(parallel=True, **_JIT)
def camera_directions(row_index, offsets, width, height, aspect_tan, tan_half, right, up, forward, out):
    """out[s, r, c] = normalize(x right + y up + forward), the formula of ``camera_rays``:
    x = (2 (c + ox) / W − 1) · a · tan(fov/2), y = (1 − 2 (row + oy) / H) · tan(fov/2),
    with ``(ox, oy) = offsets[s, r mod R, c mod C]`` for offsets of shape (S, R, C, 2)."""
    if out.shape[3] != 3 or offsets.shape[3] != 2:
        raise ValueError("out must be (S, R, W, 3) and offsets (S, R', W', 2)")
    for r in numba.prange(out.shape[1]):
        _camera_samples(r, row_index, offsets, width, height, aspect_tan, tan_half, right, up, forward, out)


@numba.njit(**_JIT)
def camera_directions_serial(row_index, offsets, width, height, aspect_tan, tan_half, right, up, forward, out):
    """``camera_directions`` on the calling thread (a band's rows: no parallel launch, which holds
    the GIL while it starts)."""
    if out.shape[3] != 3 or offsets.shape[3] != 2:
        raise ValueError("out must be (S, R, W, 3) and offsets (S, R', W', 2)")
    for r in range(out.shape[1]):
        _camera_samples(r, row_index, offsets, width, height, aspect_tan, tan_half, right, up, forward, out)


@numba.njit(inline="always", **_JIT)
def _camera_samples(r, row_index, offsets, width, height, aspect_tan, tan_half, right, up, forward, out):
    row = row_index[r]
    ro = r % offsets.shape[1]
    for s in range(out.shape[0]):
        _camera_row(s, r, row, offsets, ro, width, height, aspect_tan, tan_half, right, up, forward, out)


@numba.njit(parallel=True, **_JIT)
def refine_parallel(t, prim, geom, u, v, face_offset, faces, vertices, face_normals, face_extent, gamma,
                    t_out, position, ng, uu, vv, face_out, error):
    """``refine`` over row blocks on numba's threads (for large batches)."""
    n = t.shape[0]
    blocks = 64
    step = (n + blocks - 1) // blocks
    for b in numba.prange(blocks):
        lo = b * step
        hi = min(n, lo + step)
        if lo < hi:
            refine(t[lo:hi], prim[lo:hi], geom[lo:hi], u[lo:hi], v[lo:hi], face_offset, faces, vertices,
                   face_normals, face_extent, gamma, t_out[lo:hi], position[lo:hi], ng[lo:hi], uu[lo:hi],
                   vv[lo:hi], face_out[lo:hi], error[lo:hi])


@numba.njit(**_JIT)
def _finite3(x, y, z):
    return math.isfinite(x) & math.isfinite(y) & math.isfinite(z)


@numba.njit(inline="always", **_JIT)
def ray_or_null(ox, oy, oz, dx, dy, dz, tf, null_origin):
    """The float32 ray ``(ox, oy, oz, dx, dy, dz, tf)``, or the null ray where it is degenerate
    (non-finite or zero direction, non-finite origin, ``tf <= 0`` or NaN): from ``null_origin``
    (outside the scene), direction +z, ``tfar = 0``, so it reaches nothing. The one statement of
    the rule: ``pack_rays`` and the packet kernels (``_embree_packets._lane_ray``) both call it."""
    ok = _finite3(ox, oy, oz) & _finite3(dx, dy, dz) & ((dx != 0) | (dy != 0) | (dz != 0)) & (tf > 0)
    zero = np.float32(0)
    if ok:
        return ox, oy, oz, dx, dy, dz, tf
    return null_origin[0], null_origin[1], null_origin[2], zero, zero, np.float32(1), zero


@numba.njit(inline="always", **_JIT)
def _pack_ray(ox, oy, oz, dx, dy, dz, tf, null_origin, i, o32, d32, t32):
    """Store float32 ray ``i``, or the null ray where it is degenerate (``ray_or_null``)."""
    o32[i, 0], o32[i, 1], o32[i, 2], d32[i, 0], d32[i, 1], d32[i, 2], t32[i] = ray_or_null(
        ox, oy, oz, dx, dy, dz, tf, null_origin)


@numba.njit(**_JIT)
def pack_rays(origins, origin_step, directions, tfar, tfar_given, null_origin, o32, d32, t32):
    """float32 rays for Embree; a degenerate ray (non-finite or zero direction, non-finite origin,
    tfar <= 0 or NaN) becomes a null ray from ``null_origin`` (outside the scene), direction +z,
    tfar 0: it reaches nothing. The origin, direction and tfar are rounded to float32 first,
    then tested. ``origin_step`` is 0 when every ray shares ``origins[0]``."""
    _check3(origins)
    _check3(directions)
    _check3(o32)
    _check3(d32)
    n = directions.shape[0]
    inf = np.float32(np.inf)
    if n == 0:
        return
    if origin_step == 0:  # one origin: its rounding is invariant
        sx = np.float32(origins[0, 0])
        sy = np.float32(origins[0, 1])
        sz = np.float32(origins[0, 2])
        for i in range(n):
            _pack_ray(sx, sy, sz, np.float32(directions[i, 0]), np.float32(directions[i, 1]),
                      np.float32(directions[i, 2]), np.float32(tfar[i]) if tfar_given else inf, null_origin, i,
                      o32, d32, t32)
    else:
        for i in range(n):
            _pack_ray(np.float32(origins[i, 0]), np.float32(origins[i, 1]), np.float32(origins[i, 2]),
                      np.float32(directions[i, 0]), np.float32(directions[i, 1]), np.float32(directions[i, 2]),
                      np.float32(tfar[i]) if tfar_given else inf, null_origin, i, o32, d32, t32)


@numba.njit(inline="always", **_JIT)
def _sphere_slope(px, py, pz, dx, dy, dz):
    """``Sphere.normal(p) · d``: ``geometry._normalize_rows(p, (0, 1, 0))`` (scaled by the largest
    component, the zero vector's fallback), then ``vectors.dot``, in their operation order."""
    scale = _maximum(_maximum(abs(px), abs(py)), abs(pz))
    zero = scale == 0.0
    s = 1.0 if zero else scale
    x, y, z = px / s, py / s, pz / s
    length = math.sqrt(x * x + y * y + z * z)
    ln = 1.0 if zero else length
    ux, uy, uz = x / ln, y / ln, z / ln
    if zero:
        ux, uy, uz = 0.0, 1.0, 0.0
    return ux * dx + uy * dy + uz * dz


@numba.njit(**_JIT)
def sphere_surface_points(p0, d, radius, iterations, out):
    """``shading.interpolation.exact_surface_points`` for a ``Sphere`` of ``radius`` (object space):
    Newton on ``f = |p| − r`` along each unit ray, the mesh point kept where it does not converge.
    The numpy statement's operations in its order, row by row (bit for bit; tested)."""
    _check3(p0)
    _check3(d)
    _check3(out)
    for i in range(p0.shape[0]):
        x0, y0, z0 = p0[i, 0], p0[i, 1], p0[i, 2]
        dx, dy, dz = d[i, 0], d[i, 1], d[i, 2]
        dl = math.sqrt(dx * dx + dy * dy + dz * dz)
        dx, dy, dz = dx / dl, dy / dl, dz / dl
        scale = _maximum(_maximum(abs(x0), abs(y0)), abs(z0)) + 1e-300
        t = 0.0
        for _ in range(iterations):
            px, py, pz = x0 + t * dx, y0 + t * dy, z0 + t * dz
            f = math.sqrt(px * px + py * py + pz * pz) - radius
            slope = _sphere_slope(px, py, pz, dx, dy, dz)
            t = t - (f / slope if abs(slope) > 1e-3 else 0.0)
        px, py, pz = x0 + t * dx, y0 + t * dy, z0 + t * dz
        f = abs(math.sqrt(px * px + py * py + pz * pz) - radius)
        if f <= 1e-9 * scale and abs(t) <= 0.5 * scale:
            out[i, 0], out[i, 1], out[i, 2] = px, py, pz
        else:
            out[i, 0], out[i, 1], out[i, 2] = x0, y0, z0


@numba.njit(**_JIT)
def put_rows(values, rows, out):
    """``out[rows] = values`` (1-D; numpy's fancy assignment holds the GIL, this does not)."""
    for i in range(rows.shape[0]):
        out[rows[i]] = values[i]


@numba.njit(**_JIT)
def fill_misses(hit, value, out):
    """``out[~hit] = value`` ((n, 3) rows, ``value`` (3,)): the rows of hits are left for the
    shading to write, so the background is not written under every hit first."""
    _check3(out)
    for i in range(hit.shape[0]):
        if not hit[i]:
            out[i, 0] = value[0]
            out[i, 1] = value[1]
            out[i, 2] = value[2]


@numba.njit(**_JIT)
def group_hits(idx, geom, n_objects, two_side, directions, ng, order, starts):
    """The hit rows ``idx`` grouped by object and side, as ``raylab.render._shade`` splits them:
    group ``2 · geom + back`` with ``back = vectors.dot(direction, ng) > 0`` when ``two_side``
    (else 0). ``order`` (m,) receives the rows group by group, each group in the order of ``idx``
    (a stable counting sort, as ``np.flatnonzero`` of each group's mask gives them);
    ``starts`` (2 · n_objects + 1,) the group boundaries."""
    _check3(directions)
    _check3(ng)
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


@numba.njit(**_JIT)
def media_after_interface(stacks, geom, leaving, enclosing, crossed):
    """The medium stacks of rays meeting the surface of object ``geom`` (one per row).

    ``transmission``'s numpy statement: ``outside = _without(stacks, geom)`` where ``leaving``,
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


@numba.njit(**_JIT)
def barycentric_rows(values, faces, prim, u, v, rows, out):
    """``out[i] = w0 x0 + w1 x1 + w2 x2``: per-vertex ``values`` (V, 3) interpolated at hit
    ``rows[i]`` (its face ``prim``, barycentrics ``u``, ``v``; ``w0 = 1 − u − v``), summed in
    that order: ``np.sum(values[faces[prim]] * w[..., None], axis=1)``, Gouraud's interpolation."""
    _check3(values)
    _check3(out)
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


@numba.njit(**_JIT)
def face_centroids(vertices, faces, index, out):
    """``out[i]`` = the centroid of face ``index[i]``, ``(v0 + v1 + v2) / 3`` summed in that order:
    ``vertices[faces[index]].mean(axis=1)``, where flat shading lights a face."""
    _check3(vertices)
    _check3(out)
    for i in range(index.shape[0]):
        f = index[i]
        i0 = faces[f, 0]
        i1 = faces[f, 1]
        i2 = faces[f, 2]
        out[i, 0] = (vertices[i0, 0] + vertices[i1, 0] + vertices[i2, 0]) / 3.0
        out[i, 1] = (vertices[i0, 1] + vertices[i1, 1] + vertices[i2, 1]) / 3.0
        out[i, 2] = (vertices[i0, 2] + vertices[i1, 2] + vertices[i2, 2]) / 3.0
