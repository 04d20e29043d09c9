"""Writing results without ever losing the user's files or leaving them half-written.

Every command writes through these helpers:

* :func:`staged_folder`: a folder of results is built in a staging folder beside its
  destination and swapped in whole, by one rename, only when complete. The destination
  holds a manifest (:data:`MANIFEST`) naming what the command wrote; a later run replaces
  exactly those entries and carries everything else over, so it never deletes a file it
  did not write. A folder holding files that phongvsphys did not write is refused up front
  (:func:`check_output_folder`), as are ``/``, the home folder and the scenes' own folders.
* :func:`write_text_atomic` / :func:`write_json_strict`: one file through a temporary name
  and a rename; JSON is strict (no ``NaN`` / ``Infinity``, which ``JSON.parse`` rejects).
* :func:`relative_link`: a link in a page that no URL scheme can hijack.

A replaced folder or file keeps its mode and group (a folder its setgid bit); a new one gets
what ``mkdir`` / ``open`` would give under the umask. A write error (a full disk) stops the
run with one line (:func:`write_error`). A failed, interrupted (Ctrl-C, SIGTERM) or concurrent
run therefore leaves whatever was there before exactly as it was; staging folders of runs that
were killed outright (SIGKILL, a crash) name their process and are removed by the next run.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import json
import os
import re
import shutil
import socket
import stat
import tempfile
import time
from pathlib import Path
from urllib.parse import quote

from .errors import UserError, terminate_as_interrupt, write_error
from .strict_json import UNDEFINED, dumps_strict, strict_json  # noqa: F401  (re-exported)

#: The file in an output folder that lists what phongvsphys wrote there.
MANIFEST = ".phongvsphys-manifest.json"

#: Names in an output folder that are not the user's: placeholders kept by git.
_PLACEHOLDERS = frozenset({".gitkeep"})

#: Files that mark a folder as another phongvsphys command's output besides a manifest: a
#: sweep's own record (``phongvsphys.sweep.store.MANIFEST``), which the report keeps nested.
NESTED_MARKERS = ("sweep.json",)

# Staging and old folders live beside the destination and say which process made them,
# so that a later run can tell a dead run's leftovers from a live run's work.
_HOST = re.sub(r"[^A-Za-z0-9.]", "", socket.gethostname())[:64] or "host"
_TEMP_NAME = re.compile(r"^\.phongvsphys-(?:staging|old)-(\d+)@([A-Za-z0-9.]*)-[A-Za-z0-9_]+$")


def _same_or_inside(path: Path, folder: Path) -> bool:
    return path == folder or folder in path.parents


def _valid_entry(entry) -> bool:
    parts = entry.split("/") if isinstance(entry, str) else [""]
    return all(part and part not in (".", "..") for part in parts)


def read_manifest(folder: Path) -> dict | None:
    """The manifest of ``folder`` (``{"kind": ..., "entries": [relative paths]}``), or ``None``
    if it has none or it is damaged (a damaged manifest vouches for nothing)."""
    try:
        data = json.loads((Path(folder) / MANIFEST).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError):
        return None
    if not (isinstance(data, dict) and isinstance(data.get("kind"), str) and isinstance(data.get("entries"), list)
            and all(_valid_entry(e) for e in data["entries"])):
        return None
    return data


def _tree(folder: Path) -> list[str]:
    """Every file and folder under ``folder``, as sorted relative POSIX paths (links not followed)."""
    found = []
    for root, dirs, files in os.walk(folder):
        rel = Path(root).relative_to(folder)
        found += [(rel / name).as_posix() for name in dirs + files]
    return sorted(found)


def _is_internal(name: str) -> bool:
    return name == MANIFEST or name in _PLACEHOLDERS or bool(_TEMP_NAME.match(name))


def _own_entries(out: Path, kind: str) -> set[str]:
    manifest = read_manifest(out)
    return set(manifest["entries"]) if manifest and manifest["kind"] == kind else set()


def foreign_entries(out: Path, kind: str) -> set[str]:
    """Top-level entries of ``out`` that a ``kind`` run keeps as they are (not its own, not
    internal): the outputs of other phongvsphys commands nested in it, such as the report's
    ``analyze/``. A new entry of the same name would collide with them."""
    out = Path(out)
    if not out.is_dir():
        return set()
    own = {e.split("/")[0] for e in _own_entries(out, kind)}
    return {p.name for p in out.iterdir() if p.name not in own and not _is_internal(p.name)}


def check_output_folder(out: Path, kind: str | None = None, sources=()) -> Path:
    """``out`` as a Path, after the checks that must pass before any work is done.

    Parameters: ``out``: the output folder; ``kind``: what will be written there
    (``"report"``, ``"analyze"``, ``"fit"``; ``None`` checks only that ``out`` is not a file);
    ``sources``: input files (the scenes), whose folders must not be overwritten.
    Raises ``NotADirectoryError`` if ``out`` is a file, and ``UserError`` (a ``ValueError``)
    for ``/``, the home folder, the current folder or one above it, a folder that is or holds a source's
    folder, a folder holding another command's output, or one holding files that phongvsphys
    did not write (unless empty or a previous ``kind`` output).
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise NotADirectoryError(f"output path exists and is not a folder: {out}")
    if kind is None:
        return out
    target = out.resolve()
    home = os.environ.get("HOME")
    if target == Path(target.anchor) or (home and target == Path(home).resolve()):
        raise UserError(f"refusing to write into {out} ({target}): give a folder of its own, e.g. --out reports")
    if _same_or_inside(Path.cwd().resolve(), target):  # the swap would pull the folder from under the shell
        raise UserError(f"refusing to write into {out}: it is or holds the current folder; give a sub-folder, "
                        f"e.g. --out reports")
    for source in sources:
        folder = Path(source).resolve().parent
        if _same_or_inside(folder, target):
            raise UserError(f"output folder {out} holds the input {source}: give a folder of its own")
    if not out.is_dir():
        return out
    manifest = read_manifest(out)
    if manifest is not None and manifest["kind"] != kind:
        raise UserError(f"output folder {out} holds the output of 'phongvsphys {manifest['kind']}', "
                        f"not of '{kind}': give another folder")
    own = set(manifest["entries"]) if manifest else set()
    own_tops = {e.split("/")[0] for e in own}
    strangers = []
    for entry in sorted(out.iterdir()):
        if _is_internal(entry.name):
            continue
        if entry.name in own_tops and entry.is_dir() and not entry.is_symlink():
            # the previous output's own folder: every file in it must be one it wrote
            strangers += [f"{entry.name}/{p}" for p in _tree(entry) if f"{entry.name}/{p}" not in own]
        elif entry.name in own:
            continue
        elif entry.is_dir() and not entry.is_symlink() and (
                read_manifest(entry) is not None or any((entry / m).is_file() for m in NESTED_MARKERS)):
            continue  # another phongvsphys command's output (analyze/, fit/, a sweep): kept as it is
        else:
            strangers.append(entry.name)
    if strangers:
        shown = ", ".join(repr(s) for s in strangers[:3]) + (f" and {len(strangers) - 3} more" if len(strangers) > 3 else "")
        raise UserError(f"output folder {out} holds files that phongvsphys did not write ({shown}): "
                        f"give an empty or new folder, or a previous '{kind}' output folder")
    return out


def check_output_file(path: Path, replace: bool = True) -> Path:
    """``path`` as a Path, or an error if it is a folder, a device, pipe or socket (or a link
    to one), or its parent is a file (checked before any work). A link to a regular file
    (or to nothing yet) is accepted: :func:`atomic_file` writes the file it points to.
    ``replace``: ``False`` refuses a ``path`` that exists (a link too) with a line saying
    ``--force`` replaces it."""
    path = Path(path)
    if path.is_dir():
        raise IsADirectoryError(f"output file is a folder: {path}")
    if path.exists() and not path.is_file():  # exists() and is_file() follow links
        shown = f"{path} (a link to {os.path.realpath(path)})" if path.is_symlink() else str(path)
        raise UserError(f"output {shown} is not a regular file (a device, pipe or socket): "
                        f"give the path of a file")
    if not replace and os.path.lexists(path):
        raise UserError(f"output {path} exists and phongvsphys cannot tell whether it wrote it: "
                        f"give --force to replace it, or another path")
    for parent in Path(os.path.realpath(path)).parents:
        if parent.exists():
            if not parent.is_dir():
                raise NotADirectoryError(f"cannot write {path}: {parent} is not a folder")
            break
    return path


def _process_alive(pid: int) -> bool:
    if os.name == "nt":
        return True  # os.kill(pid, 0) would terminate it there: never remove, never kill
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # another user's live process
    return True


def remove_stale(folder: Path) -> list[str]:
    """Remove the staging / old folders in ``folder`` left by dead runs on this host; their names.

    A run killed outright (SIGKILL, a crash inside a library) cannot clean up after itself;
    its process id is in the folder's name, so any later run can tell it is gone.
    """
    removed = []
    with contextlib.suppress(OSError):
        for entry in Path(folder).iterdir():
            m = _TEMP_NAME.match(entry.name)
            if m and m.group(2) == _HOST and int(m.group(1)) != os.getpid() and not _process_alive(int(m.group(1))):
                shutil.rmtree(entry, ignore_errors=True)
                removed.append(entry.name)
    return removed


def _umask() -> int:
    """The process's umask: from ``/proc/self/status`` where Linux says it (reading it so
    changes nothing, which matters with threads), else set and set back."""
    with contextlib.suppress(OSError, ValueError, IndexError):
        with open("/proc/self/status", encoding="ascii") as status:
            for line in status:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def _take_group(path: str | Path, like: Path) -> None:
    """Give ``path`` the group of the existing ``like`` (and, for a folder, its setgid bit, so
    that what is made inside gets that group too); nothing if ``like`` does not exist or
    the group is not ours to give."""
    try:
        wanted, have = os.stat(like), os.stat(path)
    except FileNotFoundError:
        return
    if have.st_gid != wanted.st_gid:
        with contextlib.suppress(OSError):
            os.chown(path, -1, wanted.st_gid)
    if stat.S_ISDIR(have.st_mode) and wanted.st_mode & stat.S_ISGID:
        with contextlib.suppress(OSError):
            os.chmod(path, stat.S_IMODE(os.stat(path).st_mode) | stat.S_ISGID)


def _take_mode(path: str | Path, like: Path, new_mode: int) -> None:
    """Give ``path`` (a temporary file or staging folder about to replace ``like``) the mode
    and group of the existing ``like``, or, if there is none, ``new_mode`` less the umask (and
    the setgid bit that a folder inherited from its parent): what ``open`` / ``mkdir`` would
    have made, not ``mkstemp``'s / ``mkdtemp``'s 0600 / 0700."""
    try:
        mode = stat.S_IMODE(os.stat(like).st_mode)
    except FileNotFoundError:
        mode = (new_mode & ~_umask()) | (os.stat(path).st_mode & stat.S_ISGID)
    else:
        _take_group(path, like)  # first: a change of group clears the setgid bit
    os.chmod(path, mode)


def _temp_folder(parent: Path, what: str) -> Path:
    return Path(tempfile.mkdtemp(prefix=f".phongvsphys-{what}-{os.getpid()}@{_HOST}-", dir=parent))


@contextlib.contextmanager
def _locked(folders):
    """Hold an exclusive ``flock`` on each existing folder of ``folders`` (ancestors first, so
    two writers never wait on each other in a cycle). A folder that was renamed away while we
    waited is locked again under its new occupant."""
    try:
        import fcntl
    except ImportError:  # no flock (Windows): the whole-folder swap still never mixes
        yield
        return
    fds = []
    try:
        for folder in folders:
            while folder.is_dir():
                fd = os.open(folder, os.O_RDONLY)
                fcntl.flock(fd, fcntl.LOCK_EX)
                try:
                    same = os.path.samestat(os.fstat(fd), os.stat(folder))
                except OSError:
                    same = False
                if same:
                    fds.append(fd)
                    break
                os.close(fd)
        yield
    finally:
        for fd in reversed(fds):
            os.close(fd)  # closing releases the lock


def _exchange(a: Path, b: Path) -> None:
    """Swap the folders ``a`` and ``b`` atomically (Linux ``renameat2(RENAME_EXCHANGE)``);
    elsewhere by two renames, so a reader may briefly find ``b`` missing but never mixed."""
    renameat2 = getattr(ctypes.CDLL(None, use_errno=True), "renameat2", None)
    if renameat2 is not None:
        at_fdcwd, rename_exchange = -100, 2
        if renameat2(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0:
            return
        err = ctypes.get_errno()
        if err not in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP):
            raise OSError(err, f"cannot swap {a} and {b}: {os.strerror(err)}")
    middle = _temp_folder(a.parent, "old")
    os.rmdir(middle)
    os.rename(b, middle)
    try:
        os.rename(a, b)
    except OSError:
        os.rename(middle, b)
        raise
    os.rename(middle, a)


def _swap_in(staging: Path, out: Path, kind: str) -> None:
    """Make ``staging`` (the new entries) the folder ``out``: carry over every entry of the
    old ``out`` that is not the old ``kind`` output's own, then swap the folders by rename.
    On any error the old ``out`` is as it was."""
    entries = _tree(staging)
    manifest = {"tool": "phongvsphys", "kind": kind, "entries": entries, "pid": os.getpid(), "written": time.time()}
    (staging / MANIFEST).write_text(json.dumps(manifest, indent=1), encoding="utf-8")
    if not out.exists():
        _take_mode(staging, out, 0o777)
        os.rename(staging, out)
        return
    keep = foreign_entries(out, kind) | (
        {p.name for p in out.iterdir() if _TEMP_NAME.match(p.name) or p.name in _PLACEHOLDERS})
    clash = sorted(keep & {p.name for p in staging.iterdir()})
    if clash:
        raise UserError(f"cannot write {out / clash[0]}: it exists and phongvsphys {kind} did not write it")
    carried = []
    try:
        for name in sorted(keep):
            os.rename(out / name, staging / name)
            carried.append(name)
        _take_mode(staging, out, 0o777)  # last: the old folder's mode may forbid writing into it
        _exchange(staging, out)
    except BaseException:
        with contextlib.suppress(OSError):  # writable again (it may have taken a read-only mode)
            os.chmod(staging, 0o700)
        for name in carried:  # put the kept entries back where they were
            with contextlib.suppress(OSError):
                os.rename(staging / name, out / name)
        raise


@contextlib.contextmanager
def staged_folder(out: Path, kind: str, sources=()):
    """Yield an empty staging folder; on success, it becomes ``out`` (see the module docstring).

    Parameters: ``out``: the destination folder; ``kind``: the command writing it (recorded in
    the manifest; an ``out`` holding another kind's output is refused); ``sources``: input
    files whose folders must not be written (see :func:`check_output_folder`).
    Entries of a previous ``kind`` output are replaced as a whole; any other entry of ``out``
    (another command's nested output) is kept. On an exception, SIGINT or SIGTERM nothing in
    ``out`` changes and nothing is left behind. Concurrent runs into the same ``out`` each
    swap in their own complete result; none deletes another's.
    """
    out = check_output_folder(out, kind, sources)
    target = out.resolve()
    made = [p for p in reversed(target.parents) if not p.exists()]
    target.parent.mkdir(parents=True, exist_ok=True)
    remove_stale(target.parent)
    staging = _temp_folder(target.parent, "staging")
    try:
        with terminate_as_interrupt():
            try:
                _take_group(staging, target)  # what is made inside gets the folder's group
                yield staging
                with _locked([target.parent, target]):
                    check_output_folder(out, kind, sources)  # again: another run may have written meanwhile
                    _swap_in(staging, target, kind)
            except (OSError, RuntimeError) as exc:  # a full disk: say so (``out`` is kept, as on any error)
                error = write_error(exc, out, full_only=True)
                if error is None:
                    raise
                raise error from exc
    finally:
        shutil.rmtree(staging, ignore_errors=True)  # on success: the old folder, swapped out
        for folder in reversed(made):  # parents this call created for a run that failed
            if not target.exists():
                with contextlib.suppress(OSError):
                    folder.rmdir()


@contextlib.contextmanager
def atomic_file(path: Path, suffix: str = ".tmp", prefix: str | None = None):
    """Yield a temporary file name beside ``path``; on success it is renamed to ``path``, on
    an exception removed, so ``path`` is the old file or the whole new one, never a part.
    ``suffix``: the temporary name's ending (some writers choose the format by it);
    ``prefix``: its beginning (default ``.NAME.``; a store that tells its own leftovers by
    name gives its own).

    ``path`` must be a regular file or new (:func:`check_output_file`); a link is followed:
    the file it points to is replaced (beside it), the link stays. The new file has the old
    one's mode and group, or, if new, the mode ``open`` gives (0666 less the umask).
    """
    path = check_output_file(path)
    target = Path(os.path.realpath(path)) if path.is_symlink() else path
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}." if prefix is None else prefix, suffix=suffix,
                               dir=target.parent)
    os.close(fd)
    try:
        try:
            yield tmp
            _take_mode(tmp, target, 0o666)
            os.replace(tmp, target)
        except (OSError, RuntimeError) as exc:  # a full disk: say so (the old file is kept)
            error = write_error(exc, path, full_only=True)
            if error is None:
                raise
            raise error from exc
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


def write_text_atomic(path: Path, text: str) -> Path:
    """Write ``text`` to ``path`` through a temporary file in the same folder and a rename."""
    with atomic_file(path) as tmp:
        Path(tmp).write_text(text, encoding="utf-8")
    return Path(path)


def relative_link(*segments: str) -> str:
    """A link to the file ``segments`` (folder names, then a file name) relative to the page.

    Each segment is percent-encoded (``urllib.parse.quote`` with no safe characters), so a
    name such as ``javascript:alert(1)`` or one with ``" < > & ' # ? %`` stays a path, and the
    ``./`` prefix keeps any first segment from being read as a URL scheme.
    """
    if not segments or any(not s or s in (".", "..") or "/" in s for s in map(str, segments)):
        raise ValueError(f"relative_link: each segment must be a plain name, got {segments!r}")
    return "./" + "/".join(quote(str(s), safe="") for s in segments)


def write_json_strict(path: Path, data, reasons: dict | None = None) -> Path:
    """Write ``data`` to ``path`` as strict JSON (see :func:`strict_json`; ``reasons`` as
    there), atomically (:func:`write_text_atomic`)."""
    return write_text_atomic(path, dumps_strict(data, reasons))
