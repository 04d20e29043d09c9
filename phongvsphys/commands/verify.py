"""``phongvsphys verify SPEC [SPEC ...]``: the BSDF test bench (:func:`phongvsphys.verify.verify`).

Each SPEC is the CLI's BSDF syntax (``TYPE:KEY=VALUE,...`` for any registered plugin, or
``PATH.xml[#ID]``; see :mod:`phongvsphys.verify.specs`). ``--plugin FILE.py`` runs a Python
file first, in the chosen variant, so that its ``mi.register_bsdf`` calls make the user's
BSDFs known. Prints a table (or, with ``--json``, strict JSON) on stdout; with ``-o DIR``
also writes the HTML page of :mod:`phongvsphys.verify.page`. Exit status: 0 when every check
of every BSDF passes, 1 when one fails, 2 on bad input (one line, no traceback).
"""

from __future__ import annotations

import runpy
from pathlib import Path
from typing import List, Optional

import typer

from ..errors import UserError, exception_line, interrupt_in, not_a_file


def load_plugins(paths: list[Path]) -> None:
    """Run each Python file of ``paths`` (a user's ``mi.register_bsdf`` calls); a one-line
    :class:`UserError` if one is missing or raises."""
    for path in paths:
        problem = not_a_file(str(path))
        if problem:
            raise UserError(f"--plugin {str(path)!r}: {problem}")
        try:
            runpy.run_path(str(path), run_name="phongvsphys_verify_plugin")
        except BaseException as exc:  # noqa: B036 - an interrupt is re-raised, anything else is the user's bug
            if interrupt_in(exc) is not None or isinstance(exc, KeyboardInterrupt):
                raise
            raise UserError(f"--plugin {str(path)!r} raised {type(exc).__name__}: {exception_line(exc)}") from None


def _figure(check) -> str:
    if check.figure is None:
        return "-"
    return f"{check.figure:.4g} {check.sense} {check.threshold:.4g}" if check.threshold is not None else f"{check.figure:.4g}"


def table_lines(verifications) -> list[str]:
    """The terminal table: per BSDF a heading line, then one line per check."""
    lines = []
    for v in verifications:
        lines.append(f"{v.label}: {'passed every check' if v.passed else 'FAILED'} ({v.seconds:.1f} s)")
        for c in v.checks.values():
            lines.append(f"  {c.name:<14} {c.status:<4}  {_figure(c):<24} {c.detail}")
    passed = sum(v.passed for v in verifications)
    lines.append(f"{passed} of {len(verifications)} BSDF(s) passed every check")
    return lines


def run_verify(specs: list[str], plugins: list[Path] | None = None, quick: bool = False, as_json: bool = False,
               out: Path | None = None, seed: int = 0, variant: str | None = None, echo=print,
               quiet: bool = False) -> int:
    """Verify the BSDFs named by ``specs``; return the exit status (0 all pass, 1 a check fails).

    Parameters: ``specs`` BSDF arguments; ``plugins`` Python files to run first; ``quick``
    small sizes; ``as_json`` print JSON instead of the table; ``out`` folder of the HTML page
    (``None``: none); ``seed`` of the random queries; ``variant`` Mitsuba variant (default: the
    tools' choice); ``echo`` where stdout lines go; ``quiet`` no progress on stderr. Bad input
    raises :class:`UserError` before any check runs.
    """
    import phongvsphys

    if not specs:
        raise UserError("verify: give at least one BSDF (e.g. 'roughconductor:alpha=0.2' or 'phong')")
    from ..verify import specs as spec_syntax

    parsed = [spec_syntax.parse_spec(s) for s in specs]  # every syntax error before any work
    if out is not None:
        from ..output import check_output_folder
        out = check_output_folder(out, "verify")
    phongvsphys.backend.set_tool_variant(variant)
    load_plugins(list(plugins or []))
    loaded = [spec_syntax.load_spec(s) for s in parsed]  # every load error before any work

    from ..output import dumps_strict, staged_folder
    from ..progress import progress
    from ..verify import CHECK_NAMES, verify

    results = []
    with progress(len(parsed) * len(CHECK_NAMES), "verify", quiet) as step:
        for spec, bsdf in zip(parsed, loaded):
            pending = []

            def started(name, pending=pending, label=spec.label):
                if pending:
                    step(f"{label}: {pending.pop()}")
                pending.append(name)

            results.append(verify(bsdf, quick=quick, label=spec.label, seed=seed, progress=started))
            if pending:
                step(f"{spec.label}: {pending.pop()}")
    if out is not None:
        from ..verify.page import write_page
        with staged_folder(out, "verify") as staging:
            write_page(results, staging, seed, quick)
    if as_json:
        echo(dumps_strict({"bsdfs": [dict(v.summary(), spec=s.text) for v, s in zip(results, parsed)],
                           "passed": all(v.passed for v in results)}))
    else:
        for line in table_lines(results):
            echo(line)
        if out is not None:
            echo(f"wrote {out / 'index.html'}")
    return 0 if all(v.passed for v in results) else 1


def register(app: typer.Typer) -> None:
    """Add the ``verify`` command to ``app``."""

    @app.command()
    def verify(
        bsdfs: List[str] = typer.Argument(..., metavar="SPEC...",
                                          help="BSDFs: 'TYPE:KEY=VALUE,...' (any registered plugin, e.g. "
                                               "principled:roughness=0.3) or PATH.xml[#ID]."),
        plugin: List[Path] = typer.Option([], "--plugin", metavar="FILE.py",
                                          help="Python file that registers BSDFs (mi.register_bsdf); repeatable."),
        quick: bool = typer.Option(False, "--quick", help="Small sizes: seconds per BSDF (fewer samples)."),
        as_json: bool = typer.Option(False, "--json", help="Print the results as JSON instead of the table."),
        out: Optional[Path] = typer.Option(None, "-o", "--out", metavar="DIR",
                                           help="Also write an HTML page with the figures into DIR."),
        seed: int = typer.Option(0, "--seed", min=0, max=2**31 - 1, help="Seed of the random queries."),
        variant: Optional[str] = typer.Option(None, "--variant", help="Mitsuba variant (default: best available)."),
        quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress on stderr."),
    ) -> None:
        """Test bench of BSDFs: chi-square, sample weights, reciprocity, energy, NaN scan, gradients, flags."""
        status = run_verify(list(bsdfs), list(plugin), quick, as_json, out, seed, variant, echo=typer.echo,
                            quiet=quiet)
        raise typer.Exit(status)
