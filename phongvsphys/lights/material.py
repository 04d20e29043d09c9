"""The material of the lecture's lighting model (and of OpenGL's glMaterial), as a plain
validated value type."""

from __future__ import annotations

from dataclasses import dataclass

from .. import model
from ..materials import PhongEquivalent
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
    lobe: model.SpecularLobe = model.DEFAULT_LOBE
    energy_scale: float = 1.0

    def __post_init__(self):
        store(self, "ambient", colour(self.ambient, "ambient"))
        store(self, "diffuse", colour(self.diffuse, "diffuse"))
        store(self, "specular", colour(self.specular, "specular"))
        store(self, "shininess", non_negative(self.shininess, "shininess"))
        store(self, "emission", colour(self.emission, "emission"))
        store(self, "lobe", model.lobe(self.lobe))  # the lobe object, given by name or as itself
        scale = non_negative(self.energy_scale, "energy_scale")
        if scale > 1.0:
            raise ValueError(f"energy_scale must be in [0, 1], got {self.energy_scale!r}")
        store(self, "energy_scale", scale)

    @classmethod
    def from_phong(cls, phong: PhongEquivalent, ambient=None, emission=0.0, energy_scale: float = 1.0) -> "Material":
        """The lecture's material of a Phong material (:class:`~phongvsphys.materials.PhongEquivalent`
        or a subclass): its ``k_d``, ``k_s``, exponent (``shininess``) and lobe as they are.

        Parameters: ``phong``; ``ambient``, ``k_a`` (default: ``k_d``, the lecture's usual
        choice and the ``phong`` plugin's default ``ambient_reflectance``); ``emission``;
        ``energy_scale``, as for :class:`Material`.
        """
        return cls(ambient=tuple(phong.diffuse) if ambient is None else ambient, diffuse=tuple(phong.diffuse),
                   specular=tuple(phong.specular), shininess=float(phong.exponent), emission=emission,
                   lobe=phong.lobe, energy_scale=energy_scale)

    def phong(self, normalized: bool = True, ensure_energy_conservation: bool = False) -> PhongEquivalent:
        """This material's ``k_d``, ``k_s``, shininess and lobe as a
        :class:`~phongvsphys.materials.PhongEquivalent` (``ambient`` and ``emission`` have no
        place there); the flags as for that type."""
        return PhongEquivalent(self.diffuse, self.specular, self.shininess, self.lobe, normalized=normalized,
                               ensure_energy_conservation=ensure_energy_conservation)
