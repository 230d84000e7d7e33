"""Compiled (numba) twins of the renderer's per-hit geometry, for the hot path.

Each kernel runs the same formula as a numpy function that stays its statement and its
test reference:

- ``refine``: ``raylab.trace`` hit refinement, ``p = (1 − u − v) v0 + u v1 + v v2`` in float64,
  ``ng`` the float64 face normal, ``error = γ (‖p‖∞ + extent(face))``;
- ``phong_normals``: ``raylab.shading.interpolation.phong_normals``;
- ``shadow_rays``: the origins, directions and ``tfar`` of shadow rays toward a positional
  light, as ``raylab.render._shadow_visibility`` builds them with ``trace.offset_origins``.

Serial loops: numba's parallel launch costs more than these passes (measured 8 ms per batch
with a busy second core); the ray casting around them is what runs on both cores.
"""

from __future__ import annotations

import math

import numba
import numpy as np

_JIT = dict(cache=True, nogil=True, fastmath=False, error_model="numpy")


@numba.njit(**_JIT)
def refine(t, prim, geom, u, v, face_offset, faces, vertices, face_normals, face_extent, gamma,
           t_out, position, ng, uu, vv, face_out, error):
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

    origin = p + sign(ng·(L − p)) · error · ng; direction = L − origin;
    tfar = 1 − short / |direction| with short = γ (‖L‖∞ + ‖origin‖∞), 0 when |direction| <= short.
    """
    for i in range(index.shape[0]):
        j = index[i]
        s = 0.0
        for k in range(3):
            s += (light[k] - points[j, k]) * ng[j, k]
        side = 1.0 if s >= 0.0 else -1.0
        mag = 0.0
        dd = 0.0
        for k in range(3):
            o = points[j, k] + side * error[j] * ng[j, k]
            d = light[k] - o
            origins[i, k] = o
            directions[i, k] = d
            dd += d * d
            if abs(o) > mag:
                mag = abs(o)
        distance = math.sqrt(dd)
        short = gamma * (light_short + mag)
        tfar[i] = 1.0 - short / distance if distance > short else 0.0


@numba.njit(parallel=True, **_JIT)
def camera_directions(row_index, offsets, width, height, aspect_tan, tan_half, right, up, forward, out):
    """out[s, r, c] = normalize(x right + y up + forward), the formula of ``camera_rays``:
    x = (2 (c + ox) / W − 1) · a · tan(fov/2), y = (1 − 2 (row + oy) / H) · tan(fov/2)."""
    samples, rows, cols = out.shape[0], out.shape[1], out.shape[2]
    for r in numba.prange(rows):
        row = row_index[r]
        for s in range(samples):
            for c in range(cols):
                ox = offsets[s, r % offsets.shape[1], c % offsets.shape[2], 0]
                oy = offsets[s, r % offsets.shape[1], c % offsets.shape[2], 1]
                x = (2.0 * (c + ox) / width - 1.0) * aspect_tan
                y = (1.0 - 2.0 * (row + oy) / height) * tan_half
                dx = x * right[0] + y * up[0] + forward[0]
                dy = x * right[1] + y * up[1] + forward[1]
                dz = x * right[2] + y * up[2] + forward[2]
                length = math.sqrt(dx * dx + dy * dy + dz * dz)
                out[s, r, c, 0] = dx / length
                out[s, r, c, 1] = dy / length
                out[s, r, c, 2] = dz / length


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


@numba.njit(parallel=True, **_JIT)
def pack_rays(origins, origin_step, directions, tfar, tfar_given, null_origin, o32, d32, t32):
    """float32 rays for Embree; a degenerate ray (non-finite or zero direction, non-finite origin,
    tfar <= 0 or NaN) becomes a null ray from ``null_origin`` (outside the scene), direction +z,
    tfar 0: it reaches nothing.
    ``origin_step`` is 0 when every ray shares ``origins[0]``."""
    n = directions.shape[0]
    for i in numba.prange(n):
        j = i * origin_step
        ox = np.float32(origins[j, 0])
        oy = np.float32(origins[j, 1])
        oz = np.float32(origins[j, 2])
        dx = np.float32(directions[i, 0])
        dy = np.float32(directions[i, 1])
        dz = np.float32(directions[i, 2])
        tf = np.float32(tfar[i]) if tfar_given else np.float32(np.inf)
        ok = (math.isfinite(ox) and math.isfinite(oy) and math.isfinite(oz) and math.isfinite(dx)
              and math.isfinite(dy) and math.isfinite(dz) and (dx != 0 or dy != 0 or dz != 0) and tf > 0)
        if ok:
            o32[i, 0] = ox
            o32[i, 1] = oy
            o32[i, 2] = oz
            d32[i, 0] = dx
            d32[i, 1] = dy
            d32[i, 2] = dz
            t32[i] = tf
        else:
            o32[i, 0] = null_origin[0]
            o32[i, 1] = null_origin[1]
            o32[i, 2] = null_origin[2]
            d32[i, 0] = 0
            d32[i, 1] = 0
            d32[i, 2] = 1
            t32[i] = 0
