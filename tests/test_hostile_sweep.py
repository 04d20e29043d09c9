"""Hostile input to sweeps (issue 20, part 2): nothing lost, nothing hangs, one clear line.

Each test reproduces one finding of the hostile review of the sweep (its item number in the
docstring) with specs and folders written into ``tmp_path``. Points that must be computed
are 16 x 16 px at 4 spp; where only the folder handling matters, the points fail before
rendering (Mitsuba has no measured conductor ``Xx``), which takes a fraction of a second.
"""

import contextlib
import json
import os
import socket
import threading
import time

import phongvsphys  # noqa: F401  (first: libLLVM choice)

import pytest

from phongvsphys import cli
from phongvsphys.sweep.store import PointStore

#: Two points that fail at once (no conductor "Xx" to load): folder handling only.
FAST = """
title = "hostile: fast-failing points"
seed = 1
[base]
probe = "sphere_on_floor"
material = "roughconductor"
conductor = "Xx"
size = 16
spp = 4
[axes]
alpha = [0.2]
view_elevation = [10.0, 60.0]
"""

#: Two real points (rough gold), 16 x 16 px, 4 spp.
TWO = FAST.replace('conductor = "Xx"', 'conductor = "Au"').replace("fast-failing points", "two gold points")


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


@pytest.mark.slow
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


# ---- 11, 14, 24, 27, 28: the spec -------------------------------------------------------

def _parse_error(text) -> str:
    from phongvsphys.sweep import parse_spec

    with pytest.raises(ValueError) as info:
        parse_spec(text, "bad.toml")
    message = str(info.value)
    assert message.startswith("bad.toml: ") and "\n" not in message and len(message) < 500, message
    return message


@pytest.mark.parametrize("change, named", [
    (("view_elevation = [10.0, 60.0]", "view_elevation = {min = 10, max = 60, num = 1000000000}"),
     "axes.view_elevation.num"),
    (("alpha = [0.2]\nview_elevation = [10.0, 60.0]",
      "k_d = {min = 0, max = 1, num = 1000}\nk_s = {min = 0, max = 1, num = 1000}\n"
      "n = {min = 1, max = 100, num = 1000}"), "more than 100000 points"),
    (("[axes]", '[sampling]\nmethod = "sobol"\npoints = 1000000000\n[axes]'), "sampling.points"),
    (("[axes]", '[sampling]\nmethod = "halton"\npoints = 1000000000\n[axes]'), "sampling.points"),
])
def test_11_a_huge_sweep_is_counted_before_it_is_built(change, named):
    """Item 11: ``num = 1e9`` allocated 7.45 GiB in ``linspace``, three axes of 1000 values
    built 1e9 dicts before the limit was checked, and Sobol / Halton had no limit at all.
    Now the count comes from the spec: refused at once, naming the key."""
    text = FAST.replace(*change)
    if "view_elevation = [" in text and "sampling" in text:
        text = text.replace("view_elevation = [10.0, 60.0]", "view_elevation = {min = 10, max = 60}")
    if "k_d = {" in text:
        text = text.replace('material = "roughconductor"', 'material = "phong"')
    assert named in _parse_error(text)


@pytest.mark.parametrize("change, named", [
    (('probe = "sphere_on_floor"', 'probe = ["sphere_on_floor"]'), "base.probe"),
    (('probe = "sphere_on_floor"', 'probe = {name = "sphere_on_floor"}'), "base.probe"),
    (("size = 16", "size = inf"), "base.size"),
    (("size = 16", 'size = "big"'), "base.size"),
    (("size = 16", "size = 1e30"), "base.size"),
    (("size = 16", "size = nan"), "base.size"),                    # item 28
    (("spp = 4", "spp = 0"), "base.spp"),
    (('material = "roughconductor"', "material = 3"), "base.material"),
    (('material = "roughconductor"', 'material = "velvet"'), "base.material"),
    (("seed = 1", "seed = 1\n[sampling]\nmethod = \"grid\""), None),   # a valid spec, for contrast
])
def test_14_28_a_value_of_the_wrong_type_is_one_line_naming_the_key(change, named):
    """Items 14 and 28: ``probe = [...]`` or a table (unhashable: TypeError), ``size = inf``
    (OverflowError), ``size = "big"``, ``size = 1e30`` (a pyarrow OverflowError after
    ``sweep.json`` was written), ``size = nan`` ("cannot convert float NaN to integer")."""
    from phongvsphys.sweep import parse_spec

    text = FAST.replace(*change)
    if named is None:
        assert len(parse_spec(text, "good.toml").points()) == 2
        return
    assert named in _parse_error(text)


@pytest.mark.parametrize("axis, named", [
    ("alpha = {min = 0.1, max = inf, num = 3}", "axes.alpha.max"),
    ("alpha = {min = -inf, max = 0.5, num = 3}", "axes.alpha.min"),
    ("alpha = {min = nan, max = 0.5, num = 3}", "axes.alpha.min"),
    ("alpha = [0.1, inf]", "axes.alpha"),
    ("alpha = [0.1, nan]", "axes.alpha"),
    ("alpha = [0.1, 2.0]", "axes.alpha"),                          # outside the probe's range
    ("size = [16, 1e30]", "axes.size"),
    ("spp = {min = 1, max = 1e30, num = 2}", "axes.spp.max"),
    ("light_distance = [0.5, 4.0]", "axes.light_distance"),         # inside the sphere
])
def test_24_a_non_finite_or_out_of_range_axis_is_refused(axis, named):
    """Item 24: a range bound of ``inf`` was accepted (the grid became ``[0.1, inf, nan]``);
    values outside a parameter's range failed only point by point, after the sweep began."""
    text = FAST.replace("alpha = [0.2]", axis)
    for key in ("size", "spp"):
        if axis.startswith(key):
            text = text.replace(f"{key} = {16 if key == 'size' else 4}\n", "")
    assert named in _parse_error(text)


@pytest.mark.parametrize("base, axis, named", [
    ('material = "phong"', "alpha = [0.1, 0.3]", "axes.alpha"),
    ('material = "roughconductor"', "n = [10.0, 50.0]", "axes.n"),
    ('material = "roughconductor"', "ior = {min = 1.2, max = 2, num = 2}", "axes.ior"),
    ('material = "roughconductor"\nlight = "point"', "light_size = [0.5, 1.0]", "axes.light_size"),
])
def test_27_an_axis_the_material_ignores_is_refused(base, axis, named):
    """Item 27: ``alpha`` on a ``phong`` material was swept (and not even range-checked):
    every point the same image. Now one line naming the axis and what uses it; an axis used
    by one of the materials on a material axis is fine."""
    from phongvsphys.sweep import parse_spec

    text = FAST.replace('material = "roughconductor"', base).replace("alpha = [0.2]", axis)
    message = _parse_error(text)
    assert named in message and "ignore" in message
    mixed = text.replace(base.splitlines()[0], "").replace("[axes]", '[axes]\nmaterial = ["phong", '
                                                           '"roughconductor", "roughplastic"]')
    if "light_size" not in axis:
        assert len(parse_spec(mixed, "mixed.toml").points()) == 3 * 2 * 2


def test_14_a_bad_value_on_the_command_line_writes_nothing(tmp_path, capsys):
    """Item 14: ``size = 1e30`` left a lone ``sweep.json`` behind a pyarrow OverflowError."""
    spec = _write(tmp_path, TWO.replace("size = 16", "size = 1e30"))
    status, err = _sweep(capsys, spec, "--out", tmp_path / "out", "--workers", "0")
    assert status == 2
    _one_error_line(err, "base.size")
    assert not (tmp_path / "out").exists()


# ---- 19: the variant, and retrying failed points ----------------------------------------

def _cuda_works() -> bool:
    from phongvsphys import backend

    return backend.cuda_available()


@pytest.mark.parametrize("variant", ["scalar_rgb", "llvm_ad_spectral",
                                     pytest.param("cuda_ad_rgb", marks=pytest.mark.skipif(
                                         _cuda_works(), reason="a GPU works here: cuda_ad_rgb is usable"))])
def test_19_an_unusable_variant_is_refused_up_front(tmp_path, capsys, variant):
    """Item 19: ``--variant scalar_rgb`` (or ``cuda_ad_rgb`` without a GPU) stored every
    point as failed and exited 0. Now refused as ``report`` refuses it: exit 2, one line,
    nothing written."""
    status, err = _sweep(capsys, _write(tmp_path, TWO), "--out", tmp_path / "out", "--workers", "0",
                         "--variant", variant)
    assert status == 2
    _one_error_line(err, variant)
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_19_retry_failed_recomputes_the_points_stored_as_failed(tmp_path, capsys):
    """Item 19: the variant is not in a point's key, so points stored as failed (by a run in
    a variant that could not render) were never computed again. ``--retry-failed`` does."""
    from phongvsphys.sweep import load_spec

    spec_path = _write(tmp_path, TWO)
    out = tmp_path / "out"
    status, err = _sweep(capsys, spec_path, "--out", out, "--workers", "0", "--quiet", "--no-atlas")
    assert status == 0 and "2 computed (0 failed)" in err
    store = PointStore(out)
    first = store.table().to_pylist()
    # What a run in an unusable variant left behind: the same points, stored as failed.
    for point in load_spec(spec_path).points():
        store.write({"key": point.key, "index": point.index, "status": "failed",
                     "error": "RuntimeError: the variant could not render", **point.params})
    status, err = _sweep(capsys, spec_path, "--out", out, "--workers", "0", "--quiet", "--no-atlas")
    assert status == 0 and "0 computed (0 failed), 2 already stored" in err
    status, err = _sweep(capsys, spec_path, "--out", out, "--workers", "0", "--quiet", "--no-atlas",
                         "--retry-failed")
    assert status == 0 and "2 computed (0 failed), 0 already stored" in err, err
    rows = store.table().to_pylist()
    assert [r["status"] for r in rows] == ["ok", "ok"]
    assert [r["total.ciede2000"] for r in rows] == pytest.approx([r["total.ciede2000"] for r in first], rel=1e-5)
    status, err = _sweep(capsys, spec_path, "--out", out, "--workers", "0", "--quiet", "--no-atlas",
                         "--retry-failed")
    assert status == 0 and "0 computed (0 failed), 2 already stored" in err  # ok points are kept


# ---- 23: damaged point files ------------------------------------------------------------

def _damage(path, how):
    import pyarrow as pa
    import pyarrow.parquet as pq

    if how == "truncated":
        data = path.read_bytes()
        path.write_bytes(data[:len(data) // 2])
    elif how == "foreign":
        pq.write_table(pa.table({"a": [1, 2, 3]}), path)
    elif how == "string index":  # a record whose index is text (ArrowTypeError on sorting, item 22)
        row = pq.read_table(path).to_pylist()[0]
        pq.write_table(pa.Table.from_pylist([{**row, "index": str(row["index"])}]), path)
    elif how == "another key":  # a whole record, of another point, under this point's name
        others = [p for p in path.parent.glob("*.parquet") if p != path]
        path.write_bytes(others[0].read_bytes())


@pytest.mark.slow
@pytest.mark.parametrize("how", ["truncated", "foreign", "string index", "another key"])
def test_23_a_damaged_point_file_is_computed_again_and_said_so(tmp_path, capsys, how):
    """Item 23: a truncated points file counted as stored ("2 already stored") and the atlas
    then failed on it, for good; a foreign Parquet file under a point's name counted as a
    failed point with no error. Now a stored file is validated when read: a damaged one is
    named in one line and computed again, and the atlas is drawn."""
    spec = _write(tmp_path, TWO)
    out = tmp_path / "out"
    status, err = _sweep(capsys, spec, "--out", out, "--workers", "0", "--quiet", "--no-atlas")
    assert status == 0, err
    store = PointStore(out)
    expected = store.table().to_pylist()
    damaged = out / "points" / f"{expected[0]['key']}.parquet"
    _damage(damaged, how)
    status, err = _sweep(capsys, spec, "--out", out, "--workers", "0", "--quiet")
    assert status == 0, err
    assert "1 computed (0 failed), 1 already stored" in err
    notes = [line for line in err.splitlines() if "file(s) damaged" in line]
    assert len(notes) == 1 and expected[0]["key"] in notes[0], err
    rows = store.table().to_pylist()
    assert [(r["key"], r["status"]) for r in rows] == [(r["key"], "ok") for r in expected]
    assert (out / "atlas" / "atlas.json").is_file()
    status, err = _sweep(capsys, spec, "--out", out, "--workers", "0", "--quiet", "--no-atlas")
    assert status == 0 and "0 computed (0 failed), 2 already stored" in err and "file(s) damaged" not in err


# ---- 15, 22: damaged sweep data under a report's folder ---------------------------------

SCENE = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "scenes", "lecture_point.xml")


@pytest.mark.slow
def test_15_22_damaged_sweep_data_is_a_note_in_the_report_not_a_failure(tmp_path, capsys):
    """Items 15 and 22: a nested ``sweep.json`` of ``{}`` or ``[1, 2]``, an ``atlas.json`` of
    ``{"figures": 5}``, a points file whose ``index`` is text: each aborted ``report`` after
    every scene had rendered. Now: exit 0, the page written, the sweeps that can be read in
    its atlas, a note naming each one that cannot; a damaged atlas entry is drawn again."""
    report = tmp_path / "report"
    spec = _write(tmp_path, FAST)
    for name in ("good", "atlas_damaged", "index_damaged"):
        status, err = _sweep(capsys, spec, "--out", report / name, "--workers", "0", "--quiet")
        assert status == 0, err
    for name, text in (("empty", "{}"), ("list", "[1, 2]")):
        (report / name).mkdir()
        (report / name / "sweep.json").write_text(text)
    (report / "atlas_damaged" / "atlas" / "atlas.json").write_text('{"figures": 5}')
    import pyarrow as pa
    import pyarrow.parquet as pq

    point = sorted((report / "index_damaged" / "points").glob("*.parquet"))[0]
    row = pq.read_table(point).to_pylist()[0]
    pq.write_table(pa.Table.from_pylist([{**row, "index": "zero"}]), point)
    status = cli.main(["report", SCENE, "--quick", "-q", "--size", "8", "--spp", "1", "-o", str(report)])
    err = capsys.readouterr().err
    assert status == 0, err
    data = json.loads((report / "report.json").read_text())
    assert sorted(s["directory"] for s in data["atlas"]) == ["atlas_damaged", "good", "index_damaged"]
    notes = [n for n in data["notes"] if "sweep" in n]
    assert len(notes) == 2 and any("empty" in n for n in notes) and any("list" in n for n in notes), notes
    damaged_index = next(s for s in data["atlas"] if s["directory"] == "index_damaged")
    assert "1 of 2 points are not computed yet (rerun the sweep)." in damaged_index["sentences"]
    page = (report / "index.html").read_text()
    assert page.count("hostile: fast-failing points") == 3 and "empty" in page
    # The sweep itself reads the string index as a damaged file, and computes it again.
    status, err = _sweep(capsys, spec, "--out", report / "index_damaged", "--workers", "0", "--quiet")
    assert status == 0 and "1 stored point file(s) damaged" in err and "1 computed (1 failed)" in err


# ---- 32, 33: progress and warnings ------------------------------------------------------

def test_32_progress_on_resume_numbers_from_the_stored_count(tmp_path, capsys):
    """Item 32: with 1 of 2 points stored, the resumed sweep said "sweep 1/2" for the last
    point; it is the second of two."""
    spec = _write(tmp_path)
    out = tmp_path / "out"
    status, err = _sweep(capsys, spec, "--out", out, "--workers", "0", "--no-atlas")
    assert status == 0 and [line.split(":")[0] for line in err.splitlines() if line.startswith("sweep ")] == [
        "sweep 1/2", "sweep 2/2"], err
    os.remove(sorted((out / "points").glob("*.parquet"))[1])
    status, err = _sweep(capsys, spec, "--out", out, "--workers", "0", "--no-atlas")
    lines = [line for line in err.splitlines() if line.startswith("sweep ")]
    assert status == 0 and len(lines) == 1 and lines[0].startswith("sweep 2/2: point "), err
    assert "remaining 0" in lines[0]


def test_33_a_sobol_sample_of_six_points_leaks_no_scipy_warning(tmp_path, capsys):
    """Item 33: a non-power-of-two Sobol sample printed SciPy's ``UserWarning`` with its
    source line. Now no warning escapes; the command says it in one line of its own."""
    import warnings

    from phongvsphys.sweep import parse_spec

    text = FAST.replace("[axes]", '[sampling]\nmethod = "sobol"\npoints = 6\n[axes]').replace(
        "view_elevation = [10.0, 60.0]", "view_elevation = {min = 10, max = 60}")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # any warning fails the test
        assert len(parse_spec(text, "sobol.toml").points()) == 6
    status, err = _sweep(capsys, _write(tmp_path, text), "--out", tmp_path / "out", "--workers", "0", "--quiet",
                         "--no-atlas")
    assert status == 0 and "Warning" not in err and "warn" not in err, err
    notes = [line for line in err.splitlines() if "power of two" in line]
    assert len(notes) == 1 and "sampling.points" in notes[0]


# ---- 8, 10, 17, 39: a scheduler that is not one, or has no workers ----------------------

@contextlib.contextmanager
def _fake_server(kind):
    """A server on 127.0.0.1 that is no Dask scheduler, stopped on exit; yields its address.
    ``kind``: "silent" (accepts, says nothing), "http" (answers only an HTTP request),
    "ssh" (sends an SSH banner first, as sshd does), "closed" (a port nobody listens on)."""
    if kind == "closed":
        with socket.socket() as probe:
            probe.bind(("127.0.0.1", 0))
            port = probe.getsockname()[1]
        yield f"tcp://127.0.0.1:{port}"  # closed again: connecting is refused
        return
    if kind == "http":
        import http.server

        server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), http.server.SimpleHTTPRequestHandler)
        thread = threading.Thread(target=server.serve_forever, daemon=True)
        thread.start()
        try:
            yield f"tcp://127.0.0.1:{server.server_address[1]}"
        finally:
            server.shutdown()
            server.server_close()
        return
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen(8)
    listener.settimeout(0.2)
    stop, accepted = threading.Event(), []

    def serve():
        while not stop.is_set():
            try:
                connection, _ = listener.accept()
            except OSError:
                continue
            accepted.append(connection)
            if kind == "ssh":
                with contextlib.suppress(OSError):
                    connection.sendall(b"SSH-2.0-OpenSSH_9.2\r\n")

    thread = threading.Thread(target=serve, daemon=True)
    thread.start()
    try:
        yield f"tcp://127.0.0.1:{listener.getsockname()[1]}"
    finally:
        stop.set()
        thread.join(5)
        for connection in accepted:
            connection.close()
        listener.close()


@pytest.mark.slow
@pytest.mark.parametrize("kind, says", [("silent", "did not answer"), ("http", "did not answer"),
                                        ("ssh", "not a Dask scheduler"), ("closed", "refused")])
def test_8_17_39_a_scheduler_address_that_is_no_scheduler_fails_in_bounded_time(tmp_path, capsys, monkeypatch,
                                                                                kind, says):
    """Items 8, 17, 39: a port that accepts and stays silent, or an HTTP server, hung past
    120 s; an SSH server's banner made Dask try to allocate 2.82 EiB (a MemoryError
    traceback); a refused port took the full 20 s. Now the handshake is checked first,
    bounded (here 1 s): one line, exit 2, nothing written; a refused port fails at once."""
    from phongvsphys.sweep import runner

    monkeypatch.setattr(runner, "CONNECT_TIMEOUT", 1.0, raising=False)
    with _fake_server(kind) as address:
        started = time.monotonic()
        status, err = _sweep(capsys, _write(tmp_path), "--out", tmp_path / "out", "--scheduler", address)
        seconds = time.monotonic() - started
    assert status == 2, err
    _one_error_line(err, address, says)
    assert "MemoryError" not in err
    assert seconds < (5 if kind == "closed" else 30), seconds
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_10_a_scheduler_without_workers_is_said_after_a_timeout_and_stored_points_kept(tmp_path, capsys):
    """Item 10: a scheduler with no workers made the sweep wait forever, silently. Now, after
    ``--wait-for-workers`` seconds with no worker, one line and a non-zero exit; the points
    stored before are kept."""
    from distributed import LocalCluster

    spec = _write(tmp_path)
    out = tmp_path / "out"
    status, err = _sweep(capsys, spec, "--out", out, "--workers", "0", "--quiet", "--no-atlas")
    assert status == 0, err
    kept = sorted((out / "points").glob("*.parquet"))
    os.remove(kept.pop())
    before = _snapshot(out / "points")
    with LocalCluster(n_workers=0, processes=True, dashboard_address=None) as cluster:  # tcp://
        started = time.monotonic()
        status, err = _sweep(capsys, spec, "--out", out, "--scheduler", cluster.scheduler_address, "--quiet",
                             "--wait-for-workers", "2")
        seconds = time.monotonic() - started
    assert status not in (0, None), err
    _one_error_line(err, "no worker", cluster.scheduler_address)
    assert seconds < 30, seconds
    assert _snapshot(out / "points") == before


# ---- 9: the scheduler dies in the middle of a sweep -------------------------------------

def _start(args, log):
    import subprocess
    import sys

    return subprocess.Popen([sys.executable, "-m", *args], stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True)


def _stop(process):
    import signal

    if process.poll() is None:
        with contextlib.suppress(ProcessLookupError):
            os.killpg(process.pid, signal.SIGKILL)
    process.wait(10)


@pytest.mark.slow
def test_9_a_scheduler_that_dies_mid_sweep_ends_it_in_bounded_time(tmp_path, monkeypatch, caplog):
    """Item 9: with its scheduler killed (SIGKILL) after the first point was stored, the
    sweep never exited. Now it stops within the lost-scheduler timeout (here 3 s; the test
    allows 90) with one line (not Dask's own "Failed to reconnect" error beside it), and
    the points stored before are kept."""
    import logging
    import signal

    from phongvsphys.sweep import load_spec, runner

    monkeypatch.setattr(runner, "LOST_TIMEOUT", 3.0, raising=False)
    monkeypatch.setattr(runner, "CONNECT_TIMEOUT", 2.0, raising=False)
    spec = load_spec(_write(tmp_path, TWO.replace("view_elevation = [10.0, 60.0]",
                                                  "view_elevation = [10.0, 25.0, 40.0, 55.0, 70.0, 85.0]")))
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    address = f"tcp://127.0.0.1:{port}"
    log = open(tmp_path / "cluster.log", "wb")
    scheduler = _start(["distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", str(port),
                        "--no-dashboard"], log)
    worker = None
    try:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:  # until the scheduler listens
            with contextlib.suppress(OSError), socket.create_connection(("127.0.0.1", port), timeout=1.0):
                break
            time.sleep(0.2)
        worker = _start(["distributed.cli.dask_worker", address, "--nthreads", "1", "--nworkers", "1",
                         "--no-dashboard", "--death-timeout", "5"], log)
        stored = []

        def kill_the_scheduler(record, done, failed, remaining, rate):
            stored.append(record["key"])
            if done == 1:
                os.kill(scheduler.pid, signal.SIGKILL)

        started = time.monotonic()
        with pytest.raises(ConnectionError) as info:
            runner.run_sweep(spec, tmp_path / "out", scheduler=address, variant="llvm_ad_rgb",
                             progress=kill_the_scheduler)
        seconds = time.monotonic() - started
    finally:
        _stop(scheduler)
        if worker is not None:
            _stop(worker)
        log.close()
    message = str(info.value)
    assert "\n" not in message and address in message and "lost the scheduler" in message
    assert not [r for r in caplog.records if r.name.startswith("distributed.client") and r.levelno >= logging.ERROR]
    assert seconds < 90, seconds
    assert stored and PointStore(tmp_path / "out").keys() == set(stored)
    # No point is stored as failed for the scheduler's death: a rerun computes the rest.
    assert [r["status"] for r in PointStore(tmp_path / "out").table().to_pylist()] == ["ok"] * len(stored)


# ---- 31: Ctrl-C in a local-cluster sweep ------------------------------------------------

@pytest.mark.slow
def test_31_interrupting_a_local_cluster_sweep_prints_one_line(tmp_path):
    """Item 31: Ctrl-C (SIGINT) in a sweep on local workers printed Dask's ``CancelledError``
    warning beside ``phongvsphys: interrupted``. Now that one line only, exit 130; the
    points stored are kept."""
    import signal
    import subprocess
    import sys

    spec = _write(tmp_path, TWO.replace("view_elevation = [10.0, 60.0]",
                                        "view_elevation = [10.0, 25.0, 40.0, 55.0, 70.0, 85.0]"))
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env = {**os.environ, "PYTHONPATH": root}
    process = subprocess.Popen([sys.executable, "-m", "phongvsphys.cli", "sweep", str(spec), "--out",
                                str(tmp_path / "out"), "--workers", "1", "--variant", "llvm_ad_rgb"],
                               stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True, env=env)
    try:
        head = []
        for line in process.stderr:
            head.append(line)
            if line.startswith("sweep 1/6"):
                process.send_signal(signal.SIGINT)
                break
        rest = process.stderr.read()
        status = process.wait(60)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    assert head and head[-1].startswith("sweep 1/6"), "".join(head)
    assert status == 130, "".join(head) + rest
    after = [line for line in rest.splitlines() if not line.startswith("sweep ")]  # points that landed meanwhile
    assert after == ["phongvsphys: interrupted"], rest
    assert len(PointStore(tmp_path / "out").keys()) >= 1


def test_31_dask_cancel_bug_record_is_dropped_and_others_kept():
    """Item 31, the flaky half: distributed's ``sync`` cancel callback raises ``NameError``
    when Ctrl-C comes before its coroutine started, and Tornado logs the traceback. The
    sweep's filter drops exactly that record; any other callback error still shows."""
    import logging
    import sys

    from phongvsphys.sweep.runner import _drop_dask_cancel_bug

    def sync():
        def cancel():
            if future is not None:  # noqa: F821 - bound later, as in distributed.utils.sync
                pass
        try:
            cancel()
        except NameError:
            return logging.getLogger("tornado.application").makeRecord(
                "tornado.application", logging.ERROR, __file__, 0,
                "Exception in callback %r", ("functools.partial(<function sync.<locals>.cancel at 0x1>)",),
                sys.exc_info())
        future = None  # noqa: F841

    _drop_dask_cancel_bug()
    _drop_dask_cancel_bug()  # once only
    log = logging.getLogger("tornado.application")
    assert len(log.filters) == 1
    bug = sync()
    assert isinstance(bug.exc_info[1], NameError)
    assert not log.filters[0].filter(bug)
    try:
        raise ZeroDivisionError("a callback of our own")
    except ZeroDivisionError:
        other = log.makeRecord("tornado.application", logging.ERROR, __file__, 0,
                               "Exception in callback %r", ("f",), sys.exc_info())
    assert log.filters[0].filter(other)
