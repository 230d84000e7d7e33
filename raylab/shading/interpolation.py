"""Where the shading normal comes from: Phong interpolation, and the exact analytic surface.

The ``exact`` reference must not be evaluated on the mesh: for an icosphere whose vertex
normals are the sphere's, ``normalize(Σ b_k n_k) = p / |p|`` at any point ``p`` of a flat facet,
so the analytic normal *at the mesh hit* equals the Phong normal identically. The reference
therefore moves the hit along its ray onto the true primitive (Newton's method on the
primitive's signed distance, started at the mesh hit, which lies within the chord error of it)
and takes the analytic normal and the lighting point there.
"""

from __future__ import annotations

import numpy as np

from raylab.numerics import dot, max_abs, norm

__all__ = ["BISECTIONS", "BRACKET_DOUBLINGS", "NEWTON_ITERATIONS", "exact_surface_points", "phong_normals"]


def phong_normals(vertex_normals, tri, u, v, fallback):
    """Interpolated, renormalised vertex normals ``normalize((1−u−v) n0 + u n1 + v n2)``.

    Parameters
    ----------
    vertex_normals : (V, 3) float — unit vertex normals.
    tri : (n, 3) int — vertex indices of each hit's triangle.
    u, v : (n,) float — Embree barycentrics of the hits.
    fallback : (n, 3) float — used where the interpolated normal vanishes (opposite normals).

    Returns
    -------
    (n, 3) float64 unit normals.

    Notes
    -----
    ``raylab.trace.hits.phong_normals`` is its compiled twin (the renderer's path);
    ``tests/render/test_compiled_twins.py`` checks they agree.

    References
    ----------
    Phong (1975), Illumination for computer generated pictures, CACM 18(6).
    """
    u = np.asarray(u, dtype=np.float64)[:, None]
    v = np.asarray(v, dtype=np.float64)[:, None]
    n = (1 - u - v) * vertex_normals[tri[:, 0]] + u * vertex_normals[tri[:, 1]] + v * vertex_normals[tri[:, 2]]
    length = norm(n)
    ok = length > 0
    out = np.array(fallback, dtype=np.float64, copy=True)
    out[ok] = n[ok] / length[ok, None]
    return out


#: Newton steps of ``exact_surface_points`` (the start is within the chord error: a few reach float64).
NEWTON_ITERATIONS = 6


def exact_surface_points(analytic, points, directions, *, iterations=NEWTON_ITERATIONS):
    """Move mesh hits along their rays onto the analytic primitive (object space).

    Parameters
    ----------
    analytic : an analytic surface of ``raylab.scene.geometry``; those with a
        ``signed_distance`` method (sphere, torus, cylinder) are refined; planes and boxes are
        represented exactly by their meshes and keep the mesh point.
    points : (n, 3) float — mesh hit points, object space.
    directions : (n, 3) float — ray directions, object space (any length).
    iterations : int — Newton steps ``t ← t − f(p + t d) / (∇f · d)``; the start is within the
        chord error, so a few steps reach float64 precision.

    Returns
    -------
    (n, 3) float64 points on the primitive. Where Newton does not converge (a grazing ray,
    ``|∇f·d|`` tiny, or a step leaving the neighbourhood of the mesh) the root is bracketed and
    bisected (:func:`_bracketed_roots`); where that finds none either, the mesh point is kept.
    """
    p0 = np.asarray(points, dtype=np.float64)
    signed_distance = getattr(analytic, "signed_distance", None)
    if signed_distance is None or p0.shape[0] == 0:
        return p0.copy()
    d = np.asarray(directions, dtype=np.float64)
    d = d / norm(d)[:, None]
    t = np.zeros(p0.shape[0])
    scale = max_abs(p0) + 1e-300
    for _ in range(iterations):
        p = p0 + t[:, None] * d
        f = signed_distance(p)
        slope = dot(analytic.normal(p).astype(np.float64), d)
        ok = np.abs(slope) > 1e-3
        step = np.where(ok, f / np.where(ok, slope, 1.0), 0.0)
        t = t - step
    p = p0 + t[:, None] * d
    f = np.abs(signed_distance(p))
    good = (f <= 1e-9 * scale) & (np.abs(t) <= 0.5 * scale)
    failed = np.flatnonzero(~good)
    if failed.size:  # grazing rays (Newton from the tube's silhouette diverges): bracket and bisect
        t[failed] = _bracketed_roots(signed_distance, p0[failed], d[failed], scale[failed])
        p = p0 + t[:, None] * d
        f = np.abs(signed_distance(p))
        good = (f <= 1e-9 * scale) & (np.abs(t) <= 0.5 * scale)
    # Keep the mesh point where neither converged or the root wandered away (more than |p| / 2).
    return np.where(good[:, None], p, p0)


#: Doublings :func:`_bracketed_roots` tries for the far end of its bracket, and its bisections.
BRACKET_DOUBLINGS = 40
BISECTIONS = 60


def _bracketed_roots(signed_distance, p0, d, scale):
    """The root of ``f(t) = signed_distance(p0 + t d)`` nearest the mesh hit on the side it lies,
    by bisection: the mesh hit is inside (``f(0) < 0``) where the ray entered the surface before
    it, outside where it enters after, so the far end is searched at ``t = f(0)·2^k`` (the first
    ``k`` where ``f`` changes sign, ``|t| <= |p| / 2``) and the bracket bisected. Where no sign
    change is found the row keeps ``t = 0`` (the mesh point). Why: along a grazing ray ``f`` is a
    parabola near its minimum at the mesh hit (the tube's silhouette), where Newton's first step
    overshoots and wanders; ``f`` is a distance (1-Lipschitz), so ``|f(0)|`` is the scale."""
    f0 = signed_distance(p0)
    far = np.zeros(f0.shape)
    found = np.zeros(f0.shape, bool)
    for k in range(BRACKET_DOUBLINGS):
        trial = f0 * 2.0**k
        todo = ~found & (np.abs(trial) <= 0.5 * scale) & (f0 != 0.0)
        if not todo.any():
            break
        change = todo & (np.sign(signed_distance(p0 + trial[:, None] * d)) != np.sign(f0))
        far[change] = trial[change]
        found |= change
    lo, hi = np.zeros(f0.shape), far  # f(lo) has f0's sign, f(hi) the other
    for _ in range(BISECTIONS):
        mid = 0.5 * (lo + hi)
        same = np.sign(signed_distance(p0 + mid[:, None] * d)) == np.sign(f0)
        lo = np.where(same, mid, lo)
        hi = np.where(same, hi, mid)
    return np.where(found, 0.5 * (lo + hi), 0.0)
