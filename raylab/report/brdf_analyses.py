"""The reflectance-model analyses of a report: albedo, lobes, reciprocity, the fit to GGX.

Each ``*_analysis(run, entry)`` computes what it draws with :mod:`raylab.brdf` from the entry's
options alone (the models are analytic: no image is read) and returns ``(figure, caption, data)``,
which :mod:`raylab.report.analyses` wraps as its ``Analysis``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from raylab.brdf.reflectance import PERFECT_CONDUCTOR
from raylab.report import figures as F

__all__ = ["albedo_analysis", "ggx_fit_analysis", "lobes_analysis", "reciprocity_analysis"]

#: GGX in the energy figures: a perfect conductor (F = 1); the fit takes the entry's dielectric.
GGX_FURNACE = PERFECT_CONDUCTOR


def _colour(i):
    return F.GROUP_COLOURS[i % len(F.GROUP_COLOURS)]


def albedo_analysis(run, entry: dict[str, Any]):
    """Directional albedo ρ(θ_o) of each model against the view angle, one panel per exponent."""
    from raylab.brdf.albedo import COARSE, energy_table

    models, exponents = list(entry["models"]), list(entry["exponents"])
    angles = np.arange(0.0, 88.0, 3.0)
    table = energy_table(models, exponents, angles, nodes=COARSE, **GGX_FURNACE)
    with F.style():
        fig = F.new_figure(F.WIDE_IN, 4.6)
        axes = fig.subplots(1, len(exponents), sharey=True, squeeze=False)[0]
        for e, (ax, n) in enumerate(zip(axes, exponents)):
            for m, name in enumerate(models):
                ax.plot(angles, table.albedo[m, e], color=_colour(m), label=name if e == 0 else None,
                        linestyle="--" if name in ("phong", "blinn-phong") else "-")
            ax.axhline(1.0, color="black", linewidth=0.8, linestyle=":")
            ax.set_title(f"n = {n:g} (GGX α = {np.sqrt(2 / (n + 2)):.3g})", loc="left")
            ax.set_xlabel("view angle θ_o (degrees)")
            ax.set_yscale("log")
        axes[0].set_ylabel("directional albedo ρ(θ_o) per k_s")
        fig.legend(loc="outside upper center", ncols=min(len(models), 4))
        F.finish(fig)
    parts = []
    for name in models:
        value, n, angle = table.extreme(name)
        parts.append(f"{name} {value:.3g} (n = {n:g}, {angle:g} deg)")
    caption = ("Directional albedo ρ(θ_o) = ∫ f cos θ_i dω_i of each specular model per unit k_s, by quadrature "
               "(the white furnace of the BRDF alone; GGX with F = 1 and α = √(2/(n+2))); dashed: OpenGL's "
               "lobes, which have no normalisation. Above the dotted line a model creates energy. Quadrature "
               "within 6e-4 of a finer one up to 80 degrees (GGX at α = 0.045: 0.02 at 87). Largest "
               "albedo of each over the panels: " + "; ".join(parts) + ".")
    return fig, caption, {"models": models, "exponents": exponents, "angles_deg": angles,
                          "albedo": table.albedo}


def lobes_analysis(run, entry: dict[str, Any]):
    """Polar lobes in the plane of incidence for a light at ``light_angle_deg``, each model."""
    from raylab.brdf.lobes import plane_lobe

    models, n = list(entry["models"]), float(entry["exponent"])
    light = np.radians(float(entry["light_angle_deg"]))
    theta = np.radians(np.linspace(-89.5, 89.5, 359))
    lobes = np.array([plane_lobe(name, light, theta, n, **GGX_FURNACE) for name in models])
    with F.style():
        fig = F.new_figure(10.0, 4.4)
        ax = fig.add_subplot(1, 1, 1, projection="polar")
        ax.set_theta_zero_location("N")
        ax.set_theta_direction(-1)
        styles = ("-", "--", "-.", ":")
        for m, name in enumerate(models):
            ax.plot(theta, lobes[m], color=_colour(m), linestyle=styles[m % len(styles)], linewidth=1.8,
                    label=f"{name} (peak {lobes[m].max():.3g})")
        top = 1.05 * float(lobes.max())
        ax.plot([-light, -light], [0, top], color="black", linewidth=1.0, linestyle="--", label="light")
        ax.set_thetamin(-90)
        ax.set_thetamax(90)
        ax.set_rmax(top)
        ax.set_title(f"f·cos θ_i in the plane of incidence, light at {np.degrees(light):g} deg, n = {n:g}", pad=12)
        fig.legend(loc="outside right center")
        F.finish(fig)
    peaks = [float(np.degrees(theta[np.argmax(row)])) for row in lobes]
    caption = (f"The specular term f cos θ_i (per k_s, per unit I/d²) against the view direction in the plane of "
               f"incidence, the light at {np.degrees(light):g} degrees on the left, exponent {n:g} (GGX: α = √(2/(n+2)), "
               "F = 1), on one radial scale. View angle of the peak: "
               + ", ".join(f"{name} {p:.1f} deg" for name, p in zip(models, peaks)) + ".")
    return fig, caption, {"models": models, "theta_deg": np.degrees(theta), "lobes": lobes,
                          "peak_deg": peaks}


def reciprocity_analysis(run, entry: dict[str, Any]):
    """The map of ``log2 f(ωi, ωo)/f(ωo, ωi)`` over the plane of incidence for the non-reciprocal
    models (one panel per distinct map), and every model's largest ``|log2|`` ratio."""
    from raylab.brdf.reciprocity import reciprocity_map

    models, n = list(entry["models"]), float(entry["exponent"])
    angles = np.linspace(0.0, 85.0, 86)
    maps = np.array([np.log2(reciprocity_map(name, angles, n, **GGX_FURNACE)) for name in models])
    worst = [float(np.nanmax(np.abs(m))) if np.isfinite(m).any() else float("nan") for m in maps]
    distinct = []  # (names, map) of the models off by more than float tolerance, equal maps shared
    for name, m, w in zip(models, maps, worst):
        if not w > 1e-9:
            continue
        for entry_ in distinct:
            if np.allclose(entry_[1], m, rtol=0, atol=1e-12, equal_nan=True):
                entry_[0].append(name)
                break
        else:
            distinct.append(([name], m))
    with F.style():
        fig = F.new_figure(F.WIDE_IN, 4.8)
        axes = fig.subplots(1, len(distinct) + 1, squeeze=False)[0]
        for ax, (names, m) in zip(axes, distinct):
            levels = np.arange(-4.0, 4.5, 0.5)
            ax.contourf(angles, angles, m, levels=levels, cmap="coolwarm", extend="both")
            lines = ax.contour(angles, angles, m, levels=levels[::2], colors="black", linewidths=0.6)
            ax.clabel(lines, fmt="%g", fontsize=9)
            ax.set_title(", ".join(names) + ": log2 ratio", loc="left")
            ax.set_xlabel("θ_o (degrees)")
            ax.set_ylabel("θ_i (degrees)")
        from matplotlib.ticker import FixedLocator, FuncFormatter

        bars = axes[-1]
        floor = 1e-17
        rows = np.arange(len(models))[::-1]
        bars.barh(rows, [max(w, floor) for w in worst], color=[_colour(k) for k in range(len(models))])
        bars.set_xscale("log")
        bars.set_xlim(floor / 3, 30)
        bars.xaxis.set_major_locator(FixedLocator([1e-16, 1e-12, 1e-8, 1e-4, 1.0]))
        bars.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:.0e}" if v < 0.1 else f"{v:g}"))
        bars.axvline(1e-9, color="black", linewidth=0.8, linestyle=":")
        bars.yaxis.set_major_locator(FixedLocator(rows))
        bars.set_yticklabels(models)
        bars.set_xlabel(f"largest |log2 f(ωi, ωo) / f(ωo, ωi)| (floor {floor:g})")
        bars.set_title("every model, up to 85 degrees", loc="left")
        F.finish(fig)
    caption = ("Reciprocity over the plane of incidence (ωi at θ_i, ωo at θ_o on the other side of the normal, "
               f"exponent {n:g}): the maps of the models that are not reciprocal (contours every unit of log2; "
               "0 where f(ωi, ωo) = f(ωo, ωi)), and every model's largest |log2 ratio| (dotted: 1e-9). "
               + ", ".join(f"{name} {w:.3g}" for name, w in zip(models, worst))
               + ". OpenGL's lobes read as BRDFs are off by cos θ_o / cos θ_i exactly.")
    return fig, caption, {"models": models, "angles_deg": angles, "log2_ratio": maps,
                          "worst_log2": worst}


def ggx_fit_analysis(run, entry: dict[str, Any]):
    """The exponent and scale of each model fitted to GGX per roughness, and the error left."""
    from raylab.brdf.fit import fit_to_ggx

    models, roughness = list(entry["models"]), [float(a) for a in entry["roughness"]]
    ior = float(entry["ior"])
    fits = [[fit_to_ggx(name, a, ior=ior) for a in roughness] for name in models]
    with F.style():
        fig = F.new_figure(F.WIDE_IN, 4.8)
        left, right = fig.subplots(1, 2)
        for m, name in enumerate(models):
            left.plot(roughness, [f.exponent for f in fits[m]], marker="o", color=_colour(m), label=name)
            right.plot(roughness, [f.error for f in fits[m]], marker="o", color=_colour(m))
            right.plot(roughness, [f.mapped_error for f in fits[m]], marker="o", color=_colour(m), linestyle=":")
        mapping = np.linspace(min(roughness), max(roughness), 100)
        left.plot(mapping, 2 / mapping ** 2 - 2, color="black", linewidth=0.8, linestyle="--",
                  label="n = 2/α² − 2 (the mapping)")
        left.set_yscale("log")
        left.set_xlabel("GGX roughness α")
        left.set_ylabel("fitted exponent n")
        right.set_xlabel("GGX roughness α")
        right.set_ylabel("relative L2 error ‖g − k f‖ / ‖g‖")
        right.set_title("solid: fitted n and k; dotted: the mapping's n, best k", loc="left")
        fig.legend(loc="outside upper center", ncols=min(len(models) + 1, 5))
        F.finish(fig)
    def within(fit):
        return ", ".join(f"{e:.2f} within {lim:g} deg" for lim, e in fit.error_by_view)

    parts = [f"α = {a:g}: " + ", ".join(f"{name} n {fits[m][k].exponent:.3g}, k {fits[m][k].scale:.3g}, "
                                         f"error {fits[m][k].error:.2f} ({within(fits[m][k])})"
                                         for m, name in enumerate(models))
             for k, a in enumerate(roughness)]
    caption = (f"Each model's exponent n and scale k (its k_s) fitted by least squares to GGX (dielectric, ior {ior:g}) "
               "over every view and light direction, views weighted by their share of a sphere's image "
               "(cos θ_o dω_o); error relative to the GGX lobe's norm, over all views and (in parentheses) over the views "
               "within 30 and 60 degrees of the normal only, at the same fit. " + "; ".join(parts) + ".")
    data = {"models": models, "roughness": roughness,
            "exponent": [[f.exponent for f in row] for row in fits], "scale": [[f.scale for f in row] for row in fits],
            "error": [[f.error for f in row] for row in fits],
            "mapped_error": [[f.mapped_error for f in row] for row in fits],
            "error_by_view": [[f.error_by_view for f in row] for row in fits]}
    return fig, caption, data
