"""A report of fused frames says what its ``shading+shadow`` stage is: under the stage bars, in
the results table's notes and its column, in the bars' legend; a sweep of that stage compares
fused and unfused rows by the same sum."""

import json

from raylab.report.page import FUSED_STAGE_NOTE, build_figures, write_report
from raylab.report.run import Run

from report_helpers import make_run


def _fused_run(tmp_path, analysis=None):
    """The synthetic run with its fast variants timed as fused frames (``seconds.shading`` split
    into 1/5 outside the call and 4/5 of ``seconds.shading+shadow``); the rest unfused (``shading``
    of 3/5 and ``shadow`` of 2/5 of the same time)."""
    run_dir = make_run(tmp_path / "results", analysis=analysis)
    table = json.loads((run_dir / "table.json").read_text())
    for row in table["rows"]:
        total = row.pop("seconds.shading")
        if row["variant"].endswith("model=fast"):
            row["seconds.shading"], row["seconds.shading+shadow"] = 0.2 * total, 0.8 * total
        else:
            row["seconds.shading"], row["seconds.shadow"] = 0.6 * total, 0.4 * total
    (run_dir / "table.json").write_text(json.dumps(table))
    return run_dir


def test_a_report_of_fused_frames_explains_the_stage(tmp_path):
    run_dir = _fused_run(tmp_path)
    run = Run.load(run_dir)
    assert "shading+shadow" in run.stage_names()
    built = build_figures(run)
    assert FUSED_STAGE_NOTE in built["stages"].caption
    fig = built["stages"].fig
    legends = [ax.get_legend() for ax in fig.axes if ax.get_legend()] + list(fig.legends)
    legend = [t.get_text() for lg in legends for t in lg.get_texts()]
    assert "shading+shadow" in legend
    write_report(run_dir)
    html = (run_dir / "report.html").read_text()
    assert html.count("Stage &#x27;shading+shadow&#x27;") + html.count("Stage 'shading+shadow'") >= 2  # caption, notes
    assert "shading+shadow (ms)" in html


def test_a_report_without_fused_frames_does_not(tmp_path):
    run = Run.load(make_run(tmp_path / "results"))
    assert FUSED_STAGE_NOTE not in build_figures(run)["stages"].caption


def test_a_sweep_of_shading_and_shadow_compares_fused_and_unfused_rows(tmp_path):
    """Each fast variant (fused) over its reference (unfused): the same shading+shadow sum over
    the same sum, i.e. the ratio of their shading medians by hand (5 ms / 10 ms, 6 / 12)."""
    sweep = {"type": "sweep", "x": "distance", "metric": "rmse", "log_x": False, "log_y": True, "time": "ratio",
             "stage": "shading+shadow", "fit_slope": False, "x_values": None, "x_label": None}
    run = Run.load(_fused_run(tmp_path, analysis=[sweep]))
    analysis = build_figures(run)["analysis:0"]
    ratios = dict(zip(analysis.data["series"]["model=fast"]["level"], analysis.data["series"]["model=fast"]["ratio"]))
    assert abs(ratios["2"] - 0.5) < 1e-12 and abs(ratios["8"] - 0.5) < 1e-12
    assert "shading+shadow: the fused pipeline's one call" in analysis.caption
