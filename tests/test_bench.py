"""`phongvsphys bench` at a tiny size: its JSON structure and the agreement of its two
implementations, not its speed."""

from __future__ import annotations

import dataclasses
import json
import math

import mitsuba as mi
import numpy as np
import pytest
import typer
from typer.testing import CliRunner

from phongvsphys.bench import cpu_description, make_inputs, numpy_lecture, run_benchmark
from phongvsphys.commands import bench as bench_command
from phongvsphys.errors import UserError
from phongvsphys.evaluator import shade


def _app():
    app = typer.Typer()
    bench_command.register(app)

    @app.callback()
    def main():  # a callback keeps "bench" a named sub-command even when it is the only one
        pass

    return app


#: The JSON's sections and their keys: the structure ``bench --json`` promises.
BENCH_KEYS = {
    "machine": {"platform", "processor", "python", "variant", "drjit_threads", "cpu"},
    "size": {"pixels", "lights", "convention", "repeats"},
    "evaluator": {"first_call_s", "compile_s", "compile_from_disk_cache", "median_s", "min_s",
                  "kernel_execution_median_s", "kernels_per_call", "recompiled_in_steady_state",
                  "peak_memory_mib", "operations_per_point", "operations_per_point_and_light"},
    "numpy": {"median_s", "min_s", "peak_traced_memory_mib"},
    "streaming": {"median_s", "min_s", "kernel_execution_median_s", "bytes", "bandwidth_gb_s", "peak_memory_mib"},
    "ratios": {"numpy_over_evaluator", "evaluator_over_streaming", "evaluator_over_streaming_kernel_only"},
    "goals": {"numpy_over_evaluator_at_least", "evaluator_over_streaming_at_most", "evaluator_median_at_most_s"},
    "agreement_max_abs_difference": None,
    "process_peak_rss_mib": {"after_drjit", "after_numpy"},
}

FLOAT32_UNIT_ROUNDOFF = 2.0 ** -24


def _shade_inputs(pixels, lights, shininess=None):
    """The benchmark's inputs as Dr.Jit arrays, and the NumPy baseline on them (optionally
    with another shininess in the baseline only)."""
    position, normal, eye, material, light_list = make_inputs(pixels, lights)
    baseline_material = material if shininess is None else dataclasses.replace(material, shininess=shininess)
    reference = numpy_lecture(position, normal, eye, baseline_material, light_list)
    shaded = shade(mi.Point3f(np.ascontiguousarray(position.T)), mi.Vector3f(np.ascontiguousarray(normal.T)),
                   eye, material, light_list, "lecture")
    return np.asarray(shaded).T, reference, material


def test_evaluator_agrees_with_the_numpy_baseline_to_float32_rounding():
    """Both compute the lecture's equation in float32. The cosine V.R carries an absolute
    rounding error of a few units u = 2^-24 per operation; raised to the power n it becomes
    n cos^(n-1) times that. So |evaluator - numpy| <= 16 (n + 1) u max|I|, and a material that
    differs by 1 in the exponent alone differs by far more (the bound detects real changes)."""
    shaded, reference, material = _shade_inputs(2000, 3)
    bound = 16.0 * (material.shininess + 1.0) * FLOAT32_UNIT_ROUNDOFF * np.abs(reference).max()
    assert np.abs(reference).max() > 0.1 and np.all(np.isfinite(shaded))
    assert np.abs(shaded - reference).max() < bound
    _, other, _ = _shade_inputs(2000, 3, shininess=material.shininess + 1.0)
    assert np.abs(shaded - other).max() > 100.0 * bound


def test_bench_json_structure_at_a_tiny_size():
    """The JSON has the promised sections and keys, finite non-negative figures, and its
    agreement figure is the evaluator-NumPy difference on the same inputs (speed is the
    benchmark's business, not this test's)."""
    result = CliRunner().invoke(_app(), ["bench", "--pixels", "300", "--lights", "2", "--repeats", "2",
                                         "--numpy-repeats", "1", "--no-fit", "--json"])
    assert result.exit_code == 0, result.output
    figures = json.loads(result.output)
    assert set(figures) == set(BENCH_KEYS)
    for section, keys in BENCH_KEYS.items():
        if keys is not None:
            assert set(figures[section]) == keys, section
    assert figures["size"] == {"pixels": 300, "lights": 2, "convention": "lecture", "repeats": 2}
    numbers = [value for section in ("evaluator", "numpy", "streaming", "ratios", "process_peak_rss_mib")
               for value in figures[section].values() if not isinstance(value, bool)]
    assert all(isinstance(v, (int, float)) and math.isfinite(v) and v >= 0.0 for v in numbers)
    evaluator = figures["evaluator"]
    assert isinstance(evaluator["compile_from_disk_cache"], bool)
    # One fused kernel per call, reused from the cache in the steady state.
    assert evaluator["kernels_per_call"] >= 1 and evaluator["recompiled_in_steady_state"] is False
    assert figures["streaming"]["bytes"] == 300 * 4 * (6 + 3)  # float32: position + normal in, RGB out
    # The kernel's operations grow with the lights: each adds its own terms.
    assert evaluator["operations_per_point"] > 0
    assert evaluator["operations_per_point_and_light"] == pytest.approx(evaluator["operations_per_point"] / 2)
    shaded, reference, _ = _shade_inputs(300, 2)
    assert figures["agreement_max_abs_difference"] == pytest.approx(float(np.abs(shaded - reference).max()),
                                                                    rel=1e-6, abs=1e-12)


#: Two processors of /proc/cpuinfo as Linux writes it (fields abridged): a Zen 3 EPYC as this
#: repository's VM reports it (AVX2, no AVX-512) and an ARM core (``Features``, no model name).
ZEN3 = ("processor\t: 0\nvendor_id\t: AuthenticAMD\ncpu family\t: 25\nmodel\t\t: 1\nmodel name\t: AMD EPYC\n"
        "flags\t\t: fpu sse4_1 sse4_2 avx fma avx2 bmi2\n\nprocessor\t: 1\nmodel name\t: AMD EPYC\n"
        "flags\t\t: fpu sse4_1 sse4_2 avx fma avx2 bmi2\n")
SKYLAKE_SP = "processor\t: 0\nmodel name\t: Intel(R) Xeon(R) Gold 6148\nflags\t\t: avx avx2 avx512f avx512dq\n"
ARM = "processor\t: 0\nBogoMIPS\t: 50.00\nFeatures\t: fp asimd evtstrm aes crc32\n"


def test_the_benchmark_names_the_processor_and_its_widest_vectors():
    """Dr.Jit's kernels are as wide as the host's vectors: a figure of an AVX-512 host is not
    one of an AVX2 host, so the benchmark says which it ran on."""
    assert cpu_description(ZEN3) == {"model": "AMD EPYC", "simd": "avx2"}
    assert cpu_description(SKYLAKE_SP) == {"model": "Intel(R) Xeon(R) Gold 6148", "simd": "avx512f"}
    assert cpu_description(ARM) == {"model": None, "simd": "asimd"}
    assert cpu_description("") == {"model": None, "simd": None}


def test_bench_text_report_names_the_ratios():
    result = CliRunner().invoke(_app(), ["bench", "--pixels", "100", "--lights", "1", "--repeats", "1",
                                         "--numpy-repeats", "1", "--no-fit"])
    assert result.exit_code == 0, result.output
    assert "numpy / evaluator" in result.output and "evaluator / streaming" in result.output
    assert "operations per point" in result.output and "fit --all" not in result.output


@pytest.mark.slow
def test_fit_timing_runs_every_fit_from_an_empty_cache(tmp_path, monkeypatch):
    """``bench`` times ``fit --all`` (here ``--quick``, on three of its targets: the whole table
    is tests/test_cli_analysis.py's) from an empty cache: every fit runs (none is read from the
    user's cache, which stays untouched), and nothing is left behind."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "user-cache"))
    monkeypatch.chdir(tmp_path)
    from phongvsphys.commands import fit as fit_command

    monkeypatch.setattr(fit_command, "ALL_TARGETS", fit_command.ALL_TARGETS[:3])

    calls = []
    original = fit_command._fit_one_uncached
    monkeypatch.setattr(fit_command, "_fit_one_uncached", lambda *a, **k: calls.append(1) or original(*a, **k))
    timing = bench_command.time_fit_all(quick=True)
    assert timing["fits"] == len(calls) == 2 * len(fit_command.ALL_TARGETS)
    assert timing["seconds"] > 0.0 and timing["cpu_s"] >= timing["figures_cpu_s"] >= 0.0 and timing["goal_s"] == 30.0 and timing["quick"]
    # Neither the user's fit cache nor an output folder was written (matplotlib keeps its font list there).
    assert [p.name for p in tmp_path.iterdir()] in ([], ["user-cache"])
    assert not (tmp_path / "user-cache" / "phongvsphys" / "fits").exists()


@pytest.mark.parametrize("name", ["pixels", "lights", "repeats"])
def test_bench_rejects_bad_sizes(name):
    with pytest.raises(UserError, match=name):
        run_benchmark(**{name: 0})


def test_numpy_memory_is_traced_in_a_process_of_its_own(monkeypatch):
    """tracemalloc in the benchmark's process crashed it (CPython 3.11: drjit's thread that
    releases mapped NumPy arrays allocated its thread state while tracing was on, and got the
    GIL after tracing stopped): the benchmark must never trace here, and the peak it reports
    is the NumPy baseline's, measured elsewhere on the same inputs."""
    from phongvsphys import bench

    def refuse(*args, **kwargs):
        raise AssertionError("tracemalloc started in the benchmark's own process")
    monkeypatch.setattr(bench.tracemalloc, "start", refuse)
    figures = run_benchmark(pixels=20000, lights=2, repeats=1, numpy_repeats=1)
    # The baseline's float32 (N, 3) temporaries: several arrays of 20000 x 12 bytes at a time.
    peak = figures["numpy"]["peak_traced_memory_mib"]
    assert 2 * 20000 * 12 / bench.MIB < peak < 200 * 20000 * 12 / bench.MIB, peak
    assert bench.traced_numpy_peak_mib(40000, 2, 0) > 1.5 * peak  # it grows with the inputs
