"""The compiled geometry kernels agree with the numpy statements they twin."""

import numpy as np

from raylab import _geometry_kernels as kernels
from raylab.shading.interpolation import phong_normals
from raylab.trace import OFFSET_GAMMA, error_bound, offset_origins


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
    kernels.phong_normals(vn, faces, local, u, v, np.arange(2000), fn, got)
    np.testing.assert_allclose(got, want, rtol=1e-14, atol=1e-15)
    np.testing.assert_array_equal(got[:5], fn[local[:5]])  # the fallback
    # rows of the hit arrays, in any order, repeated; a miss (face -1) gives zero
    rows = rng.permutation(2000)[:700]
    rows[:3] = rows[3]
    face = local.copy()
    face[rows[10]] = -1
    some = np.empty((700, 3))
    kernels.phong_normals(vn, faces, face, u, v, rows, fn, some)
    np.testing.assert_array_equal(some[10], [0.0, 0.0, 0.0])
    keep = np.arange(700) != 10
    np.testing.assert_array_equal(some[keep], got[rows[keep]])


def test_shadow_ray_kernel_matches_offset_origins():
    rng = np.random.default_rng(1)
    p = rng.normal(size=(1000, 3)) * 10 ** rng.uniform(-3, 4, size=(1000, 1))
    ng = rng.normal(size=(1000, 3))
    ng /= np.linalg.norm(ng, axis=1, keepdims=True)
    err = error_bound(p, 0.1)
    light = np.array([3.0, 40.0, -7.0])
    p[0] = light  # a point exactly at the light: tfar 0, no occlusion possible
    want_o = offset_origins(p, ng, light - p, err)
    want_d = light - want_o
    dist = np.linalg.norm(want_d, axis=1)
    short = OFFSET_GAMMA * (np.abs(light).max() + np.abs(want_o).max(axis=1))
    want_t = np.where(dist > short, 1 - short / np.where(dist > 0, dist, 1), 0.0)
    o, d, t = np.empty((1000, 3)), np.empty((1000, 3), np.float32), np.empty(1000, np.float32)
    kernels.shadow_rays(p, ng, err, np.arange(1000), light, float(np.abs(light).max()), OFFSET_GAMMA, o, d, t)
    np.testing.assert_allclose(o, want_o, rtol=1e-15)
    np.testing.assert_allclose(d, want_d.astype(np.float32), rtol=1e-6)
    np.testing.assert_allclose(t, want_t.astype(np.float32), rtol=1e-7)
    assert t[0] == 0.0
    # a subset by index gives the same rows
    sub = np.array([5, 900, 17])
    o2, d2, t2 = np.empty((3, 3)), np.empty((3, 3), np.float32), np.empty(3, np.float32)
    kernels.shadow_rays(p, ng, err, sub, light, float(np.abs(light).max()), OFFSET_GAMMA, o2, d2, t2)
    np.testing.assert_array_equal(o2, o[sub])
    np.testing.assert_array_equal(t2, t[sub])
