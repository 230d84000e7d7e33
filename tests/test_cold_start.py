"""What a rendering script imports stays light (issue 20): ``import raylab.config, raylab.render``
and reading a scene of procedural shapes import neither numba (its kernels are made on first
call, raylab.jit) nor trimesh, scipy, matplotlib or colour-science; ``raylab --help`` imports
no numpy. Checked in fresh processes by what is in ``sys.modules`` (the time itself is measured
in benchmarks/README.md, "Cold start", never here)."""

import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("numba", "llvmlite", "trimesh", "scipy", "matplotlib", "colour", "PIL", "OpenEXR", "flip_evaluator", "dask",
         "distributed")


def _loaded_after(code):
    """The top-level packages of HEAVY (and numpy) a fresh interpreter holds after ``code``."""
    probe = code + "\nimport json, sys\nprint(json.dumps(sorted({m.split('.')[0] for m in sys.modules})))\n"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True, cwd=ROOT,
                         env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"}).stdout
    loaded = set(json.loads(out.splitlines()[-1]))
    return loaded & set(HEAVY + ("numpy",))


def test_importing_config_and_render_loads_nothing_heavy():
    assert _loaded_after("import raylab.config, raylab.render") == {"numpy"}


def test_reading_a_procedural_scene_loads_nothing_heavy():
    loaded = _loaded_after("from raylab.config import load_scene\n"
                           "from raylab.render import render\n"
                           "scene = load_scene('benchmarks/scenes/direct.toml')\n"
                           "assert scene.objects[0].shape.faces.shape[0] > 1000\n")
    assert loaded == {"numpy"}


def test_a_frame_imports_numba_but_not_trimesh_scipy_spatial_or_plots():
    code = ("from dataclasses import replace\nfrom raylab.config import load_scene\n"
            "from raylab.render import render\nimport sys\n"
            "s = load_scene('benchmarks/scenes/direct.toml')\n"
            "render(replace(s, camera=replace(s.camera, width=32, height=32)))\n"
            "assert 'scipy.spatial' not in sys.modules\n")
    loaded = _loaded_after(code)
    assert {"numba", "numpy"} <= loaded
    assert not loaded & {"trimesh", "matplotlib", "colour"}


def test_cli_help_imports_no_numpy():
    code = ("import sys\nfrom raylab import cli\nsys.argv = ['raylab', '--help']\n"
            "try:\n    cli.main()\nexcept SystemExit:\n    pass\n")
    assert _loaded_after(code) == set()


def test_raylab_render_writes_its_files_without_colour_or_matplotlib(tmp_path):
    out = tmp_path / "frame.png"
    code = ("import sys\nfrom raylab import cli\n"
            f"sys.argv = ['raylab', 'render', 'benchmarks/scenes/direct.toml', '--width', '24', '--height', '16', "
            f"'-o', {str(out)!r}]\n"
            "assert cli.main() == 0\n")
    loaded = _loaded_after(code)
    assert out.exists() and out.with_suffix(".json").exists()
    assert not loaded & {"colour", "matplotlib", "trimesh", "scipy.spatial"}


def test_the_render_command_s_process_ends_at_once_with_its_output_flushed(tmp_path):
    """``python -m raylab.cli render`` ends with ``os._exit`` after writing (cli.entry): its
    summary line must still reach a pipe and every file be complete."""
    out = tmp_path / "frame.png"
    done = subprocess.run([sys.executable, "-m", "raylab.cli", "render", "benchmarks/scenes/direct.toml", "--width",
                           "24", "--height", "16", "-o", str(out)], capture_output=True, text=True, cwd=ROOT,
                          env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith(f"{out}: 24x16 spp 1, rays ")
    stats = json.loads(out.with_suffix(".json").read_text())
    assert (stats["width"], stats["height"]) == (24, 16)
    from PIL import Image

    with Image.open(out) as png:
        assert png.size == (24, 16)
    bad = subprocess.run([sys.executable, "-m", "raylab.cli", "render", "benchmarks/scenes/direct.toml", "-o",
                          str(tmp_path / "frame.txt")], capture_output=True, text=True, cwd=ROOT,
                         env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})
    assert bad.returncode == 2 and bad.stderr.startswith("raylab: error:")  # failures exit as before


#: Modules numba imports only when it refreshes its target context (its typing and lowering
#: registries), which its compiler does before compiling and its cache before loading.
_REGISTRY_MODULES = ("numba.np.arraymath", "numba.np.npyimpl", "numba.typed.typeddict")

_FRESH_RENDERS = """
import json, sys
import numpy as np
sys.path.insert(0, "tests/reference_renders")
from cases import CASES, compare, load_stored, render_case
from raylab import jit
problems = {f"{case.name} {backend} {threads}": compare(case, render_case(case, backend, threads), load_stored(case))
            for case in CASES for backend, threads in (("packets", 2), ("embreex", 1))}
from dataclasses import replace
from raylab.config import load_scene
from raylab.render import render
for k, path in enumerate(EXTRA):  # scenes beyond the stored cases: their images, for the test to compare
    scene = load_scene(path)
    np.save(f"{sys.argv[1]}/fresh{k}.npy", render(replace(scene, camera=replace(scene.camera, width=24, height=18))).image)
loaded = jit.loaded_kernels()
before = [m for m in REGISTRY if m in sys.modules]
square_sum = jit.njit(lambda a: (a * a).sum())  # in no cache: compiled here, numba refreshing first
value = float(square_sum(np.arange(10.0)))
after = [m for m in REGISTRY if m in sys.modules]
print(json.dumps({"problems": problems, "loaded": loaded, "before": before, "after": after, "value": value}))
"""


#: Scenes of other passes (the spectral path, GGX, the furnace) rendered in both processes.
_EXTRA_SCENES = ("configs/scenes/dispersion_bench.toml", "configs/scenes/ggx_sphere.toml",
                 "configs/scenes/furnace_sphere.toml")


def test_a_fresh_process_loads_cached_kernels_without_numba_s_registries_and_renders_the_stored_images(tmp_path):
    """raylab.jit.LoadingCache: in a fresh process whose kernels are all in numba's disk cache,
    every stored reference render comes out bit for bit (both backends), so do three scenes of
    other passes against this process's renders of them, no registry module of numba is
    imported on the way (the refresh a cache load would do is skipped), and a kernel in no cache
    is still compiled (numba's compiler refreshing first) and computes: sum of k^2 for k < 10 = 285."""
    from dataclasses import replace

    import numpy as np

    from raylab.config import load_scene
    from raylab.render import render

    sys.path.insert(0, str(ROOT / "tests" / "reference_renders"))
    try:
        from cases import CASES, render_case
    finally:
        sys.path.pop(0)
    for case in CASES:  # every signature those renders need, in numba's disk cache (compiled if not)
        for backend, threads in (("packets", 2), ("embreex", 1)):
            render_case(case, backend, threads)
    here = []
    for path in _EXTRA_SCENES:
        scene = load_scene(ROOT / path)
        here.append(render(replace(scene, camera=replace(scene.camera, width=24, height=18))).image)
    code = _FRESH_RENDERS.replace("REGISTRY", repr(_REGISTRY_MODULES)).replace("EXTRA", repr(_EXTRA_SCENES))
    out = subprocess.run([sys.executable, "-c", code, str(tmp_path)], capture_output=True, text=True, check=True,
                         cwd=ROOT, env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"}).stdout
    got = json.loads(out.splitlines()[-1])
    assert {name: p for name, p in got["problems"].items() if p} == {}
    for k, image in enumerate(here):
        np.testing.assert_array_equal(np.load(tmp_path / f"fresh{k}.npy"), image, err_msg=_EXTRA_SCENES[k])
    assert len(got["problems"]) == 2 * len(CASES)
    assert len(got["loaded"]) >= 10  # (a floor, so the check is not vacuous: 19 kernels today)
    assert got["before"] == []
    assert got["after"] == list(_REGISTRY_MODULES) and got["value"] == 285.0


_SCENE_A_KERNELS = """
import json
from dataclasses import replace
from raylab import jit
from raylab.config import load_scene
from raylab.render import render
scene = load_scene("benchmarks/scenes/direct.toml")
render(replace(scene, camera=replace(scene.camera, width=48, height=32)))
first = jit.loaded_kernels()
render(replace(scene, objects=tuple(replace(o, shading="exact") if o.name == "ball" else o for o in scene.objects),
               camera=replace(scene.camera, width=48, height=32)))
print(json.dumps({"scene_a": first, "with_exact_ball": jit.loaded_kernels()}))
"""


def test_a_frame_of_scene_a_loads_only_kernels_its_passes_use():
    """A fresh process's frame of scene (a) (opaque meshes, Phong shading, a point and a spot
    light, packets) loads no kernel of the passes it does not run: transmission, exact spheres,
    the unfused shadow sum; the same scene with its ball made an exact sphere does load the
    exact-sphere kernels (so the check can fail)."""
    out = subprocess.run([sys.executable, "-c", _SCENE_A_KERNELS], capture_output=True, text=True, check=True,
                         cwd=ROOT, env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"}).stdout
    got = json.loads(out.splitlines()[-1])
    unused = ("raylab.render.transmission.", "raylab.trace.spheres.", "raylab.render.shadows.")
    scene_a = got["scene_a"]
    assert scene_a and not [name for name in scene_a if name.startswith(unused)]
    assert any(name.startswith("raylab.scene.camera_directions.") for name in scene_a)  # what it does run
    assert any(name.startswith("raylab.render.fused.") for name in scene_a)
    exact = set(got["with_exact_ball"]) - set(scene_a)
    assert any(name.startswith("raylab.trace.spheres.") for name in exact)
