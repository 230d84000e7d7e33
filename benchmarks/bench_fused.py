"""The fused band pipeline's steps against each other (issue 20): whole warm frames of scene (a).

Run: ``python benchmarks/bench_fused.py [--rounds N] [--sizes 512,1024] [--threads 1,2] [--scene TOML]``
— prints a table, writes ``results/bench_fused.json`` (``bench_fused_<scene>.json`` with
``--scene``). Scene (a) (``benchmarks/scenes/direct.toml``; ``--scene``: another, its width set
to each size and its height kept in proportion) at each size and thread count, three ways,
chosen as a frame chooses them (``fused.covers`` and ``fused.covers_shading``):

- ``unfused``: the compiled passes (``fused.covers`` answers no: the reference path);
- ``fused-sum``: the first step (``fused.SHADING = False``: the lit terms as per-hit arrays, the
  shadow rays built, cast and summed in one compiled call);
- ``fused``: the shading fused too (normals, every light's terms, shadow rays and sums in one
  compiled call per band).

and ``rays``: the backend alone re-casting the frame's own rays (``Tracer.cast_only``, as
``bench_frames.py`` does), for the frame-to-ray-time ratio. Every round runs every case and
way once, the ways in a rotated order, so a noisy spell of the host hits all of them; figures
are medians over the rounds, and the paired ratio is the median of the per-round ratios. The
load average is printed before and after.
"""

from __future__ import annotations

import json
import os
import statistics
import sys
import time
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from raylab.config import load_scene  # noqa: E402
from raylab.render import SceneGeometry, fused, render  # noqa: E402
from raylab.runtime import keep_freed_memory  # noqa: E402

keep_freed_memory()  # as the CLI and the experiment runner

WAYS = ("unfused", "fused-sum", "fused", "rays")


def _option(argv, name, default):
    return [int(x) for x in argv[argv.index(name) + 1].split(",")] if name in argv else default


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    rounds = _option(argv, "--rounds", [15])[0]
    sizes = _option(argv, "--sizes", [512, 1024])
    threads = _option(argv, "--threads", [1, 2])
    path = Path(argv[argv.index("--scene") + 1]) if "--scene" in argv else ROOT / "benchmarks" / "scenes" / "direct.toml"
    base = load_scene(path)
    real_covers = fused.covers
    cases = {}
    for n in sizes:
        for t in threads:
            height = max(4, round(n * base.camera.height / base.camera.width))
            scene = replace(base, camera=replace(base.camera, width=n, height=height)).with_render(threads=t)
            geometry = SceneGeometry(scene, threads=t)
            batches = []
            render(scene, geometry=geometry, record_rays=batches)  # the frame's rays, recorded (unfused)
            cases[(n, t)] = (scene, geometry, batches)

    def frame(way, scene, geometry, batches):
        if way == "rays":
            start = time.perf_counter()
            geometry.tracer.cast_only(batches)
            return time.perf_counter() - start
        fused.covers = (lambda f: False) if way == "unfused" else real_covers
        fused.SHADING = way == "fused"
        try:
            start = time.perf_counter()
            result = render(scene, geometry=geometry)
            seconds = time.perf_counter() - start
        finally:
            fused.covers, fused.SHADING = real_covers, True
        assert result.stats["hits"] > 0
        return seconds

    load_before = os.getloadavg()
    for case in cases.values():  # warm-up: kernels loaded, pools started
        for way in WAYS:
            frame(way, *case)
            frame(way, *case)
    samples = {(key, way): [] for key in cases for way in WAYS}
    for r in range(rounds):
        for key, case in cases.items():
            order = WAYS[r % len(WAYS):] + WAYS[:r % len(WAYS)]
            for way in order:
                samples[(key, way)].append(frame(way, *case))
    load_after = os.getloadavg()
    for _, geometry, _ in cases.values():
        geometry.close()

    def paired(key, a, b):
        return statistics.median(x / y for x, y in zip(samples[(key, a)], samples[(key, b)]))

    rows = []
    print(f"{path.name}, {rounds} rounds, load average before {load_before[0]:.2f} {load_before[1]:.2f}, "
          f"after {load_after[0]:.2f} {load_after[1]:.2f}")
    print(f"{'size':>6s} {'thr':>3s} " + " ".join(f"{w + ' ms':>13s}" for w in WAYS)
          + f" {'fused/sum':>9s} {'fused/unf':>9s} {'sum/unf':>8s} {'frame/rays':>10s}")
    for (n, t) in cases:
        med = {w: statistics.median(samples[((n, t), w)]) for w in WAYS}
        row = {"size": n, "threads": t, "median_s": med,
               "fused_over_fused_sum": paired((n, t), "fused", "fused-sum"),
               "fused_over_unfused": paired((n, t), "fused", "unfused"),
               "fused_sum_over_unfused": paired((n, t), "fused-sum", "unfused"),
               "frame_over_rays": {w: paired((n, t), w, "rays") for w in WAYS[:3]},
               "samples_s": {w: samples[((n, t), w)] for w in WAYS}}
        rows.append(row)
        print(f"{n:6d} {t:3d} " + " ".join(f"{med[w] * 1e3:13.1f}" for w in WAYS)
              + f" {row['fused_over_fused_sum']:9.3f} {row['fused_over_unfused']:9.3f} "
                f"{row['fused_sum_over_unfused']:8.3f} {row['frame_over_rays']['fused']:10.2f}")
    out = ROOT / "results" / ("bench_fused.json" if "--scene" not in argv else f"bench_fused_{path.stem}.json")
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps({"scene": str(path), "rounds": rounds, "load_before": load_before, "load_after": load_after,
                               "rows": rows}, indent=2) + "\n")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
