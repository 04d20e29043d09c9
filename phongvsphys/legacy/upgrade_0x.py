"""What scenes written by Mitsuba 0.3-0.6 and its exporters hold that Mitsuba 3's parser does not
read, rewritten on the XML before :func:`.upgrade.upgrade_scene` parses it; and ``-D`` parameters.

The rules follow Mitsuba's own upgrade stylesheets (mitsuba-renderer/mitsuba,
``data/schema/upgrade_0.3.0.xsl`` and ``upgrade_0.4.0.xsl``, which 0.4-0.6 applied to older
files) and its scene reader (``src/librender/scenehandler.cpp``):

- ``<camera>`` -> ``<sensor>``; a ``perspective`` one gets ``fovAxis`` = ``smaller`` (or
  ``larger`` where ``mapSmallerSide`` is false) and its ``toWorld`` a leading
  ``<scale x="-1"/>`` ("fix the handedness yet once more", 0.4.0's stylesheet);
- ``<luminaire>`` -> ``<emitter>``: ``intensity`` is ``radiance`` for ``area`` / ``constant``
  and ``irradiance`` for ``directional``; ``intensityScale`` (0.4+: ``scale``) is multiplied
  into the emitted value (Mitsuba 3's emitters have no scale), except on ``envmap``, whose
  ``scale`` Mitsuba 3 has;
- ``lambertian`` -> ``diffuse``; ``pngfilm`` / ``exrfilm`` -> ``hdrfilm`` (with ``alpha``
  -> ``pixelFormat``); ``<lookAt>`` -> ``<lookat>``; the sampler's ``depth`` and the
  integrator's ``luminaireSamples`` renamed as 0.4 did;
- ``$name`` in attribute values takes the ``-D name=value`` given (``mitsuba -D``); in an
  ``<include filename>`` a ``<default>`` value too (the file must be found to be inlined).

``toWorld`` ``<matrix>`` values need no change: 0.x and Mitsuba 3 both read the 16 numbers
row by row. ``serialized`` shapes' ``shapeIndex`` is renamed by Mitsuba's
``transform_upgrade``. Each function returns one line per change.
"""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET

from ..errors import UserError

#: Old plugin names -> Mitsuba 3's, per element tag, with why (0.3/0.4 stylesheets).
PLUGIN_RENAMES = {
    ("bsdf", "lambertian"): ("diffuse", "0.3's lambertian is 0.4's diffuse"),
    ("film", "pngfilm"): ("hdrfilm", "Mitsuba 3 has no pngfilm: the film is HDR, tonemap it when writing a PNG"),
    ("film", "exrfilm"): ("hdrfilm", "0.3's exrfilm is 0.4's hdrfilm"),
}

#: Parameters each Mitsuba 3 plugin reads (snake_case), for those an old scene's parameters are
#: checked against (the rest of an old film, sampler or environment map has no equivalent).
KNOWN_PARAMETERS = {
    "hdrfilm": {"width", "height", "crop_offset_x", "crop_offset_y", "crop_width", "crop_height", "sample_border",
                "compensate", "pixel_format", "component_format", "file_format"},
    "ldsampler": {"sample_count", "seed"},
    "independent": {"sample_count", "seed"},
    "stratified": {"sample_count", "seed", "jitter"},
    "envmap": {"filename", "scale", "to_world", "filter_type", "mis_compensation", "bitmap"},
    # 0.x's plastic read preserveColors, which Mitsuba 3's refuses as unreferenced.
    "plastic": {"diffuse_reflectance", "specular_reflectance", "int_ior", "ext_ior", "nonlinear"},
    "roughplastic": {"diffuse_reflectance", "specular_reflectance", "int_ior", "ext_ior", "nonlinear",
                     "distribution", "alpha", "sample_visible"},
}

#: The parameter an emitter's colour goes by, and the 0.x default when the file gives none.
EMITTED = {"area": "radiance", "constant": "radiance", "directional": "irradiance", "point": "intensity",
           "spot": "intensity"}

_NUMBER = re.compile(r"^[-+0-9.eE]+$")


def _name(element: ET.Element) -> str:
    ident = element.get("id")
    return f"{element.tag} {element.get('type', '')!r}" + (f" id {ident!r}" if ident else "")


def substitute_parameters(root: ET.Element, parameters: dict, source: str) -> list[str]:
    """Put the ``-D`` ``parameters`` (name -> value) into ``$name`` in every attribute of ``root``
    (the file ``source``), as Mitsuba 0.x's scene reader did; in an ``<include filename>`` a
    ``<default>`` value too. A ``$name`` left in an include, or one with neither a value nor a
    ``<default>``, is a one-line :class:`UserError`."""
    defaults = {d.get("name"): d.get("value", "") for d in root.iter("default") if d.get("name")}
    changes = []
    for element in root.iter():
        if element.tag == "default":
            continue
        for key, value in list(element.attrib.items()):
            if "$" not in value:
                continue
            names = re.findall(r"\$([A-Za-z_][A-Za-z0-9_]*)", value)
            known = {**defaults, **parameters} if element.tag == "include" else parameters
            missing = [n for n in names if n not in known and n not in defaults]
            if missing:
                raise UserError(f"upgrade: {source}: {element.tag} {key}={value!r} uses ${missing[0]}, which has no "
                                f"value: give -D {missing[0]}=VALUE")
            new = re.sub(r"\$([A-Za-z_][A-Za-z0-9_]*)", lambda m: known.get(m.group(1), m.group(0)), value)
            if new != value:
                element.set(key, new)
                origin = "-D" if all(n in parameters for n in names) else "-D and <default>"
                changes.append(f"{_name(element) if element.tag != 'include' else 'include'}: {key}={value!r} -> "
                               f"{new!r} ({origin})")
    return changes


def _child(element: ET.Element, name: str) -> ET.Element | None:
    return next((c for c in element if c.get("name") == name), None)


def _camera(camera: ET.Element, source: str) -> list[str]:
    """A 0.3 ``<camera>`` as 0.4's ``<sensor>`` (see the module docstring)."""
    changes = [f"{_name(camera)}: <camera> -> <sensor> (0.4 renamed cameras to sensors)"]
    camera.tag = "sensor"
    if camera.get("type") == "perspective":
        smaller = _child(camera, "mapSmallerSide")
        axis = "larger" if smaller is not None and smaller.get("value", "").lower() == "false" else "smaller"
        if smaller is not None:
            camera.remove(smaller)
        axis_element = ET.Element("string", name="fovAxis", value=axis)
        axis_element.tail = "\n"
        camera.insert(0, axis_element)
        changes.append(f"sensor {camera.get('type')!r}: "
                       + (f"mapSmallerSide={smaller.get('value')}" if smaller is not None else "no mapSmallerSide (true)")
                       + f" -> fovAxis={axis!r}")
    transform = _child(camera, "toWorld")
    if transform is not None and transform.tag == "transform":
        flip = ET.Element("scale", x="-1")
        flip.tail = transform.text
        transform.insert(0, flip)
        changes.append("sensor toWorld: <scale x=\"-1\"/> put first (0.4 changed the camera's handedness)")
    return changes


def upgrade_elements(root: ET.Element, source: str) -> list[str]:
    """The 0.3/0.4-era elements of ``root`` (the file ``source``) as 0.5/0.6 has them."""
    changes = []
    for element in list(root.iter()):
        if element.tag == "camera":
            changes += _camera(element, source)
        elif element.tag == "luminaire":
            element.tag = "emitter"
            changes.append(f"{_name(element)}: <luminaire> -> <emitter> (0.4 renamed luminaires to emitters)")
            kind = element.get("type")
            intensity = _child(element, "intensity")
            new = {"area": "radiance", "constant": "radiance", "directional": "irradiance"}.get(kind)
            if intensity is not None and new:
                intensity.set("name", new)
                changes.append(f"{_name(element)}: intensity -> {new} (0.4's name for this emitter's quantity)")
        elif element.tag == "lookAt":
            element.tag = "lookat"
            changes.append("<lookAt> -> <lookat> (Mitsuba 3 reads only the lower-case tag)")
        rename = PLUGIN_RENAMES.get((element.tag, element.get("type")))
        if rename:
            old = element.get("type")
            element.set("type", rename[0])
            changes.append(f"{_name(element)}: {old} -> {rename[0]} ({rename[1]})")
            if element.tag == "film":
                alpha = _child(element, "alpha")
                if alpha is not None:
                    value = "rgba" if alpha.get("value", "").lower() == "true" else "rgb"
                    alpha.tag, alpha.attrib = "string", {"name": "pixelFormat", "value": value}
                    changes.append(f"{_name(element)}: alpha -> pixelFormat={value!r}")
        for old, new in (("luminaireSamples", "emitterSamples"), ("depth", "dimension"),
                         ("focusDepth", "focusDistance"), ("intensityScale", "scale")):
            child = _child(element, old)
            if child is not None and (old != "depth" or element.tag == "sampler"):
                child.set("name", new)
                changes.append(f"{_name(element)}: {old} -> {new} (renamed in 0.4)")
    return changes


def _scaled(value: str, scale: float) -> str | None:
    """The colour ``value`` (numbers, comma or space separated) times ``scale``; ``None`` if not numbers."""
    parts = value.replace(",", " ").split()
    if not parts or not all(_NUMBER.match(p) for p in parts):
        return None
    return ", ".join(f"{float(p) * scale:.9g}" for p in parts)


def fold_emitter_scales(root: ET.Element, source: str) -> list[str]:
    """Multiply each emitter's ``scale`` (0.x's ``intensityScale``) into what it emits, for the
    emitters of :data:`EMITTED` (Mitsuba 3 gives them no scale; ``envmap`` keeps its own).
    A scaled texture or spectrum of wavelengths is a one-line :class:`UserError`."""
    changes = []
    for emitter in root.iter("emitter"):
        scale = _child(emitter, "scale")
        kind = emitter.get("type")
        if scale is None or kind not in EMITTED:
            continue
        try:
            factor = float(scale.get("value", ""))
        except ValueError:
            raise UserError(f"upgrade: {source}: emitter {kind!r} has scale={scale.get('value')!r}, not a number") from None
        name = EMITTED[kind]
        value = _child(emitter, name)
        emitter.remove(scale)
        if value is None:  # the 0.x default: 1
            value = ET.SubElement(emitter, "rgb", name=name, value=f"{factor:.9g}")
            changes.append(f"emitter {kind!r}: scale {factor:g} -> {name} = {factor:g} (the default 1 times the scale)")
            continue
        scaled = _scaled(value.get("value", ""), factor) if value.tag in ("rgb", "float", "spectrum") else None
        if scaled is None:
            raise UserError(f"upgrade: {source}: emitter {kind!r} scales a <{value.tag} name={name!r}> by {factor:g}: "
                            f"Mitsuba 3 has no emitter scale; multiply the {name} into the file")
        changes.append(f"emitter {kind!r}: scale {factor:g} multiplied into {name} ({value.get('value')} -> {scaled}; "
                       f"Mitsuba 3's {kind} has no scale)")
        value.set("value", scaled)
    return changes


def drop_unknown_parameters(props, node_name: str) -> list[str]:
    """Remove from the parsed ``props`` (of a plugin in :data:`KNOWN_PARAMETERS`) what Mitsuba 3's
    plugin does not read; ``node_name`` names it in the change lines."""
    known = KNOWN_PARAMETERS.get(props.plugin_name())
    if known is None:
        return []
    changes = []
    for key in list(props.keys()):
        if key not in known and not key.startswith(("phongvsphys_", "_arg_")):  # _arg_N: a child node
            changes.append(f"{node_name}: dropped {key}={props[key]} (Mitsuba 3's {props.plugin_name()} has no {key})")
            del props[key]
    return changes


def legacy_hint(source, label: str) -> str:
    """``"; it is a Mitsuba 0.x scene ..."`` when the file ``source`` declares a 0.x version
    (Mitsuba 3 reads most of those, but not their spectra or renamed plugins), else ``""``."""
    if not isinstance(source, str):
        return ""
    try:
        for _, root in ET.iterparse(source, events=("start",)):  # the root's start tag only
            version = (root.get("version") or "").strip()
            break
        else:
            return ""
    except (ET.ParseError, OSError, UnicodeDecodeError):
        return ""
    if not version.startswith("0."):
        return ""
    return (f"; it is a Mitsuba {version} scene: 'phongvsphys upgrade {label} -o NEW.xml' writes it "
            f"for Mitsuba 3 (see the README's \"Import your own materials\")")
