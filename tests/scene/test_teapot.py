"""Tests of the Utah teapot tessellation (raylab.scene.teapot)."""

import json
from importlib import resources

import numpy as np
import pytest
import trimesh

from raylab.scene.geometry import GeometryError, Shape
from raylab.scene.teapot import bernstein3, evaluate_patches, load_teapot_patches, make_teapot


@pytest.fixture(scope="module")
def teapot() -> Shape:
    return make_teapot(subdivisions=8)


def _face_cross(shape):
    v = shape.vertices[shape.faces]
    return np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])


def _ray_crossings(origins, directions, v0, v1, v2):
    """Count ray/triangle crossings at t > 0 (Moller-Trumbore, two-sided); (R,) int."""
    e1, e2 = v1 - v0, v2 - v0
    pvec = np.cross(directions[:, None], e2[None])
    det = np.einsum("rtk,tk->rt", pvec, e1)
    ok = det != 0.0
    inv = 1.0 / np.where(ok, det, 1.0)
    tvec = origins[:, None] - v0[None]
    u = np.einsum("rtk,rtk->rt", tvec, pvec) * inv
    qvec = np.cross(tvec, e1[None])
    v = np.einsum("rk,rtk->rt", directions, qvec) * inv
    t = np.einsum("tk,rtk->rt", e2, qvec) * inv
    return (ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)).sum(axis=1)


# ---------------------------------------------------------------------------- Bezier basics


def test_bernstein_hand_values_and_derivative():
    basis, derivative = bernstein3(np.array([0.0, 0.5, 1.0]))
    np.testing.assert_allclose(basis[0], [1, 0, 0, 0])
    np.testing.assert_allclose(basis[1], np.array([1, 3, 3, 1]) / 8)
    np.testing.assert_allclose(basis[2], [0, 0, 0, 1])
    # B'(0) = (-3, 3, 0, 0), B'(1/2) = (-3/4, -3/4, 3/4, 3/4) by hand
    np.testing.assert_allclose(derivative[0], [-3, 3, 0, 0])
    np.testing.assert_allclose(derivative[1], [-0.75, -0.75, 0.75, 0.75])
    # second method: central differences
    t = np.linspace(0.1, 0.9, 7)
    h = 1e-6
    numeric = (bernstein3(t + h)[0] - bernstein3(t - h)[0]) / (2 * h)
    np.testing.assert_allclose(bernstein3(t)[1], numeric, atol=1e-8)


def test_control_points_are_the_data_with_axes_swapped():
    data = json.loads(resources.files("raylab.data").joinpath("utah_teapot_patches.json").read_text())
    control, groups = load_teapot_patches()
    assert control.shape == (32, 4, 4, 3)
    assert groups["body"] == (4, 5, 6, 7, 8, 9, 10, 11)
    for patch, i, j in [(0, 0, 0), (5, 2, 3), (20, 0, 1), (31, 3, 3)]:
        x, y, z = data["vertices"][data["patches"][patch][4 * i + j]]
        np.testing.assert_array_equal(control[patch, i, j], [x, z, -y])


def test_patch_corners_interpolate_control_points():
    control, _ = load_teapot_patches()
    points, _, _ = evaluate_patches(control, np.array([0.0, 1.0]), np.array([0.0, 1.0]))
    np.testing.assert_allclose(points[:, 0, 0], control[:, 0, 0], atol=1e-15)
    np.testing.assert_allclose(points[:, 1, 1], control[:, 3, 3], atol=1e-15)
    np.testing.assert_allclose(points[:, 0, 1], control[:, 0, 3], atol=1e-15)


# ---------------------------------------------------------------------------- tessellation


def test_bbox_is_the_data_bbox_y_up(teapot):
    # SOURCES.md: data bbox x -3..3.433, y -2..2, z 0..3.15 (z up) -> y = z_data, z = -y_data
    lo, hi = teapot.vertices.min(axis=0), teapot.vertices.max(axis=0)
    np.testing.assert_allclose(lo, [-3.0, 0.0, -2.0], atol=1e-12)
    np.testing.assert_allclose(hi[1:], [3.15, 2.0], atol=1e-12)
    assert 3.433 <= hi[0] <= 3.434


def test_counts_welding_and_degenerate_removal(teapot):
    raw_grid = 32 * 9 * 9
    assert len(teapot.vertices) < raw_grid
    assert len(teapot.vertices) == 2081  # SOURCES.md: trimesh merges the 8x8 mesh to 2081
    # 4096 grid triangles; the 8 pole patches (lid knob, bottom) lose 8 collapsed triangles each
    assert len(teapot.faces) == 32 * 64 * 2 - 8 * 8
    f = teapot.faces
    assert np.all((f[:, 0] != f[:, 1]) & (f[:, 1] != f[:, 2]) & (f[:, 0] != f[:, 2]))
    assert np.linalg.norm(_face_cross(teapot), axis=1).min() > 1e-8
    assert teapot.faces.dtype == np.int32 and teapot.vertices.dtype == np.float64
    assert teapot.analytic is None


def test_area_matches_sources(teapot):
    mesh = trimesh.Trimesh(teapot.vertices, teapot.faces, process=False)
    assert mesh.area == pytest.approx(52.54, abs=0.01)
    # finer tessellations converge upward to the surface area
    fine = make_teapot(subdivisions=16)
    assert 52.54 < trimesh.Trimesh(fine.vertices, fine.faces, process=False).area < 53.0


def test_vertex_normals_unit_and_agree_with_winding(teapot):
    n = teapot.vertex_normals
    assert np.all(np.isfinite(n))
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0, atol=1e-12)
    face_normal = _face_cross(teapot)
    face_normal /= np.linalg.norm(face_normal, axis=1, keepdims=True)
    corner_dot = np.einsum("fk,fck->fc", face_normal, n[teapot.faces])
    assert np.mean(corner_dot > 0.5) > 0.99  # smooth surface: corners near their face normal
    assert np.all(corner_dot.sum(axis=1) > 0)


def test_pole_normals_point_along_the_axis(teapot):
    apex = np.argmin(np.linalg.norm(teapot.vertices - [0.0, 3.15, 0.0], axis=1))
    base = np.argmin(np.linalg.norm(teapot.vertices - [0.0, 0.0, 0.0], axis=1))
    np.testing.assert_allclose(teapot.vertices[apex], [0, 3.15, 0], atol=1e-12)
    np.testing.assert_allclose(teapot.vertices[base], [0, 0, 0], atol=1e-12)
    np.testing.assert_allclose(teapot.vertex_normals[apex], [0, 1, 0], atol=1e-6)
    np.testing.assert_allclose(teapot.vertex_normals[base], [0, -1, 0], atol=1e-6)


def test_winding_outward_on_body(teapot):
    v = teapot.vertices[teapot.faces]
    centroid = v.mean(axis=1)
    rho = np.hypot(centroid[:, 0], centroid[:, 2])
    # body: away from the plane z = 0 where the handle and the spout are
    body = (rho > 1.0) & (rho < 2.05) & (np.abs(centroid[:, 2]) > 0.7) & (centroid[:, 1] < 2.3)
    assert body.sum() > 500
    radial = centroid.copy()
    radial[:, 1] = 0.0
    dot = np.sum(_face_cross(teapot)[body] * radial[body], axis=1)
    assert np.all(dot > 0)


def test_winding_consistent_and_encloses_positive_volume(teapot):
    mesh = trimesh.Trimesh(teapot.vertices, teapot.faces, process=False)
    assert mesh.is_winding_consistent
    assert not mesh.is_watertight  # open by design (rim/lid gap, spout tip)
    assert mesh.volume > 20.0  # nearly closed: signed volume ~ the pot's, positive when outward


def test_winding_outward_by_ray_parity(teapot):
    # Independent check of the data fact "dP/du x dP/dv points inward": a ray leaving a face on
    # the side of its geometric normal crosses the teapot an even number of times when outward.
    rng = np.random.default_rng(12345)
    faces = rng.choice(len(teapot.faces), size=48, replace=False)
    v = teapot.vertices[teapot.faces]
    normal = _face_cross(teapot)
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    origins = v[faces].mean(axis=1) + 1e-4 * normal[faces]
    directions = rng.normal(size=(48, 8, 3))
    directions /= np.linalg.norm(directions, axis=-1, keepdims=True)
    flip = np.einsum("rdk,rk->rd", directions, normal[faces]) < 0
    directions[flip] *= -1
    crossings = _ray_crossings(
        np.repeat(origins, 8, axis=0), directions.reshape(-1, 3), v[:, 0], v[:, 1], v[:, 2]
    )
    even = (crossings % 2 == 0).reshape(48, 8).mean(axis=1)
    assert np.mean(even >= 0.5) > 0.9


@pytest.mark.parametrize("bad", [0, 65, 2.5, True, "8"])
def test_bad_subdivisions(bad):
    with pytest.raises(GeometryError, match="subdivisions"):
        make_teapot(subdivisions=bad)


def test_coarse_teapot_is_valid():
    shape = make_teapot(subdivisions=2)
    assert np.all(np.isfinite(shape.vertex_normals))
    np.testing.assert_allclose(np.linalg.norm(shape.vertex_normals, axis=1), 1.0, atol=1e-12)
    assert np.linalg.norm(_face_cross(shape), axis=1).min() > 0
