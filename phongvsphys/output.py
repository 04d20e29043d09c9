"""Writing results without ever leaving the user's files half-written.

Every command writes through these two helpers: a folder of results is built in a staging
folder beside its destination and moved in only when complete (:func:`staged_folder`);
a single file is written to a temporary name and renamed (:func:`write_text_atomic`).
A failed or interrupted run therefore leaves whatever was there before exactly as it was.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from pathlib import Path


def check_output_folder(out: Path) -> Path:
    """``out`` as a Path, or an error if it exists and is not a folder (checked before any work)."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise NotADirectoryError(f"output path exists and is not a folder: {out}")
    return out


def check_output_file(path: Path) -> Path:
    """``path`` as a Path, or an error if it is a folder or its parent is a file (checked before any work)."""
    path = Path(path)
    if path.is_dir():
        raise IsADirectoryError(f"output file is a folder: {path}")
    for parent in path.parents:
        if parent.exists():
            if not parent.is_dir():
                raise NotADirectoryError(f"cannot write {path}: {parent} is not a folder")
            break
    return path


@contextlib.contextmanager
def staged_folder(out: Path):
    """Yield an empty staging folder; on success, move its entries into ``out``.

    Entries replace those of the same name in ``out`` (a whole sub-folder at a time); other
    files in ``out`` are kept. On an exception nothing in ``out`` changes, and an ``out``
    that this call created is removed again.
    """
    out = check_output_folder(out)
    created = not out.exists()
    out.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{out.name or 'out'}-staging-", dir=out))
    finished = False
    try:
        yield staging
        for item in staging.iterdir():
            target = out / item.name
            if target.is_dir() and not target.is_symlink():
                shutil.rmtree(target)
            elif target.exists() or target.is_symlink():
                target.unlink()
            os.replace(item, target)
        finished = True
    finally:
        shutil.rmtree(staging, ignore_errors=True)
        if created and not finished:
            shutil.rmtree(out, ignore_errors=True)


def write_text_atomic(path: Path, text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary file in the same folder and a rename."""
    path = check_output_file(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    return path
