"""Hard cases of light placement: grazing light and view, tangent plane, d = 0, light inside."""

import numpy as np
import pytest

SHADING = ("flat", "gouraud", "phong", "exact")

KA, KD, GA = 0.2, 0.6, 0.2  # floor ambient / diffuse reflectance, global ambient


def _floor_scene(hc, shading, light, cam=None, **render):
    return hc.scene([hc.floor(shading, y=0.0, segments=2)], [light],
                    cam=cam or hc.camera(position=(0.0, 3.0, 3.0)), ambient=(GA,) * 3, **render)


@pytest.mark.parametrize("shading", SHADING)
def test_grazing_light(hc, shading):
    """N·L -> 0⁺: the diffuse term is a product of a tiny cosine and must stay tiny and >= 0."""
    cos = 1e-6
    light = {"position": [np.sqrt(1 - cos * cos), cos, 0.0, 0.0], "specular": [1, 1, 1]}
    result = hc.run(_floor_scene(hc, shading, light))
    image = hc.check(result)
    on = result.object_id == 0
    assert on.sum() > 100
    # Plane y = 0, normal +y, directional light: I = ga·ka + kd·cos everywhere on the plane.
    np.testing.assert_allclose(image[on], GA * KA + KD * cos, atol=2e-7)


@pytest.mark.parametrize("shading", SHADING)
def test_grazing_view(hc, shading):
    """The camera 1e-4 above a plane: rays graze the surface, hits are ill-conditioned in t."""
    light = {"position": [0.0, 1.0, 0.0, 0.0]}
    cam = hc.camera(position=(0.0, 1e-4, 3.9), look_at=(0.0, 0.0, -4.0), fov=30.0)
    result = hc.run(_floor_scene(hc, shading, light, cam=cam))
    image = hc.check(result)
    on = result.object_id == 0
    assert on.sum() > 50
    # Light straight above, normal +y: every plane pixel is ga·ka + kd, whatever the view angle.
    np.testing.assert_allclose(image[on], GA * KA + KD, atol=1e-6)


@pytest.mark.parametrize("shading", SHADING)
def test_light_in_tangent_plane(hc, shading):
    """A point light in the plane itself: N·L = 0 exactly, and 0^0 must not light it (shininess 0)."""
    light = {"position": [3.0, 0.0, 0.5, 1.0], "ambient": [0, 0, 0]}
    doc = _floor_scene(hc, shading, light)
    doc["objects"][0]["material"].update(specular=[1.0, 1.0, 1.0], shininess=0.0)
    lit = hc.check(hc.run(doc))
    off = hc.check(hc.run(hc.disabled(doc)))
    np.testing.assert_array_equal(lit, off)


@pytest.mark.parametrize("attenuation", [(1.0, 0.0, 0.0), (0.0, 0.0, 1.0)])
@pytest.mark.parametrize("shading", SHADING)
def test_light_on_surface(hc, shading, attenuation):
    """A point light exactly on the plane, at a mesh vertex (d = 0 for Gouraud): L is undefined there.

    With kc = 0, kq = 1 the attenuation is +inf at d = 0; the light's ambient term must clamp to 1
    and never become NaN through 0·inf in the barycentric interpolation.
    """
    kc, kl, kq = attenuation
    light = {"position": [0.0, 0.0, 0.0, 1.0], "ambient": [0.1, 0.1, 0.1], "constant_attenuation": kc,
             "linear_attenuation": kl, "quadratic_attenuation": kq}
    doc = _floor_scene(hc, shading, light, cam=hc.camera(position=(0.3, 3.0, 3.0), look_at=(0.3, 0, 0)))
    result = hc.run(doc)
    image = hc.check(result)
    off = hc.check(hc.run(hc.disabled(doc)))
    # Only the light's ambient term can add (N·L = 0 on the plane): never darker than without it.
    assert np.all(image >= off - 1e-7)


@pytest.mark.parametrize("shading", SHADING)
def test_light_inside_closed_object(hc, shading):
    """A light inside a closed opaque ball: nothing outside may receive its direct light."""
    light = {"position": [0.0, 0.0, 0.0, 1.0], "ambient": [0, 0, 0]}
    doc = hc.scene([hc.ball(shading, subdivisions=2), hc.floor(shading)], [light],
                   cam=hc.camera(position=(0.0, 2.0, 5.0)))
    lit = hc.check(hc.run(doc))
    off = hc.check(hc.run(hc.disabled(doc)))
    np.testing.assert_array_equal(lit, off)
