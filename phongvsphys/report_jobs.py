"""Two scenes of the report at once: a second process computes scenes from the end of the list
while the report's own process computes them from the start.

Why a process and not a thread: a scene's budget alternates between Dr.Jit kernels (which use
every core) and Python (tracing the hack's combinations, the bootstrap, the page's images) or
``flip_evaluator`` (which holds the GIL); one process leaves a core idle in those phases, a
second one fills part of them. Measured on 2 cores at the report's default (256 px, 16 spp):
the 22 shipped scenes in 397.5 s with a helper against 437.3 s without (1.10x), the same page.

How they share the work (:class:`SceneHelper`): each scene index is *claimed* once, by an
exclusive create of ``claim-INDEX`` in a hand-off folder; the report's process claims forward
from the first scene, the helper backward from the last, so they meet in the middle and every
scene is computed once. The helper computes a claimed scene exactly as the report would
(:func:`phongvsphys.report._render_scene`, the scene cache included) into ``scene-INDEX/`` and
writes its page entry to ``done-INDEX.json`` (or one line to ``failed-INDEX``). The report
takes a helper's scene when it reaches it; a scene the helper failed, or could not finish
(it died, it was never started), the report computes itself, so errors and their wording are
those of a report in one process. The page does not depend on which process computed what
(tests/test_report_jobs.py compares the two).

The helper is ``python -m phongvsphys.report_helper FOLDER`` (:mod:`phongvsphys.report_helper`);
it reads ``FOLDER/job.json``.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: Processes computing scenes by default: the report's own and one helper (the hand-off pairs
#: one process claiming forward with one claiming backward).
DEFAULT_JOBS = 2
#: Seconds between two looks at the hand-off folder while the report waits for a helper's scene.
POLL_S = 0.05


def default_jobs() -> int:
    """:data:`DEFAULT_JOBS`, or 1 on a machine with a single core."""
    return DEFAULT_JOBS if (os.cpu_count() or 1) > 1 else 1


#: Primary rays of the scenes after the first (film pixels x spp each), at least, for a report
#: left to choose (``jobs=None``) to start a helper: starting one costs 2-3 s of a core (Python,
#: Mitsuba, the variant), more than it saves on small films (``report --quick`` of 22 scenes at
#: 32 px is 86,000 such rays, 39 s in one process); one scene at the 256 px, 16 spp default is 2^20.
HELPER_MIN_RAYS = 1 << 20


def _rays_per_scene(settings: dict) -> int | None:
    """Film pixels x spp of a budget of ``settings`` (the long side squared for ``size``), or
    ``None`` where a setting is the scene's own: not known before the scene is read."""
    spp = settings.get("spp")
    pixels = (settings["width"] * settings["height"] if settings.get("width") is not None
              else settings["size"] ** 2 if settings.get("size") is not None else None)
    return None if spp is None or pixels is None else pixels * spp


def worth_a_helper(settings: dict, scenes: int) -> bool:
    """Whether ``scenes`` budgets of ``settings`` are work enough for a helper process
    (:data:`HELPER_MIN_RAYS`)."""
    rays = _rays_per_scene(settings)
    return rays is not None and (scenes - 1) * rays >= HELPER_MIN_RAYS


def fits_twice(settings: dict, available: int | None = None) -> bool:
    """Whether two budgets of ``settings`` (``size`` or ``width``/``height``, ``spp``) fit in
    the memory ``available`` (default: what this process can still allocate) at once: the
    hack's G-buffer dominates a budget (``HACK_BYTES_PER_RAY`` bytes a ray). ``False`` where a
    setting is the scene's own (``None``): its film is not known before the scene is read."""
    from .memory import HACK_BYTES_PER_RAY, available_memory

    rays = _rays_per_scene(settings)
    if rays is None:
        return False
    available = available_memory() if available is None else available
    return available is None or 2 * rays * HACK_BYTES_PER_RAY <= available


def claim_scene(folder: Path, index: int) -> bool:
    """Claim scene ``index`` in the hand-off ``folder``: ``True`` for the first to ask, only."""
    try:
        os.close(os.open(folder / f"claim-{index}", os.O_CREAT | os.O_EXCL | os.O_WRONLY))
    except FileExistsError:
        return False
    return True


def write_whole(path: Path, text: str) -> None:
    """``text`` into ``path``, which appears whole or not at all (the report polls for it)."""
    temporary = path.with_name(f".{path.name}.tmp")
    temporary.write_text(text, encoding="utf-8")
    os.replace(temporary, path)


class SceneHelper:
    """The helper process of one report and its hand-off folder (see the module docstring).

    ``scenes``: ``(path, name)`` of every scene, in the report's order; ``settings``,
    ``stand_ins``, ``out_dir``: as :func:`phongvsphys.report._render_scene` takes them;
    ``variant``: the report's Mitsuba variant; ``claimed``: the scenes ``0 .. claimed - 1`` are
    the report's already (it has computed them, or is computing the last). A context manager:
    leaving it (also by an interrupt or an error) stops the helper and removes the folder."""

    def __init__(self, scenes, settings: dict, stand_ins: dict | None, out_dir: Path, variant: str,
                 claimed: int = 0):
        self.folder = Path(tempfile.mkdtemp(prefix="phongvsphys-report-jobs-"))
        self.scenes = list(scenes)
        job = {"scenes": [{"index": i, "path": p, "name": n} for i, (p, n) in enumerate(self.scenes)],
               "settings": settings, "stand_ins": stand_ins, "out_dir": str(out_dir), "variant": variant,
               "parent": os.getpid()}
        self.process = None
        try:
            for index in range(claimed):
                claim_scene(self.folder, index)
            write_whole(self.folder / "job.json", json.dumps(job))
            with open(self.folder / "helper.log", "wb") as log:  # its tracebacks, never the user's terminal
                self.process = subprocess.Popen([sys.executable, "-m", "phongvsphys.report_helper", str(self.folder)],
                                                stdin=subprocess.DEVNULL, stdout=log, stderr=log)
        except BaseException:
            self.close()
            raise

    def __enter__(self) -> "SceneHelper":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def claim(self, index: int) -> bool:
        """Claim scene ``index`` for the report's process (``False``: the helper has it)."""
        return claim_scene(self.folder, index)

    def take(self, index: int, target: Path) -> dict | None:
        """Wait for the helper's scene ``index`` and move its images to ``target``: its page
        entry, or ``None`` where the helper failed it or stopped before finishing it."""
        done, failed = self.folder / f"done-{index}.json", self.folder / f"failed-{index}"
        while not done.exists():
            if failed.exists() or (self.process.poll() is not None and not done.exists()):
                return None
            time.sleep(POLL_S)
        try:
            entry = json.loads(done.read_text(encoding="utf-8"))
            shutil.move(str(self.folder / f"scene-{index}"), str(target))
        except (OSError, ValueError):
            shutil.rmtree(target, ignore_errors=True)
            return None
        return entry

    def close(self) -> None:
        """Stop the helper (it may be mid-scene: nothing of it is kept) and remove the folder."""
        if self.process is not None and self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        shutil.rmtree(self.folder, ignore_errors=True)


class SceneSharing:
    """What a report does with a helper: none until :meth:`start` (the report calls it at its
    first scene to compute, so a report read from the cache starts none), then a
    :class:`SceneHelper` for the scenes after that one, where it is worth it.

    ``scenes``, ``settings``, ``stand_ins``, ``out_dir``, ``variant``: as for :class:`SceneHelper`;
    ``jobs``: 1 or 2 processes (``None``: two where the scenes left are work enough,
    :func:`worth_a_helper`). No helper either for one scene left, for two budgets that would
    not fit in memory at once (:func:`fits_twice`), or where one cannot be started. A context
    manager: leaving it stops the helper."""

    def __init__(self, scenes, settings: dict, stand_ins: dict | None, out_dir: Path, variant: str,
                 jobs: int | None = None):
        self.scenes, self.settings, self.stand_ins, self.out_dir = list(scenes), settings, stand_ins, out_dir
        self.variant, self.jobs = variant, jobs
        self.helper: SceneHelper | None = None
        self.started = False

    def __enter__(self) -> "SceneSharing":
        return self

    def __exit__(self, *exc) -> None:
        if self.helper is not None:
            self.helper.close()  # stopped, also by an interrupt or an error: nothing of it is left

    def start(self, first: int) -> None:
        """Start the helper (once) for the scenes after ``first``, which this process computes."""
        if self.started:
            return
        self.started = True
        left = len(self.scenes) - first
        jobs = self.jobs if self.jobs is not None else default_jobs() if worth_a_helper(self.settings, left) else 1
        if jobs < 2 or left < 2 or not fits_twice(self.settings):
            return
        try:
            self.helper = SceneHelper(self.scenes, self.settings, self.stand_ins, self.out_dir, self.variant,
                                      claimed=first + 1)
        except (OSError, TypeError, ValueError):  # no temp folder, no process, or a stand-in JSON cannot hold
            self.helper = None

    def take(self, index: int, target: Path) -> dict | None:
        """The helper's entry of scene ``index`` (its images moved to ``target``), or ``None``:
        the scene is this process's to compute (no helper, claimed here, or the helper failed it)."""
        if self.helper is None or self.helper.claim(index):
            return None
        return self.helper.take(index, target)

