"""The exception types of bad input and failed writes; the CLI turns each into a one-line error, exit 2."""

from __future__ import annotations

import contextlib
import errno
import os
import re
import signal
import threading

#: Longest error line the tools print (a 100 KB BSDF spec in a message is cut).
MAX_ERROR_CHARS = 500


def one_line(message: str) -> str:
    """``message`` on one line of at most :data:`MAX_ERROR_CHARS` characters. Mitsuba wraps an
    exception raised inside a Python plugin in its own, traceback included: keep Mitsuba's
    context and the final exception line only."""
    if "Traceback (most recent call last)" in message:
        head, _, tail = message.partition("Traceback (most recent call last)")
        last = [line for line in tail.strip().splitlines() if line.strip()][-1:]
        message = head.rstrip(" :") + (": " + last[0].strip() if last else "")
    message = " ".join(message.split())
    if len(message) > MAX_ERROR_CHARS:
        cut = len(message) - MAX_ERROR_CHARS
        message = f"{message[:MAX_ERROR_CHARS]}... ({cut} characters cut)"
    return message


def interrupt_in(exc: BaseException) -> KeyboardInterrupt | None:
    """The Ctrl-C / SIGTERM behind ``exc``, if any. An interrupt raised in Python code that
    drjit or Mitsuba called (``mi.render`` runs inside ``dr.custom``) reaches us as a
    ``RuntimeError`` whose ``__cause__`` (or ``__context__``) is the ``KeyboardInterrupt``."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return exc
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return None


class UserError(ValueError):
    """Bad input from the user (a file, a parameter, a BSDF spec): the message says what is wrong."""


class VariantUnavailableError(UserError, RuntimeError):
    """The requested Mitsuba variant cannot run here (no working libLLVM, no GPU), or a tool
    needs another kind of variant than the active one. Both a ``ValueError`` (bad input, for
    the CLI) and a ``RuntimeError`` (what callers of ``set_variant`` may already catch)."""


class Terminated(KeyboardInterrupt):
    """SIGTERM, raised as an interrupt (see :func:`terminate_as_interrupt`) so
    that a terminated run cleans up exactly like one stopped with Ctrl-C; the CLI exits 143."""


class WriteError(OSError):
    """Writing an output failed (a full disk, an exceeded quota, an I/O error): the run stops
    and the previous output is kept. ``errno`` is the cause's (or ``None``); the message says
    what could not be written and why, on one line."""

    def __init__(self, code: int | None, message: str):
        super().__init__(code, message)

    def __str__(self) -> str:
        return self.strerror


def not_a_file(path, what: str = "file") -> str | None:
    """Why the input ``path`` cannot be read as a file, or ``None`` if it is a regular file (or
    a link to one): ``"no such WHAT: PATH"``, ``"WHAT PATH is a folder, not a file"`` or
    ``"WHAT PATH is not a regular file (a device, pipe or socket)"``. ``what`` names the
    input (``"scene file"``). Checked before reading: a pipe would block, a device never end."""
    import os

    if os.path.isfile(path):
        return None
    if os.path.isdir(path):
        return f"{what} {path} is a folder, not a file"
    if os.path.exists(path):
        return f"{what} {path} is not a regular file (a device, pipe or socket)"
    return f"no such {what}: {path}"



class SignalRecord:
    """What :func:`terminate_as_interrupt` saw: ``received`` is ``signal.SIGTERM`` once one arrived."""

    received: int | None = None


@contextlib.contextmanager
def terminate_as_interrupt():
    """While inside, SIGTERM raises :class:`~phongvsphys.errors.Terminated` (a
    ``KeyboardInterrupt``), so ``finally`` blocks clean up exactly as after Ctrl-C. Yields a
    :class:`SignalRecord` (callers whose interrupts are swallowed by a library, as Typer
    turns them into exit status 130, can still tell that it was SIGTERM). Only in the main
    thread, and only where SIGTERM still has its default action."""
    record = SignalRecord()
    if threading.current_thread() is not threading.main_thread() or \
            signal.getsignal(signal.SIGTERM) is not signal.SIG_DFL:
        yield record
        return

    def raise_terminated(signum, frame):
        record.received = signum
        raise Terminated()

    signal.signal(signal.SIGTERM, raise_terminated)
    try:
        yield record
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)


#: ``errno`` values that mean no more can be written at all: the disk (or the user's quota) is full.
_FULL = frozenset(c for c in (errno.ENOSPC, getattr(errno, "EDQUOT", None)) if c is not None)
# Mitsuba's FileStream says why a write failed in words (``strerror``), not as an ``errno``.
_MITSUBA_WRITE = re.compile(r"\[FileStream\].*I/O error while attempting to write \d+ bytes: (.+?)\s*$", re.S)
_ERRNO_OF = {os.strerror(code): code for code in errno.errorcode}


def write_error(exc: BaseException, out, full_only: bool = False) -> WriteError | None:
    """``exc`` as a :class:`WriteError` naming ``out`` if it is a failed
    write, else ``None``.

    Parameters: ``exc``: what writing raised (an ``OSError``, or the ``RuntimeError`` of
    Mitsuba's ``FileStream``); ``out``: the output (folder or file) that could not be
    written, named in the message; ``full_only``: only a full disk or quota counts (where
    ``exc`` may also come from reading).
    """
    if isinstance(exc, WriteError):
        return exc
    if isinstance(exc, OSError):
        code, reason = exc.errno, exc.strerror or str(exc)
    elif isinstance(exc, RuntimeError) and (match := _MITSUBA_WRITE.search(str(exc))):
        reason = match.group(1)
        code = _ERRNO_OF.get(reason)
    else:
        return None
    if full_only and code not in _FULL:
        return None
    what = {errno.ENOSPC: "the disk is full"}.get(code, "the disk quota is exceeded" if code in _FULL else "")
    kept = f"the previous {out} is kept as it was" if os.path.lexists(out) else "nothing was written"
    return WriteError(code, f"cannot write {out}: {what + ' (' + reason + ')' if what else reason}; {kept}")


def exception_line(exc: BaseException) -> str:
    """``exc``'s message on one line (:func:`one_line`). Mitsuba flattens the
    traceback of an exception raised in a Python plugin onto the message's one line: keep its
    context and the final exception only (the part after the last ``File "...", line N, in X``)."""
    message = str(exc) or type(exc).__name__
    head, traceback, tail = message.partition("Traceback (most recent call last):")
    if traceback and "\n" not in tail.strip():
        final = re.split(r'File "[^"]*", line \d+, in \S+\s*', tail)[-1].strip()
        message = head.rstrip(" :") + (": " + final if final else "")
    return one_line(message)
