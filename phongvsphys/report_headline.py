"""The headline of a scene on the report's page: the lecture's distance to the reference and
its decomposition into the chain's causes in one bar. Presentation only: it reads a budget's
record (``report.json``'s ``budget``), computes no figure of its own but the bar's lengths.

The bar is in the space the budget's Shapley values live in: mean squared CIEDE2000 over the
object pixels, noise removed, after matching exposure (:mod:`phongvsphys.verdicts`). Its
segments are, in chain order: the lecture's units (the Shapley player ``radiometric``:
Lambert's 1/pi, one colour per light, area-light units) and the hack's other factors by
their exposure-matched Shapley values (Shapley 1953; they add up to the lecture ->
``light_shapes`` mean square), then each Mitsuba step after the validation (indirect light,
the microfacet stand-ins, Fresnel) by its exposure-matched mean square against the step
before it. Squared distances of successive changes add up to the whole only when the
changes are orthogonal, so the page gives the parts' sum beside the total's square; a part
estimated below zero (noise, or a factor working against the others) gets no length and
says so.
"""

from __future__ import annotations

import math

#: Each cause of the bar -> (its label on the page, its group, the group's colour).
CAUSES = {
    "radiometric": ("the units (1/pi, light colour, area units)", "units", "#bbbbbb"),
    "inverse_square": ("inverse square", "hack", "#4477aa"),
    "normalised_lobe": ("normalised lobe", "hack", "#5588bb"),
    "shadows": ("shadows", "hack", "#228833"),
    "environment": ("environment", "hack", "#66ccee"),
    "occlusion": ("occlusion", "hack", "#44aa99"),
    "light_shapes": ("light shapes", "hack", "#99ddff"),
    "indirect": ("indirect light", "transport", "#ee7733"),
    "microfacet": ("microfacet lobe", "material", "#aa3377"),
    "fresnel": ("Fresnel", "material", "#cc6699"),
}
#: Mitsuba steps that change nothing physical (the validation) and are not a cause.
NOT_A_CAUSE = ("phong_direct",)
#: Why the lecture's image needs an exposure factor, said once per page.
UNITS_NOTE = ("The lecture's equation has no physical units: its intensities I_i and k_a I_a are numbers on a "
              "0-1 scale, its diffuse term lacks Lambert's 1/pi, f_att = 1/(c1 + c2 d + c3 d^2) is a free "
              "choice and an area light is a point of the light's whole power. Its image is therefore tens of "
              "times brighter than the reference, or darker, by a factor no scene fixes; an artist sets the "
              "exposure until it looks right. Matching exposure (the scale that minimises the log-luminance "
              "difference over the object pixels) does the same, so what is left is what an exposure "
              "setting cannot undo.")


def _number(value):
    return value if isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) else None


def _percent(fraction: float) -> str:
    """``fraction`` in whole percent, without the ``-0`` of a round-off below zero."""
    text = f"{100 * fraction:.0f}"
    return "0" if text == "-0" else text


def _estimate(record: dict | None) -> dict | None:
    """``{"value", "low", "high", "resolved", "perceptible"}`` of a verdict record, or ``None``."""
    if not isinstance(record, dict) or _number(record.get("value", record.get("estimate"))) is None:
        return None
    value = record.get("value", record.get("estimate"))
    return {"value": value, "low": _number(record.get("low")), "high": _number(record.get("high")),
            "resolved": bool(record.get("resolved")), "perceptible": bool(record.get("perceptible"))}


def headline(budget: dict) -> dict:
    """The headline of ``budget`` (a scene's ``report.json`` budget record): ``total`` (the
    lecture -> reference RMS CIEDE2000 with its interval, ``raw`` and ``matched``, and the
    exposure factor that matches the lecture's image to the reference), ``segments`` (one per
    cause, in chain order: ``cause``, ``label``, ``group``, ``colour``, ``mean_square`` (its
    part, mean squared CIEDE2000 after matching exposure), ``percent`` (its part of the parts'
    sum, 0 where the part is below zero), ``figure`` (the cause's own figure with its interval,
    in words)), ``parts_sum`` and ``total_square`` (the parts' sum and the matched total's square)."""
    total = budget.get("total") or {}
    raw = _estimate((total.get("raw") or {}).get("ciede2000")) or _estimate(total)
    matched_record = total.get("matched") or {}
    matched = _estimate(matched_record.get("ciede2000")) or _estimate(total.get("matched_verdict"))
    exposure = _number(matched_record.get("exposure_scale"))
    shapley = (budget.get("shapley_detail") or {}).get("matched") or {}
    segments = []
    hack_total = _number(shapley.get("total"))
    for factor, value in (shapley.get("values") or {}).items():
        share = _number((shapley.get("shares") or {}).get(factor))
        low, high = ((_number((shapley.get(k) or {}).get(factor))) for k in ("low", "high"))
        figure = (f"{_percent(share)}% of the hack's part" + (f" (interval {_percent(low)} to {_percent(high)}%)"
                                                              if low is not None and high is not None else "")
                  if share is not None else "undefined")
        segments.append(_segment(factor, _number(value), figure))
    seen_validation = False
    for record in budget.get("chain") or []:
        if record.get("step") in NOT_A_CAUSE:
            seen_validation = True
            continue
        if not seen_validation:
            continue  # the hack's steps are in the bar by their Shapley values
        m = _estimate(((record.get("matched") or {}).get("ciede2000")))
        mean_square = _number(((record.get("matched") or {}).get("ciede2000") or {}).get("mean_square"))
        figure = (f"CIEDE2000 {m['value']:.2f} (interval {m['low']:.2f} to {m['high']:.2f}) against "
                  f"{record.get('previous', 'the step before')}" if m and m["low"] is not None else "undefined")
        segments.append(_segment(record["step"], mean_square, figure))
    parts = sum(s["mean_square"] for s in segments if s["mean_square"] is not None and s["mean_square"] > 0)
    for s in segments:
        positive = s["mean_square"] is not None and s["mean_square"] > 0 and parts > 0
        s["percent"] = 100.0 * s["mean_square"] / parts if positive else 0.0
    return {"total": {"raw": raw, "matched": matched, "exposure": exposure,
                      "hack_total": hack_total},
            "segments": segments, "parts_sum": parts,
            "total_square": matched["value"] ** 2 if matched else None}


def _segment(cause: str, mean_square, figure: str) -> dict:
    label, group, colour = CAUSES.get(cause, (cause.replace("_", " "), "other", "#dddddd"))
    return {"cause": cause, "label": label, "group": group, "colour": colour, "mean_square": mean_square,
            "figure": figure}

