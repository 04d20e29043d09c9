"""``phongvsphys bench``: the evaluator's speed against NumPy and the memory bound, and the
time of ``fit --all`` from an empty cache."""

from __future__ import annotations

import json
from typing import Optional

import typer

#: The goal of ``fit --all`` from an empty cache (the speed issue), in seconds.
FIT_GOAL_S = 30.0


def time_fit_all(variant: str | None = None, quick: bool = False) -> dict:
    """``fit --all`` as the CLI runs it (default settings, the image-space fit, every figure),
    from an empty cache, into a temporary folder that is removed afterwards.

    Parameters: ``variant`` (Mitsuba variant); ``quick`` as ``fit --all --quick``. Returns
    ``{"seconds", "cpu_s", "figures_cpu_s", "goal_s", "fits", "quick"}``: wall time; CPU time
    of this process and of the figure workers it started, and of those workers alone
    (``getrusage``: the fits and the image fit run here, the figures there; with ``quick`` here too).
    """
    import resource
    import tempfile
    import time
    from pathlib import Path

    from ..fitting import FitSettings
    from ..fitting.cache import FitCache
    from .fit import run_fit_all

    def cpu(who) -> float:
        usage = resource.getrusage(who)
        return usage.ru_utime + usage.ru_stime

    settings = FitSettings(iterations=20 if quick else 150, restarts=2 if quick else 3, learning_rate=0.05, seed=0,
                           grid=(8, 16, 32) if quick else (30, 60, 120), method="separable").validate()
    with tempfile.TemporaryDirectory(prefix="phongvsphys-bench-fit-") as folder:
        cache = FitCache(Path(folder) / "cache")  # empty: every fit runs
        started, own, workers = time.perf_counter(), cpu(resource.RUSAGE_SELF), cpu(resource.RUSAGE_CHILDREN)
        table = run_fit_all(Path(folder) / "fit", settings, quick, True, variant, echo=lambda *a, **k: None,
                            quiet=True, cache=cache)
        seconds = time.perf_counter() - started
        own, workers = cpu(resource.RUSAGE_SELF) - own, cpu(resource.RUSAGE_CHILDREN) - workers
    return {"seconds": seconds, "cpu_s": own + workers, "figures_cpu_s": workers, "goal_s": FIT_GOAL_S,
            "fits": len(table["rows"]), "quick": quick}


def register(app: typer.Typer) -> None:
    """Add the ``bench`` command to ``app``."""

    @app.command()
    def bench(
        pixels: int = typer.Option(1_000_000, "--pixels", min=1, max=2**26, help="Points shaded (default: 1 megapixel)."),
        lights: int = typer.Option(8, "--lights", min=1, max=64, help="Point lights."),
        repeats: int = typer.Option(5, "--repeats", min=1, max=1000, help="Timed Dr.Jit calls after the first (median reported)."),
        numpy_repeats: int = typer.Option(2, "--numpy-repeats", min=1, max=100, help="Timed NumPy runs (median reported)."),
        fit: bool = typer.Option(True, "--fit/--no-fit", help="Also time fit --all from an empty cache (tens of seconds)."),
        variant: Optional[str] = typer.Option(None, "--variant", help="Mitsuba variant (default: best available)."),
        json_output: bool = typer.Option(False, "--json", help="Print the figures as JSON."),
        budget: bool = typer.Option(False, "--budget/--no-budget", help="Also time the error budget at 256 px, 64 spp "
                                    "against its Mitsuba renders, on two scenes (minutes)."),
        report: bool = typer.Option(False, "--report/--no-report", help="Also time report --quick of one scene and "
                                    "the whole report at its default settings, twice each (minutes)."),
    ) -> None:
        """Time shade() (lecture convention) against plain NumPy and a streaming kernel, and fit --all; print the ratios."""
        from ..bench import format_report, run_benchmark

        figures = run_benchmark(pixels=pixels, lights=lights, repeats=repeats, numpy_repeats=numpy_repeats,
                                variant=variant)
        if fit:
            figures["fit_all"] = time_fit_all(variant)
        if budget:  # the budget ratio and peak memory (phongvsphys/bench_budget.py)
            from ..bench_budget import format_budget_report, run_budget_benchmark
            figures["budget"] = run_budget_benchmark()
        if report:  # the report's times (phongvsphys/bench_report.py)
            from ..bench_report import run_report_benchmark
            figures["report"] = run_report_benchmark()
        text = format_report(figures)
        if budget:
            text += "\n" + format_budget_report(figures["budget"])
        if report:
            from ..bench_report import format_report_benchmark
            text += "\n" + format_report_benchmark(figures["report"])
        typer.echo(json.dumps(figures, indent=2) if json_output else text)
