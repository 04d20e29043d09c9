"""Each scene of the report computed once for given inputs: a second ``report`` (``make
report``) with nothing changed reads the scene's page entry and images instead of
recomputing its budget.

A scene's entry and images are deterministic for fixed inputs: the scene file and every file
it reads (included XML, meshes, textures), its name in the report, the settings (size,
samples, seed, stand-ins), and the code and libraries that compute them. :func:`scene_key`
hashes all of them, so any change computes the scene again, as the fit cache does for fits
(:mod:`phongvsphys.fitting.cache`).

Entries live in ``$XDG_CACHE_HOME/phongvsphys/report-scenes/KEY/`` (``entry.json``, the
scene's folder of images and a manifest of their sizes); ``PHONGVSPHYS_REPORT_CACHE=0`` turns
the cache off. An entry that cannot be read, or whose images no longer match its manifest,
counts as a miss; a store that fails (a full disk) is skipped: the cache never
makes a report fail.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import tempfile
from pathlib import Path

#: The modules whose code computes a scene's entry (with everything they import).
REPORT_SOURCES = ("phongvsphys.report", "phongvsphys.report_images", "phongvsphys.error_budget")
#: Set to ``0`` to compute every scene (the test suite does, so that no test reads another's result).
ENVIRONMENT_SWITCH = "PHONGVSPHYS_REPORT_CACHE"


def scene_files(path: str, parameters: dict | None = None) -> list[Path]:
    """The files the scene ``path`` reads: the file, what it includes, and every ``filename``
    parameter (meshes, bitmaps, environment maps), resolved against the scene's folders as
    Mitsuba's file resolver does; a file that does not exist is listed as given.
    ``parameters``: values for the scene's ``$name`` attributes (``-D``), which may name its files."""
    from .scene_io import open_scene

    _, _, state = open_scene(path, parameters=parameters).parse()
    files = [Path(str(f)) for f in state.files] or [Path(path)]
    folders = [f.resolve().parent for f in files]
    found = list(files)
    for node in state.nodes:
        if "filename" not in node.props.keys():
            continue
        name = Path(str(node.props["filename"]))
        candidates = [name] if name.is_absolute() else [folder / name for folder in folders]
        found.append(next((c for c in candidates if c.is_file()), candidates[0]))
    return found


def scene_fingerprint(path: str, parameters: dict | None = None) -> str:
    """A hex digest of the content of every file the scene reads (:func:`scene_files`)."""
    digest = hashlib.sha256()
    for file in scene_files(path, parameters):
        digest.update(str(file).encode())
        digest.update(hashlib.sha256(file.read_bytes()).digest() if file.is_file() else b"missing")
    return digest.hexdigest()


def scene_key(path: str, name: str, settings: dict) -> str:
    """The key of a scene's entry: its files' content, its ``name`` in the report, the budget's
    ``settings``, the source of :data:`REPORT_SOURCES` and what they import, the versions of
    mitsuba and drjit, and the active variant (``settings["parameters"]``, the ``-D`` values,
    also decide which files the scene reads)."""
    from .versions import inputs_key, source_hash

    return inputs_key(source_hash(*REPORT_SOURCES), scene=scene_fingerprint(path, settings.get("parameters")),
                      name=name, settings=settings)


class SceneCache:
    """Scene entries by key under ``folder`` (default ``$XDG_CACHE_HOME/phongvsphys/report-scenes``);
    disabled (every lookup a miss, every store a no-op) without a cache folder or when
    ``PHONGVSPHYS_REPORT_CACHE=0``."""

    def __init__(self, folder: Path | None = None):
        from .backend import cache_dir

        self.folder = Path(folder) if folder is not None else cache_dir("report-scenes")
        self.enabled = self.folder is not None and os.environ.get(ENVIRONMENT_SWITCH, "1") != "0"

    def get(self, key: str, target: Path) -> dict | None:
        """The entry stored under ``key``, its images copied into ``target`` (which must not
        exist); ``None`` for a miss, and then ``target`` does not exist either."""
        if not self.enabled:
            return None
        stored = self.folder / key
        try:
            entry = json.loads((stored / "entry.json").read_text(encoding="utf-8"))
            manifest = json.loads((stored / "manifest.json").read_text(encoding="utf-8"))
            if not isinstance(entry, dict) or entry.get("status") != "ok" or manifest != _manifest(stored / "scene"):
                return None  # foreign, or an image removed or changed since it was stored
            shutil.copytree(stored / "scene", target)
        except (OSError, ValueError):
            shutil.rmtree(target, ignore_errors=True)
            return None
        return entry

    def put(self, key: str, entry: dict, folder: Path) -> None:
        """Store ``entry`` and the images in ``folder`` under ``key`` (whole or not at all)."""
        if not self.enabled:
            return
        staging = None
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            staging = Path(tempfile.mkdtemp(prefix=f".{key}-", dir=self.folder))
            shutil.copytree(folder, staging / "scene")
            (staging / "manifest.json").write_text(json.dumps(_manifest(staging / "scene")), encoding="utf-8")
            (staging / "entry.json").write_text(json.dumps(entry), encoding="utf-8")
            # Only a miss stores: what is there is damaged or stale, and is replaced.
            shutil.rmtree(self.folder / key, ignore_errors=True)
            os.replace(staging, self.folder / key)  # an entry appears whole, or not at all
            staging = None
        except (OSError, TypeError, ValueError):
            pass  # no room, another run stored it first, or a value JSON cannot hold: the cache is optional
        finally:
            if staging is not None:
                shutil.rmtree(staging, ignore_errors=True)


def _manifest(folder: Path) -> dict:
    """Relative path -> size of every file under ``folder``: what a stored entry must still hold."""
    return {str(p.relative_to(folder)): p.stat().st_size for p in sorted(folder.rglob("*")) if p.is_file()}
