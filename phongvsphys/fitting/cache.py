"""A cache of fit results keyed by everything that determines them.

A fit is deterministic for fixed inputs (:func:`.brdf_fit.fit_phong`): the target, the lobe,
the settings, the grid, and the code and libraries that compute it. :func:`cache_key`
hashes all of them, so a second ``fit --all`` (and so ``make report``) with nothing changed
reads its fits instead of running them, and any change runs them again.

Entries live in ``$XDG_CACHE_HOME/phongvsphys/fits/`` (default ``~/.cache``), one ``.npz``
per fit: a JSON string ``meta`` plus NumPy arrays, read with ``allow_pickle=False``.
An entry that cannot be read (damaged, truncated, foreign) counts as a miss.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import zipfile
from pathlib import Path

import numpy as np

from ..errors import UserError
from ..output import atomic_file
from ..versions import inputs_key, source_hash

#: The modules whose code (with all they import) computes what this cache holds: the fits, and
#: the ``phong`` plugin they fit (registered with Mitsuba, so no module imports it).
FIT_SOURCES = ("phongvsphys.fitting", "phongvsphys.plugins.phong", "phongvsphys.commands.fit")


def default_cache_dir() -> Path:
    """``$XDG_CACHE_HOME/phongvsphys/fits`` (:func:`phongvsphys.backend.cache_dir`); without a
    home folder, a per-user temporary folder (a missing home is never created)."""
    from ..backend import cache_dir

    folder = cache_dir("fits")
    return folder if folder is not None else Path(tempfile.gettempdir(), f"phongvsphys-{os.getuid()}", "fits")


def target_fingerprint(spec) -> str:
    """The target's text, and for a target read from a file the file's content too (an edit
    of the file changes the fit). Parameter ``spec``: a :class:`phongvsphys.bsdf_spec.BSDFSpec`."""
    if spec.xml_path is None:
        return spec.text
    content = Path(spec.xml_path).read_bytes()
    return f"{spec.text}|{hashlib.sha256(content).hexdigest()}"


def cache_key(kind: str, **inputs) -> str:
    """A hex digest of ``kind`` (what is cached) and the JSON of ``inputs``, with the source of
    the code that computes a fit (:data:`FIT_SOURCES` and what it imports), the versions of
    mitsuba and drjit and the active variant added."""
    return inputs_key(source_hash(*FIT_SOURCES), kind=kind, inputs=inputs)


class FitCache:
    """Entries ``(meta, arrays)`` by key under ``folder`` (default :func:`default_cache_dir`);
    ``enabled=False`` makes every lookup a miss and every store a no-op."""

    def __init__(self, folder: Path | None = None, enabled: bool = True):
        self.folder = Path(folder) if folder is not None else default_cache_dir()
        self.enabled = enabled

    def _path(self, key: str) -> Path:
        return self.folder / f"{key}.npz"

    def get(self, key: str, read=None):
        """The entry stored under ``key``, or ``None`` (missing, disabled, or unreadable).

        ``read``: optional ``read(meta, arrays) -> value`` that rebuilds what was cached; the
        entry is then ``read``'s value, and an entry it cannot read (a foreign or older layout:
        a missing key, a wrong type) is a miss too, never an error.
        """
        if not self.enabled:
            return None
        try:
            with np.load(self._path(key), allow_pickle=False) as data:
                meta = json.loads(str(data["meta"]))
                arrays = {name: np.array(data[name]) for name in data.files if name != "meta"}
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile):
            return None
        if not isinstance(meta, dict):
            return None
        if read is None:
            return meta, arrays
        try:
            return read(meta, arrays)
        except (KeyError, TypeError, ValueError, IndexError, AttributeError):
            return None

    def put(self, key: str, meta: dict, arrays: dict[str, np.ndarray] | None = None) -> None:
        """Store ``meta`` (JSON-ready) and ``arrays`` under ``key``, atomically (a temporary
        file and a rename); a cache folder that cannot be written only costs a re-fit."""
        if not self.enabled:
            return
        try:
            with atomic_file(self._path(key), ".npz", prefix=f".{key}.") as tmp:
                with open(tmp, "wb") as f:
                    np.savez(f, meta=np.array(json.dumps(meta)), **(arrays or {}))
        except (OSError, UserError):
            pass  # the temporary file is removed; a folder that cannot be written only costs a re-fit
