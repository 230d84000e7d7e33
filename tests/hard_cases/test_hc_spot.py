"""Hard cases of spot lights: exponent 0 and 128, cutoff 0°, 0.001°, 89.999°, 90°, 180°, the cone edge."""

import numpy as np
import pytest

from raylab.config import scene_from_dict
from raylab.scene.camera import camera_rays

SHADING = ("flat", "gouraud", "phong", "exact")
GA, KA, KD = 0.2, 0.2, 0.6
H = 2.0  # the spot hangs H above the plane y = 0, pointing down


def _doc(hc, shading, exponent, cutoff, method="opengl", size=24, cam=None, height=H):
    light = {"position": [0.0, height, 0.0, 1.0], "spot_direction": [0.0, -1.0, 0.0], "spot_exponent": exponent,
             "spot_cutoff_deg": cutoff}
    doc = hc.scene([hc.floor(shading, y=0.0, segments=3)], [light], ambient=(GA,) * 3,
                   cam=cam or hc.camera(position=(0.0, 5.0, 2.0), look_at=(0.0, 0.0, 0.0), size=size, fov=60.0))
    doc["light_model"]["spot"] = method
    return doc


def _plane_hits(doc, result):
    """Analytic ray / plane y = 0 hit points of the pixels that hit the floor."""
    cam = scene_from_dict(doc).camera
    _, dirs = camera_rays(cam)
    on = result.object_id == 0
    o, d = np.asarray(cam.position, dtype=np.float64), dirs[0][on]
    return on, o + (-o[1] / d[:, 1])[:, None] * d


@pytest.mark.parametrize("shading", SHADING)
def test_spot_exponent_0_and_128(hc, shading):
    """Exponent 0 is the 0^0 corner inside the cone; 128 makes the factor fall off over a few degrees."""
    off = hc.check(hc.run(hc.disabled(_doc(hc, shading, 0.0, 30.0))))
    images = {}
    for e in (0.0, 128.0):
        doc = _doc(hc, shading, e, 30.0)
        result = hc.run(doc)
        images[e] = hc.check(result)
        assert np.all(images[e] >= off - 1e-7)
        if shading in ("phong", "exact"):  # the plane's normal is +y in both: per-hit closed form
            on, p = _plane_hits(doc, result)
            cos = H / np.linalg.norm(np.array([0.0, H, 0.0]) - p, axis=-1)  # N·L = v·d
            inside = cos >= np.cos(np.radians(30.0))
            clear = np.abs(np.degrees(np.arccos(cos)) - 30.0) > 0.5  # away from the edge
            expected = GA * KA + np.where(inside, KD * cos ** (e + 1), 0.0)
            np.testing.assert_allclose(images[e][on][clear], np.repeat(expected[clear, None], 3, 1), atol=1e-5)
            assert inside[clear].any() and (~inside[clear]).any()
    assert np.all(images[128.0] <= images[0.0] + 1e-7)


@pytest.mark.parametrize("method", ["opengl", "cone"])
@pytest.mark.parametrize("shading", SHADING)
def test_spot_cutoff_extremes(hc, shading, method):
    """cos(cutoff) is exact only at 0°, 90°, 180°; 0.001° and 89.999° sit next to them in float32."""
    off = hc.check(hc.run(hc.disabled(_doc(hc, shading, 0.0, 0.0, method))))
    images = {c: hc.check(hc.run(_doc(hc, shading, 0.0, c, method))) for c in (0.0, 0.001, 89.999, 90.0, 180.0)}
    for c, image in images.items():
        assert np.all(image >= off - 1e-7), c
    # Cutoff 0 / 0.001°: only points within 3.5e-5 of the axis are lit; no pixel centre, vertex or
    # centroid is there (segments = 3), so at most the single pixel whose ray hits the axis differs.
    for c in (0.0, 0.001):
        assert np.count_nonzero(np.any(images[c] != off, axis=-1)) <= 1, c
    # Every point of the plane is < 90° from the axis (angle = atan(r / H), r < 8): 89.999°, 90° and
    # 180° light all of it with factor 1 (exponent 0).
    np.testing.assert_allclose(images[89.999], images[180.0], atol=1e-7)
    np.testing.assert_allclose(images[90.0], images[180.0], atol=1e-7)
    assert np.any(images[180.0] > off + 0.1)


@pytest.mark.parametrize("shading", SHADING)
def test_hit_on_cone_edge(hc, shading):
    """A pixel ray lands exactly on the cone's boundary (v·d = cos 45°): inside or out, never garbage.

    Camera straight above, looking down: with 33 px over [-1.5, 1.5], pixel (16, 27) sees
    (1, 0, 0) (up to rounding), at 45° from the spot's axis (light at height 1, cutoff 45°).
    """
    e = 2.0
    cam = hc.camera(position=(0.0, 10.0, 0.0), look_at=(0.0, 0.0, 0.0), up=(0.0, 0.0, -1.0), size=33,
                    fov=float(2 * np.degrees(np.arctan(1.5 / 10.0))))
    doc = _doc(hc, shading, e, 45.0, cam=cam, height=1.0)
    result = hc.run(doc)
    image = hc.check(result)
    off = hc.check(hc.run(hc.disabled(doc)))
    assert np.all(image >= off - 1e-7)
    on, p = _plane_hits(doc, result)
    assert on.all()
    r = np.hypot(p[:, 0], p[:, 2]).reshape(33, 33)
    assert abs(r[16, 27] - 1.0) < 1e-6
    if shading in ("phong", "exact"):
        cos = 1.0 / np.sqrt(1.0 + r * r)
        inside_value = GA * KA + KD * cos ** (e + 1)
        edge = np.abs(r - 1.0) < 1e-5
        lit = np.where(r < 1.0, inside_value, GA * KA)
        np.testing.assert_allclose(image[~edge, 0], lit[~edge], atol=1e-5)
        value = image[16, 27, 0]
        assert abs(value - GA * KA) < 1e-6 or abs(value - inside_value[16, 27]) < 1e-5, value
