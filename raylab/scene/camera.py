"""Pinhole camera: rays through pixel centres, or stratified sub-pixel samples.

Image convention: arrays are ``(H, W, 3)`` with row 0 at the top and column 0 on the left.
The camera looks along ``forward = normalize(look_at − position)``; ``right = normalize(forward × up)``;
``true_up = right × forward``. ``fov_deg`` is the vertical field of view, as in ``gluPerspective``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

__all__ = ["Camera", "camera_rays"]

#: Rows that share one seeded jitter stream (the height of a 4x4 packet tile): a pixel's samples
#: depend on the seed and its row only, never on which rows are generated together, so a frame's
#: bands (their height and order vary with the thread count) give one image.
JITTER_ROWS = 4


@lru_cache(maxsize=64)
def _basis(position, look_at, up) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    eye = np.asarray(position, dtype=np.float64)
    forward = np.asarray(look_at, dtype=np.float64) - eye
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, np.asarray(up, dtype=np.float64))
    right /= np.linalg.norm(right)
    true_up = np.cross(right, forward)
    for v in (right, true_up, forward):
        v.flags.writeable = False  # shared by every caller through the cache
    return right, true_up, forward


@dataclass(frozen=True)
class Camera:
    """A pinhole camera (``gluLookAt`` + ``gluPerspective`` with a vertical ``fov_deg``)."""

    position: tuple[float, float, float] = (0.0, 0.0, 5.0)
    look_at: tuple[float, float, float] = (0.0, 0.0, 0.0)
    up: tuple[float, float, float] = (0.0, 1.0, 0.0)
    fov_deg: float = 40.0
    width: int = 256
    height: int = 256
    spp: int = 1

    def basis(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """World-space unit ``(right, true_up, forward)`` vectors, float64 (read-only: computed
        once per position, target and up, as every band of a frame asks for them)."""
        return _basis(tuple(self.position), tuple(self.look_at), tuple(self.up))

    def world_from_eye(self) -> np.ndarray:
        """4x4 matrix taking OpenGL eye space (camera at origin, looking down −z, y up) to world."""
        right, true_up, forward = self.basis()
        matrix = np.eye(4)
        matrix[:3, 0] = right
        matrix[:3, 1] = true_up
        matrix[:3, 2] = -forward
        matrix[:3, 3] = self.position
        return matrix

    @property
    def samples_per_axis(self) -> int:
        """``sqrt(spp)``: samples are a ``k x k`` stratified grid (spp must be a perfect square)."""
        return math.isqrt(self.spp)


def _jitter(seed, row_index, samples, width) -> np.ndarray:
    """(samples, rows, width, 2) uniform [0, 1) draws: row ``r`` takes row ``r mod JITTER_ROWS``
    of the ``(samples, JITTER_ROWS, width, 2)`` draws of ``default_rng([seed, r // JITTER_ROWS])``
    (one generator per group of rows, not per pixel)."""
    out = np.empty((samples, row_index.size, width, 2))
    group = row_index // JITTER_ROWS
    for g in np.unique(group):
        sel = np.flatnonzero(group == g)
        draws = np.random.default_rng([seed, int(g)]).random((samples, JITTER_ROWS, width, 2))
        out[:, sel] = draws[:, row_index[sel] - g * JITTER_ROWS]
    return out


def camera_rays(camera: Camera, rows: slice | None = None, *, seed: int = 0, compiled: bool = True):
    """Primary rays for the pixel rows ``rows`` of ``camera``.

    Parameters
    ----------
    camera : Camera
    rows : slice or 1-d int array, optional
        Pixel rows to generate, in this order (default all).
    seed : int
        Seed of the sub-pixel jitter when ``spp > 1``: each group of ``JITTER_ROWS`` rows has
        its own stream, seeded by ``(seed, group)``, so a row's samples are the same whatever
        rows are generated with it.
    compiled : bool
        Evaluate the formula below with its numba twin (``raylab._geometry_kernels``), or with
        numpy (the statement the tests compare it with).

    Returns
    -------
    origins : (3,) float64
        The eye (all primary rays share it).
    directions : (S, R, W, 3) float64
        Unit directions for S = spp samples, R rows, W columns, in row-major pixel order.

    Notes
    -----
    With ``spp = 1`` the ray passes through the pixel centre: pixel ``(i, j)`` maps to
    normalised device coordinates ``x = (2 (j + 0.5) / W − 1) · a · tan(fov/2)``,
    ``y = (1 − 2 (i + 0.5) / H) · tan(fov/2)`` with aspect ``a = W / H``. With ``spp = k²`` the
    pixel is cut into ``k x k`` strata and each sample is jittered uniformly inside its stratum.
    """
    row_index = np.arange(camera.height)[slice(0, camera.height) if rows is None else rows]
    right, true_up, forward = camera.basis()
    tan_half = math.tan(math.radians(camera.fov_deg) / 2.0)
    aspect = camera.width / camera.height
    k = camera.samples_per_axis
    if k == 1:
        offsets = np.full((1, 1, 1, 2), 0.5)
    else:
        strata = (np.arange(k) + 0.0) / k
        sy, sx = np.meshgrid(strata, strata, indexing="ij")
        base = np.stack([sx.ravel(), sy.ravel()], axis=-1)[:, None, None, :]
        offsets = _jitter(seed, row_index, k * k, camera.width)
        offsets /= k  # base + jitter / k, in place (two temporaries of the draws' size fewer)
        offsets += base
    if compiled:
        import numba

        from raylab._geometry_kernels import camera_directions, camera_directions_serial

        out = np.empty((k * k, row_index.size, camera.width, 3))
        (camera_directions if numba.get_num_threads() > 1 else camera_directions_serial)(row_index.astype(np.float64), np.ascontiguousarray(offsets, dtype=np.float64),
                          float(camera.width), float(camera.height), aspect * tan_half, tan_half,
                          right, true_up, forward, out)
        return np.asarray(camera.position, dtype=np.float64), out
    cols = np.arange(camera.width, dtype=np.float64)[None, None, :]
    px = (2.0 * (cols + offsets[..., 0]) / camera.width - 1.0) * aspect * tan_half
    py = (1.0 - 2.0 * (row_index[None, :, None] + offsets[..., 1]) / camera.height) * tan_half
    px, py = np.broadcast_arrays(px, py)
    directions = (
        px[..., None] * right + py[..., None] * true_up + forward
    )
    directions /= np.linalg.norm(directions, axis=-1, keepdims=True)
    return np.asarray(camera.position, dtype=np.float64), directions
