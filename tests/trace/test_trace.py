"""raylab.trace against a second method (a numpy intersector) and its robustness promises."""

import numpy as np
import pytest
import trimesh

from raylab.trace import RayLog, Tracer, error_bound, offset_origins
from reference_intersector import intersect_all

BACKENDS = ["embreex", "packets"]


def _random_mesh(rng, n_faces=60):
    """Random triangles in the unit cube (a soup: no shared edges, so no ties)."""
    vertices = rng.uniform(-1, 1, size=(n_faces * 3, 3))
    faces = np.arange(n_faces * 3).reshape(-1, 3)
    return vertices, faces


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_hits_agree_with_numpy_intersector(backend, seed):
    rng = np.random.default_rng(seed)
    vertices, faces = _random_mesh(rng)
    tracer = Tracer([(vertices, faces)], threads=2, backend=backend)
    origins = rng.uniform(-2, 2, size=(2000, 3))
    directions = rng.normal(size=(2000, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    log = RayLog()
    hits = tracer.intersect(origins, directions, log=log)
    # The numpy reference sees the float32 rays Embree sees.
    t_ref, face_ref, _, _ = intersect_all(
        origins.astype(np.float32), directions.astype(np.float32), vertices.astype(np.float32), faces
    )
    assert hits.hit.sum() > 200  # the test means something
    # Rays whose two closest triangles are within float32 noise may pick either: exclude only those.
    agree = hits.face == face_ref
    both = np.isfinite(hits.t) & np.isfinite(t_ref)
    diff = np.full(t_ref.shape, np.inf)
    diff[both] = np.abs(hits.t[both] - t_ref[both])
    close_call = diff <= 1e-5
    assert np.all(agree | close_call)
    assert agree.mean() > 0.99
    finite = np.isfinite(t_ref)
    assert np.array_equal(hits.hit, finite)
    # float32 tolerance, scaled by the conditioning of each hit (1 / |cos| of the incidence):
    # a grazing ray's distance is ill-conditioned in any precision.
    tri = vertices[faces[face_ref[finite]]]
    normal = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    cos = np.abs(np.sum(normal * directions[finite], 1)) / np.linalg.norm(normal, axis=1)
    tolerance = 4e-7 * (1 + t_ref[finite]) / np.maximum(cos, 1e-3)
    assert np.all(np.abs(hits.t[finite] - t_ref[finite]) <= tolerance)
    assert log.rays == {"primary": 2000}  # counted in the caller's log, never on the shared tracer
    assert not hasattr(tracer, "rays")


@pytest.mark.parametrize("backend", BACKENDS)
def test_barycentric_convention_on_a_known_triangle(backend):
    """Embree's (u, v): p = (1 − u − v) v0 + u v1 + v v2 (pinned on one triangle by hand)."""
    v = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 4.0, 0.0]])
    tracer = Tracer([(v, np.array([[0, 1, 2]]))], threads=1, backend=backend)
    hits = tracer.intersect(np.array([[0.5, 1.0, 3.0]]), np.array([[0.0, 0.0, -1.0]]))
    # p = (0.5, 1.0, 0) = u (2, 0, 0) + v (0, 4, 0)  ->  u = 0.25, v = 0.25
    assert hits.u[0] == pytest.approx(0.25, abs=1e-6)
    assert hits.v[0] == pytest.approx(0.25, abs=1e-6)
    np.testing.assert_allclose(hits.position[0], [0.5, 1.0, 0.0], atol=1e-6)
    assert hits.t[0] == pytest.approx(3.0)
    np.testing.assert_allclose(hits.ng[0], [0.0, 0.0, 1.0])  # counter-clockwise seen from +z
    assert hits.geom[0] == 0 and hits.prim[0] == 0


def test_misses_report_no_hit():
    v = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    tracer = Tracer([(v, np.array([[0, 1, 2]]))], threads=1, backend="embreex")
    hits = tracer.intersect(np.array([[5.0, 5.0, 1.0]]), np.array([[0.0, 0.0, -1.0]]))
    assert not hits.hit[0] and hits.prim[0] == -1 and hits.geom[0] == -1 and np.isinf(hits.t[0])


def test_object_ids_follow_creation_order():
    a = trimesh.creation.box(extents=(1, 1, 1))
    b = trimesh.creation.box(extents=(1, 1, 1))
    b.apply_translation((3, 0, 0))
    tracer = Tracer([(a.vertices, a.faces), (b.vertices, b.faces)], threads=1, backend="embreex")
    hits = tracer.intersect(np.array([[0.0, 0.0, 5.0], [3.0, 0.0, 5.0]]), np.array([[0.0, 0.0, -1.0]] * 2))
    assert list(hits.geom) == [0, 1]
    assert np.all(hits.face - tracer.face_offset[hits.geom] == hits.prim)


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("scale, shift", [(1.0, 0.0), (1.0, 1e4), (1e-3, 0.0), (1e-3, 1.0), (1e4, 0.0),
                                          (1.0, 1e5), (1.0, 1e7), (1e-3, 1e9)])
def test_rays_leaving_a_surface_never_rehit_it(backend, scale, shift):
    """100,000 rays leave a tessellated plane (every direction of the upper hemisphere, grazing
    included): with the error-bounded offset none hits the plane again. Far from the origin the
    plane is traced less the tracer's shift (``raylab.trace.rebase``), with a bound measured
    there, 1e5 times smaller at 1e5 than float32's spacing: it must still never re-hit (and at
    1e9 from a plane 2e-3 wide, the float64 world coordinates' rounding, 1.2e-7, is above the
    traced frame's float32 term, 2e-9: the bound's world term covers it)."""
    rng = np.random.default_rng(7)
    n = 32
    g = np.linspace(-1, 1, n + 1)
    x, z = np.meshgrid(g, g)
    vertices = np.stack([x.ravel(), np.zeros(x.size), z.ravel()], axis=1) * scale + shift
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    quads = np.stack([idx[:-1, :-1], idx[1:, :-1], idx[1:, 1:], idx[:-1, 1:]], axis=-1).reshape(-1, 4)
    faces = np.concatenate([quads[:, [0, 1, 2]], quads[:, [0, 2, 3]]])
    tracer = Tracer([(vertices, faces)], threads=2, backend=backend)
    m = 100_000
    # Primary hits from above, at random points of the plane.
    targets = np.stack([rng.uniform(-0.99, 0.99, m), np.zeros(m), rng.uniform(-0.99, 0.99, m)], 1) * scale + shift
    down = np.array([0.0, -1.0, 0.0])
    first = tracer.intersect(targets - down * scale, np.broadcast_to(down, (m, 3)).copy())
    assert first.hit.all()
    # Leave in random directions of the upper hemisphere, down to 1e-3 rad from grazing.
    phi = rng.uniform(0, 2 * np.pi, m)
    elevation = np.exp(rng.uniform(np.log(1e-3), np.log(np.pi / 2), m))
    out = np.stack([np.cos(elevation) * np.cos(phi), np.sin(elevation), np.cos(elevation) * np.sin(phi)], 1)
    origins = offset_origins(first.position, first.ng, out, first.error)
    again = tracer.intersect(origins, out, kind="shadow")
    assert int(again.hit.sum()) == 0
    occluded = tracer.occluded(origins, out)
    assert int(occluded.sum()) == 0


def test_error_bound_scales_with_magnitude():
    p = np.array([[1.0, 0.0, 0.0], [1e4, 0.0, 0.0], [1e-3, 0.0, 0.0]])
    bound = error_bound(p, 0.0, np.zeros(3))
    np.testing.assert_allclose(bound / p[:, 0], bound[0] / p[0, 0])
    # and it is above float32 rounding of the point (2^-24 relative) by a margin
    assert np.all(bound > 8 * 2.0**-24 * p[:, 0])


def test_degenerate_rays_miss_and_never_reach_embree():
    """NaN or zero directions, infinite origins and tfar <= 0 report a miss / no occlusion."""
    v = np.array([[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [0.0, 1.0, 0.0]])
    for backend in BACKENDS:
        tracer = Tracer([(v, np.array([[0, 1, 2]]))], threads=1, backend=backend)
        o = np.array([[0.0, 0.0, 1.0]] * 6)
        o[3] = [np.inf, 0.0, 1.0]
        d = np.array([[0.0, 0.0, -1.0], [np.nan, 0.0, -1.0], [0.0, 0.0, 0.0], [0.0, 0.0, -1.0],
                      [0.0, 0.0, -1.0], [0.0, 0.0, -1.0]])
        tfar = np.array([np.inf, np.inf, np.inf, np.inf, 0.0, np.nan])
        hits = tracer.intersect(o, d, tfar=tfar)
        assert list(hits.hit) == [True, False, False, False, False, False]
        assert list(tracer.occluded(o, d, tfar=tfar)) == [True, False, False, False, False, False]


def test_parallel_refinement_equals_serial():
    from raylab.trace import hits as k

    rng = np.random.default_rng(3)
    vertices, faces = _random_mesh(rng, 200)
    tracer = Tracer([(vertices, faces)], threads=1, backend="embreex")
    n = 100_000
    args = (rng.random(n).astype(np.float32), rng.integers(-1, 200, n).astype(np.int32), np.zeros(n, np.int32),
            rng.random(n).astype(np.float32) * 0.5, rng.random(n).astype(np.float32) * 0.5)
    outs = []
    for kernel in (k.refine, k.refine_parallel):
        out = (np.empty(n), np.empty((n, 3)), np.empty((n, 3)), np.empty(n), np.empty(n), np.empty(n, np.int64), np.empty(n))
        kernel(*args, tracer.face_offset, tracer.faces, tracer.vertices, tracer.face_normals, tracer.face_extent,
               1e-6, np.array([3.0, -2.0, 1.0]), 1e-9, *out)
        outs.append(out)
    for a, b in zip(*outs):
        np.testing.assert_array_equal(a, b)


def test_hit_record_carries_the_interpolated_shading_normal():
    """One triangle with vertex normals (0,0,1), (1,0,0), (0,1,0): at barycentrics (u, v) the
    shading normal is normalize((1-u-v, ...)) by hand; without vertex normals it is the face normal."""
    v = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    n = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    tracer = Tracer([(v, np.array([[0, 1, 2]]), n)], threads=1, backend="embreex")
    hits = tracer.intersect(np.array([[0.2, 0.3, 1.0], [5.0, 5.0, 1.0]]), np.array([[0.0, 0.0, -1.0]] * 2))
    ns = tracer.shading_normals(hits)
    want = np.array([0.2, 0.3, 0.5]) / np.linalg.norm([0.2, 0.3, 0.5])  # (u n1 + v n2 + (1-u-v) n0)
    np.testing.assert_allclose(ns[0], want, atol=1e-6)
    np.testing.assert_array_equal(ns[1], 0.0)  # a miss
    plain = Tracer([(v, np.array([[0, 1, 2]]))], threads=1, backend="embreex")
    np.testing.assert_allclose(plain.shading_normals(plain.intersect(np.array([[0.2, 0.3, 1.0]]),
                                                                     np.array([[0.0, 0.0, -1.0]]))), [[0, 0, 1]])
