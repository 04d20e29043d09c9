"""The BSDF argument of ``phongvsphys verify``: the CLI's syntax, for any registered plugin.

``analyze`` and ``fit`` accept the inline types of :data:`phongvsphys.bsdf_spec.INLINE_TYPES`
(with their keys checked); ``verify`` is for any BSDF, so a ``TYPE:KEY=VALUE,...`` whose
type is not one of those is taken as a Mitsuba plugin name (``principled``, a user's own
plugin registered by ``--plugin``) with values read by their look: a number, ``r/g/b``
(an RGB value), ``true``/``false``, else a string. Mitsuba then says what it does not
accept. ``PATH.xml[#ID]`` and the known inline types are parsed by :mod:`phongvsphys.bsdf_spec`.
"""

from __future__ import annotations

import math
import re

from .. import bsdf_spec
from ..bsdf_spec import BSDFSpec
from ..errors import UserError

_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


def _value(spec: str, key: str, text: str):
    """A generic inline value (see the module docstring)."""
    low = text.lower()
    if low in ("true", "false"):
        return low == "true"
    parts = text.split("/")
    try:
        numbers = [float(p) for p in parts]
    except ValueError:
        if len(parts) > 1:
            raise UserError(f"BSDF spec {spec!r}: '{key}' must be one number or r/g/b, got {text!r}") from None
        return text
    if not all(math.isfinite(v) for v in numbers):
        raise UserError(f"BSDF spec {spec!r}: '{key}' must be finite, got {text!r}")
    if len(numbers) == 1:
        return numbers[0]
    if len(numbers) != 3:
        raise UserError(f"BSDF spec {spec!r}: '{key}' must be one number or r/g/b, got {text!r}")
    return {"type": "rgb", "value": numbers}


def parse_spec(spec: str) -> BSDFSpec:
    """Parse a ``verify`` BSDF argument (see the module docstring); raises a one-line :class:`UserError`."""
    if not isinstance(spec, str) or not spec.strip():
        return bsdf_spec.parse_bsdf_spec(spec)  # its message for an empty argument
    text = spec.strip()
    type_name, _, rest = text.partition(":")
    if bsdf_spec._looks_like_path(text) or type_name.strip() in bsdf_spec.INLINE_TYPES:
        return bsdf_spec.parse_bsdf_spec(spec)
    type_name = type_name.strip()
    if not _NAME.match(type_name):
        raise UserError(f"BSDF spec {spec!r}: {type_name!r} is neither a plugin name nor an existing .xml file")
    plugin: dict = {"type": type_name}
    if rest.strip():
        for key, value in bsdf_spec.key_values(spec, rest):
            if key in plugin:
                raise UserError(f"BSDF spec {spec!r}: parameter {key!r} given twice")
            plugin[key] = _value(spec, key, value)
    params = {k: v for k, v in plugin.items() if k != "type"}
    label = type_name + ("(" + ",".join(f"{k}={bsdf_spec._format_value(v)}" for k, v in params.items()) + ")"
                         if params else "")
    return BSDFSpec(text=spec, label=label, plugin_dict=plugin, params=dict(plugin))


def load_spec(spec: BSDFSpec):
    """The ``mi.BSDF`` of ``spec`` (a one-line :class:`UserError` if Mitsuba refuses it or it is no BSDF)."""
    import mitsuba as mi

    loaded = spec.load()
    if not isinstance(loaded, mi.BSDF):
        raise UserError(f"BSDF spec {spec.text!r}: loads a {type(loaded).__name__}, not a BSDF")
    return loaded
