"""The ``phong`` BSDF's own rules (Mitsuba 0.6): its energy rescale, its lobe-sampling
probability, and its two-lobe mixture (:class:`PhongMixture`) that the plugin and the
evaluator's environment estimator share.
"""

from __future__ import annotations

import drjit as dr

from .lobes import _as_lobe
from .terms import _local_normal, diffuse_brdf


#: ``k_d + k_s`` rounded up in float32 from exactly 1 is no violation of energy conservation.
ENERGY_TOLERANCE = 1e-6


def energy_scale(peak_reflectance, ensure_energy_conservation=True):
    """The factor Mitsuba 0.6's ``phong`` applies to both ``k_d`` and ``k_s``: ``0.99 / peak``
    where ``peak = max over channels of (k_d + k_s)`` exceeds 1, else 1.

    Parameters: ``peak_reflectance`` (a Python float); ``ensure_energy_conservation`` (the
    plugin's parameter of that name: ``False`` keeps the reflectances as they are).
    """
    peak = float(peak_reflectance)
    if ensure_energy_conservation and peak > 1.0 + ENERGY_TOLERANCE:
        return 0.99 / peak
    return 1.0


def specular_sampling_weight(diffuse_luminance, specular_luminance):
    """The probability that the ``phong`` BSDF samples its specular lobe (Mitsuba 0.6): the
    luminance of ``k_s`` over that of ``k_d + k_s``, clipped to [0, 1]; 0.5 for a black BSDF.

    Parameters: the two luminances, Python floats (Rec. 709 weights, as ``mi.luminance``).
    """
    total = float(diffuse_luminance) + float(specular_luminance)
    if total <= 0.0:
        return 0.5
    return min(max(float(specular_luminance) / total, 0.0), 1.0)


class PhongMixture:
    """The ``phong`` BSDF in its local frame (``N = +z``): ``k_d/pi + k_s lobe`` and its
    importance sampling, the lobe with probability ``w_s``
    (:func:`specular_sampling_weight`), else a cosine-weighted hemisphere (Lafortune &
    Willems 1994; Mitsuba 0.6 ``phong``). The plugin and the evaluator's environment
    estimator both use it, so that they sample and weigh the same distribution.

    Parameters: ``lobe`` (a name or object for :func:`lobe`); ``specular_weight`` ``w_s``
    (a Python float or Dr.Jit Float in [0, 1]); ``has_specular`` / ``has_diffuse``: which
    components are on (Python bools; with one off the other is sampled always).
    Directions follow the module's direction convention: ``wi`` is V, ``wo`` is L.
    """

    def __init__(self, lobe, specular_weight, has_specular=True, has_diffuse=True):
        self.lobe = _as_lobe(lobe)
        self.has_specular, self.has_diffuse = bool(has_specular), bool(has_diffuse)
        if self.has_specular and self.has_diffuse:
            self.specular_weight = specular_weight
        else:
            self.specular_weight = 1.0 if self.has_specular else 0.0

    def eval(self, diffuse, specular, wo, wi, exponent, normalized=True):
        """``f(wi, wo) cos(theta_o)`` for reflectances ``diffuse`` (k_d) and ``specular`` (k_s);
        zero unless both directions are above the surface (one-sided)."""
        import mitsuba as mi

        cos_i, cos_o = mi.Frame3f.cos_theta(wi), mi.Frame3f.cos_theta(wo)
        value = 0.0
        if self.has_specular:
            value = specular * self.lobe.eval(_local_normal(), wo, wi, exponent, normalized)
        if self.has_diffuse:
            value = value + diffuse * diffuse_brdf()
        return dr.select((cos_i > 0.0) & (cos_o > 0.0), value * cos_o, 0.0)

    def pdf(self, wo, wi, exponent):
        """The mixture's density of ``wo`` (per unit solid angle); zero below the horizon."""
        import mitsuba as mi

        pdf = 0.0
        if self.has_specular:
            pdf = self.specular_weight * self.lobe.pdf(wo, wi, exponent)
        if self.has_diffuse:
            pdf = pdf + (1.0 - self.specular_weight) * mi.warp.square_to_cosine_hemisphere_pdf(wo)
        valid = (mi.Frame3f.cos_theta(wi) > 0.0) & (mi.Frame3f.cos_theta(wo) > 0.0)
        return dr.select(valid, pdf, 0.0)

    def sample(self, sample1, sample2, wi, exponent):
        """A direction ``wo`` from the mixture: ``(wo, chose_specular)``.

        ``sample1`` (a uniform number) picks the component, ``sample2`` (a 2D uniform
        sample) the direction; :meth:`pdf` is the density of the result (the lobe's own
        density alone is not: both components may produce a direction).
        """
        import mitsuba as mi

        chose_specular = sample1 < self.specular_weight
        wo_diffuse = mi.warp.square_to_cosine_hemisphere(sample2)
        if not self.has_specular:
            return wo_diffuse, chose_specular & False
        wo_specular, _ = self.lobe.sample(sample2, wi, exponent)
        if not self.has_diffuse:
            return wo_specular, chose_specular | True
        return dr.select(chose_specular, wo_specular, wo_diffuse), chose_specular
