"""The command line: a light ``--help``, ``raylab render`` overrides and outputs, the run/report glue."""

import json
import subprocess
import sys
import textwrap
import types
from pathlib import Path

import numpy as np
import pytest

from raylab import cli
from raylab.output import write_exr

ROOT = Path(__file__).resolve().parents[1]

# Top-level packages a parser build must not import (and raylab modules beyond the CLI's own).
HEAVY = {"numpy", "trimesh", "scipy", "colour", "matplotlib", "numba", "embreex", "PIL", "OpenEXR", "tqdm",
         "flip_evaluator"}
LIGHT_RAYLAB = {"raylab", "raylab.cli", "raylab.errors"}

SCENE = """\
background = [0.05, 0.05, 0.1]

[camera]
position = [0, 1.6, 5]
look_at = [0, 0.6, 0]
width = 24
height = 18
spp = 1

[render]
threads = 1
shadows = {shadows}

[light_model]
specular = "{specular}"

[[lights]]
position = [3, 5, 4, 1]

[[objects]]
name = "ball"
shape = {{ type = "sphere", radius = 0.6, subdivisions = 2 }}
translate = {translate}
material = "gold"
shading = "phong"

[[objects]]
name = "floor"
shape = {{ type = "plane" }}
scale = 4
material = "white_plastic"
"""

BASE = {"shadows": "true", "specular": "blinn-phong", "translate": "[0, 0.6, 0]"}


def _scene(tmp_path, name="scene.toml", **changes):
    path = tmp_path / name
    path.write_text(SCENE.format(**{**BASE, **changes}), encoding="utf-8")
    return path


def _render(capsys, scene, out, *flags):
    code = cli.main(["render", str(scene), "-o", str(out), *flags])
    captured = capsys.readouterr()
    return code, captured.err.strip("\n").splitlines(), captured.out


def _outputs(out):
    return [out.with_suffix(s) for s in (".png", ".npy", ".exr", ".json")]


def _read_exr(path):
    import OpenEXR

    with OpenEXR.File(str(path), separate_channels=True) as f:
        channels = f.channels()
        return {name: (ch.type(), np.array(ch.pixels)) for name, ch in channels.items()}


# ----------------------------------------------------------------------------- --help is light


@pytest.mark.parametrize("argv", [None, ["--help"], ["render", "--help"], ["run", "--help"], ["report", "--help"]],
                         ids=["build_parser", "help", "render-help", "run-help", "report-help"])
def test_parser_and_help_import_nothing_heavy(argv):
    """Building the parser, or printing any help, imports only the standard library and raylab.cli/errors."""
    code = textwrap.dedent(f"""
        import json, sys
        import raylab.cli
        argv = {argv!r}
        if argv is None:
            raylab.cli.build_parser()
        else:
            try:
                raylab.cli.main(argv)
            except SystemExit as exc:
                assert exc.code == 0, exc.code
        print(json.dumps(sorted(sys.modules)))
    """)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    modules = set(json.loads(proc.stdout.strip().splitlines()[-1]))
    assert not {m.split(".")[0] for m in modules} & HEAVY, sorted(m for m in modules if m.split(".")[0] in HEAVY)
    assert {m for m in modules if m.split(".")[0] == "raylab"} <= LIGHT_RAYLAB
    if argv:
        assert "usage: raylab" in proc.stdout


def test_python_m_raylab_cli_help():
    proc = subprocess.run([sys.executable, "-m", "raylab.cli", "--help"], capture_output=True, text=True,
                          timeout=60, cwd=ROOT)
    assert proc.returncode == 0 and proc.stderr == ""
    for command in ("render", "run", "report", "materials", "bench"):
        assert command in proc.stdout


def test_render_help_lists_the_override_options(capsys):
    with pytest.raises(SystemExit):
        cli.main(["render", "--help"])
    text = capsys.readouterr().out
    for option in ("--width", "--height", "--spp", "--set", "--explain", "KEY=VALUE"):
        assert option in text


# ----------------------------------------------------------------------------- --set values


@pytest.mark.parametrize("text, value", [
    ("phong", "phong"),
    ('"phong"', "phong"),
    ("false", False),
    ("64", 64),
    ("1.5", 1.5),
    ("[0, 1, 0]", [0, 1, 0]),
    ('{ preset = "gold", shininess = 60 }', {"preset": "gold", "shininess": 60}),
    ("object:ball", "object:ball"),
    ("", ""),
    ("1\nother = 2", "1\nother = 2"),  # not one TOML value: a bare string
])
def test_set_value_is_toml_or_a_bare_string(text, value):
    assert cli.parse_set_value(text) == value


# ----------------------------------------------------------------------------- render overrides


def test_size_and_spp_flags_change_the_render(tmp_path, capsys):
    scene = _scene(tmp_path)
    out = tmp_path / "out.png"
    code, err, stdout = _render(capsys, scene, out, "--width", "20", "--height", "10", "--spp", "4")
    assert code == 0, err
    assert np.load(out.with_suffix(".npy")).shape == (10, 20, 3)
    stats = json.loads(out.with_suffix(".json").read_text())
    assert (stats["width"], stats["height"], stats["spp"]) == (20, 10, 4)
    assert stats["overrides"] == {"camera.width": 20, "camera.height": 10, "camera.spp": 4}
    assert stdout.startswith(f"{out}: 20x10 spp 4, rays ")

    code, err, _ = _render(capsys, scene, tmp_path / "plain.png")
    assert code == 0, err
    assert np.load(tmp_path / "plain.npy").shape == (18, 24, 3)
    assert json.loads((tmp_path / "plain.json").read_text())["spp"] == 1


def test_set_changes_the_image_as_the_same_override_in_the_scene_file_does(tmp_path, capsys):
    """--set on the base scene == the edited scene file, bit for bit; and != the base scene."""
    base = _scene(tmp_path, "base.toml")
    edited = _scene(tmp_path, "edited.toml", shadows="false", specular="phong", translate="[0.3, 0.8, 0]")
    flags = ["--set", "render.shadows=false", "--set", "light_model.specular=phong",
             "--set", "objects[0].translate=[0.3, 0.8, 0]"]
    runs = {"set": (base, flags), "file": (edited, []), "base": (base, [])}
    images = {}
    for name, (scene, extra) in runs.items():
        code, err, _ = _render(capsys, scene, tmp_path / f"{name}.png", *extra)
        assert code == 0, (name, err)
        images[name] = np.load(tmp_path / f"{name}.npy")
    np.testing.assert_array_equal(images["set"], images["file"])
    assert images["set"].dtype == np.float32
    assert (tmp_path / "set.png").read_bytes() == (tmp_path / "file.png").read_bytes()
    assert not np.array_equal(images["set"], images["base"])


def test_each_set_alone_changes_the_image(tmp_path, capsys):
    """Every one of the three override kinds (string, bool, array by indexed path) reaches the renderer."""
    base = _scene(tmp_path)
    code, _, _ = _render(capsys, base, tmp_path / "base.png")
    assert code == 0
    reference = np.load(tmp_path / "base.npy")
    for i, setting in enumerate(["light_model.specular=phong", "render.shadows=false",
                                 "objects[0].translate=[0, 1, 0]"]):
        out = tmp_path / f"v{i}.png"
        code, err, _ = _render(capsys, base, out, "--set", setting)
        assert code == 0, err
        assert not np.array_equal(np.load(out.with_suffix(".npy")), reference), setting


def test_later_set_wins_and_set_overrides_a_shorthand(tmp_path, capsys):
    scene = _scene(tmp_path)
    out = tmp_path / "out.png"
    code, err, _ = _render(capsys, scene, out, "--width", "8", "--set", "camera.width=12",
                           "--set", "camera.height=6", "--set", "camera.height=4")
    assert code == 0, err
    assert np.load(out.with_suffix(".npy")).shape == (4, 12, 3)


BAD_OVERRIDES = [
    (["--set", "objects[7].shading=flat"], ["--set objects[7].shading=flat", "out of range"]),
    (["--set", "camera.widht=3"], ["--set camera.widht=3", "camera.widht = 3", "unknown key"]),
    (["--set", "camera.fov_deg=wide"], ["--set camera.fov_deg=wide", "camera.fov_deg = 'wide'"]),
    (["--set", "render.shadows=maybe"], ["--set render.shadows=maybe", "render.shadows = 'maybe'"]),
    (["--set", "light_model.specular=phongg"], ["--set light_model.specular=phongg", "'phongg'"]),
    (["--set", "objects[0].material.shininess=-3"], ["--set objects[0].material.shininess=-3", "-3"]),
    (["--set", "objects..shading=flat"], ["--set objects..shading=flat", "malformed"]),
    (["--set", "camera.width"], ["--set camera.width", "KEY=VALUE"]),
    (["--width", "0"], ["--width 0", "camera.width = 0", ">= 1"]),
    (["--height", "tall"], ["--height tall", "camera.height = 'tall'"]),
    (["--spp", "3"], ["--spp 3", "camera.spp = 3", "perfect square"]),
]


@pytest.mark.parametrize("flags, needles", BAD_OVERRIDES, ids=[" ".join(f) for f, _ in BAD_OVERRIDES])
def test_bad_override_is_one_line_exit_2_nothing_written(tmp_path, capsys, flags, needles):
    scene = _scene(tmp_path)
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    code, err, stdout = _render(capsys, scene, out_dir / "render.png", *flags)
    assert code == 2, err
    assert len(err) == 1, err
    assert err[0].startswith("raylab: error: ") and "Traceback" not in err[0]
    for needle in needles:
        assert needle in err[0], (needle, err[0])
    assert stdout == ""
    assert list(out_dir.iterdir()) == []


def test_bad_override_in_a_subprocess_exits_2(tmp_path):
    scene = _scene(tmp_path)
    out = tmp_path / "out.png"
    proc = subprocess.run([sys.executable, "-m", "raylab.cli", "render", str(scene), "-o", str(out),
                           "--set", "camera.spp=5"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and "--set camera.spp=5" in proc.stderr
    assert not any(p.exists() for p in _outputs(out))


def test_explain_still_prints_the_plan(tmp_path, capsys):
    scene = _scene(tmp_path)
    out = tmp_path / "out.png"
    code, err, stdout = _render(capsys, scene, out, "--explain", "--set", "render.shadows=false")
    assert code == 0, err
    lines = stdout.splitlines()
    assert len(lines) >= 2 and lines[-1].startswith(f"{out}: 24x18 spp 1")


# ----------------------------------------------------------------------------- EXR


def test_write_exr_round_trips_bit_for_bit(tmp_path):
    rng = np.random.default_rng(7)
    image = (rng.standard_normal((9, 13, 3)) * 10.0).astype(np.float32)
    image[0, 0] = [np.inf, -np.inf, 0.0]
    image[0, 1] = [-0.0, np.float32(1e-42), np.finfo(np.float32).max]  # a subnormal, the largest float
    image[0, 2, 0] = np.nan
    path = write_exr(tmp_path / "a.exr", image)
    assert path == tmp_path / "a.exr"
    channels = _read_exr(path)
    import OpenEXR

    assert sorted(channels) == ["B", "G", "R"]
    for i, name in enumerate("RGB"):
        kind, pixels = channels[name]
        assert kind == OpenEXR.FLOAT
        assert pixels.dtype == np.float32 and pixels.shape == (9, 13)
        np.testing.assert_array_equal(pixels.view(np.uint32), image[..., i].view(np.uint32))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.exr"]  # no temporary file left


def test_write_exr_keeps_float64_input_as_float32_and_refuses_other_shapes(tmp_path):
    image = np.linspace(0.0, 2.0, 4 * 5 * 3).reshape(4, 5, 3)
    channels = _read_exr(write_exr(tmp_path / "b.exr", image))
    np.testing.assert_array_equal(np.stack([channels[c][1] for c in "RGB"], axis=-1), image.astype(np.float32))
    with pytest.raises(ValueError, match="H, W, 3"):
        write_exr(tmp_path / "c.exr", np.zeros((4, 5, 4), np.float32))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b.exr"]


def test_render_writes_the_linear_exr_beside_the_npy(tmp_path, capsys):
    scene = _scene(tmp_path)
    out = tmp_path / "out.png"
    code, err, _ = _render(capsys, scene, out)
    assert code == 0, err
    linear = np.load(out.with_suffix(".npy"))
    channels = _read_exr(out.with_suffix(".exr"))
    exr = np.stack([channels[c][1] for c in "RGB"], axis=-1)
    assert exr.dtype == np.float32
    np.testing.assert_array_equal(exr.view(np.uint32), linear.view(np.uint32))  # linear, no sRGB
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.exr", "out.json", "out.npy", "out.png", "scene.toml"]


def test_render_writes_the_png_of_its_npy_encoded_on_the_second_thread(tmp_path, capsys):
    """The PNG (encoded on a thread of its own while the NPY, EXR and JSON encode) holds
    encode_srgb8 of the very image in the .npy."""
    from PIL import Image

    from raylab.output import encode_srgb8

    out = tmp_path / "out.png"
    code, err, _ = _render(capsys, _scene(tmp_path), out)
    assert code == 0, err
    with Image.open(out) as png:
        np.testing.assert_array_equal(np.asarray(png.convert("RGB")), encode_srgb8(np.load(out.with_suffix(".npy"))))


def test_a_png_encoding_error_on_its_thread_reaches_the_caller_and_nothing_is_written(tmp_path, capsys, monkeypatch):
    import raylab.output

    def broken(image):
        raise MemoryError("no room for the PNG")

    monkeypatch.setattr(raylab.output, "png_bytes", broken)
    out = tmp_path / "out.png"
    with pytest.raises(MemoryError, match="no room for the PNG"):  # a bug, not bad input: it keeps its traceback
        cli.main(["render", str(_scene(tmp_path)), "-o", str(out)])
    assert not [p for p in _outputs(out) if p.exists()]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.toml"]


# ----------------------------------------------------------------------------- output paths


@pytest.mark.parametrize("suffix", [".png", ".npy", ".exr", ".json"])
def test_an_output_that_is_a_directory_writes_nothing(tmp_path, capsys, suffix):
    scene = _scene(tmp_path)
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    out = out_dir / "render.png"
    blocker = out.with_suffix(suffix)
    blocker.mkdir()
    code, err, stdout = _render(capsys, scene, out)
    assert code == 2
    assert len(err) == 1 and str(blocker) in err[0] and "directory" in err[0], err
    assert stdout == ""
    assert [p.name for p in out_dir.iterdir()] == [blocker.name] and list(blocker.iterdir()) == []


def test_output_folder_missing_writes_nothing(tmp_path, capsys):
    scene = _scene(tmp_path)
    code, err, _ = _render(capsys, scene, tmp_path / "nowhere" / "render.png")
    assert code == 2 and len(err) == 1 and "does not exist" in err[0]
    assert not (tmp_path / "nowhere").exists()


# ----------------------------------------------------------------------------- run / report glue


def _fake_module(monkeypatch, name, **functions):
    module = types.ModuleType(name)
    module.__dict__.update(functions)
    monkeypatch.setitem(sys.modules, name, module)
    return module


def test_run_prints_each_report_then_always_rewrites_the_index(tmp_path, capsys, monkeypatch):
    calls = {}
    results = tmp_path / "res"

    def run_suite(paths, **kwargs):
        calls["run_suite"] = (list(paths), kwargs)
        return [results / "alpha" / "0123456789ab"]

    def write_index(*args, **kwargs):
        calls["write_index"] = (args, kwargs)
        return Path(args[0]) / "index.html"

    _fake_module(monkeypatch, "raylab.experiment", run_suite=run_suite, default_experiment_paths=lambda: [])
    _fake_module(monkeypatch, "raylab.report", write_index=write_index)
    code = cli.main(["run", "a.toml", "--results", str(results), "--threads", "2", "--no-progress"])
    assert code == 0
    paths, kwargs = calls["run_suite"]
    assert paths == [Path("a.toml")]
    assert kwargs == {"results_root": str(results), "full": False, "progress": False, "threads": 2, "report": True}
    assert calls["write_index"] == ((results,), {})  # one experiment: the index is rewritten all the same
    lines = capsys.readouterr().out.splitlines()
    assert lines[0] == f"alpha: {results / 'alpha' / '0123456789ab' / 'report.html'}"
    assert lines[1] == f"index: {results / 'index.html'}"
    assert lines[2].startswith("1 experiment(s) in ") and lines[2].endswith(" s") and len(lines) == 3


def test_run_with_no_report_writes_neither_reports_nor_index(tmp_path, capsys, monkeypatch):
    calls = {}

    def run_suite(paths, **kwargs):
        calls["run_suite"] = kwargs
        return [tmp_path / "a" / "1", tmp_path / "b" / "2"]

    _fake_module(monkeypatch, "raylab.experiment", run_suite=run_suite, default_experiment_paths=lambda: [])
    _fake_module(monkeypatch, "raylab.report")  # no write_index: calling it would fail
    assert cli.main(["run", "a.toml", "b.toml", "--results", str(tmp_path), "--no-report", "--full"]) == 0
    assert calls["run_suite"]["report"] is False and calls["run_suite"]["full"] is True
    lines = capsys.readouterr().out.splitlines()
    assert lines[:2] == [f"a: {tmp_path / 'a' / '1' / 'table.csv'}", f"b: {tmp_path / 'b' / '2' / 'table.csv'}"]
    assert lines[2].startswith("2 experiment(s) in ") and len(lines) == 3


def test_run_without_experiments_is_one_line_exit_2(tmp_path, capsys, monkeypatch):
    _fake_module(monkeypatch, "raylab.experiment", run_suite=None, default_experiment_paths=lambda: [])
    assert cli.main(["run", "--results", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no experiment" in err[0]


def test_report_writes_each_report_and_the_index_of_a_folder_of_runs(tmp_path, capsys, monkeypatch):
    runs = [tmp_path / "a" / "1", tmp_path / "b" / "2"]
    written, indexed = [], []
    _fake_module(monkeypatch, "raylab.report",
                 find_runs=lambda root: runs if Path(root) == tmp_path else [Path(root)],
                 write_report=lambda run: written.append(run) or run / "report.html",
                 write_index=lambda *args: indexed.append(args) or Path(args[0]) / "index.html")
    assert cli.main(["report", str(tmp_path)]) == 0
    assert written == runs and indexed == [(tmp_path,)]
    assert capsys.readouterr().out.splitlines() == [
        str(runs[0] / "report.html"), str(runs[1] / "report.html"), f"index: {tmp_path / 'index.html'}"]

    written.clear()
    indexed.clear()
    # a run folder itself: its report, and the index two levels up that its report links to
    assert cli.main(["report", str(runs[0])]) == 0
    assert written == [runs[0]] and indexed == [(tmp_path,)]
    assert capsys.readouterr().out.splitlines() == [str(runs[0] / "report.html"), f"index: {tmp_path / 'index.html'}"]


def test_report_without_runs_is_one_line_exit_2(tmp_path, capsys, monkeypatch):
    _fake_module(monkeypatch, "raylab.report", find_runs=lambda root: [], write_report=None, write_index=None)
    assert cli.main(["report", str(tmp_path / "nothing")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no run folder" in err[0] and str(tmp_path / "nothing") in err[0]


def test_run_then_report_of_the_run_folder_end_to_end(tmp_path, capsys):
    """The real runner and report through the CLI: --no-report writes no index; reporting the run
    folder writes the index its report links to (results/index.html)."""
    scene = _scene(tmp_path)
    exp = tmp_path / "exp.toml"
    exp.write_text(textwrap.dedent(f"""
        [experiment]
        name = "cli_tiny"
        question = "Phong or Blinn-Phong?"
        scene = "{scene.name}"
        reference = "blinn"
        warmup = 1
        min_repeats = 1
        max_repeats = 1
        time_budget = 0
        metrics = ["rmse"]
        [common]
        "camera.width" = 12
        "camera.height" = 8
        [variants.blinn]
        "light_model.specular" = "blinn-phong"
        [variants.phong]
        "light_model.specular" = "phong"
    """), encoding="utf-8")
    results = tmp_path / "results"
    assert cli.main(["run", str(exp), "--results", str(results), "--no-progress", "--threads", "1",
                     "--no-report"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("cli_tiny: ") and lines[0].endswith("table.csv") and len(lines) == 2
    run_dir = Path(lines[0].split(": ", 1)[1]).parent
    assert run_dir.parent == results / "cli_tiny" and (run_dir / "table.json").is_file()
    assert not (run_dir / "report.html").exists() and not (results / "index.html").exists()

    assert cli.main(["report", str(run_dir)]) == 0
    assert capsys.readouterr().out.splitlines() == [str(run_dir / "report.html"), f"index: {results / 'index.html'}"]
    assert (run_dir / "report.html").is_file() and (results / "index.html").is_file()
    assert 'href="../../index.html"' in (run_dir / "report.html").read_text()


@pytest.mark.parametrize("argv, named", [
    (["render", "configs/default.toml", "-o", "x.png", "--threads", "-1"], "--threads"),
    (["render", "configs/default.toml", "-o", "x.png", "--threads", "two"], "--threads"),
    (["render", "configs/default.toml"], "-o/--output"),
    (["run", "--threads", "0"], "--threads"),
    (["render", "configs/default.toml", "-o", "x.png", "--backend", "gpu"], "--backend"),
    (["frobnicate"], "COMMAND"),
])
def test_usage_errors_are_one_line(argv, named, capsys):
    """argparse's errors as raylab's others: one line on stderr naming the option, exit status 2."""
    from raylab.cli import main

    with pytest.raises(SystemExit) as info:
        main(argv)
    captured = capsys.readouterr()
    lines = captured.err.strip("\n").splitlines()
    assert info.value.code == 2 and captured.out == ""
    assert len(lines) == 1 and named in lines[0] and lines[0].startswith("raylab"), lines
    assert "usage:" not in lines[0]
