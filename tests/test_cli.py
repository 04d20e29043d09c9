"""The CLI around the tools: --version, -h, bare command, scenes, doctor, upgrade, fit --xml /
--scene, progress and the fit cache. Images are tiny and fits use the --quick grid."""

import json
import re
import xml.etree.ElementTree as ET
from importlib import metadata
from pathlib import Path

import phongvsphys  # noqa: F401  (first: libLLVM choice)

import mitsuba as mi
import numpy as np
import pytest

from phongvsphys import cli
from phongvsphys.commands import doctor, scenes

DATA = Path(__file__).parent / "data"
LEGACY = DATA / "legacy_phong_0.5.xml"
SCENE = Path(__file__).parents[1] / "scenes" / "lecture_point.xml"


pytestmark = pytest.mark.usefixtures("private_cache")  # conftest: each test its own cache


def run(argv, capsys):
    status = cli.main(argv)
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def command_names():
    import typer.main

    return sorted(typer.main.get_command(cli.app).commands)


def test_version_names_the_three_versions(capsys):
    status, out, err = run(["--version"], capsys)
    assert status == 0 and err == ""
    expected = (f"phongvsphys {phongvsphys.__version__} (mitsuba {metadata.version('mitsuba')}, "
                f"drjit {metadata.version('drjit')})")
    assert out.strip() == expected
    assert re.fullmatch(r"phongvsphys \d+\.\d+\.\d+ \(mitsuba \d+\.\d+\.\d+, drjit \d+\.\d+\.\d+\)", out.strip())


@pytest.mark.parametrize("argv", [[], ["-h"], ["--help"]])
def test_bare_command_and_help_print_the_help_and_exit_0(argv, capsys):
    status, out, err = run(argv, capsys)
    assert status == 0 and err == "", err
    assert "Usage: phongvsphys" in out
    for name in ("report", "fit", "analyze", "scenes", "doctor", "upgrade"):
        assert name in out


def test_every_command_takes_h_and_fit_help_names_no_issue(capsys):
    names = command_names()
    assert {"analyze", "bench", "doctor", "fit", "report", "scenes", "upgrade"} <= set(names)
    for name in names:
        status, out, err = run([name, "-h"], capsys)
        assert status == 0 and err == "", (name, err)
        assert f"Usage: phongvsphys {name}" in out, name
    _, fit_help, _ = run(["fit", "--help"], capsys)
    assert not re.search(r"issue", fit_help, re.I)


def test_scenes_lists_every_shipped_scene_with_a_sentence(capsys):
    status, out, err = run(["scenes"], capsys)
    assert status == 0, err
    shipped = sorted(p.stem for p in SCENE.parent.glob("*.xml"))
    lines = out.splitlines()
    assert [line.split()[0] for line in lines[:-1]] == shipped
    for line in lines[:-1]:
        description = line.split(None, 1)[1]
        assert description.endswith((".", '."', '".')), line  # a whole first sentence
    assert lines[-1].startswith(f"{len(shipped)} scenes")


def test_scene_description_prefers_the_phongvsphys_line(tmp_path):
    tagged = tmp_path / "tagged.xml"
    tagged.write_text("<!-- phongvsphys: Fresnel at grazing angles.\n     More text. -->\n<scene version='3.0.0'/>")
    plain = tmp_path / "plain.xml"
    plain.write_text("<!-- A sphere (\"a ... b\") lit from above. Second sentence. -->\n<scene version='3.0.0'/>")
    bare = tmp_path / "bare.xml"
    bare.write_text("<scene version='3.0.0'/>")
    assert scenes.describe_scene(tagged) == "Fresnel at grazing angles."
    assert scenes.describe_scene(plain) == 'A sphere ("a ... b") lit from above.'
    assert "no description" in scenes.describe_scene(bare)


def test_doctor_exit_status_follows_what_is_missing(capsys, monkeypatch):
    status, out, _ = run(["doctor"], capsys)
    checks = doctor.diagnose()
    missing = [c for c in checks if not c.ok]
    assert status == (1 if missing else 0)
    assert ("all is well" in out) == (not missing)
    for line in ("variant", "libLLVM", "phong plugin", "mitsuba", "drjit", "numpy", "colour-science",
                 "flip-evaluator", "matplotlib", "jinja2"):
        assert re.search(rf"^(ok|MISSING)\s+{re.escape(line)}\s", out, re.M), line
    # Without the browser programs the doctor says what to install, and exits 1.
    monkeypatch.setattr(doctor.shutil, "which", lambda name: None)
    monkeypatch.setenv("PHONGVSPHYS_VARIANT", "llvm_ad_rgb")
    status, out, _ = run(["doctor"], capsys)
    assert status == 1
    assert "apt-get install chromium-driver" in out and "apt-get install chromium" in out
    assert "llvm_ad_rgb (set by PHONGVSPHYS_VARIANT)" in out


def test_upgrade_makes_a_0_5_scene_load_and_render(tmp_path, capsys):
    new = tmp_path / "upgraded.xml"
    status, out, err = run(["upgrade", str(LEGACY), "-o", str(new)], capsys)
    assert status == 0, err
    changes = [line for line in err.splitlines() if line.startswith("upgrade: ")]
    assert len(changes) == len(err.splitlines())  # every stderr line is one change
    text = "\n".join(changes)
    for fragment in ("<spectrum name='diffuseReflectance'> of three numbers -> <rgb", "roughdiffuse -> diffuse",
                     "roughness is dropped", "ldrfilm -> hdrfilm", "specularReflectance", "lobe = phong"):
        assert fragment in text, fragment
    scene = mi.load_file(str(new))
    # The 0.5 phong: k_d = (0.588, 0.1, 0.1), k_s = 0.3, n = 50, normalised mirror lobe.
    phong = next(s.bsdf() for s in scene.shapes() if s.bsdf().id() == "shiny")
    params = mi.traverse(phong)
    np.testing.assert_allclose(np.ravel(params["diffuse_reflectance.value"]), [0.588, 0.1, 0.1], rtol=1e-6)
    assert params["exponent.value"][0] == pytest.approx(50.0)
    assert "lobe=phong" in str(phong) and "normalized=True" in str(phong)
    # The film keeps the 0.5 size; the direct integrator sees the point light: a lit, finite image.
    image = np.asarray(mi.render(scene, spp=4))
    assert image.shape == (24, 32, 3)
    assert np.all(np.isfinite(image)) and image.max() > 0.05


def test_upgrade_into_another_folder_keeps_mesh_files_found(tmp_path, capsys):
    # A 0.5 scene beside its mesh (a unit quad in z = 0, normal +z); the upgrade goes elsewhere.
    old_dir, new_dir = tmp_path / "old", tmp_path / "elsewhere" / "new"
    (old_dir / "meshes").mkdir(parents=True)
    (old_dir / "meshes" / "quad.obj").write_text("v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nf 1 2 3\nf 1 3 4\n")
    (old_dir / "scene.xml").write_text(
        '<scene version="0.5.0"><shape type="obj"><string name="filename" value="meshes/quad.obj"/>'
        '<bsdf type="roughdiffuse"><spectrum name="reflectance" value="0.2 0.4 0.6"/></bsdf></shape></scene>')
    status, _, err = run(["upgrade", str(old_dir / "scene.xml"), "-o", str(new_dir / "scene.xml")], capsys)
    assert status == 0, err
    assert "filename 'meshes/quad.obj' -> '../../old/meshes/quad.obj'" in err
    scene = mi.load_file(str(new_dir / "scene.xml"))
    # Two triangles of the quad; its BSDF the diffuse one with the spectrum triple as RGB.
    assert scene.shapes()[0].face_count() == 2
    np.testing.assert_allclose(np.ravel(mi.traverse(scene.shapes()[0].bsdf())["reflectance.value"]),
                               [0.2, 0.4, 0.6], rtol=1e-6)


def test_upgrade_refuses_to_overwrite_its_input_and_writes_nothing_that_does_not_load(tmp_path, capsys):
    old = tmp_path / "old.xml"
    old.write_text(LEGACY.read_text())
    status, _, err = run(["upgrade", str(old), "-o", str(old)], capsys)
    assert status == 2 and "is the input" in err and old.read_text() == LEGACY.read_text()
    broken = tmp_path / "broken.xml"
    broken.write_text('<scene version="0.5.0"><bsdf type="velvet"/></scene>')
    status, _, err = run(["upgrade", str(broken), "-o", str(tmp_path / "new.xml")], capsys)
    assert status == 2 and err.count("\n") == 1 and "phongvsphys: error: upgrade:" in err, err
    assert not (tmp_path / "new.xml").exists() and not list(tmp_path.glob(".new.xml*"))


def test_fit_xml_of_a_target_named_with_dashes_loads_in_a_scene(tmp_path, capsys):
    target = tmp_path / "my--mat.xml"
    target.write_text('<bsdf type="phong" id="gold" version="3.0.0"><float name="exponent" value="30"/>'
                      '<string name="lobe" value="blinn"/></bsdf>')
    xml = tmp_path / "fit.xml"
    status, _, err = run(["fit", str(target), "--quick", "--quiet", "--xml", str(xml), "--json",
                          str(tmp_path / "fit.json")], capsys)
    assert status == 0, err
    ET.parse(xml)  # "--" inside a comment would be a parse error
    root = ET.parse(xml).getroot()
    assert root.tag == "bsdf" and root.get("id") == "gold" and root.get("version") == "3.0.0"
    scene = mi.load_string(f'<scene version="3.0.0"><include filename="{xml}"/>'
                           '<shape type="sphere"><ref id="gold"/></shape></scene>')
    # A Blinn target's first start is its own mapping: the fit recovers n = 30.
    assert mi.traverse(scene.shapes()[0].bsdf())["exponent.value"][0] == pytest.approx(30.0, rel=1e-3)


def test_fit_scene_writes_a_copy_with_the_fit_in_place(tmp_path, capsys):
    out = tmp_path / "fitted_scene.xml"
    status, stdout, err = run(["fit", f"{SCENE}#sphere_material", "--quick", "--quiet", "--lobe", "phong",
                               "--scene", str(SCENE), "-o", str(out)], capsys)
    assert status == 0, err
    scene = mi.load_file(str(out))
    bsdfs = {s.bsdf().id(): s.bsdf() for s in scene.shapes()}
    # The target is the scene's own phong (mirror lobe, n = 30): the fit is exact, n stays 30.
    fitted = mi.traverse(bsdfs["sphere_material"])
    assert fitted["exponent.value"][0] == pytest.approx(30.0, rel=1e-3)
    np.testing.assert_allclose(np.ravel(fitted["diffuse_reflectance.value"]), [0.7, 0.2, 0.15], atol=1e-3)
    # The other material is untouched: k_d = 0.5, k_s = 0.
    floor = mi.traverse(bsdfs["floor_material"])
    np.testing.assert_allclose(np.ravel(floor["diffuse_reflectance.value"]), [0.5] * 3)
    ET.parse(out)  # the header comment is valid XML


@pytest.mark.parametrize("argv, fragment", [
    (["fit", "roughconductor:alpha=0.1", "--scene", "s.xml"], "--scene S.xml and -o OUT.xml go together"),
    (["fit", "roughconductor:alpha=0.1", "--scene", str(SCENE), "-o", "x.xml"], "give TARGET as SCENE.xml#ID"),
    (["fit", f"{SCENE}#sphere_material", "--lobe", "both", "--scene", str(SCENE), "-o", "x.xml"], "one lobe"),
    (["upgrade", "missing_old.xml", "-o", "new.xml"], "no such scene file"),
])
def test_bad_fit_and_upgrade_arguments_exit_2_with_one_line(argv, fragment, capsys):
    status, _, err = run(argv, capsys)
    assert status == 2 and len(err.splitlines()) == 1 and fragment in err, err


@pytest.mark.slow
def test_second_fit_reads_the_cache_and_does_no_fitting(tmp_path, capsys, monkeypatch):
    from phongvsphys import fitting

    argv = ["fit", "roughconductor:alpha=0.2", "--quick", "--lobe", "both", "--json"]
    status, first_out, first_err = run(argv + [str(tmp_path / "a.json")], capsys)
    assert status == 0, first_err
    # Not a terminal: one progress line per lobe, each with its fit time.
    assert re.findall(r"^fit (\d)/2: .* \[(\w+)\] [\d.]+ s", first_err, re.M) == [("1", "blinn"), ("2", "phong")]

    def no_fitting(*args, **kwargs):
        raise AssertionError("fit_phong ran although the cache holds this fit")

    monkeypatch.setattr(fitting, "fit_phong", no_fitting)
    status, second_out, second_err = run(argv + [str(tmp_path / "b.json")], capsys)
    assert status == 0, second_err
    assert second_err.count(" cached") == 2
    assert (tmp_path / "a.json").read_text() == (tmp_path / "b.json").read_text()
    assert first_out.replace("a.json", "b.json") == second_out
    # A damaged entry is ignored (the fit runs again); --quiet prints no progress.
    for entry in (tmp_path / "cache" / "phongvsphys" / "fits").glob("*.npz"):
        entry.write_bytes(b"not a zip file")
    monkeypatch.undo()
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    status, _, third_err = run(argv + [str(tmp_path / "c.json"), "--quiet"], capsys)
    assert status == 0 and third_err == "", third_err
    # Refitted (the wall time is new), with the same result (the fit is deterministic).
    refit, cached = (json.loads((tmp_path / f"{n}.json").read_text()) for n in "ca")
    assert [r.pop("fit_seconds") for r in refit] != [r.pop("fit_seconds") for r in cached]
    assert refit == cached


def test_cache_key_changes_with_every_input():
    from phongvsphys.fitting.cache import cache_key

    base = {"target": "roughconductor:alpha=0.2", "lobe": "blinn", "settings": {"iterations": 20}}
    keys = {cache_key("brdf_fit", **base),
            cache_key("brdf_fit", **dict(base, target="roughconductor:alpha=0.3")),
            cache_key("brdf_fit", **dict(base, lobe="phong")),
            cache_key("brdf_fit", **dict(base, settings={"iterations": 21})),
            cache_key("image_fit", **base)}
    assert len(keys) == 5
    assert cache_key("brdf_fit", **base) == cache_key("brdf_fit", **dict(base))


def test_editing_a_target_file_invalidates_its_cached_fit(tmp_path, capsys):
    target = tmp_path / "mat.xml"
    argv = ["fit", f"{target}#m", "--quick", "--json"]
    target.write_text('<bsdf type="phong" id="m" version="3.0.0"><float name="exponent" value="30"/>'
                      '<string name="lobe" value="blinn"/></bsdf>')
    assert run(argv + [str(tmp_path / "a.json")], capsys)[0] == 0
    status, _, err = run(argv + [str(tmp_path / "b.json")], capsys)
    assert status == 0 and " cached" in err
    target.write_text(target.read_text().replace('value="30"', 'value="60"'))
    status, _, err = run(argv + [str(tmp_path / "c.json")], capsys)
    assert status == 0 and " cached" not in err, err
    # A Blinn target's first start is its own mapping: the new fit has the new exponent.
    assert json.loads((tmp_path / "c.json").read_text())[0]["fitted_exponent"] == pytest.approx(60.0, rel=1e-3)


def test_progress_is_a_bar_on_a_terminal_and_lines_elsewhere():
    import io

    from phongvsphys.progress import progress

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    for stream, quiet in ((Terminal(), False), (io.StringIO(), False), (io.StringIO(), True)):
        with progress(2, "fit", quiet=quiet, stream=stream) as step:
            step("first")
            step("second")
        text = stream.getvalue()
        if quiet:
            assert text == ""
        elif isinstance(stream, Terminal):
            assert "fit" in text and "fit 1/2: first" not in text  # rich's bar, not the log lines
        else:
            assert re.findall(r"^fit (\d)/2: (\w+) \(", text, re.M) == [("1", "first"), ("2", "second")]


def test_a_mitsuba_0x_scene_that_does_not_load_says_how_to_upgrade_it(capsys):
    """A technical artist's old scene: the one-line error names the fix, the upgrade command."""
    status, _, err = run(["render", str(LEGACY), "--step", "lecture", "--size", "8", "--spp", "1", "-o",
                          "never-written.png"], capsys)
    assert status == 2 and "Traceback" not in err
    assert "it is a Mitsuba 0.5.0 scene" in err and f"phongvsphys upgrade {LEGACY}" in err
    assert len(err.strip().splitlines()) == 1
