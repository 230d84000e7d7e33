"""Regression guard: the frame-to-ray-time ratio of a tiny frame must not double against the
committed baseline (benchmarks/baseline.json). A ratio of two times measured in the same process,
never an absolute time; the smallest of three measurements, so that a passing load spike on the
machine does not fail it while a real doubling of raylab's overhead does."""

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_frame_to_ray_ratio_has_not_doubled():
    sys.path.insert(0, str(ROOT / "benchmarks"))
    try:
        import bench_frames
    finally:
        sys.path.pop(0)
    baseline = json.loads((ROOT / "benchmarks" / "baseline.json").read_text())["tiny_frame_to_ray_ratio"]
    ratio = min(bench_frames.tiny_ratio(repeats=3) for _ in range(3))
    assert ratio <= 2 * baseline, f"frame / ray time {ratio:.2f} vs baseline {baseline:.2f}"
