"""The overview at the top of the report: scenes x steps, each cell a step's exposure-matched
RMS CIEDE2000 against the step before it (noise removed: :mod:`phongvsphys.verdicts`), coloured
by its verdict: grey where it is not resolved (its 95% interval reaches zero), pale where it is
resolved but below a just-noticeable difference (CIEDE2000 1), and on a colour scale of its value
where it is perceptible; with each scene's lecture -> reference distance and headline bar
(:mod:`phongvsphys.report_headline`) and a thumbnail of its reference linking to its section.
Presentation only: it reads report.json's figures, computes none.
"""

from __future__ import annotations

import math

from .report_headline import headline

#: The colour scale of perceptible cells: the CIEDE2000 at which it reaches its end (log scale from 1).
SCALE_TOP = 30.0
#: A cell whose interval reaches zero: the step's change is not resolved at the samples rendered.
UNRESOLVED = "#f0f0f0"
#: A cell resolved but below a just-noticeable difference.
BELOW_JND = "#ffffff"


def verdict_colour(value: float | None, resolved: bool, perceptible: bool) -> str:
    """A cell's background for an estimate ``value`` (RMS CIEDE2000) and its verdict:
    :data:`UNRESOLVED` when not ``resolved``, :data:`BELOW_JND` when not ``perceptible``, else
    matplotlib's ``YlOrRd`` on a log scale from 1 to :data:`SCALE_TOP`; light grey where the
    figure is undefined."""
    from matplotlib import colormaps

    if value is None or not math.isfinite(value):
        return "#e4e4e4"
    if not resolved:
        return UNRESOLVED
    if not perceptible:
        return BELOW_JND
    t = min(1.0, max(0.0, math.log(value) / math.log(SCALE_TOP)))
    r, g, b, _ = colormaps["YlOrRd"](0.12 + 0.83 * t)
    return "#%02x%02x%02x" % (int(r * 255 + 0.5), int(g * 255 + 0.5), int(b * 255 + 0.5))


def text_colour(background: str) -> str:
    """Black or white, whichever reads on ``background`` (``#rrggbb``; WCAG relative luminance)."""
    channels = [int(background[i:i + 2], 16) / 255.0 for i in (1, 3, 5)]
    linear = [c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4 for c in channels]
    luminance = 0.2126 * linear[0] + 0.7152 * linear[1] + 0.0722 * linear[2]
    return "#000000" if luminance > 0.22 else "#ffffff"


def _number(value):
    return value if isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) else None


def _cell(step: str, record: dict | None, spp: int) -> dict:
    """One cell: the step's exposure-matched estimate, its verdict in words and its colour."""
    matched = ((record or {}).get("matched") or {}).get("ciede2000") or {}
    value, low, high = (_number(matched.get(k)) for k in ("value", "low", "high"))
    resolved, perceptible = bool(matched.get("resolved")), bool(matched.get("perceptible"))
    raw = _number((record or {}).get("estimate"))
    if value is None:
        label = "undefined"
    elif not resolved:
        label = f"not resolved at {spp} spp"
    else:
        label = "resolved, perceptible" if perceptible else "resolved, below a just-noticeable difference"
    colour = verdict_colour(value, resolved, perceptible)
    return {"step": step, "matched": value, "low": low, "high": high, "raw": raw, "resolved": resolved,
            "perceptible": perceptible, "verdict": label, "colour": colour, "ink": text_colour(colour)}


def overview(scenes: list[dict], steps: list[str]) -> dict:
    """The overview of the page's ``scenes`` (their entries as report.json holds them) over
    the chain's ``steps`` (the first, the lecture, has no predecessor and no cell): one row
    per scene, with its section's index, a thumbnail, its headline and one cell per step."""
    rows = []
    for index, scene in enumerate(scenes, start=1):
        row = {"name": scene["name"], "index": index, "status": scene["status"], "error": scene.get("error"),
               "thumb": None, "cells": [], "headline": None}
        if scene["status"] == "ok":
            budget = scene["budget"]
            images = {image["step"]: image for image in scene["images"]}
            row["thumb"] = images.get(steps[-1], scene["images"][-1])["png"]["0"]
            row["headline"] = headline(budget)
            records = {c["step"]: c for c in budget["chain"]}
            row["cells"] = [_cell(step, records.get(step), budget["spp"]) for step in steps[1:]]
        rows.append(row)
    legend = [{"label": label, "colour": colour, "ink": text_colour(colour)} for label, colour in (
        ("not resolved", UNRESOLVED), ("resolved, below 1", BELOW_JND),
        ("perceptible: 1", verdict_colour(1.0, True, True)), ("5", verdict_colour(5.0, True, True)),
        (f"\u2265 {SCALE_TOP:g}", verdict_colour(SCALE_TOP, True, True)))]
    return {"steps": steps[1:], "rows": rows, "legend": legend}
