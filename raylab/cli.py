"""Command line: ``raylab render | run | report | materials | bench``.

Bad input (a config error, a missing file, an unwritable output) prints one line to stderr and
exits with status 2, writing nothing. Anything else that goes wrong is a bug and keeps its
traceback.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from raylab.errors import UserError

__all__ = ["main"]


def _check_output_dir(path: Path, flag: str) -> None:
    parent = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise UserError(f"{flag} {path}: is a directory; give a file name ending in .png")
    if not parent.is_dir():
        raise UserError(f"{flag} {path}: folder {parent} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise UserError(f"{flag} {path}: folder {parent} is not writable")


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


def _render_command(args) -> int:
    from raylab.config import load_scene
    from raylab.output import write_json, write_npy, write_png
    from raylab.plan import make_plan
    from raylab.render import render

    out = Path(args.output)
    if out.suffix.lower() != ".png":
        raise UserError(f"-o {out}: the output must end in .png (the linear .npy and .json go beside it)")
    _check_output_dir(out, "-o")
    scene = load_scene(args.scene)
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
    result = render(scene)
    stats = dict(result.stats, scene=str(args.scene))
    write_png(out, result.image)
    write_npy(out.with_suffix(".npy"), result.image)
    write_json(out.with_suffix(".json"), stats)
    rays = stats["rays"]
    kinds = ", ".join(f"{k} {v:,}" for k, v in rays.items() if v)
    print(
        f"{out}: {stats['width']}x{stats['height']} spp {stats['spp']}, rays {stats['rays_total']:,} "
        f"({kinds}), {stats['seconds']['total']:.3f} s, {stats['bands']} band(s) on {stats['band_workers']} "
        f"of {stats['threads']} threads ({stats['backend']})"
    )
    return 0


def _materials_command(args) -> int:
    from raylab.scene.materials import get_preset, preset_names

    print(f"{'name':16s} {'ambient':>22s} {'diffuse':>22s} {'specular':>22s} {'shininess':>9s}")
    for name in preset_names():
        m = get_preset(name)
        fmt = lambda c: " ".join(f"{x:6.4f}" for x in c)  # noqa: E731
        print(f"{name:16s} {fmt(m.ambient):>22s} {fmt(m.diffuse):>22s} {fmt(m.specular):>22s} {m.shininess:9.4g}")
    print("Material values from teapots.c, OpenGL Programming Guide sample code, (c) 1993-2003 Silicon Graphics, Inc.")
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


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="raylab",
        description="A ray-traced testbed for the classic illumination models taught with OpenGL: "
        "render scenes, run experiments that compare approximations against references, "
        "and report error against time.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("render", help="render one scene to PNG (+ linear .npy and statistics .json)",
                       description="Render SCENE.toml. Writes OUT.png (sRGB), OUT.npy (linear RGB float32) "
                       "and OUT.json (rays per kind, hits, seconds per stage, the plan).")
    p.add_argument("scene", help="scene config (TOML)")
    p.add_argument("-o", "--output", required=True, help="output PNG path")
    p.add_argument("--threads", type=int_at_least(0), default=None,
                   help="threads for ray casting and shading (default: render.threads, 0 = all cores)")
    p.add_argument("--backend", choices=("auto", "packets", "embreex"), default=None,
                   help="ray casting backend (default: render.backend)")
    p.add_argument("--no-shadows", action="store_true", help="OpenGL-faithful: no shadow rays")
    p.add_argument("--explain", action="store_true", help="print the effects plan before rendering")
    p.set_defaults(func=_render_command)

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

    try:
        from raylab import experiment
    except ImportError:  # pragma: no cover - experiment module absent
        experiment = None
    if experiment is not None:
        p = sub.add_parser("run", help="run experiments (default: the suite in configs/experiments)",
                           description="Render every variant of each EXPERIMENT.toml, time it, compare it "
                           "with the reference and write results/<experiment>/<run_id>/ with a report.")
        experiment.add_run_arguments(p)
        p.set_defaults(func=experiment.run_command)
        p = sub.add_parser("report", help="write the HTML report of a results folder")
        experiment.add_report_arguments(p)
        p.set_defaults(func=experiment.report_command)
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


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
