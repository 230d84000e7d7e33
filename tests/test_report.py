"""Tests of raylab.report: Pareto front, escaping, self-contained HTML built from run files only."""

import base64
import io
import json
import re
import shutil
import textwrap
from types import SimpleNamespace

import matplotlib
import numpy as np
import pytest
from PIL import Image

from raylab import experiment as ex
from raylab import report
from raylab.report import figures

SCRIPT_NAME = "<script>alert(1)</script>"


def _stub_render(scene, *, threads=None):
    """A deterministic stand-in for the renderer: brightness set by the first object's shading."""
    level = {"exact": 0.5, "flat": 0.3, "gouraud": 0.45, "phong": 0.48}[scene.objects[0].shading]
    h, w = scene.camera.height, scene.camera.width
    ramp = np.linspace(0.0, 1.0, w, dtype=np.float32)[None, :, None]
    image = np.broadcast_to(level * ramp, (h, w, 3)).astype(np.float32)
    stats = {"rays": {"primary": h * w, "shadow": 0}, "seconds": {"primary": 1e-4, "shading": 2e-4, "total": 3e-4}}
    return SimpleNamespace(image=image, stats=stats)


def _experiment(tmp_path, *, name="tiny", question="Is 3 < 4 & 5 > 2?", metrics='["rmse", "flip"]'):
    path = tmp_path / f"{name}.toml"
    path.write_text(textwrap.dedent(f"""
        [experiment]
        name = "{name}"
        question = "{question}"
        reference = "exact"
        repeats = 1
        warmup = 0
        metrics = {metrics}
        [scene.camera]
        width = 8
        height = 6
        [[scene.lights]]
        position = [2, 2, 4]
        [[scene.objects]]
        shape = {{ type = "sphere", subdivisions = 0 }}
        [variants.exact]
        "objects[0].shading" = "exact"
        [variants."{SCRIPT_NAME}"]
        "objects[0].shading" = "flat"
        [variants.gouraud]
        "objects[0].shading" = "gouraud"
    """))
    return path


def _run(tmp_path, **kw):
    return ex.run_experiment(_experiment(tmp_path, **kw), results_root=tmp_path / "results", progress=False,
                             threads=1, render_fn=_stub_render, report=False)


def test_pareto_front_by_hand():
    times = [1.0, 2.0, 3.0, 4.0, 2.0, 5.0, np.nan]
    errors = [5.0, 3.0, 4.0, 1.0, 3.0, 1.0, 0.0]
    # (3, 4) is beaten by (2, 3); (5, 1) by (4, 1); duplicates (2, 3) are both kept; NaN never on it.
    expected = [True, True, False, True, True, False, False]
    assert figures.pareto_front(times, errors).tolist() == expected
    assert figures.pareto_front([1.0], [0.0]).tolist() == [True]


def test_error_metric_preference():
    assert report.error_metric({"metrics": ["rmse", "flip"]}) == "flip"
    assert report.error_metric({"metrics": ["psnr", "rmse"]}) == "rmse"
    assert report.error_metric({"metrics": ["psnr", "max_abs"], "lower_is_better": {"psnr": False}}) == "max_abs"
    assert report.error_metric({"metrics": ["psnr"], "lower_is_better": {"psnr": False}}) is None


def test_error_map_png_uses_the_colour_map_pixel_for_pixel():
    emap = np.array([[0.0, 0.5], [1.0, 2.0]])
    decoded = np.asarray(Image.open(io.BytesIO(figures.error_map_png(emap, vmax=1.0))).convert("RGB"))
    magma = matplotlib.colormaps["magma"]
    assert decoded.shape == (2, 2, 3)
    np.testing.assert_array_equal(decoded[0, 0], magma(0.0, bytes=True)[:3])
    np.testing.assert_array_equal(decoded[1, 0], magma(1.0, bytes=True)[:3])
    np.testing.assert_array_equal(decoded[1, 1], decoded[1, 0])  # clipped above vmax


def test_report_is_self_contained_and_references_every_image(tmp_path):
    run_dir = _run(tmp_path)
    page_path = report.write_report(run_dir)
    assert page_path == run_dir / "report.html"
    page = page_path.read_text(encoding="utf-8")
    rows = json.loads((run_dir / "table.json").read_text())["rows"]
    assert len(rows) == 3
    for row in rows:
        for suffix in (".png", ".error.png"):
            encoded = base64.b64encode((run_dir / f"{row['stem']}{suffix}").read_bytes()).decode()
            assert encoded in page
    # Offline: no external resource is loaded.
    assert not re.search(r'(src|href)="(?!data:)', page)
    for fig in ("pareto", "grid", "table", "stages"):
        data = (run_dir / "figures" / f"{fig}.png").read_bytes()
        assert data.startswith(b"\x89PNG")
        assert base64.b64encode(data).decode() in page
    # The rows marked as Pareto-optimal are those of pareto_front over (median time, flip).
    front = figures.pareto_front([r["seconds_median"] for r in rows], [r["flip"] for r in rows])
    marked = re.findall(r'<tr class="([^"]*)"><td class="name">([^<]*)</td>', page)
    assert [("pareto" in cls.split()) for cls, _ in marked] == front.tolist()
    assert [("reference" in cls.split()) for cls, _ in marked] == [True, False, False]


def test_report_escapes_user_strings(tmp_path):
    run_dir = _run(tmp_path)
    page = report.write_report(run_dir).read_text(encoding="utf-8")
    assert "<script" not in page.lower()
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in page
    assert "Is 3 &lt; 4 &amp; 5 &gt; 2?" in page
    assert "3 < 4" not in page


def test_report_reads_only_the_run_folder(tmp_path):
    run_dir = _run(tmp_path)
    moved = tmp_path / "elsewhere" / "copy"
    shutil.copytree(run_dir, moved)
    shutil.rmtree(tmp_path / "results")
    (tmp_path / "tiny.toml").unlink()  # the config is gone too
    page = report.write_report(moved).read_text()
    assert "gouraud" in page


def test_report_without_flip_uses_rmse(tmp_path):
    run_dir = _run(tmp_path, metrics='["psnr", "rmse"]')
    page = report.write_report(run_dir).read_text()
    assert "rmse against median render time" in page


def test_index_over_several_runs(tmp_path):
    a = _run(tmp_path, name="alpha")
    b = _run(tmp_path, name="beta", question="<b>bold</b>?")
    runs = report.find_runs(tmp_path / "results")
    assert runs == sorted([a, b])
    assert report.find_runs(a) == [a]
    for run in runs:
        report.write_report(run)
    index = report.write_index(tmp_path / "results", runs).read_text()
    assert 'href="alpha/' in index and 'href="beta/' in index
    assert "&lt;b&gt;bold&lt;/b&gt;?" in index and "<b>" not in index


@pytest.mark.parametrize("name", ["with $math$ and \\frac", "x" * 120])
def test_figures_accept_awkward_names(name):
    png = figures.pareto_png([name, "b"], [1.0, 2.0], [0.1, 0.0], error_label="flip", reference="b")
    assert png.startswith(b"\x89PNG")
    tile = np.zeros((4, 4, 3), np.uint8)
    assert figures.image_grid_png([name], [tile], [tile], captions=[name]).startswith(b"\x89PNG")
    assert figures.table_png(["variant"], [[name]]).startswith(b"\x89PNG")
    assert figures.stage_times_png([name], ["a", "b"], [[1.0, 2.0]]).startswith(b"\x89PNG")


def test_scanline_profile_analysis_figure(tmp_path):
    path = _experiment(tmp_path)
    path.write_text(path.read_text().replace(
        "metrics = ", 'analysis = [{ type = "scanline_profile", variants = ["exact", "gouraud"] }]\nmetrics = '))
    run_dir = ex.run_experiment(path, results_root=tmp_path / "results", progress=False, threads=1,
                                render_fn=_stub_render)
    data = (run_dir / "figures" / "scanline_profile_0.png").read_bytes()
    page = (run_dir / "report.html").read_text()
    assert base64.b64encode(data).decode() in page
    assert "scanline profile of row 3" in page  # floor(0.5 * 6): the middle row, H // 2


def _grid_experiment(tmp_path, analysis, *, write_report=True):
    path = tmp_path / "sweep.toml"
    path.write_text(textwrap.dedent(f"""
        [experiment]
        name = "sweep"
        question = "Does the error fall with the level?"
        reference = "level=1,shading=exact"
        reference_per = ["level"]
        repeats = 1
        warmup = 0
        metrics = ["rmse", "flip"]
        analysis = {analysis}
        [scene.camera]
        width = 8
        height = 6
        [[scene.lights]]
        position = [2, 2, 4]
        [[scene.objects]]
        shape = {{ type = "sphere", subdivisions = 0 }}
        [grid.level]
        1 = {{ "camera.fov_deg" = 30 }}
        4 = {{ "camera.fov_deg" = 31 }}
        [grid]
        "objects[0].shading" = ["exact", "flat", "gouraud"]
    """))
    return ex.run_experiment(path, results_root=tmp_path / "results", progress=False, threads=1,
                             render_fn=_stub_render, report=write_report)


def test_sweep_blinn_and_spot_figures(tmp_path):
    run_dir = _grid_experiment(tmp_path, '[{ type = "sweep", x = "level", metric = "rmse", log_x = true, fit_slope = true }, '
                                         '{ type = "blinn_fit", phong_exponents = [100], view_angles_deg = [0, 45], '
                                         'domain = "plane" }, { type = "spot_polar", exponents = [1, 4] }]')
    page = (run_dir / "report.html").read_text()
    for i, kind in enumerate(["sweep", "blinn_fit", "spot_polar"]):
        png = (run_dir / "figures" / f"{kind}_{i}.png").read_bytes()
        assert base64.b64encode(png).decode() in page
    sweep = json.loads((run_dir / "figures" / "sweep_0.json").read_text())["data"]
    # The stub's image does not depend on the level: each level's flat error is the same, slope 0,
    # and rmse = |0.3 - 0.5| * rms(ramp) by hand (ramp = linspace(0, 1, 8)).
    ramp = np.linspace(0, 1, 8)
    flat = sweep["series"]["shading=flat"]
    assert flat["metric"] == pytest.approx([0.2 * np.sqrt(np.mean(ramp ** 2))] * 2, rel=1e-6)
    assert sweep["slopes"]["shading=flat"] == pytest.approx(0.0, abs=1e-9)
    assert "shading=exact" not in sweep["slopes"]  # zero error everywhere: nothing to fit
    blinn = json.loads((run_dir / "figures" / "blinn_fit_1.json").read_text())["data"]
    assert 3.9 < blinn["blinn_exponents"][0][0] / 100 < 4.1  # n' ~ 4n in the plane of incidence
    spot = json.loads((run_dir / "figures" / "spot_polar_2.json").read_text())["data"]
    # Half intensity of cos^c: gamma = arccos(0.5^(1/c)): 60 deg for c = 1, 32.76 deg for c = 4.
    assert spot["half_intensity_deg"] == pytest.approx([60.0, np.degrees(np.arccos(0.5 ** 0.25))], abs=0.2)
    assert "level=4,shading=exact" in page and "against level=4,shading=exact" in page


def test_unknown_or_failing_analysis_is_an_error(tmp_path):
    run_dir = _grid_experiment(tmp_path, "[]", write_report=False)
    resolved_path = run_dir / "config.resolved.json"
    resolved = json.loads(resolved_path.read_text())
    resolved["experiment"]["analysis"] = [{"type": "histogram"}]
    resolved_path.write_text(json.dumps(resolved))
    with pytest.raises(ValueError, match="histogram"):
        report.write_report(run_dir)
    resolved["experiment"]["analysis"] = [{"type": "sweep", "x": "nope", "metric": None}]
    resolved_path.write_text(json.dumps(resolved))
    with pytest.raises(RuntimeError, match="sweep"):
        report.write_report(run_dir)


def _stub_render_with_ids(scene, *, threads=None):
    """The stub, plus an object_id: object 0 covers the left half of the frame."""
    out = _stub_render(scene, threads=threads)
    h, w = out.image.shape[:2]
    ids = np.full((h, w), -1, np.int32)
    ids[:, : w // 2] = 0
    return SimpleNamespace(image=out.image, stats=out.stats, object_id=ids)


def test_masked_metrics_in_the_table_and_the_pareto_label(tmp_path):
    path = _experiment(tmp_path)
    path.write_text(path.read_text().replace("metrics = ", 'mask = { object = "object0" }\nmetrics = '))
    with pytest.raises(RuntimeError, match="object_id"):  # a mask needs the render's object ids
        ex.run_experiment(path, results_root=tmp_path / "results0", progress=False, threads=1,
                          render_fn=_stub_render, report=False)
    run_dir = ex.run_experiment(path, results_root=tmp_path / "results", progress=False, threads=1,
                                render_fn=_stub_render_with_ids)
    table = json.loads((run_dir / "table.json").read_text())
    assert report.error_metric(table) == "flip_masked"
    assert report.metric_label(table, "rmse_masked") == "rmse_masked (pixels that see object0)"
    assert report.metric_label(table, "rmse") == "rmse (whole frame)"
    # by hand: flat is 0.3 * ramp, exact 0.5 * ramp; the mask is the left 4 of 8 columns
    ramp = np.linspace(0, 1, 8)
    flat = next(r for r in table["rows"] if r["variant"] == "gouraud")
    assert flat["rmse_masked"] == pytest.approx(0.05 * np.sqrt(np.mean(ramp[:4] ** 2)), rel=1e-6)
    assert flat["rmse"] == pytest.approx(0.05 * np.sqrt(np.mean(ramp ** 2)), rel=1e-6)
    assert flat["mask_pixels"] == 24
    page = (run_dir / "report.html").read_text()
    assert "<th class=\"\">rmse_masked</th>" in page and "<th class=\"\">rmse</th>" in page
    assert "flip_masked (pixels that see object0) against median render time" in page
    assert "the other metric columns are over the whole frame" in page


def test_image_grid_shows_every_tile_pixel_for_pixel():
    """Each variant's image and error map appear in the grid unresampled: enlarged by one whole
    factor (nearest neighbour), so a tile's pixels are found as flat squares of their own values;
    tiles of different sizes share the grid."""
    import io as _io

    from PIL import Image

    rng = np.random.default_rng(11)
    images = [rng.integers(0, 256, size=(30, 40, 3), dtype=np.uint8), rng.integers(0, 256, size=(20, 25, 3), dtype=np.uint8)]
    errors = [rng.integers(0, 256, size=t.shape, dtype=np.uint8) for t in images]
    png = figures.image_grid_png(["a", "b"], images, errors, captions=["one", "two"])
    grid = np.asarray(Image.open(_io.BytesIO(png)).convert("RGB"))
    scale = -(-figures._GRID_CELL_MIN_WIDTH // 40)  # the widest tile sets the factor
    for tile in (*images, *errors):
        big = np.repeat(np.repeat(tile, scale, axis=0), scale, axis=1)
        h, w = big.shape[:2]
        # find the tile's top-left corner by its first pixel row, then compare the whole tile
        found = False
        for y, x in zip(*np.nonzero(np.all(grid[:-h + 1, :-w + 1] == big[0, 0], axis=-1))):
            if np.array_equal(grid[y:y + h, x:x + w], big):
                found = True
                break
        assert found


def test_grid_titles_break_after_commas_and_fit_their_cell():
    font = figures._font(7)
    name = "spot_exponent=32,spot_cutoff_deg=180,spot=opengl"
    lines = figures._fit(name, font, 256).split("\n")
    assert lines == ["spot_exponent=32,spot_cutoff_deg=180,", "spot=opengl"]
    assert figures._fit("flip = 0.0123, 0.002055 s", font, 256) == "flip = 0.0123, 0.002055 s"
    long = figures._fit("x" * 120, font, 100).split("\n")  # no break point: cut inside the word
    assert "".join(long) == "x" * 120 and all(font.getlength(line) <= 100 for line in long) and len(long) > 3
