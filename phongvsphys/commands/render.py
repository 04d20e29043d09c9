"""``phongvsphys render SCENE --step STEP -o OUT.exr|png``: one step of the error budget's chain."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

#: Output formats by file suffix.
FORMATS = (".exr", ".png")


def image_format(path: Path) -> str:
    """The format of the image file ``path`` (a suffix of :data:`FORMATS`, lower case), or a
    ``UserError`` saying why it has none: another ending, or nothing before it (``x/.exr`` is
    a hidden file with no suffix to Python, most likely an empty name in a script)."""
    from ..errors import UserError

    name = Path(path).name.lower()
    if name in FORMATS:
        raise UserError(f"output {path} has no name before {Path(path).name!r}: give a file name, "
                        f"e.g. {Path(path).with_name('image' + name)}")
    suffix = Path(name).suffix
    if suffix not in FORMATS:
        raise UserError(f"output {path} must end in {' or '.join(FORMATS)}")
    return suffix


def write_step_image(image, path: Path) -> Path:
    """Write ``image`` ((H, W, 3) linear radiance) to ``path`` atomically: ``.exr`` linear
    (``mi.Bitmap``), ``.png`` sRGB (``mi.util.write_bitmap``), through a temporary file in
    the same folder and a rename, so a failure never leaves a half-written file."""
    import mitsuba as mi
    import numpy as np

    from ..output import atomic_file, check_output_file

    path = check_output_file(path)
    suffix = image_format(path)
    image = np.ascontiguousarray(image, dtype=np.float32)
    with atomic_file(path, suffix) as tmp:
        if suffix == ".exr":
            mi.Bitmap(image, mi.Bitmap.PixelFormat.RGB).write(tmp)
        else:
            mi.util.write_bitmap(tmp, image, write_async=False)
    return path


def register(app: typer.Typer) -> None:
    @app.command()
    def render(
        scene: Path = typer.Argument(..., help="Mitsuba XML scene."),
        step: str = typer.Option(..., "--step", help="Step of the chain (lecture .. physical)."),
        output: Path = typer.Option(..., "--output", "-o",
                                    help="Output image, .exr (linear) or .png (sRGB); a link: the file it points to."),
        size: Optional[int] = typer.Option(None, min=1, max=8192,
                                           help="Film long side in pixels, aspect kept (default: the scene's)."),
        spp: Optional[int] = typer.Option(None, min=1, max=65536, help="Samples per pixel (default: the scene's)."),
        seed: int = typer.Option(0, min=0, max=2**31 - 1, help="Sample seed."),
        variant: Optional[str] = typer.Option(None, help="Mitsuba variant (default: the best available)."),
        force: bool = typer.Option(False, "--force", help="Replace the output file if it exists."),
    ):
        """Render one step of the error budget's chain exactly as the report does."""
        import phongvsphys
        from ..error_budget import STEPS
        from ..output import check_output_file

        if step not in STEPS:
            raise ValueError(f"unknown step {step!r}; steps: {', '.join(STEPS)}")
        image_format(output)
        check_output_file(output, replace=force)  # before the work, not after
        phongvsphys.backend.set_tool_variant(variant)
        image = phongvsphys.render_step(str(scene), step, spp=spp, seed=seed, size=size)
        write_step_image(image, output)
        typer.echo(f"wrote {output} ({image.shape[1]}x{image.shape[0]}, step {step})", err=True)
        return 0
