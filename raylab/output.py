"""Atomic writers for images, arrays and JSON: a crash never leaves a half-written file.

Every writer writes to a temporary file in the destination folder, flushes it to disk, then
renames it over the final name (``os.replace`` is atomic on POSIX). PNGs are sRGB-encoded
from linear RGB with the IEC 61966-2-1 transfer function (colour-science's, bit for bit) and
quantised to 8 bits; linear data is kept as ``.npy`` float32 and as OpenEXR (``write_exr``: float32 R, G, B, lossless).
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import tempfile
from pathlib import Path

import numpy as np

__all__ = [
    "atomic_path",
    "json_float",
    "json_safe",
    "encode_srgb8",
    "exr_bytes",
    "json_bytes",
    "npy_bytes",
    "png_bytes",
    "write_bytes",
    "write_exr",
    "write_json",
    "write_npy",
    "write_png",
    "write_text",
    "PNG_COMPRESS_LEVEL",
    "SRGB_BLOCK",
]


def _read_umask() -> int:
    """The process umask, read once at import (``os.umask`` can only be read by setting it)."""
    old = os.umask(0)
    os.umask(old)
    return old


#: Mode of every written file: what ``open()`` would give, ``0o666 & ~umask`` (``mkstemp``
#: alone creates 0600 files, unreadable by the group that shares a results folder).
FILE_MODE = 0o666 & ~_read_umask()


@contextlib.contextmanager
def atomic_path(path):
    """Yield a temporary path beside ``path``; rename it over ``path`` when the block succeeds.

    The file gets mode ``FILE_MODE`` (``0o666 & ~umask``, as ``open()`` would) before the rename.
    """
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    tmp = Path(tmp)
    try:
        yield tmp
        with open(tmp, "rb+") as handle:
            os.fsync(handle.fileno())
        os.chmod(tmp, FILE_MODE)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_bytes(path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically."""
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
    return Path(path)


def write_text(path, text: str) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically."""
    return write_bytes(path, text.encode("utf-8"))


def json_bytes(obj) -> bytes:
    """``obj`` as indented, key-sorted UTF-8 JSON (NaN/Inf are refused: they are not JSON)."""
    return (json.dumps(obj, indent=2, sort_keys=True, allow_nan=False) + "\n").encode("utf-8")


def write_json(path, obj) -> Path:
    """Write ``obj`` as indented JSON (:func:`json_bytes`) atomically."""
    return write_bytes(path, json_bytes(obj))


def npy_bytes(array) -> bytes:
    """``array`` as the bytes of a ``.npy`` file (no pickled objects)."""
    buffer = io.BytesIO()
    np.save(buffer, np.asarray(array), allow_pickle=False)
    return buffer.getvalue()


def write_npy(path, array) -> Path:
    """Write ``array`` as ``.npy`` atomically."""
    return write_bytes(path, npy_bytes(array))


#: Values :func:`encode_srgb8` encodes at a time: a block's float64 temporaries stay in the CPU's
#: cache and reuse one allocation, where whole-image temporaries are mostly page faults in a
#: fresh process (benchmarks/README.md, "Cold start, second pass").
SRGB_BLOCK = 1 << 14


def encode_srgb8(linear) -> np.ndarray:
    """Linear RGB (H, W, 3) -> sRGB-encoded uint8, clipping to [0, 1] first.

    Notes
    -----
    12.92 x for x <= 0.0031308, else 1.055 x^(1/2.4) − 0.055 (IEC 61966-2-1:1999): colour-science's
    ``cctf_encoding(x, function="sRGB")`` in its operations (tested equal bit for bit), written
    here because importing colour-science (it imports matplotlib) took most of a fresh
    ``raylab render`` process (benchmarks/README.md, "Cold start"). NaN becomes 0. Each value
    takes the same operations as ``np.where(x <= 0.0031308, 12.92 x, 1.055 x^(1/2.4) - 0.055)``,
    in place on a float64 copy of :data:`SRGB_BLOCK` values at a time rather than a temporary
    of the whole image per step (benchmarks/README.md, "Cold start, second pass").
    """
    values = np.asarray(linear)
    flat = values.reshape(-1)
    out = np.empty(flat.shape, dtype=np.uint8)
    for start in range(0, flat.size, SRGB_BLOCK):
        out[start:start + SRGB_BLOCK] = _encode_srgb8_block(flat[start:start + SRGB_BLOCK])
    return out.reshape(values.shape)


def _encode_srgb8_block(linear) -> np.ndarray:
    """:func:`encode_srgb8` of a 1-d block of values."""
    x = np.array(linear, dtype=np.float64)  # a copy: the steps below work in place
    np.nan_to_num(x, copy=False, nan=0.0)
    np.clip(x, 0.0, 1.0, out=x)
    linear_part = x <= 0.0031308
    encoded = np.power(x, 1 / 2.4)
    encoded *= 1.055
    encoded -= 0.055
    encoded[linear_part] = x[linear_part] * 12.92
    np.clip(encoded, 0.0, 1.0, out=encoded)
    encoded *= 255.0
    return np.round(encoded, out=encoded).astype(np.uint8)


#: zlib's effort for PNG files (Pillow's default is 6): the same pixels, in files 10-30% larger
#: written in about half the time (benchmarks/README.md, "Cold start, second pass").
PNG_COMPRESS_LEVEL = 3


def png_bytes(linear) -> bytes:
    """A linear RGB (H, W, 3) float image as the bytes of an sRGB 8-bit PNG
    (zlib level :data:`PNG_COMPRESS_LEVEL`)."""
    from PIL import Image

    buffer = io.BytesIO()
    Image.fromarray(encode_srgb8(linear)).save(buffer, format="PNG", compress_level=PNG_COMPRESS_LEVEL)
    return buffer.getvalue()


def write_png(path, linear) -> Path:
    """Write a linear RGB (H, W, 3) float image as an sRGB 8-bit PNG, atomically."""
    return write_bytes(path, png_bytes(linear))


def write_exr(path, linear) -> Path:
    """Write a linear RGB (H, W, 3) image as an OpenEXR file (:func:`exr_bytes`), atomically."""
    return write_bytes(path, exr_bytes(linear))


def exr_bytes(linear) -> bytes:
    """A linear RGB (H, W, 3) image as the bytes of an OpenEXR file.

    Three float32 channels ``R``, ``G``, ``B`` (no sRGB encoding, no clipping: the values are the
    ``.npy``'s, NaN and infinities included), one scanline part, ZIP compression (lossless, so
    reading the file back gives the float32 image bit for bit). No chromaticities attribute:
    readers then assume Rec. 709 / sRGB primaries, which are raylab's linear RGB.

    Notes
    -----
    Uses the ``openexr`` package (the Academy Software Foundation's bindings); the file is
    encoded in memory.
    """
    import OpenEXR

    image = np.asarray(linear)
    if image.ndim != 3 or image.shape[2] != 3:
        raise ValueError(f"write_exr expects an (H, W, 3) RGB image, got shape {image.shape}")
    image = image.astype(np.float32, copy=False)
    channels = {name: np.ascontiguousarray(image[..., i]) for i, name in enumerate("RGB")}
    header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
    buffer = io.BytesIO()
    OpenEXR.File(header, channels).write(buffer)
    return buffer.getvalue()


def json_safe(obj):
    """A JSON-able copy: numpy scalars and arrays as Python values, paths as strings, non-finite
    floats as the strings ``"inf"``, ``"-inf"``, ``"nan"`` (JSON has no such numbers)."""
    if isinstance(obj, dict):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_safe(obj.tolist())
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return "nan" if math.isnan(obj) else ("inf" if obj > 0 else "-inf")
    if isinstance(obj, Path):
        return str(obj)
    return obj


def json_float(value) -> float:
    """A number read back from JSON written by :func:`json_safe`: the strings ``"inf"``,
    ``"-inf"``, ``"nan"`` become those floats; anything that is not a number becomes NaN."""
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan
