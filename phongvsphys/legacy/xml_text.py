"""Small helpers for the scene XML the legacy tools write (no imports of the package: the
scene reader :mod:`phongvsphys.scene_io` uses the OBJ importer, which uses these)."""

from __future__ import annotations

import re


def xml_comment(text: str) -> str:
    """``<!-- text -->``, valid XML whatever ``text`` holds.

    XML forbids ``--`` inside a comment (and a comment ending in ``-``): each run of
    hyphens is broken up with spaces, so ``my--mat.xml`` becomes ``my- -mat.xml``.
    Parameter ``text``: one line of free text (file names, spec strings).
    """
    safe = re.sub(r"-(?=-)", "- ", " ".join(str(text).split()))
    return f"<!-- {safe}{' ' if safe.endswith('-') else ''} -->"
