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


def _delta_map(previous: np.ndarray, current: np.ndarray, mask: np.ndarray, white: float,
               labs: "metrics.LabCache") -> tuple[np.ndarray, float | None]:
    """CIEDE2000 of ``current``, exposure-matched to ``previous`` over ``mask``, against
    ``previous``, in magma false colour (0 black .. :data:`DELTA_MAP_MAX` white) as 8-bit RGB,
    and its mean over ``mask``: where two steps differ in shape or colour, not brightness.
    ``white``: ``previous``'s reference white over ``mask``
    (:func:`phongvsphys.metrics.reference_white`); ``labs``: a
    :class:`~phongvsphys.metrics.LabCache` shared by the maps of one budget, so that each
    ``previous`` is converted to Lab once. The same map as
    :func:`phongvsphys.metrics.masked_figures` computes, so for neighbouring steps the mean is
    the chain's ``ciede2000_matched``. In the chart's metric; a FLIP map cost 3x more."""
    from matplotlib import colormaps

    scale = metrics.exposure_scale(previous, current, mask)
    matched = current * (scale if scale is not None else 1.0)
    # The matched image's Lab is not cached: it serves this one map.
    delta = np.asarray(metrics.ciede2000_fast(labs.of(previous, white), metrics.lab(matched, white)),
                       dtype=np.float32)
    mean = float(delta[mask].mean()) if mask.any() else None
    rgb = colormaps["magma"](np.clip(delta / DELTA_MAP_MAX, 0.0, 1.0))[..., :3]
    return (rgb * 255.0 + 0.5).astype(np.uint8), mean


def magma_gradient(stops: int = 11) -> str:
    """The delta maps' colour scale as a CSS ``linear-gradient`` (left 0 .. right
    :data:`DELTA_MAP_MAX`), for the colour bar under the map."""
    from matplotlib import colormaps

    colours = colormaps["magma"](np.linspace(0.0, 1.0, stops))[:, :3]
    return "linear-gradient(to right, " + ", ".join(
        "#%02x%02x%02x" % tuple(int(c * 255 + 0.5) for c in rgb) for rgb in colours) + ")"


def _write_pixels(path: Path, scene: str, step: str, image: np.ndarray) -> None:
    """``image``'s linear RGB as a script the page loads when the pointer first rests on a
    comparison (a script, not JSON or a canvas: ``file://`` pages may read neither): base64 of
    little-endian float16, row-major. Half floats keep it smaller than the EXR; the read-out
    shows 3 significant digits, within their precision."""
    import base64
    import json

    with np.errstate(over="ignore"):
        half = np.clip(np.asarray(image, dtype=np.float32), -65504.0, 65504.0).astype("<f2")
    payload = json.dumps({"width": int(image.shape[1]), "height": int(image.shape[0]),
                          "rgb": base64.b64encode(half.tobytes()).decode("ascii")})
    key = json.dumps(f"{scene}/{step}")
    path.write_text(f"(window.phongvsphysPixels = window.phongvsphysPixels || {{}})[{key}] = {payload};\n",
                    encoding="utf-8")


def _write_images(folder: Path, name: str, result) -> tuple[list[dict], list[dict]]:
    """Every step's EXR, its PNG previews and pixel script; the delta map of every pair of
    steps (the later one against the earlier, exposure-matched to it). Returns one entry per
    step and one per pair (``a`` < ``b``, indices into the steps) for the page."""
    import mitsuba as mi

    reference = result.steps[-1].image
    objects = result.masks.objects
    entries = []
    for step in result.steps:
        exr = f"{step.name}.exr"
        mi.Bitmap(np.ascontiguousarray(step.image, dtype=np.float32), mi.Bitmap.PixelFormat.RGB).write(
            str(folder / exr))
        scale = metrics.exposure_scale(reference, step.image, objects)
        shown = step.image * (scale if scale is not None else 1.0)
        previews = {}
        for stop in EXPOSURE_STOPS:
            png = f"{step.name}@{stop:+d}.png"
            _write_png(folder / png, shown * 2.0 ** stop)
            previews[str(stop)] = relative_link(name, png)
        pixels = f"{step.name}.pixels.js"
        _write_pixels(folder / pixels, name, step.name, step.image)
        entries.append({"step": step.name, "changes": step.changes, "seconds": step.seconds,
                        "display_scale": scale, "exr": relative_link(name, exr), "png": previews,
                        "pixels": relative_link(name, pixels), "delta": None})
    pairs = []
    images = [step.image for step in result.steps]  # made once: the Lab cache knows them by identity
    labs = metrics.LabCache()
    whites = [metrics.reference_white(image, objects) for image in images]
    for b, later in enumerate(result.steps):
        for a, earlier in enumerate(result.steps[:b]):
            png = f"{later.name}.delta.png" if a == b - 1 else f"{later.name}.vs.{earlier.name}.delta.png"
            rgb, mean = _delta_map(images[a], images[b], objects, whites[a], labs)
            _write_png(folder / png, rgb)
            pairs.append({"a": a, "b": b, "map": relative_link(name, png), "ciede2000": mean})
            if a == b - 1:
                entries[b]["delta"] = relative_link(name, png)
    return entries, pairs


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
