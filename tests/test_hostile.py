"""Hostile input (issue 10): nothing lost, nothing crashes, one clear line.

Each test reproduces one finding of the bad-input review (its item number in the name's
docstring) with scenes and files written into ``tmp_path``, and states what must hold.
"""

import html.parser
import json
import os
import re
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path
from urllib.parse import unquote, urljoin

import numpy as np
import pytest
from helpers import one_error_line, snapshot

from phongvsphys import backend, cli, error_budget, output, report
from phongvsphys.report import build_report

ROOT = Path(__file__).resolve().parents[1]
POINT_SCENE = (ROOT / "scenes" / "lecture_point.xml").read_text()
TINY = dict(spp=2, size=16)
TINY_ARGS = ["--spp", "2", "--size", "16"]


def write_scene(folder: Path, name: str, text: str = POINT_SCENE) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    path.write_text(text)
    return path


def without_emitters(text: str) -> str:
    while "<emitter" in text:
        start = text.index("<emitter")
        text = text[:start] + text[text.index("</emitter>", start) + len("</emitter>"):]
    return text


def run_child(code: str, env: dict, timeout: float = 300):
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True,
                          timeout=timeout, cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT), **env})


def nested_output(folder: Path, kind: str, files: dict) -> None:
    """A previous output of another command (e.g. the report's ``analyze/``), written as that command would."""
    with output.staged_folder(folder, kind) as staging:
        for name, text in files.items():
            (staging / name).write_text(text)


def dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


# ---- 2: the libLLVM probe cache can never make the process abort -----------------------

def test_item2_cached_works_for_a_library_known_to_fail_is_probed_again(tmp_path, monkeypatch):
    """A well-formed cache entry saying a libLLVM 15 works (drjit 1.5 aborts on 15) is not
    trusted: the library is probed again, and the probe (a non-library here) says no."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    fake = tmp_path / "libLLVM-15.so"
    fake.write_bytes(b"not a library")
    backend._store_cache({backend._cache_key(str(fake)): True})
    assert backend._load_cache() == {backend._cache_key(str(fake)): True}
    assert backend.known_to_fail(str(fake)) and not backend.known_to_fail(str(tmp_path / "libLLVM-19.so"))
    assert backend.probe_llvm(str(fake)) is False
    assert backend._load_cache()[backend._cache_key(str(fake))] is False


def test_item2_cache_key_follows_the_library_file_and_drjit_build(tmp_path):
    """A verdict belongs to one file: another size, mtime or inode gives another key."""
    lib = tmp_path / "libLLVM-19.so"
    lib.write_bytes(b"one")
    first = backend._cache_key(str(lib))
    assert backend._drjit_build() in first and backend._drjit_version() in first
    os.utime(lib, ns=(1, 1))
    second = backend._cache_key(str(lib))
    lib.unlink()
    lib.write_bytes(b"two!")
    assert len({first, second, backend._cache_key(str(lib))}) == 3


@pytest.mark.slow
@pytest.mark.needs_llvm_pair
def test_item2_forged_cache_marking_15_good_and_19_bad_does_not_abort(tmp_path):
    """The review's case: a cache marking the aborting library good and the working one bad.
    The child must still choose a working libLLVM and run a min/max kernel."""
    libs = backend._candidate_libraries()
    bad = [lib for lib in libs if backend.known_to_fail(lib)]
    good = [lib for lib in libs if not backend.known_to_fail(lib)]
    assert bad and good, f"this machine needs an old and a new libLLVM for this check: {libs}"
    cache = tmp_path / "cache"
    forge = run_child("""
        import json, sys
        from phongvsphys import backend
        libs = backend._candidate_libraries()
        forged = {backend._cache_key(None): False}
        forged.update({backend._cache_key(lib): backend.known_to_fail(lib) for lib in libs})
        backend._store_cache(forged)
        print(len(forged))
    """, {"XDG_CACHE_HOME": str(cache), "DRJIT_LIBLLVM_PATH": ""})
    assert forge.returncode == 0, forge.stderr
    proc = run_child("""
        import phongvsphys
        name = phongvsphys.set_variant()
        import drjit as dr, mitsuba as mi
        print("VARIANT", name, dr.minimum(mi.Float([1.0, 2.0]), 1.5))
    """, {"XDG_CACHE_HOME": str(cache), "DRJIT_LIBLLVM_PATH": "", "PHONGVSPHYS_VARIANT": ""})
    assert proc.returncode == 0, proc.stderr
    assert "LLVM ERROR" not in proc.stderr
    assert "VARIANT llvm_ad_rgb [1, 1.5]" in proc.stdout


# ---- 3-6: the report never loses a file ------------------------------------------------

def test_item3_folder_with_user_files_is_refused_and_untouched(tmp_path, capsys):
    scene = write_scene(tmp_path / "scenes", "lecture_point.xml")
    out = tmp_path / "out"
    (out / "lecture_point").mkdir(parents=True)
    (out / "lecture_point" / "my_notes.txt").write_text("mine")
    (out / "index.html").write_text("my own page")
    before = snapshot(out)
    assert cli.main(["report", str(scene), *TINY_ARGS, "-o", str(out)]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert "did not write" in line and "index.html" in line
    assert snapshot(out) == before


@pytest.mark.slow
def test_item3_user_file_inside_a_previous_reports_scene_folder_is_kept(tmp_path):
    """A previous report is replaced, but not if the user put a file in one of its folders."""
    scene = write_scene(tmp_path / "scenes", "lecture_point.xml")
    out = tmp_path / "out"
    build_report([str(scene)], out, **TINY)
    (out / "lecture_point" / "my_notes.txt").write_text("mine")
    with pytest.raises(ValueError, match="my_notes.txt"):
        build_report([str(scene)], out, **TINY)
    assert (out / "lecture_point" / "my_notes.txt").read_text() == "mine"


def test_item3_scene_folder_root_and_home_are_refused(tmp_path, monkeypatch):
    """`report tri.xml --out .` once deleted the scene's mesh folder `tri/`."""
    scenes = tmp_path / "scenes"
    scene = write_scene(scenes, "tri.xml")
    (scenes / "tri").mkdir()
    (scenes / "tri" / "mesh.ply").write_text("ply")
    home = tmp_path / "home"
    home.mkdir()
    monkeypatch.setenv("HOME", str(home))
    for out, needle in ((scenes, "holds the input"), (tmp_path, "holds the input"), (Path("/"), "refusing"),
                        (home, "refusing")):
        with pytest.raises(ValueError, match=needle):
            build_report([str(scene)], out, **TINY)
    assert (scenes / "tri" / "mesh.ply").read_text() == "ply"
    assert sorted(p.name for p in home.iterdir()) == []


@pytest.mark.slow
def test_item3_scene_named_like_nested_output_keeps_it(tmp_path):
    """A scene `analyze.xml` must not wipe `OUT/analyze/` (phongvsphys analyze's output):
    the report keeps it and puts the scene in `analyze-2/`; a rerun replaces only its own."""
    scene = write_scene(tmp_path / "scenes", "analyze.xml")
    out = tmp_path / "out"
    nested_output(out / "analyze", "analyze", {"summary.json": "{}"})
    analyze_before = snapshot(out / "analyze")
    for _ in range(2):
        data = build_report([str(scene)], out, **TINY)
        assert data["scenes"][0]["name"] == "analyze-2"
        assert snapshot(out / "analyze") == analyze_before
    manifest = output.read_manifest(out)
    assert manifest["kind"] == "report" and "analyze-2/fresnel.exr" in manifest["entries"]
    assert not any(e.startswith("analyze/") or e == "analyze" for e in manifest["entries"])
    # the nested output's own command may replace it, and the report is kept
    nested_output(out / "analyze", "analyze", {"summary.json": '{"new": 1}'})
    assert (out / "analyze" / "summary.json").read_text() == '{"new": 1}' and (out / "index.html").is_file()


def test_item3_another_commands_output_folder_is_refused(tmp_path):
    out = tmp_path / "fitout"
    nested_output(out, "fit", {"fit_table.json": "{}"})
    scene = write_scene(tmp_path / "scenes", "lecture_point.xml")
    with pytest.raises(ValueError, match="phongvsphys fit"):
        build_report([str(scene)], out, **TINY)
    assert (out / "fit_table.json").read_text() == "{}"


def test_item4_a_failing_run_never_removes_another_runs_result(tmp_path):
    """Two runs into the same new folder: B started first, A finished, then B failed.
    A's result stays; a later successful B replaces it whole (it is a previous output)."""
    out = tmp_path / "new"
    run_b = output.staged_folder(out, "report")
    staging_b = run_b.__enter__()
    (staging_b / "b.txt").write_text("B")
    with output.staged_folder(out, "report") as staging_a:
        (staging_a / "a.txt").write_text("A")
    assert run_b.__exit__(ValueError, ValueError("B failed"), None) is False  # B's error propagates
    assert snapshot(out) == {"a.txt": b"A", output.MANIFEST: (out / output.MANIFEST).read_bytes()}
    with output.staged_folder(out, "report") as staging_b2:
        (staging_b2 / "b.txt").write_text("B")
    assert sorted(snapshot(out)) == [output.MANIFEST, "b.txt"]
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".phongvsphys-")]


@pytest.mark.slow
def test_item4_swaps_into_one_folder_wait_for_each_other(tmp_path):
    """While one run swaps (it holds the lock on the folder and its parent), another run's
    swap into the same folder waits, then replaces the finished result whole."""
    out = tmp_path / "out"
    with output.staged_folder(out, "report") as staging:
        (staging / "index.html").write_text("A")
    with output._locked([tmp_path, out]):
        child = subprocess.Popen([sys.executable, "-c", textwrap.dedent(f"""
            from phongvsphys import output
            with output.staged_folder({str(out)!r}, "report") as staging:
                (staging / "index.html").write_text("B")
        """)], cwd=ROOT, env={**os.environ, "PYTHONPATH": str(ROOT)}, stderr=subprocess.PIPE, text=True)
        deadline = time.monotonic() + 60
        while not list(tmp_path.glob(f".phongvsphys-staging-{child.pid}@*")) and time.monotonic() < deadline:
            time.sleep(0.1)  # until the child has built its result and goes for the lock
        time.sleep(1.0)
        assert child.poll() is None and (out / "index.html").read_text() == "A"  # waiting, nothing touched
    assert child.wait(timeout=120) == 0, child.stderr.read()
    assert (out / "index.html").read_text() == "B"


def test_item5_a_failed_swap_leaves_the_old_folder_whole(tmp_path, monkeypatch):
    """The final move fails (here: the folder swap itself): the old report and the nested
    output are exactly as before, and no staging folder is left."""
    out = tmp_path / "out"
    with output.staged_folder(out, "report") as staging:
        (staging / "index.html").write_text("old page")
        (staging / "scene").mkdir()
        (staging / "scene" / "a.png").write_text("old image")
    nested_output(out / "analyze", "analyze", {"summary.json": "{}"})
    before = snapshot(out)

    def fails(a, b):
        raise OSError(16, "Device or resource busy")

    monkeypatch.setattr(output, "_exchange", fails)
    with pytest.raises(OSError, match="busy"):
        with output.staged_folder(out, "report") as staging:
            (staging / "index.html").write_text("new page")
            (staging / "scene").mkdir()
            (staging / "scene" / "b.png").write_text("new image")
    assert snapshot(out) == before
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".phongvsphys-")]


def test_item5_success_swaps_the_whole_folder(tmp_path):
    """After a rerun the folder is the new one (another inode), holding exactly the new
    files and the carried nested output: nothing of the old report is mixed in."""
    out = tmp_path / "out"
    with output.staged_folder(out, "report") as staging:
        (staging / "index.html").write_text("old")
        (staging / "only_old.png").write_text("old")
    nested_output(out / "fit", "fit", {"fit_table.json": "{}"})
    inode = out.stat().st_ino
    with output.staged_folder(out, "report") as staging:
        (staging / "index.html").write_text("new")
    assert out.stat().st_ino != inode
    assert sorted(p.name for p in out.iterdir()) == [output.MANIFEST, "fit", "index.html"]
    assert (out / "index.html").read_text() == "new" and (out / "fit" / "fit_table.json").read_text() == "{}"


def test_item6_stale_staging_of_dead_runs_is_removed_live_ones_kept(tmp_path):
    host = output._HOST
    stale = tmp_path / f".phongvsphys-staging-{dead_pid()}@{host}-abcd1234"
    stale_old = tmp_path / f".phongvsphys-old-{dead_pid()}@{host}-abcd1234"
    sleeper = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        live = tmp_path / f".phongvsphys-staging-{sleeper.pid}@{host}-abcd1234"
        other_host = tmp_path / f".phongvsphys-staging-{dead_pid()}@elsewhere{host}-abcd1234"
        for folder in (stale, stale_old, live, other_host):
            folder.mkdir()
            (folder / "half.exr").write_text("x")
        with output.staged_folder(tmp_path / "out", "report") as staging:
            (staging / "index.html").write_text("page")
        assert not stale.exists() and not stale_old.exists()
        assert (live / "half.exr").exists() and (other_host / "half.exr").exists()
    finally:
        sleeper.kill()
        sleeper.wait()


def test_item6_sigterm_cleans_up_like_ctrl_c(tmp_path):
    """A run killed by SIGTERM half-way removes its staging folder and creates nothing."""
    out = tmp_path / "deep" / "out"
    proc = subprocess.Popen([sys.executable, "-c", textwrap.dedent(f"""
        import sys, time
        from phongvsphys import output
        with output.staged_folder({str(out)!r}, "report") as staging:
            (staging / "half.exr").write_text("x")
            print(staging, flush=True)
            time.sleep(60)
    """)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT,
        env={**os.environ, "PYTHONPATH": str(ROOT)})
    line = proc.stdout.readline().strip()
    assert line, proc.communicate()[1]
    staging = Path(line)
    assert staging.is_dir() and staging.name.startswith(".phongvsphys-staging-")
    proc.send_signal(signal.SIGTERM)
    proc.wait(timeout=60)
    assert proc.returncode != 0
    assert not staging.exists() and not out.exists() and not (tmp_path / "deep").exists()


def test_item6_cli_exits_143_on_sigterm_during_a_report(tmp_path, monkeypatch, capsys):
    scene = write_scene(tmp_path / "scenes", "lecture_point.xml")

    def terminated_while_rendering(*args, **kwargs):
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(30)  # the handler raises here
        raise AssertionError("SIGTERM was not handled")

    monkeypatch.setattr(error_budget, "budget", terminated_while_rendering)
    assert cli.main(["report", str(scene), *TINY_ARGS, "-o", str(tmp_path / "out")]) == 143
    err = capsys.readouterr().err
    assert "phongvsphys: terminated" in err and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scenes"]
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL


# ---- 7: links no scheme can hijack ----------------------------------------------------

class _Links(html.parser.HTMLParser):
    def __init__(self):
        super().__init__()
        self.links = []

    def handle_starttag(self, tag, attrs):
        self.links += [value for name, value in attrs if name in ("href", "src")]


@pytest.mark.slow
@pytest.mark.parametrize("name", ["javascript:alert(1).xml", "a\"<>&'#?%b.xml"])
def test_item7_links_of_hostile_scene_names_are_relative_paths(tmp_path, name):
    """Every link on the page is `./`-prefixed and percent-encoded, so a scene named
    `javascript:alert(1)` cannot become a script URL, and each link names a written file."""
    scene = write_scene(tmp_path / "scenes", name)
    out = tmp_path / "out"
    build_report([str(scene)], out, **TINY)
    parser = _Links()
    page = (out / "index.html").read_text()
    parser.feed(page)
    files = [link for link in parser.links if not link.startswith("#")]
    # and the links the page's script sets as image sources (its JSON blob of each step's files)
    for blob in re.findall(r'<script type="application/json" class="images">(.*?)</script>', page, re.S):
        for image in json.loads(blob):
            files += [image["exr"], *image["png"].values()] + ([image["delta"]] if image["delta"] else [])
    assert len(files) >= 11 * 6 + 1  # each of the 11 steps' exr and 5 png previews, and the budget chart
    for link in files:
        assert link.startswith("./") and ":" not in link and "?" not in link and "#" not in link, link
        assert urljoin("https://host/r/index.html", link).startswith("https://host/r/"), link
        assert (out / unquote(link[2:])).is_file(), link
    assert output.relative_link("javascript:alert(1)", "x.png") == "./javascript%3Aalert%281%29/x.png"
    with pytest.raises(ValueError, match="plain name"):
        output.relative_link("..", "x.png")


# ---- 8: strict JSON, and the page says why a figure is missing -------------------------

def strict_loads(text: str):
    def refuse(constant):
        raise AssertionError(f"non-standard JSON constant {constant}")
    return json.loads(text, parse_constant=refuse)


def test_item8_scene_without_emitters_gives_null_with_a_reason(tmp_path):
    """No light: every image is black, so the relative error over lit pixels and the ratio
    of means are 0/0. They are null in report.json, with the reason, and the page says it."""
    scene = write_scene(tmp_path / "scenes", "dark.xml", without_emitters(POINT_SCENE))
    out = tmp_path / "out"
    build_report([str(scene)], out, **TINY)
    data = strict_loads((out / "report.json").read_text())
    for step in data["scenes"][0]["budget"]["chain"]:
        comparison = step["delta"]
        assert comparison["flip"] == 0.0  # identical (black) images
        assert comparison["relative_error"] is None and comparison["mean_ratio"] is None
        assert comparison["undefined"]["relative_error"] == report.UNDEFINED_REASONS["relative_error"]
        assert comparison["undefined"]["mean_ratio"] == report.UNDEFINED_REASONS["mean_ratio"]
    page = (out / "index.html").read_text()
    assert not re.search(r"\bnan\b", page.lower())  # no figure printed as NaN
    assert report.UNDEFINED_REASONS["relative_error"] in page


@pytest.mark.slow
def test_item8_emitter_of_intensity_1e38_gives_no_infinity(tmp_path):
    """1e38 W/sr overflows float32 in the unattenuated lecture render: its mean is +inf,
    so a ratio of means is infinite. report.json stays strict JSON and says so."""
    scene = write_scene(tmp_path / "scenes", "huge.xml",
                        POINT_SCENE.replace('name="intensity" value="0.85"', 'name="intensity" value="1e38"'))
    out = tmp_path / "out"
    build_report([str(scene)], out, **TINY)
    text = (out / "report.json").read_text()
    data = strict_loads(text)
    reasons = [c["delta"]["undefined"] for c in data["scenes"][0]["budget"]["chain"] if "undefined" in c["delta"]]
    assert reasons and all("infinite" in why for r in reasons for why in r.values())
    assert "infinite" in (out / "index.html").read_text()


def test_item8_strict_json_helper():
    import numpy as np
    data = {"a": float("nan"), "b": [1.0, float("inf")], "c": np.float32("-inf"), "d": np.array([0.5, np.nan]),
            "e": {"f": 2}}
    clean = output.strict_json(data, {"a": "no lit pixels"})
    assert clean == {"a": None, "b": [1.0, None], "c": None, "d": [0.5, None], "e": {"f": 2},
                     "undefined": {"a": "no lit pixels",
                                   "c": "undefined: -infinite (overflow beyond the floating-point range)"}}
    assert strict_loads(output.dumps_strict(data)) == output.strict_json(data)


# ---- 12: Ctrl-C and SIGTERM: one line, 130 / 143 --------------------------------------

def test_item12_ctrl_c_inside_a_drjit_custom_op_is_an_interrupt(tmp_path, monkeypatch, capsys):
    """`mi.render` runs in `dr.custom`: a Ctrl-C in its Python code arrives as a RuntimeError
    whose cause is the KeyboardInterrupt. The CLI says `interrupted`, exit 130, no traceback."""
    import drjit as dr
    import mitsuba as mi

    class InterruptedOp(dr.CustomOp):
        def eval(self, x):
            raise KeyboardInterrupt()

    def interrupted_render(*args, **kwargs):
        dr.custom(InterruptedOp, mi.Float(1.0))

    scene = write_scene(tmp_path / "scenes", "lecture_point.xml")
    monkeypatch.setattr(error_budget, "budget", interrupted_render)
    with pytest.raises(RuntimeError, match="drjit.custom"):
        interrupted_render()
    out = tmp_path / "out"
    assert cli.main(["report", str(scene), *TINY_ARGS, "-o", str(out)]) == 130
    err = capsys.readouterr().err
    assert err.strip().splitlines()[-1] == "phongvsphys: interrupted" and "Traceback" not in err
    assert not out.exists()


def test_item12_plain_ctrl_c_prints_interrupted(monkeypatch, capsys, tmp_path):
    def ctrl_c(*args, **kwargs):
        raise KeyboardInterrupt()

    scene = write_scene(tmp_path / "scenes", "lecture_point.xml")
    monkeypatch.setattr(error_budget, "budget", ctrl_c)
    assert cli.main(["report", str(scene), *TINY_ARGS, "-o", str(tmp_path / "out")]) == 130
    assert "phongvsphys: interrupted" in capsys.readouterr().err


# ---- 13: a damaged fit table is left out with a note -----------------------------------

GOOD_ROW = {"target": "roughconductor(alpha=0.1)", "lobe": "blinn", "fitted_diffuse": [0.4] * 3,
            "fitted_specular": [1.0] * 3, "fitted_exponent": 347.7, "analytic_exponent": 198.0,
            "unconstrained_exponent": None, "fit_relative_error": 0.71, "analytic_relative_error": 0.74}


@pytest.mark.parametrize("content", [
    "[]", '{"rows": "abc"}', json.dumps({"rows": [dict(GOOD_ROW, fitted_exponent="many")]}),
    json.dumps({"rows": [dict(GOOD_ROW, fitted_specular="1/1/1")]}), '{"rows": [1, 2]}',
    json.dumps({"rows": [GOOD_ROW], "image_fit": {"flip": "x"}}), "{broken", "\xff\xfe",
])
def test_item13_damaged_fit_table_is_treated_as_absent(tmp_path, content):
    (tmp_path / "fit").mkdir()
    (tmp_path / "fit" / "fit_table.json").write_bytes(content.encode("latin-1"))
    sections = report._brdf_sections(tmp_path)
    assert sections["fit_rows"] == [] and sections["image_fit"] is None
    assert len(sections["notes"]) == 1 and "fit_table.json is damaged" in sections["notes"][0]


def test_item13_a_sound_fit_table_is_read(tmp_path):
    (tmp_path / "fit").mkdir()
    rows = [GOOD_ROW, dict(GOOD_ROW, undefined={"unconstrained_exponent": "undefined: the fit diverged"})]
    output.write_json_strict(tmp_path / "fit" / "fit_table.json", {"rows": rows, "seconds": 3.0})
    sections = report._brdf_sections(tmp_path)
    assert sections["notes"] == [] and sections["fit_rows"][0]["n_fit"] == 347.7
    assert report._figure(sections["fit_rows"][0], "n_fit", "%.4g") == "347.7"
    assert report._figure(sections["fit_rows"][0], "n_free", "%.4g") == "n/a"
    assert report._figure(sections["fit_rows"][1], "n_free", "%.4g") == "undefined: the fit diverged"


# ---- 16: correct, readable messages ----------------------------------------------------

def test_item16_device_as_scene_is_named_correctly(capsys, tmp_path):
    assert cli.main(["report", "/dev/null", *TINY_ARGS, "-o", str(tmp_path / "out")]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert "not a regular file" in line and "/dev/null" in line and "not found" not in line


def test_item16_a_huge_error_message_is_cut():
    message = "bad spec " + "x" * 100_000
    line = cli._one_line(message)
    assert len(line) < cli.MAX_ERROR_CHARS + 40
    assert line.startswith("bad spec x") and line.endswith(f"({len(message) - cli.MAX_ERROR_CHARS} characters cut)")
    assert cli._one_line("short\n  message") == "short message"


@pytest.mark.slow
def test_item16_nonexistent_libllvm_path_is_named_not_scalar(tmp_path):
    proc = subprocess.run([sys.executable, "-m", "phongvsphys.cli", "analyze", "--quick", "diffuse", "--out",
                           str(tmp_path / "a")], capture_output=True, text=True, timeout=300, cwd=ROOT,
                          env={**os.environ, "DRJIT_LIBLLVM_PATH": "/nonexistent", "PHONGVSPHYS_VARIANT": "",
                               "XDG_CACHE_HOME": str(tmp_path / "cache")})
    assert proc.returncode == 2, proc.stderr
    line = one_error_line(proc.stderr)
    assert "DRJIT_LIBLLVM_PATH=/nonexistent cannot be loaded" in line and "no such file" in line
    assert "scalar" not in line and "libllvm19" in line


# ---- 17: a nonexistent HOME is not created ---------------------------------------------

@pytest.mark.slow
def test_item17_missing_home_is_not_created(tmp_path):
    """Probe cache, drjit's kernel cache and matplotlib's must not create a missing HOME."""
    home = tmp_path / "no" / "home"
    env = {k: v for k, v in os.environ.items() if k not in ("XDG_CACHE_HOME", "DRJIT_CACHE_DIR", "MPLCONFIGDIR")}
    env.update(HOME=str(home), PYTHONPATH=str(ROOT), PHONGVSPHYS_VARIANT="")
    proc = subprocess.run([sys.executable, "-c", textwrap.dedent("""
        import phongvsphys
        from phongvsphys import backend
        print("CACHE", backend._cache_file())
        phongvsphys.set_variant("llvm_ad_rgb")
        import drjit as dr, mitsuba as mi
        print("MIN", dr.minimum(mi.Float([1.0, 2.0]), 1.5))
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        plt.plot([0, 1])
        plt.savefig(__import__("os").devnull, format="png")
    """)], capture_output=True, text=True, timeout=300, cwd=ROOT, env=env)
    assert proc.returncode == 0, proc.stderr
    assert "CACHE None" in proc.stdout and "MIN [1, 1.5]" in proc.stdout
    assert not (tmp_path / "no").exists()


@pytest.mark.slow
@pytest.mark.parametrize("name", ["index.html.xml", "report.json.xml"])
def test_item15_scene_named_like_the_reports_own_files(tmp_path, name):
    """A scene `index.html.xml` rendered, then failed with "Is a directory": its folder
    would have been `index.html/`. Scene folders never take the report's own names."""
    scene = write_scene(tmp_path / "scenes", name)
    out = tmp_path / "out"
    data = build_report([str(scene)], out, **TINY)
    stem = name[:-len(".xml")]
    assert data["scenes"][0]["name"] == f"{stem}-2"
    assert (out / "index.html").is_file() and (out / "report.json").is_file()
    assert (out / f"{stem}-2").is_dir()


# ======================================================================================
# Issue 20, part 2: the hostile review of the new surfaces (item numbers as in the issue)
# ======================================================================================

def looking_away(text: str) -> str:
    """The scene with its camera turned to look away from every shape."""
    start = text.index("<lookat")
    end = text.index("/>", start) + 2
    return text[:start] + '<lookat origin="0, 0, 4" target="0, 0, 10" up="0, 1, 0"/>' + text[end:]


@pytest.mark.slow
def test_review2_item12_a_scene_whose_camera_sees_no_object_is_named_not_a_keyerror(tmp_path):
    """No material in view: budget() says so in one sentence naming the scene (was ``KeyError:
    'masks'``), and in a report the other scenes still render."""
    away = write_scene(tmp_path / "scenes", "away.xml", looking_away(POINT_SCENE))
    with pytest.raises(ValueError, match="no object .*visible"):
        error_budget.budget(str(away), **TINY)
    good = write_scene(tmp_path / "scenes", "good.xml")
    data = build_report([str(away), str(good)], tmp_path / "out", **TINY)
    assert data["failed"] == [str(away)]
    entries = {entry["name"]: entry for entry in data["scenes"]}
    assert "no object" in entries["away"]["error"] and entries["good"].get("status") != "failed"


@pytest.mark.parametrize("scale", [1e19, 1e20, 1e30, 1e37])
def test_review2_item30_shade_is_finite_and_scale_free_for_huge_finite_positions(scale):
    """Positions of 1e20 (float32 squares them past 3.4e38) gave NaN. Under ambient and
    directional light only directions matter, so a scene scaled by ``scale`` (points, eye,
    and normals of length ``scale``) shades exactly as at scale 1; a point light as far
    away (quadratic ``f_att``, or ``1/d^2``) contributes nothing and nothing turns NaN."""
    from phongvsphys import AmbientLight, DirectionalLight, Material, PointLight, shade

    material = Material(ambient=0.1, diffuse=0.6, specular=0.3, shininess=40.0)
    points = np.array([[0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [0.0, 0.3, -0.2]])
    normals = np.array([[0.0, 0.0, 1.0], [0.0, 0.6, 0.8], [0.3, 0.0, 0.9]])
    eye = np.array([0.2, 0.5, 3.0])
    lights = [AmbientLight(0.2), DirectionalLight((0.3, -1.0, -1.0), 1.0)]
    far_light = PointLight(tuple(scale * np.array([0.0, 1.0, 2.0])), 10.0, attenuation=(1.0, 0.0, 1.0))
    for convention in ("lecture", "opengl", "physical"):
        reference = shade(points, normals, eye, material, lights, convention=convention)
        assert np.all(reference > 0.0)
        scaled = shade(points * scale, normals * scale, eye * scale, material, lights, convention=convention)
        np.testing.assert_allclose(scaled, reference, rtol=1e-5, err_msg=convention)
        with_far_light = shade(points * scale, normals, eye * scale, material, lights + [far_light],
                               convention=convention)
        np.testing.assert_allclose(with_far_light, reference, rtol=1e-5, err_msg=convention)


@pytest.mark.parametrize("meta, arrays", [
    ({"x": 1}, {}),                                                   # KeyError 'fit' before
    ({"row": {}, "fit": {"diffuse": 5}, "residual": {}}, {}),         # TypeError / KeyError
    ({"row": {}, "fit": {}, "residual": {}}, {"loss_history": np.zeros(3)}),
])
def test_review2_item16_a_fit_cache_entry_with_foreign_contents_is_a_miss(tmp_path, capsys, monkeypatch, meta, arrays):
    """A valid ``.npz`` with the wrong contents under a fit's key is a miss (the README says a
    foreign entry is one), not ``KeyError: 'fit'``: the fit runs again and the entry is healed."""
    import phongvsphys.fitting.cache as fit_cache

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    argv = ["fit", "phong:exponent=30,lobe=blinn,diffuse_reflectance=0.2,specular_reflectance=0.3",
            "--quick", "--lobe", "blinn", "--json", str(tmp_path / "fit.json")]
    assert cli.main(argv) == 0, capsys.readouterr().err
    first = json.loads((tmp_path / "fit.json").read_text())
    entries = list(fit_cache.default_cache_dir().glob("*.npz"))
    assert entries
    for entry in entries:
        np.savez(entry, meta=json.dumps(meta), **arrays)
    assert cli.main(argv) == 0, capsys.readouterr().err
    assert json.loads((tmp_path / "fit.json").read_text())[0]["fitted_exponent"] == first[0]["fitted_exponent"]
    assert cli.main(argv) == 0  # the healed entry reads back


@pytest.mark.parametrize("poison", [[], [float("nan"), float("nan")], [0.5], ["x", 1], [7.0, -3.0]])
def test_review2_item20_a_poisoned_albedo_cache_is_measured_again(tmp_path, monkeypatch, poison):
    """Entries ``[]`` or NaN in ``albedo.json`` broke scenes with internal messages ("not
    enough values to unpack", non-finite weights) and were never re-measured. A damaged entry
    is measured again (the same value as a clean cache gives) and the file is healed, with a
    warning that names the cache file."""
    import warnings

    from phongvsphys import albedo

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.setattr(albedo, "_MEASURED", albedo._MeasuredAlbedos())
    albedo.coated_albedo.cache_clear()
    clean = albedo.coated_albedo(0.04, 0.2)
    path = tmp_path / "cache" / "phongvsphys" / "albedo.json"
    entries = json.loads(path.read_text())
    assert len(entries) == 1
    path.write_text(json.dumps({key: poison for key in entries}))
    monkeypatch.setattr(albedo, "_MEASURED", albedo._MeasuredAlbedos())
    albedo.coated_albedo.cache_clear()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        again = albedo.coated_albedo(0.04, 0.2)
    assert again == clean
    assert any(str(path) in str(w.message) for w in caught), [str(w.message) for w in caught]
    assert json.loads(path.read_text()) == entries


def test_review2_item18_running_out_of_memory_is_one_line_not_a_traceback(monkeypatch, capsys):
    """A MemoryError (``bench`` at its largest ``--pixels`` with 64 lights) printed a traceback:
    it is one line that says memory ran out and what to make smaller, exit status 2."""
    from phongvsphys import bench

    def exhausted(**kwargs):
        raise MemoryError()

    monkeypatch.setattr(bench, "run_benchmark", exhausted)
    status = cli.main(["bench", "--pixels", str(2 ** 26), "--lights", "64"])
    line = one_error_line(capsys.readouterr().err)
    assert status == 2 and "out of memory" in line and "smaller" in line


def test_review2_warnings_print_as_one_line_without_source(monkeypatch, capsys):
    """A warning raised while a command runs prints as ``phongvsphys: warning: ...``, one line,
    not Python's ``file:line: UserWarning`` with the source line under it."""
    import warnings

    from phongvsphys import bench

    def warns(**kwargs):
        warnings.warn("something to know\nsecond line", UserWarning)
        raise ValueError("stop here")

    monkeypatch.setattr(bench, "run_benchmark", warns)
    assert cli.main(["bench"]) == 2
    err = capsys.readouterr().err
    assert "phongvsphys: warning: something to know second line" in err.splitlines()
    assert "UserWarning" not in err and "warnings.warn" not in err


@pytest.mark.parametrize("arguments, fragment", [
    (["--stand-in", "no_such_bsdf=roughplastic:alpha=0.2"], "no_such_bsdf"),
    (["--stand-in", "sphere_material=roughplastic:alpha=0.2", "--stand-in", "sphere_material=diffuse"],
     "given twice"),
])
def test_review2_item21_an_unknown_or_repeated_stand_in_id_is_refused(tmp_path, capsys, arguments, fragment):
    """``--stand-in`` with an id no scene has was ignored silently (the command filtered ids per
    scene before the library's check), and a repeated id silently took the last: both are bad
    input, one line and exit 2, before any rendering; nothing is written."""
    scene = write_scene(tmp_path / "scenes", "point.xml")
    out = tmp_path / "out"
    status = cli.main(["report", str(scene), "-q", "-o", str(out), *TINY_ARGS, *arguments])
    line = one_error_line(capsys.readouterr().err)
    assert status == 2 and fragment in line and "--stand-in" in line
    assert not out.exists()
    if "no_such_bsdf" in fragment:
        assert "sphere_material" in line  # the ids there are, to pick from


@pytest.mark.slow
def test_review2_item26_scenes_named_analyze_and_fit_do_not_take_over_the_brdf_sections(tmp_path, capsys,
                                                                                       monkeypatch):
    """Scenes ``analyze.xml`` / ``fit.xml`` got the folders ``analyze/`` and ``fit/``: from the
    second run on the page showed their renders as the BRDF analysis and the fit table, and
    ``analyze --out R/analyze`` was refused. Those names are the other commands': a scene
    never takes them."""
    from phongvsphys import plots

    def undrawn(analyses, curves, out_dir):  # whether analyze may write there, not its drawing (4 s)
        (out_dir / "albedo.png").write_bytes(b"undrawn")
        return [out_dir / "albedo.png"]

    monkeypatch.setattr(plots, "plot_analyses", undrawn)
    scenes = [write_scene(tmp_path / "scenes", name) for name in ("analyze.xml", "fit.xml")]
    out = tmp_path / "out"
    for _ in range(2):
        data = build_report([str(s) for s in scenes], out, **TINY)
    assert {entry["name"] for entry in data["scenes"]}.isdisjoint({"analyze", "fit"})
    assert data["brdf"]["analysis_figures"] == [] and data["brdf"]["fit_figures"] == []
    assert not (out / "analyze").exists() and not (out / "fit").exists()
    assert cli.main(["analyze", "diffuse:reflectance=0.5", "--quick", "-q", "--out", str(out / "analyze")]) == 0, \
        capsys.readouterr().err


@pytest.mark.slow
def test_review2_item38_an_interrupted_redraw_of_an_atlas_leaves_the_old_one_whole(tmp_path, monkeypatch, capsys):
    """``report`` redraws a stale nested sweep's atlas; it drew into the live ``atlas/`` folder,
    so an interrupt (or a full disk) midway left a half-drawn atlas. It is drawn beside it and
    swapped in whole: interrupted, the old atlas is byte for byte what it was."""
    from phongvsphys.sweep import atlas

    spec = tmp_path / "spec.toml"
    spec.write_text('[base]\nprobe = "sphere_on_floor"\nmaterial = "roughconductor"\n'
                    '[axes]\nalpha = [0.1, 0.3]\nview_elevation = [20, 50]\n')
    out = tmp_path / "report" / "sweep"
    assert cli.main(["sweep", str(spec), "--out", str(out), "--quick", "--workers", "0"]) in (0, None), \
        capsys.readouterr().err
    before = snapshot(out / "atlas")
    assert "atlas.json" in before and any(name.endswith(".png") for name in before)

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(atlas, "_line", interrupted)  # drawn after the heatmaps: midway
    with pytest.raises(KeyboardInterrupt):
        atlas.write_atlas(out)
    assert snapshot(out / "atlas") == before
    assert [p.name for p in out.iterdir() if p.name.startswith(".atlas-")] == []  # nothing half-drawn left
    monkeypatch.undo()
    entry = atlas.write_atlas(out)  # and a redraw that completes replaces it whole
    assert (out / entry["figures"][0]["png"]).is_file() and (out / "atlas" / "atlas.json").is_file()


def test_review2_item34_a_spec_or_scene_that_is_no_regular_file_is_named_as_such(tmp_path, capsys):
    """``sweep FOLDER`` and ``scene = "/dev/zero"`` said "no such file" of paths that exist:
    a folder is called a folder, a device a device."""
    folder = tmp_path / "specs"
    folder.mkdir()
    assert cli.main(["sweep", str(folder), "--out", str(tmp_path / "a")]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert "is a folder" in line and "no such" not in line
    spec = tmp_path / "device.toml"
    spec.write_text('[base]\nscene = "/dev/zero"\n[axes]\nspp = [1, 2]\n')
    assert cli.main(["sweep", str(spec), "--out", str(tmp_path / "b")]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert "base.scene" in line and "not a regular file" in line and "no such" not in line


@pytest.mark.slow
def test_review2_item38_what_a_killed_atlas_drawing_left_does_not_lock_the_sweep_folder(tmp_path, capsys):
    """A drawing folder left by a killed ``write_atlas`` is the sweep's own: the sweep folder is
    still accepted for a rerun (not refused as holding a user's files), and the next drawing
    removes it."""
    from phongvsphys.sweep import atlas
    from phongvsphys.sweep.store import check_sweep_folder

    spec = tmp_path / "spec.toml"
    spec.write_text('[base]\nprobe = "sphere_on_floor"\nmaterial = "roughconductor"\n[axes]\nalpha = [0.1, 0.3]\n')
    out = tmp_path / "sweep"
    assert cli.main(["sweep", str(spec), "--out", str(out), "--quick", "--workers", "0"]) in (0, None), \
        capsys.readouterr().err
    left = out / ".atlas-drawing-killed"
    left.mkdir()
    (left / "map.png").write_bytes(b"half a picture")
    assert check_sweep_folder(out) == str(out)
    atlas.write_atlas(out)
    assert not left.exists()
