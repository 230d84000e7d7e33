"""Numba's one-time costs, measured per thread, so that a frame can book them apart from its stages.

A compiled kernel is loaded from numba's on-disk cache (or compiled) the first time a process
calls it with a new signature, inside whatever stage happens to call it first; numba's thread
pool starts on first use. Both are costs of the process, not of the stage: the renderer books
them to a stage of their own, ``kernel_load`` (``raylab.render``), so that a process's first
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

import numba
from numba.core import event

__all__ = ["compiler_clock", "compiler_seconds", "install", "start_threads", "threads_started"]

_local = threading.local()  # per thread: depth (nested lock acquisitions), since, clock
_install_lock = threading.Lock()
_installed = False
_threads_started = False


class _CompilerClock(event.Listener):
    """Seconds each thread spends between its outermost compiler-lock start and end events."""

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
    """Start measuring numba's compiler, process-wide (once; later calls do nothing)."""
    global _installed
    with _install_lock:
        if not _installed:
            event.register("numba:compiler_lock", _CompilerClock())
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


def threads_started() -> bool:
    """Whether :func:`start_threads` has run in this process."""
    return _threads_started


def start_threads() -> None:
    """Start numba's thread pool (its threading layer loads on first use); the caller times it."""
    global _threads_started
    numba.get_num_threads()  # launches the pool if nothing has yet
    _threads_started = True
