"""What converters in the field make of a Phong exponent: a perceptual roughness ``r`` from the
MTL/FBX ``Ns`` (and ``Ks``), each as its project's source states it (gathered in
``shared/references.md``, "Legacy material conversions"). A microfacet model then takes
``alpha = r^2``. None of them says how far it lands from the Phong lobe;
:mod:`phongvsphys.legacy.convert` measures that.

Every function takes ``ns`` (the exponent, >= 0) and ``ks`` (RGB, the specular colour) and
returns ``r`` in [0, 1].
"""

from __future__ import annotations

import math

#: Rec. 709 luminance weights, as Assimp's exporter and Azure's converter weigh ``Ks``.
LUMINANCE = (0.2125, 0.7154, 0.0721)


def _luminance(ks) -> float:
    return float(sum(w * float(c) for w, c in zip(LUMINANCE, ks)))


def _clip(value: float) -> float:
    return min(1.0, max(0.0, value))


def blender(ns: float, ks) -> float:
    """Blender's OBJ importer (``io/wavefront_obj/importer/obj_import_mtl.cc``): ``1 - sqrt(clamp(Ns, 0, 1000)/1000)``."""
    return 1.0 - math.sqrt(min(max(ns, 0.0), 1000.0) / 1000.0)


def assimp_gltf(ns: float, ks) -> float:
    """Assimp's glTF2 exporter: ``1 - clamp(sqrt(Ns/1000), 0, 1) * luminance(Ks)``."""
    return _clip(1.0 - _clip(math.sqrt(max(ns, 0.0) / 1000.0)) * _luminance(ks))


def trimesh(ns: float, ks) -> float:
    """trimesh's ``SimpleMaterial.to_pbr``: ``(2 / (Ns + 2))^(1/4)`` (the square root of Walter's alpha)."""
    return (2.0 / (max(ns, 0.0) + 2.0)) ** 0.25


def azure(ns: float, ks) -> float:
    """Azure Remote Rendering's FBX Phong conversion: ``sqrt(2 / (Ns I + 2))``, ``I`` the luminance of ``Ks``."""
    return _clip(math.sqrt(2.0 / (max(ns, 0.0) * _luminance(ks) + 2.0)))


def arnold(ns: float, ks) -> float:
    """Autodesk's ``convertShadersToArnold.py`` (Maya phong): ``sqrt(1 / (0.454 Ns + 3.357))``."""
    return _clip(math.sqrt(1.0 / (0.454 * max(ns, 0.0) + 3.357)))


def unity(ns: float, ks) -> float:
    """Unity URP's FBX importer: smoothness ``sqrt(Ns / 100)`` (Ns assumed in 0..100), ``r = 1 - smoothness``."""
    return _clip(1.0 - math.sqrt(max(ns, 0.0) * 0.01))


def maxon(ns: float, ks) -> float:
    """Maxon's FBX Phong: ``clamp(1 - log2(Ns) / 10, 0, 1)`` (``Ns`` <= 1: roughness 1)."""
    return 1.0 if ns <= 1.0 else _clip(1.0 - math.log2(ns) / 10.0)


#: The community formulas by name, with who uses each (for tables and sentences).
FORMULAS = {
    "blender": (blender, "Blender's importer"),
    "assimp_gltf": (assimp_gltf, "Assimp's glTF exporter"),
    "trimesh": (trimesh, "trimesh"),
    "azure": (azure, "Azure Remote Rendering"),
    "arnold": (arnold, "Autodesk's Arnold script"),
    "unity": (unity, "Unity URP"),
    "maxon": (maxon, "Maxon's importer"),
}
