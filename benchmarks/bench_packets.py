"""Embree 4 packets (raylab._embree_packets) against embreex ``EmbreeScene.run``.

Run: ``python benchmarks/bench_packets.py`` (prints a table, writes results/bench_packets.json).

Figures (2 cores shared with other sessions' test runs, so noisy; Mrays/s, threads 1 / 2,
last run, which wrote results/bench_packets.json; the module docstring of
raylab/_embree_packets.py gives the ranges over three runs):

    case                                        icosphere5 (20k)   icosphere8 (1.3M)
    primary / embreex run                         8.7 /  15.2        4.1 /   4.1
    primary / packets 4x4 tiles coherent         28.1 /  49.4       11.7 /  13.7
    primary / packets 4x4 tiles incoherent        8.3 /   8.2        4.8 /   5.6
    primary / packets 16x1 coherent              25.2 /  25.4       10.7 /  10.5
    shadow ordered / embreex run                  7.0 /   4.4        2.6 /   2.0
    shadow ordered / packets coherent            10.6 /  16.5        4.0 /   5.8
    shadow ordered / packets incoherent           7.6 /   7.0        3.7 /   5.7
    shadow scattered / embreex run                3.3 /   3.2        1.9 /   3.8
    shadow scattered / packets coherent           2.1 /   1.4        0.8 /   1.8
    shadow scattered / packets incoherent         4.5 /   4.0        1.9 /   3.8

Checked against embreex on every primary ray (4x4 tiles, 2 threads: 0 primID and 0 tfar
mismatches on 1,048,576 rays per mesh) and every image-order shadow ray (0 occlusion
mismatches on ~600,000 rays per mesh).  Primary rays on 4x4 tiles: 3.2x embreex on one
thread and 3.2x on two (20k triangles, this run).

Scenes: ``trimesh.creation.icosphere(subdivisions=5)`` (20,480 triangles) and
``subdivisions=8`` (1,310,720), unit radius, seen by a 1024x1024 pinhole camera at
z = 3 (45 degree field of view).  Queries: primary rays (intersect), shadow rays
(occluded) from the hit points toward a point light, in image order ("ordered") and
randomly permuted ("scattered").  Every figure is the median of 5 timed runs after one
warm-up, in Mrays/s, on 1 and 2 threads.  The packet timings include the argument
validation pass.  Hits are checked against embreex on every ray of the benchmark.
"""

from __future__ import annotations

import json
import os
import pathlib
import platform
import statistics
import sys
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import trimesh

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from raylab import _embree_packets as ep  # noqa: E402

WIDTH = HEIGHT = 1024
REPEATS = 5
THREADS = (1, 2)
LIGHT = np.array([3.0, 4.0, 5.0], np.float32)


def camera_rays(width, height, eye=(0.0, 0.0, 3.0), fov_deg=45.0):
    """Row-major pinhole camera rays looking down -z, unit float32 directions."""
    half = np.tan(np.radians(fov_deg) / 2)
    ys, xs = np.mgrid[0:height, 0:width]
    d = np.stack(
        [((xs + 0.5) / width * 2 - 1) * half, (1 - (ys + 0.5) / height * 2) * half, -np.ones(xs.shape)],
        axis=-1,
    ).reshape(-1, 3)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    o = np.broadcast_to(np.asarray(eye, float), d.shape)
    return np.ascontiguousarray(o, dtype=np.float32), np.ascontiguousarray(d, dtype=np.float32)


def shadow_rays(o, d, t, ng):
    """Rays from each hit toward LIGHT; origin pushed off the surface by a |p|-scaled bound."""
    p = o + t[:, None] * d
    n_unit = ng / np.linalg.norm(ng, axis=1, keepdims=True)
    to_light = LIGHT - p
    side = np.sign(np.einsum("ij,ij->i", n_unit, to_light))[:, None]
    offset = np.abs(p).max(axis=1, keepdims=True) * np.float32(2.0**-16)
    so = np.ascontiguousarray(p + side * offset * n_unit, dtype=np.float32)
    sd = np.ascontiguousarray(LIGHT - so, dtype=np.float32)
    tfar = np.full(len(so), 1.0 - 2.0**-10, np.float32)  # stop just short of the light
    return so, sd, tfar


def median_time(fn):
    fn()  # warm-up (and numba compile on a cold cache)
    times = []
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def embreex_run(scene, o, d, tfar=None, query="INTERSECT", threads=1):
    """embreex run, the batch split into contiguous chunks over threads (GIL released)."""
    chunks = np.array_split(np.arange(len(o)), threads)

    def one(idx):
        sl = slice(idx[0], idx[-1] + 1)
        dists = None if tfar is None else tfar[sl].copy()
        if query == "OCCLUDED":
            return scene.run(o[sl], d[sl], dists=dists, query="OCCLUDED")
        return scene.run(o[sl], d[sl], dists=dists, output=1)

    if threads == 1:
        return [one(chunks[0])]
    with ThreadPoolExecutor(threads) as pool:
        return list(pool.map(one, chunks))


def bench_mesh(name, mesh, rows):
    from embreex import rtcore_scene as rtcs
    from embreex.mesh_construction import TriangleMesh

    v = np.ascontiguousarray(mesh.vertices, dtype=np.float32)
    f = np.ascontiguousarray(mesh.faces, dtype=np.int32)
    xscene = rtcs.EmbreeScene(robust=True)
    _keep = TriangleMesh(xscene, v, f)
    pscene = ep.PacketScene([(v, f)])
    o, d = camera_rays(WIDTH, HEIGHT)
    n = len(o)

    # correctness on every ray of the benchmark
    ref = embreex_run(xscene, o, d)[0]
    t, prim, geom, u, vv, ng = pscene.intersect(o, d, tile_width=WIDTH, threads=2)
    hit = prim >= 0
    mismatch_prim = int(np.sum(prim != ref["primID"]))
    mismatch_t = int(np.sum(t[hit] != ref["tfar"][hit]))
    so, sd, stfar = shadow_rays(o[hit], d[hit], t[hit], ng[hit])
    perm = np.random.default_rng(0).permutation(len(so))
    sso, ssd, sstfar = so[perm], sd[perm], stfar[perm]
    occ = pscene.occluded(so, sd, stfar, threads=2)
    occ_ref = embreex_run(xscene, so, sd, stfar, query="OCCLUDED")[0] == 0
    mismatch_occ = int(np.sum(occ != occ_ref))
    checks = dict(rays=n, hits=int(hit.sum()), primID_mismatches=mismatch_prim,
                  tfar_mismatches=mismatch_t, shadow_rays=len(so), occluded=int(occ.sum()),
                  occluded_mismatches=mismatch_occ)
    print(f"{name}: {f.shape[0]} triangles; checks {checks}", flush=True)

    cases = {
        "primary / embreex run": lambda th: embreex_run(xscene, o, d, threads=th),
        "primary / packets 4x4 tiles coherent": lambda th: pscene.intersect(o, d, tile_width=WIDTH, threads=th),
        "primary / packets 4x4 tiles incoherent": lambda th: pscene.intersect(
            o, d, tile_width=WIDTH, threads=th, coherent=False),
        "primary / packets 16x1 coherent": lambda th: pscene.intersect(o, d, threads=th),
        "shadow ordered / embreex run": lambda th: embreex_run(xscene, so, sd, stfar, "OCCLUDED", th),
        "shadow ordered / packets coherent": lambda th: pscene.occluded(so, sd, stfar, threads=th, coherent=True),
        "shadow ordered / packets incoherent": lambda th: pscene.occluded(
            so, sd, stfar, threads=th, coherent=False),
        "shadow scattered / embreex run": lambda th: embreex_run(xscene, sso, ssd, sstfar, "OCCLUDED", th),
        "shadow scattered / packets coherent": lambda th: pscene.occluded(
            sso, ssd, sstfar, threads=th, coherent=True),
        "shadow scattered / packets incoherent": lambda th: pscene.occluded(
            sso, ssd, sstfar, threads=th, coherent=False),
    }
    for case, fn in cases.items():
        count = n if case.startswith("primary") else len(so)
        for th in THREADS:
            sec = median_time(lambda: fn(th))
            row = dict(mesh=name, triangles=int(f.shape[0]), case=case, threads=th, rays=count,
                       seconds=sec, mrays_per_s=count / sec / 1e6)
            rows.append(row)
            print(f"  {case:42s} {th} thr  {row['mrays_per_s']:7.1f} Mrays/s  ({sec * 1e3:7.1f} ms)", flush=True)
    pscene.close()
    return checks


def main():
    load_before = os.getloadavg()
    rows, checks = [], {}
    for name, sub in (("icosphere5", 5), ("icosphere8", 8)):
        mesh = trimesh.creation.icosphere(subdivisions=sub)
        checks[name] = bench_mesh(name, mesh, rows)

    # summary table: Mrays/s, threads 1 / 2
    print()
    print(f"{'case':44s} " + "  ".join(f"{m:>17s}" for m in checks))
    for case in dict.fromkeys(r["case"] for r in rows):
        cells = []
        for m in checks:
            vals = [r["mrays_per_s"] for r in rows if r["case"] == case and r["mesh"] == m]
            cells.append(f"{vals[0]:7.1f} / {vals[1]:7.1f}")
        print(f"{case:44s} " + "  ".join(f"{c:>17s}" for c in cells))

    import embreex
    import numba

    out = dict(
        benchmark="bench_packets",
        image=[WIDTH, HEIGHT],
        repeats=REPEATS,
        statistic="median after one warm-up",
        machine=dict(cpus=os.cpu_count(), platform=platform.platform(), python=platform.python_version(),
                     load_average_before=load_before, load_average_after=os.getloadavg()),
        versions=dict(numpy=np.__version__, numba=numba.__version__, trimesh=trimesh.__version__,
                      embreex=getattr(embreex, "__version__", "unknown"),
                      embree=ep._embree().version, library=str(ep.library_path())),
        checks=checks,
        rows=rows,
    )
    path = ROOT / "results" / "bench_packets.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=2))
    print(f"\nwrote {path}")


if __name__ == "__main__":
    main()
