"""The README's "What it finds" table, from the ``report.json`` that ``make report`` writes.

    python scripts/findings_table.py reports/report.json

prints one Markdown row per scene of that report: the lecture's total distance to the
reference (raw / exposure-matched, with 95% intervals), the three largest steps beyond the
units that are resolved and perceptible after matching exposure, the largest exposure-matched
Shapley share, and the validation with the smallest bias it detects. The figures are the
page's own (the same budgets, the same settings), so the README and the page cannot disagree.
"""
import json
import sys

#: Steps that convert the lecture's units into radiometric ones (not physics the reader tunes).
UNITS = {"lambert_pi", "light_colour", "area_units", "inverse_square"}
#: The validation step: the hack against Mitsuba's direct lighting, not a cause.
VALIDATION = "phong_direct"


def interval(estimate: dict) -> str:
    """``value [low, high]`` of an estimate (one decimal); ``n/a`` where it is undefined (no lit pixel)."""
    if any(estimate.get(k) is None for k in ("value", "low", "high")):
        return "n/a"
    return f"{estimate['value']:.1f} [{estimate['low']:.1f}, {estimate['high']:.1f}]"


def row(name: str, budget: dict) -> str:
    """The table row of one scene's budget (its report.json ``budget`` entry)."""
    matched = {record["step"]: (record.get("matched") or {}).get("ciede2000") for record in budget["chain"]}
    found = [(step, m) for step, m in matched.items() if step not in UNITS and step != VALIDATION
             and m is not None and m["resolved"] and m["perceptible"]]
    found.sort(key=lambda item: -item[1]["value"])
    top = ", ".join(f"{step} {interval(m)}" for step, m in found[:3]) or "none"
    total = budget["total"]
    raw = {"value": total["estimate"], "low": total["low"], "high": total["high"]}
    exposure = total["matched_verdict"]
    exposure = {"value": exposure["estimate"], "low": exposure["low"], "high": exposure["high"]}
    shapley = budget["shapley_detail"]["matched"]
    largest = max(shapley["shares"], key=lambda k: shapley["shares"][k])
    share = (f"{largest} {100 * shapley['shares'][largest]:.0f}% "
             f"[{100 * shapley['low'][largest]:.0f}, {100 * shapley['high'][largest]:.0f}]")
    validation = budget["validation"]
    detected = [test["detectable"] for key, test in validation["tests"].items()
                if key.startswith("material:") and test["detectable"] is not None]
    verdict = ("not tested (no lit pixels)" if not validation.get("tested", True)
               else "passed" if validation["passed"] else "**failed**")
    if detected:
        verdict += f" (detects {100 * max(detected):.0f}% on its least sensitive material)"
    return f"| `{name}` | {interval(raw)} / {interval(exposure)} | {top} | {share} | {verdict} |"


def main(path: str) -> None:
    report = json.load(open(path, encoding="utf-8"))
    print("| scene | lecture to reference: raw / exposure-matched | resolved and perceptible after matching "
          "exposure (the three largest beyond the units) | largest exposure-matched Shapley share | validation |")
    print("|---|---|---|---|---|")
    for scene in report["scenes"]:
        if scene.get("status") != "ok":
            print(f"| `{scene['name']}` | error: {str(scene.get('error'))[:80]} | | | |")
            continue
        print(row(scene["name"], scene["budget"]))


if __name__ == "__main__":
    main(sys.argv[1])
