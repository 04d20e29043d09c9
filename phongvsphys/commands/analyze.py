"""``phongvsphys analyze BSDF [BSDF ...]``: BRDF-level views of Mitsuba BSDFs, overlaid.

Each BSDF argument uses the syntax of :mod:`phongvsphys.bsdf_spec` (an inline form such as
``roughconductor:distribution=ggx,alpha=0.1,material=Au`` or a path to an XML file).
Writes, under ``--out`` (default ``reports/analyze``): the figures of
:func:`phongvsphys.plots.plot_analyses` (PNG + SVG), one ``NN_LABEL.npz`` of arrays per
BSDF, and ``summary.json`` (albedo and reciprocity figures per BSDF, and the key of its
inputs: a rerun with the same inputs leaves the folder as it is).
"""

from __future__ import annotations

import json
import re
import time
from pathlib import Path
from typing import List, Optional

import typer

from ..errors import UserError
from ..output import check_output_folder, staged_folder, write_json_strict
from ..progress import progress


def slug(text: str) -> str:
    """A file-name-safe version of ``text`` (letters, digits, ``._-``)."""
    return re.sub(r"[^A-Za-z0-9._-]+", "_", text).strip("_")[:80] or "bsdf"


def _inputs_key(parsed, quick: bool, samples: int | None, seed: int) -> str:
    """The key of an ``analyze`` output: each BSDF (with an XML file's content), the sizes, the
    seed, and the code and versions that compute and draw it (as the fit cache keys a fit)."""
    from ..fitting.cache import target_fingerprint
    from ..versions import inputs_key, source_hash

    return inputs_key(source_hash("phongvsphys.commands.analyze"), bsdfs=[target_fingerprint(spec) for spec in parsed],
                      quick=quick, samples=samples, seed=seed)


def _up_to_date(out: Path, key: str) -> dict | None:
    """The summary under ``out`` if it was written for ``key`` and every file it lists is there."""
    try:
        summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(summary, dict) or summary.get("inputs_key") != key or not isinstance(summary.get("files"), list):
        return None
    return summary if all(isinstance(n, str) and (out / n).is_file() for n in summary["files"]) else None


def run_analyze(specs: list[str], out: Path, quick: bool = False, samples: int | None = None,
                seed: int = 0, variant: str | None = None, echo=print, quiet: bool = False,
                cache: bool = True) -> dict:
    """Analyse the BSDFs named by ``specs`` and write figures and data under ``out``.

    Parameters: ``specs`` BSDF arguments; ``out`` output folder; ``quick`` tiny sizes;
    ``samples`` MC samples per albedo angle (overrides the size preset); ``seed``;
    ``variant`` Mitsuba variant (default: :func:`phongvsphys.set_variant`'s choice);
    ``echo`` where result lines go; ``quiet`` no progress on stderr (a bar on a terminal, else
    one line per BSDF); ``cache``: an ``out`` written for the same inputs (the BSDFs, sizes,
    seed, code and versions: ``summary.json``'s ``inputs_key``), with every file it lists, is
    left as it is (``False``: analyse again). Returns the summary dictionary.
    """
    import phongvsphys
    from .. import bsdf_spec

    if not specs:
        raise UserError("analyze: give at least one BSDF (e.g. 'diffuse:reflectance=0.5')")
    if samples is not None and samples < 2:
        raise UserError(f"analyze: '--samples' must be >= 2, got {samples}")
    parsed = [bsdf_spec.parse_bsdf_spec(s) for s in specs]  # all syntax errors before any work
    phongvsphys.backend.set_tool_variant(variant)
    import numpy as np

    from .. import analysis, plots

    sizes = analysis.AnalysisSizes.tiny() if quick else analysis.AnalysisSizes()
    if samples is not None:
        sizes.albedo_samples = int(samples)
    out = check_output_folder(out, "analyze")
    key = _inputs_key(parsed, quick, samples, seed)
    previous = _up_to_date(out, key) if cache else None
    if previous is not None:
        echo(f"{out} is up to date (same BSDFs, sizes, seed and code): nothing to do (--no-cache analyses again)")
        return previous
    started = time.perf_counter()
    results = []
    with staged_folder(out, "analyze") as staging:  # a failed run leaves `out` as it was
        with progress(len(parsed) + 1, "analyze", quiet) as step:
            for index, spec in enumerate(parsed):
                result = analysis.analyze_bsdf(spec.load(), spec.label, sizes, seed)
                np.savez_compressed(staging / f"{index:02d}_{slug(spec.label)}.npz",
                                    **analysis.analysis_to_arrays(result))
                results.append(result)
                step(spec.label)
            curves = analysis.intensity_curves()
            figures = [out / p.relative_to(staging) for p in plots.plot_analyses(results, curves, staging)]
            step("figures")
        summary = {"bsdfs": [dict(analysis.analysis_summary(r), spec=s.text) for r, s in zip(results, parsed)],
                   "figures": [str(p) for p in figures], "seconds": time.perf_counter() - started,
                   "inputs_key": key,
                   "files": sorted(str(p.relative_to(staging)) for p in staging.rglob("*") if p.is_file())}
        write_json_strict(staging / "summary.json", summary)
    for r in results:
        a = r.albedo
        echo(f"{r.label}: albedo at theta_i = {a.theta_i_deg[0]:g}/{a.theta_i_deg[len(a.theta_i_deg) // 2]:g}/"
             f"{a.theta_i_deg[-1]:g} deg = " + "/".join(f"{v:.3f}" for v in
                                                      a.albedo[[0, len(a.theta_i_deg) // 2, -1]].mean(axis=1))
             + f" (MC s.e. <= {a.stderr.mean(axis=1).max():.1e}), reciprocity max rel. error "
             f"{r.reciprocity.max_error:.1e}")
    echo(f"wrote {len(figures)} figure files and {len(results)} data files under {out}")
    return summary


def register(app: typer.Typer) -> None:
    """Add the ``analyze`` command to ``app``."""

    @app.command()
    def analyze(
        bsdfs: List[str] = typer.Argument(..., metavar="BSDF...",
                                          help="BSDFs: inline 'TYPE:KEY=VALUE,...' (e.g. roughconductor:alpha=0.1,"
                                               "material=Au) or PATH.xml[#ID]."),
        out: Path = typer.Option(Path("reports/analyze"), "--out", help="Output folder."),
        quick: bool = typer.Option(False, "--quick", help="Tiny sizes (seconds; for tests and a first look)."),
        samples: Optional[int] = typer.Option(None, "--samples", min=2, max=2**24, help="MC samples per albedo angle."),
        seed: int = typer.Option(0, "--seed", min=0, max=2**32 - 1, help="Seed of the Monte Carlo estimates."),
        variant: Optional[str] = typer.Option(None, "--variant", help="Mitsuba variant (default: best available)."),
        quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress on stderr."),
        no_cache: bool = typer.Option(False, "--no-cache", help="Analyse again even if --out is up to date."),
    ) -> None:
        """Lobes, albedo, reciprocity, image slice, lit sphere of BSDFs, overlaid (figures + data)."""
        run_analyze(list(bsdfs), out, quick, samples, seed, variant, echo=typer.echo, quiet=quiet, cache=not no_cache)
