"""Scene geometry: triangle meshes in object space and the analytic surfaces behind them.

Every builder returns a :class:`Shape`: float64 vertices, int32 faces wound counter-clockwise
seen from outside (so the geometric normal ``(v1 - v0) x (v2 - v0)`` points outward), unit
vertex normals, and, for the primitives that have one, an analytic surface whose ``normal``
gives the exact outward normal at any point (the reference of the "exact" shading model).

Conventions: y is up in object space (as in OpenGL); shapes are centred at the origin, except
the teapot (sitting on y = 0) and the bunny (scanner coordinates). Parameters are keyword
arguments with typed defaults (floats as floats, ints as ints, tuples for vectors): the config
layer reads the allowed keys and their defaults from ``inspect.signature`` of each builder in
:data:`SHAPE_BUILDERS`.

Error messages of :class:`GeometryError` say what is wrong with the value; they do not name the
config file or key (the config layer adds those).
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Callable

import numpy as np

from raylab.scene.shape import (
    AnalyticSurface,
    GeometryError,
    Shape,
    area_weighted_vertex_normals,
    int_in_range,
    positive_float,
    positive_vector,
    shape_bounds,
    unit_rows,
)
from raylab.numerics import float_dtype, norm
from raylab.scene.icosphere import icosphere
from raylab.scene.teapot import make_teapot

__all__ = [
    "GeometryError",
    "Shape",
    "AnalyticSurface",
    "Sphere",
    "Plane",
    "Box",
    "Cylinder",
    "Torus",
    "make_sphere",
    "mesh_rise",
    "make_uv_sphere",
    "make_plane",
    "make_box",
    "make_cylinder",
    "make_torus",
    "make_teapot",
    "make_bunny",
    "load_mesh_file",
    "load_mesh_file_with_material",
    "area_weighted_vertex_normals",
    "shape_bounds",
    "SHAPE_BUILDERS",
]


def _as_points(points) -> tuple[np.ndarray, np.dtype]:
    """Points as float64 (..., 3) and the output dtype (float32 stays float32)."""
    array = np.asarray(points)
    out_dtype = float_dtype(array)
    array = array.astype(np.float64, copy=False)
    if array.ndim < 1 or array.shape[-1] != 3:
        raise ValueError(f"points must have shape (..., 3), got {array.shape}.")
    return array, out_dtype


# --------------------------------------------------------------------------------------
# Analytic surfaces
# --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Sphere:
    """Sphere of ``radius`` centred at the origin."""

    radius: float = 1.0

    def normal(self, points):
        """Outward unit normal ``p / |p|`` of the sphere at points near it.

        Parameters
        ----------
        points : (..., 3) float array — object-space points.

        Returns
        -------
        (..., 3) unit normals; float32 for float32 input, else float64.

        Notes
        -----
        ``n = p / |p|`` (the radius does not enter). At ``p = 0`` the normal is undefined and
        ``(0, 1, 0)`` is returned. Finite inputs never give NaN.

        Examples
        --------
        >>> Sphere(2.0).normal([[0.0, 0.0, 3.0]]).tolist()
        [[0.0, 0.0, 1.0]]
        """
        p, dtype = _as_points(points)
        return unit_rows(p, (0.0, 1.0, 0.0)).astype(dtype, copy=False)

    def signed_distance(self, points):
        """``|p| − r`` (negative inside), float64: the surface the ``exact`` mode refines onto."""
        p = np.asarray(points, dtype=np.float64)
        return norm(p) - self.radius

    def mesh_rise(self, vertices, faces) -> float:
        """How far a mesh inscribed in this surface (vertices on it) rises above it: 0, since
        the surface is convex and every chord of it lies inside (``exact`` shading pushes its
        shadow rays' origins by this, :func:`mesh_rise`)."""
        return 0.0


@dataclass(frozen=True)
class Plane:
    """The plane y = 0 (normal +y); its mesh is a finite square in xz."""

    def normal(self, points):
        """Outward unit normal of the plane, ``(0, 1, 0)`` everywhere.

        Parameters
        ----------
        points : (..., 3) float array — object-space points.

        Returns
        -------
        (..., 3) copies of ``(0, 1, 0)``; float32 for float32 input, else float64.

        Notes
        -----
        One-sided: points below the plane get ``+y`` too (two-sided lighting flips it).
        """
        p, dtype = _as_points(points)
        out = np.zeros(p.shape, dtype=dtype)
        out[..., 1] = 1.0
        return out


@dataclass(frozen=True)
class Box:
    """Axis-aligned box of edge lengths ``size = (sx, sy, sz)`` centred at the origin."""

    size: tuple[float, float, float] = (1.0, 1.0, 1.0)

    def normal(self, points):
        """Outward unit normal of the box face nearest in the scaled max-norm.

        Parameters
        ----------
        points : (..., 3) float array — object-space points.

        Returns
        -------
        (..., 3) axis-aligned unit normals; float32 for float32 input, else float64.

        Notes
        -----
        ``k = argmax_i |p_i| / (s_i / 2)``, ``n = sign(p_k) e_k`` with ``sign(0) = +1``. Ties (edges,
        corners, ``p = 0``) go to the first axis in x, y, z order, so ``p = 0`` gives ``(1, 0, 0)``.
        """
        p, dtype = _as_points(points)
        half = 0.5 * np.asarray(self.size, dtype=np.float64)
        ratio = np.abs(p) / half
        axis = np.argmax(ratio, axis=-1)
        coordinate = np.take_along_axis(p, axis[..., None], axis=-1)
        sign = np.where(coordinate >= 0.0, 1.0, -1.0)
        out = np.zeros(p.shape, dtype=np.float64)
        np.put_along_axis(out, axis[..., None], sign, axis=-1)
        return out.astype(dtype, copy=False)


@dataclass(frozen=True)
class Cylinder:
    """Capped cylinder of axis y, ``radius``, ``height``, centred at the origin."""

    radius: float = 0.5
    height: float = 1.0

    def normal(self, points):
        """Outward unit normal of the side or the cap nearest to each point.

        Parameters
        ----------
        points : (..., 3) float array — object-space points.

        Returns
        -------
        (..., 3) unit normals; float32 for float32 input, else float64.

        Notes
        -----
        With ``rho = hypot(x, z)``: the caps' distance ``| |y| - h/2 |`` and the side's
        ``|rho - r|``; the nearer wins, caps win ties (so the rim circle and ``p = 0`` with
        ``r = h/2`` get a cap normal). Cap: ``(0, sign(y), 0)``, ``sign(0) = +1``. Side:
        ``(x, 0, z) / rho``, and ``(1, 0, 0)`` on the axis (``rho = 0``), where it is undefined.
        """
        p, dtype = _as_points(points)
        x, y, z = p[..., 0], p[..., 1], p[..., 2]
        rho = np.hypot(x, z)
        cap = np.abs(np.abs(y) - 0.5 * self.height) <= np.abs(rho - self.radius)
        radial = np.stack([x, np.zeros_like(x), z], axis=-1)
        radial = unit_rows(radial, (1.0, 0.0, 0.0))
        cap_normal = np.zeros_like(p)
        cap_normal[..., 1] = np.where(y >= 0.0, 1.0, -1.0)
        return np.where(cap[..., None], cap_normal, radial).astype(dtype, copy=False)

    def signed_distance(self, points):
        """``max(hypot(x, z) − r, |y| − h/2)`` (negative inside; exact off the rims), float64."""
        p = np.asarray(points, dtype=np.float64)
        rho = np.hypot(p[..., 0], p[..., 2])
        return np.maximum(rho - self.radius, np.abs(p[..., 1]) - 0.5 * self.height)

    def mesh_rise(self, vertices, faces) -> float:
        """How far a mesh inscribed in this surface (vertices on it) rises above it: 0, since
        the surface is convex and every chord of it lies inside (``exact`` shading pushes its
        shadow rays' origins by this, :func:`mesh_rise`)."""
        return 0.0


@dataclass(frozen=True)
class Torus:
    """Torus of axis y: circle of ``major_radius`` in xz, tube of ``minor_radius``."""

    major_radius: float = 1.0
    minor_radius: float = 0.25

    def normal(self, points):
        """Outward unit normal of the torus at points near it.

        Parameters
        ----------
        points : (..., 3) float array — object-space points.

        Returns
        -------
        (..., 3) unit normals; float32 for float32 input, else float64.

        Notes
        -----
        ``c = normalize(x, 0, z)``, ``n = normalize(p - R c)``: the direction from the nearest
        point of the core circle. On the y axis ``c`` is undefined and ``(1, 0, 0)`` is used; on
        the core circle itself ``n`` is undefined and ``(0, 1, 0)`` is returned.
        """
        p, dtype = _as_points(points)
        radial = np.stack([p[..., 0], np.zeros(p.shape[:-1]), p[..., 2]], axis=-1)
        centre_direction = unit_rows(radial, (1.0, 0.0, 0.0))
        offset = p - self.major_radius * centre_direction
        return unit_rows(offset, (0.0, 1.0, 0.0)).astype(dtype, copy=False)

    def signed_distance(self, points):
        """``hypot(hypot(x, z) − R, y) − r`` (negative inside the tube), float64."""
        p = np.asarray(points, dtype=np.float64)
        rho = np.hypot(p[..., 0], p[..., 2])
        return np.hypot(rho - self.major_radius, p[..., 1]) - self.minor_radius

    def mesh_rise(self, vertices, faces) -> float:
        """How far the triangles ``faces`` of ``vertices`` (on the torus) rise above it at most:
        ``max(0, max signed_distance)`` over each face's barycentric grid of step 1/4 (vertices,
        edge midpoints and between), object units.

        Why: the torus is saddle-shaped inside (``hypot(x, z) < R``), where a chord around the
        axis lies outside it; an ``exact`` hit moved onto the torus there lies under the mesh, and
        a shadow ray leaving it without this push hits the facet above it (dark speckles). The
        rise peaks at the midpoints of the innermost ring's chords, ``(R − r)(1 − cos(π/m))`` for
        ``m`` major sections (the chord's sag, all of it outward at ``hypot(x, z) = R − r``); the
        grid holds those midpoints, and a grid of step 1/64 gives the same maximum
        (``tests/render/test_exact_torus.py``).
        """
        corners = np.asarray(vertices, dtype=np.float64)[np.asarray(faces)]
        if corners.shape[0] == 0:
            return 0.0
        steps = 4
        a, b = np.meshgrid(np.arange(steps + 1), np.arange(steps + 1), indexing="ij")
        keep = a + b <= steps
        weights = np.stack([a[keep], b[keep], steps - a[keep] - b[keep]], axis=1) / steps
        return max(0.0, float(self.signed_distance(np.einsum("sk,fkc->fsc", weights, corners)).max()))


def mesh_rise(analytic, vertices, faces, world_from_object) -> float:
    """How far an object's mesh (object-space ``vertices``, ``faces``) rises above its analytic
    surface, in world units: the surface's ``mesh_rise`` times the largest stretch of the
    linear part of ``world_from_object`` (4x4), or 0 for a surface without one."""
    rise = getattr(analytic, "mesh_rise", None)
    if rise is None:
        return 0.0
    value = rise(vertices, faces)
    return value * float(np.linalg.norm(np.asarray(world_from_object, dtype=np.float64)[:3, :3], 2)) if value else 0.0


# --------------------------------------------------------------------------------------
# Primitive builders
# --------------------------------------------------------------------------------------


def make_sphere(radius: float = 1.0, subdivisions: int = 3) -> Shape:
    """Icosphere: a subdivided icosahedron projected onto the sphere.

    Parameters
    ----------
    radius : float > 0 — object-space units.
    subdivisions : int in 0..8 — each level splits every triangle in four
        (``20 * 4**subdivisions`` faces: 3 -> 1280, 5 -> 20480, 8 -> 1310720).

    Returns
    -------
    Shape named "sphere", analytic :class:`Sphere`.

    Notes
    -----
    Vertices are re-projected to ``radius * v / |v|``; vertex normals are the exact ``v / |v|``
    (as ``gluSphere``/``glutSolidSphere`` give).

    References
    ----------
    ``trimesh.creation.icosphere`` (:mod:`raylab.scene.icosphere`: the same mesh, without trimesh).
    """
    radius = positive_float("radius", radius)
    subdivisions = int_in_range("subdivisions", subdivisions, 0, 8)
    vertices, faces = icosphere(subdivisions=subdivisions, radius=1.0)  # trimesh's, without importing it
    normals = unit_rows(vertices, (0.0, 1.0, 0.0))
    return Shape("sphere", radius * normals, faces, normals, Sphere(radius))


def make_uv_sphere(radius: float = 1.0, segments: int = 32, rings: int = 16) -> Shape:
    """Latitude-longitude sphere with one vertex at each pole and triangle fans around them.

    Parameters
    ----------
    radius : float > 0 — object-space units.
    segments : int in 3..4096 — divisions in longitude (around y).
    rings : int in 2..4096 — divisions in latitude (pole to pole).

    Returns
    -------
    Shape named "uv_sphere", analytic :class:`Sphere`; ``2 + segments*(rings-1)`` vertices and
    ``2*segments*(rings-1)`` faces, none of zero area, watertight.

    Notes
    -----
    Vertex (ring k, segment j): ``r (sin t cos f, cos t, sin t sin f)``, ``t = pi k / rings``,
    ``f = 2 pi j / segments``. Vertex normals are the exact ``p / r``. No seam vertices are
    duplicated (no texture coordinates are needed).
    """
    radius = positive_float("radius", radius)
    segments = int_in_range("segments", segments, 3, 4096)
    rings = int_in_range("rings", rings, 2, 4096)
    theta = np.pi * np.arange(1, rings) / rings
    phi = 2.0 * np.pi * np.arange(segments) / segments
    t, f = np.meshgrid(theta, phi, indexing="ij")
    ring_points = np.stack([np.sin(t) * np.cos(f), np.cos(t), np.sin(t) * np.sin(f)], axis=-1)
    normals = np.concatenate([[[0.0, 1.0, 0.0]], ring_points.reshape(-1, 3), [[0.0, -1.0, 0.0]]])
    north, south = 0, len(normals) - 1

    def index(k, j):  # ring k in 0..rings-2 (array rows), segment j (wraps)
        return 1 + k * segments + (j % segments)

    j = np.arange(segments)
    faces = [np.stack([np.full(segments, north), index(0, j + 1), index(0, j)], axis=-1)]
    if rings > 2:
        k, jj = np.meshgrid(np.arange(rings - 2), j, indexing="ij")
        k, jj = k.ravel(), jj.ravel()
        a, b = index(k, jj), index(k, jj + 1)
        c, d = index(k + 1, jj + 1), index(k + 1, jj)
        faces += [np.stack([a, b, c], axis=-1), np.stack([a, c, d], axis=-1)]
    last = rings - 2
    faces.append(np.stack([index(last, j), index(last, j + 1), np.full(segments, south)], axis=-1))
    return Shape("uv_sphere", radius * normals, np.concatenate(faces), normals, Sphere(radius))


def make_plane(size: tuple[float, float] = (1.0, 1.0), segments: int = 1) -> Shape:
    """Rectangle in the xz plane (y = 0), normal +y, split into a grid of quads.

    Parameters
    ----------
    size : (2,) floats > 0 — extent along x and along z.
    segments : int in 1..4096 — quads per side (``segments**2`` quads, twice as many triangles).

    Returns
    -------
    Shape named "plane", analytic :class:`Plane`; ``(segments+1)**2`` vertices, normals +y.

    Notes
    -----
    Spans ``x in [-sx/2, sx/2]``, ``z in [-sz/2, sz/2]``; faces are counter-clockwise seen from +y.
    """
    sx, sz = positive_vector("size", size, 2)
    segments = int_in_range("segments", segments, 1, 4096)
    n = segments + 1
    x = np.linspace(-0.5 * sx, 0.5 * sx, n)
    z = np.linspace(-0.5 * sz, 0.5 * sz, n)
    gx, gz = np.meshgrid(x, z, indexing="ij")  # vertex (i, k) has index i * n + k
    vertices = np.stack([gx, np.zeros_like(gx), gz], axis=-1).reshape(-1, 3)
    i, k = np.meshgrid(np.arange(segments), np.arange(segments), indexing="ij")
    a = (i * n + k).ravel()
    b, c, d = a + 1, a + n + 1, a + n  # (i, k+1), (i+1, k+1), (i+1, k)
    faces = np.concatenate([np.stack([a, b, c], -1), np.stack([a, c, d], -1)])
    normals = np.zeros_like(vertices)
    normals[:, 1] = 1.0
    return Shape("plane", vertices, faces, normals, Plane())


def make_box(size: tuple[float, float, float] = (1.0, 1.0, 1.0)) -> Shape:
    """Axis-aligned box centred at the origin, vertices split per face.

    Parameters
    ----------
    size : (3,) floats > 0 — edge lengths along x, y, z.

    Returns
    -------
    Shape named "box", analytic :class:`Box`; 24 vertices (4 per face, so each vertex normal is
    its face's normal) and 12 faces.
    """
    size = positive_vector("size", size, 3)
    half = 0.5 * np.asarray(size)
    corners = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    vertices, normals, faces = [], [], []
    for axis in range(3):
        b, c = (axis + 1) % 3, (axis + 2) % 3  # e_b x e_c = e_axis
        for sign in (1.0, -1.0):
            order = corners if sign > 0 else corners[::-1]
            quad = np.zeros((4, 3))
            quad[:, axis] = sign
            quad[:, b], quad[:, c] = order[:, 0], order[:, 1]
            base = len(vertices) * 4
            vertices.append(quad * half)
            normal = np.zeros((4, 3))
            normal[:, axis] = sign
            normals.append(normal)
            faces += [[base, base + 1, base + 2], [base, base + 2, base + 3]]
    return Shape("box", np.concatenate(vertices), np.array(faces), np.concatenate(normals), Box(size))


def make_cylinder(radius: float = 0.5, height: float = 1.0, sections: int = 32) -> Shape:
    """Capped cylinder of axis y centred at the origin.

    Parameters
    ----------
    radius, height : floats > 0 — object-space units.
    sections : int in 3..65536 — polygon sides around the axis.

    Returns
    -------
    Shape named "cylinder", analytic :class:`Cylinder`; ``4*sections + 2`` vertices and
    ``4*sections`` faces.

    Notes
    -----
    Side vertices (normals radial ``(cos f, 0, sin f)``) are separate from the cap vertices
    (normals ``±y``; each cap is a fan around its centre vertex), so the mesh is closed only
    once vertices are merged by position.
    """
    radius = positive_float("radius", radius)
    height = positive_float("height", height)
    sections = int_in_range("sections", sections, 3, 65536)
    phi = 2.0 * np.pi * np.arange(sections) / sections
    ring = np.stack([np.cos(phi), np.zeros(sections), np.sin(phi)], axis=-1)
    top, bottom = 0.5 * height, -0.5 * height
    up = np.array([0.0, 1.0, 0.0])

    def at(y):
        return radius * ring + y * up

    j = np.arange(sections)
    jn = (j + 1) % sections
    # side: bottom ring 0..N-1, top ring N..2N-1
    side_vertices = np.concatenate([at(bottom), at(top)])
    side_normals = np.concatenate([ring, ring])
    b0, b1, t0, t1 = j, jn, sections + j, sections + jn
    side_faces = np.concatenate([np.stack([b0, t0, t1], -1), np.stack([b0, t1, b1], -1)])
    # top cap: centre 2N, ring 2N+1..3N ; bottom cap: centre 3N+1, ring 3N+2..4N+1
    tc, tr = 2 * sections, 2 * sections + 1
    bc, br = 3 * sections + 1, 3 * sections + 2
    cap_vertices = np.concatenate([[top * up], at(top), [bottom * up], at(bottom)])
    cap_normals = np.concatenate([np.tile(up, (sections + 1, 1)), np.tile(-up, (sections + 1, 1))])
    top_faces = np.stack([np.full(sections, tc), tr + jn, tr + j], -1)
    bottom_faces = np.stack([np.full(sections, bc), br + j, br + jn], -1)
    return Shape(
        "cylinder",
        np.concatenate([side_vertices, cap_vertices]),
        np.concatenate([side_faces, top_faces, bottom_faces]),
        np.concatenate([side_normals, cap_normals]),
        Cylinder(radius, height),
    )


def make_torus(
    major_radius: float = 1.0,
    minor_radius: float = 0.25,
    major_sections: int = 48,
    minor_sections: int = 24,
) -> Shape:
    """Ring torus of axis y centred at the origin.

    Parameters
    ----------
    major_radius : float > 0 — radius of the core circle in xz.
    minor_radius : float, 0 < minor_radius < major_radius — radius of the tube.
    major_sections : int in 3..4096 — divisions around y.
    minor_sections : int in 3..4096 — divisions around the tube.

    Returns
    -------
    Shape named "torus", analytic :class:`Torus`; ``major*minor`` vertices, twice as many faces,
    watertight.

    Notes
    -----
    Vertex (i, k): ``((R + r cos t) cos f, r sin t, (R + r cos t) sin f)`` with
    ``f = 2 pi i / major_sections``, ``t = 2 pi k / minor_sections``; its normal is the exact
    ``(cos t cos f, sin t, cos t sin f)``. Every quad is a planar isosceles trapezoid, so the
    mesh volume is exactly ``m sin(2pi/m) R (n/2) r^2 sin(2pi/n)`` (-> ``2 pi^2 R r^2``).
    """
    major = positive_float("major_radius", major_radius)
    minor = positive_float("minor_radius", minor_radius)
    if minor >= major:
        raise GeometryError(
            f"minor_radius ({minor}) must be smaller than major_radius ({major}) for a ring torus."
        )
    m = int_in_range("major_sections", major_sections, 3, 4096)
    n = int_in_range("minor_sections", minor_sections, 3, 4096)
    f = 2.0 * np.pi * np.arange(m) / m
    t = 2.0 * np.pi * np.arange(n) / n
    ff, tt = np.meshgrid(f, t, indexing="ij")  # vertex (i, k) has index i * n + k
    normals = np.stack([np.cos(tt) * np.cos(ff), np.sin(tt), np.cos(tt) * np.sin(ff)], axis=-1)
    centres = np.stack([np.cos(ff), np.zeros_like(ff), np.sin(ff)], axis=-1)
    vertices = (major * centres + minor * normals).reshape(-1, 3)
    i, k = np.meshgrid(np.arange(m), np.arange(n), indexing="ij")
    i, k = i.ravel(), k.ravel()
    a = i * n + k
    b = i * n + (k + 1) % n  # (i, k+1)
    c = ((i + 1) % m) * n + (k + 1) % n  # (i+1, k+1)
    d = ((i + 1) % m) * n + k  # (i+1, k)
    faces = np.concatenate([np.stack([a, b, c], -1), np.stack([a, c, d], -1)])
    return Shape("torus", vertices, faces, normals.reshape(-1, 3), Torus(major, minor))


# --------------------------------------------------------------------------------------
# Mesh data and files
# --------------------------------------------------------------------------------------


def make_bunny() -> Shape:
    """Stanford Bunny, reduced resolution ("res2"), as shipped in ``raylab/data``.

    Returns
    -------
    Shape named "bunny", analytic None; 8146 vertices (the 25 unreferenced vertices of the file
    are dropped, order of the others kept) and 16301 faces, in the file's units (about 0.15
    across) and its y-up frame.

    Notes
    -----
    The mesh is open (holes in the bottom) and has many tiny disconnected fragments; winding is
    consistent and outward. Vertex normals are area-weighted from the faces.

    References
    ----------
    Turk & Levoy (1994), Zippered polygon meshes from range images, SIGGRAPH. Stanford 3D
    Scanning Repository (credit: "Stanford Bunny, Stanford University Computer Graphics
    Laboratory"; non-commercial use).
    """
    import trimesh  # here: its import pulls in scipy.spatial (procedural shapes never need it)

    resource = resources.files("raylab.data").joinpath("stanford_bunny_res2.ply")
    with resources.as_file(resource) as path:
        mesh = trimesh.load(str(path), process=False, force="mesh")
    vertices = np.asarray(mesh.vertices, dtype=np.float64)
    faces = np.asarray(mesh.faces, dtype=np.int64)
    used = np.zeros(len(vertices), dtype=bool)
    used[faces.ravel()] = True
    remap = np.cumsum(used) - 1
    vertices, faces = vertices[used], remap[faces]
    return Shape("bunny", vertices, faces, area_weighted_vertex_normals(vertices, faces), None)


def _file_vertex_normals(mesh) -> np.ndarray | None:
    """Vertex normals that the file itself provided (``mesh``: a ``trimesh.Trimesh``), or None.

    trimesh 5.2.4 stores normals read from a file in the mesh cache; ``mesh.vertex_normals``
    would compute them when absent, so the cache is asked first.
    """
    if "vertex_normals" not in mesh._cache:
        return None
    normals = np.asarray(mesh._cache["vertex_normals"], dtype=np.float64)
    if normals.shape != np.shape(mesh.vertices):
        return None
    return normals


def _check_obj_indices(path: Path) -> None:
    """Refuse an OBJ face with an index 0: OBJ indices start at 1 (negative ones count back from
    the last vertex), and trimesh would read 0 as a vertex (a degenerate face, silently)."""
    for number, line in enumerate(path.read_text(errors="replace").splitlines(), start=1):
        words = line.split()
        if not words or words[0] != "f":
            continue
        for word in words[1:]:
            for part in word.split("/"):
                if part.lstrip("+-").isdigit() and int(part) == 0:
                    raise GeometryError(f"line {number}: face index 0 in {line.strip()!r} (OBJ indices start at 1; "
                                        f"negative ones count back from the last vertex).")


def _check_stl(path: Path) -> None:
    """Refuse a file that is neither a binary STL (an 80-byte header, a uint32 count n, then
    exactly 50 bytes per triangle) nor an ASCII one (text starting with ``solid``), before trimesh
    guesses (its guess at a text encoding needs a module raylab does not install)."""
    size = path.stat().st_size
    with path.open("rb") as f:
        head = f.read(84)
    if size >= 84 and size == 84 + 50 * int.from_bytes(head[80:84], "little"):
        return
    try:
        text = path.read_bytes().decode("ascii")
    except UnicodeDecodeError:
        text = None
    if text is not None and text.lstrip().lower().startswith("solid"):
        return
    announced = int.from_bytes(head[80:84], "little") if size >= 84 else None
    binary = (f"a binary STL of {announced} triangles would have {84 + 50 * announced} bytes"
              if announced is not None else "shorter than a binary STL's 84-byte header")
    raise GeometryError(f"not an STL file: {size} bytes, {binary}, and it is not ASCII text starting with 'solid'.")


def _mesh_parts(path: Path) -> list[tuple[np.ndarray, np.ndarray, np.ndarray | None, object]]:
    """Triangle meshes in a file as (vertices, faces, file normals or None, trimesh visual).

    A scene's geometries are placed with their node transforms (applied here rather than by
    ``Scene.dump``, whose copies drop the normals read from the file).
    """
    if not path.exists():
        raise GeometryError("the mesh file does not exist.")
    if path.is_dir():
        raise GeometryError("the path is a directory, not a mesh file.")
    if path.suffix.lower() == ".obj":
        _check_obj_indices(path)
    elif path.suffix.lower() == ".stl":
        _check_stl(path)
    import trimesh  # here: its import pulls in scipy.spatial (procedural shapes never need it)

    try:
        with warnings.catch_warnings(), np.errstate(all="ignore"):  # trimesh's own warnings stay off the terminal
            warnings.simplefilter("ignore")
            loaded = trimesh.load(str(path), process=False)
        if isinstance(loaded, trimesh.Scene):
            placed = []
            for node in loaded.graph.nodes_geometry:
                transform, geometry_name = loaded.graph[node]
                placed.append((loaded.geometry[geometry_name], np.asarray(transform, dtype=np.float64)))
        else:
            placed = [(loaded, np.eye(4))]
    except GeometryError:
        raise
    except IndexError as exc:  # trimesh's OBJ reader indexes vertices with the face indices
        raise GeometryError(
            f"face indices out of range: a face refers to a vertex that does not exist ({exc})."
        ) from exc
    except ImportError as exc:  # a reader's optional module: the file is not one raylab's readers take
        raise GeometryError(
            f"the file could not be read as a mesh (trimesh's reader for it needs the module "
            f"{exc.name!r}, which raylab does not install: is it really a {path.suffix or 'mesh'} file?)."
        ) from exc
    except Exception as exc:  # trimesh raises many kinds on unreadable or unknown files
        raise GeometryError(
            f"the file could not be read as a mesh ({type(exc).__name__}: {exc})."
        ) from exc
    parts = []
    for geometry, transform in placed:
        if not isinstance(geometry, trimesh.Trimesh):
            continue
        vertices = np.asarray(geometry.vertices, dtype=np.float64).reshape(-1, 3)
        faces = np.asarray(geometry.faces, dtype=np.int64).reshape(-1, 3)
        normals = _file_vertex_normals(geometry)
        linear = transform[:3, :3]
        if not np.array_equal(transform, np.eye(4)):
            with np.errstate(all="ignore"):
                vertices = vertices @ linear.T + transform[:3, 3]
                if normals is not None:
                    normals = normals @ np.linalg.inv(linear)  # inverse transpose, row vectors
            if np.linalg.det(linear) < 0.0:
                faces = faces[:, ::-1]
        parts.append((vertices, faces, normals, geometry.visual))
    if not parts:
        kinds = sorted({type(geometry).__name__ for geometry, _ in placed})
        if "PointCloud" in kinds:
            raise GeometryError("the mesh has no faces (the file holds only points).")
        found = ", ".join(kinds) if kinds else "nothing"
        raise GeometryError(f"the file holds no triangle mesh (found: {found}).")
    return parts


def _shape_from_parts(name: str, parts) -> Shape:
    vertices_list, faces_list, normals_list, offset = [], [], [], 0
    for vertices, faces, file_normals, _ in parts:
        if len(faces) and (faces.min() < 0 or faces.max() >= len(vertices)):
            raise GeometryError(
                f"face indices out of range: they span {faces.min()}..{faces.max()} "
                f"but there are {len(vertices)} vertices."
            )
        vertices_list.append(vertices)
        faces_list.append(faces + offset)
        if file_normals is None:
            file_normals = np.full(vertices.shape, np.nan)
        normals_list.append(file_normals)
        offset += len(vertices)
    vertices = np.concatenate(vertices_list)
    faces = np.concatenate(faces_list)
    if len(faces) == 0:
        raise GeometryError("the mesh has no faces.")
    bad = ~np.all(np.isfinite(vertices), axis=1)
    if bad.any():
        raise GeometryError(
            f"the mesh has {int(bad.sum())} vertex(es) with a NaN or infinite coordinate "
            f"(first: vertex {int(np.flatnonzero(bad)[0])})."
        )
    if faces.max() >= np.iinfo(np.int32).max:
        raise GeometryError("the mesh has too many vertices for int32 face indices.")
    normals = area_weighted_vertex_normals(vertices, faces)
    file_normals = np.concatenate(normals_list)
    usable = np.all(np.isfinite(file_normals), axis=1) & np.any(file_normals != 0.0, axis=1)
    normals[usable] = unit_rows(file_normals[usable], (0.0, 1.0, 0.0))
    return Shape(name, vertices, faces, normals, None)


def load_mesh_file(path: str | os.PathLike) -> Shape:
    """Read a mesh file (any format trimesh reads: OBJ, PLY, STL, glTF/GLB, OFF...).

    Parameters
    ----------
    path : str or path-like — the file.

    Returns
    -------
    Shape named after the file's stem, analytic None. A scene's meshes are concatenated with
    their transforms applied; vertices and faces are kept as in the file (no merging; zero-area
    faces and unreferenced vertices are kept).

    Raises
    ------
    GeometryError
        Missing file, a directory, a file trimesh cannot read, a file with no triangle mesh (e.g.
        text garbage, a point cloud), no faces, NaN/Inf vertices, face indices out of range.

    Notes
    -----
    Vertex normals: the file's, normalised, where present, finite and nonzero; elsewhere
    area-weighted from the faces (see :func:`area_weighted_vertex_normals`; zero rows for
    vertices in no face of nonzero area). File normals are trusted as to their side.
    """
    return load_mesh_file_with_material(path)[0]


_MTL_COLOURS = {"ka": "Ka", "kd": "Kd", "ks": "Ks", "ke": "Ke"}
_MTL_SCALARS = {"ns": "Ns", "d": "d", "ni": "Ni", "tr": "Tr"}


def _mtl_values(key: str, values: list[str]):
    """One MTL statement's numbers: a 3-tuple for colours, a float for scalars."""
    try:
        numbers_ = [float(item) for item in values]
    except ValueError as exc:
        raise GeometryError(f"MTL key {key} has a non-numeric value {' '.join(values)!r}.") from exc
    if key.lower() in _MTL_COLOURS:
        if len(numbers_) == 1:  # "Kd r" means r r r
            numbers_ = numbers_ * 3
        if len(numbers_) != 3:
            raise GeometryError(f"MTL key {key} must have 1 or 3 numbers, got {' '.join(values)!r}.")
        return tuple(numbers_)
    if len(numbers_) != 1:
        raise GeometryError(f"MTL key {key} must have one number, got {' '.join(values)!r}.")
    return numbers_[0]


def _obj_material(path: Path) -> dict | None:
    """Raw MTL values of the first material an OBJ file uses, or None.

    Parsed here rather than through trimesh 5.2.4, whose ``SimpleMaterial`` quantises colours to
    uint8 and silently drops a whole MTL library when a colour has a single value (``Kd 0.5``).
    """
    if path.suffix.lower() != ".obj":
        return None
    libraries, used = [], None
    for line in path.read_text(errors="replace").splitlines():
        words = line.split()
        if len(words) >= 2 and words[0] == "mtllib":  # one name, or several separated by spaces
            libraries += [" ".join(words[1:])] + (words[1:] if len(words) > 2 else [])
        elif len(words) >= 2 and words[0] == "usemtl" and used is None:
            used = " ".join(words[1:])
    if used is None:
        return None
    for library in libraries:
        mtl_path = path.parent / library
        if not mtl_path.is_file():
            continue
        material = None
        for line in mtl_path.read_text(errors="replace").splitlines():
            words = line.split()
            if not words or words[0].startswith("#"):
                continue
            if words[0] == "newmtl":
                if material is not None:
                    break
                if " ".join(words[1:]) == used:
                    material = {"newmtl": used}
                continue
            key = words[0].lower()
            if material is not None and (key in _MTL_COLOURS or key in _MTL_SCALARS):
                canonical = _MTL_COLOURS.get(key) or _MTL_SCALARS[key]
                material[canonical] = _mtl_values(words[0], words[1:])
        if material is not None:
            return material
    return None


def load_mesh_file_with_material(path: str | os.PathLike) -> tuple[Shape, dict | None]:
    """Read a mesh file and, for an OBJ with an MTL library, its material's raw MTL values.

    Parameters
    ----------
    path : str or path-like — the file.

    Returns
    -------
    shape : Shape — as :func:`load_mesh_file`.
    material : dict or None — raw MTL values of the first material the OBJ uses, keys among
        ``newmtl`` (str), ``Ka, Kd, Ks, Ke`` (3-tuples of float; a single number ``r`` means
        ``(r, r, r)``), ``Ns, d, Ni, Tr`` (float), only those present. None when the file has no
        MTL material (other formats, OBJ without ``mtllib``/``usemtl``, MTL file or the named
        material missing).

    Raises
    ------
    GeometryError
        As :func:`load_mesh_file`; also a non-numeric MTL value.

    Notes
    -----
    The MTL is read here (keys case-insensitive, first ``usemtl`` of the OBJ, libraries named
    by ``mtllib`` relative to the OBJ): trimesh 5.2.4's ``visual.material`` holds colours as
    uint8 (lossy) and drops a library whose colour has a single value. An OBJ using several
    materials yields only the first one used.
    """
    path = Path(path)
    shape = _shape_from_parts(path.stem, _mesh_parts(path))
    return shape, _obj_material(path)


SHAPE_BUILDERS: dict[str, Callable[..., Shape]] = {
    "sphere": make_sphere,
    "uv_sphere": make_uv_sphere,
    "plane": make_plane,
    "box": make_box,
    "cylinder": make_cylinder,
    "torus": make_torus,
    "teapot": make_teapot,
    "bunny": make_bunny,
}
"""Config names -> builders. Allowed keys and defaults: ``inspect.signature(builder)``."""
