"""The ``phong`` BSDF for Mitsuba 3: the lecture's specular model as a BRDF.

With ``lobe="phong"`` and ``normalized=true`` this is Mitsuba 0.6's modified Phong
(Lafortune & Willems 1994)::

    f(wi, wo) = k_d / pi + k_s (n+2)/(2 pi) max(0, wo . R(wi))^n,     R(wi) = 2 (N.wi) N - wi

zero unless both cosines are positive (one-sided, like ``roughplastic``). ``lobe="blinn"``
uses ``(N.H)^n`` with its exact normalisation; ``normalized=false`` is the lecture's raw
``k_s (V.R)^n`` taken literally as a BRDF (not energy conserving: see the tests).

Mitsuba 3 conventions: ``si.wi`` and ``wo`` are in the local shading frame (N = +z), and
``eval`` returns ``f * cos(theta_o)``. Components: 0 glossy, 1 diffuse (as ``roughplastic``).

Sampling mixes the specular lobe and a cosine-weighted hemisphere with probability
``w_s = lum(k_s) / (lum(k_d) + lum(k_s))`` for the lobe, ``lum`` the luminance of the mean
reflectance as in Mitsuba 0.6 (for textures and spectra, whose mean colour Mitsuba 3 does
not expose, ``Texture.mean()``, the mean over texels and channels). The
mirror lobe is sampled as ``cos a = u^(1/(n+1))`` around R, the Blinn lobe the same way
around N for the half vector, with the Jacobian ``1/(4 wo.H)``.

The formulas themselves are in :mod:`phongvsphys.model`; this file only wires them into
Mitsuba's BSDF interface.
"""

from __future__ import annotations

import math

import drjit as dr
import mitsuba as mi
import numpy as np

from .. import model

PARAMETERS = ("diffuse_reflectance", "specular_reflectance", "exponent", "ambient_reflectance",
              "lobe", "normalized", "ensure_energy_conservation")


def _as_float(value):
    """A Python float from a Python number or a Dr.Jit array (its mean over entries)."""
    return float(np.mean(np.asarray(dr.detach(value), dtype=np.float64)))


def _texture_range(texture):
    """(mean, max) of a texture as Python floats, for validation and sampling weights."""
    mean = _as_float(texture.mean())
    try:
        maximum = _as_float(texture.max())
    except Exception:  # not every texture implements max(); the mean is then our best bound
        maximum = mean
    return mean, maximum


def _check_reflectance(texture, name):
    mean, maximum = _texture_range(texture)
    if not (math.isfinite(mean) and math.isfinite(maximum)) or mean < 0.0:
        raise ValueError(f"phong: parameter '{name}' must be finite and >= 0, got mean {mean}, max {maximum}")
    return mean, maximum


def make_phong_bsdf_class():
    """Define the ``phong`` BSDF class for the *active* variant (``mi.BSDF`` differs per variant)."""

    class PhongBSDF(mi.BSDF):
        """Modified Phong / Blinn-Phong BSDF; parameters as in the module docstring."""

        def __init__(self, props):
            mi.BSDF.__init__(self, props)
            for key in props.keys():
                if key not in PARAMETERS:
                    raise ValueError(f"phong: unknown parameter '{key}' = {props[key]!r} "
                                     f"(known: {', '.join(PARAMETERS)})")

            self.m_diffuse = props.get_texture("diffuse_reflectance", 0.5)
            self.m_specular = props.get_texture("specular_reflectance", 0.2)
            self.m_exponent = props.get_texture("exponent", 30.0)
            self.m_ambient = (props.get_texture("ambient_reflectance")
                              if "ambient_reflectance" in props else self.m_diffuse)

            self.m_lobe = str(props.get("lobe", "phong"))
            if self.m_lobe not in model.LOBES:
                raise ValueError(f"phong: parameter 'lobe' must be one of {model.LOBES}, got {self.m_lobe!r}")
            self.m_normalized = bool(props.get("normalized", True))
            self.m_ensure_energy = bool(props.get("ensure_energy_conservation", True))
            self.m_warned = False

            glossy = mi.BSDFFlags.GlossyReflection | mi.BSDFFlags.FrontSide
            diffuse = mi.BSDFFlags.DiffuseReflection | mi.BSDFFlags.FrontSide
            self.m_components = [glossy, diffuse]
            self.m_flags = glossy | diffuse
            self.parameters_changed([])

        # ---- parameters -----------------------------------------------------------------

        def parameters_changed(self, keys):
            """Validate parameters and recompute the energy scale and the sampling weight."""
            kd_mean, kd_max = _check_reflectance(self.m_diffuse, "diffuse_reflectance")
            ks_mean, ks_max = _check_reflectance(self.m_specular, "specular_reflectance")
            _check_reflectance(self.m_ambient, "ambient_reflectance")
            n_mean, n_max = _texture_range(self.m_exponent)
            if not (math.isfinite(n_mean) and math.isfinite(n_max)) or n_mean < 0.0:
                raise ValueError(f"phong: parameter 'exponent' must be finite and >= 0, got {n_mean}")

            # Mitsuba 0.6: if max(k_d + k_s) > 1, warn once and scale both down to 0.99.
            peak = self._peak_reflectance(kd_max, ks_max)
            scale = 1.0
            # (The 1e-6 keeps k_d + k_s = 1, rounded up in float32, from counting as a violation.)
            if self.m_ensure_energy and peak > 1.0 + 1e-6:
                scale = 0.99 / peak
                if not self.m_warned:
                    mi.Log(mi.LogLevel.Warn,
                           f"phong: max(k_d + k_s) = {peak:.4g} > 1 violates energy conservation; "
                           f"scaling both by {scale:.4g} (set ensure_energy_conservation=false to keep them)")
                    self.m_warned = True
            # Opaque, not literals: new parameter values (an optimiser's steps) then reuse the
            # compiled kernels instead of baking new constants into new ones.
            self.m_scale = dr.opaque(mi.Float, scale)
            kd_lum, ks_lum = self._mean_luminance(self.m_diffuse, kd_mean), self._mean_luminance(self.m_specular, ks_mean)
            total = kd_lum + ks_lum
            self.m_specular_weight = dr.opaque(mi.Float, ks_lum / total if total > 0 else 0.5)

        @staticmethod
        def _constant_rgb(texture):
            """The colour of a constant texture in an RGB variant, else ``None``."""
            if not mi.is_rgb or texture.is_spatially_varying():
                return None
            value = np.asarray(dr.detach(texture.eval(dr.zeros(mi.SurfaceInteraction3f))), dtype=np.float64)
            return value.reshape(-1)[:3] if value.size >= 3 else None

        def _mean_luminance(self, texture, mean):
            """Luminance (Rec. 709 / sRGB weights) of a constant colour; ``mean`` for anything else."""
            rgb = self._constant_rgb(texture)
            return float(rgb @ np.array([0.2126, 0.7152, 0.0722])) if rgb is not None else mean

        def _peak_reflectance(self, kd_max, ks_max):
            """``max over channels of (k_d + k_s)``, as Mitsuba 0.6 bounds it.

            Exact for constant colours (RGB and mono variants); for textures, or spectra,
            whose channels cannot be paired up, ``max(k_d) + max(k_s)`` bounds it from above.
            """
            if mi.is_spectral or self.m_diffuse.is_spatially_varying() or self.m_specular.is_spatially_varying():
                return kd_max + ks_max
            si = dr.zeros(mi.SurfaceInteraction3f)
            total = np.asarray(dr.detach(self.m_diffuse.eval(si) + self.m_specular.eval(si)), dtype=np.float64)
            return float(total.max())

        def traverse(self, callback):
            flags = mi.ParamFlags.Differentiable
            callback.put("diffuse_reflectance", self.m_diffuse, flags)
            callback.put("specular_reflectance", self.m_specular, flags)
            callback.put("exponent", self.m_exponent, flags)

        def to_string(self):
            return (f"PhongBSDF[lobe={self.m_lobe}, normalized={self.m_normalized}, "
                    f"diffuse_reflectance={self.m_diffuse}, specular_reflectance={self.m_specular}, "
                    f"exponent={self.m_exponent}]")

        # ---- the model ------------------------------------------------------------------

        def _lobes(self, ctx):
            """Which components the context enables: (specular, diffuse) as Python bools."""
            return (ctx.is_enabled(mi.BSDFFlags.GlossyReflection, 0),
                    ctx.is_enabled(mi.BSDFFlags.DiffuseReflection, 1))

        def _sampling_weight(self, has_specular, has_diffuse):
            if has_specular and has_diffuse:
                return self.m_specular_weight
            return 1.0 if has_specular else 0.0

        def _eval_pdf(self, ctx, si, wo, active):
            """BSDF value times cos(theta_o), and the sampling density of ``wo``."""
            has_specular, has_diffuse = self._lobes(ctx)
            wi = si.wi
            cos_i, cos_o = mi.Frame3f.cos_theta(wi), mi.Frame3f.cos_theta(wo)
            active = active & (cos_i > 0.0) & (cos_o > 0.0)
            normal = mi.Vector3f(0.0, 0.0, 1.0)
            exponent = self.m_exponent.eval_1(si, active)

            value = dr.zeros(mi.UnpolarizedSpectrum)
            pdf = mi.Float(0.0)
            w_s = self._sampling_weight(has_specular, has_diffuse)
            if has_specular:
                # wo plays the light direction L, wi the view direction V (reciprocal either way).
                cosine = model.lobe_cosine(self.m_lobe, normal, wo, wi)
                k_s = self.m_specular.eval(si, active)
                value += k_s * model.specular_brdf(self.m_lobe, cosine, exponent, self.m_normalized)
                if self.m_lobe == "phong":
                    lobe_pdf = model.cosine_power_pdf(cosine, exponent)
                else:
                    h = model.half_vector(wo, wi)
                    lobe_pdf = model.cosine_power_pdf(cosine, exponent) * \
                        model.half_vector_jacobian(dr.dot(wo, h))
                pdf += w_s * lobe_pdf
            if has_diffuse:
                value += self.m_diffuse.eval(si, active) * model.diffuse_brdf()
                pdf += (1.0 - w_s) * mi.warp.square_to_cosine_hemisphere_pdf(wo)
            value = value * (self.m_scale * cos_o)
            return (dr.select(active, value, 0.0), dr.select(active, pdf, 0.0))

        def eval(self, ctx, si, wo, active=True):
            value, _ = self._eval_pdf(ctx, si, wo, active)
            return mi.depolarizer(value) if mi.is_polarized else value

        def pdf(self, ctx, si, wo, active=True):
            _, pdf = self._eval_pdf(ctx, si, wo, active)
            return pdf

        def eval_pdf(self, ctx, si, wo, active=True):
            value, pdf = self._eval_pdf(ctx, si, wo, active)
            return (mi.depolarizer(value) if mi.is_polarized else value), pdf

        def sample(self, ctx, si, sample1, sample2, active=True):
            has_specular, has_diffuse = self._lobes(ctx)
            bs = dr.zeros(mi.BSDFSample3f)
            cos_i = mi.Frame3f.cos_theta(si.wi)
            active = active & (cos_i > 0.0)
            if not (has_specular or has_diffuse):
                return bs, dr.zeros(mi.Spectrum)

            w_s = self._sampling_weight(has_specular, has_diffuse)
            choose_specular = active & (sample1 < w_s)
            exponent = dr.detach(self.m_exponent.eval_1(si, active))

            # Specular: a cos^n lobe around R (mirror lobe) or around N for H (Blinn lobe).
            local, _ = model.sample_cosine_power(sample2, exponent)
            if self.m_lobe == "phong":
                axis = model.reflect(si.wi, mi.Vector3f(0.0, 0.0, 1.0))
                wo_specular = mi.Frame3f(axis).to_world(local)
            else:
                wo_specular = model.reflect_about(si.wi, local)
            wo_diffuse = mi.warp.square_to_cosine_hemisphere(sample2)

            bs.wo = dr.select(choose_specular, wo_specular, wo_diffuse)
            bs.eta = 1.0
            bs.sampled_component = dr.select(choose_specular, mi.UInt32(0), mi.UInt32(1))
            bs.sampled_type = dr.select(choose_specular, mi.UInt32(+mi.BSDFFlags.GlossyReflection),
                                        mi.UInt32(+mi.BSDFFlags.DiffuseReflection))

            value, pdf = self._eval_pdf(ctx, si, bs.wo, active)
            bs.pdf = pdf
            active = active & (pdf > 0.0)  # below-horizon lobe samples are rejected here
            weight = dr.select(active, value / dr.select(active, pdf, 1.0), 0.0)
            weight = mi.depolarizer(weight) if mi.is_polarized else weight
            return bs, weight

    return PhongBSDF
