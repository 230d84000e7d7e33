"""phong-normalized: the modified Phong factor (n + 2)/(2π), energy at normal view, in a scene."""

from __future__ import annotations

import numpy as np
from specular_checks import assert_lobe_times_factor_and_cosine, assert_normalised, assert_selectable_and_rendered

from raylab.shading import models
from raylab.shading.specular.phong_normalized import phong_factor


def test_factor_by_hand_and_dtype():
    expected = np.array([2.0, 4.0, 128.0]) / (2 * np.pi)
    np.testing.assert_allclose(phong_factor(np.array([0.0, 2.0, 126.0])), expected, rtol=1e-15)
    assert phong_factor(np.float32([8.0])).dtype == np.float32


def test_the_lobe_integrates_to_one_at_normal_view():
    """At wo = ns, R·wo = cos θ_i: ∫ (n+2)/(2π) cos^(n+1) θ dω = 1."""
    assert_normalised(models.specular_phong_normalized)


def test_it_is_phong_times_the_factor_and_the_cosine():
    assert_lobe_times_factor_and_cosine(models.specular_phong_normalized, models.specular_phong, phong_factor)


def test_selectable_in_a_scene_and_rendered():
    assert_selectable_and_rendered("phong-normalized", "phong")
