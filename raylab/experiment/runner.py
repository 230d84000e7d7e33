"""Running an experiment: render each reference group, measure it, time it interleaved, write it.

Per reference group (a reference and the variants measured against it), for the variants not
already done: build each scene and its Embree scene once; render it ``warmup`` times (the first
call's time is kept on its own: kernel loading and the BVH build land there, not in the frame
time); measure it against the reference; time the group's variants together in interleaved
rounds (:func:`raylab.experiment.timing.time_interleaved`); then write each variant's files,
its ``.done.json`` marker last. Everything that can fail for a bad config (an image size that
differs from the reference's, a mask that sees no pixel) fails before the group writes a file,
and a run that fails before its first variant is written leaves no new folder.
"""

from __future__ import annotations

import gc
import json
import os
import sys
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

import numpy as np

import raylab
from raylab import metrics as _metrics
from raylab.errors import ConfigError, UserError
from raylab.experiment.provenance import git_commit, now, provenance
from raylab.experiment.spec import MASKED_SUFFIX, Experiment, Variant, build_scene, config_hash, load_experiment
from raylab.experiment.tables import build_table, write_tables
from raylab.experiment.timing import time_interleaved

__all__ = ["default_experiment_paths", "run_experiment", "run_suite", "stage_breakdown"]

_MARKER_VERSION = 2


def _marker_valid(run_dir: Path, variant: Variant, config_sha: str) -> dict[str, Any] | None:
    marker_path = run_dir / f"{variant.stem}.done.json"
    try:
        marker = json.loads(marker_path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(marker, dict):
        return None
    if (marker.get("config_hash") != config_sha or marker.get("variant") != variant.name
            or marker.get("marker_version") != _MARKER_VERSION):
        return None
    files = marker.get("files", {})
    if not isinstance(files, dict) or not all((run_dir / f).is_file() for f in files.values()):
        return None
    return marker


def stage_breakdown(seconds: list[float], stage_samples: list[dict[str, float]], median: float) -> dict[str, float]:
    """Stage seconds that add up to the median frame time.

    The breakdown of the timed render closest to the median, scaled by ``median / its time``
    (medians of stages taken one by one do not add up to the median frame); ``other`` is the
    remainder: the render's own ``other`` plus the call's overhead around it.
    """
    i = int(np.argmin(np.abs(np.asarray(seconds) - median)))
    scale = median / seconds[i] if seconds[i] > 0 else 0.0
    named = {k: v * scale for k, v in stage_samples[i].items() if k not in ("total", "other")}
    named["other"] = median - sum(named.values())
    return named


class _Frames:
    """One variant's frame function: its scene, and its Embree scene built once for the timing."""

    def __init__(self, scene, render_fn, threads):
        self.geometry, self.build_seconds = None, 0.0
        if render_fn is None:
            from raylab.render import SceneGeometry, render

            t0 = time.perf_counter()
            self.geometry = SceneGeometry(scene, threads=threads, backend=scene.render.backend)
            self.build_seconds = time.perf_counter() - t0
            self.call = lambda: render(scene, threads=threads, geometry=self.geometry)
        else:
            self.call = lambda: render_fn(scene, threads=threads)

    def close(self):
        if self.geometry is not None:
            self.geometry.close()


class _Progress:
    """A tqdm bar on a terminal; otherwise one plain line per finished variant, flushed at once."""

    def __init__(self, name: str, total: int, enabled: bool):
        self.name, self.total, self.count = name, total, 0
        self.enabled = enabled
        self.bar = None
        if enabled and sys.stderr.isatty():
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc=name, unit="variant", file=sys.stderr, leave=True)

    def done(self, variant: str, line: str) -> None:
        self.count += 1
        if self.bar is not None:
            self.bar.set_postfix_str(variant[:40])
            self.bar.update(1)
        elif self.enabled:
            print(f"{self.name} [{self.count}/{self.total}] {variant}: {line}", file=sys.stderr, flush=True)

    def close(self):
        if self.bar is not None:
            self.bar.close()


def _metric_mask(experiment, variant, object_id, reference_object_id) -> np.ndarray:
    """Pixels where the variant or its reference sees a mask object, (H, W) bool."""
    mine = np.isin(object_id, experiment.mask_indices[variant.name])
    theirs = np.isin(reference_object_id, experiment.mask_indices[variant.reference])
    mask = mine | theirs
    if not mask.any():
        raise ConfigError(str(experiment.source), "experiment.mask", list(experiment.mask),
                          f"variant {variant.name!r}: no pixel of it or of its reference "
                          f"{variant.reference!r} sees these objects")
    return mask


def _first_renders(experiment, variant, frames):
    """The warm-up renders: (last result, first call's seconds). Checks the image's shape."""
    t0 = time.perf_counter()
    result = frames.call()
    first = frames.build_seconds + time.perf_counter() - t0  # the BVH build is a one-time cost too
    for _ in range(experiment.timing.warmup - 1):
        result = frames.call()
    image = np.asarray(result.image, dtype=np.float32)
    if image.ndim != 3 or image.shape[-1] != 3:
        raise RuntimeError(f"variant {variant.name!r}: render returned an image of shape {image.shape}")
    object_id = getattr(result, "object_id", None)
    if object_id is not None:
        object_id = np.asarray(object_id, dtype=np.int32)
        if object_id.shape != image.shape[:2]:
            raise RuntimeError(f"variant {variant.name!r}: object_id of shape {object_id.shape} "
                               f"for an image of {image.shape[:2]}")
    elif experiment.mask:
        raise RuntimeError(f"variant {variant.name!r}: experiment.mask needs the render's object_id")
    return result, image, object_id, first


def _measure(experiment, variant, image, object_id, ref, ref_ids):
    """Metrics against the reference (whole frame, and masked), and the FLIP map."""
    if ref.shape != image.shape:
        raise ConfigError(str(experiment.source), f"variants.{variant.name}", image.shape[:2],
                          f"image size differs from the reference's {ref.shape[:2]}: "
                          "variants must keep the reference's resolution")
    flip_mean, flip_map = _metrics.flip(image, ref)  # the error map; FLIP is computed once
    others = [m for m in experiment.metrics if m != "flip"]
    computed = _metrics.compute_metrics(image, ref, others, data_range=experiment.data_range)
    values = {m: (flip_mean if m == "flip" else computed[m]) for m in experiment.metrics}
    masked: dict[str, float] = {}
    mask_info = None
    if experiment.mask:
        mask = _metric_mask(experiment, variant, object_id, ref_ids)
        computed_m = _metrics.compute_metrics(image, ref, others, data_range=experiment.data_range, mask=mask)
        flip_m = float(np.mean(flip_map[mask], dtype=np.float64)) if "flip" in experiment.metrics else None
        masked = {m + MASKED_SUFFIX: (flip_m if m == "flip" else computed_m[m]) for m in experiment.metrics}
        mask_info = {"objects": list(experiment.mask), "object_index": list(experiment.mask_indices[variant.name]),
                     "reference_object_index": list(experiment.mask_indices[variant.reference]),
                     "pixels": int(mask.sum()), "rule": "variant or reference sees one of the objects"}
    return values, masked, mask_info, flip_map


def _write_variant(run_dir, experiment, variant, config_sha, *, image, object_id, flip_map, values, masked,
                   mask_info, timing, render_stats, started):
    from raylab import output
    from raylab.report.figures import error_map_png

    files = {
        "png": f"{variant.stem}.png",
        "npy": f"{variant.stem}.npy",
        "exr": f"{variant.stem}.exr",
        "error_png": f"{variant.stem}.error.png",
        "error_npy": f"{variant.stem}.error.npy",
        "stats": f"{variant.stem}.stats.json",
    }
    if object_id is not None:
        files["object_id"] = f"{variant.stem}.object_id.npy"
    output.write_png(run_dir / files["png"], image)
    output.write_npy(run_dir / files["npy"], image)
    output.write_exr(run_dir / files["exr"], image)
    if object_id is not None:
        output.write_npy(run_dir / files["object_id"], object_id)
    output.write_bytes(run_dir / files["error_png"], error_map_png(flip_map, vmax=1.0))
    output.write_npy(run_dir / files["error_npy"], flip_map.astype(np.float32))
    stats = {
        "variant": variant.name,
        "is_reference": variant.reference == variant.name,
        "reference": variant.reference,
        "levels": variant.levels,
        "overrides": variant.overrides,
        "computed": variant.computed,
        "metrics": values,
        **({"metrics_masked": masked, "mask": mask_info} if experiment.mask else {}),
        "error_map": {"kind": "flip", "mean": values.get("flip"), "vmin": 0.0, "vmax": 1.0, "colormap": "magma"},
        "timing": timing,
        "render": render_stats,
    }
    output.write_json(run_dir / files["stats"], output.json_safe(stats))
    marker = {
        "marker_version": _MARKER_VERSION,
        "config_hash": config_sha,
        "variant": variant.name,
        "files": files,
        "render_calls": timing["render_calls"],
        "started_at": started,
        "finished_at": now(),
        "git_commit": git_commit(),
    }
    output.write_json(run_dir / f"{variant.stem}.done.json", marker)  # LAST: marks completion


def _timing_record(rule, first_call, timed) -> dict[str, Any]:
    iv = timed.interval
    return {
        **rule.as_dict(),
        "first_call_seconds": first_call,
        "wall_seconds": timed.seconds,
        "seconds_median": iv.median,
        "seconds_ci_low": iv.low,
        "seconds_ci_high": iv.high,
        "ci_coverage": iv.coverage,
        "converged": timed.converged,
        "stopped_by": timed.stopped_by,
        "stage_seconds": stage_breakdown(timed.seconds, timed.results, iv.median),
        "render_calls": rule.warmup + len(timed.seconds),
    }


def _groups(experiment: Experiment) -> list[list[Variant]]:
    """Variants by reference, the reference first, groups in the order of their references."""
    groups: dict[str, list[Variant]] = {}
    for v in experiment.variants:  # references come first in experiment.variants
        groups.setdefault(v.reference, []).append(v)
    return [sorted(g, key=lambda v: v.name != v.reference) for g in groups.values()]


def run_experiment(
    path: str | os.PathLike | Experiment,
    *,
    results_root: str | os.PathLike = "results",
    full: bool = False,
    progress: bool = True,
    threads: int | None = None,
    report: bool = True,
    render_fn: Callable[..., Any] | None = None,
) -> Path:
    """Render, time and measure every variant of an experiment; write results and report.

    Parameters
    ----------
    path : path-like or Experiment
        The experiment TOML (or an already loaded :class:`Experiment`).
    results_root : path-like
        Results go to ``results_root/<name>/<run_id>/``.
    full : bool
        Publication resolution (ignored when ``path`` is an Experiment, loaded with its own).
    progress : bool
        A tqdm bar on a terminal; one line per finished variant on a non-terminal stderr.
    threads : int, optional
        Render threads; default ``os.cpu_count()``. Part of the resolved config.
    report : bool
        Write ``report.html`` and its figures at the end.
    render_fn : callable, optional
        ``render_fn(scene, threads=...) -> Render``; default: ``raylab.render.render`` on an
        Embree scene built once per variant.

    Returns
    -------
    pathlib.Path
        The run folder.
    """
    from raylab import output
    from raylab.runtime import keep_freed_memory

    keep_freed_memory()  # the application's choice: timed frames reuse what earlier frames freed
    experiment = path if isinstance(path, Experiment) else load_experiment(path, full=full)
    threads = (os.cpu_count() or 1) if threads is None else int(threads)
    if threads < 1:
        raise ValueError(f"threads must be >= 1, got {threads}")

    resolved = experiment.resolved(threads)
    config_sha = config_hash(resolved)
    run_dir = Path(results_root) / experiment.name / config_sha[:12]
    created = [p for p in (run_dir, *run_dir.parents) if not p.exists()]
    try:
        run_dir.mkdir(parents=True, exist_ok=True)
    except OSError as exc:  # a file in the way, no permission: the user's to fix, one line
        raise UserError(f"--results {results_root}: cannot create {run_dir}: {exc.strerror}") from None
    if not os.access(run_dir, os.W_OK | os.X_OK):
        raise UserError(f"--results {results_root}: {run_dir} is not writable")
    hash_file = run_dir / "config.sha256"
    if hash_file.exists():
        stored = hash_file.read_text(encoding="utf-8", errors="replace").strip()
        if stored != config_sha:
            raise UserError(f"{run_dir} holds a run of another config (hash {stored[:64]!r}); remove it")

    def write_run_files():
        if not hash_file.exists():
            output.write_json(run_dir / "config.resolved.json", output.json_safe(resolved))
            output.write_text(run_dir / "experiment.toml", experiment.source_text)
            output.write_json(run_dir / "provenance.json", output.json_safe(provenance(experiment, config_sha, threads)))
            output.write_text(hash_file, config_sha + "\n")

    bar = _Progress(experiment.name, len(experiment.variants), progress)
    try:
        for group in _groups(experiment):
            _run_group(experiment, group, run_dir, config_sha, render_fn, threads, bar, write_run_files)
    except BaseException:
        for folder in created:  # nothing was written: leave no new folder behind
            try:
                folder.rmdir()
            except OSError:
                break
        raise
    finally:
        bar.close()
    write_run_files()
    write_tables(run_dir, build_table(experiment, run_dir))
    if report:
        from raylab.report import write_report

        write_report(run_dir)
    return run_dir


def _run_group(experiment, group, run_dir, config_sha, render_fn, threads, bar, write_run_files):
    """Render, measure, time and write the variants of one reference group not yet done."""
    reference = group[0]
    pending = [v for v in group if _marker_valid(run_dir, v, config_sha) is None]
    for v in group:
        if v not in pending:
            bar.done(v.name, "done before, skipped")
    if not pending:
        return
    frames: dict[str, _Frames] = {}
    try:
        firsts = {}
        for v in pending:
            started = now()
            frames[v.name] = _Frames(build_scene(experiment, v), render_fn, threads)
            firsts[v.name] = (*_first_renders(experiment, v, frames[v.name]), started)
        if reference.name in firsts:
            ref_image, ref_ids = firsts[reference.name][1], firsts[reference.name][2]
        else:
            ref_image = np.load(run_dir / f"{reference.stem}.npy", allow_pickle=False)
            ids_path = run_dir / f"{reference.stem}.object_id.npy"
            ref_ids = np.load(ids_path, allow_pickle=False) if ids_path.is_file() else None
        measured = {}
        for v in pending:
            _, image, object_id, _, _ = firsts[v.name]
            measured[v.name] = _measure(experiment, v, image, object_id, ref_image,
                                        object_id if ref_ids is None else ref_ids)
        rule = experiment.timing
        gc.collect()  # start the group's rounds with no garbage waiting (collection is off during them)
        timed = time_interleaved({n: f.call for n, f in frames.items()}, min_repeats=rule.min_repeats,
                                 max_repeats=rule.max_repeats, budget_seconds=rule.budget_seconds,
                                 target=rule.target, confidence=rule.confidence,
                                 keep=lambda r: dict(r.stats.get("seconds", {})))
    finally:
        for f in frames.values():
            f.close()
    write_run_files()
    for v in pending:
        result, image, object_id, first, started = firsts[v.name]
        values, masked, mask_info, flip_map = measured[v.name]
        timing = _timing_record(experiment.timing, first, timed[v.name])
        _write_variant(run_dir, experiment, v, config_sha, image=image, object_id=object_id, flip_map=flip_map,
                       values=values, masked=masked, mask_info=mask_info, timing=timing,
                       render_stats=result.stats, started=started)
        iv = timed[v.name].interval
        half = 100.0 * max(iv.median - iv.low, iv.high - iv.median) / iv.median if iv.median > 0 else 0.0
        err = next((f"{m} {values[m]:.4g}" for m in ("flip", "rmse") if m in values), "")
        bar.done(v.name, f"{1e3 * iv.median:.3g} ms ±{half:.1f}% ({len(timed[v.name].seconds)} renders), {err}")


def run_suite(paths: Iterable[str | os.PathLike], **kwargs: Any) -> list[Path]:
    """Run several experiments; every config is validated before the first render.

    Parameters
    ----------
    paths : iterable of path-like
        Experiment TOML files.
    **kwargs
        As for :func:`run_experiment` (``full`` applies to loading).

    Returns
    -------
    list of pathlib.Path
        The run folders, in the order of ``paths``.
    """
    full = kwargs.pop("full", False)
    experiments = [load_experiment(p, full=full) for p in paths]
    names = [e.name for e in experiments]
    for i, name in enumerate(names):
        if names.index(name) != i:
            raise ConfigError(str(experiments[i].source), "experiment.name", name,
                              f"the same experiment name is used by {experiments[names.index(name)].source}")
    return [run_experiment(e, **kwargs) for e in experiments]


def default_experiment_paths() -> list[Path]:
    """The default suite: ``configs/experiments/*.toml`` under the current directory, else beside the package."""
    for root in (Path.cwd(), Path(raylab.__file__).resolve().parent.parent):
        found = sorted((root / "configs" / "experiments").glob("*.toml"))
        if found:
            return found
    return []
