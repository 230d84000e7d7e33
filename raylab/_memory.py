"""Keep freed memory for reuse (glibc), so a frame's arrays do not page-fault in every band.

A frame allocates and frees its per-band arrays (hit records, shading temporaries) band
after band: about 120 MB per 1024x1024 frame of benchmark scene (a). glibc serves each
allocation above ``M_MMAP_THRESHOLD`` (128 KiB by default, adapted up to 32 MiB) with a fresh
``mmap`` and gives the pages back to the kernel on ``free``, and trims the heap top above
``M_TRIM_THRESHOLD``. So every frame faulted its memory in again: about 31,000 minor page
faults and 40-80 ms of system time in a 0.17-0.23 s frame (measured on this 2-core machine; two
threads fault in the same address space and slow each other). With both thresholds raised, freed
blocks are reused: 0 faults per frame, and the 1024x1024 frame about 25% faster on two threads.

The price: memory a frame freed stays in the process (for the next frame) instead of going
back to the system, so the resident size stays at the peak of the largest frame. The setting
is process-wide; :func:`raylab.render.render` applies it once, unless
``raylab.render.KEEP_FREED_MEMORY`` is set to False first. Other C libraries: nothing happens.

References
----------
glibc manual, "Malloc Tunable Parameters" (``mallopt``, ``M_MMAP_THRESHOLD``, ``M_TRIM_THRESHOLD``).
"""

from __future__ import annotations

import ctypes
import ctypes.util
import threading

__all__ = ["keep_freed_memory"]

_M_TRIM_THRESHOLD = -1  # glibc <malloc.h>
_M_MMAP_THRESHOLD = -3
#: Allocations below this come from the heap (and are reused once freed): glibc's largest
#: accepted value on 64-bit systems (``HEAP_MAX_SIZE / 2``), above every band array (a band of
#: 2^17 hits holds 3 MiB per (n, 3) float64 array). A frame's own image above it (95 MiB at
#: 3840x2160) is still mapped afresh, once per frame (about 300 faults).
MMAP_THRESHOLD = 32 << 20
#: Free memory at the top of the heap kept for reuse instead of being returned to the system.
TRIM_THRESHOLD = 1 << 30

_lock = threading.Lock()
_applied: bool | None = None


def keep_freed_memory() -> bool:
    """Raise glibc's mmap and trim thresholds once per process; True if glibc took them."""
    global _applied
    with _lock:
        if _applied is None:
            _applied = _set_thresholds()
        return _applied


def _set_thresholds() -> bool:
    name = ctypes.util.find_library("c")
    try:
        libc = ctypes.CDLL(name)
        mallopt = libc.mallopt
        libc.gnu_get_libc_version  # glibc only: musl and others have no such tunables
    except (OSError, AttributeError, TypeError):
        return False
    mallopt.argtypes = (ctypes.c_int, ctypes.c_int)
    mallopt.restype = ctypes.c_int
    return bool(mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD)) and bool(mallopt(_M_TRIM_THRESHOLD, TRIM_THRESHOLD))
