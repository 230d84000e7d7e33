"""The ``packets`` backend: Embree 4's ``rtcIntersect16`` / ``rtcOccluded16`` from numba.

The embreex wheel ships Embree as ``site-packages/embreex.libs/libembree4-<hash>.so.4``
but binds only the one-ray calls.  This module loads that same library with ctypes and
casts rays sixteen at a time from numba-compiled loops that release the GIL: primary rays on
4x4 pixel tiles are several times faster than embreex's one-ray ``run`` (the measured figures,
and the tile shapes, packet widths and build qualities that lost: benchmarks/README.md,
"Packets").  :mod:`raylab.trace.tracer` is its only client (through :class:`PacketBackend`);
embreex itself is imported here only to locate its package directory.

Choice of query flag: ``intersect`` and ``occluded`` default to
``RTC_RAY_QUERY_FLAG_COHERENT`` (faster on camera rays and on shadow rays cast from hits in
image order).  On scattered rays the coherent flag is *slower* than the incoherent one, which
is itself on par with embreex ``run``: callers with genuinely scattered batches (refraction,
permuted rays) pass ``coherent=False``.  The tracer's own batches (``null_origin`` given) skip
the validation pass and the float32 conversion before it: each lane is rounded and, if
degenerate, replaced by a null ray as it is packed (``_lane_ray``, on
``raylab.trace.rays.ray_or_null``), which removes two passes over every batch.

Exact ties: coherent packets resolve a ray through an edge shared by two triangles (both
pass Embree's robust test at the same ``t``) differently from embreex's one-ray traversal,
e.g. on every ray through the diagonal of a two-triangle plane, and at mesh vertices they
can even give another ``t`` (an ulp off).  Hits within 2^-16 (barycentric) of an edge are
therefore cast again alone with ``rtcIntersect1``, which is what embreex calls.

Threads: the calling thread works too; chunks of packets (8 per thread) go to whichever
worker is free, from one pool reused by every call (``raylab.runtime.thread_pool``).

Conventions (identical to embreex ``EmbreeScene(robust=True).run(..., output=1)``):
``tnear = 0``; ``geomID`` is the mesh's index in the list given to ``PacketScene``;
``primID = geomID = -1`` on a miss; ``ng`` is Embree's unnormalised geometric normal
(``(v1 - v0) x (v2 - v0)`` up to Embree's sign convention, following the winding);
barycentrics ``p = (1 - u - v) v0 + u v1 + v v2``.  On a miss ``t = inf`` and
``u = v = ng = 0``.

Safety: every argument is validated in Python (dtype, shape, contiguity, finiteness,
lengths) before any Embree call; packet buffers are allocated 64-byte aligned here and
the alignment is checked both in Python and again inside the kernel (which then
returns an error code instead of calling Embree).  A mistake at this level would crash
the process or silently return wrong hits instead of raising, which is why
``tests/trace/test_packets.py`` compares every hit against embreex.
"""

from __future__ import annotations

import ctypes
import itertools
import pathlib
import threading

import numpy as np

from raylab import runtime
from raylab.jit import njit
from raylab.trace.rays import ray_or_null, tracer_rays

__all__ = ["PacketBackend", "PacketScene", "available", "library_path", "occlude_packet", "pack_lane", "packet_scratch",
           "start_packets"]

# --- Embree 4.4.0 constants (include/embree4/rtcore_*.h) ---------------------------
_RTC_DEVICE_PROPERTY_VERSION = 0
_RTC_GEOMETRY_TYPE_TRIANGLE = 0
_RTC_BUFFER_TYPE_INDEX = 0
_RTC_BUFFER_TYPE_VERTEX = 1
_RTC_FORMAT_UINT3 = 0x5003
_RTC_FORMAT_FLOAT3 = 0x9003
_RTC_SCENE_FLAG_ROBUST = 4
_RTC_RAY_QUERY_FLAG_INCOHERENT = 0
_RTC_RAY_QUERY_FLAG_COHERENT = 1 << 16

# Packet scratch layout, in 4-byte words, for one 16-wide packet.
#   [0, 16)          valid mask int[16]         (byte 0: 64-byte aligned)
#   [16, 16 + 384)   RTCRayHit16: 21 fields x 16 used, 24 x 16 reserved (byte 64)
#   [400, 408)       RTCIntersectArguments / RTCOccludedArguments, 32 bytes (byte 1600)
#   [408, 432)       one-ray RTCRayHit (RTCRay 12 words + RTCHit 9, 16-aligned: 96 bytes)
# RTCRayHit16 fields: org_x org_y org_z tnear dir_x dir_y dir_z time tfar mask id flags
# (ray, 0-11), Ng_x Ng_y Ng_z u v primID geomID (hit, 12-18), instID, instPrimID.
_PACKET = 16
_ALIGN = 64
_RAYHIT_WORDS = 24 * _PACKET
_ONE = 408  # byte 1632, a multiple of 16 as RTCRayHit requires
_SCRATCH_WORDS = 448  # 1792 bytes: a multiple of 64 so consecutive slices stay aligned
_INVALID_ID = 0xFFFFFFFF
# Hits whose barycentrics lie within this band of an edge (u, v or 1 - u - v <= band) are
# cast again alone with rtcIntersect1: on an exact tie (a ray through an edge shared by two
# triangles, both accepted by the robust test at the same t) the packet traversal keeps
# another triangle than the one-ray traversal embreex uses.  Embree's robust test accepts
# barycentrics down to about -1 ulp; 2**-16 leaves a wide margin and re-casts 36 and 52
# rays of the 1024x1024 benchmark images (20k and 1.3M triangles): a negligible cost.
_EDGE_BAND = 2.0**-16
# Work split on several threads: contiguous chunks of packets, this many per thread,
# pulled in turn by the workers (4 and 8 per thread measured alike).
_TASKS_PER_THREAD = 8

_ERR_ALIGNMENT = -1


def library_path() -> pathlib.Path | None:
    """Path of the Embree 4 shared library shipped inside the embreex wheel.

    Returns
    -------
    pathlib.Path or None
        ``site-packages/embreex.libs/libembree4-<hash>.so.4`` (first match of the
        glob), or None when embreex or the library cannot be found.

    Notes
    -----
    The hash in the name changes with every wheel build, hence the glob.  Loading this
    file with ctypes maps the very copy embreex uses.
    """
    try:
        import importlib.util

        spec = importlib.util.find_spec("embreex")
    except (ImportError, ValueError):
        return None
    if spec is None or not spec.submodule_search_locations:
        return None
    package_dir = pathlib.Path(next(iter(spec.submodule_search_locations)))
    libs = package_dir.parent / "embreex.libs"
    for pattern in ("libembree4-*.so.4", "libembree4*.so*", "libembree4*.dylib", "embree4*.dll"):
        found = sorted(libs.glob(pattern))
        if found:
            return found[0]
    return None


# --- the library and the device (one per process, created lazily) -----------------
class _Embree:
    """ctypes bindings on one loaded library, one device and the packet entry points."""

    def __init__(self, path: pathlib.Path):
        c = ctypes
        lib = c.CDLL(str(path))
        vp, u32, sz = c.c_void_p, c.c_uint32, c.c_size_t
        sigs = {
            "rtcNewDevice": (vp, [c.c_char_p]),
            "rtcGetDeviceProperty": (c.c_ssize_t, [vp, c.c_int]),
            "rtcGetDeviceError": (c.c_int, [vp]),
            "rtcGetDeviceLastErrorMessage": (c.c_char_p, [vp]),
            "rtcReleaseDevice": (None, [vp]),
            "rtcNewScene": (vp, [vp]),
            "rtcSetSceneFlags": (None, [vp, c.c_int]),
            "rtcCommitScene": (None, [vp]),
            "rtcReleaseScene": (None, [vp]),
            "rtcNewGeometry": (vp, [vp, c.c_int]),
            "rtcSetSharedGeometryBuffer": (None, [vp, c.c_int, u32, c.c_int, vp, sz, sz, sz]),
            "rtcCommitGeometry": (None, [vp]),
            "rtcAttachGeometry": (u32, [vp, vp]),
            "rtcReleaseGeometry": (None, [vp]),
        }
        for name, (restype, argtypes) in sigs.items():
            f = getattr(lib, name)
            f.restype, f.argtypes = restype, argtypes
        self.lib = lib
        self.device = lib.rtcNewDevice(None)
        if not self.device:
            raise RuntimeError("rtcNewDevice failed")
        self.version = int(lib.rtcGetDeviceProperty(self.device, _RTC_DEVICE_PROPERTY_VERSION))
        # Packet calls typed with 64-bit integers for the pointers (same registers in the
        # x86-64 / AArch64 ABIs) so numba can pass addresses computed in the kernel.
        # They are handed to the kernels as first-class arguments, never read from a
        # global: that keeps numba's on-disk cache usable (cache=True).
        ftype = c.CFUNCTYPE(None, c.c_uint64, c.c_uint64, c.c_uint64, c.c_uint64)
        self.intersect16 = ftype(c.cast(lib.rtcIntersect16, vp).value)
        self.occluded16 = ftype(c.cast(lib.rtcOccluded16, vp).value)
        ftype1 = c.CFUNCTYPE(None, c.c_uint64, c.c_uint64, c.c_uint64)
        self.intersect1 = ftype1(c.cast(lib.rtcIntersect1, vp).value)

    def check(self, what: str) -> None:
        """Raise RuntimeError if the device recorded an error on this thread."""
        code = self.lib.rtcGetDeviceError(self.device)
        if code != 0:
            msg = self.lib.rtcGetDeviceLastErrorMessage(self.device)
            raise RuntimeError(f"Embree error {code} after {what}: {msg.decode() if msg else ''}")


_EMBREE: _Embree | None = None
_EMBREE_FAILED = False
_LOCK = threading.Lock()


def _embree() -> _Embree | None:
    global _EMBREE, _EMBREE_FAILED
    with _LOCK:
        if _EMBREE is None and not _EMBREE_FAILED:
            path = library_path()
            try:
                emb = _Embree(path) if path is not None else None
            except (OSError, AttributeError, RuntimeError):
                emb = None
            if emb is None or not (40000 <= emb.version < 50000):
                _EMBREE_FAILED = True
            else:
                _EMBREE = emb
        return _EMBREE


def available() -> bool:
    """True when the packet backend can run: Embree found in the embreex wheel, version 4.x.

    Returns
    -------
    bool
        ``library_path()`` is not None, the library loads, a device can be created and
        ``rtcGetDeviceProperty(RTC_DEVICE_PROPERTY_VERSION)`` is in ``[40000, 50000)``.
        Never raises.

    Notes
    -----
    Embree 3's packet signatures differ from Embree 4's (no arguments struct): calling
    them with this module's layouts would crash, hence the version check.
    """
    try:
        return _embree() is not None
    except Exception:  # noqa: BLE001 - documented as never raising
        return False


# --- aligned scratch ------------------------------------------------------------------
def _address(a: np.ndarray) -> int:
    """The data pointer of ``a`` (``a.ctypes.data`` builds a ctypes object: 10-20 us under the GIL)."""
    return a.__array_interface__["data"][0]


def _aligned_words(n_words: int, align: int = _ALIGN) -> np.ndarray:
    """Zeroed uint32 array of n_words whose data pointer is a multiple of align bytes."""
    raw = np.zeros(n_words * 4 + align, dtype=np.uint8)
    offset = (-_address(raw)) % align
    out = raw[offset : offset + n_words * 4].view(np.uint32)
    if _address(out) % align:
        raise RuntimeError("could not align the packet scratch buffer")
    return out


_SCRATCH = threading.local()


def _worker_scratch(n_workers: int) -> list[np.ndarray]:
    """One aligned scratch slice per worker of a cast, kept by the calling thread for its next
    casts (the kernels initialise their scratch; allocating and checking it per cast cost tens of
    microseconds under the GIL). Two casts from two threads never share one."""
    kept = getattr(_SCRATCH, "slices", None)
    if kept is None or len(kept) < n_workers:
        scratch = _aligned_words(_SCRATCH_WORDS * n_workers)
        kept = [scratch[k * _SCRATCH_WORDS : (k + 1) * _SCRATCH_WORDS] for k in range(n_workers)]
        for s in kept:  # checked here too: a misaligned packet segfaults inside Embree
            if _address(s) % _ALIGN:
                raise RuntimeError("packet scratch is not 64-byte aligned")
        _SCRATCH.slices = kept
    return kept[:n_workers]


# --- numba kernels ----------------------------------------------------------------------
# All kernels are nogil (the caller's threads run them concurrently) and cached on disk.
# Embree's entry point is always an argument, never a global (a global ctypes function
# would make numba refuse the cache).  Each kernel receives ONE scratch array and derives
# its uint32/int32/float32 views and the packet addresses itself (two aliasing views
# passed as separate arguments are what broke kernels under parallel=True).
@njit(nogil=True, cache=True)
def _validate_rays(origins, directions, tfar, has_tfar):  # pragma: no cover - numba
    """0 if every ray is usable, else a code of _RAY_ERRORS.

    Integer reductions on the float32 bit patterns (vectorisable): a float32 is not
    finite iff its exponent bits are all ones; a direction is zero iff its three
    magnitudes' bits are all zero.
    """
    exp_mask = np.uint32(0x7F800000)
    ob = origins.reshape(-1).view(np.uint32)
    db = directions.reshape(-1).view(np.uint32)
    worst = np.uint32(0)
    for k in range(ob.shape[0]):
        worst = max(worst, ob[k] & exp_mask)
    if worst == exp_mask:
        return 1
    worst = np.uint32(0)
    for k in range(db.shape[0]):
        worst = max(worst, db[k] & exp_mask)
    if worst == exp_mask:
        return 2
    abs_mask = np.uint32(0x7FFFFFFF)
    least = np.uint32(0xFFFFFFFF)
    for i in range(directions.shape[0]):
        least = min(least, (db[3 * i] | db[3 * i + 1] | db[3 * i + 2]) & abs_mask)
    if directions.shape[0] > 0 and least == 0:
        return 3
    if has_tfar:
        bad = 0
        for i in range(tfar.shape[0]):
            bad += not (tfar[i] >= 0.0)
        if bad:
            return 4
    return 0


_RAY_ERRORS = {
    1: "origins must be finite",
    2: "directions must be finite",
    3: "directions must have a non-zero length",
    4: "tfar must be >= 0 (inf allowed, nan not)",
}


@njit(inline="always", nogil=True, cache=True)
def _lane_ray(of, ostep, df, tfar, has_tfar, null_origin, shift, sanitise, j):  # pragma: no cover - numba
    """Ray ``j`` as float32 ``(ox, oy, oz, dx, dy, dz, tfar)``: origin ``j * ostep`` of ``of``
    (``ostep`` 0: one origin shared by every ray) less ``shift`` (the traced frame,
    ``raylab.trace.rebase``), direction ``j`` of ``df``, ``tfar[j]`` (inf without), each rounded
    to float32 as ``astype`` rounds. With ``sanitise``, a degenerate ray
    becomes the null ray from ``null_origin`` (``raylab.trace.rays.ray_or_null``, the rule of
    ``pack_rays``), so the packets need no separate conversion or validation pass."""
    k = 3 * j * ostep
    ox, oy, oz = (np.float32(of[k] - shift[0]), np.float32(of[k + 1] - shift[1]),
                  np.float32(of[k + 2] - shift[2]))
    dx, dy, dz = np.float32(df[3 * j]), np.float32(df[3 * j + 1]), np.float32(df[3 * j + 2])
    tj = np.float32(tfar[j]) if has_tfar else np.float32(np.inf)
    if sanitise:
        return ray_or_null(ox, oy, oz, dx, dy, dz, tj, null_origin)
    return ox, oy, oz, dx, dy, dz, tj


@njit(nogil=True, cache=True)
def _init_scratch(words, query_flags):  # pragma: no cover - numba
    """Constant words of a packet, written once per kernel call.

    Embree reads but never writes tnear, time, mask, id and flags, nor the arguments
    struct, so they stay valid for every packet cast from this scratch.  The valid mask
    starts all active; edge packets rewrite it and the next full packet restores it.
    """
    for k in range(words.shape[0]):
        words[k] = np.uint32(0)
    for lane in range(16):
        words[lane] = np.uint32(0xFFFFFFFF)  # valid: -1, every lane active
        words[16 + 9 * 16 + lane] = np.uint32(0xFFFFFFFF)  # mask: every geometry
    words[400] = np.uint32(query_flags)  # RTCIntersectArguments.flags
    words[401] = np.uint32(0xFFFFFFFF)  # .feature_mask = RTC_FEATURE_FLAG_ALL
    # words 402-407: context, filter, intersect pointers = NULL
    words[_ONE + 9] = np.uint32(0xFFFFFFFF)  # one-ray RTCRayHit: mask


@njit(nogil=True, cache=True)
def _edge_lanes(idx, iw, first, stride, x0, y0, n, width, height):  # pragma: no cover - numba
    """Ray index of each lane of a partial packet (-1: inactive) and its valid mask."""
    for r in range(4):
        for c in range(4):
            lane = 4 * r + c
            if width == 0:
                ok = first + lane < n
            else:
                ok = x0 + c < width and y0 + r < height
            idx[lane] = first + r * stride + c if ok else -1
            iw[lane] = -1 if ok else 0  # valid mask: -1 active, 0 inactive


@njit(nogil=True, cache=True)
def _pack_partial(fw, idx, of, ostep, df, tfar, has_tfar, null_origin, shift, sanitise):  # pragma: no cover - numba
    """org, dir, tfar of a partial packet (``_lane_ray``); inactive lanes copy lane 0 (always active)."""
    for lane in range(16):
        j = idx[lane] if idx[lane] >= 0 else idx[0]
        q = 16 + lane
        fw[q], fw[q + 16], fw[q + 32], fw[q + 64], fw[q + 80], fw[q + 96], fw[q + 128] = _lane_ray(
            of, ostep, df, tfar, has_tfar, null_origin, shift, sanitise, j)


@njit(nogil=True, cache=True)
def _recast(fn1, scene, scratch, one_addr, i, of, ostep, df, tfar, has_tfar, null_origin, shift, sanitise,
            t, prim, geom, u, v, ngf, want_ng):  # pragma: no cover
    """Cast ray i alone (rtcIntersect1 with NULL arguments, as embreex) and store its hit."""
    iw = scratch.view(np.int32)
    fw = scratch.view(np.float32)
    fw[_ONE], fw[_ONE + 1], fw[_ONE + 2], fw[_ONE + 4], fw[_ONE + 5], fw[_ONE + 6], fw[_ONE + 8] = _lane_ray(
        of, ostep, df, tfar, has_tfar, null_origin, shift, sanitise, i)
    iw[_ONE + 17] = -1  # primID
    iw[_ONE + 18] = -1  # geomID
    fn1(scene, one_addr, np.uint64(0))
    g = iw[_ONE + 18]
    miss = g == -1
    zero = np.float32(0.0)
    t[i] = np.float32(np.inf) if miss else fw[_ONE + 8]
    prim[i] = iw[_ONE + 17]
    geom[i] = g
    u[i] = zero if miss else fw[_ONE + 15]
    v[i] = zero if miss else fw[_ONE + 16]
    if want_ng:
        ngf[3 * i] = zero if miss else fw[_ONE + 12]
        ngf[3 * i + 1] = zero if miss else fw[_ONE + 13]
        ngf[3 * i + 2] = zero if miss else fw[_ONE + 14]


@njit(inline="always", nogil=True, cache=True)
def _tile(p, tiles_x, width, height, n):  # pragma: no cover - numba
    """Packet ``p``'s place: ``(x0, y0, first ray, row stride, whole)``. With ``width > 0`` a
    4x4 tile of a ``width x height`` image (row-major rays); else 16 consecutive rays as 4 rows
    of 4. ``whole``: all 16 lanes exist (an edge tile or the last packet may be partial)."""
    if width > 0:
        ty = p // tiles_x
        tx = p - ty * tiles_x
        x0 = tx * 4
        y0 = ty * 4
        return x0, y0, y0 * width + x0, width, x0 + 4 <= width and y0 + 4 <= height
    return 0, 0, p * 16, 4, p * 16 + 16 <= n


@njit(inline="always", nogil=True, cache=True)
def _pack_full(fw, iw, first, stride, of, ostep, df, tfar, has_tfar, null_origin, shift, sanitise,
               reset_ids):  # pragma: no cover - numba
    """The 16 rays of a whole packet into its SoA lanes (``_lane_ray`` each); with ``reset_ids``
    (intersection queries) the hit's primID and geomID lanes are reset to invalid, because
    Embree writes them only where it finds a hit."""
    for r in range(4):
        row = first + r * stride
        for c in range(4):
            q = 16 + 4 * r + c
            j = row + c
            fw[q], fw[q + 16], fw[q + 32], fw[q + 64], fw[q + 80], fw[q + 96], fw[q + 128] = _lane_ray(
                of, ostep, df, tfar, has_tfar, null_origin, shift, sanitise, j)
            if reset_ids:
                iw[q + 17 * 16] = -1  # primID = RTC_INVALID_GEOMETRY_ID
                iw[q + 18 * 16] = -1  # geomID


@njit(nogil=True, cache=True)
def _intersect_kernel(
    fn, fn1, scene, query_flags, scratch, p_begin, p_end, width,
    origins, ostep, directions, tfar, has_tfar, null_origin, shift, sanitise, t, prim, geom, u, v, ng, want_ng,
):  # pragma: no cover - numba
    """Cast packets [p_begin, p_end) with rtcIntersect16; -1 if scratch is misaligned,
    else the number of rays cast again alone.

    Packet p is the 4x4 tile (p % tiles_x, p //
    tiles_x) of a row-major image of `width` (lane = 4 * row + column), or rays p*16 ..
    p*16+15 when width == 0.  Full packets are packed and unpacked straight from the
    inputs and outputs (the hot path, inlined here: helper calls measured ~10% slower).
    A hit within _EDGE_BAND of an edge of its triangle is cast again alone with fn1 =
    rtcIntersect1, as embreex casts it: packet and one-ray traversals break exact ties
    (a ray through an edge or vertex shared by several triangles) differently.
    """
    if not start_packets(scratch, query_flags):
        return -1
    base = np.uint64(scratch.ctypes.data)
    iw = scratch.view(np.int32)
    fw = scratch.view(np.float32)
    valid_addr = base
    rayhit_addr = base + np.uint64(64)
    args_addr = base + np.uint64(1600)
    one_addr = base + np.uint64(4 * _ONE)
    n = directions.shape[0]
    height = n // width if width > 0 else 0
    tiles_x = (width + 3) // 4
    of = origins.reshape(-1)
    df = directions.reshape(-1)
    ngf = ng.reshape(-1)
    idx = np.empty(16, dtype=np.int64)
    inf = np.float32(np.inf)
    zero = np.float32(0.0)
    one = np.float32(1.0)
    band = np.float32(_EDGE_BAND)
    recast = 0
    restore = False  # the valid mask holds a partial packet's lanes
    for p in range(p_begin, p_end):
        x0, y0, first, stride, full = _tile(p, tiles_x, width, height, n)
        if full:
            if restore:
                for lane in range(16):
                    iw[lane] = -1
                restore = False
            _pack_full(fw, iw, first, stride, of, ostep, df, tfar, has_tfar, null_origin, shift, sanitise, True)
        else:
            _edge_lanes(idx, iw, first, stride, x0, y0, n, width, height)
            restore = True
            _pack_partial(fw, idx, of, ostep, df, tfar, has_tfar, null_origin, shift, sanitise)
            for lane in range(16):
                iw[16 + 17 * 16 + lane] = -1
                iw[16 + 18 * 16 + lane] = -1
        fn(valid_addr, scene, rayhit_addr, args_addr)
        edge = False
        for r in range(4):
            row = first + r * stride
            for c in range(4):
                q = 16 + 4 * r + c
                if not full and idx[q - 16] < 0:
                    continue
                i = row + c
                g = iw[q + 18 * 16]
                miss = g == -1
                hu = fw[q + 15 * 16]
                hv = fw[q + 16 * 16]
                edge |= not miss and (hu <= band or hv <= band or one - hu - hv <= band)
                t[i] = inf if miss else fw[q + 8 * 16]
                prim[i] = iw[q + 17 * 16]  # still -1 on a miss
                geom[i] = g
                u[i] = zero if miss else hu
                v[i] = zero if miss else hv
                if want_ng:
                    ngf[3 * i] = zero if miss else fw[q + 12 * 16]
                    ngf[3 * i + 1] = zero if miss else fw[q + 13 * 16]
                    ngf[3 * i + 2] = zero if miss else fw[q + 14 * 16]
        if edge:  # rare: cast this packet's hits near an edge again, one by one
            for r in range(4):
                for c in range(4):
                    q = 16 + 4 * r + c
                    if not full and idx[q - 16] < 0:
                        continue
                    hu = fw[q + 15 * 16]
                    hv = fw[q + 16 * 16]
                    if iw[q + 18 * 16] != -1 and (hu <= band or hv <= band or one - hu - hv <= band):
                        recast += 1
                        _recast(fn1, scene, scratch, one_addr, first + r * stride + c, of, ostep, df, tfar,
                                has_tfar, null_origin, shift, sanitise, t, prim, geom, u, v, ngf, want_ng)
    return recast


@njit(nogil=True, cache=True)
def _occluded_kernel(
    fn, scene, query_flags, scratch, p_begin, p_end, width,
    origins, ostep, directions, tfar, has_tfar, null_origin, shift, sanitise, hit,
):  # pragma: no cover - numba
    """Cast packets [p_begin, p_end) (laid out as in _intersect_kernel) with rtcOccluded16.

    The tile and packing block is written out here as in _intersect_kernel on purpose: moved into
    shared helpers (inlined or not) both kernels measured 10-15% slower.

    hit[i] = True where ray i is occluded (Embree sets its tfar to -inf); -1 if scratch is
    misaligned, else 0.  Occlusion is a yes/no answer: ties need no re-cast.
    """
    if not start_packets(scratch, query_flags):
        return -1
    base = np.uint64(scratch.ctypes.data)
    iw = scratch.view(np.int32)
    fw = scratch.view(np.float32)
    valid_addr = base
    ray_addr = base + np.uint64(64)
    args_addr = base + np.uint64(1600)
    n = directions.shape[0]
    height = n // width if width > 0 else 0
    tiles_x = (width + 3) // 4
    of = origins.reshape(-1)
    df = directions.reshape(-1)
    idx = np.empty(16, dtype=np.int64)
    inf = np.float32(np.inf)
    restore = False
    for p in range(p_begin, p_end):
        x0, y0, first, stride, full = _tile(p, tiles_x, width, height, n)
        if full:
            if restore:
                for lane in range(16):
                    iw[lane] = -1
                restore = False
            _pack_full(fw, iw, first, stride, of, ostep, df, tfar, has_tfar, null_origin, shift, sanitise, False)
        else:
            _edge_lanes(idx, iw, first, stride, x0, y0, n, width, height)
            restore = True
            _pack_partial(fw, idx, of, ostep, df, tfar, has_tfar, null_origin, shift, sanitise)
        fn(valid_addr, scene, ray_addr, args_addr)
        for r in range(4):
            row = first + r * stride
            for c in range(4):
                q = 16 + 4 * r + c
                if not full and idx[q - 16] < 0:
                    continue
                hit[row + c] = fw[q + 8 * 16] == -inf
    return 0


# --- packets packed by compiled callers (raylab.render.fused) ------------------------------
@njit(nogil=True, cache=True)
def start_packets(scratch, query_flags):  # pragma: no cover - numba
    """Prepare ``scratch`` (:func:`packet_scratch`) for :func:`pack_lane` and
    :func:`occlude_packet`: its constant words (``_init_scratch``); False if it is misaligned."""
    base = np.uint64(scratch.ctypes.data)
    if base % np.uint64(64) != np.uint64(0) or scratch.shape[0] < _SCRATCH_WORDS:
        return False
    _init_scratch(scratch, query_flags)
    return True


@njit(inline="always", nogil=True, cache=True)
def pack_lane(fw, lane, ox, oy, oz, dx, dy, dz, tf, null_origin, sx, sy, sz):  # pragma: no cover - numba
    """Ray ``lane`` (0-15) of the next packet, its world origin moved to the traced frame (less
    the shift ``(sx, sy, sz)``, ``raylab.trace.rebase``), rounded to float32 as ``astype`` rounds
    and made the null ray where degenerate (``ray_or_null``, the rule of every other batch);
    ``fw``: the scratch's float32 view. (The shift comes as three numbers, read once by the
    caller: loads from an array inside the packing loop measured 9% slower fused shading.)"""
    q = 16 + lane
    fw[q], fw[q + 16], fw[q + 32], fw[q + 64], fw[q + 80], fw[q + 96], fw[q + 128] = ray_or_null(
        np.float32(ox - sx), np.float32(oy - sy), np.float32(oz - sz),
        np.float32(dx), np.float32(dy), np.float32(dz),
        np.float32(tf), null_origin)


@njit(inline="always", nogil=True, cache=True)
def occlude_packet(fn, scene, base, iw, fw, n_active, occluded):  # pragma: no cover - numba
    """Cast lanes ``[0, n_active)`` packed by :func:`pack_lane` with ``fn`` = rtcOccluded16
    (``base``: the scratch's address, ``iw``, ``fw``: its int32 and float32 views);
    ``occluded[lane]`` = True where something lies on that segment (Embree sets its tfar to
    -inf). The other lanes are inactive (they copy lane 0, as ``_pack_partial``'s do)."""
    for lane in range(16):
        iw[lane] = -1 if lane < n_active else 0
    for lane in range(n_active, 16):
        q = 16 + lane
        fw[q], fw[q + 16], fw[q + 32], fw[q + 64], fw[q + 80], fw[q + 96], fw[q + 128] = (
            fw[16], fw[32], fw[48], fw[80], fw[96], fw[112], fw[144])
    fn(base, scene, base + np.uint64(64), base + np.uint64(1600))
    inf = np.float32(np.inf)
    for lane in range(n_active):
        occluded[lane] = fw[16 + lane + 128] == -inf


def packet_scratch() -> np.ndarray:
    """The calling thread's aligned packet scratch (the one its casts use), for compiled callers
    that pack their own packets (:func:`start_packets`)."""
    return _worker_scratch(1)[0]


# --- argument checks ----------------------------------------------------------------------
def _check_rays(origins, directions, tfar, tile_width, threads, null_origin=None, shift=None):
    """Validate one batch; returns (origins, origin step, directions, tfar or dummy, has_tfar,
    width, null origin, shift, sanitise).

    Without ``null_origin``: float32 (n, 3) origins and directions, float32 tfar, every value
    checked (one pass) and refused with a ValueError. With ``null_origin`` (3,): the tracer's
    rays, float32 or float64, origins (n, 3) or one shared (1, 3) row, tfar of either dtype; their
    values are not checked but made safe lane by lane while packing (``_lane_ray``: a degenerate
    ray is cast as the null ray from ``null_origin``), so Embree never sees a NaN either way;
    ``shift`` (3,) float64 (None: 0) is subtracted from their origins as they are packed (the
    traced frame, ``raylab.trace.rebase``; ``null_origin`` is in that frame).
    """
    floats = (np.float32,) if null_origin is None else (np.float32, np.float64)
    arrays = []
    for name, a in (("origins", origins), ("directions", directions)):
        if not isinstance(a, np.ndarray):
            raise TypeError(f"{name} must be a numpy array, got {type(a).__name__}")
        if a.dtype not in floats:
            raise TypeError(f"{name} must be {' or '.join(np.dtype(f).name for f in floats)}, got {a.dtype}")
        if a.ndim != 2 or a.shape[1] != 3:
            raise ValueError(f"{name} must have shape (n, 3), got {a.shape}")
        if not a.flags.c_contiguous:
            raise ValueError(f"{name} must be C-contiguous (use np.ascontiguousarray)")
        arrays.append(a)
    origins, directions = arrays
    n = directions.shape[0]
    shared = null_origin is not None and origins.shape[0] == 1
    if origins.shape[0] != n and not shared:
        raise ValueError(f"origins has {origins.shape[0]} rays but directions has {n}")
    if tfar is None:
        tfar_arr, has_tfar = np.empty(1, dtype=np.float32), False
    else:
        if not isinstance(tfar, np.ndarray):
            raise TypeError(f"tfar must be a numpy array or None, got {type(tfar).__name__}")
        if tfar.dtype not in floats:
            raise TypeError(f"tfar must be {' or '.join(np.dtype(f).name for f in floats)}, got {tfar.dtype}")
        if tfar.shape != (n,):
            raise ValueError(f"tfar must have shape ({n},), got {tfar.shape}")
        tfar_arr, has_tfar = np.ascontiguousarray(tfar), True
    if tile_width is None:
        width = 0
    else:
        if isinstance(tile_width, bool) or not isinstance(tile_width, (int, np.integer)):
            raise TypeError(f"tile_width must be an int or None, got {tile_width!r}")
        width = int(tile_width)
        if width <= 0 or n % width:
            raise ValueError(f"tile_width={width} must be > 0 and divide the ray count {n}")
    if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or threads < 1:
        raise ValueError(f"threads must be an int >= 1, got {threads!r}")
    if null_origin is None:
        code = _validate_rays(origins, directions, tfar_arr, has_tfar)
        if code:
            raise ValueError(_RAY_ERRORS[code])
        if shift is not None:
            raise ValueError("shift is for the tracer's batches (with null_origin) only")
        return origins, 1, directions, tfar_arr, has_tfar, width, _NO_NULL_ORIGIN, _NO_SHIFT, False
    null = np.asarray(null_origin)
    if null.dtype != np.float32 or null.shape != (3,) or not np.isfinite(null).all():
        raise ValueError(f"null_origin must be a finite float32 (3,) point, got {null_origin!r}")
    if shift is None:
        shift = _NO_SHIFT
    elif not (isinstance(shift, np.ndarray) and shift.dtype == np.float64 and shift.shape == (3,)
              and np.isfinite(shift).all()):
        raise ValueError(f"shift must be a finite float64 (3,) point, got {shift!r}")
    return origins, 0 if shared else 1, directions, tfar_arr, has_tfar, width, null, shift, True


#: The null origin of strict batches (never used: their rays are checked instead).
_NO_NULL_ORIGIN = np.zeros(3, dtype=np.float32)

#: The shift of batches traced in the coordinates they are given in.
_NO_SHIFT = np.zeros(3)


def _packet_count(n, width):
    if width == 0:
        return (n + _PACKET - 1) // _PACKET
    height = n // width
    return ((width + 3) // 4) * ((height + 3) // 4)


def _run_chunks(kernel, fns, scene, flags, n_packets, threads, width, rest):
    """Cast all packets on `threads` workers; returns the kernels' summed codes (>= 0).

    Contiguous chunks (_TASKS_PER_THREAD per thread) pulled in turn by the workers: the
    calling thread is one of them (the others come from a reused pool), so a slow or
    preempted core simply takes fewer chunks.  Each worker has its own aligned scratch.
    """
    if n_packets == 0:
        return 0
    n_tasks = 1 if threads == 1 else min(n_packets, threads * _TASKS_PER_THREAD)
    bounds = [n_packets * k // n_tasks for k in range(n_tasks + 1)]  # (np.linspace: 20-40 us under the GIL)
    n_workers = min(threads, n_tasks)
    slices = _worker_scratch(n_workers)
    tasks = itertools.count()  # next() is atomic under the GIL

    def worker(w):
        total = 0
        for k in tasks:
            if k >= n_tasks:
                break
            code = kernel(*fns, scene, flags, slices[w], bounds[k], bounds[k + 1], width, *rest)
            if code < 0:
                return code
            total += code
        return total

    futures = [runtime.thread_pool("embree", n_workers - 1).submit(worker, w) for w in range(1, n_workers)]
    try:
        codes = [worker(0)]
    finally:
        codes += [f.result() for f in futures]  # never return while a worker still writes
    if any(c < 0 for c in codes):
        raise RuntimeError("packet kernel refused a misaligned scratch buffer")
    return sum(codes)


# --- the scene --------------------------------------------------------------------------
class PacketScene:
    """A committed Embree 4 scene of triangle meshes traced with 16-wide packets.

    Parameters
    ----------
    meshes : list of (vertices (V, 3) float32, faces (F, 3) int32)
        One Embree triangle geometry per entry; ``geomID`` is the index in the list
        (creation order, as embreex).  Vertices must be finite and face indices in
        ``[0, V)``.  Arrays are copied into padded buffers that this object keeps alive.
    robust : bool
        ``RTC_SCENE_FLAG_ROBUST`` (default True, as raylab's embreex scenes): without it
        rays leak through shared edges (about 50 per million on a 1.3M-triangle sphere).

    Notes
    -----
    The vertex buffer is stored as (V, 4) float32 (16-byte stride, as embreex) so that
    Embree's 16-byte vertex loads stay inside it.  The scene is released by ``close()``
    or when the object is garbage-collected; the device is shared by the process.
    """

    def __init__(self, meshes, *, robust: bool = True):
        emb = _embree()
        if emb is None:
            raise RuntimeError("Embree 4 packet backend unavailable (see available())")
        if not isinstance(meshes, (list, tuple)):
            raise TypeError("meshes must be a list of (vertices, faces) tuples")
        buffers = []
        for k, item in enumerate(meshes):
            if not (isinstance(item, (list, tuple)) and len(item) == 2):
                raise TypeError(f"meshes[{k}] must be a (vertices, faces) tuple")
            vertices, faces = (np.asarray(a) for a in item)
            if vertices.dtype != np.float32:
                raise TypeError(f"meshes[{k}] vertices must be float32, got {vertices.dtype}")
            if faces.dtype != np.int32:
                raise TypeError(f"meshes[{k}] faces must be int32, got {faces.dtype}")
            if vertices.ndim != 2 or vertices.shape[1] != 3 or vertices.shape[0] == 0:
                raise ValueError(f"meshes[{k}] vertices must have shape (V>0, 3), got {vertices.shape}")
            if faces.ndim != 2 or faces.shape[1] != 3 or faces.shape[0] == 0:
                raise ValueError(f"meshes[{k}] faces must have shape (F>0, 3), got {faces.shape}")
            if not np.isfinite(vertices).all():
                raise ValueError(f"meshes[{k}] vertices must be finite")
            if faces.min() < 0 or faces.max() >= vertices.shape[0]:
                raise ValueError(f"meshes[{k}] face indices must lie in [0, {vertices.shape[0]})")
            vbuf = np.zeros((vertices.shape[0], 4), dtype=np.float32)
            vbuf[:, :3] = vertices
            fbuf = np.ascontiguousarray(faces.astype(np.uint32))
            buffers.append((vbuf, fbuf))

        lib = emb.lib
        self._emb = emb
        self._buffers = buffers  # Embree reads these shared buffers until the scene is released
        self._scene = None
        scene = lib.rtcNewScene(emb.device)
        if not scene:
            emb.check("rtcNewScene")
            raise RuntimeError("rtcNewScene failed")
        self._scene = scene
        lib.rtcSetSceneFlags(scene, _RTC_SCENE_FLAG_ROBUST if robust else 0)
        for k, (vbuf, fbuf) in enumerate(buffers):
            geom = lib.rtcNewGeometry(emb.device, _RTC_GEOMETRY_TYPE_TRIANGLE)
            emb.check("rtcNewGeometry")
            lib.rtcSetSharedGeometryBuffer(
                geom, _RTC_BUFFER_TYPE_VERTEX, 0, _RTC_FORMAT_FLOAT3,
                vbuf.ctypes.data, 0, 16, vbuf.shape[0],
            )
            lib.rtcSetSharedGeometryBuffer(
                geom, _RTC_BUFFER_TYPE_INDEX, 0, _RTC_FORMAT_UINT3,
                fbuf.ctypes.data, 0, 12, fbuf.shape[0],
            )
            lib.rtcCommitGeometry(geom)
            gid = lib.rtcAttachGeometry(scene, geom)
            lib.rtcReleaseGeometry(geom)
            emb.check(f"building geometry {k}")
            if gid != k:
                raise RuntimeError(f"Embree gave geomID {gid} to mesh {k}")
        lib.rtcCommitScene(scene)
        emb.check("rtcCommitScene")
        self.n_meshes = len(buffers)

    def _handle(self):
        if self._scene is None:
            raise RuntimeError("PacketScene is closed")
        return np.uint64(self._scene)

    def intersect(self, origins, directions, tfar=None, *, tile_width=None, threads=1, coherent=True,
                  null_origin=None, shift=None, geometric_normals=True):
        """Closest hit of each ray (``rtcIntersect16``).

        Parameters
        ----------
        origins, directions : (n, 3) float32, C-contiguous
            Ray origins and directions (any non-zero length; ``t`` is in units of the
            direction's length), finite.
        tfar : (n,) float32 or None
            Upper bound of the ray parameter, >= 0 (inf allowed); None means inf.
            ``tnear`` is always 0.
        tile_width : int or None
            If given, the rays are a row-major image of that width (``n % tile_width ==
            0``) and are cast as 4x4 pixel tiles, one 16-wide packet each (edge tiles
            partially active).  If None, consecutive groups of 16 rays form a packet.
        threads : int
            Number of threads sharing the packets (the GIL is released).
        coherent : bool
            ``RTC_RAY_QUERY_FLAG_COHERENT`` (True, the fast choice for camera-like
            packets) or the incoherent flag.
        null_origin : (3,) float32 or None
            None: the arrays above, every value checked first (a ValueError names the
            first kind of bad value). Given: the tracer's rays as it makes them, float32 or
            float64 (rounded to float32 as ``astype`` rounds), origins ``(n, 3)`` or one
            shared ``(1, 3)`` row; their values are not checked in a pass of their own:
            each degenerate ray (non-finite or zero direction, non-finite origin, ``tfar <=
            0`` or NaN) is packed as a null ray from this point (outside the scene), so it
            reports a miss. What ``raylab.trace.rays.pack_rays`` then a strict call would
            give, without the conversion and validation passes over the batch.
        shift : (3,) float64 or None
            With ``null_origin`` only: subtracted from every origin (in float64) before it is
            rounded, the traced frame of ``raylab.trace.rebase`` (None: 0).
        geometric_normals : bool
            False: ``ng`` is not unpacked (the tracer computes its own face normals) and
            None is returned in its place.

        Returns
        -------
        t : (n,) float32 — hit distance, ``inf`` on a miss.
        prim, geom : (n,) int32 — primID and geomID, -1 on a miss.
        u, v : (n,) float32 — barycentrics, ``p = (1 - u - v) v0 + u v1 + v v2``; 0 on a miss.
        ng : (n, 3) float32 — Embree's unnormalised geometric normal; 0 on a miss (None
            with ``geometric_normals=False``).

        Raises
        ------
        TypeError, ValueError
            On any malformed argument, before Embree is called.

        Notes
        -----
        Hits are identical to embreex ``EmbreeScene(robust=True).run(..., output=1)``:
        same primID/geomID and the same float32 ``tfar`` (bit for bit) on every ray.
        Packets break exact ties (a ray through an edge or vertex shared by several
        triangles) differently from embreex's one-ray traversal, so every hit with
        ``min(u, v, 1 - u - v) <= 2**-16`` is cast again alone with ``rtcIntersect1``
        (a few tens of rays per million on the benchmark scenes).  Ties away from edges
        (duplicate or overlapping coplanar faces) may still report the other face, at
        the same ``t``.

        References
        ----------
        Embree 4 API, ``rtcIntersect16``, ``RTCRayHit16``, ``RTCIntersectArguments``.
        """
        scene = self._handle()
        o, ostep, d, tf, has_tfar, width, null, shift, sanitise = _check_rays(
            origins, directions, tfar, tile_width, threads, null_origin, shift)
        n = d.shape[0]
        t = np.empty(n, dtype=np.float32)
        prim = np.empty(n, dtype=np.int32)
        geom = np.empty(n, dtype=np.int32)
        u = np.empty(n, dtype=np.float32)
        v = np.empty(n, dtype=np.float32)
        ng = np.empty((n if geometric_normals else 1, 3), dtype=np.float32)
        flags = _RTC_RAY_QUERY_FLAG_COHERENT if coherent else _RTC_RAY_QUERY_FLAG_INCOHERENT
        fns = (self._emb.intersect16, self._emb.intersect1)
        _run_chunks(
            _intersect_kernel, fns, scene, flags, _packet_count(n, width),
            int(threads), width, (o, ostep, d, tf, has_tfar, null, shift, sanitise, t, prim, geom, u, v, ng,
                                  bool(geometric_normals)),
        )
        return t, prim, geom, u, v, (ng if geometric_normals else None)

    def occluded(self, origins, directions, tfar=None, *, tile_width=None, threads=1, coherent=True,
                 null_origin=None, shift=None):
        """Whether anything lies on each ray segment ``(0, tfar)`` (``rtcOccluded16``).

        Parameters
        ----------
        origins, directions, tfar, tile_width, threads, null_origin, shift
            As in ``intersect``.
        coherent : bool
            ``RTC_RAY_QUERY_FLAG_COHERENT`` (True: fastest for shadow rays from hits kept
            in image order) or the incoherent flag (False: 2x faster than coherent on
            scattered rays).  See the module docstring for the figures.

        Returns
        -------
        (n,) bool — True where the ray is occluded (embreex ``run(query="OCCLUDED")``
        returns 0 there and -1 where the ray is free).

        Raises
        ------
        TypeError, ValueError
            On any malformed argument, before Embree is called.

        References
        ----------
        Embree 4 API, ``rtcOccluded16``, ``RTCRay16``, ``RTCOccludedArguments``.
        """
        scene = self._handle()
        o, ostep, d, tf, has_tfar, width, null, shift, sanitise = _check_rays(
            origins, directions, tfar, tile_width, threads, null_origin, shift)
        n = d.shape[0]
        hit = np.empty(n, dtype=np.bool_)
        flags = _RTC_RAY_QUERY_FLAG_COHERENT if coherent else _RTC_RAY_QUERY_FLAG_INCOHERENT
        _run_chunks(
            _occluded_kernel, (self._emb.occluded16,), scene, flags, _packet_count(n, width),
            int(threads), width, (o, ostep, d, tf, has_tfar, null, shift, sanitise, hit),
        )
        return hit

    def occlusion_entry(self):
        """``(rtcOccluded16, scene handle, coherent query flags)`` for compiled callers that pack
        their own packets (:func:`occlude_packet`); valid while this scene is open."""
        return self._emb.occluded16, self._handle(), _RTC_RAY_QUERY_FLAG_COHERENT

    def close(self) -> None:
        """Release the Embree scene (idempotent); the buffers are dropped afterwards."""
        scene = getattr(self, "_scene", None)
        if scene is not None:
            self._scene = None
            self._emb.lib.rtcReleaseScene(scene)
        self._buffers = []

    def __del__(self):
        try:
            self.close()
        except Exception:  # noqa: BLE001 - never raise from a finaliser
            pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


class PacketBackend:
    """The ``packets`` backend (``raylab.trace.backend.Backend``) on a :class:`PacketScene` (of
    meshes in the traced frame): the tracer's batches as they come (float32 or float64, one
    shared origin or one per ray, world coordinates), each lane moved to the traced frame (less
    ``shift``), rounded and, if degenerate, made the null ray from ``null_origin`` as it is
    packed."""

    name = "packets"
    float32_copies = False  # rays() passes the arrays on: a recording needs its own float32 copies

    def __init__(self, meshes, *, threads: int, null_origin: np.ndarray, shift: np.ndarray):
        self._scene = PacketScene(meshes, robust=True)
        self.threads = threads
        self.null_origin = null_origin
        self.shift = shift

    def rays(self, origins, directions, tfar):
        """The arrays as given (no pass over them: the packing converts and checks each lane)."""
        return tracer_rays(origins, directions, tfar)

    def intersect(self, rays, *, tile_width=None, threads=None, coherent=True, recorded=False):
        t, prim, geom, u, v, _ = self._scene.intersect(
            *rays, tile_width=tile_width, threads=threads or self.threads, coherent=coherent,
            null_origin=self.null_origin, shift=None if recorded else self.shift,
            geometric_normals=False)  # the tracer takes its own face normals
        return t, prim, geom, u, v

    def occluded(self, rays, *, threads=None, coherent=True, recorded=False):
        return self._scene.occluded(*rays, threads=threads or self.threads, coherent=coherent,
                                    null_origin=self.null_origin, shift=None if recorded else self.shift)

    def occlusion_entry(self):
        """:meth:`PacketScene.occlusion_entry`, this backend's null origin (``ray_or_null``) and
        shift (the traced frame: :func:`pack_lane` subtracts it)."""
        return (*self._scene.occlusion_entry(), self.null_origin, self.shift)

    def close(self) -> None:
        self._scene.close()
