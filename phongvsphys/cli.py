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
    """Entry point of the console script; returns the exit status."""
    try:
        status = app(args=argv, standalone_mode=False)
    except (ValueError, FileNotFoundError, IsADirectoryError, NotADirectoryError, PermissionError) as exc:
        print(f"phongvsphys: error: {exc}", file=sys.stderr)
        return 2
    except SystemExit as exc:  # typer/click usage errors already printed their message
        return int(exc.code or 0)
    except KeyboardInterrupt:
        print("phongvsphys: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # click's own usage errors in standalone_mode=False
        import click
        if isinstance(exc, click.exceptions.ClickException):
            exc.show()
            return exc.exit_code
        if isinstance(exc, click.exceptions.Abort):
            return 1
        raise
    return status if isinstance(status, int) else 0


if __name__ == "__main__":
    sys.exit(main())
