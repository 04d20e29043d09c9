"""The stand-ins' former module: its parts now live in :mod:`phongvsphys.materials` (the Phong
material type), :mod:`phongvsphys.microfacet` (roughness and Fresnel), :mod:`phongvsphys.albedo`
(albedo measured through Mitsuba), :mod:`phongvsphys.bsdf_reading` (physical -> Phong) and
:mod:`phongvsphys.standins` (the stand-ins both ways). The names below are kept here so that
``phongvsphys.mapping.physical_equivalent`` and the other existing uses keep working."""

from .albedo import (_MEASURED, SOLVER_SAMPLES, LobeAlbedo, _albedo_with_mask, _MeasuredAlbedos,  # noqa: F401
                     coated_albedo, conductor_albedo_at_normal, lobe_albedo)
from .bsdf_reading import PLUGIN_NAMES, SUPPORTED, phong_equivalent, plugin_name  # noqa: F401
from .materials import PhongEquivalent  # noqa: F401
from .microfacet import (ALPHA_RANGE, DISTRIBUTIONS, MIRROR_ALPHA, alpha_from_phong_exponent,  # noqa: F401
                         blinn_exponent_from_alpha, conductor_f0, dielectric_eta_from_f0, dielectric_f0,
                         phong_exponent_from_alpha)
from .standins import (STAND_IN_KINDS, PhongStandIn, StandIn, normalised_specular, normalised_specular as _normalised_specular, _solve_stand_in,  # noqa: F401
                       _texture_colours, phong_stand_in, physical_equivalent, stand_in, stand_in_for_bsdf)
