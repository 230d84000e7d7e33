"""Tests of raylab.scene.geometry: primitives, analytic normals, mesh data and files."""

import inspect
import math

import numpy as np
import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from raylab.scene import geometry as geo
from raylab.scene.geometry import (
    SHAPE_BUILDERS,
    Box,
    Cylinder,
    GeometryError,
    Plane,
    Shape,
    Sphere,
    Torus,
    area_weighted_vertex_normals,
    load_mesh_file,
    load_mesh_file_with_material,
    make_box,
    make_bunny,
    make_cylinder,
    make_plane,
    make_sphere,
    make_torus,
    make_uv_sphere,
)


def face_cross(shape):
    v = shape.vertices[shape.faces]
    return np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])


def unit_face_normals(shape):
    n = face_cross(shape)
    return n / np.linalg.norm(n, axis=1, keepdims=True)


def centroids(shape):
    return shape.vertices[shape.faces].mean(axis=1)


def angle(a, b):
    return np.arccos(np.clip(np.sum(a * b, axis=-1), -1.0, 1.0))


def welded(shape):
    """trimesh mesh with vertices merged by position (split normals are not topology)."""
    mesh = trimesh.Trimesh(shape.vertices, shape.faces, process=False)
    mesh.merge_vertices(merge_tex=True, merge_norm=True)
    return mesh


# ---------------------------------------------------------------------------- Shape


def test_shape_arrays_are_typed_and_read_only():
    shape = make_box()
    assert shape.vertices.dtype == np.float64 and shape.vertex_normals.dtype == np.float64
    assert shape.faces.dtype == np.int32
    with pytest.raises(ValueError):
        shape.vertices[0, 0] = 5.0
    with pytest.raises(GeometryError, match="shape"):
        Shape("bad", np.zeros((3, 2)), np.zeros((1, 3)), np.zeros((3, 2)), None)


def test_shape_bounds():
    np.testing.assert_allclose(geo.shape_bounds(make_box((2.0, 4.0, 6.0))), [[-1, -2, -3], [1, 2, 3]])


# ---------------------------------------------------------------------------- icosphere


@pytest.mark.parametrize("subdivisions", [0, 1, 3])
def test_icosphere(subdivisions):
    r = 2.5
    shape = make_sphere(radius=r, subdivisions=subdivisions)
    # Euler: an icosahedron split s times has 20*4^s faces, 30*4^s edges, 10*4^s + 2 vertices
    assert len(shape.faces) == 20 * 4**subdivisions
    assert len(shape.vertices) == 10 * 4**subdivisions + 2
    radius = np.linalg.norm(shape.vertices, axis=1)
    np.testing.assert_allclose(radius, r, rtol=1e-12)
    np.testing.assert_allclose(shape.vertex_normals, shape.vertices / radius[:, None], atol=1e-15)
    assert np.all(np.sum(face_cross(shape) * centroids(shape), axis=1) > 0)
    assert welded(shape).is_watertight
    assert shape.analytic == Sphere(r)


def test_icosphere_level_5_face_count():
    assert len(make_sphere(subdivisions=5).faces) == 20480


def test_sphere_analytic_normal_at_centroids_within_chord_bound():
    r = 1.7
    shape = make_sphere(radius=r, subdivisions=2)
    n_face = unit_face_normals(shape)
    c = centroids(shape)
    # the face plane's foot from the centre is the circumcentre (vertices are on the sphere):
    # the centroid direction is within asin(circumradius / r) of the face normal
    v = shape.vertices[shape.faces]
    a = np.linalg.norm(v[:, 1] - v[:, 2], axis=1)
    b = np.linalg.norm(v[:, 0] - v[:, 2], axis=1)
    e = np.linalg.norm(v[:, 0] - v[:, 1], axis=1)
    circumradius = a * b * e / (2 * np.linalg.norm(face_cross(shape), axis=1))
    bound = np.arcsin(circumradius / r)
    assert np.all(angle(shape.analytic.normal(c), n_face) <= bound + 1e-12)


# ---------------------------------------------------------------------------- uv sphere


def test_uv_sphere():
    r, segments, rings = 0.75, 12, 7
    shape = make_uv_sphere(radius=r, segments=segments, rings=rings)
    assert len(shape.vertices) == 2 + segments * (rings - 1)
    assert len(shape.faces) == 2 * segments * (rings - 1)
    np.testing.assert_allclose(np.linalg.norm(shape.vertices, axis=1), r, rtol=1e-12)
    np.testing.assert_allclose(shape.vertex_normals, shape.vertices / r, atol=1e-15)
    area2 = np.linalg.norm(face_cross(shape), axis=1)
    assert area2.min() > 1e-3 * area2.max()  # no zero-area triangles at the poles
    assert np.all(np.sum(face_cross(shape) * centroids(shape), axis=1) > 0)
    mesh = trimesh.Trimesh(shape.vertices, shape.faces, process=False)
    assert mesh.is_watertight and mesh.volume > 0
    np.testing.assert_allclose(shape.vertices.min(axis=0)[1], -r)
    np.testing.assert_allclose(shape.vertices.max(axis=0)[1], r)


def test_uv_sphere_two_rings():
    shape = make_uv_sphere(segments=3, rings=2)  # a triangular bipyramid
    assert shape.vertices.shape == (5, 3) and shape.faces.shape == (6, 3)
    assert trimesh.Trimesh(shape.vertices, shape.faces, process=False).is_watertight


# ---------------------------------------------------------------------------- plane, box


def test_plane():
    shape = make_plane(size=(2.0, 3.0), segments=4)
    assert shape.vertices.shape == (25, 3) and shape.faces.shape == (32, 3)
    np.testing.assert_array_equal(shape.vertices[:, 1], 0.0)
    np.testing.assert_allclose(shape.vertices.min(axis=0), [-1.0, 0.0, -1.5])
    np.testing.assert_allclose(shape.vertices.max(axis=0), [1.0, 0.0, 1.5])
    n_face = unit_face_normals(shape)
    np.testing.assert_array_equal(n_face, np.tile([0.0, 1.0, 0.0], (32, 1)))
    np.testing.assert_array_equal(shape.analytic.normal(centroids(shape)), n_face)
    np.testing.assert_array_equal(shape.vertex_normals, np.tile([0.0, 1.0, 0.0], (25, 1)))
    assert np.sum(np.linalg.norm(face_cross(shape), axis=1)) / 2 == pytest.approx(6.0)


def test_box():
    size = (1.0, 2.0, 4.0)
    shape = make_box(size=size)
    assert shape.vertices.shape == (24, 3) and shape.faces.shape == (12, 3)
    n_face = unit_face_normals(shape)
    # vertex normals of each face's corners are that face's normal, exactly
    for k in range(3):
        np.testing.assert_array_equal(shape.vertex_normals[shape.faces[:, k]], n_face)
    np.testing.assert_array_equal(shape.analytic.normal(centroids(shape)), n_face)
    assert len(np.unique(n_face, axis=0)) == 6
    mesh = welded(shape)
    assert mesh.is_watertight
    assert mesh.volume == pytest.approx(8.0)
    np.testing.assert_allclose(np.abs(shape.vertices), np.tile(np.array(size) / 2, (24, 1)))


# ---------------------------------------------------------------------------- cylinder, torus


def test_cylinder_closed_outward_volume():
    r, h, n = 0.5, 1.5, 24
    shape = make_cylinder(radius=r, height=h, sections=n)
    assert shape.vertices.shape == (4 * n + 2, 3) and shape.faces.shape == (4 * n, 3)
    mesh = welded(shape)
    assert mesh.is_watertight
    # inscribed regular n-gon prism: exact volume, and its gap to pi r^2 h
    exact = 0.5 * n * r**2 * math.sin(2 * math.pi / n) * h
    assert mesh.volume == pytest.approx(exact, rel=1e-12)
    rel_gap = 1 - math.sin(2 * math.pi / n) / (2 * math.pi / n)  # <= (2 pi/n)^2 / 6
    assert mesh.volume == pytest.approx(math.pi * r**2 * h, rel=1.01 * rel_gap)
    assert mesh.volume < math.pi * r**2 * h


def test_cylinder_normals():
    r, h, n = 0.5, 1.0, 16
    shape = make_cylinder(radius=r, height=h, sections=n)
    vn, v = shape.vertex_normals, shape.vertices
    side = vn[:, 1] == 0.0
    assert side.sum() == 2 * n  # side vertices are separate from cap vertices
    np.testing.assert_allclose(vn[side], v[side] * [1, 0, 1] / r, atol=1e-15)
    np.testing.assert_array_equal(np.abs(vn[~side]), np.tile([0.0, 1.0, 0.0], (2 * n + 2, 1)))
    np.testing.assert_array_equal(np.sign(vn[~side, 1]), np.sign(v[~side, 1]))
    n_face = unit_face_normals(shape)
    analytic = shape.analytic.normal(centroids(shape))
    cap = np.abs(n_face[:, 1]) > 0.5
    np.testing.assert_array_equal(analytic[cap], n_face[cap])
    # side triangle: two corners at angle 0 and one at d (in xz), so its centroid lies at angle
    # atan2(sin d, 2 + cos d) while the face normal lies at d / 2
    d = 2 * math.pi / n
    expected = d / 2 - math.atan2(math.sin(d), 2 + math.cos(d))
    np.testing.assert_allclose(angle(analytic[~cap], n_face[~cap]), expected, rtol=1e-6)


def test_torus_closed_outward_volume():
    R, r, m, n = 1.0, 0.25, 48, 24
    shape = make_torus(major_radius=R, minor_radius=r, major_sections=m, minor_sections=n)
    assert shape.vertices.shape == (m * n, 3) and shape.faces.shape == (2 * m * n, 3)
    mesh = trimesh.Trimesh(shape.vertices, shape.faces, process=False)
    assert mesh.is_watertight and mesh.is_winding_consistent
    # each quad is a planar trapezoid between two rings: wedge volume sin(dphi) * R * A_polygon
    exact = m * math.sin(2 * math.pi / m) * R * 0.5 * n * r**2 * math.sin(2 * math.pi / n)
    assert mesh.volume == pytest.approx(exact, rel=1e-12)
    analytic = 2 * math.pi**2 * R * r**2
    gap = (2 * math.pi / m) ** 2 / 6 + (2 * math.pi / n) ** 2 / 6
    assert 0 < analytic - mesh.volume <= gap * analytic


def test_torus_normals():
    R, r, m, n = 2.0, 0.5, 32, 16
    shape = make_torus(major_radius=R, minor_radius=r, major_sections=m, minor_sections=n)
    np.testing.assert_allclose(shape.vertex_normals, shape.analytic.normal(shape.vertices), atol=1e-14)
    # vertex = centre circle point + r * normal
    ring = shape.vertices * [1, 0, 1]
    ring = R * ring / np.linalg.norm(ring, axis=1, keepdims=True)
    np.testing.assert_allclose(shape.vertices, ring + r * shape.vertex_normals, atol=1e-14)
    # the normal varies by at most dphi + dtheta over a quad
    bound = 2 * math.pi / m + 2 * math.pi / n
    got = angle(shape.analytic.normal(centroids(shape)), unit_face_normals(shape))
    assert np.all(got <= bound)
    assert np.median(got) < bound / 2


# ---------------------------------------------------------------------------- analytic normals


SURFACES = [Sphere(1.5), Plane(), Box((1.0, 2.0, 3.0)), Cylinder(0.5, 1.0), Torus(1.0, 0.25)]


@pytest.mark.parametrize("surface", SURFACES, ids=lambda s: type(s).__name__)
def test_analytic_normals_special_points_are_unit(surface):
    points = np.array(
        [
            [0.0, 0.0, 0.0],
            [0.5, 0.5, 0.0],  # box edge-like tie
            [0.5, 1.0, 1.5],  # box corner
            [0.5, 0.5, 0.0],  # cylinder rim circle
            [0.0, 3.0, 0.0],  # on the y axis
            [1.0, 0.0, 0.0],  # torus core circle
            [1e300, -1e300, 1e300],
            [1e-300, 0.0, -1e-310],
            [-0.0, -0.0, -0.0],
        ]
    )
    normals = surface.normal(points)
    assert normals.shape == points.shape and normals.dtype == np.float64
    assert np.all(np.isfinite(normals))
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-15)


@pytest.mark.parametrize("surface", SURFACES, ids=lambda s: type(s).__name__)
def test_analytic_normals_dtype_and_leading_axes(surface):
    rng = np.random.default_rng(7)
    points = rng.normal(size=(2, 5, 3))
    n64 = surface.normal(points)
    assert n64.shape == (2, 5, 3) and n64.dtype == np.float64
    np.testing.assert_array_equal(n64[1], surface.normal(points[1]))
    n32 = surface.normal(points.astype(np.float32))
    assert n32.dtype == np.float32
    np.testing.assert_allclose(n32, n64, atol=1e-6)


@pytest.mark.parametrize("surface", SURFACES, ids=lambda s: type(s).__name__)
@settings(derandomize=True, deadline=None, max_examples=60)
@given(points=arrays(np.float64, (8, 3), elements=st.floats(-1e6, 1e6, allow_nan=False)))
def test_analytic_normals_finite_unit_property(surface, points):
    normals = surface.normal(points)
    assert np.all(np.isfinite(normals))
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-12)


def test_analytic_fallbacks_and_hand_values():
    zero = np.zeros((1, 3))
    np.testing.assert_array_equal(Sphere(1.0).normal(zero), [[0, 1, 0]])
    np.testing.assert_array_equal(Box((1.0, 1.0, 1.0)).normal(zero), [[1, 0, 0]])
    np.testing.assert_array_equal(Cylinder(0.5, 1.0).normal(zero), [[0, 1, 0]])  # tie -> cap
    np.testing.assert_array_equal(Cylinder(0.1, 10.0).normal(zero), [[1, 0, 0]])  # on the axis
    np.testing.assert_array_equal(Torus(1.0, 0.25).normal(zero), [[-1, 0, 0]])
    np.testing.assert_array_equal(Torus(1.0, 0.25).normal([[0.0, 0.0, 1.0]]), [[0, 1, 0]])

    box = Box((2.0, 4.0, 6.0))
    got = box.normal([[0.9, 0, 0], [0, 1.9, 0], [0, 0, -2.9], [0.5, 1.5, 0], [1.0, 2.0, 0.0]])
    np.testing.assert_array_equal(got, [[1, 0, 0], [0, 1, 0], [0, 0, -1], [0, 1, 0], [1, 0, 0]])

    cyl = Cylinder(0.5, 1.0)
    got = cyl.normal([[0.49, 0.0, 0.0], [0.0, 0.49, 0.1], [0.3, -0.5, 0.4], [0.0, 0.1, -0.6]])
    np.testing.assert_allclose(got, [[1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, -1]])

    torus = Torus(1.0, 0.25)
    got = torus.normal([[1.25, 0, 0], [0, 0.25, 1.0], [-0.75, 0, 0], [0, -0.2, -1.0]])
    np.testing.assert_allclose(got, [[1, 0, 0], [0, 1, 0], [1, 0, 0], [0, -1, 0]])
    s = 1 / math.sqrt(2)
    np.testing.assert_allclose(Sphere(3.0).normal([[3.0, 3.0, 0.0]]), [[s, s, 0]])


# ---------------------------------------------------------------------------- validation


@pytest.mark.parametrize(
    ("builder", "kwargs", "word"),
    [
        (make_sphere, {"radius": -1.0}, "radius"),
        (make_sphere, {"radius": 0.0}, "radius"),
        (make_sphere, {"radius": float("nan")}, "radius"),
        (make_sphere, {"radius": float("inf")}, "radius"),
        (make_sphere, {"radius": "1"}, "radius"),
        (make_sphere, {"radius": True}, "radius"),
        (make_sphere, {"subdivisions": 9}, "subdivisions"),
        (make_sphere, {"subdivisions": -1}, "subdivisions"),
        (make_sphere, {"subdivisions": 2.0}, "subdivisions"),
        (make_uv_sphere, {"segments": 2}, "segments"),
        (make_uv_sphere, {"rings": 1}, "rings"),
        (make_plane, {"size": (1.0,)}, "size"),
        (make_plane, {"size": (1.0, -2.0)}, "size"),
        (make_plane, {"segments": 0}, "segments"),
        (make_box, {"size": (1.0, 1.0)}, "size"),
        (make_box, {"size": "abc"}, "size"),
        (make_cylinder, {"height": 0}, "height"),
        (make_cylinder, {"sections": 2}, "sections"),
        (make_torus, {"minor_radius": 1.0}, "minor_radius"),
        (make_torus, {"major_sections": 2}, "major_sections"),
    ],
)
def test_bad_arguments_raise(builder, kwargs, word):
    with pytest.raises(GeometryError, match=word):
        builder(**kwargs)


def test_builders_table_and_signatures():
    assert set(SHAPE_BUILDERS) == {"sphere", "uv_sphere", "plane", "box", "cylinder", "torus", "teapot", "bunny"}
    for name, builder in SHAPE_BUILDERS.items():
        for parameter in inspect.signature(builder).parameters.values():
            assert parameter.default is not inspect.Parameter.empty, (name, parameter.name)
            assert type(parameter.default) in (float, int, tuple), (name, parameter.name)
            if isinstance(parameter.default, tuple):
                assert all(type(item) is float for item in parameter.default)
    for name in ("sphere", "uv_sphere", "plane", "box", "cylinder", "torus"):
        shape = SHAPE_BUILDERS[name]()
        assert shape.name == name and shape.analytic is not None
        np.testing.assert_allclose(np.linalg.norm(shape.vertex_normals, axis=1), 1.0, atol=1e-14)


# ---------------------------------------------------------------------------- vertex normals


def test_area_weighted_vertex_normals_by_hand():
    # two triangles sharing edge (0, 1): one in z=0 (area 1/2, normal +z), one in x=0 with
    # area 1 (normal +x)
    vertices = np.array([[0, 0, 0], [0, 1, 0], [1, 0, 0], [0, 0, 2.0], [5, 5, 5]], dtype=float)
    faces = np.array([[0, 2, 1], [0, 1, 3]])
    n = area_weighted_vertex_normals(vertices, faces)
    expected = np.array([2.0, 0.0, 1.0]) / math.sqrt(5)  # 2 * (area 1 * x + area 1/2 * z)
    np.testing.assert_allclose(n[0], expected)
    np.testing.assert_allclose(n[1], expected)
    np.testing.assert_allclose(n[2], [0, 0, 1])
    np.testing.assert_allclose(n[3], [1, 0, 0])
    np.testing.assert_array_equal(n[4], [0, 0, 0])  # unreferenced: undefined


def test_area_weighted_vertex_normals_cancelling_pair():
    # a coincident pair of opposite faces plus a larger face on vertex 0
    vertices = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, -3.0]])
    faces = np.array([[0, 1, 2], [0, 2, 1]])
    n = area_weighted_vertex_normals(vertices, faces)
    assert np.all(np.isfinite(n))
    np.testing.assert_allclose(np.abs(n[:3, 2]), 1.0)  # one of the two faces' normals


# ---------------------------------------------------------------------------- bunny


def test_bunny():
    shape = make_bunny()
    assert shape.vertices.shape == (8146, 3) and shape.faces.shape == (16301, 3)
    assert np.array_equal(np.unique(shape.faces), np.arange(8146))  # all referenced
    np.testing.assert_allclose(np.linalg.norm(shape.vertex_normals, axis=1), 1.0, atol=1e-12)
    assert shape.analytic is None
    # same geometry as the raw file: same triangles, just renumbered
    from importlib import resources

    with resources.as_file(resources.files("raylab.data") / "stanford_bunny_res2.ply") as path:
        raw = trimesh.load(str(path), process=False)
    assert len(raw.vertices) == 8171
    np.testing.assert_array_equal(shape.vertices[shape.faces], np.asarray(raw.vertices)[raw.faces])
    mesh = trimesh.Trimesh(shape.vertices, shape.faces, process=False)
    assert mesh.volume > 0  # outward winding (open at the bottom, but nearly closed)
    lo, hi = shape.vertices.min(axis=0), shape.vertices.max(axis=0)
    np.testing.assert_allclose(lo, [-0.095, 0.033, -0.062], atol=1e-3)
    np.testing.assert_allclose(hi, [0.061, 0.187, 0.059], atol=1e-3)


# ---------------------------------------------------------------------------- files


@pytest.mark.parametrize("ext", ["obj", "ply", "stl", "glb", "off"])
def test_round_trip(tmp_path, ext):
    source = make_torus(major_sections=8, minor_sections=6)
    mesh = trimesh.Trimesh(source.vertices, source.faces, vertex_normals=source.vertex_normals, process=False)
    path = tmp_path / f"torus.{ext}"
    mesh.export(path)
    shape = load_mesh_file(path)
    assert shape.name == "torus" and shape.analytic is None
    assert len(shape.faces) == 96
    if ext == "stl":  # STL stores bare triangles: three vertices each
        assert len(shape.vertices) == 3 * 96
        np.testing.assert_allclose(shape.vertices[shape.faces], source.vertices[source.faces], atol=1e-6)
        return
    assert len(shape.vertices) == 48
    np.testing.assert_allclose(shape.vertices, source.vertices, atol=1e-6)
    np.testing.assert_array_equal(shape.faces, source.faces)
    np.testing.assert_allclose(np.linalg.norm(shape.vertex_normals, axis=1), 1.0, atol=1e-12)
    if ext in ("obj", "ply", "glb"):  # normals stored in the file are used
        np.testing.assert_allclose(shape.vertex_normals, source.vertex_normals, atol=1e-6)
    else:  # OFF has none: area-weighted, within the coarse mesh's angular step of the exact
        assert np.all(angle(shape.vertex_normals, source.vertex_normals) < 2 * math.pi / 6)


def test_scene_transforms_applied(tmp_path):
    source = make_box((1.0, 2.0, 3.0))
    mesh = trimesh.Trimesh(source.vertices, source.faces, vertex_normals=source.vertex_normals, process=False)
    scene = trimesh.Scene()
    scene.add_geometry(mesh, node_name="moved", transform=trimesh.transformations.translation_matrix([5, 0, 0]))
    scene.add_geometry(mesh, node_name="mirrored", transform=np.diag([-1.0, 1.0, 1.0, 1.0]))
    path = tmp_path / "scene.glb"
    scene.export(path)
    shape = load_mesh_file(path)
    assert shape.vertices.shape == (48, 3) and shape.faces.shape == (24, 3)
    np.testing.assert_allclose(np.sort(shape.vertices[:, 0].reshape(2, 24).mean(axis=1)), [0.0, 5.0], atol=1e-6)
    # the mirror flips the winding back: both boxes stay outward, and normals match faces
    vol = trimesh.Trimesh(shape.vertices, shape.faces, process=False).volume
    assert vol == pytest.approx(12.0, rel=1e-6)
    n_face = unit_face_normals(shape)
    np.testing.assert_allclose(shape.vertex_normals[shape.faces[:, 0]], n_face, atol=1e-6)


def write(path, text):
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    ("name", "content", "message"),
    [
        ("missing.obj", None, "does not exist"),
        ("garbage.txt", "hello \x01 world", "could not be read"),
        ("garbage.obj", "this is not\nan obj file\n", "no triangle mesh"),
        ("garbage.ply", "nonsense", "could not be read"),
        ("points.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\n", "no faces"),
        ("empty.stl", "solid x\nendsolid x\n", "no triangle mesh"),
        ("nan.obj", "v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n", "NaN or infinite"),
        ("inf.obj", "v 0 0 0\nv 1 0 0\nv 0 inf 0\nf 1 2 3\n", "NaN or infinite"),
        ("range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", "out of range"),
        (
            "range.ply",
            "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
            "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n"
            "0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n",
            "out of range",
        ),
    ],
)
def test_load_errors(tmp_path, name, content, message):
    path = tmp_path / name
    if content is not None:
        write(path, content)
    with pytest.raises(GeometryError, match=message):
        load_mesh_file(path)


def test_load_directory_raises(tmp_path):
    with pytest.raises(GeometryError, match="directory"):
        load_mesh_file(tmp_path)


OBJ = "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nusemtl red\nf 1 3 2\nf 1 2 4\n"


def test_obj_material(tmp_path):
    write(
        tmp_path / "m.mtl",
        "newmtl red\nKa 0.1 0.0 0.0\nKd 0.8 0.1 0.05\nKs 0.5 0.5 0.5\nNs 32.5\nd 0.75\n"
        "Ni 1.5\nKe 0.0 0.1 0.2\nillum 2\n",
    )
    shape, material = load_mesh_file_with_material(write(tmp_path / "t.obj", OBJ))
    assert shape.faces.shape == (2, 3)
    assert material == {
        "newmtl": "red",
        "Ka": (0.1, 0.0, 0.0),
        "Kd": (0.8, 0.1, 0.05),
        "Ks": (0.5, 0.5, 0.5),
        "Ns": 32.5,
        "d": 0.75,
        "Ni": 1.5,
        "Ke": (0.0, 0.1, 0.2),
    }


def test_obj_material_single_value_colour(tmp_path):
    write(tmp_path / "m.mtl", "newmtl red\nKd 0.5\n")
    _, material = load_mesh_file_with_material(write(tmp_path / "t.obj", OBJ))
    assert material == {"newmtl": "red", "Kd": (0.5, 0.5, 0.5)}


def test_obj_material_picks_the_used_one_case_insensitive(tmp_path):
    write(tmp_path / "m.mtl", "# two\nnewmtl blue\nKd 0 0 1\nnewmtl red\nKD 1 0 0\nns 10\nnewmtl x\nKd 0 1 0\n")
    _, material = load_mesh_file_with_material(write(tmp_path / "t.obj", OBJ))
    assert material == {"newmtl": "red", "Kd": (1.0, 0.0, 0.0), "Ns": 10.0}


@pytest.mark.parametrize("line", ["Kd 1 zero 0", "Kd 1 0", "Ns 1 2"])
def test_obj_material_bad_values(tmp_path, line):
    write(tmp_path / "m.mtl", f"newmtl red\n{line}\n")
    with pytest.raises(GeometryError, match="MTL key"):
        load_mesh_file_with_material(write(tmp_path / "t.obj", OBJ))


def test_no_material(tmp_path):
    plain = write(tmp_path / "plain.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
    assert load_mesh_file_with_material(plain)[1] is None
    missing_mtl = write(tmp_path / "t.obj", OBJ)  # m.mtl absent
    assert load_mesh_file_with_material(missing_mtl)[1] is None
    ply = tmp_path / "box.ply"
    trimesh.Trimesh(make_box().vertices, make_box().faces, process=False).export(ply)
    assert load_mesh_file_with_material(ply)[1] is None


def test_signed_distances_vanish_on_the_surfaces_and_are_negative_inside():
    """Points built on each primitive by its parametric form have distance 0; the centre of the
    sphere and cylinder and the core circle of the torus are inside by the radius (hand values)."""
    from raylab.scene.geometry import Cylinder, Sphere, Torus

    rng = np.random.default_rng(4)
    theta, phi = rng.uniform(0, np.pi, 50), rng.uniform(0, 2 * np.pi, 50)
    on_sphere = 1.5 * np.stack([np.sin(theta) * np.cos(phi), np.cos(theta), np.sin(theta) * np.sin(phi)], 1)
    np.testing.assert_allclose(Sphere(1.5).signed_distance(on_sphere), 0.0, atol=1e-12)
    assert Sphere(1.5).signed_distance([0.0, 0.0, 0.0]) == -1.5
    u, v = rng.uniform(0, 2 * np.pi, 50), rng.uniform(0, 2 * np.pi, 50)
    R, r = 1.0, 0.25
    on_torus = np.stack([(R + r * np.cos(v)) * np.cos(u), r * np.sin(v), (R + r * np.cos(v)) * np.sin(u)], 1)
    np.testing.assert_allclose(Torus(R, r).signed_distance(on_torus), 0.0, atol=1e-12)
    assert Torus(R, r).signed_distance([1.0, 0.0, 0.0]) == pytest.approx(-0.25)
    on_side = np.stack([0.5 * np.cos(u), rng.uniform(-0.4, 0.4, 50), 0.5 * np.sin(u)], 1)
    np.testing.assert_allclose(Cylinder(0.5, 1.0).signed_distance(on_side), 0.0, atol=1e-12)
    assert Cylinder(0.5, 1.0).signed_distance([0.0, 0.0, 0.0]) == -0.5
