"""Point labels placed without overlap: a greedy search over positions around each point.

Each label's box is measured once with the renderer; candidate positions (8 directions at
growing distances, with a leader line beyond the first ring) are tried in order, and the first
whose box stays inside the axes and clears every box placed so far (other labels and the
points' markers) is kept. A label that finds no place is left off and reported, so the caller
can number it or list it in the caption. Greedy, O(labels² x candidates): figures have tens
of points.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["place_labels"]

#: Distances (pixels) from the point to the label's nearest corner or edge, in order of trial.
RINGS = (5, 13, 24, 38, 56, 78)
#: Directions tried on each ring: (dx, dy, ha, va), right and above first.
DIRECTIONS = (
    (1, 0, "left", "center"), (1, 1, "left", "bottom"), (0, 1, "center", "bottom"), (-1, 1, "right", "bottom"),
    (-1, 0, "right", "center"), (-1, -1, "right", "top"), (0, -1, "center", "top"), (1, -1, "left", "top"),
)
#: Clearance between boxes, pixels.
PAD = 2.0
#: Half size of a marker's keep-out box, pixels.
MARKER_HALF = 5.0


def _box(px: float, py: float, dx: float, dy: float, ha: str, va: str, w: float, h: float):
    x0 = px + dx if ha == "left" else (px + dx - w if ha == "right" else px + dx - w / 2)
    y0 = py + dy if va == "bottom" else (py + dy - h if va == "top" else py + dy - h / 2)
    return (x0, y0, x0 + w, y0 + h)


def _clear(box, boxes) -> bool:
    x0, y0, x1, y1 = box
    for b in boxes:
        if x0 < b[2] + PAD and b[0] < x1 + PAD and y0 < b[3] + PAD and b[1] < y1 + PAD:
            return False
    return True


def _segment_hits(p, q, box) -> bool:
    """Whether the segment p-q passes through ``box`` (sampled at 24 points: boxes are labels)."""
    for t in np.linspace(0.0, 1.0, 24):
        x, y = p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])
        if box[0] - PAD <= x <= box[2] + PAD and box[1] - PAD <= y <= box[3] + PAD:
            return True
    return False


def place_labels(ax, xy: Sequence[tuple[float, float]], texts: Sequence[str | None], *, fontsize: float,
                 color="black", obstacles: Sequence[tuple[float, float]] = (),
                 rings: Sequence[float] = RINGS) -> list[bool]:
    """Annotate points of ``ax`` with ``texts`` where they fit; the figure's layout must be final.

    Parameters
    ----------
    ax : matplotlib Axes
    xy : sequence of (x, y)
        Data coordinates of the labelled points, in order of priority.
    texts : sequence of str or None
        One label per point (None: the point is an obstacle only).
    fontsize : float
        Points.
    color : colour or sequence of colours
    obstacles : sequence of (x, y)
        More points (data coordinates) whose markers the labels must not cover.
    rings : sequence of float
        Distances to try, pixels (beyond the second, with a leader line).

    Returns
    -------
    list of bool
        Whether each label was placed.
    """
    fig = ax.figure
    renderer = fig.canvas.get_renderer()
    frame = ax.get_window_extent(renderer)
    to_px = ax.transData.transform
    pts = [tuple(to_px((float(x), float(y)))) for x, y in xy]
    boxes = [(x - MARKER_HALF, y - MARKER_HALF, x + MARKER_HALF, y + MARKER_HALF)
             for x, y in [*pts, *(tuple(to_px(o)) for o in obstacles)] if np.isfinite([x, y]).all()]
    n_markers = len(boxes)
    for text in ax.texts:  # labels placed before (an earlier call) are obstacles too
        e = text.get_window_extent(renderer)
        boxes.append((e.x0, e.y0, e.x1, e.y1))
    colors = list(color) if isinstance(color, (list, tuple)) and len(color) == len(texts) else [color] * len(texts)
    placed = []
    scale = 72.0 / fig.dpi  # pixel offsets -> points, so the SVG (saved at 72 dpi) matches the PNG
    for (px, py), (x, y), text, colour in zip(pts, xy, texts, colors):
        if not text or not np.isfinite([px, py]).all():
            placed.append(False)
            continue
        probe = ax.text(0, 0, text, fontsize=fontsize, parse_math=False)
        ext = probe.get_window_extent(renderer)
        probe.remove()
        w, h = ext.width, ext.height
        choice = None
        for ring in rings:
            for ux, uy, ha, va in DIRECTIONS:
                dx, dy = ux * ring, uy * ring
                box = _box(px, py, dx, dy, ha, va, w, h)
                inside = (box[0] >= frame.x0 + PAD and box[2] <= frame.x1 - PAD
                          and box[1] >= frame.y0 + PAD and box[3] <= frame.y1 - PAD)
                leader = ring > rings[1]
                end = (min(max(px, box[0]), box[2]), min(max(py, box[1]), box[3]))
                if inside and _clear(box, boxes) and not (
                        leader and any(_segment_hits((px, py), end, b) for b in boxes[n_markers:])):
                    choice = (dx, dy, ha, va, box, ring)
                    break
            if choice:
                break
        if choice is None:
            placed.append(False)
            continue
        dx, dy, ha, va, box, ring = choice
        arrow = ({"arrowstyle": "-", "color": "0.45", "linewidth": 0.7, "shrinkA": 0, "shrinkB": 3}
                 if ring > rings[1] else None)
        ax.annotate(text, (float(x), float(y)), xycoords="data", xytext=(dx * scale, dy * scale),
                    textcoords="offset points",
                    ha=ha, va=va, fontsize=fontsize, color=colour, parse_math=False, arrowprops=arrow,
                    annotation_clip=False, zorder=6,
                    bbox={"boxstyle": "square,pad=0.05", "facecolor": "white", "edgecolor": "none", "alpha": 0.75})
        boxes.append(box)
        placed.append(True)
    return placed
