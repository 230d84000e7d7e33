"""Tests of raylab.shading.models: hand-worked values, shapes, dtypes, non-finite inputs, properties.

Expected values are worked by hand from the formulas (sources named per test) or from a
scalar reference written here with ``math``, independently of the vectorised code.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from raylab.shading import models as m

SQ3_2 = math.sqrt(3.0) / 2.0
Z = np.array([0.0, 0.0, 1.0])
# Light at 60° from the normal in the xz plane: cos = 0.5 (the course's Lambert figure).
WI_60 = np.array([SQ3_2, 0.0, 0.5])
CASES = [-1.0, 0.0, 1.0, math.inf, -math.inf, math.nan]
VECTORS = np.array(list(itertools.product(CASES, repeat=3)))  # (216, 3)

PROPS = settings(derandomize=True, deadline=None, max_examples=60)


# --------------------------------------------------------------------------- scalar references
def _dot(a, b):
    return sum(x * y for x, y in zip(a, b))


def _unit(v):
    n = math.sqrt(_dot(v, v))
    return [x / n for x in v]


def ref_lambert(n, wi):
    return max(_dot(n, wi), 0.0)


def ref_phong(n, wi, wo, s):
    if _dot(n, wi) <= 0:
        return 0.0
    c = _dot(n, wi)
    r = [2 * c * nk - wk for nk, wk in zip(n, wi)]
    return max(_dot(r, wo), 0.0) ** s


def ref_blinn(n, wi, wo, s):
    if _dot(n, wi) <= 0:
        return 0.0
    h = _unit([a + b for a, b in zip(wi, wo)])
    return max(_dot(n, h), 0.0) ** s


def ref_spot_gl(wl, axis, e, cutoff):
    if cutoff == 180:
        return 1.0
    c = _dot(wl, _unit(axis))
    return max(c, 0.0) ** e if c >= math.cos(math.radians(cutoff)) else 0.0


def random_units(rng, shape):
    v = rng.normal(size=(*shape, 3))
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


# --------------------------------------------------------------------------- strategies
coord = st.floats(-1.0, 1.0, allow_nan=False)


@st.composite
def unit_vectors(draw):
    v = np.array([draw(coord), draw(coord), draw(coord)])
    n = np.linalg.norm(v)
    assume(n > 1e-3)
    return v / n


@st.composite
def upper_unit_vectors(draw):
    v = np.array([draw(coord), draw(coord), draw(st.floats(1e-2, 1.0))])
    return v / np.linalg.norm(v)


# --------------------------------------------------------------------------- lambert / reflect
class TestLambert:
    def test_hand_values(self):
        # Lambert's law cos θ: normal incidence 1, 60° -> 0.5, grazing 0, light behind 0.
        assert m.lambert(Z, Z) == 1.0
        assert m.lambert(Z, WI_60) == pytest.approx(0.5, abs=1e-15)
        assert m.lambert(Z, [1.0, 0.0, 0.0]) == 0.0
        assert m.lambert(Z, [0.0, 0.0, -1.0]) == 0.0

    def test_ndim_against_reference(self):
        rng = np.random.default_rng(1)
        ns, wi = random_units(rng, (2, 3, 4)), random_units(rng, (2, 3, 4))
        out = m.lambert(ns, wi)
        assert out.shape == (2, 3, 4)
        expected = np.array([ref_lambert(a, b) for a, b in zip(ns.reshape(-1, 3), wi.reshape(-1, 3))])
        np.testing.assert_allclose(out.reshape(-1), expected, rtol=1e-12, atol=1e-15)

    def test_broadcast_single_light_direction(self):
        rng = np.random.default_rng(2)
        ns = random_units(rng, (2, 3, 4))
        np.testing.assert_array_equal(m.lambert(ns, Z), np.maximum(ns[..., 2], 0))

    def test_float32_stays_float32(self):
        ns = np.array([Z, Z], dtype=np.float32)
        assert m.lambert(ns, WI_60.astype(np.float32)).dtype == np.float32
        assert m.lambert(ns, [0.0, 0.0, 1.0]).dtype == np.float32  # lists are weak
        assert m.lambert(ns, WI_60).dtype == np.float64  # a float64 array promotes

    def test_infinite_components_read_as_limit_direction(self):
        assert m.lambert([0.0, 0.0, math.inf], Z) == 1.0
        assert m.lambert([math.inf, 0.0, math.inf], Z) == pytest.approx(1 / math.sqrt(2))

    def test_nan_only_from_nan(self):
        ns, wi = VECTORS[:, None, :], VECTORS[None, :, :]
        out = m.lambert(ns, wi)
        any_nan = np.isnan(ns).any(-1) | np.isnan(wi).any(-1)
        assert out.shape == (216, 216)
        assert not (np.isnan(out) & ~any_nan).any()
        assert np.isfinite(out[~any_nan]).all()


def test_reflect_hand_values():
    # Mirror of the 60° light about z: x flips sign, z stays (2 (n·w) n - w).
    np.testing.assert_allclose(m.reflect(WI_60, Z), [-SQ3_2, 0.0, 0.5], atol=1e-15)
    np.testing.assert_array_equal(m.reflect(Z, Z), Z)
    rng = np.random.default_rng(3)
    w, n = random_units(rng, (2, 3, 4)), random_units(rng, (2, 3, 4))
    r = m.reflect(w, n)
    assert r.shape == (2, 3, 4, 3)
    np.testing.assert_allclose(np.linalg.norm(r, axis=-1), 1.0, rtol=1e-12)
    np.testing.assert_allclose(np.sum(r * n, -1), np.sum(w * n, -1), atol=1e-12)  # same angle to n
    assert m.reflect(w.astype(np.float32), n.astype(np.float32)).dtype == np.float32
    out = m.reflect(VECTORS[:, None], VECTORS[None, :])
    nan_in = (np.isnan(VECTORS[:, None]).any(-1) | np.isnan(VECTORS[None, :]).any(-1))[..., None]
    assert not (np.isnan(out) & ~nan_in).any()


# --------------------------------------------------------------------------- specular
SPECULARS = [m.specular_phong, m.specular_blinn_phong]


class TestSpecular:
    def test_phong_hand_values(self):
        r60 = np.array([-SQ3_2, 0.0, 0.5])
        # Viewer on the mirror direction: cos φ = 1.
        assert m.specular_phong(Z, WI_60, r60, 50.0) == pytest.approx(1.0)
        # Viewer along the normal: R·V = cos 60° = 0.5, n = 2 -> 0.25.
        assert m.specular_phong(Z, WI_60, Z, 2.0) == pytest.approx(0.25)
        # Light exactly behind: zero whatever n, including 0 (0^0 must not light it).
        assert m.specular_phong(Z, [0.0, 0.0, -1.0], Z, 0.0) == 0.0
        # N·L exactly 0 with the viewer on the mirror ray: still zero.
        assert m.specular_phong(Z, [1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], 1.0) == 0.0

    def test_blinn_phong_hand_values(self):
        # 60° light, viewer on the normal: h at 30°, cos = √3/2, n = 2 -> 0.75.
        assert m.specular_blinn_phong(Z, WI_60, Z, 2.0) == pytest.approx(0.75)
        # wi = (0, .6, .8), wo = z: h ∝ (0, .6, 1.8), cos² h = 3.24 / 3.6 = 0.9.
        assert m.specular_blinn_phong(Z, [0.0, 0.6, 0.8], Z, 2.0) == pytest.approx(0.9)
        assert m.specular_blinn_phong(Z, [0.0, 0.6, 0.8], Z, 4.0) == pytest.approx(0.81)
        assert m.specular_blinn_phong(Z, [0.0, 0.0, -1.0], Z, 0.0) == 0.0
        assert m.specular_blinn_phong(Z, [1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], 0.0) == 0.0

    def test_blinn_phong_h_undefined_is_zero(self):
        wi = np.array([0.6, 0.0, 0.8])
        with np.errstate(divide="raise", over="raise", invalid="raise"):
            assert m.specular_blinn_phong(Z, wi, -wi, 0.0) == 0.0

    @pytest.mark.parametrize("f", SPECULARS)
    def test_shininess_zero_and_128(self, f):
        # shininess 0 on a lit face: 0^0 := 1 (GLSL pow) even where the lobe's cosine is 0.
        wi = np.array([0.6, 0.0, 0.8])
        wo_zero_cos = np.array([0.6, 0.0, -0.8]) if f is m.specular_blinn_phong else np.array([0.0, 1.0, 0.0])
        assert f(Z, wi, wo_zero_cos, 0.0) == 1.0
        assert f(Z, wi, wo_zero_cos, 1.0) == 0.0
        assert f(Z, WI_60, Z, 0.0) == 1.0
        # shininess 128: (cos)^128 from the hand values above.
        expected = 0.5**128 if f is m.specular_phong else 0.75**64
        assert f(Z, WI_60, Z, 128.0) == pytest.approx(expected, rel=1e-12)

    @pytest.mark.parametrize("f, ref", [(m.specular_phong, ref_phong), (m.specular_blinn_phong, ref_blinn)])
    def test_ndim_against_reference(self, f, ref):
        rng = np.random.default_rng(4)
        ns, wi, wo = (random_units(rng, (2, 3, 4)) for _ in range(3))
        s = rng.uniform(0, 128, size=(2, 3, 4))
        out = f(ns, wi, wo, s)
        assert out.shape == (2, 3, 4)
        flat = zip(ns.reshape(-1, 3), wi.reshape(-1, 3), wo.reshape(-1, 3), s.reshape(-1))
        expected = np.array([ref(*args) for args in flat])
        np.testing.assert_allclose(out.reshape(-1), expected, rtol=1e-9, atol=1e-300)

    @pytest.mark.parametrize("f", SPECULARS)
    def test_float32_stays_float32(self, f):
        v = np.array([Z, WI_60], dtype=np.float32)
        assert f(v, v[::-1], v, 8.0).dtype == np.float32
        assert f(v, v[::-1], v, np.float32(8.0)).dtype == np.float32
        assert f(v, v[::-1], v, np.array([8.0, 2.0])).dtype == np.float64

    @pytest.mark.parametrize("f", SPECULARS)
    def test_nan_only_from_nan(self, f):
        rng = np.random.default_rng(5)
        wo = np.concatenate([VECTORS[rng.choice(216, 9, replace=False)], [Z, WI_60, -WI_60]])
        ns, wi, wo = VECTORS[:, None, None], VECTORS[None, :, None], wo[None, None, :]
        out = f(ns, wi, wo, 3.0)
        nan_in = np.isnan(ns).any(-1) | np.isnan(wi).any(-1) | np.isnan(wo).any(-1)
        assert out.shape == (216, 216, 12)
        assert not (np.isnan(out) & ~nan_in).any()

    @pytest.mark.parametrize("f", SPECULARS)
    def test_nonfinite_shininess(self, f):
        s = np.array(CASES)
        out = f(Z, WI_60, Z, s)
        assert not np.isnan(out[:-1]).any()
        assert out[3] == 0.0  # cos < 1 to the power inf
        np.testing.assert_array_equal(f(Z, -Z, Z, s), 0.0)  # light behind: 0 whatever the exponent

    def test_dispatcher(self):
        rng = np.random.default_rng(6)
        ns, wi, wo = (random_units(rng, (5,)) for _ in range(3))
        np.testing.assert_array_equal(m.specular(ns, wi, wo, 7.0), m.specular_blinn_phong(ns, wi, wo, 7.0))
        np.testing.assert_array_equal(
            m.specular(ns, wi, wo, 7.0, method="phong"), m.specular_phong(ns, wi, wo, 7.0)
        )
        assert {"phong", "blinn-phong"} <= set(m.SPECULAR_METHODS)  # and the registered others
        with pytest.raises(ValueError, match="blinn-phong"):
            m.specular(ns, wi, wo, 7.0, method="blinn")

    @PROPS
    @given(upper_unit_vectors(), upper_unit_vectors(), st.floats(0.0, 128.0))
    def test_symmetric_in_wi_wo(self, wi, wo, s):
        for f in SPECULARS:
            assert f(Z, wi, wo, s) == pytest.approx(f(Z, wo, wi, s), rel=1e-9, abs=1e-12)

    @PROPS
    @given(unit_vectors(), unit_vectors(), st.floats(0.0, 128.0), st.floats(1e-3, 1e3))
    def test_blinn_phong_invariant_to_joint_length(self, wi, wo, s, k):
        # h is normalised: scaling wi and wo together changes nothing.
        assume(np.linalg.norm(wi + wo) > 1e-3)
        a = m.specular_blinn_phong(Z, wi, wo, s)
        b = m.specular_blinn_phong(Z, k * wi, k * wo, s)
        assert b == pytest.approx(a, rel=1e-9, abs=1e-12)

    @PROPS
    @given(unit_vectors(), unit_vectors(), unit_vectors(), st.floats(0.0, 128.0))
    def test_in_unit_interval_and_zero_behind(self, ns, wi, wo, s):
        for f in SPECULARS:
            v = float(f(ns, wi, wo, s))
            assert 0.0 <= v <= 1.0 + 1e-12
            if np.dot(ns, wi) <= 0:
                assert v == 0.0


# --------------------------------------------------------------------------- attenuation
ATT_METHODS = sorted(m.ATTENUATION_METHODS)


class TestAttenuation:
    def test_hand_values(self):
        # The course's glLightf example: kc = 2, kl = 1, kq = 0.5.
        np.testing.assert_allclose(
            m.attenuation_opengl([0.0, 1.0, 2.0], 2.0, 1.0, 0.5), [1 / 2, 1 / 3.5, 1 / 6], rtol=1e-15
        )
        # OpenGL does not clamp: kc = 0.25 gives 4 at d = 0.
        assert m.attenuation_opengl(0.0, 0.25, 0.0, 0.0) == 4.0
        # The course's min(1 / (c1 + c2 d + c3 d²), 1): c = (0.5, 0.5, 0).
        np.testing.assert_allclose(m.attenuation_clamped_polynomial([0.0, 1.0, 3.0], 0.5, 0.5, 0.0), [1, 1, 0.5])
        np.testing.assert_array_equal(m.attenuation_inverse_square([0.5, 2.0, 4.0]), [4.0, 0.25, 1 / 16])
        np.testing.assert_array_equal(m.attenuation_none([0.0, 3.0]), [1.0, 1.0])

    def test_zero_and_infinite_distance(self):
        with np.errstate(divide="raise", over="raise", invalid="raise"):
            assert m.attenuation_inverse_square(0.0) == math.inf  # the limit; documented
            assert m.attenuation_inverse_square(math.inf) == 0.0
            assert m.attenuation_opengl(math.inf) == 1.0  # GL's default (1, 0, 0): 0·inf := 0
            assert m.attenuation_opengl(math.inf, 1.0, 0.0, 2.0) == 0.0
            assert m.attenuation_opengl(0.0, 0.0, 1.0, 1.0) == math.inf
            assert m.attenuation_clamped_polynomial(0.0, 0.0, 1.0, 1.0) == 1.0
            assert m.attenuation_none(math.inf) == 1.0

    def test_dispatcher(self):
        d = np.array([0.5, 1.0, 2.0])
        np.testing.assert_array_equal(m.attenuation(d), np.ones(3))  # GL's defaults (1, 0, 0)
        np.testing.assert_array_equal(
            m.attenuation(d, "opengl", 2.0, 1.0, 0.5), m.attenuation_opengl(d, 2.0, 1.0, 0.5)
        )
        np.testing.assert_array_equal(
            m.attenuation(d, "clamped-polynomial", 0.5, 0.5, 0.0), m.attenuation_clamped_polynomial(d, 0.5, 0.5)
        )
        np.testing.assert_array_equal(m.attenuation(d, "inverse-square", 9.0), [4.0, 1.0, 0.25])
        np.testing.assert_array_equal(m.attenuation(d, "none", 9.0, 9.0, 9.0), 1.0)
        assert set(m.ATTENUATION_METHODS) == {"none", "inverse-square", "clamped-polynomial", "opengl"}
        with pytest.raises(ValueError, match="inverse-square"):
            m.attenuation(d, "quadratic")

    @pytest.mark.parametrize("method", ATT_METHODS)
    def test_ndim_and_dtype(self, method):
        rng = np.random.default_rng(7)
        d = rng.uniform(0.1, 10, size=(2, 3, 4))
        out = m.attenuation(d, method, 1.0, 0.5, 0.25)
        assert out.shape == (2, 3, 4) and out.dtype == np.float64
        expected = {
            "none": np.ones_like(d),
            "inverse-square": 1 / d**2,
            "opengl": 1 / (1 + 0.5 * d + 0.25 * d**2),
            "clamped-polynomial": np.minimum(1 / (1 + 0.5 * d + 0.25 * d**2), 1),
        }[method]
        np.testing.assert_allclose(out, expected, rtol=1e-14)
        assert m.attenuation(d.astype(np.float32), method, 1.0, 0.5, 0.25).dtype == np.float32

    @pytest.mark.parametrize("method", ATT_METHODS)
    def test_nan_only_from_nan(self, method):
        # Distances over all six cases (|d| is used); coefficients over their domain (>= 0) and NaN.
        d = np.array(CASES)[:, None, None, None]
        k = np.array([0.0, 1.0, math.inf, math.nan])
        kc, kl, kq = k[None, :, None, None], k[None, None, :, None], k[None, None, None, :]
        out = np.broadcast_to(m.attenuation(d, method, kc, kl, kq), (6, 4, 4, 4))
        nan_in = np.isnan(d) | np.isnan(kc) | np.isnan(kl) | np.isnan(kq)
        assert out.shape == (6, 4, 4, 4)
        assert not (np.isnan(out) & ~np.broadcast_to(nan_in, out.shape)).any()

    @PROPS
    @given(
        st.floats(0.0, 1e6),
        st.floats(0.0, 1e6),
        st.floats(0.0, 100.0),
        st.floats(0.0, 100.0),
        st.floats(0.0, 100.0),
    )
    def test_never_increases_with_distance(self, d1, d2, c1, c2, c3):
        near, far = min(d1, d2), max(d1, d2)
        for method in ATT_METHODS:
            a_near = m.attenuation(near, method, c1, c2, c3)
            a_far = m.attenuation(far, method, c1, c2, c3)
            assert a_far <= a_near, method
            assert m.attenuation(math.inf, method, c1, c2, c3) <= a_far


# --------------------------------------------------------------------------- spot
AXIS = np.array([0.0, 0.0, -1.0])  # GL_SPOT_DIRECTION default
WL_60 = np.array([SQ3_2, 0.0, -0.5])  # 60° off the axis: cos γ = 0.5
SPOTS = [m.spot_opengl, m.spot_cone]


class TestSpot:
    def test_opengl_hand_values(self):
        # OpenGL 2.1 §2.14.1: inside (v·d >= cos cutoff): (v·d)^exponent.
        assert m.spot_opengl(WL_60, AXIS, 2.0, 70.0) == pytest.approx(0.25)
        assert m.spot_opengl(WL_60, AXIS, 2.0, 45.0) == 0.0  # outside
        assert m.spot_opengl(AXIS, AXIS, 128.0, 30.0) == 1.0
        assert m.spot_opengl(-AXIS, AXIS, 5.0, 180.0) == 1.0  # 180: not a spot, even behind
        assert m.spot_opengl(WL_60, AXIS, 0.0, 70.0) == 1.0  # exponent 0: uniform cone
        assert m.spot_opengl(WL_60, AXIS, 128.0, 70.0) == pytest.approx(0.5**128, rel=1e-12)

    def test_cone_hand_values(self):
        # The course: cos^c γ if γ < δ; (0, .6, -.8) has cos γ = 0.8.
        assert m.spot_cone([0.0, 0.6, -0.8], AXIS, 2.0, 45.0) == pytest.approx(0.64)
        assert m.spot_cone(WL_60, AXIS, 2.0, 45.0) == 0.0
        assert m.spot_cone(WL_60, AXIS, 1.0, 70.0) == pytest.approx(0.5)
        assert m.spot_cone(WL_60, AXIS, 128.0, 70.0) == pytest.approx(0.5**128, rel=1e-12)
        assert m.spot_cone(WL_60, AXIS, 0.0, 70.0) == 1.0

    def test_cutoff_0_90_180(self):
        tilted = np.array([1e-4, 0.0, -1.0]) / math.hypot(1e-4, 1.0)
        perpendicular = np.array([1.0, 0.0, 0.0])
        behind = np.array([0.6, 0.0, 0.8])  # v·d = -0.8
        # 0°: only the exact axis is inside (OpenGL: v·d >= 1); the course's strict γ < 0 lights nothing.
        assert m.spot_opengl(AXIS, AXIS, 3.0, 0.0) == 1.0
        assert m.spot_opengl(tilted, AXIS, 3.0, 0.0) == 0.0
        assert m.spot_cone(AXIS, AXIS, 3.0, 0.0) == 0.0
        # 90°: the boundary plane is inside for OpenGL (0^0 = 1 at exponent 0), outside for γ < δ.
        assert m.spot_opengl(perpendicular, AXIS, 0.0, 90.0) == 1.0
        assert m.spot_opengl(perpendicular, AXIS, 2.0, 90.0) == 0.0
        assert m.spot_opengl(behind, AXIS, 0.0, 90.0) == 0.0
        assert m.spot_cone(perpendicular, AXIS, 0.0, 90.0) == 0.0
        assert m.spot_opengl(WL_60, AXIS, 1.0, 90.0) == pytest.approx(0.5)
        # 180°
        assert m.spot_opengl(behind, AXIS, 100.0, 180.0) == 1.0
        assert m.spot_cone(behind, AXIS, 0.0, 180.0) == 1.0  # γ < 180°, max(cos, 0)^0 = 1
        assert m.spot_cone(-AXIS, AXIS, 0.0, 180.0) == 0.0  # γ = 180° is not < δ

    @pytest.mark.parametrize("f, method", [(m.spot_opengl, "opengl"), (m.spot_cone, "cone")])
    def test_ndim_dtype_dispatch(self, f, method):
        rng = np.random.default_rng(8)
        wl = random_units(rng, (2, 3, 4))
        out = f(wl, AXIS, 3.0, 75.0)
        assert out.shape == (2, 3, 4) and out.dtype == np.float64
        np.testing.assert_array_equal(m.spot(wl, AXIS, 3.0, 75.0, method=method), out)
        assert f(wl.astype(np.float32), (0.0, 0.0, -1.0), 3.0, 75.0).dtype == np.float32
        assert f(wl.astype(np.float32), AXIS, 3.0, 75.0).dtype == np.float64  # a float64 array promotes
        assert f(wl.astype(np.float32), AXIS.astype(np.float32), np.float32(3), 75.0).dtype == np.float32
        if f is m.spot_opengl:
            expected = [ref_spot_gl(w, AXIS, 3.0, 75.0) for w in wl.reshape(-1, 3)]
            np.testing.assert_allclose(out.reshape(-1), expected, rtol=1e-12)
        # per-point spot axes (..., 3)
        axes = random_units(rng, (2, 3, 4))
        per_point = f(wl, axes, 3.0, 75.0)
        one_by_one = [float(f(w, a, 3.0, 75.0)) for w, a in zip(wl.reshape(-1, 3), axes.reshape(-1, 3))]
        np.testing.assert_allclose(per_point.reshape(-1), one_by_one, rtol=1e-12)

    def test_dispatcher_unknown(self):
        assert set(m.SPOT_METHODS) == {"opengl", "cone"}
        with pytest.raises(ValueError, match="cone"):
            m.spot(AXIS, AXIS, method="smoothstep")

    @pytest.mark.parametrize("f", SPOTS)
    def test_nan_only_from_nan(self, f):
        wl = VECTORS[:, None, None, None]
        axis = VECTORS[None, :, None, None]
        exponent = np.array(CASES)[None, None, :, None]
        cutoff = np.array(CASES + [90.0, 180.0])[None, None, None, :]
        out = f(wl, axis, exponent, cutoff)
        nan_in = np.isnan(wl).any(-1) | np.isnan(axis).any(-1) | np.isnan(exponent) | np.isnan(cutoff)
        assert out.shape == (216, 216, 6, 8)
        assert not (np.isnan(out) & ~nan_in).any()

    @PROPS
    @given(
        unit_vectors(),
        unit_vectors(),
        st.floats(0.0, 128.0),
        st.one_of(st.floats(0.0, 90.0), st.just(180.0)),
    )
    def test_in_unit_interval_and_zero_outside(self, wl, axis, exponent, cutoff):
        cos_gamma = float(np.dot(wl, axis))
        cos_cut = math.cos(math.radians(cutoff))
        assume(abs(cos_gamma - cos_cut) > 1e-9)
        for f in SPOTS:
            v = float(f(wl, axis, exponent, cutoff))
            assert 0.0 <= v <= 1.0
            if cos_gamma < cos_cut and not (f is m.spot_opengl and cutoff == 180.0):
                assert v == 0.0

    @PROPS
    @given(unit_vectors(), unit_vectors(), st.floats(0.0, 128.0), st.floats(0.0, 90.0), st.floats(1e-3, 1e3))
    def test_invariant_to_spot_direction_length(self, wl, axis, exponent, cutoff, k):
        assume(abs(float(np.dot(wl, axis)) - math.cos(math.radians(cutoff))) > 1e-9)
        for f in SPOTS:
            assert f(wl, k * axis, exponent, cutoff) == pytest.approx(f(wl, axis, exponent, cutoff), rel=1e-9)


# --------------------------------------------------------------------------- ambient
def test_ambient():
    np.testing.assert_allclose(m.ambient([0.2, 0.5, 1.0], [0.5, 0.5, 0.25]), [0.1, 0.25, 0.25])
    rng = np.random.default_rng(9)
    k, i = rng.uniform(size=(2, 3, 4, 3)), rng.uniform(size=(2, 3, 4, 3))
    np.testing.assert_array_equal(m.ambient(k, i), k * i)
    np.testing.assert_array_equal(m.ambient(k, [1.0, 0.0, 0.5])[..., 1], 0.0)
    assert m.ambient(k.astype(np.float32), [0.2, 0.2, 0.2]).dtype == np.float32
    c = np.array(list(itertools.product(CASES, repeat=2)))
    out = m.ambient(c[:, :1], c[:, 1:])
    assert not (np.isnan(out) & ~np.isnan(c).any(-1, keepdims=True)).any()
    assert m.ambient([0.0, 0.0, 0.0], [math.inf] * 3).tolist() == [0.0, 0.0, 0.0]
