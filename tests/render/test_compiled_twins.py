"""The compiled geometry kernels agree with the numpy statements they twin."""

import numpy as np
import pytest

from raylab.render import frame, shadows, surfaces, transmission
from raylab.scene import camera_directions
from raylab.trace import hits, rays
from raylab.shading.interpolation import phong_normals
from raylab.trace import OFFSET_GAMMA, error_bound, offset_origins
from scene_builders import camera, scene_doc, sphere


def test_phong_normals_kernel_matches_numpy():
    rng = np.random.default_rng(0)
    vn = rng.normal(size=(50, 3))
    vn /= np.linalg.norm(vn, axis=1, keepdims=True)
    vn[7] = -vn[3]  # a pair that cancels at the midpoint of an edge
    faces = rng.integers(0, 50, size=(40, 3))
    faces[0] = [3, 7, 7]
    fn = rng.normal(size=(40, 3))
    local = rng.integers(0, 40, size=2000)
    local[:5] = 0
    u, v = rng.random(2000), rng.random(2000)
    swap = u + v > 1
    u[swap], v[swap] = 1 - u[swap], 1 - v[swap]
    u[:5], v[:5] = 0.0, 0.5  # exactly cancelling: (1-u-v) n3 + (u+v) n7 = 0.5 n3 - 0.5 n3
    want = phong_normals(vn, faces[local], u, v, fn[local])
    got = np.empty((2000, 3))
    hits.phong_normals(vn, faces, local, u, v, np.arange(2000), fn, got)
    np.testing.assert_allclose(got, want, rtol=1e-14, atol=1e-15)
    np.testing.assert_array_equal(got[:5], fn[local[:5]])  # the fallback
    # rows of the hit arrays, in any order, repeated; a miss (face -1) gives zero
    rows = rng.permutation(2000)[:700]
    rows[:3] = rows[3]
    face = local.copy()
    face[rows[10]] = -1
    some = np.empty((700, 3))
    hits.phong_normals(vn, faces, face, u, v, rows, fn, some)
    np.testing.assert_array_equal(some[10], [0.0, 0.0, 0.0])
    keep = np.arange(700) != 10
    np.testing.assert_array_equal(some[keep], got[rows[keep]])


def test_shadow_ray_kernel_matches_offset_origins():
    rng = np.random.default_rng(1)
    p = rng.normal(size=(1000, 3)) * 10 ** rng.uniform(-3, 4, size=(1000, 1))
    ng = rng.normal(size=(1000, 3))
    ng /= np.linalg.norm(ng, axis=1, keepdims=True)
    err = error_bound(p, 0.1, np.zeros(3))
    light = np.array([3.0, 40.0, -7.0])
    p[0] = light  # a point exactly at the light: tfar 0, no occlusion possible
    want_o = offset_origins(p, ng, light - p, err)
    want_d = light - want_o
    dist = np.linalg.norm(want_d, axis=1)
    short = OFFSET_GAMMA * (np.abs(light).max() + np.abs(want_o).max(axis=1))
    want_t = np.where(dist > short, 1 - short / np.where(dist > 0, dist, 1), 0.0)
    o, d, t = np.empty((1000, 3)), np.empty((1000, 3), np.float32), np.empty(1000, np.float32)
    shadows.shadow_rays(p, ng, err, np.arange(1000), light, float(np.abs(light).max()), OFFSET_GAMMA, np.zeros(3),
                        o, d, t)
    np.testing.assert_allclose(o, want_o, rtol=1e-15)
    np.testing.assert_allclose(d, want_d.astype(np.float32), rtol=1e-6)
    np.testing.assert_allclose(t, want_t.astype(np.float32), rtol=1e-7)
    assert t[0] == 0.0
    # a subset by index gives the same rows
    sub = np.array([5, 900, 17])
    o2, d2, t2 = np.empty((3, 3)), np.empty((3, 3), np.float32), np.empty(3, np.float32)
    shadows.shadow_rays(p, ng, err, sub, light, float(np.abs(light).max()), OFFSET_GAMMA, np.zeros(3), o2, d2, t2)
    np.testing.assert_array_equal(o2, o[sub])
    np.testing.assert_array_equal(t2, t[sub])
    # float32 origins (what Embree casts in opaque scenes) are the float64 ones rounded, the rest unchanged
    o3, d3, t3 = np.empty((1000, 3), np.float32), np.empty((1000, 3), np.float32), np.empty(1000, np.float32)
    shadows.shadow_rays(p, ng, err, np.arange(1000), light, float(np.abs(light).max()), OFFSET_GAMMA, np.zeros(3),
                        o3, d3, t3)
    np.testing.assert_array_equal(o3, o.astype(np.float32))
    np.testing.assert_array_equal(d3, d)
    np.testing.assert_array_equal(t3, t)


def _same(a, b):
    """Equal values, NaN where NaN (any payload), and the same sign on zeros."""
    a, b = np.asarray(a), np.asarray(b)
    nan = np.isnan(a)
    return a.dtype == b.dtype and np.array_equal(a, b, equal_nan=True) and np.array_equal(
        np.signbit(a[~nan]), np.signbit(b[~nan]))


def test_pack_rays_edge_cases_match_a_per_ray_rule():
    # expected rows from the documented rule, ray by ray: round to float32, then null the ray when
    # an origin or direction component is non-finite, the direction is zero, or tfar is not > 0
    rng = np.random.default_rng(2)
    n = 64
    d = rng.normal(size=(n, 3))
    d[0] = 0.0
    d[1, 0] = np.nan
    d[2, 1] = np.inf
    d[3] = [-0.0, 0.0, -0.0]
    d[4] = [1e-320, 0.0, 0.0]  # rounds to a zero float32 direction
    d[5] = [1e300, 0.0, 0.0]  # rounds to an infinite one
    o = rng.normal(size=(n, 3))
    o[7, 2] = np.nan
    o[8, 0] = -np.inf
    o[9] = [1e300, 0.0, 0.0]
    o[10] = -0.0
    tf = rng.uniform(-1, 10, n)
    tf[11:16] = [np.nan, 0.0, -0.0, np.inf, 1e-50]  # 1e-50 rounds to 0 in float32
    null = np.array([5.0, 6.0, 7.0], np.float32)
    from raylab.trace.rays import pack_rays

    for shared in (True, False):
        for given in (True, False):
            origins = o[:1] if shared else o
            o32, d32, t32 = np.empty((n, 3), np.float32), np.empty((n, 3), np.float32), np.empty(n, np.float32)
            pack_rays(origins, 0 if shared else 1, d, tf if given else np.zeros(1), given, null, np.zeros(3), o32, d32,
                      t32)
            for i in range(n):
                with np.errstate(over="ignore"):
                    oi, di = origins[0 if shared else i].astype(np.float32), d[i].astype(np.float32)
                ti = np.float32(tf[i]) if given else np.float32(np.inf)
                ok = np.isfinite(oi).all() and np.isfinite(di).all() and (di != 0).any() and ti > 0
                want = (oi, di, ti) if ok else (null, np.float32([0, 0, 1]), np.float32(0))
                assert _same(o32[i], want[0]), (shared, given, i)
                assert _same(d32[i], want[1]), (shared, given, i)
                assert _same(t32[i : i + 1], np.float32([want[2]])), (shared, given, i)


def test_shadow_rays_non_finite_inputs_follow_the_plain_loop():
    # the vectorised kernel against the statement written as a plain per-point loop (float64,
    # same operation order), bit for bit, on NaN / inf / zero normals and signed zeros
    rng = np.random.default_rng(3)
    n = 40
    p = rng.normal(size=(n, 3)) * 10
    ng = rng.normal(size=(n, 3))
    err = rng.uniform(0, 1e-6, n)
    light = np.array([3.0, 40.0, -7.0])
    p[1] = np.nan
    p[2, 0] = np.inf
    ng[3] = 0.0
    ng[4] = np.nan
    err[5] = np.inf
    err[6] = np.nan
    p[7] = light
    ng[7] = 0.0
    p[9] = -0.0
    ng[9] = [-0.0, 0.0, -0.0]
    p[11, 1] = -np.inf
    short0 = float(np.abs(light).max())
    index = np.arange(n)[::-1].copy()
    o, d, t = np.empty((n, 3)), np.empty((n, 3), np.float32), np.empty(n, np.float32)
    shadows.shadow_rays(p, ng, err, index, light, short0, OFFSET_GAMMA, np.zeros(3), o, d, t)
    with np.errstate(all="ignore"):
        for i, j in enumerate(index):
            s = (light[0] - p[j, 0]) * ng[j, 0] + (light[1] - p[j, 1]) * ng[j, 1] + (light[2] - p[j, 2]) * ng[j, 2]
            push = (1.0 if s >= 0.0 else -1.0) * err[j]
            oj = p[j] + push * ng[j]
            dj = light - oj
            mag = 0.0
            for x in np.abs(oj):
                if x > mag:
                    mag = x
            dist = np.sqrt(dj[0] * dj[0] + dj[1] * dj[1] + dj[2] * dj[2])
            short = OFFSET_GAMMA * (short0 + mag)
            tj = 1.0 - short / dist if dist > short else 0.0
            assert _same(o[i], oj), j
            assert _same(d[i], dj.astype(np.float32)), j
            assert _same(t[i : i + 1], np.float32([tj])), j



def test_media_after_interface_matches_the_numpy_stacks():
    """The compiled medium-stack update against transmission's numpy statement
    (media_after_interface_numpy), on random stacks with holes, repeats, full stacks and empty ones."""

    rng = np.random.default_rng(5)
    m, depth = 3000, 5
    stacks = rng.integers(-1, 4, size=(m, depth))
    stacks[:200] = -1  # outside everything
    stacks[200:400] = rng.integers(0, 4, size=(200, depth))  # full stacks
    geom = rng.integers(0, 4, size=m)
    leaving = rng.random(m) < 0.5
    want_enclosing, want_crossed = transmission.media_after_interface_numpy(stacks, geom, leaving)
    enclosing, crossed = np.empty(m, np.int64), np.empty_like(stacks)
    transmission.media_after_interface(stacks, geom, leaving, enclosing, crossed)
    np.testing.assert_array_equal(enclosing, want_enclosing)
    np.testing.assert_array_equal(crossed, want_crossed)
    # by hand: entering object 2 from inside 0 pushes it; leaving 0 from inside [0, 2] pops 0
    one = np.array([[0, -1, -1], [0, 2, -1]])
    e, c = np.empty(2, np.int64), np.empty_like(one)
    transmission.media_after_interface(one, np.array([2, 0]), np.array([False, True]), e, c)
    np.testing.assert_array_equal(e, [0, 2])
    np.testing.assert_array_equal(c, [[0, 2, -1], [-1, 2, -1]])


def test_barycentric_rows_is_the_numpy_sum():
    rng = np.random.default_rng(9)
    values = rng.normal(size=(60, 3))
    faces = rng.integers(0, 60, size=(40, 3))
    prim = rng.integers(0, 40, size=500).astype(np.int32)
    u, v = rng.random(500), rng.random(500)
    swap = u + v > 1
    u[swap], v[swap] = 1 - u[swap], 1 - v[swap]
    rows = rng.permutation(500)[:321]
    w = np.stack([1 - u[rows] - v[rows], u[rows], v[rows]], axis=1)[:, :, None]
    want = np.sum(values[faces[prim[rows]]] * w, axis=1)
    got = np.empty((321, 3))
    surfaces.barycentric_rows(values, faces, prim, u, v, rows, got)
    np.testing.assert_array_equal(got, want)  # the same products, summed in the same order
    # at a vertex (u = v = 0) the value is that vertex's, exactly
    u[rows[0]] = v[rows[0]] = 0.0
    surfaces.barycentric_rows(values, faces, prim, u, v, rows[:1], got[:1])
    np.testing.assert_array_equal(got[0], values[faces[prim[rows[0]], 0]])


def test_face_centroids_are_the_numpy_mean():
    rng = np.random.default_rng(10)
    vertices = rng.normal(size=(50, 3)) * 10.0 ** rng.integers(-3, 4, size=(50, 1))
    faces = rng.integers(0, 50, size=(70, 3))
    index = rng.permutation(70)[:40]
    got = np.empty((40, 3))
    surfaces.face_centroids(vertices, faces, index, got)
    np.testing.assert_array_equal(got, vertices[faces[index]].mean(axis=1))
    one = np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 0.0], [0.0, 6.0, 0.0]])
    surfaces.face_centroids(one, np.array([[0, 1, 2]]), np.array([0]), got[:1])
    np.testing.assert_array_equal(got[0], [1.0, 2.0, 0.0])  # by hand


def test_group_hits_splits_as_the_numpy_masks_do():
    """``group_hits`` against ``_shade``'s numpy statement: per object (bincount order), per side
    (``dot(d, ng) > 0`` is the back; exactly 0 is the front), each group in the rows' order."""
    from raylab import numerics

    rng = np.random.default_rng(6)
    n, n_objects = 5000, 4
    geom = rng.integers(0, n_objects, n).astype(np.int32)
    geom[rng.random(n) < 0.2] = -1  # misses are not in idx
    idx = np.flatnonzero(geom >= 0)
    d = rng.normal(size=(n, 3))
    ng = rng.normal(size=(n, 3))
    ng[:50] = [0.0, 0.0, 1.0]
    d[:50] = [1.0, 0.0, 0.0]  # grazing: the dot is exactly 0, the front side
    for two_side in (False, True):
        order = np.empty(idx.size, np.int64)
        starts = np.empty(2 * n_objects + 1, np.int64)
        surfaces.group_hits(idx, geom, n_objects, two_side, d, ng, order, starts)
        back = numerics.dot(d[idx], ng[idx]) > 0 if two_side else np.zeros(idx.size, bool)
        for oi in range(n_objects):
            for side in (0, 1):
                want = idx[(geom[idx] == oi) & (back == bool(side))]
                group = 2 * oi + side
                np.testing.assert_array_equal(order[starts[group]:starts[group + 1]], want)
        assert starts[-1] == idx.size
        if two_side:
            assert 0 < np.count_nonzero(back) < idx.size


def test_put_rows_is_fancy_assignment():
    rng = np.random.default_rng(7)
    out = np.ones(100, np.float32)
    rows = rng.permutation(100)[:40]
    values = rng.random(40) < 0.5
    want = out.copy()
    want[rows] = values
    shadows.put_rows(values, rows, out)
    np.testing.assert_array_equal(out, want)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_fill_misses_writes_only_the_missed_rows(dtype):
    """``out[~hit] = background`` as numpy assigns it (rounded to float32 rows), hit rows untouched."""
    rng = np.random.default_rng(3)
    hit = rng.random(200) < 0.6
    background = np.array([0.1, 0.2, 0.3])
    out = np.full((200, 3), -7.0, dtype)
    want = out.copy()
    want[~hit] = background
    frame.fill_misses(hit, background, out)
    np.testing.assert_array_equal(out, want)
    assert np.all(out[hit] == -7.0) and 0 < hit.sum() < 200


def test_serial_camera_directions_equal_the_parallel_ones():
    """A band's camera rays (serial kernel) are the frame's (parallel kernel), bit for bit, with one
    offset per row and with jittered per-pixel offsets."""
    rng = np.random.default_rng(8)
    right, up, forward = np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.8, 0.6]), np.array([0.0, -0.6, 0.8])
    rows = np.arange(10, 42, dtype=np.float64)
    for offsets in (np.full((1, 1, 1, 2), 0.5), rng.random((4, 32, 50, 2))):
        samples = offsets.shape[0]
        a, b = np.empty((samples, 32, 50, 3)), np.empty((samples, 32, 50, 3))
        camera_directions.camera_directions(rows, offsets, 50.0, 64.0, 0.7, 0.5, right, up, forward, a)
        camera_directions.camera_directions_serial(rows, offsets, 50.0, 64.0, 0.7, 0.5, right, up, forward, b)
        np.testing.assert_array_equal(a, b)
        np.testing.assert_allclose(np.linalg.norm(b, axis=-1), 1.0, rtol=1e-15)


def test_sphere_surface_points_are_exact_surface_points_bit_for_bit():
    """The compiled Newton refinement onto a sphere against the numpy statement, on mesh-like hits,
    grazing rays (the slope test), the centre (the normal's fallback), far points (not converged:
    the mesh point is kept), NaN and zero directions."""
    from raylab.scene.geometry import Sphere
    from raylab.shading.interpolation import NEWTON_ITERATIONS, exact_surface_points

    rng = np.random.default_rng(9)
    n = 4000
    for radius in (1.0, 0.37, 250.0):
        u = rng.normal(size=(n, 3))
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        p = u * radius * rng.uniform(0.98, 1.0, size=(n, 1))  # inside by a chord error
        d = rng.normal(size=(n, 3))
        d[:100] = np.cross(u[:100], [0.0, 1.0, 0.0])  # tangent: |∇f·d| below 1e-3
        p[100] = 0.0  # the centre: Sphere.normal's fallback
        p[101] = u[101] * radius * 5.0  # far off: no convergence, the mesh point stays
        p[102, 0] = np.nan
        d[103] = 0.0
        with np.errstate(all="ignore"):
            want = exact_surface_points(Sphere(radius), p, d)
            got = np.empty_like(p)
            surfaces.sphere_surface_points(p, d, radius, NEWTON_ITERATIONS, got)
        np.testing.assert_array_equal(got, want)
        moved = np.flatnonzero(np.any(got != p, axis=1) & np.all(np.isfinite(p), axis=1))
        assert moved.size > n // 2  # the ordinary hits were refined onto the sphere
        np.testing.assert_allclose(np.linalg.norm(got[moved], axis=1), radius, rtol=1e-9)  # its criterion


def test_every_pass_has_its_numpy_statement_and_its_compiled_twin_beside_it():
    """A frame chooses its execution once (``render.kernels``): every pass exists in both forms,
    named ``<pass>_numpy`` and ``<pass>_compiled`` in the module that owns the pass."""
    import sys
    from dataclasses import fields

    from raylab.config import scene_from_dict
    from raylab.render.geometry import SceneGeometry

    passes = {f.name for f in fields(frame.Execution)} - {"name"}
    assert passes == set(frame.PASS_OWNERS)
    for name, execution in frame.EXECUTIONS.items():
        for p in passes:
            assert getattr(execution, p) is getattr(sys.modules[frame.PASS_OWNERS[p]], f"{p}_{name}")
    doc = scene_doc([{"name": "ball", "shape": sphere(subdivisions=1)}], camera=camera((0.0, 0.0, 3.0), width=8, height=8))
    for kernels in ("numpy", "compiled"):
        scene = scene_from_dict({**doc, "render": {"kernels": kernels, "backend": "packets"}}, source="t")
        geometry = SceneGeometry(scene, threads=1)
        try:
            made = frame.Frame(scene, geometry)
            assert made.kernels is frame.EXECUTIONS[kernels]
            # an opaque scene on the packet backend: compiled frames take the fused band pipeline
            # (raylab.render.fused: the shading and the shadowed sum), the other passes the compiled ones
            want = frame.FUSED if kernels == "compiled" else frame.NUMPY
            assert made.execution is want
            assert [getattr(want, p) for p in passes - {"shadowed_colour", "shade"}] == \
                [getattr(made.kernels, p) for p in passes - {"shadowed_colour", "shade"}]
        finally:
            geometry.close()
