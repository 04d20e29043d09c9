"""The headline bar and the overview's verdict colours, from budget records built by hand:
what each segment's length is made of, and that a cell's colour follows its verdict only."""

import math

import pytest

from phongvsphys.report_headline import CAUSES, headline
from phongvsphys.report_overview import BELOW_JND, UNRESOLVED, overview, verdict_colour


def _estimate(value, low, high, perceptible=None):
    return {"value": value, "low": low, "high": high, "mean_square": value * value if value > 0 else value,
            "resolved": low > 0, "perceptible": value > 1.0 if perceptible is None else perceptible}


def _record(step, previous, matched_ms, low=None, high=None):
    value = math.sqrt(max(matched_ms, 0.0))
    m = _estimate(value, value * 0.9 if low is None else low, value * 1.1 if high is None else high)
    m["mean_square"] = matched_ms
    return {"step": step, "previous": previous, "estimate": 2 * value, "low": 1.8 * value, "high": 2.2 * value,
            "resolved": True, "perceptible": True, "matched": {"ciede2000": m}, "delta": {}}


def _budget():
    values = {"radiometric": 10.0, "inverse_square": 30.0, "normalised_lobe": -5.0, "shadows": 0.0,
              "environment": 0.0, "occlusion": 15.0, "light_shapes": 0.0}
    total = sum(values.values())
    chain = [_record("inverse_square", "area_units", 20.0), _record("light_shapes", "occlusion", 1.0),
             _record("phong_direct", "light_shapes", 0.5), _record("indirect", "phong_direct", 40.0),
             _record("microfacet", "indirect", 4.0), _record("fresnel", "microfacet", -1.0, 0.0, 1.0)]
    return {"spp": 16, "chain": chain,
            "total": {"raw": {"ciede2000": _estimate(70.0, 65.0, 75.0)},
                      "matched": {"ciede2000": _estimate(10.0, 9.0, 11.0), "exposure_scale": 40.0}},
            "shapley_detail": {"matched": {"total": total, "values": values,
                                           "shares": {k: v / total for k, v in values.items()},
                                           "low": {k: v / total - 0.01 for k, v in values.items()},
                                           "high": {k: v / total + 0.01 for k, v in values.items()}}}}


def test_the_bar_is_the_matched_shapley_values_then_the_mitsuba_steps_in_chain_order():
    head = headline(_budget())
    causes = [s["cause"] for s in head["segments"]]
    assert causes == ["radiometric", "inverse_square", "normalised_lobe", "shadows", "environment", "occlusion",
                      "light_shapes", "indirect", "microfacet", "fresnel"]  # no phong_direct: validation
    parts = 10.0 + 30.0 + 15.0 + 40.0 + 4.0  # the positive parts only
    assert head["parts_sum"] == pytest.approx(parts)
    by = {s["cause"]: s for s in head["segments"]}
    assert by["indirect"]["percent"] == pytest.approx(100 * 40.0 / parts)
    assert by["inverse_square"]["percent"] == pytest.approx(100 * 30.0 / parts)
    assert by["normalised_lobe"]["percent"] == 0.0 and by["fresnel"]["percent"] == 0.0  # below zero: no length
    assert sum(s["percent"] for s in head["segments"]) == pytest.approx(100.0)
    assert head["total_square"] == pytest.approx(100.0)
    assert head["total"]["raw"]["value"] == 70.0 and head["total"]["matched"]["low"] == 9.0
    assert head["total"]["exposure"] == 40.0


def test_each_segment_states_its_figure_with_its_interval():
    by = {s["cause"]: s for s in headline(_budget())["segments"]}
    assert by["inverse_square"]["figure"] == "60% of the hack's part (interval 59 to 61%)"
    assert by["indirect"]["figure"].startswith("CIEDE2000 6.32 (interval 5.69 to 6.96) against phong_direct")
    assert set(by) <= set(CAUSES)


def test_a_budget_without_matched_shapley_values_has_only_the_mitsuba_steps():
    budget = _budget()
    budget["shapley_detail"] = {}
    assert [s["cause"] for s in headline(budget)["segments"]] == ["indirect", "microfacet", "fresnel"]


def test_a_cell_is_coloured_by_its_verdict_not_by_its_value_alone():
    assert verdict_colour(25.0, False, True) == UNRESOLVED  # a large but unresolved estimate reads as nothing
    assert verdict_colour(0.8, True, False) == BELOW_JND
    low, high = verdict_colour(1.5, True, True), verdict_colour(20.0, True, True)
    assert low not in (UNRESOLVED, BELOW_JND) and high not in (UNRESOLVED, BELOW_JND, low)


def test_the_overview_cells_are_the_matched_chain_estimates():
    scene = {"name": "s", "status": "ok", "budget": _budget(),
             "images": [{"step": "lecture", "png": {"0": "s/lecture.png"}}, {"step": "fresnel", "png": {"0": "s/f.png"}}]}
    steps = ["lecture", "inverse_square", "indirect", "fresnel"]
    row = overview([scene], steps)["rows"][0]
    assert row["thumb"] == "s/f.png"
    assert [c["step"] for c in row["cells"]] == steps[1:]
    indirect = row["cells"][1]
    assert indirect["matched"] == pytest.approx(math.sqrt(40.0)) and indirect["verdict"] == "resolved, perceptible"
    assert row["cells"][2]["verdict"] == "not resolved at 16 spp" and row["cells"][2]["colour"] == UNRESOLVED


def test_the_sentence_gives_the_totals_with_their_intervals_and_the_largest_matched_share():
    from types import SimpleNamespace

    from phongvsphys.budget_records import describe

    budget = _budget()
    total = {"estimate": 70.0, "low": 65.0, "high": 75.0,
             "matched_verdict": {"estimate": 10.0, "low": 9.0, "high": 11.0}}
    chain = [dict(c, matched={"ciede2000": c["matched"]["ciede2000"]}) for c in budget["chain"]]
    result = SimpleNamespace(total=total, shapley_detail=budget["shapley_detail"], shapley_total=1.0, shapley={},
                             chain=chain, spp=16, validation=SimpleNamespace(passed=True))
    text = describe(result)
    assert text.startswith("The lecture's image is CIEDE2000 70.0 (interval 65.0-75.0) from the reference")
    assert "and 10.0 (interval 9.0-11.0) after matching exposure" in text
    assert "beyond brightness, 60% (interval 59-61%)" in text and "is inverse square" in text
    assert "is indirect (CIEDE2000 6.32, interval 5.69-6.96)" in text  # the largest resolved, perceptible step
