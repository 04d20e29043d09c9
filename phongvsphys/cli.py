"""The ``phongvsphys`` command line: ``report``, ``bench``, ``analyze``, ``fit``.

Each sub-command lives in :mod:`phongvsphys.commands` and registers itself on the Typer
app. Bad input (``ValueError``, which :class:`~phongvsphys.errors.UserError` is, or a
missing file) prints one line ``phongvsphys: error: ...`` and exits with status 2.
"""

from __future__ import annotations

import sys

import typer

from .commands import COMMAND_MODULES

app = typer.Typer(add_completion=False, no_args_is_help=True, pretty_exceptions_enable=False,
                  help="Where, and by how much, the empirical Phong model diverges from physically based rendering.")



@app.callback()
def _main_options() -> None:
    """Where, and by how much, the empirical Phong model diverges from physically based rendering."""


for _module in COMMAND_MODULES:
    _module.register(app)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the console script; returns the exit status.

    Typer reports usage errors itself (exit status 2); errors in the user's input that a
    command raises (``ValueError``, missing files) become one line on stderr, status 2.
    """
    try:
        app(args=argv, prog_name="phongvsphys")
    except SystemExit as exc:
        return exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
    except (ValueError, FileNotFoundError, IsADirectoryError, NotADirectoryError, PermissionError) as exc:
        message = " ".join(str(exc).split())  # one line, whatever the exception held
        print(f"phongvsphys: error: {message}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("phongvsphys: interrupted", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
