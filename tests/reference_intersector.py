"""A small numpy ray-triangle intersector (Möller & Trumbore 1997), the second method that
Embree's hits are checked against. Kept in the tests: it is slow (O(rays x triangles))."""

import numpy as np


def intersect_all(origins, directions, vertices, faces):
    """Closest hit of each ray against every triangle.

    Returns (t (n,), face (n,) int, -1 on a miss, u (n,), v (n,)) with
    p = (1 - u - v) v0 + u v1 + v v2, float64.
    """
    o = np.asarray(origins, dtype=np.float64)[:, None, :]
    d = np.asarray(directions, dtype=np.float64)[:, None, :]
    tri = np.asarray(vertices, dtype=np.float64)[np.asarray(faces)]
    v0, e1, e2 = tri[None, :, 0], (tri[:, 1] - tri[:, 0])[None], (tri[:, 2] - tri[:, 0])[None]
    pvec = np.cross(d, e2)
    det = np.sum(e1 * pvec, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / det
        tvec = o - v0
        u = np.sum(tvec * pvec, axis=-1) * inv
        qvec = np.cross(tvec, e1)
        v = np.sum(d * qvec, axis=-1) * inv
        t = np.sum(e2 * qvec, axis=-1) * inv
    ok = (det != 0) & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 0)
    t = np.where(ok, t, np.inf)
    face = np.argmin(t, axis=1)
    rows = np.arange(t.shape[0])
    best = t[rows, face]
    hit = np.isfinite(best)
    return best, np.where(hit, face, -1), np.where(hit, u[rows, face], 0.0), np.where(hit, v[rows, face], 0.0)
