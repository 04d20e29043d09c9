"""The analytic mapping from physically based Mitsuba BSDFs to Phong parameters.

One documented function, :func:`phong_equivalent`, says which Phong material stands in
for a ``diffuse``, ``roughconductor`` or ``roughplastic`` BSDF (and reads a ``phong`` BSDF's
own parameters). The fits of :mod:`phongvsphys.fitting` are compared against it.

- Roughness: Walter et al. 2007, "Microfacet models for refraction through rough
  surfaces", eq. 31: the Phong microfacet distribution ``(n+2)/(2 pi) cos^n theta_m``
  matches Beckmann's at ``n = 2/alpha^2 - 2``. That is a lobe around the *half vector*
  (Blinn). A mirror lobe ``(V.R)^n`` is about four times narrower in the half angle
  (``cos(2t)^n ~ cos(t)^(4n)``), so it takes a quarter of that exponent. GGX is mapped
  with the same formula (its core near the peak has the same curvature).
- Colour: a conductor's specular colour is its Fresnel reflectance at normal incidence,
  ``F0 = ((eta-1)^2 + k^2) / ((eta+1)^2 + k^2)``, times ``specular_reflectance``;
  a dielectric coat's is ``((eta-1)/(eta+1))^2``. ``roughplastic``'s diffuse colour is
  taken as its ``diffuse_reflectance``, ignoring the coat's Fresnel transmission and internal
  scattering: that overstates Mitsuba's diffuse albedo by about 7% (0.465 measured at normal
  incidence for ``diffuse_reflectance`` 0.5, ``nonlinear=false``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class PhongEquivalent:
    """Phong parameters standing in for a BSDF: RGB ``diffuse`` and ``specular``, ``exponent``, ``lobe``."""

    diffuse: tuple[float, float, float]
    specular: tuple[float, float, float]
    exponent: float
    lobe: str = "blinn"

    def as_dict(self) -> dict:
        """As a Mitsuba ``phong`` BSDF dictionary (for ``mi.load_dict``)."""
        return {"type": "phong", "lobe": self.lobe, "exponent": float(self.exponent),
                "diffuse_reflectance": {"type": "rgb", "value": list(self.diffuse)},
                "specular_reflectance": {"type": "rgb", "value": list(self.specular)}}


def blinn_exponent_from_alpha(alpha):
    """Walter et al. 2007: Blinn exponent ``n = 2/alpha^2 - 2`` equivalent to Beckmann ``alpha``."""
    return 2.0 / (np.asarray(alpha, dtype=np.float64) ** 2) - 2.0


def phong_exponent_from_alpha(alpha, lobe="blinn"):
    """Exponent for ``lobe`` ("blinn": N.H, "phong": V.R, a quarter of Blinn's) equivalent to ``alpha``."""
    n = blinn_exponent_from_alpha(alpha)
    if lobe == "blinn":
        return n
    if lobe == "phong":
        return n / 4.0
    raise ValueError(f"lobe must be 'phong' or 'blinn', got {lobe!r}")


def conductor_f0(eta, k):
    """Fresnel reflectance of a conductor (complex IOR ``eta + i k``) at normal incidence."""
    eta, k = np.asarray(eta, dtype=np.float64), np.asarray(k, dtype=np.float64)
    return ((eta - 1.0) ** 2 + k ** 2) / ((eta + 1.0) ** 2 + k ** 2)


def dielectric_f0(eta):
    """Fresnel reflectance of a dielectric interface of relative IOR ``eta`` at normal incidence."""
    eta = np.asarray(eta, dtype=np.float64)
    return ((eta - 1.0) / (eta + 1.0)) ** 2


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


def phong_equivalent(bsdf, lobe: str = "blinn", shape_name: str = "") -> PhongEquivalent:
    """The Phong material that stands in for a loaded Mitsuba ``bsdf`` (see module docstring).

    Parameter ``bsdf``: a ``mi.BSDF`` of type ``phong``, ``diffuse``, ``roughconductor`` or
    ``roughplastic``. Parameter ``lobe``: lobe of the equivalent for physical BSDFs (a
    ``phong`` BSDF keeps its own). ``shape_name``: used only in the error message.
    Raises ``ValueError`` naming the BSDF (and shape) for any other type.
    """
    import mitsuba as mi

    params = mi.traverse(bsdf)
    cls = bsdf.class_name()
    text = str(bsdf)
    where = f" on shape '{shape_name}'" if shape_name else ""
    try:
        return _phong_equivalent(params, cls, text, lobe)
    except (KeyError, TypeError) as exc:
        raise ValueError(f"BSDF '{bsdf.id() or cls}' of type {cls}{where} has a textured parameter "
                         f"({exc}); only constant parameters have a Phong equivalent") from None
    except ValueError as exc:
        raise ValueError(f"BSDF '{bsdf.id() or cls}' of type {cls}{where}: {exc}") from None


def _phong_equivalent(params, cls: str, text: str, lobe: str) -> PhongEquivalent:
    """:func:`phong_equivalent` on a BSDF's traversed ``params``, class name and ``str()``."""
    if cls == "PhongBSDF" or text.startswith("PhongBSDF"):
        m = re.search(r"lobe=(\w+)", text)
        return PhongEquivalent(_rgb(params["diffuse_reflectance.value"]),
                               _rgb(params["specular_reflectance.value"]),
                               float(np.mean(np.asarray(params["exponent.value"]))),
                               m.group(1) if m else "phong")
    if cls == "SmoothDiffuse":
        return PhongEquivalent(_rgb(params["reflectance.value"]), (0.0, 0.0, 0.0), 1.0, lobe)
    if cls == "RoughConductor":
        alpha_u = float(np.mean(np.asarray(_param(params, "alpha.value", "alpha_u.value"))))
        alpha_v = float(np.mean(np.asarray(_param(params, "alpha.value", "alpha_v.value"))))
        if not np.isclose(alpha_u, alpha_v, rtol=1e-6):
            raise ValueError(f"anisotropic roughness (alpha_u = {alpha_u:g}, alpha_v = {alpha_v:g}) "
                             f"has no isotropic Phong equivalent")
        alpha = alpha_u
        f0 = conductor_f0(np.asarray(_rgb(params["eta.value"])), np.asarray(_rgb(params["k.value"])))
        tint = np.asarray(_rgb(_param(params, "specular_reflectance.value", default=1.0)))
        return PhongEquivalent((0.0, 0.0, 0.0), _rgb(f0 * tint),
                               float(phong_exponent_from_alpha(alpha, lobe)), lobe)
    if cls == "RoughPlastic":
        alpha = float(np.mean(np.asarray(params["alpha"])))
        eta = float(np.mean(np.asarray(params["eta"])))
        tint = np.asarray(_rgb(_param(params, "specular_reflectance.value", default=1.0)))
        f0 = float(dielectric_f0(eta))
        return PhongEquivalent(_rgb(params["diffuse_reflectance.value"]), _rgb(f0 * tint),
                               float(phong_exponent_from_alpha(alpha, lobe)), lobe)
    raise ValueError("no Phong equivalent; supported: phong, diffuse, roughconductor, roughplastic")


def alpha_from_phong_exponent(exponent, lobe="blinn"):
    """Inverse of :func:`phong_exponent_from_alpha`: Beckmann ``alpha = sqrt(2/(n_blinn + 2))``."""
    n = np.asarray(exponent, dtype=np.float64)
    n_blinn = n if lobe == "blinn" else 4.0 * n
    return np.sqrt(2.0 / (n_blinn + 2.0))


def dielectric_eta_from_f0(f0):
    """The relative IOR whose normal-incidence reflectance is ``f0``: ``(1 + sqrt F0)/(1 - sqrt F0)``."""
    s = np.sqrt(np.clip(np.asarray(f0, dtype=np.float64), 0.0, 0.81))
    return (1.0 + s) / (1.0 - s)


def physical_equivalent(phong: PhongEquivalent) -> dict:
    """A physically based Mitsuba BSDF (as a ``load_dict`` dictionary) standing in for ``phong``.

    The inverse of :func:`phong_equivalent`, for moving a legacy Phong material to a
    physically based one:

    - no specular part: ``diffuse`` with ``reflectance = k_d``;
    - no diffuse part: ``roughconductor`` (Beckmann, ``alpha`` from the exponent) with the
      default ideal conductor (Fresnel 1) tinted by ``specular_reflectance = k_s``;
    - both: ``roughplastic`` with ``diffuse_reflectance = k_d`` and the interior IOR whose
      Fresnel reflectance at normal incidence equals the mean of ``k_s`` (clamped to 0.81,
      IOR 19), its colour (if any) in ``specular_reflectance``.
    """
    kd = np.asarray(phong.diffuse, dtype=np.float64)
    ks = np.asarray(phong.specular, dtype=np.float64)
    alpha = float(alpha_from_phong_exponent(max(phong.exponent, 0.0), phong.lobe))
    alpha = min(max(alpha, 1e-3), 1.0)
    rgb = lambda v: {"type": "rgb", "value": [float(x) for x in v]}  # noqa: E731
    if ks.max() <= 0.0:
        return {"type": "diffuse", "reflectance": rgb(kd)}
    if kd.max() <= 0.0:
        return {"type": "roughconductor", "distribution": "beckmann", "alpha": alpha,
                "specular_reflectance": rgb(ks)}
    f0 = float(ks.mean())
    return {"type": "roughplastic", "distribution": "beckmann", "alpha": alpha,
            "int_ior": float(dielectric_eta_from_f0(f0)), "ext_ior": 1.0,
            "diffuse_reflectance": rgb(kd), "specular_reflectance": rgb(ks / f0)}
