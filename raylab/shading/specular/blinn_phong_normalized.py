"""Normalised Blinn-Phong: Giesen's exact energy-conserving factor times the Blinn-Phong lobe."""

from __future__ import annotations

import numpy as np

from raylab.shading.registry import SpecularModel, normalized_power, normalized_power_scalar, specular_lobe
from raylab.shading.specular.blinn_phong import half_vector_cosine, half_vector_cosine_scalar

__all__ = ["MODEL", "giesen_factor", "specular_blinn_phong_normalized"]


def giesen_factor(shininess):
    """Giesen's exact normalisation of the Blinn-Phong lobe, ``(n+2)(n+4) / (8π (2^(-n/2) + n))``.

    Parameters
    ----------
    shininess : (...) float ndarray
        The exponent ``n >= 0``, finite; the factor is computed in its dtype.

    Returns
    -------
    (...) ndarray: ``1/π`` at ``n = 0``, about ``(n + 6)/(8π)`` for large ``n``.

    Notes
    -----
    With it, ``∫ factor · (n·h)^n · cos θ_i dω_i = 1`` over the hemisphere when the viewer is
    on the normal (the view for which Giesen's integral has this closed form). The common
    approximation ``(n + 8)/(8π)`` (Real-Time Rendering, 3rd ed.) is 7% larger at n = 10, 2%
    at n = 100.

    References
    ----------
    F. Giesen, "Derivation of Phong and Blinn-Phong BRDF normalization factors" (2009),
    http://www.farbrausch.de/~fg/stuff/phong.pdf.

    Examples
    --------
    >>> round(float(giesen_factor(np.float64(0.0)) * np.pi), 12)
    1.0
    """
    t = shininess.dtype.type
    with np.errstate(over="ignore", under="ignore"):
        return (shininess + t(2)) * (shininess + t(4)) / (t(8 * np.pi) * (np.power(t(2), -shininess / t(2)) + shininess))


def specular_blinn_phong_normalized(ns, wi, wo, shininess):
    """Energy-normalised Blinn-Phong: ``giesen(n) · max(ns·h, 0)^n · max(ns·wi, 0)``.

    Parameters
    ----------
    ns, wi, wo : (..., 3) float array_like
        Unit shading normal, direction to the light, direction to the viewer.
    shininess : float or (...) array_like
        Exponent ``n >= 0``, finite.

    Returns
    -------
    (...) ndarray
        ``f_spec >= 0`` (per steradian: the BRDF over ``k_s``, times ``cos θ_i``); exactly 0
        where ``ns·wi <= 0`` or ``wi + wo = 0``, as :func:`specular_blinn_phong`.

    Notes
    -----
    The Blinn-Phong lobe scaled by :func:`giesen_factor` and multiplied by the irradiance
    cosine ``ns·wi`` that the factor is derived with (see
    :func:`raylab.shading.registry.normalized_power`): at normal view the lobe integrates to 1
    over the hemisphere of light directions, for every exponent, so a sharper highlight is a
    brighter one instead of a smaller one. In GL's units the diffuse term is ``k_d (N·L)``
    (π times the Lambert BRDF ``k_d / π``), so for a physical pair scale ``k_s`` by π.

    References
    ----------
    F. Giesen, "Derivation of Phong and Blinn-Phong BRDF normalization factors" (2009);
    Blinn (1977), Models of light reflection for computer synthesized pictures, SIGGRAPH.

    Examples
    --------
    >>> round(float(specular_blinn_phong_normalized([0, 0, 1], [0, 0, 1], [0, 0, 1], 0.0) * np.pi), 12)
    1.0
    """
    return specular_lobe(half_vector_cosine, normalized_power, giesen_factor, ns, wi, wo, shininess)


MODEL = SpecularModel(
    name="blinn-phong-normalized",
    numpy=specular_blinn_phong_normalized,
    formula="`k_s I_p (n+2)(n+4)/(8π(2^(-n/2)+n)) max(N·H, 0)^n (N·L)`, 0 where `N·L <= 0` (Giesen 2009)",
    label="Blinn-Phong, normalised",
    cosine=half_vector_cosine_scalar,
    value=normalized_power_scalar,
    factor=giesen_factor,
)
