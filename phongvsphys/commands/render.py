"""``phongvsphys render SCENE --step STEP -o OUT.exr|png``: one step of the error budget's chain,
optionally exposure-matched to the reference (``--match reference``, as the report's previews)
and scaled by ``--exposure EV`` stops: a slide image from the command line."""

from __future__ import annotations

import math
from pathlib import Path
from typing import List, Optional

import typer

from .defines import HELP as DEFINE_HELP, parse_defines

#: Output formats by file suffix.
FORMATS = (".exr", ".png")


# The memory figures live with the other non-CLI code (the report's helper process reads them too).
from ..memory import HACK_BYTES_PER_RAY, MITSUBA_BYTES_PER_RAY, available_memory  # noqa: E402,F401


def check_memory(width: int, height: int, spp: int, step: str, available: int | None = None) -> None:
    """Refuse (``UserError``, one line naming the figures and a ``--size`` that fits) a render
    of ``width`` x ``height`` pixels at ``spp`` of ``step`` that needs more memory than
    ``available`` (default :func:`available_memory`): running out inside drjit is a segfault."""
    from ..error_budget import MITSUBA_STEPS
    from ..errors import UserError

    per_ray = MITSUBA_BYTES_PER_RAY if step in MITSUBA_STEPS else HACK_BYTES_PER_RAY
    available = available_memory() if available is None else available
    need = width * height * spp * per_ray
    if available is None or need <= available:
        return
    long_side = max(width, height)
    fit = math.isqrt(max(0, available // per_ray // spp) * long_side // max(1, min(width, height)))
    while fit > 0 and (max(1, round(width * fit / long_side)) * max(1, round(height * fit / long_side)) * spp
                       * per_ray > available):
        fit -= 1
    advice = f"give --size {fit} or less, or fewer --spp" if fit > 0 else "give fewer --spp"
    raise UserError(f"render: {width}x{height} px at {spp} spp needs about {need / 1e9:.1f} GB of memory and "
                    f"{available / 1e9:.1f} GB is available: {advice}")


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


#: What ``--match`` may take: no exposure match, or the report's (to the physical reference).
MATCHES = ("none", "reference")


def object_pixels(scene: str, size: int | None, spp: int | None, seed: int, parameters: dict | None = None):
    """The pixels of ``scene``'s objects (not emitters, not background) at the film of
    ``size`` / ``spp``: those whose primary rays mostly hit a shape that emits nothing, the
    rule of the error budget's object mask, here from Mitsuba's own primary rays
    (:func:`phongvsphys.render.gbuffer.gbuffer`); ``parameters``: the scene's ``-D`` values.
    An (H, W) bool array."""
    import numpy as np

    from ..render.gbuffer import gbuffer
    from ..scene_io import open_scene

    source = open_scene(scene, size=size, spp=spp, parameters=parameters)
    loaded = source.load()
    gb = gbuffer(loaded, spp=source.spp, seed=seed)
    index = np.asarray(gb.shape_index).reshape(gb.height, gb.width, gb.spp)
    emitting = np.array([s.is_emitter() for s in loaded.shapes()] + [True], dtype=bool)  # a miss: not an object
    return (~emitting[np.where(index >= 0, index, len(emitting) - 1)]).mean(axis=-1) >= 0.5


def exposure_factor(scene: str, step: str, image, match: str, exposure: float, size, spp, seed: int,
                    parameters: dict | None = None) -> float:
    """The factor ``render`` scales ``image`` (the step's render) by: ``2**exposure`` times,
    with ``match == "reference"``, the exposure match to the physical reference over the
    object pixels (:func:`phongvsphys.metrics.exposure_scale`, as the report's previews).
    ``parameters``: the scene's ``-D`` values. A ``UserError`` where no object pixel is lit in both."""
    import phongvsphys

    from .. import metrics
    from ..errors import UserError

    from ..error_budget import MASK_SEED, MASK_SPP, _seeds

    factor = 2.0 ** exposure
    if match == "reference" and step != "fresnel":
        # As the budget matches: the two seeds' mean of both images, over the budget's own
        # (seed-independent) object pixels.
        def mean_of(name, first=None):
            renders = [first if first is not None and s == seed else
                       phongvsphys.render_step(scene, name, spp=spp, seed=s, size=size, parameters=parameters)
                       for s in _seeds(seed)]
            return 0.5 * (renders[0] + renders[1])
        reference = mean_of("fresnel")
        scale = metrics.exposure_scale(reference, mean_of(step, image), object_pixels(scene, size, MASK_SPP, MASK_SEED, parameters))
        if scale is None:
            raise UserError(f"render: --match reference: no object pixel of {scene} is lit in both the {step} "
                            f"render and the reference; there is no exposure to match")
        factor *= scale
    return factor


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
        exposure: float = typer.Option(0.0, "--exposure", min=-30.0, max=30.0,
                                       help="Scale the image by 2^EV (after --match), e.g. 1 doubles it."),
        match: str = typer.Option("none", "--match", help="'reference': exposure-match the image to the physical "
                                  "reference over the object pixels, as the report's previews; 'none': as rendered."),
        define: Optional[List[str]] = typer.Option(None, "-D", "--define", metavar="NAME=VALUE", help=DEFINE_HELP),
    ):
        """Render one step of the error budget's chain exactly as the report does."""
        import phongvsphys
        from ..error_budget import STEP_ALIASES, STEPS
        from ..output import check_output_file

        step = STEP_ALIASES.get(step, step)  # "physical": the reference
        if step not in STEPS:
            raise ValueError(f"unknown step {step!r}; steps: {', '.join(STEPS)} (and 'physical', the reference)")
        if match not in MATCHES:
            raise ValueError(f"--match must be one of {', '.join(MATCHES)}, got {match!r}")
        parameters = parse_defines(define, "render")
        image_format(output)
        check_output_file(output, replace=force)  # before the work, not after
        phongvsphys.backend.set_tool_variant(variant)
        from ..scene_io import open_scene

        film = open_scene(str(scene), size=size, spp=spp, parameters=parameters)
        check_memory(film.width, film.height, film.spp, step)
        image = phongvsphys.render_step(str(scene), step, spp=spp, seed=seed, size=size, parameters=parameters)
        factor = exposure_factor(str(scene), step, image, match, exposure, size, spp, seed, parameters)
        write_step_image(image * factor, output)
        scaled = f", scaled by {factor:.4g}" if factor != 1.0 else ""
        typer.echo(f"wrote {output} ({image.shape[1]}x{image.shape[0]}, step {step}{scaled})", err=True)
        return 0
