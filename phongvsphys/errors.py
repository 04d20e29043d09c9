"""The exception types of bad input and failed writes; the CLI turns each into a one-line error, exit 2."""

from __future__ import annotations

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
    """SIGTERM, raised as an interrupt (see :func:`phongvsphys.output.terminate_as_interrupt`) so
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
