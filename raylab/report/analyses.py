"""The ``experiment.analysis`` figures: sweep, scanline profile, Blinn-Phong fit, spot polar diagram.

Each ``*_analysis(run, entry)`` reads the run folder only (the table and the variants' stored
images) and returns an :class:`Analysis`: the figure, its caption and the data drawn (written as
``figures/analysis_<i>.json``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from raylab.report import figures as F
from raylab.output import json_float
from raylab.report.run import SHADING_AND_SHADOW, Run, stage_seconds

__all__ = ["ANALYSES", "Analysis", "run_analysis"]


@dataclass
class Analysis:
    fig: Any
    caption: str
    data: dict[str, Any] = field(default_factory=dict)


def run_analysis(run: Run, index: int) -> Analysis:
    """The ``index``-th ``experiment.analysis`` entry's figure; an unknown type is a ValueError,
    a failing analysis a RuntimeError naming the run folder and the entry."""
    entries = run.analyses
    if not 0 <= index < len(entries):
        raise ValueError(f"{run.path}: table.json asks for analysis:{index}, but the experiment has "
                         f"{len(entries)} analysis entries")
    entry = entries[index]
    kind = entry.get("type") if isinstance(entry, dict) else entry
    if kind not in ANALYSES:
        raise ValueError(f"{run.path}: analysis {index} has unknown type {kind!r}; known: {sorted(ANALYSES)}")
    try:
        return ANALYSES[kind](run, entry if isinstance(entry, dict) else {"type": kind})
    except Exception as exc:  # a failing analysis is an error: say which one
        raise RuntimeError(f"{run.path}: analysis {index} ({kind}) failed: {exc}") from exc


# ---------------------------------------------------------------------------- sweep


def _positions(run: Run, axis: str, x_values: dict | None) -> tuple[dict[str, float], bool]:
    """Level -> x position: ``x_values`` when given (only those levels), else the levels as
    numbers, else their order (categorical). Returns (positions, categorical)."""
    levels: list[str] = []
    for v in run.resolved.get("variants", []):  # config order
        level = (v.get("levels") or {}).get(axis)
        if level is not None and level not in levels:
            levels.append(str(level))
    if x_values:
        unknown = [k for k in x_values if k not in levels]
        if unknown:
            raise ValueError(f"x_values names levels {unknown} that axis {axis!r} does not have: {levels}")
        return {str(k): float(v) for k, v in x_values.items()}, False
    numbers = [json_float(lv) for lv in levels]
    if all(math.isfinite(n) for n in numbers):
        return dict(zip(levels, numbers)), False
    return {lv: float(i) for i, lv in enumerate(levels)}, True


def sweep_analysis(run: Run, entry: dict[str, Any]) -> Analysis:
    """A metric (top) and the time (bottom) against grid axis ``x``, one coloured line per
    combination of the other axes; ``x_values`` picks levels and places them, ``x_label``
    names the axis. Time as seconds (with the 95% interval of the median) or as a ratio to the
    time of the variant's reference (the interval divided by the reference's median)."""
    x_axis = entry["x"]
    metric = entry.get("metric") or run.metric
    if metric is None:
        raise ValueError("no lower-is-better metric measured to sweep")
    positions, categorical = _positions(run, x_axis, entry.get("x_values"))
    others = [a for a in run.table.get("axes", []) if a != x_axis]
    stage = entry.get("stage")
    if stage and not any(math.isfinite(stage_seconds(r, stage)) for r in run.rows):
        raise ValueError(f"no render stage {stage!r} in the table; stages: {run.stage_names()}")
    time_mode = entry.get("time", "ratio")
    machines = {r.get("machine") for r in run.rows}
    mixed = time_mode == "seconds" and len(machines) > 1
    if mixed:  # seconds of two machines on one axis would compare the machines: each time over its reference's
        time_mode = "ratio"
    series: dict[str, dict[str, list]] = {}
    for r in run.rows:
        level = (r.get("levels") or {}).get(x_axis)
        if level is None or str(level) not in positions:
            continue
        key = ", ".join(f"{a}={r['levels'][a]}" for a in others if a in r["levels"]) or metric
        s = series.setdefault(key, {"level": [], "x": [], "metric": [], "seconds": [], "low": [], "high": [],
                                    "ratio": [], "ratio_low": [], "ratio_high": [], "variant": []})
        ref = run.by_name.get(str(r["reference"]), {})
        ref_t = stage_seconds(ref, stage) if stage else json_float(ref.get("seconds_median"))
        t = stage_seconds(r, stage) if stage else json_float(r.get("seconds_median"))
        lo = json_float(r["seconds_ci_low"]) if not stage else math.nan
        hi = json_float(r["seconds_ci_high"]) if not stage else math.nan
        s["variant"].append(r["variant"])
        s["level"].append(str(level))
        s["x"].append(positions[str(level)])
        s["metric"].append(json_float(r[metric]))
        s["seconds"].append(t)
        s["low"].append(lo)
        s["high"].append(hi)
        for k, v in (("ratio", t), ("ratio_low", lo), ("ratio_high", hi)):
            s[k].append(v / ref_t if ref_t > 0 else math.nan)
    if not series:
        raise ValueError(f"no variant has a level of axis {x_axis!r} among {sorted(positions)}")
    for s in series.values():  # along x
        order = np.argsort(s["x"], kind="stable")
        for k in s:
            s[k] = [s[k][i] for i in order]
    slopes: dict[str, float] = {}
    if entry.get("fit_slope"):
        if categorical:
            raise ValueError(f"fit_slope needs numeric levels (or x_values) on axis {x_axis!r}")
        for key, s in series.items():
            x, y = np.asarray(s["x"], float), np.asarray(s["metric"], float)
            ok = (x > 0) & (y > 0) & np.isfinite(y)
            if ok.sum() >= 2:
                slopes[key] = float(np.polyfit(np.log(x[ok]), np.log(y[ok]), 1)[0])
    x_label = entry.get("x_label") or x_axis
    what = f"{stage} stage" if stage else "render"
    fig, notes = sweep_figure(
        series, x_label=x_label, metric_label=run_metric_label(run, metric), log_x=bool(entry.get("log_x")),
        log_y=bool(entry.get("log_y", True)), time_mode=time_mode, time_label=what, slopes=slopes,
        tick_labels=list(positions) if categorical else None, intervals=not stage)
    time_what = f"median time of the {stage} stage" if stage else "median render time"
    caption = (f"{run_metric_label(run, metric)} (top) and {time_what} (bottom) against {x_label}, "
               f"one line per {', '.join(others) or 'run'}")
    if time_mode == "ratio":
        caption += "; time as a ratio to the time of the variant's reference"
    if mixed:
        caption += (f" (asked for in seconds, but {len(machines)} machines timed these variants: a ratio compares "
                    "two times of one worker, seconds of different machines do not compare)")
    caption += ("; bars: 95% interval of the median time" if not stage else
                "; stage times are medians without an interval")
    if stage == SHADING_AND_SHADOW:
        caption += ("; shading+shadow: the fused pipeline's one call that lights the hits and casts their "
                    "shadow rays, or an unfused frame's shading plus shadow stages")
    if slopes:
        caption += "; fitted log-log slopes: " + ", ".join(f"{k}: {v:.3g}" for k, v in slopes.items())
    if notes:
        caption += "; " + "; ".join(notes)
    return Analysis(fig, caption + ".", {"metric": metric, "x": x_axis, "positions": positions, "series": series,
                                         "slopes": slopes, "time_stage": stage, "time": time_mode})


def run_metric_label(run: Run, column: str) -> str:
    from raylab.report.run import metric_label

    return metric_label(run.table, column)


def sweep_figure(series: dict[str, dict[str, list]], *, x_label: str, metric_label: str, log_x: bool = False,
                 log_y: bool = True, time_mode: str = "ratio", time_label: str = "render",
                 slopes: dict[str, float] | None = None, tick_labels: list[str] | None = None,
                 intervals: bool = True):
    """Two panels sharing x: the metric (points joined, each labelled with its value where it
    fits) and the time with its interval bars. Lines whose metric is zero everywhere (the
    references) are drawn in the time panel only. Returns (fig, caption notes)."""
    from matplotlib.lines import Line2D
    from matplotlib.ticker import FixedLocator

    slopes = slopes or {}
    notes: list[str] = []
    markers = "os^vDP X*<>"
    with F.style():
        fig = F.new_figure(F.WIDE_IN, 6.6)
        top, bottom = fig.subplots(2, 1, sharex=True)
        handles = []
        all_err = []
        zero_lines = []
        value_xy, value_text, value_colour = [], [], []
        for i, (name, s) in enumerate(series.items()):
            colour = F.GROUP_COLOURS[i % len(F.GROUP_COLOURS)]
            marker = markers[i % len(markers)]
            x = np.asarray(s["x"], float)
            y = np.asarray(s["metric"], float)
            label = F.wrap(name, 60) + (f"  (slope {slopes[name]:.2f})" if name in slopes else "")
            if np.all(y[np.isfinite(y)] == 0):
                zero_lines.append(name)
            else:
                shown = np.isfinite(y) & ((y >= 0) if log_y else True)
                top.plot(x[shown], y[shown], marker=marker, markersize=6, linewidth=1.6, color=colour)
                all_err.extend(y[shown].tolist())
                for xv, yv in zip(x[shown], y[shown]):
                    value_xy.append((xv, yv))
                    value_text.append(F.num(yv, 2))
                    value_colour.append(colour)
            tkey = "ratio" if time_mode == "ratio" else "seconds"
            t = np.asarray(s[tkey], float) * (1.0 if time_mode == "ratio" else 1e3)
            if intervals:
                scale = 1.0 if time_mode == "ratio" else 1e3
                lo = np.asarray(s[f"{tkey}_low" if time_mode == "ratio" else "low"], float) * scale
                hi = np.asarray(s[f"{tkey}_high" if time_mode == "ratio" else "high"], float) * scale
                bottom.errorbar(x, t, yerr=[np.maximum(t - lo, 0), np.maximum(hi - t, 0)], marker=marker,
                                markersize=5, linewidth=1.4, color=colour, capsize=3, elinewidth=1.0)
            else:
                bottom.plot(x, t, marker=marker, markersize=5, linewidth=1.4, color=colour)
            handles.append(Line2D([], [], color=colour, marker=marker, linewidth=1.6, label=label))
        if zero_lines:
            notes.append("error 0 everywhere, drawn in the time panel only: " + ", ".join(zero_lines))
        if log_y and all_err:
            positive = [v for v in all_err if v > 0]
            if any(v == 0 for v in all_err):
                note = F.error_scale(top, all_err, log=True)
                notes.append(note)
            elif positive:
                top.set_yscale("log")
                a, b = math.log10(min(positive)), math.log10(max(positive))
                pad = 0.08 * max(b - a, 0.3)
                top.set_ylim(10 ** (a - pad), 10 ** (b + pad))
        elif all_err:
            F.error_scale(top, all_err, log=False)
        if log_x:
            top.set_xscale("log")
        xs = sorted({float(v) for s in series.values() for v in s["x"]})
        if tick_labels is not None:
            bottom.set_xticks(range(len(tick_labels)), [str(t) for t in tick_labels])
        elif len(xs) <= 10 and (not log_x or all(v > 0 for v in xs)):
            bottom.xaxis.set_major_locator(FixedLocator(xs))
        if xs:
            if log_x and xs[0] > 0:
                a, b = math.log10(xs[0]), math.log10(xs[-1])
                pad = 0.05 * max(b - a, 0.3)
                top.set_xlim(10 ** (a - pad), 10 ** (b + pad))
            else:
                pad = 0.05 * max(xs[-1] - xs[0], 1.0 if len(xs) == 1 else 0.0)
                top.set_xlim(xs[0] - pad, xs[-1] + pad)
        times = [v for s in series.values() for v in np.asarray(s["ratio" if time_mode == "ratio" else "seconds"],
                                                                 float) if math.isfinite(v) and v > 0]
        if times and max(times) / min(times) > 10:
            bottom.set_yscale("log")
        if time_mode == "ratio":
            bottom.axhline(1.0, color="black", linewidth=0.8, linestyle=":")
            bottom.set_ylabel(f"median {time_label} time\n/ its reference's")
        else:
            bottom.set_ylabel(f"median {time_label} time (ms)")
        top.set_ylabel(F.wrap(f"{metric_label}, against the reference", 44))
        bottom.set_xlabel(x_label)
        fig.legend(handles=handles, loc="outside upper center", ncols=min(len(handles), 3))
        F.finish(fig)
        if len(value_xy) <= 16:  # more values than that would bury the lines
            F.place(top, value_xy, value_text)
    return fig, [n for n in notes if n]


# ---------------------------------------------------------------------------- scanline


def scanline_analysis(run: Run, entry: dict[str, Any]) -> Analysis:
    """Intensity along one image row and its derivative, from the variants' stored linear
    images; the reference dashed black."""
    from raylab.analysis import scanline_profile

    stems = {v["name"]: v["stem"] for v in run.resolved["variants"]}
    names = entry.get("variants") or list(stems)
    channel = entry.get("channel", "luminance")
    series, row, data = [], 0, {}
    for vname in names:
        image = np.load(run.path / f"{stems[vname]}.npy", allow_pickle=False)
        row = min(image.shape[0] - 1, math.floor(entry.get("row_fraction", 0.5) * image.shape[0]))  # 0.5 -> H // 2
        x, intensity, derivative = scanline_profile(image, row, channel=channel)
        series.append((vname, x, intensity, derivative))
        data[vname] = {"intensity": intensity, "derivative": derivative}
    log_y = bool(entry.get("log_y", False))
    references = {str(r["variant"]) for r in run.rows if r["is_reference"]}
    fig = scanline_figure(series, row=row, channel=channel, references=references, log_y=log_y)
    caption = (f"scanline profile of row {row} ({channel}, linear{', log axis' if log_y else ''}) and its "
               "derivative (steps to and from the background are clipped); references dashed")
    scenes = {v["name"]: v.get("scene", {}) for v in run.resolved["variants"]}
    if any(o.get("shading") == "gouraud" for n in names for o in scenes[n].get("objects", [])
           if isinstance(o, dict)):
        caption += ": Gouraud's Mach bands show as jumps of the derivative at facet edges"
    return Analysis(fig, caption + ".", {"row": row, "series": data})


def scanline_figure(series, *, row: int, channel: str, references=(), log_y: bool = False):
    from matplotlib.lines import Line2D

    with F.style():
        fig = F.new_figure(F.WIDE_IN, 7.4)
        top, bottom = fig.subplots(2, 1, sharex=True)
        handles = []
        dashes = ["--", "-.", ":"]
        for i, (name, x, intensity, derivative) in enumerate(series):
            colour = F.GROUP_COLOURS[i % len(F.GROUP_COLOURS)]
            is_ref = name in references
            style = {"color": "black" if is_ref and len(references) == 1 else colour,
                     "linestyle": dashes[i % 3] if is_ref else "-", "linewidth": 1.6 if is_ref else 1.2}
            top.plot(x, intensity, drawstyle="steps-mid", **style)
            bottom.plot(x, derivative, drawstyle="steps-mid", **style)
            handles.append(Line2D([], [], label=F.wrap(name + (" (reference)" if is_ref else ""), 56), **style))
        if log_y:
            top.set_yscale("log")
        inner = []
        for _, _, intensity, derivative in series:
            lit = np.asarray(intensity, float) > 0
            keep = lit.copy()
            keep[1:] &= lit[:-1]
            keep[:-1] &= lit[1:]
            inner.append(np.asarray(derivative, float)[keep])
        inner = np.concatenate(inner) if inner else np.zeros(0)
        inner = inner[np.isfinite(inner)]
        if inner.size:
            lo, hi = float(inner.min()), float(inner.max())
            pad = 0.1 * max(hi - lo, 1e-12)
            bottom.set_ylim(lo - pad, hi + pad)
        top.set_ylabel(f"linear {channel}")
        bottom.set_ylabel(f"d {channel} / dx\n(per pixel)")
        bottom.set_xlabel(f"pixel column along row {row}")
        fig.legend(handles=handles, loc="outside upper center", ncols=min(len(handles), 2))
        F.finish(fig)
    return fig


# ---------------------------------------------------------------------------- blinn fit


def blinn_fit_analysis(run: Run, entry: dict[str, Any]) -> Analysis:
    """Blinn-Phong exponent fitted to each Phong exponent and view angle, and the residuals."""
    from raylab.analysis import fit_blinn_exponent

    exps = [float(n) for n in entry.get("phong_exponents", [1, 8, 32, 128])]
    views = [float(v) for v in entry.get("view_angles_deg", [0, 30, 60, 80])]
    domain = entry.get("domain", "hemisphere")
    fits = [[fit_blinn_exponent(n, v, domain=domain) for v in views] for n in exps]
    exponents = np.array([[f.exponent for f in row] for row in fits])
    resid = np.array([[f.residual_rms for f in row] for row in fits])
    resid0 = np.array([[f.residual_rms_unfitted for f in row] for row in fits])
    fig = blinn_fit_figure(exps, views, exponents, resid, resid0, domain=domain)
    parts = [f"n = {n:g}: n' = " + ", ".join(f"{e:.4g}" for e in row) for n, row in zip(exps, exponents)]
    caption = (f"Blinn-Phong exponent n' fitted by least squares to the Phong lobe (light directions over the "
               f"{domain}) at view angles {', '.join(f'{v:g}' for v in views)} degrees: " + "; ".join(parts) + ".")
    data = {"phong_exponents": exps, "view_angles_deg": views, "blinn_exponents": exponents,
            "residual_rms": resid, "residual_rms_unfitted": resid0}
    return Analysis(fig, caption, data)


def blinn_fit_figure(phong_exponents, view_angles_deg, blinn_exponents, residual_rms, residual_rms_unfitted, *,
                     domain: str):
    from matplotlib.lines import Line2D

    n = np.asarray(phong_exponents, float)
    views = np.asarray(view_angles_deg, float)
    ratio = np.asarray(blinn_exponents, float) / n[:, None]
    with F.style():
        fig = F.new_figure(F.WIDE_IN, 5.4)
        left, right = fig.subplots(1, 2)
        handles = []
        for i, exponent in enumerate(n):
            colour = F.GROUP_COLOURS[i % len(F.GROUP_COLOURS)]
            marker = "os^vD"[i % 5]
            left.plot(views, ratio[i], marker=marker, color=colour)
            right.plot(views, np.asarray(residual_rms)[i], marker=marker, color=colour)
            right.plot(views, np.asarray(residual_rms_unfitted)[i], marker=marker, color=colour, linestyle=":")
            handles.append(Line2D([], [], color=colour, marker=marker, label=f"Phong n = {exponent:g}"))
        left.axhline(4.0, color="black", linewidth=0.8, linestyle="--")
        handles += [Line2D([], [], color="black", linewidth=0.8, linestyle="--", label="n' = 4n"),
                    Line2D([], [], color="0.3", label="residual with the fitted n'"),
                    Line2D([], [], color="0.3", linestyle=":", label="residual with n' = n")]
        left.set_xlabel("view angle from the normal (degrees)")
        left.set_ylabel("fitted Blinn-Phong exponent n' / Phong n")
        left.set_title(f"best Blinn-Phong exponent ({domain} fit)", loc="left")
        right.set_yscale("log")
        right.set_xlabel("view angle from the normal (degrees)")
        right.set_ylabel("RMS difference of the lobes")
        right.set_title("residual of the fit", loc="left")
        for ax in (left, right):
            ax.xaxis.set_major_locator(_fixed(views))
        fig.legend(handles=handles, loc="outside upper center", ncols=min(len(handles), 4))
        F.finish(fig)
    return fig


def _fixed(values):
    from matplotlib.ticker import FixedLocator

    return FixedLocator(sorted(set(float(v) for v in values)))


# ---------------------------------------------------------------------------- spot


def spot_polar_analysis(run: Run, entry: dict[str, Any]) -> Analysis:
    """Goniometric diagrams of the course's spot ``cos^c(gamma)`` inside the cutoff."""
    from raylab.analysis import spot_polar_diagram

    exps = [float(c) for c in entry.get("exponents", [1, 4, 32])]
    cutoff = float(entry.get("cutoff_deg", 90.0))
    gamma = np.linspace(-np.pi, np.pi, 1441)
    values = spot_polar_diagram(np.asarray(exps, float), gamma, cutoff)
    half = []  # half-intensity angle: first crossing of 1/2 away from the axis, interpolated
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
    fig = spot_polar_figure(exps, gamma, values, half_angles_deg=half, cutoff_deg=cutoff)
    caption = (f"goniometric diagrams of cos^c(gamma) inside a {cutoff:g} degree cutoff, the spot's axis pointing "
               "down; radius: intensity relative to the axis; half-intensity angles: "
               + ", ".join(f"c = {c:g}: {h:.3g} deg" for c, h in zip(exps, half)) + ".")
    return Analysis(fig, caption, {"exponents": exps, "cutoff_deg": cutoff, "half_intensity_deg": half})


def spot_polar_figure(exponents, gamma, values, *, half_angles_deg=None, cutoff_deg: float = 90.0):
    """Polar diagram, the spot's axis pointing down (0 deg at the bottom), angles signed from
    the axis; a half disc when the cutoff is at most 90 degrees (nothing is lit above)."""
    half_disc = cutoff_deg <= 90.0
    with F.style():
        fig = F.new_figure(10.0, 4.4) if half_disc else F.new_figure(10.0, 7.0)
        ax = fig.add_subplot(1, 1, 1, projection="polar")
        ax.set_theta_zero_location("S")
        for i, c in enumerate(exponents):
            label = f"c = {c:g}"
            if half_angles_deg is not None and np.isfinite(half_angles_deg[i]):
                label += f": half intensity at {half_angles_deg[i]:.1f} deg"
            ax.plot(np.asarray(gamma), np.asarray(values)[i], linewidth=1.8, label=label,
                    color=F.GROUP_COLOURS[i % len(F.GROUP_COLOURS)])
        ax.set_rmax(1.05)
        ax.set_rticks([0.25, 0.5, 0.75, 1.0])
        angles = list(range(-90, 91, 30)) if half_disc else list(range(-135, 181, 45))
        ax.set_thetagrids(angles if half_disc else [a % 360 for a in angles], [f"{a}°" for a in angles])
        if half_disc:
            ax.set_thetamin(-90)
            ax.set_thetamax(90)
            ax.set_rlabel_position(-90)
        else:
            ax.set_rlabel_position(112.5)
        ax.set_title(f"spot intensity cos^c(gamma) against the angle from its axis, cutoff {cutoff_deg:g} deg",
                     pad=14)
        fig.legend(loc="outside right center", ncols=1)
        F.finish(fig)
    return fig


def _brdf(name):
    """A builder of :mod:`raylab.report.brdf_analyses`, imported when used."""
    def build(run: Run, entry: dict[str, Any]) -> Analysis:
        from raylab.report import brdf_analyses

        return Analysis(*getattr(brdf_analyses, name)(run, entry))

    return build


#: analysis type -> builder(run, entry) -> Analysis
ANALYSES = {
    "sweep": sweep_analysis,
    "scanline_profile": scanline_analysis,
    "blinn_fit": blinn_fit_analysis,
    "spot_polar": spot_polar_analysis,
    "albedo": _brdf("albedo_analysis"),
    "lobes": _brdf("lobes_analysis"),
    "reciprocity": _brdf("reciprocity_analysis"),
    "ggx_fit": _brdf("ggx_fit_analysis"),
}
