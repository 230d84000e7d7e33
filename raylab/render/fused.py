"""The fused band pipeline: a band's Phong hits lit, shadowed and summed in one compiled call.

After the primary cast of a band, the unfused path (:func:`raylab.render.surfaces.shade_compiled`)
groups the hits by object and side, computes their Phong normals into an array, lights them
(``lighting_compiled_groups``: base, each light's direct term, where it can light: per-hit
arrays), then casts each light's shadow rays and sums. Here (:func:`shade_fused`) one compiled
call per band does it block by block (``BLOCK`` hits), run by run of hits of one object side:
a run's points and viewer directions (``kernels.gather_run``) and interpolated normals
(:func:`raylab.trace.hits.phong_normal`) go into the lighting kernels' structure-of-arrays
scratch, then every light's passes run on it (``kernels.light_run``, with that side's material,
model codes and normal sign from ``lighting_tables``, built once per frame setup): the very
functions the lighting kernel calls, so there is one statement of each model and of its
execution. Then each light's shadow rays for the block's lit hits
(:func:`raylab.render.shadows.shadow_ray`), packed straight into 16-wide packets
(``raylab.trace.packets.pack_lane``) and cast with ``rtcOccluded16`` from inside the compiled
code (``occlude_packet``); then the block's colours (``raylab.shading.kernels.shadowed_sum_row``).
No normals, base, direct, lit, ray or visibility array per hit exists between the steps.

Where every object is Phong-shaded the hits are not even grouped: a block of hits in ray order
is cut into runs of one object side (scene (a): a few runs per image row). Otherwise the hits are
grouped as today (``surfaces.shade_grouped``) and the Phong groups' rows go to the same call;
flat and Gouraud hits keep their per-face and per-vertex caches, their shadowed sums fused as in
the first step (:func:`shadowed_colour_fused`: the lit terms given, shadow rays built, cast and
summed in one call).

The arithmetic is the unfused path's, operation for operation (the same normals, the same
points rounded to the shading dtype, the same light passes in the same order, the same rays
rounded to float32, occlusion a yes/no answer that does not depend on a ray's packet mates, the
same sum): the image and the counters are identical, bit for bit (tested on every benchmark
scene and reference render). Where the fused call shades every hit of a band
(:func:`takes_raw_hits`: every object Phong, ...), the refinement joins it too: the band asks the
tracer for Embree's answers unrefined (``Tracer.intersect(refined=False)``; the depth, object
ids and background read only those) and the call refines each block's hits itself
(:func:`raylab.trace.hits.hit_point`, the statement ``refine`` runs), so no refined hit record
exists either. Stage times: a fused band's shadow rays and refinement are timed in ``shading``
(one call does them all).

What it covers (:func:`covers`, decided once per frame by :class:`raylab.render.frame.Frame`):
the ``packets`` backend, compiled kernels, positional lights, opaque scenes (no transparent
occluder to walk through), no exact spheres (they are not Embree's), the rays not recorded, and
bands cast on one thread (the bands themselves run in parallel); the shading step
(:func:`covers_shading`) also needs shadow rays from the hits (``render.shadow_origin = "hit"``).
Everything else takes the unfused path, which stays the reference.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from raylab.jit import njit
from raylab.numerics import JIT, JIT_PART
from raylab.render import shadows, surfaces
from raylab.render.timer import SHADING_AND_SHADOW
from raylab.shading import kernels
from raylab.shading.kernels import LightingGroup
from raylab.trace import OFFSET_GAMMA
from raylab.trace import hits as trace_hits
from raylab.trace import packets
from raylab.trace.hits import hit_point, phong_normal
from raylab.trace.rebase import shift_error

__all__ = ["BLOCK", "FINGERPRINT", "SHADING", "FusedLights", "FusedShading", "covers", "covers_shading", "fused_lights",
           "fused_shading", "shade_fused", "shadowed_colour_fused", "takes_raw_hits"]

#: Hits per block: each light's visibility of a block stays in the L1 cache between the casts
#: and the sum.
BLOCK = 4096

def _fingerprint() -> int:
    """A 63-bit hash of the lighting kernels' :data:`raylab.shading.kernels.FINGERPRINT` (the
    models' sources) and of the sources of the modules whose functions the fused kernels compile in."""
    h = hashlib.sha256(str(kernels.FINGERPRINT).encode())
    for module in (kernels, shadows, packets, trace_hits):
        h.update(Path(module.__file__).read_bytes())
    return int.from_bytes(h.digest()[:8], "little") >> 1


#: The fused kernels' cache key (:func:`_cached_kernels`): a change to any function they compile
#: in recompiles them.
FINGERPRINT = _fingerprint()

#: Whether covered frames fuse their shading too (:func:`covers_shading`); False keeps the first
#: step only (the lit terms as arrays, the shadowed sums fused): the benchmarks' switch.
SHADING = True


@dataclass(frozen=True)
class FusedLights:
    """A frame's active lights as the fused kernel reads them, built once per frame setup:
    positions (L, 3), ``‖L − shift‖∞`` (the shadow ray's stop short of the light), shadows on (L,)."""

    position: np.ndarray
    short: np.ndarray
    shadows: np.ndarray

    @classmethod
    def of(cls, frame) -> "FusedLights":
        lights = [frame.lights[li] for li in frame.active]
        return cls(
            position=np.array([light.position[:3] for light in lights], dtype=np.float64).reshape(-1, 3),
            short=np.array([shadows.light_short(light.position[:3], frame.tracer.shift) for light in lights],
                           dtype=np.float64),
            shadows=np.array([frame.plan.lights[li].shadows for li in frame.active], dtype=np.bool_),
        )


def fused_lights(frame) -> FusedLights | None:
    """The frame's :class:`FusedLights` if the fused path covers its scene (every frame of it:
    what :func:`covers` does not test per frame), else None."""
    tracer = frame.tracer
    if tracer.backend != "packets" or len(tracer.spheres) or tracer.faces.shape[0] == 0:
        return None
    if frame.plan.transparent_objects or frame.scene.render.kernels != "compiled":
        return None
    if any(frame.lights[li].position[3] == 0.0 for li in frame.active):  # directional: another ray rule
        return None
    return FusedLights.of(frame)


def covers(frame) -> bool:
    """Whether this frame's shadowed sums take the fused path: its scene is covered
    (``frame.fused_lights``) and its rays are not recorded (a recording keeps the batches)."""
    return frame.fused_lights is not None and frame.ray_log.recording is None


def covers_shading(frame) -> bool:
    """Whether a frame :func:`covers` covers fuses its Phong shading too (:func:`shade_fused`): its
    scene's tables exist (``frame.fused_shading``) and :data:`SHADING` is on."""
    return SHADING and frame.fused_shading is not None


@dataclass(frozen=True)
class FusedShading:
    """A frame's lighting constants per object side (row ``2 · object + side``, as
    :func:`raylab.render.surfaces.group_hits` keys a hit), built once per frame setup
    (``kernels.lighting_tables``): ``prms`` (K, L, NPRM), ``flags`` (K, L, 3), ``codes`` (K, 3),
    ``signs`` (K,), ``bases`` (K, 3); ``all_phong``: every object is Phong-shaded (the hits need
    no grouping)."""

    prms: np.ndarray
    flags: np.ndarray
    codes: np.ndarray
    signs: np.ndarray
    bases: np.ndarray
    all_phong: bool


def fused_shading(frame) -> FusedShading | None:
    """The frame's :class:`FusedShading` if its scene is covered (``frame.fused_lights``) and its
    shadow rays leave from the hits; else None."""
    if frame.fused_lights is None or frame.tangent_plane_objects is not None:
        return None
    two_side = frame.scene.light_model.two_side
    groups = [LightingGroup(0, obj.materials[side], tuple(surfaces.base_colour(frame, obj, side)),
                            -1.0 if (side == 1 and two_side) else 1.0, **obj.methods)
              for obj in frame.objects for side in (0, 1)]
    tables = kernels.lighting_tables([frame.lights[li] for li in frame.active], groups, frame.dtype)
    return FusedShading(*tables, all_phong=all(obj.shading == "phong" for obj in frame.objects))


@njit(inline="always", **JIT_PART)
def _cast(fn, scene, base, iw, fw, lanes, occluded, lane_column, visibility, k, tested, visible):
    """Cast the packed lanes; light ``k``'s visibility 0 in the block's columns they are
    occluded in (``lane_column``); ``tested[k]`` += the lanes, ``visible[k]`` += those that
    reach the light."""
    packets.occlude_packet(fn, scene, base, iw, fw, lanes, occluded)
    tested[k] += lanes
    for lane in range(lanes):
        if occluded[lane]:
            visibility[k, lane_column[lane]] = 0
        else:
            visible[k] += 1


@njit(inline="always", **JIT_PART)
def _packet_views(scratch):
    """A prepared scratch's float32 and int32 views and address, and a packet's lane columns and
    answers: what :func:`_block_visibility` packs and casts with."""
    return (scratch.view(np.float32), scratch.view(np.int32), np.uint64(scratch.ctypes.data), np.empty(16, np.int64),
            np.zeros(16, np.bool_))


@njit(inline="always", **JIT_PART)
def _block_visibility(fn, scene, address, iw, fw, null_origin, shift, points, ng, error, rows, lit, lit_from, start,
                      stop, light_position, light_short, light_shadows, gamma, visibility, lane_column, occluded,
                      tested, visible):
    """Every light's visibility of the hits ``start:stop`` (``points[rows[i]]``; lit where
    ``lit[l, i − lit_from]``) into the block's columns ``i − start`` of ``visibility``: 1, then 0
    where a shadow ray cast in packets of 16 is occluded; lights without shadows count their lit
    hits as visible."""
    sx, sy, sz = shift[0], shift[1], shift[2]  # read once (see packets.pack_lane)
    for k in range(light_position.shape[0]):
        for i in range(start, stop):
            visibility[k, i - start] = 1
        if not light_shadows[k]:
            for i in range(start, stop):
                visible[k] += lit[k, i - lit_from]
            continue
        lx, ly, lz = light_position[k, 0], light_position[k, 1], light_position[k, 2]
        lanes = 0
        for i in range(start, stop):
            if not lit[k, i - lit_from]:
                continue
            j = rows[i]
            ox, oy, oz, dx, dy, dz, tf = shadows.shadow_ray(
                points[j, 0], points[j, 1], points[j, 2], ng[j, 0], ng[j, 1], ng[j, 2], error[j],
                lx, ly, lz, light_short[k], gamma, sx, sy, sz)
            packets.pack_lane(fw, lanes, ox, oy, oz, dx, dy, dz, tf, null_origin, sx, sy, sz)
            lane_column[lanes] = i - start
            lanes += 1
            if lanes == 16:
                _cast(fn, scene, address, iw, fw, lanes, occluded, lane_column, visibility, k, tested, visible)
                lanes = 0
        if lanes:  # the block's last lit hits
            _cast(fn, scene, address, iw, fw, lanes, occluded, lane_column, visibility, k, tested, visible)


def _cached_kernels(fingerprint):
    """The fused kernels, compiled with ``cache=True``; ``fingerprint`` (:data:`FINGERPRINT`) is
    their closure variable, hence part of numba's cache key: they compile in functions of other
    files (the light passes and the models, the shadow ray, the packets, the Phong normal), which
    numba's cache does not track (``raylab.shading.kernels`` does the same for its kernels)."""
    @njit(**JIT)
    def shadowed_colour_kernel(fn, scene, flags, scratch, null_origin, shift, points, ng, error, rows, base, direct,
                               lit, light_position, light_short, light_shadows, gamma, out, sel, tested, visible):
        """``out[sel[i]] = clip(base[i] + Σ_l v_l(i) · direct[l, i], 0, 1)`` with ``v_l(i)`` the
        visibility of light ``l`` from ``points[rows[i]]`` (1 where the light is not shadowed or
        its term cannot light), block by block. ``tested[l]`` += the shadow rays cast,
        ``visible[l]`` += the lit hits it reaches. False if ``scratch`` is misaligned."""
        fingerprint  # noqa: B018 - in the cache key (see _cached_kernels)
        if not packets.start_packets(scratch, flags):
            return False
        fw, iw, address, lane_column, occluded = _packet_views(scratch)
        m = base.shape[0]
        visibility = np.ones((direct.shape[0], BLOCK), direct.dtype)
        for start in range(0, m, BLOCK):
            stop = min(m, start + BLOCK)
            _block_visibility(fn, scene, address, iw, fw, null_origin, shift, points, ng, error, rows, lit, 0, start,
                              stop, light_position, light_short, light_shadows, gamma, visibility, lane_column,
                              occluded, tested, visible)
            for i in range(start, stop):
                kernels.shadowed_sum_row(base, direct, visibility, i, i - start, out, sel[i])
        return True

    @njit(**JIT)
    def shade_kernel(fn, scene, flags, scratch, null_origin, shift, world_error, rows, raw, points, ng, error, face,
                     u, v, prim, raw_u, raw_v, geom, directions, two_side, face_offset, vertices, face_extent,
                     vertex_normals, faces, face_normals, wo, wo_step, wo_from_rays, prms, light_flags, codes, signs,
                     bases, zero_one, light_position, light_short, light_shadows, gamma, soa, rays, work, lit_scratch,
                     terms, out, tested, visible):
        """The Phong hits ``rows`` lit, shadowed and summed into ``out[rows[i]]``, block by block:
        with ``raw``, the block's hits refined first from Embree's answers (``prim``, ``geom``,
        ``raw_u``, ``raw_v``: :func:`raylab.trace.hits.hit_point`, the refinement's statement) into
        the block's own rows, else read from the refined ``points``, ``ng``, ``error``, ``face``,
        ``u``, ``v``; per run of hits of one object side (at most ``kernels.SOA_BLOCK``), their
        points and viewer directions (``kernels.gather_run``: ``wo[r · wo_step]``, ray directions
        with ``wo_from_rays``) and signed Phong normals into ``soa``, then every light with the
        side's constants (``kernels.light_run``: ``prms[g]``, ...), into the block's base, direct
        and lit rows; then the block's shadow rays (:func:`_block_visibility`) and its sums.
        ``tested[l]`` += the shadow rays cast, ``visible[l]`` += the lit hits light ``l``
        reaches. ``shift``, ``world_error``: the tracer's traced frame (``raylab.trace.rebase``),
        which the shadow rays are packed in and the refinement's bound is measured in. False if
        ``scratch`` is misaligned."""
        fingerprint  # noqa: B018 - in the cache key (see _cached_kernels)
        if not packets.start_packets(scratch, flags):
            return False
        fw, iw, address, lane_column, occluded = _packet_views(scratch)
        sx, sy, sz = shift[0], shift[1], shift[2]  # the tracer's (the refinement's bound is the traced frame's)
        zero = zero_one[0]  # the shading dtype's (a frame may have no light: no prms[g, 0])
        one = zero_one[1]
        m = rows.shape[0]
        n_lights = prms.shape[1]
        chunk = soa.shape[1]
        base = np.empty((BLOCK, 3))
        direct = np.empty((n_lights, BLOCK, 3), soa.dtype)
        lit = np.empty((n_lights, BLOCK), np.bool_)
        side = np.empty(BLOCK, np.int64)
        visibility = np.ones((n_lights, BLOCK), soa.dtype)
        local = np.arange(BLOCK)  # a block's own rows
        block_points = np.empty((BLOCK, 3))
        block_ng = np.empty((BLOCK, 3))
        block_error = np.empty(BLOCK)
        block_face = np.empty(BLOCK, np.int64)
        block_u = np.empty(BLOCK)
        block_v = np.empty(BLOCK)
        for start in range(0, m, BLOCK):
            stop = min(m, start + BLOCK)
            if raw:  # refined here, as Tracer.intersect would have (refine's statement, hit_point)
                for i in range(start, stop):
                    r = rows[i]
                    c = i - start
                    f = face_offset[geom[r]] + prim[r]
                    a, b, x, y, z, e = hit_point(faces, vertices, face_extent, gamma, sx, sy, sz, world_error, f,
                                                 raw_u[r], raw_v[r])
                    block_points[c, 0] = x
                    block_points[c, 1] = y
                    block_points[c, 2] = z
                    block_ng[c, 0] = face_normals[f, 0]
                    block_ng[c, 1] = face_normals[f, 1]
                    block_ng[c, 2] = face_normals[f, 2]
                    block_error[c] = e
                    block_face[c] = f
                    block_u[c] = a
                    block_v[c] = b
                p_, ng_, error_, face_, u_, v_, at = (block_points, block_ng, block_error, block_face, block_u,
                                                      block_v, local)
            else:
                p_, ng_, error_, face_, u_, v_, at = points, ng, error, face, u, v, rows[start:stop]
            hits_here = rows[start:stop]
            for c in range(stop - start):  # each hit's row of the tables, as surfaces.group_hits keys it
                r = hits_here[c]  # (written out: an inline function of these arrays cost 35 ns a hit, refcounts)
                j = at[c]
                back = 0
                if two_side:
                    d = directions[r, 0] * ng_[j, 0] + directions[r, 1] * ng_[j, 1] + directions[r, 2] * ng_[j, 2]
                    back = 1 if d > 0 else 0
                side[c] = 2 * geom[r] + back
            lo = 0
            while lo < stop - start:  # runs of one object side, in the block's columns
                g = side[lo]
                hi = lo + 1
                while hi < stop - start and hi - lo < chunk and side[hi] == g:
                    hi += 1
                sign = signs[g]
                kernels.gather_run(p_, at, lo, hi, wo, hits_here, wo_step, wo_from_rays, soa, rays)
                for c in range(lo, hi):
                    j = at[c]
                    s = c - lo
                    nx, ny, nz = phong_normal(vertex_normals, faces, face_normals, face_[j], u_[j], v_[j])
                    soa[3, s] = sign * nx
                    soa[4, s] = sign * ny
                    soa[5, s] = sign * nz
                kernels.light_run(soa, rays, hi - lo, wo_from_rays, zero, one, prms[g], light_flags[g], codes[g],
                                  bases[g], work, lit_scratch, terms, base, direct, lit, lo)
                lo = hi
            _block_visibility(fn, scene, address, iw, fw, null_origin, shift, p_, ng_, error_, at, lit, 0, 0,
                              stop - start, light_position, light_short, light_shadows, gamma, visibility, lane_column,
                              occluded, tested, visible)
            for c in range(stop - start):
                kernels.shadowed_sum_row(base, direct, visibility, c, c, out, hits_here[c])
        return True

    return shadowed_colour_kernel, shade_kernel


_shadowed_colour_kernel, _shade_kernel = _cached_kernels(FINGERPRINT)


def _band_casts_alone(frame) -> bool:
    """Whether the band casts its rays on its own thread (the fused kernels cast there only)."""
    return (frame.ray_threads or frame.tracer.threads) == 1


def _count(frame, tested, visible):
    """A fused call's shadow rays and lit hits, per active light, into the frame's counters."""
    for k, li in enumerate(frame.active):
        frame.shadow_tested[li] += int(tested[k])
        frame.lit_hits[li] += int(visible[k])
    frame.ray_log.count("shadow", int(tested.sum()))


def shadowed_colour_fused(frame, base, direct, lit, source, rows, sel, out):
    """:func:`raylab.render.shadows.shadowed_colour` in one compiled call (:func:`_shadowed_colour_kernel`),
    on the band's thread; today's path where the band casts its rays on several threads."""
    if not _band_casts_alone(frame) or base.shape[0] == 0:
        return shadows.shadowed_colour(frame, base, direct, lit, source, rows, sel, out)
    fl = frame.fused_lights
    fn, scene, flags, null_origin, shift = frame.tracer.engine.occlusion_entry()
    points, ng, error = source
    n_lights = direct.shape[0]
    tested = np.zeros(n_lights, np.int64)
    visible = np.zeros(n_lights, np.int64)
    with frame.timer("shadow"):
        ok = _shadowed_colour_kernel(
            fn, scene, flags, packets.packet_scratch(), null_origin, shift, np.ascontiguousarray(points),
            np.ascontiguousarray(ng), np.ascontiguousarray(error), np.ascontiguousarray(rows, dtype=np.int64),
            np.ascontiguousarray(base), np.ascontiguousarray(direct), np.ascontiguousarray(lit), fl.position,
            fl.short, fl.shadows, OFFSET_GAMMA, out, np.ascontiguousarray(sel, dtype=np.int64), tested, visible)
    if not ok:
        raise RuntimeError("the fused shadow kernel refused a misaligned scratch buffer")
    _count(frame, tested, visible)


def takes_raw_hits(frame) -> bool:
    """Whether a band's primary hits may stay unrefined (``Tracer.intersect(refined=False)``):
    :func:`shade_fused` refines them itself, block by block, where nothing else reads the refined
    record: every object Phong-shaded (the fused call shades every hit), rays cast on the band's
    thread, no transmission, no orthographic local viewer (its viewer reads the hits' positions).
    The depth, object ids and background read only Embree's own answers."""
    return (frame.execution.shade is shade_fused and frame.fused_shading.all_phong and _band_casts_alone(frame)
            and frame.plan.transmission is None and not frame.view_from_eye)


def shade_fused(frame, hits, directions, idx, out, view=None):
    """:func:`raylab.render.surfaces.shade_compiled` with the Phong hits lit, shadowed and summed
    in one compiled call (:func:`_shade_kernel`): every hit ``idx`` at once where every object is
    Phong-shaded, else the Phong groups of ``surfaces.shade_grouped``. A band that casts on
    several threads takes the unfused path."""
    if not _band_casts_alone(frame):
        return surfaces.shade_compiled(frame, hits, directions, idx, out, view)
    if frame.fused_shading.all_phong:
        return _shade_phong_fused(frame, hits, directions, np.ascontiguousarray(idx, dtype=np.int64), out, view)
    return surfaces.shade_grouped(frame, hits, directions, idx, out, view, _shade_phong_groups_fused)


def _shade_phong_groups_fused(frame, hits, directions, groups, out, view):
    """The Phong groups of ``surfaces.shade_grouped`` ((object, side, rows)) in one fused call."""
    _shade_phong_fused(frame, hits, directions, np.concatenate([rows for _, _, rows in groups]), out, view)


def _shade_phong_fused(frame, hits, directions, rows, out, view):
    """The Phong hits ``rows`` through :func:`_shade_kernel`; the viewer as the unfused path
    takes it (``view``, else the rays, with a local viewer; the eye's ``−z`` otherwise)."""
    if rows.size == 0:
        return
    fs, fl, tracer = frame.fused_shading, frame.fused_lights, frame.tracer
    fn, scene, flags, null_origin, shift = tracer.engine.occlusion_entry()
    directions = np.ascontiguousarray(directions)
    if frame.scene.light_model.local_viewer:
        wo, wo_step, from_rays = (directions if view is None else np.ascontiguousarray(view)), 1, True
    else:
        wo, wo_step, from_rays = np.ascontiguousarray(frame.backward, dtype=np.float64).reshape(1, 3), 0, False
    n_lights = fs.prms.shape[1]
    chunk = min(kernels.SOA_BLOCK, rows.size)
    dtype = fs.prms.dtype
    tested = np.zeros(n_lights, np.int64)
    visible = np.zeros(n_lights, np.int64)
    raw = hits.position is None  # Tracer.intersect(refined=False): refined in the call
    none3, none1, none_face = np.empty((0, 3)), np.empty(0), np.empty(0, np.int64)
    refined = (none3, none3, none1, none_face, none1, none1) if raw else (hits.position, hits.ng, hits.error,
                                                                          hits.face, hits.u, hits.v)
    answers = (hits.prim, hits.u, hits.v) if raw else (np.empty(0, np.int32), np.empty(0, np.float32),
                                                       np.empty(0, np.float32))
    with frame.timer(SHADING_AND_SHADOW):  # one call lights the hits and casts their shadow rays
        ok = _shade_kernel(
            fn, scene, flags, packets.packet_scratch(), null_origin, shift, shift_error(shift), rows, raw, *refined,
            *answers, hits.geom, directions,
            frame.scene.light_model.two_side, tracer.face_offset, tracer.vertices, tracer.face_extent,
            tracer.vertex_normals, tracer.faces, tracer.face_normals, wo, wo_step, from_rays, fs.prms, fs.flags,
            fs.codes, fs.signs, fs.bases, np.array([0, 1], dtype), fl.position, fl.short, fl.shadows, OFFSET_GAMMA,
            np.empty((9, chunk), dtype), np.empty((3, chunk)), np.empty((4, chunk), dtype),
            np.empty((1, chunk), np.bool_), np.empty((6, chunk), dtype), out, tested, visible)
    if not ok:
        raise RuntimeError("the fused shading kernel refused a misaligned scratch buffer")
    _count(frame, tested, visible)
