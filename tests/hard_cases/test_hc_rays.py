"""Hard cases of ray geometry: rays tangent to a sphere, rays through shared edges and vertices."""

import numpy as np
import pytest

from raylab.scene.geometry import make_sphere
from raylab.trace import packets_available

SHADING = ("flat", "gouraud", "phong", "exact")
TRANSMISSION = ("blend", "snell", "fresnel")
BACKENDS = ("embreex", "packets") if packets_available() else ("embreex",)


@pytest.mark.parametrize("transmission", TRANSMISSION)
@pytest.mark.parametrize("shading", SHADING)
def test_rays_tangent_to_sphere(hc, shading, transmission):
    """The centre pixel's ray grazes an icosphere vertex, tangent to the analytic sphere: the exact
    normal's ray/sphere discriminant is 0 up to rounding (a negative one would give NaN)."""
    v = make_sphere(1.0, 1).vertices[0].astype(np.float64)
    v /= np.linalg.norm(v)
    w = np.cross(v, [0.3, 1.0, 0.2])
    w /= np.linalg.norm(w)  # w ⊥ v: the ray from v + 3w to v is tangent at v
    cam = hc.camera(position=v + 3.0 * w, look_at=v, up=v, size=33, fov=30.0)
    ball = hc.ball(shading, subdivisions=1)
    ball["material"].update(transparency=0.5, ior=1.5)
    doc = hc.scene([ball, hc.floor(shading, y=-2.0)], [{"position": [1.0, 2.0, 1.0, 0.0]}], cam=cam,
                   transmission=transmission, max_depth=4)
    result = hc.run(doc)
    hc.check(result)
    assert np.count_nonzero(result.object_id == 0) > 10
    # The hit point of the centre ray (if any) is the vertex itself, at distance 3.
    if result.object_id[16, 16] == 0:
        assert abs(result.depth[16, 16] - 3.0) < 1e-5


def _crack_cases():
    ico = make_sphere(1.0, 2)
    v = ico.vertices[0] / np.linalg.norm(ico.vertices[0])
    f = ico.faces[0]
    edge_mid = (ico.vertices[f[0]] + ico.vertices[f[1]]) / 2.0
    return {
        "icosphere_vertex": ({"type": "sphere", "radius": 1.0, "subdivisions": 2}, v * 3.0, v),
        "icosphere_edge": ({"type": "sphere", "radius": 1.0, "subdivisions": 2}, edge_mid * 3.0, edge_mid),
        "box_corner": ({"type": "box", "size": [1.0, 1.0, 1.0]}, np.array([2.0, 2.0, 2.0]), np.array([0.5] * 3)),
        "box_edge": ({"type": "box", "size": [1.0, 1.0, 1.0]}, np.array([2.0, 2.0, 0.0]), np.array([0.5, 0.5, 0.0])),
    }


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("case", ["icosphere_vertex", "icosphere_edge", "box_corner", "box_edge"])
def test_rays_through_shared_edges_and_vertices(hc, case, backend):
    """Watertight traversal: a ray through an edge or vertex shared by several triangles must hit
    one of them. A narrow view centred on the vertex / edge makes every pixel such a ray: no pixel
    may be background. A wide view checks the convex silhouette has no hole (rows and columns of
    hit pixels are contiguous)."""
    shape, eye, target = _crack_cases()[case]
    for fov, size in ((0.5, 33), (40.0, 33)):
        for shading in ("flat", "phong"):
            obj = {"name": "solid", "shape": shape, "shading": shading, "material": "silver"}
            doc = hc.scene([obj], [{"position": [1.0, 1.0, 1.0, 0.0]}],
                           cam=hc.camera(position=eye, look_at=target * 0.0 if fov > 1 else target,
                                         up=(0.3, 1.0, 0.1), size=size, fov=fov), backend=backend)
            result = hc.run(doc)
            hc.check(result)
            hit = result.object_id == 0
            if fov < 1:
                assert hit.all(), f"{np.count_nonzero(~hit)} background pixels on the {case}"
            else:
                assert hit.sum() > 50
                for line in list(hit) + list(hit.T):
                    idx = np.flatnonzero(line)
                    if idx.size:
                        assert idx[-1] - idx[0] + 1 == idx.size, "a crack inside the silhouette"
