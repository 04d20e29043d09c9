"""Rewriting Mitsuba scene files through Mitsuba's own parser (``mitsuba.parser``, 3.9).

The upgrade of Mitsuba 0.x scenes lives in :mod:`phongvsphys.legacy.upgrade` (re-exported
here, where it used to be); this module keeps :func:`replace_bsdf` (``phongvsphys fit ...
--scene``: a scene with one BSDF replaced by a fitted ``phong``).

Everything here needs an active Mitsuba variant (the parser is variant-specific); the
``phong`` plugin is registered by :func:`phongvsphys.set_variant`.
"""

from __future__ import annotations

from .errors import UserError
from .legacy.upgrade import (DROPPED_PARAMETERS, RENAMED_PLUGINS, SCENE_VERSION, Rewrite,  # noqa: F401
                             _parser_config, last_line, read_scene_text, upgrade_scene, write_keeping_ids,
                             xml_comment)


def replace_bsdf(scene_path: str, bsdf_id: str, params, note: str = "") -> Rewrite:
    """The scene ``scene_path`` with its BSDF ``bsdf_id`` replaced by the ``phong`` BSDF of ``params``.

    Parameters: ``scene_path`` a Mitsuba 3 scene file; ``bsdf_id`` the ``id`` of the BSDF to
    replace; ``params`` a :class:`phongvsphys.fitting.PhongParams`; ``note`` a comment put
    at the top of the file. The file is read and written by ``mitsuba.parser``: ``$name``
    parameters take their ``<default>`` values, references and other plugins are kept.
    """
    import mitsuba as mi

    from .scene_io import is_utf8_name

    if not is_utf8_name(scene_path):
        raise UserError(f"fit: the scene {str(scene_path)!r}: its file name is not valid UTF-8, which Mitsuba "
                        f"cannot open; rename it")
    config = _parser_config()
    try:
        state = mi.parser.parse_file(config, str(scene_path))
    except RuntimeError as exc:
        raise UserError(f"fit: Mitsuba cannot parse the scene {scene_path}: {last_line(exc)}") from None
    index = dict(state.id_to_index).get(bsdf_id)
    if index is None or state.nodes[index].props.plugin_name() in ("", None) or \
            str(state.nodes[index].type) != str(mi.ObjectType.BSDF):
        raise UserError(f"fit: the scene {scene_path} has no <bsdf id={bsdf_id!r}>")
    props = state.nodes[index].props
    old = props.plugin_name()
    for key in list(props.keys()):
        del props[key]
    props.set_plugin_name("phong")
    for key, value in params.plugin_dict().items():
        if key == "type":
            continue
        props[key] = mi.ScalarColor3d(*value["value"]) if isinstance(value, dict) else value
    text = write_keeping_ids(state)
    return Rewrite((xml_comment(note) + "\n" if note else "") + text,
                   [f"bsdf {bsdf_id!r}: {old} -> fitted phong"])
