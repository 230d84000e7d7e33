"""The fused band pipeline (raylab.render.fused) against the unfused path.

Its arithmetic is the unfused path's, operation for operation (the same Phong normals, the same
points and normals rounded to the shading dtype, the same light passes in the same order, the
same shadow rays rounded to float32 as the batches round them; occlusion is a yes/no answer per
ray; the same sum), so the stated tolerance is zero: images, depths, object ids, ray counts,
hits and lit-hit counts must be identical.
"""

import sys
from pathlib import Path

import numpy as np
import pytest

from raylab import numerics
from raylab.config import read_toml, scene_from_dict
from raylab.keypath import apply_override
from raylab.render import frame as frames
from raylab.render import fused, render, shadows, surfaces
from raylab.scene.camera import camera_rays
from raylab.shading import kernels
from raylab.trace import tracer as tracer_module
from raylab.trace.tracer import Tracer
from raylab.plan import make_plan
from raylab.render.geometry import SceneGeometry, exact_sphere
from raylab.scene.lights import resolve_lights
from raylab.trace import error_bound
from scene_builders import camera, plane, scene_doc

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests" / "reference_renders"))

import cases as reference  # noqa: E402


def _unfused(monkeypatch):
    """Frames from now on take today's path (``fused.covers`` says no)."""
    monkeypatch.setattr(fused, "covers", lambda frame: False)


def _renders_both_ways(scene, monkeypatch, threads):
    """(fused render, unfused render, whether the fused one cast any shadow ray through today's path)."""
    calls = []
    real = shadows.shadow_visibility

    def watched(*args, **kw):
        calls.append(1)
        return real(*args, **kw)

    with monkeypatch.context() as m:
        m.setattr(shadows, "shadow_visibility", watched)
        a = render(scene, threads=threads)
    with monkeypatch.context() as m:
        _unfused(m)
        b = render(scene, threads=threads)
    return a, b, bool(calls)


def _same(a, b):
    for field in ("image", "depth", "object_id"):
        assert np.array_equal(getattr(a, field), getattr(b, field)), field
    assert a.stats["rays"] == b.stats["rays"]
    assert a.stats["lights"] == b.stats["lights"]
    assert a.stats["hits"] == b.stats["hits"]


@pytest.mark.parametrize("name", ["direct", "glass"])
@pytest.mark.parametrize("threads", [1, 2])
def test_every_benchmark_scene_is_identical_fused_and_unfused(name, threads, monkeypatch):
    """benchmarks/scenes at 202x170 (edge tiles, partial packets, bands in parallel on two threads):
    the opaque scene (a)
    takes the fused path (no shadow ray through today's), the glass one today's (transparent
    occluders are walked surface by surface there), and both give today's frame exactly."""
    path = ROOT / "benchmarks" / "scenes" / f"{name}.toml"
    data = read_toml(path)
    for key, value in (("camera.width", 202), ("camera.height", 170), ("render.backend", "packets"),
                       ("render.threads", threads)):
        apply_override(data, key, value)
    scene = scene_from_dict(data, source=name, base_dir=path.parent)
    a, b, through_today = _renders_both_ways(scene, monkeypatch, threads)
    _same(a, b)
    assert a.stats["rays"]["shadow"] > 10000
    assert a.stats["band_workers"] == threads
    assert through_today == (name == "glass")


@pytest.mark.parametrize("case", reference.CASES, ids=lambda case: case.name)
def test_every_reference_render_is_identical_fused_and_unfused(case, monkeypatch):
    """Every stored reference case on the packet backend, one thread: fused against unfused (the
    opaque cases take the fused path; the glass ones, whose occluders are transparent, today's)."""
    scene = reference.build_scene(case, "packets", 1)
    a, b, through_today = _renders_both_ways(scene, monkeypatch, 1)
    _same(a, b)
    covered = (not make_plan(scene).transparent_objects and not any(exact_sphere(o) for o in scene.objects)
               and all(light.position[3] != 0.0 for light in resolve_lights(scene)))
    if covered and a.stats["rays"]["shadow"]:
        assert not through_today, case.name


def test_a_scene_far_from_the_origin_is_identical_fused_and_unfused(monkeypatch):
    """1e5 from the origin the tracer is shifted (``raylab.trace.rebase``): the fused kernel refines
    the hits with the traced frame's bound, packs its shadow rays less the shift and stops them
    short by the traced frame's bound, as the unfused path does, so the frame is the unfused one
    exactly (and it takes the fused path)."""
    o = 1e5
    doc = scene_doc([{"name": "floor", "shape": plane([6.0, 6.0]), "translate": [o, o, o]},
                     {"name": "ball", "shape": {"type": "sphere", "radius": 0.5, "subdivisions": 4},
                      "translate": [o, o + 0.5, o]}],
                    [{"position": [o + 4.0, o + 0.9, o - 1.2, 1.0]}],
                    camera=camera((o + 2.2, o + 0.35, o + 1.2), (o, o + 0.05, o), width=64, height=48),
                    render={"backend": "packets", "threads": 1})
    scene = scene_from_dict(doc, source="t")
    geometry = SceneGeometry(scene, threads=1, backend="packets")
    try:
        assert np.array_equal(geometry.tracer.shift, [o, o, o])
    finally:
        geometry.close()
    raw = []
    real = fused.takes_raw_hits
    with monkeypatch.context() as m:
        m.setattr(fused, "takes_raw_hits", lambda frame: raw.append(real(frame)) or raw[-1])
        a, b, through_today = _renders_both_ways(scene, monkeypatch, 1)
    _same(a, b)
    assert not through_today and a.stats["rays"]["shadow"] > 1000
    assert raw and raw[0]  # every object Phong: the fused call refines the hits too, with the traced bound


def test_the_fused_path_covers_only_what_it_can(monkeypatch):
    """The scene's conditions: the embreex backend, the numpy kernels, a directional light, a
    transparent object, an exact sphere each send a frame to today's path; recording the rays too."""
    base = scene_doc([{"name": "floor", "shape": plane([4.0, 4.0])}], [{"position": [0.0, 3.0, 1.0, 1.0]}],
                     camera=camera((0.0, 2.0, 3.0), width=8, height=8))

    def chosen(doc, record=None):
        scene = scene_from_dict(doc, source="t")
        geometry = SceneGeometry(scene, threads=1, backend=scene.render.backend)
        try:
            return frames.Frame(scene, geometry, record_rays=record).execution
        finally:
            geometry.close()

    packets = {**base, "render": {"backend": "packets"}}
    assert chosen(packets) is frames.FUSED
    assert chosen(packets, record=[]) is frames.COMPILED
    assert chosen({**base, "render": {"backend": "embreex"}}) is frames.COMPILED
    assert chosen({**packets, "render": {"backend": "packets", "kernels": "numpy"}}) is frames.NUMPY
    assert chosen({**packets, "lights": [{"position": [0.0, 1.0, 1.0, 0.0]}]}) is frames.COMPILED
    glass = {"name": "pane", "shape": plane([1.0, 1.0]), "translate": [0.0, 1.0, 0.0],
             "material": {"transparency": 0.5}}
    assert chosen({**packets, "objects": base["objects"] + [glass]}) is frames.COMPILED
    ball = {"name": "ball", "shape": {"type": "sphere", "radius": 0.5}, "translate": [0.0, 0.5, 0.0],
            "shading": "exact"}
    assert chosen({**packets, "objects": base["objects"] + [ball]}) is frames.COMPILED


@pytest.mark.parametrize("m", [0, 1, 15, 16, 17, 255, 256, 257, 1000])
@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_the_fused_kernel_gives_todays_colours_and_counts(m, dtype):
    """Random hits above and below an occluding plane (block and packet boundaries: m around 16
    and 256), colours pushed past both clamps, a point exactly at the light (its ray degenerate:
    the null ray, unoccluded) and a light without shadows: the colours, the shadow rays and the
    lit hits are today's, and both answers occur (the test could fail)."""
    rng = np.random.default_rng(20 + m)
    doc = scene_doc([{"name": "roof", "shape": plane([4.0, 4.0]), "translate": [0.0, 1.0, 0.0]}],
                    [{"position": [0.0, 3.0, 0.0, 1.0]}, {"position": [2.5, 2.0, -1.0, 1.0], "shadows": False},
                     {"position": [-1.0, 4.0, 0.5, 1.0]}],
                    camera=camera((0.0, 2.0, 5.0), width=8, height=8),
                    render={"backend": "packets", "threads": 1, "precision": np.dtype(dtype).name})
    scene = scene_from_dict(doc, source="t")
    geometry = SceneGeometry(scene, threads=1)
    try:
        frame = frames.Frame(scene, geometry)
        assert frame.execution is frames.FUSED
        n = m + 7
        points = rng.uniform([-2.5, -1.0, -2.5], [2.5, 2.9, 2.5], size=(n, 3))
        if m:
            points[3 % n] = (0.0, 3.0, 0.0)  # at the first light
        ng = rng.normal(size=(n, 3))
        ng /= np.linalg.norm(ng, axis=1, keepdims=True)
        error = error_bound(points, rng.uniform(0.0, 4.0, n), np.zeros(3))
        rows = rng.permutation(n)[:m].astype(np.int64)
        sel = rng.permutation(m + 5)[:m].astype(np.int64)
        base = rng.uniform(-0.3, 1.0, (m, 3))
        direct = rng.uniform(-0.2, 0.9, (3, m, 3)).astype(dtype)
        lit = numerics.any_positive(direct)
        results = []
        for run in (shadows.shadowed_colour, fused.shadowed_colour_fused):
            band = frame.for_band(ray_threads=1)
            band.ray_log = type(frame.ray_log)()
            out = np.full((m + 5, 3), -7.0, dtype=np.float32)
            run(band, base, direct, lit, (points, ng, error), rows, sel, out)
            results.append((out, band.shadow_tested, band.lit_hits, band.ray_log.rays))
        (out_a, tested_a, lit_a, rays_a), (out_b, tested_b, lit_b, rays_b) = results
        assert np.array_equal(out_a, out_b)
        assert (tested_a, lit_a, rays_a) == (tested_b, lit_b, rays_b)
        assert tested_b[1] == 0 and lit_b[1] == int(lit[1].sum())  # no shadow rays for the second light
        if m >= 256:
            assert 0 < lit_b[0] < tested_b[0] and 0 < lit_b[2] < tested_b[2]  # some occluded, some not
    finally:
        geometry.close()


def test_bands_cast_on_several_threads_take_todays_path(monkeypatch):
    """A band whose batches are split over threads (``ray_threads`` 2) is not the fused kernel's
    (it casts on the band's thread only): today's path runs instead."""
    calls = []
    monkeypatch.setattr(shadows, "shadowed_colour", lambda *a: calls.append(a))

    class Band:
        ray_threads = 2

    fused.shadowed_colour_fused(Band(), np.zeros((1, 3)), np.zeros((1, 1, 3)), np.ones((1, 1), bool), None, None,
                                None, None)
    assert len(calls) == 1


# ---------------------------------------------------------------------------------------
# The fused shading step: normals, light terms, shadow rays and sums in one call per band
# ---------------------------------------------------------------------------------------
_LIGHTS = [
    {"name": "near", "position": [1.5, 3.0, 2.0, 1.0], "constant_attenuation": 0.5, "linear_attenuation": 0.2,
     "quadratic_attenuation": 0.05},
    {"name": "spot", "position": [-2.0, 3.0, 1.0, 1.0], "spot_direction": [0.5, -0.8, -0.3], "spot_cutoff_deg": 35.0,
     "spot_exponent": 8.0, "diffuse": [0.5, 0.5, 0.8], "specular": [0.9, 0.8, 0.7]},
    {"name": "unshadowed", "position": [0.0, 2.0, 4.0, 1.0], "diffuse": [0.3, 0.2, 0.1], "ambient": [0.05, 0.0, 0.1],
     "shadows": False},
    {"name": "off", "position": [0.0, 5.0, 0.0, 1.0], "enabled": False},
    {"name": "headlamp", "position": [0.3, 0.2, 0.0, 1.0], "attach": "camera", "diffuse": [0.2, 0.2, 0.2]},
]


def _mixed_objects(all_phong):
    """Objects of several materials, model overrides and shading modes (flat, Gouraud, the exact
    torus, Phong with GGX, with Phong's lobe, inverse-square attenuation and the course's spot),
    and an open card with a back material (seen from both sides); all Phong with ``all_phong``."""
    objects = [
        {"name": "floor", "shape": plane([6.0, 6.0]), "material": "white_plastic"},
        {"name": "ball", "shape": {"type": "sphere", "radius": 0.5, "subdivisions": 2},
         "translate": [-1.0, 0.5, 0.0], "material": "gold", "shading": "flat"},
        {"name": "box", "shape": {"type": "box", "size": [0.7, 0.7, 0.7]}, "translate": [1.0, 0.35, -0.4],
         "rotate_deg": [0.0, 30.0, 0.0], "material": "ruby", "shading": "gouraud"},
        {"name": "ring", "shape": {"type": "torus", "major_radius": 0.45, "minor_radius": 0.15},
         "translate": [0.1, 0.15, 0.9], "material": "chrome", "shading": "exact"},
        {"name": "bead", "shape": {"type": "sphere", "radius": 0.3, "subdivisions": 3}, "translate": [0.3, 0.3, -1.3],
         "material": {"preset": "jade", "shininess": 90}, "lighting": {"specular": "ggx"}},
        {"name": "pebble", "shape": {"type": "sphere", "radius": 0.25, "subdivisions": 3},
         "translate": [-0.4, 0.25, 1.2], "material": "copper",
         "lighting": {"specular": "phong", "attenuation": "inverse-square", "spot": "cone"}},
        {"name": "card", "shape": plane([1.2, 0.8]), "translate": [-0.2, 0.9, -0.6], "rotate_deg": [-110.0, 25.0, 0.0],
         "material": "emerald", "back_material": "turquoise"},
    ]
    for obj in objects:
        obj["shading"] = "phong" if all_phong else obj.get("shading", "phong")
    return objects


def _mixed_scene(*, all_phong, two_side, local_viewer, precision, threads, orthographic=False):
    cam = camera((0.4, 1.8, 3.6), (0.0, 0.4, 0.0), width=72, height=52,
                 **({"projection": "orthographic", "ortho_height": 3.5} if orthographic else {"fov_deg": 50.0}))
    doc = scene_doc(_mixed_objects(all_phong), _LIGHTS, camera=cam,
                    render={"backend": "packets", "threads": threads, "precision": precision, "band_rows": 8},
                    ambient=[0.2, 0.2, 0.25], two_side=two_side, local_viewer=local_viewer)
    return scene_from_dict(doc, source="t")


def _spied(monkeypatch, module, name, calls):
    real = getattr(module, name)

    def spy(*args, **kw):
        calls.append(name)
        return real(*args, **kw)

    monkeypatch.setattr(module, name, spy)


@pytest.mark.parametrize("all_phong, two_side, local_viewer, precision, threads, orthographic", [
    (False, True, True, "float32", 1, False),
    (False, False, False, "float64", 2, False),
    (True, True, False, "float32", 2, False),
    (True, False, True, "float64", 1, False),
    (True, True, True, "float32", 1, True),  # an orthographic local viewer: wo toward the eye, not -d
])
def test_several_objects_materials_and_shading_modes_are_identical_fused(all_phong, two_side, local_viewer,
                                                                         precision, threads, orthographic,
                                                                         monkeypatch):
    """Flat, Gouraud, exact and Phong objects with their own materials, back materials and model
    overrides under an attenuated point light, a spot, a light without shadows, a disabled one and
    one attached to the camera, in bands of 8 rows (some empty: the sky above the floor): the fused
    frame is the unfused one bit for bit, with the same rays, hits and lit hits per light. Every
    Phong hit goes through the fused kernel; where every object is Phong no per-hit array is made
    (no refined hit record, no grouping, no normals array, no lighting call, no unfused shadowed
    sum), but for the orthographic local viewer, whose viewer directions need the refined hits."""
    scene = _mixed_scene(all_phong=all_phong, two_side=two_side, local_viewer=local_viewer, precision=precision,
                         threads=threads, orthographic=orthographic)
    calls, shaded = [], []
    real = fused._shade_kernel

    def kernel(*args):
        shaded.append(args[7].size)  # the rows lit in the call (after the null origin, the shift, its error)
        return real(*args)

    with monkeypatch.context() as m:
        m.setattr(fused, "_shade_kernel", kernel)
        for module, name in ((surfaces, "group_hits"), (kernels, "lighting_compiled_groups"),
                             (Tracer, "shading_normals"), (shadows, "shadowed_colour"), (tracer_module, "refine_hits")):
            _spied(m, module, name, calls)
        a = render(scene)
    with monkeypatch.context() as m:
        _unfused(m)
        b = render(scene)
    _same(a, b)
    assert a.stats["bands"] > 4 and a.stats["rays"]["shadow"] > 1000
    assert all(light["lit_hits"] > 0 for light in a.stats["lights"] if light["name"] != "off")
    assert shaded and min(shaded) > 0
    if all_phong and not orthographic:
        assert sum(shaded) == a.stats["hits"]  # every hit, in the fused call, refined there
        assert calls == []
    elif all_phong:  # the orthographic local viewer reads the refined hits' positions
        assert sum(shaded) == a.stats["hits"] and set(calls) == {"refine_hits"}
    else:
        assert "group_hits" in calls and "refine_hits" in calls and "shadowed_colour" not in calls
        assert 0 < sum(shaded) < a.stats["hits"]  # the flat/Gouraud sums fused too


def test_the_fused_shading_is_the_first_steps_frame_and_needs_shadow_rays_from_the_hits(monkeypatch):
    """The benchmarks' switch (``fused.SHADING`` False) sends a covered frame to the first step
    (``FUSED_SUM``), with the same image; ``shadow_origin = "tangent-planes"`` (shadow rays from
    moved points) keeps the first step too."""
    scene = _mixed_scene(all_phong=True, two_side=False, local_viewer=True, precision="float32", threads=1)
    geometry = SceneGeometry(scene, threads=1)
    try:
        assert frames.Frame(scene, geometry).execution is frames.FUSED
        a = render(scene, geometry=geometry)
        monkeypatch.setattr(fused, "SHADING", False)
        assert frames.Frame(scene, geometry).execution is frames.FUSED_SUM
        b = render(scene, geometry=geometry)
    finally:
        geometry.close()
    _same(a, b)
    monkeypatch.setattr(fused, "SHADING", True)
    tangent = scene_from_dict({**scene_doc(_mixed_objects(True), _LIGHTS,
                                           render={"backend": "packets", "shadow_origin": "tangent-planes"})},
                              source="t")
    geometry = SceneGeometry(tangent, threads=1)
    try:
        assert frames.Frame(tangent, geometry).execution is frames.FUSED_SUM
    finally:
        geometry.close()


@pytest.mark.parametrize("precision", ["float32", "float64"])
def test_the_fused_shading_of_no_hit_one_hit_and_block_edges_is_the_unfused(precision):
    """``shade_fused`` on a band's hits, refined by the tracer or left as Embree's answers
    (``refined=False``: the call refines them), one call per selection: none, one hit (on each object),
    runs cut at the scratch's 1024 and the block's 4096 hits (over 4200 hits, the objects'
    hits interleaved in ray order): the colours written, the rows left alone, the shadow rays and
    lit hits are the unfused path's (``surfaces.shade_compiled``) exactly."""
    doc = scene_doc(_mixed_objects(True), _LIGHTS, camera=camera((0.4, 1.8, 3.6), (0.0, 0.4, 0.0), width=112,
                                                                 height=80, fov_deg=50.0),
                    render={"backend": "packets", "threads": 1, "precision": precision}, two_side=True,
                    local_viewer=True)
    scene = scene_from_dict(doc, source="t")
    geometry = SceneGeometry(scene, threads=1)
    try:
        frame = frames.Frame(scene, geometry)
        assert frame.execution is frames.FUSED
        eye, dirs = camera_rays(scene.camera, slice(0, scene.camera.height), seed=0)
        directions = dirs.reshape(-1, 3)
        hits = frame.tracer.intersect(eye.reshape(-1, 3), directions, kind="primary", tile_width=scene.camera.width,
                                      threads=1)
        raw = frame.tracer.intersect(eye.reshape(-1, 3), directions, kind="primary", tile_width=scene.camera.width,
                                     threads=1, refined=False)
        assert raw.position is None and np.array_equal(raw.hit, hits.hit) and np.array_equal(raw.geom, hits.geom)
        idx = np.flatnonzero(hits.hit)
        assert idx.size > 4200 and len(set(hits.geom[idx])) == len(scene.objects)
        firsts = [idx[hits.geom[idx] == g][:1] for g in range(len(scene.objects))]
        selections = [idx[:0], *firsts, idx[:1025], idx[1000:4100], idx]
        for sel in selections:
            results = []
            for shade, record in ((surfaces.shade_compiled, hits), (fused.shade_fused, hits), (fused.shade_fused, raw)):
                band = frame.for_band(ray_threads=1)
                band.ray_log = type(frame.ray_log)()
                out = np.full((directions.shape[0], 3), -7.0, dtype=np.float32)
                shade(band, record, directions, sel, out)
                results.append((out, band.shadow_tested, band.lit_hits, band.ray_log.rays))
            (out_a, *counts_a) = results[0]
            for out_b, *counts_b in results[1:]:  # refined by the tracer, then by the fused call itself
                assert np.array_equal(out_a, out_b), sel.size
                assert counts_a == counts_b, sel.size
                assert np.all(out_b[np.setdiff1d(np.arange(out.shape[0]), sel)] == -7.0)  # no other row written
                assert np.all(out_b[sel] >= 0.0)
    finally:
        geometry.close()
