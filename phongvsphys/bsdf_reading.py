"""Physical -> Phong: the Phong material (:class:`~phongvsphys.materials.PhongEquivalent`) that
stands in for a loaded ``diffuse``, ``roughconductor``, ``conductor``, ``roughplastic``,
``plastic`` or ``principled`` BSDF (a ``phong`` BSDF gives its own parameters), read from the
BSDF's traversed parameters; roughness and colour by :mod:`phongvsphys.microfacet`. A coated
(``roughplastic``/``plastic``) BSDF's diffuse colour is its measured diffuse albedo at normal
incidence: Mitsuba's coat darkens ``diffuse_reflectance`` by its Fresnel transmission in and
out and its internal reflection.

Where only a BSDF's description (``to_string``) tells a value, it is read by a pattern that
raises ``ValueError`` when it does not match: never a silent default.
"""

from __future__ import annotations

import math
import re

import numpy as np

from .albedo import SOLVER_SAMPLES, _albedo_with_mask
from .materials import PhongEquivalent
from .microfacet import ALPHA_RANGE, MIRROR_ALPHA, conductor_f0, dielectric_f0, phong_exponent_from_alpha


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
    # A Python plugin is its Python object (class_name() says only "BSDF"); its type, not its
    # description: printing a BSDF evaluates its pending textures, a wait on any pending render.
    if cls not in PLUGIN_NAMES and type(bsdf).__name__ == "PhongBSDF":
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
    inner = _described(bsdf, r"brdf\[0\] = (\w+)\[", "the class of its nested BSDF")
    name = PLUGIN_NAMES.get(inner, inner.lower())
    return {key[len("brdf_0."):]: params[key] for key in params.keys() if key.startswith("brdf_0.")}, name


def _isotropic_alpha(params) -> float:
    alpha_u = _scalar(params, "alpha.value", "alpha", "alpha_u.value")
    alpha_v = _scalar(params, "alpha.value", "alpha", "alpha_v.value")
    if not np.isclose(alpha_u, alpha_v, rtol=1e-6):
        raise ValueError(f"anisotropic roughness (alpha_u = {alpha_u:g}, alpha_v = {alpha_v:g}) "
                         f"has no isotropic Phong equivalent")
    return alpha_u


def _described(bsdf, pattern: str, what: str) -> str:
    """The first group of ``pattern`` in ``bsdf``'s description (``to_string``), for what
    Mitsuba exposes nowhere else; ``ValueError`` naming the BSDF and ``what`` if it is not there."""
    found = re.search(pattern, str(bsdf))
    if found is None:
        raise ValueError(f"BSDF {bsdf.id()!r} ({bsdf.class_name()}): its description does not say {what} "
                         f"(looked for /{pattern}/ in {str(bsdf)[:80]!r})")
    return found.group(1)


def _distribution(bsdf) -> str:
    """A rough BSDF's microfacet distribution (``beckmann`` / ``ggx``), from its description."""
    return _described(bsdf, r"distribution = (\w+)", "its microfacet distribution")


def _described_phong(bsdf) -> tuple[str, bool]:
    """``(lobe, normalized)`` of a ``phong`` BSDF that Mitsuba exposes only by its description
    (one nested in a ``twosided`` BSDF, whose Python object is not reachable)."""
    lobe = _described(bsdf, r"lobe=(\w+)", "the phong lobe")
    normalized = _described(bsdf, r"normalized=(True|False)", "whether the phong lobe is normalised")
    return lobe, normalized == "True"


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
        return held.equivalent(diffuse=_rgb(held.diffuse_rgb))
    if name == "phong":  # inside a twosided BSDF: read through traverse and its description
        # (which does not show ensure_energy_conservation: its default, on, is assumed)
        described_lobe, normalized = _described_phong(bsdf)
        return PhongEquivalent(_rgb(params["diffuse_reflectance.value"]),
                               _rgb(params["specular_reflectance.value"]),
                               _scalar(params, "exponent.value"), described_lobe, normalized=normalized)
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


def _is_delta(bsdf) -> bool:
    """Whether ``bsdf`` has a delta (perfectly specular) component."""
    import mitsuba as mi
    return mi.has_flag(bsdf.flags(), mi.BSDFFlags.Delta)
