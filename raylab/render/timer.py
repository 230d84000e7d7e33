"""The stage timer: exclusive seconds per stage and thread, numba's one-time costs booked apart.

A frame reports where its time went (``Render.stats["seconds"]``), stage by stage, adding up
to the frame. Two things make that hard and are handled here: nested stages (time in an inner
stage is not counted in the outer one) and numba's one-time costs, measured per thread:

A compiled kernel is loaded from numba's on-disk cache (or compiled) the first time a process
calls it with a new signature, inside whatever stage happens to call it first; numba's thread
pool starts on first use. Both are costs of the process, not of the stage: the renderer books
them to a stage of their own, ``KERNEL_LOAD``, so that a process's first
frame shows the stage times of a warm one plus one line for what it paid once.

Kernel loads are measured, not listed: numba's ``numba:compiler_lock`` event starts before the
compiler's lock is requested and ends when it is released, so it covers loading a cached kernel,
compiling one, and waiting while another thread does (time that thread loses to the load too).
Every kernel and signature is caught, whichever frame first needs it (a float32 variant's, say);
calls of kernels already loaded never take the lock and cost nothing here.
"""

from __future__ import annotations

import threading
import time
from contextlib import contextmanager

from raylab.jit import when_numba_imported

__all__ = ["KERNEL_LOAD", "SHADING_AND_SHADOW", "StageTimer", "compiler_clock", "compiler_seconds", "install",
           "stage_order"]

#: The stage numba's one-time costs are booked to: loading or compiling a kernel signature the
#: process has not used yet, starting numba's thread pool.
KERNEL_LOAD = "kernel_load"

#: The stage of the fused band pipeline's one compiled call (``raylab.render.fused``): it lights
#: a block of hits and casts their shadow rays in one pass, so the time of the two cannot be told
#: apart; an unfused frame books them as ``shading`` and ``shadow`` (docs/results.md).
SHADING_AND_SHADOW = "shading+shadow"

_local = threading.local()  # per thread: depth (nested lock acquisitions), since, clock
_install_lock = threading.Lock()
_installed = False


class _CompilerClock:
    """Seconds each thread spends between its outermost compiler-lock start and end events
    (a ``numba.core.event.Listener``: :func:`install` makes it one, once numba is imported)."""

    def on_start(self, ev):
        depth = getattr(_local, "depth", 0)
        if depth == 0:
            _local.since = time.perf_counter()
        _local.depth = depth + 1

    def on_end(self, ev):
        depth = getattr(_local, "depth", 0)
        if depth == 0:  # the start came before install(): nothing to add
            return
        _local.depth = depth - 1
        if depth == 1:
            compiler_clock()[0] += time.perf_counter() - _local.since


def install() -> None:
    """Start measuring numba's compiler, process-wide (once; later calls do nothing). numba must
    be imported: :mod:`raylab.jit` calls this as soon as it is."""
    global _installed
    with _install_lock:
        if not _installed:
            from numba.core import event

            listener = type("CompilerClock", (_CompilerClock, event.Listener), {})
            event.register("numba:compiler_lock", listener())
            _installed = True


def compiler_clock() -> list:
    """The calling thread's clock, ``[seconds]``: what it has spent in numba's compiler since
    :func:`install` (grows only). A per-thread timer keeps it and reads ``[0]`` cheaply."""
    try:
        return _local.clock
    except AttributeError:
        _local.clock = [0.0]
        return _local.clock


def compiler_seconds() -> float:
    """Seconds the calling thread has spent in numba's compiler since :func:`install` (grows only)."""
    return compiler_clock()[0]


class StageTimer:
    """Exclusive seconds per stage on one thread: time spent in a nested stage is not counted in the
    outer one, and time spent in numba's compiler (:func:`compiler_clock`) is booked to
    ``KERNEL_LOAD``, whether it falls in a stage or between stages, never to the stage around it.
    Time between stages is not booked (the frame's "other"). One timer per thread: the compiler
    clock it reads is the calling thread's."""

    def __init__(self):
        self.seconds: dict[str, float] = {}
        self._stack: list[str] = []
        self._since = time.perf_counter()  # the last mark
        self._clock = compiler_clock()  # this thread's
        self._compiler = self._clock[0]

    def _mark(self):
        """Book the time since the last mark: numba's compiler seconds to KERNEL_LOAD, the rest to
        the running stage (none between stages)."""
        now, compiler = time.perf_counter(), self._clock[0]
        loading = compiler - self._compiler
        if self._stack:
            self.seconds[self._stack[-1]] = self.seconds.get(self._stack[-1], 0.0) + (now - self._since - loading)
        if loading:
            self.seconds[KERNEL_LOAD] = self.seconds.get(KERNEL_LOAD, 0.0) + loading
        self._since, self._compiler = now, compiler

    @contextmanager
    def __call__(self, stage):
        self._mark()
        self._stack.append(stage)
        try:
            yield
        finally:
            self._mark()
            self._stack.pop()

    @contextmanager
    def lent(self):
        """Other timers time this thread meanwhile (the band contexts): what they book is not
        booked here again."""
        self._mark()
        try:
            yield
        finally:
            self._since, self._compiler = time.perf_counter(), self._clock[0]


def stage_order(seconds):
    """Stage seconds with ``KERNEL_LOAD`` last and always present (0.0 when nothing was loaded)."""
    out = {stage: value for stage, value in seconds.items() if stage != KERNEL_LOAD}
    out[KERNEL_LOAD] = seconds.get(KERNEL_LOAD, 0.0)
    return out


when_numba_imported(install)  # numba's compiler time is measured from numba's import on
