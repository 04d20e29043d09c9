"""The fitted quantity: Phong parameters, the ``phong`` plugin built from them, and the
optimiser state shared by the BRDF-space and the image-space fit.

Both fits optimise ``k_d`` and ``k_s`` (RGB) and ``log n`` with ``mi.ad.Adam`` (``n`` in
log space, because the error changes with the exponent's ratio, not its difference) and
project ``k`` back onto ``[0, k_max]`` after each step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import drjit as dr
import mitsuba as mi
import numpy as np

from ..materials import PhongEquivalent

#: Largest exponent the fits may reach (``log n`` is clipped to ``[0, log N_MAX]``).
EXPONENT_MAX = 1e5


@dataclass(frozen=True)
class PhongParams(PhongEquivalent):
    """Fitted Phong parameters: the project's one Phong material type
    (:class:`phongvsphys.materials.PhongEquivalent`), with the values kept as they are.

    A fit may prefer ``k_d + k_s > 1`` (see :attr:`conserves_energy`), so the plugin built
    from it does not rescale (``ensure_energy_conservation`` off by default), and the lobe
    is always the normalised one.
    """

    ensure_energy_conservation: bool = False

    def plugin_dict(self) -> dict:
        """A ``mi.load_dict`` dictionary of the ``phong`` plugin with these values (:meth:`as_dict`)."""
        return self.as_dict()


def load_phong(params: PhongParams):
    """The ``phong`` BSDF (active variant) with ``params``.

    Mitsuba's ``rgb`` reflectance texture refuses values above 1 at load time, so such
    values (possible with ``FitSettings.max_reflectance`` above 1) are loaded clipped and
    then set through ``mi.traverse``, which does not check them.
    """
    bsdf = mi.load_dict(_clipped(params).plugin_dict())
    if max(max(params.diffuse), max(params.specular)) > 1.0:
        values = mi.traverse(bsdf)
        values["diffuse_reflectance.value"] = mi.Color3f(*params.diffuse)
        values["specular_reflectance.value"] = mi.Color3f(*params.specular)
        values.update()
    return bsdf


def _clipped(params: PhongParams) -> PhongParams:
    clip = lambda v: tuple(min(float(x), 1.0) for x in v)  # noqa: E731
    return PhongParams(clip(params.diffuse), clip(params.specular), params.exponent, params.lobe)


# --------------------------------------------------------------------------------------
# The optimiser state of both fits
# --------------------------------------------------------------------------------------

def make_optimizer(start: PhongParams, learning_rate: float):
    """An ``mi.ad.Adam`` holding ``diffuse``, ``specular`` and ``log_exponent`` from ``start``.

    Parameters: ``start`` the initial values (exponents below 1 start at 1); ``learning_rate``.
    """
    opt = mi.ad.Adam(lr=learning_rate)
    opt["diffuse"] = mi.Color3f(*start.diffuse)
    opt["specular"] = mi.Color3f(*start.specular)
    opt["log_exponent"] = mi.Float(math.log(max(start.exponent, 1.0)))
    return opt


def apply_optimizer(opt, params, prefix: str = "") -> None:
    """Write ``opt``'s current values into the ``phong`` plugin's entries of ``params`` (``mi.traverse``).

    Parameters: ``opt`` from :func:`make_optimizer`; ``params`` the traversed scene or BSDF;
    ``prefix`` the plugin's key prefix in ``params`` (e.g. ``"sphere.bsdf."``).
    """
    params[prefix + "diffuse_reflectance.value"] = opt["diffuse"]
    params[prefix + "specular_reflectance.value"] = opt["specular"]
    params[prefix + "exponent.value"] = dr.exp(opt["log_exponent"])
    params.update()


def project(opt, max_reflectance: float) -> None:
    """Project ``opt``'s values onto ``0 <= k <= max_reflectance``, ``1 <= n <= EXPONENT_MAX``
    after a step (Adam's moment state is kept: the shapes do not change)."""
    opt["diffuse"] = dr.clip(opt["diffuse"], 0.0, max_reflectance)
    opt["specular"] = dr.clip(opt["specular"], 0.0, max_reflectance)
    opt["log_exponent"] = dr.clip(opt["log_exponent"], 0.0, math.log(EXPONENT_MAX))


def current_params(opt, lobe: str) -> PhongParams:
    """``opt``'s current values as :class:`PhongParams` with ``lobe``."""
    return PhongParams(tuple(float(v) for v in np.asarray(opt["diffuse"]).ravel()),
                       tuple(float(v) for v in np.asarray(opt["specular"]).ravel()),
                       float(np.exp(np.asarray(opt["log_exponent"]).ravel()[0])), lobe)
