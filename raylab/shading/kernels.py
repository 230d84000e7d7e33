"""The compiled execution of :func:`raylab.shading.opengl.light_terms` (numba), and of the
renderer's shadowed sum and Snell refraction.

One model, two executions: each model is stated once, in its module, as a numpy function and
as small scalar compiled functions beside it (:mod:`raylab.shading.registry` describes the
records); this module holds no model formula. It runs the models' scalar functions, in the
order and the dtype of the numpy statements, so the renderer does not pay numpy's
temporaries. Points go in blocks of ``_BLOCK`` (structure of arrays, in cache) through three
passes per light: geometry (``wi``, attenuation, the spot cosine, ``N·L``, the specular lobe's
cosine: no ``pow``, so LLVM vectorises it, and SIMD division and square root round exactly as
the scalar ones), the powers (the spot factor, then the specular value, one loop each: in float32
:mod:`raylab.fastpow`'s power, plain arithmetic, computed at every point and selected where it is
used, so these loops vectorise too; in float64 libm's ``pow``, only where its value is used), and
the terms. The passes reach each model through the registry's generated
dispatchers (``code`` -> the model's function), with the OpenGL defaults (code 0 of every
family) specialised. ``lighting_compiled`` runs every light of an object in one call;
``light_terms_compiled`` one light, blocks in parallel. Everything that does not depend on the
point is handed to the kernel: the light's own quantities (its position or direction, the unit
spot axis, ``cos(cutoff)``) as the light computed them once (``GLLight.constants``), and the
coefficients, the products ``a_cm·a_cli``, ``d_cm·d_cli``, ``s_cm·s_cli`` and a specular
model's normalisation factor, by the numpy functions themselves, once per light and material. ``tests/shading/test_shading_kernels.py`` checks the kernels against
:func:`~raylab.shading.opengl.light_terms` on random inputs and on every edge case;
``tests/shading/test_model_registry.py`` checks every registered model alone. Measured
figures: ``benchmarks/README.md`` (``bench_shading.py``).

Tolerance against the numpy statement: bit for bit but for the power. float32: the kernels'
power is within 0.5 ulp + 1e-6 ulp of the exact one (``tests/test_fastpow.py``), numpy's float32
``power`` within about 1.1 ulp, so a model's value agrees to 1 ulp (4 ulp for the normalised
lobes, whose factors multiply it; ``tests/shading/test_model_registry.py``) and the light terms
to relative 1e-5 (``tests/shading/test_shading_kernels.py``); float64: libm's ``pow`` against
numpy's, 1 ulp, relative 1e-12 for the terms.

Edge-case semantics are the house numerics' (:mod:`raylab.numerics`): the kernel applies the
limit direction once to the vectors that can be infinite (``n``, ``wo``, Phong's ``R``); the
others (``wi``, ``h``, the spot axis) are finite by construction, so their dot products are
plain sums, in numpy's order.

Numba pitfalls handled here: float32 stays float32 only if every constant is float32, so the
constants (0, 1 included) come from the ``prm`` array of the working dtype; ``error_model=
"numpy"`` so ``1 / 0`` gives ``inf`` instead of raising. The kernels called from Python are
compiled once per dtype and cached on disk, keyed on the registry's fingerprint (see
:mod:`raylab.shading.registry`: a model edited elsewhere recompiles them).
"""

from __future__ import annotations

import math
from functools import lru_cache
from typing import NamedTuple

import numpy as np

from raylab.fastpow import vectorised
from raylab.jit import njit, numba_module, prange
from raylab.numerics import JIT, float_dtype, limit_scalar, maximum_scalar, normalize_scalar
from raylab.numerics import JIT_PART, term_scalar
from raylab.shading.attenuation import ATTENUATION
from raylab.shading.diffuse import DIFFUSE
from raylab.shading.models import ambient
from raylab.shading.opengl import GLLight, GLMaterial
from raylab.shading.registry import fingerprint
from raylab.shading.specular import SPECULAR
from raylab.shading.spot import SPOT
from raylab.shading.transparency import check_eta

__all__ = [
    "FINGERPRINT",
    "SOA_BLOCK",
    "LightingGroup",
    "gather_run",
    "light_run",
    "light_terms_compiled",
    "lighting_compiled",
    "lighting_compiled_groups",
    "lighting_tables",
    "refract_compiled",
    "shadowed_sum_compiled",
    "shadowed_sum_row",
]

#: The registry's fingerprint: a closure variable of every cached kernel (its cache key).
FINGERPRINT = fingerprint(SPECULAR, ATTENUATION, SPOT)

# The models' scalar functions by code (the registry's generated dispatchers).
_specular_cosine = SPECULAR.dispatcher(
    "cosine", "n0, n1, n2, wx, wy, wz, v0, v1, v2, cos_theta_i, roughness, ior, extinction, zero, one")
_specular_value = SPECULAR.dispatcher("value", "c, cos_theta_i, shininess, factor, zero, one")
_attenuation = ATTENUATION.dispatcher("scalar", "d, kc, kl, kq, zero, one")
_spot = SPOT.dispatcher("scalar", "cos_gamma, exponent, cos_cutoff, not_a_spot, zero, one")
if (SPECULAR.code("blinn-phong"), ATTENUATION.code("opengl"), SPOT.code("opengl")) != (0, 0, 0):
    raise ImportError("the OpenGL defaults must be code 0 of their families (_light_block specialises them)")

# Layout of the per-call parameter vector ``prm`` (working dtype).
_ZERO, _ONE = 0, 1
_LIGHT = 2  # 2..4: light position (positional) or unit wi (directional)
_AXIS = 5  # 5..7: unit spot axis
_EXPONENT, _COS_CUTOFF = 8, 9
_KC, _KL, _KQ = 10, 11, 12
_SHININESS = 13
_CA, _CD, _CS = 14, 17, 20  # 3 each: a_cm·a_cli, d_cm·d_cli, s_cm·s_cli
_SPECULAR_FACTOR = 23  # the specular model's normalisation (1 if it has none)
_ROUGHNESS, _IOR, _EXTINCTION = 24, 25, 26  # a microfacet model's alpha and complex index (GLMaterial's)
_DIFFUSE_FACTOR = 27  # the diffuse model's factor of max(N·L, 0): 1 (OpenGL) or 1/pi (physical)
_NPRM = 28

#: Batches smaller than this run on one thread: waking the thread pool costs more than a small
#: batch (figures: benchmarks/README.md, "Shading").
_PARALLEL_FROM = 16384

#: Points per block of the structure-of-arrays passes (their scratch stays in the L1/L2 cache).
_BLOCK = 1024


@njit(**JIT_PART)
def _pass_geometry(px, py, pz, nx, ny, nz, vx, vy, vz, prm, directional, has_specular, spec_code, att_code,
                   w_att, w_gamma, w_cos_i, w_lobe, w_spec):
    """Pass 1, every point: attenuation, the spot cosine, N·L and the specular lobe's cosine.

    ``n`` and ``v`` come limited (``_pass_limits``, once per block for every light).

    No ``pow`` here, so LLVM vectorises the loop (IEEE division and square root are correctly
    rounded in SIMD too: the values are those of the scalar code, bit for bit).
    """
    zero = prm[_ZERO]
    one = prm[_ONE]
    lx, ly, lz = prm[_LIGHT], prm[_LIGHT + 1], prm[_LIGHT + 2]
    ax, ay, az = prm[_AXIS], prm[_AXIS + 1], prm[_AXIS + 2]
    kc, kl, kq = prm[_KC], prm[_KL], prm[_KQ]
    roughness, ior, extinction = prm[_ROUGHNESS], prm[_IOR], prm[_EXTINCTION]
    for i in range(px.shape[0]):
        # -- wi, d and attenuation
        if directional:
            wx, wy, wz = lx, ly, lz
            att = one
        else:
            wx, wy, wz, d = normalize_scalar(lx - px[i], ly - py[i], lz - pz[i], zero, one)
            att = _attenuation(att_code, abs(d), kc, kl, kq, zero, one)
        w_att[i] = att
        # -- the spot cosine, with wl = -wi (wl and the axis are finite: a plain sum)
        w_gamma[i] = -wx * ax + -wy * ay + -wz * az
        # -- Lambert and the specular lobe's cosine (its power only where the lobe is lit)
        n0, n1, n2 = nx[i], ny[i], nz[i]  # limited by _pass_limits
        cos_theta_i = n0 * wx + n1 * wy + n2 * wz  # n limited, wi finite
        w_cos_i[i] = cos_theta_i
        lobe = False
        cos_s = zero
        if has_specular and cos_theta_i > zero:  # else f_spec = 0, whatever the lobe (GL's f_i)
            lobe, cos_s = _specular_cosine(spec_code, n0, n1, n2, wx, wy, wz, vx[i], vy[i], vz[i], cos_theta_i,
                                           roughness, ior, extinction, zero, one)
        w_lobe[i] = lobe
        w_spec[i] = cos_s


@njit(**JIT_PART)
def _pass_spot(prm, spot_code, not_a_spot, w_att, w_gamma):
    """Pass 2a: the spot factor; leaves ``scale = att·spot`` in ``w_att``.

    In float32 the power is plain arithmetic (:mod:`raylab.fastpow`), computed at every point and
    selected inside the cone (the spot models' scalar functions), so the loop has no branch and
    LLVM vectorises it; in float64 (libm's ``pow``) it is computed inside the cone only.
    """
    zero = prm[_ZERO]
    one = prm[_ONE]
    exponent = prm[_EXPONENT]
    cos_cutoff = prm[_COS_CUTOFF]
    for i in range(w_att.shape[0]):
        spot = _spot(spot_code, w_gamma[i], exponent, cos_cutoff, not_a_spot, zero, one)
        w_att[i] = term_scalar(w_att[i], spot, zero)


@njit(**JIT_PART)
def _pass_specular(prm, spec_code, branch_free, w_att, w_cos_i, w_lobe, w_spec):
    """Pass 2b: the specular value, used only where the lobe is lit and ``att·spot != 0``; leaves
    ``f_spec`` in ``w_spec``.

    ``branch_free`` (a constant of the compiled loop) computes the value at every point and selects
    it: with one model's code and float32's plain-arithmetic power (:func:`raylab.fastpow.vectorised`)
    the loop then vectorises. Otherwise (a code known only at run time: the loop stays scalar
    anyway; float64's libm ``pow``) the value is computed only where it is used.
    """
    zero = prm[_ZERO]
    one = prm[_ONE]
    shininess = prm[_SHININESS]
    factor = prm[_SPECULAR_FACTOR]
    everywhere = branch_free and vectorised(one)
    for i in range(w_att.shape[0]):
        used = w_lobe[i] & (w_att[i] != zero)  # scale = 0: every term is 0, NaN included (term)
        f_spec = zero
        if everywhere or used:
            f_spec = _specular_value(spec_code, w_spec[i], w_cos_i[i], shininess, factor, zero, one)
        w_spec[i] = f_spec if used else zero


@njit(**JIT_PART)
def _pass_terms(prm, w_att, w_cos_i, w_spec, a0, a1, a2, d0, d1, d2):
    """Pass 3: the ambient (``a0``-``a2``) and diffuse + specular (``d0``-``d2``) terms, one
    contiguous row per channel (structure of arrays: LLVM vectorises the loop only when each
    output is a 1-d contiguous array; rows of a 2-d slice kept it scalar).

    ``scale = 0`` needs no branch: ``term(0, x) = 0`` for every ``x``, NaN included.
    """
    zero = prm[_ZERO]
    diffuse_factor = prm[_DIFFUSE_FACTOR]
    ca0, ca1, ca2 = prm[_CA], prm[_CA + 1], prm[_CA + 2]
    cd0, cd1, cd2 = prm[_CD], prm[_CD + 1], prm[_CD + 2]
    cs0, cs1, cs2 = prm[_CS], prm[_CS + 1], prm[_CS + 2]
    for i in range(w_att.shape[0]):
        scale = w_att[i]
        t_diffuse = term_scalar(scale, maximum_scalar(w_cos_i[i], zero) * diffuse_factor, zero)
        t_specular = term_scalar(scale, w_spec[i], zero)
        a0[i] = term_scalar(scale, ca0, zero)
        a1[i] = term_scalar(scale, ca1, zero)
        a2[i] = term_scalar(scale, ca2, zero)
        d0[i] = term_scalar(t_diffuse, cd0, zero) + term_scalar(t_specular, cs0, zero)
        d1[i] = term_scalar(t_diffuse, cd1, zero) + term_scalar(t_specular, cs1, zero)
        d2[i] = term_scalar(t_diffuse, cd2, zero) + term_scalar(t_specular, cs2, zero)


@njit(**JIT_PART)
def _pass_limits(soa, k, zero, one):
    """The normals (rows 3-5) and viewer directions (rows 6-8) of a block, limited in place
    (``numerics.limit_direction``): they are the same for every light, so once per block."""
    for i in range(k):
        soa[3, i], soa[4, i], soa[5, i] = limit_scalar(soa[3, i], soa[4, i], soa[5, i], zero, one)
        soa[6, i], soa[7, i], soa[8, i] = limit_scalar(soa[6, i], soa[7, i], soa[8, i], zero, one)


@njit(**JIT_PART)
def _light_block(soa, k, prm, flags, spec_code, att_code, spot_code, work, lit, terms):
    """One light at the first ``k`` points of a block: ``soa`` (9, block) rows p, n, wo (n and wo
    limited); ``work`` (4, block) and ``lit`` (1, block) scratch; ``terms`` (6, block) receives
    the ambient and direct terms (``_pass_terms``). The light's three passes (see the module)."""
    directional, spot180, has_specular = flags[0], flags[1], flags[2]
    if directional == 0 and has_specular == 1 and spec_code == 0 and att_code == 0:
        # the OpenGL defaults with a positional light: constant flags, so LLVM specialises the loop
        _pass_geometry(soa[0, :k], soa[1, :k], soa[2, :k], soa[3, :k], soa[4, :k], soa[5, :k], soa[6, :k],
                       soa[7, :k], soa[8, :k], prm, 0, 1, 0, 0,
                       work[0, :k], work[1, :k], work[2, :k], lit[0, :k], work[3, :k])
    else:
        _pass_geometry(soa[0, :k], soa[1, :k], soa[2, :k], soa[3, :k], soa[4, :k], soa[5, :k], soa[6, :k],
                       soa[7, :k], soa[8, :k], prm, directional, has_specular, spec_code, att_code,
                       work[0, :k], work[1, :k], work[2, :k], lit[0, :k], work[3, :k])
    # pass 2, with constants where they make the loop one model's, without branches (see the passes)
    if spot180 == 1:  # not a spot: the spot's power is dead code
        _pass_spot(prm, spot_code, True, work[0, :k], work[1, :k])
    else:
        _pass_spot(prm, spot_code, False, work[0, :k], work[1, :k])
    if spec_code == 0:  # OpenGL's Blinn-Phong
        _pass_specular(prm, 0, True, work[0, :k], work[2, :k], lit[0, :k], work[3, :k])
    else:
        _pass_specular(prm, spec_code, False, work[0, :k], work[2, :k], lit[0, :k], work[3, :k])
    _pass_terms(prm, work[0, :k], work[2, :k], work[3, :k], terms[0, :k], terms[1, :k], terms[2, :k], terms[3, :k],
                terms[4, :k], terms[5, :k])


@njit(**JIT_PART)
def _viewer_from_rays(d, soa, k):
    """``wo = −numerics.unit(d)`` in float64 (zero rows stay zero), rounded into rows 6-8 of
    ``soa`` as ``astype`` rounds; ``d`` (3, block) float64, one ray direction per column."""
    for i in range(k):
        x, y, z = d[0, i], d[1, i], d[2, i]
        length = math.sqrt(x * x + y * y + z * z)
        if not length > 0:
            length = 1.0
        soa[6, i] = -(x / length)
        soa[7, i] = -(y / length)
        soa[8, i] = -(z / length)




@njit(inline="always", **JIT_PART)
def gather_run(p, rows, lo, hi, wo, wo_rows, wo_step, wo_from_rays, soa, rays):
    """The points ``p[rows[i]]`` of a run ``lo:hi`` into rows 0-2 of ``soa`` (rounded to its dtype,
    as ``astype`` rounds) and their viewer directions ``wo[wo_rows[i] · wo_step]`` into rows 6-8,
    or into ``rays`` (float64, for :func:`viewer_from_rays`) when they are ray directions; the
    normals (rows 3-5) are the caller's."""
    for i in range(lo, hi):
        j = rows[i]
        s = i - lo
        soa[0, s] = p[j, 0]
        soa[1, s] = p[j, 1]
        soa[2, s] = p[j, 2]
        q = wo_rows[i] * wo_step
        if wo_from_rays:
            rays[0, s] = wo[q, 0]
            rays[1, s] = wo[q, 1]
            rays[2, s] = wo[q, 2]
        else:
            soa[6, s] = wo[q, 0]
            soa[7, s] = wo[q, 1]
            soa[8, s] = wo[q, 2]


@njit(inline="always", **JIT_PART)
def light_run(soa, rays, k, wo_from_rays, zero, one, prms, flags, codes, base, work, lit, terms, base_out, direct_out,
              lit_out, at):
    """Every light at a gathered run of ``k`` points (:func:`gather_run` and the normals in
    ``soa``): the viewer directions from the rays if need be, limited with the normals
    (``_pass_limits``), then each light's three passes (``_light_block``: ``prms[l]``,
    ``flags[l]``, the model ``codes``); rows ``at:at + k`` of ``base_out`` receive ``base`` plus
    the lights' ambient terms added in order in float64, of ``direct_out[l]`` each light's
    direct term, of ``lit_out[l]`` where it has a channel > 0."""
    if wo_from_rays:
        _viewer_from_rays(rays, soa, k)
    _pass_limits(soa, k, zero, one)
    for s in range(k):
        base_out[at + s, 0] = base[0]
        base_out[at + s, 1] = base[1]
        base_out[at + s, 2] = base[2]
    for li in range(prms.shape[0]):
        _light_block(soa, k, prms[li], flags[li], codes[0], codes[1], codes[2], work, lit, terms)
        for s in range(k):  # the lights added in order, in float64
            i = at + s
            base_out[i, 0] += terms[0, s]
            base_out[i, 1] += terms[1, s]
            base_out[i, 2] += terms[2, s]
            d0, d1, d2 = terms[3, s], terms[4, s], terms[5, s]
            direct_out[li, i, 0] = d0
            direct_out[li, i, 1] = d1
            direct_out[li, i, 2] = d2
            lit_out[li, i] = d0 > zero or d1 > zero or d2 > zero


def _cached_kernels(fingerprint):
    """The kernels called from Python, compiled with ``cache=True``; ``fingerprint`` (the
    registry's, :data:`FINGERPRINT`) is their closure variable, hence part of numba's cache key:
    they call models and numerics defined in other files, which numba's cache does not track.
    They reach the passes as module globals (a dispatcher in a closure would change the key
    in every process)."""
    @njit(parallel=True, **JIT)
    def light_terms_kernel(p, n, wo, wo_step, prm, flags, spec_code, att_code, spot_code, ambient_out, direct_out):
        """One light's ambient and diffuse + specular terms at every point, blocks in parallel."""
        fingerprint  # noqa: B018 - in the cache key (see _cached_kernels)
        m = p.shape[0]
        blocks = (m + _BLOCK - 1) // _BLOCK
        for b in prange(blocks):
            lo = b * _BLOCK
            hi = min(m, lo + _BLOCK)
            k = hi - lo
            soa = np.empty((9, _BLOCK), dtype=p.dtype)
            work = np.empty((4, _BLOCK), dtype=p.dtype)
            terms = np.empty((6, _BLOCK), dtype=p.dtype)
            lit = np.empty((1, _BLOCK), dtype=np.bool_)
            for i in range(lo, hi):
                j = i * wo_step
                soa[0, i - lo] = p[i, 0]
                soa[1, i - lo] = p[i, 1]
                soa[2, i - lo] = p[i, 2]
                soa[3, i - lo] = n[i, 0]
                soa[4, i - lo] = n[i, 1]
                soa[5, i - lo] = n[i, 2]
                soa[6, i - lo] = wo[j, 0]
                soa[7, i - lo] = wo[j, 1]
                soa[8, i - lo] = wo[j, 2]
            _pass_limits(soa, k, prm[_ZERO], prm[_ONE])
            _light_block(soa, k, prm, flags, spec_code, att_code, spot_code, work, lit, terms)
            for i in range(lo, hi):
                s = i - lo
                for c in range(3):
                    ambient_out[i, c] = terms[c, s]
                    direct_out[i, c] = terms[3 + c, s]

    @njit(**JIT)
    def lighting_kernel(p, rows, n, signs, wo, wo_step, wo_from_rays, prms, flags, codes, bases, bounds, soa, rays, work,
                         lit, terms, base_out, direct_out, lit_out):
        """``lighting_compiled_groups``' loop, group by group (rows ``bounds[g]:bounds[g + 1]``, with
        the group's light parameters ``prms[g]``, ``flags[g]``, model ``codes[g]``, base colour and
        normal sign) and block by block: the points are gathered and rounded to the working dtype (the
        dtype of ``soa``; storing rounds exactly as ``astype`` does), the viewer directions computed
        (``rays``: float64 scratch) and limited, then every light's three passes run on the block
        (see the module)."""
        fingerprint  # noqa: B018 - in the cache key (see _cached_kernels)
        zero = prms[0, 0, _ZERO]
        one = prms[0, 0, _ONE]
        for g in range(bounds.shape[0] - 1):
            sign = signs[g]
            for lo in range(bounds[g], bounds[g + 1], _BLOCK):
                hi = min(bounds[g + 1], lo + _BLOCK)
                gather_run(p, rows, lo, hi, wo, rows, wo_step, wo_from_rays, soa, rays)
                for i in range(lo, hi):
                    s = i - lo
                    soa[3, s] = sign * n[i, 0]
                    soa[4, s] = sign * n[i, 1]
                    soa[5, s] = sign * n[i, 2]
                light_run(soa, rays, hi - lo, wo_from_rays, zero, one, prms[g], flags[g], codes[g], bases[g], work,
                          lit, terms, base_out, direct_out, lit_out, lo)

    @njit(**JIT)
    def refract_kernel(d, n, eta, eta_step, out, tir):
        """``transparency.refract`` row by row, its operations in its order (see there)."""
        fingerprint  # noqa: B018 - in the cache key (see _cached_kernels)
        for i in range(d.shape[0]):
            e = eta[i * eta_step]
            d0, d1, d2 = d[i, 0], d[i, 1], d[i, 2]
            n0, n1, n2 = n[i, 0], n[i, 1], n[i, 2]
            d_dot_n = d0 * n0 + d1 * n1 + d2 * n2
            back = d_dot_n > 0.0
            if back:  # arriving from the back side: flip n, invert eta
                f0, f1, f2 = -n0, -n1, -n2
                eta_f = 1.0 / e
            else:
                f0, f1, f2 = n0, n1, n2
                eta_f = e
            cos_i = abs(d_dot_n)
            sin2_t = maximum_scalar(1.0 - cos_i * cos_i, 0.0) / (eta_f * eta_f)
            total = (sin2_t >= 1.0 and eta_f < 1.0) or eta_f == 0.0
            tir[i] = total
            if eta_f == 1.0:  # no interface
                out[i, 0], out[i, 1], out[i, 2] = d0, d1, d2
            elif total:  # the mirror direction
                k = 2.0 * d_dot_n
                out[i, 0], out[i, 1], out[i, 2] = d0 - k * n0, d1 - k * n1, d2 - k * n2
            else:
                cos_t = math.sqrt(maximum_scalar(1.0 - sin2_t, 0.0))
                inv_eta = 1.0 / eta_f
                k = inv_eta * cos_i - cos_t
                out[i, 0] = inv_eta * d0 + k * f0
                out[i, 1] = inv_eta * d1 + k * f1
                out[i, 2] = inv_eta * d2 + k * f2

    return light_terms_kernel, lighting_kernel, refract_kernel


_light_terms_kernel, _lighting_kernel, _refract_kernel = _cached_kernels(FINGERPRINT)


@lru_cache(maxsize=4096)  # a furnace of 512 lights asks for 512 per material and frame: keep them all
def _parameters(light: GLLight, material: GLMaterial, dtype: np.dtype, specular_method: str,
                diffuse_method: str = "lambert") -> tuple[np.ndarray, int, int, int]:
    """The per-light constants in ``dtype``: the light's own (``GLLight.constants``, computed once
    when the light was made) and the light-material products, by the numpy functions.

    Returns ``(prm, directional, not_a_spot, has_specular)``.
    """
    constants = light.constants(dtype)
    prm = np.zeros(_NPRM, dtype=dtype)
    prm[_ONE] = 1
    prm[_LIGHT:_LIGHT + 3] = constants.towards
    prm[_AXIS:_AXIS + 3] = constants.axis
    prm[_EXPONENT] = light.spot_exponent
    prm[_COS_CUTOFF] = constants.cos_cutoff
    prm[_KC] = light.constant_attenuation
    prm[_KL] = light.linear_attenuation
    prm[_KQ] = light.quadratic_attenuation
    prm[_SHININESS] = material.shininess
    factor = SPECULAR.get(specular_method).factor
    prm[_SPECULAR_FACTOR] = 1 if factor is None else factor(np.asarray(material.shininess, dtype=dtype))
    prm[_ROUGHNESS], prm[_IOR], prm[_EXTINCTION] = material.roughness, material.ior, material.extinction
    prm[_DIFFUSE_FACTOR] = DIFFUSE.get(diffuse_method).factor(dtype)
    for at, mat_c, light_c in ((_CA, material.ambient, light.ambient), (_CD, material.diffuse, light.diffuse),
                               (_CS, material.specular, light.specular)):
        prm[at:at + 3] = ambient(np.asarray(mat_c[:3], dtype=dtype), np.asarray(light_c[:3], dtype=dtype))
    prm.flags.writeable = False  # shared by every call through the cache; also the kernel's type
    has_specular = bool(np.any(prm[_CS:_CS + 3] != 0))
    return prm, int(light.is_directional), int(constants.not_a_spot), int(has_specular)


def _codes(specular_method: str, attenuation_method: str, spot_method: str) -> tuple[int, int, int]:
    """The kernels' codes of three model names (the registries' errors for unknown names)."""
    return SPECULAR.code(specular_method), ATTENUATION.code(attenuation_method), SPOT.code(spot_method)


def _readonly(a: np.ndarray) -> np.ndarray:
    """A read-only view (no copy): one compiled signature per dtype, writable or not."""
    v = a.view()
    v.flags.writeable = False
    return v


def _rows(name: str, x, dtype: np.dtype) -> np.ndarray:
    a = np.asarray(x)
    if a.ndim != 2 or a.shape[1] != 3:
        raise ValueError(f"{name} must have shape (n, 3), got {a.shape}")
    return _readonly(np.ascontiguousarray(a, dtype=dtype))


def light_terms_compiled(
    points,
    normals,
    wo,
    light: GLLight,
    material: GLMaterial,
    *,
    specular_method: str = "blinn-phong",
    attenuation_method: str = "opengl",
    spot_method: str = "opengl",
    diffuse_method: str = "lambert",
):
    """:func:`raylab.shading.opengl.light_terms`, compiled: one light's ambient and direct terms.

    Parameters
    ----------
    points : (n, 3) float32 or float64 array_like
        Surface points, in the frame of the light's ``position`` and ``spot_direction``.
    normals : (n, 3) float array_like
        Unit shading normals, same frame; used as given.
    wo : (n, 3) or (3,) float array_like
        Unit direction from each point to the viewer; a ``(3,)`` vector (or an ``(n, 3)``
        ``np.broadcast_to`` view of one) is shared by every point without being copied.
    light : GLLight
    material : GLMaterial
    specular_method, attenuation_method, spot_method, diffuse_method : str
        Names of the registries (``models.SPECULAR_METHODS``, ...), as in :func:`~raylab.shading.opengl.light_terms`.

    Returns
    -------
    ambient_rgb : (n, 3) ndarray
        ``att·spot·a_cli·a_cm``, as ``light_terms``' first term.
    direct_rgb : (n, 3) ndarray
        ``att·spot·(max(L·n, 0)·d_cli·d_cm + f_spec·s_cli·s_cm)``: ``light_terms``' diffuse
        plus specular terms (the part a shadow visibility multiplies).
        dtype: float32 if ``points``, ``normals`` and ``wo`` are all float32, else float64;
        the arithmetic is done in that dtype.

    Raises
    ------
    ValueError
        ``points`` or ``normals`` not of shape ``(n, 3)``, shapes that differ, ``wo`` neither
        ``(3,)`` nor ``(n, 3)``, or an unknown method.

    Notes
    -----
    The formulas, clamps and edge cases are those of ``light_terms`` (see its Notes and
    :mod:`raylab.shading.models`), evaluated in the same order, so the results agree to
    rounding (float64: relative 1e-12; float32: relative 1e-5, the power being the only
    operation whose two executions round differently: :mod:`raylab.fastpow`'s here, numpy's
    own there); the test suite checks it on random inputs and on every edge case. Inputs are read only; they may share memory. Batches of fewer than
    16,384 points run on one thread (the thread pool's wake-up costs more); larger ones on
    ``numba.get_num_threads()`` threads.

    References
    ----------
    OpenGL 2.1 specification §2.14.1 (Lighting Operation).

    Examples
    --------
    >>> amb, direct = light_terms_compiled([[0.0, 0.0, -5.0]], [[0.0, 0.0, 1.0]], [0.0, 0.0, 1.0],
    ...                                    GLLight(), GLMaterial())
    >>> direct.round(6).tolist()
    [[0.8, 0.8, 0.8]]
    """
    spec_code, att_code, spot_code = _codes(specular_method, attenuation_method, spot_method)
    dtype = float_dtype(points, normals, wo)
    p = _rows("points", points, dtype)
    n = _rows("normals", normals, dtype)
    if n.shape != p.shape:
        raise ValueError(f"normals {n.shape} and points {p.shape} differ in shape")
    w = np.asarray(wo)
    if w.ndim == 2 and w.shape == p.shape and w.shape[0] > 0 and w.strides[0] == 0:
        w = w[:1]  # a broadcast view of one direction
    elif w.shape == (3,):
        w = w.reshape(1, 3)
    elif w.shape != p.shape:
        raise ValueError(f"wo must have shape (3,) or {p.shape}, got {w.shape}")
    w = _readonly(np.ascontiguousarray(w, dtype=dtype))
    prm, directional, spot180, has_specular = _parameters(light, material, dtype, specular_method, diffuse_method)
    ambient_rgb = np.empty(p.shape, dtype=dtype)
    direct_rgb = np.empty(p.shape, dtype=dtype)
    if p.shape[0] == 0:
        return ambient_rgb, direct_rgb
    flags = np.array([directional, spot180, has_specular], dtype=np.int64)
    args = (p, n, w, int(w.shape[0] != 1), prm, flags, spec_code, att_code, spot_code, ambient_rgb, direct_rgb)
    numba = numba_module()
    threads = numba.get_num_threads()
    if p.shape[0] >= _PARALLEL_FROM or threads == 1:
        _light_terms_kernel(*args)
    else:  # waking the thread pool costs more than a small batch (ms when the other core is busy)
        numba.set_num_threads(1)
        try:
            _light_terms_kernel(*args)
        finally:
            numba.set_num_threads(threads)
    return ambient_rgb, direct_rgb


# ---------------------------------------------------------------------------------------
# Every light at once: the unshadowed sums the renderer needs per hit
# ---------------------------------------------------------------------------------------
@njit(**JIT)
def _indices_within(rows, n):
    """Every entry of ``rows`` in ``[0, n)`` (``rows.min()`` / ``max()`` hold the GIL)."""
    for i in range(rows.shape[0]):
        if rows[i] < 0 or rows[i] >= n:
            return False
    return True


class LightingGroup(NamedTuple):
    """One run of rows of :func:`lighting_compiled_groups`: ``count`` points lit with one
    material, base colour, normal sign and set of model methods."""

    count: int
    material: GLMaterial
    base: tuple
    normal_sign: float = 1.0
    specular_method: str = "blinn-phong"
    attenuation_method: str = "opengl"
    spot_method: str = "opengl"
    diffuse_method: str = "lambert"


def lighting_compiled(
    points,
    normals,
    wo,
    lights,
    material: GLMaterial,
    base,
    *,
    dtype=np.float32,
    rows=None,
    normal_sign: float = 1.0,
    wo_from_rays: bool = False,
    specular_method: str = "blinn-phong",
    attenuation_method: str = "opengl",
    spot_method: str = "opengl",
    diffuse_method: str = "lambert",
):
    """Every light's terms at once: what :func:`light_terms_compiled` gives light by light, summed.

    Parameters
    ----------
    points : (n, 3) float64 array
        Surface points; the points lit are ``points[rows]``.
    normals : (m, 3) float64 array
        Unit shading normals of the points lit (one row per entry of ``rows``), used as
        ``normal_sign · normals``.
    wo : (3,) or (n, 3) float64 array
        Unit direction to the viewer, shared or per point (indexed by ``rows`` like
        ``points``). With ``wo_from_rays``, ``wo`` holds the rays' directions instead and the
        viewer direction is ``−direction / |direction|`` (zero rows stay zero).
    lights : sequence of GLLight
    material : GLMaterial
    base : (3,) float64 array_like
        The light-independent colour, ``e_cm + a_cs·a_cm``.
    dtype : {np.float32, np.float64}
        The shading precision: points, normals and ``wo`` are rounded to it, as ``astype``
        does, and the light terms are evaluated in it.
    rows : (m,) int array, optional
        Rows of ``points`` (and of a per-point ``wo``) to light; all of them by default.
    normal_sign : float
        ``−1`` lights the back face (two-sided lighting).
    specular_method, attenuation_method, spot_method, diffuse_method : str
        As in :func:`~raylab.shading.opengl.light_terms`.

    Returns
    -------
    base_rgb : (m, 3) float64 ndarray
        ``base + Σ_l ambient_l``, the lights added in order.
    direct_rgb : (L, m, 3) ndarray of ``dtype``
        ``direct_l``, the part a shadow visibility multiplies.
    lit : (L, m) bool ndarray
        ``direct_l > 0`` in some channel: where a shadow ray can change the colour.

    Notes
    -----
    Each ``(ambient_l, direct_l)`` is ``light_terms_compiled``'s at the same rounded inputs:
    both kernels call one compiled point function, so the two agree bit for bit, and both
    agree with :func:`~raylab.shading.opengl.light_terms` to rounding (see the module).
    One thread: the renderer runs bands of rows in parallel.

    References
    ----------
    OpenGL 2.1 specification §2.14.1 (Lighting Operation).
    """
    m = (np.asarray(points).shape[0] if np.ndim(points) == 2 else 0) if rows is None else np.asarray(rows).size
    group = LightingGroup(m, material, tuple(np.asarray(base, dtype=np.float64).reshape(3)), normal_sign,
                          specular_method, attenuation_method, spot_method, diffuse_method)
    return lighting_compiled_groups(points, normals, wo, lights, [group], dtype=dtype, rows=rows,
                                    wo_from_rays=wo_from_rays)


def lighting_compiled_groups(points, normals, wo, lights, groups, *, dtype=np.float32, rows=None,
                             wo_from_rays: bool = False):
    """:func:`lighting_compiled` over consecutive runs of rows, each with its own material, base
    colour, normal sign and model methods (``groups``: :class:`LightingGroup`, counts summing to
    the rows), in one call: several objects' hits lit at once.

    The other parameters and the results are :func:`lighting_compiled`'s. Each run's values are
    bit for bit those of :func:`lighting_compiled` on that run alone (one kernel computes both).
    """
    dtype = np.dtype(dtype)
    if dtype not in (np.float32, np.float64):
        raise ValueError(f"dtype must be float32 or float64, got {dtype}")
    p = np.ascontiguousarray(points, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"points must have shape (n, 3), got {p.shape}")
    rows = np.arange(p.shape[0]) if rows is None else np.ascontiguousarray(rows, dtype=np.int64)
    if rows.ndim != 1 or not _indices_within(rows, p.shape[0]):
        raise ValueError(f"rows must be indices into the {p.shape[0]} points")
    n = np.ascontiguousarray(normals, dtype=np.float64)
    if n.shape != (rows.size, 3):
        raise ValueError(f"normals must have shape {(rows.size, 3)}, got {n.shape}")
    w = np.asarray(wo, dtype=np.float64)
    if w.shape == (3,):
        w, step = w.reshape(1, 3), 0
    elif w.shape == p.shape:
        step = 1
    else:
        raise ValueError(f"wo must have shape (3,) or {p.shape}, got {w.shape}")
    w = np.ascontiguousarray(w)
    groups = [LightingGroup(*g) for g in groups]
    counts = [int(g.count) for g in groups]
    if any(c < 0 for c in counts) or sum(counts) != rows.size:
        raise ValueError(f"group counts {counts} must be >= 0 and add up to the {rows.size} rows")
    lights = tuple(lights)
    prms, flags, codes, signs, bases = lighting_tables(lights, groups, dtype)
    m = rows.size
    base_rgb = np.empty((m, 3))
    direct_rgb = np.empty((len(lights), m, 3), dtype=dtype)
    lit = np.empty((len(lights), m), dtype=bool)
    bounds = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    if not lights:
        for g in range(len(groups)):
            base_rgb[bounds[g]:bounds[g + 1]] = bases[g]
        return base_rgb, direct_rgb, lit
    if m == 0:
        return base_rgb, direct_rgb, lit
    block = min(_BLOCK, m)
    _lighting_kernel(p, rows, n, signs, w, step, bool(wo_from_rays), prms, flags, codes, bases, bounds,
                     np.empty((9, block), dtype=dtype), np.empty((3, block)), np.empty((4, block), dtype=dtype),
                     np.empty((1, block), dtype=bool), np.empty((6, block), dtype=dtype), base_rgb, direct_rgb, lit)
    return base_rgb, direct_rgb, lit


def lighting_tables(lights, groups, dtype):
    """The kernels' constants of each group (:class:`LightingGroup`; its count is not read) and
    light, as :func:`lighting_compiled_groups` hands them to its kernel:
    ``(prms (G, L, NPRM) of dtype, flags (G, L, 3) int64, codes (G, 3) int64, signs (G,), bases (G, 3))``
    (the per-light parameters, the light's flags, the model codes, the normal sign, the base colour).
    The fused band pipeline (``raylab.render.fused``) builds them once per frame setup."""
    dtype = np.dtype(dtype)
    groups = [LightingGroup(*g) for g in groups]
    lights = tuple(lights)
    codes = np.array([_codes(g.specular_method, g.attenuation_method, g.spot_method) for g in groups],
                     dtype=np.int64).reshape(-1, 3)
    tables = [[_parameters(light, g.material, dtype, g.specular_method, g.diffuse_method) for light in lights]
              for g in groups]
    prms = np.array([[t[0] for t in table] for table in tables], dtype=dtype).reshape(len(groups), len(lights), _NPRM)
    flags = np.array([[t[1:] for t in table] for table in tables], dtype=np.int64).reshape(len(groups), len(lights), 3)
    signs = np.array([float(g.normal_sign) for g in groups])
    bases = np.array([np.asarray(g.base, dtype=np.float64).reshape(3) for g in groups]).reshape(-1, 3)
    return prms, flags, codes, signs, bases


#: The most points of one run of :func:`gather_run` and :func:`light_run` (the lighting kernel's
#: block; the fused band pipeline, ``raylab.render.fused``, sizes its scratch with it).
SOA_BLOCK = _BLOCK


@njit(inline="always", **JIT_PART)
def shadowed_sum_row(base, direct, visibility, i, column, out, r):
    """``out[r] = clip(base[i] + Σ_l direct[l, i] · visibility[l, column], 0, 1)``: one row of
    :func:`shadowed_sum_compiled` (the fused band pipeline, ``raylab.render.fused``, calls it
    with a block's visibility)."""
    for c in range(3):
        x = base[i, c]
        for li in range(direct.shape[0]):
            x = x + direct[li, i, c] * visibility[li, column]  # the product in the direct terms' dtype
        if x < 0.0:  # np.clip: NaN stays NaN
            x = 0.0
        elif x > 1.0:
            x = 1.0
        out[r, c] = x


@njit(**JIT)
def _shadowed_sum_kernel(base, direct, visibility, out, out_rows):
    """``out[out_rows[i]] = clip(base[i] + Σ_l direct[l, i] · visibility[l, i], 0, 1)``."""
    for i in range(base.shape[0]):
        shadowed_sum_row(base, direct, visibility, i, i, out, out_rows[i])


def shadowed_sum_compiled(base, direct, visibility, out, out_rows) -> None:
    """The lit colour ``clip(base + Σ_l v_l · direct_l, 0, 1)``, written to ``out[out_rows]``.

    Parameters
    ----------
    base : (m, 3) float64 array
        Light-independent colour plus every light's ambient term.
    direct : (L, m, 3) float32 or float64 array
        Each light's diffuse + specular term.
    visibility : (L, m) array of ``direct``'s dtype
        Each light's shadow visibility in [0, 1] (1 where not tested).
    out : (k, 3) float64 array
        Receives the colours (rows ``out_rows``).
    out_rows : (m,) int64 array

    Notes
    -----
    The sum of OpenGL 2.1 §2.14.1 with each light's direct part scaled by its visibility, then
    clamped to [0, 1] (§2.14.8). The arithmetic is the numpy statement's in
    ``raylab.render._shade_object``: ``v_l · direct_l`` in the direct terms' dtype, the sum in
    float64, the lights in order.
    """
    if direct.dtype != visibility.dtype or direct.shape[:2] != visibility.shape or direct.shape[1:] != base.shape:
        raise ValueError(f"shapes or dtypes differ: base {base.shape}, direct {direct.shape} {direct.dtype}, "
                         f"visibility {visibility.shape} {visibility.dtype}")
    if base.shape[0]:
        _shadowed_sum_kernel(np.ascontiguousarray(base), np.ascontiguousarray(direct),
                             np.ascontiguousarray(visibility), out, np.ascontiguousarray(out_rows, dtype=np.int64))


# ---------------------------------------------------------------------------------------
# Snell refraction
# ---------------------------------------------------------------------------------------
def refract_compiled(d, n, eta):
    """:func:`raylab.shading.transparency.refract` for (m, 3) float64 rows, compiled.

    Parameters
    ----------
    d, n : (m, 3) float64 arrays
        Unit incoming directions and unit normals.
    eta : float or (m,) float64 array
        Relative index ``n_back / n_front`` (> 0, ``inf`` allowed).

    Returns
    -------
    direction : (m, 3) float64 ndarray
    tir : (m,) bool ndarray
        As ``refract`` returns them, bit for bit (the same operations in the same order; tested).
    """
    d = np.ascontiguousarray(d, dtype=np.float64)
    n = np.ascontiguousarray(n, dtype=np.float64)
    if d.ndim != 2 or d.shape[1] != 3 or n.shape != d.shape:
        raise ValueError(f"d and n must have the same shape (m, 3), got {d.shape} and {n.shape}")
    e = np.ascontiguousarray(np.atleast_1d(np.asarray(eta, dtype=np.float64)))
    if e.shape not in ((1,), (d.shape[0],)):
        raise ValueError(f"eta must be a number or have shape ({d.shape[0]},), got {e.shape}")
    check_eta(e)
    out = np.empty_like(d)
    tir = np.empty(d.shape[0], dtype=bool)
    _refract_kernel(d, n, e, int(e.shape[0] != 1), out, tir)
    return out, tir
