"""Embree 4 packets (raylab.trace.packets) against embreex ``EmbreeScene.run``.

Run: ``python benchmarks/bench_packets.py`` (prints a table, writes results/bench_packets.json).

Figures (2 cores shared with other sessions and a noisy host; Mrays/s, threads 1 / 2,
last run, which wrote results/bench_packets.json; the module docstring of
benchmarks/README.md gives the ranges over two runs):

    case                                     icosphere5 (20k)  icosphere8 (1.3M)  sphere5+plane
    primary / embreex run                       8.7 /  14.4       5.2 /   9.1     13.7 /  18.4
    primary / packets 4x4 tiles coherent       29.6 /  49.3      10.5 /  18.4     38.7 /  66.4
    primary / packets 4x4 tiles incoherent      8.3 /  14.5       4.7 /   8.7     15.1 /  23.8
    primary / packets 16x1 coherent            26.2 /  50.5       8.1 /  12.1     34.3 /  64.7
    shadow ordered / embreex run                6.9 /  10.5       3.0 /   4.8     13.3 /  15.0
    shadow ordered / packets coherent          21.6 /  32.1       2.8 /   6.6     28.2 /  51.8
    shadow ordered / packets incoherent        10.9 /  19.9       3.3 /   4.3     16.5 /  26.6
    shadow scattered / embreex run              4.7 /   8.0       1.1 /   2.7      9.6 /  16.5
    shadow scattered / packets coherent         2.0 /   4.2       0.6 /   1.0      5.2 /   8.6
    shadow scattered / packets incoherent       4.3 /   8.1       1.3 /   2.2     11.2 /  17.0
    primary 4x4 coherent / embreex run         3.41x / 3.41x     2.02x / 2.03x    2.82x / 3.60x

The previous run gave 5.80x / 2.71x, 3.09x / 2.47x and 3.00x / 3.52x for the last line
(its 1-thread embreex figure on 20k was 4.8: noise).  Checked against embreex on every
primary ray (4x4 tiles, 2 threads: 0 primID/geomID and 0 tfar mismatches on 1,048,576
rays per scene) and every image-order shadow ray (0 occlusion mismatches on ~600,000
rays per scene).  The 2-thread embreex figures use a reused thread pool, like the packet
backend's.

Scenes: ``trimesh.creation.icosphere(subdivisions=5)`` (20,480 triangles) and
``subdivisions=8`` (1,310,720), unit radius, seen by a 1024x1024 pinhole camera at
z = 3 (45 degree field of view); and "sphere5+plane", the geometry and camera of
``benchmarks/scenes/direct.toml`` (an icosphere of radius 0.7 resting on a 10x10
two-triangle plane, camera at (0, 1.5, 4) looking at (0, 0.7, 0)), the issue-8 scene.  Queries: primary rays (intersect),
shadow rays (occluded) from the hit points toward a point light, in image order
("ordered") and randomly permuted ("scattered").  Every figure is the median of 5 timed runs after one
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

from raylab.trace import packets as ep  # noqa: E402

WIDTH = HEIGHT = 1024
REPEATS = 5
THREADS = (1, 2)
LIGHT = np.array([3.0, 4.0, 5.0], np.float32)


def camera_rays(width, height, eye=(0.0, 0.0, 3.0), look_at=(0.0, 0.0, 0.0), fov_deg=45.0):
    """Row-major pinhole camera rays (image y down), unit float32 directions."""
    eye, look_at = np.asarray(eye, float), np.asarray(look_at, float)
    fwd = (look_at - eye) / np.linalg.norm(look_at - eye)
    right = np.cross(fwd, [0.0, 1.0, 0.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    half = np.tan(np.radians(fov_deg) / 2)
    ys, xs = np.mgrid[0:height, 0:width]
    sx = ((xs + 0.5) / width * 2 - 1) * half
    sy = (1 - (ys + 0.5) / height * 2) * half
    d = (fwd + sx[..., None] * right + sy[..., None] * up).reshape(-1, 3)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    o = np.broadcast_to(eye, d.shape)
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


_EMBREEX_POOL = ThreadPoolExecutor(max(THREADS))  # reused, as the packet backend's workers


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
    return list(_EMBREEX_POOL.map(one, chunks))


def sphere_on_plane():
    """Scene (a) of bench_frames (benchmarks/scenes/direct.toml): a 20k-triangle sphere of
    radius 0.7 resting on a 10x10 two-triangle plane, seen from (0, 1.5, 4)."""
    sphere = trimesh.creation.icosphere(subdivisions=5, radius=0.7)
    sphere.apply_translation([0.0, 0.7, 0.0])
    plane_v = np.array([[-5, 0, -5], [-5, 0, 5], [5, 0, -5], [5, 0, 5]], np.float32)
    plane_f = np.array([[0, 1, 3], [0, 3, 2]], np.int32)  # as raylab's make_plane(segments=1)
    return [(sphere.vertices, sphere.faces), (plane_v, plane_f)], dict(eye=(0.0, 1.5, 4.0), look_at=(0.0, 0.7, 0.0))


def bench_mesh(name, meshes, camera, rows):
    from embreex import rtcore_scene as rtcs
    from embreex.mesh_construction import TriangleMesh

    meshes = [(np.ascontiguousarray(v, dtype=np.float32), np.ascontiguousarray(f, dtype=np.int32))
              for v, f in meshes]
    n_tri = sum(f.shape[0] for _, f in meshes)
    xscene = rtcs.EmbreeScene(robust=True)
    _keep = [TriangleMesh(xscene, v, f) for v, f in meshes]
    pscene = ep.PacketScene(meshes)
    o, d = camera_rays(WIDTH, HEIGHT, **camera)
    n = len(o)

    # correctness on every ray of the benchmark
    ref = embreex_run(xscene, o, d)[0]
    t, prim, geom, u, vv, ng = pscene.intersect(o, d, tile_width=WIDTH, threads=2)
    hit = prim >= 0
    mismatch_prim = int(np.sum((prim != ref["primID"]) | (geom != ref["geomID"])))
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
    print(f"{name}: {n_tri} triangles; checks {checks}", flush=True)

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
            row = dict(mesh=name, triangles=int(n_tri), case=case, threads=th, rays=count,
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
        checks[name] = bench_mesh(name, [(mesh.vertices, mesh.faces)], {}, rows)
    meshes, camera = sphere_on_plane()
    checks["sphere5+plane"] = bench_mesh("sphere5+plane", meshes, camera, rows)

    # summary table: Mrays/s, threads 1 / 2
    print()
    print(f"{'case':44s} " + "  ".join(f"{m:>17s}" for m in checks))
    for case in dict.fromkeys(r["case"] for r in rows):
        cells = []
        for m in checks:
            vals = [r["mrays_per_s"] for r in rows if r["case"] == case and r["mesh"] == m]
            cells.append(f"{vals[0]:7.1f} / {vals[1]:7.1f}")
        print(f"{case:44s} " + "  ".join(f"{c:>17s}" for c in cells))
    ratios = {}
    for m in checks:
        def rate(case, th):
            return next(r["mrays_per_s"] for r in rows if r["case"] == case and r["mesh"] == m and r["threads"] == th)
        ratios[m] = {th: rate("primary / packets 4x4 tiles coherent", th) / rate("primary / embreex run", th)
                     for th in THREADS}
    print(f"{'primary 4x4 coherent / embreex run':44s} "
          + "  ".join(f"{ratios[m][1]:6.2f}x / {ratios[m][2]:5.2f}x" for m in checks))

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
        primary_ratio_to_embreex=ratios,
        rows=rows,
    )
    path = ROOT / "results" / "bench_packets.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=2))
    print(f"\nwrote {path}")


if __name__ == "__main__":
    main()
