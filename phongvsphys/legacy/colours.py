"""Mitsuba 0.x colour elements made Mitsuba 3's for ``phongvsphys upgrade``: a ``<spectrum>`` of
three numbers (or an emitter's of one), and a gamma-encoded ``<srgb>`` become linear ``<rgb>`` (IEC 61966-2-1 decoding,
through colour-science); a malformed or non-finite colour is a one-line error naming it.
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET

from ..errors import UserError


def _element_name(element: ET.Element) -> str:
    """``type 'id'`` of an XML ``element``, for change lines."""
    ident = element.get("id")
    return f"{element.get('type', element.tag)} {ident!r}" if ident else element.get("type", element.tag)


# A 0.5-era spectrum of three numbers (Mitsuba 3 reads "a b c" as wavelength:value pairs).
_TRIPLE = re.compile(r"^\s*([-+0-9.eE]+)(?:\s*,\s*|\s+)([-+0-9.eE]+)(?:\s*,\s*|\s+)([-+0-9.eE]+)\s*$")


def _fix_colours(root: ET.Element, source: str) -> list[str]:
    """The 0.x colours of ``root`` (the file ``source``, named in messages) made Mitsuba 3's:
    a ``<spectrum>`` of three numbers and an ``<srgb>`` become ``<rgb>``; a malformed or
    non-finite colour is a one-line :class:`UserError`. Returns one change line per colour."""
    import colour

    changes = []
    parents = {child: parent for parent in root.iter() for child in parent}
    for element in list(root.iter()):
        owner = _element_name(parents[element]) if element in parents else "scene"
        name = element.get("name", "?")
        if element.tag == "spectrum" and _TRIPLE.match(element.get("value", "")):
            values = _TRIPLE.match(element.get("value")).groups()
            _check_numbers(values, element, owner, source)
            element.tag = "rgb"
            element.set("value", ", ".join(values))
            changes.append(f"{owner}: <spectrum name={name!r}> of three numbers -> <rgb value=\"{', '.join(values)}\"> "
                           f"(Mitsuba 3 reads a spectrum as wavelength:value pairs)")
        elif element.tag == "spectrum" and element in parents and parents[element].tag == "emitter" and \
                re.fullmatch(r"\s*[-+0-9.eE]+\s*", element.get("value", "")):
            # Mitsuba 3 (RGB variants) reads one emitted number as that multiple of the D65
            # illuminant (10 -> RGB 12.0, 9.5, 9.1); 0.x's was a flat spectrum, grey in RGB.
            value = element.get("value").strip()
            _check_numbers([value], element, owner, source)
            element.tag = "rgb"
            element.set("value", ", ".join([value] * 3))
            changes.append(f"{owner}: <spectrum name={name!r} value={value!r}> -> <rgb value=\"{element.get('value')}\"> "
                           f"(Mitsuba 3 would read one emitted number as a D65 illuminant; 0.x's was flat)")
        elif element.tag == "srgb":
            value = element.get("value", "").strip()
            encoded = _srgb_values(value, element, owner, source)
            # 0.x's <srgb> is a gamma-encoded colour; Mitsuba 3's <rgb> is linear (IEC 61966-2-1 decoding).
            linear = [float(v) for v in colour.cctf_decoding(encoded, function="sRGB")]
            element.tag = "rgb"
            element.set("value", ", ".join(f"{v:.6g}" for v in (linear * 3 if len(linear) == 1 else linear)))
            changes.append(f"{owner}: <srgb name={name!r} value={value!r}> -> linear <rgb value=\"{element.get('value')}\"> "
                           f"(Mitsuba 3 has no <srgb>)")
    return changes


def _bad_colour(element: ET.Element, owner: str, source: str, why: str) -> UserError:
    """The one-line error for the colour ``element`` (inside ``owner``) of the scene ``source``."""
    return UserError(f"upgrade: {source}: <{element.tag} name={element.get('name', '?')!r}> in {owner} has "
                     f"value={element.get('value', '')!r}: {why}")


def _check_numbers(values, element: ET.Element, owner: str, source: str, negative: bool = True) -> list[float]:
    """``values`` (strings) as finite floats (non-negative unless ``negative``), or :func:`_bad_colour`."""
    try:
        numbers = [float(v) for v in values]
    except ValueError:
        raise _bad_colour(element, owner, source, "not a number") from None
    if not all(math.isfinite(v) for v in numbers):
        raise _bad_colour(element, owner, source, "a colour must be finite")
    if not negative and any(v < 0 for v in numbers):
        raise _bad_colour(element, owner, source, "a colour must not be negative")
    return numbers


def _srgb_values(value: str, element: ET.Element, owner: str, source: str) -> list[float]:
    """The gamma-encoded components of a 0.x ``<srgb value=...>``: ``#RRGGBB`` or one or three
    finite, non-negative numbers; anything else is :func:`_bad_colour`."""
    if value.startswith("#"):
        if not re.fullmatch(r"#[0-9a-fA-F]{6}", value):
            raise _bad_colour(element, owner, source, "a hex colour is #RRGGBB, six hex digits")
        return [int(value[i:i + 2], 16) / 255.0 for i in (1, 3, 5)]
    parts = value.replace(",", " ").split()
    if len(parts) not in (1, 3):
        raise _bad_colour(element, owner, source, "an sRGB colour is #RRGGBB or one or three numbers")
    return _check_numbers(parts, element, owner, source, negative=False)
