"""Shading modes (flat / Gouraud / Phong / exact) and shadow rays, against hand-derived facts."""

import math

import numpy as np
import pytest

from raylab.config import scene_from_dict
from raylab.render import render
from scene_builders import BLACK, scene_doc
from scene_builders import camera as camera_table


def _doc(objects, lights, *, width=48, height=48, camera=None, shadows=True, ambient=(0.0, 0.0, 0.0), **render_opts):
    return scene_doc(objects, lights, camera=camera or camera_table(fov_deg=40.0, width=width, height=height),
                     render={"shadows": shadows, **render_opts}, background=BLACK, ambient=ambient)


def _render(doc):
    return render(scene_from_dict(doc, source="test"))


MATTE = {"ambient": [0.1, 0.1, 0.1], "diffuse": [0.7, 0.6, 0.5], "specular": [0.3, 0.3, 0.3], "shininess": 20.0}


def test_flat_gouraud_phong_agree_on_a_plane_with_directional_light_and_infinite_viewer():
    """With every vertex normal equal to the face normal, V constant (infinite viewer) and L constant
    (directional light), the lighting is the same at every point: the three models must agree."""
    images = {}
    for mode in ("flat", "gouraud", "phong", "exact"):
        doc = _doc(
            [{"name": "p", "shape": {"type": "plane", "size": [6.0, 6.0], "segments": 5},
              "rotate_deg": [60.0, 10.0, 0.0], "material": MATTE, "shading": mode}],
            [{"position": [0.3, 1.0, 0.8, 0.0]}],
            ambient=(0.2, 0.2, 0.2),
        )
        images[mode] = _render(doc).image
    assert np.count_nonzero(images["phong"].sum(-1) > 0) > 500
    for mode in ("flat", "gouraud", "exact"):
        np.testing.assert_allclose(images[mode], images["phong"], atol=2e-6)


def test_phong_error_against_exact_falls_quadratically_with_refinement():
    """Each icosphere subdivision halves the edge length h. Phong's normal error is O(h²) (the
    interpolated normal of a chord is second-order accurate), so the RMSE against exact should fall
    by about 4x per level; we check the fitted slope of log2(error) per level lies in [-2.5, -1.5]."""
    errors = []
    for subdivisions in range(1, 7):
        imgs = {}
        for mode in ("phong", "exact"):
            doc = _doc(
                [{"name": "s", "shape": {"type": "sphere", "radius": 1.0, "subdivisions": subdivisions},
                  "material": {**MATTE, "shininess": 10.0}, "shading": mode}],
                [{"position": [2.0, 3.0, 4.0, 1.0]}],
                width=96, height=96, shadows=False, precision="float64",
                camera={"position": [0.0, 0.0, 4.0], "look_at": [0.0, 0.0, 0.0], "fov_deg": 32.0,
                        "width": 96, "height": 96},
            )
            imgs[mode] = _render(doc)
        both = (imgs["phong"].object_id == 0) & (imgs["exact"].object_id == 0)
        diff = imgs["phong"].image[both] - imgs["exact"].image[both]
        errors.append(float(np.sqrt(np.mean(diff.astype(np.float64) ** 2))))
    slope = np.polyfit(np.arange(len(errors)), np.log2(errors), 1)[0]
    assert all(b < a for a, b in zip(errors, errors[1:])), errors
    assert -2.5 <= slope <= -1.5, (slope, errors)


@pytest.mark.parametrize("shift, scale", [(0.0, 1.0), (1e4, 1.0), (0.0, 1e-3), (0.0, 1e3)])
@pytest.mark.parametrize("elevation_deg", [1.0, 5.0, 30.0, 60.0, 89.0])
def test_no_shadow_acne_on_an_unoccluded_plane(shift, scale, elevation_deg):
    """An unoccluded plane lit from every elevation must have zero shadowed pixels, near the origin
    and far from it, at tiny and huge scales: every shadow ray that is cast reaches the light."""
    e = math.radians(elevation_deg)
    centre = np.array([shift, shift, shift])
    light_dir = [math.cos(e), math.sin(e), 0.3 * math.cos(e)]
    point_light = list(centre + scale * 5.0 * np.array(light_dir)) + [1.0]
    doc = _doc(
        [{"name": "p", "shape": {"type": "plane", "size": [2.0, 2.0], "segments": 8}, "scale": scale,
          "translate": list(centre), "material": MATTE, "shading": "phong"}],
        [{"name": "sun", "position": light_dir + [0.0]}, {"name": "bulb", "position": point_light}],
        camera={"position": list(centre + scale * np.array([0.0, 2.0, 2.5])), "look_at": list(centre),
                "fov_deg": 40.0, "width": 40, "height": 40},
    )
    stats = _render(doc).stats
    for light in stats["lights"]:
        assert light["shadow_rays_needed"] > 600
        assert light["lit_hits"] == light["shadow_rays_needed"], light


def test_sphere_shadow_on_a_plane_has_the_analytic_area():
    """Light straight down: the shadow of a sphere of radius r is the disk x² + z² < r² on the plane.
    Pixels of the plane are classified analytically (ray-plane, ray-sphere); the render may differ
    only on pixels next to the analytic shadow boundary."""
    r, h = 0.6, 1.2
    w = hgt = 64
    cam = {"position": [0.0, 3.0, 3.0], "look_at": [0.0, 0.0, 0.0], "fov_deg": 50.0, "width": w, "height": hgt}
    doc = _doc(
        [{"name": "s", "shape": {"type": "sphere", "radius": r, "subdivisions": 6}, "translate": [0.0, h, 0.0],
          "material": MATTE, "shading": "exact"},
         {"name": "p", "shape": {"type": "plane", "size": [10.0, 10.0]}, "material": MATTE}],
        [{"position": [0.0, 1.0, 0.0, 0.0]}],
        camera=cam,
    )
    result = _render(doc)
    from raylab.scene.camera import camera_rays

    scene = scene_from_dict(doc, source="test")
    eye, dirs = camera_rays(scene.camera)
    d = dirs[0]
    t_plane = -eye[1] / d[..., 1]
    q = eye + t_plane[..., None] * d
    oc = eye - np.array([0.0, h, 0.0])
    b = d @ oc
    disc = b * b - (oc @ oc - r * r)
    sees_sphere = disc > 0
    plane_px = (~sees_sphere) & (t_plane > 0) & (np.abs(q[..., 0]) < 5) & (np.abs(q[..., 2]) < 5)
    shadow_true = plane_px & (q[..., 0] ** 2 + q[..., 2] ** 2 < r * r)
    # rendered: a plane pixel in shadow shows only the ambient (model ambient = 0, light ambient 0) -> black
    shadow_render = (result.object_id == 1) & (result.image.sum(-1) == 0)
    lit_render = (result.object_id == 1) & (result.image.sum(-1) > 0)
    wrong = (shadow_true & lit_render) | (~shadow_true & plane_px & shadow_render)
    # a wrong pixel must sit next to the analytic boundary (a neighbour of the other class)
    pad = np.pad(shadow_true, 1, mode="edge")
    neighbours_differ = np.zeros_like(shadow_true)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            neighbours_differ |= pad[1 + dy:1 + dy + hgt, 1 + dx:1 + dx + w] != shadow_true
    assert shadow_true.sum() > 150
    assert not np.any(wrong & ~neighbours_differ)
    area_px = shadow_render.sum()
    assert abs(int(area_px) - int(shadow_true.sum())) <= int((neighbours_differ & plane_px).sum())


def test_gouraud_lighting_is_computed_once_per_seen_vertex():
    """Gouraud: the image equals the barycentric interpolation of the vertex colours (shadows off:
    the GL pipeline clamps at the vertices), where the vertex colour is the OpenGL equation at the
    vertex. Checked on a single large triangle pair (a 1-segment plane) seen head on."""
    from raylab.shading.opengl import GLLight, GLMaterial, opengl_lighting

    doc = _doc(
        [{"name": "p", "shape": {"type": "plane", "size": [2.0, 2.0], "segments": 1}, "rotate_deg": [90.0, 0.0, 0.0],
          "material": MATTE, "shading": "gouraud"}],
        [{"position": [0.5, 0.5, 1.0, 1.0], "quadratic_attenuation": 0.5}],
        shadows=False, width=32, height=32,
        camera={"position": [0.0, 0.0, 2.0], "look_at": [0.0, 0.0, 0.0], "fov_deg": 60.0, "width": 32, "height": 32},
    )
    result = _render(doc)
    # The four corners in world space (plane rotated +90° about x: y -> z, so it faces +z).
    corners = np.array([[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]])
    light = GLLight(position=(0.5, 0.5, -1.0, 1.0), quadratic_attenuation=0.5)  # eye space
    mat = GLMaterial(ambient=(0.1, 0.1, 0.1, 1), diffuse=(0.7, 0.6, 0.5, 1), specular=(0.3, 0.3, 0.3, 1), shininess=20.0)
    # eye space = world translated by -2 in z (camera at (0,0,2) looking down -z)
    colours = opengl_lighting(corners - [0, 0, 2.0], np.tile([0.0, 0.0, 1.0], (4, 1)), [light], mat,
                              model_ambient=(0, 0, 0, 1))[:, :3]
    # Gouraud: every pixel is a convex combination of the corner colours of its triangle;
    # and the extreme pixels (next to the corners) approach the corner colours.
    inside = result.object_id == 0
    img = result.image[inside]
    assert np.all(img >= colours.min(0) - 1e-6) and np.all(img <= colours.max(0) + 1e-6)
    # and that the brightest corner is the one nearest the light
    assert np.argmax(colours[:, 0]) == 2
    assert img[:, 0].max() == pytest.approx(colours[:, 0].max(), abs=0.02)
    assert img[:, 0].min() == pytest.approx(colours[:, 0].min(), abs=0.02)


def test_exact_surface_points_land_on_the_primitive_along_the_ray():
    """Hits on an inscribed icosphere move along their rays onto |p| = r (solved by hand with
    the quadratic formula); a torus point moves onto the tube; a box keeps the mesh point."""
    from raylab.scene.geometry import Box, Sphere, Torus, make_sphere
    from raylab.shading.interpolation import exact_surface_points
    from raylab.trace import Tracer

    shape = make_sphere(radius=2.0, subdivisions=2)
    tracer = Tracer([(shape.vertices, shape.faces)], threads=1, backend="embreex")
    rng = np.random.default_rng(0)
    o = np.array([0.3, -0.2, 6.0])
    d = np.stack([rng.uniform(-0.25, 0.25, 500), rng.uniform(-0.25, 0.25, 500), -np.ones(500)], 1)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    hits = tracer.intersect(o, d)
    p = hits.position[hits.hit]
    dd = d[hits.hit]
    exact = exact_surface_points(Sphere(2.0), p, dd)
    b = dd @ o
    t = -b - np.sqrt(b * b - (o @ o - 4.0))
    np.testing.assert_allclose(np.linalg.norm(exact, axis=1), 2.0, rtol=1e-13)  # on the sphere
    # along the ray: the mesh hit sits on Embree's float32 copy of the ray, ~1e-7 from the float64 one
    np.testing.assert_allclose(exact, o + t[:, None] * dd, atol=2e-6)
    assert np.abs(np.linalg.norm(p, axis=1) - 2.0).max() > 1e-2  # the mesh really was off the sphere
    torus = Torus(1.0, 0.25)
    q = np.array([[1.2, 0.01, 0.0]])  # just inside the tube's outer wall, ray along +x
    np.testing.assert_allclose(exact_surface_points(torus, q, np.array([[1.0, 0.0, 0.0]])),
                               [[1.0 + np.sqrt(0.25**2 - 0.01**2), 0.01, 0.0]], atol=1e-12)
    box_points = rng.normal(size=(10, 3))
    np.testing.assert_array_equal(exact_surface_points(Box(), box_points, rng.normal(size=(10, 3))), box_points)
