"""The report's pictures of one scene: each step's EXR and exposure-matched sRGB previews, the
false-colour CIEDE2000 map of what each step changes, and the chain as a bar chart.

Previews are exposure-matched: the lecture's equation has no physical scale (its render is
tens of times brighter than the reference), so each step's PNG is scaled by the exposure
(:func:`phongvsphys.metrics.exposure_scale` over the object pixels) that best matches the
reference, and the page says by how much. The EXR files are the unscaled renders.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from . import metrics
from .output import relative_link


#: The page shows each render at least this many CSS pixels on its long side (integer upscale,
#: ``image-rendering: pixelated``, so a pixel stays a pixel).
DISPLAY_LONG_SIDE = 288


#: Exposures of the PNG previews, in stops around the exposure match.
EXPOSURE_STOPS = (-2, -1, 0, 1, 2)


def _write_png(path: Path, image: np.ndarray) -> None:
    import mitsuba as mi

    # Synchronously: the folder is swapped in right after, every file must be complete.
    mi.util.write_bitmap(str(path), np.ascontiguousarray(image), write_async=False)


#: CIEDE2000 at which the delta maps saturate (white): far beyond just noticeable (1).
DELTA_MAP_MAX = 20.0


def _delta_map(previous: np.ndarray, current: np.ndarray, scale) -> np.ndarray:
    """CIEDE2000 map of ``current`` (times its exposure match ``scale``) against ``previous``,
    in magma false colour (0 black .. :data:`DELTA_MAP_MAX` white) as 8-bit RGB: where a step
    changes shape or colour, not brightness. In the chart's metric; a FLIP map cost 3x more."""
    from matplotlib import colormaps

    delta_map, _ = metrics.ciede2000(previous, current * (scale if scale is not None else 1.0))
    rgb = colormaps["magma"](np.clip(delta_map / DELTA_MAP_MAX, 0.0, 1.0))[..., :3]
    return (rgb * 255.0 + 0.5).astype(np.uint8)


def _write_images(folder: Path, name: str, result) -> list[dict]:
    """Every step's EXR, its PNG previews and delta map; one entry per step for the page."""
    import mitsuba as mi

    reference = result.steps[-1].image
    entries, previous = [], None
    for step, record in zip(result.steps, [None] + list(result.chain)):
        exr = f"{step.name}.exr"
        mi.Bitmap(np.ascontiguousarray(step.image, dtype=np.float32), mi.Bitmap.PixelFormat.RGB).write(
            str(folder / exr))
        scale = metrics.exposure_scale(reference, step.image, result.masks.objects)
        shown = step.image * (scale if scale is not None else 1.0)
        previews = {}
        for stop in EXPOSURE_STOPS:
            png = f"{step.name}@{stop:+d}.png"
            _write_png(folder / png, shown * 2.0 ** stop)
            previews[str(stop)] = relative_link(name, png)
        entry = {"step": step.name, "changes": step.changes, "seconds": step.seconds,
                 "display_scale": scale, "exr": relative_link(name, exr), "png": previews, "delta": None}
        if record is not None:
            delta = f"{step.name}.delta.png"
            _write_png(folder / delta, _delta_map(previous, step.image, record["delta"].get("exposure_scale")))
            entry["delta"] = relative_link(name, delta)
        entries.append(entry)
        previous = step.image
    return entries


def _budget_chart(path: Path, result) -> None:
    """The chain as horizontal bars: each step's CIEDE2000 over the objects against the previous
    step, raw and exposure-matched, with the noise floor as a line (SVG)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = [c["step"] for c in result.chain]
    raw = [c["delta"]["ciede2000"] or 0.0 for c in result.chain]
    matched = [c["delta"].get("ciede2000_matched") or 0.0 for c in result.chain]
    y = np.arange(len(names))
    # Plain subplots_adjust, not constrained layout: the layout solver was most of the old
    # report's time (about 0.9 s a figure).
    fig = plt.figure(figsize=(5.6, 0.26 * len(names) + 0.9))
    ax = fig.add_axes((0.27, 0.75 / (0.26 * len(names) + 0.9), 0.70, 1 - 1.0 / (0.26 * len(names) + 0.9)))
    ax.barh(y - 0.2, raw, height=0.4, color="#4477aa", label="raw")
    ax.barh(y + 0.2, matched, height=0.4, color="#ee7733", label="exposure-matched")
    floor = result.noise_floor.get("ciede2000")
    if floor is not None:
        ax.axvline(floor, color="#cc3311", linestyle="--", linewidth=1.2, label=f"noise floor {floor:.2f}")
    ax.set_yticks(y, [n.replace("_", " ") for n in names], fontsize=8)
    ax.invert_yaxis()
    ax.tick_params(axis="x", labelsize=8)
    ax.set_xlabel("ΔE2000 vs the previous step (mean over object pixels)", fontsize=8)
    ax.legend(fontsize=7, loc="lower right", frameon=False)
    # Text as SVG text, not outlines: smaller files, and a third of the drawing time.
    with plt.rc_context({"svg.fonttype": "none"}):
        fig.savefig(path, format="svg")
    plt.close(fig)


def _display_size(width: int, height: int) -> tuple[int, int]:
    """CSS size of a render: an integer multiple of its pixels, at least
    :data:`DISPLAY_LONG_SIDE` on the long side, aspect ratio kept."""
    factor = max(1, math.ceil(DISPLAY_LONG_SIDE / max(width, height)))
    return width * factor, height * factor
