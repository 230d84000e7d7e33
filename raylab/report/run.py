"""A run folder as the report reads it: ``table.json``, ``provenance.json``, ``config.resolved.json``.

The keys are those of docs/results.md. A folder written before that contract (a row without
``group``, a table without ``answer``...) is refused with :class:`RunFormatError`, which names the
folder and the missing key: the report has no fallback for the older format.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from raylab.errors import UserError
from raylab.output import json_float

__all__ = [
    "ROW_KEYS",
    "SHADING_AND_SHADOW",
    "TABLE_KEYS",
    "Run",
    "RunFormatError",
    "error_metric",
    "fmt",
    "fmt_ms",
    "level_text",
    "metric_label",
    "read_json",
    "stage_seconds",
]

#: Top-level keys of ``table.json`` the report needs (docs/results.md).
TABLE_KEYS = ("experiment", "question", "reference", "axes", "reference_per", "metrics", "error_metric",
              "answer", "figures", "groups", "timing", "rows")
#: Keys every row needs (docs/results.md); metric columns are checked against ``metrics``.
ROW_KEYS = ("variant", "stem", "levels", "params", "reference", "group", "is_reference", "seconds_median",
            "seconds_ci_low", "seconds_ci_high", "seconds_repeats", "seconds_converged", "first_call_seconds",
            "same_cost_as", "on_front", "seconds.other", "nonfinite_pixels", "depth_limit_fallbacks",
            "total_internal_reflections", "fresnel_branches_cut", "inconsistent_media", "plan")

#: Error metric for the error-against-time plot, in order of preference.
PREFERRED_ERROR_METRICS = ("flip", "rmse")


class RunFormatError(UserError):
    """A run folder whose files lack a key of docs/results.md (written by an older raylab)."""


def read_json(path: Path) -> Any:
    return json.loads(Path(path).read_text(encoding="utf-8"))


def fmt(value: Any) -> str:
    """A table cell: 4 significant digits for floats, ``yes``/``no`` for booleans."""
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return f"{value:.4g}" if math.isfinite(value) else str(value)
    if isinstance(value, str) and value in ("inf", "-inf", "nan"):
        return value
    if isinstance(value, (list, tuple)):
        return ", ".join(map(str, value))
    return str(value)


#: The stage of a fused frame's one compiled call, which lights its hits and casts their shadow
#: rays (``raylab.render.timer.SHADING_AND_SHADOW``, the same name; docs/results.md): its two
#: parts are not measured apart, so what compares with it is an unfused frame's ``shading`` plus
#: its ``shadow``.
SHADING_AND_SHADOW = "shading+shadow"


def stage_seconds(row: dict, stage: str) -> float:
    """A row's median seconds of ``stage`` (``seconds.<stage>``, NaN where it has none); for
    :data:`SHADING_AND_SHADOW` the sum of the ``shading``, ``shadow`` and ``shading+shadow``
    medians it has, the time every frame, fused or not, spends lighting and shadowing."""
    if stage != SHADING_AND_SHADOW:
        return json_float(row.get(f"seconds.{stage}", math.nan))
    parts = [json_float(row[f"seconds.{s}"]) for s in ("shading", "shadow", SHADING_AND_SHADOW)
             if f"seconds.{s}" in row]
    return float(sum(parts)) if parts else math.nan


def fmt_ms(seconds: Any) -> str:
    """Seconds -> milliseconds with 3 significant digits (``12.3``, ``0.456``, ``1234``)."""
    ms = json_float(seconds) * 1e3
    if not math.isfinite(ms):
        return "?"
    return f"{ms:.0f}" if abs(ms) >= 1000 else f"{ms:.3g}"


def error_metric(table: dict[str, Any]) -> str | None:
    """The metric drawn against time: ``flip`` if measured, else ``rmse``, else any lower-is-better one.

    With an ``experiment.mask`` the masked column of that metric (``flip_masked``...): the mask
    says where the question lies. None when every measured metric is higher-is-better (PSNR
    only). The runner stores its choice as ``table["error_metric"]``.
    """
    measured = list(table.get("masked_metrics") or []) + list(table.get("metrics", []))
    mask = table.get("mask")
    suffix = str(mask.get("suffix", "_masked")) if isinstance(mask, dict) else None
    for name in PREFERRED_ERROR_METRICS:
        for column in ([name + suffix] if suffix else []) + [name]:
            if column in measured:
                return column
    lower = table.get("lower_is_better", {})
    return next((m for m in measured if lower.get(m, True)), None)


def metric_label(table: dict[str, Any], column: str) -> str:
    """A metric column's name, saying over which pixels it is taken.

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


def level_text(axis: str, level: Any) -> str:
    """One grid level as a short label: a word stands alone (``flat``), a number keeps its axis
    (``subdivisions=3``), since a bare number does not say what it counts."""
    text = str(level)
    return f"{axis}={text}" if math.isfinite(json_float(text)) else text


@dataclass
class Run:
    """One run folder's files, checked against docs/results.md.

    Attributes
    ----------
    path : pathlib.Path
    table, provenance, resolved : dict
        ``table.json``, ``provenance.json``, ``config.resolved.json``.
    rows : list of dict
        ``table["rows"]`` in table order.
    by_name : dict
        Variant name -> row.
    """

    path: Path
    table: dict[str, Any]
    provenance: dict[str, Any]
    resolved: dict[str, Any]
    rows: list[dict[str, Any]] = field(default_factory=list)
    by_name: dict[str, dict[str, Any]] = field(default_factory=dict)

    @classmethod
    def load(cls, path) -> Run:
        """Read and check a run folder; :class:`RunFormatError` names the first missing key."""
        path = Path(path)
        files = {}
        for name in ("table.json", "provenance.json", "config.resolved.json"):
            try:
                files[name] = read_json(path / name)
            except FileNotFoundError:
                raise RunFormatError(f"{path}: no {name}: not a complete run folder") from None
            except ValueError as exc:
                raise RunFormatError(f"{path}: {name} is not valid JSON ({exc})") from None
        table = files["table.json"]
        check_table(path, table)
        rows = list(table["rows"])
        return cls(path=path, table=table, provenance=files["provenance.json"],
                   resolved=files["config.resolved.json"], rows=rows,
                   by_name={str(r["variant"]): r for r in rows})

    # ---------------------------------------------------------------- derived names

    @property
    def name(self) -> str:
        return str(self.table["experiment"])

    @property
    def metric(self) -> str | None:
        """``table["error_metric"]``: the column of fronts and rankings."""
        return self.table["error_metric"]

    @property
    def metric_names(self) -> list[str]:
        return list(self.table["metrics"]) + list(self.table.get("masked_metrics") or [])

    @property
    def analyses(self) -> list[Any]:
        return list(self.resolved.get("experiment", {}).get("analysis", []))

    @property
    def groups(self) -> list[dict[str, Any]]:
        return list(self.table["groups"])

    def group_title(self, reference: str) -> str:
        """What a group shares: its reference's levels on the ``reference_per`` axes
        (``distance=5``), else the reference's name."""
        row = self.by_name.get(reference, {})
        levels = row.get("levels") or {}
        shared = [f"{a}={levels[a]}" for a in self.table.get("reference_per") or [] if a in levels]
        return ", ".join(shared) if shared else reference

    def short_label(self, row: dict[str, Any]) -> str:
        """A variant's label inside its group: its levels on the other axes (:func:`level_text`),
        else its name (an explicit variant)."""
        levels = row.get("levels") or {}
        per = set(self.table.get("reference_per") or [])
        own = [level_text(a, levels[a]) for a in self.table.get("axes", []) if a in levels and a not in per]
        return ", ".join(own) if own else str(row["variant"])

    def stage_names(self) -> list[str]:
        """Render stages of the rows (``seconds.<stage>`` but ``total``), ``other`` last."""
        names: list[str] = []
        for row in self.rows:
            names.extend(k.removeprefix("seconds.") for k in row
                         if k.startswith("seconds.") and k.removeprefix("seconds.") not in names)
        names = [n for n in names if n not in ("total", "other")]
        return names + ["other"]


def check_table(path: Path, table: Any) -> None:
    """Raise :class:`RunFormatError` unless ``table`` has the keys of docs/results.md."""
    older = "written by an older raylab; rerun the experiment"
    if not isinstance(table, dict):
        raise RunFormatError(f"{path}: table.json is not an object; {older}")
    for key in TABLE_KEYS:
        if key not in table:
            raise RunFormatError(f"{path}: table.json has no {key!r}: {older}")
    if not isinstance(table["rows"], list) or not table["rows"]:
        raise RunFormatError(f"{path}: table.json has no rows")
    metrics = list(table["metrics"]) + list(table.get("masked_metrics") or [])
    for row in table["rows"]:
        name = row.get("variant", "?") if isinstance(row, dict) else "?"
        for key in (*ROW_KEYS, *metrics):
            if not isinstance(row, dict) or key not in row:
                raise RunFormatError(f"{path}: table.json row {name!r} has no {key!r}: {older}")
    for i, group in enumerate(table["groups"]):
        for key in ("reference", "variants", "front"):
            if not isinstance(group, dict) or key not in group:
                raise RunFormatError(f"{path}: table.json groups[{i}] has no {key!r}: {older}")
