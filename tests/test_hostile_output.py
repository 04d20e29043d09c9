"""Issue 20, part 2 (the hostile review of the new surfaces): what the tools write, where and how.

Each test names the review's item it reproduces. A full disk, a device or a link at an output
path, permissions, foreign files, odd names, relative XDG paths and out-of-memory renders must
each give one clear line and leave whatever the user had exactly as it was.
"""

import errno
import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest
from helpers import one_error_line, snapshot

from phongvsphys import cli, output, report

ROOT = Path(__file__).resolve().parents[1]
POINT_SCENE = (ROOT / "scenes" / "lecture_point.xml").read_text()
TINY_ARGS = ["--quick", "--spp", "2", "--size", "16", "-q"]


def write_scene(folder: Path, name: str = "point.xml", text: str = POINT_SCENE) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    path.write_text(text)
    return path


def leftovers(folder: Path) -> list:
    return [p.name for p in folder.iterdir() if p.name.startswith(".phongvsphys-")]


# ---- 2: a full disk never replaces the previous report ----------------------------------

def _mitsuba_disk_full(path, *args, **kwargs):
    # What mi.Bitmap.write / mi.util.write_bitmap raise on a full tmpfs (checked on a 700 KB one).
    raise RuntimeError(f'[FileStream] "{path}": I/O error while attempting to write 8192 bytes: '
                       f'No space left on device')


def _python_write_error(code):
    def fails(path, *args, **kwargs):
        raise OSError(code, os.strerror(code), str(path))
    return fails


@pytest.mark.slow
@pytest.mark.parametrize("target, fake, needle", [
    ("_write_png", _mitsuba_disk_full, "the disk is full"),
    ("_budget_chart", _python_write_error(errno.ENOSPC), "the disk is full"),
    ("_budget_chart", _python_write_error(errno.EDQUOT), "disk quota"),
    ("_write_png", _python_write_error(errno.EIO), os.strerror(errno.EIO)),
])
def test_item2_write_error_in_a_scenes_images_keeps_the_old_report(tmp_path, monkeypatch, capsys, target, fake,
                                                                   needle):
    """A write error while a scene's images are written is no failure of that scene: the run
    stops, the previous report stays byte for byte, one line says why."""
    scene = write_scene(tmp_path / "scenes")
    out = tmp_path / "out"
    assert cli.main(["report", str(scene), *TINY_ARGS, "-o", str(out)]) == 0
    before = snapshot(out)
    capsys.readouterr()
    from phongvsphys import report_images

    # Where the page's code looks the writer up: the images module, and the report for the chart.
    monkeypatch.setattr(report_images if target == "_write_png" else report, target, fake)
    assert cli.main(["report", str(scene), *TINY_ARGS, "-o", str(out)]) in (1, 2)
    line = one_error_line(capsys.readouterr().err)
    assert needle in line and str(out) in line, line
    assert snapshot(out) == before
    assert not leftovers(tmp_path)


@pytest.mark.slow
def test_item2_full_disk_while_writing_the_page_keeps_the_old_report(tmp_path, monkeypatch, capsys):
    scene = write_scene(tmp_path / "scenes")
    out = tmp_path / "out"
    assert cli.main(["report", str(scene), *TINY_ARGS, "-o", str(out)]) == 0
    before = snapshot(out)
    capsys.readouterr()
    write_text = Path.write_text

    def full_for_the_page(self, *args, **kwargs):
        if self.name == "index.html":
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(self))
        return write_text(self, *args, **kwargs)

    monkeypatch.setattr(Path, "write_text", full_for_the_page)
    assert cli.main(["report", str(scene), *TINY_ARGS, "-o", str(out)]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert "the disk is full" in line and str(out) in line, line
    assert snapshot(out) == before
    assert not leftovers(tmp_path)


@pytest.mark.parametrize("fake", [_mitsuba_disk_full, _python_write_error(errno.ENOSPC)])
def test_item2_any_staged_output_names_a_full_disk_and_keeps_the_old_folder(tmp_path, fake):
    """The same for every command's folder (analyze, fit --all) and single file (render -o)."""
    out = tmp_path / "out"
    with output.staged_folder(out, "analyze") as staging:
        (staging / "old.png").write_text("old")
    before = snapshot(out)
    with pytest.raises(OSError, match="the disk is full") as caught:
        with output.staged_folder(out, "analyze") as staging:
            fake(staging / "new.png")
    assert str(out) in str(caught.value) and "kept" in str(caught.value)
    assert snapshot(out) == before and not leftovers(tmp_path)
    single = tmp_path / "single.exr"
    single.write_text("old")
    with pytest.raises(OSError, match="the disk is full"):
        with output.atomic_file(single, ".exr") as tmp:
            fake(tmp)
    assert single.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == ["out", "single.exr"]

# ---- 3: single-file outputs write regular files only; a link's target is written ---------

LEGACY = ROOT / "tests" / "data" / "legacy_phong_0.5.xml"
SPHERES = ROOT / "scenes" / "phong_spheres.xml"
RENDER = ["render", str(SPHERES), "--step", "lecture", "--size", "8", "--spp", "1", "-o"]


def single_file_commands(path: Path) -> dict:
    """Each command that writes one file, writing ``path``."""
    return {"render -o": [*RENDER, str(path)], "upgrade -o": ["upgrade", str(LEGACY), "-o", str(path)],
            "fit --json": ["fit", "roughconductor:alpha=0.1,material=Cu", "--quick", "-q", "--json", str(path)],
            "fit --xml": ["fit", "roughconductor:alpha=0.1,material=Cu", "--quick", "-q", "--xml", str(path)]}


@pytest.mark.parametrize("command", ["render -o", "upgrade -o", "fit --json", "fit --xml"])
@pytest.mark.parametrize("kind", ["fifo", "link to /dev/null"])
def test_item3_a_device_or_pipe_at_an_output_path_is_refused(tmp_path, capsys, private_cache, command, kind):
    path = tmp_path / "out.png"
    if kind == "fifo":
        os.mkfifo(path)
    else:
        path.symlink_to(os.devnull)
    null_before = os.stat(os.devnull)
    assert cli.main(single_file_commands(path)[command]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert "not a regular file" in line and str(path) in line, line
    if kind == "fifo":
        assert stat.S_ISFIFO(os.lstat(path).st_mode)
    else:
        assert path.is_symlink() and os.readlink(path) == os.devnull
    after = os.stat(os.devnull)
    assert stat.S_ISCHR(after.st_mode) and (after.st_ino, after.st_rdev) == (null_before.st_ino, null_before.st_rdev)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.png"]  # no temporary file left


@pytest.mark.parametrize("command, suffix", [("render -o", ".png"), ("upgrade -o", ".xml"), ("fit --json", ".json")])
def test_item3_a_link_at_an_output_path_writes_its_target(tmp_path, capsys, private_cache, command, suffix):
    """-o LINK writes the file the link points to (atomically, beside it); the link stays."""
    target = tmp_path / "real" / f"target{suffix}"
    target.parent.mkdir()
    target.write_text("old")
    link = tmp_path / f"link{suffix}"
    link.symlink_to(target)
    argv = single_file_commands(link)[command]
    assert cli.main(argv + (["--force"] if command in FORCE_COMMANDS else [])) == 0, capsys.readouterr().err
    assert link.is_symlink() and Path(os.readlink(link)) == target
    assert target.read_bytes() != b"old" and target.stat().st_size > 0
    assert sorted(p.name for p in target.parent.iterdir()) == [target.name]


#: Commands that refuse to replace an existing file without --force (item 6).
FORCE_COMMANDS = ("render -o", "upgrade -o")


# ---- 5: outputs keep the modes and groups the user gave them; new ones follow the umask ----

def another_gid() -> int | None:
    """A group this process may give its files other than its own (any, as root), or ``None``."""
    if os.geteuid() == 0:
        return 4242
    return next((g for g in os.getgroups() if g != os.getegid()), None)


@pytest.fixture
def umask_022():
    old = os.umask(0o022)
    yield
    os.umask(old)


def test_item5_a_rewritten_report_folder_keeps_its_mode_group_and_setgid(tmp_path, umask_022):
    out = tmp_path / "out"
    with output.staged_folder(out, "report") as staging:
        (staging / "index.html").write_text("old")
    gid = another_gid()
    if gid is not None:
        os.chown(out, -1, gid)
    os.chmod(out, 0o2775)  # after chown, which may clear setgid
    with output.staged_folder(out, "report") as staging:
        (staging / "scene").mkdir()
        (staging / "scene" / "a.png").write_text("new")
    assert stat.S_IMODE(out.stat().st_mode) == 0o2775
    if gid is not None:
        assert out.stat().st_gid == gid
        assert (out / "scene").stat().st_gid == gid and (out / "scene" / "a.png").stat().st_gid == gid


@pytest.mark.parametrize("mask, mode", [(0o022, 0o755), (0o027, 0o750)])
def test_item5_a_new_report_folder_follows_the_umask(tmp_path, mask, mode):
    old = os.umask(mask)
    try:
        with output.staged_folder(tmp_path / "out", "report") as staging:
            (staging / "index.html").write_text("new")
    finally:
        os.umask(old)
    assert stat.S_IMODE((tmp_path / "out").stat().st_mode) == mode


def test_item5_single_files_follow_the_umask_or_keep_their_mode(tmp_path, capsys, private_cache, umask_022):
    image = tmp_path / "new.png"
    assert cli.main([*RENDER, str(image)]) == 0, capsys.readouterr().err
    assert stat.S_IMODE(image.stat().st_mode) == 0o644
    numbers = tmp_path / "fit.json"
    numbers.write_text("old")
    os.chmod(numbers, 0o640)
    gid = another_gid()
    if gid is not None:
        os.chown(numbers, -1, gid)
    assert cli.main(single_file_commands(numbers)["fit --json"]) == 0, capsys.readouterr().err
    assert numbers.read_text() != "old"
    assert stat.S_IMODE(numbers.stat().st_mode) == 0o640
    if gid is not None:
        assert numbers.stat().st_gid == gid
    output.write_text_atomic(tmp_path / "plain.txt", "x")
    assert stat.S_IMODE((tmp_path / "plain.txt").stat().st_mode) == 0o644


# ---- 6: render -o / upgrade -o replace an existing file only with --force -----------------

@pytest.mark.parametrize("command", FORCE_COMMANDS)
@pytest.mark.parametrize("kind", ["file", "dangling link"])
def test_item6_an_existing_file_is_replaced_only_with_force(tmp_path, capsys, command, kind):
    path = tmp_path / ("mine.png" if command == "render -o" else "mine.xml")
    if kind == "file":
        path.write_text("the user's own file")
    else:
        path.symlink_to(tmp_path / "nowhere")
    argv = single_file_commands(path)[command]
    assert cli.main(argv) == 2
    line = one_error_line(capsys.readouterr().err)
    assert str(path) in line and "exists" in line and "--force" in line, line
    if kind == "file":
        assert path.read_text() == "the user's own file"
    else:
        assert path.is_symlink() and not path.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == [path.name]
    assert cli.main(argv + ["--force"]) == 0, capsys.readouterr().err
    assert path.exists() and path.read_bytes() != b"the user's own file"


# ---- 35: `render -o x/.exr` says what is wrong with the name --------------------------------

@pytest.mark.parametrize("name", [".exr", ".PNG"])
def test_item35_an_image_name_with_nothing_before_its_extension_is_named_as_such(tmp_path, capsys, name):
    path = tmp_path / "x" / name
    assert cli.main([*RENDER, str(path)]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert "no name before" in line and str(path) in line and "must end in" not in line, line
    assert not (tmp_path / "x").exists()


def test_item35_a_name_ending_in_the_extension_is_still_written(tmp_path, capsys):
    path = tmp_path / "a.b.EXR"
    assert cli.main([*RENDER, str(path)]) == 0, capsys.readouterr().err
    assert path.stat().st_size > 0


# ---- 34: an input path that exists but is no regular file is named as such -----------------

@pytest.mark.parametrize("kind, needle", [("folder", "is a folder"), ("device", "not a regular file"),
                                          ("fifo", "not a regular file")])
@pytest.mark.parametrize("command", ["upgrade", "fit TARGET", "fit --scene"])
def test_item34_an_input_that_is_no_regular_file_is_named_as_such(tmp_path, capsys, private_cache, command, kind,
                                                                  needle):
    path = tmp_path / "scene.xml"
    if kind == "folder":
        path.mkdir()
    elif kind == "fifo":
        os.mkfifo(path)  # never opened: a reader would wait forever
    else:
        path.symlink_to("/dev/zero")  # a name ending in .xml: the BSDF argument is read as a path
    good = write_scene(tmp_path / "good")
    argv = {"upgrade": ["upgrade", str(path), "-o", str(tmp_path / "new.xml")],
            "fit TARGET": ["fit", f"{path}#sphere_material", "--quick", "-q", "--json", str(tmp_path / "f.json")],
            "fit --scene": ["fit", f"{good}#sphere_material", "--quick", "-q", "--scene", str(path),
                            "-o", str(tmp_path / "new.xml")]}[command]
    assert cli.main(argv) == 2
    line = one_error_line(capsys.readouterr().err)
    assert needle in line and str(path) in line and "no such" not in line.lower(), line


# ---- 37: a relative XDG_CACHE_HOME is ignored (the XDG Base Directory specification) -------

@pytest.mark.parametrize("relative", ["cache", "./cache", "~/cache"])
def test_item37_a_relative_xdg_cache_home_is_ignored(tmp_path, monkeypatch, relative):
    from phongvsphys import backend

    home = tmp_path / "home"
    home.mkdir()
    monkeypatch.setenv("HOME", str(home))
    monkeypatch.setenv("XDG_CACHE_HOME", relative)
    monkeypatch.chdir(tmp_path)
    assert backend.cache_dir("fits") == home / ".cache" / "phongvsphys" / "fits"
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "absolute"))
    assert backend.cache_dir("fits") == tmp_path / "absolute" / "phongvsphys" / "fits"


# ---- 7: a render that cannot fit in memory is refused up front, not a segfault -------------

def run_limited(argv, address_space: int):
    """The CLI in a child process whose address space is limited to ``address_space`` bytes."""
    import resource

    def limit():
        resource.setrlimit(resource.RLIMIT_AS, (address_space, address_space))

    return subprocess.run([sys.executable, "-m", "phongvsphys.cli", *map(str, argv)], capture_output=True,
                          text=True, timeout=300, cwd=ROOT, preexec_fn=limit,
                          env={**os.environ, "PYTHONPATH": str(ROOT)})


@pytest.mark.slow
def test_item7_a_render_larger_than_the_memory_is_refused_naming_a_size_that_fits(tmp_path):
    image = tmp_path / "big.exr"
    argv = ["render", ROOT / "scenes" / "lecture_point.xml", "--step", "lecture", "--spp", "2", "-o", image]
    proc = run_limited([*argv, "--size", "4096"], 2 << 30)  # 2 GiB: 25 M rays need ~5 GB (it crashed, 139)
    assert proc.returncode == 2, (proc.returncode, proc.stderr[-2000:])
    line = one_error_line(proc.stderr)
    assert "memory" in line and "4096x3072" in line and "GB" in line, line
    fits = int(line.split("--size ")[1].split()[0])
    assert 64 <= fits < 4096
    assert not image.exists() and not list(tmp_path.iterdir())
    proc = run_limited([*argv, "--size", str(fits)], 2 << 30)  # the size it names does fit
    assert proc.returncode == 0, (proc.returncode, proc.stderr[-2000:])
    assert image.stat().st_size > 0
