"""HTML pieces of the report and the index: escaping, the style sheet, tables, figures.

Every string taken from a run folder goes through :func:`esc`. Pages load no external
resource; images are files of the run folder linked by relative paths. Sizes are in px and
every font is at least 13 px (captions) or 12 px (table cells), so text stays readable.
"""

from __future__ import annotations

import html
from collections.abc import Sequence
from typing import Any

__all__ = ["STYLE", "Cell", "document", "esc", "name_html", "table_html"]

STYLE = """
*, *::before, *::after { box-sizing: border-box; }
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; font-size: 15px; line-height: 1.45;
       color: #1d1d1d; background: #fff; margin: 0 auto; max-width: 1360px; padding: 0 16px 48px; }
h1 { font-size: 28px; margin: 12px 0 4px; overflow-wrap: anywhere; }
h2 { font-size: 21px; margin: 36px 0 8px; border-bottom: 1px solid #ddd; padding-bottom: 4px; }
h3 { font-size: 16px; margin: 18px 0 6px; overflow-wrap: anywhere; }
p, li, dd, figcaption { overflow-wrap: anywhere; }
a { color: #0b57b0; }
nav.links { font-size: 14px; padding: 8px 0; border-bottom: 1px solid #e3e3e3; display: flex; flex-wrap: wrap;
            gap: 4px 14px; }
nav.links .sep { color: #999; }
.question { font-size: 17px; color: #444; margin: 4px 0 12px; }
.answer { font-size: 18px; background: #f0f6ff; border-left: 5px solid #2b6cc4; padding: 10px 16px; margin: 8px 0; }
.answer .label { font-weight: 700; color: #2b6cc4; margin-right: 8px; }
.warning { background: #fff1f0; border-left: 5px solid #c62828; padding: 8px 14px; margin: 8px 0; font-size: 15px; }
figure { margin: 12px 0; }
img.figure { max-width: 100%; height: auto; display: block; }
figcaption, .caption { font-size: 14px; color: #333; margin-top: 6px; max-width: 1300px; }
.scroll { overflow: auto; max-height: 75vh; max-width: 100%; border: 1px solid #d6d6d6; margin: 8px 0; }
table { border-collapse: separate; border-spacing: 0; font-size: 13px; }
th, td { border-right: 1px solid #e2e2e2; border-bottom: 1px solid #e2e2e2; padding: 4px 8px; text-align: right;
         vertical-align: top; white-space: nowrap; }
th { background: #f1f1f1; font-weight: 600; white-space: normal; min-width: 5em; }
.scroll thead th { position: sticky; top: 0; z-index: 2; }
td.name, th.name { text-align: left; white-space: normal; min-width: 13em; max-width: 22em; overflow-wrap: anywhere;
                   position: sticky; left: 0; background: #fff; z-index: 1; }
.scroll thead th.name { z-index: 3; background: #f1f1f1; }
td.text, th.text { text-align: left; white-space: normal; min-width: 14em; max-width: 40em; overflow-wrap: anywhere; }
td.plan { min-width: 30em; }
tr.reference td { background: #f3f7ff; }
tr.reference td.name { background: #e6efff; }
tr.front td.name { font-weight: 700; }
td.front { color: #0d6b2f; font-weight: 700; }
td.bad { background: #ffd9d6 !important; color: #8b0000; font-weight: 700; }
.cards, .groups { display: flex; flex-wrap: wrap; gap: 14px; align-items: flex-start; }
.group { border: 1px solid #e6e6e6; background: #fafafa; padding: 6px 8px 8px; max-width: 100%; }
.group h3 { margin: 2px 0 6px; }
.card { background: #fff; }
.card { border: 1px solid #dcdcdc; padding: 8px; font-size: 13px; max-width: 100%; }
.card.reference { border-color: #2b6cc4; }
.card .vname { font-weight: 700; font-size: 14px; overflow-wrap: anywhere; }
.card .pair { display: flex; gap: 6px; margin: 6px 0; }
.card img { display: block; image-rendering: pixelated; max-width: 100%; height: auto; }
.card .cap { overflow-wrap: anywhere; }
dl.prov { display: grid; grid-template-columns: max-content minmax(0, 1fr); gap: 3px 14px; font-size: 14px; }
dl.prov dt { font-weight: 700; } dl.prov dd { margin: 0; overflow-wrap: anywhere; }
code { font-size: 13px; }
.entry { border-bottom: 1px solid #e3e3e3; padding: 8px 0 14px; }
.entry .meta { font-size: 13px; color: #555; }
"""


def esc(value: Any) -> str:
    """``html.escape(str(value), quote=True)``: safe in text and in quoted attributes."""
    return html.escape(str(value), quote=True)


def name_html(name: Any) -> str:
    """An escaped variant name with break opportunities after its commas."""
    return esc(name).replace(",", ",<wbr>")


class Cell:
    """A table cell: ``text`` (escaped when written) and a CSS class."""

    __slots__ = ("text", "cls", "raw")

    def __init__(self, text: Any, cls: str = "", *, raw: bool = False):
        self.text, self.cls, self.raw = text, cls, raw

    def html(self, tag: str) -> str:
        content = str(self.text) if self.raw else esc(self.text)
        cls = f' class="{esc(self.cls)}"' if self.cls else ""
        return f"<{tag}{cls}>{content}</{tag}>"


def table_html(columns: Sequence[Cell | str], rows: Sequence[Sequence[Cell | str]], *,
               row_classes: Sequence[str] = (), table_id: str = "") -> str:
    """A table in a scroll container with a sticky header; cells are escaped unless ``raw``."""
    def cell(c, tag):
        return (c if isinstance(c, Cell) else Cell(c)).html(tag)

    head = "".join(cell(c, "th") for c in columns)
    body = []
    for r, row in enumerate(rows):
        cls = row_classes[r] if r < len(row_classes) else ""
        attr = f' class="{esc(cls)}"' if cls else ""
        body.append(f"<tr{attr}>{''.join(cell(c, 'td') for c in row)}</tr>")
    ident = f' id="{esc(table_id)}"' if table_id else ""
    return (f'<div class="scroll"><table{ident}><thead><tr>{head}</tr></thead>'
            f"<tbody>{''.join(body)}</tbody></table></div>")


def document(title: str, body: str) -> str:
    """A complete HTML page (``title`` escaped here, ``body`` already HTML)."""
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
            f"<title>{esc(title)}</title><style>{STYLE}</style></head><body>{body}</body></html>\n")
