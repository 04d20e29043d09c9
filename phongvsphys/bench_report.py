"""How long the report takes (issue 16, item 4): ``report --quick`` of one scene, and the whole
report at its default settings, each run twice in fresh processes (the first with an empty
cache folder, the second reading what the first stored), beside their targets.

Each run is ``phongvsphys report ...`` (``phongvsphys.cli.main``) into a temporary folder, timed wall-clock
from the start of the process (imports included: what a user waits for).
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: Issue 16's targets, seconds: ``report --quick`` warm; the whole report warm and cold.
TARGET_QUICK_WARM_S, TARGET_FULL_WARM_S, TARGET_FULL_COLD_S = 10.0, 60.0, 150.0
QUICK_SCENE = Path(__file__).resolve().parents[1] / "scenes" / "cornell_box.xml"


def _timed_report(arguments: list[str], cache_home: str | None = None) -> float:
    """Seconds of one ``phongvsphys report`` with ``arguments``, in a fresh process;
    ``cache_home``: its ``XDG_CACHE_HOME`` (default: the user's)."""
    import os

    from .errors import UserError

    environment = dict(os.environ, **({"XDG_CACHE_HOME": cache_home} if cache_home else {}))
    with tempfile.TemporaryDirectory(prefix="phongvsphys-bench-report-") as folder:
        started = time.perf_counter()
        done = subprocess.run([sys.executable, "-c", "import sys; from phongvsphys.cli import main; "
                               "sys.exit(main(sys.argv[1:]))", "report", *arguments, "--out",
                               str(Path(folder) / "report")], capture_output=True, text=True, env=environment)
        seconds = time.perf_counter() - started
    if done.returncode != 0:
        last = (done.stderr.strip().splitlines() or ["no output"])[-1]
        raise UserError(f"the report benchmark failed: {last}")
    return seconds


def run_report_benchmark(full: bool = True) -> dict:
    """Wall-clock seconds of ``report --quick`` (the Cornell box) twice and, with ``full``, of
    the whole report at its default settings twice: ``{"quick": [first, second], "full":
    [first, second] or None, "targets": {...}}``. Each pair runs with a cache folder of its own,
    empty at the first run: the first computes every scene (the caches cold, but for Dr.Jit's
    compiled kernels), the second reads them (:mod:`phongvsphys.report_cache`)."""
    def pair(arguments):
        with tempfile.TemporaryDirectory(prefix="phongvsphys-bench-cache-") as cache_home:
            return [_timed_report(arguments, cache_home) for _ in range(2)]

    quick = pair([str(QUICK_SCENE), "--quick"])
    whole = pair([]) if full else None
    return {"quick": quick, "full": whole,
            "targets": {"quick_warm_s": TARGET_QUICK_WARM_S, "full_warm_s": TARGET_FULL_WARM_S,
                        "full_cold_s": TARGET_FULL_COLD_S}}


def format_report_benchmark(figures: dict) -> str:
    """The report's lines of ``phongvsphys bench``."""
    t = figures["targets"]
    quick = figures["quick"]
    lines = ["report (fresh processes, wall-clock, imports included):",
             f"  report --quick {QUICK_SCENE.name}: {quick[0]:.1f} s cold, {quick[1]:.1f} s again "
             f"(target warm <= {t['quick_warm_s']:.0f} s)"]
    if figures["full"]:
        first, again = figures["full"]
        lines.append(f"  report (every shipped scene, default settings): {first:.1f} s cold "
                     f"(target cold <= {t['full_cold_s']:.0f} s), {again:.1f} s again (target warm <= "
                     f"{t['full_warm_s']:.0f} s)")
    return "\n".join(lines)
