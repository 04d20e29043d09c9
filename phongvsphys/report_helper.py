"""The report's helper process: ``python -m phongvsphys.report_helper FOLDER`` computes scenes of
the job in ``FOLDER/job.json`` from the last one backward, as :mod:`phongvsphys.report_jobs`
describes, until the report's process has reached them (or is gone).

A module of its own because it runs the report's code (:func:`phongvsphys.report._render_scene`),
which starts it (through :class:`phongvsphys.report_jobs.SceneHelper`): here the report is imported,
there only the hand-off.
"""

from __future__ import annotations

import json
import os
import shutil
import sys
from pathlib import Path

from .report_jobs import claim_scene, write_whole


def _end_with_parent() -> None:
    """Ask Linux to end this process when its parent ends (``prctl(PR_SET_PDEATHSIG, SIGTERM)``):
    a report killed outright (``kill -9``) must not leave its helper computing scenes. Elsewhere
    :func:`run_helper` still stops at its next scene (it checks its parent before each)."""
    import ctypes
    import signal

    try:
        ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGTERM), 0, 0, 0)  # 1: PR_SET_PDEATHSIG
    except (AttributeError, OSError):
        pass


def run_helper(folder: Path) -> int:
    """The helper's work: claim scenes from the last one backward, compute each, until a claim
    fails (the report's process has reached it) or the report's process is gone. Returns the
    exit status (0)."""
    _end_with_parent()
    from .backend import set_tool_variant
    from .report import _render_scene

    job = json.loads((folder / "job.json").read_text(encoding="utf-8"))
    set_tool_variant(job["variant"])
    for scene in reversed(job["scenes"]):
        index = scene["index"]
        if os.getppid() != job["parent"]:  # orphaned: nobody will take what it computes
            shutil.rmtree(folder, ignore_errors=True)
            break
        if not claim_scene(folder, index):
            break
        try:
            entry = _render_scene(scene["path"], folder / f"scene-{index}", scene["name"], job["settings"],
                                  job["stand_ins"], Path(job["out_dir"]))
            write_whole(folder / f"done-{index}.json", json.dumps(entry))
        except Exception as exc:  # the report computes it again and reports it in its own words
            shutil.rmtree(folder / f"scene-{index}", ignore_errors=True)
            write_whole(folder / f"failed-{index}", f"{type(exc).__name__}: {exc}")
    return 0


if __name__ == "__main__":  # python -m phongvsphys.report_helper FOLDER
    sys.exit(run_helper(Path(sys.argv[1])))
