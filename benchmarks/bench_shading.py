"""OpenGL light terms: numpy ``light_terms`` against the compiled ``light_terms_compiled``.

Run: ``python benchmarks/bench_shading.py`` (prints a table; nothing is written);
``python benchmarks/bench_shading.py --models`` instead times each specular model's kernel
against Blinn-Phong's (:func:`models_main`: one thread, interleaved rounds, ns per point and light);
``python benchmarks/bench_shading.py --pow`` times the kernels' float32 power
(``raylab.fastpow``) against libm's ``powf`` in the same compiled loop, and says whether the loop
is vectorised (:func:`pow_main`).

Workload: 512 x 512 = 262,144 float32 hit points on a unit sphere seen from +z (normals
the sphere's, ``wo = (0, 0, 1)`` broadcast as the renderer passes it without a local
viewer), two lights: a point light (``kc, kl, kq = 1, 0.1, 0.01``) and a spot (cutoff 30°,
exponent 8), Blinn-Phong with shininess 32, OpenGL attenuation and spot. Per light the
work is the renderer's: the ambient term and the diffuse + specular sum (numpy:
``light_terms`` then ``dif + spe``). Median of 5 timed runs after one warm-up; the compiled
kernel at 1 and 2 numba threads (numpy is single-threaded).

Figures (2 cores shared with other sessions' jobs; three runs on a quiet machine, ms per
frame for both lights, i.e. 524,288 point-light evaluations):

    numpy light_terms (+ dif + spe), 1 thread    207 - 225 ms
    compiled, 1 thread                           27.8 - 28.4 ms    7.4 - 7.9x numpy
    compiled, 2 threads                          15.4 - 16.8 ms    12.8 - 14.5x numpy
                                                                   (1.65 - 1.83x one thread)
    max |compiled - numpy|  ambient 0, direct 2.4e-07 (float32)

With another job on one core the 2-thread figure falls to ~1x one thread: rerun when
quiet. Per point and light on one thread: ~25 ns for a point light without specular,
~50 ns with Blinn-Phong and a spot (the two normalisations, their six divisions, and
``powf`` dominate; the kernel skips ``pow`` where its value is unused, the lobes where
their colour is 0, and everything where ``att·spot = 0``).

Compile: ~1.7 s per dtype on the first call ever (float32 and float64 are compiled
separately, lazily); later processes load the kernel from numba's disk cache (~0.2 s,
most of it numba's thread pool start).
"""

from __future__ import annotations

import statistics
import sys
import time

import numba
import numpy as np

from raylab.shading.kernels import light_terms_compiled
from raylab.shading.opengl import GLLight, GLMaterial, light_terms

SIDE = 512
REPEATS = 5


def _workload():
    """Points and normals of a unit sphere seen from +z on a SIDE x SIDE grid, float32."""
    u = (np.arange(SIDE) + 0.5) / SIDE * 2 - 1
    x, y = np.meshgrid(u, u)
    r2 = np.minimum(x * x + y * y, 1.0)
    p = np.stack([x, y, np.sqrt(1.0 - r2)], axis=-1).reshape(-1, 3)
    n = p / np.linalg.norm(p, axis=1, keepdims=True)
    p, n = p.astype(np.float32), n.astype(np.float32)
    wo = np.broadcast_to(np.asarray((0.0, 0.0, 1.0), np.float32), p.shape)
    lights = (
        GLLight(position=(2.0, 2.0, 3.0, 1.0), constant_attenuation=1.0, linear_attenuation=0.1,
                quadratic_attenuation=0.01, ambient=(0.1, 0.1, 0.1, 1.0)),
        GLLight(position=(-1.0, 0.5, 3.0, 1.0), spot_direction=(1.0, -0.5, -3.0), spot_cutoff_deg=30.0,
                spot_exponent=8.0, diffuse=(1.0, 0.9, 0.8, 1.0), specular=(1.0, 1.0, 1.0, 1.0)),
    )
    material = GLMaterial(diffuse=(0.8, 0.3, 0.2, 1.0), specular=(0.5, 0.5, 0.5, 1.0), shininess=32.0)
    return p, n, wo, lights, material


def _numpy_frame(p, n, wo, lights, material):
    out = []
    for light in lights:
        amb, dif, spe = light_terms(p, n, wo, light, material)
        out.append((amb, dif + spe))
    return out


def _compiled_frame(p, n, wo, lights, material):
    return [light_terms_compiled(p, n, wo, light, material) for light in lights]


def _median_ms(frame, *args) -> float:
    frame(*args)  # warm-up (and compile / cache load)
    times = []
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        frame(*args)
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times)


def main() -> None:
    args = _workload()
    t0 = time.perf_counter()
    _compiled_frame(*args)
    first = time.perf_counter() - t0
    ref = _numpy_frame(*args)
    got = _compiled_frame(*args)
    diff_amb = max(float(np.abs(g[0] - r[0]).max()) for g, r in zip(got, ref))
    diff_direct = max(float(np.abs(g[1] - r[1]).max()) for g, r in zip(got, ref))

    t_numpy = _median_ms(_numpy_frame, *args)
    threads = {}
    for k in (1, 2):
        if k > numba.config.NUMBA_NUM_THREADS:
            continue
        numba.set_num_threads(k)
        threads[k] = _median_ms(_compiled_frame, *args)
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)

    print(f"{SIDE}x{SIDE} = {SIDE * SIDE:,} float32 points, {len(args[3])} lights (point + spot), "
          f"median of {REPEATS}")
    print(f"first compiled call (compile or cache load): {first:.2f} s")
    print(f"numpy light_terms, 1 thread     {t_numpy:8.1f} ms")
    for k, t in threads.items():
        extra = f" ({threads[1] / t:.2f}x one thread)" if k > 1 and 1 in threads else ""
        print(f"compiled, {k} thread{'s' if k > 1 else ' '}             {t:8.1f} ms  {t_numpy / t:6.1f}x numpy{extra}")
    print(f"max |compiled - numpy|  ambient {diff_amb:.2g}, direct {diff_direct:.2g}")


#: Rounds of :func:`models_main`: each round times every model once, in turn (interleaved, so a
#: busy spell of the machine lands on all of them).
MODEL_ROUNDS = 15


def models_main() -> None:
    """Each specular model's compiled light terms against Blinn-Phong's, on one thread.

    The workload's points, lights and material (Blinn-Phong and the normalised models with
    shininess 32; GGX with the roughness of that exponent, ``α = √(2/34) = 0.243``, and a
    dielectric index 1.5, so its Fresnel factor, ``D`` and ``G2`` are all evaluated), after a
    warm-up; the median of :data:`MODEL_ROUNDS` interleaved rounds, its ratio to Blinn-Phong's
    median and the ratios' range over the rounds (each round's time over that round's
    Blinn-Phong time).
    """
    from dataclasses import replace

    from raylab.shading.specular import SPECULAR

    p, n, wo, lights, material = _workload()
    material = replace(material, ior=1.5)
    numba.set_num_threads(1)
    names = SPECULAR.names
    frames = {name: (lambda name=name: [light_terms_compiled(p, n, wo, light, material, specular_method=name)
                                        for light in lights]) for name in names}
    for frame in frames.values():
        frame()
    times = {name: [] for name in names}
    for _ in range(MODEL_ROUNDS):
        for name, frame in frames.items():
            t0 = time.perf_counter()
            frame()
            times[name].append(time.perf_counter() - t0)
    evaluations = p.shape[0] * len(lights)
    base = statistics.median(times["blinn-phong"])
    print(f"{SIDE}x{SIDE} float32 points x {len(lights)} lights, 1 thread, median of {MODEL_ROUNDS} interleaved rounds")
    for name in names:
        median = statistics.median(times[name])
        per_round = sorted(t / b for t, b in zip(times[name], times["blinn-phong"]))
        print(f"{name:32s} {1e3 * median:7.2f} ms  {1e9 * median / evaluations:6.1f} ns/point/light  "
              f"{median / base:5.2f}x blinn-phong (rounds {per_round[0]:.2f}-{per_round[-1]:.2f})")


#: Rounds of :func:`pow_main` (interleaved: each round times both loops).
POW_ROUNDS = 21


def pow_main() -> None:
    """``raylab.fastpow.pow_float32`` against libm's ``powf`` (numba's ``x ** n`` of float32), each
    in the same compiled loop over 2^20 float32 bases in [0, 1] and the exponents 4, 32 and 128,
    one thread; medians and minima of :data:`POW_ROUNDS` interleaved rounds, ns per element; and
    the packed (SIMD) and scalar fused multiply-adds in the fast loop's machine code (a loop LLVM
    did not vectorise has scalar ``vfmadd...sd`` only)."""
    import re

    from raylab.fastpow import pow_float32
    from raylab.jit import njit

    @njit(nogil=True, error_model="numpy")
    def fast_loop(x, n, out):
        for i in range(x.shape[0]):
            out[i] = pow_float32(x[i], n)

    @njit(nogil=True, error_model="numpy")
    def libm_loop(x, n, out):
        for i in range(x.shape[0]):
            out[i] = x[i] ** n

    x = np.random.default_rng(0).uniform(0.0, 1.0, 1 << 20).astype(np.float32)
    out = np.empty_like(x)
    exponents = [np.float32(e) for e in (4.0, 32.0, 128.0)]
    loops = {"fastpow": fast_loop, "libm powf": libm_loop}
    for loop in loops.values():
        loop(x, exponents[0], out)
    times = {(name, float(e)): [] for name in loops for e in exponents}
    for _ in range(POW_ROUNDS):
        for e in exponents:
            for name, loop in loops.items():
                t0 = time.perf_counter()
                loop(x, e, out)
                times[name, float(e)].append(time.perf_counter() - t0)
    print(f"{x.size:,} float32 bases in [0, 1], 1 thread, {POW_ROUNDS} interleaved rounds: ns per element, median (min)")
    for e in exponents:
        row = {name: times[name, float(e)] for name in loops}
        cells = "  ".join(f"{name} {1e9 * statistics.median(t) / x.size:5.2f} ({1e9 * min(t) / x.size:5.2f})"
                          for name, t in row.items())
        ratio = statistics.median(a / b for a, b in zip(row["fastpow"], row["libm powf"]))
        print(f"n = {float(e):5g}:  {cells}  fastpow / powf {ratio:.2f} (median per round)")
    asm = fast_loop.inspect_asm(fast_loop.signatures[0])
    packed = len(re.findall(r"vfmadd\w*p[sd]\s", asm))
    scalar = len(re.findall(r"vfmadd\w*s[sd]\s", asm))
    widths = {w: asm.count(f"%{w}mm") for w in ("x", "y", "z")}
    print(f"fast loop machine code: {packed} packed and {scalar} scalar FMAs (the scalar ones: the remainder loop); "
          f"registers used: xmm {widths['x']}, ymm {widths['y']}, zmm {widths['z']}")


if __name__ == "__main__":
    if "--models" in sys.argv[1:]:
        models_main()
    elif "--pow" in sys.argv[1:]:
        pow_main()
    else:
        main()
