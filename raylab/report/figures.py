"""Report figures with matplotlib (Agg, no pyplot): error maps, image grid, table, Pareto plot.

Every function returns PNG bytes (the caller writes them atomically); nothing here reads
or writes files except :func:`read_png`, which reads an image of a run folder.
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence
from functools import lru_cache

import numpy as np

__all__ = [
    "blinn_fit_png",
    "error_map_png",
    "image_grid_png",
    "pareto_front",
    "pareto_png",
    "read_png",
    "scanline_png",
    "spot_polar_png",
    "stage_times_png",
    "sweep_png",
    "table_png",
]

_DPI = 110


def _figure(width_in: float, height_in: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width_in, height_in), dpi=_DPI)
    FigureCanvasAgg(fig)
    return fig


def _png_bytes(fig) -> bytes:
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=_DPI)
    return buffer.getvalue()


def error_map_png(error_map, *, vmax: float = 1.0, vmin: float = 0.0, cmap: str = "magma") -> bytes:
    """Colour-map a per-pixel error map to an 8-bit sRGB PNG, one pixel per pixel.

    Parameters
    ----------
    error_map : (H, W) float array
        Errors, e.g. FLIP in [0, 1].
    vmin, vmax : float
        Values mapped to the ends of the colour map (clipped outside), vmax > vmin.
    cmap : str
        A matplotlib colour map name; ``magma`` is what FLIP's own tool uses.

    Returns
    -------
    bytes
        PNG file contents, ``(H, W)`` pixels, RGB. The colour map's values are display
        (sRGB) values already: no linear-to-sRGB encoding is applied.
    """
    import matplotlib
    from PIL import Image

    values = np.asarray(error_map, dtype=np.float64)
    if values.ndim != 2:
        raise ValueError(f"error map must be (H, W), got shape {values.shape}")
    if not vmax > vmin:
        raise ValueError(f"vmax ({vmax}) must exceed vmin ({vmin})")
    scaled = np.clip((np.nan_to_num(values, nan=vmax) - vmin) / (vmax - vmin), 0.0, 1.0)
    rgba = matplotlib.colormaps[cmap](scaled, bytes=True)
    buffer = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(rgba[..., :3])).save(buffer, format="PNG")
    return buffer.getvalue()


def read_png(path) -> np.ndarray:
    """Read a PNG as an (H, W, 3) uint8 array (display values, no decoding)."""
    from PIL import Image

    with Image.open(path) as image:
        return np.asarray(image.convert("RGB"))


def pareto_front(times, errors) -> np.ndarray:
    """Mask of the points not dominated in (time, error), lower being better for both.

    Parameters
    ----------
    times, errors : (n,) float arrays
        Cost and error of each point. NaN points are never on the front.

    Returns
    -------
    (n,) bool ndarray
        True where no other point has ``time <= t`` and ``error <= e`` with at least one
        strictly smaller. Exact duplicates are both kept.

    Notes
    -----
    Brute force over all pairs, O(n²) memory and time: experiments have tens of variants.
    """
    t = np.asarray(times, dtype=np.float64)
    e = np.asarray(errors, dtype=np.float64)
    if t.shape != e.shape or t.ndim != 1:
        raise ValueError(f"times and errors must be (n,) arrays of the same shape, got {t.shape}, {e.shape}")
    valid = np.isfinite(t) & np.isfinite(e)
    with np.errstate(invalid="ignore"):
        le = (t[None, :] <= t[:, None]) & (e[None, :] <= e[:, None])
        lt = (t[None, :] < t[:, None]) | (e[None, :] < e[:, None])
    dominated = np.any(le & lt & valid[None, :], axis=1)
    return valid & ~dominated


def pareto_png(names: Sequence[str], times, errors, *, error_label: str,
               reference: str | Sequence[str] | None = None, title: str = "") -> bytes:
    """Scatter of error against time with the Pareto front drawn and its points labelled.

    Parameters
    ----------
    names : sequence of str
        Variant names (drawn as plain text, never as mathtext).
    times, errors : (n,) float arrays
        Median seconds and error against the reference.
    error_label : str
        Y-axis label (the metric name).
    reference : str or sequence of str, optional
        The reference variant(s), drawn as stars.
    title : str
        Figure title.

    Returns
    -------
    bytes
        PNG contents.
    """
    refs = {reference} if isinstance(reference, str) else set(reference or ())
    t = np.asarray(times, dtype=np.float64)
    e = np.asarray(errors, dtype=np.float64)
    front = pareto_front(t, e)
    fig = _figure(7.0, 4.6)
    ax = fig.add_subplot(1, 1, 1)
    is_ref = np.array([n in refs for n in names], dtype=bool)
    ax.scatter(t[~front & ~is_ref], e[~front & ~is_ref], s=28, color="0.55", label="dominated", zorder=2)
    ax.scatter(t[front & ~is_ref], e[front & ~is_ref], s=42, color="tab:red", label="Pareto front", zorder=3)
    if is_ref.any():
        ax.scatter(t[is_ref], e[is_ref], s=140, marker="*", color="tab:blue", label="reference", zorder=4)
    order = np.argsort(t[front])
    ax.plot(t[front][order], e[front][order], color="tab:red", linewidth=1.2, drawstyle="steps-post", zorder=1)
    many = len(names) > 12
    label_refs = not many or int(is_ref.sum()) <= 3  # many references (one per group) would pile up at 0
    for i, name in enumerate(names):
        if front[i] or (is_ref[i] and label_refs) or not many:
            ax.annotate(name, (t[i], e[i]), xytext=(4, 4), textcoords="offset points", fontsize=7,
                        parse_math=False)
    # Errors spanning decades: a symmetric-log axis (linear below the smallest positive error,
    # so the references' zero stays drawn); times spanning a decade: a log axis.
    positive = e[np.isfinite(e) & (e > 0)]
    if positive.size and positive.max() / positive.min() > 30:
        ax.set_yscale("symlog", linthresh=float(positive.min()))
        ax.set_ylim(bottom=0.0)
    finite_t = t[np.isfinite(t) & (t > 0)]
    if finite_t.size and finite_t.max() / finite_t.min() > 10:
        from matplotlib.ticker import FuncFormatter, NullFormatter

        ax.set_xscale("log")
        ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
        ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xlabel("time per render, median (s)")
    ax.set_ylabel(f"{error_label}\nagainst the reference (lower is better)", parse_math=False)
    if title:
        ax.set_title(title, parse_math=False)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    return _png_bytes(fig)


#: Grid cells are at least this many pixels wide (small renders are enlarged by whole pixels).
_GRID_CELL_MIN_WIDTH = 200
#: Lines of title kept above each grid cell (more if a title wraps to more), and their height
#: in pixels (7 pt at _DPI).
_GRID_TITLE_LINES = 2
_GRID_LINE_PX = 13


def image_grid_png(names: Sequence[str], images: Sequence[np.ndarray], error_images: Sequence[np.ndarray],
                   *, captions: Sequence[str] | None = None, columns: int = 6) -> bytes:
    """Grid of variant images (one row) above their error maps (next row), wrapped by ``columns``.

    Parameters
    ----------
    names : sequence of str
        Titles (plain text).
    images, error_images : sequences of (H, W, 3) uint8 arrays
        Display-encoded images and colour-mapped error maps, one per name (sizes may differ).
    captions : sequence of str, optional
        A line under each error map (e.g. the metric value and time).
    columns : int
        Variants per row block.

    Returns
    -------
    bytes
        PNG contents.

    Notes
    -----
    The tiles are pasted into one mosaic, each enlarged by the same whole factor (nearest
    neighbour, so every rendered pixel stays one flat square of its own value) until the widest
    is at least ``_GRID_CELL_MIN_WIDTH`` pixels, with each title drawn above its tile (Pillow, in
    matplotlib's DejaVu Sans): a matplotlib figure of subplots took about 1 s for 28 variants.
    """
    n = len(names)
    if not (len(images) == len(error_images) == n) or n == 0:
        raise ValueError("names, images and error_images must have the same non-zero length")
    tiles = [_rgb8(t) for t in (*images, *error_images)]
    cols = max(1, min(columns, n))
    blocks = math.ceil(n / cols)
    scale = max(1, math.ceil(_GRID_CELL_MIN_WIDTH / max(t.shape[1] for t in tiles)))
    cell_w = scale * max(t.shape[1] for t in tiles)
    cell_h = scale * max(t.shape[0] for t in tiles)
    titles = [_fit(t, _font(7), cell_w) for t in names]
    notes = [_fit(t, _font(6), cell_w) if t else "" for t in (captions if captions is not None else [""] * n)]
    lines = max(t.count("\n") + 1 for t in (*titles, *notes))
    gap = 12
    band = max(_GRID_TITLE_LINES, lines) * _GRID_LINE_PX + 6  # title space above each tile
    width = cols * (cell_w + gap) + gap
    height = 2 * blocks * (band + cell_h) + gap
    canvas = np.full((height, width, 3), 255, np.uint8)
    texts = []
    for i in range(n):
        block, col = divmod(i, cols)
        x0 = gap + col * (cell_w + gap)
        for row, (tile, label, size) in enumerate(((tiles[i], titles[i], 7), (tiles[n + i], notes[i], 6))):
            y0 = (2 * block + row) * (band + cell_h) + band
            big = np.repeat(np.repeat(tile, scale, axis=0), scale, axis=1)
            canvas[y0:y0 + big.shape[0], x0:x0 + big.shape[1]] = big
            if label:
                texts.append((x0 + big.shape[1] / 2, y0 - band + 4, label, size))
    from PIL import Image, ImageDraw

    picture = Image.fromarray(canvas)
    draw = ImageDraw.Draw(picture)
    for x, y, text, size in texts:
        draw.multiline_text((x, y), text, fill=(0, 0, 0), font=_font(size), anchor="ma", align="center",
                            spacing=1)
    buffer = io.BytesIO()
    picture.save(buffer, format="PNG")
    return buffer.getvalue()


def _fit(text: str, font, width: float) -> str:
    """``text`` broken into lines no wider than ``width`` pixels in ``font``: after spaces and
    commas where it can (so ``a=1,b=2`` and numbers stay whole), inside a word only when the word
    alone is wider."""
    import re

    lines, line = [], ""
    for token in re.findall(r"[^ ,]*[ ,]?", text):
        if not token:
            continue
        if line and font.getlength(line + token.rstrip()) > width:
            lines.append(line.rstrip())
            line = ""
        while font.getlength(token.rstrip()) > width:  # a word wider than the cell: cut it
            cut = max(1, next((k for k in range(len(token), 0, -1) if font.getlength(token[:k]) <= width), 1))
            lines.append(token[:cut])
            token = token[cut:]
        line += token
    if line.strip() or not lines:
        lines.append(line.rstrip())
    return "\n".join(lines)


@lru_cache(maxsize=8)
def _font(points: float):
    """matplotlib's DejaVu Sans at ``points`` for _DPI, as a PIL font."""
    from matplotlib import font_manager
    from PIL import ImageFont

    return ImageFont.truetype(font_manager.findfont("DejaVu Sans"), size=max(1, round(points * _DPI / 72)))


def _rgb8(tile) -> np.ndarray:
    a = np.asarray(tile)
    if a.dtype != np.uint8 or a.ndim != 3 or a.shape[2] != 3:
        raise ValueError(f"grid tiles must be (H, W, 3) uint8, got {a.dtype} {a.shape}")
    return a


def table_png(columns: Sequence[str], rows: Sequence[Sequence[str]], *, title: str = "") -> bytes:
    """The results table drawn as a figure.

    Parameters
    ----------
    columns : sequence of str
        Header cells.
    rows : sequence of sequences of str
        Body cells, already formatted (drawn as given: no mathtext).
    title : str
        Figure title.

    Returns
    -------
    bytes
        PNG contents: a ruled table, cells left-aligned, columns as wide as their longest cell
        (drawn with Pillow in matplotlib's DejaVu Sans; a matplotlib table took about 0.6 s).
    """
    from PIL import Image, ImageDraw

    font, title_font = _font(7), _font(9)
    cells = [[str(c) for c in columns], *[[str(c) for c in r] for r in rows]]
    n_cols = max(len(r) for r in cells)
    cells = [r + [""] * (n_cols - len(r)) for r in cells]
    pad, row_h, margin = 6, _GRID_LINE_PX + 8, 16
    widths = [max(math.ceil(font.getlength(r[j])) for r in cells) + 2 * pad for j in range(n_cols)]
    title_h = 2 * _GRID_LINE_PX if title else 0
    table_w = sum(widths)
    width = max(table_w, math.ceil(title_font.getlength(title))) + 2 * margin
    height = title_h + row_h * len(cells) + 2 * margin
    picture = Image.new("RGB", (width, height), (255, 255, 255))
    draw = ImageDraw.Draw(picture)
    if title:
        draw.text((width / 2, margin), title, fill=(0, 0, 0), font=title_font, anchor="ma")
    x0, y0 = (width - table_w) // 2, margin + title_h
    edges = np.concatenate([[0], np.cumsum(widths)]) + x0
    for i, row in enumerate(cells):
        y = y0 + i * row_h
        if i == 0:
            draw.rectangle((edges[0], y, edges[-1], y + row_h), fill=(235, 235, 235))
        for j, text in enumerate(row):
            draw.text((edges[j] + pad, y + row_h / 2), text, fill=(0, 0, 0), font=font, anchor="lm")
    for i in range(len(cells) + 1):
        draw.line((edges[0], y0 + i * row_h, edges[-1], y0 + i * row_h), fill=(0, 0, 0))
    for x in edges:
        draw.line((x, y0, x, y0 + len(cells) * row_h), fill=(0, 0, 0))
    buffer = io.BytesIO()
    picture.save(buffer, format="PNG")
    return buffer.getvalue()


def stage_times_png(names: Sequence[str], stages: Sequence[str], seconds, *, title: str = "") -> bytes:
    """Horizontal stacked bars: median seconds of each render stage, per variant.

    Parameters
    ----------
    names : sequence of str
        Variant names (plain text), one bar each.
    stages : sequence of str
        Stage names, one colour each.
    seconds : (len(names), len(stages)) float array
        Median seconds per variant and stage, >= 0.
    title : str
        Figure title.

    Returns
    -------
    bytes
        PNG contents.
    """
    values = np.asarray(seconds, dtype=np.float64).reshape(len(names), len(stages))
    fig = _figure(8.5, 1.4 + 0.3 * len(names))
    ax = fig.add_subplot(1, 1, 1)
    y = np.arange(len(names))
    left = np.zeros(len(names))
    for j, stage in enumerate(stages):
        ax.barh(y, values[:, j], left=left, label=stage)
        left += values[:, j]
    ax.set_yticks(y, [n[:48] for n in names], fontsize=7)
    for label in ax.get_yticklabels():
        label.set_parse_math(False)
    ax.invert_yaxis()
    ax.set_xlabel("seconds per render, median per stage")
    if title:
        ax.set_title(title, parse_math=False)
    ax.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    return _png_bytes(fig)


def scanline_png(series: Sequence[tuple[str, np.ndarray, np.ndarray, np.ndarray]], *, row: int,
                 channel: str, reference: str | None = None, title: str = "", log_y: bool = False) -> bytes:
    """Intensity along one image row (top panel) and its derivative (bottom panel), per variant.

    Parameters
    ----------
    series : sequence of (name, x, intensity, derivative)
        From :func:`raylab.analysis.scanline_profile`, one per variant; (W,) arrays.
    row : int
        The image row (for the caption).
    channel : str
        ``"luminance"`` or a channel name (for the axis label).
    reference : str, optional
        Drawn black and dashed.
    title : str
        Figure title.
    log_y : bool
        Intensity on a log axis (zeros are not drawn).

    Returns
    -------
    bytes
        PNG contents.
    """
    fig = _figure(7.5, 6.0)
    top = fig.add_subplot(2, 1, 1)
    bottom = fig.add_subplot(2, 1, 2, sharex=top)
    for name, x, intensity, derivative in series:
        style = {"color": "black", "linestyle": "--", "linewidth": 1.4} if name == reference else {"linewidth": 1.0}
        top.plot(x, intensity, label=name[:48], drawstyle="steps-mid", **style)
        bottom.plot(x, derivative, drawstyle="steps-mid", **style)
    if log_y:
        top.set_yscale("log")
    # Derivative axis: fit the slopes inside objects, not the steps to and from the
    # background (zero intensity), which would flatten everything else; they are clipped.
    inner = []
    for _, _, intensity, derivative in series:
        i = np.asarray(intensity, float)
        lit = i > 0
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
    bottom.set_ylabel(f"d {channel} / dx (per pixel)")
    bottom.set_xlabel(f"pixel column along row {row}")
    for ax in (top, bottom):
        ax.grid(True, alpha=0.3)
    legend = top.legend(fontsize=7, loc="best")
    for text in legend.get_texts():
        text.set_parse_math(False)
    if title:
        top.set_title(title, parse_math=False)
    fig.tight_layout()
    return _png_bytes(fig)


def sweep_png(series: dict[str, dict[str, Sequence[float]]], *, x_label: str, metric: str,
              tick_labels: Sequence[str] | None = None, log_x: bool = False, log_y: bool = True,
              time: str = "ratio", slopes: dict[str, float] | None = None, title: str = "",
              time_label: str = "render") -> bytes:
    """A metric (top) and the render time (bottom) against one grid axis, one line per series.

    Parameters
    ----------
    series : dict
        Series name -> ``{"x", "metric", "seconds", "time_ratio"}`` lists of equal length.
    x_label, metric : str
        Axis labels (plain text).
    tick_labels : sequence of str, optional
        Categorical levels: ``x`` are then positions ``0..k-1`` labelled with these.
    log_x, log_y : bool
        Log axes (``log_y`` applies to the metric; non-positive values are not drawn there,
        so a reference's zero error disappears).
    time : {"ratio", "seconds"}
        Bottom panel: ``time_ratio`` (time over the reference's, log axis, 1 marked) or seconds.
    slopes : dict, optional
        Series name -> fitted log-log slope, appended to the legend.
    title : str
        Figure title.
    time_label : str
        What was timed (``"render"`` or ``"<stage> stage"``), for the bottom axis label.

    Returns
    -------
    bytes
        PNG contents.
    """
    slopes = slopes or {}
    fig = _figure(7.5, 6.4)
    top = fig.add_subplot(2, 1, 1)
    bottom = fig.add_subplot(2, 1, 2, sharex=top)
    for i, (name, s) in enumerate(series.items()):
        x = np.asarray(s["x"], dtype=np.float64)
        y = np.asarray(s["metric"], dtype=np.float64)
        order = np.argsort(x, kind="stable")
        x, y = x[order], y[order]
        shown = (y > 0) if log_y else np.isfinite(y)
        label = name[:48] + (f" (slope {slopes[name]:.2f})" if name in slopes else "")
        marker = "os^vDPX*<>"[i % 10]
        top.plot(x[shown], y[shown], marker=marker, markersize=4, linewidth=1.2, label=label)
        t = np.asarray(s["time_ratio" if time == "ratio" else "seconds"], dtype=np.float64)[order]
        bottom.plot(x, t, marker=marker, markersize=4, linewidth=1.2)
    from matplotlib.ticker import FuncFormatter, NullFormatter

    plain = FuncFormatter(lambda v, _: f"{v:g}")
    if log_y:
        top.set_yscale("log")
    if log_x:
        top.set_xscale("log")
        if tick_labels is None:  # ticks at the levels themselves, written plainly
            levels = sorted({float(v) for s in series.values() for v in s["x"] if float(v) > 0})
            bottom.set_xticks(levels)
            bottom.xaxis.set_major_formatter(plain)
            bottom.xaxis.set_minor_formatter(NullFormatter())
    times = np.concatenate([np.asarray(s["time_ratio" if time == "ratio" else "seconds"], float)
                            for s in series.values()])
    times = times[np.isfinite(times) & (times > 0)]
    if times.size and times.max() / times.min() > 10:
        bottom.set_yscale("log")
    bottom.yaxis.set_major_formatter(plain)
    bottom.yaxis.set_minor_formatter(NullFormatter())
    if time == "ratio":
        bottom.axhline(1.0, color="black", linewidth=0.8, linestyle=":")
        bottom.set_ylabel(f"median {time_label} time / reference's", parse_math=False)
    else:
        bottom.set_ylabel(f"median {time_label} time (s)", parse_math=False)
    top.set_ylabel(f"{metric} against the reference", parse_math=False)
    bottom.set_xlabel(x_label, parse_math=False)
    if tick_labels is not None:
        bottom.set_xticks(range(len(tick_labels)), [str(t) for t in tick_labels])
        for label in bottom.get_xticklabels():
            label.set_parse_math(False)
    for ax in (top, bottom):
        ax.grid(True, alpha=0.3, which="both")
    legend = top.legend(fontsize=7, loc="best")
    for text in legend.get_texts():
        text.set_parse_math(False)
    if title:
        top.set_title(title, parse_math=False)
    fig.tight_layout()
    return _png_bytes(fig)


def blinn_fit_png(phong_exponents: Sequence[float], view_angles_deg: Sequence[float], blinn_exponents,
                  residual_rms, residual_rms_unfitted, *, domain: str, title: str = "") -> bytes:
    """Fitted Blinn-Phong exponent over the Phong one (left) and the fit's residuals (right).

    Parameters
    ----------
    phong_exponents : (P,) floats
        Phong exponents ``n``, one line each.
    view_angles_deg : (A,) floats
        View angles (degrees from the normal), the x axis.
    blinn_exponents, residual_rms, residual_rms_unfitted : (P, A) float arrays
        From :func:`raylab.analysis.fit_blinn_exponent`: ``n'``, the RMS difference of the
        lobes with ``n'`` and with ``n' = n``.
    domain : str
        The fit's domain of light directions (for the title).
    title : str
        Figure title.

    Returns
    -------
    bytes
        PNG contents.
    """
    n = np.asarray(phong_exponents, dtype=np.float64)
    views = np.asarray(view_angles_deg, dtype=np.float64)
    ratio = np.asarray(blinn_exponents, dtype=np.float64) / n[:, None]
    fig = _figure(10.0, 4.2)
    left = fig.add_subplot(1, 2, 1)
    right = fig.add_subplot(1, 2, 2)
    for i, exponent in enumerate(n):
        colour = f"C{i % 10}"
        left.plot(views, ratio[i], marker="os^vD"[i % 5], color=colour, label=f"Phong n = {exponent:g}")
        right.plot(views, np.asarray(residual_rms)[i], marker="os^vD"[i % 5], color=colour,
                   label=f"n = {exponent:g}, fitted n'")
        right.plot(views, np.asarray(residual_rms_unfitted)[i], marker="os^vD"[i % 5], color=colour,
                   linestyle=":", label=f"n = {exponent:g}, n' = n")
    left.axhline(4.0, color="black", linewidth=0.8, linestyle="--", label="n' = 4n (narrow lobe, plane of incidence)")
    left.set_xlabel("view angle from the normal (degrees)")
    left.set_ylabel("fitted Blinn-Phong exponent n' / Phong n")
    left.set_title(f"best Blinn-Phong exponent ({domain} fit)", fontsize=9, parse_math=False)
    right.set_yscale("log")
    right.set_xlabel("view angle from the normal (degrees)")
    right.set_ylabel("RMS difference of the lobes")
    right.set_title("residual: fitted (solid) vs same exponent (dotted)", fontsize=9)
    for ax in (left, right):
        ax.grid(True, alpha=0.3, which="both")
        ax.legend(fontsize=6, loc="best")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return _png_bytes(fig)


def spot_polar_png(exponents: Sequence[float], gamma, values, *, half_angles_deg: Sequence[float] | None = None,
                   cutoff_deg: float = 90.0, title: str = "") -> bytes:
    """Goniometric diagrams: relative spot intensity against direction, in polar coordinates.

    Parameters
    ----------
    exponents : (E,) floats
        Spot exponents ``c``, one curve each.
    gamma : (G,) float array
        Angles from the spot axis, radians, in [-π, π].
    values : (E, G) float array
        Relative intensity, e.g. :func:`raylab.analysis.spot_polar_diagram`.
    half_angles_deg : (E,) floats, optional
        Half-intensity angle of each curve, for the legend.
    cutoff_deg : float
        The cone half-angle (for the title).
    title : str
        Figure title.

    Returns
    -------
    bytes
        PNG contents. The spot axis points down (theta = 0 at the bottom), as a lamp.
    """
    fig = _figure(6.0, 5.4)
    ax = fig.add_subplot(1, 1, 1, projection="polar")
    ax.set_theta_zero_location("S")
    for i, c in enumerate(exponents):
        label = f"cos^{c:g}"
        if half_angles_deg is not None and np.isfinite(half_angles_deg[i]):
            label += f" (half intensity at {half_angles_deg[i]:.1f} deg)"
        ax.plot(np.asarray(gamma), np.asarray(values)[i], linewidth=1.5, label=label)
    ax.set_rmax(1.05)
    ax.set_rticks([0.25, 0.5, 0.75, 1.0])
    ax.set_title((title + ": " if title else "") + f"goniometric diagram, cutoff {cutoff_deg:g} deg",
                 fontsize=9, parse_math=False, pad=14)
    legend = ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, 0.93))
    for text in legend.get_texts():
        text.set_parse_math(False)
    fig.tight_layout()
    return _png_bytes(fig)
