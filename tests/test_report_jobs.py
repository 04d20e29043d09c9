"""The report's helper process (phongvsphys/report_jobs.py): the same page from two processes
as from one; a scene the helper fails or never finishes is the report's own; an interrupted or
killed report leaves no helper running and no hand-off folder."""

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

import phongvsphys
from phongvsphys import report, report_jobs

ROOT = Path(__file__).resolve().parents[1]
SCENES = [str(ROOT / "scenes" / "lecture_point.xml"), str(ROOT / "scenes" / "phong_spheres.xml")]
TINY = {"size": 16, "spp": 2}
pytestmark = pytest.mark.slow


def _without_timings(value):
    """``value`` without what differs from run to run (seconds, whether read from a cache)."""
    if isinstance(value, dict):
        return {k: _without_timings(v) for k, v in value.items() if k not in ("seconds", "cached")}
    if isinstance(value, list):
        return [_without_timings(v) for v in value]
    return value


def _counting_render_scene(monkeypatch, helper_first: bool = False) -> tuple:
    """Count the scenes this process computes (the helper's are computed in another): the list
    of their paths, and the list of the report's helpers;
    ``helper_first``: before its first scene, wait until the helper has claimed the last one
    (else, at these tiny sizes, this process may reach it first and the helper computes nothing)."""
    calls, original, helpers = [], report._render_scene, []
    helper_type = report_jobs.SceneHelper
    monkeypatch.setattr(report_jobs, "SceneHelper",
                        lambda *a, **k: helpers.append(helper_type(*a, **k)) or helpers[-1])

    def counted(*args, **kwargs):
        if helper_first and not calls:
            kwargs["before_computing"]()  # the report starts its helper here (again: a no-op)
            last = helpers[0].folder / f"claim-{len(helpers[0].scenes) - 1}"
            deadline = time.monotonic() + 120
            while not last.exists():
                assert time.monotonic() < deadline and helpers[0].process.poll() is None, "the helper never started"
                time.sleep(0.01)
        calls.append(args[0])
        return original(*args, **kwargs)
    monkeypatch.setattr(report, "_render_scene", counted)
    return calls, helpers


def _broken_scene(folder: Path) -> str:
    path = folder / "broken.xml"
    path.write_text('<scene version="3.0.0"><bsdf type="no_such_bsdf" id="x"/></scene>')
    return str(path)


def test_two_processes_write_the_page_one_process_writes(tmp_path, monkeypatch):
    phongvsphys.set_variant("llvm_ad_rgb")
    alone = report.build_report(SCENES, tmp_path / "one", jobs=1, **TINY)
    calls, helpers = _counting_render_scene(monkeypatch, helper_first=True)
    shared = report.build_report(SCENES, tmp_path / "two", jobs=2, **TINY)
    assert calls == SCENES[:1]  # the helper computed the last scene
    assert _without_timings(shared["scenes"]) == _without_timings(alone["scenes"])
    for entry in alone["scenes"]:
        one, two = tmp_path / "one" / entry["name"], tmp_path / "two" / entry["name"]
        files = sorted(p.relative_to(one) for p in one.rglob("*") if p.is_file())
        assert files == sorted(p.relative_to(two) for p in two.rglob("*") if p.is_file())
        assert all((one / f).read_bytes() == (two / f).read_bytes() for f in files if f.suffix == ".exr")
    assert helpers[0].process.poll() is not None and not helpers[0].folder.exists()  # stopped, folder gone


def test_the_helper_renders_the_scenes_with_their_minus_D_values(tmp_path, monkeypatch):
    """The helper reads the report's settings from its job file: the scene it computes has the
    values given with -D (``parameters=``), as the report's own process would render it."""
    phongvsphys.set_variant("llvm_ad_rgb")
    values = {"ambient": "0", "intensity": "1.7"}  # lecture_point's; phong_spheres has neither
    alone = report.build_report(SCENES[::-1], tmp_path / "one", jobs=1, parameters=values, **TINY)
    calls, helpers = _counting_render_scene(monkeypatch, helper_first=True)
    shared = report.build_report(SCENES[::-1], tmp_path / "two", jobs=2, parameters=values, **TINY)
    assert calls == SCENES[-1:]  # the helper computed lecture_point, the last scene
    assert _without_timings(shared["scenes"]) == _without_timings(alone["scenes"])
    plain = report.build_report(SCENES[:1], tmp_path / "plain", jobs=1, **TINY)
    assert _without_timings(plain["scenes"][0]["budget"]) != _without_timings(shared["scenes"][1]["budget"])


def test_a_scene_the_helper_fails_fails_as_it_does_in_one_process(tmp_path, monkeypatch):
    phongvsphys.set_variant("llvm_ad_rgb")
    scenes = [SCENES[0], _broken_scene(tmp_path)]  # the helper takes the last one, and fails it
    alone = report.build_report(scenes, tmp_path / "one", jobs=1, **TINY)
    calls, _ = _counting_render_scene(monkeypatch, helper_first=True)
    shared = report.build_report(scenes, tmp_path / "two", jobs=2, **TINY)
    assert calls == scenes  # computed here again, so that its error reads as without a helper
    assert shared["failed"] == alone["failed"] == [scenes[1]]
    assert shared["scenes"][1]["error"] == alone["scenes"][1]["error"]


def test_a_helper_that_cannot_start_its_work_leaves_every_scene_to_the_report(tmp_path, monkeypatch):
    phongvsphys.set_variant("llvm_ad_rgb")
    original = report_jobs.SceneHelper
    # A variant the helper cannot set: it exits before claiming a scene.
    monkeypatch.setattr(report_jobs, "SceneHelper", lambda scenes, settings, stand_ins, out_dir, variant, **k:
                        original(scenes, settings, stand_ins, out_dir, "no_such_variant", **k))
    calls, helpers = _counting_render_scene(monkeypatch)
    data = report.build_report(SCENES, tmp_path / "out", jobs=2, **TINY)
    assert calls == SCENES and data["failed"] == [] and helpers[0].process.poll() not in (None, 0)


def test_a_helper_that_dies_mid_scene_gives_the_scene_back(tmp_path):
    helper = report_jobs.SceneHelper([(p, Path(p).stem) for p in SCENES], dict(TINY, seed=0), None, tmp_path,
                                     "llvm_ad_rgb", claimed=1)
    with helper:
        deadline = time.monotonic() + 120
        while not (helper.folder / "claim-1").exists():  # the helper has started the last scene
            assert time.monotonic() < deadline and helper.process.poll() is None
            time.sleep(0.01)
        helper.process.kill()
        started = time.monotonic()
        assert helper.take(1, tmp_path / "scene") is None
        assert time.monotonic() - started < 5 and not (tmp_path / "scene").exists()
    assert not helper.folder.exists()


def test_an_interrupted_report_stops_its_helper_and_removes_its_folder(tmp_path, monkeypatch):
    phongvsphys.set_variant("llvm_ad_rgb")
    helpers, original = [], report_jobs.SceneHelper
    monkeypatch.setattr(report_jobs, "SceneHelper", lambda *a, **k: helpers.append(original(*a, **k)) or helpers[-1])

    def interrupted(*args, before_computing=None, **kwargs):  # the helper started, then Ctrl-C
        before_computing()
        raise KeyboardInterrupt
    monkeypatch.setattr(report, "_render_scene", interrupted)
    with pytest.raises(KeyboardInterrupt):
        report.build_report(SCENES, tmp_path / "out", jobs=2, **TINY)
    assert len(helpers) == 1
    assert helpers[0].process.poll() is not None and not helpers[0].folder.exists()
    assert not (tmp_path / "out").exists()


def test_a_report_killed_outright_leaves_no_helper_running(tmp_path):
    """``kill -9`` of the report runs no ``finally``: the helper ends with its parent."""
    script = ("import os, sys\nfrom pathlib import Path\nfrom phongvsphys import report_jobs\n"
              f"scenes = [(p, Path(p).stem) for p in {SCENES!r}]\n"
              # 256 px: the helper's two scenes would take it a minute, far past the deadline below
              "helper = report_jobs.SceneHelper(scenes, {'size': 256, 'spp': 16, 'seed': 0}, None, Path('.'), "
              "'llvm_ad_rgb')\n"
              "print(helper.process.pid, helper.folder, flush=True)\nsys.stdin.read()\n")
    parent = subprocess.Popen([sys.executable, "-c", script], cwd=tmp_path, stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, text=True)
    pid, folder = parent.stdout.readline().split()
    parent.kill()
    parent.wait()
    deadline = time.monotonic() + 10
    while Path(f"/proc/{pid}").exists() and "zombie" not in _state(pid):
        assert time.monotonic() < deadline, "the helper outlived its report by 10 s"
        time.sleep(0.05)
    import shutil
    shutil.rmtree(folder, ignore_errors=True)  # what a killed report could not remove


def _state(pid) -> str:
    try:
        return Path(f"/proc/{pid}/status").read_text().split("State:")[1].splitlines()[0].lower()
    except (OSError, IndexError):
        return "zombie"


def test_two_budgets_run_at_once_only_where_both_fit_in_memory():
    settings = {"size": 256, "spp": 16, "seed": 0}
    need = 256 * 256 * 16 * 400  # commands.render.HACK_BYTES_PER_RAY bytes a ray, per budget
    assert report_jobs.fits_twice(settings, available=2 * need)
    assert not report_jobs.fits_twice(settings, available=2 * need - 1)
    assert report_jobs.fits_twice({"width": 64, "height": 32, "spp": 4}, available=10 ** 9)
    assert not report_jobs.fits_twice({"size": None, "spp": 16}, available=10 ** 12)  # the scene's own film
    assert not report_jobs.fits_twice({"size": 64, "spp": None}, available=10 ** 12)


def test_one_core_means_one_process(monkeypatch):
    monkeypatch.setattr(os, "cpu_count", lambda: 1)
    assert report_jobs.default_jobs() == 1
    monkeypatch.setattr(os, "cpu_count", lambda: 2)
    assert report_jobs.default_jobs() == 2


def test_left_to_choose_a_report_starts_a_helper_only_for_work_that_repays_it():
    default = {"size": 256, "spp": 16, "seed": 0}  # the report's default: 2^20 rays a scene
    assert report_jobs.worth_a_helper(default, 2) and not report_jobs.worth_a_helper(default, 1)
    assert not report_jobs.worth_a_helper({"size": 32, "spp": 4, "seed": 0}, 22)  # report --quick
    assert not report_jobs.worth_a_helper({"size": None, "spp": 16, "seed": 0}, 22)  # the scenes' own films


def test_a_report_read_from_the_cache_starts_no_helper(tmp_path, monkeypatch):
    """The helper starts at the first scene that is not in the scene cache: a second report
    with nothing changed (``make report`` again) reads every scene in one process."""
    phongvsphys.set_variant("llvm_ad_rgb")
    monkeypatch.setenv("PHONGVSPHYS_REPORT_CACHE", "1")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    _, helpers = _counting_render_scene(monkeypatch)
    report.build_report(SCENES, tmp_path / "first", jobs=2, **TINY)
    assert len(helpers) == 1
    again = report.build_report(SCENES, tmp_path / "again", jobs=2, **TINY)
    assert len(helpers) == 1 and all(entry["cached"] for entry in again["scenes"])
