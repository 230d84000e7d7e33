"""Nested glass: each interface bends by the ratio of the two indices that meet there."""

import numpy as np
import pytest

from raylab.config import scene_from_dict
from raylab.render import render
from scene_builders import BLACK, box, camera, emissive, glass, scene_doc, sphere


def _doc(objects, mode="snell"):
    backdrop = [
        {"name": "wall", "shape": box([8.0, 8.0, 0.1]), "translate": [0.0, 0.0, -3.0],
         "material": emissive([0.9, 0.5, 0.1]), "shading": "flat"},
        {"name": "stripes", "shape": box([0.3, 8.0, 0.1]), "translate": [0.4, 0.0, -2.9],
         "material": emissive([0.1, 0.2, 0.9]), "shading": "flat"},
    ]
    return scene_doc(objects + backdrop, camera=camera((0.0, 0.0, 5.0), fov_deg=30.0),
                     render={"transmission": mode, "shadows": False, "max_depth": 8}, background=BLACK, ambient=BLACK)


def _glass(name, radius, ior):
    return glass(name, sphere(radius, 4), t=0.0, ior=ior, shading="phong")


@pytest.mark.parametrize("mode", ["snell", "fresnel"])
def test_a_sphere_of_the_same_glass_inside_glass_is_invisible(mode):
    """Inner and outer glass of the same index: the inner interfaces have η = 1 and bend nothing,
    so the image equals the outer sphere alone (it would not, if leaving the inner sphere returned
    the ray to air: η = 1.5 there)."""
    alone_doc = _doc([_glass("outer", 1.0, 1.5)], mode)
    nested_doc = _doc([_glass("outer", 1.0, 1.5), _glass("inner", 0.5, 1.5)], mode)
    # crossing the inner sphere costs two more bounces of the depth budget: give both enough that
    # no path is truncated (Fresnel's internal reflections otherwise differ by what the limit cuts)
    for doc in (alone_doc, nested_doc):
        doc["render"]["max_depth"] = 16
    alone = render(scene_from_dict(alone_doc, source="t"))
    nested = render(scene_from_dict(nested_doc, source="t"))
    assert np.isfinite(nested.image).all()
    assert nested.stats["rays"]["refraction"] > alone.stats["rays"]["refraction"]  # the inner interfaces were crossed
    np.testing.assert_allclose(nested.image, alone.image, atol=2e-6)


def test_an_inner_sphere_of_another_index_does_bend_the_rays():
    alone = render(scene_from_dict(_doc([_glass("outer", 1.0, 1.5)]), source="t"))
    nested = render(scene_from_dict(_doc([_glass("outer", 1.0, 1.5), _glass("inner", 0.5, 1.0)]), source="t"))
    assert np.abs(nested.image - alone.image).max() > 0.1


@pytest.mark.parametrize("mode", ["snell", "fresnel"])
def test_compiled_media_stacks_give_the_numpy_image(mode):
    """Nested glass of three indices: the compiled stack update and the numpy one, same image."""
    images = []
    for kernels in ("compiled", "numpy"):
        doc = _doc([_glass("outer", 1.0, 1.5), _glass("inner", 0.6, 1.2), _glass("core", 0.3, 2.0)], mode)
        doc["render"]["kernels"] = kernels
        images.append(render(scene_from_dict(doc, source="t")).image)
    assert not np.array_equal(images[0], np.zeros_like(images[0]))
    np.testing.assert_allclose(images[0], images[1], rtol=0, atol=1e-6)
