"""``results/index.html``: the latest run of every experiment, with its answer beside it.

The latest run of an experiment is the one with the newest ``provenance.json`` ``created_at``
(ISO 8601), or, without one, the newest ``table.json`` modification time. Links are relative to
the index's folder.
"""

from __future__ import annotations

import os
from datetime import datetime, timezone
from pathlib import Path

from raylab.report.html import document, esc
from raylab.report.run import RunFormatError, check_table, read_json

__all__ = ["find_runs", "latest_runs", "write_index"]


def find_runs(root: str | os.PathLike) -> list[Path]:
    """Run folders at or below ``root`` (folders holding ``config.resolved.json`` and ``table.json``),
    sorted; ``[root]`` if ``root`` itself is one."""
    root = Path(root)
    if (root / "config.resolved.json").is_file() and (root / "table.json").is_file():
        return [root]
    return sorted(p.parent for p in root.rglob("config.resolved.json") if (p.parent / "table.json").is_file())


def _created(run_dir: Path) -> datetime:
    try:
        text = read_json(run_dir / "provenance.json").get("created_at", "")
        stamp = datetime.fromisoformat(str(text))
        return stamp if stamp.tzinfo else stamp.replace(tzinfo=timezone.utc)
    except (OSError, ValueError, AttributeError, TypeError):
        return datetime.fromtimestamp((run_dir / "table.json").stat().st_mtime, tz=timezone.utc)


def _experiment(run_dir: Path) -> str:
    try:
        return str(read_json(run_dir / "table.json").get("experiment") or run_dir.parent.name)
    except (OSError, ValueError, AttributeError):
        return run_dir.parent.name


def latest_runs(root: str | os.PathLike) -> list[Path]:
    """The newest run folder of each experiment under ``root``, sorted by experiment name."""
    newest: dict[str, tuple[datetime, Path]] = {}
    for run_dir in find_runs(root):
        name, when = _experiment(run_dir), _created(run_dir)
        if name not in newest or (when, str(run_dir)) > (newest[name][0], str(newest[name][1])):
            newest[name] = (when, run_dir)
    return [newest[k][1] for k in sorted(newest)]


def _entry(root: Path, run_dir: Path) -> str:
    table = read_json(run_dir / "table.json")
    name = str(table.get("experiment") or run_dir.parent.name) if isinstance(table, dict) else run_dir.parent.name
    target = run_dir / "report.html" if (run_dir / "report.html").is_file() else run_dir / "table.csv"
    href = os.path.relpath(target, root).replace(os.sep, "/")
    csv = os.path.relpath(run_dir / "table.csv", root).replace(os.sep, "/")
    when = _created(run_dir).astimezone(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    try:
        check_table(run_dir, table)
        answer = f'<div class="answer"><span class="label">Answer</span>{esc(table["answer"])}</div>'
    except RunFormatError as exc:
        answer = f'<p class="warning">{esc(exc)}</p>'
    question = table.get("question", "") if isinstance(table, dict) else ""
    links = [f'<a href="{esc(href)}">{"report" if target.name == "report.html" else "table.csv"}</a>']
    if target.name == "report.html" and (run_dir / "table.csv").is_file():
        links.append(f'<a href="{esc(csv)}">table.csv</a>')
    return (f'<div class="entry"><h2><a href="{esc(href)}">{esc(name)}</a></h2>'
            f'<p class="question">{esc(question)}</p>{answer}'
            f'<div class="meta">run <code>{esc(run_dir.name)}</code> · {esc(when)} · {" · ".join(links)}</div>'
            "</div>")


def write_index(root: str | os.PathLike, run_dirs=None) -> Path:
    """Write ``root/index.html``: one entry per run folder (question, answer, run id, date, links).

    ``run_dirs=None`` lists :func:`latest_runs` of ``root``; a run folder whose table lacks the
    keys of docs/results.md is listed with that error instead of an answer.
    """
    from raylab import output

    root = Path(root)
    runs = latest_runs(root) if run_dirs is None else [Path(r) for r in run_dirs]
    entries = "".join(_entry(root, r) for r in runs) or "<p>No run folder found.</p>"
    body = (f"<h1>raylab results</h1><p class=\"question\">The latest run of each experiment under this folder: "
            f"its question and the answer it measured. {len(runs)} experiment(s).</p>{entries}")
    root.mkdir(parents=True, exist_ok=True)
    return output.write_text(root / "index.html", document("raylab results", body))
