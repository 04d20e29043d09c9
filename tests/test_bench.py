"""Smoke test of ``phongvsphys bench`` at a tiny size: the output's structure, not its speed."""

from __future__ import annotations

import json

import pytest
import typer
from typer.testing import CliRunner

from phongvsphys.bench import run_benchmark
from phongvsphys.commands import bench as bench_command
from phongvsphys.errors import UserError


def _app():
    app = typer.Typer()
    bench_command.register(app)

    @app.callback()
    def main():  # a callback keeps "bench" a named sub-command even when it is the only one
        pass

    return app


def test_bench_json_structure_at_a_tiny_size():
    result = CliRunner().invoke(_app(), ["bench", "--pixels", "300", "--lights", "2", "--repeats", "2",
                                         "--numpy-repeats", "1", "--json"])
    assert result.exit_code == 0, result.output
    figures = json.loads(result.output)
    assert figures["size"] == {"pixels": 300, "lights": 2, "convention": "lecture", "repeats": 2}
    for part in ("evaluator", "numpy", "streaming"):
        assert figures[part]["median_s"] > 0.0 and figures[part]["min_s"] <= figures[part]["median_s"]
    evaluator = figures["evaluator"]
    assert evaluator["first_call_s"] > 0.0 and evaluator["compile_s"] >= 0.0
    assert evaluator["kernels_per_call"] >= 1 and evaluator["recompiled_in_steady_state"] is False
    assert figures["streaming"]["bytes"] == 300 * 36
    assert figures["numpy"]["peak_traced_memory_mib"] > 0.0
    ratios = figures["ratios"]
    assert ratios["numpy_over_evaluator"] == pytest.approx(figures["numpy"]["median_s"] / evaluator["median_s"])
    assert ratios["evaluator_over_streaming"] == pytest.approx(evaluator["median_s"]
                                                               / figures["streaming"]["median_s"])
    assert figures["agreement_max_abs_difference"] < 1e-4  # NumPy and the evaluator computed the same thing


def test_bench_text_report_names_the_ratios():
    result = CliRunner().invoke(_app(), ["bench", "--pixels", "100", "--lights", "1", "--repeats", "1",
                                         "--numpy-repeats", "1"])
    assert result.exit_code == 0, result.output
    assert "numpy / evaluator" in result.output and "evaluator / streaming" in result.output


@pytest.mark.parametrize("name", ["pixels", "lights", "repeats"])
def test_bench_rejects_bad_sizes(name):
    with pytest.raises(UserError, match=name):
        run_benchmark(**{name: 0})
