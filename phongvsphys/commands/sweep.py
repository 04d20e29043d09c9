"""``phongvsphys sweep``: the error budget over a sweep's points, locally or on Dask, and its atlas."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer


def register(app: typer.Typer) -> None:
    """Add the ``sweep`` command to ``app``."""

    @app.command()
    def sweep(
        spec: Path = typer.Argument(..., help="The sweep's spec (TOML), e.g. sweeps/gold_plastic.toml."),
        out: Path = typer.Option(..., "--out", "-o", help="Folder of the Parquet dataset and the atlas."),
        workers: Optional[int] = typer.Option(None, "--workers", min=0, max=1024,
                                              help="Local worker processes (default: one per core, one Dr.Jit "
                                                   "thread each; 0: run in this process)."),
        scheduler: Optional[str] = typer.Option(None, "--scheduler",
                                                help="Address of a Dask scheduler (tcp://HOST:8786) to run on."),
        variant: Optional[str] = typer.Option(None, "--variant",
                                              help="Mitsuba variant every worker sets (default: each worker's best, "
                                                   "cuda_ad_rgb on GPU workers)."),
        quick: bool = typer.Option(False, "--quick", help="Every point at 16 x 16 px, 4 spp (a smoke test)."),
        atlas: bool = typer.Option(True, "--atlas/--no-atlas", help="Draw the atlas when the points are done."),
        quiet: bool = typer.Option(False, "--quiet", help="No progress output."),
        wait_for_workers: float = typer.Option(120.0, "--wait-for-workers", min=0.0, max=1e6,
                                               help="Seconds to wait while the cluster has no worker, then stop "
                                                    "(stored points are kept)."),
        retry_failed: bool = typer.Option(False, "--retry-failed",
                                          help="Compute again the points stored as failed (e.g. by a run in a "
                                               "variant that could not render)."),
    ) -> None:
        """Run the error budget at every point of SPEC not yet in OUT (resumable), then draw the atlas."""
        import mitsuba as mi  # noqa: F401 - after phongvsphys (the CLI imported it): the variants' names

        from ..sweep import load_spec
        from ..backend import set_tool_variant
        from ..sweep.runner import check_variant, progress_printer, run_sweep
        from ..sweep.store import check_sweep_folder

        if variant is not None and variant not in mi.variants():
            raise ValueError(f"--variant {variant!r} is not one of this Mitsuba's variants: {', '.join(mi.variants())}")
        if scheduler is not None and workers is not None:
            raise ValueError("--workers applies to a local sweep; a --scheduler's cluster has its own workers")
        check_variant(variant)
        if scheduler is None:
            # As `report` does: the local workers run here, so the variant must work here (a
            # point in a variant that cannot render is stored as failed, not computed again).
            set_tool_variant(variant)
        parsed = load_spec(spec)
        check_sweep_folder(out)
        total = len(parsed.points(quick=quick))
        typer.echo(f"phongvsphys sweep: {parsed.title}: {total} point(s) -> {out}", err=True)
        if parsed.unbalanced:
            typer.echo(f"note: {parsed.unbalanced}", err=True)
        options = dict(workers=workers, scheduler=scheduler, variant=variant, quick=quick, retry_failed=retry_failed,
                       wait_for_workers=wait_for_workers, notice=lambda line: typer.echo(line, err=True))
        if quiet:
            result = run_sweep(parsed, out, **options)
        else:
            with progress_printer(total) as step:
                result = run_sweep(parsed, out, progress=step, **options)
        rate = f", {result.rate:.3f} points/s" if result.rate else ""
        typer.echo(f"{result.computed} computed ({result.failed} failed), {result.skipped} already stored, "
                   f"in {result.seconds:.1f} s{rate}", err=True)
        if atlas:
            from ..sweep import current_atlas, write_atlas

            # Drawn again only where a point was stored since, or the drawing code changed
            # (9 figures of the example sweep take 8-9 s, most of a warm `make report`).
            entry = current_atlas(out)
            kept = entry is not None
            entry = entry or write_atlas(out)
            typer.echo(f"atlas: {len(entry['figures'])} figure(s) in {Path(out) / 'atlas'}"
                       f"{' (up to date: no point stored since it was drawn)' if kept else ''}", err=True)
            for sentence in entry["sentences"]:
                typer.echo(f"  {sentence}", err=True)
