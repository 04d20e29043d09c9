"""Render one scene several ways and say where, and why, the images differ.

A scene file (Mitsuba XML with ``phong`` / ``diffuse`` / ``roughconductor`` /
``roughplastic`` surfaces) is rendered by five renderers, ordered from the lecture's hack
to physically based light transport. Each neighbouring pair differs by one thing, so each
difference has one cause:

====================  =====================================================================
renderer              what it is
====================  =====================================================================
``hack_lecture``      the lecture's equation (:func:`phongvsphys.hack.render_hack`, raw lobe)
``hack_physical``     the same direct lighting in physical units (normalised lobe, 1/d^2)
``phong_direct``      Mitsuba's ``direct`` integrator with the ``phong`` plugin
``phong_path``        Mitsuba's ``path`` integrator with the ``phong`` plugin (indirect light)
``physical_path``     ``path`` with every ``phong`` BSDF replaced by its physically based
                      counterpart (:func:`phongvsphys.mapping.physical_equivalent`)
====================  =====================================================================

A sixth render, ``phong_path_reseeded``, repeats ``phong_path`` with another seed: its
difference from ``phong_path`` is the Monte Carlo noise floor of every comparison.

:data:`COMPARISONS` lists the pairs and the cause each isolates.
"""

from __future__ import annotations

import copy
import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

import numpy as np

from . import metrics
from .mapping import phong_equivalent, physical_equivalent

#: Renderer name -> one-line description (for the report).
RENDERERS = {
    "hack_lecture": "the lecture's equation: raw k_s (V.R)^n, ambient term k_a I_a, no normalisation",
    "hack_physical": "the lecture's direct lighting in physical units: normalised lobe, I/d^2, environment as ambient",
    "phong_direct": "Mitsuba direct illumination, phong BSDF",
    "phong_path": "Mitsuba path tracing, phong BSDF (adds interreflection and occlusion of the environment)",
    "physical_path": "Mitsuba path tracing, phong replaced by a physically based BSDF (Fresnel, microfacets)",
    "phong_path_reseeded": "phong_path again with another sample seed: the Monte Carlo noise floor",
}

#: (reference, test, what the difference isolates); the first is the noise floor.
COMPARISONS = [
    ("phong_path", "phong_path_reseeded", "Monte Carlo noise alone: differences below this are not significant"),
    ("hack_physical", "hack_lecture", "the lecture's units: an unnormalised lobe and the constant ambient term"),
    ("phong_direct", "hack_physical", "validation: the same model and light paths; Monte Carlo noise, "
                                      "plus the environment's occlusion, which the hack's ambient term ignores"),
    ("phong_path", "phong_direct", "indirect light: what the ambient term stands in for"),
    ("physical_path", "phong_path", "the reflectance model: Phong lobe vs. microfacet BSDF with Fresnel"),
    ("physical_path", "hack_lecture", "all of it: the lecture's hack against physically based light transport"),
]


@dataclass
class SceneResult:
    """The renders of one scene and the comparisons between them."""

    name: str
    path: str
    images: dict = field(default_factory=dict)        # renderer -> (H, W, 3) float32
    comparisons: list = field(default_factory=list)   # of (metrics.Comparison, cause)


def scene_defaults(path: str) -> dict:
    """The ``<default name=... value=...>`` entries of a Mitsuba XML file."""
    return {d.get("name"): d.get("value") for d in _parse_xml(path).getroot().iter("default")}


def _parse_xml(path: str) -> ET.ElementTree:
    """``ET.parse`` with a one-line ``ValueError`` for a file that is not well-formed XML."""
    try:
        return ET.parse(path)
    except ET.ParseError as exc:
        raise ValueError(f"{path} is not a well-formed XML file: {exc}") from None


def _split_overrides(path: str, width: int | None, height: int | None, spp: int | None) -> tuple[dict, dict]:
    """The requested overrides the file's ``<default>`` entries accept, and those it has no entry for."""
    defaults = scene_defaults(path)
    wanted = {k: v for k, v in {"width": width, "height": height, "spp": spp}.items() if v is not None}
    return ({k: str(v) for k, v in wanted.items() if k in defaults},
            {k: v for k, v in wanted.items() if k not in defaults})


def _overrides(path: str, width: int | None, height: int | None, spp: int | None) -> dict:
    """Keyword arguments for ``mi.load_file`` that the file's defaults accept."""
    return _split_overrides(path, width, height, spp)[0]


def ignored_overrides(path: str, width: int | None, height: int | None, spp: int | None) -> list[str]:
    """One line per requested override that the file cannot take (it has no such ``<default>``)."""
    ignored = _split_overrides(path, width, height, spp)[1]
    return [f"{os.path.basename(path)} has no <default name=\"{k}\">: its own {k} is used, not {v}"
            for k, v in ignored.items()]


def _dict_to_xml(name: str | None, value) -> ET.Element:
    """A Mitsuba XML element for one ``load_dict`` entry (the subset the mapping produces)."""
    if isinstance(value, dict) and value.get("type") == "rgb":
        el = ET.Element("rgb", name=name)
        el.set("value", ", ".join(f"{float(v):.9g}" for v in value["value"]))
        return el
    if isinstance(value, dict):
        el = ET.Element("bsdf", type=value["type"])
        if name:
            el.set("name", name)
        for key, sub in value.items():
            if key != "type":
                el.append(_dict_to_xml(key, sub))
        return el
    if isinstance(value, str):
        return ET.Element("string", name=name, value=value)
    if isinstance(value, bool):
        return ET.Element("boolean", name=name, value="true" if value else "false")
    return ET.Element("float", name=name, value=f"{float(value):.9g}")


def physically_based_xml(path: str, **parameters) -> str:
    """The scene file's XML with every ``phong`` BSDF replaced by its physical counterpart.

    Each ``<bsdf type="phong">`` is loaded on its own (with the file's defaults and the
    given ``parameters``), mapped by :func:`~phongvsphys.mapping.phong_equivalent` and
    :func:`~phongvsphys.mapping.physical_equivalent`, and written back in place, keeping its
    ``id`` and ``name``. Textured Phong parameters are not supported (a ``ValueError`` says so).
    """
    import mitsuba as mi

    root = _parse_xml(path).getroot()
    values = {**{d.get("name"): d.get("value") for d in root.iter("default")},
              **{k: str(v) for k, v in parameters.items()}}
    parents = {child: parent for parent in root.iter() for child in parent}
    for bsdf in [b for b in root.iter("bsdf") if b.get("type") == "phong"]:
        standalone = copy.deepcopy(bsdf)
        standalone.attrib.pop("name", None)
        standalone.set("version", root.get("version", "3.0.0"))
        for el in standalone.iter():  # resolve $name references as Mitsuba's parser would
            for attr, text in el.attrib.items():
                for key, value in values.items():
                    text = text.replace(f"${key}", value)
                el.set(attr, text)
        loaded = _load(mi.load_string, ET.tostring(standalone, encoding="unicode"),
                       f"phong BSDF '{bsdf.get('id', '')}' of {path}")
        try:
            equivalent = phong_equivalent(loaded)
        except KeyError as exc:
            raise ValueError(f"phong BSDF '{bsdf.get('id', '')}' in {path} has a textured parameter {exc}; "
                             f"only constant colours can be mapped to a physical BSDF") from None
        replacement = _dict_to_xml(bsdf.get("name"), physical_equivalent(equivalent))
        if bsdf.get("id"):
            replacement.set("id", bsdf.get("id"))
        parent = parents[bsdf]
        index = list(parent).index(bsdf)
        parent.remove(bsdf)
        parent.insert(index, replacement)
    return ET.tostring(root, encoding="unicode")


def _load(loader, source, what: str, **params):
    """Load with Mitsuba, turning its parser errors (RuntimeError) into a ValueError naming ``what``."""
    try:
        return loader(source, **params)
    except RuntimeError as exc:
        raise ValueError(f"cannot load {what}: {exc}") from None


def render_scene(path: str, width: int | None = 96, height: int | None = 96, spp: int = 64,
                 hack_spp: int = 4, seed: int = 0, renderers=None) -> SceneResult:
    """Render ``path`` with each of :data:`RENDERERS` (or the subset ``renderers``) and compare.

    Parameters: ``width`` / ``height`` / ``spp`` override the file's ``<default>`` entries of
    those names (``None``: keep the file's); ``hack_spp``: primary rays per pixel of the hack;
    ``seed``: Mitsuba's sample seed. Returns a :class:`SceneResult` with all images and the
    :data:`COMPARISONS` whose two renderers both ran.
    """
    import mitsuba as mi

    from .hack import load_scene, render_hack

    if os.path.isdir(path):
        raise IsADirectoryError(f"scene path is a folder, not a Mitsuba XML file: {path}")
    if not os.path.isfile(path):
        raise FileNotFoundError(f"scene file not found: {path}")
    chosen = list(RENDERERS) if renderers is None else list(renderers)
    unknown = [r for r in chosen if r not in RENDERERS]
    if unknown:
        raise ValueError(f"unknown renderer(s) {unknown}; known: {', '.join(RENDERERS)}")
    params = _overrides(path, width, height, spp)
    result = SceneResult(os.path.splitext(os.path.basename(path))[0], path)
    scene = None
    if any(r != "physical_path" for r in chosen):
        scene = load_scene(path, **params)

    def as_array(image):
        return np.asarray(image, dtype=np.float32)[..., :3]

    if "hack_lecture" in chosen:
        result.images["hack_lecture"] = as_array(render_hack(scene, "lecture", shadows=True, spp=hack_spp, seed=seed))
    if "hack_physical" in chosen:
        result.images["hack_physical"] = as_array(render_hack(scene, "physical", shadows=True, spp=hack_spp, seed=seed))
    if "phong_direct" in chosen:
        # Default sample counts on purpose: in Mitsuba 3.9.1, `direct` with emitter_samples > 1
        # multiplies point-light contributions by emitter_samples (measured: exactly 4x at 4).
        direct = mi.load_dict({"type": "direct"})
        result.images["phong_direct"] = as_array(mi.render(scene, integrator=direct, seed=seed))
    if "phong_path" in chosen:
        path_integrator = mi.load_dict({"type": "path", "max_depth": 8})
        result.images["phong_path"] = as_array(mi.render(scene, integrator=path_integrator, seed=seed))
    if "phong_path_reseeded" in chosen:
        path_integrator = mi.load_dict({"type": "path", "max_depth": 8})
        result.images["phong_path_reseeded"] = as_array(mi.render(scene, integrator=path_integrator, seed=seed + 1))
    if "physical_path" in chosen:
        mi.file_resolver().prepend(os.path.dirname(os.path.abspath(path)))  # relative mesh paths
        physical = _load(mi.load_string, physically_based_xml(path, **params), f"physically based version of {path}",
                         **params)
        path_integrator = mi.load_dict({"type": "path", "max_depth": 8})
        result.images["physical_path"] = as_array(mi.render(physical, integrator=path_integrator, seed=seed))

    for ref, test, cause in COMPARISONS:
        if ref in result.images and test in result.images:
            result.comparisons.append((metrics.compare(result.images[ref], result.images[test], ref, test), cause))
    return result
