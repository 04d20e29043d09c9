"""``phongvsphys convert SCENE_OR_OBJ --to physical -o DIR``: legacy Phong materials as the physically
based scene the budget's reference renders, with a table of how far each roughness rule lands
(:mod:`phongvsphys.legacy.convert`). Written through a staging folder: a failed run leaves
``DIR`` as it was; the scene is loaded in Mitsuba before it is kept.
"""

from __future__ import annotations

import os
import re
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Optional

import typer

from ..errors import UserError, not_a_file


def _offer_ni(source: Path, conversions, material_ids: dict) -> None:
    """For an OBJ ``source``: put each MTL ``Ni`` beside the coat IOR its stand-in got (the
    stand-ins take the coat's IOR from ``k_s``; ``Ni`` is what the artist wrote).
    ``material_ids``: the import's MTL material name -> XML id."""
    from ..legacy.obj_mtl import read_obj

    if source.suffix.lower() != ".obj":
        return
    written = {material_ids[name]: m.ni for name, m in read_obj(source).materials.items()
               if m.ni is not None and name in material_ids}
    for conversion in conversions:
        ni = written.get(conversion.id)
        if ni is not None and "int_ior" in conversion.bsdf:
            conversion.notes.append(f"the MTL's Ni {ni:g}; the stand-in's coat IOR {conversion.bsdf['int_ior']:.4g} "
                                    f"(from k_s, so that the coat reflects k_s at normal incidence)")
        elif ni is not None:
            conversion.notes.append(f"the MTL's Ni {ni:g}: the {conversion.kind} stand-in has no IOR to take it")


def _phong_scene(source: Path, staging: Path) -> tuple[list[str], dict]:
    """Write ``staging/source.xml``: the OBJ ``source`` imported, or the Mitsuba 3 scene ``source``
    with its file names made right for the new folder. Returns the import's notes and its
    MTL material name -> XML id (both empty for a scene)."""
    from ..legacy.obj_import import import_obj
    from ..legacy.upgrade import _inline_includes, _read_xml, _relocate_paths

    if source.suffix.lower() == ".obj":
        result = import_obj(source, staging)
        os.replace(result.scene, staging / "source.xml")
        return result.notes, result.material_ids
    try:
        root = _read_xml(source, "the scene")
        # Its file names, search paths and includes made right for the staging folder (the
        # included files inlined, themselves relocated, their $names from the scene's
        # <default>s), as upgrade writes a scene elsewhere.
        _relocate_paths(root, source.resolve().parent, staging)
        defaults = {d.get("name"): d.get("value") for d in root.findall("default") if d.get("name")}
        _inline_includes(root, source.resolve().parent, staging, str(source), parameters=defaults)
    except UserError as exc:  # the shared reader's messages begin with its own command's name
        raise UserError(re.sub(r"^upgrade: ", "convert: ", str(exc))) from None
    # Materials are converted by id: an inline BSDF of a shape or of the scene (0.x scenes and
    # upgrade's output hold them) gets one of its own, unique in the scene; BSDFs nested in
    # those (a twosided's) are its parts, not materials.
    taken, named = {e.get("id") for e in root.iter() if e.get("id")}, []
    for element in [child for parent in root.iter() if parent.tag in ("scene", "shape")
                    for child in parent if child.tag == "bsdf"]:
        if not element.get("id"):
            ident, count = element.get("type", "bsdf"), 1
            while f"{ident}_{count}" in taken:
                count += 1
            element.set("id", f"{ident}_{count}")
            taken.add(f"{ident}_{count}")
            named.append(f"{ident}_{count}")
    (staging / "source.xml").write_text(ET.tostring(root, encoding="unicode"), encoding="utf-8")
    return ([f"{len(named)} inline BSDF(s) named {', '.join(named)} (materials are converted by id)"]
            if named else []), {}


def run_convert(source: Path, out: Path, to: str = "physical", quick: bool = False, variant: str | None = None,
                echo=print, report=print):
    """Convert ``source`` (a Mitsuba 3 scene of phong BSDFs, or an OBJ) into ``out``; returns the
    :class:`~phongvsphys.legacy.convert.MaterialConversion` list. ``quick``: a coarse BRDF grid
    and a small probe (a smoke test); ``echo`` takes the sentences, ``report`` the notes."""
    import phongvsphys
    from ..fitting.metric import make_grid
    from ..legacy import convert
    from ..output import staged_folder

    source, out = Path(source), Path(out)
    if to not in ("physical", "phong"):
        raise UserError(f"convert: --to {to!r}: choose physical (Phong materials to physical stand-ins) or phong "
                        f"(physical materials to Phong stand-ins)")
    if not_a_file(source, "scene file"):
        raise UserError(f"convert: {not_a_file(source, 'scene file')}")
    phongvsphys.set_variant(variant)
    import mitsuba as mi

    grid = make_grid(6, 12, 24) if quick else make_grid()  # the fits' grid
    probe = (24, 4) if quick else (64, 16)
    with staged_folder(out, "convert", sources=[source]) as staging:
        staging = Path(staging)
        notes, material_ids = _phong_scene(source, staging)
        for line in notes:
            report(f"convert: {line}")
        try:
            scene = mi.load_file(str(staging / "source.xml"), optimize=False)
        except Exception as exc:
            from ..legacy.upgrade import last_line

            raise UserError(f"convert: cannot load {source}: {last_line(exc, str(staging / 'source.xml'), str(source))}") from None
        named = {b.get("id") for b in ET.parse(staging / "source.xml").getroot().iter("bsdf") if b.get("id")}
        bsdfs = {}
        for shape in scene.shapes():
            bsdf = shape.bsdf()
            if bsdf.id() in named and hasattr(bsdf, "phong_parameters") == (to == "physical"):
                bsdfs.setdefault(bsdf.id(), bsdf)
        if not bsdfs:
            raise UserError(f"convert: {source} has no {'phong' if to == 'physical' else 'physical'} BSDF with an "
                            f"id on a shape: nothing to convert")
        if to == "physical":
            conversions = [convert.convert_material(ident, bsdf, grid, probe) for ident, bsdf in bsdfs.items()]
        else:
            conversions = []
            for ident, bsdf in bsdfs.items():
                try:
                    conversions.append(convert.phong_conversion(ident, bsdf, grid))
                except ValueError as exc:  # a BSDF with no Phong stand-in (textured, anisotropic): kept as it is
                    report(f"convert: {ident} kept as it is: {exc}")
        _offer_ni(source, conversions, material_ids)
        (staging / "scene.xml").write_text(convert.physical_scene(staging / "source.xml", conversions), encoding="utf-8")
        try:
            mi.load_file(str(staging / "scene.xml"), optimize=False)
        except Exception as exc:  # a bug if it happens: say so in one line, keep DIR as it was
            from ..legacy.upgrade import last_line

            raise UserError(f"convert: the physical scene does not load: "
                            f"{last_line(exc, str(staging / 'scene.xml'), str(out / 'scene.xml'))}") from None
        convert.write_outputs(staging, conversions, source.name)
    for conversion in conversions:
        echo(conversion.sentence)
    echo(f"wrote {out / 'scene.xml'}, {out / 'materials.mtl'} and {out / 'conversion.md'} "
         f"({len(conversions)} materials)")
    return conversions


def register(app: typer.Typer) -> None:
    """Add the ``convert`` command to ``app``."""

    @app.command()
    def convert(
        source: Path = typer.Argument(..., metavar="SCENE_OR_OBJ", help="A Mitsuba 3 scene of phong BSDFs or an OBJ."),
        to: str = typer.Option("physical", "--to", help="physical (Phong to physical stand-ins) or phong (the reverse)."),
        out: Path = typer.Option(..., "--out", "-o", metavar="DIR", help="Folder for scene.xml, materials.mtl, "
                                                                         "conversion.md / .json."),
        quick: bool = typer.Option(False, "--quick", help="A coarse BRDF grid and a small probe (a smoke test)."),
        variant: Optional[str] = typer.Option(None, "--variant", help="Mitsuba variant (default: best available)."),
    ) -> None:
        """Convert legacy Phong materials to physically based stand-ins (ranking the roughness rules in the field), or back."""
        run_convert(source, out, to, quick, variant, echo=typer.echo, report=lambda line: typer.echo(line, err=True))
