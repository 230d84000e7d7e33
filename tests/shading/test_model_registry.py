"""The model registries (raylab.shading.registry): every name a scene config accepts for a model
has a numpy statement, a compiled execution, a row in the README's table of models, and the two
executions agree on random inputs with NaN, inf, zero-length and grazing cases planted in.

The compiled execution is the renderer's own kernel (``light_terms_compiled``) with the other
models of the equation set to exact identities (attenuation ``none`` = 1, spot cutoff 180 = 1,
unit colours, the other colours 0: every ``term(1, x)`` is ``x``), so what it returns is the
model's factor, computed by the model's scalar functions in the statement's order.

Tolerance, per kernel (:data:`ULPS`), NaN and inf always at the same places:

- attenuation, float32 and float64: **bit for bit** (no ``pow``; every operation is correctly
  rounded and done in the statement's order);
- specular and spot, float32 and float64: **1 ulp** where a power is taken, bit for bit
  elsewhere (NaN, inf, zeros, the masks). float32: the kernels take :mod:`raylab.fastpow`'s
  power (within 0.5 ulp + 1e-6 ulp of the exact power, tests/test_fastpow.py) and numpy's
  ``power`` is numpy's own SIMD loop (up to 1.14 ulp from the exact power, measured on 1M
  random bases at n = 1e4; within 1 ulp of fastpow on these inputs); float64: libm's ``pow``
  against numpy's loop. **4 ulp** for the normalised lobes, whose factor and ``N·L``
  multiply the power (each product rounds the power's 1-ulp difference again), plus 4 ulp of
  the power where it is subnormal (``factor · 4 · smallest subnormal``: a power of 1e-41 has
  few significant bits, which the factor, up to 1.6e3 at n = 1e4, scales up). And in float32
  the compiled powers are fastpow's bit for bit (:func:`test_the_compiled_float32_powers_are_fastpow_bit_for_bit`):
  every compiled path runs the one statement.
- the microfacet lobe (``ggx``) and the diffuse models: **bit for bit** (no ``pow``: square
  roots, divisions and products, each correctly rounded, in the statement's order), GGX over
  four materials (a dielectric with the roughness of the exponent, an index below 1, a metal, a
  perfect conductor) and five exponents.
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from raylab import config, fastpow, numerics
from raylab.shading import models
from raylab.shading.attenuation import ATTENUATION
from raylab.shading.diffuse import DIFFUSE
from raylab.shading.kernels import light_terms_compiled
from raylab.shading.opengl import GLLight, GLMaterial
from raylab.shading.specular import SPECULAR
from raylab.shading.specular.blinn_phong import half_vector_cosine
from raylab.shading.spot import SPOT

ROOT = Path(__file__).resolve().parents[2]
FAMILIES = {"specular": SPECULAR, "attenuation": ATTENUATION, "spot": SPOT, "diffuse": DIFFUSE}
NAMES = [(kind, name) for kind, family in FAMILIES.items() for name in family.names]
DTYPES = (np.float32, np.float64)
ORIGIN_LIGHT = dict(position=(0.0, 0.0, 0.0, 1.0), ambient=(0.0, 0.0, 0.0, 1.0), diffuse=(0.0, 0.0, 0.0, 1.0),
                    specular=(0.0, 0.0, 0.0, 1.0))
BLACK = dict(ambient=(0.0, 0.0, 0.0, 1.0), diffuse=(0.0, 0.0, 0.0, 1.0), specular=(0.0, 0.0, 0.0, 1.0))
WHITE = (1.0, 1.0, 1.0, 1.0)


def _docs_rows():
    """The README's table of models: {name: [(formula, function), ...]} for every row with a name
    (``opengl`` names an attenuation and a spot model)."""
    text = (ROOT / "README.md").read_text()
    table = text[text.index("## The models"):]
    rows = {}
    for line in table.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 4 and cells[1].startswith("`"):
            for name in re.findall(r"`([^`]+)`", cells[1]):
                rows.setdefault(name, []).append((cells[2], cells[3]))
    return rows


# ----------------------------------------------------------------------------- every name
def test_the_config_accepts_exactly_the_registered_names():
    assert config.SPECULAR_CHOICES == SPECULAR.names
    assert config.ATTENUATION_CHOICES == ATTENUATION.names
    assert config.SPOT_CHOICES == SPOT.names
    assert config.DIFFUSE_CHOICES == DIFFUSE.names == ("lambert", "lambert-physical")
    assert {"blinn-phong-normalized", "blinn-phong-normalized-approx", "phong-normalized", "ggx"} <= set(SPECULAR.names)
    assert (SPECULAR.names[0], ATTENUATION.names[0], SPOT.names[0]) == ("blinn-phong", "opengl", "opengl")


@pytest.mark.parametrize("kind, name", NAMES)
def test_every_name_is_accepted_by_a_scene(kind, name):
    data = {"light_model": {kind: name}, "objects": [{"shape": {"type": "sphere"}, "lighting": {kind: name}}]}
    scene = config.scene_from_dict(data, source="registry")
    assert getattr(scene.light_model, kind) == name
    assert getattr(scene.objects[0], kind) == name
    with pytest.raises(config.ConfigError, match=f"objects\\[0\\].lighting.{kind}"):
        config.scene_from_dict({"objects": [{"shape": {"type": "sphere"}, "lighting": {kind: name + "-x"}}]},
                               source="registry")


@pytest.mark.parametrize("kind, name", NAMES)
def test_every_name_has_a_numpy_statement_a_compiled_execution_and_a_docs_row(kind, name):
    family = FAMILIES[kind]
    model = family.get(name)
    # the numpy statement: public, importable from models, and what the method tables dispatch to
    assert getattr(models, model.numpy.__name__) is model.numpy
    assert model.numpy.__name__ in models.__all__
    assert getattr(models, f"{kind.upper()}_METHODS")[name] is model.numpy
    assert model.numpy.__doc__ and "Examples" in model.numpy.__doc__
    # the compiled execution: scalar numba functions, reached by code (a diffuse model is a
    # factor the kernels' terms pass multiplies by: test_diffuse_statement_and_kernel_agree)
    scalars = {"specular": ("cosine", "value"), "diffuse": ()}.get(kind, ("scalar",))
    for attribute in scalars:
        assert hasattr(getattr(model, attribute), "py_func"), f"{name}.{attribute} is not compiled"
    assert family.code(name) == family.names.index(name)
    # the docs row
    rows = _docs_rows()
    assert name in rows, f"README's table of models has no row for {kind} {name!r}"
    assert (model.formula, f"`{model.function}`") in rows[name], family.docs_row(model)


def test_unknown_names_are_refused_naming_the_known_ones():
    for kind, family in FAMILIES.items():
        with pytest.raises(ValueError, match=f"unknown {kind} method 'x'; expected one of '{family.names[0]}'"):
            family.get("x")
    with pytest.raises(ValueError, match="blinn-phong-normalized"):
        models.specular([0, 0, 1], [0, 0, 1], [0, 0, 1], 1.0, method="x")


def test_the_fingerprint_covers_every_model_module():
    files = {p.name for p in SPECULAR.sources()}
    assert {"blinn_phong.py", "phong.py", "blinn_phong_normalized.py", "blinn_phong_normalized_approx.py",
            "phong_normalized.py", "ggx.py", "registry.py"} <= files
    assert {p.name for p in SPOT.sources()} >= {"spot.py"}


# ----------------------------------------------------------------------------- the two executions
def _directions(rng, count, dtype):
    """Random directions with the special ones planted in: zero, NaN, ±inf, huge and tiny."""
    v = rng.normal(size=(count, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    specials = np.array([[0, 0, 0], [np.nan, 0, 1], [np.inf, 0, 0], [-np.inf, np.inf, 0], [0, 0, -np.inf],
                         [1e30, -1e30, 0], [1e-30, 0, 1e-30], [0, 0, 1], [0, 0, -1], [1, 0, 0]], dtype=float)
    v[:len(specials)] = specials
    return v.astype(dtype)


#: Largest difference allowed between the two executions, in units in the last place.
ULPS = {"attenuation": 0, "spot": 1, "specular": 1, "specular, normalised": 4, "specular, microfacet": 0}


def _same(a, b, ulps, atol=0.0):
    """``a`` and ``b`` equal within ``ulps`` units in the last place (plus ``atol``); NaN and ±inf
    at the same places."""
    assert a.dtype == b.dtype
    np.testing.assert_array_equal(np.isnan(a), np.isnan(b))
    np.testing.assert_array_equal(np.isinf(a), np.isinf(b))
    np.testing.assert_array_equal(a[np.isinf(a)], b[np.isinf(b)])
    finite = np.isfinite(a)
    gap = np.maximum(np.abs(a[finite].astype(np.float64) - b[finite]) - atol, 0.0)
    ulp = np.spacing(np.maximum(np.abs(a[finite]), np.abs(b[finite])))
    worst = float(np.max(gap / ulp, initial=0.0))
    assert worst <= ulps, f"{worst} ulp apart (allowed {ulps})"


def _wi(points):
    """The direction to the origin light, as both executions compute it."""
    return numerics.normalize(-points)


def _points_around_the_light(rng, count, dtype):
    """Points at random directions and distances 0.1..100 from a light at the origin (the first
    ten along the planted special directions, made finite), the first one at the light itself."""
    wi = _directions(rng, count, np.float64)
    wi[:10] = np.nan_to_num(wi[:10], posinf=1.0, neginf=-1.0)  # finite: the light is at a finite distance
    points = (-wi * rng.uniform(0.1, 100.0, (count, 1))).astype(dtype)
    points[0] = 0  # at the light: wi = 0
    return points


@pytest.mark.parametrize("dtype", DTYPES)
@pytest.mark.parametrize("name", SPECULAR.names)
def test_specular_statement_and_kernel_agree(name, dtype):
    rng = np.random.default_rng(15)
    count = 4000
    points = _points_around_the_light(rng, count, dtype)
    ns = _directions(rng, count, dtype)
    wo = _directions(np.random.default_rng(16), count, dtype)
    wi_d, _ = _wi(points)
    k = count // 8
    ns[k:2 * k] = np.cross(wi_d[k:2 * k], rng.normal(size=(k, 3))).astype(dtype)  # grazing: ns·wi = 0 (about)
    ns[2 * k] = (0, 0, 1)
    points[2 * k] = (-3, 0, 0)  # ns·wi = 0 exactly
    wo[3 * k:4 * k] = -wi_d[3 * k:4 * k]  # wi + wo = 0: h undefined
    ns[4 * k:5 * k] = wi_d[4 * k:5 * k]  # normal incidence: cos = 1 (or an ulp above)
    wo[4 * k:5 * k] = wi_d[4 * k:5 * k]
    light = GLLight(**{**ORIGIN_LIGHT, "specular": WHITE})
    model = SPECULAR.get(name)
    # a microfacet model's material parameters: roughness from the exponent, a smooth dielectric,
    # an index below 1 (total internal reflection in F), a metal, a perfect conductor
    materials = [{}] if not model.parameters else [
        {"ior": 1.5}, {"roughness": 0.02, "ior": 0.7}, {"roughness": 0.35, "ior": 0.2, "extinction": 3.0},
        {"roughness": 1.0, "ior": 1.5, "extinction": np.inf}]
    for shininess in (0.0, 1.0, 7.5, 128.0, 1e4):
        for extra in materials:
            material = GLMaterial(**{**BLACK, "specular": WHITE}, shininess=shininess, **extra)
            _, direct = light_terms_compiled(points, ns, wo, light, material, specular_method=name,
                                             attenuation_method="none")
            parameters = {k: dtype(getattr(material, k)) for k in model.parameters}
            expected = model.numpy(ns, wi_d, wo, dtype(shininess), **parameters)
            assert direct.dtype == expected.dtype == dtype
            if model.parameters:
                ulps, atol = ULPS["specular, microfacet"], 0.0
                assert np.count_nonzero(expected) > count // 4  # the lobe is lit: the test compares values
            elif model.factor is None:
                ulps, atol = ULPS["specular"], 0.0
            else:
                ulps = ULPS["specular, normalised"]
                atol = ulps * float(model.factor(np.asarray(shininess, dtype))) * np.finfo(dtype).smallest_subnormal
            for c in range(3):
                _same(direct[:, c], expected, ulps, atol)


def test_the_compiled_float32_powers_are_fastpow_bit_for_bit():
    """Blinn-Phong's value and OpenGL's spot factor from the kernel equal
    ``fastpow.pow_float32`` of the numpy statement's own cosines (clamped by the house rule)
    bit for bit: the kernels call that one power, nothing else."""
    dtype = np.float32
    rng = np.random.default_rng(17)
    count = 3000
    points = _points_around_the_light(rng, count, dtype)[10:]
    ns = _directions(rng, count, dtype)[10:]
    wo = _directions(np.random.default_rng(18), count, dtype)[10:]
    wi, _ = _wi(points)
    ns[:200] = wi[:200]  # normal incidence: cosines of 1 and an ulp or two above
    wo[:200] = wi[:200]
    limit = dtype(1 + numerics.UNIT_ROUNDING_EPS * np.finfo(dtype).eps)
    clamp = lambda c: np.where((c > 1) & (c <= limit), dtype(1), c)  # noqa: E731 - numerics.pow_clamped's rule
    for shininess in (0.0, 7.5, 128.0, 1e4):
        material = GLMaterial(**{**BLACK, "specular": WHITE}, shininess=shininess)
        _, direct = light_terms_compiled(points, ns, wo, GLLight(**{**ORIGIN_LIGHT, "specular": WHITE}), material,
                                         attenuation_method="none")
        cos_i = numerics.dot(ns, wi)  # the kernel's order: x + y + z
        defined, c = half_vector_cosine(ns, wi, wo, cos_i)
        lit = defined & (cos_i > 0)
        assert np.count_nonzero(lit) > count // 3 and np.count_nonzero(c[lit] > 1) > 0
        expected = np.where(lit, fastpow.pow_float32_array(clamp(c), shininess), dtype(0))
        np.testing.assert_array_equal(direct[:, 1], expected)
    for exponent in (2.0, 37.5, 128.0):
        light = GLLight(**{**ORIGIN_LIGHT, "ambient": WHITE}, spot_direction=(1, -1, -2), spot_exponent=exponent,
                        spot_cutoff_deg=60.0)
        amb, _ = light_terms_compiled(points, ns, ns[0], light, GLMaterial(**{**BLACK, "ambient": WHITE}),
                                      attenuation_method="none")
        constants = light.constants(dtype)
        cos_gamma = numerics.dot(-wi, constants.axis)
        inside = cos_gamma >= constants.cos_cutoff
        assert 0 < np.count_nonzero(inside) < count
        expected = np.where(inside, fastpow.pow_float32_array(clamp(np.maximum(cos_gamma, 0)), exponent), dtype(0))
        np.testing.assert_array_equal(amb[:, 0], expected)


@pytest.mark.parametrize("dtype", DTYPES)
@pytest.mark.parametrize("name", ATTENUATION.names)
def test_attenuation_statement_and_kernel_agree(name, dtype):
    rng = np.random.default_rng(7)
    count = 2000
    points = (_directions(rng, count, np.float64) * 10.0 ** rng.uniform(-20, 20, (count, 1))).astype(dtype)
    points[:3] = ((0, 0, 0), (np.inf, 1, 0), (np.nan, 0, 0))  # d = 0, inf, NaN
    ns = np.broadcast_to(np.asarray((0, 0, 1), dtype), points.shape)
    _, d = _wi(points)
    light_ambient = dict(ORIGIN_LIGHT, ambient=WHITE)
    material = GLMaterial(**{**BLACK, "ambient": WHITE})
    for kc, kl, kq in ((1.0, 0.0, 0.0), (0.0, 0.0, 1.0), (0.5, 0.25, 0.125), (0.0, 1.0, 0.0), (2.0, 0.0, 3.0)):
        light = GLLight(**light_ambient, constant_attenuation=kc, linear_attenuation=kl, quadratic_attenuation=kq)
        amb, _ = light_terms_compiled(points, ns, ns[0], light, material, attenuation_method=name)
        expected = models.attenuation(d, method=name, constant=dtype(kc), linear=dtype(kl), quadratic=dtype(kq))
        assert expected.dtype == dtype
        for c in range(3):
            _same(amb[:, c], expected, ULPS["attenuation"])


@pytest.mark.parametrize("dtype", DTYPES)
@pytest.mark.parametrize("name", SPOT.names)
def test_spot_statement_and_kernel_agree(name, dtype):
    rng = np.random.default_rng(3)
    count = 2000
    points = (_directions(rng, count, np.float64) * rng.uniform(0.5, 5.0, (count, 1))).astype(dtype)
    points[:3] = ((0, 0, 0), (1, 0, 0), (0, 0, -2))  # at the light; on the 90° boundary; on the axis
    points[3:500, 2] = 0  # in the plane of a 90° cutoff: cos γ = 0 exactly
    ns = np.broadcast_to(np.asarray((0, 0, 1), dtype), points.shape)
    wi, _ = _wi(points)
    material = GLMaterial(**{**BLACK, "ambient": WHITE})
    for axis, exponent, cutoff in (((0, 0, -1), 0.0, 90.0), ((0, 0, -1), 128.0, 90.0), ((0, 0, -1), 2.0, 0.0),
                                   ((0, 0, -3), 1.5, 45.0), ((1, -1, -2), 8.0, 30.0), ((0, 0, -1), 4.0, 180.0)):
        light = GLLight(**{**ORIGIN_LIGHT, "ambient": WHITE}, spot_direction=axis, spot_exponent=exponent,
                        spot_cutoff_deg=cutoff)
        amb, _ = light_terms_compiled(points, ns, ns[0], light, material, attenuation_method="none",
                                      spot_method=name)
        expected = models.spot(-wi, np.asarray(axis, dtype), dtype(exponent), dtype(cutoff), method=name)
        assert expected.dtype == dtype
        for c in range(3):
            _same(amb[:, c], expected, ULPS["spot"])


@pytest.mark.parametrize("dtype", DTYPES)
@pytest.mark.parametrize("name", DIFFUSE.names)
def test_diffuse_statement_and_kernel_agree(name, dtype):
    """Bit for bit (one multiplication by the factor, after the same clamp), NaN at the same places."""
    rng = np.random.default_rng(11)
    count = 2000
    points = _points_around_the_light(rng, count, dtype)
    ns = _directions(rng, count, dtype)
    wi_d, _ = _wi(points)
    light = GLLight(**{**ORIGIN_LIGHT, "diffuse": WHITE})
    material = GLMaterial(**{**BLACK, "diffuse": WHITE})
    _, direct = light_terms_compiled(points, ns, ns[0], light, material, attenuation_method="none",
                                     diffuse_method=name)
    expected = models.diffuse(ns, wi_d, method=name)
    assert expected.dtype == dtype
    for c in range(3):
        _same(direct[:, c], expected, 0)
    lit = (expected > 0) & (np.arange(count) >= 10)  # the random unit rows (not the planted specials)
    np.testing.assert_allclose(expected[lit] / np.maximum(np.sum(ns * wi_d, axis=-1), 0)[lit],
                               1.0 if name == "lambert" else 1 / np.pi, rtol=4 * np.finfo(dtype).eps)


def test_the_cached_kernels_are_keyed_on_the_fingerprint(monkeypatch):
    """numba keys a cached kernel on its closure: the fingerprint is the kernels' only closure
    variable, and it changes when a model's source does (a stale kernel is never loaded)."""
    from raylab.shading import kernels, registry

    for kernel in (kernels._light_terms_kernel, kernels._lighting_kernel, kernels._refract_kernel):
        assert [cell.cell_contents for cell in kernel.py_func.__closure__] == [kernels.FINGERPRINT]
    assert registry.fingerprint(SPECULAR, ATTENUATION, SPOT) == kernels.FINGERPRINT
    read = Path.read_bytes
    monkeypatch.setattr(Path, "read_bytes", lambda self: read(self) + (b"#" if self.name == "phong.py" else b""))
    assert registry.fingerprint(SPECULAR, ATTENUATION, SPOT) != kernels.FINGERPRINT


@pytest.mark.parametrize("name, good, bad", [
    ("spot_exponent", (0.0, 128.0), (-1.0, 128.5, np.nan)),
    ("spot_cutoff_deg", (0.0, 90.0, 180.0), (-1.0, 90.5, 179.0, np.inf)),
    ("constant_attenuation", (0.0, 1e30), (-1e-9, np.inf)),
    ("shininess", (0.0, 1000.0), (-3.0, np.inf, np.nan)),
])
def test_the_parameter_rules_are_the_registries_and_gl_records_obey_them(name, good, bad):
    family = next(f for f in FAMILIES.values() if name in f.parameters)
    record = GLMaterial if name == "shininess" else GLLight
    for value in good:
        assert family.parameters[name].accepts(value)
        assert getattr(record(**{name: value}), name) == value
    for value in bad:
        assert not family.parameters[name].accepts(value)
        with pytest.raises(ValueError, match=f"{name} must {re.escape(family.parameters[name].describe())}"):
            record(**{name: value})
