"""The mapping between Phong materials and physically based Mitsuba BSDFs, both ways.

**Physical -> Phong** (:func:`phong_equivalent`, :func:`phong_stand_in`): which ``phong``
material stands in for a ``diffuse``, ``roughconductor``, ``conductor``, ``roughplastic``,
``plastic`` or ``principled`` BSDF (a ``phong`` BSDF gives its own parameters), and how far
it is from it in BRDF space (the metric of Ngan et al. 2005, as the fits use it).

**Phong -> physical** (:func:`stand_in`, :func:`physical_equivalent`): the physically based
BSDF that stands in for a Phong material *and keeps its directional albedo at normal
incidence*, per component (diffuse, specular) and per channel, while reflecting at most
what it receives at every incidence. The albedo is measured through Mitsuba's own
``sample`` (:func:`lobe_albedo`), so the stand-in is solved against the BSDF that renders.

- Roughness: Walter et al. 2007, "Microfacet models for refraction through rough
  surfaces", eq. 31: the Phong microfacet distribution ``(n+2)/(2 pi) cos^n theta_m``
  matches Beckmann's at ``n = 2/alpha^2 - 2``; GGX needs ``n = 4/alpha^2 - 4`` (its peak is
  twice as curved; derivation in :func:`blinn_exponent_from_alpha`). That is a lobe around
  the *half vector* (Blinn). A mirror lobe ``(V.R)^n`` is about four times narrower in the
  half angle (``cos(2t)^n ~ cos(t)^(4n)``), so it takes a quarter of that exponent.
- Colour: a conductor's specular colour is its Fresnel reflectance at normal incidence,
  ``F0 = ((eta-1)^2 + k^2) / ((eta+1)^2 + k^2)``, times ``specular_reflectance``; a
  dielectric coat's is ``((eta-1)/(eta+1))^2``. A coated (``roughplastic``/``plastic``)
  BSDF's diffuse colour is its measured diffuse albedo at normal incidence: Mitsuba's coat
  darkens ``diffuse_reflectance`` by its Fresnel transmission in and out and its internal
  reflection (to 89% at eta 1.5, 47% at eta 3.42, measured for a white base, alpha 0.2).
"""

from __future__ import annotations

import json
import math
import re
from dataclasses import dataclass, field, replace
from functools import lru_cache

import numpy as np

from . import model
from .materials import PhongEquivalent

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

#: Monte Carlo samples per albedo measurement of the stand-in solver (standard error of
#: the measured albedos below 0.1% of their value: the sample weights vary little).
SOLVER_SAMPLES = 16384


# --------------------------------------------------------------------------------------
# Roughness <-> exponent
# --------------------------------------------------------------------------------------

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


# --------------------------------------------------------------------------------------
# Physical -> Phong
# --------------------------------------------------------------------------------------

#: Mitsuba class names -> plugin names, for messages that name a BSDF as the scene does.
PLUGIN_NAMES = {
    "SmoothDiffuse": "diffuse", "RoughConductor": "roughconductor", "SmoothConductor": "conductor",
    "RoughPlastic": "roughplastic", "SmoothPlastic": "plastic", "Principled": "principled",
    "PrincipledThin": "principledthin", "PhongBSDF": "phong", "SmoothDielectric": "dielectric",
    "RoughDielectric": "roughdielectric", "ThinDielectric": "thindielectric", "BlendBSDF": "blendbsdf",
    "TwoSidedBRDF": "twosided", "MaskBSDF": "mask", "BumpMap": "bumpmap", "NormalMap": "normalmap",
    "NullBSDF": "null", "Measured": "measured", "MeasuredPolarized": "measured_polarized",
    "Polarizer": "polarizer", "Retarder": "retarder", "CircularPolarizer": "circular",
    "PPlastic": "pplastic", "Hair": "hair",
}

SUPPORTED = ("phong", "diffuse", "roughconductor", "conductor", "roughplastic", "plastic", "principled")


def plugin_name(bsdf) -> str:
    """The plugin name a scene uses for the loaded ``bsdf`` (``RoughConductor`` -> ``roughconductor``).

    Python plugins report the class name of their Python class; the project's ``phong``
    class is ``PhongBSDF``. Unknown classes give their class name in lower case.
    """
    cls = bsdf.class_name()
    if cls not in PLUGIN_NAMES and str(bsdf).startswith("PhongBSDF"):
        return "phong"
    return PLUGIN_NAMES.get(cls, cls.lower())


def _rgb(value) -> tuple[float, float, float]:
    a = np.asarray(value, dtype=np.float64).reshape(-1)
    if a.size == 1:
        a = np.repeat(a, 3)
    return tuple(float(x) for x in a[:3])


def _param(params, *names, default=None):
    for name in names:
        if name in params:
            return params[name]
    return default


def _scalar(params, *names, default=None) -> float:
    """A constant parameter as a Python float (its mean over channels); ``KeyError`` if textured."""
    value = _param(params, *names, default=default)
    if value is None:
        raise KeyError(names[0])
    return float(np.mean(np.asarray(value, dtype=np.float64)))


def phong_equivalent(bsdf, lobe: str = "blinn", shape_name: str = "") -> PhongEquivalent:
    """The Phong material that stands in for a loaded Mitsuba ``bsdf`` (see the module docstring).

    Parameter ``bsdf``: a ``mi.BSDF`` of one of :data:`SUPPORTED`. Parameter ``lobe``: lobe of
    the equivalent for physical BSDFs (a ``phong`` BSDF keeps its own). ``shape_name``: used
    only in the error message. A ``phong`` BSDF gives its coefficients as written, with its
    ``normalized`` and ``ensure_energy_conservation`` flags (``.rendered()`` applies the
    plugin's rescale). Smooth (delta) BSDFs get the exponent of :data:`MIRROR_ALPHA`. A
    ``twosided`` BSDF with one nested BSDF has that BSDF's equivalent.
    Raises ``ValueError`` naming the BSDF by its id and plugin name (and the shape) for any
    other plugin, a textured parameter or anisotropic roughness.
    """
    import mitsuba as mi

    params = mi.traverse(bsdf)
    name = plugin_name(bsdf)
    where = f" on shape '{shape_name}'" if shape_name else ""
    label = f"BSDF '{bsdf.id()}' ({name})" if bsdf.id() else f"BSDF of plugin '{name}'"
    try:
        if name == "twosided":
            params, name = _front_side(bsdf, params)
        return _phong_equivalent(bsdf, params, name, lobe)
    except (KeyError, TypeError) as exc:
        raise ValueError(f"{label}{where} has a textured parameter ({exc}); only constant parameters "
                         f"have a Phong equivalent") from None
    except ValueError as exc:
        raise ValueError(f"{label}{where}: {exc}") from None


def _front_side(bsdf, params):
    """(parameters, plugin name) of the BSDF inside a ``twosided`` one with one nested BSDF.

    Seen from either side it is that BSDF, so it has that BSDF's Phong equivalent; its
    albedo can be measured on the ``twosided`` BSDF itself (``wi`` on the front side).
    """
    if any(key.startswith("brdf_1.") for key in params.keys()):
        raise ValueError("a twosided BSDF with different front and back BSDFs has no single Phong equivalent")
    m = re.search(r"brdf\[0\] = (\w+)\[", str(bsdf))
    inner = m.group(1) if m else ""
    name = PLUGIN_NAMES.get(inner, "phong" if "PhongBSDF" in str(bsdf) else inner.lower())
    return {key[len("brdf_0."):]: params[key] for key in params.keys() if key.startswith("brdf_0.")}, name


def _isotropic_alpha(params) -> float:
    alpha_u = _scalar(params, "alpha.value", "alpha", "alpha_u.value")
    alpha_v = _scalar(params, "alpha.value", "alpha", "alpha_v.value")
    if not np.isclose(alpha_u, alpha_v, rtol=1e-6):
        raise ValueError(f"anisotropic roughness (alpha_u = {alpha_u:g}, alpha_v = {alpha_v:g}) "
                         f"has no isotropic Phong equivalent")
    return alpha_u


def _distribution(bsdf) -> str:
    m = re.search(r"distribution = (\w+)", str(bsdf))
    return m.group(1) if m else "beckmann"


def _tint(params) -> np.ndarray:
    """A BSDF's ``specular_reflectance`` (RGB), 1 where the scene leaves it at its default."""
    return np.asarray(_rgb(_param(params, "specular_reflectance.value", default=1.0)))


def _phong_equivalent(bsdf, params, name: str, lobe: str) -> PhongEquivalent:
    """:func:`phong_equivalent` on a BSDF, its traversed ``params`` and its plugin ``name``."""
    import mitsuba as mi

    mirror_n = float(phong_exponent_from_alpha(MIRROR_ALPHA, lobe))
    if name == "phong" and hasattr(bsdf, "phong_parameters"):
        # The plugin's one public reader (values as written, flags, and None for a texture).
        held = bsdf.phong_parameters()
        for what, value in (("diffuse_reflectance", held.diffuse_rgb), ("specular_reflectance", held.specular_rgb),
                            ("exponent", held.exponent)):
            if value is None:
                raise KeyError(what)
        return PhongEquivalent(_rgb(held.diffuse_rgb), _rgb(held.specular_rgb), float(held.exponent), held.lobe,
                               normalized=bool(held.normalized),
                               ensure_energy_conservation=bool(held.ensure_energy_conservation))
    if name == "phong":  # inside a twosided BSDF: read through traverse and its description
        # (which does not show ensure_energy_conservation: its default, on, is assumed)
        m = re.search(r"lobe=(\w+)", str(bsdf))
        return PhongEquivalent(_rgb(params["diffuse_reflectance.value"]),
                               _rgb(params["specular_reflectance.value"]),
                               _scalar(params, "exponent.value"), m.group(1) if m else "phong",
                               normalized="normalized=False" not in str(bsdf))
    if name == "diffuse":
        return PhongEquivalent(_rgb(params["reflectance.value"]), (0.0, 0.0, 0.0), 1.0, lobe)
    if name in ("roughconductor", "conductor"):
        f0 = conductor_f0(np.asarray(_rgb(params["eta.value"])), np.asarray(_rgb(params["k.value"])))
        exponent = (phong_exponent_from_alpha(_isotropic_alpha(params), lobe, _distribution(bsdf))
                    if name == "roughconductor" else mirror_n)
        return PhongEquivalent((0.0, 0.0, 0.0), _rgb(f0 * _tint(params)), float(exponent), lobe)
    if name in ("roughplastic", "plastic"):
        eta = _scalar(params, "eta")
        _rgb(params["diffuse_reflectance.value"])  # a textured base raises KeyError here
        exponent = (float(phong_exponent_from_alpha(_isotropic_alpha(params), lobe, _distribution(bsdf)))
                    if name == "roughplastic" else mirror_n)
        # The coat darkens the base: k_d is the BSDF's own diffuse albedo at normal incidence.
        coated, _ = _albedo_with_mask(bsdf, (0.0,), mi.BSDFFlags.Diffuse, SOLVER_SAMPLES, 0)
        return PhongEquivalent(_rgb(coated[0]), _rgb(dielectric_f0(eta) * _tint(params)), exponent, lobe)
    if name == "principled":
        return _principled_equivalent(params, lobe)
    raise ValueError(f"no Phong equivalent for plugin '{name}'; supported: {', '.join(SUPPORTED)} "
                     f"(and twosided around one of them)")


def _principled_equivalent(params, lobe: str) -> PhongEquivalent:
    """Disney's principled BRDF (Burley 2012) as Phong, main layers only.

    ``k_d = (1 - metallic)(1 - spec_trans) base_color``; ``k_s`` the specular F0 of Mitsuba's
    principled: ``lerp(0.08 specular (tinted by spec_tint), base_color, metallic)``;
    GGX roughness ``alpha = roughness^2``. Sheen, clearcoat and flatness are dropped (the
    BRDF-space error of :func:`phong_stand_in` says how much that costs).
    """
    base = np.asarray(_rgb(params["base_color.value"]))
    metallic = _scalar(params, "metallic.value", default=0.0)
    spec_trans = _scalar(params, "spec_trans.value", default=0.0)
    specular = _scalar(params, "specular", default=0.5)
    spec_tint = _scalar(params, "spec_tint.value", default=0.0)
    roughness = max(_scalar(params, "roughness.value", default=0.5), math.sqrt(ALPHA_RANGE[0]))
    if _scalar(params, "anisotropic.value", default=0.0) != 0.0:
        raise ValueError("anisotropic roughness has no isotropic Phong equivalent")
    import mitsuba as mi
    luminance = float(np.asarray(mi.luminance(mi.ScalarColor3f(base))).reshape(-1)[0])  # Disney's tint: the base over its luminance
    tint_colour = base / luminance if luminance > 0.0 else np.ones(3)
    dielectric = 0.08 * specular * ((1.0 - spec_tint) + spec_tint * tint_colour)
    f0 = (1.0 - metallic) * dielectric + metallic * base
    diffuse = (1.0 - metallic) * (1.0 - spec_trans) * base
    exponent = float(phong_exponent_from_alpha(roughness ** 2, lobe, "ggx"))
    return PhongEquivalent(_rgb(diffuse), _rgb(np.clip(f0, 0.0, 1.0)), exponent, lobe)


@dataclass(frozen=True)
class PhongStandIn:
    """A physical BSDF's Phong stand-in and its BRDF-space error.

    ``bsdf_id``, ``plugin``: the physical BSDF; ``equivalent``: the :class:`PhongEquivalent`;
    ``error``: Ngan et al.'s cosine-weighted L2 distance between the two (``None`` for delta
    BSDFs, whose ``eval`` is 0: the metric cannot see them); ``relative_error``: ``error``
    divided by the physical BSDF's own size in the metric.
    """

    bsdf_id: str
    plugin: str
    equivalent: PhongEquivalent
    error: float | None
    relative_error: float | None

    def as_dict(self) -> dict:
        """JSON-ready summary for the report."""
        eq = self.equivalent
        return {"bsdf_id": self.bsdf_id, "plugin": self.plugin, "diffuse": list(eq.diffuse),
                "specular": list(eq.specular), "exponent": eq.exponent, "lobe": eq.lobe,
                "ngan_error": self.error, "relative_error": self.relative_error}


def phong_stand_in(bsdf, lobe: str = "blinn", grid=None) -> PhongStandIn:
    """The Phong stand-in of a loaded physical ``bsdf`` with its BRDF-space error.

    Parameters: ``bsdf`` (see :func:`phong_equivalent`); ``lobe`` of the stand-in; ``grid``
    a :class:`phongvsphys.fitting.FitGrid` (default: ``make_grid()``, the fits' own grid;
    coarser ones misjudge narrow lobes). The error is :func:`phongvsphys.fitting.ngan_error`, the
    metric the fits minimise, so analytic stand-ins and fits compare directly.
    """
    import mitsuba as mi

    from .fitting.metric import make_grid, ngan_error, ngan_norm

    equivalent = phong_equivalent(bsdf, lobe)
    name = plugin_name(bsdf)
    error = relative = None
    if not _is_delta(bsdf):
        grid = make_grid() if grid is None else grid
        phong = mi.load_dict(equivalent.as_dict())
        error = ngan_error(phong, bsdf, grid)
        relative = error / max(ngan_norm(bsdf, grid), 1e-30)
    return PhongStandIn(bsdf.id(), name, equivalent, error, relative)


def _is_delta(bsdf) -> bool:
    """Whether ``bsdf`` has a delta (perfectly specular) component."""
    import mitsuba as mi
    return mi.has_flag(bsdf.flags(), mi.BSDFFlags.Delta)


# --------------------------------------------------------------------------------------
# Albedo measured through Mitsuba
# --------------------------------------------------------------------------------------

@dataclass
class LobeAlbedo:
    """Directional albedo per component, by Monte Carlo through ``bsdf.sample`` (dimensionless).

    ``theta_i_deg`` (M,); ``diffuse``, ``specular``, ``total`` (M, 3) RGB albedos of the
    diffuse components, the glossy ones and all; ``*_stderr`` (M, 3) their standard errors.
    """

    theta_i_deg: np.ndarray
    diffuse: np.ndarray
    specular: np.ndarray
    total: np.ndarray
    diffuse_stderr: np.ndarray
    specular_stderr: np.ndarray
    total_stderr: np.ndarray


def _albedo_with_mask(bsdf, theta_i_deg, flags, n_samples: int, seed: int, uv=(0.5, 0.5)):
    """Mean and standard error of ``bsdf.sample``'s weights, components limited to ``flags``.

    ``uv``: the surface point's texture coordinates (where textured parameters are read).

    A ``BSDFContext`` whose type mask excludes a component makes ``sample`` return zero weight
    for it (or never pick it), so the mean weight is the albedo of the enabled components.
    """
    from .backend import require_tool_variant
    require_tool_variant("measuring a BSDF's albedo (phongvsphys.mapping)")
    import drjit as dr
    import mitsuba as mi

    from .analysis import local_interaction, spherical_direction, to_numpy_rgb

    theta = np.radians(np.asarray(theta_i_deg, dtype=np.float64).reshape(-1))
    count = theta.size * n_samples
    sampler = mi.load_dict({"type": "independent"})
    sampler.seed(int(seed), count)
    angle = dr.gather(mi.Float, mi.Float(theta.astype(np.float32)), dr.arange(mi.UInt32, count) // n_samples)
    ctx = mi.BSDFContext(mi.TransportMode.Radiance, flags)
    si = local_interaction(spherical_direction(angle, mi.Float(0.0)))
    si.uv = mi.Point2f(float(uv[0]), float(uv[1]))
    _, weight = bsdf.sample(ctx, si, sampler.next_1d(), sampler.next_2d())
    # A BSDF none of whose components the mask enables returns a literal 0 of width 1.
    w = to_numpy_rgb(weight + dr.zeros(mi.Spectrum, count)).reshape(theta.size, n_samples, 3)
    if not np.all(np.isfinite(w)):
        raise ValueError(f"{plugin_name(bsdf)}.sample() returned non-finite weights")
    return w.mean(axis=1), w.std(axis=1, ddof=1) / math.sqrt(n_samples)


def lobe_albedo(bsdf, theta_i_deg=(0.0,), n_samples: int = 8192, seed: int = 0, uv=(0.5, 0.5)) -> LobeAlbedo:
    """Directional albedo of ``bsdf``'s diffuse components, its glossy ones, and all of them.

    Parameters: ``bsdf`` a loaded ``mi.BSDF``; ``theta_i_deg`` incidence angles in degrees;
    ``n_samples`` MC samples per angle and component; ``seed`` of the ``independent`` sampler;
    ``uv`` the texture coordinates of the surface point (for textured BSDFs).
    The Phong plugin's and ``roughplastic``'s lobes are glossy and diffuse components;
    ``blendbsdf`` passes the mask to its nested BSDFs.
    """
    import mitsuba as mi

    if int(n_samples) < 2:
        raise ValueError(f"n_samples must be >= 2, got {n_samples}")
    n = int(n_samples)
    diffuse, d_err = _albedo_with_mask(bsdf, theta_i_deg, mi.BSDFFlags.Diffuse, n, seed, uv)
    specular, s_err = _albedo_with_mask(bsdf, theta_i_deg, mi.BSDFFlags.Glossy | mi.BSDFFlags.Delta, n, seed + 1, uv)
    total, t_err = _albedo_with_mask(bsdf, theta_i_deg, mi.BSDFFlags.All, n, seed + 2, uv)
    return LobeAlbedo(np.asarray(theta_i_deg, dtype=np.float64).reshape(-1),
                      diffuse, specular, total, d_err, s_err, t_err)


def _normal_albedo(bsdf_dict: dict, flags_name: str, bsdf=None) -> float:
    """Albedo at normal incidence of one component class ("Diffuse"/"Glossy") of a grey BSDF
    (``bsdf``, if given, is ``bsdf_dict`` already loaded: some constructors are slow)."""
    import mitsuba as mi
    mean, _ = _albedo_with_mask(mi.load_dict(bsdf_dict) if bsdf is None else bsdf, (0.0,),
                                getattr(mi.BSDFFlags, flags_name), SOLVER_SAMPLES, 0)
    return float(mean[0].mean())


def _white(value: float = 1.0) -> dict:
    return {"type": "rgb", "value": [float(value)] * 3}


class _MeasuredAlbedos:
    """Measured albedos kept across runs (:func:`phongvsphys.backend.cache_dir`, ``albedo.json``):
    each measurement loads a Mitsuba BSDF whose constructor tabulates it (~60 ms), and a
    report needs about a hundred. Keyed by what the figure depends on: the quantity, its
    parameters, the Mitsuba version, the variant and the sample count. A damaged file counts
    as empty; a damaged entry (not ``count`` finite albedos in [0, 1], give or take the
    measurement's noise) is measured again, with a warning naming the file."""

    #: An albedo measured by Monte Carlo may exceed 1 by its noise, never by this much.
    LARGEST = 1.05

    def __init__(self):
        self._values: dict | None = None

    def _file(self):
        from .backend import cache_dir

        folder = cache_dir()
        return None if folder is None else folder / "albedo.json"

    def _load(self) -> dict:
        if self._values is None:
            self._values = {}
            path = self._file()
            try:
                data = json.loads(path.read_text()) if path is not None and path.is_file() else {}
                if isinstance(data, dict):
                    self._values = data
            except (OSError, ValueError):
                pass
        return self._values

    def _sound(self, entry, count: int) -> bool:
        return (isinstance(entry, list) and len(entry) == count
                and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                        and math.isfinite(x) and 0.0 <= x <= self.LARGEST for x in entry))

    def get(self, key: str, measure, count: int) -> list:
        """The ``count`` albedos stored under ``key``, or ``measure()``'s, then stored."""
        import warnings

        import mitsuba as mi

        full = f"{key}|mitsuba {mi.__version__}|{mi.variant()}|{SOLVER_SAMPLES}"
        values = self._load()
        if full in values and not self._sound(values[full], count):
            warnings.warn(f"phongvsphys: the albedo cache {self._file()} held a damaged entry "
                          f"({repr(values[full])[:60]}); measuring it again", stacklevel=2)
            del values[full]
        if full not in values:
            values[full] = [float(x) for x in measure()]
            path = self._file()
            if path is not None:
                from .output import write_text_atomic
                try:
                    write_text_atomic(path, json.dumps(values))
                except OSError:  # a read-only cache folder: measure again next time
                    pass
        return values[full]


_MEASURED = _MeasuredAlbedos()


@lru_cache(maxsize=512)
def coated_albedo(f0: float, alpha: float, distribution: str = "beckmann") -> tuple[float, float]:
    """(specular, diffuse) albedo at normal incidence of Mitsuba's coated layer (``roughplastic``).

    Parameters: ``f0`` the coat's Fresnel reflectance at normal incidence (its IOR is
    :func:`dielectric_eta_from_f0`); ``alpha`` (clipped to :data:`ALPHA_RANGE`);
    ``distribution``. ``specular`` is the albedo per unit ``specular_reflectance`` (about
    ``F0``, less the shadowing loss); ``diffuse`` the albedo per unit ``diffuse_reflectance``
    with ``nonlinear=false``, for which Mitsuba's diffuse term is linear in the reflectance,
    so that one measurement at reflectance 1 fixes it. Measured with Mitsuba's ``sample``
    (:data:`SOLVER_SAMPLES` per component) and cached.
    """
    alpha = float(np.clip(alpha, *ALPHA_RANGE))
    coat = {"type": "roughplastic", "distribution": _check_distribution(distribution), "alpha": alpha,
            "int_ior": float(dielectric_eta_from_f0(f0)), "ext_ior": 1.0, "nonlinear": False,
            "diffuse_reflectance": _white(), "specular_reflectance": _white()}
    import mitsuba as mi

    def measure():
        loaded = mi.load_dict(coat)  # once: roughplastic's constructor tabulates its coat (~60 ms)
        return _normal_albedo(coat, "Glossy", loaded), _normal_albedo(coat, "Diffuse", loaded)

    specular, diffuse = _MEASURED.get(f"coat|{coat['distribution']}|{alpha!r}|{f0!r}", measure, count=2)
    return specular, diffuse


@lru_cache(maxsize=256)
def conductor_albedo_at_normal(alpha: float, distribution: str = "beckmann") -> float:
    """Albedo at normal incidence of a ``roughconductor`` with Fresnel 1 (``material="none"``).

    Less than 1 by the single-scattering shadowing loss of the microfacet model (about 2%
    at alpha 0.2, more for rougher surfaces). Measured with Mitsuba's ``sample``; cached.
    """
    alpha = float(np.clip(alpha, *ALPHA_RANGE))
    return _normal_albedo({"type": "roughconductor", "distribution": distribution, "alpha": alpha}, "Glossy")


# --------------------------------------------------------------------------------------
# Phong -> physical
# --------------------------------------------------------------------------------------

@dataclass(frozen=True)
class StandIn:
    """A physically based stand-in for a Phong material.

    ``bsdf``: the ``mi.load_dict`` dictionary. ``kind``: "diffuse", "conductor", "plastic"
    (``roughplastic``) or "blend" (``blendbsdf`` of ``diffuse`` and ``roughconductor``).
    ``albedo_residual``: stand-in minus Phong albedo at normal incidence, RGB, for the keys
    "diffuse", "specular" and "total" (zero where the stand-in keeps the albedo; the solver's
    own measurements, so accurate to their ~0.1% MC error). ``note``: one sentence on the
    choice, for the report.
    """

    bsdf: dict
    kind: str
    albedo_residual: dict = field(default_factory=dict)
    note: str = ""

    @property
    def max_residual(self) -> float:
        """Largest absolute albedo residual over components and channels."""
        return max((float(np.max(np.abs(v))) for v in self.albedo_residual.values()), default=0.0)

    def as_dict(self) -> dict:
        """JSON-ready summary for the report (``report.json``)."""
        return {"kind": self.kind, "bsdf": self.bsdf, "note": self.note,
                "albedo_residual": {k: list(v) for k, v in self.albedo_residual.items()}}


STAND_IN_KINDS = ("auto", "plastic", "blend")


def _rgb_dict(values) -> dict:
    return {"type": "rgb", "value": [float(x) for x in values]}


def _residual(diffuse, specular, kd, ks) -> dict:
    d, s = np.asarray(diffuse) - kd, np.asarray(specular) - ks
    return {"diffuse": tuple(float(x) for x in d), "specular": tuple(float(x) for x in s),
            "total": tuple(float(x) for x in d + s)}


def _plastic(kd, ks, alpha: float):
    """``roughplastic`` keeping ``ks`` exactly and ``kd`` as far as its coat allows.

    The coat's F0 is solved (a fixed-point iteration on the measured specular albedo, which is
    nearly proportional to F0) so that the largest channel of ``specular_reflectance`` is 1:
    the smallest IOR that reaches ``max(k_s)``, hence the least darkening of the diffuse
    layer. The base reflectance is then ``k_d / c``, ``c`` the coated layer's measured diffuse
    albedo per unit reflectance, clipped to 1 where the coat is too dark (the residual).
    """
    target = float(np.max(ks))
    f0 = target
    for _ in range(4):
        specular, _ = coated_albedo(f0, alpha)
        f0 = float(np.clip(f0 * target / max(specular, 1e-9), 1e-4, 0.81))
    specular, per_unit = coated_albedo(f0, alpha)
    tint = np.clip(ks / max(specular, 1e-9), 0.0, 1.0)
    rho = np.clip(kd / max(per_unit, 1e-9), 0.0, 1.0)
    bsdf = {"type": "roughplastic", "distribution": "beckmann", "alpha": alpha,
            "int_ior": float(dielectric_eta_from_f0(f0)), "ext_ior": 1.0, "nonlinear": False,
            "diffuse_reflectance": _rgb_dict(rho), "specular_reflectance": _rgb_dict(tint)}
    return bsdf, _residual(per_unit * rho, specular * tint, kd, ks)


def _blend(kd, ks, alpha: float):
    """``blendbsdf``: weight ``w`` of a Fresnel-1 ``roughconductor``, ``1 - w`` of ``diffuse``.

    Albedos ``(1 - w) rho = k_d`` and ``w R t = k_s`` (``R`` the conductor's measured albedo,
    ``t`` its tint) with ``rho, t <= 1`` need ``max(k_d) + max(k_s)/R <= 1``; then
    ``w = max(k_s)/R``. Otherwise both are scaled down in proportion (the residual). A convex
    mixture of two energy-conserving BSDFs conserves energy at every incidence.
    """
    conductor = conductor_albedo_at_normal(alpha)
    need_s, need_d = float(np.max(ks)) / conductor, float(np.max(kd))
    weight = need_s if need_s + need_d <= 1.0 else need_s / (need_s + need_d)
    rho = np.clip(kd / max(1.0 - weight, 1e-9), 0.0, 1.0)
    tint = np.clip(ks / max(weight * conductor, 1e-9), 0.0, 1.0)
    bsdf = {"type": "blendbsdf", "weight": float(weight),
            "diffuse": {"type": "diffuse", "reflectance": _rgb_dict(rho)},
            "specular": {"type": "roughconductor", "distribution": "beckmann", "alpha": alpha,
                         "specular_reflectance": _rgb_dict(tint)}}
    return bsdf, _residual((1.0 - weight) * rho, weight * conductor * tint, kd, ks)


def _normalised_specular(phong: PhongEquivalent, ks):
    """``k_s`` of the normalised lobe equal to ``phong``'s lobe (``ks`` the rendered ``k_s``).

    A raw lobe ``k_s cos^n`` (``normalized=false``) *is* the normalised lobe
    ``k_s' N(n) cos^n`` with ``k_s' = k_s / N(n)``, ``N`` the lobe's normalisation of
    :mod:`phongvsphys.model` (``(n+2)/(2 pi)`` for the mirror lobe, Blinn's exact one): the
    conversion is exact, and ``k_s'`` is the raw lobe's albedo at normal incidence.
    """
    if phong.normalized:
        return ks
    import mitsuba as mi

    norm = model.lobe(phong.lobe).normalization(mi.Float(float(phong.exponent)))
    return ks / float(np.asarray(norm).reshape(-1)[0])


def stand_in(phong: PhongEquivalent, kind: str = "auto") -> StandIn:
    """The physically based BSDF standing in for ``phong`` with its albedo kept (see :class:`StandIn`).

    Parameters: ``phong`` a :class:`PhongEquivalent` (the plugin's energy rescale is applied
    first, as Mitsuba renders it); ``kind``: "auto" (default), "plastic" or "blend".

    Target: the Phong material's directional albedo at normal incidence, ``k_d`` (diffuse)
    and ``k_s`` (specular; the normalised lobes reflect exactly ``k_s`` there), per channel.

    - ``k_s = 0``: ``diffuse`` with ``reflectance = k_d``.
    - ``k_d = 0``: ``roughconductor`` with Fresnel 1 (Mitsuba's ``material="none"``), tinted
      by ``specular_reflectance = k_s / R``: Phong's specular coefficient does not vary with
      angle, so a constant Fresnel changes only the lobe's shape (microfacet D and G), and
      the tint divides out the shadowing loss ``R`` so that the specular albedo is ``k_s``.
      A real metal's Fresnel (``eta``, ``k``) would add a grazing brightening Phong lacks.
    - both: ``roughplastic`` (a rough dielectric coat, Walter et al. 2007, over a diffuse
      base, with Fresnel transmission and internal reflection) when it can keep both albedos, else
      (``kind="auto"``) the ``blend``. The coat's F0 must reach ``max(k_s)`` (its
      ``specular_reflectance`` is at most 1), and a higher IOR darkens the base: measured
      (white base, Beckmann, alpha 0.2) the coated diffuse albedo per unit reflectance is
      0.89 at F0 0.04, 0.47 at F0 0.3, 0.33 at F0 0.4, 0.05 at F0 0.67. So k_s 0.3 allows k_d
      up to 0.47, not the 0.7 energy conservation allows. The ``blend`` (``blendbsdf``: weight
      ``1 - w`` of ``diffuse``, ``w`` of a Fresnel-1 ``roughconductor``) keeps both wherever
      ``max(k_d) + max(k_s)/R <= 1``: every grey energy-conserving Phong material up to the
      shadowing loss ``R``. It has no Fresnel effect, as Phong has none. Fitting the coat's
      parameters to the Phong BRDF instead cannot do better on the albedo: the coat's
      reachable (diffuse, specular) albedos are bounded by the measured curve above, which
      the solve already follows to its end. In BRDF space (Ngan et al.'s relative error
      against the Phong BRDF, the fits' grid, Blinn lobe) the blend is the closer of the two:
      0.17 vs 0.80 (k_d 0.5, k_s 0.04, n 50), 0.60 vs 1.44 (0.3, 0.1, 50), 0.42 vs 2.26
      (0.5, 0.04, 300), 0.79 vs 1.10 (0.2, 0.2, 20); the difference is the coat's Fresnel
      (its specular grows tenfold towards grazing), which is the physics the reference is
      there to show. Hence "auto": ``roughplastic`` where it keeps the albedo (residual
      below 1e-3), the blend elsewhere; the ``note`` says which.
      ``kind="plastic"`` forces the coat (``k_s`` kept, ``k_d`` clipped: the residual);
      ``kind="blend"`` forces the blend.
    - ``nonlinear=false`` for the coat: its diffuse albedo is then linear in the
      reflectance (the solve is exact from one measurement); reflectance 1 gives the same
      largest albedo either way, so the flag does not widen what the coat can reach.
    - ``normalized=false``: the raw lobe is the normalised one with ``k_s / N(n)``
      (:func:`_normalised_specular`, exact); where that exceeds ``1 - k_d`` (small ``n``) the
      Phong material reflects more than it receives and the residual says by how much.

    Roughness: Beckmann ``alpha`` from Walter et al. 2007 (:func:`alpha_from_phong_exponent`),
    clipped to :data:`ALPHA_RANGE`. Bad input raises ``ValueError`` with a one-line message.
    """
    if kind not in STAND_IN_KINDS:
        raise ValueError(f"stand-in kind must be one of {STAND_IN_KINDS}, got {kind!r}")
    if phong.lobe not in ("phong", "blinn"):
        raise ValueError(f"lobe must be 'phong' or 'blinn', got {phong.lobe!r}")
    try:
        # Canonical (hashable) form: RGB tuples of floats, so that solves are cached by value.
        canonical = replace(phong, diffuse=_rgb(phong.diffuse), specular=_rgb(phong.specular),
                            exponent=float(phong.exponent))
        values = np.array(canonical.diffuse + canonical.specular + (canonical.exponent,))
    except (TypeError, ValueError):
        values = np.array([np.nan])
    if np.size(phong.diffuse) not in (1, 3) or np.size(phong.specular) not in (1, 3) or \
            not np.all(np.isfinite(values)) or np.any(values < 0.0):
        raise ValueError(f"phong material needs finite, non-negative RGB k_d, k_s and an exponent, got "
                         f"k_d={phong.diffuse}, k_s={phong.specular}, n={phong.exponent}")
    return _solve_stand_in(canonical, kind)


@lru_cache(maxsize=256)
def _solve_stand_in(phong: PhongEquivalent, kind: str) -> StandIn:
    """:func:`stand_in` on a validated, canonical ``phong`` (cached: repeated calls are free)."""
    rendered = phong.rendered()
    kd = np.asarray(rendered.diffuse, dtype=np.float64)
    ks = _normalised_specular(phong, np.asarray(rendered.specular, dtype=np.float64))
    if ks.max() <= 0.0:
        return StandIn({"type": "diffuse", "reflectance": _rgb_dict(np.clip(kd, 0.0, 1.0))}, "diffuse",
                       _residual(np.clip(kd, 0.0, 1.0), np.zeros(3), kd, ks), "diffuse: k_s = 0")
    alpha = float(np.clip(alpha_from_phong_exponent(phong.exponent, phong.lobe), *ALPHA_RANGE))
    if kd.max() <= 0.0:
        conductor = conductor_albedo_at_normal(alpha)
        tint = np.clip(ks / conductor, 0.0, 1.0)
        bsdf = {"type": "roughconductor", "distribution": "beckmann", "alpha": alpha,
                "specular_reflectance": _rgb_dict(tint)}
        return StandIn(bsdf, "conductor", _residual(np.zeros(3), conductor * tint, kd, ks),
                       f"roughconductor, Fresnel 1 tinted by k_s / {conductor:.3f} (its shadowing loss)")
    if kind != "blend":
        bsdf, residual = _plastic(kd, ks, alpha)
        miss = max(float(np.max(np.abs(v))) for v in residual.values())
        if kind == "plastic" or miss <= 1e-3:
            return StandIn(bsdf, "plastic", residual,
                           f"roughplastic, coat IOR {bsdf['int_ior']:.3f} (F0 from max k_s), base solved for k_d")
        reason = f": a roughplastic coat reaching k_s would miss the albedo by {miss:.3f}"
    else:
        reason = ""
    bsdf, residual = _blend(kd, ks, alpha)
    return StandIn(bsdf, "blend", residual,
                   f"blend of diffuse and Fresnel-1 roughconductor (weight {bsdf['weight']:.3f}){reason}")


def _texture_colours(texture):
    """(texel colours as an (N, 3) array, rebuild) of a checkerboard or bitmap ``texture``.

    ``rebuild(factor)`` gives the ``load_dict`` dictionary of the same texture with every
    colour multiplied by the RGB ``factor`` (same ``to_uv``). A loaded bitmap texture does
    not expose its filter and wrap modes: the rebuilt one has Mitsuba's defaults (bilinear,
    repeat). Other textures raise ``ValueError``.
    """
    import mitsuba as mi

    params = mi.traverse(texture)
    if "color0.value" in params and "color1.value" in params:
        colours = np.array([_rgb(params["color0.value"]), _rgb(params["color1.value"])])
        return colours, lambda factor: {"type": "checkerboard", "to_uv": params["to_uv"],
                                        "color0": _rgb_dict(colours[0] * factor),
                                        "color1": _rgb_dict(colours[1] * factor)}
    if "data" in params:
        data = np.asarray(params["data"], dtype=np.float64)
        if data.ndim != 3 or data.shape[2] not in (1, 3):
            raise ValueError(f"a bitmap texture of shape {data.shape} is not an RGB or monochrome image")
        rgb = np.repeat(data, 3, axis=2) if data.shape[2] == 1 else data
        return rgb.reshape(-1, 3), lambda factor: {
            "type": "bitmap", "to_uv": params["to_uv"], "raw": True,
            "bitmap": mi.Bitmap(np.ascontiguousarray(rgb * factor, dtype=np.float32))}
    raise ValueError(f"a textured diffuse_reflectance has a stand-in only for checkerboard and bitmap "
                     f"textures, not {texture.class_name()}")


def stand_in_for_bsdf(bsdf, kind: str = "auto") -> StandIn:
    """The stand-in of a loaded ``phong`` BSDF, a textured ``diffuse_reflectance`` included.

    Parameters: ``bsdf`` a ``phong`` BSDF; ``kind`` as for :func:`stand_in`. Constant
    parameters: ``stand_in(phong_equivalent(bsdf).rendered())``. A checkerboard or bitmap
    ``k_d`` (with constant ``k_s`` and exponent): the solve runs on the texture's brightest
    value per channel (what must stay within reach), and the stand-in's diffuse reflectance
    is the same texture times the solved per-channel factor, so every texel keeps its albedo
    (the diffuse albedo of ``diffuse``, the blend and the coat is linear in the reflectance).
    The plugin's energy rescale is applied as the plugin computes it. Residuals are those of
    the brightest texel. Raises ``ValueError`` for other BSDFs or textures.
    """
    if plugin_name(bsdf) != "phong" or not hasattr(bsdf, "phong_parameters"):
        raise ValueError(f"stand_in_for_bsdf needs a phong BSDF, got {plugin_name(bsdf)}")
    held = bsdf.phong_parameters()
    if held.diffuse_rgb is not None:
        return stand_in(phong_equivalent(bsdf), kind)
    if held.specular_rgb is None or held.exponent is None:
        raise ValueError(f"phong BSDF '{bsdf.id()}': only its diffuse_reflectance may be a texture for a "
                         f"stand-in (k_s and the exponent must be constant)")
    colours, rebuild = _texture_colours(held.diffuse_reflectance)
    scale = float(held.energy_scale)
    peak = colours.max(axis=0) * scale
    # The rescale is the plugin's own (it bounds textures by their brightest texel): applied here.
    solved = stand_in(PhongEquivalent(_rgb(peak), _rgb(np.asarray(held.specular_rgb) * scale), held.exponent,
                                      held.lobe, held.normalized, ensure_energy_conservation=False), kind)
    if solved.kind == "conductor":  # k_d = 0 everywhere: nothing to texture
        return solved
    target = solved.bsdf["diffuse"] if solved.kind == "blend" else solved.bsdf
    key = "reflectance" if solved.kind in ("diffuse", "blend") else "diffuse_reflectance"
    factor = np.divide(np.asarray(target[key]["value"]), peak / scale, out=np.zeros(3), where=peak > 0)
    bsdf_dict = {**solved.bsdf}
    if solved.kind == "blend":
        bsdf_dict["diffuse"] = {**target, key: rebuild(factor)}
    else:
        bsdf_dict[key] = rebuild(factor)
    return replace(solved, bsdf=bsdf_dict, note=f"{solved.note}; textured k_d: the texture times {np.round(factor, 4)}")


def physical_equivalent(phong: PhongEquivalent, kind: str = "auto") -> dict:
    """A physically based Mitsuba BSDF (a ``mi.load_dict`` dictionary) standing in for ``phong``.

    ``stand_in(phong, kind).bsdf``: it keeps the Phong material's albedo at normal incidence
    per component where the stand-in can (see :func:`stand_in`, which also reports the
    residual). Parameters: ``phong`` a :class:`PhongEquivalent`; ``kind`` as for :func:`stand_in`.
    """
    return stand_in(phong, kind).bsdf
