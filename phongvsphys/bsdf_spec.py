"""The BSDF argument syntax shared by ``phongvsphys analyze`` and ``phongvsphys fit``.

A BSDF argument is one of:

1. **An inline form** ``TYPE[:KEY=VALUE,KEY=VALUE,...]``, for example::

       diffuse:reflectance=0.5
       diffuse:reflectance=0.8/0.3/0.1                 (RGB: three numbers joined by '/')
       roughconductor:distribution=ggx,alpha=0.1,material=Au
       roughplastic:alpha=0.2,diffuse_reflectance=0.6/0.2/0.2
       phong:exponent=50,lobe=blinn,diffuse_reflectance=0.4,specular_reflectance=0.3

   ``TYPE`` is one of :data:`INLINE_TYPES`; each type accepts the keys listed there
   (the names of the Mitsuba plugin's own parameters). Numbers are floats; a reflectance
   is one number (grey) or ``r/g/b``; ``true``/``false`` for booleans.

2. **A path to a Mitsuba XML file**, optionally followed by ``#ID``: a file whose root is a
   ``<bsdf>`` loads that BSDF; a scene file gives its first ``<bsdf>`` in document order
   (top level or inside a shape), or the one whose ``id`` is ``ID``. A string is taken as a
   path when it ends in ``.xml`` (before any ``#ID``) or names an existing file.

Bad arguments raise :class:`~phongvsphys.errors.UserError` with a one-line message that
names the argument and what is wrong with it.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

from .errors import UserError, not_a_file

# Value kinds of the inline form.
_FLOAT, _RGB, _BOOL = "float", "rgb", "bool"


def _choice(*values):
    return ("choice", values)


#: Conductor presets accepted by ``material=``: those of Mitsuba 3.9's table that load in RGB variants.
CONDUCTOR_MATERIALS = ("none", "Au", "Ag", "Al", "Cu", "Cr", "W", "Hg", "Li", "K", "Rh",
                       "a-C", "AlSb", "Cu2O", "CuO", "d-C", "Se", "SiC", "SnTe", "Ta", "TiN", "VN", "Be")

#: Per inline type: ``{key: kind}``; ``kind`` is ``"float"``, ``"rgb"``, ``"bool"`` or ``("choice", values)``.
INLINE_TYPES: dict[str, dict[str, object]] = {
    "diffuse": {"reflectance": _RGB},
    "roughconductor": {"distribution": _choice("beckmann", "ggx"), "alpha": _FLOAT,
                       "alpha_u": _FLOAT, "alpha_v": _FLOAT,
                       "material": _choice(*CONDUCTOR_MATERIALS), "specular_reflectance": _RGB,
                       "eta": _RGB, "k": _RGB, "sample_visible": _BOOL},
    "conductor": {"material": _choice(*CONDUCTOR_MATERIALS), "specular_reflectance": _RGB,
                  "eta": _RGB, "k": _RGB},
    "roughplastic": {"distribution": _choice("beckmann", "ggx"), "alpha": _FLOAT,
                     "diffuse_reflectance": _RGB, "specular_reflectance": _RGB,
                     "int_ior": _FLOAT, "ext_ior": _FLOAT, "nonlinear": _BOOL},
    "plastic": {"diffuse_reflectance": _RGB, "specular_reflectance": _RGB,
                "int_ior": _FLOAT, "ext_ior": _FLOAT, "nonlinear": _BOOL},
    "phong": {"diffuse_reflectance": _RGB, "specular_reflectance": _RGB, "exponent": _FLOAT,
              "lobe": _choice("phong", "blinn"), "normalized": _BOOL,
              "ensure_energy_conservation": _BOOL},
}

# Keys whose value must be > 0 (roughness, IOR) or >= 0 (exponent, reflectances).
_POSITIVE = {"alpha", "alpha_u", "alpha_v", "int_ior", "ext_ior"}


@dataclass(frozen=True)
class BSDFSpec:
    """A parsed BSDF argument.

    ``text``: the argument as given. ``label``: a short name for legends and file names.
    ``plugin_dict``: a ``mi.load_dict`` dictionary (inline form), else ``None``.
    ``xml_path`` / ``xml_id``: the XML file and the chosen bsdf id (XML form), else ``None``.
    """

    text: str
    label: str
    plugin_dict: dict | None = None
    xml_path: str | None = None
    xml_id: str | None = None
    params: dict = field(default_factory=dict)

    @property
    def plugin_type(self) -> str:
        """The Mitsuba plugin type (``roughconductor``, ``phong``, ...)."""
        if self.plugin_dict is not None:
            return self.plugin_dict["type"]
        return self.params.get("type", "xml")

    def load(self):
        """The ``mi.BSDF`` for this spec in the active variant (see :func:`load_bsdf`)."""
        return load_bsdf(self)


def _parse_number(spec: str, key: str, text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise UserError(f"BSDF spec {spec!r}: '{key}' must be a number, got {text!r}") from None
    if not math.isfinite(value):
        raise UserError(f"BSDF spec {spec!r}: '{key}' must be finite, got {text!r}")
    if key in _POSITIVE and value <= 0.0:
        raise UserError(f"BSDF spec {spec!r}: '{key}' must be > 0, got {text!r}")
    if value < 0.0:
        raise UserError(f"BSDF spec {spec!r}: '{key}' must be >= 0, got {text!r}")
    return value


def _parse_value(spec: str, key: str, kind, text: str):
    if kind == _FLOAT:
        return _parse_number(spec, key, text)
    if kind == _RGB:
        parts = text.split("/")
        if len(parts) not in (1, 3):
            raise UserError(f"BSDF spec {spec!r}: '{key}' must be one number or r/g/b, got {text!r}")
        values = [_parse_number(spec, key, p) for p in parts]
        return {"type": "rgb", "value": values * 3 if len(values) == 1 else values}
    if kind == _BOOL:
        low = text.lower()
        if low in ("true", "1", "yes"):
            return True
        if low in ("false", "0", "no"):
            return False
        raise UserError(f"BSDF spec {spec!r}: '{key}' must be true or false, got {text!r}")
    _, choices = kind
    if text not in choices:
        raise UserError(f"BSDF spec {spec!r}: '{key}' must be one of {', '.join(choices)}, got {text!r}")
    return text


def _format_value(value) -> str:
    if isinstance(value, dict):
        v = value["value"]
        return f"{v[0]:g}" if v[0] == v[1] == v[2] else "/".join(f"{x:g}" for x in v)
    if isinstance(value, float):
        return f"{value:g}"
    return str(value).lower() if isinstance(value, bool) else str(value)


def parse_inline(spec: str) -> BSDFSpec:
    """Parse the inline form ``TYPE[:KEY=VALUE,...]`` (see the module docstring)."""
    text = spec.strip()
    type_name, _, rest = text.partition(":")
    type_name = type_name.strip()
    if type_name not in INLINE_TYPES:
        raise UserError(f"BSDF spec {spec!r}: unknown BSDF type {type_name!r} "
                        f"(inline types: {', '.join(INLINE_TYPES)}; or give a path to an .xml file)")
    allowed = INLINE_TYPES[type_name]
    plugin: dict = {"type": type_name}
    params: dict = {"type": type_name}
    if rest.strip():
        for key, value in key_values(spec, rest):
            if key not in allowed:
                raise UserError(f"BSDF spec {spec!r}: unknown parameter {key!r} for {type_name} "
                                f"(known: {', '.join(allowed)})")
            if key in plugin:
                raise UserError(f"BSDF spec {spec!r}: parameter {key!r} given twice")
            plugin[key] = _parse_value(spec, key, allowed[key], value)
            params[key] = plugin[key]
    if "material" in plugin and ("eta" in plugin or "k" in plugin):
        raise UserError(f"BSDF spec {spec!r}: give either 'material' or 'eta'/'k', not both")
    if "alpha" in plugin and ("alpha_u" in plugin or "alpha_v" in plugin):
        raise UserError(f"BSDF spec {spec!r}: give either 'alpha' or 'alpha_u'/'alpha_v', not both")
    if type_name == "phong":
        # The fits compare per-channel parameters: always load RGB textures.
        for key, default in (("diffuse_reflectance", 0.5), ("specular_reflectance", 0.2)):
            plugin.setdefault(key, {"type": "rgb", "value": [default] * 3})
    label = type_name + ("(" + ",".join(f"{k}={_format_value(v)}" for k, v in params.items()
                                        if k != "type") + ")" if len(params) > 1 else "")
    return BSDFSpec(text=spec, label=label, plugin_dict=plugin, params=params)


def _looks_like_path(text: str) -> bool:
    path = text.split("#", 1)[0]
    return path.lower().endswith(".xml") or os.path.isfile(path)


def _parsed(spec: str, path: str):
    """The Mitsuba parser's state of the file at ``path`` (its ``<default>`` values and
    ``$name`` references resolved by the parser itself), references resolved, and the
    indices of its outermost BSDF nodes in document order (a nested BSDF belongs to its
    parent). Parsed for the active variant (``scalar_rgb`` when none is set: parsing
    instantiates nothing)."""
    import mitsuba as mi
    import mitsuba.parser as parser

    config = parser.ParserConfig(mi.variant() or "scalar_rgb")
    try:
        state = parser.parse_file(config, path)
        parser.transform_all(config, state)
    except (RuntimeError, UnicodeDecodeError) as exc:
        raise UserError(f"BSDF spec {spec!r}: not a Mitsuba XML file Mitsuba can read ({_first_line(exc)})") from None
    bsdfs = [i for i, node in enumerate(state.nodes) if node.type == mi.ObjectType.BSDF]
    nested = {child for i in bsdfs for child in _child_nodes(state, i)}
    return config, state, [i for i in bsdfs if i not in nested]


def _child_nodes(state, index) -> list[int]:
    """Indices of the nodes that node ``index`` refers to (its nested plugins)."""
    import mitsuba as mi

    props = state.nodes[index].props
    # The property's type first: reading a colour (``props[key]``) casts it to the active
    # variant's type, which fails (std::bad_cast) when no variant, or another one, is active.
    return [props[key].index() for key in props.keys() if props.type(key) == mi.Properties.Type.ResolvedReference]


def _chosen(spec: str, state, outermost: list[int], wanted: str) -> int:
    """The node of the BSDF ``wanted`` (an id; empty: the first BSDF), or a UserError."""
    if not outermost:
        raise UserError(f"BSDF spec {spec!r}: the file has no <bsdf> element")
    if not wanted:
        return outermost[0]
    ids = [state.nodes[i].props.id() for i in outermost]
    if wanted not in ids:
        raise UserError(f"BSDF spec {spec!r}: no <bsdf id={wanted!r}> in the file "
                        f"(ids: {', '.join(i for i in ids if i) or 'none'})")
    return outermost[ids.index(wanted)]


def parse_xml(spec: str) -> BSDFSpec:
    """Parse the XML form ``PATH[#ID]`` (see the module docstring); checks the file now."""
    path, _, wanted = spec.partition("#")
    if not_a_file(path):
        raise UserError(f"BSDF spec {spec!r}: {not_a_file(path)}")
    _, state, outermost = _parsed(spec, path)
    props = state.nodes[_chosen(spec, state, outermost, wanted)].props
    bsdf_id = props.id() or ""
    label = f"{os.path.splitext(os.path.basename(path))[0]}#{bsdf_id or props.plugin_name()}"
    return BSDFSpec(text=spec, label=label, xml_path=path, xml_id=wanted or bsdf_id or None,
                    params={"type": props.plugin_name()})


def key_values(spec: str, rest: str):
    """The ``(key, value)`` pairs of the ``KEY=VALUE,...`` part ``rest`` of the BSDF argument
    ``spec`` (stripped); a malformed item raises a one-line :class:`UserError` naming it."""
    for item in rest.split(","):
        key, eq, value = item.partition("=")
        key, value = key.strip(), value.strip()
        if not eq or not key or not value:
            raise UserError(f"BSDF spec {spec!r}: expected KEY=VALUE, got {item.strip()!r}")
        yield key, value


def parse_bsdf_spec(spec: str) -> BSDFSpec:
    """Parse a BSDF argument, inline or XML (see the module docstring).

    Parameter ``spec``: the argument. Raises :class:`UserError` naming what is wrong.
    """
    if not isinstance(spec, str) or not spec.strip():
        raise UserError(f"BSDF spec {spec!r}: empty (give e.g. 'diffuse:reflectance=0.5' or a path to an .xml file)")
    if _looks_like_path(spec.strip()):
        return parse_xml(spec.strip())
    return parse_inline(spec)


def _first_line(exc: Exception) -> str:
    lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
    return lines[-1] if lines else type(exc).__name__


def load_bsdf(spec: BSDFSpec | str):
    """Load the BSDF named by ``spec`` (a :class:`BSDFSpec` or an argument string) in the active variant.

    Raises :class:`UserError` (one line) if Mitsuba refuses it.
    """
    import mitsuba as mi

    if isinstance(spec, str):
        spec = parse_bsdf_spec(spec)
    try:
        if spec.plugin_dict is not None:
            return mi.load_dict(spec.plugin_dict)
        import mitsuba.parser as parser

        config, state, outermost = _parsed(spec.text, spec.xml_path)
        # The chosen BSDF becomes the root: instantiate() builds the root (and what it needs).
        state.nodes[0] = state.nodes[_chosen(spec.text, state, outermost, spec.xml_id or "")]
        return parser.instantiate(config, state)
    except UserError:
        raise
    except Exception as exc:  # Mitsuba's own error: keep its last line, which names the problem
        raise UserError(f"BSDF spec {spec.text!r}: Mitsuba could not load it: {_first_line(exc)}") from None
