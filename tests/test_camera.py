"""Pinhole camera rays: centre, corners and sub-pixel strata, derived by hand."""

import math

import numpy as np
import pytest

from raylab.scene.camera import Camera, camera_rays


def test_centre_pixel_looks_at_look_at():
    cam = Camera(position=(1.0, 2.0, 3.0), look_at=(-2.0, 0.5, -1.0), up=(0, 1, 0), width=65, height=33)
    eye, d = camera_rays(cam)
    centre = d[0, 16, 32]
    want = np.subtract(cam.look_at, cam.position)
    np.testing.assert_allclose(centre, want / np.linalg.norm(want), atol=1e-12)
    np.testing.assert_array_equal(eye, cam.position)


@pytest.mark.parametrize("fov", [30.0, 60.0, 90.0])
def test_corner_rays_at_the_angles_of_the_field_of_view(fov):
    w, h = 40, 20
    cam = Camera(position=(0, 0, 0), look_at=(0, 0, -1), up=(0, 1, 0), fov_deg=fov, width=w, height=h)
    _, d = camera_rays(cam)
    t = math.tan(math.radians(fov) / 2)
    # Pixel centre (0, 0) is half a pixel inside the top-left corner of the image plane at z = -1.
    x = -(1 - 1 / w) * t * w / h
    y = (1 - 1 / h) * t
    want = np.array([x, y, -1.0]) / math.sqrt(x * x + y * y + 1)
    np.testing.assert_allclose(d[0, 0, 0], want, atol=1e-12)
    # Row 0 is the top: its rays point up; column 0 is the left: they point to -x.
    assert d[0, 0, 0, 1] > 0 and d[0, -1, 0, 1] < 0 and d[0, 0, 0, 0] < 0 and d[0, 0, -1, 0] > 0
    # The vertical angle between the top and bottom pixel-centre rows spans the fov minus a pixel.
    top, bottom = d[0, 0, w // 2], d[0, -1, w // 2]
    xc = (2 * (w // 2 + 0.5) / w - 1) * t * w / h  # column w//2 is half a pixel right of centre
    want_cos = (xc * xc - y * y + 1) / (xc * xc + y * y + 1)
    assert np.dot(top, bottom) == pytest.approx(want_cos, abs=1e-12)


def test_stratified_samples_stay_in_their_pixel_and_strata():
    cam = Camera(position=(0, 0, 0), look_at=(0, 0, -1), fov_deg=90.0, width=4, height=4, spp=16)
    _, d = camera_rays(cam, seed=3)
    assert d.shape == (16, 4, 4, 3)
    # Back to image-plane coordinates at z = -1: x in [-1, 1] over 4 columns.
    x = d[..., 0] / -d[..., 2]
    y = d[..., 1] / -d[..., 2]
    col = np.floor((x + 1) / 2 * 4)
    row = np.floor((1 - y) / 2 * 4)
    assert np.all(col == np.arange(4)[None, None, :])
    assert np.all(row == np.arange(4)[None, :, None])
    # The 16 samples of a pixel fall one in each of its 4x4 strata.
    sx = np.floor(((x + 1) / 2 * 4 - col) * 4)
    sy = np.floor(((1 - y) / 2 * 4 - row) * 4)
    strata = (sy * 4 + sx).astype(int)
    assert all(sorted(strata[:, i, j]) == list(range(16)) for i in range(4) for j in range(4))
    _, again = camera_rays(cam, seed=3)
    np.testing.assert_array_equal(d, again)  # seeded: deterministic


def test_row_slices_match_the_full_frame_at_one_sample():
    cam = Camera(width=8, height=12)
    _, full = camera_rays(cam)
    _, part = camera_rays(cam, slice(4, 8))
    np.testing.assert_array_equal(full[:, 4:8], part)


@pytest.mark.parametrize("compiled", [True, False])
def test_a_rows_samples_do_not_depend_on_the_rows_generated_with_it(compiled):
    """Jittered samples: any rows, in any order, are those rows of the full frame (a frame's bands
    change with the thread count; its image must not)."""
    cam = Camera(width=8, height=14, spp=4)
    _, full = camera_rays(cam, seed=9, compiled=compiled)
    for rows in (slice(5, 11), slice(12, 14), np.array([13, 0, 1, 2, 3, 8, 9, 10, 11]), np.arange(2, 14, 4)):
        _, part = camera_rays(cam, rows, seed=9, compiled=compiled)
        np.testing.assert_array_equal(part, full[:, rows])
    _, other = camera_rays(cam, seed=10, compiled=compiled)
    assert not np.any(np.all(other == full, axis=-1))  # another seed moves every sample


@pytest.mark.parametrize("spp", [1, 4])
def test_compiled_camera_rays_equal_the_numpy_formula(spp):
    cam = Camera(position=(1.0, 2.0, 3.0), look_at=(0.0, 0.5, -1.0), up=(0.1, 1, 0), fov_deg=52.0,
                 width=37, height=23, spp=spp)
    for rows in (None, slice(4, 9)):
        _, fast = camera_rays(cam, rows, seed=5)
        _, slow = camera_rays(cam, rows, seed=5, compiled=False)
        np.testing.assert_allclose(fast, slow, rtol=0, atol=4e-16)
