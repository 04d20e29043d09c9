"""The ``phong`` BSDF for Mitsuba 3: the lecture's specular model as a BRDF.

With ``lobe="phong"`` and ``normalized=true`` this is Mitsuba 0.6's modified Phong
(Lafortune & Willems 1994)::

    f(wi, wo) = k_d / pi + k_s (n+2)/(2 pi) max(0, wo . R(wi))^n,     R(wi) = 2 (N.wi) N - wi

zero unless both cosines are positive (one-sided, like ``roughplastic``). ``lobe="blinn"``
uses ``(N.H)^n`` with its exact normalisation; ``normalized=false`` is the lecture's raw
``k_s (V.R)^n`` taken literally as a BRDF (not energy conserving: see the tests).

Parameters: ``diffuse_reflectance`` (texture, 0.5), ``specular_reflectance`` (texture, 0.2),
``exponent`` (texture, 30), ``ambient_reflectance`` (texture, default: the diffuse one; not
used by Mitsuba's light transport, read by the lecture's evaluator), ``lobe`` (``phong`` or
``blinn``), ``normalized`` and ``ensure_energy_conservation`` (booleans, default true; a
string must be Mitsuba's spelling ``true`` / ``false``, in any case). Every texture must be
finite and >= 0 at every texel, where Mitsuba exposes its texels (see
:func:`_texel_bounds`); eval clamps at 0 what cannot be checked, so no value or pdf is
ever negative. :meth:`PhongBSDF.phong_parameters` reads them all back.

Directions follow the direction convention of :mod:`phongvsphys.model`. Mitsuba 3's BSDF
interface adds: ``eval`` returns ``f * cos(theta_o)``; components: 0 glossy, 1 diffuse (as
``roughplastic``).

Sampling mixes the specular lobe and a cosine-weighted hemisphere with probability
``w_s = lum(k_s) / (lum(k_d) + lum(k_s))`` for the lobe, ``lum`` the luminance of the mean
reflectance as in Mitsuba 0.6 (for textures and spectra, whose mean colour Mitsuba 3 does
not expose, ``Texture.mean()``, the mean over texels and channels). Each lobe samples
itself (:meth:`phongvsphys.model.SpecularLobe.sample`).

The formulas themselves are in :mod:`phongvsphys.model`; this file only wires them into
Mitsuba's BSDF interface.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import drjit as dr
import mitsuba as mi
import numpy as np

from .. import model
from ..materials import PhongEquivalent

PARAMETERS = ("diffuse_reflectance", "specular_reflectance", "exponent", "ambient_reflectance",
              "lobe", "normalized", "ensure_energy_conservation")

#: Classes whose traversed parameters are RGB-to-spectrum coefficients in spectral variants.
SPECTRAL_COEFFICIENT_NODES = ("SRGBReflectanceSpectrum", "BitmapTexture")

#: Mitsuba's XML spellings of a boolean (its parser lower-cases the value first).
BOOLEAN_SPELLINGS = {"true": True, "false": False}


@dataclass(frozen=True)
class PhongParameters:
    """What a ``phong`` BSDF holds, as :meth:`PhongBSDF.phong_parameters` returns it.

    Values are those of the last ``parameters_changed`` (at load, and after each
    ``params.update()``).

    - ``diffuse_reflectance``, ``specular_reflectance``, ``ambient_reflectance``,
      ``exponent_texture``: the ``mi.Texture`` objects themselves. Without an
      ``ambient_reflectance`` parameter the ambient texture *is* the diffuse one
      (``ambient_given`` is then ``False``).
    - ``diffuse_rgb``, ``specular_rgb``, ``ambient_rgb``: a constant texture's colour as a
      3-tuple of floats (a monochrome variant's one channel repeated); ``None`` for a
      spatially varying texture, and in spectral variants (a spectrum has no RGB).
    - ``exponent``: the constant exponent n as a float; ``None`` if it is a texture.
    - ``lobe``: the lobe object (which is also its name, ``"phong"`` or ``"blinn"``); ``normalized``, ``ensure_energy_conservation``:
      the boolean parameters.
    - ``energy_scale``: the factor eval applies to ``k_d`` and ``k_s``: ``0.99 / max(k_d + k_s)``
      when ``ensure_energy_conservation`` is on and that maximum exceeds 1 (Mitsuba 0.6), else 1.
    - ``specular_sampling_weight``: the probability ``w_s`` of sampling the specular lobe when
      both components are enabled.
    """

    # (The textures are left out of the repr: theirs run to dozens of lines each.)
    diffuse_reflectance: object = field(repr=False)
    specular_reflectance: object = field(repr=False)
    ambient_reflectance: object = field(repr=False)
    exponent_texture: object = field(repr=False)
    diffuse_rgb: tuple | None
    specular_rgb: tuple | None
    ambient_rgb: tuple | None
    exponent: float | None
    lobe: str
    normalized: bool
    ensure_energy_conservation: bool
    ambient_given: bool
    energy_scale: float
    specular_sampling_weight: float

    def equivalent(self, diffuse=None) -> PhongEquivalent:
        """These parameters as the project's one Phong material type: ``k_d``, ``k_s``, ``n``,
        the lobe and both flags, the coefficients as written (not rescaled).

        Parameter ``diffuse``: the ``k_d`` to use (e.g. a texture's mean); default the constant
        ``diffuse_rgb``. Raises ``ValueError`` naming what is a texture where a constant is needed.
        """
        diffuse = self.diffuse_rgb if diffuse is None else tuple(float(c) for c in diffuse)
        for what, value in (("diffuse_reflectance", diffuse), ("specular_reflectance", self.specular_rgb),
                            ("exponent", self.exponent)):
            if value is None:
                raise ValueError(f"the phong BSDF's {what} is a texture, not a constant")
        return PhongEquivalent(tuple(diffuse), tuple(self.specular_rgb), float(self.exponent), self.lobe,
                               normalized=bool(self.normalized),
                               ensure_energy_conservation=bool(self.ensure_energy_conservation))


def _as_float(value):
    """A Python float from a Python number or a Dr.Jit array (its mean over entries)."""
    return float(np.mean(np.asarray(dr.detach(value), dtype=np.float64)))


def _texel_bounds(texture):
    """``(lowest, highest)`` value that ``texture`` can return, as far as Mitsuba exposes them.

    They are the extremes of the texture's traversed floating-point parameters: a bitmap's
    texels (``data``), a constant's ``value``, a checkerboard's two colours. Mitsuba's
    textures interpolate between those with non-negative weights that sum to 1 (nearest or
    bilinear filtering), so they bound ``eval``. In spectral variants an sRGB colour or bitmap
    is stored as coefficients of the RGB-to-spectrum model (Jakob & Hanika 2019), negative as
    often as not, whose spectra are non-negative by construction: those count as a lowest
    value of 0 and an unknown highest. An unknown bound is ``None`` (both are, where the
    texture traverses no floating-point parameter).

    Parameter ``texture``: a ``mi.Texture``.
    """
    params = mi.traverse(texture)
    lows, highs, coefficients = [], [], False
    for key in params.keys():
        value, node = params[key], params.properties[key][2]
        if not (dr.is_array_v(value) and dr.is_float_v(value)):
            continue  # a transform (to_uv) or an integer
        if mi.is_spectral and node.class_name().startswith(SPECTRAL_COEFFICIENT_NODES):
            coefficients = True
            continue
        values = np.asarray(value, dtype=np.float64)
        lows.append(float(np.min(values)))
        highs.append(float(np.max(values)))
    lowest = min(lows + [0.0] * coefficients) if (lows or coefficients) else None
    highest = max(highs) if highs and not coefficients else None
    return lowest, highest


def _check_texture(texture, name):
    """Refuse a texture with a negative or non-finite value; return ``(mean, max, checked)``.

    Parameters: ``texture``, a ``mi.Texture``; ``name``, the parameter it was given as (for
    the message). ``max`` is ``Texture.max()`` where the texture implements it (few do), else
    its highest texel (:func:`_texel_bounds`), else its mean. ``checked`` says whether its
    lowest value was known; where it is not, only the mean can be checked and eval clamps at 0.
    """
    mean = _as_float(texture.mean())
    lowest, highest = _texel_bounds(texture)
    try:
        maximum = _as_float(texture.max())
    except RuntimeError:  # "Texture::max(): not implemented" (bitmaps, checkerboards, ...)
        maximum = mean if highest is None else highest
    checked = lowest is not None
    lowest = lowest if checked else mean
    if not all(math.isfinite(v) for v in (mean, maximum, lowest)) or lowest < 0.0:
        raise ValueError(f"phong: parameter '{name}' must be finite and >= 0 everywhere, got "
                         f"{'minimum' if checked else 'mean'} {lowest!r} (mean {mean!r}, max {maximum!r})")
    return mean, maximum, checked


def _boolean(props, name, default):
    """The boolean parameter ``name`` of ``props``, or ``default`` when it is absent.

    Accepts a bool (``<boolean>`` in XML, a Python bool in a dict) and Mitsuba's XML
    spellings ``"true"`` / ``"false"`` in any case: ``bool("false")`` would be ``True``.
    Anything else raises ``ValueError`` naming the parameter and the value.
    """
    if name not in props:
        return default
    value = props.get(name)
    if isinstance(value, bool):
        return value
    if isinstance(value, str) and value.lower() in BOOLEAN_SPELLINGS:
        return BOOLEAN_SPELLINGS[value.lower()]
    raise ValueError(f"phong: parameter '{name}' must be a boolean (true or false), got {value!r}")


def _constant_rgb(texture):
    """The colour of a constant texture as a 3-tuple of floats in RGB and monochrome variants
    (grey repeated); ``None`` for a spatially varying texture or in a spectral variant."""
    if mi.is_spectral or texture.is_spatially_varying():
        return None
    value = np.asarray(dr.detach(texture.eval(dr.zeros(mi.SurfaceInteraction3f))), dtype=np.float64).reshape(-1)
    return tuple(float(v) for v in np.broadcast_to(value[:3] if value.size >= 3 else value[:1], 3))


#: The energy-rescale warnings already logged in this process (:meth:`PhongBSDF.parameters_changed`).
_ENERGY_WARNINGS: set = set()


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
            self.m_ambient_given = "ambient_reflectance" in props
            self.m_ambient = props.get_texture("ambient_reflectance") if self.m_ambient_given else self.m_diffuse

            try:
                self.m_lobe = model.lobe(str(props.get("lobe", "phong")))
            except ValueError as error:
                raise ValueError(f"phong: parameter 'lobe': {error}") from None
            self.m_normalized = _boolean(props, "normalized", True)
            self.m_ensure_energy = _boolean(props, "ensure_energy_conservation", True)
            self.m_warned = False
            self.m_warned_unchecked = set()

            glossy = mi.BSDFFlags.GlossyReflection | mi.BSDFFlags.FrontSide
            diffuse = mi.BSDFFlags.DiffuseReflection | mi.BSDFFlags.FrontSide
            self.m_components = [glossy, diffuse]
            self.m_flags = glossy | diffuse
            self.parameters_changed([])

        # ---- parameters -----------------------------------------------------------------

        def parameters_changed(self, keys):
            """Validate parameters and recompute the energy scale and the sampling weight."""
            checks = {name: _check_texture(texture, name) for name, texture in (
                ("diffuse_reflectance", self.m_diffuse), ("specular_reflectance", self.m_specular),
                ("ambient_reflectance", self.m_ambient), ("exponent", self.m_exponent))}
            for name, (_, _, checked) in checks.items():
                if not checked and name not in self.m_warned_unchecked:
                    mi.Log(mi.LogLevel.Warn, f"phong: cannot check the texels of '{name}' for negative "
                                             f"values; eval clamps them at 0")
                    self.m_warned_unchecked.add(name)
            kd_mean, kd_max, _ = checks["diffuse_reflectance"]
            ks_mean, ks_max, _ = checks["specular_reflectance"]

            # Mitsuba 0.6: if max(k_d + k_s) > 1, warn once and scale both down to 0.99.
            peak = self._peak_reflectance(kd_max, ks_max)
            scale = model.energy_scale(peak, self.m_ensure_energy)
            if scale != 1.0:
                message = (f"phong{' ' + repr(self.id()) if self.id() else ''}: max(k_d + k_s) = {peak:.4g} > 1 "
                           f"violates energy conservation; "
                           f"scaling both by {scale:.4g} (set ensure_energy_conservation=false to keep them)")
                # Once per process and message: a tool loads one scene many times (a budget's
                # renderers, convert's fits), and each load made a new instance that warned again.
                if not self.m_warned and message not in _ENERGY_WARNINGS:
                    mi.Log(mi.LogLevel.Warn, message)
                    _ENERGY_WARNINGS.add(message)
                self.m_warned = True
            kd_lum, ks_lum = self._mean_luminance(self.m_diffuse, kd_mean), self._mean_luminance(self.m_specular, ks_mean)
            # Clipped to [0, 1]: a probability, even for textures whose mean alone was checked.
            weight = model.specular_sampling_weight(kd_lum, ks_lum)
            self.m_scale_value, self.m_specular_weight_value = scale, weight
            # Opaque, not literals: new parameter values (an optimiser's steps) then reuse the
            # compiled kernels instead of baking new constants into new ones.
            self.m_scale = dr.opaque(mi.Float, scale)
            self.m_specular_weight = dr.opaque(mi.Float, weight)

        def phong_parameters(self):
            """This BSDF's parameters and derived values, as a frozen :class:`PhongParameters`.

            The one public way to read a ``phong`` BSDF from outside: its textures and their
            constant colours, the exponent, lobe name, booleans, energy scale and sampling weight.
            """
            exponent = None
            if not self.m_exponent.is_spatially_varying():
                exponent = _as_float(self.m_exponent.eval_1(dr.zeros(mi.SurfaceInteraction3f)))
            return PhongParameters(
                diffuse_reflectance=self.m_diffuse, specular_reflectance=self.m_specular,
                ambient_reflectance=self.m_ambient, exponent_texture=self.m_exponent,
                diffuse_rgb=_constant_rgb(self.m_diffuse), specular_rgb=_constant_rgb(self.m_specular),
                ambient_rgb=_constant_rgb(self.m_ambient), exponent=exponent, lobe=self.m_lobe,
                normalized=self.m_normalized, ensure_energy_conservation=self.m_ensure_energy,
                ambient_given=self.m_ambient_given, energy_scale=self.m_scale_value,
                specular_sampling_weight=self.m_specular_weight_value)

        def _mean_luminance(self, texture, mean):
            """Luminance (Rec. 709 / sRGB weights) of a constant colour; ``mean`` for anything else."""
            rgb = _constant_rgb(texture)
            return float(np.asarray(rgb) @ np.array([0.2126, 0.7152, 0.0722])) if rgb is not None else mean

        def _peak_reflectance(self, kd_max, ks_max):
            """``max over channels of (k_d + k_s)``, as Mitsuba 0.6 bounds it.

            Exact for constant colours (RGB and mono variants); for textures, or spectra,
            whose channels cannot be paired up, ``max(k_d) + max(k_s)`` bounds it from above
            (each ``max`` from :func:`_check_texture`: a texture's brightest texel).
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
            return (f"PhongBSDF[lobe={self.m_lobe.name}, normalized={self.m_normalized}, "
                    f"diffuse_reflectance={self.m_diffuse}, specular_reflectance={self.m_specular}, "
                    f"exponent={self.m_exponent}]")

        # ---- the model ------------------------------------------------------------------

        def _lobes(self, ctx):
            """Which components the context enables: (specular, diffuse) as Python bools."""
            return (ctx.is_enabled(mi.BSDFFlags.GlossyReflection, 0),
                    ctx.is_enabled(mi.BSDFFlags.DiffuseReflection, 1))

        def _mixture(self, ctx):
            """The BSDF's mixture of lobes (:class:`phongvsphys.model.PhongMixture`) for ``ctx``'s components."""
            has_specular, has_diffuse = self._lobes(ctx)
            return model.PhongMixture(self.m_lobe, self.m_specular_weight, has_specular, has_diffuse)

        @staticmethod
        def _non_negative(value):
            """A texture value clamped at 0: a no-op for the textures validated at load, and
            the guarantee for those whose texels Mitsuba does not expose."""
            # A select, not dr.maximum: at a value of exactly 0 (where a fit's projection puts
            # a channel) maximum's derivative goes to the constant and the channel never recovers.
            return dr.select(value < 0.0, 0.0, value)

        def _eval_pdf(self, ctx, si, wo, active):
            """BSDF value times cos(theta_o), and the sampling density of ``wo``."""
            mixture = self._mixture(ctx)
            wi = si.wi
            active = active & (mi.Frame3f.cos_theta(wi) > 0.0) & (mi.Frame3f.cos_theta(wo) > 0.0)
            exponent = self._non_negative(self.m_exponent.eval_1(si, active))
            # Textures are evaluated only for the components the context enables.
            k_s = self._non_negative(self.m_specular.eval(si, active)) if mixture.has_specular else 0.0
            k_d = self._non_negative(self.m_diffuse.eval(si, active)) if mixture.has_diffuse else 0.0
            # (wo, wi) as (L, V): see phongvsphys.model, "Direction convention" (reciprocal either way).
            value = mi.UnpolarizedSpectrum(mixture.eval(k_d, k_s, wo, wi, exponent, self.m_normalized)) * self.m_scale
            pdf = mi.Float(mixture.pdf(wo, wi, exponent))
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

            exponent = dr.detach(self._non_negative(self.m_exponent.eval_1(si, active)))
            # The pdf of the mixture is computed by _eval_pdf below (both components may give wo).
            bs.wo, choose_specular = self._mixture(ctx).sample(sample1, sample2, si.wi, exponent)
            choose_specular = active & choose_specular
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
