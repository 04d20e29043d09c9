"""An MTL material as this package's ``phong`` BSDF (and, where it emits, an ``area`` emitter).

The MTL specification (Wavefront Technologies, "Material Library File (.mtl)", Advanced
Visualizer manual, appendix B2, "Illumination models") writes ``illum 2`` as::

    color = Ka Ia + Kd { SUM_j (N . L_j) I_j } + Ks { SUM_j ((H . H_j)^Ns) I_j }

with ``H_j`` "the unit vector bisector between L_j and V": the specular lobe of ``Ns`` is the
**Blinn** (half-vector) lobe, un-normalised. So ``Ns`` is written as the ``exponent`` of a
``lobe="blinn"`` phong BSDF (``--lobe phong`` reads it as a mirror-lobe exponent instead);
the plugin's energy normalisation is what the budget's ``normalised_lobe`` step measures.
``illum 0`` is "color = Kd" (no lighting): a black BSDF under an ``area`` emitter of radiance
``Kd`` (times ``map_Kd``), which renders as exactly that colour; ``illum 1`` is the diffuse and ambient terms only
(``Ks`` dropped); ``illum 3`` to ``10`` add ray-traced reflection, refraction and
transparency, which a phong BSDF has not: they are read as ``illum 2`` and named in a note.
The same appendix says a map's value "is multiplied by" its colour (``map_Kd`` by ``Kd``):
a map whose factor is not 1 is multiplied into a linear EXR beside the scene.
"""

from __future__ import annotations

import re
import shutil
from dataclasses import dataclass, field
from pathlib import Path

from .obj_mtl import DEFAULT_KD, MtlMaterial

#: The exponent written where an MTL gives ``Ks`` but no ``Ns`` (Mitsuba 0.6's phong default).
DEFAULT_NS = 30.0

#: What ``illum`` 3..10 add that the phong BSDF does not have (MTL spec, "Illumination models").
ILLUM_EXTRAS = {3: "ray-traced reflection", 4: "glass transparency and ray-traced reflection",
                5: "Fresnel ray-traced reflection", 6: "ray-traced refraction",
                7: "Fresnel refraction and reflection", 8: "reflection (not ray traced)",
                9: "glass transparency", 10: "shadows cast onto invisible surfaces"}


@dataclass
class PhongMaterial:
    """What :func:`phong_material` makes of one MTL material.

    Fields: ``id`` (the XML id), ``params`` (phong parameter -> ``("rgb", (r, g, b))``,
    ``("float", x)``, ``("string", s)`` or ``("bitmap", file name relative to the scene,
    raw)``), ``emission`` (``None`` or the same kind of value: the area emitter's radiance),
    ``notes`` (one line each).
    """

    id: str
    params: dict
    emission: tuple | None = None
    notes: list = field(default_factory=list)


def xml_id(name: str) -> str:
    """``name`` as an XML id the tools can use: letters, digits, ``_`` and ``-`` (a ``.`` would read
    as the ``ID.physical`` sibling convention)."""
    return re.sub(r"[^A-Za-z0-9_-]", "_", name) or "unnamed"


def _texture(source: Path, factor, colour: bool, out: Path, name: str) -> tuple:
    """The bitmap value for the map ``source`` times ``factor`` (RGB tuple), written under
    ``out/textures/`` as ``name``: copied as it is when ``factor`` is 1, else multiplied into a
    linear float EXR (a colour map is decoded from sRGB first, as Mitsuba's ``bitmap`` does)."""
    import mitsuba as mi
    import numpy as np

    folder = out / "textures"
    folder.mkdir(exist_ok=True)
    if all(abs(f - 1.0) < 1e-12 for f in factor):
        target = folder / f"{name}{source.suffix.lower()}"
        shutil.copyfile(source, target)
        return ("bitmap", f"textures/{target.name}", not colour)
    try:
        bitmap = mi.Bitmap(str(source))
    except RuntimeError as exc:
        raise ValueError(f"cannot read the texture {source}: {str(exc).splitlines()[-1]}") from None
    if not colour:
        bitmap.set_srgb_gamma(False)  # a scalar map's values are data, not gamma-encoded colour
    linear = bitmap.convert(mi.Bitmap.PixelFormat.RGB if colour else mi.Bitmap.PixelFormat.Y,
                            mi.Struct.Type.Float32, srgb_gamma=False)
    pixels = np.array(linear, dtype=np.float32).reshape(linear.height(), linear.width(), -1)
    scale = np.asarray(factor if colour else factor[:1], dtype=np.float32)
    target = folder / f"{name}.exr"
    mi.Bitmap(pixels * scale).write(str(target))
    return ("bitmap", f"textures/{target.name}", not colour)


def _is_one(colour) -> bool:
    return colour is None or all(abs(c - 1.0) < 1e-12 for c in colour)


def _reflectance(colour, statement: str, where: str, notes: list):
    """``colour`` (an MTL ``Kd`` / ``Ks`` / ``Ka``) with each channel at most 1, and a note where
    one was above: a reflectance reflects at most the light that arrives, and Mitsuba refuses
    an ``rgb`` reflectance above 1 (a ``Ka`` of 20 is an old way of marking a lamp)."""
    if colour is None or max(colour) <= 1.0:
        return colour
    clamped = tuple(min(c, 1.0) for c in colour)
    notes.append(f"{where}: {statement} {' '.join(f'{c:g}' for c in colour)} clamped to "
                 f"{' '.join(f'{c:g}' for c in clamped)} (a reflectance above 1; Mitsuba refuses it)")
    return clamped


def phong_material(material: MtlMaterial | None, name: str, lobe: str | None, out: Path,
                   xml_name: str | None = None) -> PhongMaterial:
    """The phong BSDF of the MTL ``material`` (``None``: the default material ``name`` gets).

    Parameters: ``material`` an :class:`MtlMaterial` or ``None``; ``name`` the name faces use;
    ``lobe`` ``"blinn"`` / ``"phong"`` or ``None`` (the MTL's ``illum 2``: Blinn); ``out`` the
    scene's folder (textures are written under it); ``xml_name`` its XML id (default
    :func:`xml_id` of ``name``; the importer makes it unique in the scene).
    """
    from .. import model

    result = PhongMaterial(xml_name or xml_id(name), {})
    if material is None:
        result.params["diffuse_reflectance"] = ("rgb", DEFAULT_KD)
        result.params["specular_reflectance"] = ("rgb", (0.0, 0.0, 0.0))
        return result
    notes, where = result.notes, f"material {name!r} ({material.where})"
    illum = 2 if material.illum is None else material.illum
    kd = material.kd if material.kd is not None else DEFAULT_KD
    if material.kd is None:
        notes.append(f"{where}: no Kd, read as {DEFAULT_KD[0]:g} grey")
    ks = (_reflectance(material.ks, "Ks", where, notes) if material.ks is not None and illum not in (0, 1)
          else (0.0, 0.0, 0.0))
    if illum == 1 and material.ks is not None and any(material.ks):
        notes.append(f"{where}: illum 1 (no specular term): Ks {' '.join(f'{v:g}' for v in material.ks)} not used")
    if illum > 2:
        notes.append(f"{where}: illum {illum} read as illum 2: the phong BSDF has no {ILLUM_EXTRAS[illum]}")
    emission = material.ke if material.ke is not None and any(material.ke) else None
    if illum == 0:  # "color = Kd": an emitter of that radiance over a black surface shows exactly Kd
        emission, kd, ks = kd, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
        notes.append(f"{where}: illum 0 (constant colour, no lighting): a black surface emitting radiance Kd")
    else:  # Kd is a reflectance (with illum 0 a radiance, not bounded)
        kd = _reflectance(kd, "Kd", where, notes)
    params = result.params
    params["diffuse_reflectance"] = ("rgb", tuple(kd))
    params["specular_reflectance"] = ("rgb", tuple(ks))
    ns = material.ns
    if ns is None and any(ks):
        ns = DEFAULT_NS
        notes.append(f"{where}: no Ns, exponent {DEFAULT_NS:g} (Mitsuba 0.6's phong default)")
    if ns is not None:
        params["exponent"] = ("float", ns)
    params["lobe"] = ("string", lobe or "blinn")
    ka = _reflectance(material.ka, "Ka", where, notes)
    if ka is not None:
        params["ambient_reflectance"] = ("rgb", tuple(ka))
    # Each map times its statement's value as clamped (illum 0's Kd, a radiance, as written).
    maps = {"map_Kd": ("diffuse_reflectance" if illum != 0 else None, material.kd if illum == 0 else
                       (kd if material.kd is not None else None), True),
            "map_Ks": ("specular_reflectance", ks if material.ks is not None else None, True),
            "map_Ka": ("ambient_reflectance", ka, True),
            "map_Ns": ("exponent", None if ns is None else (ns,) * 3, False),
            "map_Ke": (None, material.ke, True)}
    for statement, (texture, source_map) in ((k, material.maps[k]) for k in maps if k in material.maps):
        parameter, base, colour = maps[statement]
        if statement == "map_Ks" and illum in (0, 1) or statement == "map_Ke" and illum == 0:
            notes.append(f"{where}: {statement} not used (illum {illum})")
            continue
        value = _texture(texture, tuple(base) if base is not None else (1.0,) * 3, colour, out,
                         f"{result.id}_{statement[4:]}")
        if not _is_one(base):
            notes.append(f"{where}: {statement} multiplied by its {statement[4:]} "
                         f"{' '.join(f'{v:g}' for v in base[:3 if colour else 1])} (the MTL spec's rule) into {value[1]}")
        if parameter is None:
            emission = value
        else:
            params[parameter] = value
    if material.d is not None and material.d < 1 or material.tr is not None and material.tr > 0:
        notes.append(f"{where}: " + ", ".join(f"{k} {v:g}" for k, v in (("d", material.d), ("Tr", material.tr))
                                              if v is not None) + " (transparency) kept here only: the phong BSDF is opaque")
    if material.ni is not None:
        notes.append(f"{where}: Ni {material.ni:g} kept here only: the index of refraction a physical stand-in "
                     f"could take for its coat")
    for other in material.other:
        notes.append(f"{where}: {other!r} not read (no phong parameter)")
    if params["diffuse_reflectance"][0] == "rgb" and params["specular_reflectance"][0] == "rgb":
        peak = max(a + b for a, b in zip(params["diffuse_reflectance"][1], params["specular_reflectance"][1]))
        scale = model.energy_scale(peak)
        if scale != 1.0:
            notes.append(f"{where}: max(Kd + Ks) = {peak:.4g} > 1, kept as authored; the phong plugin scales "
                         f"both by {scale:.4g} (Mitsuba 0.6's energy rescale)")
    if isinstance(emission, tuple) and emission and emission[0] != "bitmap":
        emission = ("rgb", tuple(emission))
    result.emission = emission
    return result
