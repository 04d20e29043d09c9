"""The Parquet dataset of a sweep: one file per point under ``DIR/points/``, named by its key.

A record is written to a temporary file and renamed into place (``os.replace`` is atomic), so
an interrupted sweep leaves only whole files; the file name is the point's key, so a point
written twice (a retried task) is still one file; and :meth:`PointStore.table` drops any
duplicate key it meets on reading all the same. Figures of a failed point are null. A file
that is not a whole record of its point (truncated, another program's) is damaged: read as
no record, so the sweep computes that point again (:func:`read_point`).
"""

from __future__ import annotations

import glob
import json
import os

from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from ..output import atomic_file

MANIFEST = "sweep.json"
#: What a sweep writes in its folder's ``atlas/``: the figures, their rows and their entry.
ATLAS_FILES = ("atlas.json", "points.parquet")
ATLAS_SUFFIXES = (".png", ".svg")
#: Name prefixes of the folders :func:`phongvsphys.sweep.atlas.write_atlas` draws in and swaps out.
ATLAS_DRAWINGS = (".atlas-drawing-", ".atlas-old-")


def valid_manifest(data) -> bool:
    """Whether ``data`` (a parsed ``sweep.json``) is a sweep's description as
    :func:`phongvsphys.sweep.runner.manifest` writes it: a title, the axes, the points' keys."""
    return (isinstance(data, dict) and isinstance(data.get("title"), str)
            and isinstance(data.get("axes"), list) and all(isinstance(a, str) for a in data["axes"])
            and isinstance(data.get("keys"), list) and all(isinstance(k, str) for k in data["keys"]))


def read_manifest(directory) -> dict | None:
    """``DIR/sweep.json`` if it is a sweep's description (:func:`valid_manifest`), else ``None``
    (missing, not JSON, or another file of that name)."""
    try:
        with open(os.path.join(os.fspath(directory), MANIFEST), encoding="utf-8") as f:
            data = json.load(f)
    except (OSError, UnicodeDecodeError, ValueError):
        return None
    return data if valid_manifest(data) else None


def _sweep_entry(directory: str, name: str) -> list:
    """The files under ``directory/name`` (a top-level entry of a sweep's folder) that a sweep
    did not write, as relative paths (empty: the entry is the sweep's own)."""
    path = os.path.join(directory, name)
    if name == MANIFEST or (name.startswith(".sweep-") and name.endswith(".tmp")) or name == ".gitkeep":
        return [] if os.path.isfile(path) and not os.path.islink(path) else [name]
    if name.startswith(ATLAS_DRAWINGS) and os.path.isdir(path) and not os.path.islink(path):
        return []  # an atlas being drawn, or one a killed drawing left (write_atlas swaps it in whole)
    if name not in ("points", "atlas") or os.path.islink(path) or not os.path.isdir(path):
        return [name]
    strangers = []
    for entry in sorted(os.listdir(path)):
        inner = os.path.join(path, entry)
        if name == "points":
            ours = entry.endswith(".parquet") or (entry.startswith(".part-") and entry.endswith(".tmp"))
        else:
            ours = entry in ATLAS_FILES or entry.endswith(ATLAS_SUFFIXES)
        if not ours or os.path.islink(inner) or not os.path.isfile(inner):
            strangers.append(f"{name}/{entry}")
    return strangers


def check_sweep_folder(directory) -> str:
    """``directory`` (a sweep's ``--out``) as an absolute path, after the checks that must
    pass before any point is computed: it is not a file, not ``/`` or the home folder, not
    another command's output (a report's folder), and holds nothing but a previous sweep's
    own files (``sweep.json``, ``points/*.parquet``, ``atlas/``), which a rerun resumes.
    Raises a one-line ``UserError`` (or ``NotADirectoryError``) otherwise."""
    from ..errors import UserError
    from ..output import check_output_folder
    from ..output import read_manifest as read_output_manifest

    out = check_output_folder(directory)  # not a file
    target = out.resolve()
    home = os.environ.get("HOME")
    if target == type(target)(target.anchor) or (home and target == type(target)(home).resolve()):
        raise UserError(f"refusing to write into {out} ({target}): give a folder of its own, "
                        f"e.g. --out reports/sweep")
    if not out.is_dir():
        return str(target)
    other = read_output_manifest(out)
    if other is not None:
        raise UserError(f"output folder {out} holds the output of 'phongvsphys {other['kind']}', not of 'sweep': "
                        f"give another folder (a sub-folder of a report's folder is shown in its report)")
    names = sorted(os.listdir(out))
    if read_manifest(out) is None:
        strangers = [n for n in names if n != ".gitkeep"]  # no sweep here: only an empty folder will do
    else:
        strangers = [s for n in names for s in _sweep_entry(str(out), n)]
    if strangers:
        shown = ", ".join(repr(s) for s in strangers[:3]) + (f" and {len(strangers) - 3} more"
                                                              if len(strangers) > 3 else "")
        raise UserError(f"output folder {out} holds files that phongvsphys did not write ({shown}): "
                        f"give an empty or new folder, or a previous sweep's folder")
    return str(target)


#: A record's ``status``.
STATUSES = ("ok", "failed")


def read_point(path):
    """The record stored in ``path`` (``DIR/points/KEY.parquet``) as a one-row table, or
    ``None`` if the file is damaged: unreadable (truncated, not Parquet), or not one record
    whose ``key`` is the file's name, with an integer ``index`` and a ``status`` of
    :data:`STATUSES` (another program's Parquet file, another point's record)."""
    try:
        table = pq.read_table(path)
    except (OSError, pa.ArrowException, ValueError):
        return None
    types = {"key": pa.types.is_string, "index": pa.types.is_integer, "status": pa.types.is_string}
    if table.num_rows != 1 or any(name not in table.schema.names or not is_type(table.schema.field(name).type)
                                  for name, is_type in types.items()):
        return None
    row = table.select(list(types)).to_pylist()[0]
    key = os.path.basename(path)[:-len(".parquet")]
    if row["key"] != key or row["index"] is None or row["status"] not in STATUSES:
        return None
    return table


class PointStore:
    """The dataset under ``directory`` (created with the first record written).

    Parameters: ``directory``, the sweep's output folder (``DIR``); points go to
    ``DIR/points/KEY.parquet`` and the sweep's description to ``DIR/sweep.json``.
    """

    def __init__(self, directory):
        self.directory = os.path.abspath(os.fspath(directory))
        self.points_dir = os.path.join(self.directory, "points")
        if os.path.exists(self.directory) and not os.path.isdir(self.directory):
            raise ValueError(f"--out {self.directory} exists and is not a folder")

    def _paths(self) -> list:
        return sorted(glob.glob(os.path.join(self.points_dir, "*.parquet")))

    def scan(self) -> tuple:
        """What is stored: ``({key: status}, [damaged keys])``, the status of every whole
        record and the names of the files that are not one (see :func:`read_point`)."""
        statuses, damaged = {}, []
        for path in self._paths():
            table = read_point(path)
            key = os.path.basename(path)[:-len(".parquet")]
            if table is None:
                damaged.append(key)
            else:
                statuses[key] = table.column("status")[0].as_py()
        return statuses, damaged

    def keys(self) -> set:
        """Keys of the points already stored (whole records only: see :func:`read_point`)."""
        return set(self.scan()[0])

    def write(self, record: dict) -> None:
        """Store one point's ``record`` (a flat dict with a ``key``) atomically."""
        table = pa.Table.from_pylist([record])
        # ".part-*.tmp": the name :func:`_sweep_entry` knows a killed write's leftover by.
        with atomic_file(Path(self.points_dir) / f"{record['key']}.parquet", ".tmp", prefix=".part-") as temporary:
            pq.write_table(table, temporary)

    def table(self, keys=None) -> pa.Table:
        """Every stored record (or those whose key is in ``keys``) as one table, one row per
        key, sorted by the point's ``index``; columns missing from a record are null."""
        paths = self._paths()
        if keys is not None:
            keys = set(keys)
            paths = [p for p in paths if os.path.basename(p)[:-len(".parquet")] in keys]
        tables = [t for t in map(read_point, paths) if t is not None]  # a damaged file is no record
        if not tables:
            return pa.table({"key": pa.array([], pa.string()), "index": pa.array([], pa.int64())})
        try:
            table = pa.concat_tables(tables, promote_options="permissive")
        except (pa.ArrowException, ValueError) as exc:  # records of one column in two types
            raise ValueError(f"the points under {self.points_dir} cannot be read together: "
                             f"{' '.join(str(exc).split())}") from None
        seen, keep = set(), []
        for i, key in enumerate(table.column("key").to_pylist()):
            if key not in seen:
                seen.add(key)
                keep.append(i)
        table = table.take(keep)
        return table.sort_by([("index", "ascending"), ("key", "ascending")])

    def write_manifest(self, manifest: dict) -> None:
        """Write ``DIR/sweep.json`` (what the atlas and the report read) atomically; the same
        description already there is left as it is (its time says when the sweep last changed,
        which decides whether the atlas is drawn again)."""
        text = json.dumps(manifest, indent=1, sort_keys=True)
        path = Path(self.directory) / MANIFEST
        try:
            if path.read_text(encoding="utf-8") == text:
                return
        except (OSError, UnicodeDecodeError):
            pass
        with atomic_file(path, ".tmp", prefix=".sweep-") as temporary:
            with open(temporary, "w", encoding="utf-8") as f:
                f.write(text)

    def manifest(self) -> dict | None:
        """``DIR/sweep.json``, or ``None`` if there is none; a ``ValueError`` if it is not a
        sweep's description (see :func:`valid_manifest`)."""
        path = os.path.join(self.directory, MANIFEST)
        if not os.path.isfile(path):
            return None
        data = read_manifest(self.directory)
        if data is None:
            raise ValueError(f"{path} is damaged: not a sweep's description (title, axes, keys)")
        return data
