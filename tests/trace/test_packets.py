"""The Embree 4 packet backend against embreex's one-ray ``run`` on the same rays.

The reference is embreex ``EmbreeScene(robust=True)`` + ``TriangleMesh`` + ``run``: a
second, independent path (Cython, ``rtcIntersect1``) into the same library.  Distances
are compared bit for bit (tfar equal exactly, 0 ulp); primID/geomID exactly; u, v and Ng
within 1e-6 relative (they also come out equal today).  The hit points are also checked
against the barycentric point on the reported triangle, a formula independent of both.
"""

from __future__ import annotations

import pathlib

import numpy as np
import pytest
import trimesh

from raylab.trace import packets as ep

pytestmark = pytest.mark.skipif(not ep.available(), reason="Embree 4 packet backend unavailable")

DATA = pathlib.Path(__file__).resolve().parents[2] / "raylab" / "data"


def _mesh(m):
    return np.ascontiguousarray(m.vertices, dtype=np.float32), np.ascontiguousarray(m.faces, dtype=np.int32)


def _embreex_scene(meshes):
    from embreex import rtcore_scene as rtcs
    from embreex.mesh_construction import TriangleMesh

    scene = rtcs.EmbreeScene(robust=True)
    keep = [TriangleMesh(scene, v, f) for v, f in meshes]
    return scene, keep


def _reference_hits(meshes, o, d, tfar=None):
    scene, _keep = _embreex_scene(meshes)
    dists = None if tfar is None else tfar.copy()  # embreex overwrites dists in place
    r = scene.run(o, d, dists=dists, output=1)
    return r


def _camera_rays(width, height, eye, target, fov_deg=40.0):
    """Pinhole camera rays, row-major image (y down), unit directions, float32."""
    eye, target = np.asarray(eye, float), np.asarray(target, float)
    fwd = target - eye
    fwd /= np.linalg.norm(fwd)
    right = np.cross(fwd, [0.0, 1.0, 0.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    half = np.tan(np.radians(fov_deg) / 2)
    ys, xs = np.mgrid[0:height, 0:width]
    sx = ((xs + 0.5) / width * 2 - 1) * half * width / height
    sy = (1 - (ys + 0.5) / height * 2) * half
    d = fwd + sx[..., None] * right + sy[..., None] * up
    d /= np.linalg.norm(d, axis=-1, keepdims=True)
    o = np.broadcast_to(eye, d.shape)
    return (np.ascontiguousarray(o.reshape(-1, 3), dtype=np.float32),
            np.ascontiguousarray(d.reshape(-1, 3), dtype=np.float32))


def _assert_same_hits(ours, ref, meshes=None):
    """Same primID/geomID on every ray and bit-identical t on every hit.

    The one allowed difference is an exact tie between duplicate faces (the same three
    vertices, e.g. the bunny's 81 doubled, oppositely wound triangles): then the hit
    distance must still be bit-identical and the two faces must be duplicates of each
    other.  Pass ``meshes`` to allow it; the tie count is returned.
    """
    t, prim, geom, u, v, ng = ours
    np.testing.assert_array_equal(geom, ref["geomID"])
    hit = prim >= 0
    np.testing.assert_array_equal(hit, ref["primID"] >= 0)
    np.testing.assert_array_equal(t[hit], ref["tfar"][hit])  # bit-identical distances
    assert np.all(np.isinf(t[~hit])) and np.all(geom[~hit] == -1)
    tie = prim != ref["primID"]
    if tie.any():
        assert meshes is not None, f"{tie.sum()} rays hit another triangle than embreex"
        for i in np.flatnonzero(tie):
            faces = meshes[geom[i]][1]
            assert sorted(faces[prim[i]]) == sorted(faces[ref["primID"][i]]), "not a duplicate-face tie"
    same = hit & ~tie
    np.testing.assert_allclose(u[same], ref["u"][same], rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(v[same], ref["v"][same], rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(ng[same], ref["Ng"][same], rtol=1e-6, atol=1e-9)
    assert np.all(u[~hit] == 0) and np.all(v[~hit] == 0) and np.all(ng[~hit] == 0)
    return int(tie.sum())


def _assert_hits_on_triangles(meshes, o, d, ours):
    """o + t d equals the barycentric point (1-u-v) v0 + u v1 + v v2 of the reported face,
    and ng is parallel to (v1 - v0) x (v2 - v0)."""
    t, prim, geom, u, v, ng = ours
    hit = np.flatnonzero(prim >= 0)
    assert hit.size > 0
    p = o[hit].astype(np.float64) + t[hit, None].astype(np.float64) * d[hit]
    q = np.empty_like(p)
    n_ref = np.empty_like(p)
    for g, (verts, faces) in enumerate(meshes):
        sel = geom[hit] == g
        tri = verts.astype(np.float64)[faces[prim[hit][sel]]]
        uu, vv = u[hit][sel, None], v[hit][sel, None]
        q[sel] = (1 - uu - vv) * tri[:, 0] + uu * tri[:, 1] + vv * tri[:, 2]
        n_ref[sel] = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    scale = np.abs(p).max() + np.abs(o).max()
    np.testing.assert_allclose(p, q, atol=1e-5 * scale)
    cos = np.einsum("ij,ij->i", ng[hit], n_ref) / (
        np.linalg.norm(ng[hit], axis=1) * np.linalg.norm(n_ref, axis=1))
    np.testing.assert_allclose(np.abs(cos), 1.0, atol=1e-5)


@pytest.fixture(scope="module")
def sphere():
    return _mesh(trimesh.creation.icosphere(subdivisions=4))


@pytest.fixture(scope="module")
def bunny():
    return _mesh(trimesh.load(DATA / "stanford_bunny_res2.ply", process=False))


def test_library_found_and_version_4():
    path = ep.library_path()
    assert path is not None and path.is_file()
    assert path.name.startswith("libembree4")
    assert ep.available()
    assert 40000 <= ep._embree().version < 50000


@pytest.mark.parametrize("threads", [1, 2])
def test_primary_tiles_sphere_match_embreex(sphere, threads):
    # 66 x 50: neither side a multiple of 4, so edge tiles are partially active
    o, d = _camera_rays(66, 50, eye=(0.3, 0.2, 3.0), target=(0, 0, 0))
    meshes = [sphere]
    with ep.PacketScene(meshes) as scene:
        ours = scene.intersect(o, d, tile_width=66, threads=threads)
    ref = _reference_hits(meshes, o, d)
    _assert_same_hits(ours, ref)
    assert 0.2 < np.mean(ours[1] >= 0) < 0.9  # both hits and misses exercised
    _assert_hits_on_triangles(meshes, o, d, ours)


def test_primary_tiles_bunny_match_embreex(bunny):
    lo, hi = bunny[0].min(0), bunny[0].max(0)
    c = (lo + hi) / 2
    o, d = _camera_rays(128, 96, eye=c + np.array([0.05, 0.04, 0.35]), target=c, fov_deg=30)
    with ep.PacketScene([bunny]) as scene:
        ours = scene.intersect(o, d, tile_width=128, threads=2)
        scan = scene.intersect(o, d)  # same rays packed as 16 consecutive: same answer
    ref = _reference_hits([bunny], o, d)
    # Embree's coherent traversal may pick the other face of a doubled triangle (same t)
    assert _assert_same_hits(ours, ref, [bunny]) <= 3
    assert _assert_same_hits(scan, ref, [bunny]) <= 3
    _assert_hits_on_triangles([bunny], o, d, ours)


def test_random_incoherent_rays_match_embreex(bunny, sphere):
    rng = np.random.default_rng(7)
    n = 3000 + 7  # not a multiple of 16: the last packet is partially active
    c = bunny[0].mean(0)
    o = (c + rng.normal(scale=0.15, size=(n, 3))).astype(np.float32)
    aim = bunny[0][rng.integers(0, len(bunny[0]), n)] + rng.normal(scale=0.01, size=(n, 3))
    d = (aim - o).astype(np.float32)  # unnormalised on purpose: t in units of |d|
    tfar = rng.uniform(0.0, 1.5, n).astype(np.float32)
    tfar[::5] = np.inf
    meshes = [bunny]
    with ep.PacketScene(meshes) as scene:
        ours = scene.intersect(o, d, tfar, threads=2, coherent=False)
        ours_c = scene.intersect(o, d, tfar, threads=1)
    ref = _reference_hits(meshes, o, d, tfar)
    _assert_same_hits(ours, ref, meshes)
    _assert_same_hits(ours_c, ref, meshes)
    hit = ours[1] >= 0
    assert 0.05 < hit.mean() < 0.95
    assert np.all(ours[0][hit] <= tfar[hit])
    _assert_hits_on_triangles(meshes, o, d, ours)


def test_two_meshes_geom_ids(sphere):
    capsule = trimesh.creation.capsule(height=1.0, radius=0.4)
    capsule.apply_translation([1.6, 0.0, 0.0])
    meshes = [sphere, _mesh(capsule)]
    o, d = _camera_rays(96, 64, eye=(0.8, 0.3, 5.0), target=(0.8, 0, 0))
    with ep.PacketScene(meshes) as scene:
        ours = scene.intersect(o, d, tile_width=96, threads=2)
    ref = _reference_hits(meshes, o, d)
    _assert_same_hits(ours, ref)
    geom = ours[2]
    assert (geom == 0).sum() > 100 and (geom == 1).sum() > 100  # both meshes seen
    # the capsule's pixels are the ones right of the sphere (x = 1.6 is its centre)
    p = o + ours[0][:, None] * d
    assert np.all(p[geom == 1, 0] > 1.0)
    _assert_hits_on_triangles(meshes, o, d, ours)


@pytest.mark.parametrize("coherent", [True, False])
def test_occluded_matches_embreex(bunny, sphere, coherent):
    rng = np.random.default_rng(11)
    capsule = trimesh.creation.capsule(height=0.1, radius=0.03)
    capsule.apply_translation(bunny[0].mean(0) + [0.1, 0.0, 0.0])
    meshes = [bunny, _mesh(capsule)]
    n = 2000 + 3
    o = (bunny[0].mean(0) + rng.normal(scale=0.1, size=(n, 3))).astype(np.float32)
    d = rng.normal(size=(n, 3)).astype(np.float32)
    tfar = rng.uniform(0.0, 0.2, n).astype(np.float32)
    with ep.PacketScene(meshes) as scene:
        occ = scene.occluded(o, d, tfar, threads=2, coherent=coherent)
        hits = scene.intersect(o, d, tfar)
    scene_x, _keep = _embreex_scene(meshes)
    ref = scene_x.run(o, d, dists=tfar.copy(), query="OCCLUDED")
    assert set(np.unique(ref)) <= {0, -1}
    np.testing.assert_array_equal(occ, ref == 0)
    assert 0.05 < occ.mean() < 0.95
    # second method: occluded iff the closest hit lies within tfar
    np.testing.assert_array_equal(occ, hits[1] >= 0)


def test_occluded_shadow_rays_tiles(sphere):
    """Shadow rays from the hits of a camera image toward a point light, as an image."""
    w, h = 64, 48
    o, d = _camera_rays(w, h, eye=(0.0, 0.0, 3.0), target=(0, 0, 0))
    meshes = [sphere]
    light = np.array([2.0, 2.0, 2.0], np.float32)
    with ep.PacketScene(meshes) as scene:
        t, prim, *_rest, ng = scene.intersect(o, d, tile_width=w)
        hit = prim >= 0
        p = o + np.where(hit, t, 0)[:, None] * d
        n_unit = ng / np.maximum(np.linalg.norm(ng, axis=1, keepdims=True), np.float32(1e-30))
        # origin pushed off the surface by a bound scaled to |p| (float32 ulp x 2^7)
        offset = (np.abs(p).max(1, keepdims=True) * np.float32(2.0 ** -16)).astype(np.float32)
        side = np.sign(np.einsum("ij,ij->i", n_unit, light - p))[:, None]
        so = np.ascontiguousarray(p + side * offset * n_unit, dtype=np.float32)
        sd = np.ascontiguousarray(light - so, dtype=np.float32)
        tfar = np.where(hit, np.float32(1.0 - 2.0 ** -10), np.float32(0.0)).astype(np.float32)
        occ = scene.occluded(so, sd, tfar, tile_width=w, threads=2, coherent=True)
    scene_x, _keep = _embreex_scene(meshes)
    ref = scene_x.run(so, sd, dists=tfar.copy(), query="OCCLUDED")
    np.testing.assert_array_equal(occ, ref == 0)
    # on a convex sphere a hit point is shadowed exactly when it faces away from the light
    facing = np.einsum("ij,ij->i", n_unit, light - p) > 0
    strict = hit & (np.abs(np.einsum("ij,ij->i", n_unit, (light - p) / np.linalg.norm(light - p, axis=1, keepdims=True))) > 0.05)
    np.testing.assert_array_equal(occ[strict], ~facing[strict])
    assert not occ[~hit].any()


def test_threads_do_not_change_results(bunny):
    rng = np.random.default_rng(3)
    n = 4096
    o = (bunny[0].mean(0) + rng.normal(scale=0.2, size=(n, 3))).astype(np.float32)
    d = rng.normal(size=(n, 3)).astype(np.float32)
    with ep.PacketScene([bunny]) as scene:
        a = scene.intersect(o, d, tile_width=64, threads=1)
        b = scene.intersect(o, d, tile_width=64, threads=2)
        c = scene.intersect(o, d, threads=3)
    for x, y, z in zip(a, b, c):
        np.testing.assert_array_equal(x, y)
        np.testing.assert_array_equal(x, z)


def test_output_dtypes_shapes_and_empty_batch(sphere):
    with ep.PacketScene([sphere]) as scene:
        o = np.zeros((0, 3), np.float32)
        t, prim, geom, u, v, ng = scene.intersect(o, o.copy())
        assert t.shape == prim.shape == geom.shape == u.shape == v.shape == (0,)
        assert ng.shape == (0, 3)
        o = np.array([[0, 0, 5], [0, 5, 5]], np.float32)
        d = np.array([[0, 0, -1], [0, 0, -1]], np.float32)
        t, prim, geom, u, v, ng = scene.intersect(o, d)
        assert (t.dtype, prim.dtype, geom.dtype, u.dtype, v.dtype, ng.dtype) == (
            np.float32, np.int32, np.int32, np.float32, np.float32, np.float32)
        # the icosphere's vertices lie on the unit sphere: the faceted surface is inside it.
        # This ray goes through the vertex (0, 0, 1), where Embree's float32 t may fall an
        # ulp short of 4 (embreex reports 3.9999998): allow a few ulps.
        assert 4.0 - 4 * np.spacing(np.float32(4.0)) <= t[0] < 4.01 and prim[0] >= 0 and geom[0] == 0
        assert t[1] == np.inf and prim[1] == -1 and geom[1] == -1
        occ = scene.occluded(o, d)
        assert occ.dtype == np.bool_ and occ.tolist() == [True, False]
        occ = scene.occluded(o, d, np.array([3.9, 10.0], np.float32))
        assert occ.tolist() == [False, False]


def test_close_releases_and_blocks_use(sphere):
    scene = ep.PacketScene([sphere])
    scene.close()
    scene.close()  # idempotent
    o = np.zeros((16, 3), np.float32)
    d = np.ones((16, 3), np.float32)
    with pytest.raises(RuntimeError, match="closed"):
        scene.intersect(o, d)
    with pytest.raises(RuntimeError, match="closed"):
        scene.occluded(o, d)


# --- misuse never reaches Embree ------------------------------------------------------
@pytest.fixture()
def guarded_scene(sphere, monkeypatch):
    """A scene whose packet dispatcher fails the test if it is ever reached."""

    def forbidden(*args, **kwargs):
        raise AssertionError("a malformed batch reached the packet kernels")

    scene = ep.PacketScene([sphere])
    monkeypatch.setattr(ep, "_run_chunks", forbidden)
    yield scene
    scene.close()


def _good(n=32):
    o = np.zeros((n, 3), np.float32)
    o[:, 2] = 5
    d = np.zeros((n, 3), np.float32)
    d[:, 2] = -1
    return o, d


@pytest.mark.parametrize("method", ["intersect", "occluded"])
@pytest.mark.parametrize(
    "case, exc",
    [
        ("float64 origins", TypeError),
        ("float64 directions", TypeError),
        ("list origins", TypeError),
        ("shape (n, 4)", ValueError),
        ("shape (3, n)", ValueError),
        ("1-d", ValueError),
        ("mismatched lengths", ValueError),
        ("non-contiguous", ValueError),
        ("fortran order", ValueError),
        ("tfar wrong length", ValueError),
        ("tfar float64", TypeError),
        ("tfar 2-d", ValueError),
        ("tfar negative", ValueError),
        ("tfar nan", ValueError),
        ("nan origin", ValueError),
        ("inf direction", ValueError),
        ("zero direction", ValueError),
        ("tile_width not dividing n", ValueError),
        ("tile_width zero", ValueError),
        ("tile_width float", TypeError),
        ("threads zero", ValueError),
    ],
)
def test_misuse_raises_before_embree(guarded_scene, method, case, exc):
    o, d = _good(32)
    kw = {}
    tfar = None
    if case == "float64 origins":
        o = o.astype(np.float64)
    elif case == "float64 directions":
        d = d.astype(np.float64)
    elif case == "list origins":
        o = o.tolist()
    elif case == "shape (n, 4)":
        o = np.zeros((32, 4), np.float32)
    elif case == "shape (3, n)":
        o, d = np.ascontiguousarray(o.T), np.ascontiguousarray(d.T)
    elif case == "1-d":
        o = o.ravel()
    elif case == "mismatched lengths":
        d = d[:31].copy()
    elif case == "non-contiguous":
        o, d = _good(64)
        o, d = o[::2], d[::2]
    elif case == "fortran order":
        o = np.asfortranarray(o)
    elif case == "tfar wrong length":
        tfar = np.ones(31, np.float32)
    elif case == "tfar float64":
        tfar = np.ones(32, np.float64)
    elif case == "tfar 2-d":
        tfar = np.ones((32, 1), np.float32)
    elif case == "tfar negative":
        tfar = np.ones(32, np.float32)
        tfar[5] = -1
    elif case == "tfar nan":
        tfar = np.ones(32, np.float32)
        tfar[31] = np.nan
    elif case == "nan origin":
        o[17, 1] = np.nan
    elif case == "inf direction":
        d[3, 0] = np.inf
    elif case == "zero direction":
        d[9] = 0
    elif case == "tile_width not dividing n":
        kw["tile_width"] = 5
    elif case == "tile_width zero":
        kw["tile_width"] = 0
    elif case == "tile_width float":
        kw["tile_width"] = 8.0
    elif case == "threads zero":
        kw["threads"] = 0
    with pytest.raises(exc):
        getattr(guarded_scene, method)(o, d, tfar, **kw)


# --- the tracer's rays: converted and made safe while packing --------------------------------
_NULL = np.array([7.0, 7.0, 7.0], np.float32)  # outside the unit icosphere


def _tracer_batch(rng, n, shared, dtype, tfar_dtype):
    """Rays at the unit sphere as the tracer hands them over, with degenerate ones sprinkled in."""
    o = np.zeros((1 if shared else n, 3))
    o[:, 2] = 3.0
    o = o + (0.0 if shared else rng.normal(0, 0.3, o.shape))
    d = np.column_stack([rng.uniform(-0.4, 0.4, (n, 2)), -np.ones(n)])
    tfar = None if tfar_dtype is None else rng.uniform(1.5, 6.0, n)
    bad = rng.choice(n, 12, replace=False)
    d[bad[0]] = 0.0
    d[bad[1], 0] = np.nan
    d[bad[2], 1] = np.inf
    d[bad[3]] = [1e-46, 0.0, 0.0]  # rounds to float32 zero: degenerate after rounding
    if not shared:
        o[bad[4], 0] = np.nan
        o[bad[5], 2] = -np.inf
        o[bad[6], 1] = 1e39  # finite in float64, inf in float32
    if tfar is not None:
        tfar[bad[7]] = 0.0
        tfar[bad[8]] = -1.0
        tfar[bad[9]] = np.nan
        tfar[bad[10]] = np.inf
        tfar = tfar.astype(tfar_dtype)
    return o, d.astype(dtype), tfar


@pytest.mark.parametrize("shared", [False, True])
@pytest.mark.parametrize("dtype, tfar_dtype", [(np.float64, np.float64), (np.float32, np.float32),
                                               (np.float32, None), (np.float64, np.float32)])
def test_tracer_rays_cast_as_pack_rays_then_a_checked_call(sphere, shared, dtype, tfar_dtype):
    """``null_origin`` batches (float64 or float32, shared origin, degenerate rays) give exactly
    what the two-pass path gives: ``pack_rays`` (rounding, null rays) then a checked float32 call.
    20 x 20 image (edge tiles partially active) and flat packets of a count that is no multiple of 16."""
    from raylab.trace.rays import pack_rays

    rng = np.random.default_rng(7)
    n = 400
    o, d, tfar = _tracer_batch(rng, n, shared, dtype, tfar_dtype)
    o32, d32, t32 = np.empty((n, 3), np.float32), np.empty((n, 3), np.float32), np.empty(n, np.float32)
    tfar_in = np.zeros(1) if tfar is None else tfar.astype(np.float64)
    pack_rays(o, 0 if shared else 1, d.astype(np.float64), tfar_in, tfar is not None, _NULL, np.zeros(3), o32, d32,
              t32)
    assert np.isfinite(o32).all() and np.isfinite(d32).all()  # the checked call accepts them
    with ep.PacketScene([sphere]) as scene:
        for width, rows in ((20, slice(None)), (None, slice(0, 389))):
            t_rows = None if tfar is None else tfar[rows]
            o_rows = o if shared else o[rows]
            ours = scene.intersect(o_rows, d[rows], t_rows, tile_width=width, null_origin=_NULL)
            ref = scene.intersect(o32[rows].copy(), d32[rows].copy(), t32[rows].copy(), tile_width=width)
            for a, b in zip(ours, ref):
                np.testing.assert_array_equal(a, b)
            np.testing.assert_array_equal(
                scene.occluded(o_rows, d[rows], t_rows, tile_width=width, null_origin=_NULL),
                scene.occluded(o32[rows].copy(), d32[rows].copy(), t32[rows].copy(), tile_width=width))
        hits = scene.intersect(o, d, tfar, null_origin=_NULL)
        without_ng = scene.intersect(o, d, tfar, null_origin=_NULL, geometric_normals=False)
    assert without_ng[5] is None  # not unpacked; the rest unchanged
    for a, b in zip(hits[:5], without_ng[:5]):
        np.testing.assert_array_equal(a, b)
    degenerate = ~(np.isfinite(d.astype(np.float32)).all(axis=1) & (d.astype(np.float32) != 0).any(axis=1))
    assert degenerate.sum() >= 3 and np.all(hits[1][degenerate] == -1)  # the null rays miss
    assert (hits[1] >= 0).sum() > n // 2  # and most others hit the sphere


@pytest.mark.parametrize("shift", [(0.0, 0.0, 0.0), (1e5, -1e5, 3.0)])
@pytest.mark.parametrize("shared", [False, True])
def test_each_lane_is_packed_as_pack_rays_writes_it(shared, shift):
    """What the kernels pack per lane (``_lane_ray``) is ``pack_rays``' ray, bit for bit: the
    rounding and the null ray in place of each degenerate one (which Embree would otherwise see:
    a NaN, an infinite or a zero-length ray misses either way, so hits alone cannot tell); with
    a shift, the origin is the float64 difference rounded, ``float32(o − shift)``, on both and
    on the fused pipeline's own packing (``pack_lane``)."""
    from raylab.trace.rays import pack_rays

    rng = np.random.default_rng(11)
    n = 64
    shift = np.array(shift)
    o, d, tfar = _tracer_batch(rng, n, shared, np.float64, np.float64)
    o = o + shift  # the world rays of a scene moved by the shift
    o32, d32, t32 = np.empty((n, 3), np.float32), np.empty((n, 3), np.float32), np.empty(n, np.float32)
    pack_rays(o, 0 if shared else 1, d, tfar, True, _NULL, shift, o32, d32, t32)
    lanes = np.array([ep._lane_ray(o.reshape(-1), 0 if shared else 1, d.reshape(-1), tfar, True, _NULL, shift,
                                   True, j) for j in range(n)], dtype=np.float32)
    np.testing.assert_array_equal(lanes, np.column_stack([o32, d32, t32]))
    rows = np.broadcast_to(o, (n, 3))
    fw = np.zeros(ep._SCRATCH_WORDS, np.float32)
    packed = []
    for j in range(n):
        ep.pack_lane(fw, 0, *rows[j], *d[j], tfar[j], _NULL, *shift)
        packed.append(fw[[16, 32, 48, 80, 96, 112, 144]].copy())
    np.testing.assert_array_equal(np.array(packed), lanes)
    with np.errstate(over="ignore", invalid="ignore"):  # 1e39 rounds to inf in float32, as meant
        o_rows = (rows - shift).astype(np.float32)
    d_rows, t_rows = d.astype(np.float32), tfar.astype(np.float32)
    degenerate = ~(np.isfinite(o_rows).all(axis=1) & np.isfinite(d_rows).all(axis=1) & (d_rows != 0).any(axis=1)
                   & (t_rows > 0))
    assert degenerate.sum() >= (6 if shared else 9)
    np.testing.assert_array_equal(lanes[degenerate], np.tile([*_NULL, 0, 0, 1, 0], (degenerate.sum(), 1)))
    np.testing.assert_array_equal(lanes[~degenerate], np.column_stack([o_rows, d_rows, t_rows])[~degenerate])


@pytest.mark.parametrize("method", ["intersect", "occluded"])
@pytest.mark.parametrize(
    "case, exc",
    [
        ("int origins", TypeError),
        ("float16 directions", TypeError),
        ("shape (n, 4)", ValueError),
        ("two origins for 32 rays", ValueError),
        ("non-contiguous", ValueError),
        ("tfar wrong length", ValueError),
        ("tfar int", TypeError),
        ("null origin nan", ValueError),
        ("null origin float64", ValueError),
        ("null origin shape", ValueError),
    ],
)
def test_tracer_rays_misuse_raises_before_embree(guarded_scene, method, case, exc):
    """Values are made safe while packing; malformed buffers are still refused before the kernels."""
    o, d = _good(32)
    o, d = o.astype(np.float64), d.astype(np.float64)
    tfar = None
    null = _NULL
    if case == "int origins":
        o = o.astype(np.int64)
    elif case == "float16 directions":
        d = d.astype(np.float16)
    elif case == "shape (n, 4)":
        d = np.zeros((32, 4))
    elif case == "two origins for 32 rays":
        o = o[:2].copy()
    elif case == "non-contiguous":
        d = np.repeat(d, 2, axis=0)[::2]
    elif case == "tfar wrong length":
        tfar = np.ones(31)
    elif case == "tfar int":
        tfar = np.ones(32, np.int64)
    elif case == "null origin nan":
        null = np.array([np.nan, 0, 0], np.float32)
    elif case == "null origin float64":
        null = _NULL.astype(np.float64)
    elif case == "null origin shape":
        null = np.zeros(4, np.float32)
    with pytest.raises(exc):
        getattr(guarded_scene, method)(o, d, tfar, null_origin=null)


@pytest.mark.parametrize(
    "meshes, exc",
    [
        (lambda v, f: [(v.astype(np.float64), f)], TypeError),
        (lambda v, f: [(v, f.astype(np.int64))], TypeError),
        (lambda v, f: [(v, f + 10**6)], ValueError),
        (lambda v, f: [(v, f - 1)], ValueError),
        (lambda v, f: [(v[:, :2].copy(), f)], ValueError),
        (lambda v, f: [(np.where(np.arange(len(v))[:, None] == 3, np.float32(np.nan), v), f)], ValueError),
        (lambda v, f: [v], TypeError),
    ],
)
def test_bad_meshes_rejected(sphere, meshes, exc):
    v, f = sphere
    with pytest.raises(exc):
        ep.PacketScene(meshes(v, f))


def test_scratch_alignment_checked_in_kernel(sphere):
    """A misaligned packet buffer is refused by the kernel itself (code -1, no Embree call)."""
    words = ep._aligned_words(ep._SCRATCH_WORDS + 16)
    assert words.ctypes.data % 64 == 0
    misaligned = words[1 : 1 + ep._SCRATCH_WORDS]  # 4 bytes off
    o, d = _good(16)
    n = 16
    out = [np.full(n, 7, np.float32), np.full(n, 7, np.int32), np.full(n, 7, np.int32),
           np.full(n, 7, np.float32), np.full(n, 7, np.float32), np.full((n, 3), 7, np.float32)]
    with ep.PacketScene([sphere]) as scene:
        code = ep._intersect_kernel(
            scene._emb.intersect16, scene._emb.intersect1, scene._handle(), 0, misaligned, 0, 1, 0,
            o, 1, d, np.empty(1, np.float32), False, ep._NO_NULL_ORIGIN, ep._NO_SHIFT, False, *out, True)
        assert code == -1
        assert np.all(out[1] == 7)  # nothing was written: Embree was not called
        code = ep._intersect_kernel(
            scene._emb.intersect16, scene._emb.intersect1, scene._handle(), 0, words[: ep._SCRATCH_WORDS],
            0, 1, 0, o, 1, d, np.empty(1, np.float32), False, ep._NO_NULL_ORIGIN, ep._NO_SHIFT, False, *out, True)
        assert code >= 0 and np.all(out[1] >= 0)


def test_shared_edge_ties_resolved_as_embreex():
    """Rays exactly through the diagonal shared by a quad's two triangles.

    Both triangles pass Embree's robust test at the same t there; coherent packets keep
    another triangle than embreex's one-ray traversal (on every such ray, measured), so
    the backend casts hits near an edge again alone.  Expected: embreex's triangle on
    every ray, whatever the packet shape or flag.
    """
    v = np.array([[-5, 0, -5], [5, 0, -5], [5, 0, 5], [-5, 0, 5]], np.float32)
    f = np.array([[0, 2, 1], [0, 3, 2]], np.int32)  # diagonal (-5, 0, -5)-(5, 0, 5)
    x = (np.random.default_rng(5).integers(-4000, 4000, 1024) / 1024).astype(np.float32)
    o = np.stack([x, np.ones_like(x), x], axis=1)  # above the diagonal x = z (exact in float32)
    d = np.tile(np.float32([0.0, -1.0, 0.0]), (x.size, 1))
    ref = _reference_hits([(v, f)], o, d)
    assert np.all(ref["primID"] >= 0)
    with ep.PacketScene([(v, f)]) as scene:
        for kw in (dict(), dict(tile_width=32), dict(coherent=False), dict(threads=2, tile_width=64)):
            ours = scene.intersect(o, d, **kw)
            assert _assert_same_hits(ours, ref) == 0
            np.testing.assert_array_equal(ours[0], np.float32(1.0))  # t = 1 to the plane y = 0
