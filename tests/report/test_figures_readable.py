"""Readability of every report figure, checked on the matplotlib figures themselves.

Rules (conftest.assert_readable): the figure is at most 1328 px wide (the page's content width,
so the PNG is shown at 1x in a 1400 px window); every drawn text is at least 11 px tall at the
figure's dpi (font size in points x dpi / 72); no two drawn texts' boxes overlap (tick labels,
point labels, titles, axis labels, legends); every visible axis has at least 3 major ticks
inside its view limits.
"""

import io

import numpy as np
import pytest
from PIL import Image

from raylab.report import analyses as A
from raylab.report import figures as F
from raylab.report.page import build_figures
from raylab.report.run import Run

from report_helpers import assert_readable, drawn_texts, overlapping_texts


def test_every_figure_of_a_run_is_readable(synthetic):
    built = build_figures(Run.load(synthetic))
    assert set(built) == {"front", "stages", "analysis:0", "analysis:1", "analysis:2", "analysis:3"}
    for key, b in built.items():
        assert_readable(b.fig, key)


def test_saved_png_is_the_figure_at_its_dpi(synthetic, tmp_path):
    fig = build_figures(Run.load(synthetic))["front"].fig
    png, svg = F.save(fig, tmp_path, "front")
    with Image.open(tmp_path / png) as image:
        assert image.size == (round(fig.get_figwidth() * fig.dpi), round(fig.get_figheight() * fig.dpi))
    assert (tmp_path / svg).read_text().lstrip().startswith("<?xml")


def _points(n, *, seed=3, label="shading=gouraud, subdivisions={i}"):
    rng = np.random.default_rng(seed)
    pts = []
    for i in range(n):
        t = float(rng.uniform(1e-3, 3e-2))
        err = 0.0 if i == 0 else float(10 ** rng.uniform(-4, -0.5))
        pts.append(F.FrontPoint(f"v{i}", label.format(i=i), t, 0.9 * t, 1.1 * t, err, i == 0, i % 3 == 0))
    return pts


@pytest.mark.parametrize("groups", [
    [("one crowded group", _points(28))],
    [(f"specimen=slab-h0.{i}-ior1.33", _points(2, seed=i, label="blend")) for i in range(20)],
    [("a", _points(3)), ("b", _points(1))],
    [("all zero", [F.FrontPoint("r", "reference", 0.01, 0.009, 0.011, 0.0, True, True),
                   F.FrontPoint("x", "same", 0.008, 0.007, 0.009, 0.0, False, True)])],
])
def test_front_figure_is_readable_however_crowded(groups):
    fig, notes = F.front_figure(groups, error_label="flip_masked (pixels that see slab or ball)")
    assert_readable(fig, "front")
    # a label that did not fit is numbered and listed: every point is named on the plot or in the notes
    texts = {t.get_text() for t in drawn_texts(fig)}
    for _, points in groups:
        for p in points:
            listed = any(n.endswith(": " + p.name) or n.endswith(p.name + ")") for n in notes)
            assert p.label in texts or listed or p.is_reference and "reference" in texts


def test_stages_of_many_long_names_are_readable():
    names = [f"specimen=slab-h0.5-ior1.33-t0.{i},mode=snell,with=a-much-longer-tail" for i in range(42)]
    seconds = np.abs(np.random.default_rng(1).normal(0.01, 0.003, (42, 4)))
    total = seconds.sum(axis=1)
    fig = F.stages_figure(names, ["camera", "intersect", "shading", "other"], seconds, total, total * 0.9,
                          total * 1.1)
    assert_readable(fig, "stages")


def test_sweep_with_categorical_and_close_levels_is_readable():
    series = {f"mode={m}": {"x": [0.0, 1.0, 2.0, 3.0], "metric": [0.1, 0.12, 0.2 * (k + 1), 0.3],
                            "seconds": [0.01] * 4, "low": [0.009] * 4, "high": [0.011] * 4,
                            "ratio": [1.0, 0.9, 0.8, 1.1], "ratio_low": [0.9] * 4, "ratio_high": [1.2] * 4}
              for k, m in enumerate(["blend", "snell-with-a-long-name", "fresnel"])}
    fig, _ = A.sweep_figure(series, x_label="specimen", metric_label="rmse_masked (pixels that see slab or ball)",
                            tick_labels=["slab-h0.05-ior1.33", "slab-h0.2-ior1.33", "slab-h0.5-ior1.33",
                                         "slab-h1.0-ior1.33"], log_y=True)
    assert_readable(fig, "sweep")


def test_sweep_log_axes_over_close_values_have_three_ticks():
    series = {"a": {"x": [1.0, 1.33, 1.5, 2.42], "metric": [1.2e-3, 1.5e-3, 1.9e-3, 2.1e-3],
                    "seconds": [0.010, 0.011, 0.012, 0.0125], "low": [0.009] * 4, "high": [0.013] * 4,
                    "ratio": [1.0] * 4, "ratio_low": [1.0] * 4, "ratio_high": [1.0] * 4}}
    fig, _ = A.sweep_figure(series, x_label="ior", metric_label="rmse", log_x=True, log_y=True, time_mode="seconds")
    assert_readable(fig, "sweep")
    ticks = {t.get_text() for t in fig.axes[1].get_xticklabels()}
    assert {"1", "1.33", "1.5", "2.42"} <= ticks  # tick labels say the levels exactly


def test_blinn_fit_and_spot_polar_are_readable():
    views = [0, 15, 30, 45, 60, 75]
    exps = [1, 8, 32, 128]
    blinn = np.array([[4.0 * n * (1 - v / 200) for v in views] for n in exps])
    res = np.full((4, 6), 1e-3)
    assert_readable(A.blinn_fit_figure(exps, views, blinn, res, res * 10, domain="hemisphere"), "blinn_fit")
    gamma = np.linspace(-np.pi, np.pi, 721)
    values = np.array([np.where(np.abs(gamma) < np.pi / 2, np.cos(gamma).clip(0) ** c, 0) for c in (1, 4, 32)])
    fig = A.spot_polar_figure([1, 4, 32], gamma, values, half_angles_deg=[60, 32.8, 11.7], cutoff_deg=90)
    assert_readable(fig, "spot_polar")


def test_the_checker_sees_an_overlap():
    """The overlap check itself: two texts at one spot are reported."""
    with F.style():
        fig = F.new_figure(4, 3)
        ax = fig.subplots()
        ax.text(0.5, 0.5, "one label")
        ax.text(0.5, 0.5, "another")
        fig.canvas.draw()
    assert ("one label", "another") in overlapping_texts(fig)
