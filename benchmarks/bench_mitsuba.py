"""raylab against Mitsuba 3 (issue 20): scene (a), the same meshes and camera, side by side.

Run: ``python benchmarks/bench_mitsuba.py [--sizes 512,1024] [--repeats N] [--fresh N
[--compare TREE,...] [--bytecode] [--fresh-only]]`` —
prints a table, writes ``results/bench_mitsuba.json``. Needs the optional extra
``pip install -e ".[bench]"`` (``mitsuba``; Dr.Jit's LLVM backend wants LLVM 19, Debian's
``libllvm19``: LLVM 15 and 16 abort on the first render here); without Mitsuba it prints one
line saying so and exits 0.

Scene (a) is ``benchmarks/scenes/direct.toml``: raylab's own world meshes (the 20k-triangle
sphere and the plane, vertex normals included) are written to PLY files and loaded by Mitsuba,
whose perspective sensor has the same position, target, up and vertical field of view; the point
and the spot light stand at raylab's positions. Materials differ (the GL model against Mitsuba's
BSDFs: a rough plastic ball on a diffuse floor); the ray counts are what is compared like for
like: Mitsuba's ``direct`` integrator with ``emitter_samples = 2, bsdf_samples = 0`` casts one
primary ray and two shadow rays per hit at 1 spp (raylab: one per light where it lights the
point), and its default ``direct`` (one emitter and one BSDF sample) is timed too. Both render
on two threads (Dr.Jit's pool and raylab's), Mitsuba with ``llvm_ad_rgb``.

Timing, in one process: each renderer's first frame at each size ("cold": raylab's numba
kernels are loaded, Mitsuba traces and compiles or loads its kernels), then rounds in which
raylab's frame and each Mitsuba integrator's frame are rendered in turn ("warm", medians over
the rounds; the ratio is raylab / Mitsuba). A hit-mask check counts the pixels where one
renderer sees geometry and the other the background (Mitsuba's ``depth`` AOV at the pixel centres,
as raylab's one-sample rays, against raylab's ``object_id``). ``--fresh N``: N alternated fresh processes each, ``raylab render`` of the scene
at 512x512 against a script that imports Mitsuba, loads the scene and renders its first frame;
raylab's own script of the same steps (import, scene, first frame into numpy, no file
written) is timed beside them. ``--compare TREE,...`` adds ``raylab render`` of other checkouts (e.g. ``/work/main``) to each
round, alternated with the others; ``--fresh-only`` skips the in-process part. A fresh process
imports raylab's modules from their bytecode caches where Python may write them (it compiles the
sources otherwise, in every process: ``PYTHONDONTWRITEBYTECODE``); ``--bytecode`` lets the
warm-up round write them, as an installed raylab's first run does. What was run is in the JSON.
"""

from __future__ import annotations

import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
SCENE = ROOT / "benchmarks" / "scenes" / "direct.toml"
LLVM19 = Path("/usr/lib/x86_64-linux-gnu/libLLVM-19.so")
VARIANT = "llvm_ad_rgb"


def mitsuba_or_none():
    """The ``mitsuba`` module with the LLVM variant set, or None (with the reason printed)."""
    if LLVM19.exists():
        os.environ.setdefault("DRJIT_LIBLLVM_PATH", str(LLVM19))
    try:
        import mitsuba
    except ImportError:
        print("bench_mitsuba: skipped, Mitsuba 3 is not installed (pip install -e \".[bench]\")")
        return None
    try:
        mitsuba.set_variant(VARIANT)
    except (ImportError, AttributeError, ValueError) as err:
        print(f"bench_mitsuba: skipped, Mitsuba's {VARIANT} variant is unavailable ({err})")
        return None
    return mitsuba


def write_ply(path, vertices, faces, normals):
    """A binary PLY of float32 positions and normals and int32 triangles."""
    header = (f"ply\nformat binary_little_endian 1.0\nelement vertex {len(vertices)}\n"
              "property float x\nproperty float y\nproperty float z\n"
              "property float nx\nproperty float ny\nproperty float nz\n"
              f"element face {len(faces)}\nproperty list uchar int vertex_indices\nend_header\n")
    rows = np.hstack([vertices, normals]).astype("<f4")
    tris = np.empty(len(faces), dtype=[("n", "u1"), ("i", "<i4", 3)])
    tris["n"], tris["i"] = 3, faces
    with open(path, "wb") as f:
        f.write(header.encode("ascii"))
        f.write(rows.tobytes())
        f.write(tris.tobytes())


def mitsuba_scene_dict(scene, folder, integrator):
    """Mitsuba's scene of raylab's ``scene`` as JSON-able data: its world meshes as PLY files in
    ``folder``, transforms as ``{"look_at": [origin, target, up]}`` (:data:`LOAD` makes them
    ``ScalarTransform4f``)."""
    from raylab.render import SceneGeometry
    from raylab.scene.lights import resolve_lights

    geometry = SceneGeometry(scene)
    cam = scene.camera
    up = getattr(cam, "up", (0.0, 1.0, 0.0))
    doc = {
        "type": "scene",
        "integrator": integrator,
        "sensor": {
            "type": "perspective", "fov": cam.fov_deg, "fov_axis": "y",
            "to_world": {"look_at": [list(cam.position), list(cam.look_at), list(up)]},
            "film": {"type": "hdrfilm", "width": cam.width, "height": cam.height, "rfilter": {"type": "box"}},
            "sampler": {"type": "independent", "sample_count": 1},
        },
    }
    bsdfs = ({"type": "roughplastic", "alpha": 0.1}, {"type": "diffuse"})
    for k, (obj, mesh) in enumerate(zip(scene.objects, geometry.meshes)):
        path = Path(folder) / f"{obj.name}.ply"
        write_ply(path, mesh.vertices, mesh.faces, mesh.vertex_normals)
        doc[obj.name] = {"type": "ply", "filename": str(path), "bsdf": bsdfs[min(k, 1)]}
    geometry.close()
    for light, gl in zip(scene.lights, resolve_lights(scene)):
        position = [float(x) for x in gl.position[:3]]
        if gl.spot_cutoff_deg < 180.0:
            target = [p + d for p, d in zip(position, gl.spot_direction)]
            doc[light.name] = {"type": "spot", "cutoff_angle": float(gl.spot_cutoff_deg),
                               "intensity": {"type": "rgb", "value": [10.0, 10.0, 10.0]},
                               "to_world": {"look_at": [position, target, [0.0, 1.0, 0.0]
                                                        if abs(gl.spot_direction[1]) < 0.99 else [1.0, 0.0, 0.0]]}}
        else:
            doc[light.name] = {"type": "point", "position": position,
                               "intensity": {"type": "rgb", "value": [10.0, 10.0, 10.0]}}
    return doc


#: Source of ``load(mi, doc)``: Mitsuba's scene from :func:`mitsuba_scene_dict`'s data (run here and
#: in the fresh processes).
LOAD = """
def load(mi, doc):
    def build(node):
        if isinstance(node, dict):
            if set(node) == {"look_at"}:
                origin, target, up = node["look_at"]
                return mi.ScalarTransform4f().look_at(origin=origin, target=target, up=up)
            return {key: build(value) for key, value in node.items()}
        return node
    return mi.load_dict(build(doc))
"""
exec(LOAD)


INTEGRATORS = {
    "direct_e2_b0": {"type": "direct", "emitter_samples": 2, "bsdf_samples": 0},
    "direct_default": {"type": "direct"},
}


def _timed(fn):
    start = time.perf_counter()
    out = fn()
    return time.perf_counter() - start, out


def in_process(mi, sizes, repeats):
    import drjit as dr

    from raylab.config import load_scene
    from raylab.render import render
    from raylab.runtime import keep_freed_memory

    keep_freed_memory()
    dr.set_thread_count(2)
    base = load_scene(SCENE).with_render(threads=2)
    results = {}
    with tempfile.TemporaryDirectory() as folder:
        for n in sizes:
            scene = replace(base, camera=replace(base.camera, width=n, height=n))
            frames = {"raylab": lambda scene=scene: render(scene)}
            cold = {}
            cold["raylab"], first = _timed(frames["raylab"])
            loaded = {}
            for name, integrator in INTEGRATORS.items():
                loaded[name] = load(mi, mitsuba_scene_dict(scene, folder, integrator))
                frames[name] = lambda s=loaded[name]: np.asarray(mi.render(s, spp=1, seed=0))
                cold[name], _ = _timed(frames[name])
            aov_doc = mitsuba_scene_dict(scene, folder, {"type": "aov", "aovs": "dd.y:depth"})
            aov_doc["sensor"]["sampler"] = {"type": "stratified", "sample_count": 1, "jitter": False}  # pixel centres
            aov = load(mi, aov_doc)
            depth = np.asarray(mi.render(aov, spp=1, seed=0))[..., 0]
            mitsuba_hit = depth > 0
            raylab_hit = first.object_id >= 0
            disagree = min(int(np.count_nonzero(mitsuba_hit != raylab_hit)),
                           int(np.count_nonzero(mitsuba_hit[:, ::-1] != raylab_hit)))  # either image handedness
            warm = {name: [] for name in frames}
            for _ in range(repeats):
                for name, fn in frames.items():  # interleaved: raylab, then each Mitsuba integrator
                    warm[name].append(_timed(fn)[0])
            med = {name: statistics.median(t) for name, t in warm.items()}
            results[f"{n}x{n}"] = {
                "cold_s": cold, "warm_s": med,
                "warm_ratio_raylab_to": {name: med["raylab"] / med[name] for name in INTEGRATORS},
                "warm_range_s": {name: [min(t), max(t)] for name, t in warm.items()},
                "hit_mask_disagreements": disagree, "pixels": n * n,
                "raylab_rays": first.stats["rays"],
            }
    return results


FRESH_MITSUBA = """
import json, sys
import drjit as dr, mitsuba as mi, numpy as np
mi.set_variant({variant!r})
dr.set_thread_count(2)
""" + LOAD + """
image = np.asarray(mi.render(load(mi, json.load(open(sys.argv[1]))), spp=1, seed=0))
"""

#: raylab's counterpart of :data:`FRESH_MITSUBA`: import, scene file, first frame into numpy, no
#: file written; the process ends as ``raylab render``'s does (``os._exit``, no LLVM tear-down).
FRESH_RAYLAB_SCRIPT = """
import os, sys
from raylab.config import load_scene
from raylab.render import render
from raylab.runtime import keep_freed_memory
keep_freed_memory()
image = render(load_scene(sys.argv[1]).with_render(threads=2)).image
os._exit(0)
"""


def fresh_processes(count, compare=(), bytecode=False):
    """Medians of ``count`` alternated fresh processes (after one round that warms the file and
    kernel caches): ``raylab render`` of scene (a) at 512x512 (writing its PNG, NPY, EXR and JSON),
    and a script that imports Mitsuba, loads the same scene (its meshes exported beforehand) and
    renders its first frame with ``direct`` (2 emitter samples, no BSDF sample) into numpy; with
    ``compare`` (other checkouts' roots), their ``raylab render`` too, in every round (the order
    reversed every other round). ``bytecode``: the warm-up round may write the ``.pyc`` files of
    raylab's modules even where ``PYTHONDONTWRITEBYTECODE`` is set (every round reads them then)."""
    from raylab.config import load_scene

    env = dict(os.environ)
    if LLVM19.exists():
        env.setdefault("DRJIT_LIBLLVM_PATH", str(LLVM19))
    warm_env = {k: v for k, v in env.items() if not (bytecode and k == "PYTHONDONTWRITEBYTECODE")}
    trees = {"raylab": ROOT} | {str(Path(tree).resolve()): Path(tree).resolve() for tree in compare}
    seconds = {name: [] for name in (*trees, "raylab_script", "mitsuba")}
    with tempfile.TemporaryDirectory() as folder:
        doc = Path(folder) / "scene.json"
        doc.write_text(json.dumps(mitsuba_scene_dict(load_scene(SCENE), folder, INTEGRATORS["direct_e2_b0"])))
        commands = {name: ([sys.executable, "-m", "raylab.cli", "render", str(SCENE), "--threads", "2", "-o",
                            str(Path(folder) / f"raylab{k}.png")], tree) for k, (name, tree) in enumerate(trees.items())}
        commands["raylab_script"] = ([sys.executable, "-c", FRESH_RAYLAB_SCRIPT, str(SCENE)], ROOT)
        commands["mitsuba"] = ([sys.executable, "-c", FRESH_MITSUBA.replace("{variant!r}", repr(VARIANT)), str(doc)], ROOT)
        for round_ in range(count + 1):
            round_env = warm_env if round_ == 0 else env
            for name in (list(commands) if round_ % 2 == 0 else list(commands)[::-1]):
                command, tree = commands[name]
                start = time.perf_counter()
                subprocess.run(command, check=True, capture_output=True, env=dict(round_env, PYTHONPATH=str(tree)),
                               cwd=tree)
                seconds[name].append(time.perf_counter() - start)
    timed = {name: t[1:] for name, t in seconds.items()}
    r, m = statistics.median(timed["raylab"]), statistics.median(timed["mitsuba"])
    return {"raylab_render_process_s": r, "mitsuba_process_s": m, "ratio": r / m, "processes": count,
            "raylab_range_s": [min(timed["raylab"]), max(timed["raylab"])],
            "mitsuba_range_s": [min(timed["mitsuba"]), max(timed["mitsuba"])],
            "paired_ratio_to_mitsuba": statistics.median(a / b for a, b in zip(timed["raylab"], timed["mitsuba"])),
            "raylab_script_process_s": statistics.median(timed["raylab_script"]),
            "raylab_script_paired_ratio_to_mitsuba": statistics.median(
                a / b for a, b in zip(timed["raylab_script"], timed["mitsuba"])),
            "compare": [{"tree": name, "render_process_s": statistics.median(timed[name]),
                         "range_s": [min(timed[name]), max(timed[name])],
                         "paired_ratio_this_to_it": statistics.median(a / b for a, b in zip(timed["raylab"], timed[name]))}
                        for name in trees if name != "raylab"],
            "bytecode_written_by_warm_up": bytecode,
            "pythondontwritebytecode": bool(os.environ.get("PYTHONDONTWRITEBYTECODE")),
            "load_average": list(os.getloadavg()), "seconds": timed}


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    mi = mitsuba_or_none()
    if mi is None:
        return 0
    sizes = [int(s) for s in argv[argv.index("--sizes") + 1].split(",")] if "--sizes" in argv else [512, 1024]
    repeats = int(argv[argv.index("--repeats") + 1]) if "--repeats" in argv else 9
    result = {"variant": VARIANT, "mitsuba": mi.__version__, "repeats": repeats,
              "sizes": {} if "--fresh-only" in argv else in_process(mi, sizes, repeats)}
    for size, r in result["sizes"].items():
        print(f"scene (a) {size}: warm raylab {r['warm_s']['raylab'] * 1e3:.1f} ms, "
              + ", ".join(f"{k} {r['warm_s'][k] * 1e3:.1f} ms (raylab / it {r['warm_ratio_raylab_to'][k]:.2f}x)"
                          for k in INTEGRATORS)
              + "; cold " + ", ".join(f"{k} {v:.3f} s" for k, v in r["cold_s"].items())
              + f"; hit mask disagrees on {r['hit_mask_disagreements']} of {r['pixels']} pixels")
    if "--fresh" in argv:
        compare = argv[argv.index("--compare") + 1].split(",") if "--compare" in argv else ()
        result["fresh"] = fresh_processes(int(argv[argv.index("--fresh") + 1]), compare, "--bytecode" in argv)
        f = result["fresh"]
        print(f"fresh process, 512²: raylab render {f['raylab_render_process_s']:.3f} s, Mitsuba "
              f"{f['mitsuba_process_s']:.3f} s: {f['ratio']:.2f}x (medians of {f['processes']} each; paired "
              f"{f['paired_ratio_to_mitsuba']:.2f}), load average {f['load_average'][0]:.1f}")
        print(f"  raylab's script (scene into numpy, no file written, as Mitsuba's): "
              f"{f['raylab_script_process_s']:.3f} s, paired {f['raylab_script_paired_ratio_to_mitsuba']:.2f}x Mitsuba")
        for c in f["compare"]:
            print(f"  {c['tree']}: raylab render {c['render_process_s']:.3f} s; this tree / it, paired: "
                  f"{c['paired_ratio_this_to_it']:.2f} (median)")
    folder = ROOT / "results"
    folder.mkdir(exist_ok=True)
    (folder / "bench_mitsuba.json").write_text(json.dumps(result, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
