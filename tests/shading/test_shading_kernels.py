"""The compiled light_terms (raylab.shading.kernels) against the numpy one (raylab.shading.opengl).

One model, two executions: on seeded random inputs that include every edge case the numpy
functions define (points at the light, N·L = 0 exactly, h undefined, 0^0, att = inf times a
zero colour, spot cones of 0, 90 and 180 degrees, the cone's boundary), the kernel must give
light_terms' ambient term and its diffuse + specular sum to float tolerance, with NaN and inf
at the same places.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from raylab.shading.kernels import _light_terms_kernel, light_terms_compiled
from raylab.shading.models import ATTENUATION_METHODS, SPECULAR_METHODS, SPOT_METHODS
from raylab.shading.opengl import GLLight, GLMaterial, light_terms

#: The light terms' tolerance against light_terms: float32's covers the power (raylab.fastpow's
#: here, within 0.5 ulp + 1e-6 ulp of the exact one; numpy's own float32 power there, within about
#: 1.1 ulp) rounded again by the products of the terms; float64's libm pow against numpy's.
TOL = {np.float64: dict(rtol=1e-12, atol=1e-14), np.float32: dict(rtol=1e-5, atol=1e-6)}
COMBOS = list(itertools.product(SPECULAR_METHODS, ATTENUATION_METHODS, SPOT_METHODS))
LIGHT_AT = (0.5, -0.25, 1.0)  # exact in float32


def _lights():
    """Directional, positional and spot lights over the parameter edges."""
    x, y, z = LIGHT_AT
    colours = dict(ambient=(0.3, 0.0, 0.2, 1.0), diffuse=(1.0, 0.5, 0.0, 1.0), specular=(0.7, 0.0, 1.0, 1.0))
    yield GLLight(position=(0.0, 0.0, 1.0, 0.0), **colours)
    yield GLLight(position=(1.0, 2.0, 3.0, 0.0), spot_direction=(0.0, 0.0, -1.0), spot_cutoff_deg=60.0,
                  spot_exponent=2.0, **colours)
    yield GLLight(position=(x, y, z, 1.0), **colours)
    yield GLLight(position=(2 * x, 2 * y, 2 * z, 2.0), constant_attenuation=0.0, quadratic_attenuation=1.0,
                  **colours)  # att = inf at d = 0
    yield GLLight(position=(x, y, z, 1.0), constant_attenuation=0.5, linear_attenuation=0.25,
                  quadratic_attenuation=0.125, **colours)
    for cutoff, exponent in ((0.0, 0.0), (90.0, 0.0), (90.0, 128.0), (30.0, 128.0), (180.0, 128.0), (45.0, 1.5)):
        yield GLLight(position=(x, y, z, 1.0), spot_direction=(0.0, 0.0, -1.0), spot_cutoff_deg=cutoff,
                      spot_exponent=exponent, linear_attenuation=0.5, **colours)
    yield GLLight(position=(x, y, z, 1.0), spot_direction=(1.0, -1.0, -2.0), spot_cutoff_deg=50.0,
                  spot_exponent=8.0, constant_attenuation=0.0, linear_attenuation=1.0, **colours)


def _materials():
    for shininess in (0.0, 1.0, 128.0):
        yield GLMaterial(ambient=(0.2, 0.4, 0.0, 1.0), diffuse=(0.8, 0.0, 0.6, 1.0),
                         specular=(0.5, 0.9, 0.0, 1.0), shininess=shininess)
    yield GLMaterial(specular=(1.0, 1.0, 1.0, 1.0), shininess=1e4)  # beyond GL's 128: pow underflow


def _inputs(dtype, seed, count=3000):
    """Random points, unit normals and per-point wo, with the edge cases planted in."""
    rng = np.random.default_rng(seed)
    light = np.asarray(LIGHT_AT)
    p = light + rng.uniform(-2.0, 2.0, (count, 3))
    n = rng.normal(size=(count, 3))
    wo = rng.normal(size=(count, 3))
    k = count // 10
    # Points on the axes through the light: L is exactly -sign(t) e_axis; a normal in the plane
    # of the other two axes gives N·L = 0 exactly; wo = -L makes Blinn's h undefined (with a
    # lit face for half of those); points on -z sit on the spot's axis (cutoff 0), points on
    # x or y on a 90-degree cone's boundary.
    axis = rng.integers(0, 3, k)
    t = rng.choice([-1.5, -0.5, 0.25, 1.0], k)
    e = np.eye(3)[axis]
    p[:k] = light + t[:, None] * e
    n[: k // 3] *= 1 - e[: k // 3]
    wo[: 2 * k // 3] = np.sign(t[: 2 * k // 3, None]) * e[: 2 * k // 3]
    p[k : k + 20] = light  # at the light: d = 0
    n[k + 20 : k + 40] = (0.0, 0.0, -1.0)  # facing away from a directional light (0, 0, 1)
    n[k + 40 : k + 60] = (1.0, 0.0, 0.0)  # N·L = 0 exactly for it
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    wo /= np.linalg.norm(wo, axis=1, keepdims=True)
    return p.astype(dtype), n.astype(dtype), wo.astype(dtype)


def _reference(p, n, wo, light, material, **methods):
    with np.errstate(all="ignore"):  # light_terms itself does `P - p` outside errstate (inf - inf)
        amb, dif, spe = light_terms(p, n, wo, light, material, **methods)
        return amb, dif + spe


def _compare(p, n, wo, light, material, dtype, **methods):
    amb, direct = light_terms_compiled(p, n, wo, light, material, **methods)
    ref_amb, ref_direct = _reference(p, n, wo, light, material, **methods)
    assert amb.dtype == direct.dtype == np.dtype(dtype)
    np.testing.assert_allclose(amb, ref_amb, **TOL[dtype])
    np.testing.assert_allclose(direct, ref_direct, **TOL[dtype])
    return amb, direct


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize("specular_method, attenuation_method, spot_method", COMBOS)
def test_matches_light_terms(dtype, specular_method, attenuation_method, spot_method):
    methods = dict(specular_method=specular_method, attenuation_method=attenuation_method, spot_method=spot_method)
    p, n, wo = _inputs(dtype, seed=1)
    wo_eye = np.asarray((0.0, 0.0, 1.0), dtype=dtype)
    for k, (light, material) in enumerate(itertools.product(_lights(), _materials())):
        w = wo if (k + k // 4) % 2 else wo_eye  # per-point wo and the eye's (3,), each material both
        amb, direct = _compare(p, n, w, light, material, dtype, **methods)
        assert not np.isnan(amb).any() and not np.isnan(direct).any()  # finite inputs: no NaN


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_edge_cases_hold(dtype):
    """The planted cases give what the models say, independently of light_terms."""
    p, n, _ = _inputs(dtype, seed=2, count=200)
    k = 20
    light = GLLight(position=(*LIGHT_AT, 1.0), constant_attenuation=0.0, linear_attenuation=1.0,
                    ambient=(1.0, 0.0, 1.0, 1.0))
    mat = GLMaterial(ambient=(1.0, 1.0, 0.0, 1.0), specular=(1.0, 1.0, 1.0, 1.0), shininess=0.0)
    amb, direct = light_terms_compiled(p, n, np.asarray((0.0, 0.0, 1.0), dtype), light, mat)
    at = slice(k, k + 20)  # at the light: att = 1/0 = inf, L = 0 so no direct light
    assert np.all(amb[at] == [np.inf, 0.0, 0.0])  # inf where a_cm·a_cli > 0, else 0 (not NaN)
    assert np.all(direct[at] == 0.0)
    # Directional light (0, 0, 1): N·L = 0 exactly and N·L < 0 give no specular even with 0^0.
    sun = GLLight(position=(0.0, 0.0, 1.0, 0.0))
    _, direct = light_terms_compiled(p, n, np.asarray((0.0, 0.0, 1.0), dtype), sun, mat)
    assert np.all(direct[k + 20 : k + 60] == 0.0)


def test_hand_worked_value():
    """Light at (0, 0, 2), point at the origin: d = 2, att = 1/(1 + 0.5·2) = 1/2, L = N = wo = z."""
    light = GLLight(position=(0.0, 0.0, 2.0, 1.0), linear_attenuation=0.5, ambient=(0.4, 0.4, 0.4, 1.0),
                    spot_direction=(0.0, 0.0, -1.0), spot_cutoff_deg=10.0, spot_exponent=5.0)
    mat = GLMaterial(ambient=(0.5, 0.25, 1.0, 1.0), diffuse=(0.8, 0.4, 0.2, 1.0),
                     specular=(0.1, 0.2, 0.3, 1.0), shininess=64.0)
    amb, direct = light_terms_compiled([[0.0, 0.0, 0.0]], [[0.0, 0.0, 1.0]], [0.0, 0.0, 1.0], light, mat)
    np.testing.assert_allclose(amb, [[0.1, 0.05, 0.2]], rtol=1e-14)  # 0.5 · 0.4 · a_cm
    np.testing.assert_allclose(direct, [[0.45, 0.3, 0.25]], rtol=1e-14)  # 0.5 · (d_cm + s_cm)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_non_finite_inputs_match(dtype):
    """inf, NaN and huge values in points, normals and wo: same values, NaN and inf at the same places."""
    rng = np.random.default_rng(3)
    big = np.finfo(dtype).max / 2  # finite, but 2 (n·wi) n and d² overflow
    values = np.asarray([-1.0, 0.0, 1.0, np.inf, -np.inf, np.nan, big, -big], dtype=dtype)
    p = rng.choice(values, (400, 3)) + rng.uniform(-1, 1, (400, 3)).astype(dtype)
    n = rng.choice(values, (400, 3))
    wo = rng.choice(values, (400, 3))
    ambient = (0.5, 0.0, 1.0, 1.0)  # a NaN attenuation shows in the ambient term
    for light in (GLLight(position=(*LIGHT_AT, 1.0), linear_attenuation=1.0, ambient=ambient),
                  GLLight(position=(*LIGHT_AT, 1.0), spot_cutoff_deg=60.0, spot_exponent=2.0, ambient=ambient),
                  GLLight(position=(1.0, 1.0, 1.0, 0.0), ambient=ambient)):
        for combo in COMBOS:
            methods = dict(zip(("specular_method", "attenuation_method", "spot_method"), combo))
            _compare(p, n, wo, light, GLMaterial(specular=(1.0, 1.0, 1.0, 1.0), shininess=8.0), dtype, **methods)


def test_dtypes():
    p, n, wo = _inputs(np.float64, seed=4, count=10)
    light, mat = GLLight(position=(*LIGHT_AT, 1.0)), GLMaterial()
    f32 = [a.astype(np.float32) for a in (p, n, wo)]
    assert all(r.dtype == np.float32 for r in light_terms_compiled(*f32, light, mat))
    assert all(r.dtype == np.float64 for r in light_terms_compiled(p, n, wo, light, mat))
    assert all(r.dtype == np.float64 for r in light_terms_compiled(f32[0], n, f32[2], light, mat))  # house rule
    assert all(r.dtype == np.float64 for r in light_terms_compiled(p.tolist(), n.tolist(), [0, 0, 1], light, mat))
    assert all(r.dtype == np.float32 for r in light_terms_compiled(*f32[:2], [0, 0, 1], light, mat))  # weak list
    # One compiled signature per dtype, whatever the inputs' flags (read-only, strided, broadcast).
    ro = f32[0].copy()
    ro.flags.writeable = False
    light_terms_compiled(ro, f32[1][::1], np.broadcast_to(f32[2][0], f32[2].shape), light, mat)
    assert len(_light_terms_kernel.signatures) <= 2


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_layouts_give_the_same_answer(dtype):
    """Strided, broadcast, aliased and empty inputs."""
    p, n, wo = _inputs(dtype, seed=5, count=500)
    light, mat = GLLight(position=(*LIGHT_AT, 1.0)), GLMaterial(specular=(1, 1, 1, 1), shininess=5)
    amb, direct = light_terms_compiled(p, n, wo[7], light, mat)
    wide = np.zeros((500, 6), dtype=dtype)
    wide[:, ::2] = p
    for b_amb, b_direct in (
        light_terms_compiled(wide[:, ::2], n, wo[7], light, mat),  # not contiguous
        light_terms_compiled(p, n, np.broadcast_to(wo[7], p.shape), light, mat),  # stride-0 wo
        light_terms_compiled(p, n, np.tile(wo[7], (500, 1)), light, mat),  # per-point wo
    ):
        np.testing.assert_array_equal(b_amb, amb)
        np.testing.assert_array_equal(b_direct, direct)
    # A batch large enough for the thread pool gives the serial batch's values, point by point.
    big_amb, big_direct = light_terms_compiled(np.tile(p, (40, 1)), np.tile(n, (40, 1)), wo[7], light, mat)
    np.testing.assert_array_equal(big_amb, np.tile(amb, (40, 1)))
    np.testing.assert_array_equal(big_direct, np.tile(direct, (40, 1)))
    _compare(n, n, n, light, mat, dtype)  # the same memory as points, normals and wo
    amb0, direct0 = light_terms_compiled(np.empty((0, 3), dtype), np.empty((0, 3), dtype), wo[0], light, mat)
    assert amb0.shape == direct0.shape == (0, 3)


def test_misuse_fails_loudly():
    light, mat = GLLight(), GLMaterial()
    p = np.zeros((4, 3))
    z = (0.0, 0.0, 1.0)
    with pytest.raises(ValueError, match="points must have shape"):
        light_terms_compiled(np.zeros((4, 4)), p, z, light, mat)
    with pytest.raises(ValueError, match="points must have shape"):
        light_terms_compiled(np.zeros(3), np.zeros(3), z, light, mat)  # (3,): not (n, 3)
    with pytest.raises(ValueError, match="normals must have shape"):
        light_terms_compiled(p, np.zeros((2, 4, 3)), z, light, mat)
    with pytest.raises(ValueError, match="differ in shape"):
        light_terms_compiled(p, np.zeros((5, 3)), z, light, mat)
    for wo in (np.zeros((3, 3)), np.zeros((4, 2)), np.zeros(4), np.zeros((1, 3))):
        with pytest.raises(ValueError, match="wo must have shape"):
            light_terms_compiled(p, p, wo, light, mat)
    for key, bad in (("specular_method", "cook-torrance"), ("attenuation_method", "linear"), ("spot_method", "pbrt")):
        with pytest.raises(ValueError, match="unknown"):
            light_terms_compiled(p, p, z, light, mat, **{key: bad})


# ---------------------------------------------------------------------------------------
# lighting_compiled (every light at once) and shadowed_sum_compiled
# ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize("wo_from_rays", [False, True])
def test_lighting_compiled_is_the_sum_of_light_terms(dtype, wo_from_rays):
    """Rows, the normal sign and ray directions as wo: base + Σ ambient_l and each direct_l of the
    numpy light_terms at the same rounded inputs, light by light, in order."""
    from raylab.shading.kernels import lighting_compiled

    rng = np.random.default_rng(11)
    p, n, wo = (a.astype(np.float64) for a in _inputs(np.float64, seed=6, count=900))
    rows = rng.permutation(900)[:600]
    rows[:50] = rows[50:100]  # repeated rows are allowed
    normals = n[rows]
    sign = -1.0
    lights = [light for k, light in enumerate(_lights()) if k % 3 == 0]
    material = GLMaterial(ambient=(0.2, 0.4, 0.0, 1.0), diffuse=(0.8, 0.0, 0.6, 1.0),
                          specular=(0.5, 0.9, 0.0, 1.0), shininess=12.0)
    base_colour = np.array([0.05, 0.1, 0.0])
    if wo_from_rays:  # directions of any length (and a zero one): the viewer is -direction / |direction|
        rays = wo * rng.uniform(0.1, 10.0, (900, 1))
        rays[rows[0]] = 0.0
        length = np.linalg.norm(rays, axis=1, keepdims=True)
        wo_used = -np.divide(rays, length, out=np.zeros_like(rays), where=length > 0)[rows]
        wo_in = rays
    else:
        wo_used, wo_in = wo[rows], wo
    for methods in ({}, dict(specular_method="phong", attenuation_method="clamped-polynomial", spot_method="cone")):
        base, direct, lit = lighting_compiled(p, normals, wo_in, lights, material, base_colour, dtype=dtype,
                                              rows=rows, normal_sign=sign, wo_from_rays=wo_from_rays, **methods)
        assert base.dtype == np.float64 and direct.dtype == np.dtype(dtype)
        assert direct.shape == (len(lights), 600, 3) and lit.shape == (len(lights), 600)
        want_base = np.broadcast_to(base_colour, (600, 3)).copy()
        args = (p[rows].astype(dtype), (sign * normals).astype(dtype), wo_used.astype(dtype))
        for k, light in enumerate(lights):
            amb, want_direct = _reference(*args, light, material, **methods)
            want_base += amb
            np.testing.assert_allclose(direct[k], want_direct, **TOL[dtype])
            # the one compiled point function: bit for bit light_terms_compiled's values
            np.testing.assert_array_equal(direct[k], light_terms_compiled(*args, light, material, **methods)[1])
            np.testing.assert_array_equal(lit[k], (direct[k] > 0).any(axis=1))
        np.testing.assert_allclose(base, want_base, **TOL[dtype])
        assert lit.any() and not lit.all()


def test_lighting_compiled_shared_wo_no_lights_and_misuse():
    from raylab.shading.kernels import lighting_compiled

    p, n, wo = (a.astype(np.float64) for a in _inputs(np.float64, seed=7, count=50))
    light, mat = GLLight(position=(*LIGHT_AT, 1.0)), GLMaterial(specular=(1, 1, 1, 1), shininess=5)
    eye = np.array([0.0, 0.0, 1.0])
    _, direct, _ = lighting_compiled(p, n, eye, [light], mat, [0, 0, 0], dtype=np.float64)
    np.testing.assert_array_equal(direct[0], light_terms_compiled(p, n, eye, light, mat)[1])
    base, direct, lit = lighting_compiled(p, n, eye, [], mat, [0.25, 0.5, 1.0])
    assert np.all(base == [0.25, 0.5, 1.0]) and direct.shape == (0, 50, 3) and lit.shape == (0, 50)
    with pytest.raises(ValueError, match="rows must be indices"):
        lighting_compiled(p, n[:1], eye, [light], mat, [0, 0, 0], rows=[50])
    with pytest.raises(ValueError, match="normals must have shape"):
        lighting_compiled(p, n[:10], eye, [light], mat, [0, 0, 0])
    with pytest.raises(ValueError, match="wo must have shape"):
        lighting_compiled(p, n, wo[:10], [light], mat, [0, 0, 0])
    with pytest.raises(ValueError, match="dtype must be"):
        lighting_compiled(p, n, eye, [light], mat, [0, 0, 0], dtype=np.float16)



@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_lighting_groups_are_each_run_lit_alone(dtype):
    """lighting_compiled_groups over runs with their own material, base colour, normal sign and
    methods (an empty run among them) gives, run by run, lighting_compiled's values on that run
    alone, bit for bit; the run counts must add up to the rows."""
    from raylab.shading.kernels import LightingGroup, lighting_compiled, lighting_compiled_groups

    rng = np.random.default_rng(12)
    p, n, wo = (a.astype(np.float64) for a in _inputs(np.float64, seed=8, count=700))
    rows = rng.permutation(700)[:500]
    lights = [light for k, light in enumerate(_lights()) if k % 2 == 0]
    runs = [
        LightingGroup(200, GLMaterial(diffuse=(0.8, 0.1, 0.1, 1.0), specular=(0.5, 0.5, 0.5, 1.0), shininess=40.0),
                      (0.0, 0.05, 0.1)),
        LightingGroup(0, GLMaterial(), (1.0, 1.0, 1.0)),
        LightingGroup(150, GLMaterial(ambient=(0.3, 0.3, 0.0, 1.0), shininess=3.0), (0.2, 0.0, 0.0), -1.0,
                      "phong", "clamped-polynomial", "cone"),
        LightingGroup(150, GLMaterial(specular=(1.0, 1.0, 1.0, 1.0), shininess=128.0), (0.0, 0.0, 0.0), 1.0,
                      "blinn-phong", "inverse-square"),
    ]
    base, direct, lit = lighting_compiled_groups(p, n[rows], wo, lights, runs, dtype=dtype, rows=rows)
    lo = 0
    for run in runs:
        sl = slice(lo, lo + run.count)
        want = lighting_compiled(p, n[rows][sl], wo, lights, run.material, run.base, dtype=dtype, rows=rows[sl],
                                 normal_sign=run.normal_sign, specular_method=run.specular_method,
                                 attenuation_method=run.attenuation_method, spot_method=run.spot_method)
        for got, expected in zip((base[sl], direct[:, sl], lit[:, sl]), want):
            np.testing.assert_array_equal(got, expected)
        lo += run.count
    assert not np.array_equal(direct[:, :150], direct[:, 350:])  # the runs really differ (150 rows each)
    with pytest.raises(ValueError, match="add up"):
        lighting_compiled_groups(p, n[rows], wo, lights, runs[:2], dtype=dtype, rows=rows)

def test_shadowed_sum_by_hand():
    """clip(base + Σ v_l · direct_l, 0, 1) into out[rows]; v·direct rounded in float32 first."""
    from raylab.shading.kernels import shadowed_sum_compiled

    base = np.array([[0.1, 0.2, 0.3], [-0.5, 0.9, np.nan], [0.0, 0.0, 0.0]])
    direct = np.zeros((2, 3, 3), np.float32)
    direct[0] = [[0.1, 0.1, 0.1], [0.2, 0.2, 0.2], [0.3, 0.3, 0.3]]
    direct[1] = [[0.5, 0.5, 0.5], [0.25, 0.25, 0.25], [0.7, 0.7, 0.7]]
    vis = np.array([[1.0, 0.0, 1 / 3], [0.5, 1.0, 1.0]], np.float32)
    out = np.full((5, 3), -7.0)
    shadowed_sum_compiled(base, direct, vis, out, np.array([4, 0, 2]))
    f = np.float64
    first = [f(0.1) + f(np.float32(0.1)) + f(np.float32(0.25)), f(0.2) + f(np.float32(0.1)) + f(np.float32(0.25)),
             f(0.3) + f(np.float32(0.1)) + f(np.float32(0.25))]
    np.testing.assert_array_equal(out[4], first)
    assert out[0, 0] == 0.0 and out[0, 1] == 1.0 and np.isnan(out[0, 2])  # -0.25 -> 0, 1.15 -> 1, NaN stays
    third = f(np.float32(0.3) * np.float32(1 / 3)) + f(np.float32(0.7))  # the product in float32
    np.testing.assert_array_equal(out[2], [third] * 3)
    assert np.all(out[[1, 3]] == -7.0)  # other rows untouched
    with pytest.raises(ValueError, match="dtypes differ"):
        shadowed_sum_compiled(base, direct, vis.astype(np.float64), out, np.array([0, 1, 2]))


def test_refract_compiled_is_refract_bit_for_bit():
    """Random unit rays and normals from both sides, grazing rays (d·n = 0 exactly), and indices
    1 (no interface), inf, below and above 1 (total internal reflection both ways)."""
    from raylab.shading.kernels import refract_compiled
    from raylab.shading.transparency import refract

    rng = np.random.default_rng(12)
    m = 4000
    d = rng.normal(size=(m, 3))
    n = rng.normal(size=(m, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    d[:100] = [1.0, 0.0, 0.0]  # grazing: d · n = 0 exactly
    n[:100] = [0.0, 0.0, 1.0]
    eta = rng.choice([1.0, 1.5, 1 / 1.5, 2.42, 1 / 2.42, np.inf, 1.0 + 2**-40], size=m)
    want, want_tir = refract(d, n, eta)
    got, tir = refract_compiled(d, n, eta)
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(tir, want_tir)
    assert tir.any() and not tir.all()
    scalar, scalar_tir = refract_compiled(d, n, 1.33)  # one index for every row
    np.testing.assert_array_equal(scalar, refract(d, n, 1.33)[0])
    np.testing.assert_array_equal(scalar_tir, refract(d, n, 1.33)[1])
    with pytest.raises(ValueError, match="eta must be > 0"):
        refract_compiled(d, n, np.zeros(m))
    with pytest.raises(ValueError, match="same shape"):
        refract_compiled(d[:, :2], n, 1.5)
