"""Tests of raylab.analysis: scanline profiles, goniometric diagrams, Phong→Blinn fits.

Expected values are worked by hand, by quadrature of closed forms, or by a second,
independent implementation (angles instead of vectors, grid search instead of Brent).
"""

import warnings

import numpy as np
import pytest
from scipy.integrate import quad

from raylab.analysis import (
    LUMINANCE_REC709,
    BlinnFit,
    fit_blinn_exponent,
    goniometric_intensity,
    scanline_profile,
    slope_discontinuities,
    spot_polar_diagram,
)

# ---------------------------------------------------------------- scanline profiles


def test_luminance_weights_by_hand():
    image = np.zeros((4, 3, 3))
    image[2] = np.eye(3)  # red, green, blue pixels on the default row H // 2 = 2
    x, y, _ = scanline_profile(image)
    np.testing.assert_array_equal(x, [0, 1, 2])
    np.testing.assert_allclose(y, [0.2126, 0.7152, 0.0722], rtol=0, atol=1e-15)
    assert sum(LUMINANCE_REC709) == pytest.approx(1.0)


def test_derivative_central_differences_by_hand():
    width = 7
    image = np.zeros((3, width, 3))
    image[0, :, 1] = np.arange(width) ** 2.0
    _, y, dy = scanline_profile(image, row=-3, channel="g")
    np.testing.assert_array_equal(y, np.arange(width) ** 2.0)
    # inside: ((x+1)^2 - (x-1)^2) / 2 = 2x ; ends one-sided: 1 - 0 and 36 - 25
    expected = 2.0 * np.arange(width)
    expected[0], expected[-1] = 1.0, 11.0
    np.testing.assert_array_equal(dy, expected)


def test_profile_float32_and_errors():
    image = np.ones((2, 5, 3), dtype=np.float32)
    x, y, dy = scanline_profile(image, 1, channel="b")
    assert x.dtype == y.dtype == dy.dtype == np.float32
    assert scanline_profile(np.ones((2, 5, 3), dtype=np.int64))[1].dtype == np.float64
    with pytest.raises(ValueError, match="shape"):
        scanline_profile(np.ones((5, 3)))
    with pytest.raises(ValueError, match="out of range"):
        scanline_profile(image, row=2)
    with pytest.raises(ValueError, match="channel"):
        scanline_profile(image, channel="alpha")
    with pytest.raises(ValueError, match="2 columns"):
        scanline_profile(np.ones((2, 1, 3)))


def test_slope_discontinuities_on_a_gouraud_like_profile():
    # piecewise linear with kinks exactly on samples 10 and 25
    x = np.arange(40.0)
    y = np.interp(x, [0, 10, 25, 39], [0.2, 0.8, 0.9, 0.3])
    np.testing.assert_array_equal(slope_discontinuities(y, 1e-9), [10, 25])
    # a kink between samples flags its two neighbours
    y = np.interp(x, [0, 10.5, 39], [0.0, 1.0, 0.0])
    np.testing.assert_array_equal(slope_discontinuities(y, 1e-9), [10, 11])
    with pytest.raises(ValueError, match="threshold"):
        slope_discontinuities(y, 0.0)


# ---------------------------------------------------------------- goniometric diagrams


def test_goniometric_by_hand():
    gamma = np.radians([0.0, 60.0, -60.0, 89.0, 90.0, 120.0])
    np.testing.assert_allclose(
        goniometric_intensity(gamma, 1.0), [1, 0.5, 0.5, np.cos(np.radians(89)), 0, 0],
        atol=1e-16,
    )
    np.testing.assert_allclose(goniometric_intensity(gamma[:3], 4.0), [1, 1 / 16, 1 / 16])
    # the cone: γ < δ strictly
    out = goniometric_intensity(np.radians([19.0, 20.0, 21.0]), 2.0, cutoff_deg=20.0)
    assert out[0] > 0 and out[1] == 0 and out[2] == 0
    # c = 0 is uniform inside the cone, even past 90° for a wide cone
    np.testing.assert_array_equal(
        goniometric_intensity(np.radians([0.0, 100.0, 170.0]), 0.0, cutoff_deg=150.0),
        [1, 1, 0],
    )


@pytest.mark.parametrize("c", [0.0, 1.0, 4.0, 32.0])
@pytest.mark.parametrize("cutoff_deg", [30.0, 90.0])
def test_spot_power_closed_form(c, cutoff_deg):
    """∫ I dΩ = 2π ∫ I(γ) sin γ dγ = 2π (1 − cos^{c+1} δ)/(c + 1)."""
    delta = np.radians(cutoff_deg)
    numeric, _ = quad(
        lambda g: 2 * np.pi * float(goniometric_intensity(g, c, cutoff_deg)) * np.sin(g),
        0, np.pi, points=[delta], limit=200,
    )
    expected = 2 * np.pi * (1 - np.cos(delta) ** (c + 1)) / (c + 1)
    assert numeric == pytest.approx(expected, rel=1e-7)


def test_polar_diagram_shape_dtype_nan():
    gamma = np.linspace(-np.pi, np.pi, 721)
    rows = spot_polar_diagram([1.0, 4.0, 32.0], gamma)
    assert rows.shape == (3, 721)
    np.testing.assert_array_equal(rows[:, 360], 1.0)  # γ = 0
    np.testing.assert_allclose(rows, rows[:, ::-1])  # symmetric about the axis
    assert np.all(np.diff(rows[:, 360:], axis=0) <= 0)  # higher c, narrower lobe
    assert goniometric_intensity(np.float32([0.1]), 2.0).dtype == np.float32
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        out = goniometric_intensity(np.array([np.nan, np.inf, -np.inf, 0.0]), 3.0)
    np.testing.assert_array_equal(np.isnan(out), [True, False, False, False])
    np.testing.assert_array_equal(out[1:], [0, 0, 1])
    with pytest.raises(ValueError, match="cutoff"):
        goniometric_intensity(0.0, 1.0, cutoff_deg=181.0)
    with pytest.raises(ValueError, match="exponent"):
        goniometric_intensity(0.0, -1.0)


# ---------------------------------------------------------------- Phong → Blinn-Phong fit


def plane_loss_by_angles(n, n_prime, view_deg, count):
    """The documented plane loss, recomputed from angles: with the light at signed angle α
    and the viewer at θ_v, R·V = cos(α + θ_v) and N·H = cos((α + θ_v)/2)."""
    alpha = -np.pi / 2 + (np.arange(count) + 0.5) * np.pi / count
    delta = alpha + np.radians(view_deg)
    phong = np.maximum(np.cos(delta), 0) ** n
    blinn = np.cos(delta / 2) ** n_prime
    return np.mean((phong - blinn) ** 2)


@pytest.mark.parametrize("n", [100.0, 1000.0])
def test_fit_is_four_n_at_normal_view(n):
    """n' ln cos(δ/2) ≈ −n' δ²/8 against n ln cos δ ≈ −n δ²/2: n' = 4n to first order; the
    quartic terms (δ⁴/12 against δ⁴/192·4) shift it by O(1/n) over a lobe δ² ~ 1/n."""
    fit = fit_blinn_exponent(n, 0.0)
    assert isinstance(fit, BlinnFit) and fit.domain == "plane"
    assert abs(fit.exponent / (4 * n) - 1) < 2 / n
    assert fit.residual_rms < 0.01 * fit.residual_rms_unfitted
    hemi = fit_blinn_exponent(n, 0.0, domain="hemisphere")
    assert abs(hemi.exponent / (4 * n) - 1) < 2 / n  # rotational symmetry at V = N


def test_fit_approaches_four_n_as_the_lobe_narrows():
    ratios = [fit_blinn_exponent(n, 30.0).exponent / n for n in (8.0, 32.0, 128.0, 512.0)]
    assert np.all(np.diff(ratios) < 0) and ratios[-1] > 4


@pytest.mark.parametrize("n, view_deg", [(8.0, 0.0), (32.0, 60.0), (5.0, 80.0)])
def test_plane_fit_matches_grid_search_of_independent_loss(n, view_deg):
    count = 1000
    fit = fit_blinn_exponent(n, view_deg, n_samples=count)
    grid = np.exp(np.linspace(np.log(n), np.log(8 * n), 4001))
    losses = np.array([plane_loss_by_angles(n, g, view_deg, count) for g in grid])
    best = grid[np.argmin(losses)]
    step = grid[1] / grid[0]
    assert best / step <= fit.exponent <= best * step
    assert fit.residual_rms == pytest.approx(np.sqrt(losses.min()), rel=1e-3)
    assert fit.residual_rms_unfitted == pytest.approx(
        np.sqrt(plane_loss_by_angles(n, n, view_deg, count)), rel=1e-12
    )


def test_hemisphere_fit_at_grazing_view_is_the_global_minimum():
    """At grazing view the Blinn lobe stretches out of the plane: the fitted ratio drops
    well below 4, and the bounded search must still find the grid-search minimum."""
    n, view_deg, m = 32.0, 70.0, 64
    fit = fit_blinn_exponent(n, view_deg, domain="hemisphere", n_samples=m)
    theta = (np.arange(m) + 0.5) * np.pi / 2 / m
    phi = (np.arange(2 * m) + 0.5) * np.pi / m
    theta, phi = np.meshgrid(theta, phi, indexing="ij")
    wi = np.stack([np.sin(theta) * np.cos(phi), np.sin(theta) * np.sin(phi), np.cos(theta)])
    tv = np.radians(view_deg)
    wo = np.array([np.sin(tv), 0.0, np.cos(tv)])[:, None, None]
    mirror = wi * np.array([-1.0, -1.0, 1.0])[:, None, None]  # R = 2(N·wi)N − wi
    phong = np.maximum(np.sum(mirror * wo, 0), 0) ** n
    h = wi + wo
    n_dot_h = h[2] / np.sqrt(np.sum(h * h, 0))
    w = np.sin(theta) / np.sin(theta).sum()
    grid = np.exp(np.linspace(np.log(n / 4), np.log(8 * n), 1501))
    losses = [np.sum(w * (phong - n_dot_h**g) ** 2) for g in grid]
    best = grid[int(np.argmin(losses))]
    assert fit.exponent == pytest.approx(best, rel=2 * (grid[1] / grid[0] - 1))
    assert fit.exponent < 3.5 * n
    assert fit.residual_rms < fit.residual_rms_unfitted


def test_fit_errors():
    with pytest.raises(ValueError, match="phong_exponent"):
        fit_blinn_exponent(0.0, 10.0)
    with pytest.raises(ValueError, match="view_angle_deg"):
        fit_blinn_exponent(10.0, 90.0)
    with pytest.raises(ValueError, match="domain"):
        fit_blinn_exponent(10.0, 10.0, domain="sphere")
