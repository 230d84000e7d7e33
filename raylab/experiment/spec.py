"""Experiment configs: the variants of a scene to compare, their references, and what to show.

An experiment config (TOML) names a base scene, the variants to compare (as overrides of
the scene by key path, or as a cartesian grid of them), the reference variant, the metrics
and how to time them::

    [experiment]
    name = "shading"                 # folder name under results/: letters, digits, _ . -
    question = "How far are flat, Gouraud and Phong shading from exact normals?"
    scene = "../scenes/sphere.toml"  # relative to this file; or an inline [scene] table
    reference = "exact"              # a variant name
    warmup = 1                       # untimed renders first (default 1; the first one's time
                                     #   is reported on its own as first_call_seconds)
    min_repeats = 5                  # timed renders at least (default 5), then more until the
    max_repeats = 100                #   95% interval of the median is within +-5% of it, or
    time_budget = 0.5                #   max_repeats, or time_budget seconds of timed renders
    figures = ["front", "images"]    # the figures that answer the question, in order (FIGURES)
    answer = "shading"               # the function that states the answer (see answers.ANSWERS)
    metrics = ["rmse", "flip"]       # default: every metric of raylab.metrics.METRICS
    data_range = 1.0                 # PSNR peak (default 1.0)
    full_scale = 4                   # --full multiplies camera width/height by this (default 4)
    analysis = [{ type = "scanline_profile", row_fraction = 0.5, variants = ["flat", "exact"] }]
                                     # optional extra figures (see ANALYSES); a bare name takes defaults
    mask = { object = "ball" }       # optional: also measure over the pixels that see this object
                                     # (or mask = { objects = ["slab", "ball"] }, any of them)

    [common]                         # optional: overrides applied to every variant first
    "camera.width" = 64

    [variants.exact]
    "objects[0].shading" = "exact"

    [grid]                           # optional: cartesian product of the listed values
    "objects[0].shading" = ["flat", "gouraud", "phong"]
    "objects[0].shape.subdivisions" = [0, 1, 2]
    # -> variants "shading=flat,subdivisions=0", ... (label = last key of the path,
    #    or the whole path where two grid keys share their last key)

    [grid.model]                     # a named axis: each level sets several key paths together
    phong = { "objects[0].lighting.specular" = "phong" }
    blinn-fitted = { "objects[0].lighting.specular" = "blinn-phong",
                     "objects[0].material.shininess" = { computed = "blinn_equivalent", view_angle_deg = 30 } }

Axes apply in the order written (``[common]`` first), so a later axis may override or
transform what an earlier one set. A value ``{ computed = NAME, ... }`` is computed at load
time from the value already at that key path (see ``COMPUTED``): ``blinn_equivalent``
replaces a Phong exponent by the Blinn-Phong exponent fitted to it
(:func:`raylab.analysis.fit_blinn_exponent`). ``experiment.reference_per = ["axis", ...]``
gives every combination of those grid axes its own reference: the variant with the same
levels on them and the reference's levels on the other axes (e.g. one reference per scene
distance); explicit variants are measured against ``reference``.

``experiment.mask`` adds masked metrics: every metric is computed twice, over the whole
frame (column ``NAME``) and over the pixels where the variant *or* its reference sees one
of the named objects (column ``NAME_masked``; see :data:`MASKED_SUFFIX`). An object's index
is resolved by name in each scene separately (``Render.object_id`` holds the position in
``scene.objects``, -1 on a miss); every name must exist in every variant's scene. FLIP's
masked score is the mean over the mask of the FLIP map of the full images.

Results go to ``results/<name>/<run_id>/`` where ``run_id`` is the first 12 hex digits of
the SHA-256 of the resolved config (every variant's full scene dict, the experiment
settings, the thread count and raylab's version; written as ``config.resolved.json``).
The same config resumes in the same folder; an edited config gets a new folder. What the
folder holds is described in ``docs/results.md``.
"""

from __future__ import annotations

import functools
import hashlib
import itertools
import json
import math
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import raylab
from raylab import metrics as _metrics
from raylab.errors import ConfigError
from raylab.experiment.answers import ANSWERS
from raylab.keypath import apply_override, parse_key_path
from raylab.keypath import deepcopy as _deepcopy
from raylab.keypath import get_value as _get_value

__all__ = [
    "ANALYSES",
    "COMPUTED",
    "FIGURES",
    "MASKED_SUFFIX",
    "Experiment",
    "TimingRule",
    "Variant",
    "build_scene",
    "canonical_json",
    "config_hash",
    "load_experiment",
    "variant_hash",
]

_REQUIRED = object()

#: Extra analyses an experiment may request: name -> {option: default} (``_REQUIRED``: no
#: default). The report draws them (``raylab.report``):
#:
#: - ``scanline_profile``: intensity along one image row and its derivative, for every listed
#:   variant (Gouraud's Mach bands show as jumps in the derivative); ``log_y`` draws the
#:   intensity on a log axis.
#: - ``sweep``: a metric (default: the report's error metric) and the median time against the
#:   levels of grid axis ``x``, one line per combination of the other axes; ``time`` is
#:   ``"ratio"`` (time over the time of the variant's reference) or ``"seconds"``, of the
#:   whole render or, with ``stage``, of one stage of the statistics (e.g. ``"shading"``;
#:   ``"shading+shadow"``: the fused pipeline's call, or an unfused frame's shading plus shadow);
#:   ``fit_slope`` fits ``log metric = a + b log x`` per line (needs numeric levels);
#:   ``x_values`` (a table level -> number) draws only those levels of ``x``, at those
#:   positions (a named axis such as transparency's ``specimen`` swept one quantity at a
#:   time), labelled ``x_label``.
#: - ``blinn_fit``: for each Phong exponent, the Blinn-Phong exponent fitted to it at each
#:   view angle (``raylab.analysis.fit_blinn_exponent``), and the residuals.
#: - ``spot_polar``: goniometric (polar) diagrams of ``cos^c γ`` inside the cutoff.
#: - ``albedo``: the directional albedo of each specular model in ``models`` against the view
#:   angle, one panel per exponent (``raylab.brdf.albedo``).
#: - ``lobes``: each model's lobe in the plane of incidence, the light at ``light_angle_deg``.
#: - ``reciprocity``: each model's ``f(ωi, ωo) / f(ωo, ωi)`` over the plane of incidence.
#: - ``ggx_fit``: each model's exponent and scale fitted to GGX per ``roughness`` (index ``ior``)
#:   and the error left (``raylab.brdf.fit``).
ANALYSES: dict[str, dict[str, Any]] = {
    "scanline_profile": {"row_fraction": 0.5, "variants": None, "channel": "luminance", "log_y": False},
    "sweep": {"x": _REQUIRED, "metric": None, "log_x": False, "log_y": True, "time": "ratio",
              "stage": None, "fit_slope": False, "x_values": None, "x_label": None},
    "blinn_fit": {"phong_exponents": [1, 8, 32, 128], "view_angles_deg": [0, 30, 60, 80],
                  "domain": "hemisphere"},
    "spot_polar": {"exponents": [1, 4, 32], "cutoff_deg": 90.0},
    "albedo": {"models": None, "exponents": [1, 10, 100]},
    "lobes": {"models": None, "exponent": 20.0, "light_angle_deg": 45.0},
    "reciprocity": {"models": None, "exponent": 20.0},
    "ggx_fit": {"models": ["phong", "blinn-phong", "phong-normalized", "blinn-phong-normalized"],
                "roughness": [0.1, 0.25, 0.5], "ior": 1.5},
}

#: Override values computed at load time: ``{ computed = NAME, option = value }`` -> options
#: and defaults. ``blinn_equivalent``: the Blinn-Phong exponent fitted to the Phong exponent
#: already at the key path, for the view angle ``view_angle_deg`` (degrees, [0, 90)) over
#: ``domain`` ("plane" or "hemisphere").
#: ``ggx_fit``: the exponent (``quantity = "exponent"``) or the scale (``"scale"``: the colour
#: already at the key path times it) of the specular model ``model`` fitted to GGX of the
#: roughness, ior and extinction the variant's material ``material`` (a key path) has by then
#: (``raylab.brdf.fit.fit_to_ggx``).
COMPUTED: dict[str, dict[str, Any]] = {
    "blinn_equivalent": {"view_angle_deg": _REQUIRED, "domain": "hemisphere"},
    "ggx_fit": {"model": _REQUIRED, "quantity": _REQUIRED, "material": "objects[0].material"},
}

_EXPERIMENT_KEYS = {
    "name", "question", "scene", "reference", "warmup", "min_repeats", "max_repeats", "time_budget",
    "metrics", "data_range", "full_scale", "analysis", "reference_per", "mask", "figures", "answer",
}

#: Figures a report can show, named in ``experiment.figures`` (in the order given):
#: ``front`` error against time with each reference group's noise-aware front; ``images`` each
#: variant's image and error map; ``stages`` where each frame's time goes; ``stability`` rays,
#: plan and the hard-case counters per variant; ``analysis`` every ``experiment.analysis``
#: entry (``analysis:I`` one of them).
FIGURES = ("front", "images", "stages", "stability", "analysis")
_DEFAULT_FIGURES = ("front", "analysis", "images", "stages", "stability")


@dataclass(frozen=True)
class TimingRule:
    """How a variant's frame time is measured (see :mod:`raylab.experiment.timing`).

    ``warmup`` untimed renders first (the first one's time is kept as ``first_call_seconds``:
    kernel loading and the BVH build land there); then timed renders, interleaved with the other
    variants of the same reference group, at least ``min_repeats`` and then until the
    ``confidence`` interval of the median lies within ``target`` (relative) of it, or
    ``max_repeats``, or ``budget_seconds`` of timed renders.
    """

    warmup: int = 1
    min_repeats: int = 5
    max_repeats: int = 100
    budget_seconds: float = 0.5
    target: float = 0.05
    confidence: float = 0.95

    def as_dict(self) -> dict[str, Any]:
        return {"method": "adaptive-interleaved", "warmup": self.warmup, "min_repeats": self.min_repeats,
                "max_repeats": self.max_repeats, "budget_seconds": self.budget_seconds,
                "target_relative_halfwidth": self.target, "confidence": self.confidence}
_MASK_KEYS = {"object", "objects"}

#: Suffix of a metric's column when it is computed over the ``experiment.mask`` pixels only.
MASKED_SUFFIX = "_masked"
_TOP_KEYS = {"experiment", "scene", "common", "variants", "grid"}
_NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


# --------------------------------------------------------------------------- config


@dataclass(frozen=True)
class Variant:
    """One variant of an experiment.

    Attributes
    ----------
    name : str
        As written in the config (or generated by the grid); any non-empty string.
    stem : str
        File-name stem of its outputs (``name`` with unsafe characters replaced).
    overrides : dict[str, object]
        Key path -> value, as applied to the base scene (``[common]`` first).
    scene_data : dict
        The resolved scene dict (base scene + overrides, scaled by ``--full``).
    levels : dict[str, str]
        Grid axis label -> this variant's level (empty for an explicit variant).
    reference : str
        The variant this one is measured against (its own name for a reference).
    computed : dict[str, dict]
        Key path -> ``{computed spec..., "from": input value, "value": result}`` for the
        override values computed at load time.
    order : int
        Position in the config (explicit variants, then the grid): the order of the
        results table, after the reference.
    """

    name: str
    stem: str
    overrides: dict[str, Any]
    scene_data: dict[str, Any]
    levels: dict[str, str] = field(default_factory=dict)
    reference: str = ""
    computed: dict[str, dict[str, Any]] = field(default_factory=dict)
    order: int = 0


@dataclass(frozen=True)
class Experiment:
    """A validated experiment config; ``variants[0]`` is the reference.

    Attributes
    ----------
    name, question : str
    source : pathlib.Path
        The experiment TOML file.
    scene_source : str
        The base scene's file, or the experiment file for an inline ``[scene]``.
    scene_base_dir : pathlib.Path
        Directory relative to which the scene's mesh paths resolve.
    reference : str
    timing : TimingRule
    metrics : tuple[str, ...]
    data_range : float
    full : bool
    full_scale : int
    analysis : tuple[dict, ...]
        Validated ``experiment.analysis`` entries, ``{"type": NAME, option: value}``.
    figures : tuple[str, ...]
        The figures that answer the question, in order (``FIGURES``; ``analysis:I`` expanded).
    answer : str or None
        Name of the function of :data:`raylab.experiment.answers.ANSWERS` that states the answer
        (None: the generic statement of each group's front).
    variants : tuple[Variant, ...]
        References first (``reference``, then the other ``reference_per`` references), then
        the others in config order (explicit variants, then the grid).
    axes : tuple[str, ...]
        Grid axis labels, in config order.
    reference_per : tuple[str, ...]
        The grid axes that have one reference per level combination.
    mask : tuple[str, ...]
        ``experiment.mask``'s object names (empty: no masked metrics).
    mask_indices : dict[str, tuple[int, ...]]
        Variant name -> the indices of the ``mask`` objects in that variant's
        ``scene.objects`` (resolved per scene).
    """

    name: str
    question: str
    source: Path
    scene_source: str
    scene_base_dir: Path
    reference: str
    timing: TimingRule
    metrics: tuple[str, ...]
    data_range: float
    full: bool
    full_scale: int
    analysis: tuple[dict[str, Any], ...]
    variants: tuple[Variant, ...]
    figures: tuple[str, ...] = _DEFAULT_FIGURES
    answer: str | None = None
    axes: tuple[str, ...] = ()
    reference_per: tuple[str, ...] = ()
    mask: tuple[str, ...] = ()
    mask_indices: dict[str, tuple[int, ...]] = field(default_factory=dict, repr=False)
    source_text: str = field(default="", repr=False)

    @property
    def masked_metrics(self) -> tuple[str, ...]:
        """Column names of the masked metrics (``NAME_masked``), empty without a mask."""
        return tuple(m + MASKED_SUFFIX for m in self.metrics) if self.mask else ()

    def resolved(self, threads: int) -> dict[str, Any]:
        """The resolved config: everything that determines the results (hashed for the run id).

        Parameters
        ----------
        threads : int
            The render thread count (timings depend on it).

        Returns
        -------
        dict
            JSON-able; contains no file-system paths, so the hash does not depend on where
            the repository lives.
        """
        settings = {
            "name": self.name,
            "question": self.question,
            "reference": self.reference,
            "timing": self.timing.as_dict(),
            "figures": list(self.figures),
            "answer": self.answer,
            "metrics": list(self.metrics),
            "data_range": self.data_range,
            "full": self.full,
            "full_scale": self.full_scale,
            "analysis": list(self.analysis),
            "axes": list(self.axes),
            "reference_per": list(self.reference_per),
        }
        if self.mask:  # only when set, so configs without a mask keep their run ids
            settings["mask"] = {"objects": list(self.mask)}
        return {
            "raylab_version": raylab.__version__,
            "threads": int(threads),
            "experiment": settings,
            "variants": [
                {"name": v.name, "stem": v.stem, "overrides": v.overrides, "scene": v.scene_data,
                 "levels": v.levels, "reference": v.reference, "computed": v.computed}
                for v in self.variants
            ],
        }


def canonical_json(obj: Any) -> str:
    """Keys sorted, no whitespace, ASCII only; values TOML cannot hold (dates) as ``str``."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"), ensure_ascii=True, default=str)


def config_hash(resolved: dict[str, Any]) -> str:
    """SHA-256 (hex) of the canonical JSON of a resolved config.

    Parameters
    ----------
    resolved : dict
        From :meth:`Experiment.resolved`.

    Returns
    -------
    str
        64 hex digits; the run id is its first 12.

    Notes
    -----
    Canonical JSON: keys sorted, no whitespace, ASCII only; values TOML cannot hold
    (dates) are converted with ``str``.
    """
    return hashlib.sha256(canonical_json(resolved).encode("ascii")).hexdigest()


def variant_hash(experiment: Experiment, variant: Variant, threads: int, backend: str) -> str:
    """SHA-256 (hex) of what one variant's results depend on: its resolved scene and overrides,
    its reference's scene (its metrics are measured against it), the timing rule, the metrics,
    the mask, the render threads, raylab's version and the ray casting backend.

    The name of a variant's task on a cluster and of its results (``variant_hash`` in its
    ``.stats.json`` and ``.done.json``): two variants of equal hash give the same images and
    metrics wherever they run.
    """
    reference = next(v for v in experiment.variants if v.name == variant.reference)
    identity = {
        "raylab_version": raylab.__version__,
        "backend": backend,
        "threads": int(threads),
        "timing": experiment.timing.as_dict(),
        "metrics": list(experiment.metrics),
        "data_range": experiment.data_range,
        "mask": list(experiment.mask),
        "variant": {"name": variant.name, "stem": variant.stem, "scene": variant.scene_data,
                    "overrides": variant.overrides, "computed": variant.computed},
        "reference": {"name": reference.name, "scene": reference.scene_data},
    }
    return config_hash(identity)


def _format_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return value
    if isinstance(value, (int, float)):
        return repr(value)
    return canonical_json(value)


def _stem_for(name: str, taken: set[str]) -> str:
    stem = re.sub(r"[^A-Za-z0-9._=,+-]", "_", name).lstrip(".")[:80] or "variant"
    if stem in taken or stem.lower() in {"table", "report", "config", "provenance", "experiment"}:
        stem = f"{stem}-{hashlib.sha1(name.encode()).hexdigest()[:8]}"
    taken.add(stem)
    return stem


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def load_experiment(path: str | os.PathLike, *, full: bool = False) -> Experiment:
    """Read and validate an experiment TOML, resolving every variant's scene dict.

    Parameters
    ----------
    path : path-like
        The experiment file.
    full : bool
        Scale every variant's ``camera.width`` and ``camera.height`` by ``full_scale``.

    Returns
    -------
    Experiment
        Every variant's scene is also validated with ``raylab.config.scene_from_dict``
        here, so a bad value stops the run before anything renders.

    Raises
    ------
    raylab.errors.ConfigError
        Unreadable or malformed TOML, an unknown key, a wrong type or value (naming the
        file, the key path and the value). A scene error caused by a variant names the
        experiment file and the variant.
    """
    from raylab.config import read_toml

    path = Path(path)
    src = str(path)
    data = read_toml(path)
    try:
        source_text = path.read_text(encoding="utf-8")
    except OSError:  # read_toml succeeded, so this is unlikely; the text is informative only
        source_text = ""

    for key in data:
        if key not in _TOP_KEYS:
            raise ConfigError(src, key, data[key], f"unknown top-level key; allowed: {sorted(_TOP_KEYS)}")
    exp = data.get("experiment")
    if not isinstance(exp, dict):
        raise ConfigError(src, "experiment", exp, "missing or not a table: an experiment needs [experiment]")
    if "repeats" in exp:  # the fixed count timed 1-20 ms frames as noise: say what replaced it
        raise ConfigError(src, "experiment.repeats", exp["repeats"],
                          "replaced by min_repeats (default 5), max_repeats and time_budget: timing now "
                          "repeats until the median's 95% interval is within 5%")
    for key in exp:
        if key not in _EXPERIMENT_KEYS:
            raise ConfigError(src, f"experiment.{key}", exp[key],
                              f"unknown key; allowed: {sorted(_EXPERIMENT_KEYS)}")

    def need_str(key: str) -> str:
        value = exp.get(key)
        if not isinstance(value, str) or not value.strip():
            raise ConfigError(src, f"experiment.{key}", value, "required, a non-empty string")
        return value

    name = need_str("name")
    if not _NAME_RE.match(name):
        raise ConfigError(src, "experiment.name", name,
                          "must be letters, digits, '_', '.', '-' (it names the results folder)")
    question = need_str("question")
    reference = need_str("reference")

    def int_key(key: str, default: int, minimum: int) -> int:
        value = exp.get(key, default)
        if not _is_int(value) or value < minimum:
            raise ConfigError(src, f"experiment.{key}", value, f"must be an integer >= {minimum}")
        return value

    warmup = int_key("warmup", 1, 1)
    min_repeats = int_key("min_repeats", 5, 1)
    max_repeats = int_key("max_repeats", max(100, min_repeats), min_repeats)
    budget = exp.get("time_budget", 0.5)
    if not _is_number(budget) or not math.isfinite(budget) or budget < 0:
        raise ConfigError(src, "experiment.time_budget", budget, "must be a finite number of seconds >= 0")
    timing = TimingRule(warmup=warmup, min_repeats=min_repeats, max_repeats=max_repeats,
                        budget_seconds=float(budget))
    answer = exp.get("answer")
    if answer is not None and answer not in ANSWERS:
        raise ConfigError(src, "experiment.answer", answer, f"unknown answer function; known: {sorted(ANSWERS)}")
    full_scale = int_key("full_scale", 4, 1)

    data_range = exp.get("data_range", 1.0)
    if not _is_number(data_range) or not math.isfinite(data_range) or data_range <= 0:
        raise ConfigError(src, "experiment.data_range", data_range, "must be a finite number > 0")
    data_range = float(data_range)

    metric_names = exp.get("metrics", list(_metrics.METRICS))
    if not isinstance(metric_names, list) or not metric_names:
        raise ConfigError(src, "experiment.metrics", metric_names, "must be a non-empty list of metric names")
    for i, m in enumerate(metric_names):
        if m not in _metrics.METRICS:
            raise ConfigError(src, f"experiment.metrics[{i}]", m, f"unknown metric; known: {list(_metrics.METRICS)}")
    if len(set(metric_names)) != len(metric_names):
        raise ConfigError(src, "experiment.metrics", metric_names, "lists a metric twice")

    mask_names = _mask_names(src, exp.get("mask"))

    analysis_raw = exp.get("analysis", [])
    if not isinstance(analysis_raw, list):
        raise ConfigError(src, "experiment.analysis", analysis_raw,
                          "must be a list of analysis names or {type = NAME, ...} tables")

    # Base scene: a path or an inline table, exactly one.
    if ("scene" in exp) == ("scene" in data):
        raise ConfigError(src, "experiment.scene", exp.get("scene"),
                          "give exactly one of experiment.scene (a path) or an inline [scene] table")
    if "scene" in exp:
        rel = exp["scene"]
        if not isinstance(rel, str) or not rel:
            raise ConfigError(src, "experiment.scene", rel, "must be a path to a scene TOML")
        scene_path = (path.parent / rel)
        if not scene_path.is_file():
            raise ConfigError(src, "experiment.scene", rel, f"scene file not found ({scene_path})")
        base = read_toml(scene_path)
        scene_source, scene_base_dir = str(scene_path), scene_path.parent
    else:
        base = data["scene"]
        if not isinstance(base, dict):
            raise ConfigError(src, "scene", base, "must be a table")
        scene_source, scene_base_dir = src, path.parent

    common = data.get("common", {})
    if not isinstance(common, dict):
        raise ConfigError(src, "common", common, "must be a table of key path = value overrides")

    # Variants: explicit, then the grid. Each is a list of override steps applied in order.
    declared: list[tuple[str, list[tuple[str, Any, str]], dict[str, str]]] = []
    variants_table = data.get("variants", {})
    if not isinstance(variants_table, dict):
        raise ConfigError(src, "variants", variants_table, "must be a table of variant tables")
    for vname, overrides in variants_table.items():
        if not isinstance(overrides, dict):
            raise ConfigError(src, f"variants.{vname}", overrides,
                              "must be a table of key path = value overrides")
        declared.append((vname, [(k, v, f"variants.{vname}.{k}") for k, v in overrides.items()], {}))

    grid = data.get("grid", {})
    if not isinstance(grid, dict):
        raise ConfigError(src, "grid", grid, "must be a table of key path = [values] or named axis tables")
    axes = _grid_axes(src, grid)
    axis_labels = [label for label, _ in axes]
    existing = {n for n, _, _ in declared}
    for combo in (itertools.product(*(levels for _, levels in axes)) if axes else ()):
        vname = ",".join(f"{label}={level}" for label, (level, _) in zip(axis_labels, combo))
        if vname in existing:
            raise ConfigError(src, "grid", vname, "the grid generates a variant name already used")
        existing.add(vname)
        steps = [step for _, level_steps in combo for step in level_steps]
        declared.append((vname, steps, {label: level for label, (level, _) in zip(axis_labels, combo)}))

    if not declared:
        raise ConfigError(src, "variants", {}, "no variants: give [variants.NAME] tables or a [grid]")
    names = [n for n, _, _ in declared]
    if reference not in names:
        shown = names if len(names) <= 8 else names[:8] + ["..."]
        raise ConfigError(src, "experiment.reference", reference, f"not a variant name; variants: {shown}")

    reference_per = exp.get("reference_per", [])
    if not isinstance(reference_per, list) or not all(isinstance(a, str) for a in reference_per):
        raise ConfigError(src, "experiment.reference_per", reference_per, "must be a list of grid axis labels")
    for i, label in enumerate(reference_per):
        if label not in axis_labels:
            raise ConfigError(src, f"experiment.reference_per[{i}]", label,
                              f"not a grid axis; axes: {axis_labels}")
    if len(set(reference_per)) != len(reference_per):
        raise ConfigError(src, "experiment.reference_per", reference_per, "lists an axis twice")
    levels_of = {n: lv for n, _, lv in declared}
    if reference_per and not levels_of[reference]:
        raise ConfigError(src, "experiment.reference", reference,
                          "with reference_per, the reference must be a grid variant")
    by_levels = {tuple(sorted(lv.items())): n for n, _, lv in declared if lv}
    reference_of = {}
    for vname, _, lv in declared:
        if lv and reference_per:
            want = {a: (lv[a] if a in reference_per else levels_of[reference][a]) for a in axis_labels}
            reference_of[vname] = by_levels[tuple(sorted(want.items()))]
        else:
            reference_of[vname] = reference
    config_order = {n: i for i, n in enumerate(names)}
    # References first (the reference, then the group references), stable otherwise.
    declared.sort(key=lambda item: (item[0] != reference, reference_of[item[0]] != item[0]))

    measured = list(metric_names) + ([m + MASKED_SUFFIX for m in metric_names] if mask_names else [])
    axis_levels = {label: [lv for lv, _ in levels] for label, levels in axes}
    analysis = [_analysis_entry(src, i, a, names, axis_levels, measured) for i, a in enumerate(analysis_raw)]
    figures = _figure_names(src, exp.get("figures", list(_DEFAULT_FIGURES)), len(analysis))

    variants: list[Variant] = []
    taken: set[str] = set()
    common_steps = [(k, v, f"common.{k}") for k, v in common.items()]
    for vname, steps, lv in declared:
        scene_data = _deepcopy(base)
        merged: dict[str, Any] = {}
        computed: dict[str, dict[str, Any]] = {}
        for key, value, where in common_steps + steps:
            try:
                if _is_computed(value):
                    spec = value
                    source_value = _get_value(scene_data, key)
                    value = _compute_value(src, where, spec, source_value, scene_data)
                    computed[key] = {**spec, "from": source_value, "value": value}
                apply_override(scene_data, key, value)
            except ValueError as exc:
                raise ConfigError(src, where, value, str(exc)) from None
            merged[key] = _deepcopy(value)
        if full:
            camera = scene_data.get("camera")
            for key in ("width", "height"):
                if not isinstance(camera, dict) or not _is_int(camera.get(key)):
                    raise ConfigError(scene_source, f"camera.{key}", (camera or {}).get(key) if isinstance(camera, dict) else None,
                                      "--full needs an explicit integer camera width and height to scale")
                camera[key] = camera[key] * full_scale
        variants.append(Variant(vname, _stem_for(vname, taken), merged, scene_data, levels=dict(lv),
                                reference=reference_of[vname], computed=computed, order=config_order[vname]))

    experiment = Experiment(
        name=name, question=question, source=path, scene_source=scene_source,
        scene_base_dir=scene_base_dir, reference=reference, timing=timing, figures=figures, answer=answer,
        metrics=tuple(metric_names), data_range=data_range, full=bool(full), full_scale=full_scale,
        analysis=tuple(analysis), variants=tuple(variants), axes=tuple(axis_labels),
        reference_per=tuple(reference_per), mask=mask_names, source_text=source_text,
    )
    for variant in experiment.variants:  # validate every scene before anything renders
        scene = build_scene(experiment, variant)
        if mask_names:
            index = {o.name: i for i, o in enumerate(scene.objects)}
            for j, mname in enumerate(mask_names):
                if mname not in index:
                    where = "experiment.mask.object" if "object" in exp["mask"] else f"experiment.mask.objects[{j}]"
                    raise ConfigError(src, where, mname,
                                      f"no object of that name in variant {variant.name!r}'s scene; "
                                      f"objects: {sorted(index)[:12]}")
            experiment.mask_indices[variant.name] = tuple(index[m] for m in mask_names)
    return experiment


def _mask_names(src: str, mask: Any) -> tuple[str, ...]:
    """Validate ``experiment.mask`` (``{ object = NAME }`` or ``{ objects = [NAME, ...] }``)."""
    if mask is None:
        return ()
    if not isinstance(mask, dict):
        raise ConfigError(src, "experiment.mask", mask,
                          "must be a table: { object = \"NAME\" } or { objects = [\"NAME\", ...] }")
    for key in mask:
        if key not in _MASK_KEYS:
            raise ConfigError(src, f"experiment.mask.{key}", mask[key], f"unknown key; allowed: {sorted(_MASK_KEYS)}")
    if len(mask) != 1:
        raise ConfigError(src, "experiment.mask", mask, "give exactly one of 'object' (a name) or 'objects' (a list)")
    if "object" in mask:
        value = mask["object"]
        if not isinstance(value, str) or not value:
            raise ConfigError(src, "experiment.mask.object", value, "must be a non-empty object name")
        return (value,)
    value = mask["objects"]
    if not isinstance(value, list) or not value:
        raise ConfigError(src, "experiment.mask.objects", value, "must be a non-empty list of object names")
    for j, v in enumerate(value):
        if not isinstance(v, str) or not v:
            raise ConfigError(src, f"experiment.mask.objects[{j}]", v, "must be a non-empty object name")
    if len(set(value)) != len(value):
        raise ConfigError(src, "experiment.mask.objects", value, "lists an object twice")
    return tuple(value)


def _grid_axes(src: str, grid: dict[str, Any]) -> list[tuple[str, list[tuple[str, list[tuple[str, Any, str]]]]]]:
    """The grid's axes: ``[(label, [(level, [(key path, value, where), ...]), ...]), ...]``.

    ``key = [values]`` is a plain axis labelled by the last name of the key path (the whole
    path where two plain axes share it); ``[grid.LABEL]`` with ``LEVEL = { path = value }``
    tables is a named axis.
    """
    plain_labels: dict[str, str] = {}
    for key, values in grid.items():
        if isinstance(values, dict):
            continue
        if not isinstance(values, list) or not values:
            raise ConfigError(src, f"grid.{key}", values,
                              "must be a non-empty list of values (or a table of named levels)")
        try:
            plain_labels[key] = [p for p in parse_key_path(key) if isinstance(p, str)][-1]
        except ValueError as exc:
            raise ConfigError(src, f"grid.{key}", values, str(exc)) from None
    counts = list(plain_labels.values())
    axes = []
    for key, values in grid.items():
        if isinstance(values, dict):
            label = key
            if not _NAME_RE.match(label) or "=" in label or "," in label:
                raise ConfigError(src, f"grid.{key}", values,
                                  "a named axis label must be letters, digits, '_', '.', '-'")
            if not values:
                raise ConfigError(src, f"grid.{key}", values, "a named axis needs at least one level")
            levels = []
            for level, overrides in values.items():
                if not isinstance(overrides, dict) or "," in level or "=" in level or not level:
                    raise ConfigError(src, f"grid.{key}.{level}", overrides,
                                      "a level is LEVEL = { key path = value, ... } (no ',' or '=' in LEVEL)")
                levels.append((level, [(k, v, f"grid.{key}.{level}.{k}") for k, v in overrides.items()]))
        else:
            label = plain_labels[key] if counts.count(plain_labels[key]) == 1 else key
            levels = [(_format_value(v), [(key, v, f"grid.{key}")]) for v in values]
            formatted = [lv for lv, _ in levels]
            if len(set(formatted)) != len(formatted):
                raise ConfigError(src, f"grid.{key}", values, "lists a value twice")
        axes.append((label, levels))
    labels = [label for label, _ in axes]
    for label in labels:
        if labels.count(label) > 1:
            raise ConfigError(src, "grid", label, "two grid axes have the same label")
    return axes


def _is_computed(value: Any) -> bool:
    return isinstance(value, dict) and "computed" in value


@functools.lru_cache(maxsize=256)
def _blinn_equivalent(phong_exponent: float, view_angle_deg: float, domain: str) -> float:
    from raylab.analysis import fit_blinn_exponent

    return fit_blinn_exponent(phong_exponent, view_angle_deg, domain=domain).exponent


def _ggx_fit_value(src: str, where: str, args: dict[str, Any], source_value: Any, scene_data) -> Any:
    """``computed = "ggx_fit"`` (see ``COMPUTED``)."""
    from raylab.brdf.fit import fit_to_ggx
    from raylab.shading.specular import SPECULAR

    if args["model"] not in SPECULAR.names:
        raise ConfigError(src, f"{where}.model", args["model"], f"not a specular model; known: {list(SPECULAR.names)}")
    if args["quantity"] not in ("exponent", "scale"):
        raise ConfigError(src, f"{where}.quantity", args["quantity"], "must be 'exponent' or 'scale'")
    try:
        material = _get_value(scene_data, args["material"])
    except (KeyError, IndexError, TypeError, ValueError):
        material = None
    if not isinstance(material, dict) or not _is_number(material.get("roughness")):
        raise ConfigError(src, f"{where}.material", args["material"], "needs a material table with a roughness there")
    ior, extinction = material.get("ior", 1.0), material.get("extinction", 0.0)
    if not (_is_number(ior) and _is_number(extinction)):
        raise ConfigError(src, f"{where}.material", args["material"], "needs a single number ior and extinction")
    fit = fit_to_ggx(args["model"], float(material["roughness"]), ior=float(ior), extinction=float(extinction))
    if args["quantity"] == "exponent":
        return fit.exponent
    if not isinstance(source_value, list) or not all(_is_number(v) for v in source_value):
        raise ConfigError(src, where, source_value, "ggx_fit's scale multiplies a colour at this key path")
    return [fit.scale * float(v) for v in source_value]


def _compute_value(src: str, where: str, spec: dict[str, Any], source_value: Any, scene_data=None) -> Any:
    """Evaluate a ``{ computed = NAME, ... }`` override value (see ``COMPUTED``)."""
    name = spec.get("computed")
    if name not in COMPUTED:
        raise ConfigError(src, f"{where}.computed", name, f"unknown computed value; known: {sorted(COMPUTED)}")
    options = COMPUTED[name]
    for option, value in spec.items():
        if option != "computed" and option not in options:
            raise ConfigError(src, f"{where}.{option}", value, f"unknown option; allowed: {sorted(options)}")
    args = {}
    for option, default in options.items():
        if option not in spec and default is _REQUIRED:
            raise ConfigError(src, f"{where}.{option}", None, "required option is missing")
        args[option] = spec.get(option, default)
    if name == "ggx_fit":
        return _ggx_fit_value(src, where, args, source_value, scene_data)
    # name == "blinn_equivalent"
    if not _is_number(source_value) or not source_value > 0:
        raise ConfigError(src, where, source_value, "blinn_equivalent needs a Phong exponent > 0 at this key path")
    view = args["view_angle_deg"]
    if not _is_number(view) or not 0.0 <= view < 90.0:
        raise ConfigError(src, f"{where}.view_angle_deg", view, "must be a number in [0, 90)")
    if args["domain"] not in ("plane", "hemisphere"):
        raise ConfigError(src, f"{where}.domain", args["domain"], "must be 'plane' or 'hemisphere'")
    return _blinn_equivalent(float(source_value), float(view), args["domain"])


def _analysis_entry(src: str, index: int, entry: Any, variant_names: list[str],
                    axes: dict[str, list[str]] | None = None, metric_names: Sequence[str] = ()) -> dict[str, Any]:
    """Validate one ``experiment.analysis`` entry into ``{"type": NAME, option: value, ...}``."""
    key = f"experiment.analysis[{index}]"
    if isinstance(entry, str):
        entry = {"type": entry}
    if not isinstance(entry, dict) or entry.get("type") not in ANALYSES:
        shown = entry.get("type") if isinstance(entry, dict) else entry
        raise ConfigError(src, key, shown, f"unknown analysis; known: {sorted(ANALYSES)}")
    options = ANALYSES[entry["type"]]
    out: dict[str, Any] = {"type": entry["type"]}
    for option, value in entry.items():
        if option != "type" and option not in options:
            raise ConfigError(src, f"{key}.{option}", value, f"unknown option; allowed: {sorted(options)}")

    def fail(option, value, reason):
        raise ConfigError(src, f"{key}.{option}", value, reason)

    def number_list(option, value, lo, hi, lo_open=False, hi_open=False):
        if not isinstance(value, list) or not value or not all(_is_number(v) for v in value):
            fail(option, value, "must be a non-empty list of numbers")
        for j, v in enumerate(value):
            if not math.isfinite(v) or v < lo or v > hi or (lo_open and v == lo) or (hi_open and v == hi):
                fail(f"{option}[{j}]", v, f"must lie in {'(' if lo_open else '['}{lo}, {hi}{')' if hi_open else ']'}")
        return [float(v) for v in value]

    for option, default in options.items():
        if option not in entry and default is _REQUIRED:
            fail(option, None, "required option is missing")
        value = entry.get(option, default)
        if option == "row_fraction":
            if not _is_number(value) or not 0.0 <= value <= 1.0:
                fail(option, value, "must be a number in [0, 1]: row = min(H - 1, floor(row_fraction * H)), 0 = top")
            value = float(value)
        elif option == "channel" and value not in ("luminance", "r", "g", "b"):
            fail(option, value, "must be 'luminance', 'r', 'g' or 'b'")
        elif option == "variants":
            if value is None:
                value = list(variant_names)
            if not isinstance(value, list) or not value:
                fail(option, value, "must be a non-empty list of variant names")
            for j, v in enumerate(value):
                if v not in variant_names:
                    fail(f"{option}[{j}]", v, "not a variant name")
        elif option in ("log_x", "log_y", "fit_slope") and not isinstance(value, bool):
            fail(option, value, "must be true or false")
        elif option == "x" and value not in (axes or {}):
            fail(option, value, f"not a grid axis; axes: {list(axes or {})}")
        elif option == "x_values" and value is not None:
            levels = (axes or {}).get(entry.get("x"), [])
            if not isinstance(value, dict) or not value:
                fail(option, value, "must be a table of axis level = number")
            for level, number in value.items():
                if level not in levels:
                    fail(f"{option}.{level}", number, f"not a level of axis {entry.get('x')!r}; levels: {levels[:12]}")
                if not _is_number(number) or not math.isfinite(number):
                    fail(f"{option}.{level}", number, "must be a finite number")
            value = {k: float(v) for k, v in value.items()}
        elif option == "x_label" and value is not None and (not isinstance(value, str) or not value):
            fail(option, value, "must be a non-empty string")
        elif option == "metric" and value is not None and value not in metric_names:
            fail(option, value, f"not a measured metric; metrics: {list(metric_names)}")
        elif option == "stage" and value is not None and (not isinstance(value, str) or not value):
            fail(option, value, "must be a render stage name, e.g. 'shading'")
        elif option == "time" and value not in ("ratio", "seconds"):
            fail(option, value, "must be 'ratio' or 'seconds'")
        elif option == "phong_exponents":
            value = number_list(option, value, 0.0, math.inf, lo_open=True)
        elif option == "view_angles_deg":
            value = number_list(option, value, 0.0, 90.0, hi_open=True)
        elif option == "exponents":
            value = number_list(option, value, 0.0, 1e6)
        elif option == "models":
            from raylab.shading.specular import SPECULAR

            if value is None:
                value = list(SPECULAR.names)
            if not isinstance(value, list) or not value:
                fail(option, value, "must be a non-empty list of specular model names")
            for j, v in enumerate(value):
                if v not in SPECULAR.names:
                    fail(f"{option}[{j}]", v, f"not a specular model; known: {list(SPECULAR.names)}")
        elif option == "exponent":
            if not _is_number(value) or not 0.0 <= value <= 1e6:
                fail(option, value, "must be a number in [0, 1e6]")
            value = float(value)
        elif option == "light_angle_deg":
            if not _is_number(value) or not 0.0 <= value < 90.0:
                fail(option, value, "must be a number in [0, 90)")
            value = float(value)
        elif option == "roughness":
            value = number_list(option, value, 0.001, 1.0)
        elif option == "ior":
            if not _is_number(value) or not 0.0 < value <= 100.0:
                fail(option, value, "must be a number in (0, 100]")
            value = float(value)
        elif option == "cutoff_deg":
            if not _is_number(value) or not 0.0 <= value <= 180.0:
                fail(option, value, "must be a number in [0, 180]")
            value = float(value)
        elif option == "domain" and value not in ("plane", "hemisphere"):
            fail(option, value, "must be 'plane' or 'hemisphere'")
        out[option] = value
    return out


def build_scene(experiment: Experiment, variant: Variant):
    """Scene object of one variant; a scene ConfigError is re-issued naming the variant."""
    from raylab.config import scene_from_dict

    try:
        return scene_from_dict(_deepcopy(variant.scene_data), source=experiment.scene_source,
                               base_dir=experiment.scene_base_dir)
    except ConfigError as err:
        if not variant.overrides:
            raise
        raise ConfigError(
            f"{experiment.source} (variant {variant.name!r} of {experiment.scene_source})",
            err.key_path, err.value, err.reason,
        ) from None
    except ValueError as err:  # a scene constructor's own check that the config let through
        raise ConfigError(f"{experiment.source} (variant {variant.name!r} of {experiment.scene_source})",
                          "scene", None, str(err)) from None


def _figure_names(src: str, value: Any, n_analysis: int) -> tuple[str, ...]:
    """``experiment.figures`` validated, ``analysis`` expanded to ``analysis:0``, ``analysis:1``..."""
    if not isinstance(value, list) or not value:
        raise ConfigError(src, "experiment.figures", value, f"must be a non-empty list of {list(FIGURES)}")
    out: list[str] = []
    for i, name in enumerate(value):
        if name == "analysis":
            expanded = [f"analysis:{j}" for j in range(n_analysis)]
        elif isinstance(name, str) and name.startswith("analysis:") and name[9:].isdigit():
            if int(name[9:]) >= n_analysis:
                raise ConfigError(src, f"experiment.figures[{i}]", name,
                                  f"experiment.analysis has {n_analysis} entries")
            expanded = [name]
        elif name in FIGURES:
            expanded = [name]
        else:
            raise ConfigError(src, f"experiment.figures[{i}]", name, f"unknown figure; known: {list(FIGURES)}")
        for e in expanded:
            if e in out:
                raise ConfigError(src, f"experiment.figures[{i}]", name, "names a figure twice")
            out.append(e)
    return tuple(out)
