"""Self-contained HTML for a run report and a suite index; every user string is escaped."""

from __future__ import annotations

import base64
import html
from collections.abc import Sequence
from typing import Any

__all__ = ["data_uri", "esc", "index_html", "report_html", "table_html"]

_STYLE = """
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 1200px; color: #222; padding: 0 1em; }
h1 { margin-bottom: 0.2em; } .question { font-size: 1.15em; color: #444; margin-top: 0; }
table { border-collapse: collapse; font-size: 0.85em; margin: 1em 0; }
th, td { border: 1px solid #ccc; padding: 3px 7px; text-align: right; }
th { background: #f3f3f3; } td.name, th.name { text-align: left; }
tr.reference td { background: #eef4ff; } tr.pareto td.name { font-weight: bold; }
.grid { display: flex; flex-wrap: wrap; gap: 12px; }
.card { border: 1px solid #ddd; padding: 6px; width: 260px; font-size: 0.8em; }
.card img { width: 256px; image-rendering: pixelated; display: block; margin-bottom: 4px; }
.card .name { font-weight: bold; word-break: break-all; }
img.figure { max-width: 100%; }
dl.prov { display: grid; grid-template-columns: max-content auto; gap: 2px 12px; font-size: 0.85em; }
dl.prov dt { font-weight: bold; } code { font-size: 0.9em; }
"""


def esc(value: Any) -> str:
    """``html.escape(str(value), quote=True)``: safe in text and in quoted attributes."""
    return html.escape(str(value), quote=True)


def data_uri(png: bytes) -> str:
    """``data:image/png;base64,...`` URI of PNG bytes (no escaping needed: base64 alphabet)."""
    return "data:image/png;base64," + base64.b64encode(png).decode("ascii")


def table_html(columns: Sequence[str], rows: Sequence[Sequence[str]], *, row_classes: Sequence[str] = ()) -> str:
    """An HTML table; every header and cell is escaped; the first column is the name."""
    head = "".join(f'<th class="{"name" if i == 0 else ""}">{esc(c)}</th>' for i, c in enumerate(columns))
    body = []
    for r, row in enumerate(rows):
        cls = esc(row_classes[r]) if r < len(row_classes) else ""
        cells = "".join(f'<td class="{"name" if i == 0 else ""}">{esc(c)}</td>' for i, c in enumerate(row))
        body.append(f'<tr class="{cls}">{cells}</tr>')
    return f"<table><thead><tr>{head}</tr></thead><tbody>{''.join(body)}</tbody></table>"


def report_html(
    *,
    title: str,
    question: str,
    provenance: dict[str, str],
    table: str,
    cards: Sequence[dict[str, Any]],
    figures: Sequence[tuple[str, str, bytes]],
    notes: Sequence[str] = (),
) -> str:
    """Assemble the report page.

    Parameters
    ----------
    title, question : str
        Experiment name and the question it answers (escaped here).
    provenance : dict[str, str]
        Label -> value (both escaped here).
    table : str
        HTML from :func:`table_html` (already escaped).
    cards : sequence of dict
        Per variant: ``name``, ``file``, ``png`` (bytes), ``error_file``, ``error_png`` (bytes),
        ``caption`` (str). Names and captions are escaped here.
    figures : sequence of (caption, file name, png bytes)
        Embedded figures.
    notes : sequence of str
        Paragraphs under the table (escaped here).

    Returns
    -------
    str
        A complete HTML document with every image embedded as a data URI.
    """
    prov = "".join(f"<dt>{esc(k)}</dt><dd>{esc(v)}</dd>" for k, v in provenance.items())
    figure_html = "".join(
        f'<figure><img class="figure" src="{data_uri(png)}" alt="{esc(cap)}" data-file="{esc(fname)}">'
        f"<figcaption>{esc(cap)} (<code>{esc(fname)}</code>)</figcaption></figure>"
        for cap, fname, png in figures
    )
    card_html = "".join(
        '<div class="card">'
        f'<div class="name">{esc(c["name"])}</div>'
        f'<img src="{data_uri(c["png"])}" alt="render of {esc(c["name"])}" data-file="{esc(c["file"])}">'
        f'<img src="{data_uri(c["error_png"])}" alt="error map of {esc(c["name"])}" '
        f'data-file="{esc(c["error_file"])}">'
        f'<div>{esc(c["caption"])}</div></div>'
        for c in cards
    )
    note_html = "".join(f"<p>{esc(n)}</p>" for n in notes)
    return (
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
        f"<title>raylab: {esc(title)}</title><style>{_STYLE}</style></head><body>"
        f"<h1>{esc(title)}</h1><p class=\"question\">{esc(question)}</p>"
        f"<h2>Error against time, and figures</h2>{figure_html}"
        f"<h2>Results</h2>{table}{note_html}"
        f"<h2>Images and error maps</h2><div class=\"grid\">{card_html}</div>"
        f"<h2>Provenance</h2><dl class=\"prov\">{prov}</dl>"
        "</body></html>\n"
    )


def index_html(entries: Sequence[dict[str, str]], *, title: str = "raylab results") -> str:
    """An index page: one link per report.

    Parameters
    ----------
    entries : sequence of dict
        ``name``, ``question``, ``href`` (relative link), ``run_id``, ``created``; all escaped here.
    title : str
        Page title.

    Returns
    -------
    str
        A complete HTML document.
    """
    items = "".join(
        f'<li><a href="{esc(e["href"])}">{esc(e["name"])}</a> <code>{esc(e["run_id"])}</code> '
        f'{esc(e.get("created", ""))}<br>{esc(e.get("question", ""))}</li>'
        for e in entries
    )
    return (
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
        f"<title>{esc(title)}</title><style>{_STYLE}</style></head><body>"
        f"<h1>{esc(title)}</h1><ul>{items}</ul></body></html>\n"
    )
