"""The Phong family fitted to the GGX reference by least squares (Ngan, Durand, Matusik 2005).

For one GGX material (roughness ``α``, complex index), each classic model's exponent ``n`` and
scale ``k`` (its ``k_s``) are fitted so that ``k · lobe_model(n)`` matches ``lobe_ggx`` over
every pair of directions: the view over the hemisphere weighted by its projected solid angle
``cos θ_o dω_o`` (the share of a sphere's image seen at that angle; an isotropic BRDF needs the
polar angle only: Gauss-Legendre nodes in ``cos θ_o``), the light over the hemisphere with the
quadrature of :mod:`raylab.brdf.albedo` centred on the mirror direction (so a sharp lobe is
resolved). The lobes are compared as the renderer uses them (``f cos θ_i``, what multiplies
``k_s I / d²``). GGX's Fresnel rise and its ``1/(4 cos θ_o)`` at grazing view are what the Phong
family cannot follow: most of the error is there.

For a given ``n`` the best scale is linear least squares, ``k = ⟨g, f⟩ / ⟨f, f⟩``; ``n`` is found
by a bounded scalar search over ``log n``. The error reported is relative:
``e = ‖g − k f‖ / ‖g‖`` in the L2 norm of that measure (0: the model reproduces GGX exactly; 1:
no better than black). Ngan et al. fit measured BRDFs the same way (their metric weights the
BRDF by ``cos θ_i`` too); the reference here is analytic, so the fit error is the model's alone.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from raylab.brdf.albedo import hemisphere_nodes
from raylab.brdf.reflectance import NORMAL, direction
from raylab.shading.specular import SPECULAR
from raylab.shading.specular.ggx import exponent_from_roughness

__all__ = ["LobeFit", "fit_to_ggx", "pair_nodes"]

#: Exponents searched: [0.5, 1e5].
EXPONENT_RANGE = (0.5, 1e5)

#: The view cones (degrees from the normal) of :attr:`LobeFit.error_by_view`.
VIEW_LIMITS_DEG = (30.0, 60.0)


@functools.lru_cache(maxsize=4)
def pair_nodes(view_nodes=6):
    """``(wi, wo, weights)``: pairs of directions over hemisphere × hemisphere and their weights
    (solid angle of ``ωi`` times the view's projected solid angle ``cos θ_o sin θ_o dθ_o · 2π``),
    summing to ``2π · π``; read only."""
    x, w = np.polynomial.legendre.leggauss(view_nodes)
    mu = (x + 1) / 2  # cos θ_o in (0, 1)
    wis, wos, weights = [], [], []
    for m, wm in zip(mu, w / 2):
        wi, wgt = hemisphere_nodes(np.arccos(m), panels=8, order=5, azimuths=5)
        wis.append(wi)
        wos.append(np.broadcast_to(direction(np.arccos(m)), wi.shape))
        weights.append(wgt * wm * m * 2 * np.pi)
    out = tuple(np.ascontiguousarray(np.concatenate(a)) for a in (wis, wos, weights))
    for a in out:
        a.flags.writeable = False
    return out


@dataclass(frozen=True)
class LobeFit:
    """One model fitted to one GGX material.

    Attributes
    ----------
    model : str
    roughness : float
    exponent, scale : float
        The least-squares ``n`` and ``k``.
    error : float
        Relative L2 error ``‖g − k f‖ / ‖g‖`` at the fit.
    mapped_exponent, mapped_error : float
        The exponent of the documented mapping ``n = 2/α² − 2`` and the error there (with its
        own best scale): how far the mapping is from the fit.
    error_by_view : tuple of (float, float)
        ``(θ_max in degrees, error)``: the relative error of the fitted lobe over the views within
        ``θ_max`` of the normal only (30 and 60 degrees): where the fit fails.
    """

    model: str
    roughness: float
    exponent: float
    scale: float
    error: float
    mapped_exponent: float
    mapped_error: float
    error_by_view: tuple = ()


def _lobe(name, wi, wo, shininess, **parameters):
    model = SPECULAR.get(name)
    read = {k: v for k, v in parameters.items() if k in model.parameters}
    return model.numpy(NORMAL, wi, wo, shininess, **read)


@functools.lru_cache(maxsize=128)
def fit_to_ggx(name, roughness, *, ior=1.5, extinction=0.0) -> LobeFit:
    """Fit the specular model ``name`` (exponent and scale) to GGX of ``roughness`` and index
    ``ior + i·extinction`` over the hemisphere of views and lights (see the module). ``ggx``
    itself is fitted through its exponent (``α = √(2/(n+2))``) at the same index: it recovers
    the mapping with scale 1 and no error (tested). Cached: the report, the answer and the
    computed overrides ask for the same fits."""
    wi, wo, weight = pair_nodes()
    g = _lobe("ggx", wi, wo, 0.0, roughness=roughness, ior=ior, extinction=extinction)
    gg = float(np.dot(weight, g * g))

    def best(log_n):
        f = _lobe(name, wi, wo, float(np.exp(log_n)), ior=ior, extinction=extinction)
        ff = float(np.dot(weight, f * f))
        fg = float(np.dot(weight, f * g))
        k = fg / ff if ff > 0 else 0.0
        residual = max(gg - k * fg, 0.0)  # ‖g − k f‖² at the optimal k
        return np.sqrt(residual / gg), k

    lo, hi = np.log(EXPONENT_RANGE[0]), np.log(EXPONENT_RANGE[1])
    found = minimize_scalar(lambda t: best(t)[0], bounds=(lo, hi), method="bounded", options={"xatol": 1e-3})
    error, scale = best(found.x)
    mapped = float(exponent_from_roughness(roughness))
    mapped_error, _ = best(np.log(max(mapped, EXPONENT_RANGE[0])))
    residual = g - scale * _lobe(name, wi, wo, float(np.exp(found.x)), ior=ior, extinction=extinction)
    by_view = []
    for limit in VIEW_LIMITS_DEG:
        inside = weight * (wo[:, 2] >= np.cos(np.radians(limit)))
        by_view.append((limit, float(np.sqrt(np.dot(inside, residual * residual) / np.dot(inside, g * g)))))
    return LobeFit(name, float(roughness), float(np.exp(found.x)), scale, float(error), mapped, float(mapped_error),
                   tuple(by_view))
