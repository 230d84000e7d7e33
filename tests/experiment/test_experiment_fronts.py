"""Noise-aware fronts, computed within one reference group only."""

import math

import pytest

from raylab.experiment.fronts import dominates, noise_aware_front
from raylab.experiment.timing import MedianInterval


def T(low, median, high):
    return MedianInterval(median, low, high, 0.95, 6)


def test_dominance_by_hand():
    fast_good = (T(1.0, 1.05, 1.1), 0.1)
    slow_bad = (T(2.0, 2.1, 2.2), 0.2)
    assert dominates(fast_good, slow_bad) and not dominates(slow_bad, fast_good)
    # same cost within noise (overlapping intervals): the lower error wins, whatever the medians say
    a, b = (T(1.0, 1.45, 1.5), 0.1), (T(1.4, 1.42, 1.6), 0.2)
    assert dominates(a, b) and not dominates(b, a)
    # same cost, same error: neither
    assert not dominates((T(1.0, 1.2, 1.5), 0.1), (T(1.4, 1.5, 1.6), 0.1))
    # clearly faster but worse: neither
    assert not dominates((T(1.0, 1.05, 1.1), 0.3), (T(2.0, 2.05, 2.1), 0.1))
    assert not dominates((T(2.0, 2.05, 2.1), 0.1), (T(1.0, 1.05, 1.1), 0.3))
    assert not dominates((T(1.0, 1.05, 1.1), math.nan), (T(2.0, 2.05, 2.1), 0.5))


def test_medians_within_five_percent_are_the_same_cost_even_with_tight_intervals():
    # disjoint intervals but 3% apart: below what the timing resolves, so ordered by error only
    a, b = (T(0.999, 1.0, 1.001), 0.3), (T(1.029, 1.03, 1.031), 0.1)
    assert dominates(b, a) and not dominates(a, b)
    # 10% apart with disjoint intervals: clearly faster
    c = (T(1.099, 1.1, 1.101), 0.0)
    assert not dominates(c, a) and not dominates(a, c)


def test_front_keeps_noise_equal_variants_apart_only_by_error():
    # three variants whose times all overlap: only the lowest error survives
    times = [T(1.0, 1.1, 1.2), T(1.05, 1.15, 1.25), T(0.98, 1.0, 1.1)]
    assert noise_aware_front(times, [0.3, 0.1, 0.2]) == [False, True, False]
    # a clearly cheaper, worse variant stays on the front beside the exact one
    assert noise_aware_front([T(1.0, 1.05, 1.1), T(3.0, 3.1, 3.3)], [0.2, 0.0]) == [True, True]


def test_front_refuses_bad_intervals():
    with pytest.raises(ValueError):
        noise_aware_front([T(1.0, 0.7, 0.5)], [0.1])
    with pytest.raises(ValueError):
        noise_aware_front([T(1.0, 1.1, 1.2), T(2.0, 2.1, 2.2)], [0.1])


def test_two_reference_groups_give_two_fronts(synthetic_table):
    # precision: one reference per position. "far"'s reference is both exact and fastest of all: a
    # front computed across groups would drop both "origin" variants.
    def values(v, rng):
        return {
            "position=origin,precision=float64": (0.0, 0.009, 0.010, 0.011),
            "position=origin,precision=float32": (0.01, 0.004, 0.005, 0.0055),
            "position=far,precision=float64": (0.0, 0.0009, 0.001, 0.0011),
            "position=far,precision=float32": (0.5, 0.019, 0.020, 0.021),
        }[v.name]

    _, table, _ = synthetic_table("precision", values)
    groups = {g["reference"]: g for g in table["groups"]}
    assert set(groups) == {"position=origin,precision=float64", "position=far,precision=float64"}
    assert groups["position=origin,precision=float64"]["front"] == ["position=origin,precision=float64",
                                                                   "position=origin,precision=float32"]
    assert groups["position=far,precision=float64"]["front"] == ["position=far,precision=float64"]
    rows = {r["variant"]: r for r in table["rows"]}
    for g in table["groups"]:
        assert set(g["front"]) <= set(g["variants"])
        for name in g["variants"]:
            assert rows[name]["group"] == g["reference"]
            assert rows[name]["on_front"] == (name in g["front"])
            # same-cost marks never point into another group
            assert set(rows[name]["same_cost_as"]) <= set(g["variants"]) - {name}


def test_same_cost_marks_overlapping_intervals_within_a_group(synthetic_table):
    def values(v, rng):
        level = v.levels["attenuation"]
        return {"inverse-square": (0.0, 1.0, 1.1, 1.2), "none": (0.3, 1.15, 1.2, 1.3),
                "clamped-polynomial": (0.2, 2.0, 2.1, 2.2), "opengl": (0.1, 5.0, 5.1, 5.2)}[level]

    _, table, _ = synthetic_table("attenuation", values)
    rows = {r["levels"]["attenuation"]: r for r in table["rows"]}
    assert rows["none"]["same_cost_as"] == ["attenuation=inverse-square"]
    assert rows["opengl"]["same_cost_as"] == []
    # none costs the same as the exact reference and is worse: off the front; the others are slower
    # and worse than the reference: off too
    assert [r["on_front"] for r in table["rows"]] == [True, False, False, False]
