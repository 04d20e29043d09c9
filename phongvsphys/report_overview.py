"""The overview at the top of the report: scenes x steps, each cell a step's exposure-matched
CIEDE2000 (what the step changes beyond brightness, from the scene's chain records), coloured
by its multiple of the scene's noise floor, with a thumbnail of each scene's reference linking
to its section. Presentation only: it reads report.json's figures, computes none.
"""

from __future__ import annotations

import math

#: The colour scale of the cells: multiples of the noise floor at which it reaches its end.
SCALE_TOP = 30.0


def multiple_colour(multiple: float | None) -> str:
    """A cell's background for ``multiple`` (a figure over the noise floor's): white at or
    below the floor (1), then matplotlib's ``YlOrRd`` on a log scale up to :data:`SCALE_TOP`
    and beyond; light grey where the figure is undefined."""
    from matplotlib import colormaps

    if multiple is None or not math.isfinite(multiple):
        return "#eeeeee"
    if multiple <= 1.0:
        return "#ffffff"
    t = min(1.0, math.log(multiple) / math.log(SCALE_TOP))
    r, g, b, _ = colormaps["YlOrRd"](0.05 + 0.9 * t)
    return "#%02x%02x%02x" % (int(r * 255 + 0.5), int(g * 255 + 0.5), int(b * 255 + 0.5))


def text_colour(background: str) -> str:
    """Black or white, whichever reads on ``background`` (``#rrggbb``; WCAG relative luminance)."""
    channels = [int(background[i:i + 2], 16) / 255.0 for i in (1, 3, 5)]
    linear = [c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4 for c in channels]
    luminance = 0.2126 * linear[0] + 0.7152 * linear[1] + 0.0722 * linear[2]
    return "#000000" if luminance > 0.22 else "#ffffff"


def _number(value):
    return value if isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) else None


def overview(scenes: list[dict], steps: list[str]) -> dict:
    """The overview of the page's ``scenes`` (their entries as report.json holds them) over
    the chain's ``steps`` (the first, the lecture, has no predecessor and no cell): one row
    per scene, with its section's index, a thumbnail and one cell per step."""
    rows = []
    for index, scene in enumerate(scenes, start=1):
        row = {"name": scene["name"], "index": index, "status": scene["status"], "error": scene.get("error"),
               "thumb": None, "cells": []}
        if scene["status"] == "ok":
            budget = scene["budget"]
            images = {image["step"]: image for image in scene["images"]}
            row["thumb"] = images.get(steps[-1], scene["images"][-1])["png"]["0"]
            floor = _number(budget["noise_floor"].get("ciede2000"))
            records = {c["step"]: c for c in budget["chain"]}
            for step in steps[1:]:
                record = records.get(step)
                matched = _number(record["delta"].get("ciede2000_matched")) if record else None
                raw = _number(record["delta"].get("ciede2000")) if record else None
                multiple = matched / floor if matched is not None and floor else None
                colour = multiple_colour(multiple)
                row["cells"].append({"step": step, "matched": matched, "raw": raw, "multiple": multiple,
                                     "colour": colour, "ink": text_colour(colour)})
        rows.append(row)
    legend = [{"label": label, "colour": multiple_colour(m), "ink": text_colour(multiple_colour(m))}
              for label, m in (("\u2264 1\u00d7 the noise floor", 1.0), ("3\u00d7", 3.0), ("10\u00d7", 10.0),
                               (f"\u2265 {SCALE_TOP:g}\u00d7", SCALE_TOP))]
    return {"steps": steps[1:], "rows": rows, "legend": legend}
