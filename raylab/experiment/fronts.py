"""Noise-aware fronts of (time, error), computed only among variants that share a reference.

An error is only comparable with another error measured against the same reference, so a
front, a ranking or a "best trade-off" is computed per reference group, never across groups.
Within a group, times carry noise and errors do not (renders are deterministic), so dominance
is: ``a`` dominates ``b`` when ``a`` is clearly faster and no worse in error, or when the two
cost the same within noise and ``a``'s error is strictly lower. "The same cost" is
:func:`raylab.experiment.timing.same_cost` (the intervals overlap, or the medians differ by
less than the 5% the timing resolves); "clearly faster" is its negation with the lower median.
A variant no other dominates is on the front. Two variants of the same cost are never ordered
by their medians, so a rerun on a noisy machine keeps the same front unless a median moves
across another by more than the noise.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from raylab.experiment.timing import MedianInterval, same_cost

__all__ = ["dominates", "noise_aware_front"]


def dominates(a: tuple[MedianInterval, float], b: tuple[MedianInterval, float]) -> bool:
    """Whether ``a = (time interval, error)`` dominates ``b`` (module docstring).

    A NaN error dominates nothing and is dominated by nothing.
    """
    (a_time, a_err), (b_time, b_err) = a, b
    if math.isnan(a_err) or math.isnan(b_err):
        return False
    if same_cost(a_time, b_time):
        return a_err < b_err
    return a_time.median < b_time.median and a_err <= b_err


def noise_aware_front(times: Sequence[MedianInterval], errors: Sequence[float]) -> list[bool]:
    """Front membership of each variant of ONE reference group.

    Parameters
    ----------
    times : sequence of MedianInterval
        Each variant's median time and its interval (seconds).
    errors : sequence of float
        Each variant's error against the group's reference (lower is better).

    Returns
    -------
    list of bool
        True where no other variant of the group dominates it.
    """
    if len(times) != len(errors):
        raise ValueError("times and errors must have the same length")
    for t in times:
        if not (math.isfinite(t.low) and math.isfinite(t.high) and t.low <= t.median <= t.high):
            raise ValueError(f"a time interval must be finite with low <= median <= high, got {t}")
    points = [(t, float(e)) for t, e in zip(times, errors)]
    return [not any(dominates(p, q) for j, p in enumerate(points) if j != i) for i, q in enumerate(points)]
