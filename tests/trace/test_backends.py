"""Both backends behind raylab.trace.Tracer give the same hits and occlusion, through the renderer's
own ray kinds (primary, shadow, refraction), on the bunny, the teapot and a 1.3M-triangle sphere."""

import numpy as np
import pytest

from raylab.scene.camera import Camera, camera_rays
from raylab.scene.geometry import make_bunny, make_sphere, make_teapot
from raylab.shading.transparency import refract
from raylab.trace import Tracer, offset_origins, packets_available

pytestmark = pytest.mark.skipif(not packets_available(), reason="Embree 4 packet library not found")


@pytest.fixture(scope="module", params=["bunny", "teapot", "sphere_1.3M"])
def mesh(request):
    if request.param == "bunny":
        shape = make_bunny()
        return shape, Camera(position=(0.0, 0.12, 0.35), look_at=(-0.02, 0.1, 0.0), width=96, height=80)
    if request.param == "teapot":
        shape = make_teapot(subdivisions=8)
        return shape, Camera(position=(0.0, 4.0, 9.0), look_at=(0.0, 1.4, 0.0), width=96, height=80)
    shape = make_sphere(subdivisions=8)
    return shape, Camera(position=(0.0, 0.0, 2.6), look_at=(0.0, 0.0, 0.0), width=96, height=80)


def _pair(shape):
    meshes = [(shape.vertices, shape.faces)]
    return Tracer(meshes, threads=2, backend="embreex"), Tracer(meshes, threads=2, backend="packets")


def _same_hits(a, b):
    assert np.array_equal(a.hit, b.hit)
    same_face = a.prim == b.prim
    # duplicate faces (the bunny has 81 doubled triangles) may tie: same distance, other face
    assert np.all(same_face | (a.t == b.t))
    assert same_face.mean() > 0.999
    np.testing.assert_array_equal(a.t, b.t)
    np.testing.assert_allclose(a.position, b.position, rtol=0, atol=1e-6 * max(1.0, np.abs(a.position).max()))


def test_primary_shadow_and_refraction_rays_agree(mesh):
    shape, camera = mesh
    embreex, packets = _pair(shape)
    eye, d = camera_rays(camera)
    d = d.reshape(-1, 3)
    a = embreex.intersect(eye, d, tile_width=camera.width)
    b = packets.intersect(eye, d, tile_width=camera.width)
    _same_hits(a, b)
    assert a.hit.sum() > 1000
    idx = np.flatnonzero(a.hit)
    # shadow rays toward a point light, from the offset hit points
    light = np.array([3.0, 5.0, 4.0]) * np.abs(shape.vertices).max()
    wi = light - a.position[idx]
    origins = offset_origins(a.position[idx], a.ng[idx], wi, a.error[idx])
    directions = light - origins
    tfar = np.full(idx.size, 1.0 - 1e-6)
    occ_a = embreex.occluded(origins, directions, tfar=tfar)
    occ_b = packets.occluded(origins, directions, tfar=tfar)
    assert np.array_equal(occ_a, occ_b)
    assert 0 < occ_a.sum() < occ_a.size or shape.name == "sphere"
    # refraction rays into the mesh (incoherent batches)
    bent, _ = refract(d[idx], a.ng[idx], 1.5)
    origins = offset_origins(a.position[idx], a.ng[idx], bent, a.error[idx])
    _same_hits(embreex.intersect(origins, bent, kind="refraction"), packets.intersect(origins, bent, kind="refraction"))
