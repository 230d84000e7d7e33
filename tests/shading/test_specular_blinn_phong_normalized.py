"""blinn-phong-normalized: Giesen's exact factor, energy at normal view, selectable in a scene."""

from __future__ import annotations

import numpy as np
import pytest
from specular_checks import assert_lobe_times_factor_and_cosine, assert_normalised, assert_selectable_and_rendered

from raylab.shading import models
from raylab.shading.specular.blinn_phong_normalized import giesen_factor


def test_giesen_factor_by_hand_and_dtype():
    n = np.array([0.0, 2.0, 1e4])
    expected = (n + 2) * (n + 4) / (8 * np.pi * (2.0 ** (-n / 2) + n))
    np.testing.assert_allclose(giesen_factor(n), expected, rtol=1e-15)
    assert giesen_factor(np.float64(0.0)) == pytest.approx(1 / np.pi)
    assert giesen_factor(np.float32([8.0])).dtype == np.float32


def test_the_lobe_integrates_to_one_at_normal_view():
    assert_normalised(models.specular_blinn_phong_normalized)


def test_it_is_blinn_phong_times_the_factor_and_the_cosine():
    assert_lobe_times_factor_and_cosine(models.specular_blinn_phong_normalized, models.specular_blinn_phong,
                                        giesen_factor)


def test_selectable_in_a_scene_and_rendered():
    assert_selectable_and_rendered("blinn-phong-normalized", "blinn-phong")
