"""Screenshot a results folder as users see it: ``index.html`` and every ``report.html``, full page.

Usage::

    python tests/browser/screenshot.py RESULTS_DIR OUT_DIR

writes ``OUT_DIR/index.png`` and ``OUT_DIR/<experiment>__<run_id>.png`` (one per report, the
whole page in a 1400 px wide window, headless Chromium) and prints, for each page, what the
browser test (``tests/browser/test_reports_in_browser.py``) would report: console errors,
images that did not load, the page's width, references that are not files inside RESULTS_DIR.
Exit status: 0 when every page passes, 1 when some check failed, 2 on a usage error or when no
Chromium is found (``$RAYLAB_CHROMIUM`` names one explicitly).
"""

from __future__ import annotations

import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from cdp import Browser, BrowserError, find_chromium, problems  # noqa: E402


def pages(results: Path) -> list[Path]:
    """``index.html`` (if any) and every ``report.html`` below ``results``, sorted."""
    found = [results / "index.html"] if (results / "index.html").is_file() else []
    return found + sorted(results.rglob("report.html"))


def png_name(page: Path, results: Path) -> str:
    """``index.png``; ``<experiment>__<run_id>.png`` for ``<experiment>/<run_id>/report.html``."""
    rel = page.relative_to(results)
    if rel == Path("index.html"):
        return "index.png"
    return "__".join(rel.parent.parts or ("report",)) + ".png"


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 2 or argv[0] in ("-h", "--help"):
        print(__doc__.strip().split("\n\n")[1].strip(), file=sys.stderr)
        return 2
    results, out = Path(argv[0]), Path(argv[1])
    todo = pages(results) if results.is_dir() else []
    if not todo:
        print(f"screenshot.py: no index.html or report.html under {results}", file=sys.stderr)
        return 2
    if find_chromium() is None:
        print("screenshot.py: no Chromium found (apt-get install chromium, or set RAYLAB_CHROMIUM)",
              file=sys.stderr)
        return 2
    out.mkdir(parents=True, exist_ok=True)
    failed = False
    with Browser() as browser:
        for page in todo:
            png = out / png_name(page, results)
            try:
                check = browser.check_page(page, screenshot=png)
            except BrowserError as exc:
                print(f"{page}: {exc}")
                return 1
            found = problems(check, results)
            failed |= bool(found)
            print(f"{png}  ({check.scroll_width} px wide, {len(check.images)} images, "
                  f"{len(found)} problem(s))")
            for line in found:
                print(f"  {line}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
