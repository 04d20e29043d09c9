"""The ``phongvsphys`` command line: ``report``, ``bench``, ``analyze``, ``fit``, ``scenes``, ``doctor``, ``upgrade``,
``import``, ``convert``, ``verify``.

Each sub-command lives in :mod:`phongvsphys.commands` and registers itself on the Typer
app. Bad input (``ValueError``, which :class:`~phongvsphys.errors.UserError` is, or a
missing file) prints one line ``phongvsphys: error: ...`` and exits with status 2.
"""

from __future__ import annotations

import os
import sys
import warnings

# NumPy's OpenBLAS threads busy-wait after each call. The tool's BLAS work is 3 x 3 colour
# matrices; on cores that Dr.Jit's kernels keep busy, the waiting threads take their time
# (3-4.5 s of CPU per four report scenes on 2 cores). Read when NumPy loads, so set before any
# command imports it (the report's helper process inherits it); a value of the user's is kept.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import typer  # noqa: E402

from .commands import COMMAND_MODULES  # noqa: E402
from .errors import MAX_ERROR_CHARS, interrupt_in, one_line  # noqa: F401,E402  (MAX_ERROR_CHARS: re-exported)
from .versions import version_line  # noqa: E402

#: ``-h`` as well as ``--help``, on the app and (inherited through the context) every command.
CONTEXT_SETTINGS = {"help_option_names": ["-h", "--help"]}

# Bare ``phongvsphys`` is handled by the callback (help, exit 0), not by Typer's
# ``no_args_is_help``, which reports the help as a usage error with an empty message.
app = typer.Typer(add_completion=False, no_args_is_help=False, invoke_without_command=True,
                  pretty_exceptions_enable=False, context_settings=CONTEXT_SETTINGS,
                  help="Where, and by how much, the empirical Phong model diverges from physically based rendering.")


def _print_version(value: bool) -> None:
    """The eager ``--version`` option's callback: print :func:`version_line` and exit 0 when ``value``."""
    if value:
        typer.echo(version_line())
        raise typer.Exit(0)


@app.callback()
def _main_options(
    ctx: typer.Context,
    version: bool = typer.Option(False, "--version", is_eager=True, callback=_print_version,
                                 help="Print the versions of phongvsphys, mitsuba and drjit, and exit."),
) -> None:
    """Where, and by how much, the empirical Phong model diverges from physically based rendering.

    ``ctx``: Typer's context (no sub-command: print the help, exit 0); ``version``: --version.
    """
    if ctx.invoked_subcommand is None:
        typer.echo(ctx.get_help())
        raise typer.Exit(0)


for _module in COMMAND_MODULES:
    _module.register(app)




_one_line = one_line  # earlier names of errors.one_line and errors.interrupt_in
_interrupt_in = interrupt_in


def main(argv: list[str] | None = None) -> int:
    """Entry point of the console script; returns the exit status.

    Usage errors (unknown option, value out of range) and errors in the user's input that
    a command raises (``ValueError``, file errors) print one line on stderr, status 2.
    Ctrl-C prints ``phongvsphys: interrupted``, status 130; SIGTERM prints
    ``phongvsphys: terminated``, status 143 (128 + 15, what a shell reports); either way
    no traceback, and nothing half-written is left behind.
    """
    from typer.exceptions import Abort, Exit, TyperException

    from .errors import Terminated
    from .errors import terminate_as_interrupt

    def interrupted(terminated: bool) -> int:
        print(f"phongvsphys: {'terminated' if terminated else 'interrupted'}", file=sys.stderr)
        return 143 if terminated else 130

    def one_line_warning(message, category, filename, lineno, file=None, line=None):
        # A user reads "phongvsphys: warning: ...", not a library's file, line and source line.
        text = one_line(str(message))
        print(text if text.startswith("phongvsphys: ") and "warning" in text[:30]
              else f"phongvsphys: warning: {text.removeprefix('phongvsphys: ')}", file=sys.stderr)

    try:
        with terminate_as_interrupt() as signals, warnings.catch_warnings():
            warnings.showwarning = one_line_warning
            # Dask's client, torn down by Ctrl-C mid-call, leaves coroutines unawaited; Python
            # warns at garbage collection. It says nothing about the user's work.
            warnings.filterwarnings("ignore", message="coroutine .* was never awaited", category=RuntimeWarning)
            status = app(args=argv, prog_name="phongvsphys", standalone_mode=False)
    except BaseException as exc:  # noqa: B036 - every path below either returns a status or re-raises
        interrupt = interrupt_in(exc) or (exc if isinstance(exc, Abort) else None)
        if interrupt is not None:
            return interrupted(isinstance(interrupt, Terminated))
        if isinstance(exc, Exit):
            return int(exc.exit_code)
        if isinstance(exc, SystemExit):
            return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
        if isinstance(exc, TyperException):  # usage errors: bad option values, unknown commands
            print(f"phongvsphys: error: {one_line(exc.format_message())} (see 'phongvsphys --help')",
                  file=sys.stderr)
            return int(getattr(exc, "exit_code", 2) or 2)
        if isinstance(exc, (ValueError, OSError)):
            print(f"phongvsphys: error: {one_line(str(exc))}", file=sys.stderr)
            return 2
        if isinstance(exc, MemoryError):
            detail = f" ({one_line(str(exc))})" if str(exc) else ""
            print(f"phongvsphys: error: out of memory{detail}: try smaller inputs (--size, --spp, --pixels, or a sweep of fewer points)",
                  file=sys.stderr)
            return 2
        raise  # anything else is a bug: keep its traceback
    # Typer (standalone_mode=False) turns a KeyboardInterrupt into the returned status 130.
    if status == 130 or signals.received is not None:
        return interrupted(signals.received is not None)
    return status if isinstance(status, int) else 0


if __name__ == "__main__":
    sys.exit(main())
