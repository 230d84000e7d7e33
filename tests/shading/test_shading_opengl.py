"""Tests of raylab.shading.opengl: the OpenGL 2.1 §2.14.1 equation, term by term.

Hand values are worked from the spec's equation; the n-dimensional test compares with a
scalar re-statement of the equation written here with ``math``.
"""

from __future__ import annotations

import dataclasses
import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from raylab.shading.opengl import GLLight, GLMaterial, light_terms, opengl_lighting

SQ3_2 = math.sqrt(3.0) / 2.0
P = np.array([0.0, 0.0, -5.0])  # eye-space point in front of the viewer
N = np.array([0.0, 0.0, 1.0])  # facing the viewer
BLACK = (0.0, 0.0, 0.0, 1.0)
DARK = GLMaterial(ambient=BLACK, diffuse=BLACK, specular=BLACK, emission=BLACK)
NO_AMBIENT = (0.0, 0.0, 0.0, 1.0)
DARK_LIGHT = GLLight(diffuse=BLACK, specular=BLACK)
CASES = [-1.0, 0.0, 1.0, math.inf, -math.inf, math.nan]
VECTORS = np.array(list(itertools.product(CASES, repeat=3)))


def lit(points, normals, lights, front, back=None, **kw):
    kw.setdefault("model_ambient", NO_AMBIENT)
    return opengl_lighting(points, normals, lights, front, back, **kw)


# --------------------------------------------------------------------------- scalar reference
def _dot(a, b):
    return sum(x * y for x, y in zip(a, b))


def _unit(v):
    n = math.sqrt(_dot(v, v))
    return [x / n for x in v]


def ref_gl(p, n, lights, mat, model_ambient, local_viewer):
    """OpenGL 2.1 §2.14.1 for one vertex, written out with scalars (RGB)."""
    c = [mat.emission[k] + mat.ambient[k] * model_ambient[k] for k in range(3)]
    ve = _unit([-x for x in p]) if local_viewer else [0.0, 0.0, 1.0]
    for li in lights:
        if li.position[3] == 0:
            vp = _unit(li.position[:3])
            att = 1.0
        else:
            pl = [x / li.position[3] for x in li.position[:3]]
            d_vec = [a - b for a, b in zip(pl, p)]
            d = math.sqrt(_dot(d_vec, d_vec))
            vp = [x / d for x in d_vec]
            att = 1.0 / (li.constant_attenuation + li.linear_attenuation * d + li.quadratic_attenuation * d * d)
        if li.spot_cutoff_deg == 180:
            spot = 1.0
        else:
            cos_g = _dot([-x for x in vp], _unit(li.spot_direction))
            inside = cos_g >= math.cos(math.radians(li.spot_cutoff_deg))
            spot = max(cos_g, 0.0) ** li.spot_exponent if inside else 0.0
        ndl = max(_dot(n, vp), 0.0)
        h = _unit([a + b for a, b in zip(vp, ve)])
        f = 1.0 if _dot(n, vp) > 0 else 0.0
        spec = f * max(_dot(n, h), 0.0) ** mat.shininess
        for k in range(3):
            c[k] += att * spot * (
                mat.ambient[k] * li.ambient[k]
                + ndl * mat.diffuse[k] * li.diffuse[k]
                + spec * mat.specular[k] * li.specular[k]
            )
    return c


def random_units(rng, shape):
    v = rng.normal(size=(*shape, 3))
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


# --------------------------------------------------------------------------- dataclasses
class TestParameters:
    def test_gl_defaults(self):
        light = GLLight()
        assert light.ambient == (0, 0, 0, 1) and light.diffuse == (1, 1, 1, 1) and light.specular == (1, 1, 1, 1)
        assert light.position == (0, 0, 1, 0) and light.is_directional
        assert light.spot_direction == (0, 0, -1) and light.spot_exponent == 0 and light.spot_cutoff_deg == 180
        assert (light.constant_attenuation, light.linear_attenuation, light.quadratic_attenuation) == (1, 0, 0)
        mat = GLMaterial()
        assert mat.ambient == (0.2, 0.2, 0.2, 1) and mat.diffuse == (0.8, 0.8, 0.8, 1)
        assert mat.specular == (0, 0, 0, 1) and mat.emission == (0, 0, 0, 1) and mat.shininess == 0

    @pytest.mark.parametrize(
        "kwargs",
        [
            {"spot_exponent": 129.0},
            {"spot_exponent": -1.0},
            {"spot_cutoff_deg": 91.0},
            {"spot_cutoff_deg": -1.0},
            {"linear_attenuation": -0.5},
            {"position": (0.0, 0.0, 1.0)},
            {"diffuse": (1.0, math.nan, 1.0, 1.0)},
        ],
    )
    def test_light_rejects_what_gl_rejects(self, kwargs):
        with pytest.raises(ValueError):
            GLLight(**kwargs)

    def test_material_rejects_shininess_out_of_range(self):
        # raylab accepts exponents beyond GL's 128 (documented); negative or infinite ones are errors
        for bad in (-0.5, float("inf"), float("nan")):
            with pytest.raises(ValueError, match="shininess"):
                GLMaterial(shininess=bad)
        assert GLMaterial(shininess=128).shininess == 128.0
        assert GLMaterial(shininess=1000.0).shininess == 1000.0


# --------------------------------------------------------------------------- each term in turn
class TestEachTerm:
    def test_emission_only(self):
        mat = dataclasses.replace(DARK, emission=(0.1, 0.2, 0.3, 1.0))
        np.testing.assert_allclose(lit(P, N, [], mat), [0.1, 0.2, 0.3, 1.0])
        # Alpha is the diffuse alpha, not the emission's.
        mat = dataclasses.replace(mat, diffuse=(0, 0, 0, 0.4))
        np.testing.assert_allclose(lit(P, N, [], mat), [0.1, 0.2, 0.3, 0.4])

    def test_global_ambient_only(self):
        mat = dataclasses.replace(DARK, ambient=(0.5, 0.25, 1.0, 1.0))
        out = opengl_lighting(P, N, [], mat, model_ambient=(0.2, 0.4, 0.6, 1.0))
        np.testing.assert_allclose(out, [0.1, 0.1, 0.6, 1.0])
        # GL's default GL_LIGHT_MODEL_AMBIENT (0.2, 0.2, 0.2) with the default material ambient 0.2.
        np.testing.assert_allclose(opengl_lighting(P, N, [], GLMaterial(diffuse=BLACK))[:3], 0.04)

    def test_light_ambient_only(self):
        mat = dataclasses.replace(DARK, ambient=(0.5, 0.25, 1.0, 1.0))
        light = GLLight(ambient=(0.4, 0.4, 0.4, 1.0), diffuse=BLACK, specular=BLACK)
        np.testing.assert_allclose(lit(P, N, [light], mat), [0.2, 0.1, 0.4, 1.0])
        # Light ambient is not occluded by shadows, and lights even a back face.
        np.testing.assert_allclose(lit(P, -N, [light], mat, visibility=[0.0]), [0.2, 0.1, 0.4, 1.0])

    def test_diffuse_only(self):
        mat = dataclasses.replace(DARK, diffuse=(0.8, 0.8, 0.8, 1.0))
        light = GLLight(position=(SQ3_2, 0.0, 0.5, 0.0), diffuse=(1.0, 0.5, 0.25, 1.0), specular=BLACK)
        # max(L·n, 0) = cos 60° = 0.5.
        np.testing.assert_allclose(lit(P, N, [light], mat), [0.4, 0.2, 0.1, 1.0], rtol=1e-12)
        np.testing.assert_allclose(lit(P, N, [light], mat, visibility=[0.5]), [0.2, 0.1, 0.05, 1.0], rtol=1e-12)
        # light exactly behind
        behind = dataclasses.replace(light, position=(0.0, 0.0, -1.0, 0.0))
        np.testing.assert_array_equal(lit(P, N, [behind], mat), [0, 0, 0, 1])

    def test_specular_only(self):
        mat = dataclasses.replace(DARK, specular=(1.0, 1.0, 1.0, 1.0), shininess=2.0)
        light = GLLight(position=(SQ3_2, 0.0, 0.5, 0.0), diffuse=BLACK, specular=(0.5, 0.5, 0.5, 1.0))
        # Blinn-Phong (GL): h at 30°, cos² = 0.75; x 0.5 light specular.
        np.testing.assert_allclose(lit(P, N, [light], mat)[:3], 0.375, rtol=1e-12)
        # Phong: R·V = cos 60° = 0.5, squared 0.25.
        np.testing.assert_allclose(lit(P, N, [light], mat, specular_method="phong")[:3], 0.125, rtol=1e-12)
        # N·L exactly 0 with shininess 0: no specular (0^0 does not light it).
        grazing = dataclasses.replace(light, position=(1.0, 0.0, 0.0, 0.0))
        np.testing.assert_array_equal(lit(P, N, [grazing], dataclasses.replace(mat, shininess=0.0)), [0, 0, 0, 1])
        # shininess 0 on a lit face: the full specular colour.
        np.testing.assert_allclose(lit(P, N, [light], dataclasses.replace(mat, shininess=0.0))[:3], 0.5)
        # shininess 128
        np.testing.assert_allclose(
            lit(P, N, [light], dataclasses.replace(mat, shininess=128.0))[:3], 0.5 * 0.75**64, rtol=1e-12
        )

    def test_attenuation(self):
        mat = dataclasses.replace(DARK, diffuse=(0.6, 0.6, 0.6, 1.0))
        # Positional light 2 above the point along n, the course's kc = 2, kl = 1, kq = 0.5: att = 1/6.
        light = GLLight(
            position=(0.0, 0.0, -3.0, 1.0),
            specular=BLACK,
            constant_attenuation=2.0,
            linear_attenuation=1.0,
            quadratic_attenuation=0.5,
        )
        np.testing.assert_allclose(lit(P, N, [light], mat)[:3], 0.1, rtol=1e-12)
        # w-division: (0, 0, -6, 2) is the same point.
        np.testing.assert_allclose(
            lit(P, N, [dataclasses.replace(light, position=(0.0, 0.0, -6.0, 2.0))], mat)[:3], 0.1, rtol=1e-12
        )
        # The other variants at d = 2.
        for method, att in [("none", 1.0), ("inverse-square", 0.25), ("clamped-polynomial", 1 / 6)]:
            np.testing.assert_allclose(lit(P, N, [light], mat, attenuation_method=method)[:3], 0.6 * att, rtol=1e-12)
        # A directional light is never attenuated.
        directional = dataclasses.replace(light, position=(0.0, 0.0, 1.0, 0.0))
        np.testing.assert_allclose(lit(P, N, [directional], mat)[:3], 0.6, rtol=1e-12)

    def test_spot(self):
        mat = dataclasses.replace(DARK, ambient=(1.0, 1.0, 1.0, 1.0), diffuse=(0.8, 0.8, 0.8, 1.0))
        # Spot at (0, 0, -3) pointing down -z; a point 2√3 off the axis and 2 below is 60° off it
        # (cos γ = 0.5), at distance 4, with max(L·n, 0) = 0.5.
        p = np.array([2.0 * math.sqrt(3.0), 0.0, -5.0])
        light = GLLight(
            position=(0.0, 0.0, -3.0, 1.0), specular=BLACK, spot_exponent=2.0, spot_cutoff_deg=70.0,
            ambient=(0.1, 0.1, 0.1, 1.0),
        )
        # spot = 0.5² = 0.25 multiplies the light's ambient too: 0.25 (0.1 + 0.5·0.8) = 0.125.
        np.testing.assert_allclose(lit(p, N, [light], mat)[:3], 0.125, rtol=1e-12)
        np.testing.assert_array_equal(lit(p, N, [dataclasses.replace(light, spot_cutoff_deg=45.0)], mat), [0, 0, 0, 1])
        np.testing.assert_allclose(
            lit(p, N, [dataclasses.replace(light, spot_cutoff_deg=180.0)], mat)[:3], 0.5, rtol=1e-12
        )
        # The course's cone: same cos^c inside.
        np.testing.assert_allclose(lit(p, N, [light], mat, spot_method="cone")[:3], 0.125, rtol=1e-12)
        # Exponent 0 and 128.
        e0 = dataclasses.replace(light, spot_exponent=0.0)
        np.testing.assert_allclose(lit(p, N, [e0], mat)[:3], 0.5, rtol=1e-12)
        e128 = dataclasses.replace(light, spot_exponent=128.0)
        np.testing.assert_allclose(lit(p, N, [e128], mat, clamp=False)[:3], 0.5**128 * 0.5, rtol=1e-12)
        # Cutoff 0: only the point on the axis is lit.
        c0 = dataclasses.replace(light, spot_cutoff_deg=0.0)
        np.testing.assert_array_equal(lit(p, N, [c0], mat), [0, 0, 0, 1])
        np.testing.assert_allclose(lit(P, N, [c0], mat)[:3], 0.1 + 0.8)
        # Cutoff 90: the half-space in front of the spot.
        c90 = dataclasses.replace(light, spot_cutoff_deg=90.0, spot_exponent=1.0)
        np.testing.assert_allclose(lit(p, N, [c90], mat)[:3], 0.5 * 0.5, rtol=1e-12)
        np.testing.assert_array_equal(lit([0.0, 0.0, 1.0], -N, [c90], mat), [0, 0, 0, 1])

    def test_spot_applies_to_directional_lights(self):
        # GL 2.1 §2.14.1 applies spot_i to every light; v = -L for a directional light.
        mat = dataclasses.replace(DARK, diffuse=(1.0, 1.0, 1.0, 1.0))
        light = GLLight(position=(0.0, 0.0, 1.0, 0.0), specular=BLACK, spot_cutoff_deg=30.0)
        np.testing.assert_allclose(lit(P, N, [light], mat)[:3], 1.0)
        away = dataclasses.replace(light, spot_direction=(0.0, 0.0, 1.0))
        np.testing.assert_array_equal(lit(P, N, [away], mat), [0, 0, 0, 1])


# --------------------------------------------------------------------------- light model switches
class TestLightModel:
    def test_local_viewer(self):
        mat = dataclasses.replace(DARK, specular=(1.0, 1.0, 1.0, 1.0), shininess=1.0)
        light = GLLight(diffuse=BLACK)  # directional along +z
        p = np.array([5.0, 0.0, -5.0])
        # Infinite viewer: VP_e = (0, 0, 1) = L, h = n: 1.
        np.testing.assert_allclose(lit(p, N, [light], mat)[:3], 1.0)
        # Local viewer: VP_e 45° off n, h bisects L (0°) and VP_e: cos 22.5°.
        np.testing.assert_allclose(lit(p, N, [light], mat, local_viewer=True)[:3], math.cos(math.radians(22.5)))
        # Phong with a local viewer: R = L = n, R·V = cos 45°.
        np.testing.assert_allclose(
            lit(p, N, [light], mat, local_viewer=True, specular_method="phong")[:3], math.cos(math.pi / 4)
        )

    def test_two_side(self):
        front = dataclasses.replace(DARK, diffuse=(1.0, 0.0, 0.0, 1.0))
        back = dataclasses.replace(DARK, diffuse=(0.0, 1.0, 0.0, 0.5))
        light = GLLight(specular=BLACK)  # directional along +z
        normals = np.array([N, -N])  # the second faces away from the light and the viewer
        ff = np.array([True, False])
        # TWO_SIDE off: the back face uses the front material and its own normal: dark.
        off = lit(np.array([P, P]), normals, [light], front, back, front_facing=ff)
        np.testing.assert_allclose(off, [[1, 0, 0, 1], [0, 0, 0, 1]])
        # TWO_SIDE on: back material, flipped normal (n·L = 1), back diffuse alpha.
        on = lit(np.array([P, P]), normals, [light], front, back, two_side=True, front_facing=ff)
        np.testing.assert_allclose(on, [[1, 0, 0, 1], [0, 1, 0, 0.5]])
        # back defaults to front.
        same = lit(np.array([P, P]), normals, [light], front, two_side=True, front_facing=ff)
        np.testing.assert_allclose(same, [[1, 0, 0, 1], [1, 0, 0, 1]])
        # without front_facing every point is front-facing.
        np.testing.assert_allclose(lit(np.array([P, P]), normals, [light], front, back, two_side=True), off)

    def test_clamp(self):
        mat = GLMaterial(emission=(2.0, -1.0, 0.5, 1.0), diffuse=(0, 0, 0, 3.0))
        np.testing.assert_allclose(lit(P, N, [], mat), [1.0, 0.0, 0.5, 1.0])
        np.testing.assert_allclose(lit(P, N, [], mat, clamp=False), [2.0, -1.0, 0.5, 3.0])

    def test_visibility_length_checked(self):
        with pytest.raises(ValueError, match="visibility"):
            lit(P, N, [GLLight(), GLLight()], GLMaterial(), visibility=[1.0])


# --------------------------------------------------------------------------- hard values
class TestHardValues:
    def test_point_exactly_at_light(self):
        mat = GLMaterial(ambient=(0.5, 0.0, 0.5, 1.0), specular=(1, 1, 1, 1), shininess=0.0)
        light = GLLight(position=(0.0, 0.0, -5.0, 1.0), ambient=(1.0, 1.0, 0.0, 1.0))
        with np.errstate(divide="raise", over="raise", invalid="raise"):
            # GL's default attenuation: only the light's ambient term (L = 0: no diffuse/specular).
            np.testing.assert_allclose(lit(P, N, [light], mat, clamp=False), [0.5, 0.0, 0.0, 1.0])
            # kc = 0: att(0) = inf; ambient term inf where a_cl·a_cm > 0, else 0; never NaN.
            inf_light = dataclasses.replace(light, constant_attenuation=0.0, quadratic_attenuation=1.0)
            raw = lit(P, N, [inf_light], mat, clamp=False)
            np.testing.assert_array_equal(raw, [math.inf, 0.0, 0.0, 1.0])
            np.testing.assert_array_equal(lit(P, N, [inf_light], mat), [1.0, 0.0, 0.0, 1.0])
            np.testing.assert_array_equal(
                lit(P, N, [inf_light], mat, attenuation_method="clamped-polynomial", clamp=False), [0.5, 0, 0, 1]
            )
            amb, diff, spec = light_terms(P, N, (0.0, 0.0, 1.0), inf_light, mat)
            np.testing.assert_array_equal(diff, 0.0)
            np.testing.assert_array_equal(spec, 0.0)

    def test_directional_and_far_positional_converge(self):
        rng = np.random.default_rng(10)
        points = rng.uniform(-1, 1, size=(50, 3)) + [0, 0, -5]
        normals = random_units(rng, (50,))
        mat = GLMaterial(specular=(0.5, 0.5, 0.5, 1), shininess=20.0)
        direction = np.array([1.0, 2.0, 3.0]) / math.sqrt(14.0)
        directional = GLLight(position=(*direction, 0.0))
        far = GLLight(position=(*(1e8 * direction), 1.0))
        np.testing.assert_allclose(
            lit(points, normals, [far], mat, clamp=False),
            lit(points, normals, [directional], mat, clamp=False),
            atol=1e-6,
        )

    def test_directional_invariant_to_position_length(self):
        rng = np.random.default_rng(11)
        points, normals = rng.normal(size=(20, 3)), random_units(rng, (20,))
        mat = GLMaterial(specular=(1, 1, 1, 1), shininess=10.0)
        a = lit(points, normals, [GLLight(position=(1.0, 1.0, 1.0, 0.0))], mat, clamp=False)
        b = lit(points, normals, [GLLight(position=(7.0, 7.0, 7.0, 0.0))], mat, clamp=False)
        np.testing.assert_allclose(a, b, rtol=1e-12)


# --------------------------------------------------------------------------- shapes, dtypes, NaN
LIGHTS = [
    GLLight(position=(0.3, 0.4, 1.0, 0.0), ambient=(0.1, 0.1, 0.1, 1)),
    GLLight(
        position=(1.0, 2.0, 0.0, 1.0),
        diffuse=(0.5, 0.7, 0.9, 1),
        specular=(0.9, 0.8, 0.7, 1),
        linear_attenuation=0.2,
        quadratic_attenuation=0.05,
    ),
    GLLight(
        position=(0.0, 3.0, -2.0, 1.0),
        spot_direction=(0.0, -2.0, -1.0),
        spot_exponent=5.0,
        spot_cutoff_deg=60.0,
        ambient=(0.05, 0.0, 0.05, 1),
    ),
]
MAT = GLMaterial(
    ambient=(0.3, 0.2, 0.1, 1),
    diffuse=(0.6, 0.5, 0.4, 0.9),
    specular=(0.7, 0.7, 0.7, 1),
    emission=(0.01, 0.02, 0.03, 1),
    shininess=30.0,
)


class TestArrays:
    @pytest.mark.parametrize("local_viewer", [False, True])
    def test_ndim_against_scalar_reference(self, local_viewer):
        rng = np.random.default_rng(12)
        points = rng.uniform(-2, 2, size=(2, 3, 4, 3)) + [0, 0, -4]
        normals = random_units(rng, (2, 3, 4))
        out = opengl_lighting(points, normals, LIGHTS, MAT, clamp=False, local_viewer=local_viewer)
        assert out.shape == (2, 3, 4, 4) and out.dtype == np.float64
        ma = (0.2, 0.2, 0.2)
        expected = [
            ref_gl(p, n, LIGHTS, MAT, ma, local_viewer) for p, n in zip(points.reshape(-1, 3), normals.reshape(-1, 3))
        ]
        np.testing.assert_allclose(out[..., :3].reshape(-1, 3), expected, rtol=1e-10, atol=1e-14)
        np.testing.assert_array_equal(out[..., 3], 0.9)

    def test_light_terms_sum_to_opengl_lighting(self):
        rng = np.random.default_rng(13)
        points = rng.uniform(-2, 2, size=(4, 5, 3)) + [0, 0, -4]
        normals = random_units(rng, (4, 5))
        vis = [rng.uniform(size=(4, 5)) for _ in LIGHTS]
        ma = (0.1, 0.3, 0.2, 1.0)
        total = np.array(MAT.emission[:3]) + np.array(MAT.ambient[:3]) * ma[:3]
        for light, v in zip(LIGHTS, vis):
            amb, diff, spec = light_terms(points, normals, (0.0, 0.0, 1.0), light, MAT)
            assert amb.shape == diff.shape == spec.shape == (4, 5, 3)
            total = total + amb + v[..., None] * (diff + spec)
        out = opengl_lighting(points, normals, LIGHTS, MAT, model_ambient=ma, clamp=False, visibility=vis)
        np.testing.assert_allclose(out[..., :3], total, rtol=1e-13)

    def test_float32_stays_float32(self):
        rng = np.random.default_rng(14)
        points = (rng.uniform(-2, 2, size=(6, 3)) + [0, 0, -4]).astype(np.float32)
        normals = random_units(rng, (6,)).astype(np.float32)
        out = opengl_lighting(points, normals, LIGHTS, MAT, local_viewer=True, two_side=True,
                              front_facing=np.arange(6) % 2 == 0)
        assert out.dtype == np.float32
        for t in light_terms(points, normals, np.float32([0, 0, 1]), LIGHTS[1], MAT):
            assert t.dtype == np.float32
        ref = opengl_lighting(points.astype(np.float64), normals.astype(np.float64), LIGHTS, MAT, local_viewer=True,
                              two_side=True, front_facing=np.arange(6) % 2 == 0)
        np.testing.assert_allclose(out, ref, rtol=2e-5, atol=2e-6)

    @pytest.mark.parametrize("local_viewer", [False, True])
    def test_nan_only_from_nan(self, local_viewer):
        points, normals = VECTORS[:, None], VECTORS[None, :]
        with np.errstate(divide="raise", over="raise", invalid="raise"):
            out = opengl_lighting(points, normals, LIGHTS, MAT, clamp=False, local_viewer=local_viewer)
        nan_in = np.isnan(points).any(-1) | np.isnan(normals).any(-1)
        assert out.shape == (216, 216, 4)
        assert not (np.isnan(out).any(-1) & ~nan_in).any()

    @settings(derandomize=True, deadline=None, max_examples=40)
    @given(st.floats(1e-3, 1e3), st.floats(0.0, 128.0))
    def test_invariant_to_spot_direction_length(self, k, shininess):
        rng = np.random.default_rng(15)
        points, normals = rng.normal(size=(10, 3)) + [0, 0, -3], random_units(rng, (10,))
        light = GLLight(position=(0, 0, 0, 1), spot_direction=(0.1, 0.2, -1.0), spot_cutoff_deg=45, spot_exponent=3)
        scaled = dataclasses.replace(light, spot_direction=tuple(k * np.array(light.spot_direction)))
        mat = dataclasses.replace(MAT, shininess=shininess)
        np.testing.assert_allclose(
            lit(points, normals, [scaled], mat, clamp=False), lit(points, normals, [light], mat, clamp=False),
            rtol=1e-9, atol=1e-15,
        )
