"""Property-based tests over random scenes: finite, in range, deterministic, invariant to what must
not matter (a switched-off light, an object no ray reaches)."""

import copy

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from raylab.config import scene_from_dict
from raylab.render import render

SETTINGS = settings(derandomize=True, deadline=None, max_examples=12,
                    suppress_health_check=[HealthCheck.too_slow])

unit = st.floats(0.0, 1.0, allow_nan=False)
colour = st.lists(unit, min_size=3, max_size=3)
coord = st.floats(-2.0, 2.0, allow_nan=False)
SHAPES = [
    {"type": "sphere", "radius": 0.6, "subdivisions": 2},
    {"type": "uv_sphere", "radius": 0.5, "segments": 12, "rings": 6},
    {"type": "box", "size": [0.8, 0.6, 0.9]},
    {"type": "cylinder", "radius": 0.4, "height": 0.9, "sections": 12},
    {"type": "torus", "major_radius": 0.6, "minor_radius": 0.2},
    {"type": "plane", "size": [3.0, 3.0], "segments": 2},
]


@st.composite
def objects(draw, index):
    material = {"ambient": draw(colour), "diffuse": draw(colour), "specular": draw(colour),
                "emission": [x * 0.2 for x in draw(colour)], "shininess": draw(st.floats(0.0, 128.0)),
                "transparency": draw(st.sampled_from([1.0, 1.0, 0.0, 0.5, draw(unit)])),
                "ior": draw(st.floats(1.0, 3.0))}
    return {"name": f"o{index}", "shape": draw(st.sampled_from(SHAPES)),
            "translate": [draw(coord), draw(coord) * 0.5, draw(coord) * 0.5],
            "rotate_deg": [draw(st.floats(-180, 180)) for _ in range(3)],
            "scale": draw(st.floats(0.3, 1.5)),
            "shading": draw(st.sampled_from(["flat", "gouraud", "phong", "exact"])),
            "material": material}


@st.composite
def lights(draw):
    light = {"position": [draw(coord), draw(coord) + 1.0, draw(coord) + 2.0, draw(st.sampled_from([0.0, 1.0]))],
             "ambient": [x * 0.3 for x in draw(colour)], "diffuse": draw(colour), "specular": draw(colour),
             "shadows": draw(st.booleans())}
    if light["position"][:3] == [0.0, 0.0, 0.0]:
        light["position"][1] = 1.0
    if draw(st.booleans()):
        light.update(spot_direction=[draw(coord), -1.0, draw(coord)], spot_exponent=draw(st.floats(0, 128)),
                     spot_cutoff_deg=draw(st.floats(0.0, 90.0)))
    if draw(st.booleans()):
        light.update(linear_attenuation=draw(st.floats(0, 1)), quadratic_attenuation=draw(st.floats(0, 1)))
    return light


@st.composite
def scenes(draw):
    n = draw(st.integers(1, 3))
    return {
        "background": draw(colour),
        "camera": {"position": [draw(coord), draw(coord) + 1.0, 5.0], "look_at": [0.0, 0.0, 0.0],
                   "fov_deg": draw(st.floats(20.0, 70.0)), "width": 20, "height": 16,
                   "spp": draw(st.sampled_from([1, 1, 4]))},
        "render": {"transmission": draw(st.sampled_from(["blend", "snell", "fresnel"])),
                   "max_depth": draw(st.integers(0, 4)), "shadows": draw(st.booleans()),
                   "precision": draw(st.sampled_from(["float32", "float64"]))},
        "light_model": {"ambient": [x * 0.3 for x in draw(colour)], "local_viewer": draw(st.booleans()),
                        "two_side": draw(st.booleans()),
                        "specular": draw(st.sampled_from(["blinn-phong", "phong"])),
                        "attenuation": draw(st.sampled_from(["opengl", "none", "clamped-polynomial"])),
                        "spot": draw(st.sampled_from(["opengl", "cone"]))},
        "lights": [draw(lights()) for _ in range(draw(st.integers(1, 2)))],
        "objects": [draw(objects(i)) for i in range(n)],
    }


def _render(doc):
    return render(scene_from_dict(copy.deepcopy(doc), source="property"))


@SETTINGS
@given(scenes())
def test_random_scene_finite_in_range_deterministic(doc):
    """Every render is finite, within [0, 1] (each surface colour is clamped, blends are convex,
    the background is in [0, 1]), and the same config gives identical bytes."""
    first = _render(doc)
    assert np.all(np.isfinite(first.image))
    assert first.image.min() >= 0.0 and first.image.max() <= 1.0
    second = _render(doc)
    assert first.image.tobytes() == second.image.tobytes()
    assert first.object_id.tobytes() == second.object_id.tobytes()


@SETTINGS
@given(scenes(), lights())
def test_switched_off_light_contributes_nothing(doc, extra):
    """A light with enabled = false gives the same image, bit for bit, as no light at all."""
    with_off = copy.deepcopy(doc)
    with_off["lights"].append(dict(extra, enabled=False))
    assert _render(with_off).image.tobytes() == _render(doc).image.tobytes()


def _traced(doc):
    """The render, and its tracer's shift (``raylab.trace.rebase``: the traced frame)."""
    result = render(scene_from_dict(copy.deepcopy(doc), source="property"), keep_tracer=True)
    try:
        return result, result.tracer.shift.copy()
    finally:
        result.tracer.close()


@SETTINGS
@given(scenes(), st.sampled_from(SHAPES))
def test_unreachable_object_changes_nothing(doc, shape):
    """A small opaque object 1000 units behind the camera is outside the view (fov < 90°, looking
    at -z) and, 0.1 wide at that distance (1e-4 rad), practically outside every secondary ray:
    the image must be unchanged, bit for bit. This also catches scene-extent-dependent epsilons.

    One thing it may change by design: the traced frame, where the scene's bounds set it
    (``raylab.trace.rebase``: a scene whose centre is farther from the origin than its width is
    traced less a shift; the far object widens the bounds, so that scene is traced unshifted).
    Then Embree's float32 vertices round on another grid, by at most 2⁻²⁴ of the scene's width:
    every pixel may move by float32 rounding (1e-4 is ~100 times what a 1-ulp move of a hit gives
    through the steepest model here, a shininess-128 highlight), and a ray through an edge may
    flip (at most 1% of the pixels, 3 of 320)."""
    hidden = copy.deepcopy(doc)
    cam = hidden["camera"]["position"]
    hidden["objects"].append({"name": "hidden", "shape": shape, "scale": 0.1,
                              "translate": [cam[0], cam[1], cam[2] + 1000.0], "material": {"transparency": 1.0}})
    (a, shift_a), (b, shift_b) = _traced(hidden), _traced(doc)
    if np.array_equal(shift_a, shift_b):
        assert a.image.tobytes() == b.image.tobytes()
    else:
        moved = np.abs(a.image - b.image).max(axis=-1) > 1e-4
        assert np.count_nonzero(moved) <= 0.01 * moved.size, np.count_nonzero(moved)


# ------------------------------------------------------------------ the whole accepted range
# Values anywhere the config accepts them (raylab.limits: colours up to 1e6, lengths up to 1e9,
# scale factors down to 1e-9, attenuation coefficients 0 or from 1e-12), hypothesis's boundary
# and subnormal picks included: whatever scene the config accepts renders without an exception
# and writes only finite values.
from hypothesis import reject  # noqa: E402

from raylab.errors import ConfigError  # noqa: E402
from raylab.limits import ATTENUATION_MIN, COLOUR_LIMIT, LENGTH_LIMIT, SCALE_MIN  # noqa: E402

wide_colour = st.lists(st.floats(0.0, COLOUR_LIMIT), min_size=3, max_size=3)
wide_coord = st.floats(-LENGTH_LIMIT / 4, LENGTH_LIMIT / 4)
wide_point = st.lists(wide_coord, min_size=3, max_size=3)
coefficient = st.one_of(st.just(0.0), st.just(ATTENUATION_MIN), st.floats(ATTENUATION_MIN, 1e6))
WIDE_SHAPES = st.one_of(
    st.builds(lambda r: {"type": "sphere", "radius": r, "subdivisions": 1}, st.floats(SCALE_MIN, 1e5)),
    st.builds(lambda s: {"type": "box", "size": s}, st.lists(st.floats(SCALE_MIN, 1e5), min_size=3, max_size=3)),
    st.builds(lambda s: {"type": "plane", "size": s}, st.lists(st.floats(SCALE_MIN, 1e5), min_size=2, max_size=2)),
)


@st.composite
def wide_scenes(draw):
    objects = [{"name": f"o{i}", "shape": draw(WIDE_SHAPES), "translate": draw(wide_point),
                "rotate_deg": [draw(st.floats(-360, 360)) for _ in range(3)],
                "scale": draw(st.floats(SCALE_MIN, 1e3)),
                "shading": draw(st.sampled_from(["flat", "gouraud", "phong"])),
                "material": {"ambient": draw(wide_colour), "diffuse": draw(wide_colour),
                             "specular": draw(wide_colour), "emission": draw(wide_colour),
                             "shininess": draw(st.floats(0.0, 128.0)),
                             "transparency": draw(st.sampled_from([1.0, 0.0, 0.5])),
                             "ior": draw(st.floats(0.01, 100.0))}}
               for i in range(draw(st.integers(1, 2)))]
    lights = [{"position": draw(wide_point) + [draw(st.sampled_from([0.0, 1.0, 1e-3, 1e3]))],
               "ambient": draw(wide_colour), "diffuse": draw(wide_colour), "specular": draw(wide_colour),
               "constant_attenuation": draw(coefficient), "linear_attenuation": draw(coefficient),
               "quadratic_attenuation": draw(coefficient)}
              for _ in range(draw(st.integers(1, 2)))]
    return {
        "background": draw(wide_colour),
        "camera": {"position": draw(wide_point), "look_at": draw(wide_point), "fov_deg": draw(st.floats(1.0, 170.0)),
                   "width": 8, "height": 6},
        "render": {"transmission": draw(st.sampled_from(["blend", "snell", "fresnel"])),
                   "max_depth": draw(st.integers(0, 3)), "shadows": draw(st.booleans()),
                   "precision": draw(st.sampled_from(["float32", "float64"])), "threads": 1},
        "light_model": {"ambient": draw(wide_colour), "local_viewer": draw(st.booleans()),
                        "two_side": draw(st.booleans()),
                        "attenuation": draw(st.sampled_from(["opengl", "none", "clamped-polynomial"]))},
        "lights": lights,
        "objects": objects,
    }


@settings(derandomize=True, deadline=None, max_examples=40, suppress_health_check=[HealthCheck.too_slow])
@given(wide_scenes())
def test_any_accepted_scene_renders_finite(doc):
    try:
        scene = scene_from_dict(copy.deepcopy(doc), source="property")
    except ConfigError:
        reject()  # outside what the config accepts: not this property's business
    result = render(scene)  # raises FloatingPointError on a non-finite pixel
    assert np.isfinite(result.image).all()
    assert not np.isnan(result.depth).any()
