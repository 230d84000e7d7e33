"""Frame times a report can stand behind: adaptive, interleaved repeats and the median's interval.

A frame of 1-20 ms on a shared machine moves by tens of percent between renders, so a fixed
median of 2-3 renders is noise. Here every variant of one comparison is rendered in rounds
(A B C, then B C A, ...: drifting load hits them alike), at least ``min_repeats`` times, then
until the distribution-free confidence interval of its median lies within ``target`` of the
median, or ``max_repeats`` renders, or ``budget_seconds`` of timed rendering (whichever comes
first). Two variants whose intervals overlap, or whose medians differ by less than that
target, are the same cost within noise.

The interval is the order-statistic one (Hahn & Meeker, *Statistical Intervals*, 1991, §5.2):
with ``n`` sorted samples, ``[x_(k), x_(n+1-k)]`` covers the true median with probability
``1 - 2 P(B <= k - 1)``, ``B ~ Binomial(n, 1/2)``, whatever the distribution; ``k`` is the
largest index whose coverage is still at least the confidence asked for. Below 6 samples no
such interval reaches 95%: the whole range is returned with the coverage it has.
"""

from __future__ import annotations

import functools
import gc
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

__all__ = ["SAME_COST_TOLERANCE", "MedianInterval", "TimedVariant", "median_interval", "same_cost", "time_interleaved"]


@dataclass(frozen=True)
class MedianInterval:
    """The sample median and its order-statistic confidence interval."""

    median: float
    low: float
    high: float
    coverage: float  # the interval's exact coverage of the true median (>= the confidence asked, if n allows)
    n: int

    def within(self, target: float, confidence: float) -> bool:
        """True when the interval lies within ``±target`` of the median at ``confidence``."""
        return (self.coverage >= confidence and self.low >= self.median * (1.0 - target)
                and self.high <= self.median * (1.0 + target))


def _binomial_cdf_half(k: int, n: int) -> float:
    """``P(B <= k)`` for ``B ~ Binomial(n, 1/2)`` (exact, integer arithmetic)."""
    if k < 0:
        return 0.0
    return sum(math.comb(n, i) for i in range(min(k, n) + 1)) / 2.0**n


@functools.lru_cache(maxsize=1024)
def _order_index(n: int, confidence: float) -> tuple[int, float]:
    """The largest ``k`` whose interval ``[x_(k), x_(n+1-k)]`` covers the median with probability
    at least ``confidence`` (1 when none does), and that coverage."""
    k, coverage = 1, 1.0 - 2.0 * _binomial_cdf_half(0, n)
    while k + 1 <= (n + 1) // 2:
        wider_k = 1.0 - 2.0 * _binomial_cdf_half(k, n)  # coverage of [x_(k+1), x_(n-k)]
        if wider_k < confidence:
            break
        k, coverage = k + 1, wider_k
    return k, coverage


def median_interval(samples, confidence: float = 0.95) -> MedianInterval:
    """Median of ``samples`` and its distribution-free ``confidence`` interval (module docstring).

    Raises
    ------
    ValueError
        No samples, a non-finite sample, or ``confidence`` outside (0, 1).
    """
    xs = sorted(float(x) for x in samples)
    n = len(xs)
    if n == 0:
        raise ValueError("median_interval needs at least one sample")
    if not all(math.isfinite(x) for x in xs):
        raise ValueError(f"median_interval: non-finite sample in {xs}")
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must lie in (0, 1), got {confidence}")
    median = xs[n // 2] if n % 2 else 0.5 * (xs[n // 2 - 1] + xs[n // 2])
    k, coverage = _order_index(n, float(confidence))
    return MedianInterval(median, xs[k - 1], xs[n - k], coverage, n)


#: Relative difference of two medians below which they are the same cost whatever their
#: intervals say: the precision the timing aims for (``target``), so a report never ranks two
#: variants by a difference smaller than what it claims to resolve.
SAME_COST_TOLERANCE = 0.05


def same_cost(a: MedianInterval, b: MedianInterval, tolerance: float = SAME_COST_TOLERANCE) -> bool:
    """Whether two medians are indistinguishable: their intervals overlap, or they differ by at
    most ``tolerance`` (relative to the larger)."""
    overlap = a.low <= b.high and b.low <= a.high
    return overlap or abs(a.median - b.median) <= tolerance * max(a.median, b.median)


@dataclass
class TimedVariant:
    """The timed renders of one variant: wall seconds, what each render returned, why it stopped."""

    seconds: list[float] = field(default_factory=list)
    results: list[Any] = field(default_factory=list)
    interval: MedianInterval | None = None
    converged: bool = False
    stopped_by: str = ""  # "converged", "max_repeats" or "budget"


def time_interleaved(frames: Mapping[str, Callable[[], Any]], *, min_repeats: int = 5, max_repeats: int = 100,
                     budget_seconds: float = 0.5, target: float = 0.05, confidence: float = 0.95,
                     clock: Callable[[], float] = time.perf_counter, keep: Callable[[Any], Any] = lambda r: r,
                     ) -> dict[str, TimedVariant]:
    """Time every frame function in interleaved rounds until each estimate is stable (module docstring).

    Parameters
    ----------
    frames : mapping of name -> callable
        Each call renders one frame (already warmed up). Called in rounds, the order rotated by
        one each round.
    min_repeats, max_repeats, budget_seconds, target, confidence
        The stopping rule: a variant leaves the rounds once it has ``min_repeats`` samples and
        its interval is within ``target`` at ``confidence``, or it has ``max_repeats`` samples,
        or its timed renders have taken ``budget_seconds`` (after ``min_repeats``).
    clock : callable
        Seconds; ``time.perf_counter`` (a test passes a synthetic one).
    keep : callable
        What to keep of each call's return value (e.g. its stage seconds).

    Returns
    -------
    dict of name -> TimedVariant
    """
    if min_repeats < 1 or max_repeats < min_repeats:
        raise ValueError(f"need 1 <= min_repeats <= max_repeats, got {min_repeats}, {max_repeats}")
    if not (math.isfinite(budget_seconds) and budget_seconds >= 0):
        raise ValueError(f"budget_seconds must be finite and >= 0, got {budget_seconds}")
    out = {name: TimedVariant() for name in frames}
    active = list(frames)
    spent = dict.fromkeys(frames, 0.0)
    rotation = 0
    gc_was_enabled = gc.isenabled()
    gc.disable()  # as timeit does: a collection landing in one render is noise, not its cost
    try:
        while active:
            order = active[rotation % len(active):] + active[: rotation % len(active)]
            rotation += 1
            for name in order:
                t0 = clock()
                result = frames[name]()
                dt = clock() - t0
                out[name].seconds.append(dt)
                out[name].results.append(keep(result))
                spent[name] += dt
            still = []
            for name in active:
                timed = out[name]
                n = len(timed.seconds)
                if n < min_repeats:
                    still.append(name)
                    continue
                timed.interval = median_interval(timed.seconds, confidence)
                if timed.interval.within(target, confidence):
                    timed.converged, timed.stopped_by = True, "converged"
                elif n >= max_repeats:
                    timed.stopped_by = "max_repeats"
                elif spent[name] >= budget_seconds:
                    timed.stopped_by = "budget"
                else:
                    still.append(name)
            active = still
    finally:
        if gc_was_enabled:
            gc.enable()
    return out
