"""Noise-aware fronts of (time, error), computed only among variants that share a reference.

An error is only comparable with another error measured against the same reference, so a
front, a ranking or a "best trade-off" is computed per reference group, never across groups.
Within a group, times carry noise and errors do not (renders are deterministic), so dominance
is: ``a`` dominates ``b`` when ``a`` is clearly faster (its time interval lies below ``b``'s)
and no worse in error, or when the two cost the same within noise (their intervals overlap)
and ``a``'s error is strictly lower. A variant no other dominates is on the front. Two variants
whose intervals overlap are never ordered by their medians alone, so a rerun on a noisy
machine keeps the same front unless an interval moves across another.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

__all__ = ["dominates", "noise_aware_front"]


def dominates(a: tuple[float, float, float], b: tuple[float, float, float]) -> bool:
    """Whether ``a = (time_low, time_high, error)`` dominates ``b`` (module docstring).

    A NaN error dominates nothing and is dominated by nothing.
    """
    a_low, a_high, a_err = a
    b_low, b_high, b_err = b
    if math.isnan(a_err) or math.isnan(b_err):
        return False
    clearly_faster = a_high < b_low
    same_cost = a_low <= b_high and b_low <= a_high
    return (clearly_faster and a_err <= b_err) or (same_cost and a_err < b_err)


def noise_aware_front(time_low: Sequence[float], time_high: Sequence[float],
                      errors: Sequence[float]) -> list[bool]:
    """Front membership of each variant of ONE reference group.

    Parameters
    ----------
    time_low, time_high : sequence of float
        Each variant's time interval (seconds).
    errors : sequence of float
        Each variant's error against the group's reference (lower is better).

    Returns
    -------
    list of bool
        True where no other variant of the group dominates it.
    """
    points = list(zip(map(float, time_low), map(float, time_high), map(float, errors)))
    if len({len(time_low), len(time_high), len(errors)}) != 1:
        raise ValueError("time_low, time_high and errors must have the same length")
    for low, high, _ in points:
        if not (math.isfinite(low) and math.isfinite(high) and low <= high):
            raise ValueError(f"a time interval must be finite with low <= high, got ({low}, {high})")
    return [not any(dominates(p, q) for j, p in enumerate(points) if j != i) for i, q in enumerate(points)]
