"""``phongvsphys import MODEL.obj -o DIR``: a Wavefront OBJ/MTL model as a Mitsuba 3 scene.

The import itself is :func:`phongvsphys.legacy.obj_import.import_obj`; this command checks
the arguments, writes through a staging folder (a failed import leaves ``DIR`` as it was),
loads the result in Mitsuba before it replaces ``DIR``, and prints each note on stderr.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Optional

import typer

from ..errors import UserError, not_a_file


def parse_size(text: str) -> tuple[int, int]:
    """``WIDTHxHEIGHT`` (or one number, a square) as a (width, height) pair of 1 .. 8192 pixels."""
    match = re.fullmatch(r"\s*(\d+)\s*(?:[xX]\s*(\d+)\s*)?", text or "")
    if not match:
        raise UserError(f"import: --size must be WIDTHxHEIGHT or one number, got {text!r}")
    width, height = int(match.group(1)), int(match.group(2) or match.group(1))
    if not (1 <= width <= 8192 and 1 <= height <= 8192):
        raise UserError(f"import: --size sides must be 1 to 8192 pixels, got {text!r}")
    return width, height


def run_import(obj: Path, out: Path, view: str = "front", lobe: str | None = None, light: str | None = None,
               size: str = "320x240", spp: int = 64, variant: str | None = None, report=print, echo=print):
    """Import ``obj`` into the folder ``out``; returns the
    :class:`~phongvsphys.legacy.obj_import.ImportResult` (paths in ``out``).

    Parameters as ``phongvsphys import --help`` says; ``report`` takes each note (stderr in
    the CLI), ``echo`` the final line.
    """
    import phongvsphys
    from ..legacy.obj_import import import_obj
    from ..output import staged_folder

    obj, out = Path(obj), Path(out)
    problem = not_a_file(obj, "OBJ file")
    if problem:
        raise UserError(f"import: {problem}")
    if obj.suffix.lower() != ".obj":
        raise UserError(f"import: {obj} is not a Wavefront .obj file")
    dims = parse_size(size)
    phongvsphys.set_variant(variant)
    import mitsuba as mi

    with staged_folder(out, "import", sources=[obj]) as staging:
        result = import_obj(obj, Path(staging), view=view, lobe=lobe, light=light, size=dims, spp=spp)
        try:
            mi.load_file(str(result.scene))
        except Exception as exc:  # Mitsuba's reason, one line
            from ..legacy.upgrade import last_line

            raise UserError(f"import: the imported scene does not load in Mitsuba 3: "
                            f"{last_line(exc, str(staging), str(out))}") from None
    for line in result.notes:
        report(f"import: {line}")
    echo(f"wrote {out / 'scene.xml'} ({len(result.parts)} shapes, "
         f"{sum(t for t, _ in result.parts.values())} triangles)")
    return result


def register(app: typer.Typer) -> None:
    """Add the ``import`` command to ``app``."""
    from ..legacy.obj_import import LIGHTS, VIEWS

    @app.command("import")
    def import_command(
        obj: Path = typer.Argument(..., metavar="MODEL.obj", help="A Wavefront OBJ file (its mtllib beside it)."),
        out: Path = typer.Option(..., "--out", "-o", metavar="DIR", help="Folder for scene.xml, meshes/, textures/."),
        view: str = typer.Option("front", help=f"Camera side: {', '.join(VIEWS)} (front: OpenGL's, from +z, y up)."),
        lobe: Optional[str] = typer.Option(None, help="Lobe of Ns: blinn (the MTL spec's illum 2, default) or phong."),
        light: Optional[str] = typer.Option(None, help=f"Add a light: {', '.join(LIGHTS)} (default: a point light "
                                                       f"when no material emits)."),
        size: str = typer.Option("320x240", help="Film WIDTHxHEIGHT in pixels (the framing keeps its aspect)."),
        spp: int = typer.Option(64, min=1, max=65536, help="Samples per pixel written into the scene."),
        variant: Optional[str] = typer.Option(None, "--variant", help="Mitsuba variant (default: best available)."),
    ) -> None:
        """Import a Wavefront OBJ/MTL model as a Mitsuba 3 scene of phong materials; list each note on stderr."""
        run_import(obj, out, view, lobe, light, size, spp, variant,
                   report=lambda line: typer.echo(line, err=True), echo=typer.echo)
