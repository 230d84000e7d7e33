"""Adaptive interleaved timing on synthetic clocks with known noise, and the median's interval."""

import math

import numpy as np
import pytest

from raylab.experiment.timing import MedianInterval, median_interval, same_cost, time_interleaved


class SyntheticFrames:
    """Frame functions whose 'duration' advances a fake clock by draws of a known distribution."""

    def __init__(self, medians, sigma, seed):
        self.now = 0.0
        self.rng = np.random.default_rng(seed)
        self.medians = medians
        self.sigma = sigma
        self.calls = []

    def clock(self):
        return self.now

    def frame(self, name):
        def call():
            self.calls.append(name)
            # lognormal: the median of exp(mu + sigma Z) is exp(mu) = the given median
            self.now += self.medians[name] * math.exp(self.sigma * self.rng.standard_normal())
            return name
        return call

    def run(self, **rule):
        return time_interleaved({n: self.frame(n) for n in self.medians}, clock=self.clock, **rule)


@pytest.mark.parametrize("n, k, coverage", [
    (6, 1, 1 - 2 / 64),                          # [x1, x6]: 0.96875
    (10, 2, 1 - 2 * (1 + 10) / 1024),            # [x2, x9]: 0.978515625
    (20, 6, 1 - 2 * 21700 / 2**20),              # [x6, x15]: P(B <= 5) = 21700 / 2^20
])
def test_order_statistic_interval_matches_the_binomial_table(n, k, coverage):
    samples = list(range(n, 0, -1))  # unsorted on purpose; x_(i) = i
    iv = median_interval(samples, 0.95)
    assert (iv.low, iv.high) == (k, n + 1 - k)
    assert iv.coverage == pytest.approx(coverage, abs=1e-12)
    assert iv.median == (n + 1) / 2


def test_below_six_samples_no_interval_reaches_95_percent():
    iv = median_interval([5.0, 1.0, 3.0, 2.0, 4.0], 0.95)
    assert (iv.low, iv.high, iv.median) == (1.0, 5.0, 3.0)
    assert iv.coverage == pytest.approx(1 - 2 / 32) and not iv.within(1.0, 0.95)


def test_interval_coverage_by_simulation():
    rng = np.random.default_rng(1)
    draws = rng.standard_normal((4000, 20))  # true median 0
    hits = 0
    for row in draws:
        iv = median_interval(row)
        hits += iv.low <= 0.0 <= iv.high
    # exact coverage 0.9586; 4000 trials give a standard error of 0.0031
    assert abs(hits / 4000 - (1 - 2 * 21700 / 2**20)) < 0.012


def test_bad_samples_are_refused():
    for bad in ([], [1.0, math.nan], [math.inf]):
        with pytest.raises(ValueError):
            median_interval(bad)
    with pytest.raises(ValueError):
        median_interval([1.0], confidence=1.0)


def test_noiseless_frames_stop_at_the_first_count_whose_interval_reaches_95_percent():
    frames = SyntheticFrames({"a": 0.01}, sigma=0.0, seed=0)
    timed = frames.run(min_repeats=5, max_repeats=50, budget_seconds=10.0)
    # n = 5 covers only 93.75%; n = 6 covers 96.9% with a zero-width interval: converged
    assert len(timed["a"].seconds) == 6 and timed["a"].converged and timed["a"].stopped_by == "converged"


def test_rounds_are_interleaved_and_rotated():
    frames = SyntheticFrames({"a": 0.01, "b": 0.01, "c": 0.01}, sigma=0.0, seed=0)
    frames.run(min_repeats=3, max_repeats=3, budget_seconds=10.0)
    assert frames.calls == list("abc" "bca" "cab")


def test_adaptive_repeats_stop_within_the_budget_and_cover_the_true_median():
    budget, covered, trials = 0.2, 0, 300
    for seed in range(trials):
        frames = SyntheticFrames({"a": 0.004}, sigma=0.25, seed=seed)
        timed = frames.run(min_repeats=5, max_repeats=200, budget_seconds=budget)["a"]
        # the budget is checked after each round: at most one render past it, and never fewer
        # than min_repeats renders
        assert len(timed.seconds) >= 5
        assert sum(timed.seconds[:-1]) < budget or len(timed.seconds) == 5
        covered += timed.interval.low <= 0.004 <= timed.interval.high
    # 95% intervals, stopped adaptively: allow for the stopping rule's small bias
    assert covered / trials >= 0.90


def test_wide_noise_runs_out_of_budget_not_forever():
    frames = SyntheticFrames({"a": 0.01}, sigma=1.5, seed=3)
    timed = frames.run(min_repeats=5, max_repeats=1000, budget_seconds=0.3)["a"]
    assert timed.stopped_by == "budget" and not timed.converged


def test_two_variants_of_equal_cost_are_marked_same_cost():
    same = 0
    for seed in range(50):
        frames = SyntheticFrames({"a": 0.005, "b": 0.005}, sigma=0.1, seed=seed)
        timed = frames.run(min_repeats=5, max_repeats=100, budget_seconds=0.5)
        same += same_cost(timed["a"].interval, timed["b"].interval)
    assert same >= 45  # two 95% intervals of one median overlap almost always
    frames = SyntheticFrames({"a": 0.005, "b": 0.010}, sigma=0.05, seed=0)
    timed = frames.run(min_repeats=5, max_repeats=100, budget_seconds=0.5)
    assert not same_cost(timed["a"].interval, timed["b"].interval)


def test_same_cost_is_interval_overlap_or_five_percent():
    a = MedianInterval(1.0, 0.9, 1.1, 0.95, 6)
    assert same_cost(a, MedianInterval(1.2, 1.1, 1.3, 0.95, 6))  # touching
    assert not same_cost(a, MedianInterval(1.3, 1.15, 1.4, 0.95, 6))
    tight = MedianInterval(1.0, 0.999, 1.001, 0.95, 6)
    assert same_cost(tight, MedianInterval(1.04, 1.039, 1.041, 0.95, 6))  # 1.04 / 1.0: within 5%
    assert not same_cost(tight, MedianInterval(1.06, 1.059, 1.061, 0.95, 6))


def test_garbage_collection_is_off_during_the_timed_rounds():
    import gc

    states = []
    frames = SyntheticFrames({"a": 0.01}, sigma=0.0, seed=0)
    call = frames.frame("a")
    time_interleaved({"a": lambda: states.append(gc.isenabled()) or call()}, min_repeats=3, max_repeats=3,
                     budget_seconds=1.0, clock=frames.clock)
    assert states == [False, False, False] and gc.isenabled()
