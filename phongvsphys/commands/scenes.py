"""``phongvsphys scenes``: the shipped scenes and what each demonstrates.

A scene says what it demonstrates in its first XML comment, whose first line reads
``phongvsphys: <sentence>``; a scene without that line is described by its first
comment's first sentence.
"""

from __future__ import annotations

import re
from pathlib import Path

import typer

from ..catalogue import default_scenes

_COMMENT = re.compile(r"<!--(.*?)-->", re.S)
# A sentence ends at a full stop (not an ellipsis) followed by a space or the end; a closing
# quote or bracket after the stop belongs to the sentence.
_SENTENCE_END = re.compile(r"(?<!\.)\.(?!\.)[\"')]?(?=\s|$)")


def describe_scene(path: str | Path) -> str:
    """What the scene file ``path`` demonstrates, in one line (see the module docstring).

    Returns ``"(no description: the file has no XML comment)"`` for a scene without one.
    """
    text = Path(path).read_text(encoding="utf-8", errors="replace")
    match = _COMMENT.search(text)
    if not match:
        return "(no description: the file has no XML comment)"
    comment = match.group(1).strip()
    first_line = comment.splitlines()[0].strip() if comment else ""
    if first_line.startswith("phongvsphys:"):
        return first_line[len("phongvsphys:"):].strip()
    flat = " ".join(comment.split())
    end = _SENTENCE_END.search(flat)
    return flat[:end.end()] if end else flat


def register(app: typer.Typer) -> None:
    """Add the ``scenes`` command to ``app``."""

    @app.command()
    def scenes() -> None:
        """List the shipped scenes (scenes/*.xml) with what each demonstrates."""
        paths = default_scenes()
        if not paths:
            raise ValueError("scenes: no scenes/*.xml found (neither in the current folder nor beside the package)")
        width = max(len(Path(p).stem) for p in paths)
        for path in paths:
            typer.echo(f"{Path(path).stem:<{width}}  {describe_scene(path)}")
        typer.echo(f"{len(paths)} scenes in {Path(paths[0]).parent}; render one with "
                   f"'phongvsphys report {Path(paths[0]).parent.name}/NAME.xml'")
