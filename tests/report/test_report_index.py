"""results/index.html: the latest run of every experiment, its answer beside it, relative links."""

import os
import re
from html.parser import HTMLParser

from raylab import report
from raylab.report import html as H

from report_helpers import CELLS, answer_for, make_run


#: Run folders whose report has no matplotlib figure (the index needs only report.html).
LIGHT = {"figures": ["images"], "analysis": []}


class Links(HTMLParser):
    def __init__(self):
        super().__init__()
        self.links = []

    def handle_starttag(self, tag, attrs):
        if tag == "a":
            self.links.append(dict(attrs)["href"])


def test_latest_run_of_each_experiment_with_its_answer(tmp_path):
    root = tmp_path / "results"
    old = make_run(root, experiment="alpha", run_id="old000000000", created_at="2026-01-01T00:00:00+00:00", **LIGHT)
    cells = dict(CELLS)
    cells[("2", "fast")] = (0.044, 0.005)
    new = make_run(root, experiment="alpha", run_id="new000000000", created_at="2026-03-01T00:00:00+00:00",
                   cells=cells, **LIGHT)
    beta = make_run(root, experiment="beta", run_id="beta00000000", **LIGHT)
    for run in (old, new, beta):
        report.write_report(run)
    assert report.latest_runs(root) == [new, beta]
    text = report.write_index(root).read_text()
    assert H.esc(answer_for(cells)) in text  # the newest alpha's answer
    assert H.esc(answer_for(CELLS)) in text  # beta's
    assert "old000000000" not in text and "new000000000" in text
    assert "2026-03-01 00:00 UTC" in text
    parser = Links()
    parser.feed(text)
    assert "alpha/new000000000/report.html" in parser.links
    for href in parser.links:
        assert not re.match(r"^[a-z]+:|^/", href)
        assert (root / href).is_file()


def test_latest_falls_back_to_the_table_time(tmp_path):
    root = tmp_path / "results"
    a = make_run(root, experiment="gamma", run_id="aaaaaaaaaaaa")
    b = make_run(root, experiment="gamma", run_id="bbbbbbbbbbbb")
    for run in (a, b):
        (run / "provenance.json").write_text("{}")
    os.utime(a / "table.json", (2_000_000_000, 2_000_000_000))
    os.utime(b / "table.json", (1_000_000_000, 1_000_000_000))
    assert report.latest_runs(root) == [a]


def test_index_escapes_and_names_an_older_run(tmp_path):
    root = tmp_path / "results"
    make_run(root, experiment="delta", drop_table_key="answer")
    text = report.write_index(root).read_text()
    assert "older raylab; rerun the experiment" in text
    assert "<b>fast</b>" not in text and "&lt;b&gt;fast&lt;/b&gt;" in text
    # no report.html: the entry links the table instead
    assert 'href="delta/abc123def456/table.csv"' in text


def test_find_runs(tmp_path):
    root = tmp_path / "results"
    a = make_run(root, experiment="a")
    b = make_run(root, experiment="b")
    assert report.find_runs(root) == [a, b]
    assert report.find_runs(a) == [a]
