"""``phongvsphys bench --budget``'s figures (phongvsphys/bench_budget.py), on a tiny render."""

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_the_budget_benchmark_times_the_budget_against_its_own_renders_in_a_fresh_process():
    from phongvsphys.bench_budget import TARGET_PEAK_MB, TARGET_RATIO, format_budget_report, run_budget_benchmark

    figures = run_budget_benchmark([ROOT / "scenes" / "cornell_box.xml"], size=16, spp=4, seed=5)
    (only,) = figures
    assert (only["scene"], only["width"], only["height"], only["spp"], only["seed"]) == ("cornell_box.xml", 16, 16, 4, 5)
    assert only["renders_s"] > 0 and only["budget_s"] > 0 and only["peak_rss_mb"] > 0
    assert only["ratio"] == pytest.approx(only["budget_s"] / only["renders_s"])
    # The budget's own parts add up to no more than its wall-clock time.
    assert only["parts_s"]["total"] <= only["budget_s"]
    text = format_budget_report(figures)
    assert f"target <= {TARGET_RATIO}x" in text and f"target <= {TARGET_PEAK_MB:.0f} MB" in text
    assert "cornell_box.xml 16x16 4 spp" in text


@pytest.mark.slow
def test_a_failing_scene_is_one_clear_error(tmp_path):
    from phongvsphys.bench_budget import run_budget_benchmark
    from phongvsphys.errors import UserError

    with pytest.raises(UserError, match="budget benchmark of .*missing.xml failed"):
        run_budget_benchmark([tmp_path / "missing.xml"], size=8, spp=1)


@pytest.mark.slow
def test_the_report_benchmark_times_a_real_report_in_a_fresh_process_and_names_its_targets():
    from phongvsphys import bench_report

    seconds = bench_report._timed_report([str(bench_report.QUICK_SCENE), "--quick", "--size", "16", "--spp", "2"])
    assert 0.0 < seconds < 300.0
    targets = {"quick_warm_s": bench_report.TARGET_QUICK_WARM_S, "full_warm_s": bench_report.TARGET_FULL_WARM_S,
               "full_cold_s": bench_report.TARGET_FULL_COLD_S}
    text = bench_report.format_report_benchmark({"quick": [seconds, seconds], "full": [100.0, 50.0],
                                                 "targets": targets})
    assert "target warm <= 10 s" in text and "target cold <= 150 s" in text and "target warm <= 60 s" in text


def test_a_failing_report_run_is_one_line_naming_the_benchmark():
    from phongvsphys import bench_report
    from phongvsphys.errors import UserError

    with pytest.raises(UserError, match="the report benchmark failed"):
        bench_report._timed_report(["no/such/scene.xml", "--strict"])
