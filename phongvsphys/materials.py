"""The Phong material: the one type for ``k_d``, ``k_s``, ``n`` and the lobe.

:class:`PhongEquivalent` is what the stand-ins, the fits (:class:`phongvsphys.fitting.PhongParams`
is its subclass that keeps fitted values as they are) and the tables pass around; its energy
rule is :func:`phongvsphys.model.energy_scale`, the ``phong`` plugin's own. It is a leaf of the
package: it imports only :mod:`phongvsphys.model`. The material of a loaded BSDF is
:func:`phongvsphys.bsdf_reading.phong_equivalent`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from . import model


@dataclass(frozen=True)
class PhongEquivalent:
    """A Phong material: RGB ``diffuse`` (k_d) and ``specular`` (k_s), ``exponent`` n, ``lobe``
    (a :class:`phongvsphys.model.SpecularLobe`, or its name; default
    :data:`phongvsphys.model.DEFAULT_LOBE`).

    ``normalized``: whether the lobe carries its energy normalisation (the ``phong`` plugin's
    ``normalized``); ``ensure_energy_conservation``: whether the plugin scales ``k_d`` and
    ``k_s`` by ``0.99 / max(k_d + k_s)`` when that maximum exceeds 1 (Mitsuba 0.6's rule).
    ``diffuse`` and ``specular`` are the coefficients as written; :meth:`rendered` gives the
    ones Mitsuba renders with.
    """

    diffuse: tuple[float, float, float]
    specular: tuple[float, float, float]
    exponent: float
    lobe: model.SpecularLobe = model.DEFAULT_LOBE
    normalized: bool = True
    ensure_energy_conservation: bool = True

    def __post_init__(self):
        # The lobe field holds the lobe object (given by name or as the object; ValueError otherwise).
        object.__setattr__(self, "lobe", model.lobe(self.lobe))

    @property
    def energy_scale(self) -> float:
        """The factor the ``phong`` plugin applies to both reflectances: ``0.99/max(k_d+k_s)`` or 1."""
        peak = float(np.max(np.asarray(self.diffuse) + np.asarray(self.specular)))
        return model.energy_scale(peak, self.ensure_energy_conservation)

    def rendered(self) -> "PhongEquivalent":
        """The material with the plugin's energy rescale applied: the values Mitsuba renders with."""
        scale = self.energy_scale
        if scale == 1.0:
            return self
        return replace(self, diffuse=tuple(float(v) * scale for v in self.diffuse),
                       specular=tuple(float(v) * scale for v in self.specular))

    @property
    def conserves_energy(self) -> bool:
        """Whether ``k_d + k_s <= 1`` in every channel (the normalised lobes then conserve energy)."""
        return bool(np.max(np.add(self.diffuse, self.specular)) <= 1.0 + model.ENERGY_TOLERANCE)

    def as_dict(self) -> dict:
        """As a Mitsuba ``phong`` BSDF dictionary (for ``mi.load_dict``)."""
        return {"type": "phong", "lobe": self.lobe, "exponent": float(self.exponent),
                "normalized": bool(self.normalized),
                "ensure_energy_conservation": bool(self.ensure_energy_conservation),
                "diffuse_reflectance": {"type": "rgb", "value": [float(v) for v in self.diffuse]},
                "specular_reflectance": {"type": "rgb", "value": [float(v) for v in self.specular]}}

    def summary(self) -> dict:
        """The parameters, JSON-ready (for tables and ``report.json``)."""
        return {"lobe": self.lobe, "diffuse": [float(v) for v in self.diffuse],
                "specular": [float(v) for v in self.specular], "exponent": float(self.exponent),
                "normalized": bool(self.normalized)}

    def to_xml(self, bsdf_id: str = "", version: str | None = None) -> str:
        """A Mitsuba XML ``<bsdf type="phong">`` element with these parameters.

        Parameters: ``bsdf_id`` the element's ``id`` (none if empty); ``version`` a scene
        format version such as ``"3.0.0"``: with it the element is a file of its own that
        ``mi.load_file`` accepts (a root element must carry one), without it the element is
        for pasting into a scene.
        """
        import xml.etree.ElementTree as ET

        def number(x) -> str:
            return f"{float(x):.6g}"

        attributes = {"type": "phong", **({"id": bsdf_id} if bsdf_id else {}), **({"version": version} if version else {})}
        element = ET.Element("bsdf", attributes)
        children = [("string", "lobe", self.lobe.name), ("float", "exponent", number(self.exponent)),
                    ("rgb", "diffuse_reflectance", ", ".join(map(number, self.diffuse))),
                    ("rgb", "specular_reflectance", ", ".join(map(number, self.specular))),
                    ("boolean", "normalized", "true" if self.normalized else "false")]
        for tag, name, value in children:
            ET.SubElement(element, tag, {"name": name, "value": value})
        if not self.conserves_energy and not self.ensure_energy_conservation:
            element.append(ET.Comment(" k_d + k_s > 1 in some channel: keep the values as they are "))
        ET.SubElement(element, "boolean", {"name": "ensure_energy_conservation",
                                           "value": "true" if self.ensure_energy_conservation else "false"})
        ET.indent(element, space="    ")
        return ET.tostring(element, encoding="unicode", short_empty_elements=True).replace(" />", "/>") + "\n"
