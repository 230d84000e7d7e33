"""The error-against-time figure: one panel per reference group, fronts never across groups."""

import math

import numpy as np
from matplotlib.collections import PathCollection
from matplotlib.lines import Line2D

from raylab.report.page import build_figures
from raylab.report.run import Run

from report_helpers import CELLS, HOSTILE, HOSTILE_CELL, make_run


def _expected_points():
    """(ms, error) of every variant per group, from the synthetic cells (not from the report)."""
    groups = {"2": set(), "8": set()}
    for (d, _m), (err, sec) in CELLS.items():
        groups[d].add((round(sec * 1e3, 9), round(err, 9)))
    groups["2"].add((round(HOSTILE_CELL[1] * 1e3, 9), HOSTILE_CELL[0]))
    return groups


def _drawn_lines(ax):
    """Lines with a visible stroke (the fronts; errorbar caps are marker-only lines)."""
    return [ln for ln in ax.lines if ln.get_linestyle() not in ("None", "none", "", " ")]


def _data_points(artist):
    if isinstance(artist, Line2D):
        xy = np.column_stack([artist.get_xdata(), artist.get_ydata()])
    else:
        xy = artist.get_offsets()
    return {(round(float(x), 9), round(float(y), 9)) for x, y in np.asarray(xy) if np.isfinite([x, y]).all()}


def test_one_panel_per_group_and_no_line_across_groups(synthetic):
    fig = build_figures(Run.load(synthetic))["front"].fig
    expected = _expected_points()
    axes = [ax for ax in fig.axes if ax.get_visible()]
    assert len(axes) == 2
    assert [ax.get_title(loc="left") for ax in axes] == ["distance=2", "distance=8"]
    colours = set()
    for ax, key in zip(axes, ("2", "8")):
        other = expected["8" if key == "2" else "2"]
        drawn = set()
        for artist in [*_drawn_lines(ax), *ax.collections]:
            pts = _data_points(artist) if isinstance(artist, (Line2D, PathCollection)) else set()
            assert not (pts & other - expected[key]), f"panel {key} draws points of the other group"
            assert pts <= expected[key]
            drawn |= pts
        assert drawn == expected[key]  # every variant of the group, nothing else
        star = [c for c in ax.collections if isinstance(c, PathCollection) and c.get_sizes().max() > 100][0]
        colours.add(tuple(star.get_facecolor()[0]))
        front_lines = [ln for ln in _drawn_lines(ax) if len(ln.get_xdata()) >= 2]
        assert len(front_lines) == 1
        # the group's front: exact, fast, faster joined in time order; the hostile variant is off it
        xs = list(front_lines[0].get_xdata())
        assert xs == sorted(xs) and len(xs) == 3
    assert len(colours) == 2  # one colour per group


def test_reference_marked_and_no_empty_legend_entries(synthetic):
    fig = build_figures(Run.load(synthetic))["front"].fig
    legend = fig.legends[0]
    labels = [t.get_text() for t in legend.get_texts()]
    assert "reference (error 0)" in labels
    assert any("dominated" in lab for lab in labels)  # the hostile variant is dominated
    for ax in fig.axes:
        stars = [c for c in ax.collections if isinstance(c, PathCollection) and c.get_sizes().max() > 100]
        assert len(stars) == 1 and _data_points(stars[0]) == {(_ms(ax), 0.0)}


def _ms(ax):
    return round(CELLS[(ax.get_title(loc="left").split("=")[1], "exact")][1] * 1e3, 9)


def test_a_group_of_one_has_no_front_line_and_no_front_entry(tmp_path):
    run = make_run(tmp_path, figures=["front"], analysis=[])
    table_path = run / "table.json"
    import json

    table = json.loads(table_path.read_text())
    keep = {"distance=2,model=exact", "distance=8,model=exact", "distance=8,model=fast"}
    table["rows"] = [r for r in table["rows"] if r["variant"] in keep]
    for r in table["rows"]:
        r["on_front"] = True
        r["same_cost_as"] = []
    table["groups"] = [{"reference": "distance=2,model=exact", "variants": ["distance=2,model=exact"],
                        "front": ["distance=2,model=exact"]},
                       {"reference": "distance=8,model=exact", "variants": ["distance=8,model=exact",
                                                                            "distance=8,model=fast"],
                        "front": ["distance=8,model=exact", "distance=8,model=fast"]}]
    table_path.write_text(json.dumps(table))
    fig = build_figures(Run.load(run))["front"].fig
    lonely, pair = fig.axes
    assert not _drawn_lines(lonely)
    assert len(_drawn_lines(pair)) == 1
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert not any("dominated" in lab for lab in labels)  # nothing is dominated here


def test_zero_errors_on_a_log_like_axis_are_drawn(tmp_path):
    cells = dict(CELLS)
    cells[("2", "fast")] = (2e-4, 0.005)  # positive errors now span 500x: a symmetric-log axis
    run = make_run(tmp_path, cells=cells, figures=["front"], analysis=[])
    built = build_figures(Run.load(run))["front"]
    ax = built.fig.axes[0]
    assert ax.get_yscale() == "symlog"
    lo, hi = ax.get_ylim()
    assert lo < 0.0 < hi  # the references' zero is inside the view
    assert "symmetric-log" in built.caption and "zero errors" in built.caption
    assert math.isclose(ax.yaxis.get_transform().linthresh, 1e-4)  # the decade under 2e-4
