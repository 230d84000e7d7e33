"""raylab.fastpow: the kernels' float32 power against numpy's float64 power (the exact value to
float64's rounding, about 1e-16, far below float32's ulp), on seeded random inputs and on every
edge the models reach.

Tolerance (the module's claim): **within 0.5 ulp + 1e-6 ulp of the exact power** (float32 ulp of
the exact value; a subnormal's ulp is 2^-149), i.e. correctly rounded except within 1e-6 ulp of
a rounding boundary, for bases in [0, 1] and a little above, exponents 0 to 1e4. The edge cases
are exact, with the values worked by hand from C99's ``pow`` (F.9.4.4) and GL's ``0^0 = 1``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from raylab.fastpow import pow_float32_array, pow_scalar, vectorised
from raylab.numerics import pow_clamped_scalar

SUBNORMAL = float(np.finfo(np.float32).smallest_subnormal)  # 2^-149
EXCESS = 1e-6  # ulp allowed beyond the correctly rounded 0.5


def _ulps_from_exact(got, x, n):
    """``|got − x^n| / ulp(x^n)`` with ``x^n`` numpy's float64 power of the float32 inputs."""
    with np.errstate(over="ignore", invalid="ignore"):  # 2^1e4 is inf in float64 too (and inf - inf)
        exact = np.power(x.astype(np.float64), n.astype(np.float64))
        _, e = np.frexp(exact)
        ulp = np.maximum(np.ldexp(1.0, e - 24), SUBNORMAL)  # float32's ulp at |exact|, subnormals' 2^-149
        return np.abs(got.astype(np.float64) - exact) / ulp, exact


def _random_pairs(seed, count):
    rng = np.random.default_rng(seed)
    x = rng.uniform(0.0, 1.0, count)
    x[: count // 8] = 1.0 - rng.uniform(0.0, 1e-3, count // 8)  # the highlight's cosines, near 1
    x[count // 8: count // 4] = 10.0 ** rng.uniform(-45.0, -30.0, count // 8)  # float32 subnormals and tiny
    x[count // 4: count // 4 + count // 16] = rng.uniform(1.0, 2.0, count // 16)  # non-unit normals
    n = rng.uniform(0.0, 130.0, count)  # GL's range and past it
    n[: count // 16] = rng.uniform(128.0, 1e4, count // 16)
    n[count // 16: count // 8] = rng.integers(0, 129, count // 16)  # integer exponents
    n[count // 4: count // 4 + count // 32] = rng.uniform(128.0, 1e4, count // 32)  # bases above 1: overflow
    return x.astype(np.float32), n.astype(np.float32)


def test_random_bases_and_exponents_are_within_half_an_ulp_of_the_exact_power():
    x, n = _random_pairs(seed=20, count=400_000)
    got = pow_float32_array(x, n)
    ulps, exact = _ulps_from_exact(got, x, n)
    assert got.dtype == np.float32
    finite = exact <= float(np.finfo(np.float32).max)
    assert float(ulps[finite].max()) <= 0.5 + EXCESS, f"{ulps[finite].max()} ulp"
    overflow = exact > 3.41e38  # past float32's largest value and its rounding boundary (3.4028236e38)
    assert np.isinf(got[overflow]).all()
    # the inputs reach what they are meant to: normal results, subnormal ones, 0 and overflow
    assert np.count_nonzero((exact > 0) & (exact < 2.0**-126)) > 1000
    assert np.count_nonzero(exact == 0) > 1000 and np.count_nonzero(overflow) > 100


def test_float32_bases_to_the_first_power_are_themselves_and_squares_are_rounded_products():
    rng = np.random.default_rng(21)
    x = np.concatenate([rng.uniform(0, 1, 50_000), 10.0 ** rng.uniform(-45, -38, 5_000)]).astype(np.float32)
    np.testing.assert_array_equal(pow_float32_array(x, 1.0), x)
    square = (x.astype(np.float64) ** 2).astype(np.float32)  # exact in float64, rounded once
    np.testing.assert_array_equal(pow_float32_array(x, 2.0), square)


INF, NAN = math.inf, math.nan
#: (x, n, x^n) by C99's pow (Annex F.9.4.4), numpy's power, and GL's 0^0 = 1.
EDGES = [
    (0.0, 0.0, 1.0), (0.0, 1.0, 0.0), (0.0, 0.01, 0.0), (0.0, 128.0, 0.0), (0.0, -1.0, INF), (-0.0, 2.0, 0.0),
    (1.0, 0.0, 1.0), (1.0, 0.5, 1.0), (1.0, 128.0, 1.0), (1.0, 1e4, 1.0), (1.0, INF, 1.0), (1.0, NAN, 1.0),
    (0.5, 0.0, 1.0), (NAN, 0.0, 1.0), (INF, 0.0, 1.0), (SUBNORMAL, 0.0, 1.0),
    (0.25, 0.5, 0.5), (0.5, 2.0, 0.25), (0.5, 128.0, 2.0**-128), (0.5, 140.0, 2.0**-140), (0.5, 149.0, SUBNORMAL),
    (0.5, 150.0, 0.0),  # 2^-150: half the smallest subnormal, rounded to even
    (0.5, 149.5, SUBNORMAL),  # 0.71 of it: rounds up
    (SUBNORMAL, 1.0, SUBNORMAL), (SUBNORMAL, 0.5, 2.0**-74.5), (2.0**-140, 0.25, 2.0**-35), (SUBNORMAL, 2.0, 0.0),
    (2.0, 127.0, 2.0**127), (2.0, 128.0, INF), (1.5, 1e4, INF), (0.75, 300.0, 0.75**300),
    (INF, 0.5, INF), (INF, -1.0, 0.0),
    (0.5, INF, 0.0), (2.0, INF, INF), (0.5, -INF, INF), (0.0, INF, 0.0),
    (NAN, 1.0, NAN), (NAN, 128.0, NAN), (0.5, NAN, NAN), (0.0, NAN, NAN), (NAN, NAN, NAN),
    (-0.5, 2.0, NAN), (-1.0, 0.5, NAN), (-INF, 1.0, NAN),  # outside the models' domain: NaN, never a value
]


@pytest.mark.parametrize("x, n, expected", EDGES)
def test_edge_cases_are_exact(x, n, expected):
    got = pow_float32_array(np.float32(x), np.float32(n))
    want = np.float32(expected)
    if np.isnan(want):
        assert np.isnan(got), got
    else:
        assert got == want, (got, want)


def test_a_base_just_above_one_is_powered_as_given_and_the_clamp_takes_it_as_one():
    """1 + 2^-23 is a float32 cosine's rounding: the power itself is exact to the rule, the house
    clamp (``pow_clamped_scalar``, what the models call) takes it as 1."""
    eps = float(np.finfo(np.float32).eps)
    x = np.float32(1 + eps)
    for n in (128.0, 1e4):
        assert pow_float32_array(x, n) == np.float32((1 + eps) ** n)  # 1.0000153, 1.0012
        assert pow_clamped_scalar(x, np.float32(n), np.float32(0), np.float32(1)) == 1.0
    beyond = np.float32(1 + 9 * eps)  # past the clamp (8 eps): used as given
    assert pow_clamped_scalar(beyond, np.float32(1e4), np.float32(0), np.float32(1)) == np.float32((1 + 9 * eps) ** 1e4)


def test_float64_takes_libm_pow_and_float32_the_fast_power():
    rng = np.random.default_rng(22)
    for x, n in zip(rng.uniform(0, 1, 200), rng.uniform(0, 130, 200)):
        assert pow_scalar(float(x), float(n), 0.0, 1.0) == math.pow(x, n)  # bit for bit
        x32, n32 = np.float32(x), np.float32(n)
        assert pow_scalar(x32, n32, np.float32(0), np.float32(1)) == pow_float32_array(x32, n32)
    assert vectorised(np.float32(1)) and not vectorised(1.0)
