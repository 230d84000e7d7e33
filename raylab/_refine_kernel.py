"""Compiled hit refinement for ``raylab.trace`` (numba): float64 positions from barycentrics.

For each ray with ``prim >= 0``: ``face = face_offset[geom] + prim``,
``p = (1 − u − v) v0 + u v1 + v v2``, ``ng = face_normals[face]``,
``error = γ (‖p‖∞ + face_extent[face])``. Misses keep ``t = inf``, ``face = -1`` and zeros.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, fastmath=False)
def refine(t, prim, geom, u, v, face_offset, faces, vertices, face_normals, face_extent, gamma,
           t_out, position, ng, uu, vv, face_out, error):
    n = t.shape[0]
    for i in range(n):
        p = prim[i]
        if p < 0:
            t_out[i] = np.inf
            face_out[i] = -1
            for k in range(3):
                position[i, k] = 0.0
                ng[i, k] = 0.0
            uu[i] = 0.0
            vv[i] = 0.0
            error[i] = 0.0
            continue
        f = face_offset[geom[i]] + p
        a = np.float64(u[i])
        b = np.float64(v[i])
        c = 1.0 - a - b
        i0 = faces[f, 0]
        i1 = faces[f, 1]
        i2 = faces[f, 2]
        mag = 0.0
        for k in range(3):
            x = c * vertices[i0, k] + a * vertices[i1, k] + b * vertices[i2, k]
            position[i, k] = x
            ng[i, k] = face_normals[f, k]
            if abs(x) > mag:
                mag = abs(x)
        t_out[i] = t[i]
        uu[i] = a
        vv[i] = b
        face_out[i] = f
        error[i] = gamma * (mag + face_extent[f])
