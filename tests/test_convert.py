"""``phongvsphys convert SCENE_OR_OBJ --to physical -o DIR`` and the community roughness formulas.

The formulas are checked against the figures at Ns = 100 that issue 19 quotes from each
project (Blender 0.68, trimesh 0.37, Azure 0.14, Maxon 0.34, Unity 0.00, Arnold 0.14); the
conversions run with ``--quick`` (a coarse BRDF grid, a 24 px probe) on tiny models.
"""

import json
import math
import xml.etree.ElementTree as ET
from pathlib import Path

import phongvsphys  # noqa: F401  (first: libLLVM choice)

import mitsuba as mi
import numpy as np
import pytest

from helpers import one_error_line
from phongvsphys import cli
from phongvsphys.legacy.convert import min_alpha, with_alpha
from phongvsphys.legacy.obj_mtl import read_mtl
from phongvsphys.model import legacy_roughness as rules

pytestmark = pytest.mark.usefixtures("private_cache")


def run(argv, capsys):
    status = cli.main([str(a) for a in argv])
    captured = capsys.readouterr()
    return status, captured.out, captured.err


@pytest.mark.parametrize("rule, expected", [("blender", 0.68), ("trimesh", 0.37), ("azure", 0.14), ("maxon", 0.34),
                                            ("unity", 0.00), ("arnold", 0.14)])
def test_the_formulas_give_the_figures_quoted_at_ns_100(rule, expected):
    formula, _ = rules.FORMULAS[rule]
    assert round(formula(100.0, (1.0, 1.0, 1.0)), 2) == pytest.approx(expected)


def test_blender_inverts_its_exporter_and_assimp_scales_by_the_ks_luminance():
    # Blender's exporter writes Ns = 1000 (1 - r)^2; its importer must give r back.
    for r in (0.0, 0.2, 0.5, 0.9, 1.0):
        assert rules.blender(1000.0 * (1.0 - r) ** 2, (1, 1, 1)) == pytest.approx(r)
    assert rules.assimp_gltf(100.0, (1, 1, 1)) == pytest.approx(rules.blender(100.0, (1, 1, 1)))
    assert rules.assimp_gltf(1000.0, (0.5, 0.5, 0.5)) == pytest.approx(0.5)


def test_with_alpha_changes_every_alpha_and_nothing_else():
    blend = {"type": "blendbsdf", "weight": 0.3, "diffuse": {"type": "diffuse"},
             "specular": {"type": "roughconductor", "alpha": 0.1, "distribution": "beckmann"}}
    changed = with_alpha(blend, 0.4)
    assert changed["specular"]["alpha"] == 0.4 and blend["specular"]["alpha"] == 0.1
    assert {k: v for k, v in changed["specular"].items() if k != "alpha"} == {"type": "roughconductor",
                                                                             "distribution": "beckmann"}
    assert changed["weight"] == 0.3 and changed["diffuse"] == {"type": "diffuse"}


def _model(folder: Path) -> Path:
    (folder / "m.mtl").write_text("newmtl plastic\nKd 0.6 0.1 0.1\nKs 0.04 0.04 0.04\nNs 100\nNi 1.45\n"
                                  "newmtl satin\nKd 0.2 0.2 0.2\nKs 0.5 0.5 0.5\nNs 10\n"
                                  "newmtl wall\nKd 0.7 0.7 0.7\n")
    obj = folder / "m.obj"
    obj.write_text("mtllib m.mtl\n" + "".join(
        f"o {m}\nusemtl {m}\nv {i} 0 0\nv {i + 1} 0 0\nv {i + 1} 1 0\nv {i} 1 0\nf -4 -3 -2 -1\n"
        for i, m in enumerate(("plastic", "satin", "wall"))))
    return obj


@pytest.mark.slow
def test_convert_writes_a_loadable_physical_scene_an_mtl_and_a_ranked_table(tmp_path, capsys):
    out = tmp_path / "out"
    status, stdout, err = run(["convert", _model(tmp_path), "--to", "physical", "-o", out, "--quick"], capsys)
    assert status == 0, err
    table = json.loads((out / "conversion.json").read_text())["materials"]
    by_id = {m["id"]: m for m in table}
    assert by_id["wall"]["kind"] == "diffuse" and by_id["wall"]["candidates"] == []
    scene = mi.load_file(str(out / "scene.xml"), optimize=False)
    written = {s.bsdf().id(): s.bsdf() for s in scene.shapes()}
    assert not any(hasattr(b, "phong_parameters") for b in written.values())  # no phong BSDF is left
    materials, _ = read_mtl(out / "materials.mtl")
    for ident in ("plastic", "satin"):
        entry = by_id[ident]
        names = [c["name"] for c in entry["candidates"]]
        assert names == list(rules.FORMULAS) + ["walter", "fit"]
        resolved = [c for c in entry["candidates"] if c["resolved"]]
        chosen = next(c for c in entry["candidates"] if c["name"] == entry["chosen"])
        walter = next(c for c in entry["candidates"] if c["name"] == "walter")
        assert walter["alpha"] == pytest.approx(math.sqrt(2 / (entry["phong"]["n"] + 2)))
        if walter["resolved"]:  # satin (n = 10): the least BRDF-space error of the lobes the grid sees
            assert chosen["brdf_error"] == min(c["brdf_error"] for c in resolved)
            assert "further from the Phong lobe than" in entry["sentence"]
        else:  # plastic (n = 100) on the --quick grid: the Phong lobe itself is too narrow to rank
            assert entry["chosen"] == "walter" and "narrower than the BRDF metric's grid" in entry["sentence"]
        # The formulas' alphas are r^2 of their own roughness (clipped at the bottom of the range).
        for c in entry["candidates"][:len(rules.FORMULAS)]:
            assert c["alpha"] == pytest.approx(max(c["roughness"] ** 2, 1e-3))
        # The scene and the MTL carry the chosen alpha: Pr is its square root (perceptual).
        element = next(b for b in ET.parse(out / "scene.xml").getroot().iter("bsdf") if b.get("id") == ident)
        alpha = next(float(f.get("value")) for f in element.iter("float") if f.get("name") == "alpha")
        assert alpha == pytest.approx(chosen["alpha"], rel=1e-5)
        pr = next(float(o.split()[1]) for o in materials[ident].other if o.startswith("Pr "))
        assert pr == pytest.approx(math.sqrt(chosen["alpha"]), rel=1e-5)
        assert entry["sentence"] in stdout
    assert {by_id[m]["chosen"] == "walter" for m in ("plastic", "satin")} == {True, False}  # both branches ran
    ni = [n for n in by_id["plastic"]["notes"] if n.startswith("the MTL's Ni")]
    assert by_id["plastic"]["kind"] == "plastic" and len(ni) == 1 and "Ni 1.45" in ni[0]
    assert f"coat IOR {by_id['plastic']['stand_in']['int_ior']:.4g}" in ni[0]
    assert (out / "source.xml").is_file() and "| rule | r | alpha |" in (out / "conversion.md").read_text()


def test_the_metric_cannot_see_lobes_narrower_than_two_grid_steps():
    from phongvsphys.fitting.metric import make_grid

    grid = make_grid(6, 12, 24)
    # Two of the coarser of the grid's steps: theta_l (80 degrees / n_theta_l) and phi_l (180 / n_phi_l).
    assert min_alpha(grid) == pytest.approx(2 * math.radians(max(80 / 12, 180 / 24)))
    assert min_alpha(make_grid()) == pytest.approx(2 * math.radians(max(80 / 60, 180 / 120)))


def test_convert_refuses_what_it_cannot_do_in_one_line(tmp_path, capsys):
    status, _, err = run(["convert", _model(tmp_path), "--to", "gold", "-o", tmp_path / "out"], capsys)
    assert status == 2 and "--to 'gold'" in one_error_line(err)
    scene = tmp_path / "plain.xml"
    scene.write_text('<scene version="3.0.0"><shape type="sphere"><bsdf type="diffuse"/></shape></scene>')
    status, _, err = run(["convert", scene, "-o", tmp_path / "out", "--quick"], capsys)
    assert status == 2 and "no phong BSDF" in one_error_line(err)
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_convert_to_phong_writes_the_phong_stand_ins(tmp_path, capsys):
    scene_file = Path(__file__).parents[1] / "scenes" / "physical_only.xml"
    out = tmp_path / "out"
    status, stdout, err = run(["convert", scene_file, "--to", "phong", "-o", out], capsys)
    assert status == 0, err
    scene = mi.load_file(str(out / "scene.xml"), optimize=False)
    assert all(hasattr(s.bsdf(), "phong_parameters") for s in scene.shapes() if s.emitter() is None)
    table = {m["id"]: m for m in json.loads((out / "conversion.json").read_text())["materials"]}
    materials, _ = read_mtl(out / "materials.mtl")
    for ident, entry in table.items():
        assert materials[ident].ns == pytest.approx(entry["phong"]["n"], rel=1e-5) and materials[ident].illum == 2
        assert materials[ident].kd == pytest.approx(tuple(entry["phong"]["k_d"]), abs=1e-5)
    # A Lambertian BSDF is exactly a Phong one with k_s = 0: its BRDF-space error is 0.
    assert table["floor_grey"]["phong"]["k_s"] == [0.0, 0.0, 0.0] and "relative BRDF error 0.000" in stdout
    assert table["aluminium"]["phong"]["k_d"] == [0.0, 0.0, 0.0] and table["aluminium"]["phong"]["n"] > 100


def test_a_scene_with_a_search_path_and_an_include_loads_from_the_new_folder(tmp_path):
    """mitsuba-data's scenes add ``<path value="../../common"/>`` and name their meshes from
    there, and scenes ``<include>`` others: convert's copy of the scene (written to its
    staging folder, then renamed into the output folder) has the search path relocated and
    the include inlined, and loads from there. (The staging step of convert, without the fits.)"""
    from phongvsphys.commands.convert import _phong_scene

    phongvsphys.set_variant()
    common = tmp_path / "data" / "common" / "meshes"
    common.mkdir(parents=True)
    (common / "quad.obj").write_text("v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nf 1 2 3 4\n")
    scenes = tmp_path / "data" / "docs" / "scenes"
    scenes.mkdir(parents=True)
    (scenes / "light.xml").write_text('<scene version="3.0.0"><emitter type="point"><point name="position" '
                                      'value="0, 0, 3"/><rgb name="intensity" value="5"/></emitter></scene>')
    (scenes / "scene.xml").write_text("""<scene version="3.0.0"><path value="../../common"/>
        <include filename="light.xml"/>
        <shape type="obj"><string name="filename" value="meshes/quad.obj"/>
            <bsdf type="phong" id="red"><rgb name="diffuse_reflectance" value="0.5, 0.2, 0.2"/></bsdf></shape></scene>""")
    staging = tmp_path / "out"  # a sibling of the scene's folders, as staging and output folders are
    staging.mkdir()
    assert _phong_scene(scenes / "scene.xml", staging) == ([], {})
    scene = mi.load_file(str(staging / "source.xml"), optimize=False)
    assert len(scene.shapes()) == 1 and len(scene.emitters()) == 1
    assert scene.shapes()[0].bsdf().id() == "red"


def test_a_scenes_include_takes_the_scenes_defaults_and_only_materials_are_named(tmp_path):
    """An included file may use a ``$name`` whose ``<default>`` the including scene gives, as
    Mitsuba reads it; the BSDF nested in a shape's twosided is the twosided's part, not a
    material, and gets no id of its own. (The staging step of convert, without the fits.)"""
    from phongvsphys.commands.convert import _phong_scene

    phongvsphys.set_variant()
    (tmp_path / "light.xml").write_text('<scene version="3.0.0"><emitter type="point"><point name="position" '
                                        'value="0, 0, 3"/><rgb name="intensity" value="$power"/></emitter></scene>')
    source = tmp_path / "scene.xml"
    source.write_text("""<scene version="3.0.0"><default name="power" value="7"/>
        <include filename="light.xml"/>
        <shape type="sphere"><bsdf type="twosided"><bsdf type="phong"/></bsdf></shape>
        <shape type="rectangle"><bsdf type="phong"/></shape></scene>""")
    staging = tmp_path / "staging"
    staging.mkdir()
    notes, ids = _phong_scene(source, staging)
    assert notes == ["2 inline BSDF(s) named twosided_1, phong_1 (materials are converted by id)"] and ids == {}
    scene = mi.load_file(str(staging / "source.xml"))
    assert len(scene.emitters()) == 1
    assert "7" in (staging / "source.xml").read_text().split("intensity", 1)[1][:40]


def test_each_mtl_ni_goes_to_its_own_material_under_the_imports_ids(tmp_path):
    """Materials named ``light`` (the importer's light takes that id) or ``Mat A`` and ``Mat_A``
    (one id once cleaned up) get unique ids: each MTL ``Ni`` note must follow its material's
    id as the import made it, not a second copy of the naming rule."""
    from types import SimpleNamespace

    from phongvsphys.commands.convert import _offer_ni
    from phongvsphys.legacy.obj_import import import_obj

    phongvsphys.set_variant()
    (tmp_path / "m.mtl").write_text("newmtl light\nKd 0.5 0.5 0.5\nKs 0.04 0.04 0.04\nNi 1.3\n"
                                    "newmtl Mat A\nKd 0.5 0.1 0.1\nKs 0.04 0.04 0.04\nNi 1.4\n"
                                    "newmtl Mat_A\nKd 0.1 0.5 0.1\nKs 0.04 0.04 0.04\nNi 1.6\n")
    faces = "".join(f"usemtl {m}\nf {3 * k + 1} {3 * k + 2} {3 * k + 3}\n" for k, m in enumerate(("light", "Mat A", "Mat_A")))
    obj = tmp_path / "m.obj"
    obj.write_text("mtllib m.mtl\n" + "".join(f"v {k} 0 0\nv {k + 1} 0 0\nv {k} 1 0\n" for k in range(3)) + faces)
    out = tmp_path / "out"
    out.mkdir()
    ids = import_obj(obj, out).material_ids
    assert ids == {"light": "light_", "Mat A": "Mat_A", "Mat_A": "Mat_A_"}
    conversions = [SimpleNamespace(id=i, bsdf={"int_ior": 1.5}, notes=[], kind="roughplastic") for i in ids.values()]
    _offer_ni(obj, conversions, ids)
    said = {c.id: c.notes for c in conversions}
    assert "Ni 1.3" in said["light_"][0] and "Ni 1.4" in said["Mat_A"][0] and "Ni 1.6" in said["Mat_A_"][0]
