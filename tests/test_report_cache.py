"""The report's scene cache (phongvsphys/report_cache.py): a second report with nothing changed
reads every scene instead of computing its budget, and shows the same figures and images;
any change of the scene's files, the settings or the entry itself computes it again."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from phongvsphys import error_budget, report, report_cache

ROOT = Path(__file__).resolve().parents[1]
TINY = {"size": 16, "spp": 4}


@pytest.fixture
def cache_on(private_cache, monkeypatch):
    monkeypatch.setenv(report_cache.ENVIRONMENT_SWITCH, "1")
    return private_cache / "phongvsphys" / "report-scenes"


@pytest.fixture
def scene(tmp_path):
    """A shipped scene with a mesh, copied where the test may edit it."""
    folder = tmp_path / "scene"
    (folder / "meshes").mkdir(parents=True)
    shutil.copy(ROOT / "scenes" / "mesh_phong.xml", folder / "mesh_phong.xml")
    shutil.copy(ROOT / "scenes" / "meshes" / "torus.ply", folder / "meshes" / "torus.ply")
    return folder / "mesh_phong.xml"


def _counting_budget(monkeypatch):
    calls = []
    original = error_budget.budget
    monkeypatch.setattr(error_budget, "budget", lambda *a, **k: calls.append(a[0]) or original(*a, **k))
    return calls


def _figures(entry):
    return {k: v for k, v in entry.items() if k not in ("seconds", "cached")}


@pytest.mark.slow
def test_a_second_report_reads_every_scene_and_shows_the_same(cache_on, scene, tmp_path, monkeypatch):
    calls = _counting_budget(monkeypatch)
    first = report.build_report([str(scene)], tmp_path / "one", **TINY)
    assert len(calls) == 1 and first["scenes"][0]["cached"] is False
    second = report.build_report([str(scene)], tmp_path / "two", **TINY)
    assert len(calls) == 1, "the second report computed the budget again"
    entry = second["scenes"][0]
    assert entry["cached"] is True
    assert json.loads(json.dumps(_figures(entry))) == json.loads(json.dumps(_figures(first["scenes"][0])))
    one, two = tmp_path / "one" / entry["name"], tmp_path / "two" / entry["name"]
    files = sorted(p.relative_to(one) for p in one.rglob("*") if p.is_file())
    assert files and files == sorted(p.relative_to(two) for p in two.rglob("*") if p.is_file())
    assert all((one / f).read_bytes() == (two / f).read_bytes() for f in files)
    assert "read from the cache" in (tmp_path / "two" / "index.html").read_text()
    # Other settings are another entry.
    report.build_report([str(scene)], tmp_path / "three", size=16, spp=2)
    assert len(calls) == 2


def test_the_key_follows_the_scene_its_files_the_name_and_the_settings(scene):
    key = report_cache.scene_key(str(scene), "mesh_phong", TINY)
    assert key == report_cache.scene_key(str(scene), "mesh_phong", dict(TINY))
    assert key != report_cache.scene_key(str(scene), "mesh_phong_2", TINY)
    assert key != report_cache.scene_key(str(scene), "mesh_phong", {"size": 16, "spp": 8})
    mesh = scene.parent / "meshes" / "torus.ply"
    assert mesh in report_cache.scene_files(str(scene))
    mesh.write_bytes(mesh.read_bytes() + b"\n")  # the mesh the scene reads changed
    assert report_cache.scene_key(str(scene), "mesh_phong", TINY) != key
    edited = report_cache.scene_key(str(scene), "mesh_phong", TINY)
    scene.write_text(scene.read_text().replace("<scene", "<!-- edited -->\n<scene", 1))
    assert report_cache.scene_key(str(scene), "mesh_phong", TINY) != edited


def test_an_included_file_is_one_of_the_scenes_files(tmp_path):
    (tmp_path / "part.xml").write_text('<scene version="3.0.0"><shape type="sphere"/></scene>')
    main = tmp_path / "main.xml"
    main.write_text('<scene version="3.0.0"><sensor type="perspective"><film type="hdrfilm"/></sensor>'
                    '<include filename="part.xml"/></scene>')
    files = [p.resolve() for p in report_cache.scene_files(str(main))]
    assert (tmp_path / "part.xml").resolve() in files and main.resolve() in files


@pytest.mark.slow
def test_a_damaged_entry_is_computed_again_and_a_switched_off_cache_stores_nothing(cache_on, scene, tmp_path,
                                                                                   monkeypatch):
    calls = _counting_budget(monkeypatch)
    report.build_report([str(scene)], tmp_path / "one", **TINY)
    (entry_file,) = cache_on.glob("*/entry.json")
    entry_file.write_text("{not json")
    again = report.build_report([str(scene)], tmp_path / "two", **TINY)
    assert len(calls) == 2 and again["scenes"][0]["cached"] is False and not again["failed"]
    assert json.loads(entry_file.read_text())["status"] == "ok"  # the damaged entry was stored again
    # An image of the stored entry removed: the entry is no longer whole, so it is computed again.
    (image,) = [p for p in cache_on.glob("*/scene/*.png")][:1]
    image.unlink()
    whole = report.build_report([str(scene)], tmp_path / "whole", **TINY)
    assert len(calls) == 3 and whole["scenes"][0]["cached"] is False
    assert sorted(p.name for p in (tmp_path / "whole" / whole["scenes"][0]["name"]).iterdir()) == \
        sorted(p.name for p in (tmp_path / "two" / again["scenes"][0]["name"]).iterdir())
    shutil.rmtree(cache_on)
    monkeypatch.setenv(report_cache.ENVIRONMENT_SWITCH, "0")
    report.build_report([str(scene)], tmp_path / "three", **TINY)
    assert len(calls) == 4 and not cache_on.exists()
