"""The hit record: closest hits refined in float64, with the error bound of each position.

Embree answers in float32 (``t``, barycentrics, ids); the renderer needs float64 positions it
can offset secondary rays from without re-hitting the surface. So a hit is rebuilt from Embree's
barycentrics and the float64 vertices, ``p = (1 − u − v) v0 + u v1 + v v2`` (Embree's
convention, pinned by a test), and its geometric normal is the float64 unit face normal (winding
order, counter-clockwise = front).

Self-intersection is bounded, not guessed (Wächter & Binder 2019; pbrt-v4 §6.8.6): a hit
carries an error bound ``ε_p = γ · (‖p − s‖∞ + extent∞(triangle)) + γ₆₄ ‖s‖∞`` with
``γ = 16 · 2⁻²⁴``, ``s`` the tracer's shift (Embree traces ``x − s``, the traced frame of
``raylab.trace.rebase``: float32 rounds there, so the bound is measured there) and
``γ₆₄ = 2⁻⁴⁶`` (the float64 world coordinates' rounding, ``rebase.shift_error``; 0 without a
shift). It covers the float32 rounding of the origin (``‖p − s‖∞ · 2⁻²⁴`` per coordinate) and
Embree's float32 intersection error, which scales with the vertex coordinates relative to the
ray origin (``γ = 1 · 2⁻²⁴`` already passes the 100,000-ray no-rehit tests at 1e-3, 1 and 1e4
scales and 1e4 from the origin; 16 is the safety margin; they also hold 1e5 and 1e7 from the
origin, and 1e9 from it for a plane 2e-3 wide, where the world term is needed). A secondary
ray starts at ``p + ε_p · ng`` on the side it leaves from (:func:`offset_origins`); shadow rays
stop ``ε_light`` short of the light. No fixed epsilon appears anywhere.

``refine`` and ``phong_normals`` are the compiled statements of that refinement and of the
interpolated vertex normal (``raylab.shading.interpolation.phong_normals`` is its numpy twin).
They stay scalar on purpose: AVX-512 gathers made them slower than scalar loads.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from raylab.jit import njit, numba_module, prange
from raylab.numerics import JIT, dot, max_abs
from raylab.trace.rebase import shift_error

__all__ = [
    "OFFSET_GAMMA",
    "PARALLEL_BLOCKS",
    "PARALLEL_REFINE_FROM",
    "Hits",
    "block_range",
    "empty_hits",
    "error_bound",
    "hit_point",
    "offset_origins",
    "phong_normal",
    "phong_normals",
    "refine",
    "refine_hits",
    "refine_parallel",
]

#: Relative error bound factor of a hit position (in units of the float32 epsilon 2⁻²⁴).
OFFSET_GAMMA = 16.0 * 2.0**-24

#: Batches at least this large are refined on numba's threads (below, the launch costs more).
PARALLEL_REFINE_FROM = 1 << 16

#: Row blocks a large batch is cut into for numba's threads (``prange`` over the blocks).
PARALLEL_BLOCKS = 64


@njit(inline="always", **JIT)
def block_range(n, b):
    """Rows ``[lo, hi)`` of block ``b`` of :data:`PARALLEL_BLOCKS` over ``n`` rows (empty past the end)."""
    step = (n + PARALLEL_BLOCKS - 1) // PARALLEL_BLOCKS
    lo = b * step
    return lo, min(n, lo + step)


def error_bound(points: np.ndarray, extent: np.ndarray | float, shift: np.ndarray) -> np.ndarray:
    """Per-point absolute error bound ``γ (‖p − shift‖∞ + extent) + shift_error(shift)`` of hit
    positions, (n,) float64 (``shift``: the tracer's, where Embree's float32 coordinates are
    centred, ``raylab.trace.rebase``)."""
    if not shift.any():
        return OFFSET_GAMMA * (max_abs(points) + extent)
    return OFFSET_GAMMA * (max_abs(points - shift) + extent) + shift_error(shift)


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
    An unrefined record (``Tracer.intersect(refined=False)``) holds Embree's answers only: ``t``,
    ``u``, ``v`` float32, ``hit``, ``prim``, ``geom``; ``position``, ``ng``, ``face``, ``error`` None.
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


def empty_hits(n: int) -> Hits:
    """``n`` misses (a batch cast into an empty scene, or no rays)."""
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


def refine_hits(t, prim, geom, u, v, face_offset, faces, vertices, face_normals, face_extent, shift) -> Hits:
    """The :class:`Hits` of a backend's answers (``t, prim, geom, u, v``) on the meshes given by
    ``face_offset`` (per object), ``faces``, ``vertices``, ``face_normals``, ``face_extent``
    (the tracer's concatenated float64 meshes, world coordinates) traced less ``shift``: refined
    on numba's threads for large batches."""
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
    parallel = n >= PARALLEL_REFINE_FROM and numba_module().get_num_threads() > 1  # (a band: its own thread)
    (refine_parallel if parallel else refine)(
        t, hits.prim, hits.geom, u, v, face_offset, faces, vertices,
        face_normals, face_extent, OFFSET_GAMMA, shift, shift_error(shift),
        hits.t, hits.position, hits.ng, hits.u, hits.v, hits.face, hits.error,
    )
    return hits


@njit(inline="always", **JIT)
def _corner_weights(faces, f, u, v):
    """Face ``f``'s barycentric weights ``(u, v, 1 − u − v)`` in float64 and its vertex indices:
    ``p = (1 − u − v) v0 + u v1 + v v2``, Embree's convention."""
    a = np.float64(u)
    b = np.float64(v)
    return a, b, 1.0 - a - b, faces[f, 0], faces[f, 1], faces[f, 2]


@njit(inline="always", **JIT)
def hit_point(faces, vertices, face_extent, gamma, sx, sy, sz, world_error, f, u, v):
    """A hit on face ``f`` at Embree's barycentrics ``u``, ``v``, refined in float64:
    ``(u, v, x, y, z, error)`` with ``(x, y, z) = (1 − u − v) v0 + u v1 + v v2`` and
    ``error = γ (‖p − s‖∞ + face_extent[f]) + world_error`` (``s = (sx, sy, sz)`` the tracer's
    shift, ``world_error = rebase.shift_error(s)``: the module docstring's bound); the one
    statement of the refinement, which :func:`refine` and the fused band pipeline
    (``raylab.render.fused``) call."""
    a, b, c, i0, i1, i2 = _corner_weights(faces, f, u, v)
    x = c * vertices[i0, 0] + a * vertices[i1, 0] + b * vertices[i2, 0]
    y = c * vertices[i0, 1] + a * vertices[i1, 1] + b * vertices[i2, 1]
    z = c * vertices[i0, 2] + a * vertices[i1, 2] + b * vertices[i2, 2]
    mag = 0.0
    if abs(x - sx) > mag:
        mag = abs(x - sx)
    if abs(y - sy) > mag:
        mag = abs(y - sy)
    if abs(z - sz) > mag:
        mag = abs(z - sz)
    return a, b, x, y, z, gamma * (mag + face_extent[f]) + world_error


@njit(**JIT)
def refine(t, prim, geom, u, v, face_offset, faces, vertices, face_normals, face_extent, gamma, shift, world_error,
           t_out, position, ng, uu, vv, face_out, error):
    """Refined hits of Embree's answers (the formula is the module docstring's).

    Row ``i`` hits face ``f = face_offset[geom] + prim`` (``prim < 0``: a miss, written
    ``t = inf``, ``face = -1`` and zeros); ``position = (1 − u − v) v0 + u v1 + v v2`` in float64,
    ``ng`` the face normal, ``error = γ (‖position − shift‖∞ + face_extent[f]) + world_error``.
    """
    n = t.shape[0]
    sx, sy, sz = shift[0], shift[1], shift[2]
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
        a, b, x, y, z, e = hit_point(faces, vertices, face_extent, gamma, sx, sy, sz, world_error, f, u[i], v[i])
        position[i, 0] = x
        position[i, 1] = y
        position[i, 2] = z
        for k in range(3):
            ng[i, k] = face_normals[f, k]
        t_out[i] = t[i]
        uu[i] = a
        vv[i] = b
        face_out[i] = f
        error[i] = e


@njit(parallel=True, **JIT)
def refine_parallel(t, prim, geom, u, v, face_offset, faces, vertices, face_normals, face_extent, gamma, shift,
                    world_error, t_out, position, ng, uu, vv, face_out, error):
    """``refine`` over row blocks on numba's threads (for large batches)."""
    for b in prange(PARALLEL_BLOCKS):
        lo, hi = block_range(t.shape[0], b)
        if lo < hi:
            refine(t[lo:hi], prim[lo:hi], geom[lo:hi], u[lo:hi], v[lo:hi], face_offset, faces, vertices,
                   face_normals, face_extent, gamma, shift, world_error, t_out[lo:hi], position[lo:hi], ng[lo:hi],
                   uu[lo:hi], vv[lo:hi], face_out[lo:hi], error[lo:hi])


@njit(inline="always", **JIT)
def phong_normal(vertex_normals, faces, face_normals, f, u, v):
    """``normalize((1−u−v) n0 + u n1 + v n2)`` on face ``f`` (a hit's), or the face normal where
    that vanishes: the one statement of the interpolated normal, which :func:`phong_normals` and
    the fused band pipeline (``raylab.render.fused``) call."""
    a, b, c, i0, i1, i2 = _corner_weights(faces, f, u, v)
    x = c * vertex_normals[i0, 0] + a * vertex_normals[i1, 0] + b * vertex_normals[i2, 0]
    y = c * vertex_normals[i0, 1] + a * vertex_normals[i1, 1] + b * vertex_normals[i2, 1]
    z = c * vertex_normals[i0, 2] + a * vertex_normals[i1, 2] + b * vertex_normals[i2, 2]
    length = math.sqrt(x * x + y * y + z * z)
    if length > 0:
        return x / length, y / length, z / length
    return face_normals[f, 0], face_normals[f, 1], face_normals[f, 2]


@njit(**JIT)
def phong_normals(vertex_normals, faces, face, u, v, rows, face_normals, out):
    """out[i] = :func:`phong_normal` of hit ``rows[i]`` (its ``face``, ``u``, ``v``); zero where
    ``face < 0`` (a miss)."""
    for i in range(rows.shape[0]):
        r = rows[i]
        f = face[r]
        if f < 0:
            out[i, 0] = 0.0
            out[i, 1] = 0.0
            out[i, 2] = 0.0
            continue
        out[i, 0], out[i, 1], out[i, 2] = phong_normal(vertex_normals, faces, face_normals, f, u[r], v[r])
