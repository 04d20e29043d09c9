"""Physically plausible stand-ins of Phong materials: the same appearance with the Fresnel
effect a real material has.

The albedo-keeping stand-in (:func:`phongvsphys.standins.stand_in`) changes only the lobe's
shape: its specular albedo is ``k_s`` at every incidence, as Phong's coefficient is. A real
material is not like that. A dielectric coat (plastic, paint, varnish; IOR about 1.5) reflects
``F0 = ((n - 1) / (n + 1))^2 = 0.04`` at normal incidence, rising towards 1 at grazing, and its
base receives only what the coat transmits; a metal reflects its colour at normal incidence
and white at grazing. :func:`plausible_stand_in` builds that material:

- ``k_s = 0``: ``diffuse`` with ``reflectance = k_d`` (Lambert is physically plausible);
- ``k_d = 0``: ``roughconductor`` whose complex IOR has ``F0 = k_s`` and a white edge tint,
  by Gulbrandsen's artist-friendly mapping (:func:`gulbrandsen_eta_k`);
- both: ``roughplastic``, a rough dielectric coat of IOR ``ior`` (1.5 unless the scene says;
  never above :data:`MAX_COAT_IOR`) over a base solved so that the coated diffuse albedo at
  normal incidence is ``k_d`` (clipped to 1 where the coat is too dark for it). Its specular
  albedo is then the coat's ``F0``, whatever ``k_s`` says: that is the physics a Phong
  ``k_s`` of 0.25 leaves out.

The roughness is the albedo-keeping stand-in's (Walter et al. 2007's mapping of the
exponent), so that the ``microfacet -> fresnel`` step of the error budget isolates Fresnel.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .albedo import coated_albedo
from .microfacet import ALPHA_RANGE, alpha_from_phong_exponent, dielectric_f0

#: The coat's IOR when the scene gives none: common plastics and paints lie at 1.45-1.6.
DEFAULT_COAT_IOR = 1.5
#: No common coat material has an IOR above this (diamond, 2.42, is no coat).
MAX_COAT_IOR = 2.0
#: Incidence angles (degrees) of the albedo comparison of Phong and its stand-ins.
ALBEDO_ANGLES = (0.0, 45.0, 70.0, 80.0, 85.0)


def gulbrandsen_eta_k(reflectivity, edge_tint):
    """Complex IOR ``(n, k)`` of a conductor from its normal-incidence reflectivity ``r`` and
    edge tint ``g`` (per channel, each in [0, 1); Gulbrandsen, "Artist Friendly Metallic
    Fresnel", JCGT 3(4), 2014, eqs. 7-8):

    ``n = g (1 - r)/(1 + r) + (1 - g)(1 + sqrt r)/(1 - sqrt r)``,
    ``k = sqrt((r (n + 1)^2 - (n - 1)^2) / (1 - r))``.

    The Fresnel reflectance of ``(n, k)`` at normal incidence is exactly ``r``.
    """
    r = np.clip(np.asarray(reflectivity, dtype=np.float64), 0.0, 0.999)
    g = np.clip(np.asarray(edge_tint, dtype=np.float64), 0.0, 1.0)
    sqrt_r = np.sqrt(r)
    n = g * (1.0 - r) / (1.0 + r) + (1.0 - g) * (1.0 + sqrt_r) / (1.0 - sqrt_r)
    k = np.sqrt(np.maximum(r * (n + 1.0) ** 2 - (n - 1.0) ** 2, 0.0) / (1.0 - r))
    return n, k


def conductor_f0_of(n, k):
    """Fresnel reflectance at normal incidence of a conductor ``n + i k`` in air:
    ``((n - 1)^2 + k^2) / ((n + 1)^2 + k^2)`` (Born & Wolf, Principles of Optics, 14.4)."""
    n, k = np.asarray(n, dtype=np.float64), np.asarray(k, dtype=np.float64)
    return ((n - 1.0) ** 2 + k ** 2) / ((n + 1.0) ** 2 + k ** 2)


@dataclass(frozen=True)
class PlausibleStandIn:
    """A physically plausible stand-in: ``bsdf`` (a ``load_dict`` dictionary), ``kind``
    (``"diffuse"``, ``"conductor"`` or ``"dielectric coat"``), ``note`` (in words, with its
    parameters) and ``clipped`` (whether the base could not reach ``k_d`` under the coat)."""

    bsdf: dict
    kind: str
    note: str
    clipped: bool = False


def _rgb(values) -> dict:
    return {"type": "rgb", "value": [float(x) for x in np.broadcast_to(values, (3,))]}


def coat_ior(ior: float | None) -> float:
    """The coat's IOR: ``ior`` where given (``ValueError`` below 1), :data:`DEFAULT_COAT_IOR`
    otherwise, never above :data:`MAX_COAT_IOR`."""
    if ior is None:
        return DEFAULT_COAT_IOR
    ior = float(ior)
    if not np.isfinite(ior) or ior < 1.0:
        raise ValueError(f"a coat's IOR must be a number >= 1, got {ior!r}")
    return min(ior, MAX_COAT_IOR)


def plausible_stand_in(kd, ks, exponent: float, lobe: str = "blinn", ior: float | None = None) -> PlausibleStandIn:
    """The physically plausible stand-in of a Phong material (see the module docstring).

    Parameters: ``kd``, ``ks`` the rendered RGB ``k_d`` and the normalised lobe's ``k_s`` (its
    albedo at normal incidence; see :func:`phongvsphys.standins.stand_in`); ``exponent`` and
    ``lobe`` of the Phong lobe (for the roughness); ``ior`` the coat's IOR (:func:`coat_ior`).
    """
    kd = np.clip(np.broadcast_to(np.asarray(kd, dtype=np.float64), (3,)), 0.0, 1.0)
    ks = np.clip(np.broadcast_to(np.asarray(ks, dtype=np.float64), (3,)), 0.0, 1.0)
    if ks.max() <= 0.0:
        return PlausibleStandIn({"type": "diffuse", "reflectance": _rgb(kd)}, "diffuse", "diffuse: k_s = 0")
    alpha = float(np.clip(alpha_from_phong_exponent(exponent, lobe), *ALPHA_RANGE))
    if kd.max() <= 0.0:
        eta, k = gulbrandsen_eta_k(ks, 1.0)
        bsdf = {"type": "roughconductor", "distribution": "beckmann", "alpha": alpha,
                "eta": _rgb(eta), "k": _rgb(k)}
        return PlausibleStandIn(bsdf, "conductor",
                                f"roughconductor with F0 = k_s and a white edge (Gulbrandsen 2014): "
                                f"eta {np.round(eta, 3).tolist()}, k {np.round(k, 3).tolist()}")
    ior = coat_ior(ior)
    f0 = float(dielectric_f0(ior))
    _, per_unit = coated_albedo(f0, alpha)
    base = kd / max(per_unit, 1e-9)
    clipped = bool(base.max() > 1.0)
    bsdf = {"type": "roughplastic", "distribution": "beckmann", "alpha": alpha, "int_ior": ior, "ext_ior": 1.0,
            "nonlinear": False, "diffuse_reflectance": _rgb(np.clip(base, 0.0, 1.0)), "specular_reflectance": _rgb(1.0)}
    note = (f"roughplastic: a dielectric coat of IOR {ior:.2f} (F0 {f0:.3f}) over a base solved for k_d"
            + ("; the base is clipped to 1 (the coat is too dark for k_d)" if clipped else ""))
    return PlausibleStandIn(bsdf, "dielectric coat", note, clipped)


def directional_albedos(bsdfs: dict, angles=ALBEDO_ANGLES, samples: int = 4096) -> dict:
    """Directional albedo (RGB mean) of each BSDF at ``angles`` (degrees), measured through its
    own ``sample`` (:func:`phongvsphys.albedo.lobe_albedo`): ``name -> list``, plus ``"theta"``.

    ``bsdfs``: name -> ``load_dict`` dictionary; ``samples``: per angle and component.
    """
    import mitsuba as mi

    from .albedo import lobe_albedo

    out = {"theta": [float(a) for a in angles]}
    for name, bsdf in bsdfs.items():
        measured = lobe_albedo(mi.load_dict(bsdf) if isinstance(bsdf, dict) else bsdf, angles, n_samples=samples)
        out[name] = [float(v) for v in np.mean(measured.total, axis=-1)]
    return out
