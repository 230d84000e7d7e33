"""Tests of raylab.metrics against hand-worked values and published CIEDE2000 data."""

import math

import colour
import numpy as np
import pytest

from raylab import metrics


def _image(seed=0, shape=(24, 32, 3), dtype=np.float64):
    return np.random.default_rng(seed).uniform(0.1, 0.8, shape).astype(dtype)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_identical_images_score_zero_and_psnr_inf(dtype):
    img = _image(dtype=dtype)
    out = metrics.compute_metrics(img, img.copy(), list(metrics.METRICS), data_range=1.0)
    assert out["rmse"] == 0.0
    assert out["max_abs"] == 0.0
    assert out["psnr"] == math.inf
    assert out["ciede2000_mean"] == 0.0
    assert out["ciede2000_p95"] == 0.0
    assert out["flip"] == 0.0
    assert list(out) == list(metrics.METRICS)


@pytest.mark.parametrize("c", [0.01, 0.1, 0.25])
def test_uniform_offset_by_hand(c):
    ref = _image(1)
    img = ref + c
    assert metrics.rmse(img, ref) == pytest.approx(c, rel=1e-12)
    assert metrics.max_abs_error(img, ref) == pytest.approx(c, rel=1e-12)
    # PSNR = 20 log10(R / c), by hand: c = 0.1, R = 1 -> 20 dB; R = 2 -> 20 log10(20) dB.
    assert metrics.psnr(img, ref, data_range=1.0) == pytest.approx(20 * math.log10(1.0 / c), rel=1e-9)
    assert metrics.psnr(img, ref, data_range=2.0) == pytest.approx(20 * math.log10(2.0 / c), rel=1e-9)


def test_rmse_and_max_on_a_sparse_difference():
    # One channel of one pixel off by 0.3 in a 4x5 image: MSE = 0.09 / 60.
    ref = np.zeros((4, 5, 3))
    img = ref.copy()
    img[2, 3, 1] = -0.3
    assert metrics.rmse(img, ref) == pytest.approx(math.sqrt(0.09 / 60))
    assert metrics.max_abs_error(img, ref) == pytest.approx(0.3)
    assert metrics.error_maps(img, ref)["abs"][2, 3] == pytest.approx(0.3)
    assert metrics.error_maps(img, ref)["abs"].sum() == pytest.approx(0.3)


def test_psnr_requires_explicit_data_range():
    img = _image()
    with pytest.raises(TypeError):
        metrics.psnr(img, img)  # noqa: data_range is keyword-only and required
    with pytest.raises(ValueError):
        metrics.psnr(img, img, data_range=0.0)


# Sharma, Wu & Dalal (2005), Table 1: (L1, a1, b1), (L2, a2, b2), ΔE00.
SHARMA_PAIRS = [
    ((50.0, 2.6772, -79.7751), (50.0, 0.0, -82.7485), 2.0425),
    ((50.0, 3.1571, -77.2803), (50.0, 0.0, -82.7485), 2.8615),
    ((50.0, -1.3802, -84.2814), (50.0, 0.0, -82.7485), 1.0000),
    ((50.0, 0.0, 0.0), (50.0, -1.0, 2.0), 2.3669),
    ((50.0, 2.5, 0.0), (73.0, 25.0, -18.0), 27.1492),
    ((50.0, 2.5, 0.0), (61.0, -5.0, 29.0), 22.8977),
]


def test_ciede2000_lab_matches_published_pairs():
    lab1 = np.array([p[0] for p in SHARMA_PAIRS])
    lab2 = np.array([p[1] for p in SHARMA_PAIRS])
    expected = np.array([p[2] for p in SHARMA_PAIRS])
    np.testing.assert_allclose(metrics.ciede2000_lab(lab1, lab2), expected, atol=5e-5)
    # Symmetric in its arguments.
    np.testing.assert_allclose(metrics.ciede2000_lab(lab2, lab1), expected, atol=5e-5)


def _lab_by_hand(linear_rgb):
    """Linear sRGB -> XYZ (IEC 61966-2-1 matrix) -> CIELAB (CIE 15), written out independently."""
    m = np.array([[0.4124, 0.3576, 0.1805], [0.2126, 0.7152, 0.0722], [0.0193, 0.1192, 0.9505]])
    xyz = np.clip(linear_rgb, 0, 1) @ m.T
    white = m.sum(axis=1)  # XYZ of RGB = (1, 1, 1), the D65 white of sRGB
    t = xyz / white
    d = 6 / 29
    f = np.where(t > d**3, np.cbrt(t), t / (3 * d * d) + 4 / 29)
    return np.stack([116 * f[..., 1] - 16, 500 * (f[..., 0] - f[..., 1]), 200 * (f[..., 1] - f[..., 2])], -1)


def test_linear_srgb_to_lab_agrees_with_hand_conversion():
    rgb = _image(2, (50, 3))
    np.testing.assert_allclose(metrics.linear_srgb_to_lab(rgb), _lab_by_hand(rgb), atol=0.05)
    # White maps to L* = 100, a* = b* ~ 0; black to 0.
    np.testing.assert_allclose(metrics.linear_srgb_to_lab(np.ones(3)), [100, 0, 0], atol=0.02)
    np.testing.assert_allclose(metrics.linear_srgb_to_lab(np.zeros(3)), [0, 0, 0], atol=1e-9)


def test_ciede2000_image_equals_colour_on_converted_images():
    ref = _image(3)
    img = np.clip(ref + np.random.default_rng(4).normal(0, 0.05, ref.shape), 0, 1)
    mean, p95, emap = metrics.ciede2000(img, ref)
    expected = colour.delta_E(_lab_by_hand(img), _lab_by_hand(ref), method="CIE 2000")
    assert emap.shape == ref.shape[:2]
    np.testing.assert_allclose(emap, expected, atol=0.02)
    assert mean == pytest.approx(expected.mean(), abs=0.01)
    assert p95 == pytest.approx(np.percentile(expected, 95), abs=0.02)
    assert p95 >= mean > 0


def test_ciede2000_clips_to_displayable_range():
    ref = np.ones((4, 4, 3))
    assert metrics.ciede2000(ref * 3.0, ref)[0] == 0.0
    assert metrics.ciede2000(-ref, np.zeros_like(ref))[0] == 0.0


def test_flip_zero_for_identical_and_grows_with_perturbation():
    ref = _image(5, (32, 32, 3))
    noise = np.random.default_rng(6).normal(0, 1, ref.shape)
    m0, map0 = metrics.flip(ref, ref)
    m1, map1 = metrics.flip(np.clip(ref + 0.02 * noise, 0, 1), ref)
    m2, map2 = metrics.flip(np.clip(ref + 0.2 * noise, 0, 1), ref)
    assert m0 == 0.0 and np.all(map0 == 0)
    assert 0 < m1 < m2 <= 1
    assert map1.shape == (32, 32)
    assert m2 == pytest.approx(map2.mean(), rel=1e-5)
    # Over-exposed linear values are displayed as 1: no error against white.
    white = np.ones((16, 16, 3))
    assert metrics.flip(white * 1.5, white)[0] == 0.0


def test_error_maps_shapes_and_dtypes():
    ref32 = _image(7, dtype=np.float32)
    img32 = (ref32 + 0.1).astype(np.float32)
    maps = metrics.error_maps(img32, ref32)
    assert set(maps) == {"abs", "ciede2000", "flip"}
    for m in maps.values():
        assert m.shape == ref32.shape[:2]
        assert m.dtype == np.float32
    np.testing.assert_allclose(maps["abs"], 0.1, rtol=1e-5)
    assert metrics.error_maps(img32.astype(np.float64), ref32.astype(np.float64))["flip"].dtype == np.float64


def test_invalid_inputs_are_rejected():
    a = _image()
    with pytest.raises(ValueError, match="shape"):
        metrics.rmse(a, a[:-1])
    with pytest.raises(ValueError, match="RGB"):
        metrics.rmse(a[..., :2], a[..., :2])
    bad = a.copy()
    bad[0, 0, 0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        metrics.rmse(bad, a)
    with pytest.raises(KeyError, match="ssim"):
        metrics.compute_metrics(a, a, ["rmse", "ssim"])


# ----------------------------------------------------------------------------- masks


def _masked_pair(c=0.2, outside=0.5):
    """ref random; img = ref + c inside a rectangle, ref + (-1)^k outside (large, ignored)."""
    ref = _image(8, (20, 30, 3))
    mask = np.zeros((20, 30), bool)
    mask[4:11, 7:19] = True  # 7 x 12 = 84 pixels
    img = ref.copy()
    img[mask] += c
    img[~mask] -= outside
    return img, ref, mask


def test_masked_offset_by_hand():
    c = 0.2
    img, ref, mask = _masked_pair(c)
    assert metrics.rmse(img, ref, mask=mask) == pytest.approx(c, rel=1e-12)
    assert metrics.max_abs_error(img, ref, mask=mask) == pytest.approx(c, rel=1e-12)
    assert metrics.psnr(img, ref, data_range=1.0, mask=mask) == pytest.approx(20 * math.log10(1.0 / c), rel=1e-9)
    # whole frame: 84 pixels at c, 516 at 0.5 -> sqrt((84 c^2 + 516 * 0.25) / 600)
    assert metrics.rmse(img, ref) == pytest.approx(math.sqrt((84 * c * c + 516 * 0.25) / 600), rel=1e-12)
    assert metrics.max_abs_error(img, ref) == pytest.approx(0.5, rel=1e-12)
    out = metrics.compute_metrics(img, ref, ["rmse", "max_abs", "psnr"], data_range=1.0, mask=mask)
    assert out["rmse"] == pytest.approx(c, rel=1e-12) and out["max_abs"] == pytest.approx(c, rel=1e-12)


def test_differences_outside_the_mask_are_ignored():
    img, ref, mask = _masked_pair(c=0.0)  # equal inside, very different outside
    pixel_metrics = [m for m in metrics.METRICS if m != "flip"]  # FLIP filters across the mask's edge
    for name, value in metrics.compute_metrics(img, ref, pixel_metrics, mask=mask).items():
        assert value == (math.inf if name == "psnr" else 0.0), name
    # and the unmasked scores do see the outside difference
    assert metrics.compute_metrics(img, ref, ["ciede2000_mean"])["ciede2000_mean"] > 1.0


def test_masked_ciede2000_and_flip_reduce_the_full_maps():
    img, ref, mask = _masked_pair(c=0.1, outside=0.3)
    img = np.clip(img, 0, 1)
    mean, p95, emap = metrics.ciede2000(img, ref, mask=mask)
    full_mean, _, full_map = metrics.ciede2000(img, ref)
    np.testing.assert_array_equal(emap, full_map)  # the map is not masked
    assert mean == pytest.approx(float(np.mean(full_map[mask])), rel=1e-12)
    assert p95 == pytest.approx(float(np.percentile(full_map[mask], 95)), rel=1e-12)
    assert mean != pytest.approx(full_mean, rel=1e-3)
    fmean, fmap = metrics.flip(img, ref, mask=mask)
    _, full_fmap = metrics.flip(img, ref)
    np.testing.assert_array_equal(fmap, full_fmap)  # FLIP computed on the full images
    assert fmean == pytest.approx(float(np.mean(full_fmap[mask], dtype=np.float64)), rel=1e-6)
    # a full mask gives the unmasked score
    everything = np.ones(mask.shape, bool)
    assert metrics.flip(img, ref, mask=everything)[0] == pytest.approx(metrics.flip(img, ref)[0], rel=1e-5)
    assert metrics.rmse(img, ref, mask=everything) == metrics.rmse(img, ref)


def test_bad_masks_are_rejected():
    img, ref, mask = _masked_pair()
    with pytest.raises(ValueError, match="boolean"):
        metrics.rmse(img, ref, mask=mask.astype(np.int32))
    with pytest.raises(ValueError, match="shape"):
        metrics.rmse(img, ref, mask=mask[:-1])
    with pytest.raises(ValueError, match="no pixel"):
        metrics.flip(img, ref, mask=np.zeros_like(mask))
    with pytest.raises(ValueError, match="no pixel"):
        metrics.compute_metrics(img, ref, ["ciede2000_p95"], mask=np.zeros_like(mask))
