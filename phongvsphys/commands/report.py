"""``phongvsphys report``: the error budget of every scene, on one HTML page."""

from __future__ import annotations

import os
from pathlib import Path
from typing import List, Optional

import typer

from ..catalogue import default_scenes  # noqa: F401 - `phongvsphys scenes` lists the same scenes
from .defines import HELP as DEFINE_HELP, parse_defines


def register(app: typer.Typer) -> None:
    from .. import report as report_module

    def parse_stand_ins(items: list[str]) -> dict:
        """``ID=SPEC`` arguments as BSDF id -> ``load_dict`` dictionary (inline specs only)."""
        from ..bsdf_spec import parse_bsdf_spec
        from ..errors import UserError

        result = {}
        for item in items:
            bsdf_id, sep, spec = item.partition("=")
            if not sep or not bsdf_id or not spec:
                raise UserError(f"report: '--stand-in' must be ID=SPEC (e.g. red=roughplastic:alpha=0.1), got {item!r}")
            if bsdf_id in result:
                raise UserError(f"report: '--stand-in {bsdf_id}=...' given twice; give one stand-in per BSDF id")
            parsed = parse_bsdf_spec(spec)
            if parsed.plugin_dict is None:
                raise UserError(f"report: '--stand-in {item}': give the stand-in inline (TYPE:KEY=VALUE,...), "
                                f"not as an XML file")
            result[bsdf_id] = parsed.plugin_dict
        return result

    @app.command()
    def report(
        scenes: Optional[List[Path]] = typer.Argument(
            None, help="Mitsuba XML scenes or folders of them (a folder means its *.xml; default: scenes/*.xml)."),
        out: Path = typer.Option(Path("reports"), "--out", "-o", help="Output folder."),
        quick: bool = typer.Option(False, "--quick", help=f"Small and fast: {report_module.QUICK_SIZE} px, "
                                                          f"{report_module.QUICK_SPP} spp (unless given)."),
        size: Optional[int] = typer.Option(None, min=8, max=4096, help="Film long side in pixels, aspect ratio "
                                           f"kept (default {report_module.DEFAULT_SIZE})."),
        spp: Optional[int] = typer.Option(None, min=1, max=65536, help="Samples per pixel of every render "
                                          f"(default {report_module.DEFAULT_SPP})."),
        seed: int = typer.Option(0, min=0, max=2**31 - 1, help="Sample seed."),
        strict: bool = typer.Option(False, "--strict", help="Stop at the first failing scene (exit status 2)."),
        stand_in: Optional[List[str]] = typer.Option(
            None, "--stand-in", help="ID=SPEC: the physical stand-in of the phong BSDF with that id, in the "
                                     "BSDF syntax TYPE:KEY=VALUE,... (e.g. 'red=roughplastic:alpha=0.1'); repeatable."),
        quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress, only the last line."),
        variant: Optional[str] = typer.Option(None, help="Mitsuba variant (default: the best available)."),
        define: Optional[List[str]] = typer.Option(None, "-D", "--define", metavar="NAME=VALUE", help=DEFINE_HELP),
        jobs: Optional[int] = typer.Option(None, "--jobs", "-j", min=1, max=2,
                                           help="Processes computing scenes at once (default: 2 on a machine "
                                                "with more than one core, for scenes of 256 px and more; the "
                                                "page is the same)."),
    ):
        """The error budget of each scene, from the lecture's equation to path tracing, on one page.

        Exit status 0; 1 when a scene failed (the others are on the page, with its error); 2 for bad input, or with --strict at the first failing scene.
        """
        import phongvsphys
        from rich.console import Console

        from ..progress import progress

        console = Console(stderr=True, highlight=False, soft_wrap=True)
        chosen = phongvsphys.backend.set_tool_variant(variant)
        paths = report_module.scene_files(scenes)
        stand_ins = parse_stand_ins(stand_in or [])
        parameters = parse_defines(define, "report")
        size = size or (report_module.QUICK_SIZE if quick else report_module.DEFAULT_SIZE)
        spp = spp or (report_module.QUICK_SPP if quick else report_module.DEFAULT_SPP)
        if not quiet:
            console.print(f"phongvsphys report: {len(paths)} scene(s), variant {chosen}, {size} px, {spp} spp "
                          f"-> {out}", markup=False)
        with progress(len(paths), "report", quiet=quiet) as step:  # a bar on a terminal, else a line per scene
            data = report_module.build_report(paths, out, size=size, spp=spp, seed=seed, strict=strict,
                                              stand_ins=stand_ins, progress=step, jobs=jobs,
                                              parameters=parameters)
        page = os.path.join(str(out), "index.html")
        if data["failed"]:
            console.print(f"wrote {page} in {data['seconds']:.1f} s; {len(data['failed'])} of {len(paths)} "
                          f"scene(s) failed: {', '.join(data['failed'])}", markup=False)
            return 1
        console.print(f"wrote {page} in {data['seconds']:.1f} s", markup=False)
        return 0
