"""Frame benchmarks (issue 8): seconds per frame and per stage, rays, Mrays/s, peak memory, and
the ratio of the frame time to the time the active backend alone takes to cast the same rays.

Run: ``python benchmarks/bench_frames.py [--quick]`` — prints a table, writes
``results/bench_frames.json``. ``--quick`` renders only the 512x512 scenes.
``python benchmarks/bench_frames.py --write-baseline`` regenerates ``benchmarks/baseline.json``,
the frame-to-ray-time ratio of a 128x128 frame that ``tests/test_perf_regression.py`` guards
(regenerate it on purpose, after a change that is meant to move it, on an idle machine, since
other processes only lower the ratio (benchmarks/README.md), and review the diff).

Scenes: (a) ``benchmarks/scenes/direct.toml`` (20k-triangle sphere on a plane, point + spot light,
shadows, Phong shading, OpenGL equation, 1 spp) at 512x512 and 1024x1024; (b)
``benchmarks/scenes/glass.toml`` (the same with a glass sphere, Snell, depth 8); (c)
``configs/teapot_gallery.toml``. Each frame: median of 5 renders after a warm-up. The rays of one
frame are recorded as they are cast (``raylab.trace.RayLog.recording``) and re-cast by the backend alone in the
same process, batches side by side on the tracer's threads as the frame's bands cast them
(``Tracer.cast_only``), frames and re-casts timed alternately (medians of 5 each):
``ratio = frame / rays``. The frame is warm: ``render`` keeps the
Embree scene of the same objects between calls (``raylab.render.geometry.GEOMETRY_CACHE_SIZE``),
so the BVH build is paid by the first frame only; the first (cold) frame and the build seconds
are reported beside it. The pixel sweep reuses the geometry too (only the camera changes). Peak
memory is the process's maximum RSS (``resource.getrusage``), so it is a high-water mark over
the whole run, in MiB.
Also: opaque scene (a) with transparency features switched on (``transmission = "snell"``,
``max_depth = 16``) against the same scene without them (issue 4: at most 1.05x).
"""

from __future__ import annotations

import json
import os
import platform
import resource
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from raylab.config import load_scene  # noqa: E402
from raylab.render import render  # noqa: E402
from raylab.runtime import keep_freed_memory  # noqa: E402

keep_freed_memory()  # as the CLI and the experiment runner: frames reuse what earlier frames freed


def median(fn, repeats=5):
    fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def interleaved(a, b, repeats=9):
    """Medians of a and b timed alternately (ABAB...), so drifting machine load hits both alike."""
    a(), b()
    ta, tb = [], []
    for _ in range(repeats):
        for fn, times in ((a, ta), (b, tb)):
            start = time.perf_counter()
            fn()
            times.append(time.perf_counter() - start)
    return statistics.median(ta), statistics.median(tb)


def peak_memory_4k():
    """Peak RSS (MiB) of a fresh process rendering scene (a) at 3840x2160, and its seconds.

    Read from ``VmHWM`` in ``/proc/self/status`` (the high-water mark of the process's own
    memory map): ``getrusage``'s ``ru_maxrss`` survives ``exec`` on Linux, so a child forked from
    this (large) benchmark process would report the parent's size.
    """
    import subprocess

    code = (
        "import resource, sys, time; from dataclasses import replace; sys.path.insert(0, %r)\n"
        "from raylab.config import load_scene; from raylab.render import render\n"
        "from raylab.runtime import keep_freed_memory; keep_freed_memory()\n"
        "s = load_scene(%r); s = replace(s, camera=replace(s.camera, width=3840, height=2160))\n"
        "t = time.perf_counter(); render(s); t = time.perf_counter() - t\n"
        "hwm = [l for l in open('/proc/self/status') if l.startswith('VmHWM')][0].split()[1]\n"
        "print(int(hwm) / 1024, t)\n"
    ) % (str(ROOT), str(ROOT / "benchmarks/scenes/direct.toml"))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    return {"peak_rss_mib": float(out[0]), "seconds": float(out[1])}


def measure(name, scene, repeats=5):
    from raylab.render import clear_geometry_cache

    clear_geometry_cache()
    start = time.perf_counter()
    first = render(scene)  # cold: builds the Embree scene (the kernels are compiled already)
    first_s = time.perf_counter() - start
    warm = render(scene)  # warm: the geometry cache holds the scene; the stage seconds are its
    batches = []
    result = render(scene, record_rays=batches, keep_tracer=True)
    # frames and the backend's re-cast of their rays timed alternately: a noisy spell hits both
    frame_s, rays_s = interleaved(lambda: render(scene), lambda: result.tracer.cast_only(batches), repeats)
    result.tracer.close()
    stats = result.stats
    total_rays = stats["rays_total"]
    return {
        "scene": name,
        "size": f"{stats['width']}x{stats['height']}",
        "backend": stats["backend"],
        "threads": stats["threads"],
        "frame_s": frame_s,
        "first_frame_s": first_s,
        "geometry_build_s": first.stats["geometry"]["build_seconds"],
        "backend_rays_s": rays_s,
        "ratio_frame_to_rays": frame_s / rays_s if rays_s > 0 else None,
        "rays": stats["rays"],
        "mrays_per_s": total_rays / frame_s / 1e6,
        "stages_s": {k: round(v, 5) for k, v in warm.stats["seconds"].items()},
        "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }


def measure_scaling(base):
    """Threads (1 vs 2), pixels (256² .. 2048²), triangles (20k vs 1.3M), lights (1 .. 8)."""
    import numpy as np
    from dataclasses import replace

    out = {}
    one, two = interleaved(lambda: render(base.with_render(threads=1)), lambda: render(base.with_render(threads=2)))
    t = {"1 threads": one, "2 threads": two}
    out["threads"] = {"seconds": t, "ratio": one / two}
    sizes = (256, 512, 1024, 2048)
    t = {f"{n}x{n}": median(lambda n=n: render(replace(base, camera=replace(base.camera, width=n, height=n))), 3)
         for n in sizes}
    slope = np.polyfit(np.log([n * n for n in sizes]), np.log(list(t.values())), 1)[0]
    out["pixels"] = {"seconds": t, "exponent": float(slope)}
    from raylab.scene.geometry import make_sphere

    from raylab.render import SceneGeometry

    big = replace(base, objects=(replace(base.objects[0], shape=make_sphere(radius=0.7, subdivisions=8)),)
                  + base.objects[1:])
    t, geometries = {}, {}
    for name, scene in (("20k triangles", base), ("1.3M triangles", big)):
        build = time.perf_counter()
        geometries[name] = SceneGeometry(scene)
        t[f"{name} build"] = time.perf_counter() - build
    # the two frames timed alternately (a noisy spell hits both), as the other pairs
    t["20k triangles frame"], t["1.3M triangles frame"] = interleaved(
        lambda: render(base, geometry=geometries["20k triangles"]),
        lambda: render(big, geometry=geometries["1.3M triangles"]), 5)
    for geometry in geometries.values():
        geometry.close()
    out["triangles"] = {"seconds": t, "ratio": t["1.3M triangles frame"] / t["20k triangles frame"]}
    light = base.lights[0]
    counts = (1, 2, 4, 8)
    t = {f"{k} lights": median(lambda k=k: render(replace(base, lights=tuple(
        replace(light, name=f"l{i}", gl=replace(light.gl, position=(2.0 + i, 4.0, 3.0 - i, 1.0))) for i in range(k)))), 3)
        for k in counts}
    slope = np.polyfit(counts, list(t.values()), 1)
    fit = np.polyval(slope, counts)
    out["lights"] = {"seconds": t, "seconds_per_light": float(slope[0]),
                     "max_relative_deviation_from_linear": float(np.max(np.abs(fit - list(t.values())) / fit))}
    return out


BASELINE = ROOT / "benchmarks" / "baseline.json"


def tiny_ratio(repeats=5):
    """Frame time / backend ray time of scene (a) at 128x128 (the regression guard's figure)."""
    from dataclasses import replace

    scene = load_scene(ROOT / "benchmarks/scenes/direct.toml")
    scene = replace(scene, camera=replace(scene.camera, width=128, height=128))
    from raylab.render import SceneGeometry

    geometry = SceneGeometry(scene)
    batches = []
    render(scene, geometry=geometry, record_rays=batches)
    frame_s, rays_s = interleaved(lambda: render(scene, geometry=geometry),
                                  lambda: geometry.tracer.cast_only(batches), repeats)
    geometry.close()
    return frame_s / rays_s


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if "--write-baseline" in argv:
        ratios = sorted(tiny_ratio() for _ in range(5))
        load = os.getloadavg()[0]  # other processes lower the ratio: write it on an idle machine
        BASELINE.write_text(json.dumps({"tiny_frame_to_ray_ratio": ratios[2], "runs": ratios,
                                        "machine": {"cores": os.cpu_count(), "arch": platform.machine()},
                                        "load_average": load}, indent=2) + "\n")
        print(f"wrote {BASELINE}: ratio {ratios[2]:.2f} (runs {', '.join(f'{r:.2f}' for r in ratios)}), "
              f"load {load:.2f}")
        return 0
    quick = "--quick" in argv
    direct = load_scene(ROOT / "benchmarks/scenes/direct.toml")
    glass = load_scene(ROOT / "benchmarks/scenes/glass.toml")
    gallery = load_scene(ROOT / "configs/teapot_gallery.toml")
    from dataclasses import replace

    def sized(scene, w, h):
        return replace(scene, camera=replace(scene.camera, width=w, height=h))

    render(sized(direct, 64, 64))  # compile or load the kernels once, outside every figure
    runs = [("a direct", sized(direct, 512, 512)), ("b glass", sized(glass, 512, 512))]
    if not quick:
        runs += [("a direct", sized(direct, 1024, 1024)), ("c teapots", gallery)]
    rows = [measure(name, scene) for name, scene in runs]
    featured = sized(direct, 512, 512).with_render(transmission="snell", max_depth=16)
    plain_scene = sized(direct, 512, 512)
    plain_s, featured_s = interleaved(lambda: render(plain_scene), lambda: render(featured))
    overhead = {"plain_s": plain_s, "with_transparency_features_s": featured_s, "ratio": featured_s / plain_s}
    print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}")
    print(f"{'scene':10s} {'size':>9s} {'backend':>8s} {'frame s':>8s} {'first s':>8s} {'build s':>8s} "
          f"{'rays s':>7s} {'ratio':>6s} {'Mrays/s':>8s} {'peak MiB':>8s}  stages (wall seconds, they add up to the frame)")
    for r in rows:
        stages = " ".join(f"{k}={v:.3f}" for k, v in r["stages_s"].items() if k != "total")
        print(f"{r['scene']:10s} {r['size']:>9s} {r['backend']:>8s} {r['frame_s']:8.3f} {r['first_frame_s']:8.3f} "
              f"{r['geometry_build_s']:8.3f} {r['backend_rays_s']:7.3f} {r['ratio_frame_to_rays']:6.2f} "
              f"{r['mrays_per_s']:8.1f} {r['peak_rss_mib']:8.0f}  {stages}")
    print(f"opaque scene (a) 512x512 with transparency features on / off: {overhead['ratio']:.3f}x "
          f"({featured_s:.4f} s / {plain_s:.4f} s)")
    scaling = {} if quick else measure_scaling(sized(direct, 512, 512))
    memory = {} if quick else peak_memory_4k()
    if memory:
        print(f"scene (a) at 3840x2160 in a fresh process: peak RSS {memory['peak_rss_mib']:.0f} MiB, "
              f"{memory['seconds']:.2f} s")
    for name, table in scaling.items():
        print(f"scaling {name}: " + ", ".join(f"{k}: {v:.4f} s" for k, v in table["seconds"].items())
              + (f"  -> exponent {table['exponent']:.2f}" if "exponent" in table else "")
              + (f"  -> ratio {table['ratio']:.2f}" if "ratio" in table else ""))
    out = ROOT / "results" / "bench_frames.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps({"machine": {"cores": os.cpu_count(), "arch": platform.machine()},
                               "frames": rows, "transparency_features_overhead": overhead,
                               "scaling": scaling, "memory_4k": memory}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
