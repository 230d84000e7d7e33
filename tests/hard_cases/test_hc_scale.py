"""Hard cases of position and scale: the same scene 10^5 from the origin, and at 10^-4 and 10^4 scale."""

import copy

import numpy as np
import pytest

SHADING = ("flat", "gouraud", "phong", "exact")


def _unit_scene(hc, shading, precision="float32"):
    ball = hc.ball(shading, subdivisions=3, translate=[0.0, 0.0, 0.0])
    floor = hc.floor(shading, size=6.0, y=-1.0, segments=2)
    # A directional light (scale-free: no attenuation) casting the ball's shadow onto the floor.
    lights = [{"position": [0.4, 1.0, 0.3, 0.0]}]
    return hc.scene([ball, floor], lights, cam=hc.camera(position=(0.0, 1.5, 4.0), look_at=(0.0, -0.3, 0.0),
                                                          size=32), precision=precision)


def _transformed(doc, scale=1.0, offset=(0.0, 0.0, 0.0)):
    """x -> scale·x + offset applied to every object, the camera (lights are directional)."""
    doc = copy.deepcopy(doc)
    off = np.asarray(offset, dtype=np.float64)
    move = lambda p: [float(v) for v in scale * np.asarray(p, dtype=np.float64) + off]  # noqa: E731
    cam = doc["camera"]
    cam["position"], cam["look_at"] = move(cam["position"]), move(cam["look_at"])
    for obj in doc["objects"]:
        obj["translate"] = move(obj.get("translate", [0.0, 0.0, 0.0]))
        obj["scale"] = scale
    return doc


def _stable(result, image, spread_max):
    """Pixels whose 3x3 neighbourhood is one object with colour varying < spread_max (not an edge)."""
    ids = np.pad(result.object_id, 1, mode="edge")
    img = np.pad(image, ((1, 1), (1, 1), (0, 0)), mode="edge")
    h, w = result.object_id.shape
    same = np.ones((h, w), bool)
    spread = np.zeros((h, w))
    for dy in range(3):
        for dx in range(3):
            same &= ids[dy:dy + h, dx:dx + w] == result.object_id
            spread = np.maximum(spread, np.abs(img[dy:dy + h, dx:dx + w] - image).max(axis=-1))
    return same & (spread < spread_max)


def _compare(hc, doc, moved, tol, max_fraction, shading):
    ref = hc.run(doc)
    ref_image = hc.check(ref)
    image = hc.check(hc.run(moved))
    diff = np.abs(image - ref_image).max(axis=-1)
    # Flat regions (floor interior, lit or in shadow): exactly where acne would show. Must agree.
    flat = _stable(ref, ref_image, 0.05)
    assert flat.sum() > 0.4 * flat.size
    assert diff[flat].max() <= tol, diff[flat].max()
    # Smooth regions (the ball's gradients too). Flat shading has a colour step at every facet
    # edge, which a sub-pixel shift can flip: there only a fraction may differ.
    smooth = _stable(ref, ref_image, 0.2)
    if shading == "flat":
        assert np.mean(diff[smooth] > tol) <= max_fraction, np.mean(diff[smooth] > tol)
    else:
        assert diff[smooth].max() <= tol, diff[smooth].max()
    # Over the whole frame only silhouette / shadow-edge / facet-edge pixels may flip.
    assert np.mean(diff > tol) <= 3 * max_fraction, np.mean(diff > tol)


@pytest.mark.parametrize("shading", SHADING)
def test_translated_1e5(hc, shading):
    """1e5 from the origin the image is the origin's, to float32 image rounding.

    At |x| = 1e5 a float32 has a spacing of 2^-7 = 0.0078: traced in world coordinates, vertices
    and origins moved by up to half of it and the hit error bound grew to 16 · 2^-24 · 1e5 = 0.095,
    so silhouettes, the floor's far edge and the shadow's edge moved (main before the traced
    frame: 11-19 pixels of 1024 differed by more than 0.03, up to 0.56). The tracer traces the
    scene less its shift (``raylab.trace.rebase``): 1e5 is a multiple of the shift's grid here
    (8, the power of two at least the floor's width 6), so the traced float32 numbers are the
    origin's up to the float64 rounding of x + 1e5 (1.5e-11), which can flip a float32 rounding
    only within 1.5e-11 of a rounding boundary; shading stays in world coordinates, where float64
    carries 1e5 to 1.5e-11 and a directional light and non-local viewer read no position. So
    every pixel agrees within 1e-6 (float32 image rounding: 6e-8), but for at most 3 where a ray
    through an edge met a flipped ulp (generous: ~100 edge pixels, each 1e-5 of a pixel's width
    at risk). Measured: all 1024 within 3e-8 in every mode and precision.
    """
    for precision in ("float64", "float32"):
        doc = _unit_scene(hc, shading, precision)
        ref = hc.run(doc)
        moved = hc.run(_transformed(doc, offset=(1e5, 1e5, 1e5)))
        diff = np.abs(hc.check(moved) - hc.check(ref)).max(axis=-1)
        assert np.count_nonzero(diff > 1e-6) <= 3, (precision, np.count_nonzero(diff > 1e-6), diff.max())
        assert np.count_nonzero(moved.object_id != ref.object_id) <= 3, precision


@pytest.mark.parametrize("scale", [1e-4, 1e4])
@pytest.mark.parametrize("shading", SHADING)
def test_scaled(hc, shading, scale):
    """Floating point is scale-invariant (relative spacing 2^-24 at any exponent), so a scene scaled
    by 1e-4 or 1e4 must give the unit image up to rounding: any fixed epsilon would show here.

    Tolerance: positions carry a relative error of a few 2^-24; shading errors ~1e-6. Scaling by
    1e-4 / 1e4 is not exact in binary, so vertices differ by 1 ulp: 1e-4 is a generous bound on
    stable pixels; at most 1% of pixels (edges hit by a 1-ulp shift) may differ more.
    """
    doc = _unit_scene(hc, shading)
    _compare(hc, doc, _transformed(doc, scale=scale), tol=1e-4, max_fraction=0.01, shading=shading)


@pytest.mark.parametrize("transform", [dict(offset=(1e5, 1e5, 1e5)), dict(scale=1e-4), dict(scale=1e5),
                                       dict(scale=1e-4, offset=(1e5, -1e5, 1e5))])
def test_exact_sphere_far_away_and_at_any_scale(hc, transform):
    """The exact sphere is traced in float64 (raylab.trace.spheres), so far from the origin and at
    any scale its pixels keep the unit image's colour to float64 accuracy, where the meshes above
    are only held to float32's spacing (0.03 at 1e5): every pixel whose 3x3 neighbourhood is the
    ball in both images (not its silhouette, not the floor's shadow on it: a directional light
    above, so none) agrees within 1e-6, and the ball never shadows itself (its lit pixels are
    as bright as with shadows off)."""
    ball = hc.ball("exact", subdivisions=1, translate=[0.0, 0.0, 0.0])
    lights = [{"position": [0.4, 1.0, 0.3, 0.0]}]
    doc = hc.scene([ball], lights, cam=hc.camera(position=(0.0, 1.5, 4.0), look_at=(0.0, 0.0, 0.0), size=32),
                   precision="float64")
    ref = hc.run(doc)
    moved_doc = _transformed(doc, **transform)
    moved = hc.run(moved_doc)
    a, b = hc.check(ref), hc.check(moved)
    inside = _stable(ref, a, 1.0) & _stable(moved, b, 1.0) & (ref.object_id == 0)
    assert inside.sum() > 200  # of 1024 (264 here)
    assert np.abs(a - b)[inside].max() <= 1e-6, np.abs(a - b)[inside].max()
    moved_doc["render"]["shadows"] = False
    np.testing.assert_array_equal(hc.check(hc.run(moved_doc)), b)
