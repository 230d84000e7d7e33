"""Reports derived from a run folder's files alone: ``report.html`` plus figures as PNG.

A run folder (written by :mod:`raylab.experiment`) holds ``config.resolved.json``,
``provenance.json``, ``table.json`` and per variant ``<stem>.png`` and
``<stem>.error.png``. :func:`write_report` reads those files only (never the configs or
the renderer), so a report can be rebuilt at any time with ``raylab report RUN_DIR``.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from raylab.report import figures as _figures
from raylab.report import html as _html

__all__ = ["error_metric", "find_runs", "metric_label", "write_index", "write_report"]

#: Error metric for the error-against-time plot, in order of preference.
PREFERRED_ERROR_METRICS = ("flip", "rmse")


def _read_json(path: Path) -> Any:
    return json.loads(path.read_text(encoding="utf-8"))


def _float(value: Any) -> float:
    """Table value -> float; non-finite values are stored as the strings 'inf', '-inf', 'nan'."""
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def _fmt(value: Any) -> str:
    if isinstance(value, bool):
        return "yes" if value else ""
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def error_metric(table: dict[str, Any]) -> str | None:
    """The metric drawn against time: ``flip`` if measured, else ``rmse``, else any lower-is-better one.

    Parameters
    ----------
    table : dict
        Contents of ``table.json``.

    Returns
    -------
    str or None
        With an ``experiment.mask`` the masked column of that metric (``flip_masked``...):
        the mask says where the question lies. None when every measured metric is
        higher-is-better (PSNR only).
    """
    measured = list(table.get("masked_metrics") or []) + list(table.get("metrics", []))
    suffix = _masked_suffix(table)
    for name in PREFERRED_ERROR_METRICS:
        for column in ([name + suffix] if suffix else []) + [name]:
            if column in measured:
                return column
    lower = table.get("lower_is_better", {})
    return next((m for m in measured if lower.get(m, True)), None)


def _masked_suffix(table: dict[str, Any]) -> str | None:
    """The masked columns' suffix, None for a run without ``experiment.mask``."""
    mask = table.get("mask")
    return str(mask.get("suffix", "_masked")) if isinstance(mask, dict) else None


def metric_label(table: dict[str, Any], column: str) -> str:
    """A metric column's name, saying over which pixels it is taken.

    Parameters
    ----------
    table : dict
        Contents of ``table.json``.
    column : str
        A metric column (``rmse``, ``rmse_masked``...).

    Returns
    -------
    str
        ``"rmse_masked (pixels that see ball)"`` (in the variant or its reference), or
        ``"rmse (whole frame)"`` when the run has a mask, else ``column`` itself.
    """
    mask = table.get("mask")
    if not isinstance(mask, dict):
        return column
    if column in (table.get("masked_metrics") or []):
        names = " or ".join(map(str, mask.get("objects", [])))
        return f"{column} (pixels that see {names})"
    return f"{column} (whole frame)"


def find_runs(root: str | os.PathLike) -> list[Path]:
    """Run folders at or below ``root`` (folders holding ``config.resolved.json`` and ``table.json``).

    Parameters
    ----------
    root : path-like

    Returns
    -------
    list of pathlib.Path
        Sorted; ``[root]`` if ``root`` itself is a run folder.
    """
    root = Path(root)
    if (root / "config.resolved.json").is_file() and (root / "table.json").is_file():
        return [root]
    return sorted(p.parent for p in root.rglob("config.resolved.json") if (p.parent / "table.json").is_file())


def write_report(run_dir: str | os.PathLike) -> Path:
    """Write ``report.html`` and ``figures/{pareto,grid,table,stages}.png`` of one run folder.

    Parameters
    ----------
    run_dir : path-like
        A run folder of :func:`raylab.experiment.run_experiment`.

    Returns
    -------
    pathlib.Path
        The HTML file. It embeds every image as a base64 data URI and opens offline.

    Notes
    -----
    The Pareto front is the set of variants not dominated in (median time, error), lower
    being better for both; the error is FLIP's mean if measured, else RMSE (see
    :func:`error_metric`). Every name and value taken from the run files is HTML-escaped.
    """
    from raylab import output

    run_dir = Path(run_dir)
    table = _read_json(run_dir / "table.json")
    provenance = _read_json(run_dir / "provenance.json")
    resolved = _read_json(run_dir / "config.resolved.json")
    rows = table["rows"]
    metric_names = list(table["metrics"]) + list(table.get("masked_metrics") or [])
    name = str(table.get("experiment", run_dir.parent.name))
    question = str(table.get("question", ""))
    reference = table.get("reference")
    figures_dir = run_dir / "figures"
    figures_dir.mkdir(exist_ok=True)

    # Analyses first: a failing analysis is an error and stops the report before anything else.
    exp = resolved.get("experiment", {})
    analysis_figures: list[tuple[str, str, bytes]] = []
    for i, entry in enumerate(exp.get("analysis", [])):
        kind = entry.get("type") if isinstance(entry, dict) else entry
        if kind not in _ANALYSIS_FIGURES:
            raise ValueError(f"{run_dir}: analysis {i} has unknown type {kind!r}; known: {sorted(_ANALYSIS_FIGURES)}")
        try:
            png_bytes, caption, data = _ANALYSIS_FIGURES[kind](run_dir, resolved, table, entry, name)
        except Exception as exc:  # a failing analysis is an error: say which one
            raise RuntimeError(f"{run_dir}: analysis {i} ({kind}) failed: {exc}") from exc
        fname = f"figures/{kind}_{i}.png"
        output.write_bytes(run_dir / fname, png_bytes)
        output.write_json(run_dir / f"figures/{kind}_{i}.json", _json_safe({"analysis": entry, "data": data}))
        analysis_figures.append((caption, fname, png_bytes))

    names = [str(r["variant"]) for r in rows]
    is_ref = [bool(r.get("is_reference", r["variant"] == reference)) for r in rows]
    per_group = bool(table.get("reference_per"))
    times = np.array([_float(r["seconds_median"]) for r in rows])
    err_name = error_metric(table)
    errors = np.array([_float(r[err_name]) for r in rows]) if err_name else np.full(len(rows), np.nan)
    front = _figures.pareto_front(times, errors) if err_name else np.zeros(len(rows), bool)

    stage_cols = sorted({k for r in rows for k in r if k.startswith("seconds.")})
    ray_cols = sorted({k for r in rows for k in r if k.startswith("rays.")})
    extra_cols = ["mask_pixels"] if any("mask_pixels" in r for r in rows) else []
    columns = ["variant", *(["reference"] if per_group else []), *metric_names, *extra_cols, "seconds_median",
               *stage_cols, *ray_cols, "pareto"]
    body = [
        [_fmt(r.get(c, "")) for c in columns[:-1]] + ["yes" if front[i] else ""]
        for i, r in enumerate(rows)
    ]
    classes = [" ".join(c for c, on in (("reference", is_ref[i]), ("pareto", front[i])) if on)
               for i, r in enumerate(rows)]

    png = {r["stem"]: (run_dir / f"{r['stem']}.png").read_bytes() for r in rows}
    err_png = {r["stem"]: (run_dir / f"{r['stem']}.error.png").read_bytes() for r in rows}
    captions, short = [], []
    for i, r in enumerate(rows):
        bits = [f"{m} = {_fmt(_float(r[m]))}" for m in metric_names]
        bits.append(f"{_fmt(times[i])} s")
        brief = ([f"{err_name} = {_fmt(errors[i])}"] if err_name else []) + [f"{_fmt(times[i])} s"]
        if is_ref[i]:
            bits.insert(0, "reference")
            brief.insert(0, "reference")
        elif per_group:
            bits.insert(0, f"against {r.get('reference', reference)}")
        captions.append(", ".join(bits))
        short.append(", ".join(brief))

    figure_list: list[tuple[str, str, bytes]] = []
    if err_name:
        pareto = _figures.pareto_png(names, times, errors, error_label=metric_label(table, err_name),
                                     reference=[n for n, r in zip(names, is_ref) if r], title=name)
        output.write_bytes(figures_dir / "pareto.png", pareto)
        figure_list.append((f"{metric_label(table, err_name)} against median render time; red: Pareto front",
                            "figures/pareto.png", pareto))
    grid = _figures.image_grid_png(
        names,
        [_figures.read_png(run_dir / f"{r['stem']}.png") for r in rows],
        [_figures.read_png(run_dir / f"{r['stem']}.error.png") for r in rows],
        captions=short,
    )
    output.write_bytes(figures_dir / "grid.png", grid)
    n_fig_cols = 1 + int(per_group) + len(metric_names) + len(extra_cols) + 1
    table_fig = _figures.table_png(
        [*columns[:n_fig_cols], "pareto"], [[*row[:n_fig_cols], row[-1]] for row in body], title=name
    )
    output.write_bytes(figures_dir / "table.png", table_fig)
    stage_names = [c.removeprefix("seconds.") for c in stage_cols if c != "seconds.total"]
    stages_fig = None
    if stage_names:
        stage_values = np.array([[_float(r.get(f"seconds.{s}", 0.0)) for s in stage_names] for r in rows])
        stages_fig = _figures.stage_times_png(names, stage_names, np.nan_to_num(stage_values), title=name)
        output.write_bytes(figures_dir / "stages.png", stages_fig)

    packages = provenance.get("packages", {})
    prov = {
        "run id": run_dir.name,
        "config hash": provenance.get("config_hash", ""),
        "git commit": provenance.get("git_commit", ""),
        "created": provenance.get("created_at", ""),
        "machine": f"{provenance.get('machine', {}).get('cpu_count', '?')} cores, "
                   f"{provenance.get('platform', '')}",
        "threads": provenance.get("threads", resolved.get("threads", "")),
        "python": provenance.get("python", ""),
        "packages": ", ".join(f"{k} {v}" for k, v in sorted(packages.items())),
        "timing": f"median of {exp.get('repeats', '?')} renders after {exp.get('warmup', '?')} warm-up",
        "experiment file": provenance.get("experiment_file", ""),
        "scene file": provenance.get("scene_file", ""),
    }
    ref_text = (f"one reference per level of {', '.join(map(str, table['reference_per']))} "
                f"(the variant with {reference}'s other levels; column 'reference')" if per_group else str(reference))
    notes = [
        f"Reference: {ref_text}. Metrics in linear RGB against the reference "
        f"(PSNR data range {exp.get('data_range', '?')}); CIEDE2000 and FLIP on the images clipped to "
        "[0, 1] as an sRGB display shows them. Error maps: FLIP per pixel, magma colour map, 0 (black) "
        "to 1 (white).",
    ]
    mask = table.get("mask")
    if isinstance(mask, dict):
        objects = ", ".join(map(str, mask.get("objects", [])))
        notes.append(f"Masked metrics (columns ending in {_masked_suffix(table)}): the same metrics over the "
                     f"pixels where the variant or its reference sees {objects} (column mask_pixels counts "
                     "them); the other metric columns are over the whole frame. FLIP's masked score is the "
                     "mean over the mask of the FLIP map of the full images. Per-pixel object indices are "
                     "in <variant>.object_id.npy.")
    if err_name:
        notes.append(f"Pareto front: variants that no other variant beats in both median time and "
                     f"{metric_label(table, err_name)}.")
    cards = [
        {"name": r["variant"], "file": f"{r['stem']}.png", "png": png[r["stem"]],
         "error_file": f"{r['stem']}.error.png", "error_png": err_png[r["stem"]], "caption": captions[i]}
        for i, r in enumerate(rows)
    ]
    figure_list.append(("variants (top) and FLIP error maps (below)", "figures/grid.png", grid))
    figure_list.extend(analysis_figures)
    if stages_fig is not None:
        figure_list.append(("median seconds per render stage", "figures/stages.png", stages_fig))
    figure_list.append(("results table", "figures/table.png", table_fig))
    page = _html.report_html(
        title=name, question=question, provenance={k: str(v) for k, v in prov.items()},
        table=_html.table_html(columns, body, row_classes=classes), cards=cards,
        figures=figure_list, notes=notes,
    )
    return output.write_text(run_dir / "report.html", page)


def _json_safe(obj: Any) -> Any:
    from raylab.output import json_safe

    return json_safe(obj)


def _scanline_figure(run_dir: Path, resolved: dict, table: dict, entry: dict, title: str):
    """The ``scanline_profile`` analysis from the variants' stored linear images."""
    from raylab.analysis import scanline_profile

    stems = {v["name"]: v["stem"] for v in resolved["variants"]}
    series, row, data = [], 0, {}
    for vname in entry["variants"]:
        image = np.load(run_dir / f"{stems[vname]}.npy", allow_pickle=False)
        row = min(image.shape[0] - 1, math.floor(entry["row_fraction"] * image.shape[0]))  # 0.5 -> H // 2
        x, intensity, derivative = scanline_profile(image, row, channel=entry["channel"])
        series.append((vname, x, intensity, derivative))
        data[vname] = {"intensity": intensity, "derivative": derivative}
    png_bytes = _figures.scanline_png(series, row=row, channel=entry["channel"], reference=table.get("reference"),
                                      title=title, log_y=entry.get("log_y", False))
    caption = (f"scanline profile of row {row} ({entry['channel']}, linear{', log axis' if entry.get('log_y') else ''}) "
               "and its derivative (steps to and from the background are clipped)")
    scenes = {v["name"]: v.get("scene", {}) for v in resolved["variants"]}
    if any(o.get("shading") == "gouraud" for n in entry["variants"] for o in scenes[n].get("objects", [])
           if isinstance(o, dict)):
        caption += ": Gouraud's Mach bands show as jumps of the derivative at facet edges"
    return png_bytes, caption, {"row": row, "series": data}


def _level_value(level: str) -> float:
    try:
        return float(level)
    except ValueError:
        return math.nan


def _sweep_figure(run_dir: Path, resolved: dict, table: dict, entry: dict, title: str):
    """The ``sweep`` analysis: a metric and the time against one grid axis, one line per other levels."""
    rows = table["rows"]
    x_axis = entry["x"]
    metric = entry.get("metric") or error_metric(table)
    if metric is None:
        raise ValueError("no lower-is-better metric measured to sweep")
    axes = [a for a in table.get("axes", []) if a != x_axis]
    grid_rows = [r for r in rows if x_axis in (r.get("levels") or {})]
    if not grid_rows:
        raise ValueError(f"no variant has a level on axis {x_axis!r}")
    x_levels: list[str] = []
    for v in resolved["variants"]:  # config order
        level = (v.get("levels") or {}).get(x_axis)
        if level is not None and level not in x_levels:
            x_levels.append(level)
    numeric = all(math.isfinite(_level_value(lv)) for lv in x_levels)
    positions = {lv: (_level_value(lv) if numeric else float(i)) for i, lv in enumerate(x_levels)}
    stage = entry.get("stage")
    time_col = f"seconds.{stage}" if stage else "seconds_median"
    if stage and not any(time_col in r for r in rows):
        stages = sorted(c.removeprefix("seconds.") for r in rows for c in r if c.startswith("seconds."))
        raise ValueError(f"no render stage {stage!r} in the statistics; stages: {sorted(set(stages))}")
    seconds = {r["variant"]: _float(r.get(time_col)) for r in rows}
    series: dict[str, dict[str, list]] = {}
    for r in grid_rows:
        key = ",".join(f"{a}={r['levels'][a]}" for a in axes if a in r["levels"]) or metric
        s = series.setdefault(key, {"level": [], "x": [], "metric": [], "seconds": [], "time_ratio": []})
        ref_time = seconds.get(r.get("reference", table.get("reference")), math.nan)
        s["level"].append(r["levels"][x_axis])
        s["x"].append(positions[r["levels"][x_axis]])
        s["metric"].append(_float(r[metric]))
        s["seconds"].append(seconds[r["variant"]])
        s["time_ratio"].append(seconds[r["variant"]] / ref_time if ref_time > 0 else math.nan)
    slopes = {}
    if entry.get("fit_slope"):
        if not numeric:
            raise ValueError(f"fit_slope needs numeric levels on axis {x_axis!r}, got {x_levels}")
        for key, s in series.items():
            x = np.asarray(s["x"], float)
            y = np.asarray(s["metric"], float)
            ok = (x > 0) & (y > 0) & np.isfinite(y)
            if ok.sum() >= 2:
                slopes[key] = float(np.polyfit(np.log(x[ok]), np.log(y[ok]), 1)[0])
    png_bytes = _figures.sweep_png(series, x_label=x_axis, metric=metric, tick_labels=None if numeric else x_levels,
                                   log_x=entry.get("log_x", False), log_y=entry.get("log_y", True),
                                   time=entry.get("time", "ratio"), slopes=slopes, title=title,
                                   time_label=f"{stage} stage" if stage else "render")
    what = f"median time of the {stage} stage" if stage else "median render time"
    caption = f"{metric} (top) and {what} (bottom) against {x_axis}, one line per {', '.join(axes) or 'run'}"
    if entry.get("time", "ratio") == "ratio":
        caption += "; time as a ratio to the time of the variant's reference"
    if slopes:
        caption += "; fitted log-log slopes: " + ", ".join(f"{k}: {v:.3g}" for k, v in slopes.items())
    median_ratio = {k: float(np.nanmedian(s["time_ratio"])) for k, s in series.items()
                    if np.isfinite(s["time_ratio"]).any()}
    if median_ratio and entry.get("time", "ratio") == "ratio":
        caption += ("; median over the levels of the time ratio to the reference: "
                    + ", ".join(f"{k}: {v:.3g}" for k, v in median_ratio.items()))
    caption += ". Zero errors (the references) are not drawn on a log axis"
    return png_bytes, caption, {"metric": metric, "series": series, "slopes": slopes, "time_stage": stage,
                                "median_time_ratio": median_ratio}


def _blinn_fit_figure(run_dir: Path, resolved: dict, table: dict, entry: dict, title: str):
    """The ``blinn_fit`` analysis: Blinn-Phong exponent fitted to each Phong exponent and view angle."""
    from raylab.analysis import fit_blinn_exponent

    fits = [[fit_blinn_exponent(n, v, domain=entry["domain"]) for v in entry["view_angles_deg"]]
            for n in entry["phong_exponents"]]
    exponents = np.array([[f.exponent for f in row] for row in fits])
    resid = np.array([[f.residual_rms for f in row] for row in fits])
    resid0 = np.array([[f.residual_rms_unfitted for f in row] for row in fits])
    png_bytes = _figures.blinn_fit_png(entry["phong_exponents"], entry["view_angles_deg"], exponents, resid, resid0,
                                       domain=entry["domain"], title=title)
    parts = []
    for n, row in zip(entry["phong_exponents"], exponents):
        parts.append(f"n = {n:g}: n' = " + ", ".join(f"{e:.4g}" for e in row))
    caption = (f"Blinn-Phong exponent n' fitted by least squares to the Phong lobe (light directions over the "
               f"{entry['domain']}) at view angles {', '.join(f'{v:g}' for v in entry['view_angles_deg'])} degrees: "
               + "; ".join(parts))
    data = {"phong_exponents": entry["phong_exponents"], "view_angles_deg": entry["view_angles_deg"],
            "blinn_exponents": exponents, "residual_rms": resid, "residual_rms_unfitted": resid0}
    return png_bytes, caption, data


def _spot_polar_figure(run_dir: Path, resolved: dict, table: dict, entry: dict, title: str):
    """The ``spot_polar`` analysis: goniometric diagrams of the course's spot."""
    from raylab.analysis import spot_polar_diagram

    gamma = np.linspace(-np.pi, np.pi, 1441)
    values = spot_polar_diagram(np.asarray(entry["exponents"], float), gamma, entry["cutoff_deg"])
    # Half-intensity angle read off each sampled curve (first crossing of 1/2 from the axis).
    half = []
    front = gamma >= 0
    for row in values:
        g, i = gamma[front], row[front]
        below = np.flatnonzero(i < 0.5)
        if below.size == 0 or below[0] == 0:
            half.append(math.nan)
            continue
        k = below[0]
        t = (i[k - 1] - 0.5) / (i[k - 1] - i[k])
        half.append(float(np.degrees(g[k - 1] + t * (g[k] - g[k - 1]))))
    png_bytes = _figures.spot_polar_png(entry["exponents"], gamma, values, half_angles_deg=half,
                                        cutoff_deg=entry["cutoff_deg"], title=title)
    caption = (f"goniometric diagrams of cos^c(gamma) inside a {entry['cutoff_deg']:g} degree cutoff; "
               "half-intensity angles: " + ", ".join(f"c = {c:g}: {h:.3g} deg" for c, h in zip(entry["exponents"], half)))
    return png_bytes, caption, {"exponents": entry["exponents"], "half_intensity_deg": half}


#: analysis type -> figure function(run_dir, resolved, table, entry, title) -> (png, caption, data)
_ANALYSIS_FIGURES = {
    "scanline_profile": _scanline_figure,
    "sweep": _sweep_figure,
    "blinn_fit": _blinn_fit_figure,
    "spot_polar": _spot_polar_figure,
}


def write_index(root: str | os.PathLike, run_dirs) -> Path:
    """Write ``root/index.html`` linking the reports of ``run_dirs`` (relative links).

    Parameters
    ----------
    root : path-like
        Folder of the index; every run folder should lie below it.
    run_dirs : iterable of path-like
        Run folders with a ``report.html``.

    Returns
    -------
    pathlib.Path
        The index file.
    """
    from raylab import output

    root = Path(root)
    entries = []
    for run_dir in run_dirs:
        run_dir = Path(run_dir)
        table = _read_json(run_dir / "table.json")
        try:
            created = _read_json(run_dir / "provenance.json").get("created_at", "")
        except (OSError, ValueError):
            created = ""
        href = os.path.relpath(run_dir / "report.html", root).replace(os.sep, "/")
        entries.append({"name": table.get("experiment", run_dir.parent.name), "question": table.get("question", ""),
                        "href": href, "run_id": run_dir.name, "created": created})
    root.mkdir(parents=True, exist_ok=True)
    return output.write_text(root / "index.html", _html.index_html(entries))
