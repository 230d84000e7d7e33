"""Utah (Newell) teapot: tessellation of its 32 bicubic Bezier patches.

The patch data (``raylab/data/utah_teapot_patches.json``) is z-up; raylab is y-up, so control
points are mapped ``(x, y, z)_data -> (x, z, -y)`` (a rotation: right-handed, winding kept).
The teapot sits on y = 0 and spans x -3..3.434, y 0..3.15, z -2..2 in data units.

Credit: Martin Newell (1975); Crow, "The Origins of the Teapot", IEEE CG&A, Jan. 1987.
"""

from __future__ import annotations

import json
from functools import lru_cache
from importlib import resources

import numpy as np

from raylab.scene.shape import GeometryError, Shape, area_weighted_vertex_normals, int_in_range


__all__ = [
    "load_teapot_patches",
    "bernstein3",
    "evaluate_patches",
    "make_teapot",
]

# Welding tolerance, relative to the bounding-box diagonal: patch borders coincide up to
# rounding (~1e-15 relative); distinct grid points are >= ~1e-3 apart at subdivisions <= 64.
_WELD_RELATIVE = 1e-9
# |dP/du x dP/dv| below this (relative to the squared bbox diagonal) is a degenerate pole.
_POLE_RELATIVE = 1e-10
# Parameter step used to read the normal just inside a patch at a degenerate pole.
_POLE_STEP = 1e-4
# In Newell's data, dP/du x dP/dv points INTO the teapot on all 32 patches (tests check it
# by ray parity and against the axis), so the outward normal is dP/dv x dP/du.
_OUTWARD_SIGN = -1.0


@lru_cache(maxsize=1)
def load_teapot_patches() -> tuple[np.ndarray, dict[str, tuple[int, ...]]]:
    """Control points of the 32 teapot patches, y-up.

    Returns
    -------
    control : (32, 4, 4, 3) float64 — ``control[p, i, j]`` is row i, column j of patch p, with
        the u parameter along i and v along j; read-only.
    groups : dict — patch indices per part (rim, body, handle, spout, lid, bottom).

    Notes
    -----
    Data axes are swapped ``(x, y, z) -> (x, z, -y)``.
    """
    text = resources.files("raylab.data").joinpath("utah_teapot_patches.json").read_text()
    data = json.loads(text)
    vertices = np.asarray(data["vertices"], dtype=np.float64)
    vertices = np.stack([vertices[:, 0], vertices[:, 2], -vertices[:, 1]], axis=-1)
    patches = np.asarray(data["patches"], dtype=np.int64)
    control = vertices[patches].reshape(-1, 4, 4, 3)
    control.setflags(write=False)
    groups = {name: tuple(ids) for name, ids in data["groups"].items()}
    return control, groups


def bernstein3(t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Cubic Bernstein polynomials and their derivatives.

    Parameters
    ----------
    t : (T,) float array — parameters in [0, 1].

    Returns
    -------
    basis, derivative : (T, 4) float64 each.

    Notes
    -----
    ``B_k(t) = C(3, k) t^k (1 - t)^(3 - k)``;
    ``B_k'(t) = 3 (b_{k-1}(t) - b_k(t))`` with the quadratic ``b_k = C(2, k) t^k (1-t)^(2-k)``
    (``b_{-1} = b_3 = 0``).

    References
    ----------
    Farin, Curves and Surfaces for CAGD, ch. 4.
    """
    t = np.asarray(t, dtype=np.float64)[:, None]
    k3, k2 = np.arange(4), np.arange(3)
    basis = np.array([1.0, 3.0, 3.0, 1.0]) * t**k3 * (1.0 - t) ** (3 - k3)
    quadratic = np.array([1.0, 2.0, 1.0]) * t**k2 * (1.0 - t) ** (2 - k2)
    derivative = np.zeros_like(basis)
    derivative[:, :3] -= 3.0 * quadratic
    derivative[:, 1:] += 3.0 * quadratic
    return basis, derivative


def evaluate_patches(control: np.ndarray, u: np.ndarray, v: np.ndarray):
    """Points and partial derivatives of bicubic Bezier patches on a (u, v) grid.

    Parameters
    ----------
    control : (P, 4, 4, 3) float array — control points, u along axis 1, v along axis 2.
    u : (U,) float array, v : (W,) float array — parameters in [0, 1].

    Returns
    -------
    points, d_du, d_dv : (P, U, W, 3) float64 each.

    Notes
    -----
    ``P(u, v) = sum_ij B_i(u) B_j(v) C_ij``; the derivatives use ``B'``.
    """
    bu, dbu = bernstein3(u)
    bv, dbv = bernstein3(v)
    points = np.einsum("ui,vj,pijk->puvk", bu, bv, control)
    d_du = np.einsum("ui,vj,pijk->puvk", dbu, bv, control)
    d_dv = np.einsum("ui,vj,pijk->puvk", bu, dbv, control)
    return points, d_du, d_dv


def _grid_faces(patches: int, n: int) -> np.ndarray:
    """Triangles of an (n+1)^2 grid per patch, wound so that their normal follows du x dv."""
    i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
    a = (i * (n + 1) + j).ravel()  # (i, j); u along i, v along j
    b, c, d = a + (n + 1), a + (n + 1) + 1, a + 1  # (i+1, j), (i+1, j+1), (i, j+1)
    local = np.concatenate([np.stack([a, b, c], -1), np.stack([a, c, d], -1)])
    offsets = (np.arange(patches) * (n + 1) ** 2)[:, None, None]
    return (local[None] + offsets).reshape(-1, 3)


def _weld(points: np.ndarray, tolerance: float) -> tuple[np.ndarray, np.ndarray]:
    """Merge points closer than ``tolerance``: (unique representative per group, group ids)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    pairs = cKDTree(points).query_pairs(tolerance, output_type="ndarray")
    count = len(points)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(count, count))
    _, labels = connected_components(graph, directed=False)
    # number groups in order of first appearance, so the result is deterministic
    _, first, inverse = np.unique(labels, return_index=True, return_inverse=True)
    order = np.argsort(first)
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    group = rank[inverse]
    return points[np.sort(first)], group


def make_teapot(subdivisions: int = 8) -> Shape:
    """The Utah teapot, tessellated from its Bezier patches, y-up, in data units.

    Parameters
    ----------
    subdivisions : int in 1..64 — each of the 32 patches is evaluated on a
        ``(subdivisions + 1)**2`` grid of (u, v), i.e. ``subdivisions**2`` quads.

    Returns
    -------
    Shape named "teapot", analytic None. At subdivisions = 8: 2081 vertices, 4032 faces
    (4096 grid triangles less the 64 of zero area at the lid and bottom poles), area 52.54.
    Open by design (rim/lid gap, spout tip, handle and spout ends).

    Notes
    -----
    - Vertices are welded across patch borders (distance < 1e-9 x bbox diagonal); triangles
      that become degenerate (two equal corners, at the poles of vertices 203 and 269 of the
      data; or collinear corners, as on the flat spout patches at subdivisions = 1) are removed.
    - Outward normal: ``dP/dv x dP/du`` (in this data ``dP/du x dP/dv`` points inward on every
      patch). Each triangle is wound so that its geometric normal agrees with the sum of the
      outward Bezier normals at its corners (flipped where it does not).
    - Vertex normals: ``dP/dv x dP/du`` normalised, summed over the welded copies of a vertex,
      normalised. Where the cross product vanishes (degenerate poles), it is read at the parameter
      moved 1e-4 inside the patch; the copies around a pole then average to the axis direction.
      Should a sum still cancel, the area-weighted face normal is used.

    References
    ----------
    Crow (1987), The Origins of the Teapot, IEEE CG&A 7(1).
    """

    n = int_in_range("subdivisions", subdivisions, 1, 64)
    control, _ = load_teapot_patches()
    patches = len(control)
    grid = np.linspace(0.0, 1.0, n + 1)
    points, du, dv = evaluate_patches(control, grid, grid)
    cross = _OUTWARD_SIGN * np.cross(du, dv)

    flat_points = points.reshape(-1, 3)
    diagonal = float(np.linalg.norm(np.ptp(flat_points, axis=0)))
    # degenerate poles: read the normal just inside the patch
    pole = np.linalg.norm(cross, axis=-1) <= _POLE_RELATIVE * diagonal**2
    if pole.any():
        inner = np.clip(grid, _POLE_STEP, 1.0 - _POLE_STEP)
        _, du_in, dv_in = evaluate_patches(control, inner, inner)
        cross = np.where(pole[..., None], _OUTWARD_SIGN * np.cross(du_in, dv_in), cross)
    with np.errstate(invalid="ignore", divide="ignore"):
        unit = cross / np.linalg.norm(cross, axis=-1, keepdims=True)
    if not np.all(np.isfinite(unit)):
        raise GeometryError("the teapot patches have a degenerate point that has no normal.")

    flat_unit = unit.reshape(-1, 3)
    grid_faces = _grid_faces(patches, n)
    # wind every triangle along the outward Bezier normal of its corners
    corners = flat_points[grid_faces]
    face_cross = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
    agree = np.sum(face_cross * flat_unit[grid_faces].sum(axis=1), axis=-1)
    grid_faces = np.where((agree < 0.0)[:, None], grid_faces[:, ::-1], grid_faces)
    area2 = np.linalg.norm(face_cross, axis=-1)

    vertices, group = _weld(flat_points, _WELD_RELATIVE * diagonal)
    faces = group[grid_faces]
    distinct = (faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 0] != faces[:, 2])
    faces = faces[distinct & (area2 > 1e-12 * diagonal**2)]

    sums = np.zeros_like(vertices)
    for axis in range(3):
        sums[:, axis] = np.bincount(group, weights=flat_unit[:, axis], minlength=len(vertices))
    length = np.linalg.norm(sums, axis=-1, keepdims=True)
    cancelled = length[:, 0] <= 1e-6
    normals = sums / np.where(cancelled[:, None], 1.0, length)
    if cancelled.any():
        normals[cancelled] = area_weighted_vertex_normals(vertices, faces)[cancelled]
    return Shape("teapot", vertices, faces, normals, None)
