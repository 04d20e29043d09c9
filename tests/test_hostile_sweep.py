"""Hostile input to sweeps (issue 20, part 2): nothing lost, nothing hangs, one clear line.

Each test reproduces one finding of the hostile review of the sweep (its item number in the
docstring) with specs and folders written into ``tmp_path``. Points that must be computed
are 16 x 16 px at 4 spp; where only the folder handling matters, the points fail before
rendering (``alpha = 0`` is refused by the rough conductor), which takes milliseconds.
"""

import json
import os

import phongvsphys  # noqa: F401  (first: libLLVM choice)

import pytest

from phongvsphys import cli
from phongvsphys.sweep.store import PointStore

#: Two points that fail at once (alpha = 0 is not a rough conductor): folder handling only.
FAST = """
title = "hostile: fast-failing points"
seed = 1
[base]
probe = "sphere_on_floor"
material = "roughconductor"
size = 16
spp = 4
[axes]
alpha = [0.0]
view_elevation = [10.0, 60.0]
"""

#: Two real points (rough gold), 16 x 16 px, 4 spp.
TWO = FAST.replace("alpha = [0.0]", "alpha = [0.3]")


def _write(tmp_path, text=FAST, name="spec.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _sweep(capsys, *args):
    """Run ``phongvsphys sweep ARGS``: (exit status, stderr)."""
    status = cli.main(["sweep", *map(str, args)])
    return (0 if status is None else status), capsys.readouterr().err


def _one_error_line(err: str, *words) -> None:
    lines = [line for line in err.splitlines() if line.startswith("phongvsphys: error: ")]
    assert len(lines) == 1, err
    assert "Traceback" not in err
    for word in words:
        assert word in lines[0], lines[0]


def _snapshot(folder):
    """Every file under ``folder`` with its bytes."""
    found = {}
    for root, _, files in os.walk(folder):
        for name in files:
            path = os.path.join(root, name)
            with open(path, "rb") as f:
                found[os.path.relpath(path, folder)] = f.read()
    return found


# ---- 1: the output folder ---------------------------------------------------------------

@pytest.mark.parametrize("files", [
    {"sweep.json": '{"mine": "my own notes"}'},
    {"atlas/atlas.json": '{"figures": []}', "atlas/points.parquet": "my data"},
    {"points": "a file of mine"},
    {"atlas": "a file of mine"},
    {"notes.txt": "my notes"},
])
def test_1_a_folder_holding_the_users_files_is_refused_up_front(tmp_path, capsys, files):
    """Item 1: a user's ``sweep.json``, ``atlas/`` files, or a file named ``points`` or
    ``atlas`` were replaced (exit 0) or gave a raw ``[Errno 17]`` after the first point.
    Now: exit 2, one line, and the folder exactly as it was (no ``sweep.json``, no ``points/``)."""
    out = tmp_path / "out"
    for name, text in files.items():
        (out / name).parent.mkdir(parents=True, exist_ok=True)
        (out / name).write_text(text)
    before = _snapshot(out)
    status, err = _sweep(capsys, _write(tmp_path), "--out", out, "--workers", "0")
    assert status == 2
    _one_error_line(err, str(out), "did not write")
    assert _snapshot(out) == before and sorted(os.listdir(out)) == sorted({n.split("/")[0] for n in files})


def test_1_home_and_a_report_folder_are_refused(tmp_path, capsys, monkeypatch):
    """Item 1: a sweep wrote into ``$HOME``, and into a report's folder (which ``report``
    then refused as holding files it did not write)."""
    home = tmp_path / "home"
    home.mkdir()
    monkeypatch.setenv("HOME", str(home))
    status, err = _sweep(capsys, _write(tmp_path), "--out", home, "--workers", "0")
    assert status == 2
    _one_error_line(err, "refusing to write into")
    assert os.listdir(home) == []
    report = tmp_path / "report"
    assert cli.main(["report", os.path.join(os.path.dirname(__file__), "..", "scenes", "lecture_point.xml"),
                     "--quick", "-q", "--size", "8", "--spp", "1", "-o", str(report)]) == 0
    capsys.readouterr()
    before = _snapshot(report)
    status, err = _sweep(capsys, _write(tmp_path), "--out", report, "--workers", "0")
    assert status == 2
    _one_error_line(err, "phongvsphys report")
    assert _snapshot(report) == before


def test_1_a_sweep_folder_phongvsphys_wrote_resumes(tmp_path, capsys):
    """Item 1: the checks must not refuse the sweep's own folder: a rerun (atlas drawn,
    points stored) computes nothing and exits 0."""
    spec = _write(tmp_path)
    out = tmp_path / "out"
    status, err = _sweep(capsys, spec, "--out", out, "--workers", "0", "--quiet")
    assert status == 0 and (out / "atlas" / "atlas.json").is_file(), err
    status, err = _sweep(capsys, spec, "--out", out, "--workers", "0", "--quiet")
    assert status == 0 and "0 computed (0 failed), 2 already stored" in err
