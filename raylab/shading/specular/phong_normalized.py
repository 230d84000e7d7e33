"""Normalised Phong: the modified Phong factor ``(n + 2)/(2π)`` times the Phong lobe."""

from __future__ import annotations

import numpy as np

from raylab.shading.registry import SpecularModel, normalized_power, normalized_power_scalar, specular_lobe
from raylab.shading.specular.phong import mirror_cosine, mirror_cosine_scalar

__all__ = ["MODEL", "phong_factor", "specular_phong_normalized"]


def phong_factor(shininess):
    """The modified Phong normalisation ``(n + 2) / (2π)``, in the dtype of ``shininess``.

    With it, ``∫ factor · (R·wo)^n · cos θ_i dω_i = 1`` over the hemisphere when the viewer is
    on the normal (then ``R·wo = cos θ_i`` and ``∫ cos^(n+1) θ dω = 2π / (n + 2)``).

    References
    ----------
    R. R. Lewis, "Making shaders more physically plausible", Computer Graphics Forum 13(2)
    (1994); E. P. F. Lafortune, Y. D. Willems, "Using the modified Phong reflectance model for
    physically based rendering", KU Leuven CW 197 (1994).

    Examples
    --------
    >>> round(float(phong_factor(np.float64(2.0)) * np.pi), 12)
    2.0
    """
    t = shininess.dtype.type
    return (shininess + t(2)) / t(2 * np.pi)


def specular_phong_normalized(ns, wi, wo, shininess):
    """Energy-normalised Phong: ``(n + 2)/(2π) · max(R·wo, 0)^n · max(ns·wi, 0)``.

    Parameters
    ----------
    ns, wi, wo : (..., 3) float array_like
        Unit shading normal, direction to the light, direction to the viewer.
    shininess : float or (...) array_like
        Exponent ``n >= 0``, finite.

    Returns
    -------
    (...) ndarray
        ``f_spec >= 0``; exactly 0 where ``ns·wi <= 0``, as :func:`specular_phong`.

    Notes
    -----
    The modified Phong BRDF over ``k_s`` (Lafortune & Willems 1994; Lewis 1994), times the
    irradiance cosine its factor is derived with (see
    :func:`raylab.shading.registry.normalized_power`). It conserves energy at normal view; at
    grazing view part of the lobe falls below the horizon (Mallett & Yuksel 2020 give the
    albedo for every angle). In GL's units scale ``k_s`` by π for a physical pair with the
    diffuse term.

    References
    ----------
    Lafortune & Willems (1994); Lewis (1994); J. Mallett, C. Yuksel, "Constant-time
    energy-normalization for the Phong specular BRDFs", The Visual Computer 36 (2020).

    Examples
    --------
    >>> round(float(specular_phong_normalized([0, 0, 1], [0, 0, 1], [0, 0, 1], 0.0) * np.pi), 12)
    1.0
    """
    return specular_lobe(mirror_cosine, normalized_power, phong_factor, ns, wi, wo, shininess)


MODEL = SpecularModel(
    name="phong-normalized",
    numpy=specular_phong_normalized,
    formula="`k_s I_p (n+2)/(2π) max(R·V, 0)^n (N·L)`, 0 where `N·L <= 0` (Lewis 1994)",
    label="Phong, normalised",
    cosine=mirror_cosine_scalar,
    value=normalized_power_scalar,
    factor=phong_factor,
)
