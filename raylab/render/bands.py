"""Bands: a frame cut into bands of pixel rows, and the bands run on the calling thread or in parallel.

A band is the unit of work: its rays are cast, shaded and written into the image's rows, with
its own counters and timer (``Frame.for_band``). On one worker the bands run one after the
other, each ray batch on the tracer's threads; on several, each worker pulls the next band in
turn and casts its batches on its own thread (numpy and the kernels release the GIL, Embree runs
per band), the calling thread being one of the workers.

The constants below trade the even spread of work (more bands) against each band's fixed cost
(fewer bands); their measured effect is in benchmarks/README.md.
"""

from __future__ import annotations

import itertools
import time

from raylab import runtime

__all__ = ["BANDS_PER_WORKER", "MIN_BAND_RAYS", "TRANSMISSION_BANDS_PER_WORKER", "band_slices", "run_bands"]

#: Bands per worker thread when the band height is automatic: enough to even out bands that
#: see more of the scene than others.
BANDS_PER_WORKER = 4

#: The same when the frame transmits light (blend, Snell, Fresnel): each band then pays its
#: transmission levels' per-call work, down to the last few rays, so fewer bands win.
TRANSMISSION_BANDS_PER_WORKER = 2

#: Fewest rays in a band when the band height is automatic: a band's Python work holds the GIL,
#: and two workers on tiny bands wait on each other's.
MIN_BAND_RAYS = 16384


def band_slices(camera, band_rows, workers, transmits):
    """The bands of rows of a frame: ``band_rows`` each (``0``: automatic, at least
    ``BANDS_PER_WORKER`` (or ``TRANSMISSION_BANDS_PER_WORKER``) bands per worker, none under
    ``MIN_BAND_RAYS`` rays), a multiple of 4 (whole 4x4 packet tiles)."""
    band = band_rows or (1 << 17) // (camera.width * camera.spp)
    if workers > 1 and not band_rows:
        per_worker = TRANSMISSION_BANDS_PER_WORKER if transmits else BANDS_PER_WORKER
        band = min(band, -(-camera.height // (per_worker * workers)))
        band = max(band, -(-MIN_BAND_RAYS // (camera.width * camera.spp)))  # but none too small
    band = max(4, band - band % 4)  # whole 4x4 packet tiles
    return [slice(row, min(row + band, camera.height)) for row in range(0, camera.height, band)]


def run_bands(frame, bands, run, *, workers, small):
    """Run ``run(rows, band_frame)`` over ``bands``; returns ``(contexts, critical, band_workers)``:
    every band context (to merge), those on the frame's critical path (their stage seconds add
    up to the band phase), and how many ran at once.

    ``small``: too small to share (the kernels' and the packets' thread launches would cost more
    than they save): bands one after the other, numba on one thread.
    """
    band_workers = 1 if (small or len(bands) == 1) else workers
    if small:
        with runtime.numba_threads(1):
            contexts = [run(rows, frame.for_band()) for rows in bands]
        return contexts, contexts, band_workers  # one after the other: all on the critical path
    if workers == 1 or len(bands) == 1:
        ctx = frame.for_band(ray_threads=None)
        for rows in bands:
            run(rows, ctx)
        return [ctx], [ctx], band_workers
    tasks = itertools.count()  # next() is atomic under the GIL

    def work():
        """Bands pulled in turn, on one kernel thread (numba's count is per thread), into one band
        context; the calling thread is a worker too (one submit per other worker, not one per band)."""
        with runtime.numba_threads(1):
            ctx = frame.for_band()
            for k in tasks:
                if k >= len(bands):
                    break
                run(bands[k], ctx)
        ctx.finished = time.perf_counter()
        return ctx

    futures = [runtime.thread_pool("band", workers - 1).submit(work) for _ in range(workers - 1)]
    try:
        contexts = [work()]
    finally:
        contexts += [f.result() for f in futures]  # never return while a worker still writes
    return contexts, [max(contexts, key=lambda c: c.finished)], band_workers  # the band phase ends with it
