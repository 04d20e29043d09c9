"""Microfacet roughness and Fresnel reflectance at normal incidence, as Phong exponents and colours.

- Roughness: Walter et al. 2007, "Microfacet models for refraction through rough
  surfaces", eq. 31: the Phong microfacet distribution ``(n+2)/(2 pi) cos^n theta_m``
  matches Beckmann's at ``n = 2/alpha^2 - 2``; GGX needs ``n = 4/alpha^2 - 4`` (its peak is
  twice as curved; derivation in :func:`blinn_exponent_from_alpha`). That is a lobe around
  the *half vector* (Blinn). A mirror lobe ``(V.R)^n`` is about four times narrower in the
  half angle (``cos(2t)^n ~ cos(t)^(4n)``), so it takes a quarter of that exponent.
- Colour: a conductor's specular colour is its Fresnel reflectance at normal incidence,
  ``F0 = ((eta-1)^2 + k^2) / ((eta+1)^2 + k^2)``, times ``specular_reflectance``; a
  dielectric coat's is ``((eta-1)/(eta+1))^2`` (Born & Wolf, Principles of Optics, 1.5.3).
"""

from __future__ import annotations

import numpy as np


#: Microfacet distributions the roughness mapping knows (Mitsuba's names).
DISTRIBUTIONS = ("beckmann", "ggx")


#: Roughness standing in for a perfectly smooth (delta) BSDF: its Blinn exponent
#: ``2/0.01^2 - 2 = 19998`` gives a highlight about 1 degree wide at half maximum (half
#: angle ``sqrt(2 ln 2 / n)`` = 0.48 degrees, doubled in the reflected direction), below a
#: pixel of the project's renders, while staying finite (a delta lobe has no Phong exponent).
MIRROR_ALPHA = 0.01


#: Smallest and largest roughness a stand-in gets: a floor for huge exponents (near-delta
#: lobes), and a ceiling where the microfacet lobes stop being peaked.
ALPHA_RANGE = (1e-3, 1.0)


def _check_distribution(distribution: str) -> str:
    if distribution not in DISTRIBUTIONS:
        raise ValueError(f"distribution must be one of {DISTRIBUTIONS}, got {distribution!r}")
    return distribution


def blinn_exponent_from_alpha(alpha, distribution: str = "beckmann"):
    """The Blinn exponent ``n`` whose lobe matches microfacet roughness ``alpha``.

    Parameters: ``alpha`` (scalar or array, > 0); ``distribution`` "beckmann" or "ggx".

    Derivation (Taylor expansion of ``ln D`` at ``theta_m = 0``, with ``tan^2 t = t^2 + O(t^4)``
    and ``-ln cos t = t^2/2 + O(t^4)``):

    - Beckmann, ``D = exp(-tan^2 t / alpha^2) / (pi alpha^2 cos^4 t)``:
      ``ln D = ln D(0) - (1/alpha^2 - 2) t^2 + O(t^4)``;
    - GGX, ``D = alpha^2 / (pi cos^4 t (alpha^2 + tan^2 t)^2)``:
      ``ln D = ln D(0) + 2 t^2 - 2 ln(1 + t^2/alpha^2) = ln D(0) - (2/alpha^2 - 2) t^2 + O(t^4)``;
    - the Phong distribution ``(n+2)/(2 pi) cos^n t``: ``ln D = ln D(0) - (n/2) t^2 + O(t^4)``.

    Equal curvature at the peak gives ``n = 2/alpha^2 - 4`` (Beckmann) and ``n = 4/alpha^2 - 4``
    (GGX). Equal peak height ``D(0)`` gives ``n = 2/alpha^2 - 2`` for both (``D(0) = 1/(pi
    alpha^2)`` for both); that is Walter et al. 2007's eq. 31. For Beckmann the two agree to
    leading order (they differ by 2 in ``n``, 4% at alpha 0.2), and Walter's form is kept.
    For GGX they differ by a factor 2: its long tails hold part of the mass, so its core is
    narrower than a Beckmann lobe of equal alpha; a Phong lobe can only match the core, so GGX
    maps by curvature, ``n = 4/alpha^2 - 4``.
    """
    a2 = np.asarray(alpha, dtype=np.float64) ** 2
    if _check_distribution(distribution) == "ggx":
        return 4.0 / a2 - 4.0
    return 2.0 / a2 - 2.0


def phong_exponent_from_alpha(alpha, lobe: str = "blinn", distribution: str = "beckmann"):
    """Exponent for ``lobe`` ("blinn": N.H; "phong": V.R, a quarter of Blinn's) matching ``alpha``.

    Parameters: ``alpha`` roughness (scalar or array); ``lobe``; ``distribution`` of the
    microfacet model, "beckmann" or "ggx" (see :func:`blinn_exponent_from_alpha`).
    """
    n = blinn_exponent_from_alpha(alpha, distribution)
    if lobe == "blinn":
        return n
    if lobe == "phong":
        return n / 4.0
    raise ValueError(f"lobe must be 'phong' or 'blinn', got {lobe!r}")


def alpha_from_phong_exponent(exponent, lobe: str = "blinn", distribution: str = "beckmann"):
    """Inverse of :func:`phong_exponent_from_alpha`.

    Parameters: ``exponent`` n >= 0; ``lobe``; ``distribution``. Beckmann:
    ``alpha = sqrt(2/(n_blinn + 2))``; GGX: ``alpha = sqrt(4/(n_blinn + 4))``, with
    ``n_blinn = n`` for the Blinn lobe and ``4 n`` for the mirror lobe.
    """
    if lobe not in ("phong", "blinn"):
        raise ValueError(f"lobe must be 'phong' or 'blinn', got {lobe!r}")
    n = np.asarray(exponent, dtype=np.float64)
    n_blinn = n if lobe == "blinn" else 4.0 * n
    if _check_distribution(distribution) == "ggx":
        return np.sqrt(4.0 / (n_blinn + 4.0))
    return np.sqrt(2.0 / (n_blinn + 2.0))


def conductor_f0(eta, k):
    """Fresnel reflectance of a conductor (complex IOR ``eta + i k``) at normal incidence."""
    eta, k = np.asarray(eta, dtype=np.float64), np.asarray(k, dtype=np.float64)
    return ((eta - 1.0) ** 2 + k ** 2) / ((eta + 1.0) ** 2 + k ** 2)


def dielectric_f0(eta):
    """Fresnel reflectance of a dielectric interface of relative IOR ``eta`` at normal incidence."""
    eta = np.asarray(eta, dtype=np.float64)
    return ((eta - 1.0) / (eta + 1.0)) ** 2


def dielectric_eta_from_f0(f0):
    """The relative IOR whose normal-incidence reflectance is ``f0``: ``(1 + sqrt F0)/(1 - sqrt F0)``.

    ``f0`` is clamped to [0, 0.81] (IOR 19 at most).
    """
    s = np.sqrt(np.clip(np.asarray(f0, dtype=np.float64), 0.0, 0.81))
    return (1.0 + s) / (1.0 - s)
