"""The suite's index and reports, opened in headless Chromium as a user opens them.

A small suite (``tests/browser/configs/*.toml``: shading, spot, transparency at 32x32) runs once
into a temporary results folder; then ``index.html`` and every ``report.html`` are opened from
disk (``file://``) in a 1400 px wide window, and each must show

- no console error, no uncaught exception, no error in the browser's log (a failed load included);
- every ``<img>`` loaded (``naturalWidth > 0``);
- no horizontal overflow: ``document.documentElement.scrollWidth <= 1400``;
- every reference (``href``, ``src``, ``srcset``, ...; ``data:`` URIs and ``#anchors`` aside) a
  relative path to an existing file inside the results folder, and nothing fetched from elsewhere.

Each page's full-page screenshot is saved (see ``conftest.py``) for a human to look at.
"""

from __future__ import annotations

import inspect
import re
import time
import urllib.parse
import urllib.request
from pathlib import Path

import pytest
from browser_env import chromium_or_skip, screenshot_dir
from cdp import problems

pytestmark = pytest.mark.slow  # a headless Chromium and a small suite's run (tens of seconds)

CONFIGS = sorted((Path(__file__).resolve().parent / "configs").glob("*.toml"))
NAMES = [p.stem for p in CONFIGS]  # each config's experiment name is its file's stem


def _write_index(root: Path, run_dirs: list[Path]) -> Path:
    """``write_index(root)`` where it lists the runs under root itself, else ``write_index(root, run_dirs)``."""
    from raylab.report import write_index

    params = list(inspect.signature(write_index).parameters.values())
    if len(params) == 1 or params[1].default is not inspect.Parameter.empty:
        return write_index(root)
    return write_index(root, run_dirs)


@pytest.fixture(scope="module")
def suite(tmp_path_factory):
    """``(results root, {experiment name: run folder}, seconds)`` of the small suite, run once."""
    chromium_or_skip()  # no browser: do not spend the seconds of the suite
    from raylab.experiment import run_suite

    root = tmp_path_factory.mktemp("browser-results")
    t0 = time.perf_counter()
    run_dirs = [Path(d) for d in run_suite(CONFIGS, results_root=root, progress=False, report=True)]
    if not (root / "index.html").is_file():
        _write_index(root, run_dirs)
    runs = {d.parent.name: d for d in run_dirs}
    assert sorted(runs) == sorted(NAMES), f"run folders {run_dirs} do not match the configs {NAMES}"
    return root, runs, time.perf_counter() - t0


def _check(browser, root: Path, page: Path, name: str):
    shots = screenshot_dir(root / "screenshots")
    png = shots / f"{name}.png"
    check = browser.check_page(page, screenshot=png)
    return check, problems(check, root), png


def test_index_opens_cleanly_and_links_every_report(browser, suite):
    root, runs, _ = suite
    index = root / "index.html"
    assert index.is_file(), f"no index.html in {root} (files: {sorted(p.name for p in root.iterdir())})"
    check, found, png = _check(browser, root, index, "index")
    if found:
        pytest.fail(f"{len(found)} problem(s):\n" + "\n".join(found) + f"\n(screenshot: {png})", pytrace=False)
    linked = set()
    for ref in check.references:
        if re.match(r"a([.#]|$)", ref["element"]) and ref["attribute"] == "href":
            target = urllib.parse.urlsplit(urllib.parse.urljoin(check.base_uri, ref["value"]))
            linked.add(Path(urllib.request.url2pathname(target.path)).resolve())
    missing = [name for name, run_dir in runs.items() if (run_dir / "report.html").resolve() not in linked]
    assert not missing, (f"index.html links no report of {missing}; its links: "
                         f"{sorted(r['value'] for r in check.references if r['attribute'] == 'href')}")


@pytest.mark.parametrize("experiment", NAMES)
def test_report_opens_cleanly(browser, suite, experiment):
    root, runs, _ = suite
    page = runs[experiment] / "report.html"
    assert page.is_file(), f"{runs[experiment]} has no report.html"
    check, found, png = _check(browser, root, page, f"{experiment}__{runs[experiment].name}")
    if found:
        pytest.fail(f"{len(found)} problem(s):\n" + "\n".join(found) + f"\n(screenshot: {png})", pytrace=False)
    assert check.images, f"{page.relative_to(root)} shows no image at all (screenshot: {png})"
