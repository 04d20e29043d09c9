"""Sweeps (issue 12): the spec, one record per point, the resumable Parquet store, local and
Dask execution with a killed worker, and the atlas. Renders are 16 x 16 px at 4 spp."""

import json
import math
import os
import signal
import time

import phongvsphys  # noqa: F401  (first: libLLVM choice)

import numpy as np
import pytest

from phongvsphys import cli
from phongvsphys.sweep import atlas_section, load_spec, parse_spec, write_atlas
from phongvsphys.sweep.point import VOLATILE_PREFIXES
from phongvsphys.sweep.runner import run_sweep
from phongvsphys.sweep.spec import point_key
from phongvsphys.sweep.store import PointStore

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))

#: Rough gold over alpha x view elevation: 4 points, a 2 x 2 map.
FOUR_POINTS = """
title = "test: gold, alpha x view elevation"
seed = 3
[base]
probe = "sphere_on_floor"
material = "roughconductor"
conductor = "Au"
light_distance = 4.0
size = 16
spp = 4
[axes]
alpha = [0.1, 0.4]
view_elevation = {min = 10, max = 60, num = 2}
"""


def _spec(tmp_path, text=FOUR_POINTS, name="spec.toml"):
    path = tmp_path / name
    path.write_text(text)
    return load_spec(path)


def _stable(table):
    """The rows without the columns that differ between runs (timings, the worker)."""
    return [{k: v for k, v in row.items() if not k.startswith(VOLATILE_PREFIXES)} for row in table.to_pylist()]


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The 4-point sweep run once in this process: (spec, its folder, its table)."""
    import phongvsphys as pvp

    pvp.set_variant("llvm_ad_rgb")
    base = tmp_path_factory.mktemp("reference")
    spec = _spec(base)
    result = run_sweep(spec, base / "out", workers=0, variant="llvm_ad_rgb")
    assert (result.computed, result.skipped, result.failed) == (4, 0, 0)
    return spec, base / "out", PointStore(base / "out").table()


# ---- The spec ---------------------------------------------------------------------------

def test_grid_is_the_product_of_the_axes_and_qmc_samples_fill_the_ranges(tmp_path):
    grid = _spec(tmp_path)
    points = grid.points()
    assert [(p.params["alpha"], p.params["view_elevation"]) for p in points] == [
        (0.1, 10.0), (0.1, 60.0), (0.4, 10.0), (0.4, 60.0)]
    assert len({p.key for p in points}) == 4
    quick = grid.points(quick=True)
    assert all(p.params["size"] == 16 and p.params["spp"] == 4 for p in quick)
    text = FOUR_POINTS.replace("[axes]", '[sampling]\nmethod = "sobol"\npoints = 8\n[axes]').replace(
        "alpha = [0.1, 0.4]", "alpha = {min = 0.05, max = 0.6}").replace(", num = 2", "")
    sobol = parse_spec(text, "sobol.toml").points()
    alphas = np.array([p.params["alpha"] for p in sobol])
    elevations = np.array([p.params["view_elevation"] for p in sobol])
    assert len(sobol) == 8 and np.all((alphas >= 0.05) & (alphas <= 0.6))
    assert np.all((elevations >= 10) & (elevations <= 60))
    # A scrambled Sobol sample has one point in each half of every axis' range, four each.
    assert (alphas < 0.325).sum() == 4 and (elevations < 35).sum() == 4
    assert [p.key for p in parse_spec(text, "sobol.toml").points()] == [p.key for p in sobol]  # same seed
    reseeded = parse_spec(text.replace("seed = 3", "seed = 4"), "sobol.toml").points()
    assert [p.params["alpha"] for p in reseeded] != list(alphas)
    # The key holds the package version: a new version recomputes every point.
    p = points[0]
    assert point_key(grid.scene_identity(), p.params, grid.steps, grid.seed, "999") != p.key


def test_the_shipped_specs_parse_to_their_points():
    spec = load_spec(os.path.join(ROOT, "sweeps", "gold_plastic.toml"))
    points = spec.points()
    assert len(points) == 2 * 3 * 3 * 2
    assert {p.params["material"] for p in points} == {"roughconductor", "roughplastic"}
    assert sorted({p.params["view_elevation"] for p in points}) == [10.0, 40.0, 70.0]
    sobol = load_spec(os.path.join(ROOT, "sweeps", "phong_patch_sobol.toml"))
    points = sobol.points()
    assert len(points) == 16 and sobol.probe == "flat_patch" and len(sobol.steps) == 5
    assert all(5.0 <= p.params["n"] <= 200.0 and 5.0 <= p.params["view_elevation"] <= 85.0 for p in points)


@pytest.mark.parametrize("change, named", [
    (("alpha = [0.1, 0.4]", "alpha = []"), "axes.alpha"),
    (("alpha = [0.1, 0.4]", "albedo = [0.1]"), "axes.albedo"),
    (("view_elevation = {min = 10, max = 60, num = 2}", "view_elevation = {min = 60, max = 10, num = 2}"),
     "axes.view_elevation.min"),
    (("view_elevation = {min = 10, max = 60, num = 2}", "view_elevation = {min = 10, max = 60}"),
     "axes.view_elevation.num"),
    (('probe = "sphere_on_floor"', 'probe = "teapot"'), "base.probe"),
    (("seed = 3", "seed = -1"), "seed"),
    (("seed = 3", 'steps = ["lecture_to_truth"]'), "steps"),
    (("[axes]", '[sampling]\nmethod = "latin"\n[axes]'), "sampling.method"),
    (("[axes]", '[sampling]\nmethod = "sobol"\n[axes]'), "sampling.points"),
    (("size = 16", "size = [16]"), "base.size"),
    (("seed = 3", "seed = 3\nsed = 4"), "sed"),
    (("[base]", "[base\n"), "not valid TOML"),
])
def test_a_bad_spec_is_one_line_naming_the_key(tmp_path, change, named):
    text = FOUR_POINTS.replace(*change)
    with pytest.raises(ValueError) as info:
        parse_spec(text, "bad.toml")
    message = str(info.value)
    assert named in message and "\n" not in message and message.startswith("bad.toml: ")


def test_a_bad_spec_on_the_command_line_exits_2_with_one_line(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text(FOUR_POINTS.replace("alpha = [0.1, 0.4]", "alpha = {min = 0.1}"))
    status = cli.main(["sweep", str(path), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip()
    assert status == 2 and err.startswith("phongvsphys: error: ") and "axes.alpha" in err and "\n" not in err
    assert not (tmp_path / "out").exists()  # nothing half-written
    status = cli.main(["sweep", str(tmp_path / "missing.toml"), "--out", str(tmp_path / "out")])
    assert status == 2 and "no such spec file" in capsys.readouterr().err


# ---- Points and the store ---------------------------------------------------------------

def test_an_invalid_point_is_recorded_with_its_one_line_error_and_not_retried(tmp_path):
    """Mitsuba has no measured conductor "Xx": loading the probe fails before rendering (a
    value out of a parameter's range is refused with the spec, before any point); the point
    is stored as failed with the reason, and a second run computes nothing."""
    spec = _spec(tmp_path, FOUR_POINTS.replace("alpha = [0.1, 0.4]", "alpha = [0.2]").replace('"Au"', '"Xx"'))
    first = run_sweep(spec, tmp_path / "out", workers=0)
    assert (first.computed, first.failed) == (2, 2)
    rows = PointStore(tmp_path / "out").table().to_pylist()
    assert [r["status"] for r in rows] == ["failed", "failed"]
    assert all('ValueError: cannot load scene' in r["error"] and "Xx" in r["error"] and "\n" not in r["error"]
               for r in rows)
    again = run_sweep(spec, tmp_path / "out", workers=0)
    assert (again.computed, again.skipped) == (0, 2)


@pytest.mark.slow
def test_each_record_holds_the_budget_of_its_point(reference):
    """Physics of the 4 records: the lecture's point light has f_att = 1 and no 1/pi, so at
    d = 4 its image is about 16 pi ~ 50 times too bright and the raw difference is far larger
    than after exposure matching; those two units are most of the Shapley total; a point
    light has no shape, so light_shapes' share is exactly 0; shares add up to 1; the
    validation step is within noise."""
    _, _, table = reference
    for row in table.to_pylist():
        assert row["status"] == "ok" and row["error"] is None and row["validation.passed"]
        assert 20.0 < row["total.exposure_scale"] ** -1 < 200.0  # lecture / reference brightness ~ 16 pi
        assert row["total.ciede2000"] > 2 * row["total.ciede2000_matched"] > 0
        shares = {k: v for k, v in row.items() if k.startswith("shapley.") and k != "shapley.total"}
        assert sum(shares.values()) == pytest.approx(1.0, rel=1e-6)
        assert shares["shapley.light_shapes"] == 0.0
        assert shares["shapley.radiometric"] + shares["shapley.inverse_square"] > 0.6
        assert row["step.light_shapes.ciede2000"] == 0.0
        assert row["width"] == row["height"] == 16 and row["spp_rendered"] == 4
        assert "phong_stand_in" in row["stand_in"]  # gold's Phong stand-in on the lecture's side


@pytest.mark.slow
def test_a_sweep_is_deterministic_resumes_after_an_interrupt_and_a_rerun_computes_nothing(reference, tmp_path):
    spec, reference_dir, reference_table = reference
    stored = []

    def interrupt_after_two(record, done, failed, remaining, rate):
        stored.append(record["key"])
        if done == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, tmp_path / "out", workers=0, variant="llvm_ad_rgb", progress=interrupt_after_two)
    assert PointStore(tmp_path / "out").keys() == set(stored) and len(stored) == 2
    resumed = run_sweep(spec, tmp_path / "out", workers=0, variant="llvm_ad_rgb")
    assert (resumed.computed, resumed.skipped) == (2, 2)
    # Same spec, same seed: the same rows, figure for figure.
    assert _stable(PointStore(tmp_path / "out").table()) == _stable(reference_table)
    again = run_sweep(spec, reference_dir, workers=0)
    assert (again.computed, again.skipped) == (0, 4)
    # A point stored twice (a copy of its file) is read once.
    store = PointStore(tmp_path / "out")
    key = sorted(store.keys())[0]
    os.link(os.path.join(store.points_dir, f"{key}.parquet"), os.path.join(store.points_dir, "copy.parquet"))
    assert store.table().num_rows == 4


@pytest.mark.slow
def test_the_command_line_reruns_nothing_and_draws_the_atlas(reference, capsys):
    spec, reference_dir, _ = reference
    status = cli.main(["sweep", spec.path, "--out", str(reference_dir), "--workers", "0"])
    err = capsys.readouterr().err
    assert status in (0, None) and "0 computed (0 failed), 4 already stored" in err
    assert "atlas: 3 figure(s)" in err


@pytest.mark.slow
def test_a_rerun_that_stores_no_point_keeps_the_atlas_this_code_drew(reference, tmp_path, capsys, monkeypatch):
    """The atlas is drawn again only where it would differ: a point stored since it was
    drawn, or other drawing code (its digest in ``atlas.json``); else its files stay as they are."""
    import shutil

    from phongvsphys.sweep import atlas as atlas_module

    spec, reference_dir, _ = reference
    out = tmp_path / "out"
    shutil.copytree(reference_dir, out)
    shutil.rmtree(out / "atlas", ignore_errors=True)
    argv = ["sweep", spec.path, "--out", str(out), "--workers", "0"]
    assert cli.main(argv) in (0, None)
    assert "up to date" not in capsys.readouterr().err
    drawn = {p.name: p.stat().st_mtime_ns for p in (out / "atlas").iterdir()}
    assert cli.main(argv) in (0, None)
    err = capsys.readouterr().err
    assert "atlas: 3 figure(s)" in err and "(up to date: no point stored since it was drawn)" in err
    assert {p.name: p.stat().st_mtime_ns for p in (out / "atlas").iterdir()} == drawn
    assert atlas_module.current_atlas(out)["figures"] == json.loads((out / "atlas" / "atlas.json").read_text())["figures"]
    point = sorted((out / "points").iterdir())[0]
    later = max(drawn.values()) + 10 ** 9
    os.utime(point, ns=(later, later))  # stored after the drawing
    assert atlas_module.current_atlas(out) is None
    os.utime(point, ns=(0, 0))
    assert atlas_module.current_atlas(out) is not None
    monkeypatch.setattr(atlas_module, "_atlas_code", lambda: "the digest of other code")
    assert atlas_module.current_atlas(out) is None
    assert cli.main(argv) in (0, None)
    assert "up to date" not in capsys.readouterr().err
    assert json.loads((out / "atlas" / "atlas.json").read_text())["code"] == "the digest of other code"


# ---- Dask -------------------------------------------------------------------------------

@pytest.mark.slow
def test_on_a_local_cluster_a_killed_worker_loses_nothing(reference, tmp_path):
    """Two worker processes, reached by the scheduler's address (as ``--scheduler``); after the
    first point is stored, the worker busy with another
    point is killed (SIGKILL). Its point runs again elsewhere: every point exactly once, and
    the figures are those of the in-process run (same code, same seed)."""
    from distributed import Client, LocalCluster

    spec, _, reference_table = reference
    killed = []
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster, \
            Client(cluster) as client:
        pids = client.run(os.getpid)

        def kill_a_busy_worker(record, done, failed, remaining, rate):
            if killed or remaining == 0:
                return
            deadline = time.monotonic() + 30
            while time.monotonic() < deadline:
                busy = [address for address, keys in client.processing().items() if keys and address in pids]
                if busy:
                    os.kill(pids[busy[0]], signal.SIGKILL)
                    killed.append((pids[busy[0]], PointStore(tmp_path / "out").keys()))
                    return
                time.sleep(0.05)

        # As --scheduler ADDRESS does: the sweep connects its own client to the cluster.
        result = run_sweep(spec, tmp_path / "out", scheduler=cluster.scheduler_address, variant="llvm_ad_rgb",
                           progress=kill_a_busy_worker)
    assert killed, "no worker was busy after the first point"
    assert (result.computed, result.failed) == (4, 0)
    table = PointStore(tmp_path / "out").table()
    assert sorted(table.column("key").to_pylist()) == sorted(p.key for p in spec.points())
    assert len(os.listdir(PointStore(tmp_path / "out").points_dir)) == 4
    # The killed process stored nothing after its death: its point was computed by another.
    pid, stored_before = killed[0]
    assert {r["key"] for r in table.to_pylist() if r["worker"].endswith(f":{pid}")} <= stored_before
    for row, expected in zip(_stable(table), _stable(reference_table)):
        assert row.keys() == expected.keys()
        for k, v in expected.items():
            assert row[k] == _same_figure(k, v), k


def _same_figure(name, value):
    """What a figure computed in another process must equal. A process with another Dr.Jit
    thread count sums in another order (Mitsuba's film accumulates by atomic adds), so float32
    figures agree to about 1e-7 of their scale, not bit for bit. A figure's scale is itself,
    except for a Shapley share: a share is a difference of image errors divided by their total
    (the shares add up to 1), so its rounding is about 1e-7 of 1, whatever its own size (a share
    of -4.6e-4 differed by 5.7e-9 between runs)."""
    if not isinstance(value, float):
        return value
    return pytest.approx(value, rel=1e-5, abs=1e-7 if name.startswith("shapley.") else 1e-9)


# ---- The atlas --------------------------------------------------------------------------

@pytest.mark.slow
def test_the_atlas_maps_the_sweep_and_says_it_in_words(reference, tmp_path):
    """One map (alpha x view elevation) and two line plots, as PNG + SVG with the Parquet
    rows beside them; the map's sentence quotes the range of the exposure-matched total over
    its four cells; the report's section finds the sweep under its output folder."""
    _, reference_dir, table = reference
    entry = write_atlas(reference_dir)
    kinds = [f["kind"] for f in entry["figures"]]
    assert kinds == ["heatmap", "line", "line"]
    for figure in entry["figures"]:
        for key in ("png", "svg"):
            assert os.path.getsize(os.path.join(reference_dir, figure[key])) > 1000
    matched = table.column("total.ciede2000_matched").to_pylist()
    heatmap = entry["figures"][0]["sentence"]
    assert f"CIEDE2000 {min(matched):.3g} to {max(matched):.3g} exposure-matched" in heatmap
    assert "Shapley share" in heatmap
    assert os.path.isfile(os.path.join(reference_dir, entry["data"]))
    section = atlas_section(os.path.dirname(reference_dir))
    assert [s["title"] for s in section] == ["test: gold, alpha x view elevation"]
    assert section[0]["directory"] == "out"
    assert all(os.path.isfile(os.path.join(os.path.dirname(reference_dir), f["png"])) for f in section[0]["figures"])
    table_out = section[0]["table"]
    column = table_out["columns"].index("total.ciede2000_matched")
    assert table_out["total"] == 4 and sorted(row[column] for row in table_out["rows"]) == sorted(matched)
    assert all(math.isfinite(row[column]) for row in table_out["rows"])


@pytest.mark.slow
def test_steps_named_in_the_spec_are_the_ones_recorded_and_an_area_light_shows_in_light_shapes(tmp_path):
    """``steps = ["light_shapes"]``: only that step's columns. A point light has no shape, so
    sampling the light's shape changes nothing (exactly 0); a 1 x 1 area light 2 radii away
    does change the image (soft shadow, extended highlight): more than 0, and a Shapley share."""
    text = (FOUR_POINTS.replace("seed = 3", 'seed = 3\nsteps = ["light_shapes"]')
            .replace("alpha = [0.1, 0.4]", 'light = ["point", "area"]').replace("num = 2", "num = 1")
            .replace("light_distance = 4.0", "light_distance = 2.0\nlight_size = 1.0"))
    spec = _spec(tmp_path, text)
    run_sweep(spec, tmp_path / "out", workers=0, variant="llvm_ad_rgb")
    point, area = PointStore(tmp_path / "out").table().to_pylist()
    assert {k.split(".")[1] for k in point if k.startswith("step.")} == {"light_shapes"}
    assert point["light"] == "point" and point["step.light_shapes.ciede2000"] == 0.0
    assert point["shapley.light_shapes"] == 0.0
    assert area["light"] == "area" and area["step.light_shapes.ciede2000"] > 0.0
    assert area["shapley.light_shapes"] != 0.0 and area["validation.passed"]


@pytest.mark.slow
def test_a_scene_file_as_the_base_varies_its_film(tmp_path):
    """A shipped scene file with a size axis: the budget renders each point at its size, and
    the point's key holds the file's hash (a changed file is a different scene)."""
    scene = os.path.join(ROOT, "scenes", "lecture_point.xml")
    text = f'[base]\nscene = "{scene}"\nspp = 4\n[axes]\nsize = [8, 12]\n'
    spec = _spec(tmp_path, text)
    assert len(spec.scene_identity()["sha256"]) == 64
    run_sweep(spec, tmp_path / "out", workers=0, variant="llvm_ad_rgb")
    rows = PointStore(tmp_path / "out").table().to_pylist()
    assert [r["status"] for r in rows] == ["ok", "ok"]
    assert [max(r["width"], r["height"]) for r in rows] == [8, 12] and all(r["spp_rendered"] == 4 for r in rows)
    with pytest.raises(ValueError, match="axes.alpha: unknown parameter; a scene file has size, spp"):
        parse_spec(text.replace("size = [8, 12]", "alpha = [0.1]"), "file.toml")


def test_progress_off_a_terminal_is_one_line_per_point():
    import io

    from phongvsphys.sweep.runner import progress_printer

    stream = io.StringIO()  # not a terminal: no bar, one line per stored point
    with progress_printer(3, stream=stream) as step:
        step({"index": 0, "status": "ok"}, 1, 0, 2, 0.5)
        step({"index": 2, "status": "failed", "error": "ValueError: alpha must be in (0, 1], got 0.0"}, 2, 1, 1, 0.25)
    lines = stream.getvalue().splitlines()
    assert lines == ["sweep 1/3: point 0 ok (failed 0, remaining 2, 0.500 points/s)",
                     "sweep 2/3: point 2 FAILED (ValueError: alpha must be in (0, 1], got 0.0) "
                     "(failed 1, remaining 1, 0.250 points/s)"]


def test_a_phong_probe_built_as_a_dictionary_is_seen_as_a_bsdf():
    """The probes are ``load_dict`` dictionaries; a dictionary does not say that the Python
    ``phong`` plugin is a BSDF (an XML tag does). Unless the scene parser marks it, the budget
    would find no Phong material to give a physical stand-in, and its "physical" step would
    be the Phong model again."""
    from phongvsphys.scene_io import open_scene
    from phongvsphys.sweep.probes import sphere_on_floor

    source = open_scene(sphere_on_floor(material="phong", size=8, spp=1))
    assert sorted((node.id, node.plugin, tuple(node.shapes)) for node in source.bsdfs) == [
        ("floor", "diffuse", ("ground",)), ("probe", "phong", ("sphere",))]


def test_the_flat_patch_is_seen_at_the_incidence_its_view_elevation_gives():
    """The flat patch's camera looks at the patch's centre from ``view_elevation`` above its
    plane: the angle between the patch's normal (+y) and the direction to the camera is
    90 degrees - elevation. A light below the plane is refused."""
    import mitsuba as mi

    from phongvsphys.scene_io import open_scene
    from phongvsphys.sweep.probes import flat_patch

    scene = mi.load_dict(flat_patch(view_elevation=20.0, material="roughplastic", size=8, spp=1))
    eye = np.array(scene.sensors()[0].world_transform() @ mi.ScalarPoint3f(0, 0, 0))
    incidence = np.degrees(np.arccos(eye[1] / np.linalg.norm(eye)))
    assert incidence == pytest.approx(70.0, abs=1e-4)
    source = open_scene(flat_patch(size=8, spp=1))
    assert [(n.id, n.plugin, n.shapes) for n in source.bsdfs] == [("probe", "phong", ["patch"])]
    with pytest.raises(ValueError, match=r"light_elevation must be in \(0, 90\]"):
        flat_patch(light_elevation=-5.0)


@pytest.mark.slow
def test_the_report_shows_the_atlas_of_a_sweep_in_its_folder(tmp_path, monkeypatch):
    """A sweep written into the report's folder is kept by the report (it is another
    command's output) and shown in its Atlas section, with relative links that exist."""
    import re

    # The second report reads its scene from a cache of this test's own, as `make report` does:
    # what it is asked here is what it does with the folder, not the scene again.
    monkeypatch.setenv("PHONGVSPHYS_REPORT_CACHE", "1")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))

    from phongvsphys import cli
    from phongvsphys.output import NESTED_MARKERS
    from phongvsphys.sweep.store import MANIFEST

    assert MANIFEST in NESTED_MARKERS  # the report recognises a sweep's folder by this file
    out = tmp_path / "report"
    scene = os.path.join(ROOT, "scenes", "lecture_point.xml")
    assert cli.main(["report", scene, "--quick", "-q", "-o", str(out)]) == 0
    spec = tmp_path / "spec.toml"
    spec.write_text(FOUR_POINTS)
    assert cli.main(["sweep", str(spec), "--quiet", "--workers", "0", "--out", str(out / "gold")]) == 0
    assert cli.main(["report", scene, "--quick", "-q", "-o", str(out)]) == 0  # keeps gold/
    page = (out / "index.html").read_text()
    assert 'id="atlas"' in page and "test: gold, alpha x view elevation" in page
    links = re.findall(r'src="(\./gold/[^"]+)"', page)
    assert links and all((out / link).is_file() for link in links)
