"""``phongvsphys bench``: the evaluator's speed against NumPy and the memory bound."""

from __future__ import annotations

import json
from typing import Optional

import typer


def register(app: typer.Typer) -> None:
    """Add the ``bench`` command to ``app``."""

    @app.command()
    def bench(
        pixels: int = typer.Option(1_000_000, "--pixels", min=1, max=2**26, help="Points shaded (default: 1 megapixel)."),
        lights: int = typer.Option(8, "--lights", min=1, max=64, help="Point lights."),
        repeats: int = typer.Option(5, "--repeats", min=1, max=1000, help="Timed Dr.Jit calls after the first (median reported)."),
        numpy_repeats: int = typer.Option(2, "--numpy-repeats", min=1, max=100, help="Timed NumPy runs (median reported)."),
        variant: Optional[str] = typer.Option(None, "--variant", help="Mitsuba variant (default: best available)."),
        json_output: bool = typer.Option(False, "--json", help="Print the figures as JSON."),
        budget: bool = typer.Option(False, "--budget/--no-budget", help="Also time the error budget at 256 px, 64 spp "
                                    "against its Mitsuba renders, on two scenes (minutes)."),
    ) -> None:
        """Time shade() (lecture convention) against plain NumPy and a streaming kernel; print the ratios."""
        from ..bench import format_report, run_benchmark

        figures = run_benchmark(pixels=pixels, lights=lights, repeats=repeats, numpy_repeats=numpy_repeats,
                                variant=variant)
        if budget:  # issue 16's budget ratio and peak memory (phongvsphys/bench_budget.py)
            from ..bench_budget import format_budget_report, run_budget_benchmark
            figures["budget"] = run_budget_benchmark()
        typer.echo(json.dumps(figures, indent=2) if json_output else format_report(figures) + (
            "\n" + format_budget_report(figures["budget"]) if budget else ""))
