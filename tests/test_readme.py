"""Every shell command of the README, as written: the cheap ones run (from a scratch folder that
sees the repository's scenes, sweeps and test data, so nothing is written into the checkout),
the ones that take minutes or need what a test cannot have (a Dask cluster, the user's own
plugin file) have their arguments parsed by the CLI itself, so a renamed or missing option
(``analyze ... -o``) fails here. A new command in the README must be classified below.
"""

import re
import shlex
import shutil
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"

#: Commands that run in full (seconds each).
RUN = {
    "phongvsphys --version",
    "phongvsphys scenes",
    "phongvsphys render scenes/cornell_box.xml --step lecture --match reference --size 32 --spp 4 -o lecture.png",
    "phongvsphys render scenes/cornell_box.xml --step fresnel --exposure 1 --size 32 --spp 4 -o reference.exr",
    "phongvsphys render scenes/lecture_point.xml --step lecture -D intensity=1.7 --size 32 --spp 4 -o brighter.png",
    "phongvsphys upgrade tests/data/legacy_phong_0.5.xml -o upgraded.xml",
    "phongvsphys report scenes/cornell_box.xml --quick --out reports/quick",
}
#: Commands whose arguments are parsed only, with the reason.
PARSE_ONLY = {
    "phongvsphys report --out reports": "every shipped scene: minutes",
    "phongvsphys doctor": "probes each libLLVM in a child process: seconds to a minute on a loaded machine",
    "phongvsphys analyze 'roughconductor:alpha=0.1,material=Au' 'phong:exponent=200,lobe=blinn' --out reports/analyze":
        "a minute of BSDF evaluations",
    "phongvsphys fit 'roughconductor:alpha=0.1,material=Cu' --lobe both --xml cu_as_phong.xml": "Adam fits: a minute",
    "phongvsphys fit --all --out reports/fit": "the whole table: many minutes",
    "phongvsphys sweep sweeps/gold_plastic.toml --out reports/sweep_gold_plastic": "36 budgets: a minute",
    "phongvsphys bench --json": "a benchmark: timed repetitions",
    "phongvsphys verify roughconductor:alpha=0.2 principled:roughness=0.3 --quick": "two BSDFs' chi-square tests",
    "phongvsphys verify my_bsdf:k=0.4 --plugin examples/my_bsdf.py -o reports/verify": "a BSDF's full chi-square tests",
    "phongvsphys verify scenes/phong_spheres.xml#phong_red --quick --json": "a BSDF's chi-square tests",
    "phongvsphys import tests/data/obj/cornell_box.obj -o cornell_box": "covered by tests/test_obj_import.py",
    "phongvsphys sweep sweeps/gold_plastic.toml --out DIR --scheduler tcp://SCHEDULER:8786 --variant cuda_ad_rgb":
        "needs a Dask cluster and a GPU",
}
#: Commands of other programs, with the reason they are not run here.
OTHER = {
    "make report": "the whole report: the suite's own target (checked to exist)",
    "make test": "the whole test suite (checked to exist)",
    "cd tests/data/mitsuba_0.3_cornell && phongvsphys upgrade -D geometry=geometry.xml scene.xml -o NEW/scene.xml": "",
    "dask scheduler --port 8786": "a Dask cluster",
    "dask worker tcp://SCHEDULER:8786 --nworkers 1 --nthreads 1": "a Dask cluster",
}


def readme_commands() -> list[str]:
    """The README's shell commands: each line of an indented or ``sh`` block that starts with
    ``phongvsphys``, ``make``, ``dask`` or ``cd`` (a ``$`` prompt stripped; the lines after a
    prompt are its output), its trailing comment removed."""
    commands, fence, prompted = [], None, False
    for line in README.read_text(encoding="utf-8").splitlines():
        if line.startswith("```"):
            fence, prompted = (None if fence else line[3:].strip()), False
            continue
        if fence is not None and fence not in ("sh", "bash", "shell"):
            continue
        if fence is None and not line.startswith("    "):
            prompted = False
            continue
        text = line.strip()
        if text.startswith("$ "):
            prompted, text = True, text[2:]
        elif prompted:
            continue  # a command's output
        if re.match(r"(phongvsphys|make|dask|cd) ", text + " "):
            text = re.sub(r"\s+#\s.*$", "", text)  # a comment ("# ..."), not a BSDF id ("FILE.xml#ID")
            commands.append(_normalised(text))
    return commands


def _normalised(command: str) -> str:
    return shlex.join(shlex.split(command)) if "&&" not in command else command


def test_every_readme_command_is_classified():
    known = {_normalised(c) for c in (*RUN, *PARSE_ONLY, *OTHER)}
    commands = readme_commands()
    assert len(commands) >= 20
    assert [c for c in commands if c not in known] == []
    assert sorted(known - set(commands)) == []  # nothing classified that the README no longer has


def test_the_make_targets_exist():
    targets = set(re.findall(r"^([a-z-]+):", (ROOT / "Makefile").read_text(encoding="utf-8"), flags=re.M))
    assert {"report", "test", "test-fast"} <= targets


def _parse(argv: list[str]):
    """Parse ``argv`` (after ``phongvsphys``) as the CLI does, invoking nothing: a usage error
    (``typer.exceptions.TyperException``) for an unknown option or a bad value."""
    import typer

    from phongvsphys.cli import app

    group = typer.main.get_command(app)
    name, *rest = argv
    with group.make_context("phongvsphys", []) as ctx:
        command = group.get_command(ctx, name)
        assert command is not None, f"no command {name!r}"
        with command.make_context(name, rest, parent=ctx):
            pass


@pytest.mark.slow
@pytest.mark.parametrize("command", sorted(c for c in PARSE_ONLY if "&&" not in c))
def test_the_readme_command_parses(command):
    _parse(shlex.split(command)[1:])


@pytest.mark.slow
def test_the_legacy_upgrade_in_its_folder_parses():
    _parse(["upgrade", "-D", "geometry=geometry.xml", "scene.xml", "-o", "NEW/scene.xml"])


@pytest.fixture(scope="module")
def scratch(tmp_path_factory):
    """A folder that sees the repository's inputs (scenes, sweeps, test data) and nothing else."""
    folder = tmp_path_factory.mktemp("readme")
    for name in ("scenes", "sweeps", "examples"):
        (folder / name).symlink_to(ROOT / name)
    shutil.copytree(ROOT / "tests" / "data", folder / "tests" / "data")  # upgrade writes beside its input
    return folder


@pytest.mark.slow
@pytest.mark.parametrize("command", sorted(RUN))
def test_the_readme_command_runs(command, scratch, monkeypatch, capsys):
    """The command as written, in-process (``phongvsphys.cli.main``): exit status 0 and, where it
    names an output, that output written."""
    import phongvsphys
    from phongvsphys.cli import main

    monkeypatch.chdir(scratch)
    argv = shlex.split(command)[1:]
    for flag in ("-o", "--out"):
        if flag in argv:
            target = scratch / argv[argv.index(flag) + 1]
            if target.is_file():
                target.unlink()  # a rerun of the module: render -o refuses a file that exists
    status = main(argv)
    phongvsphys.set_variant("llvm_ad_rgb")  # as conftest has it, whatever the command chose
    assert status == 0, capsys.readouterr().err
    for flag in ("-o", "--out"):
        if flag in argv:
            target = scratch / argv[argv.index(flag) + 1]
            assert target.exists() and (target.is_file() or any(target.iterdir())), target


def test_the_parse_check_catches_an_option_the_command_lacks():
    from typer.exceptions import TyperException  # what the CLI reports as a usage error (exit 2)

    with pytest.raises(TyperException, match="No such option"):
        _parse(["scenes", "--no-such-option"])
    with pytest.raises(TyperException):
        _parse(["render", "scenes/cornell_box.xml", "--step", "lecture", "--size", "0", "-o", "x.png"])  # min 1


def readme_python_blocks() -> list[str]:
    """The README's ``python`` code blocks, in order (a block may use the names an earlier one
    defined, as a reader running them one after the other would)."""
    blocks, current = [], None
    for line in README.read_text(encoding="utf-8").splitlines():
        if current is None and line.strip() == "```python":
            current = []
        elif current is not None and line.startswith("```"):
            blocks.append("\n".join(current))
            current = None
        elif current is not None:
            current.append(line)
    return blocks


@pytest.mark.slow
def test_the_readme_python_blocks_run_as_written(scratch):
    """Every Python block of the README, in a fresh interpreter in the scratch folder, one after
    the other in one namespace: exit status 0, and the files the blocks name are written."""
    import subprocess
    import sys

    blocks = readme_python_blocks()
    assert len(blocks) >= 3
    script = "\n\n".join(f"# --- README python block {i + 1}\n{block}" for i, block in enumerate(blocks))
    (scratch / "readme_blocks.py").write_text(script, encoding="utf-8")
    done = subprocess.run([sys.executable, "readme_blocks.py"], cwd=scratch, capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    for name in re.findall(r"write_bitmap\(\"([^\"]+)\"", script):
        assert (scratch / name).is_file(), name


# ---------------------------------------------------------------------------------------------
# The full tier: the commands above that take minutes, run as written. ``make test-readme``
# (``pytest --readme-full -m readme_full``) runs it; ``.ci/run`` runs it after ``make test``,
# which deselects it (its minutes would double the suite's).

#: Commands that run in the repository itself: ``make report`` needs its Makefile and writes its
#: ``reports/`` (ignored by git), and ``phongvsphys report --out reports`` after it reads the
#: scenes it cached (the cache keys hold the scenes' paths). The others run in the scratch folder.
IN_REPOSITORY = {"make report", "phongvsphys report --out reports"}
#: The commands of the full tier, in the order a reader would run them: the report first, since
#: the fits, sweep points and scene budgets it caches are what the later ones reuse.
FULL = ["make report", "phongvsphys report --out reports",
        *sorted(c for c in PARSE_ONLY if "SCHEDULER" not in c and c not in IN_REPOSITORY),
        "cd tests/data/mitsuba_0.3_cornell && phongvsphys upgrade -D geometry=geometry.xml scene.xml -o NEW/scene.xml"]


#: Commands whose documented exit status is not 0, with what their output must say: the README's
#: "What it found" table has Mitsuba 3.9.1's ``principled`` fail ``gradient`` and ``components``,
#: and ``verify`` exits 1 when a check fails.
EXPECTED_FAILURES = {
    "phongvsphys verify roughconductor:alpha=0.2 principled:roughness=0.3 --quick":
        (1, ["roughconductor(alpha=0.2): passed every check", "principled(roughness=0.3): FAILED",
             "gradient       FAIL", "components     FAIL"]),
}


def _full_environment(cache: Path) -> dict:
    """The environment of a reader's shell: the project's ``phongvsphys`` and ``dask`` first on
    the PATH, the report's scene cache on (conftest switches it off for the suite), one cache
    folder for the whole tier (``cache``) so that later commands reuse what earlier ones cached."""
    import os
    import sys

    env = dict(os.environ, PHONGVSPHYS_REPORT_CACHE="1", XDG_CACHE_HOME=str(cache))
    env["PATH"] = os.pathsep.join([str(Path(sys.executable).parent), env.get("PATH", "")])
    return env


@pytest.fixture(scope="module")
def full_cache(tmp_path_factory):
    return tmp_path_factory.mktemp("readme-cache")


def _written(command: str, folder: Path) -> list[Path]:
    """The outputs a command names (``-o``, ``--out``, ``--xml``), under ``folder``."""
    argv = shlex.split(command.split("&&")[-1])
    names = [argv[i + 1] for i, word in enumerate(argv[:-1]) if word in ("-o", "--out", "--xml")]
    if "&&" in command:
        folder = folder / shlex.split(command)[1]  # the "cd FOLDER" before it
    return [folder / name for name in names]


@pytest.mark.readme_full
@pytest.mark.parametrize("command", FULL)
def test_the_readme_command_runs_in_full(command, scratch, full_cache):
    """The command as written, in a shell: exit status 0 (or the documented one,
    :data:`EXPECTED_FAILURES`); every output it names written; the report's every scene
    computed; ``--json`` output that parses."""
    import json
    import subprocess

    folder = ROOT if command in IN_REPOSITORY else scratch
    done = subprocess.run(["bash", "-c", command], cwd=folder, env=_full_environment(full_cache),
                          capture_output=True, text=True, timeout=3600)
    status, words = EXPECTED_FAILURES.get(command, (0, []))
    assert done.returncode == status, (done.stdout[-2000:], done.stderr[-3000:])
    assert [w for w in words if w not in done.stdout] == [], done.stdout[-3000:]
    if command == "make report":
        data = json.loads((ROOT / "reports" / "report.json").read_text(encoding="utf-8"))
        assert len(data["scenes"]) == 22 and data["failed"] == []
        assert data["settings"]["size"] >= 256  # the readable default
        for name in ("analyze", "fit", "sweep_gold_plastic"):
            assert any((ROOT / "reports" / name).iterdir()), name
    for target in _written(command, folder):
        assert target.exists() and (target.is_file() or any(target.iterdir())), target
    if "--json" in command:
        json.loads(done.stdout)
    if command == "phongvsphys report --out reports":
        entries = json.loads((ROOT / "reports" / "report.json").read_text(encoding="utf-8"))["scenes"]
        assert all(e["cached"] for e in entries), "the report did not reuse make report's scenes"


def _cluster_sweep(command: str, out: Path, variant: str | None = None):
    """The README's three cluster commands, as written with ``SCHEDULER`` = this machine and
    ``DIR`` = ``out`` (and, with ``variant``, that variant for the README's ``cuda_ad_rgb``):
    a scheduler, one worker, the sweep, with an empty cache of their own beside ``out`` (so
    that the worker computes every point); the sweep's exit status and output."""
    import socket
    import subprocess
    import time

    env = _full_environment(out.parent / "cache")
    lines = [c for c in readme_commands() if c.startswith("dask ")] + [command]
    filled = [c.replace("SCHEDULER", "127.0.0.1").replace("DIR", str(out)) for c in lines]
    if variant is not None:
        filled[-1] = filled[-1].replace("cuda_ad_rgb", variant)
    with socket.socket() as probe:
        if probe.connect_ex(("127.0.0.1", 8786)) == 0:
            pytest.fail("port 8786 (the README's scheduler port) is taken on this machine")
    servers = [subprocess.Popen(shlex.split(c), env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
               for c in filled[:2]]
    try:
        time.sleep(2.0)
        assert all(s.poll() is None for s in servers), "the scheduler or the worker exited"
        return subprocess.run(shlex.split(filled[2]), env=env, capture_output=True, text=True, timeout=1800)
    finally:
        for server in servers:
            server.terminate()
        for server in servers:
            try:
                server.wait(timeout=30)
            except subprocess.TimeoutExpired:
                server.kill()


CLUSTER_SWEEP = next(c for c in PARSE_ONLY if "SCHEDULER" in c)


@pytest.mark.readme_full
@pytest.mark.needs_gpu
def test_the_readme_cluster_commands_run_as_written(tmp_path):
    """A scheduler, a worker and the sweep on ``cuda_ad_rgb``, as the README has them."""
    done = _cluster_sweep(CLUSTER_SWEEP, tmp_path / "sweep")
    assert done.returncode == 0, done.stderr[-3000:]
    _assert_every_point_stored(tmp_path / "sweep")


def _assert_every_point_stored(folder: Path):
    import json

    keys = json.loads((folder / "sweep.json").read_text(encoding="utf-8"))["keys"]
    assert len(keys) == 36  # sweeps/gold_plastic.toml's 2 x 3 x 3 x 2 points
    assert len(list((folder / "points").glob("*.parquet"))) == 36 and (folder / "atlas" / "atlas.json").is_file()


@pytest.mark.readme_full
def test_the_readme_cluster_commands_run_on_this_machines_variant(tmp_path):
    """The same three commands with the one change a machine without a GPU forces: the sweep's
    ``--variant`` is ``llvm_ad_rgb``. Every point is computed by the worker the README starts."""
    done = _cluster_sweep(CLUSTER_SWEEP, tmp_path / "sweep", variant="llvm_ad_rgb")
    assert done.returncode == 0, done.stderr[-3000:]
    assert "36 point(s)" in done.stdout + done.stderr and "failed 0, remaining 0" in done.stdout + done.stderr
    _assert_every_point_stored(tmp_path / "sweep")


@pytest.mark.readme_full
@pytest.mark.needs_browser
def test_the_default_report_fits_a_projector_and_a_laptop():
    """The page ``make report`` wrote above (256 px renders, 512 CSS px where shown at twice
    their size), in headless Chromium at 1024 and 1400 px: no horizontal scroll, no element past
    the right edge, no image taller than the window (tests/test_browser.py checks the same on a
    small report; this is the default one a reader opens)."""
    import time

    from helpers import headless_chromium

    page = ROOT / "reports" / "index.html"
    assert page.is_file(), "make report (the first test of this tier) wrote no page"
    driver = headless_chromium(1024, 900)
    try:
        driver.get(page.as_uri())
        deadline = time.monotonic() + 120.0  # every image loaded (a render's size is known once it is)
        while not driver.execute_script("return [...document.images].every(i => i.complete)"):
            assert time.monotonic() < deadline, "the page's images did not load in 120 s"
            time.sleep(0.2)
        for width in (1024, 1400):
            driver.set_window_size(width, 900)
            inner = driver.execute_script("return document.documentElement.clientWidth")
            assert driver.execute_script("return document.documentElement.scrollWidth") <= inner, width
            past = driver.execute_script(
                "return [...document.querySelectorAll('img, svg, table, figure, canvas')]"
                ".filter(e => e.getBoundingClientRect().right > arguments[0] + 1)"
                ".map(e => e.tagName + ' ' + (e.getAttribute('src') || e.className))", inner)
            assert past == [], (width, past[:5])
            tall = driver.execute_script(
                "return [...document.querySelectorAll('img')]"
                ".filter(e => e.getBoundingClientRect().height > window.innerHeight)"
                ".map(e => e.getAttribute('src'))")
            assert tall == [], (width, tall[:5])
        # The renders themselves (each step's preview at the matched exposure) are the 256 px default.
        sizes = driver.execute_script(
            "return [...document.querySelectorAll('img')]"
            ".filter(e => decodeURIComponent(e.getAttribute('src') || '').endsWith('@+0.png'))"
            ".map(e => Math.max(e.naturalWidth, e.naturalHeight))")
        assert len(sizes) >= 22 * 13 and min(sizes) == 256, sorted(set(sizes))
    finally:
        driver.quit()
