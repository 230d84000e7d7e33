"""Command line: ``raylab render | run | report | materials | bench``.

Bad input (a config error, a missing file, an unwritable output) prints one line to stderr and
exits with status 2, writing nothing. Anything else that goes wrong is a bug and keeps its
traceback.

Building the parser imports nothing but the standard library and :mod:`raylab.errors`, so
``raylab --help`` is instant; each command imports what it needs (numpy, Embree, the experiment
runner, the report) when it runs.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from raylab.errors import ConfigError, UserError

__all__ = ["build_parser", "int_at_least", "main", "parse_set_value"]

#: Files ``raylab render -o OUT.png`` writes, by suffix (all beside OUT.png).
RENDER_SUFFIXES = (".png", ".npy", ".exr", ".json")


def _check_output_file(path: Path, flag: str) -> None:
    """One line and exit 2 if ``path`` cannot be written: a folder in the way, no folder, no access."""
    parent = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise UserError(f"{flag}: {path} is a directory (raylab render writes "
                        f"{', '.join('OUT' + s for s in RENDER_SUFFIXES)})")
    if not parent.is_dir():
        raise UserError(f"{flag}: folder {parent} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise UserError(f"{flag}: folder {parent} is not writable")


def int_at_least(minimum: int):
    """argparse type: an integer >= ``minimum`` (thread counts)."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer >= {minimum}, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"expected an integer >= {minimum}, got {value}")
        return value

    return parse


# --------------------------------------------------------------------------- render


def parse_set_value(text: str):
    """The value of ``--set KEY=VALUE``: a TOML value if ``text`` parses as one, else ``text`` itself.

    ``phong`` -> ``"phong"``, ``"phong"`` -> ``"phong"``, ``false`` -> ``False``, ``64`` -> ``64``,
    ``[0, 1, 0]`` -> ``[0, 1, 0]``, ``{ preset = "gold" }`` -> ``{"preset": "gold"}``.
    """
    import tomllib

    try:
        parsed = tomllib.loads(f"value = {text}")
    except tomllib.TOMLDecodeError:
        return text
    if list(parsed) != ["value"]:  # "1\nother = 2": more than one value, so not a value
        return text
    return parsed["value"]


class _Override:
    """One scene override from the command line: where it came from, key path, value."""

    def __init__(self, option: str, key: str, value):
        self.option = option  # as the user wrote it: "--set camera.width=64", "--width 64"
        self.key = key
        self.value = value

    def covers(self, key_path: str) -> bool:
        """Whether an error at ``key_path`` is about this override (same path, or one inside the other)."""
        from raylab.keypath import format_parts, parse_key_path

        mine = format_parts(parse_key_path(self.key))
        return any(a == b or a.startswith(b + ".") or a.startswith(b + "[")
                   for a, b in ((key_path, mine), (mine, key_path)))


def _overrides(args) -> list[_Override]:
    """The shorthands (``--width``, ``--height``, ``--spp``), then every ``--set``, in order."""
    found = []
    for flag, key in (("width", "camera.width"), ("height", "camera.height"), ("spp", "camera.spp")):
        text = getattr(args, flag)
        if text is not None:
            found.append(_Override(f"--{flag} {text}", key, parse_set_value(text)))
    for text in args.set or ():
        key, eq, value = text.partition("=")
        key = key.strip()
        if not eq or not key:
            raise UserError(f"--set {text}: expected KEY=VALUE, e.g. --set light_model.specular=phong")
        found.append(_Override(f"--set {key}={value}", key, parse_set_value(value.strip())))
    return found


def _load_scene_with(path: Path, overrides: list[_Override]):
    """Read the scene file, apply ``overrides`` to its TOML dict, then validate and build it."""
    from raylab.config import read_toml, scene_from_dict
    from raylab.keypath import apply_override

    data = read_toml(path)
    for o in overrides:
        try:
            apply_override(data, o.key, o.value)
        except ValueError as exc:
            raise UserError(f"{o.option}: {exc} (scene {path})") from None
    try:
        return scene_from_dict(data, source=str(path), base_dir=path.parent)
    except ConfigError as err:
        culprit = next((o for o in reversed(overrides) if o.covers(err.key_path)), None)
        if culprit is None:
            if not overrides:
                raise
            given = ", ".join(o.option for o in overrides)
            raise ConfigError(f"{path} (with {given})", err.key_path, err.value, err.reason) from None
        raise ConfigError(culprit.option, err.key_path, err.value, err.reason) from None
    except ValueError as err:  # a scene constructor's own check that the config let through
        if not overrides:
            raise
        given = ", ".join(o.option for o in overrides)
        raise UserError(f"{path} (with {given}): {err}") from None


def _render_command(args) -> int:
    out = Path(args.output)
    if out.suffix.lower() != ".png":
        raise UserError(f"-o {out}: the output must end in .png (the linear .npy and .exr and the .json go beside it)")
    outputs = [out] + [out.with_suffix(s) for s in RENDER_SUFFIXES[1:]]
    for path in outputs:  # every file is checked before the first one is written
        _check_output_file(path, f"-o {out}")
    overrides = _overrides(args)
    scene_path = Path(args.scene)

    from raylab.output import exr_bytes, json_bytes, json_safe, npy_bytes, png_bytes, write_bytes
    from raylab.plan import make_plan
    from raylab.render import render
    from raylab.runtime import keep_freed_memory

    scene = _load_scene_with(scene_path, overrides)
    changes = {}
    if args.threads is not None:
        changes["threads"] = args.threads
    if args.backend is not None:
        changes["backend"] = args.backend
    if args.no_shadows:
        changes["shadows"] = False
    if changes:
        scene = scene.with_render(**changes)
    if args.explain:
        print(make_plan(scene).explain())
    keep_freed_memory()  # the application's choice: keep freed memory for the next frame
    result = render(scene)
    stats = dict(result.stats, scene=str(args.scene))
    if overrides:
        stats["overrides"] = json_safe({o.key: o.value for o in overrides})
    # every file encoded before the first is written: an encoding error leaves nothing behind. The
    # PNG on a second thread (Pillow's zlib releases the GIL) while the others encode here; its
    # error, if any, is raised here by result()
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(max_workers=1, thread_name_prefix="raylab-png") as pool:
        png = pool.submit(png_bytes, result.image)
        encoded = (npy_bytes(result.image), exr_bytes(result.image), json_bytes(stats))
        encoded = (png.result(),) + encoded
    for path in outputs:  # checked again: the render took a while
        _check_output_file(path, f"-o {out}")
    for path, data in zip(outputs, encoded):
        write_bytes(path, data)
    rays = stats["rays"]
    kinds = ", ".join(f"{k} {v:,}" for k, v in rays.items() if v)
    spectral = stats["spectral"]
    if args.explain and spectral["wavelengths"]:  # what the plan's spectral path cost, counted
        samples = stats["width"] * stats["height"] * stats["spp"]
        paths = ", ".join(f"{k} {v:,}" for k, v in spectral["rays"].items() if v)
        where = ""
        if result.spectral_mask is not None and result.spectral_mask.any():
            ys, xs = result.spectral_mask.nonzero()
            where = f" in rows {ys.min()}-{ys.max()}, columns {xs.min()}-{xs.max()}"
        print(f"spectral: {spectral['pixels']:,} pixels{where} ({spectral['samples']:,} of {samples:,} camera samples) "
              f"traced at {spectral['wavelengths']} wavelengths, {spectral['rays_total']:,} rays ({paths or 'none'}); "
              f"the other samples stayed RGB")
    print(
        f"{out}: {stats['width']}x{stats['height']} spp {stats['spp']}, rays {stats['rays_total']:,} "
        f"({kinds}), {stats['seconds']['total']:.3f} s, {stats['bands']} band(s) on {stats['band_workers']} "
        f"of {stats['threads']} threads ({stats['backend']})"
    )
    return 0


# --------------------------------------------------------------------------- run, report


def _cluster_asked(args) -> bool:
    return bool(args.scheduler or args.scheduler_file or args.workers or os.environ.get("DASK_SCHEDULER_ADDRESS"))


def _run_command(args) -> int:
    """``raylab run``: run the experiments (in this process, or on a Dask cluster), print where
    each report is, rewrite the index."""
    import time

    from raylab.experiment import default_experiment_paths

    paths = [Path(p) for p in args.experiments] or default_experiment_paths()
    if not paths:
        raise UserError("run: no experiment given and no configs/experiments/*.toml found")
    t0 = time.perf_counter()
    failures = []
    if _cluster_asked(args):
        run_dirs, failures = _run_on_cluster(args, paths)
    else:
        from raylab.experiment import run_suite

        run_dirs = run_suite(paths, results_root=args.results, full=args.full, progress=not args.no_progress,
                             threads=args.threads, report=not args.no_report)
    for run_dir in run_dirs:
        run_dir = Path(run_dir)
        target = run_dir / "report.html" if not args.no_report else run_dir / "table.csv"
        print(f"{run_dir.parent.name}: {target}")
    if not args.no_report:
        from raylab.report import write_index

        print(f"index: {write_index(Path(args.results))}")
    print(f"{len(run_dirs)} experiment(s) in {time.perf_counter() - t0:.1f} s")
    if failures:
        shown = "; ".join(f"{e}/{v}: {m}" for e, v, m in failures[:3])
        raise UserError(f"{len(failures)} variant(s) failed, listed in their tables (a rerun retries them): "
                        f"{shown}{' ...' if len(failures) > 3 else ''}")
    return 0


def _run_on_cluster(args, paths):
    """``raylab run --scheduler / --scheduler-file / --workers``: the run folders and the failures."""
    from raylab.experiment import load_suite

    experiments = load_suite(paths, full=args.full)  # every config checked before a cluster is reached
    try:
        from raylab.experiment.cluster import connect, run_on_cluster
    except ImportError as exc:
        raise UserError(f"run on a Dask cluster: {exc.name} is not installed (pip install 'raylab[dask]')") from None
    cluster = connect(scheduler=args.scheduler, scheduler_file=args.scheduler_file, workers=args.workers,
                      timeout=args.connect_timeout)
    try:
        if cluster.local is not None:
            print(f"LocalCluster of {args.workers} worker process(es) at {cluster.address}; dashboard: "
                  + (cluster.dashboard or "unavailable (Dask's dashboard needs bokeh: pip install bokeh)"),
                  flush=True)
        else:
            print(f"Dask scheduler at {cluster.address}", flush=True)
        threads = args.threads
        if threads is None:  # one worker's share of cores; the run id depends on it
            if cluster.local is not None:
                threads = max(1, (os.cpu_count() or 1) // args.workers)
            else:
                cores = cluster.usable_cores()
                if not cores:
                    raise UserError(f"{cluster.origin}: no worker is connected yet: pass --threads N "
                                    "(the render threads, part of the run id)")
                threads = cores[0]
        run = run_on_cluster(experiments, cluster, results_root=args.results, threads=threads,
                             progress=not args.no_progress, report=not args.no_report)
        print(f"submitted {run.submitted_groups} group(s), {run.submitted_variants} variant(s), "
              f"rendered with {threads} thread(s) each", flush=True)
    finally:
        cluster.close()
    return run.run_dirs, run.failures


def _report_command(args) -> int:
    """``raylab report``: (re)write the report of every run under RESULTS_DIR, and the index its
    reports link to (RESULTS_DIR's, or for one run folder the results root two levels up)."""
    from raylab.report import find_runs, write_index, write_report

    root = Path(args.results_dir)
    runs = find_runs(root)
    if not runs:
        raise UserError(f"report: no run folder (with config.resolved.json and table.json) under {root}")
    for run_dir in runs:
        print(write_report(run_dir))
    # a lone run folder is results/<experiment>/<run_id>: its report links ../../index.html
    index_root = root.parent.parent if runs == [root] else root
    print(f"index: {write_index(index_root)}")
    return 0


# --------------------------------------------------------------------------- materials, bench


def _materials_command(args) -> int:
    from raylab.scene.materials import get_preset, preset_names
    from raylab.shading.dispersion import GLASSES

    print(f"{'name':16s} {'ambient':>22s} {'diffuse':>22s} {'specular':>22s} {'shininess':>9s}")
    for name in preset_names():
        m = get_preset(name)
        fmt = lambda c: " ".join(f"{x:6.4f}" for x in c)  # noqa: E731
        print(f"{name:16s} {fmt(m.ambient):>22s} {fmt(m.diffuse):>22s} {fmt(m.specular):>22s} {m.shininess:9.4g}")
    print("Material values from teapots.c, OpenGL Programming Guide sample code, (c) 1993-2003 Silicon Graphics, Inc.")
    print()
    print("glasses (ior = \"NAME\"): the index at the d line (587.5618 nm) and the Abbe number V_d = (n_d - 1)/(n_F - n_C)")
    print(f"{'name':16s} {'model':>9s} {'n_d':>8s} {'V_d':>6s}  source")
    for name, law in GLASSES.items():
        print(f"{name:16s} {law.model:>9s} {law.n_d:8.5f} {law.abbe:6.2f}  {law.source}")
    return 0


def _bench_script() -> Path:
    """``benchmarks/bench_frames.py`` of the source tree this package runs from."""
    return Path(__file__).resolve().parents[1] / "benchmarks" / "bench_frames.py"


def _bench_command(args) -> int:
    import importlib.util

    script = _bench_script()
    if not script.is_file():
        raise UserError(f"bench: {script} not found: the benchmarks live in the source tree "
                        "(a clone installed with `pip install -e .`)")
    spec = importlib.util.spec_from_file_location("raylab_bench_frames", script)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    argv = (["--quick"] if args.quick else []) + (["--write-baseline"] if args.write_baseline else [])
    return int(module.main(argv) or 0)


# --------------------------------------------------------------------------- parser


class OneLineParser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line, like every other error of raylab
    (argparse prints the whole usage first); its subcommands' parsers are of this class too."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    """The ``raylab`` argument parser (standard library only: nothing heavy is imported)."""
    parser = OneLineParser(
        prog="raylab",
        description="A ray-traced testbed for the classic illumination models taught with OpenGL: "
        "render scenes, run experiments that compare approximations against references, "
        "and report error against time.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("render", help="render one scene to PNG (+ linear .npy and .exr, statistics .json)",
                       description="Render SCENE.toml. Writes OUT.png (sRGB), OUT.npy and OUT.exr (linear RGB "
                       "float32) and OUT.json (rays per kind, hits, seconds per stage, the plan). Overrides "
                       "(--width, --height, --spp, then each --set in order) change the scene file's values "
                       "before it is validated, by the same key paths as an experiment's variants.")
    p.add_argument("scene", help="scene config (TOML)")
    p.add_argument("-o", "--output", required=True, metavar="OUT.png", help="output PNG path")
    p.add_argument("--width", metavar="W", default=None, help="image width in pixels (= --set camera.width=W)")
    p.add_argument("--height", metavar="H", default=None, help="image height in pixels (= --set camera.height=H)")
    p.add_argument("--spp", metavar="N", default=None,
                   help="samples per pixel, a perfect square (= --set camera.spp=N)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE", default=[],
                   help="override a scene value by key path, e.g. light_model.specular=phong, "
                   "'objects[0].translate=[0, 1, 0]', render.shadows=false; VALUE is read as a TOML "
                   "value, or as a bare string if it is not one (repeatable)")
    p.add_argument("--threads", type=int_at_least(0), default=None,
                   help="threads for ray casting and shading (default: render.threads, 0 = all cores)")
    p.add_argument("--backend", choices=("auto", "packets", "embreex"), default=None,
                   help="ray casting backend (default: render.backend)")
    p.add_argument("--no-shadows", action="store_true", help="OpenGL-faithful: no shadow rays")
    p.add_argument("--explain", action="store_true", help="print the effects plan before rendering")
    p.set_defaults(func=_render_command)

    p = sub.add_parser("run", help="run experiments (default: the suite in configs/experiments)",
                       description="Render every variant of each EXPERIMENT.toml, time it, compare it "
                       "with the reference and write results/<experiment>/<run_id>/ with a report; then "
                       "rewrite the index of the results folder.")
    p.add_argument("experiments", nargs="*", metavar="EXPERIMENT.toml",
                   help="experiment configs to run (default: every configs/experiments/*.toml)")
    p.add_argument("--full", action="store_true",
                   help="publication resolution: camera width and height times the experiment's full_scale")
    p.add_argument("--results", default="results", metavar="DIR",
                   help="results root; each run goes to DIR/<experiment>/<run_id>/ (default: results)")
    p.add_argument("--threads", type=int_at_least(1), default=None, metavar="N",
                   help="render threads (default: number of cores)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--no-report", action="store_true",
                   help="do not write report.html nor the index at the end")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--scheduler", metavar="ADDRESS", default=None,
                       help="run the reference groups on the Dask cluster of this scheduler, e.g. "
                       "tcp://head:8786 (default: $DASK_SCHEDULER_ADDRESS if set, else in this process)")
    where.add_argument("--scheduler-file", metavar="FILE", default=None,
                       help="... of the scheduler that wrote FILE (dask scheduler --scheduler-file)")
    where.add_argument("--workers", type=int_at_least(1), default=None, metavar="N",
                       help="start a Dask LocalCluster of N worker processes on this machine (render threads: "
                       "cores / N unless --threads)")
    p.add_argument("--connect-timeout", type=float, default=20.0, metavar="S",
                   help="seconds to wait for the Dask scheduler (default: 20)")
    p.set_defaults(func=_run_command)

    p = sub.add_parser("report", help="write the HTML report of a results folder",
                       description="Rewrite report.html of every run folder at or below RESULTS_DIR from "
                       "the files on disk and, unless RESULTS_DIR is itself a run folder, its index.html.")
    p.add_argument("results_dir", metavar="RESULTS_DIR",
                   help="a run folder, or a folder holding run folders (one report each, plus an index)")
    p.set_defaults(func=_report_command)

    p = sub.add_parser("materials", help="list the material presets (the course's 24 teapots)")
    p.set_defaults(func=_materials_command)

    p = sub.add_parser("bench", help="run the frame benchmarks (benchmarks/bench_frames.py)",
                       description="Seconds per frame and per stage, rays, Mrays/s, peak memory and the "
                       "frame / backend-ray-time ratio of the standard scenes, plus thread, pixel, "
                       "triangle and light scaling; a table, and results/bench_frames.json. See "
                       "benchmarks/README.md.")
    group = p.add_mutually_exclusive_group()
    group.add_argument("--quick", action="store_true", help="the 512x512 scenes only")
    group.add_argument("--write-baseline", action="store_true",
                       help="regenerate benchmarks/baseline.json (the regression guard's ratio)")
    p.set_defaults(func=_bench_command)
    return parser


def main(argv=None) -> int:
    """Entry point of the ``raylab`` command."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except UserError as exc:
        print(f"raylab: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("raylab: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `raylab materials | head`
        sys.stderr.close()
        return 0


def entry() -> None:
    """The ``raylab`` console script: :func:`main`; after a successful ``raylab render`` (its
    files written, closed and renamed into place) stdout and stderr are flushed and the process
    ends with ``os._exit``: the interpreter's finalisation after a compiled frame is numba's LLVM
    tear-down, 0.2-0.5 s of a 2.6 s fresh process here (benchmarks/README.md, "Against Mitsuba
    3"), and a finished render holds nothing that needs it."""
    argv = sys.argv[1:]
    status = main(argv)
    if argv[:1] == ["render"] and status == 0:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(0)
    sys.exit(status)


if __name__ == "__main__":  # pragma: no cover
    entry()
