"""The shipped scenes (``scenes/*.xml``) and the scene files a command's arguments name."""

from __future__ import annotations

import os
from pathlib import Path


def default_scenes() -> list[str]:
    """The scenes shipped in ``scenes/`` of the source tree (or the current folder's ``scenes/``)."""
    for base in (Path.cwd() / "scenes", Path(__file__).resolve().parents[1] / "scenes"):
        found = sorted(str(p) for p in base.glob("*.xml"))
        if found:
            return found
    return []


def scene_files(arguments) -> list[str]:
    """The scene files named by ``arguments`` (paths): a folder means its ``*.xml`` (sorted),
    anything else is kept as given (a missing file fails later, as that scene's error).
    No arguments: :func:`default_scenes`. Raises ``ValueError`` when that leaves no scene."""
    if not arguments:
        found = default_scenes()
        if not found:
            raise ValueError("no scenes given and no scenes/*.xml found")
        return found
    paths = []
    for argument in map(str, arguments):
        if os.path.isdir(argument):
            inside = sorted(str(p) for p in Path(argument).glob("*.xml") if p.is_file())
            if not inside:
                raise ValueError(f"folder {argument} holds no *.xml scene")
            paths.extend(inside)
        else:
            paths.append(argument)
    return paths
