"""Stored reference renders: the table of cases, and how each one is rendered.

Every case is a scene file of ``configs/`` rendered small, with key-path overrides
(``raylab.keypath.apply_override`` on the TOML document, then ``raylab.config.scene_from_dict``:
the same path the CLI's ``--set`` and an experiment's variants take). Each case is rendered under
every ``(backend, threads)`` pair of its ``runs``, and every one of those renders must give the
one stored ``<name>.npz`` (``image``, ``depth``, ``object_id``).

Regenerate the stored files (only for an intended change of the images, said in the commit
message; see README.md beside this file)::

    python tests/reference_renders/regenerate.py            # every case; prints which changed
    python tests/reference_renders/regenerate.py default    # only the cases named
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
REGENERATE = "python tests/reference_renders/regenerate.py"

#: Both backends, one and two threads: the claim that they all give the same image, bit for bit.
ALL_RUNS = (("packets", 1), ("packets", 2), ("embreex", 1), ("embreex", 2))
#: The arrays stored for every case.
FIELDS = ("image", "depth", "object_id")


@dataclass(frozen=True)
class Case:
    """One reference render.

    ``scene``: a scene file relative to the repository root; ``overrides``: ``(key path, value)``
    pairs applied in order (camera size first, so every case is small); ``runs``: the
    ``(backend, threads)`` pairs that must each reproduce the stored arrays; ``atol``: ``None``
    for bit-for-bit equality of every field, else the largest absolute difference allowed in
    ``image`` (depth and object_id stay exact), with ``reason`` saying why the arithmetic is
    not deterministic.
    """

    name: str
    scene: str
    overrides: tuple = ()
    runs: tuple = ALL_RUNS
    atol: float | None = None
    reason: str = ""


def _size(width, height):
    return (("camera.width", width), ("camera.height", height))


_GLASS = "configs/scenes/transparency_bench.toml"
_BALL_AT_ORIGIN = (("objects[0].translate", [50.0, 0.0, 0.0]), ("objects[1].translate", [0.0, 0.0, 0.0]))
_SPHERE = "configs/scenes/sphere.toml"

CASES = [
    # The default scene: gold icosphere (phong normals) on a plane, a point light and a spot, shadows.
    Case("default", "configs/default.toml", _size(64, 48)),
    Case("default_spp4", "configs/default.toml", _size(48, 36) + (("camera.spp", 4),)),
    Case("default_float64", "configs/default.toml", _size(64, 48) + (("render.precision", "float64"),)),
    Case("default_no_shadows", "configs/default.toml", _size(64, 48) + (("render.shadows", False),)),
    # The course's teapot figure, perspective (teapots turned) and as teapots.c draws it (glOrtho).
    Case("teapot_gallery", "configs/teapot_gallery.toml", _size(54, 60)),
    Case("teapot_gallery_ortho", "configs/teapot_gallery_ortho.toml", _size(50, 60)),
    # Glass: the transparency bench's slab in each transmission mode, and its ball.
    Case("glass_slab_blend", _GLASS, _size(64, 64)),
    Case("glass_slab_blend_t05", _GLASS, _size(64, 64) + (("objects[0].material.transparency", 0.5),)),
    Case("glass_slab_snell", _GLASS, _size(64, 64) + (("render.transmission", "snell"),)),
    Case("glass_slab_fresnel_exact", _GLASS, _size(64, 64) + (("render.transmission", "fresnel"), ("render.fresnel", "exact"))),
    Case("glass_slab_fresnel_schlick", _GLASS, _size(64, 64) + (("render.transmission", "fresnel"), ("render.fresnel", "schlick"))),
    Case("glass_ball_snell", _GLASS, _size(64, 64) + _BALL_AT_ORIGIN + (("render.transmission", "snell"),)),
    Case("glass_ball_fresnel_exact", _GLASS, _size(64, 64) + _BALL_AT_ORIGIN + (("render.transmission", "fresnel"),)),
    # Each shading mode on one sphere (one point light, local viewer, shadows on).
    Case("sphere_flat", _SPHERE, _size(64, 48) + (("objects[0].shading", "flat"),)),
    Case("sphere_gouraud", _SPHERE, _size(64, 48) + (("objects[0].shading", "gouraud"),)),
    Case("sphere_phong", _SPHERE, _size(64, 48) + (("objects[0].shading", "phong"),)),
    Case("sphere_exact", _SPHERE, _size(64, 48) + (("objects[0].shading", "exact"),)),
    Case("sphere_phong_specular_gouraud_float64", _SPHERE, _size(64, 48) + (
        ("objects[0].shading", "gouraud"), ("light_model.specular", "phong"), ("render.precision", "float64"))),
    # Phong's R.V specular, directional light, infinite viewer, no shadows.
    Case("specular_sphere_phong", "configs/scenes/specular_sphere.toml", _size(64, 48)),
    # Spot lights: the course's cone, and OpenGL's spot.
    Case("spot_floor_cone", "configs/scenes/spot_floor.toml", _size(64, 48)),
    # (OpenGL's spot with the cone's exponent gives the cone's image: here a hard edge, exponent 0.)
    Case("spot_floor_opengl_hard_edge", "configs/scenes/spot_floor.toml", _size(64, 48) + (
        ("light_model.spot", "opengl"), ("lights[0].spot_cutoff_deg", 35.0), ("lights[0].spot_exponent", 0.0))),
    # Distance attenuation: five spheres receding from a point light, on a floor.
    Case("sphere_row_inverse_square", "configs/scenes/sphere_row.toml", _size(80, 48)),
    Case("sphere_row_clamped_polynomial", "configs/scenes/sphere_row.toml", _size(80, 48) + (
        ("light_model.attenuation", "clamped-polynomial"), ("camera.spp", 4))),
]


def scene_document(case: Case) -> dict:
    """The case's scene document: its scene file with the overrides applied."""
    from raylab.config import read_toml
    from raylab.keypath import apply_override

    data = copy.deepcopy(read_toml(ROOT / case.scene))
    for path, value in case.overrides:
        apply_override(data, path, value)
    return data


def build_scene(case: Case, backend: str, threads: int):
    """The validated scene of ``case`` for one run."""
    from raylab.config import scene_from_dict
    from raylab.keypath import apply_override

    data = scene_document(case)
    apply_override(data, "render.backend", backend)
    apply_override(data, "render.threads", threads)
    path = ROOT / case.scene
    return scene_from_dict(data, source=f"{case.name} ({case.scene})", base_dir=path.parent)


def render_case(case: Case, backend: str, threads: int) -> dict:
    """Render one run of ``case``: ``{field: array}``."""
    from raylab.render import render

    result = render(build_scene(case, backend, threads))
    return {field: np.asarray(getattr(result, field)) for field in FIELDS}


def stored_path(case: Case) -> Path:
    return HERE / f"{case.name}.npz"


def load_stored(case: Case) -> dict:
    with np.load(stored_path(case)) as data:
        return {field: data[field] for field in FIELDS}


def compare(case: Case, got: dict, want: dict) -> list[str]:
    """What differs between two renders of ``case``, one line per field (empty: they agree)."""
    problems = []
    for field in FIELDS:
        a, b = np.asarray(got[field]), np.asarray(want[field])
        if a.shape != b.shape or a.dtype != b.dtype:
            problems.append(f"{field}: shape/dtype {a.shape} {a.dtype}, stored {b.shape} {b.dtype}")
            continue
        if np.array_equal(a, b, equal_nan=True):
            continue
        pixels = a.reshape(a.shape[0], a.shape[1], -1) != b.reshape(b.shape[0], b.shape[1], -1)
        pixels = np.any(pixels, axis=-1)
        with np.errstate(invalid="ignore"):
            diff = np.abs(a.astype(np.float64) - b.astype(np.float64))
        finite = diff[np.isfinite(diff)]
        worst = float(finite.max()) if finite.size else float("inf")
        if np.any(np.isfinite(a) != np.isfinite(b)):
            worst = float("inf")
        if field == "image" and case.atol is not None and worst <= case.atol:
            continue
        limit = "bit for bit" if case.atol is None or field != "image" else f"atol {case.atol:g}"
        problems.append(f"{field}: {int(pixels.sum())} of {pixels.size} pixels differ, max |difference| "
                        f"{worst:.3g} (compared {limit})")
    return problems
