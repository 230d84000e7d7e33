"""Checks every specular model's own test file runs: the energy of a normalised lobe, and the
model selected in a scene (light model and per object) rendering the same with both kernels."""

from __future__ import annotations

import numpy as np
from scipy.integrate import quad

from raylab.config import scene_from_dict
from raylab.render import render

NORMAL = np.array([0.0, 0.0, 1.0])


def hemisphere_integral(f_spec, shininess):
    """``∫ f_spec(ns, wi, wo = ns, shininess) dω_i`` over the hemisphere of ``ns = z`` (the lobe is
    symmetric about ``z`` at normal view, so one integral over θ_i)."""
    def integrand(theta):
        wi = np.array([np.sin(theta), 0.0, np.cos(theta)])
        return float(f_spec(NORMAL, wi, NORMAL, shininess)) * 2 * np.pi * np.sin(theta)

    width = np.arccos(0.5 ** (1 / max(shininess, 1.0)))  # where the lobe falls to half: help quad
    total, _ = quad(integrand, 0.0, np.pi / 2, points=[min(2 * width, 1.5), min(width, 1.5)], limit=400,
                    epsabs=1e-12)
    return total


def assert_normalised(f_spec, shininesses=(0.0, 1.0, 8.0, 64.0, 1000.0)):
    """The lobe ``f_spec`` integrates to 1 over the hemisphere at normal view, for each exponent."""
    for shininess in shininesses:
        assert abs(hemisphere_integral(f_spec, shininess) - 1.0) < 1e-7, shininess


def assert_lobe_times_factor_and_cosine(normalised, plain, factor, shininess=20.0):
    """``normalised = factor(n) · plain · max(ns·wi, 0)`` on random unit vectors (float64), and a
    float32 input stays float32."""
    rng = np.random.default_rng(2)
    ns, wi, wo = (v / np.linalg.norm(v, axis=1, keepdims=True) for v in rng.normal(size=(3, 500, 3)))
    cos_i = np.maximum(np.sum(ns * wi, axis=1), 0)
    expected = factor(np.float64(shininess)) * plain(ns, wi, wo, shininess) * cos_i
    np.testing.assert_allclose(normalised(ns, wi, wo, shininess), expected, rtol=1e-14, atol=0)
    assert normalised(*(v.astype(np.float32) for v in (ns, wi, wo)), 5.0).dtype == np.float32


def render_sphere(name, where="light_model", kernels="compiled"):
    """A lit sphere rendered with the specular model ``name`` chosen in ``light_model`` or in the
    object's ``lighting``; returns the image (linear RGB)."""
    return render(scene_from_dict({
        "camera": {"position": [0.0, 0.0, 3.5], "look_at": [0.0, 0.0, 0.0], "width": 40, "height": 32},
        "render": {"kernels": kernels},
        "light_model": {"specular": name} if where == "light_model" else {},
        "lights": [{"position": [2.0, 2.0, 4.0, 1.0]}],
        "objects": [{"shape": {"type": "sphere", "subdivisions": 3},
                     "lighting": {"specular": name} if where == "object" else {},
                     "material": {"specular": [0.3, 0.3, 0.3], "diffuse": [0.2, 0.2, 0.2], "shininess": 60}}],
    }, source="specular_checks")).image


def assert_selectable_and_rendered(name, plain):
    """``name`` renders the same from the light model and from the object, with the compiled and
    the numpy kernels (float32 rounding), and differently from its un-normalised ``plain``."""
    images = [render_sphere(name, where, kernels) for where in ("light_model", "object")
              for kernels in ("compiled", "numpy")]
    for other in images[1:]:
        np.testing.assert_allclose(other, images[0], rtol=0, atol=1e-6)
    reference = render_sphere(plain)
    assert images[0].max() > reference.max()  # at n = 60 the normalised highlight is the brighter
    return images[0]
