"""How much the error budget costs beyond the Mitsuba renders it needs (issue 16, item 1).

:func:`run_budget_benchmark` measures, for each scene, in one fresh process (so that each
scene's peak memory is its own and no scene warms another's caches):

1. ``renders``: the Mitsuba renders :func:`phongvsphys.error_budget.budget` makes (every step
   of :data:`~phongvsphys.error_budget.MITSUBA_STEPS`, at both seeds, and the validation's
   ``direct`` renders where it takes more samples than the budget), timed alone on the
   budget's own scenes and stand-ins (a first ``direct`` render of one pixel loads the
   kernels, untimed, as the budget's first render would find them);
2. ``budget``: :func:`~phongvsphys.error_budget.budget` at the same size, samples and seed,
   from the scene file to its :class:`~phongvsphys.budget_records.Budget` (loading, stand-ins,
   hack, Mitsuba's renders, every figure, Shapley), wall-clock;
3. ``peak_rss``: the process's peak resident set (``getrusage``) over both.

The ratio ``budget / renders`` has the target :data:`TARGET_RATIO`, the peak memory
:data:`TARGET_PEAK_MB` (issue 16). The machine's load changes both times alike (they run in
one process, one after the other), the ratio much less than either.
"""

from __future__ import annotations

import json
import resource
import subprocess
import sys
import time
from pathlib import Path

#: Issue 16's targets: the budget in at most 1.5x its Mitsuba renders, in at most 1.5 GB.
TARGET_RATIO, TARGET_PEAK_MB = 1.5, 1536.0
#: The scenes benchmarked: the Cornell box and a scene lit by an environment map.
SCENES = ("cornell_box.xml", "environment_occlusion.xml")
SCENE_FOLDER = Path(__file__).resolve().parents[1] / "scenes"


def _mitsuba_renders(scene, size: int, spp: int, seed: int) -> float:
    """Seconds of the Mitsuba renders ``budget(scene, size=size, spp=spp, seed=seed)`` makes, alone."""
    from .error_budget import MITSUBA_STEPS, VALIDATION_SPP, _mitsuba_render, _prepare, _seeds

    prepared = _prepare(scene, None, None, spp, seed, size, None)
    seeds = _seeds(int(seed))
    _mitsuba_render(prepared.phong_scene, {"type": "direct"}, 1, seeds[0])  # kernels loaded, untimed
    started = time.perf_counter()
    for side, integrator in MITSUBA_STEPS.values():
        for s in seeds:
            _mitsuba_render(prepared.scene_of(side), integrator, prepared.source.spp, s)
    if VALIDATION_SPP > prepared.source.spp:
        for s in seeds:
            _mitsuba_render(prepared.phong_scene, {"type": "direct"}, VALIDATION_SPP, s)
    return time.perf_counter() - started


def measure(scene, size: int = 256, spp: int = 64, seed: int = 0) -> dict:
    """The figures of one scene in this process (see the module docstring)."""
    from .backend import set_tool_variant
    from .error_budget import budget

    variant = set_tool_variant(None)
    renders = _mitsuba_renders(str(scene), size, spp, seed)
    started = time.perf_counter()
    result = budget(str(scene), size=size, spp=spp, seed=seed)
    seconds = time.perf_counter() - started
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # KiB on Linux
    return {"scene": Path(scene).name, "width": result.width, "height": result.height, "spp": spp, "seed": seed,
            "variant": variant, "renders_s": renders, "budget_s": seconds, "ratio": seconds / renders,
            "parts_s": dict(result.seconds), "peak_rss_mb": peak,
            "target_ratio": TARGET_RATIO, "target_peak_mb": TARGET_PEAK_MB}


def run_budget_benchmark(scenes=None, size: int = 256, spp: int = 64, seed: int = 0) -> list:
    """:func:`measure` of each scene (default :data:`SCENES`) in a fresh Python process; a list of dicts."""
    from .errors import UserError

    out = []
    for scene in scenes or [SCENE_FOLDER / name for name in SCENES]:
        done = subprocess.run([sys.executable, "-m", "phongvsphys.bench_budget", str(scene), str(size), str(spp),
                               str(seed)], capture_output=True, text=True)
        if done.returncode != 0:
            last = (done.stderr.strip().splitlines() or ["no output"])[-1]
            raise UserError(f"the budget benchmark of {scene} failed: {last}")
        out.append(json.loads(done.stdout.strip().splitlines()[-1]))
    return out


def format_budget_report(figures: list) -> str:
    """The budget's lines of ``phongvsphys bench``: ratio and peak memory beside their targets."""
    lines = ["error budget (budget() / its Mitsuba renders alone, same process; peak resident memory):"]
    for f in figures:
        parts = ", ".join(f"{k} {v:.1f}" for k, v in f["parts_s"].items() if k != "total")
        lines.append(f"  {f['scene']} {f['width']}x{f['height']} {f['spp']} spp: budget {f['budget_s']:.1f} s, "
                     f"renders {f['renders_s']:.1f} s, ratio {f['ratio']:.1f}x (target <= {f['target_ratio']}x); "
                     f"peak {f['peak_rss_mb']:.0f} MB (target <= {f['target_peak_mb']:.0f} MB)  [{parts} s]")
    return "\n".join(lines)


if __name__ == "__main__":  # one scene, in its own process: python -m phongvsphys.bench_budget SCENE SIZE SPP SEED
    print(json.dumps(measure(sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), int(sys.argv[4]))))
