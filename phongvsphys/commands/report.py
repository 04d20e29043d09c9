"""``phongvsphys report``: render the scenes every way, measure the differences, write HTML."""

from __future__ import annotations

import glob
import os
from pathlib import Path
from typing import List, Optional

import typer


def default_scenes() -> list[str]:
    """The scenes shipped in ``scenes/`` of the source tree (or the current folder's ``scenes/``)."""
    for base in (Path.cwd() / "scenes", Path(__file__).resolve().parents[2] / "scenes"):
        found = sorted(glob.glob(str(base / "*.xml")))
        if found:
            return found
    return []


def register(app: typer.Typer) -> None:
    @app.command()
    def report(
        scenes: Optional[List[Path]] = typer.Argument(None, help="Mitsuba XML scenes (default: scenes/*.xml)."),
        out: Path = typer.Option(Path("reports"), "--out", "-o", help="Output folder."),
        spp: int = typer.Option(64, min=1, max=65536, help="Mitsuba samples per pixel."),
        width: int = typer.Option(96, min=8, max=4096, help="Film width in pixels."),
        height: int = typer.Option(96, min=8, max=4096, help="Film height in pixels."),
        hack_spp: int = typer.Option(4, min=1, max=4096, help="Primary rays per pixel of the hack renders."),
        seed: int = typer.Option(0, min=0, max=2**32 - 2, help="Sample seed."),
        variant: Optional[str] = typer.Option(None, help="Mitsuba variant (default: the best available)."),
    ):
        """Render each scene five ways (lecture hack .. path-traced physical BSDFs) and report the differences."""
        import phongvsphys
        from rich.console import Console

        console = Console(stderr=True)
        chosen = phongvsphys.backend.set_tool_variant(variant)
        paths = [str(p) for p in scenes] if scenes else default_scenes()
        if not paths:
            raise ValueError("no scenes given and no scenes/*.xml found")
        from ..report import build_report
        console.print(f"phongvsphys report: {len(paths)} scene(s), variant {chosen}, {spp} spp -> {out}")
        data = build_report(paths, out, spp=spp, width=width, height=height, hack_spp=hack_spp, seed=seed,
                            progress=lambda line: console.print("  " + line))
        console.print(f"wrote {os.path.join(str(out), 'index.html')} in {data['seconds']:.1f} s")
        return 0
