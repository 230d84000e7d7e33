"""Running an experiment: render each reference group, measure it, time it interleaved, write it.

Per reference group (a reference and the variants measured against it), for the variants not
already done: build each scene and its Embree scene once; render it ``warmup`` times (the first
call's time is kept on its own: kernel loading and the BVH build land there, not in the frame
time); measure it against the reference; time the group's variants together in interleaved
rounds (:func:`raylab.experiment.timing.time_interleaved`); then write each variant's files,
its ``.done.json`` marker last. What can be checked before the first render is checked before
the first file is written (every variant's scene, its image size against its reference's:
:func:`check_variants`); what only a render shows (a mask that sees no pixel) fails before its
group writes a file, and a run that fails for a bad config (a ``UserError``) then removes every
file and folder it created, so it leaves no new file. An interrupted run keeps the groups it
finished, to resume from.

Computing a group (:func:`compute_group`: renders, metrics, times, the files' bytes) is apart
from writing it (:class:`RunFolder`), so a group computed on a Dask worker
(:mod:`raylab.experiment.cluster`) is written by the same code, into the same layout.
"""

from __future__ import annotations

import gc
import json
import os
import sys
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

import raylab
from raylab import metrics as _metrics
from raylab.errors import ConfigError, UserError
from raylab.experiment.provenance import git_commit, machine_identity, now, provenance
from raylab.experiment.spec import (MASKED_SUFFIX, Experiment, Variant, build_scene, config_hash, load_experiment,
                                   variant_hash)
from raylab.experiment.tables import build_table, write_tables
from raylab.experiment.timing import time_interleaved

__all__ = ["Progress", "RunFolder", "VariantFailure", "VariantOutput", "check_variants", "compute_group",
           "default_experiment_paths", "file_intact",
           "load_suite", "reference_groups", "resolved_backend", "run_experiment", "run_suite", "stage_breakdown"]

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
    if not isinstance(files, dict) or not all(isinstance(f, str) and (run_dir / f).is_file() for f in files.values()):
        return None
    sizes = marker.get("sizes", {})  # markers written since issue 16 record each file's size
    if not isinstance(sizes, dict) or any(kind in sizes and (run_dir / f).stat().st_size != sizes[kind]
                                          for kind, f in files.items()):
        return None
    if not all(file_intact(run_dir / f) for f in files.values()):
        return None
    return marker


_PNG_SIGNATURE, _PNG_END = b"\x89PNG\r\n\x1a\n", b"IEND\xaeB`\x82"
_EXR_MAGIC = b"\x76\x2f\x31\x01"


def file_intact(path: Path) -> bool:
    """Whether a variant's file reads back whole, checked by its kind without decoding images:
    a ``.npy`` whose header's shape matches its size (``np.load(mmap_mode="r")``), JSON that
    parses, a PNG from its signature to its ``IEND`` chunk, an EXR with its magic number. A
    truncated or garbled file makes its variant pending again (it is rendered anew)."""
    try:
        if path.suffix == ".npy":
            np.load(path, mmap_mode="r", allow_pickle=False)
        elif path.suffix == ".json":
            json.loads(path.read_text(encoding="utf-8"))
        elif path.suffix in (".png", ".exr"):
            with path.open("rb") as f:
                head = f.read(8)
                f.seek(max(path.stat().st_size - 8, 0))
                tail = f.read(8)
            return head == _PNG_SIGNATURE and tail == _PNG_END if path.suffix == ".png" else head[:4] == _EXR_MAGIC
    except (OSError, ValueError, EOFError):
        return False
    return True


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


class Progress:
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


@dataclass
class VariantOutput:
    """One rendered variant as its run folder stores it, computed wherever it ran.

    ``files``: kind -> (file name, bytes), the ``.done.json`` marker excluded (the folder writes
    it last); ``line``: the progress line.
    """

    name: str
    stem: str
    variant_hash: str
    files: dict[str, tuple[str, bytes]]
    render_calls: int
    started: str
    finished: str
    line: str


@dataclass
class VariantFailure:
    """A variant that failed with a raylab error (bad input found at render time): its message,
    and where it ran."""

    name: str
    stem: str
    variant_hash: str
    message: str
    worker: dict[str, Any]


def _variant_files(experiment, variant, *, image, object_id, flip_map, values, masked, mask_info, timing,
                   render_stats, identity, variant_sha, timed_with) -> dict[str, tuple[str, bytes]]:
    from raylab import output
    from raylab.report.figures import error_map_png

    stem = variant.stem
    files = {
        "png": (f"{stem}.png", output.png_bytes(image)),
        "npy": (f"{stem}.npy", output.npy_bytes(image)),
        "exr": (f"{stem}.exr", output.exr_bytes(image)),
        "error_png": (f"{stem}.error.png", error_map_png(flip_map, vmax=1.0)),
        "error_npy": (f"{stem}.error.npy", output.npy_bytes(flip_map.astype(np.float32))),
    }
    if object_id is not None:
        files["object_id"] = (f"{stem}.object_id.npy", output.npy_bytes(object_id))
    stats = {
        "variant": variant.name,
        "variant_hash": variant_sha,
        "is_reference": variant.reference == variant.name,
        "reference": variant.reference,
        "levels": variant.levels,
        "overrides": variant.overrides,
        "computed": variant.computed,
        "metrics": values,
        **({"metrics_masked": masked, "mask": mask_info} if experiment.mask else {}),
        "error_map": {"kind": "flip", "mean": values.get("flip"), "vmin": 0.0, "vmax": 1.0, "colormap": "magma"},
        "timing": timing,
        "timed_on": identity,
        "timed_with": timed_with,
        "render": render_stats,
    }
    files["stats"] = (f"{stem}.stats.json", output.json_bytes(output.json_safe(stats)))
    return files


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


def reference_groups(experiment: Experiment) -> list[list[Variant]]:
    """Variants by reference, the reference first, groups in the order of their references: the
    unit that is rendered and timed together (on one machine, interleaved)."""
    groups: dict[str, list[Variant]] = {}
    for v in experiment.variants:  # references come first in experiment.variants
        groups.setdefault(v.reference, []).append(v)
    return [sorted(g, key=lambda v: v.name != v.reference) for g in groups.values()]


def resolved_backend(experiment: Experiment) -> str:
    """The ray casting backend the variants ask for, ``"auto"`` resolved as the tracer does."""
    from raylab.trace.tracer import packets_available

    backends = {str((v.scene_data.get("render") or {}).get("backend", "auto")) for v in experiment.variants}
    if "auto" in backends:
        backends = (backends - {"auto"}) | {"packets" if packets_available() else "embreex"}
    return ",".join(sorted(backends))


class RunFolder:
    """An experiment's run folder ``results_root/<name>/<run_id>/``: which variants are done, the
    run's own files, each variant's files written atomically with its ``.done.json`` last, and the
    table and report at the end.

    Creating it makes the folder (a ``UserError`` when it cannot, or when it holds a run of another
    config); :meth:`discard` removes the folders it created while none holds a file.
    """

    def __init__(self, experiment: Experiment, results_root: str | os.PathLike, threads: int):
        self.experiment, self.threads = experiment, threads
        self.resolved = experiment.resolved(threads)
        self.config_sha = config_hash(self.resolved)
        backend = resolved_backend(experiment)
        self.hashes = {v.name: variant_hash(experiment, v, threads, backend) for v in experiment.variants}
        self.path = run_dir = Path(results_root) / experiment.name / self.config_sha[:12]
        self.created = [p for p in (run_dir, *run_dir.parents) if not p.exists()]
        try:
            run_dir.mkdir(parents=True, exist_ok=True)
        except OSError as exc:  # a file in the way, no permission: the user's to fix, one line
            raise UserError(f"--results {results_root}: cannot create {run_dir}: {exc.strerror}") from None
        if not os.access(run_dir, os.W_OK | os.X_OK):
            raise UserError(f"--results {results_root}: {run_dir} is not writable")
        self.hash_file = run_dir / "config.sha256"
        if self.hash_file.exists():
            try:
                stored = self.hash_file.read_text(encoding="ascii").strip()
            except (OSError, UnicodeDecodeError):
                stored = None
            if stored is None or len(stored) != 64 or any(c not in "0123456789abcdef" for c in stored):
                raise UserError(f"{self.hash_file} is damaged (not a SHA-256 hex digest): remove it, or the "
                                f"folder, to run this config there again")
            if stored != self.config_sha:
                raise UserError(f"{run_dir} holds a run of another config (hash {stored[:64]!r}); remove it")
        self._commit = None
        self.written: list[Path] = []  # files this run created, in order (rollback)

    def pending(self, group: list[Variant]) -> list[Variant]:
        """The variants of ``group`` without a valid ``.done.json``."""
        return [v for v in group if _marker_valid(self.path, v, self.config_sha) is None]

    def stored_reference(self, reference: Variant) -> tuple[np.ndarray, np.ndarray | None]:
        """A done reference's image and object ids, read back from its files."""
        image = np.load(self.path / f"{reference.stem}.npy", allow_pickle=False)
        ids_path = self.path / f"{reference.stem}.object_id.npy"
        return image, (np.load(ids_path, allow_pickle=False) if ids_path.is_file() else None)

    def write_run_files(self) -> None:
        """The resolved config, the experiment file, provenance and ``config.sha256`` (once)."""
        from raylab import output

        if not self.hash_file.exists():
            output.write_json(self._new(self.path / "config.resolved.json"), output.json_safe(self.resolved))
            output.write_text(self._new(self.path / "experiment.toml"), self.experiment.source_text)
            output.write_json(self._new(self.path / "provenance.json"),
                              output.json_safe(provenance(self.experiment, self.config_sha, self.threads)))
            output.write_text(self._new(self.hash_file), self.config_sha + "\n")

    def write(self, out: VariantOutput | VariantFailure) -> None:
        """A variant's files, then its ``.done.json``; a failure as ``<stem>.failed.json`` (not done)."""
        from raylab import output

        self.write_run_files()
        failed = self.path / f"{out.stem}.failed.json"
        if isinstance(out, VariantFailure):
            output.write_json(self._new(failed), output.json_safe({"variant": out.name, "variant_hash": out.variant_hash,
                                                        "message": out.message, "worker": out.worker,
                                                        "at": now()}))
            return
        for name, data in out.files.values():
            output.write_bytes(self._new(self.path / name), data)
        if self._commit is None:
            self._commit = git_commit()
        marker = {
            "marker_version": _MARKER_VERSION,
            "config_hash": self.config_sha,
            "variant": out.name,
            "variant_hash": out.variant_hash,
            "files": {kind: name for kind, (name, _) in out.files.items()},
            "sizes": {kind: len(data) for kind, (_, data) in out.files.items()},
            "render_calls": out.render_calls,
            "started_at": out.started,
            "finished_at": out.finished,
            "git_commit": self._commit,
        }
        output.write_json(self._new(self.path / f"{out.stem}.done.json"), marker)  # LAST: marks completion
        failed.unlink(missing_ok=True)  # an earlier failure of this variant is history now

    def _new(self, path: Path) -> Path:
        """``path``, remembered for :meth:`rollback` if this run creates it."""
        if not path.exists():
            self.written.append(path)
        return path

    def rollback(self) -> None:
        """Remove the files this run created (not those it found), then the folders it created."""
        for path in reversed(self.written):
            path.unlink(missing_ok=True)
        self.written.clear()
        self.discard()

    def discard(self) -> None:
        """Remove the folders this run created, while they are empty (nothing was written)."""
        for folder in self.created:
            try:
                folder.rmdir()
            except OSError:
                break

    def finish(self, report: bool) -> Path:
        """Write ``table.json`` / ``table.csv`` and (``report``) the report; returns the folder."""
        self.write_run_files()
        write_tables(self.path, build_table(self.experiment, self.path))
        if report:
            from raylab.report import write_report

            write_report(self.path)
        return self.path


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
    from raylab.runtime import keep_freed_memory

    keep_freed_memory()  # the application's choice: timed frames reuse what earlier frames freed
    experiment = path if isinstance(path, Experiment) else load_experiment(path, full=full)
    threads = (os.cpu_count() or 1) if threads is None else int(threads)
    if threads < 1:
        raise ValueError(f"threads must be >= 1, got {threads}")
    check_variants(experiment)  # before the run folder exists
    folder = RunFolder(experiment, results_root, threads)
    bar = Progress(experiment.name, len(experiment.variants), progress)
    try:
        for group in reference_groups(experiment):
            pending = folder.pending(group)
            for v in group:
                if v not in pending:
                    bar.done(v.name, "done before, skipped")
            if not pending:
                continue
            stored = folder.stored_reference(group[0]) if group[0] not in pending else None
            outputs = compute_group(experiment, pending, threads=threads, hashes=folder.hashes,
                                    render_fn=render_fn, stored_reference=stored)
            for out in outputs:
                folder.write(out)
                bar.done(out.name, out.line)
    except UserError:
        folder.rollback()  # a bad config: leave no new file behind (the groups written before it included)
        raise
    except BaseException:
        folder.discard()  # interrupted: keep what was written (a rerun resumes), drop empty new folders
        raise
    finally:
        bar.close()
    return folder.finish(report)


def check_variants(experiment: Experiment) -> None:
    """Raise the ConfigError a render would meet later, before anything renders or is written:
    every variant's scene is valid, and its image is the size of its reference's."""
    sizes = {}
    for v in experiment.variants:
        camera = build_scene(experiment, v).camera
        sizes[v.name] = (camera.height, camera.width)
    for v in experiment.variants:
        if sizes[v.name] != sizes[v.reference]:
            raise ConfigError(str(experiment.source), f"variants.{v.name}", sizes[v.name],
                              f"image size differs from the reference's {sizes[v.reference]}: "
                              f"camera.width and camera.height must be the reference's ({v.reference!r})")


def compute_group(experiment: Experiment, pending: list[Variant], *, threads: int, hashes: dict[str, str],
                  render_fn: Callable[..., Any] | None = None,
                  stored_reference: tuple[np.ndarray, np.ndarray | None] | None = None,
                  worker: str = "in-process", keep_going: bool = False) -> list[VariantOutput | VariantFailure]:
    """Render, measure and time the ``pending`` variants of one reference group, in this process.

    Each variant's scene is built and rendered ``warmup`` times, measured against the group's
    reference (rendered here when pending, else ``stored_reference``: its image and object ids),
    then the variants are timed together in interleaved rounds and their files encoded. Nothing
    is written: the caller's :class:`RunFolder` writes the outputs, in order.

    ``worker`` names where this runs (recorded with the times, with :func:`machine_identity`).
    ``keep_going``: a variant that fails with a raylab error (``UserError``) becomes a
    :class:`VariantFailure` (so do the others when it is their reference) instead of raising.
    """
    identity = {**machine_identity(), "worker": worker, "pid": os.getpid()}
    reference = next(v for v in experiment.variants if v.name == pending[0].reference)
    failed: dict[str, str] = {}
    frames: dict[str, _Frames] = {}

    def fail(v, exc):
        if not keep_going:
            raise exc
        failed[v.name] = str(exc)
        dropped = frames.pop(v.name, None)
        if dropped is not None:
            dropped.close()

    try:
        firsts = {}
        for v in pending:
            if reference.name in failed:
                failed[v.name] = f"its reference {reference.name!r} failed: {failed[reference.name]}"
                continue
            started = now()
            try:
                frames[v.name] = _Frames(build_scene(experiment, v), render_fn, threads)
                firsts[v.name] = (*_first_renders(experiment, v, frames[v.name]), started)
            except UserError as exc:
                fail(v, exc)
        if reference.name in firsts:
            ref_image, ref_ids = firsts[reference.name][1], firsts[reference.name][2]
        elif stored_reference is not None:
            ref_image, ref_ids = stored_reference
        else:  # the reference failed here: so did every other variant
            ref_image = ref_ids = None
        measured = {}
        for v in pending:
            if v.name in failed:
                continue
            _, image, object_id, _, _ = firsts[v.name]
            try:
                measured[v.name] = _measure(experiment, v, image, object_id, ref_image,
                                            object_id if ref_ids is None else ref_ids)
            except UserError as exc:
                fail(v, exc)
        rule = experiment.timing
        gc.collect()  # start the group's rounds with no garbage waiting (collection is off during them)
        timed = time_interleaved({n: f.call for n, f in frames.items()}, min_repeats=rule.min_repeats,
                                 max_repeats=rule.max_repeats, budget_seconds=rule.budget_seconds,
                                 target=rule.target, confidence=rule.confidence,
                                 keep=lambda r: dict(r.stats.get("seconds", {}))) if frames else {}
    finally:
        for f in frames.values():
            f.close()
    finished = now()
    outputs: list[VariantOutput | VariantFailure] = []
    for v in pending:
        if v.name in failed:
            outputs.append(VariantFailure(v.name, v.stem, hashes[v.name], failed[v.name], identity))
            continue
        result, image, object_id, first, started = firsts[v.name]
        values, masked, mask_info, flip_map = measured[v.name]
        timing = _timing_record(rule, first, timed[v.name])
        files = _variant_files(experiment, v, image=image, object_id=object_id, flip_map=flip_map, values=values,
                               masked=masked, mask_info=mask_info, timing=timing, render_stats=result.stats,
                               identity=identity, variant_sha=hashes[v.name], timed_with=list(timed))
        iv = timed[v.name].interval
        half = 100.0 * max(iv.median - iv.low, iv.high - iv.median) / iv.median if iv.median > 0 else 0.0
        err = next((f"{m} {values[m]:.4g}" for m in ("flip", "rmse") if m in values), "")
        line = f"{1e3 * iv.median:.3g} ms ±{half:.1f}% ({len(timed[v.name].seconds)} renders), {err}"
        outputs.append(VariantOutput(v.name, v.stem, hashes[v.name], files, timing["render_calls"], started,
                                     finished, line))
    return outputs


def load_suite(paths: Iterable[str | os.PathLike], *, full: bool = False) -> list[Experiment]:
    """Load and validate several experiments before anything renders (two may not share a name)."""
    experiments = [load_experiment(p, full=full) for p in paths]
    names = [e.name for e in experiments]
    for i, name in enumerate(names):
        if names.index(name) != i:
            raise ConfigError(str(experiments[i].source), "experiment.name", name,
                              f"the same experiment name is used by {experiments[names.index(name)].source}")
    return experiments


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
    experiments = load_suite(paths, full=kwargs.pop("full", False))
    return [run_experiment(e, **kwargs) for e in experiments]


def default_experiment_paths() -> list[Path]:
    """The default suite: ``configs/experiments/*.toml`` under the current directory, else beside the package."""
    for root in (Path.cwd(), Path(raylab.__file__).resolve().parent.parent):
        found = sorted((root / "configs" / "experiments").glob("*.toml"))
        if found:
            return found
    return []
