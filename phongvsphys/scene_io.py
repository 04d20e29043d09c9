"""Scenes in: parse a Mitsuba scene once, set its film and sampler, swap its BSDFs, load it.

Every renderer of the project starts here. A scene (a Mitsuba XML file or a ``load_dict``
dictionary) is parsed with Mitsuba's own parser (:mod:`mitsuba.parser`, Mitsuba 3.9) into
scene nodes, and the nodes are edited before anything is instantiated:

- **Film and sampler**: the requested size and samples per pixel are set on the sensor's
  film and sampler nodes themselves (no ``$name`` substitution, so a file never receives a
  parameter it does not use), and checked against what Mitsuba would divide by or overflow
  on: 1 to :data:`MAX_SIDE` pixels a side, 1 to :data:`MAX_SPP` samples, at most
  :data:`MAX_RAYS` primary rays. ``size`` sets the long side and keeps the aspect ratio.
- **Pixel filter**: the film's reconstruction filter becomes ``box`` (one pixel, each ray
  counts for the pixel it starts in), the only filter with which the lecture's hack, which
  averages each pixel's rays, and Mitsuba see the same image. A change is noted.
- **BSDFs**: each BSDF a shape uses is one node; :meth:`SceneSource.load` instantiates the
  scene with any of them replaced (a stand-in as a flat ``load_dict`` dictionary, or another
  node of the same file, e.g. a sibling ``<bsdf id="ID.physical">``).

Mesh merging and node deduplication are off, so that ``scene.shapes()`` and the BSDF nodes
stay one to one with the file.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field

from .errors import one_line

#: Largest film side, samples per pixel and primary-ray count the tools accept.
MAX_SIDE = 8192
MAX_SPP = 65536
MAX_RAYS = 1 << 28

#: The BSDF plugins on the Phong side (the lecture's model) of a comparison.
PHONG_PLUGINS = ("phong",)
#: A ``$name`` Mitsuba's parser substitutes (``-D name=value``): letters, digits, ``_``, not first a digit.
PARAMETER_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


def _parser():
    import mitsuba as mi
    import mitsuba.parser as parser

    config = parser.ParserConfig(mi.variant())
    config.merge_meshes = False
    config.merge_equivalent = False
    return parser, config


@dataclass
class BSDFNode:
    """A BSDF that one or more shapes use: its node index, id, plugin and the shapes' ids."""

    index: int
    id: str
    plugin: str
    shapes: list = field(default_factory=list)


@dataclass
class SceneSource:
    """A parsed scene with its film, sampler and filter set; load it with any BSDFs swapped.

    Fields: ``label`` (the path, or ``"<dict>"``), ``path`` (``None`` for a dictionary),
    ``width``, ``height``, ``spp`` (what every render uses), ``bsdfs`` (the :class:`BSDFNode`
    of every BSDF a shape uses, in file order), ``notes`` (one line per change made to the
    scene as written, e.g. the pixel filter), ``defaults`` (the file's ``<default>`` values).
    """

    label: str
    path: str | None
    width: int
    height: int
    spp: int
    bsdfs: list
    notes: list
    defaults: dict = field(default_factory=dict)
    _source: object = None
    _parameters: dict = field(default_factory=dict)

    def parse(self):
        """A fresh parser state of the scene with the film, sampler and filter set."""
        parser, config = _parser()
        state = _parse(parser, config, self._source, self._parameters, self.label)
        _set_film_and_sampler(state, self.width, self.height, self.spp)
        for bsdf in self.bsdfs:  # anonymous BSDFs get their node's name, so loaded objects can be told apart
            if not state.nodes[bsdf.index].props.id():
                state.nodes[bsdf.index].props.set_id(bsdf.id)
        return parser, config, state

    def load(self, replacements: dict | None = None):
        """The ``mi.Scene`` with the BSDF nodes in ``replacements`` (node index -> a flat
        ``load_dict`` dictionary, or the index of another node of the file) replaced."""
        import mitsuba as mi

        parser, config, state = self.parse()
        if self.path is not None:  # relative file names (meshes, textures) are relative to the scene
            folder = os.path.dirname(os.path.abspath(self.path))
            if folder not in [str(p) for p in mi.file_resolver()]:
                mi.file_resolver().prepend(folder)
        for index, replacement in (replacements or {}).items():
            if isinstance(replacement, int):
                props = mi.Properties(state.nodes[replacement].props)
            else:
                props = _transplant(parser.parse_dict(config, replacement), state)
            # Fetched only now: appending nodes may move them, and a node taken before would dangle.
            props.set_id(state.nodes[index].props.id())
            state.nodes[index].props = props
        try:
            parser.transform_all(config, state)
            scene = parser.instantiate(config, state)
        except (RuntimeError, UnicodeDecodeError) as exc:
            message = mitsuba_message(exc)
            raise ValueError(f"cannot load scene {self.label}: {_culprit(parser, state, message)}"
                             f"{one_line(message)}") from None
        if not isinstance(scene, mi.Scene):
            raise ValueError(f"{self.label} holds a {type(scene).__name__}, not a <scene>")
        return scene


def mitsuba_message(exc: Exception) -> str:
    """The text of the Mitsuba exception ``exc``, printable. Mitsuba quotes what it could not
    read (a PLY header's garbage token), and a message with bytes that are not UTF-8 reaches
    Python as a ``UnicodeDecodeError`` holding the message's bytes: those are decoded here,
    each bad byte as ``\\xNN``; control characters are escaped the same way."""
    if isinstance(exc, UnicodeDecodeError) and isinstance(exc.object, (bytes, bytearray)):
        text = bytes(exc.object).decode("utf-8", "backslashreplace")
    else:
        text = str(exc)
    return "".join(ch if ch.isprintable() or ch in "\n\t" else f"\\x{ord(ch):02x}" for ch in text)


def _culprit(parser, state, message: str) -> str:
    """``"shape 'ID' (file 'mesh.ply'): "`` for the node of ``state`` at the location
    ``"At FILE (line L, col C)"`` that Mitsuba's ``message`` names, or ``""``: Mitsuba says
    where in the file, this says which object (its id) and which file it was reading."""
    import re

    import mitsuba as mi

    found = re.search(r"At (.+? \(line \d+, col \d+\))", message)
    if not found:
        return ""
    for node in state.nodes:
        try:
            location = parser.file_location(state, node)
        except (RuntimeError, TypeError, ValueError):
            continue
        if location != found.group(1):
            continue
        kind = str(node.type).rsplit(".", 1)[-1].lower() if node.type != mi.ObjectType.Unknown else "object"
        ident = node.props.id()
        what = f"{kind} {ident!r}" if ident else f"{kind} ({node.props.plugin_name()})"
        if "filename" in node.props.keys():
            what += f" (file {str(node.props['filename'])!r})"
        return what + ": "
    return ""


def _transplant(donor, state):
    """The root properties of parser state ``donor`` (a parsed ``load_dict`` dictionary), with
    copies of its nested nodes (textures, the BSDFs of a blend) appended to ``state`` and every
    reference to them renumbered, so that a nested stand-in can replace one node of ``state``.
    Copies (``SceneNode``'s and ``Properties``' copy constructors): the donor keeps its own."""
    import mitsuba as mi
    import mitsuba.parser as parser

    offset = len(state.nodes) - 1  # donor node k (k >= 1) becomes state node offset + k

    def renumbered(props):
        props = mi.Properties(props)
        for key in props.keys():
            value = props[key]
            if isinstance(value, mi.Properties.ResolvedReference):
                props[key] = mi.Properties.ResolvedReference(value.index() + offset)
        return props

    for k in range(1, len(donor.nodes)):
        node = parser.SceneNode(donor.nodes[k])
        node.props = renumbered(donor.nodes[k].props)
        state.nodes.append(node)
    return renumbered(donor.nodes[0].props)


def _parse(parser, config, source, parameters, label):
    import mitsuba as mi

    try:
        if isinstance(source, dict):
            state = parser.parse_dict(config, source)
            # A dictionary does not say what kind of object a Python plugin is (an XML tag does):
            # Mitsuba leaves the phong plugin's node Unknown, which would hide it from the stand-ins.
            for node in state.nodes:
                if node.type == mi.ObjectType.Unknown and node.props.plugin_name() in PHONG_PLUGINS:
                    node.type = mi.ObjectType.BSDF
            return state
        return parser.parse_file(config, source, **{k: str(v) for k, v in parameters.items()})
    except (RuntimeError, UnicodeDecodeError) as exc:
        from .legacy.upgrade_0x import legacy_hint  # a 0.x file that does not load: say how to upgrade it
        message = one_line(mitsuba_message(exc))
        undefined = re.search(r"undefined parameter: \$(\w+)", message)  # a 0.x file: upgrade it first
        hint = legacy_hint(source, label) or (f"; give it a value with -D {undefined[1]}=VALUE" if undefined else "")
        raise ValueError(f"cannot load scene {label}: {message}{hint}") from None


def _children(state, index, object_type):
    """Indices of the child nodes of ``index`` that are of Mitsuba ``object_type``."""
    import mitsuba as mi

    props = state.nodes[index].props
    found = []
    for key in props.keys():
        value = props[key]
        if isinstance(value, mi.Properties.ResolvedReference):
            child = value.index()
        elif isinstance(value, mi.Properties.Reference):
            child = state.id_to_index.get(value.id())
            if child is None:
                continue
        else:
            continue
        if state.nodes[child].type == object_type:
            found.append(child)
    return found


def _add_child(parser, config, state, parent, name, plugin_dict):
    """Append a node made from ``plugin_dict`` and make it child ``name`` of node ``parent``."""
    import mitsuba as mi

    (node,) = parser.parse_dict(config, plugin_dict).nodes[:1]
    state.nodes.append(node)
    state.nodes[parent].props[name] = mi.Properties.ResolvedReference(len(state.nodes) - 1)
    return len(state.nodes) - 1


def _sensor_nodes(state, label):
    """(sensor, film, sampler) node indices of the first sensor (film / sampler may be None)."""
    import mitsuba as mi

    types = mi.ObjectType
    sensors = [i for i, n in enumerate(state.nodes) if n.type == types.Sensor]
    if not sensors:
        raise ValueError(f"scene {label} has no sensor (camera)")
    sensor = sensors[0]
    films = _children(state, sensor, types.Film)
    samplers = _children(state, sensor, types.Sampler)
    return sensor, (films[0] if films else None), (samplers[0] if samplers else None)


def _set_film_and_sampler(state, width, height, spp):
    import mitsuba as mi

    parser, config = _parser()
    sensor, film, sampler = _sensor_nodes(state, "")
    if film is None:
        film = _add_child(parser, config, state, sensor, "film", {"type": "hdrfilm"})
    if sampler is None:
        sampler = _add_child(parser, config, state, sensor, "sampler", {"type": "independent"})
    state.nodes[film].props["width"] = int(width)
    state.nodes[film].props["height"] = int(height)
    state.nodes[sampler].props["sample_count"] = int(spp)
    filters = _children(state, film, mi.ObjectType.ReconstructionFilter)
    if filters:
        node = state.nodes[filters[0]]
        if node.props.plugin_name() != "box":
            for key in list(node.props.keys()):
                node.props.remove_property(key)
            node.props.set_plugin_name("box")
    else:
        _add_child(parser, config, state, film, "rfilter", {"type": "box"})


def _count(value, what: str, label: str, upper: int) -> int:
    """``value`` as an integer in 1..``upper``, or a one-line ``ValueError`` naming ``what``."""
    import numpy as np

    if isinstance(value, bool) or not isinstance(value, (int, np.integer, str)):
        raise ValueError(f"{label}: {what} must be an integer in 1..{upper}, got {value!r}")
    try:
        number = int(value)
    except ValueError:
        raise ValueError(f"{label}: {what} must be an integer in 1..{upper}, got {value!r}") from None
    if not 1 <= number <= upper:
        raise ValueError(f"{label}: {what} must be an integer in 1..{upper}, got {value!r}")
    return number


def is_utf8_name(path) -> bool:
    """Whether the file name ``path`` (str or path) is UTF-8: one that is not (``os.fsdecode``'s
    surrogate escapes) cannot be given to Mitsuba, which takes UTF-8 strings only and fails
    with a ``TypeError`` naming no file."""
    try:
        os.fsdecode(path).encode("utf-8")
    except UnicodeEncodeError:
        return False
    return True


def _check_path(path: str) -> None:
    if not is_utf8_name(path):
        raise ValueError(f"cannot load scene {path!r}: its file name is not valid UTF-8, which Mitsuba "
                         f"cannot open; rename it")
    if os.path.isdir(path):
        raise IsADirectoryError(f"scene path is a folder, not a Mitsuba XML file: {path}")
    if not os.path.exists(path):
        raise FileNotFoundError(f"scene file not found: {path}")
    if not os.path.isfile(path):
        raise ValueError(f"scene path is not a regular file: {path}")


def open_scene(scene, width: int | None = None, height: int | None = None, spp: int | None = None,
               size: int | None = None, parameters: dict | None = None, **more) -> SceneSource:
    """Parse ``scene`` and fix its film size and sample count: a :class:`SceneSource`.

    Parameters: ``scene``, a path to a Mitsuba XML file (or a Wavefront ``.obj``, imported by
    :func:`phongvsphys.legacy.obj_import.imported_scene`) or a ``load_dict`` dictionary;
    ``width`` / ``height`` / ``spp``, values for the film and sampler (``None``: the scene's
    own); ``size``, the long side in pixels with the scene's aspect ratio kept (instead of
    ``width`` / ``height``); ``parameters`` (a dict) and ``more``: the file's ``$name`` values (-D).
    Raises ``FileNotFoundError`` / ``IsADirectoryError`` for a bad path and ``ValueError``
    (one line, naming the scene) for anything Mitsuba refuses or would crash on.
    """
    import mitsuba as mi

    parameters = {**more, **(parameters or {})}
    if isinstance(scene, (str, bytes, os.PathLike)):
        path = os.fsdecode(scene)
        _check_path(path)
        label, source = path, path
        if path.lower().endswith(".obj"):  # a Wavefront OBJ: imported (cached) into a scene of its own
            from .legacy.obj_import import imported_scene

            path, imported = imported_scene(path)
            source = path
    elif isinstance(scene, dict):
        if parameters:
            raise ValueError(f"scene parameters {sorted(parameters)} apply to a scene file, not a dictionary")
        path, label, source = None, "<dict>", scene
    else:
        raise ValueError(f"scene must be a path to a Mitsuba XML file or a scene dictionary, got {scene!r}")

    parser, config = _parser()
    state = _parse(parser, config, source, parameters, label)
    if state.nodes[0].type != mi.ObjectType.Scene:
        raise ValueError(f"{label} holds a {state.nodes[0].props.plugin_name()}, not a <scene>")
    _, film, sampler = _sensor_nodes(state, label)
    film_props = state.nodes[film].props if film is not None else {}
    own_width = film_props["width"] if film is not None and "width" in film_props.keys() else 768
    own_height = film_props["height"] if film is not None and "height" in film_props.keys() else 576
    own_spp = (state.nodes[sampler].props["sample_count"]
               if sampler is not None and "sample_count" in state.nodes[sampler].props.keys() else 4)
    own_width = _count(own_width, "the film width", label, MAX_SIDE)
    own_height = _count(own_height, "the film height", label, MAX_SIDE)
    notes = list(imported) if path is not None and label != path else []
    if size is not None:
        size = _count(size, "size", label, MAX_SIDE)
        scale = size / max(own_width, own_height)
        width, height = max(1, round(own_width * scale)), max(1, round(own_height * scale))
    width = _count(own_width if width is None else width, "width", label, MAX_SIDE)
    height = _count(own_height if height is None else height, "height", label, MAX_SIDE)
    spp = _count(own_spp if spp is None else spp, "the sample count (spp)", label, MAX_SPP)
    if width * height * spp > MAX_RAYS:
        raise ValueError(f"{label}: {width} x {height} pixels at {spp} spp is {width * height * spp} primary rays, "
                         f"more than {MAX_RAYS}")
    if film is not None:
        filters = _children(state, film, mi.ObjectType.ReconstructionFilter)
        own_filter = state.nodes[filters[0]].props.plugin_name() if filters else "gaussian"
        if own_filter != "box":
            notes.append(f"pixel filter '{own_filter}' replaced by 'box' (each ray counts for its own pixel, "
                         f"as the hack averages them)")

    bsdfs: dict[int, BSDFNode] = {}
    for index, node in enumerate(state.nodes):
        if node.type != mi.ObjectType.Shape:
            continue
        shape_id = node.props.id() or f"{node.props.plugin_name()}#{index}"
        for child in _children(state, index, mi.ObjectType.BSDF):
            entry = bsdfs.setdefault(child, BSDFNode(child, state.nodes[child].props.id() or f"bsdf#{child}",
                                                     state.nodes[child].props.plugin_name()))
            entry.shapes.append(shape_id)
    return SceneSource(label=label, path=path, width=width, height=height, spp=spp,
                       bsdfs=[bsdfs[i] for i in sorted(bsdfs)], notes=notes,
                       defaults=declared_defaults(path) if path else {}, _source=source, _parameters=dict(parameters))


def declared_defaults(path: str) -> dict:
    """The ``<default name=... value=...>`` entries of a Mitsuba XML file (name -> string)."""
    import xml.etree.ElementTree as ET

    try:
        root = ET.parse(path).getroot()
    except ET.ParseError as exc:
        raise ValueError(f"{path} is not a well-formed XML file: {exc}") from None
    return {d.get("name"): d.get("value") for d in root.iter("default") if d.get("name")}


def lecture_constants(source: SceneSource) -> dict:
    """The lecture-side constants a scene may state for the hack (Mitsuba ignores them):
    ``f_att`` = "c1,c2,c3" (the point and spot lights' attenuation) and ``spot_exponent`` = "e"
    (OpenGL's exponent for its spots). Returns ``{"attenuation": (c1, c2, c3) or None,
    "spot_exponent": e or None}``; a malformed value is a one-line ``ValueError``."""
    result = {"attenuation": None, "spot_exponent": None}
    text = source.defaults.get("f_att")
    if text is not None:
        try:
            values = tuple(float(v) for v in text.split(","))
        except ValueError:
            values = ()
        if len(values) != 3:
            raise ValueError(f"{source.label}: <default name=\"f_att\"> must be \"c1,c2,c3\", got {text!r}")
        result["attenuation"] = values
    text = source.defaults.get("spot_exponent")
    if text is not None:
        try:
            result["spot_exponent"] = float(text)
        except ValueError:
            raise ValueError(f"{source.label}: <default name=\"spot_exponent\"> must be a number, "
                             f"got {text!r}") from None
    return result


def node_index(source: SceneSource, node_id: str) -> int | None:
    """The index of the node with id ``node_id`` in ``source``'s file, or ``None``."""
    _, _, state = source.parse()
    return state.id_to_index.get(node_id)



def load_scene(scene, **parameters):
    """A loaded ``mi.Scene`` from a path to a Mitsuba XML file, or ``scene`` itself if loaded.

    Parameter ``scene``: a ``str`` / ``os.PathLike`` path or an ``mi.Scene``. ``parameters``:
    ``width`` / ``height`` / ``spp`` for the film and sampler, and values for the file's
    ``$name`` attributes (e.g. ``ambient=0``), paths only. A file is parsed by :func:`open_scene`
    (its pixel filter made a box). Raises ``FileNotFoundError`` naming a missing file and
    ``ValueError`` for anything else.
    """
    import mitsuba as mi
    if isinstance(scene, mi.Scene):
        if parameters:
            raise ValueError(f"scene parameters {sorted(parameters)} apply to a scene file, not a loaded mi.Scene")
        return scene
    if isinstance(scene, (str, os.PathLike)):
        # Parsed as every renderer of the project parses it: box filter, shapes not merged.
        size = {k: parameters.pop(k) for k in ("width", "height", "spp") if k in parameters}
        return open_scene(scene, **size, **parameters).load()
    raise ValueError(f"scene must be a path to a Mitsuba XML file or a loaded mi.Scene, got {scene!r}")
