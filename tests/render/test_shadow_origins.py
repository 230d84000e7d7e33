"""Where shadow rays start, in each execution of a frame: every origin is its hit pushed along
the geometric normal, toward the light, by the hit's error bound (``raylab.trace.hits``), no
less (a shorter push lets the ray re-hit its own surface: acne, contact shadows shifted) and not
much more (light leaking under contacts).

The expected push is written from the bound's statement, ``16 · 2⁻²⁴ · (‖p‖∞ + extent)``, with
the extent worked out by hand for the floor's triangles (right triangles of legs ``h``: the
largest coordinate distance of a corner from the centroid is ``2h/3``), and the hit recovered
from the ray itself (on the floor ``y = 0``, so the push is the origin's ``y``). The floor is
square in its cells and axis-aligned, so nothing of that is the code's arithmetic.

The unfused path's rays are its recording (``render(record_rays=...)``); the fused pipeline
records none, so its origins are read from the packet it packs (a 4x4 frame of one band, one
light: its 16 shadow rays are one packet, left in the scratch the call was given).
"""

import numpy as np
import pytest
from scene_builders import camera, plane, scene, scene_doc

from raylab.render import fused, render
from raylab.trace import packets, packets_available

pytestmark = pytest.mark.skipif(not packets_available(), reason="Embree 4 packet library not found")

SEGMENTS = 4
WIDTH = 8.0
GAMMA = 16.0 * 2.0**-24  # the bound's stated factor, written out (not read from the module)


def _floor_doc(size, shading, below):
    """A square floor ``size`` wide (``SEGMENTS`` cells a side) at y = 0, a point light above it
    (or below it, seen from below with two-sided lighting), a 4x4 view of the floor only."""
    side = -1.0 if below else 1.0
    floor = {"name": "floor", "shape": plane([WIDTH * size, WIDTH * size], SEGMENTS), "shading": shading,
             "material": {"diffuse": [0.7, 0.7, 0.7]}}
    light = {"position": [0.5 * size, side * 2.0 * size, 0.3 * size, 1.0]}
    view = camera((0.3 * size, side * 1.5 * size, 0.9 * size), (-0.2 * size, 0.0, -0.4 * size),
                  width=4, height=4, fov_deg=60.0)
    return scene_doc([floor], [light], camera=view, render={"backend": "packets", "threads": 1},
                     two_side=bool(below))


def _expected_push(origins, size):
    """The bound of each origin's hit: its x and z are the hit's (the push is along y)."""
    extent = 2.0 / 3.0 * (WIDTH * size / SEGMENTS)
    reach = np.maximum(np.abs(origins[:, 0].astype(np.float64)), np.abs(origins[:, 2].astype(np.float64)))
    return GAMMA * (reach + extent)


def _unfused_rays(doc):
    batches = []
    result = render(scene(doc), record_rays=batches)  # recording: the unfused, compiled execution
    shadow = [b for b in batches if b[-1] == "shadow"]
    return result, np.concatenate([b[1] for b in shadow]), np.concatenate([b[2] for b in shadow])


def _fused_rays(doc, monkeypatch):
    """A fused frame's shadow rays: the one packet left in the scratch its fused call was given
    (origins, directions), and the frame."""
    given = []
    real = packets.packet_scratch

    def scratch():
        given.append(real())
        return given[-1]

    monkeypatch.setattr(packets, "packet_scratch", scratch)
    result = render(scene(doc))
    assert len(given) == 1, "one fused call"
    fw = given[0].view(np.float32)  # RTCRay16 in words 16 on: org_x, org_y, org_z, tnear, dir_x ...
    origins = np.stack([fw[16:32], fw[32:48], fw[48:64]], axis=1).copy()
    directions = np.stack([fw[80:96], fw[96:112], fw[112:128]], axis=1).copy()
    return result, origins, directions


def _sorted(origins, directions):
    order = np.lexsort((origins[:, 2], origins[:, 0]))
    return origins[order], directions[order]


@pytest.mark.parametrize("below", [False, True], ids=["lit-above", "lit-below-two-sided"])
@pytest.mark.parametrize("size", [1.0, 1e4, 1e-3])
@pytest.mark.parametrize("shading", ["phong", "flat"])
def test_shadow_origins_are_pushed_by_the_hit_error_bound(shading, size, below, monkeypatch):
    """Every shadow ray of the floor, unfused and fused (Phong: the shading kernel, refining
    Embree's answers itself; flat: the shadowed sum's kernel), starts on the light's side at
    the hit's bound from the floor (to float32 rounding of the origin: 1e-6 relative), never
    nearer and not twice as far, aims at the light, and the two paths' rays are the same bits."""
    doc = _floor_doc(size, shading, below)
    a, unfused_o, unfused_d = _unfused_rays(doc)
    b, fused_o, fused_d = _fused_rays(doc, monkeypatch)
    assert np.all(a.object_id == 0) and unfused_o.shape == (16, 3)
    assert b.stats["rays"]["shadow"] == 16 and b.stats["rays"] == a.stats["rays"]
    light = np.asarray(doc["lights"][0]["position"][:3])
    for origins, directions in ((unfused_o, unfused_d), (fused_o, fused_d)):
        push = origins[:, 1].astype(np.float64) * (-1.0 if below else 1.0)  # toward the light
        expected = _expected_push(origins, size)
        assert np.all(push >= expected * (1 - 1e-6)), (push / expected).min()
        assert np.all(push <= 2.0 * expected), (push / expected).max()
        np.testing.assert_allclose(origins.astype(np.float64) + directions, np.broadcast_to(light, (16, 3)),
                                   rtol=1e-6, atol=1e-6 * size)
    np.testing.assert_array_equal(_sorted(fused_o, fused_d)[0], _sorted(unfused_o, unfused_d)[0])
    np.testing.assert_array_equal(_sorted(fused_o, fused_d)[1], _sorted(unfused_o, unfused_d)[1])
    # nothing stands between the floor and the light: every shadow ray reaches it, both ways
    for result in (a, b):
        (stats,) = result.stats["lights"]
        assert stats["shadow_rays_needed"] == 16 and stats["lit_hits"] == 16


def test_the_fused_frame_is_the_one_the_rays_were_read_from(monkeypatch):
    """The packet read back is the frame's: moving the light moves every direction read."""
    doc = _floor_doc(1.0, "phong", False)
    _, _, before = _fused_rays(doc, monkeypatch)
    doc["lights"][0]["position"][0] += 0.25
    _, _, after = _fused_rays(doc, monkeypatch)
    np.testing.assert_allclose(after[:, 0] - before[:, 0], 0.25, atol=1e-6)


@pytest.mark.parametrize("below", [False, True], ids=["lit-above", "lit-below-two-sided"])
@pytest.mark.parametrize("size", [1.0, 1e4])
def test_directional_shadow_origins_are_pushed_by_the_hit_error_bound(size, below):
    """A directional light's shadow rays (``offset_origins``, unfused: the fused pipeline takes
    positional lights only) start at the same push, toward the light's side."""
    doc = _floor_doc(size, "phong", below)
    doc["lights"][0]["position"] = [0.5, -2.0 if below else 2.0, 0.3, 0.0]
    _, origins, directions = _unfused_rays(doc)
    assert origins.shape == (16, 3)
    push = origins[:, 1].astype(np.float64) * (-1.0 if below else 1.0)
    expected = _expected_push(origins, size)
    assert np.all(push >= expected * (1 - 1e-6)) and np.all(push <= 2.0 * expected), (push / expected)
    aim = np.array([0.5, -2.0 if below else 2.0, 0.3]) / np.linalg.norm([0.5, 2.0, 0.3])
    np.testing.assert_allclose(directions / np.linalg.norm(directions, axis=1, keepdims=True),
                               np.broadcast_to(aim, (16, 3)), atol=1e-6)


@pytest.mark.parametrize("path", ["fused", "unfused"])
@pytest.mark.parametrize("shading", ["phong", "flat"])
def test_no_acne_under_a_grazing_light_at_a_large_scale(shading, path, monkeypatch):
    """A floor 8e4 wide, 20 cells a side, under a point light at most 2 degrees above it: nothing
    occludes it, so every lit hit's shadow ray reaches the light (the closed form: 0 acne pixels),
    and the image is the unshadowed one. (This holds the push's presence, not its size: the bound
    carries a 16x margin, so a push of 1/16 of it still passes here and a push of 0 fails all
    1578 rays; the tests above hold the size.)"""
    if path == "unfused":
        monkeypatch.setattr(fused, "covers", lambda frame: False)
    size = 1e4
    floor = {"name": "floor", "shape": plane([8 * size, 8 * size], 20), "shading": shading}
    # past the floor's edge, 2 degrees above it seen from 0.5 size away (0.12 degrees from the far edge)
    light = {"position": [-4.5 * size, 0.5 * size * np.tan(np.radians(2.0)), 0.0, 1.0]}
    doc = scene_doc([floor], [light], camera=camera((2 * size, 1.5 * size, 2 * size), (-size, 0.0, -size),
                                                     width=48, height=48),
                    render={"backend": "packets", "threads": 1})
    lit = render(scene(doc))
    doc["render"]["shadows"] = False
    unshadowed = render(scene(doc))
    (stats,) = lit.stats["lights"]
    assert stats["shadow_rays_needed"] > 1500
    assert stats["lit_hits"] == stats["shadow_rays_needed"]
    np.testing.assert_array_equal(lit.image, unshadowed.image)
