"""Hard cases of mesh data: degenerate triangles, zero normals, flipped winding, open and
non-manifold meshes, coincident coplanar triangles."""

import numpy as np
import pytest

MESH_SHADING = ("flat", "gouraud", "phong")
TRANSMISSION = ("blend", "snell", "fresnel")
GA, KA = 0.2, 0.2

QUAD_V = [(-1.0, -1.0, 0.0), (1.0, -1.0, 0.0), (1.0, 1.0, 0.0), (-1.0, 1.0, 0.0)]
QUAD_F = [(0, 1, 2), (0, 2, 3)]  # counter-clockwise seen from +z: normal +z


def _mesh_obj(path, shading, name="quad", **extra):
    obj = {"name": name, "shape": {"type": "mesh", "path": str(path)}, "shading": shading,
           "material": {"ambient": [KA] * 3, "diffuse": [0.6, 0.5, 0.4], "specular": [0.4] * 3, "shininess": 30.0}}
    obj.update(extra)
    return obj


def _quad_scene(hc, objects, **light_model):
    doc = hc.scene(objects, [{"position": [0.3, 0.4, 1.0, 0.0]}, {"position": [-0.5, 0.2, 2.0, 1.0]}],
                   cam=hc.camera(position=(0.2, 0.1, 3.0), fov=45.0), ambient=(GA,) * 3)
    doc["light_model"].update(light_model)
    return doc


@pytest.mark.parametrize("shading", MESH_SHADING)
def test_degenerate_triangles(hc, tmp_path, shading):
    """Zero-area and repeated-vertex triangles have no normal: they must neither be hit nor tilt
    their neighbours' vertex normals (the teapot's poles are made of such triangles)."""
    clean = hc.write_obj(tmp_path / "clean.obj", QUAD_V, QUAD_F)
    vertices = QUAD_V + [(0.0, -1.0, 0.0), (0.5, 0.5, 0.0)]
    faces = QUAD_F + [(0, 4, 1), (1, 1, 2), (2, 2, 2), (0, 5, 2), (5, 5, 3)]  # collinear, repeated
    dirty = hc.write_obj(tmp_path / "dirty.obj", vertices, faces)
    expected = hc.check(hc.run(_quad_scene(hc, [_mesh_obj(clean, shading)])))
    image = hc.check(hc.run(_quad_scene(hc, [_mesh_obj(dirty, shading)])))
    np.testing.assert_allclose(image, expected, atol=1e-6)
    teapot = hc.scene([{"name": "pot", "shape": {"type": "teapot", "subdivisions": 4}, "shading": shading,
                        "material": "gold"}], [{"position": [1.0, 2.0, 3.0, 0.0]}],
                      cam=hc.camera(position=(0.0, 3.0, 0.3), look_at=(0.0, 1.0, 0.0), fov=70.0))
    result = hc.run(teapot)  # looking down on the lid's pole
    hc.check(result)
    assert np.count_nonzero(result.object_id == 0) > 100


@pytest.mark.parametrize("shading", MESH_SHADING)
def test_zero_length_vertex_normals(hc, tmp_path, shading):
    """`vn 0 0 0` cannot be normalised: the loader must fall back to the face normals, never NaN."""
    clean = hc.write_obj(tmp_path / "clean.obj", QUAD_V, QUAD_F)
    zero = hc.write_obj(tmp_path / "zero.obj", QUAD_V, QUAD_F, normals=[(0.0, 0.0, 0.0)] * 4)
    expected = hc.check(hc.run(_quad_scene(hc, [_mesh_obj(clean, shading)])))
    image = hc.check(hc.run(_quad_scene(hc, [_mesh_obj(zero, shading)])))
    np.testing.assert_allclose(image, expected, atol=1e-6)


@pytest.mark.parametrize("shading", MESH_SHADING)
def test_flipped_winding(hc, tmp_path, shading):
    """Clockwise faces put the normal away from the viewer: one-sided lighting leaves only the
    ambient term; two-sided lighting must give back the correctly wound image."""
    good = hc.write_obj(tmp_path / "good.obj", QUAD_V, QUAD_F)
    flipped = hc.write_obj(tmp_path / "flipped.obj", QUAD_V, [f[::-1] for f in QUAD_F])
    result = hc.run(_quad_scene(hc, [_mesh_obj(flipped, shading)]))
    image = hc.check(result)
    on = result.object_id == 0
    assert on.sum() > 100
    np.testing.assert_allclose(image[on], GA * KA, atol=1e-6)  # lights' ambient is 0 (GL default)
    expected = hc.check(hc.run(_quad_scene(hc, [_mesh_obj(good, shading)], two_side=True)))
    image = hc.check(hc.run(_quad_scene(hc, [_mesh_obj(flipped, shading)], two_side=True)))
    np.testing.assert_allclose(image, expected, atol=1e-6)


@pytest.mark.parametrize("transmission", TRANSMISSION)
@pytest.mark.parametrize("shading", MESH_SHADING)
def test_open_and_non_manifold_meshes(hc, tmp_path, shading, transmission):
    """The bunny has holes (rays enter and never leave) and a "book" of three triangles on one edge
    has no inside: transmission must not assume closed volumes, and nothing may be NaN."""
    book = hc.write_obj(tmp_path / "book.obj", [(0, -1, 0), (0, 1, 0), (1, 0, 0), (-1, 0, 0.5), (0, 0, -1)],
                        [(0, 1, 2), (0, 1, 3), (1, 0, 4)])
    objects = [
        {"name": "bunny", "shape": {"type": "bunny"}, "scale": 8.0, "translate": [0.3, -0.9, 0.0],
         "shading": shading, "material": {"diffuse": [0.7, 0.7, 0.6], "transparency": 0.5, "ior": 1.5}},
        _mesh_obj(book, shading, name="book", translate=[-0.6, 0.3, 0.5],
                  material={"diffuse": [0.3, 0.6, 0.3], "transparency": 0.4, "ior": 1.3}),
    ]
    doc = hc.scene(objects, [{"position": [1.0, 1.0, 1.0, 0.0]}], transmission=transmission, max_depth=4)
    for opaque in (False, True):
        if opaque:
            for o in doc["objects"]:
                o["material"]["transparency"] = 1.0
        result = hc.run(doc)
        hc.check(result)
        assert np.count_nonzero(result.object_id == 0) > 20
        assert np.count_nonzero(result.object_id == 1) > 5


@pytest.mark.parametrize("shading", MESH_SHADING)
def test_coincident_coplanar_triangles(hc, tmp_path, shading):
    """Two copies of the same triangles at the same depth: whichever Embree reports, a pixel must be
    one surface's colour exactly (no speckle of a mixture), the same on every run."""
    single = hc.write_obj(tmp_path / "single.obj", QUAD_V, QUAD_F)
    double = hc.write_obj(tmp_path / "double.obj", QUAD_V, QUAD_F + QUAD_F)
    expected = hc.check(hc.run(_quad_scene(hc, [_mesh_obj(single, shading)])))
    image = hc.check(hc.run(_quad_scene(hc, [_mesh_obj(double, shading)])))
    np.testing.assert_allclose(image, expected, atol=1e-6)
    # Two objects on the same plane, different materials.
    red = _mesh_obj(single, shading, name="red", material={"diffuse": [0.8, 0.0, 0.0]})
    blue = _mesh_obj(single, shading, name="blue", material={"diffuse": [0.0, 0.0, 0.8]})
    both = _quad_scene(hc, [red, blue])
    result = hc.run(both)
    image = hc.check(result)
    np.testing.assert_array_equal(image, hc.check(hc.run(both)))
    only_red = hc.check(hc.run(_quad_scene(hc, [red])))
    only_blue = hc.check(hc.run(_quad_scene(hc, [dict(blue, name="blue")])))
    match = np.all(np.abs(image - only_red) < 1e-6, axis=-1) | np.all(np.abs(image - only_blue) < 1e-6, axis=-1)
    assert match.all()
    # Transparent copies (t = 0.5): finite, deterministic.
    glass = _quad_scene(hc, [_mesh_obj(double, shading, material={"transparency": 0.5})])
    np.testing.assert_array_equal(hc.check(hc.run(glass)), hc.check(hc.run(glass)))
