"""The report page of one run: the answer, then the declared figures, the table and provenance.

Order (docs/results.md): title, question, ``table["answer"]``, a links bar (index, table
files, config, provenance, every figure as PNG and SVG), then ``table["figures"]`` in order
(``front``, ``images``, ``stages``, ``stability``, ``analysis:<i>``), the results table and
provenance. Fronts, groups and "same cost" come from ``table.json``: the page shows them and
computes none.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from raylab.report import figures as F
from raylab.report.html import Cell, document, esc, name_html, table_html
from raylab.output import json_float
from raylab.report.run import SHADING_AND_SHADOW, Run, RunFormatError, fmt, fmt_ms, metric_label

__all__ = ["Built", "build_figures", "write_report"]

#: Figure names a table may declare besides ``analysis:<i>``.
KNOWN_FIGURES = ("front", "images", "stages", "stability")
#: Displayed width of a variant's image: whole-pixel enlargement to at least this many px.
CARD_IMAGE_PX = 176
#: ... and at most this many (larger renders are shown scaled down, linked full size).
CARD_IMAGE_MAX_PX = 320


@dataclass
class Built:
    """One matplotlib figure of the report: its file stem, heading, caption and data."""

    key: str
    stem: str
    heading: str
    fig: Any
    caption: str
    data: dict[str, Any] = field(default_factory=dict)


def _declared(run: Run) -> list[str]:
    names = [str(f) for f in run.table["figures"]]
    for name in names:
        if name in KNOWN_FIGURES:
            continue
        if name.startswith("analysis:") and name.removeprefix("analysis:").isdigit():
            continue
        raise RunFormatError(f"{run.path}: table.json figures has {name!r}; known: {list(KNOWN_FIGURES)} "
                             "and 'analysis:<i>'")
    return names


def _front(run: Run) -> Built:
    metric = run.metric
    if metric is None:
        raise RunFormatError(f"{run.path}: figure 'front' needs an error metric (table.json error_metric is null)")
    groups = []
    for group in run.groups:
        points = []
        for name in group["variants"]:
            r = run.by_name[str(name)]
            points.append(F.FrontPoint(str(name), "reference" if r["is_reference"] else run.short_label(r),
                                       json_float(r["seconds_median"]), json_float(r["seconds_ci_low"]),
                                       json_float(r["seconds_ci_high"]), json_float(r[metric]),
                                       bool(r["is_reference"]), bool(r["on_front"])))
        groups.append((run.group_title(str(group["reference"])), points))
    label = metric_label(run.table, metric)
    fig, notes = F.front_figure(groups, error_label=label)
    per = run.table.get("reference_per") or []
    caption = (f"{label} against the median render time, one panel per reference"
               + (f" (one per {', '.join(map(str, per))})" if per and len(groups) > 1 else "")
               + ": a front is drawn only among the variants measured against the same reference. "
               "The front (filled points joined by a line) holds the variants no other variant of the group "
               "beats in both time and error, with times within noise counted as equal (the runner's "
               "noise-aware front). Bars: 95% confidence interval of the median time. Labels: a variant's "
               "levels that differ within its group.")
    if notes:
        caption += " " + "; ".join(notes) + "."
    split = [run.group_title(str(g["reference"])) for g in run.groups if len(g.get("machines") or []) > 1]
    if split:
        caption += (f" Timed on more than one machine (a group resumed elsewhere), so its times compare "
                    f"machines as well as variants: {_some(split)}.")
    return Built("front", "front", "Error against time", fig, caption)


#: What the stage of the fused pipeline's call means, said under the stage bars and the results table.
FUSED_STAGE_NOTE = (f"Stage '{SHADING_AND_SHADOW}': the fused pipeline's one compiled call, which lights the hits "
                    "and casts their shadow rays in one pass (the two are not timed apart); in its frames "
                    "'shading' and 'shadow' hold only what ran outside that call, and what compares with it is "
                    "another frame's 'shading' plus 'shadow'.")


def _stages(run: Run) -> Built:
    stages = run.stage_names()
    names = [str(r["variant"]) for r in run.rows]
    values = [[max(json_float(r.get(f"seconds.{s}", 0.0)), 0.0) if math.isfinite(json_float(r.get(f"seconds.{s}", 0.0)))
               else 0.0 for s in stages] for r in run.rows]
    machines = [r.get("machine") for r in run.rows]
    fig = F.stages_figure(names, stages, values, [json_float(r["seconds_median"]) for r in run.rows],
                          [json_float(r["seconds_ci_low"]) for r in run.rows],
                          [json_float(r["seconds_ci_high"]) for r in run.rows], machines=machines)
    caption = ("Median wall-clock time of each render stage, stacked per variant (ms); 'other' is the part of the "
               "frame that no stage timed, so the stages add up to the frame. Black tick and whisker: the median "
               "frame time and its 95% confidence interval.")
    if SHADING_AND_SHADOW in stages:
        caption += " " + FUSED_STAGE_NOTE
    if len(set(machines)) > 1:
        caption += (" One panel per machine that timed variants, each with its own time axis: times of "
                    "different machines are not comparable.")
    return Built("stages", "stages", "Where the time goes", fig, caption)


def _analysis_heading(entry: dict[str, Any], run: Run) -> str:
    kind = entry.get("type")
    if kind == "sweep":
        metric = entry.get("metric") or run.metric or "error"
        return f"{metric} against {entry.get('x_label') or entry.get('x')}"
    return {"scanline_profile": "Scanline profile", "blinn_fit": "Blinn-Phong exponent fitted to Phong",
            "spot_polar": "Goniometric diagrams of the spot", "albedo": "Directional albedo of each model",
            "lobes": "Lobes in the plane of incidence", "reciprocity": "Reciprocity",
            "ggx_fit": "The classic models fitted to GGX"}.get(kind, str(kind))


def build_figures(run: Run) -> dict[str, Built]:
    """The matplotlib figures the table declares (``front``, ``stages``, ``analysis:<i>``), in order."""
    from raylab.report.analyses import run_analysis

    built: dict[str, Built] = {}
    for name in _declared(run):
        if name == "front":
            built[name] = _front(run)
        elif name == "stages":
            built[name] = _stages(run)
        elif name.startswith("analysis:"):
            i = int(name.removeprefix("analysis:"))
            result = run_analysis(run, i)
            entry = run.analyses[i] if isinstance(run.analyses[i], dict) else {"type": run.analyses[i]}
            built[name] = Built(name, f"{entry['type']}_{i}", _analysis_heading(entry, run), result.fig,
                                result.caption, result.data)
    return built


# ---------------------------------------------------------------------------- sections


def _figure_section(b: Built, png: str, svg: str) -> str:
    width, height = (round(v * F.DPI) for v in b.fig.get_size_inches())
    return (f'<section id="{esc(b.stem)}"><h2>{esc(b.heading)}</h2><figure>'
            f'<a href="figures/{esc(svg)}"><img class="figure" src="figures/{esc(png)}" width="{width}" '
            f'height="{height}" alt="{esc(b.heading)}"></a>'
            f"<figcaption>{esc(b.caption)} Files: <a href=\"figures/{esc(png)}\">PNG</a>, "
            f"<a href=\"figures/{esc(svg)}\">SVG</a>.</figcaption></figure></section>")


def _image_size(run: Run, stem: str) -> tuple[int, int]:
    from PIL import Image

    with Image.open(run.path / f"{stem}.png") as image:
        return image.size


def _display(w: int, h: int) -> tuple[int, int]:
    if w >= CARD_IMAGE_MAX_PX:
        return CARD_IMAGE_MAX_PX, max(1, round(h * CARD_IMAGE_MAX_PX / w))
    k = max(1, math.ceil(CARD_IMAGE_PX / w))
    while k > 1 and w * k > CARD_IMAGE_MAX_PX:
        k -= 1
    return w * k, h * k


def _card(run: Run, row: dict[str, Any]) -> str:
    stem = str(row["stem"])
    w, h = _display(*_image_size(run, stem))
    metric = run.metric
    bits = []
    if row["is_reference"]:
        bits.append("reference")
    if metric:
        bits.append(f"{metric} = {fmt(json_float(row[metric]))}")
    bits.append(f"{fmt_ms(row['seconds_median'])} ms ({fmt_ms(row['seconds_ci_low'])}–"
                f"{fmt_ms(row['seconds_ci_high'])})")
    if row["on_front"] and not row["is_reference"]:
        bits.append("on the front")
    name = str(row["variant"])
    cls = "card reference" if row["is_reference"] else "card"
    error_map = ("" if row["is_reference"] else  # a reference's map is 0 everywhere: not shown
                 f'<a href="{esc(stem)}.error.png"><img src="{esc(stem)}.error.png" width="{w}" height="{h}" '
                 f'alt="FLIP error map of {esc(name)}"></a>')
    return (f'<div class="{cls}" style="width: {(2 * w + 6 if error_map else w) + 18}px">'
            f'<div class="vname">{name_html(name)}</div><div class="pair">'
            f'<a href="{esc(stem)}.png"><img src="{esc(stem)}.png" width="{w}" height="{h}" '
            f'alt="render of {esc(name)}"></a>{error_map}</div>'
            f'<div class="cap">{esc(", ".join(bits))}</div></div>')


def _images_section(run: Run) -> str:
    parts = []
    several = len(run.groups) > 1
    for group in run.groups:
        ref = str(group["reference"])
        cards = "".join(_card(run, run.by_name[str(v)]) for v in group["variants"])
        if several:
            parts.append(f'<div class="group"><h3>{esc(run.group_title(ref))}</h3><div class="cards">{cards}</div></div>')
        else:
            parts.append(f'<div class="cards">{cards}</div>')
    body = f'<div class="groups">{"".join(parts)}</div>' if several else "".join(parts)
    return ('<section id="images"><h2>Images and error maps</h2>'
            '<p class="caption">Each variant\'s render (sRGB) and its FLIP error map against its reference '
            "(magma colour map: black 0 to white 1; a reference has none, its error is 0), shown enlarged by "
            "whole pixels; click for the file. "
            "Caption: the error metric, the median time and its 95% interval. "
            + ("One box per reference group, its reference first (blue frame)." if several else "")
            + "</p>" + body + "</section>")


def _stability_section(run: Run) -> str:
    rays = []
    for r in run.rows:
        rays.extend(k for k in r if k.startswith("rays.") and k not in rays)
    columns = [Cell("variant", "name"), *[f"{k.removeprefix('rays.')} rays" for k in rays],
               "NaN/Inf pixels (must be 0)", "depth-limit fallbacks", "total internal reflections",
               "Fresnel branches cut", "inconsistent media (should be 0)",
               Cell("plan: terms and lights evaluated or skipped", "text")]
    body, bad = [], []
    for r in run.rows:
        nonfinite = int(json_float(r["nonfinite_pixels"])) if math.isfinite(json_float(r["nonfinite_pixels"])) else -1
        if nonfinite != 0:
            bad.append(str(r["variant"]))
        body.append([Cell(name_html(r["variant"]), "name", raw=True), *[fmt(r.get(k, "")) for k in rays],
                     Cell(fmt(r["nonfinite_pixels"]), "bad" if nonfinite != 0 else ""),
                     fmt(r["depth_limit_fallbacks"]), fmt(r["total_internal_reflections"]),
                     fmt(r["fresnel_branches_cut"]),
                     Cell(fmt(r["inconsistent_media"]), "bad" if _inconsistent(r) else ""),
                     Cell(r["plan"], "text plan")])
    warn = (f'<p class="warning">{len(bad)} variant(s) have NaN or infinite pixels: '
            f'{esc(", ".join(bad))}.</p>' if bad else "") + _inconsistent_warning(run)
    return ('<section id="stability"><h2>What was simulated, and how stable it was</h2>' + warn
            + table_html(columns, body, table_id="stability-table")
            + '<p class="caption">Rays per kind of the last timed render; the planner\'s summary of what it '
              "evaluated; NaN/Inf pixels must be 0 (highlighted otherwise); depth-limit fallbacks: rays that "
              "reached the recursion limit; total internal reflections counted at dielectric interfaces; "
              "Fresnel branches cut: Fresnel hits that followed only their stronger branch, the weaker one "
              "(weight below the bound of the ray tree) stood in for, not traced; inconsistent media: glass "
              "crossings that contradict the ray's medium stack and rays leaving the scene still inside glass, "
              "the mark of coincident or overlapping glass surfaces, whose images are dimmed where it happens "
              "(highlighted when above 0).</p>"
              "</section>")


def _inconsistent(row: dict[str, Any]) -> bool:
    """Whether a row's render counted inconsistent medium events (its glass may be dimmed)."""
    return json_float(row.get("inconsistent_media")) > 0


def _inconsistent_warning(run: Run) -> str:
    """The warning line naming the variants whose glass coincident surfaces dimmed (docs/optics.md)."""
    named = [f'{r["variant"]} ({fmt(r["inconsistent_media"])})' for r in run.rows if _inconsistent(r)]
    return (f'<p class="warning">Coincident or overlapping glass surfaces in {len(named)} variant(s), '
            f'inconsistent medium events: {esc(", ".join(named))}. Their glass images are dimmed where a ray\'s '
            "medium stack missed a crossing (see the stability table).</p>" if named else "")


def _results_section(run: Run) -> tuple[str, list[str]]:
    metric = run.metric
    stages = run.stage_names()
    metric_cols = run.metric_names
    extra = ["mask_pixels"] if any("mask_pixels" in r for r in run.rows) else []
    columns = [Cell("variant", "name"), Cell("group (reference)", "text"), "on its group's front",
               Cell("≈ same cost as", "text"),
               *[Cell(m + (" (error metric)" if m == metric else "")) for m in metric_cols],
               *(["mask pixels"] if extra else []), "median time (ms)", "95% CI (ms)", "timed renders",
               "CI within ±5%", "first call (ms)", *[f"{s} (ms)" for s in stages]]
    several = len({r.get("worker") for r in run.rows}) > 1
    if several:
        columns.append(Cell("timed on", "text"))
    body, classes = [], []
    for r in run.rows:
        same = [run.short_label(run.by_name[str(v)]) if str(v) in run.by_name else str(v)
                for v in r["same_cost_as"] or []]
        group = str(r["group"])
        cells = [Cell(name_html(r["variant"]), "name", raw=True),
                 Cell(name_html(run.group_title(group)), "text", raw=True),
                 Cell("● front" if r["on_front"] else "", "front" if r["on_front"] else ""),
                 _same_cell(same),
                 *[fmt(r[m]) for m in metric_cols],
                 *[fmt(r.get(k, "")) for k in extra],
                 fmt_ms(r["seconds_median"]), f"{fmt_ms(r['seconds_ci_low'])}–{fmt_ms(r['seconds_ci_high'])}",
                 fmt(r["seconds_repeats"]),
                 Cell(fmt(bool(r["seconds_converged"])), "" if r["seconds_converged"] else "bad"),
                 fmt_ms(r["first_call_seconds"]),
                 *[fmt_ms(r.get(f"seconds.{s}", math.nan)) for s in stages]]
        if several:
            cells.append(Cell(f"{r.get('worker') or '?'} on {r.get('machine') or '?'}", "text"))
        body.append(cells)
        classes.append(" ".join(c for c, on in (("reference", r["is_reference"]), ("front", r["on_front"])) if on))
    notes = _notes(run)
    html = ('<section id="results"><h2>Results</h2>'
            + table_html(columns, body, row_classes=classes, table_id="results-table")
            + "".join(f'<p class="caption">{esc(n)}</p>' for n in notes) + "</section>")
    return html, notes


def _notes(run: Run) -> list[str]:
    table = run.table
    exp = run.resolved.get("experiment", {})
    per = table.get("reference_per") or []
    reference = table["reference"]
    notes = []
    if per:
        notes.append(f"Reference: one per level of {', '.join(map(str, per))}: the variant with that level and "
                     f"{reference}'s levels on the other axes (column 'group'); explicit variants are measured "
                     f"against {reference}.")
    else:
        notes.append(f"Reference: {reference}.")
    notes.append(f"Metrics in linear RGB against the reference (PSNR data range {exp.get('data_range', '?')}); "
                 "CIEDE2000 and FLIP on the images clipped to [0, 1] as an sRGB display shows them.")
    mask = table.get("mask")
    if isinstance(mask, dict):
        notes.append(f"Masked metrics (columns ending in {mask.get('suffix', '_masked')}): over the pixels where the "
                     f"variant or its reference sees {', '.join(map(str, mask.get('objects', [])))} (column mask "
                     "pixels counts them); the other metric columns are over the whole frame.")
    timing = table["timing"] or {}
    if isinstance(timing, dict) and timing:
        conf = json_float(timing.get("confidence", 0.95))
        notes.append(
            f"Times: {timing.get('method', '?')} timing, after {timing.get('warmup', '?')} warm-up render(s), "
            f"at least {timing.get('min_repeats', '?')} timed renders, more until the {conf:.0%} confidence "
            f"interval of the median is within ±{json_float(timing.get('target_relative_halfwidth', math.nan)):.0%} "
            f"of it or {fmt(timing.get('budget_seconds', '?'))} s per variant are spent. 'First call' is the "
            "warm-up render, with one-time costs (kernel load, BVH build). '≈ same cost as': variants of the "
            "same group whose intervals overlap.")
    if SHADING_AND_SHADOW in run.stage_names():
        notes.append(FUSED_STAGE_NOTE)
    notes.append(_where_timed(run))
    late = [str(r["variant"]) for r in run.rows if not r["seconds_converged"]]
    if late:
        which = (f"all {len(late)} variants" if len(late) == len(run.rows) else
                 f"{len(late)} variant(s): {_some(late)}")
        notes.append(f"The time budget ran out before the interval reached the target for {which} "
                     "(column 'CI within ±5%': their intervals are wider; the load of the machine may have varied).")
    return notes


def _where_timed(run: Run) -> str:
    """Which worker timed each group, on which machine (each group is timed on one worker)."""
    machines = sorted({str(r["machine"]) for r in run.rows if r.get("machine")})
    if not machines:  # a run older than the per-variant record: the provenance's machine
        return "Times: all measured in one process on the machine of the provenance below."
    by_worker: dict[str, list[str]] = {}
    for group in run.groups:
        workers = group.get("workers") or ["?"]
        by_worker.setdefault(", ".join(map(str, workers)), []).append(run.group_title(str(group["reference"])))
    if list(by_worker) == ["in-process"]:
        return f"Times: every group timed in this process, on {machines[0]}."
    where = "; ".join(f"{w}: {_some(groups)}" for w, groups in by_worker.items())
    return (f"Times: each group timed on one worker, interleaved (column 'timed on'); {where}. "
            + (f"Machines: {'; '.join(machines)}: times of different machines are never drawn on one axis."
               if len(machines) > 1 else f"All on one machine: {machines[0]}."))


def _failed_section(run: Run) -> str:
    """The variants that failed with a raylab error: their messages (a rerun retries them)."""
    failed = run.table.get("failed") or []
    if not failed:
        return ""
    body = [[Cell(name_html(f["variant"]), "name", raw=True), Cell(name_html(run.group_title(str(f["group"]))),
                                                                  "text", raw=True),
             Cell(str(f.get("worker") or ""), "text"), Cell(str(f.get("message", "")), "text")] for f in failed]
    columns = [Cell("variant", "name"), Cell("group (reference)", "text"), Cell("worker", "text"),
               Cell("message", "text")]
    return ('<section id="failed"><h2>Variants that failed</h2>'
            f'<p class="warning">{len(failed)} variant(s) failed with an error and have no result; '
            "a rerun of the same command retries them.</p>"
            + table_html(columns, body, table_id="failed-table") + "</section>")


def _some(names: list[str], shown: int = 8) -> str:
    """The first ``shown`` names, then how many more."""
    more = len(names) - shown
    return ", ".join(names[:shown]) + (f" and {more} more" if more > 0 else "")


def _same_cell(labels: list[str]) -> Cell:
    """'≈ same cost as': up to 3 labels, then how many more (all of them in the cell's tooltip)."""
    if len(labels) <= 3:
        return Cell(", ".join(labels), "text")
    shown = esc(", ".join(labels[:3])) + f" and {len(labels) - 3} more"
    return Cell(f'<span title="{esc(", ".join(labels))}">{shown}</span>', "text", raw=True)


def _provenance_section(run: Run) -> str:
    p = run.provenance
    packages = p.get("packages", {})
    machine = p.get("machine", {}) if isinstance(p.get("machine"), dict) else {}
    items = {
        "run id": run.path.name,
        "config hash": p.get("config_hash", ""),
        "git commit": p.get("git_commit", ""),
        "created": p.get("created_at", ""),
        "machine": f"{machine.get('cpu_count', '?')} cores, {machine.get('processor', '')}, {p.get('platform', '')}",
        "threads": p.get("threads", run.resolved.get("threads", "")),
        "python": p.get("python", ""),
        "packages": ", ".join(f"{k} {v}" for k, v in sorted(packages.items())),
        "experiment file": p.get("experiment_file", ""),
        "scene file": p.get("scene_file", ""),
    }
    dl = "".join(f"<dt>{esc(k)}</dt><dd>{esc(v)}</dd>" for k, v in items.items())
    return f'<section id="provenance"><h2>Provenance</h2><dl class="prov">{dl}</dl></section>'


def _links(run: Run, files: list[tuple[str, str, str]]) -> str:
    links = [("../../index.html", "← all experiments")]
    for name in ("table.csv", "table.json", "experiment.toml", "config.resolved.json", "provenance.json"):
        links.append((name, name))
    parts = [f'<a href="{esc(h)}">{esc(t)}</a>' for h, t in links]
    for _key, png, svg in files:
        stem = png.removesuffix(".png")
        parts.append(f'<span>{esc(stem)}: <a href="figures/{esc(png)}">PNG</a> '
                     f'<a href="figures/{esc(svg)}">SVG</a></span>')
    return f'<nav class="links">{"".join(parts)}</nav>'


def write_report(run_dir: str | os.PathLike) -> Path:
    """Write ``report.html`` and ``figures/<name>.png/.svg`` (plus ``.json`` data of analyses).

    Reads the run folder only. Raises :class:`~raylab.report.run.RunFormatError` for a folder
    without the keys of docs/results.md, ValueError/RuntimeError for an unknown or failing
    analysis (before anything is written).
    """
    from raylab import output

    run = Run.load(run_dir)
    declared = _declared(run)
    built = build_figures(run)  # every figure first: a failing one stops the report before any write
    figures_dir = run.path / "figures"
    figures_dir.mkdir(exist_ok=True)
    files, sections = [], {}
    try:
        for key, b in built.items():
            png, svg = F.save(b.fig, figures_dir, b.stem)
            files.append((key, png, svg))
            if b.data:
                output.write_json(figures_dir / f"{b.stem}.json",
                                  output.json_safe({"analysis": run.analyses[int(key.split(':')[1])]
                                                    if key.startswith("analysis:") else key, "data": b.data}))
            sections[key] = _figure_section(b, png, svg)
    finally:
        for b in built.values():
            b.fig.clear()
    answer = str(run.table["answer"] or "")
    bad = [str(r["variant"]) for r in run.rows if json_float(r["nonfinite_pixels"]) != 0]
    head = (_links(run, files) + f"<h1>{esc(run.name)}</h1>"
            f'<p class="question">{esc(run.table["question"])}</p>'
            f'<div class="answer" id="answer"><span class="label">Answer</span>{esc(answer)}</div>'
            + (f'<p class="warning">NaN or infinite pixels in {len(bad)} variant(s): {esc(", ".join(bad))} '
               "(see the stability table).</p>" if bad else "")
            + _inconsistent_warning(run))
    body = [head]
    for key in declared:
        if key == "images":
            body.append(_images_section(run))
        elif key == "stability":
            body.append(_stability_section(run))
        else:
            body.append(sections[key])
    results, _ = _results_section(run)
    body.append(results)
    body.append(_failed_section(run))
    body.append(_provenance_section(run))
    return output.write_text(run.path / "report.html", document(f"raylab: {run.name}", "".join(body)))
