"""The traced frame (raylab.trace.rebase): Embree's float32 coordinates centred on the scene.

Expectations are derived from float arithmetic, not from the code: a scene moved by a whole
multiple of the shift's grid is traced with the float32 numbers of the unmoved scene, so its hits,
error bounds and recorded rays are the unmoved scene's (moved back), where without the shift
float32's spacing at the offset (2⁻⁷ at 1e5) would show.
"""

import numpy as np
import pytest

from raylab.scene.icosphere import icosphere
from raylab.trace import Tracer
from raylab.trace.rebase import WORLD_GAMMA, traced_shift
from raylab.trace.tracer import BACKENDS, RayLog

BACKENDS = [b for b in BACKENDS if b != "auto"]


def _ball():
    """A unit icosphere (subdivision 3), float64 vertices."""
    vertices, faces = icosphere(3)
    return np.asarray(vertices, dtype=np.float64), np.asarray(faces, dtype=np.int64)


def test_scenes_around_the_origin_are_not_shifted():
    """Centre within the width of the origin: no shift (their bits are the reference renders')."""
    assert np.array_equal(traced_shift([-3.0, -1.0, -3.0], [3.0, 1.0, 3.0]), np.zeros(3))
    assert np.array_equal(traced_shift([1.0, 0.0, 0.0], [3.0, 1.0, 1.0]), np.zeros(3))  # |c| = w = 2
    # |c| 3 > w 2: q = 2, the centre (3, 0.5, 0.5) rounded to multiples of 2 (3 / 2 = 1.5 rounds to even)
    assert np.array_equal(traced_shift([2.0, 0.0, 0.0], [4.0, 1.0, 1.0]), [4.0, 0.0, 0.0])
    assert np.array_equal(traced_shift([0.0, 0.0, 0.0], [0.0, 0.0, 0.0]), np.zeros(3))  # no width


@pytest.mark.parametrize("offset", [1e2, 1e3, 1e5, 1e6, -3.7e7, 1e9])
@pytest.mark.parametrize("width", [1e-3, 1.0, 6.0, 300.0])
def test_the_shift_is_a_coarse_point_near_the_centre(offset, width):
    """q = 2^⌈log₂ w⌉ >= w; the shift is a multiple of q within q/2 of the centre, so every traced
    coordinate is within w/2 + q/2 < 1.5 w of 0; and x − shift is exact (x − shift + shift == x)
    for every coordinate at least 2q from 0."""
    rng = np.random.default_rng(3)
    low = np.array([offset, -offset / 3, 0.25 * offset]) - width / 2
    high = low + width * np.array([1.0, 0.5, 0.25])
    shift = traced_shift(low, high)
    q = 2.0 ** np.ceil(np.log2(width))
    if np.max(np.abs((low + high) / 2)) <= width:
        assert np.array_equal(shift, np.zeros(3))
        return
    assert q >= width and np.array_equal(np.round(shift / q) * q, shift)
    x = rng.uniform(low, high, size=(1000, 3))
    traced = x - shift
    assert np.abs(traced).max() <= 1.5 * width
    far = np.abs(x) >= 2 * q
    assert far.any()
    assert np.array_equal((traced + shift)[far], x[far])


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("offset", [1e3, 1e5, 1e6])
def test_a_moved_scene_is_traced_as_it_was_at_the_origin(backend, offset):
    """A unit ball moved by (o, o, o) (o a multiple of the grid: 1e3, 1e5, 1e6 are multiples of
    8 >= its width 2): its float32 vertices and ray origins in the traced frame are the unmoved
    ones up to the float64 rounding of x + o (|o|·2⁻⁵³, 1e-10), so Embree gives the same
    triangles at t equal to float32 rounding (4 ulps of t ~ 3), and the error bounds are the
    unmoved scene's (a few 1e-6), not float32's spacing at o (16 · 2⁻²⁴ · o = 0.095 at 1e5)."""
    rng = np.random.default_rng(1)
    vertices, faces = _ball()
    move = np.full(3, offset)
    at_origin = Tracer([(vertices, faces)], threads=1, backend=backend)
    moved = Tracer([(vertices + move, faces)], threads=1, backend=backend)
    assert np.array_equal(at_origin.shift, np.zeros(3)) and np.array_equal(moved.shift, move)
    n = 4000
    origins = rng.uniform(-3.0, 3.0, (n, 3))
    directions = rng.uniform(-1.0, 1.0, (n, 3)) - origins  # toward points of the ball's bounds: most hit
    a = at_origin.intersect(origins, directions, kind="reflection")
    b = moved.intersect(origins + move, directions, kind="reflection")
    assert a.hit.sum() > n // 2
    same = a.prim == b.prim
    assert np.mean(same) > 0.999  # a 1e-10 move can flip only rays through an edge
    np.testing.assert_allclose(b.t[same & a.hit], a.t[same & a.hit], rtol=4 * 2.0**-24)
    np.testing.assert_allclose(b.position[same & a.hit] - move, a.position[same & a.hit], atol=1e-6)
    # the bound's float32 term is the unmoved one; its float64 world term is 2⁻⁴⁶ · offset
    np.testing.assert_allclose(b.error[same & a.hit], a.error[same & a.hit] + WORLD_GAMMA * offset, rtol=1e-6)
    assert b.error[b.hit].max() < 16 * 2.0**-24 * 4  # traced magnitude <= 1 + extent, not the offset


@pytest.mark.parametrize("backend", BACKENDS)
def test_recorded_rays_are_the_traced_frames_and_recast_as_cast(backend):
    """A moved scene's recorded batches hold traced-frame float32 rays (origins near 0, not near
    the offset) and re-cast by the backend alone (``recorded=True``) they give the frame's own
    answers: were they shifted twice, every ray would miss the ball."""
    rng = np.random.default_rng(2)
    vertices, faces = _ball()
    move = np.array([1e5, -1e5, 1e5])
    tracer = Tracer([(vertices + move, faces)], threads=1, backend=backend)
    log = RayLog(recording=[])
    n = 512
    origins = np.array([0.0, 0.0, 4.0]) + move
    directions = np.column_stack([rng.uniform(-0.3, 0.3, n), rng.uniform(-0.3, 0.3, n), -np.ones(n)])
    hits = tracer.intersect(origins, directions, tile_width=16, log=log)
    blocked = tracer.occluded(np.broadcast_to(origins, (n, 3)).copy(), directions, log=log)
    assert hits.hit.sum() > n // 2 and np.array_equal(blocked, hits.hit)
    (q1, o1, d1, t1, w1, _), (q2, o2, d2, t2, _, _) = log.recording
    assert q1 == "intersect" and q2 == "occluded"
    np.testing.assert_array_equal(o1[0], np.float32([0.0, 0.0, 4.0]))  # (1e5 + 0) − 1e5 exactly
    t, prim, _, _, _ = tracer.engine.intersect((o1, d1, t1), tile_width=w1, threads=1, coherent=True,
                                               recorded=True)
    np.testing.assert_array_equal(prim, hits.prim)
    np.testing.assert_array_equal(t[hits.hit], hits.t[hits.hit])
    np.testing.assert_array_equal(tracer.engine.occluded((o2, d2, t2), threads=1, coherent=True, recorded=True),
                                  blocked)
