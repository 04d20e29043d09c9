"""Progress of the long commands (``analyze``, ``fit``, ``report``, ``sweep``), on stderr.

A rich progress bar when stderr is a terminal; otherwise (a pipe, a log file, ``make``)
one line per finished item, so that logs stay readable; nothing with ``quiet``.
"""

from __future__ import annotations

import contextlib
import sys
import time


@contextlib.contextmanager
def progress(total: int, description: str, quiet: bool = False, stream=None, elapsed: bool = True):
    """Yield ``step(label, completed=None)``, to be called once per finished item of ``total``.

    Parameters: ``total`` number of items; ``description`` what is being done (``"fit"``);
    ``quiet`` show nothing; ``stream`` where to write (default ``sys.stderr``, read at call
    time so that test captures see it); ``elapsed`` end each line with the seconds since the
    start. ``step``'s ``completed``: how many items are done in all (a resumed run starts
    beyond 0); default one more than before.
    """
    stream = sys.stderr if stream is None else stream
    if quiet:
        yield lambda label, completed=None: None
        return
    if stream.isatty():
        from rich.console import Console
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

        with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                      TextColumn("{task.fields[label]}"), console=Console(file=stream), transient=True) as bar:
            task = bar.add_task(description, total=total, label="")

            def advance(label: str, completed: int | None = None) -> None:
                if completed is None:
                    bar.update(task, advance=1, label=label)
                else:
                    bar.update(task, completed=completed, label=label)
            yield advance
        return
    started = time.perf_counter()
    done = 0

    def step(label: str, completed: int | None = None) -> None:
        nonlocal done
        done = done + 1 if completed is None else completed
        seconds = f" ({time.perf_counter() - started:.1f} s)" if elapsed else ""
        print(f"{description} {done}/{total}: {label}{seconds}", file=stream, flush=True)

    yield step
