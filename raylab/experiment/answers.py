"""The stated answer of an experiment: one or two sentences with numbers, from its own table.

An experiment names its answer function (``experiment.answer``); the function reads the
finished ``table.json`` contents (rows, groups, fronts, the analysis entries) and nothing
else, so the sentence always says what this run measured. Comparisons stay within one
reference group. A function that finds the table lacking what it needs (a variant removed from
the config) says so in the sentence instead of guessing.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from typing import Any

from raylab.output import json_float

__all__ = ["ANSWERS", "state_answer"]


def _g(x: float) -> str:
    return "n/a" if not math.isfinite(x) else f"{x:.3g}"


def _change(a: float, b: float) -> str:
    """``"grows from a to b"``, ``"falls from a to b"`` or ``"stays at a"`` (as printed)."""
    if _g(a) == _g(b):
        return f"stays at {_g(a)}"
    return f"{'grows' if b > a else 'falls'} from {_g(a)} to {_g(b)}"


def _not_monotonic(path: list[tuple[float, float]]) -> str:
    """``" (not monotonic: e1, e2, ... at x1, x2, ...)"`` when the values between a sweep's two
    ends do not all move one way (as printed), else ``""``: the two ends alone would read as a
    trend that the sweep does not show."""
    printed = [_g(e) for _, e in path]
    values = [float(p) for p in printed if p != "n/a"]
    steps = [b - a for a, b in zip(values, values[1:])]
    if all(d >= 0 for d in steps) or all(d <= 0 for d in steps):
        return ""
    return f" (not monotonic: {', '.join(printed)} at {', '.join(f'{x:.3g}' for x, _ in path)})"


def _ms(seconds: float) -> str:
    return f"{1e3 * seconds:.3g} ms"


def _find(table, **levels) -> dict[str, Any] | None:
    for row in table["rows"]:
        if all(str(row["levels"].get(k)) == str(v) for k, v in levels.items()):
            return row
    return None


def _levels(table, axis) -> list[str]:
    seen: list[str] = []
    for row in table["rows"]:
        level = row["levels"].get(axis)
        if level is not None and level not in seen:
            seen.append(level)
    return seen


def _numeric_levels(table, axis) -> list[str]:
    return sorted(_levels(table, axis), key=json_float)


def _err(table, row) -> float:
    return json_float(row[table["error_metric"]]) if row is not None and table.get("error_metric") else math.nan


def _cost_text(row, ref, ref_label: str) -> str:
    """``"takes 1.4x the time of REF"``, or ``"costs the same as REF within noise"`` when the
    two time intervals overlap."""
    if row is None or ref is None:
        return f"cannot be compared with {ref_label} (missing from the table)"
    if ref["variant"] in row.get("same_cost_as", []):
        return f"costs the same as {ref_label} within noise"
    return f"takes {json_float(row['seconds_median']) / json_float(ref['seconds_median']):.2g}x the time of {ref_label}"


def generic(table: dict[str, Any]) -> str:
    """Per reference group (at most three): the lowest-error variant and the fastest one on the front."""
    err = table.get("error_metric")
    if not err:
        return "No lower-is-better metric was measured, so no trade-off can be stated."
    rows = {r["variant"]: r for r in table["rows"]}
    parts = []
    for group in table["groups"][:3]:
        others = [rows[n] for n in group["variants"] if n != group["reference"]]
        if not others:
            continue
        best = min(others, key=lambda r: json_float(r[err]))
        front = [rows[n] for n in group["front"] if n != group["reference"]]
        fastest = min(front, key=lambda r: json_float(r["seconds_median"])) if front else None
        text = (f"against {group['reference']}, {best['variant']} comes closest ({err} {_g(json_float(best[err]))}, "
                f"{_ms(json_float(best['seconds_median']))})")
        if fastest is not None and fastest is not best:
            text += f" and {fastest['variant']} is the fastest on the front ({err} {_g(json_float(fastest[err]))})"
        parts.append(text)
    if not parts:
        return "Only references were rendered: nothing to compare."
    return "; ".join(parts)[0].upper() + "; ".join(parts)[1:] + "."


def shading(table: dict[str, Any]) -> str:
    """Error of flat, Gouraud and Phong shading against exact normals at the finest and a coarse mesh."""
    err = table["error_metric"]
    subs = _numeric_levels(table, "subdivisions")
    if not subs:
        return generic(table)
    fine, coarse = subs[-1], subs[min(2, len(subs) - 1)]
    modes = [m for m in ("phong", "gouraud", "flat") if _find(table, shading=m, subdivisions=fine)]
    ref = next(r for r in table["rows"] if r["is_reference"])
    at = lambda s: ", ".join(f"{m} {_g(_err(table, _find(table, shading=m, subdivisions=s)))}" for m in modes)  # noqa: E731
    phong_fine = _find(table, shading="phong", subdivisions=fine)
    return (f"Against exact sphere normals ({err}), at subdivision {fine}: {at(fine)}; at subdivision {coarse}: "
            f"{at(coarse)}. Phong shading at subdivision {fine} {_cost_text(phong_fine, ref, 'the exact reference')}.")


def specular(table: dict[str, Any]) -> str:
    """Blinn-Phong against Phong with the same and with the fitted exponent, per exponent."""
    err = table["error_metric"]
    same, fitted, ratios = [], [], []
    for n in _numeric_levels(table, "shininess"):
        b = _find(table, shininess=n, model="blinn-phong")
        f = _find(table, shininess=n, model="blinn-fitted")
        if b is not None:
            same.append(_err(table, b))
        if f is not None:
            fitted.append(_err(table, f))
            value = next((v for k, v in f["params"].items() if k.endswith("shininess")), None)
            ratios.append(json_float(value) / json_float(n))
    if not same:
        return generic(table)
    levels = _numeric_levels(table, "shininess")
    text = (f"With the same exponent n = {levels[0]}..{levels[-1]}, Blinn-Phong is {err} {_g(min(same))} to "
            f"{_g(max(same))} from Phong")
    if fitted:
        text += (f"; with the fitted exponent (n' = {_g(min(ratios))} to {_g(max(ratios))} n), {_g(min(fitted))} "
                 f"to {_g(max(fitted))}")
    return text + "."


def spot(table: dict[str, Any]) -> str:
    """How far OpenGL's spot is from the course's cone, per cutoff; the half-intensity angles."""
    parts = []
    for cutoff in _numeric_levels(table, "spot_cutoff_deg"):
        diffs = [json_float(r.get("max_abs")) for r in table["rows"]
                 if r["levels"].get("spot_cutoff_deg") == cutoff and not r["is_reference"]]
        if diffs:
            parts.append(f"cutoff {cutoff} deg: {'none (identical images)' if max(diffs) == 0 else _g(max(diffs))}")
    exps = _numeric_levels(table, "spot_exponent")
    half = ", ".join(f"{math.degrees(math.acos(0.5 ** (1.0 / json_float(c)))):.3g} deg (c = {c})" for c in exps if json_float(c) > 0)
    return (f"Largest per-pixel difference between OpenGL's spot and the course's cone, over exponents "
            f"{', '.join(exps)}: {'; '.join(parts) or 'n/a'}. The spot's half-intensity angle acos(2^(-1/c)) is "
            f"{half}.")


def attenuation(table: dict[str, Any]) -> str:
    """The attenuation models ranked by their error against the reference falloff."""
    err = table["error_metric"]
    ref = next(r for r in table["rows"] if r["is_reference"])
    others = sorted((r for r in table["rows"] if not r["is_reference"] and r["group"] == ref["variant"]),
                    key=lambda r: _err(table, r))
    if not others:
        return generic(table)
    ranked = ", ".join(f"{r['levels'].get('attenuation', r['variant'])} ({_g(_err(table, r))})" for r in others)
    return f"Against {ref['levels'].get('attenuation', ref['variant'])}, closest first by {err}: {ranked}."


def viewer(table: dict[str, Any]) -> str:
    """The infinite viewer's and the directional light's error at the nearest and farthest distance."""
    err = table["error_metric"]
    ds = _numeric_levels(table, "distance")
    if len(ds) < 2:
        return generic(table)
    near, far = ds[0], ds[-1]
    v = lambda d, **kw: _err(table, _find(table, distance=d, **kw))  # noqa: E731
    both_far = _find(table, distance=far, viewer="infinite", light="directional")
    ref_far = _find(table, distance=far, viewer="local", light="point")
    return (f"From distance {near} to {far}, the infinite viewer's {err} "
            f"{_change(v(near, viewer='infinite', light='point'), v(far, viewer='infinite', light='point'))} and the "
            f"directional light's {_change(v(near, viewer='local', light='directional'), v(far, viewer='local', light='directional'))}. "
            f"With both at distance {far}, the frame {_cost_text(both_far, ref_far, 'the local viewer and point light')}.")


def sweeps(table: dict[str, Any]) -> str:
    """For each swept quantity (``sweep`` analyses with ``x_values``): the error at its two ends."""
    parts = []
    for entry in table.get("analysis", []):
        if entry.get("type") != "sweep" or not entry.get("x_values"):
            continue
        metric = entry.get("metric") or table["error_metric"]
        xs = sorted(entry["x_values"].items(), key=lambda kv: kv[1])
        lo, hi = xs[0], xs[-1]
        axis = entry["x"]
        for row in table["rows"]:
            if row["is_reference"] or row["levels"].get(axis) != lo[0]:
                continue
            others = {a: lv for a, lv in row["levels"].items() if a != axis}
            end = _find(table, **{axis: hi[0]}, **others)
            if end is None:
                continue
            label = ",".join(f"{v}" for v in others.values()) or row["variant"]
            along = [(x, _find(table, **{axis: level}, **others)) for level, x in xs]
            path = [(x, json_float(r[metric])) for x, r in along if r is not None]
            parts.append(f"{label}'s {metric} {_change(json_float(row[metric]), json_float(end[metric]))} as "
                         f"{entry.get('x_label') or axis} goes from {lo[1]:g} to {hi[1]:g}{_not_monotonic(path)}")
    if not parts:
        return generic(table)
    return "Each against its own reference: " + "; ".join(parts) + "."


def sampling(table: dict[str, Any]) -> str:
    """The error at the fewest and most samples per pixel, its log-log slope, and the cost."""
    err = table["error_metric"]
    ref = next(r for r in table["rows"] if r["is_reference"])
    spp = _numeric_levels(table, "spp")
    if len(spp) < 2:
        return generic(table)
    rows = [_find(table, spp=s) for s in spp]
    xs = [math.log(json_float(s)) for s in spp]
    ys = [math.log(_err(table, r)) if _err(table, r) > 0 else math.nan for r in rows]
    ok = [(x, y) for x, y in zip(xs, ys) if math.isfinite(y)]
    slope = math.nan
    if len(ok) >= 2:
        mx = sum(x for x, _ in ok) / len(ok)
        my = sum(y for _, y in ok) / len(ok)
        slope = sum((x - mx) * (y - my) for x, y in ok) / sum((x - mx) ** 2 for x, _ in ok)
    cost = json_float(rows[-1]["seconds_median"]) / json_float(rows[0]["seconds_median"])
    change = _change(_err(table, rows[0]), _err(table, rows[-1])).replace(" to ", f" at {spp[0]} spp to ", 1)
    return (f"Against {ref['variant']}, {err} {change} at {spp[-1]} spp, a log-log slope of {_g(slope)}; "
            f"{spp[-1]} spp takes "
            f"{_g(cost)}x the time of {spp[0]} spp.")


def precision(table: dict[str, Any]) -> str:
    """float32 against float64 shading near the origin and far from it, and the cost."""
    parts = []
    for position in _levels(table, "position"):
        f32 = _find(table, position=position, precision="float32")
        f64 = _find(table, position=position, precision="float64")
        if f32 is None or f64 is None:
            continue
        parts.append(f"{position}, max |difference| {_g(json_float(f32.get('max_abs')))}, and float32 "
                     f"{_cost_text(f32, f64, 'float64')}")
    return ("float32 shading against float64: " + "; ".join(parts) + ".") if parts else generic(table)


#: A difference of about one just-noticeable colour difference (CIEDE2000): the threshold below
#: which :func:`dispersion` calls a wavelength count as good as the reference.
JUST_NOTICEABLE_DE00 = 1.0


def dispersion(table: dict[str, Any]) -> str:
    """Per specimen: the colour error of the RGB shortcuts (one index per channel, one index) and
    of 8, 16, 32 wavelengths against the 64-wavelength reference over the glass, the fewest
    wavelengths within one just-noticeable difference of it, and the times."""
    de = "ciede2000_mean_masked" if any("ciede2000_mean_masked" in r for r in table["rows"]) else "ciede2000_mean"
    parts = []
    for specimen in _levels(table, "specimen"):
        ref = _find(table, specimen=specimen, method="spectral-64")
        rgb = _find(table, specimen=specimen, method="rgb")
        single = _find(table, specimen=specimen, method="single")
        if ref is None or rgb is None or single is None:
            continue
        counts = [(k, _find(table, specimen=specimen, method=f"spectral-{k}")) for k in (8, 16, 32)]
        counts = [(k, r) for k, r in counts if r is not None]
        value = lambda r: json_float(r[de])  # noqa: E731
        text = (f"{specimen}: over its {ref.get('mask_pixels', 'n/a')} glass pixels, one index per RGB channel errs by "
                f"mean ΔE00 {_g(value(rgb))} and a single index by {_g(value(single))} against 64 wavelengths")
        if counts:
            text += "; " + ", ".join(f"{k} wavelengths by {_g(value(r))}" for k, r in counts)
            first, last = counts[0], counts[-1]
            if len(counts) >= 2 and value(first[1]) > 0 and value(last[1]) > 0:
                slope = math.log(value(last[1]) / value(first[1])) / math.log(last[0] / first[0])
                text += f" (log-log slope {_g(slope)} from {first[0]} to {last[0]})"
            good = [k for k, r in counts if value(r) <= JUST_NOTICEABLE_DE00]
            beats = [k for k, r in counts if value(r) < value(rgb)]
            text += (f"; {good[0]} wavelengths are the fewest within {JUST_NOTICEABLE_DE00:g} ΔE00 of the reference"
                     if good else f"; none of {', '.join(str(k) for k, _ in counts)} wavelengths is within "
                                  f"{JUST_NOTICEABLE_DE00:g} ΔE00 of the reference")
            if beats:
                row = dict(counts)[beats[0]]
                text += (f"; at {beats[0]} wavelengths ({row.get('spectral_samples', 'n/a')} samples traced at each) "
                         f"the spectral path already beats the RGB shortcut and {_cost_text(row, rgb, 'it')}")
        text += f"; the 64-wavelength reference {_cost_text(ref, rgb, 'the RGB shortcut')}"
        parts.append(text)
    if not parts:
        return generic(table)
    return ". ".join(p[0].upper() + p[1:] for p in parts) + "."


def _entry(table, kind) -> dict[str, Any] | None:
    return next((e for e in table.get("analysis", []) if isinstance(e, dict) and e.get("type") == kind), None)


_ANSWER_ANGLES = (0.0, 30.0, 60.0, 80.0, 85.0)


@functools.lru_cache(maxsize=8)
def _energy_table(models: tuple, exponents: tuple):
    """The albedo table the energy answer states (fine quadrature; the same for every run of one config)."""
    from raylab.brdf.albedo import energy_table
    from raylab.brdf.reflectance import PERFECT_CONDUCTOR as GGX_FURNACE

    return energy_table(models, exponents, _ANSWER_ANGLES, **GGX_FURNACE)


def energy(table: dict[str, Any]) -> str:
    """Which models gain energy (largest albedo over the albedo entry's exponents and angles), which
    lose it at normal view, which are reciprocal, and the furnace images' error against the flat one."""
    import numpy as np

    from raylab.brdf.reciprocity import reciprocity_map
    from raylab.brdf.reflectance import PERFECT_CONDUCTOR as GGX_FURNACE

    entry = _entry(table, "albedo")
    if entry is None:
        return generic(table)
    models, exponents = entry["models"], entry["exponents"]
    angles = _ANSWER_ANGLES
    t = _energy_table(tuple(models), tuple(exponents))
    from raylab.shading.specular import SPECULAR

    normal = t.albedo[:, :, 0]
    plain = [m for m, name in enumerate(models) if SPECULAR.get(name).factor is None]  # OpenGL's lobes
    normalised = [m for m, name in enumerate(models) if SPECULAR.get(name).factor is not None
                  and not SPECULAR.get(name).physical]
    physical = [m for m, name in enumerate(models) if SPECULAR.get(name).physical]
    lo, hi = f"n = {exponents[0]:g}", f"n = {exponents[-1]:g}"
    parts = []
    if plain:
        parts.append("OpenGL's " + " and ".join(models[m] for m in plain) + " have no normalisation: their "
                     "albedo at normal view is " + ", ".join(f"{models[m]} {normal[m, 0]:.3g} ({lo}) to {normal[m, -1]:.3g} ({hi})"
                                                             for m in plain))
    for m in normalised:
        value, n, angle = t.extreme(models[m])
        worst = float(t.albedo[m].min())
        if value > 1 + 1e-6:
            parts.append(f"{models[m]} creates energy, up to {value:.4g}x (n = {n:g}, {angle:g} deg)")
        else:
            parts.append(f"{models[m]} keeps at most {value:.4g} (1 at normal view) and falls to {worst:.3g} by "
                         f"{angles[-1]:g} deg")
    for m in physical:
        parts.append(f"{models[m]} (F = 1) loses only what single scattering misses: {normal[m].min():.3g} to "
                     f"{normal[m].max():.3g} at normal view")
    reciprocity = _entry(table, "reciprocity")
    n_rec = float(reciprocity["exponent"]) if reciprocity else 10.0
    reciprocal = [name for name in models
                  if np.nanmax(np.abs(np.log2(reciprocity_map(name, [0, 30, 60, 80], n_rec, **GGX_FURNACE)))) < 1e-9]
    text = (f"Over {lo}..{exponents[-1]:g} and view angles 0-{angles[-1]:g} deg: " + "; ".join(parts)
            + f". Reciprocal to 1e-9: {', '.join(reciprocal) or 'none'}; the others are not.")
    err = table.get("error_metric")
    rows = [r for r in table["rows"] if not r["is_reference"]]
    if err and rows:
        ranked = sorted(rows, key=lambda r: _err(table, r))
        text += (f" In the rendered furnace, {err} from the lossless model's flat image: "
                 + ", ".join(f"{r['levels'].get('model', r['variant'])} {_g(_err(table, r))}" for r in ranked) + ".")
    return text


def physically_based(table: dict[str, Any]) -> str:
    """Per roughness: the classic model closest to GGX once fitted (image error), its fitted
    exponent, and what GGX costs against it."""
    levels = _numeric_levels(table, "roughness")
    err = table.get("error_metric")
    if not levels or not err:
        return generic(table)
    parts = []
    for a in levels:
        ref = _find(table, roughness=a, model="ggx")
        others = [r for r in table["rows"] if r["levels"].get("roughness") == a and r["levels"].get("model") != "ggx"]
        if ref is None or not others:
            continue
        best = min(others, key=lambda r: _err(table, r))
        worst = max(others, key=lambda r: _err(table, r))
        n = next((json_float(v) for k, v in best["params"].items() if k.endswith("shininess")), math.nan)
        parts.append(f"at α = {a}, {best['levels']['model']} comes closest (fitted n = {_g(n)}, {err} "
                     f"{_g(_err(table, best))}; {worst['levels']['model']} {_g(_err(table, worst))}) and GGX "
                     f"{_cost_text(ref, best, best['levels']['model'])}")
    if not parts:
        return generic(table)
    text = "Fitted to GGX (dielectric, ior 1.5) by least squares over all directions and rendered: " + "; ".join(parts)
    fit_entry = _entry(table, "ggx_fit")
    if fit_entry:
        from raylab.brdf.fit import fit_to_ggx

        overall, near, limit = [], [], None
        for a in fit_entry["roughness"]:
            fits = [fit_to_ggx(name, float(a), ior=float(fit_entry["ior"])) for name in fit_entry["models"]]
            best = min(fits, key=lambda f: f.error)
            best_near = min(fits, key=lambda f: f.error_by_view[0][1])
            limit = best_near.error_by_view[0][0]
            overall.append(f"{best.error:.2f} at α = {a:g} ({best.model})")
            near.append(f"{best_near.error_by_view[0][1]:.2f} ({best_near.model})")
        text += (". Over all views the lowest relative L2 error a fitted lobe leaves is " + ", ".join(overall)
                 + f"; over the views within {limit:g} deg of the normal, at the same fits, " + ", ".join(near)
                 + ": no classic lobe follows GGX's Fresnel rise and its 1/(4 cos θ_o) towards grazing view")
    return text + "."


#: ``experiment.answer`` name -> function(table) -> sentence.
ANSWERS: dict[str, Callable[[dict[str, Any]], str]] = {
    "generic": generic,
    "shading": shading,
    "specular": specular,
    "spot": spot,
    "attenuation": attenuation,
    "viewer": viewer,
    "sweeps": sweeps,
    "sampling": sampling,
    "precision": precision,
    "dispersion": dispersion,
    "energy": energy,
    "physically_based": physically_based,
}


def state_answer(name: str | None, table: dict[str, Any]) -> str:
    """The sentence of answer function ``name`` (None: :func:`generic`) for a finished table."""
    return ANSWERS[name or "generic"](table)
