"""Small parts of raylab.report: error metric choice, labels, number formats, error maps."""

import io

import matplotlib
import numpy as np
import pytest
from PIL import Image

from raylab import report
from raylab.report import figures as F
from raylab.report.labels import place_labels


def test_pareto_front_by_hand():
    times = [1.0, 2.0, 3.0, 4.0, 2.0, 5.0, np.nan]
    errors = [5.0, 3.0, 4.0, 1.0, 3.0, 1.0, 0.0]
    # (3, 4) is beaten by (2, 3); (5, 1) by (4, 1); duplicates (2, 3) are both kept; NaN never on it.
    assert F.pareto_front(times, errors).tolist() == [True, True, False, True, True, False, False]


def test_error_metric_preference():
    assert report.error_metric({"metrics": ["rmse", "flip"]}) == "flip"
    assert report.error_metric({"metrics": ["psnr", "rmse"]}) == "rmse"
    assert report.error_metric({"metrics": ["psnr", "max_abs"], "lower_is_better": {"psnr": False}}) == "max_abs"
    assert report.error_metric({"metrics": ["psnr"], "lower_is_better": {"psnr": False}}) is None
    masked = {"metrics": ["rmse", "flip"], "masked_metrics": ["rmse_masked", "flip_masked"],
              "mask": {"objects": ["ball"], "suffix": "_masked"}}
    assert report.error_metric(masked) == "flip_masked"
    assert report.metric_label(masked, "rmse_masked") == "rmse_masked (pixels that see ball)"
    assert report.metric_label(masked, "rmse") == "rmse (whole frame)"


def test_error_map_png_uses_the_colour_map_pixel_for_pixel():
    emap = np.array([[0.0, 0.5], [1.0, 2.0]])
    decoded = np.asarray(Image.open(io.BytesIO(F.error_map_png(emap, vmax=1.0))).convert("RGB"))
    magma = matplotlib.colormaps["magma"]
    np.testing.assert_array_equal(decoded[0, 0], magma(0.0, bytes=True)[:3])
    np.testing.assert_array_equal(decoded[1, 0], magma(1.0, bytes=True)[:3])
    np.testing.assert_array_equal(decoded[1, 1], decoded[1, 0])  # clipped above vmax


@pytest.mark.parametrize("value, sig, text", [(0.00123, 3, "0.00123"), (12.34, 3, "12.3"), (1500.0, 2, "1500"),
                                              (2e-7, 3, "2e-7"), (1.33, 3, "1.33"), (0.0, 3, "0")])
def test_plain_numbers(value, sig, text):
    assert F.num(value, sig) == text


def test_wrap_breaks_after_commas():
    assert F.wrap("spot_exponent=32,spot_cutoff_deg=180,spot=opengl", 40) == \
        "spot_exponent=32,spot_cutoff_deg=180,\nspot=opengl"
    assert F.wrap("short", 40) == "short"
    long = F.wrap("x" * 95, 40).split("\n")
    assert "".join(long) == "x" * 95 and max(map(len, long)) == 40


def test_labels_stay_apart_and_inside_the_axes():
    with F.style():
        fig = F.new_figure(5, 4)
        ax = fig.subplots()
        ax.set_xlim(0, 1)
        ax.set_ylim(0, 1)
        F.finish(fig)
        xy = [(0.5, 0.5)] * 6 + [(0.99, 0.99)]
        placed = place_labels(ax, xy, [f"label number {i}" for i in range(7)], fontsize=9)
        fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    frame = ax.get_window_extent(renderer)
    boxes = [t.get_window_extent(renderer) for t in ax.texts]
    assert len(boxes) == sum(placed) >= 5
    for i, a in enumerate(boxes):
        assert frame.x0 <= a.x0 and a.x1 <= frame.x1 and frame.y0 <= a.y0 and a.y1 <= frame.y1
        for b in boxes[i + 1:]:
            assert not (a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1)
