"""The report page: the answer first, declared figures once each, relative links, escaping."""

import json
import re
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote

import pytest

from raylab import report
from raylab.report import html as H
from raylab.report.run import RunFormatError

from report_helpers import CELLS, HOSTILE, QUESTION, answer_for, make_run


class Page(HTMLParser):
    """Tags of interest: img src, a href, tables, sections (ids), and all text."""

    def __init__(self):
        super().__init__()
        self.imgs, self.links, self.tables, self.sections, self.text = [], [], 0, [], []
        self.th = []
        self._in_th = False

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "img":
            self.imgs.append(a["src"])
        elif tag == "a":
            self.links.append(a["href"])
        elif tag == "table":
            self.tables += 1
        elif tag == "section":
            self.sections.append(a.get("id"))
        elif tag == "th":
            self._in_th = True
            self.th.append("")

    def handle_endtag(self, tag):
        if tag == "th":
            self._in_th = False

    def handle_data(self, data):
        self.text.append(data)
        if self._in_th:
            self.th[-1] += data


def _page(run):
    report.write_index(run.parent.parent)
    path = report.write_report(run)
    text = path.read_text(encoding="utf-8")
    parser = Page()
    parser.feed(text)
    return text, parser


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    """One synthetic run folder with its report and index written (shared: the tests only read it)."""
    run = make_run(tmp_path_factory.mktemp("page") / "results")
    text, parser = _page(run)
    return run, text, parser


def test_answer_is_at_the_top_and_from_the_table(written):
    synthetic, text, page = written
    answer = answer_for(CELLS)
    assert H.esc(answer) in text
    assert text.index(H.esc(answer)) < text.index("<section")  # above every figure
    assert text.index("<h1>") < text.index(H.esc(answer))


def test_the_answer_follows_the_table(tmp_path):
    cells = dict(CELLS)
    cells[("2", "fast")] = (0.031, 0.004)
    run = make_run(tmp_path / "results", cells=cells, figures=["images"], analysis=[])
    text, _ = _page(run)
    assert "within flip_masked 0.031 of exact" in text
    assert H.esc(answer_for(CELLS)) not in text


def test_declared_figures_in_order_each_once(written):
    synthetic, text, page = written
    assert page.sections == ["front", "images", "stages", "stability", "sweep_0", "sweep_1",
                             "scanline_profile_2", "spot_polar_3", "results", "provenance"]
    figs = [s for s in page.imgs if s.startswith("figures/")]
    assert figs == ["figures/front.png", "figures/stages.png", "figures/sweep_0.png", "figures/sweep_1.png",
                    "figures/scanline_profile_2.png", "figures/spot_polar_3.png"]
    rows = json.loads((synthetic / "table.json").read_text())["rows"]
    images = [s for s in page.imgs if not s.startswith("figures/")]
    expected = [f"{r['stem']}.png" for r in rows] + [f"{r['stem']}.error.png" for r in rows
                                                      if not r["is_reference"]]
    assert sorted(images) == sorted(expected)  # every render and error map (a reference's is 0) once
    assert page.tables == 2  # the stability table and the results table, once each
    assert "data:image" not in text  # images are files, not embedded
    for stem in ("front", "stages", "sweep_0", "spot_polar_3"):
        assert (synthetic / "figures" / f"{stem}.svg").is_file()
        assert (synthetic / "figures" / f"{stem}.png").is_file()
    assert not (synthetic / "figures" / "table.png").exists()


def test_only_the_declared_figures(tmp_path):
    run = make_run(tmp_path / "results", figures=["images", "analysis:1"])
    text, page = _page(run)
    assert page.sections == ["images", "sweep_1", "results", "provenance"]
    assert not (run / "figures" / "front.png").exists()


def test_links_are_relative_and_resolve(written):
    synthetic, text, page = written
    assert page.links[0] == "../../index.html"
    for needed in ("table.csv", "table.json", "experiment.toml", "config.resolved.json", "provenance.json",
                   "figures/front.svg", "figures/stages.png"):
        assert needed in page.links
    for target in page.links + page.imgs:
        assert not re.match(r"^[a-z]+:|^/", target), target
        assert (synthetic / unquote(target)).resolve().is_file(), target


def test_results_table_columns(written):
    synthetic, text, page = written
    heads = page.th
    for needed in ("group (reference)", "on its group's front", "≈ same cost as", "median time (ms)",
                   "95% CI (ms)", "first call (ms)", "other (ms)", "flip_masked (error metric)"):
        assert needed in heads, needed
    # the front rows are marked: every row of table.json with on_front, and only those
    rows = json.loads((synthetic / "table.json").read_text())["rows"]
    marked = re.findall(r'<tr(?: class="([^"]*)")?>', text.split('id="results-table"')[1].split("<tbody>")[1].split("</tbody>")[0])
    assert [("front" in c.split()) for c in marked] == [r["on_front"] for r in rows]
    assert [("reference" in c.split()) for c in marked] == [r["is_reference"] for r in rows]
    # '≈ same cost' as table.json says: the hostile variant and distance 2's reference (label 'exact')
    hostile_row = text.split(H.name_html(HOSTILE))[-1].split("</tr>")[0]
    assert '<td class="text">exact</td>' in hostile_row
    # median and interval in ms, from the synthetic seconds
    assert "<td>10</td><td>9.5–10.5</td>" in text


def test_page_escapes_every_user_string(written):
    synthetic, text, page = written
    assert "<script" not in text.lower()
    assert H.esc(HOSTILE) in text or H.name_html(HOSTILE) in text
    assert H.esc(QUESTION) in text
    assert "<b>fast</b>" not in text


def test_page_fits_the_width_and_captions_are_large_enough(written):
    synthetic, text, _ = written
    style = H.STYLE
    widths = [int(w) for w in re.findall(r"max-width:\s*(\d+)px", style)]
    assert max(widths) <= 1400
    assert re.search(r"body \{[^}]*max-width: 1360px", style)
    sizes = re.findall(r"font-size:\s*([\d.]+)(\w+)", style)
    assert sizes and all(unit == "px" and float(v) >= 11 for v, unit in sizes)
    assert "font-size" not in text.split("</style>")[1]  # no inline sizes
    assert ".scroll { overflow: auto; max-height" in style and "position: sticky" in style
    for img in re.findall(r'<img class="figure"[^>]*>', text):
        assert int(re.search(r'width="(\d+)"', img).group(1)) <= 1328


def test_nonfinite_pixels_are_flagged(tmp_path):
    run = make_run(tmp_path / "results", nonfinite=3, figures=["stability"], analysis=[])
    text, _ = _page(run)
    assert 'class="warning"' in text and "NaN or infinite pixels in 1 variant(s): distance=8,model=fast" in text
    assert '<td class="bad">3</td>' in text


@pytest.mark.parametrize("row_key", ["group", "seconds_ci_low", "on_front", "seconds.other", "plan",
                                     "nonfinite_pixels"])
def test_an_older_run_folder_is_refused_by_name(tmp_path, row_key):
    run = make_run(tmp_path / "results", drop_row_key=row_key)
    with pytest.raises(RunFormatError, match=re.escape(f"{run}: table.json row 'distance=8,model=faster' has "
                                                       f"no '{row_key}'") + ".*older raylab; rerun"):
        report.write_report(run)
    assert not (run / "report.html").exists()


@pytest.mark.parametrize("key", ["answer", "groups", "figures", "error_metric", "timing"])
def test_an_older_table_is_refused_by_name(tmp_path, key):
    run = make_run(tmp_path / "results", drop_table_key=key)
    with pytest.raises(RunFormatError, match=f"table.json has no '{key}'.*rerun the experiment"):
        report.write_report(run)


def test_unknown_or_failing_analysis_is_an_error(tmp_path):
    run = make_run(tmp_path / "results", analysis=[{"type": "histogram"}])
    with pytest.raises(ValueError, match="histogram"):
        report.write_report(run)
    run = make_run(tmp_path / "other", analysis=[{"type": "sweep", "x": "nope"}])
    with pytest.raises(RuntimeError, match=r"analysis 0 \(sweep\) failed"):
        report.write_report(run)
    assert not (run / "report.html").exists()


def test_report_reads_only_the_run_folder(synthetic, tmp_path):
    import shutil

    moved = tmp_path / "elsewhere" / "exp" / "copy"
    shutil.copytree(synthetic, moved)
    shutil.rmtree(tmp_path / "results")
    assert "distance=8,<wbr>model=faster" in report.write_report(moved).read_text()
