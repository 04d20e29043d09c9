"""Upgrading Mitsuba 0.x scene files through Mitsuba's own parser (``mitsuba.parser``, 3.9).

:func:`upgrade_scene` (``phongvsphys upgrade``) makes a Mitsuba 0.3-0.6 scene loadable in
Mitsuba 3 with this package's ``phong`` plugin; the 0.3/0.4 elements and parameters that
Mitsuba 3's parser does not know are rewritten first (:mod:`.upgrade_0x`). The writer
(:func:`write_keeping_ids`) is shared with :func:`phongvsphys.scene_xml.replace_bsdf`. Mitsuba's parser reads the file into scene nodes with their
``mi.Properties``, ``transform_upgrade`` renames 0.x parameters (camelCase to snake_case,
``toWorld`` to ``to_world``, ...), and ``write_string`` writes the nodes back; this module
adds what the parser does not do, and says so, one line per change.

Everything here needs an active Mitsuba variant (the parser is variant-specific); the
``phong`` plugin is registered by :func:`phongvsphys.set_variant`.
"""

from __future__ import annotations

import codecs
import os
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import UserError
from .colours import _fix_colours
from .upgrade_0x import drop_unknown_parameters, fold_emitter_scales, substitute_parameters, upgrade_elements
from .xml_text import xml_comment  # noqa: F401  (re-exported)

#: The scene format version written by the rewrites.
SCENE_VERSION = "3.0.0"

#: 0.x plugins that Mitsuba 3 does not have, and the plugin that replaces each, with the
#: (snake_case) parameters that the replacement has no equivalent for and why they go.
RENAMED_PLUGINS = {
    "roughdiffuse": ("diffuse", ("alpha", "use_fast_approx"),
                     "Mitsuba 3 has no rough (Oren-Nayar) diffuse BSDF: the roughness is dropped"),
    "ldrfilm": ("hdrfilm", ("tonemap_method", "gamma", "exposure", "key", "burn", "banner", "file_format",
                            "component_format"),
                "Mitsuba 3 has no ldrfilm: the film is HDR, tonemap it when writing a PNG"),
}

#: 0.x parameters that no Mitsuba 3 plugin reads, per plugin name (after the renames).
DROPPED_PARAMETERS = {
    "hdrfilm": ("banner", "attach_log", "high_quality_edges"),
}


@dataclass
class Rewrite:
    """A rewritten scene: its XML text and one line per change made (for stderr)."""

    text: str
    changes: list[str] = field(default_factory=list)


def _parser_config():
    """A ``mitsuba.parser.ParserConfig`` for the active variant."""
    import mitsuba as mi

    return mi.parser.ParserConfig(mi.variant())


def _node_name(props) -> str:
    """``plugin 'id'`` of a parsed node's ``props``, for change lines."""
    ident = props.id()
    return f"{props.plugin_name()} {ident!r}" if ident else props.plugin_name()


def _relocate_paths(root: ET.Element, base_dir: Path, out_dir: Path) -> list[str]:
    """Make the relative file names of the scene ``root`` (read from ``base_dir``) right for a
    copy written to ``out_dir``: each ``<string name="filename">`` (meshes, textures) that
    exists, and each ``<path value>`` (a folder Mitsuba searches for the file names, as
    mitsuba-data's scenes add ``../../common``), is made relative to ``out_dir``.
    (``<include>``s are inlined: :func:`_inline_includes`.)"""
    changes = []
    for element in root.iter():
        kind = ("filename" if element.tag == "string" and element.get("name") == "filename"
                else "path" if element.tag == "path" else None)
        if kind is None:
            continue
        value = element.get("value", "")
        if value and not os.path.isabs(value) and (base_dir / value).exists():
            moved = os.path.relpath((base_dir / value).resolve(), out_dir.resolve())
            if moved != value:
                element.set("value", moved)
                changes.append(f"{kind} {value!r} -> {moved!r} (relative to the new scene's folder)")
    return changes


def _read_xml(path: Path, what: str) -> ET.Element:
    """The root element (comments kept) of the XML file ``path``; ``what`` names it in messages."""
    try:
        text = read_scene_text(path)
    except OSError as exc:
        raise UserError(f"upgrade: cannot read {what} {path}: {exc.strerror or exc}") from None
    return _parse_xml(text, f"{what} {path}")


def _parse_xml(text: str, source: str) -> ET.Element:
    """The root element (comments kept) of the XML ``text``, or a :class:`UserError` naming ``source``."""
    try:
        return ET.fromstring(text, parser=ET.XMLParser(target=ET.TreeBuilder(insert_comments=True)))
    except ET.ParseError as exc:
        raise UserError(f"upgrade: {source} is not valid XML ({exc})") from None


def _major(root: ET.Element) -> str:
    """``"0.x"`` for a Mitsuba 0.x file's ``root``, else ``"3"`` (what Mitsuba's upgrade tells apart)."""
    return "0.x" if (root.get("version") or "").strip().startswith("0.") else "3"


def _inline_includes(root: ET.Element, base_dir: Path, out_dir: Path, source: str,
                     stack: tuple = (), parameters: dict | None = None) -> list[str]:
    """Replace each ``<include filename=...>`` of ``root`` (read from ``base_dir``) by the file's
    content, itself relocated for ``out_dir`` and with its own includes inlined: the pre-parse
    fixes (``<srgb>``, spectrum triples) then reach the included files, whose own copies are
    never changed, and the upgraded scene is one self-contained file. Mitsuba inlines an
    include the same way (a ``<scene>`` root: its children; another root: the element).
    A file of another generation than ``root`` (0.x in 3.x or the reverse) is left to Mitsuba's
    parser, which upgrades each file by its own version. Parameters: ``source`` the including
    file's name for messages; ``stack`` the files being inlined (an include loop is refused);
    ``parameters`` the ``-D`` values put into each included file's ``$name`` attributes.
    Returns one change line per file inlined.
    """
    from ..scene_io import is_utf8_name

    changes = []
    parents = {child: parent for parent in root.iter() for child in parent}
    for element in [e for e in root.iter() if e.tag == "include"]:
        name = element.get("filename")
        if not name:
            raise UserError(f"upgrade: {source} has an <include> without a filename")
        path = Path(name) if os.path.isabs(name) else base_dir / name
        if not path.is_file():
            raise UserError(f"upgrade: {source} includes {name!r}, which is not a file ({path})")
        resolved = path.resolve()
        if resolved in stack:
            raise UserError(f"upgrade: {source} includes {name!r}, which includes itself (an include loop)")
        included = _read_xml(path, "the included file")
        changes += substitute_parameters(included, parameters or {}, str(path))
        if included.get("version") is None:  # Mitsuba requires one; inlined, the file takes the scene's
            changes.append(f"include {name!r}: no version attribute, read as version {root.get('version')} "
                           f"(the including scene's)")
        elif _major(included) != _major(root):
            # Another generation's file: Mitsuba's parser upgrades each file by its own version,
            # so it is left to it (the written scene holds its content all the same).
            if not is_utf8_name(resolved):
                raise UserError(f"upgrade: {source} includes {name!r}: its file name is not valid UTF-8, which "
                                f"Mitsuba cannot open; rename it")
            element.set("filename", str(resolved))
            changes.append(f"include {name!r}: version {included.get('version')} (the scene's is "
                           f"{root.get('version')}), read by Mitsuba's parser as it is")
            continue
        changes += _relocate_paths(included, resolved.parent, out_dir)
        changes += _inline_includes(included, resolved.parent, out_dir, str(path), stack + (resolved,), parameters)
        changes += _fix_colours(included, str(path))  # here, so that its messages name that file
        content = list(included) if included.tag == "scene" else [included]
        if included.tag != "scene":
            included.attrib.pop("version", None)
        parent = parents[element]
        position = list(parent).index(element)
        parent.remove(element)
        for offset, child in enumerate(content):
            parent.insert(position + offset, child)
        if content:
            content[-1].tail = element.tail
        changes.append(f"include {name!r}: inlined, upgraded with the scene (the file itself is not changed)")
    return changes


#: Byte-order marks and their encodings, longest first (UTF-32's starts as UTF-16's does).
_BOMS = ((codecs.BOM_UTF32_LE, "utf-32"), (codecs.BOM_UTF32_BE, "utf-32"), (codecs.BOM_UTF8, "utf-8-sig"),
         (codecs.BOM_UTF16_LE, "utf-16"), (codecs.BOM_UTF16_BE, "utf-16"))


def read_scene_text(path: Path, command: str = "upgrade") -> str:
    """The text of the scene file ``path``, decoded as Mitsuba's XML reader (pugixml) does: by
    its byte-order mark (UTF-8, UTF-16, UTF-32), else as the encoding its ``<?xml ... encoding=...?>``
    declares, else UTF-8. A file that does not decode is a one-line :class:`UserError` that
    names the file and the first bad byte, after ``command``."""
    data = Path(path).read_bytes()
    encoding = next((name for bom, name in _BOMS if data.startswith(bom)), None)
    if encoding is None:
        declared = re.match(rb"\s*<\?xml[^>]*\bencoding\s*=\s*[\"']([A-Za-z0-9._-]+)[\"']", data)
        encoding = declared.group(1).decode("ascii") if declared else "utf-8"
        try:
            codecs.lookup(encoding)
        except LookupError:
            raise UserError(f"{command}: {path}: the XML declaration names the unknown encoding {encoding!r}; "
                            f"save the file as UTF-8") from None
    try:
        return data.decode(encoding)
    except UnicodeDecodeError as exc:
        raise UserError(f"{command}: {path} is not {encoding.upper()} text (byte 0x{data[exc.start]:02x} at position "
                        f"{exc.start}): save it as UTF-8") from None


def _fix_before_parsing(text: str, source: str, base_dir: Path | None = None,
                        out_dir: Path | None = None, parameters: dict | None = None) -> tuple[str, list[str]]:
    """What Mitsuba 3's parser refuses to read at all: ``-D`` parameters, the 0.3/0.4 elements
    (:mod:`.upgrade_0x`), spectrum triples and ``<srgb>``, emitter scales, in the scene and in
    the files it includes (inlined: :func:`_inline_includes`); and, with ``base_dir`` and
    ``out_dir``, the file names (:func:`_relocate_paths`).

    Parameters: ``text`` the scene XML; ``source`` its name in messages; ``base_dir`` the
    folder the scene was read from (``None``: includes are found from the working folder);
    ``out_dir`` the folder its upgrade goes to; ``parameters`` the ``-D`` values (name -> value).
    Returns the fixed XML (comments kept) and the list of changes.
    """
    root = _parse_xml(text, source)
    base = Path(base_dir) if base_dir is not None else Path.cwd()
    out = Path(out_dir) if out_dir is not None else base
    changes = substitute_parameters(root, parameters or {}, source)
    changes += _relocate_paths(root, base, out) if base_dir is not None and out_dir is not None else []
    changes += _inline_includes(root, base, out, source, parameters=parameters)
    changes += upgrade_elements(root, source)
    changes += _fix_colours(root, source)
    changes += fold_emitter_scales(root, source)
    return ET.tostring(root, encoding="unicode"), changes


def _upgrade_nodes(state) -> list[str]:
    """The plugin renames and parameter drops of :data:`RENAMED_PLUGINS` / :data:`DROPPED_PARAMETERS`,
    and the 0.x ``phong`` made explicit, on the parsed (and ``transform_upgrade``-d) ``state``."""
    changes = []
    for node in state.nodes:
        props = node.props
        old = props.plugin_name()
        if old in RENAMED_PLUGINS:
            new, dropped, why = RENAMED_PLUGINS[old]
            gone = [f"{key}={props[key]}" for key in dropped if key in props]
            for key in dropped:
                if key in props:
                    del props[key]
            props.set_plugin_name(new)
            changes.append(f"{_node_name(props)}: {old} -> {new} ({why}" + (f"; dropped {', '.join(gone)})" if gone else ")"))
        for key in DROPPED_PARAMETERS.get(props.plugin_name(), ()):
            if key in props:
                changes.append(f"{_node_name(props)}: dropped {key}={props[key]} (no Mitsuba 3 equivalent)")
                del props[key]
        changes += drop_unknown_parameters(props, _node_name(props))
        if props.plugin_name() == "phong":
            # Mitsuba 0.5/0.6's phong is the energy-normalised mirror lobe of Lafortune and
            # Willems 1994; say so, in case the plugin's defaults ever change.
            stated = [f"{key} = {str(value).lower()}" for key, value in (("lobe", "phong"), ("normalized", True))
                      if key not in props]
            for key, value in (("lobe", "phong"), ("normalized", True)):
                if key not in props:
                    props[key] = value
            if stated:
                changes.append(f"{_node_name(props)}: {', '.join(stated)} stated (Mitsuba 0.x's phong is the "
                               f"normalised mirror lobe of Lafortune and Willems 1994)")
    return changes


def upgrade_scene(text: str, source: str = "<string>", base_dir: Path | None = None,
                  out_dir: Path | None = None, parameters: dict | None = None) -> Rewrite:
    """Make the Mitsuba 0.3-0.6 scene ``text`` loadable in Mitsuba 3 with the ``phong`` plugin.

    Parameters: ``text`` the old scene's XML; ``source`` its name (a path) for messages;
    ``base_dir`` the folder it was read from and ``out_dir`` the folder of the result (file
    names in the scene are made right for it; both ``None``: left as they are);
    ``parameters`` the ``-D name=value`` pairs (``$name`` in the scene and its includes).
    Order: fix what the parser cannot read (:func:`_fix_before_parsing`), parse with
    ``mitsuba.parser.parse_string``, ``transform_upgrade`` (Mitsuba's own 0.x renames: its
    camelCase -> snake_case is reported as one line), then the renames Mitsuba does not
    know (:func:`_upgrade_nodes`), and write with ``write_string`` as version
    :data:`SCENE_VERSION`. Raises :class:`UserError` with Mitsuba's reason when the scene
    cannot be parsed.
    """
    import mitsuba as mi

    fixed, changes = _fix_before_parsing(text, source, base_dir, out_dir, parameters)
    config = _parser_config()
    try:
        state = mi.parser.parse_string(config, fixed)
    except RuntimeError as exc:
        raise UserError(f"upgrade: Mitsuba cannot parse {source}: {last_line(exc)}") from None
    old_version = str(state.versions[0])
    if not old_version.startswith("0."):
        changes.append(f"scene: version {old_version} is not a Mitsuba 0.x scene; only the fixes above were needed")
    before = _camel_names(state)
    mi.parser.transform_upgrade(config, state)
    if before:
        changes.append(f"scene: parameters renamed to Mitsuba 3's snake_case by mitsuba.parser.transform_upgrade: "
                       f"{', '.join(sorted(before))}")
    changes += _upgrade_nodes(state)
    versions = state.versions
    versions[0] = mi.Version(*(int(part) for part in SCENE_VERSION.split(".")))
    state.versions = versions
    return Rewrite(write_keeping_ids(state), changes)


#: The name of the marker property that carries a node's id through ``write_string``.
_ID_MARKER = "phongvsphys_id_marker"


def write_keeping_ids(state) -> str:
    """``mitsuba.parser.write_string(state)`` with every node's ``id`` written.

    Mitsuba's writer writes the id of a node only where a ``<ref>`` uses it, so a sensor,
    shape, emitter or BSDF named for the user (or the sibling ``<bsdf id="ID.physical">``
    that the tools look up by name) would lose its name. Each node with an id carries it
    through the writer as a marker ``<string>`` child, which is then taken out and made the
    element's ``id`` again. Parameter ``state``: a ``mitsuba.parser.ParserState`` (not changed).
    """
    import mitsuba as mi

    marked = []
    for node in state.nodes:
        if node.props.id() and _ID_MARKER not in node.props:
            node.props[_ID_MARKER] = node.props.id()
            marked.append(node)
    try:
        text = mi.parser.write_string(state)
    finally:
        for node in marked:
            del node.props[_ID_MARKER]
    if not marked:
        return text
    root = ET.fromstring(text)
    for parent in list(root.iter()):
        children = list(parent)
        for position, child in enumerate(children):
            if child.tag == "string" and child.get("name") == _ID_MARKER:
                parent.set("id", child.get("value"))
                # The marker's line goes with it: its tail (the whitespace after it) replaces
                # the tail of the element before it, or the parent's text.
                if position > 0:
                    children[position - 1].tail = child.tail
                else:
                    parent.text = child.tail
                parent.remove(child)
                if not len(parent) and not (parent.text or "").strip():
                    parent.text = None  # <bsdf type="diffuse" id="x"/>, as the writer writes it
    return ET.tostring(root, encoding="unicode")


def _camel_names(state) -> set[str]:
    """The camelCase parameter names in ``state`` (what ``transform_upgrade`` will rename)."""
    return {key for node in state.nodes for key in node.props.keys() if re.search(r"[a-z][A-Z]", key)}


def last_line(exc: Exception, path: str | None = None, shown: str | None = None) -> str:
    """Mitsuba's reason in ``exc`` as one line: its lines joined, the source file's
    ``[parser.cpp:444]`` dropped. A reason of several lines ends in a list (``Found 1
    unreferenced property in bsdf plugin of type "plastic": - boolean "preserve_colors"``):
    its last line alone does not say what is wrong. ``path``: a file that the message names
    (a temporary one) to be shown as ``shown``."""
    lines = [line.strip() for line in str(exc).splitlines() if line.strip()]
    if not lines:
        return type(exc).__name__
    text = re.sub(r"^\[[\w.]+:\d+\]\s*", "", " ".join(lines))
    return text.replace(path, shown) if path and shown else text
