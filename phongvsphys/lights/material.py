"""The material of the lecture's lighting model (and of OpenGL's glMaterial), as a plain
validated value type."""

from __future__ import annotations

from dataclasses import dataclass, field

from ..model import LOBES  # the lobes are defined once, beside their formulas
from .values import colour, non_negative, store


@dataclass(frozen=True)
class Material:
    """Surface reflectances of the lecture's model (and OpenGL's glMaterial).

    Parameters: ``ambient`` ``k_a``, ``diffuse`` ``k_d``, ``specular`` ``k_s`` (colours >= 0);
    ``shininess``, the exponent ``n_shiny`` (>= 0; OpenGL accepts 0..128, which the ``opengl``
    convention enforces); ``emission``, OpenGL's ``e_m`` (emitted radiance in the physical
    convention); ``lobe``, ``"phong"`` for the lecture's ``(V.R)^n`` or ``"blinn"`` for
    ``(N.H)^n``; ``energy_scale``, in [0, 1], the factor by which the ``phong`` BSDF scales
    ``k_d`` and ``k_s`` when ``max(k_d + k_s) > 1`` (Mitsuba 0.6's energy rescale): applied
    with the energy-normalised lobe only, as the lecture takes the coefficients as written.
    The defaults are glMaterial's (ambient 0.2, diffuse 0.8, specular 0, shininess 0,
    emission 0; OpenGL 2.1 spec, Table 2.11) and no rescale.
    """

    ambient: tuple = 0.2
    diffuse: tuple = 0.8
    specular: tuple = 0.0
    shininess: float = 0.0
    emission: tuple = 0.0
    lobe: str = field(default="phong")
    energy_scale: float = 1.0

    def __post_init__(self):
        store(self, "ambient", colour(self.ambient, "ambient"))
        store(self, "diffuse", colour(self.diffuse, "diffuse"))
        store(self, "specular", colour(self.specular, "specular"))
        store(self, "shininess", non_negative(self.shininess, "shininess"))
        store(self, "emission", colour(self.emission, "emission"))
        if self.lobe not in LOBES:
            raise ValueError(f"lobe must be one of {LOBES}, got {self.lobe!r}")
        scale = non_negative(self.energy_scale, "energy_scale")
        if scale > 1.0:
            raise ValueError(f"energy_scale must be in [0, 1], got {self.energy_scale!r}")
        store(self, "energy_scale", scale)
