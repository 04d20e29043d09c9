"""What the hostile-input tests share: what a user sees (one error line) and whether anything
they had changed (a snapshot of a folder)."""

from pathlib import Path


def snapshot(folder: Path) -> dict:
    """Every file under ``folder`` with its bytes: equal snapshots mean nothing changed."""
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def one_error_line(stderr: str) -> str:
    """The one ``phongvsphys: error: ...`` line of ``stderr``; fails on a traceback or on more lines."""
    assert "Traceback" not in stderr, stderr
    errors = [line for line in stderr.splitlines() if line.startswith("phongvsphys: error: ")]
    assert len(errors) == 1, stderr
    return errors[0]
