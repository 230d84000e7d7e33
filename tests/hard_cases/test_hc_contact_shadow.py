"""Hard case: the shadow where a ball meets the floor it rests on, a grazing light, far from the origin.

Issue 16: 1e5 from the origin, the floor's shadow-ray origins were pushed past a bound of
16 · 2⁻²⁴ · 1e5 = 0.095 (float32's spacing there, times the margin), more than the gap between
the ball and the floor within ~0.3 of the contact (the gap at distance x is about x²/(2r)): on
the lit side, those origins started inside the ball and came out shadowed, and under a light
13° above the horizon the whole shadow's edge moved by 0.095 / tan 13° = 0.4. The tracer now
traces the scene less a per-scene shift (``raylab.trace.rebase``), with the bound measured there.

The scene: a ball of radius 0.5 resting on a 6 x 6 floor (both moved by ``(o, o, o)``), the
camera low on the lit side looking at the contact, a directional light 13.5° above the horizon
or a point light 12° above it, 160 x 120 pixels.
"""

import numpy as np
import pytest

from raylab.config import scene_from_dict
from raylab.scene.camera import camera_rays

R = 0.5
#: Directional (w = 0) and point (w = 1, relative to the contact) grazing lights.
LIGHTS = {"directional": (1.0, 0.25, -0.3, 0.0), "point": (4.0, 0.9, -1.2, 1.0)}
#: The ball: exact (traced in float64) or meshes (subdivisions); the floor is a flat mesh.
BALLS = {"exact": ("exact", 3), "phong": ("phong", 3), "flat": ("flat", 5)}


def _doc(hc, offset, ball="exact", light="directional", shadows=True, precision="float64"):
    """The scene moved by ``(offset,) * 3``; ``precision`` None: the default (float32)."""

    def move(p):
        return [float(x) + offset for x in p]

    shading, subdivisions = BALLS[ball]
    ball_obj = hc.ball(shading, radius=R, subdivisions=subdivisions, translate=move([0.0, R, 0.0]))
    ball_obj["material"]["specular"] = [0.0, 0.0, 0.0]
    floor = hc.floor("flat", size=6.0, segments=2, translate=move([0.0, 0.0, 0.0]))
    position = LIGHTS[light]
    lights = [{"position": list(position) if position[3] == 0.0 else move(position[:3]) + [1.0]}]
    cam = hc.camera(position=move([2.2, 0.35, 1.2]), look_at=move([0.0, 0.05, 0.0]), fov=30.0)
    cam["width"], cam["height"] = 160, 120
    options = {"shadows": shadows} | ({} if precision is None else {"precision": precision})
    return hc.scene([ball_obj, floor], lights, cam=cam, **options)


@pytest.mark.parametrize("light", sorted(LIGHTS))
@pytest.mark.parametrize("ball", sorted(BALLS))
def test_the_contact_shadow_is_the_image_at_the_origin(hc, ball, light):
    """At offsets 1e3, 1e5 and 1e6 the image is the origin's (float64 shading).

    Why it may differ at all: 1e3, 1e5 and 1e6 are multiples of 8, the grid of the shift of this
    scene (6 wide: the power of two 8 >= 6), so the traced float32 vertices and ray origins are
    the origin's up to the float64 rounding of ``x + o`` (|o| · 2⁻⁵³ <= 1.1e-10), which flips a
    float32 rounding only where a coordinate lies within 1e-10 of a float32 rounding boundary;
    the world-space shading then differs by ~1e-10 relative. So a pixel may differ by more than
    1e-5 (float32 image rounding is 6e-8) only where a ray passes within ~1e-7 (one flipped
    float32 ulp) of a silhouette or a shadow edge: of the ~300 edge pixels here, a fraction 1e-5
    of a pixel's width each, so a count of 3 is generous. Measured: at most 1 pixel differs by
    more than 1e-6 (1.6e-6, at 1e6). Before the shift: 179-356 pixels by more than 0.1 at 1e5."""
    ref = hc.run(_doc(hc, 0.0, ball, light))
    a = hc.check(ref)
    for offset in (1e3, 1e5, 1e6):
        moved = hc.run(_doc(hc, offset, ball, light))
        b = hc.check(moved)
        diff = np.abs(a - b).max(axis=-1)
        assert np.count_nonzero(diff > 1e-5) <= 3, (offset, np.count_nonzero(diff > 1e-5), diff.max())
        assert np.count_nonzero(moved.object_id != ref.object_id) <= 3, offset


def _analytic_shadow(scene, offset, light):
    """Per pixel, where the camera ray meets the floor plane y = offset (closed form): whether the
    true ball (centre (o, o + r, o), radius r) lies between that point and the light (the shadow
    ray's line passes within r of the centre, ahead of the point and before the light), the
    margin (how far a move of the point or of the ball could go before the answer flips: the
    line's |distance from the centre − r| where the centre is ahead, and the point's distance
    from the ball), and whether the point is within 0.3 of the contact."""
    eye, directions = camera_rays(scene.camera)
    d = directions[0].reshape(-1, 3)
    t = (offset - eye[1]) / d[:, 1]
    p = eye + t[:, None] * d
    centre = np.array([offset, offset + R, offset])
    position = np.array(LIGHTS[light][:3])
    if LIGHTS[light][3] == 0.0:
        towards = np.broadcast_to(position / np.linalg.norm(position), p.shape)
        reach = np.full(p.shape[0], np.inf)
    else:
        segment = position + offset - p
        reach = np.linalg.norm(segment, axis=1)
        towards = segment / reach[:, None]
    f = centre - p
    b = np.einsum("ij,ij->i", f, towards)  # along the ray to the centre's foot
    chord = np.sqrt(np.maximum(np.einsum("ij,ij->i", f, f) - b * b, 0.0))  # line's distance from the centre
    ahead = (b > 0) & (b < reach)
    shadowed = ahead & (chord < R)
    # (a ray that moves away from the centre flips only if its point is within that much of the ball)
    margin = np.minimum(np.where(ahead, np.abs(chord - R), np.inf), np.linalg.norm(f, axis=1) - R)
    near_contact = np.hypot(p[:, 0] - offset, p[:, 2] - offset) < 0.3
    return tuple(a.reshape(scene.camera.height, scene.camera.width) for a in (shadowed, margin, near_contact))


@pytest.mark.parametrize("offset", [0.0, 1e5, 1e6])
@pytest.mark.parametrize("ball, light", [("exact", "directional"), ("flat", "point")])
def test_the_contact_shadow_is_its_closed_form(hc, ball, light, offset):
    """Every floor pixel is in shadow exactly where the true ball lies between its point and the
    light (the closed form above), except within ``TOL`` of the shadow's edge in the margin.

    TOL = 1e-3 covers: the mesh ball (subdivision 5) lies inside the true sphere by at most
    r (1 − cos ψ) with ψ ~ 1.4° its faces' angular circumradius, 1.5e-4; the hit point's
    float32 error and the shadow-ray origin's push (γ (‖p − shift‖∞ + extent) ~ 6e-6 here). Before
    the shift the push at 1e5 was 0.095: floor points within 0.3 of the contact on the lit side
    were shadowed with margins up to ~0.1, and the whole edge moved. Shadowed in the render: a
    floor pixel darker than with shadows off by more than 0.01 (a lit floor pixel's direct term
    is 0.6 · sin 12° > 0.1; float32 shading, the default, as in the report)."""
    tol = 1e-3
    doc = _doc(hc, offset, ball, light, precision=None)
    result = hc.run(doc)
    unshadowed = hc.run(_doc(hc, offset, ball, light, shadows=False, precision=None))
    floor = (result.object_id == 1) & (unshadowed.object_id == 1)
    shadowed = (hc.check(unshadowed) - hc.check(result)).max(axis=-1) > 0.01
    expected, margin, near_contact = _analytic_shadow(scene_from_dict(doc, source="t"), offset, light)
    wrong = floor & (shadowed != expected)
    assert np.all(margin[wrong] < tol), (np.count_nonzero(wrong & (margin >= tol)), margin[wrong].max())
    # the test sees what it is about: both sides of the edge, and lit floor next to the contact
    assert np.count_nonzero(floor & expected & (margin >= tol)) > 300
    assert np.count_nonzero(floor & ~expected & (margin >= tol)) > 3000
    assert np.count_nonzero(floor & ~expected & near_contact & (margin >= tol)) > 40
