"""Hard cases of transparency: TIR chains at the depth limit, camera inside glass, nested glass,
ior 1 and 10, t exactly 0 and 1."""

import copy

import numpy as np
import pytest

SHADING = ("flat", "gouraud", "phong", "exact")
TRANSMISSION = ("blend", "snell", "fresnel")


def _glass_scene(hc, shading, transmission, t=0.5, ior=1.5, max_depth=8, cam=None, inner=None):
    ball = hc.ball(shading, subdivisions=2)
    ball["material"].update(transparency=t, ior=ior)
    objects = [ball, hc.floor(shading, y=-1.2)]
    if inner is not None:
        objects.append(inner)
    return hc.scene(objects, [{"position": [0.5, 2.0, 1.0, 0.0]}], cam=cam or hc.camera(position=(0.0, 0.8, 4.0)),
                    transmission=transmission, max_depth=max_depth)


@pytest.mark.parametrize("transmission", TRANSMISSION)
@pytest.mark.parametrize("shading", SHADING)
def test_tir_chain_depth_limit(hc, shading, transmission):
    """ior 10 traps rays inside the ball by total internal reflection (critical angle 5.7°): paths
    bounce until max_depth, where the background must stand in, finite and bounded."""
    images = {}
    for depth in (0, 1, 3, 8):
        result = hc.run(_glass_scene(hc, shading, transmission, ior=10.0, max_depth=depth))
        images[depth] = hc.check(result)
        rays = result.stats["rays"]
        bounces = rays["transmission"] + rays["refraction"] + rays["reflection"]
        if transmission != "fresnel":  # one continuation per bounce: bounded by depth x hits
            assert bounces <= depth * result.stats["hits"]
        else:  # reflection + refraction at every bounce
            assert bounces <= (2 ** (depth + 1)) * result.stats["hits"]
    # max_depth 0: behind every transparent hit is the background: I = t·I_opaque + (1 − t)·bg.
    opaque = hc.check(hc.run(_glass_scene(hc, shading, transmission, t=1.0, ior=10.0)))
    bg = np.array([0.05, 0.1, 0.15])
    doc = _glass_scene(hc, shading, transmission)
    ball_px = hc.run(doc).object_id == 0
    np.testing.assert_allclose(images[0][ball_px], 0.5 * opaque[ball_px] + 0.5 * bg, atol=1e-6)


@pytest.mark.parametrize("transmission", TRANSMISSION)
@pytest.mark.parametrize("shading", SHADING)
def test_camera_inside_glass(hc, shading, transmission):
    """Every primary ray starts inside the ball and exits through its back faces (d·ng > 0): the
    interface is crossed from the inside first, the opposite of every other case."""
    cam = hc.camera(position=(0.0, 0.0, 0.3), look_at=(0.0, -0.5, -2.0), fov=60.0)
    result = hc.run(_glass_scene(hc, shading, transmission, cam=cam))
    image = hc.check(result)
    assert (result.object_id == 0).all()
    assert np.all(result.depth < 1.31)
    # Half transmitted: nothing is pure background through the glass.
    assert np.all(np.abs(image - np.array([0.05, 0.1, 0.15])).max(axis=-1) > 0)


@pytest.mark.parametrize("transmission", TRANSMISSION)
@pytest.mark.parametrize("shading", SHADING)
def test_nested_glass(hc, shading, transmission):
    """A glass ball inside a glass ball: rays cross four interfaces; with ior 1 everywhere nothing
    bends and Fresnel reflects nothing, so all three modes must equal the straight-through blend."""
    inner = {"name": "inner", "shape": {"type": "sphere", "radius": 0.5, "subdivisions": 2}, "shading": shading,
             "material": {"diffuse": [0.2, 0.7, 0.2], "transparency": 0.6, "ior": 1.33}}
    doc = _glass_scene(hc, shading, transmission, inner=inner)
    result = hc.run(doc)
    hc.check(result)
    assert np.count_nonzero(result.object_id == 0) > 50
    flat_doc = copy.deepcopy(doc)
    flat_doc["objects"][0]["material"]["ior"] = 1.0
    flat_doc["objects"][2]["material"]["ior"] = 1.0
    image = hc.check(hc.run(flat_doc))
    flat_doc["render"]["transmission"] = "blend"
    blend = hc.check(hc.run(flat_doc))
    np.testing.assert_allclose(image, blend, atol=1e-5)


@pytest.mark.parametrize("transmission", TRANSMISSION)
@pytest.mark.parametrize("shading", SHADING)
def test_ior_1_and_10(hc, shading, transmission):
    """ior 1: eta = 1, refract() must return d unchanged and Fresnel R = 0 exactly (snell = fresnel =
    blend); ior 10: R = (9/11)^2 = 0.67 at normal incidence, TIR almost everywhere inside."""
    one = hc.check(hc.run(_glass_scene(hc, shading, transmission, ior=1.0)))
    blend = hc.check(hc.run(_glass_scene(hc, shading, "blend", ior=1.0)))
    np.testing.assert_allclose(one, blend, atol=1e-5)
    ten = hc.check(hc.run(_glass_scene(hc, shading, transmission, ior=10.0)))
    assert not np.array_equal(ten, one) or transmission == "blend"


@pytest.mark.parametrize("transmission", TRANSMISSION)
@pytest.mark.parametrize("shading", SHADING)
def test_transparency_exactly_0_and_1(hc, shading, transmission):
    """t = 1 must be exactly opaque (no transmission ray at all); t = 0 with ior 1 makes the ball
    vanish: its own colour has weight 0 and it casts no shadow (visibility 1 − t = 1)."""
    opaque = hc.run(_glass_scene(hc, shading, transmission, t=1.0))
    rays = opaque.stats["rays"]
    assert rays["transmission"] == rays["refraction"] == rays["reflection"] == 0
    doc = _glass_scene(hc, shading, transmission, t=1.0)
    doc["objects"][0]["material"].pop("transparency")
    np.testing.assert_array_equal(hc.check(opaque), hc.check(hc.run(doc)))
    gone = hc.check(hc.run(_glass_scene(hc, shading, transmission, t=0.0, ior=1.0)))
    doc["objects"] = doc["objects"][1:]
    without = hc.check(hc.run(doc))
    np.testing.assert_allclose(gone, without, atol=1e-5)
