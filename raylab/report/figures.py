"""Report figures with matplotlib (Agg, no pyplot): error maps, image grid, table, Pareto plot.

Every function returns PNG bytes (the caller writes them atomically); nothing here reads
or writes files except :func:`read_png`, which reads an image of a run folder.
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence

import numpy as np

__all__ = [
    "error_map_png",
    "image_grid_png",
    "pareto_front",
    "pareto_png",
    "read_png",
    "scanline_png",
    "stage_times_png",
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


def pareto_png(names: Sequence[str], times, errors, *, error_label: str, reference: str | None = None,
               title: str = "") -> bytes:
    """Scatter of error against time with the Pareto front drawn and its points labelled.

    Parameters
    ----------
    names : sequence of str
        Variant names (drawn as plain text, never as mathtext).
    times, errors : (n,) float arrays
        Median seconds and error against the reference.
    error_label : str
        Y-axis label (the metric name).
    reference : str, optional
        The reference variant, drawn as a star.
    title : str
        Figure title.

    Returns
    -------
    bytes
        PNG contents.
    """
    t = np.asarray(times, dtype=np.float64)
    e = np.asarray(errors, dtype=np.float64)
    front = pareto_front(t, e)
    fig = _figure(7.0, 4.6)
    ax = fig.add_subplot(1, 1, 1)
    is_ref = np.array([n == reference for n in names], dtype=bool)
    ax.scatter(t[~front & ~is_ref], e[~front & ~is_ref], s=28, color="0.55", label="dominated", zorder=2)
    ax.scatter(t[front & ~is_ref], e[front & ~is_ref], s=42, color="tab:red", label="Pareto front", zorder=3)
    if is_ref.any():
        ax.scatter(t[is_ref], e[is_ref], s=140, marker="*", color="tab:blue", label="reference", zorder=4)
    order = np.argsort(t[front])
    ax.plot(t[front][order], e[front][order], color="tab:red", linewidth=1.2, drawstyle="steps-post", zorder=1)
    many = len(names) > 12
    for i, name in enumerate(names):
        if front[i] or is_ref[i] or not many:
            ax.annotate(name, (t[i], e[i]), xytext=(4, 4), textcoords="offset points", fontsize=7,
                        parse_math=False)
    ax.set_xlabel("time per render, median (s)")
    ax.set_ylabel(f"{error_label} against the reference (lower is better)", parse_math=False)
    if title:
        ax.set_title(title, parse_math=False)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="best")
    fig.tight_layout()
    return _png_bytes(fig)


def image_grid_png(names: Sequence[str], images: Sequence[np.ndarray], error_images: Sequence[np.ndarray],
                   *, captions: Sequence[str] | None = None, columns: int = 6) -> bytes:
    """Grid of variant images (one row) above their error maps (next row), wrapped by ``columns``.

    Parameters
    ----------
    names : sequence of str
        Titles (plain text).
    images, error_images : sequences of (H, W, 3) uint8 arrays
        Display-encoded images and colour-mapped error maps, one per name.
    captions : sequence of str, optional
        A line under each error map (e.g. the metric value and time).
    columns : int
        Variants per row block.

    Returns
    -------
    bytes
        PNG contents.
    """
    n = len(names)
    if not (len(images) == len(error_images) == n) or n == 0:
        raise ValueError("names, images and error_images must have the same non-zero length")
    cols = max(1, min(columns, n))
    blocks = math.ceil(n / cols)
    fig = _figure(2.2 * cols, 4.7 * blocks)
    for i in range(n):
        block, col = divmod(i, cols)
        top = fig.add_subplot(2 * blocks, cols, 2 * block * cols + col + 1)
        bottom = fig.add_subplot(2 * blocks, cols, (2 * block + 1) * cols + col + 1)
        top.imshow(images[i], interpolation="nearest")
        bottom.imshow(error_images[i], interpolation="nearest")
        top.set_title(_wrap(names[i]), fontsize=7, parse_math=False)
        if captions is not None:
            bottom.set_title(_wrap(captions[i]), fontsize=6, parse_math=False)
        for ax in (top, bottom):
            ax.set_xticks([])
            ax.set_yticks([])
    fig.tight_layout()
    return _png_bytes(fig)


def table_png(columns: Sequence[str], rows: Sequence[Sequence[str]], *, title: str = "") -> bytes:
    """The results table drawn as a figure.

    Parameters
    ----------
    columns : sequence of str
        Header cells.
    rows : sequence of sequences of str
        Body cells, already formatted.
    title : str
        Figure title.

    Returns
    -------
    bytes
        PNG contents.
    """
    fig = _figure(max(6.0, 1.25 * len(columns)), 0.6 + 0.28 * (len(rows) + 1))
    ax = fig.add_subplot(1, 1, 1)
    ax.axis("off")
    # matplotlib tables parse "$...$" as mathtext; escape dollars so names stay literal.
    esc = [[str(c).replace("$", r"\$") for c in r] for r in rows]
    table = ax.table(cellText=esc or [[""] * len(columns)],
                     colLabels=[c.replace("$", r"\$") for c in columns], loc="center", cellLoc="left")
    table.auto_set_font_size(False)
    table.set_fontsize(7)
    table.auto_set_column_width(list(range(len(columns))))
    if title:
        ax.set_title(title, fontsize=9, parse_math=False)
    fig.tight_layout()
    return _png_bytes(fig)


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
                 channel: str, reference: str | None = None, title: str = "") -> bytes:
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


def _wrap(text: str, width: int = 28) -> str:
    return "\n".join(text[i:i + width] for i in range(0, len(text), width)) or " "
