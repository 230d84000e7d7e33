"""Warm frames of scene (a) from two source trees, in alternated processes: the cost of a change.

Run: ``python benchmarks/bench_trees.py TREE_A TREE_B [--size 1024] [--repeats 9] [--rounds 12]``.
Each round starts one process per tree (A then B), each renders ``benchmarks/scenes/direct.toml``
at ``size``² three times to warm up (numba's caches, the BVH), then ``repeats`` times, and prints
the median wall and CPU (process) time and the load average; the summary is the median over the
rounds of B's CPU time over A's in the same round (paired: the machine's load drifts, a round's
two processes see nearly the same). CPU time, because on a shared host a process's wall time
waits for the cores (figures: benchmarks/README.md).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
from pathlib import Path

CHILD = r"""
import os, statistics, sys, time
root, size, repeats = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
sys.path.insert(0, root)
from raylab.config import read_toml, scene_from_dict
from raylab.keypath import apply_override
from raylab.render import render
from raylab.runtime import keep_freed_memory
keep_freed_memory()
data = read_toml(root + "/benchmarks/scenes/direct.toml")
apply_override(data, "camera.width", size)
apply_override(data, "camera.height", size)
scene = scene_from_dict(data, source="a", base_dir=root + "/benchmarks/scenes")
for _ in range(3):
    render(scene)
wall, cpu = [], []
for _ in range(repeats):
    t0, c0 = time.perf_counter(), time.process_time()
    render(scene)
    wall.append(time.perf_counter() - t0)
    cpu.append(time.process_time() - c0)
print(statistics.median(wall), statistics.median(cpu), os.getloadavg()[0])
"""


def frame_times(tree: Path, size: int, repeats: int) -> tuple[float, float, float]:
    """(median wall s, median CPU s, load average) of one fresh process on ``tree``."""
    env = {**os.environ, "PYTHONPATH": str(tree)}
    out = subprocess.run([sys.executable, "-c", CHILD, str(tree), str(size), str(repeats)], env=env, cwd=tree,
                         check=True, capture_output=True, text=True).stdout.split()
    return float(out[0]), float(out[1]), float(out[2])


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("trees", nargs=2, type=Path)
    parser.add_argument("--size", type=int, default=1024)
    parser.add_argument("--repeats", type=int, default=9)
    parser.add_argument("--rounds", type=int, default=12)
    args = parser.parse_args(argv)
    ratios = []
    for k in range(args.rounds):
        a, b = (frame_times(tree.resolve(), args.size, args.repeats) for tree in args.trees)
        ratios.append(b[1] / a[1])
        print(f"round {k + 1}: A {a[0] * 1e3:.1f} ms wall {a[1] * 1e3:.1f} ms CPU (load {a[2]:.2f}) | "
              f"B {b[0] * 1e3:.1f} ms wall {b[1] * 1e3:.1f} ms CPU (load {b[2]:.2f}) | B/A CPU {ratios[-1]:.3f}",
              flush=True)
    print(f"B/A CPU time, paired median of {len(ratios)} rounds: {statistics.median(ratios):.3f} "
          f"(range {min(ratios):.3f}-{max(ratios):.3f})")


if __name__ == "__main__":
    main()
