"""The browser checker itself, on hand-made pages: each check passes a good page and fails a
page broken in exactly one way, with a message that names the page, the element and the number."""

from __future__ import annotations

import base64
import time
from pathlib import Path

import pytest
from browser_env import chromium_or_skip
from cdp import Browser, BrowserError, problems, reference_problem

# a 2x1 red PNG
PNG = base64.b64decode(
    "iVBORw0KGgoAAAANSUhEUgAAAAIAAAABCAIAAAB7QOjdAAAAD0lEQVR4nGP4z8DAwMDAAAAe9gH/s2rPaQAAAABJRU5ErkJggg==")
DATA_URI = "data:image/png;base64," + base64.b64encode(PNG).decode()


def page(tmp_path: Path, body: str, name: str = "page.html", head: str = "") -> Path:
    """``tmp_path/results/<name>`` with ``body``, beside ``fig.png`` and ``figures/other.html``."""
    root = tmp_path / "results"
    (root / "figures").mkdir(parents=True, exist_ok=True)
    (root / "fig.png").write_bytes(PNG)
    (root / "figures" / "other.html").write_text("<!DOCTYPE html><title>other</title>")
    (tmp_path / "outside.html").write_text("<!DOCTYPE html><title>outside</title>")
    path = root / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>t</title>{head}</head>'
                    f"<body>{body}</body></html>\n")
    return path


def run(browser: Browser, path: Path) -> list[str]:
    """The problems of the page ``path`` made by :func:`page`, against its results folder."""
    return problems(browser.check_page(path), next(p for p in path.parents if p.name == "results"))


def test_a_clean_page_passes(browser, tmp_path):
    body = (f'<h1 id="top">ok</h1><img src="fig.png" alt="figure"><img src="{DATA_URI}" alt="inline">'
            '<a href="figures/other.html">other</a> <a href="#top">top</a> <a href="./fig.png?x=1#y">png</a>'
            '<img src="fig.png" loading="lazy" style="margin-top:3000px" alt="far below, lazy">'
            '<div style="width:1392px;height:10px;background:#eee"></div>')  # right edge at 8 + 1392 = 1400
    path = page(tmp_path, body, head='<link rel="stylesheet" href="figures/other.html">')
    check = browser.check_page(path)
    assert problems(check, path.parent) == []
    assert check.scroll_width == 1400
    assert [i["naturalWidth"] for i in check.images] == [2, 2, 2]


def test_a_missing_image_fails(browser, tmp_path):
    found = run(browser, page(tmp_path, '<img src="fig.png"><img src="figures/missing.png" alt="the grid">'))
    assert any("page.html: image 2 of 2 did not load (naturalWidth 0): src='figures/missing.png' (the grid)" in f
               for f in found), found
    assert any("<img src='figures/missing.png'>: resolves to" in f and f.endswith("which does not exist")
               for f in found), found
    assert any("ERR_FILE_NOT_FOUND" in f for f in found), found  # the browser's own error log
    assert not any("fig.png'" in f for f in found), found


def test_a_broken_data_uri_image_fails(browser, tmp_path):
    found = run(browser, page(tmp_path, '<img src="data:image/png;base64,AAAA" alt="corrupt">'))
    assert any("image 1 of 1 did not load" in f and "(corrupt)" in f for f in found), found


@pytest.mark.parametrize("href, why", [
    ("/etc/hostname", "an absolute path, not a relative one"),
    ("file:///etc/hostname", "an absolute URL (file:), not a relative path"),
    ("http://example.invalid/report.html", "an absolute URL (http:), not a relative path"),
    ("https://example.invalid/", "an absolute URL (https:), not a relative path"),
    ("//example.invalid/x.png", "a network path, not a relative path"),
    ("../outside.html", "outside the results folder"),
    ("figures/../../outside.html", "outside the results folder"),
    ("figures/", "a folder, not a file"),
    ("figures/nothing.html", "which does not exist"),
    ("javascript:void(0)", "an absolute URL (javascript:), not a relative path"),
])
def test_a_bad_link_fails(browser, tmp_path, href, why):
    found = run(browser, page(tmp_path, f'<p><a class="bad" href="{href}">link</a></p>'))
    assert len(found) == 1 and found[0].startswith(f"page.html: <a.bad href={href!r}>: ") and why in found[0], found


def test_links_of_a_page_in_a_subfolder_resolve_from_that_folder(browser, tmp_path):
    path = page(tmp_path, '<a href="../fig.png">up, still inside</a><img src="../fig.png"><a href="other.html">x</a>',
                name="figures/sub.html")
    assert problems(browser.check_page(path), tmp_path / "results") == []
    path = page(tmp_path, '<a href="../../outside.html">out</a>', name="figures/sub2.html")
    found = problems(browser.check_page(path), tmp_path / "results")
    assert len(found) == 1 and found[0].startswith("figures/sub2.html: <a href='../../outside.html'>: "), found


def test_other_references_are_checked_too(browser, tmp_path):
    body = ('<img srcset="fig.png 1x, /abs/fig2.png 2x" src="fig.png">'
            '<script src="figures/missing.js"></script>'
            '<svg width="10" height="10"><image href="http://example.invalid/i.png" width="5" height="5"/></svg>')
    found = run(browser, page(tmp_path, body, head='<link rel="icon" href="/favicon.ico">'))
    text = "\n".join(found)
    assert "<img srcset='/abs/fig2.png'>: an absolute path" in text, text
    assert "<script src='figures/missing.js'>: resolves to" in text, text
    assert "<image href='http://example.invalid/i.png'>: an absolute URL (http:)" in text, text
    assert "<link href='/favicon.ico'>: an absolute path" in text, text


def test_a_page_wider_than_the_window_fails(browser, tmp_path):
    found = run(browser, page(tmp_path, '<p>text</p><div class="wide" style="width:2000px">wide</div>'))
    assert found == ["page.html: 2008 px wide (document.documentElement.scrollWidth) in a 1400 px window; "
                     "sticking out: div.wide (right edge at 2008 px, 2000 px wide)"], found


def test_one_pixel_too_wide_fails(browser, tmp_path):
    found = run(browser, page(tmp_path, '<div id="row" style="width:1393px">x</div>'))
    assert found == ["page.html: 1401 px wide (document.documentElement.scrollWidth) in a 1400 px window; "
                     "sticking out: div#row (right edge at 1401 px, 1393 px wide)"], found


def test_a_wide_table_inside_a_scrolling_box_passes(browser, tmp_path):
    body = ('<div style="overflow-x:auto;max-width:100%">'
            '<table><tr><td style="min-width:3000px">x</td></tr></table></div>')
    assert run(browser, page(tmp_path, body)) == []


def test_a_console_error_fails(browser, tmp_path):
    found = run(browser, page(tmp_path, '<script>console.log("fine"); console.warn("fine too"); '
                                        'console.error("boom", 42)</script>'))
    assert len(found) == 1 and found[0].startswith("page.html: console error: console.error: boom 42 (file://"), found


def test_an_uncaught_exception_fails(browser, tmp_path):
    found = run(browser, page(tmp_path, '<script>null.width</script>'))
    assert len(found) == 1 and found[0].startswith("page.html: uncaught exception: TypeError: "), found


def test_an_exception_after_load_fails(browser, tmp_path):
    body = '<script>addEventListener("load", () => setTimeout(() => { throw new Error("late") }, 0))</script>'
    found = run(browser, page(tmp_path, body))
    assert len(found) == 1 and found[0].startswith("page.html: uncaught exception: Error: late"), found


def test_a_missing_css_background_is_an_error(browser, tmp_path):
    found = run(browser, page(tmp_path, '<div style="background:url(nothing.png);width:10px;height:10px"></div>'))
    assert any("ERR_FILE_NOT_FOUND" in f and "nothing.png" in f for f in found), found


def test_every_problem_of_a_page_is_reported_at_once(browser, tmp_path):
    body = ('<img src="missing.png"><a href="/abs.html">a</a><div style="width:2000px">w</div>'
            '<script>console.error("e")</script>')
    found = run(browser, page(tmp_path, body))
    kinds = ["console error", "did not load", "px wide", "<a href='/abs.html'>: an absolute path",
             "<img src='missing.png'>"]
    assert all(any(k in f for f in found) for k in kinds), found


def test_a_screenshot_is_written(browser, tmp_path):
    path = page(tmp_path, '<div style="height:2500px;background:linear-gradient(red, blue)">tall</div>')
    out = tmp_path / "shots" / "page.png"
    browser.check_page(path, screenshot=out)
    data = out.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    width, height = int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")
    assert (width, height) == (1400, 2516)  # the full page, not the 1000 px viewport


def test_reference_problem_by_itself():
    root = Path("/srv/results")
    base = "file:///srv/results/exp/run/report.html"
    assert reference_problem("data:image/png;base64,xx", base, root) is None
    assert reference_problem("#top", base, root) is None
    assert reference_problem("", base, root) == "an empty reference"
    assert reference_problem("C:/x.png", base, root) == "an absolute path, not a relative one"
    assert "outside the results folder" in reference_problem("../../../etc/passwd", base, root)


def test_a_hung_page_fails_within_its_timeout(tmp_path):
    path = page(tmp_path, "<script>for (;;) {}</script>")
    with Browser(chromium_or_skip()) as browser:
        t0 = time.monotonic()
        with pytest.raises(BrowserError, match="timed out|took more than"):
            browser.check_page(path, timeout=3)
        assert time.monotonic() - t0 < 10
        assert browser.dead
        with pytest.raises(BrowserError, match="unusable"):
            browser.check_page(path)
