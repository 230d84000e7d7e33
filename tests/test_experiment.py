"""Tests of raylab.experiment: config validation, the runner on the real renderer, resumption."""

import argparse
import json
import textwrap
from pathlib import Path

import numpy as np
import pytest

from raylab import experiment as ex
from raylab.errors import ConfigError
from raylab.render import render as real_render

SCENE = """
[scene]
background = [0.1, 0.1, 0.1]
[scene.camera]
position = [0, 0, 4]
look_at = [0, 0, 0]
width = 16
height = 12
fov_deg = 40
[[scene.lights]]
position = [2, 2, 4]
[[scene.objects]]
name = "ball"
shape = { type = "sphere", subdivisions = 1 }
"""

VARIANTS = """
[variants.flat]
"objects[0].shading" = "flat"
[variants.exact]
"objects[0].shading" = "exact"
[variants.gouraud]
"objects[0].shading" = "gouraud"
"""


def _write(tmp_path, body, name="tiny.toml", *, repeats=2, extra=""):
    text = textwrap.dedent(f"""
        [experiment]
        name = "tiny"
        question = "How far are flat and Gouraud from exact normals?"
        reference = "exact"
        min_repeats = {repeats}
        max_repeats = {repeats}
        warmup = 1
        metrics = ["rmse", "psnr", "flip"]
        {extra}
    """) + SCENE + body
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


class CountingRender:
    """The real renderer, counting calls; raises KeyboardInterrupt at call number ``interrupt_at``."""

    def __init__(self, interrupt_at=None):
        self.calls = 0
        self.interrupt_at = interrupt_at

    def __call__(self, scene, *, threads=None):
        self.calls += 1
        if self.interrupt_at is not None and self.calls == self.interrupt_at:
            raise KeyboardInterrupt
        return real_render(scene, threads=threads)


def _table(run_dir):
    return json.loads((run_dir / "table.json").read_text())


# ----------------------------------------------------------------------------- key paths


def test_parse_key_path():
    assert ex.parse_key_path("objects[0].shape.subdivisions") == ["objects", 0, "shape", "subdivisions"]
    assert ex.parse_key_path("camera.width") == ["camera", "width"]
    for bad in ["", "objects[x]", "a..b", "objects[0]x", "[0]"]:
        with pytest.raises(ValueError):
            ex.parse_key_path(bad)


def test_apply_override_sets_creates_and_refuses():
    data = {"objects": [{"shape": {"type": "sphere"}}], "camera": {"width": 4}}
    ex.apply_override(data, "objects[0].shape.subdivisions", 3)
    ex.apply_override(data, "render.spp", 4)  # missing table created
    ex.apply_override(data, "camera.width", 8)
    assert data == {"objects": [{"shape": {"type": "sphere", "subdivisions": 3}}],
                    "camera": {"width": 8}, "render": {"spp": 4}}
    with pytest.raises(ValueError, match="out of range"):
        ex.apply_override(data, "objects[1].shading", "flat")
    with pytest.raises(ValueError, match="not a table"):
        ex.apply_override(data, "camera.width.x", 1)
    value = {"k": [1, 2]}
    ex.apply_override(data, "objects[0].material", value)
    value["k"].append(3)  # the override is a copy
    assert data["objects"][0]["material"] == {"k": [1, 2]}


# ----------------------------------------------------------------------------- loading


def test_load_orders_reference_first_and_builds_grid_names(tmp_path):
    path = _write(tmp_path, VARIANTS + textwrap.dedent("""
        [grid]
        "objects[0].shading" = ["phong", "gouraud"]
        "objects[0].shape.subdivisions" = [0, 2]
    """))
    e = ex.load_experiment(path)
    names = [v.name for v in e.variants]
    assert names == ["exact", "flat", "gouraud", "shading=phong,subdivisions=0", "shading=phong,subdivisions=2",
                     "shading=gouraud,subdivisions=0", "shading=gouraud,subdivisions=2"]
    grid_variant = e.variants[-1]
    assert grid_variant.scene_data["objects"][0]["shading"] == "gouraud"
    assert grid_variant.scene_data["objects"][0]["shape"] == {"type": "sphere", "subdivisions": 2}
    # Overrides do not leak between variants: each starts from the base scene.
    shadings = [v.scene_data["objects"][0]["shading"] for v in e.variants]
    assert shadings == ["exact", "flat", "gouraud", "phong", "phong", "gouraud", "gouraud"]
    assert [v.scene_data["objects"][0]["shape"].get("subdivisions") for v in e.variants] == [1, 1, 1, 0, 2, 0, 2]


def test_full_scales_the_camera(tmp_path):
    path = _write(tmp_path, VARIANTS, extra="full_scale = 3")
    small = ex.load_experiment(path)
    full = ex.load_experiment(path, full=True)
    assert full.variants[0].scene_data["camera"]["width"] == 48
    assert full.variants[0].scene_data["camera"]["height"] == 36
    assert small.variants[0].scene_data["camera"]["width"] == 16
    assert ex.config_hash(full.resolved(1)) != ex.config_hash(small.resolved(1))


def test_hash_is_stable_and_keyed_on_everything(tmp_path):
    path = _write(tmp_path, VARIANTS)
    h = ex.config_hash(ex.load_experiment(path).resolved(2))
    assert h == ex.config_hash(ex.load_experiment(path).resolved(2))
    assert len(h) == 64
    assert h != ex.config_hash(ex.load_experiment(path).resolved(1))  # timing depends on threads
    edited = _write(tmp_path, VARIANTS.replace('"flat"', '"phong"'), name="edited.toml")
    assert h != ex.config_hash(ex.load_experiment(edited).resolved(2))


@pytest.mark.parametrize(
    "extra, body, key_path, value",
    [
        ("repeet = 3", VARIANTS, "experiment.repeet", "3"),
        ("", VARIANTS + '[bogus]\nx = 1\n', "bogus", "{'x': 1}"),
        ("", VARIANTS.replace('[variants.exact]', '[variants.exakt]'), "experiment.reference", "'exact'"),
        ("", VARIANTS + '[variants.far]\n"objects[3].shading" = "flat"\n', "variants.far.objects[3].shading",
         "'flat'"),
        ("", VARIANTS + '[grid]\n"objects[0].shading" = []\n', 'grid.objects[0].shading', "[]"),
    ],
)
def test_config_errors_name_key_path_and_value(tmp_path, extra, body, key_path, value):
    path = _write(tmp_path, body, extra=extra)
    with pytest.raises(ConfigError) as info:
        ex.run_experiment(path, results_root=tmp_path / "results", progress=False)
    message = str(info.value)
    assert "\n" not in message
    assert str(path) in message
    assert f"{key_path} = {value}" in message
    assert not (tmp_path / "results").exists()


def test_bad_experiment_values(tmp_path):
    for extra, key in [("metrics_x = 1", "experiment.metrics_x")]:
        with pytest.raises(ConfigError, match=key):
            ex.load_experiment(_write(tmp_path, VARIANTS, extra=extra))
    text = _write(tmp_path, VARIANTS).read_text()
    for old, new, key in [
        ("min_repeats = 2", "min_repeats = 0", "experiment.min_repeats = 0"),
        ("min_repeats = 2", "min_repeats = true", "experiment.min_repeats = True"),
        ("min_repeats = 2", "repeats = 2", "experiment.repeats = 2: replaced by min_repeats"),
        ("max_repeats = 2", "max_repeats = 1", "experiment.max_repeats = 1"),
        ("warmup = 1", "warmup = 0", "experiment.warmup = 0"),
        ("warmup = 1", "time_budget = nan", "experiment.time_budget = nan"),
        ("warmup = 1", 'answer = "nope"', "experiment.answer = 'nope'"),
        ("warmup = 1", 'figures = ["pareto"]', "experiment.figures[0] = 'pareto'"),
        ("warmup = 1", 'figures = ["analysis:0"]', "experiment.figures[0] = 'analysis:0'"),
        ('metrics = ["rmse", "psnr", "flip"]', 'metrics = ["rmse", "ssim"]', "experiment.metrics[1] = 'ssim'"),
        ('name = "tiny"', 'name = "../up"', "experiment.name = '../up'"),
    ]:
        path = tmp_path / "bad.toml"
        path.write_text(text.replace(old, new))
        with pytest.raises(ConfigError) as info:
            ex.load_experiment(path)
        assert key in str(info.value)


def test_scene_error_from_a_variant_names_the_variant(tmp_path):
    path = _write(tmp_path, VARIANTS + '[variants.wrong]\n"objects[0].shading" = "gouraudd"\n')
    with pytest.raises(ConfigError) as info:
        ex.load_experiment(path)
    message = str(info.value)
    assert "variant 'wrong'" in message
    assert "objects[0].shading = 'gouraudd'" in message


def test_scene_path_relative_to_the_experiment(tmp_path):
    (tmp_path / "scenes").mkdir()
    scene = SCENE.replace("[scene]", "").replace("[scene.", "[").replace("[[scene.", "[[")
    (tmp_path / "scenes" / "ball.toml").write_text(scene)
    (tmp_path / "exps").mkdir()
    path = tmp_path / "exps" / "e.toml"
    path.write_text(textwrap.dedent("""
        [experiment]
        name = "rel"
        question = "q"
        scene = "../scenes/ball.toml"
        reference = "exact"
    """) + VARIANTS)
    e = ex.load_experiment(path)
    assert e.variants[0].scene_data["camera"]["width"] == 16
    # Both a path and an inline scene: an error.
    path.write_text(path.read_text() + SCENE)
    with pytest.raises(ConfigError, match="experiment.scene"):
        ex.load_experiment(path)


# ----------------------------------------------------------------------------- running


def test_runner_on_tiny_experiment(tmp_path):
    path = _write(tmp_path, VARIANTS, repeats=2)
    counter = CountingRender()
    run_dir = ex.run_experiment(path, results_root=tmp_path / "results", progress=False, threads=1,
                                render_fn=counter)
    assert counter.calls == 3 * (1 + 2)  # three variants, one warm-up and two timed renders each
    assert run_dir.parent == tmp_path / "results" / "tiny"
    sha = (run_dir / "config.sha256").read_text().strip()
    assert run_dir.name == sha[:12]
    resolved = json.loads((run_dir / "config.resolved.json").read_text())
    assert ex.config_hash(resolved) == sha
    prov = json.loads((run_dir / "provenance.json").read_text())
    assert prov["machine"]["cpu_count"] >= 1 and prov["packages"]["numpy"] == np.__version__

    rows = _table(run_dir)["rows"]
    assert [r["variant"] for r in rows] == ["exact", "flat", "gouraud"]
    for row in rows:
        stats = json.loads((run_dir / f"{row['stem']}.stats.json").read_text())
        walls = stats["timing"]["wall_seconds"]
        assert len(walls) == 2 and all(w > 0 for w in walls)
        assert row["seconds_median"] == pytest.approx(float(np.median(walls)))
        assert row["seconds_median"] > 0 and row["seconds_repeats"] == 2
        # two samples: the interval is their range (coverage 1 - 2 / 2^2 = 0.5, not converged)
        assert (row["seconds_ci_low"], row["seconds_ci_high"]) == (min(walls), max(walls))
        assert not row["seconds_converged"] and row["first_call_seconds"] > 0
        assert row["group"] == "exact"
        stages = {k: v for k, v in row.items() if k.startswith("seconds.")}
        assert "seconds.other" in stages and "seconds.total" not in stages
        assert sum(stages.values()) == pytest.approx(row["seconds_median"], rel=1e-9)
        assert stats["render"]["rays"]["primary"] == 16 * 12  # one ray per pixel, spp = 1
        image = np.load(run_dir / f"{row['stem']}.npy")
        assert image.shape == (12, 16, 3) and image.dtype == np.float32
        for suffix in (".png", ".error.png", ".error.npy", ".done.json"):
            assert (run_dir / f"{row['stem']}{suffix}").is_file()
    ref, flat = rows[0], rows[1]
    assert ref["rmse"] == 0.0 and ref["psnr"] == "inf" and ref["flip"] == 0.0
    # The table's metric equals the metric recomputed from the stored linear images.
    expected = float(np.sqrt(np.mean((np.load(run_dir / "flat.npy").astype(np.float64)
                                      - np.load(run_dir / "exact.npy")) ** 2)))
    assert flat["rmse"] == pytest.approx(expected, rel=1e-6)
    assert flat["rmse"] > 0  # a faceted sphere differs from the exact one
    csv_lines = (run_dir / "table.csv").read_text().splitlines()
    assert len(csv_lines) == 1 + 3 and csv_lines[0].startswith("variant,")

    assert (run_dir / "report.html").is_file()


def test_interrupt_inside_the_first_group_leaves_no_folder(tmp_path):
    """A reference group is written only once all of it is rendered and timed."""
    path = _write(tmp_path, VARIANTS, repeats=2)
    results = tmp_path / "results"
    with pytest.raises(KeyboardInterrupt):
        ex.run_experiment(path, results_root=results, progress=False, threads=1,
                          render_fn=CountingRender(interrupt_at=3))
    assert not results.exists()


def test_resume_after_interrupt_does_not_rerender(tmp_path):
    path = _grouped(tmp_path, 'reference_per = ["backdrop"]')
    results = tmp_path / "results"
    per_variant = 1 + 2  # one warm-up, two timed renders
    # Interrupted at the first render of the second group (backdrop=light).
    with pytest.raises(KeyboardInterrupt):
        ex.run_experiment(path, results_root=results, progress=False, threads=1,
                          render_fn=CountingRender(interrupt_at=2 * per_variant + 1))
    (run_dir,) = list((results / "tiny").iterdir())
    dark = ["backdrop=dark,shading=exact", "backdrop=dark,shading=flat"]
    light = ["backdrop=light,shading=exact", "backdrop=light,shading=flat"]
    assert all((run_dir / f"{n}.done.json").is_file() for n in dark)
    assert not any((run_dir / f"{n}.done.json").exists() for n in light)
    assert not (run_dir / "table.json").exists()
    marker_before = (run_dir / f"{dark[0]}.done.json").read_text()
    npy_mtime = (run_dir / f"{dark[1]}.npy").stat().st_mtime_ns

    counter = CountingRender()
    again = ex.run_experiment(path, results_root=results, progress=False, threads=1, render_fn=counter)
    assert again == run_dir
    assert counter.calls == 2 * per_variant  # only the light group was rendered
    assert (run_dir / f"{dark[0]}.done.json").read_text() == marker_before
    assert (run_dir / f"{dark[1]}.npy").stat().st_mtime_ns == npy_mtime
    rows = {r["variant"]: r for r in _table(run_dir)["rows"]}
    assert rows[light[1]]["rmse"] > 0

    # A third run renders nothing.
    counter = CountingRender()
    ex.run_experiment(path, results_root=results, progress=False, threads=1, render_fn=counter, report=False)
    assert counter.calls == 0


def test_marker_of_another_config_is_not_trusted(tmp_path):
    path = _write(tmp_path, VARIANTS, repeats=1)
    results = tmp_path / "results"
    run_dir = ex.run_experiment(path, results_root=results, progress=False, threads=1, report=False)
    marker = json.loads((run_dir / "flat.done.json").read_text())
    marker["config_hash"] = "0" * 64
    (run_dir / "flat.done.json").write_text(json.dumps(marker))
    (run_dir / "gouraud.npy").unlink()  # a listed file missing: the marker is invalid too
    counter = CountingRender()
    ex.run_experiment(path, results_root=results, progress=False, threads=1, render_fn=counter, report=False)
    assert counter.calls == 2 * (1 + 1)


def test_edited_config_gets_a_new_folder(tmp_path):
    path = _write(tmp_path, VARIANTS, repeats=1)
    results = tmp_path / "results"
    first = ex.run_experiment(path, results_root=results, progress=False, threads=1, report=False)
    first_files = sorted(p.name for p in first.iterdir())
    first_table = (first / "table.json").read_text()
    path.write_text(path.read_text().replace('[variants.gouraud]\n"objects[0].shading" = "gouraud"',
                                             '[variants.phong]\n"objects[0].shading" = "phong"'))
    counter = CountingRender()
    second = ex.run_experiment(path, results_root=results, progress=False, threads=1, render_fn=counter,
                               report=False)
    assert second != first and second.parent == first.parent
    assert counter.calls == 3 * 2  # everything rendered again in the new folder
    assert [r["variant"] for r in _table(second)["rows"]] == ["exact", "flat", "phong"]
    assert not (second / "gouraud.png").exists()
    assert sorted(p.name for p in first.iterdir()) == first_files  # old run untouched
    assert (first / "table.json").read_text() == first_table


def test_cli_glue_runs_and_reports(tmp_path, capsys, monkeypatch):
    exps = tmp_path / "configs" / "experiments"
    exps.mkdir(parents=True)
    _write(exps, VARIANTS, name="a.toml", repeats=1)
    (exps / "b.toml").write_text((exps / "a.toml").read_text().replace('name = "tiny"', 'name = "tiny2"'))
    monkeypatch.chdir(tmp_path)
    from raylab.cli import main

    assert main(["run", "--no-progress", "--threads", "1"]) == 0
    out = capsys.readouterr().out
    assert "tiny:" in out and "tiny2:" in out and "report.html" in out
    assert (tmp_path / "results" / "index.html").is_file()
    assert main(["report", str(tmp_path / "results")]) == 0
    assert main(["report", str(tmp_path / "nothing")]) == 2


def test_suite_validates_every_config_before_rendering(tmp_path):
    good = _write(tmp_path, VARIANTS, name="good.toml")
    bad = _write(tmp_path, VARIANTS, name="bad.toml", extra="typo = 1")
    counter = CountingRender()
    with pytest.raises(ConfigError, match="experiment.typo"):
        ex.run_suite([good, bad], results_root=tmp_path / "results", progress=False, render_fn=counter)
    assert counter.calls == 0


def test_analysis_entries_are_validated(tmp_path):
    e = ex.load_experiment(_write(tmp_path, VARIANTS, extra='analysis = ["scanline_profile"]'))
    assert e.analysis == ({"type": "scanline_profile", "row_fraction": 0.5, "variants": ["flat", "exact", "gouraud"],
                           "channel": "luminance", "log_y": False},)
    e = ex.load_experiment(_write(tmp_path, VARIANTS, extra=(
        'analysis = [{ type = "scanline_profile", row_fraction = 0.25, variants = ["flat"], channel = "g" }]')))
    assert e.analysis[0]["row_fraction"] == 0.25 and e.analysis[0]["variants"] == ["flat"]
    for extra, key in [
        ('analysis = ["histogram"]', "experiment.analysis[0] = 'histogram'"),
        ('analysis = [{ type = "scanline_profile", row = 3 }]', "experiment.analysis[0].row = 3"),
        ('analysis = [{ type = "scanline_profile", row_fraction = 1.5 }]', "experiment.analysis[0].row_fraction"),
        ('analysis = [{ type = "scanline_profile", variants = ["nope"] }]',
         "experiment.analysis[0].variants[0] = 'nope'"),
    ]:
        with pytest.raises(ConfigError) as info:
            ex.load_experiment(_write(tmp_path, VARIANTS, extra=extra))
        assert key in str(info.value)


# ----------------------------------------------------------------------------- named axes, groups, computed

GROUPED = """
[grid.backdrop]
dark = { "background" = [0.0, 0.0, 0.0] }
light = { "background" = [0.8, 0.8, 0.8] }

[grid]
"objects[0].shading" = ["exact", "flat"]
"""


def test_named_axes_reference_per_and_order(tmp_path):
    path = _write(tmp_path, GROUPED, extra='reference_per = ["backdrop"]').read_text()
    path = path.replace('reference = "exact"', 'reference = "backdrop=dark,shading=exact"')
    (tmp_path / "g.toml").write_text(path)
    e = ex.load_experiment(tmp_path / "g.toml")
    assert e.axes == ("backdrop", "shading") and e.reference_per == ("backdrop",)
    by_name = {v.name: v for v in e.variants}
    # References first: the reference, then the other group's reference.
    assert [v.name for v in e.variants][:2] == ["backdrop=dark,shading=exact", "backdrop=light,shading=exact"]
    assert by_name["backdrop=light,shading=flat"].reference == "backdrop=light,shading=exact"
    assert by_name["backdrop=dark,shading=flat"].reference == "backdrop=dark,shading=exact"
    assert by_name["backdrop=light,shading=flat"].levels == {"backdrop": "light", "shading": "flat"}
    assert by_name["backdrop=light,shading=flat"].scene_data["background"] == [0.8, 0.8, 0.8]

    counter = CountingRender()
    run_dir = ex.run_experiment(tmp_path / "g.toml", results_root=tmp_path / "results", progress=False,
                                threads=1, render_fn=counter, report=False)
    rows = {r["variant"]: r for r in _table(run_dir)["rows"]}
    assert rows["backdrop=light,shading=exact"]["rmse"] == 0.0 and rows["backdrop=light,shading=exact"]["is_reference"]
    # Each variant is measured against its own group's reference (recomputed from the stored images).
    flat = np.load(run_dir / "backdrop=light,shading=flat.npy").astype(np.float64)
    for ref_name, should_match in (("backdrop=light,shading=exact", True), ("backdrop=dark,shading=exact", False)):
        ref = np.load(run_dir / f"{ref_name}.npy").astype(np.float64)
        match = rows["backdrop=light,shading=flat"]["rmse"] == pytest.approx(float(np.sqrt(np.mean((flat - ref) ** 2))))
        assert match == should_match
    csv_head = (run_dir / "table.csv").read_text().splitlines()[0]
    assert "level:backdrop" in csv_head and "reference" in csv_head.split(",")
    # Rerun: the group references are reloaded, nothing rendered again.
    counter2 = CountingRender()
    ex.run_experiment(tmp_path / "g.toml", results_root=tmp_path / "results", progress=False, threads=1,
                      render_fn=counter2, report=False)
    assert counter2.calls == 0


def test_reference_per_errors(tmp_path):
    for extra, key in [('reference_per = ["nope"]', "experiment.reference_per[0] = 'nope'"),
                       ('reference_per = "backdrop"', "experiment.reference_per")]:
        path = _write(tmp_path, GROUPED, extra=extra)
        path.write_text(path.read_text().replace('reference = "exact"', 'reference = "backdrop=dark,shading=exact"'))
        with pytest.raises(ConfigError) as info:
            ex.load_experiment(path)
        assert key in str(info.value)
    with pytest.raises(ConfigError, match="must be a grid variant"):  # "exact" is not a grid variant here
        ex.load_experiment(_write(tmp_path, VARIANTS + GROUPED.replace('"exact", ', ""),
                                  extra='reference_per = ["backdrop"]'))


COMPUTED = """
[grid]
"objects[0].material.shininess" = [20.0, 100.0]
[grid.model]
phong = {}
blinn = { "objects[0].material.shininess" = { computed = "blinn_equivalent", view_angle_deg = 0, domain = "plane" } }
"""


def test_computed_blinn_equivalent(tmp_path):
    path = _write(tmp_path, COMPUTED)
    text = path.read_text().replace('reference = "exact"', 'reference = "shininess=20.0,model=phong"')
    text = text.replace('shape = { type = "sphere", subdivisions = 1 }',
                        'shape = { type = "sphere", subdivisions = 1 }\nmaterial = { shininess = 1.0 }')
    path.write_text(text)
    e = ex.load_experiment(path)
    v = {x.name: x for x in e.variants}
    for n in (20.0, 100.0):
        got = v[f"shininess={n!r},model=blinn"].scene_data["objects"][0]["material"]["shininess"]
        # Narrow lobes in the plane of incidence: cos^n(d) ~ cos^n'(d/2) gives n' ~ 4n (first order).
        assert 3.85 * n < got < 4.15 * n
        assert v[f"shininess={n!r},model=blinn"].computed["objects[0].material.shininess"]["from"] == n
        assert v[f"shininess={n!r},model=phong"].scene_data["objects"][0]["material"]["shininess"] == n
    bad = text.replace("view_angle_deg = 0", "view_angle_deg = 95")
    path.write_text(bad)
    with pytest.raises(ConfigError, match="view_angle_deg = 95"):
        ex.load_experiment(path)
    path.write_text(text.replace('computed = "blinn_equivalent"', 'computed = "magic"'))
    with pytest.raises(ConfigError, match="unknown computed value"):
        ex.load_experiment(path)
    path.write_text(text.replace('"objects[0].material.shininess" = { computed', '"objects[0].material.ior" = { computed'))
    with pytest.raises(ConfigError, match="needs an input"):  # nothing at that key path to transform
        ex.load_experiment(path)


def _grouped(tmp_path, extra):
    path = _write(tmp_path, GROUPED, extra=extra)
    path.write_text(path.read_text().replace('reference = "exact"', 'reference = "backdrop=dark,shading=exact"'))
    return path


def test_new_analyses_are_validated(tmp_path):
    e = ex.load_experiment(_grouped(tmp_path, (
        'analysis = [{ type = "sweep", x = "backdrop" }, "blinn_fit", { type = "spot_polar", exponents = [2] }]')))
    assert e.analysis[0]["x"] == "backdrop" and e.analysis[0]["time"] == "ratio"
    assert e.analysis[1]["phong_exponents"] == [1.0, 8.0, 32.0, 128.0] and e.analysis[2]["exponents"] == [2.0]
    for extra, key in [
        ('analysis = ["sweep"]', "experiment.analysis[0].x"),
        ('analysis = [{ type = "sweep", x = "nope" }]', "experiment.analysis[0].x = 'nope'"),
        ('analysis = [{ type = "sweep", x = "shading", metric = "ssim" }]', "experiment.analysis[0].metric"),
        ('analysis = [{ type = "blinn_fit", view_angles_deg = [90] }]', "experiment.analysis[0].view_angles_deg[0]"),
        ('analysis = [{ type = "blinn_fit", phong_exponents = [0] }]', "experiment.analysis[0].phong_exponents[0]"),
        ('analysis = [{ type = "spot_polar", cutoff_deg = 200 }]', "experiment.analysis[0].cutoff_deg"),
    ]:
        with pytest.raises(ConfigError) as info:
            ex.load_experiment(_grouped(tmp_path, extra))
        assert key in str(info.value)


def test_default_suite_configs_are_valid():
    paths = ex.default_experiment_paths()
    names = {p.stem for p in paths}
    assert {"shading", "specular", "spot", "attenuation", "viewer", "sampling", "precision"} <= names
    assert "example_tiny" not in names
    for path in paths:
        e = ex.load_experiment(path)
        assert e.question.endswith("?") and e.timing.min_repeats >= 5 and e.answer is not None


def test_example_tiny_still_loads():
    from pathlib import Path

    e = ex.load_experiment(Path(__file__).parent / "data" / "example_tiny.toml")
    assert e.reference == "exact" and len(e.variants) == 7


def test_written_files_get_the_umask_mode(tmp_path):
    import os
    import stat

    from raylab import output

    old = os.umask(0)
    os.umask(old)
    target = output.write_text(tmp_path / "a.txt", "x")
    assert stat.S_IMODE(target.stat().st_mode) == 0o666 & ~old


# ----------------------------------------------------------------------------- masked metrics


@pytest.mark.parametrize(
    "mask, key_path, value",
    [
        ('mask = "ball"', "experiment.mask", "'ball'"),
        ('mask = { objekt = "ball" }', "experiment.mask.objekt", "'ball'"),
        ('mask = { object = "ball", objects = ["ball"] }', "experiment.mask", "{'object': 'ball'"),
        ('mask = { object = 3 }', "experiment.mask.object", "3"),
        ('mask = { objects = [] }', "experiment.mask.objects", "[]"),
        ('mask = { objects = ["ball", "ball"] }', "experiment.mask.objects", "['ball', 'ball']"),
        ('mask = { object = "cube" }', "experiment.mask.object", "'cube'"),
        ('mask = { objects = ["ball", "cube"] }', "experiment.mask.objects[1]", "'cube'"),
    ],
)
def test_mask_config_errors_name_key_path_and_value(tmp_path, mask, key_path, value):
    path = _write(tmp_path, VARIANTS, extra=mask)
    with pytest.raises(ConfigError) as info:
        ex.load_experiment(path)
    assert f"{key_path} = {value}" in str(info.value)
    assert str(path) in str(info.value)


def test_mask_changes_the_run_id_only_when_set(tmp_path):
    plain = ex.load_experiment(_write(tmp_path, VARIANTS))
    masked = ex.load_experiment(_write(tmp_path, VARIANTS, name="m.toml", extra='mask = { object = "ball" }'))
    assert "mask" not in plain.resolved(1)["experiment"]
    assert masked.resolved(1)["experiment"]["mask"] == {"objects": ["ball"]}
    assert masked.masked_metrics == ("rmse_masked", "psnr_masked", "flip_masked")
    assert masked.mask_indices == {"exact": (0,), "flat": (0,), "gouraud": (0,)}


def test_masked_metrics_recomputed_from_the_run_files(tmp_path):
    path = _write(tmp_path, VARIANTS, repeats=1, extra='mask = { object = "ball" }')
    run_dir = ex.run_experiment(path, results_root=tmp_path / "results", progress=False, threads=1,
                                report=False)
    table = _table(run_dir)
    assert table["masked_metrics"] == ["rmse_masked", "psnr_masked", "flip_masked"]
    assert table["mask"]["objects"] == ["ball"]
    assert table["lower_is_better"]["rmse_masked"] and not table["lower_is_better"]["psnr_masked"]
    rows = {r["variant"]: r for r in table["rows"]}
    ref = np.load(run_dir / "exact.npy")
    ref_ids = np.load(run_dir / "exact.object_id.npy")
    assert ref_ids.dtype == np.int32 and ref_ids.shape == (12, 16)
    assert set(np.unique(ref_ids)) == {-1, 0} and 0 < (ref_ids == 0).sum() < ref_ids.size
    for name in ("flat", "gouraud"):
        img = np.load(run_dir / f"{name}.npy")
        ids = np.load(run_dir / f"{name}.object_id.npy")
        mask = (ids == 0) | (ref_ids == 0)
        assert rows[name]["mask_pixels"] == int(mask.sum())
        diff = (img.astype(np.float64) - ref) ** 2
        assert rows[name]["rmse_masked"] == pytest.approx(np.sqrt(diff[mask].mean()), rel=1e-9)
        # the pixels that see no ball are background in both images: the whole-frame squared
        # error is the masked one diluted by the pixel count
        np.testing.assert_array_equal(diff[~mask], 0.0)
        assert rows[name]["rmse"] ** 2 * mask.size == pytest.approx(rows[name]["rmse_masked"] ** 2 * mask.sum(),
                                                                     rel=1e-9)
        assert rows[name]["psnr_masked"] == pytest.approx(-20 * np.log10(rows[name]["rmse_masked"]), rel=1e-9)
        flip_map = np.load(run_dir / f"{name}.error.npy")
        assert rows[name]["flip_masked"] == pytest.approx(float(flip_map[mask].mean(dtype=np.float64)), rel=1e-6)
    assert rows["exact"]["rmse_masked"] == 0.0
    # the CSV carries both columns
    header = (run_dir / "table.csv").read_text().splitlines()[0].split(",")
    assert {"rmse", "rmse_masked", "mask_pixels"} <= set(header)


def test_mask_needs_the_object_in_view(tmp_path):
    away = '\n"objects[0].translate" = [40.0, 0.0, 0.0]'  # the ball out of view
    body = VARIANTS.replace("[variants.exact]", "[variants.exact]" + away)
    path = _write(tmp_path, body, repeats=1, extra='mask = { object = "ball" }')
    with pytest.raises(ConfigError, match="no pixel"):
        ex.run_experiment(path, results_root=tmp_path / "results", progress=False, threads=1, report=False)


def test_results_folder_that_cannot_be_created_is_one_line_exit_2(tmp_path, capsys):
    """A file where the results folder should be: one line on stderr, exit 2, no traceback."""
    from raylab.cli import main

    blocker = tmp_path / "results"
    blocker.write_text("not a folder")
    exp = Path(__file__).resolve().parent / "data" / "example_tiny.toml"
    code = main(["run", str(exp), "--results", str(blocker / "sub"), "--no-progress", "--no-report"])
    err = capsys.readouterr().err
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and "--results" in err and "Traceback" not in err
    assert blocker.read_text() == "not a folder"
