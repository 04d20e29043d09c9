"""Hostile scenes (issue 20, part 2): the scene rewrites (``upgrade``, ``fit --scene``) and
scene loading against files a user may have: ids nothing references, ``<include>``d 0.x
files, malformed colours, odd encodings and file names, broken meshes, degenerate lights.

Each test names its item of the review in its docstring; scenes are written into ``tmp_path``.
"""

import json
import os
import xml.etree.ElementTree as ET
from pathlib import Path

import phongvsphys  # noqa: F401  (first: libLLVM choice)

import mitsuba as mi
import numpy as np
import pytest
from helpers import one_error_line

from phongvsphys import cli, scene_io, scene_xml
from phongvsphys.errors import UserError
from phongvsphys.fitting import PhongParams

pytestmark = pytest.mark.usefixtures("private_cache")  # conftest: each test its own cache


def run(argv, capsys):
    status = cli.main(argv)
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def ids_of(path: Path) -> dict:
    """tag -> sorted ids of the elements of the XML file ``path`` that have an ``id``."""
    found = {}
    for element in ET.parse(path).getroot().iter():
        if element.get("id") is not None and element.tag != "ref":
            found.setdefault(element.tag, []).append(element.get("id"))
    return {tag: sorted(ids) for tag, ids in found.items()}


# A 0.5 scene with an id on everything, most of them referenced by nothing: the sensor, its
# film, two shapes, an emitter, a nested BSDF and the documented sibling "ID.physical".
IDS_SCENE = """<scene version="0.5.0">
  <integrator type="direct"/>
  <sensor type="perspective" id="cam">
    <float name="fov" value="40"/>
    <transform name="toWorld"><lookat origin="0,0,5" target="0,0,0" up="0,1,0"/></transform>
    <film type="hdrfilm" id="film1"><integer name="width" value="16"/><integer name="height" value="12"/></film>
  </sensor>
  <bsdf type="phong" id="mat"><spectrum name="diffuseReflectance" value="0.5 0.2 0.1"/></bsdf>
  <bsdf type="roughconductor" id="mat.physical"><float name="alpha" value="0.2"/></bsdf>
  <shape type="sphere" id="ball"><ref id="mat"/></shape>
  <shape type="sphere" id="ball2"><point name="center" x="2" y="0" z="0"/><bsdf type="diffuse" id="inner"/></shape>
  <emitter type="point" id="lamp"><point name="position" x="0" y="3" z="3"/>
    <spectrum name="intensity" value="10"/></emitter>
</scene>
"""
IDS = {"sensor": ["cam"], "film": ["film1"], "bsdf": ["inner", "mat", "mat.physical"], "shape": ["ball", "ball2"],
       "emitter": ["lamp"]}


def test_upgrade_keeps_every_id(tmp_path, capsys):
    """Item 4: ids that nothing references (sensor, film, shapes, emitter, a nested BSDF, the
    ``ID.physical`` sibling) survive ``upgrade``, and the upgraded scene's shapes keep theirs."""
    old, new = tmp_path / "old.xml", tmp_path / "new.xml"
    old.write_text(IDS_SCENE)
    status, _, err = run(["upgrade", str(old), "-o", str(new)], capsys)
    assert status == 0, err
    assert ids_of(new) == IDS
    scene = mi.load_file(str(new))
    assert sorted(shape.id() for shape in scene.shapes()) == ["ball", "ball2"]
    assert sorted(shape.bsdf().id() for shape in scene.shapes()) == ["inner", "mat"]
    assert [emitter.id() for emitter in scene.emitters()] == ["lamp"]
    assert scene.sensors()[0].id() == "cam"
    # What the report reads: the shapes by their ids (not "sphere#6"), the physical sibling found.
    source = scene_io.open_scene(new)
    assert [(b.id, b.shapes) for b in source.bsdfs] == [("mat", ["ball"]), ("inner", ["ball2"])]
    assert scene_io.node_index(source, "mat.physical") is not None


def test_fit_scene_keeps_every_id(tmp_path):
    """Item 4: the ``fit --scene`` rewrite keeps the ids nothing references, the ``ID.physical``
    sibling of the replaced BSDF included."""
    upgraded = tmp_path / "scene.xml"
    upgraded.write_text(scene_xml.upgrade_scene(IDS_SCENE).text)
    params = PhongParams(diffuse=(0.3, 0.2, 0.1), specular=(0.2, 0.2, 0.2), exponent=20.0, lobe="phong")
    rewrite = scene_xml.replace_bsdf(str(upgraded), "mat", params, note="fitted")
    fitted = tmp_path / "fitted.xml"
    fitted.write_text(rewrite.text)
    assert ids_of(fitted) == IDS
    scene = mi.load_file(str(fitted))
    bsdfs = {shape.id(): shape.bsdf() for shape in scene.shapes()}
    assert sorted(bsdfs) == ["ball", "ball2"] and bsdfs["ball"].id() == "mat"
    assert mi.traverse(bsdfs["ball"])["exponent.value"][0] == pytest.approx(20.0)


def test_upgrade_upgrades_and_inlines_included_files(tmp_path, capsys):
    """Item 25: a 0.x ``<srgb>`` and a spectrum triple inside ``<include>``d files (one of them
    in another folder, with a mesh beside it) are upgraded; the result is one self-contained
    file, the included files are not changed, and ``upgrade -h`` says so."""
    (tmp_path / "parts" / "meshes").mkdir(parents=True)
    (tmp_path / "parts" / "meshes" / "quad.obj").write_text(
        "v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nf 1 2 3\nf 1 3 4\n")
    (tmp_path / "parts" / "materials.xml").write_text(
        '<scene version="0.5.0"><!-- materials -->'
        '<bsdf type="diffuse" id="red"><srgb name="reflectance" value="#ff0000"/></bsdf>'
        '<bsdf type="roughdiffuse" id="grey"><spectrum name="reflectance" value="0.2 0.4 0.6"/></bsdf>'
        '<include filename="quad.xml"/></scene>')
    (tmp_path / "parts" / "quad.xml").write_text(
        '<shape type="obj" id="quad" version="0.5.0"><string name="filename" value="meshes/quad.obj"/>'
        '<bsdf type="diffuse"><srgb name="reflectance" value="0.5"/></bsdf></shape>')
    old = tmp_path / "old.xml"
    old.write_text('<scene version="0.5.0"><include filename="parts/materials.xml"/>'
                   '<shape type="sphere" id="a"><ref id="red"/></shape>'
                   '<shape type="sphere" id="b"><ref id="grey"/></shape></scene>')
    before = {p: p.read_bytes() for p in tmp_path.rglob("*") if p.is_file()}
    new = tmp_path / "out" / "new.xml"
    status, _, err = run(["upgrade", str(old), "-o", str(new)], capsys)
    assert status == 0, err
    assert "include 'parts/materials.xml': inlined" in err and "include 'quad.xml': inlined" in err
    assert {p: p.read_bytes() for p in before} == before  # nothing the user had is changed
    assert "<include" not in new.read_text() and "srgb" not in new.read_text()
    scene = mi.load_file(str(new))
    shapes = {shape.id(): shape for shape in scene.shapes()}
    assert sorted(shapes) == ["a", "b", "quad"]
    assert shapes["quad"].face_count() == 2  # the included file's mesh, found from out/
    reflectance = {key: [float(v) for v in np.ravel(mi.traverse(shape.bsdf())["reflectance.value"])]
                   for key, shape in shapes.items()}
    assert reflectance["a"] == pytest.approx([1.0, 0.0, 0.0])
    assert reflectance["b"] == pytest.approx([0.2, 0.4, 0.6])
    assert reflectance["quad"] == pytest.approx([0.214041] * 3, rel=1e-5)  # sRGB 0.5, decoded
    status, out, _ = run(["upgrade", "-h"], capsys)
    assert status == 0 and "inlined" in out and "not changed" in out


def test_upgrade_refuses_an_include_loop_in_one_line(tmp_path, capsys):
    """Item 25: a file that includes itself is one error line; nothing is written."""
    old = tmp_path / "old.xml"
    old.write_text('<scene version="0.5.0"><include filename="other.xml"/></scene>')
    (tmp_path / "other.xml").write_text('<scene version="0.5.0"><include filename="other.xml"/></scene>')
    status, _, err = run(["upgrade", str(old), "-o", str(tmp_path / "new.xml")], capsys)
    assert status == 2 and "include loop" in one_error_line(err)
    assert not (tmp_path / "new.xml").exists()


def colour_scene(element: str, bsdf_id: str = "paint") -> str:
    return (f'<scene version="0.5.0"><shape type="sphere" id="ball"><bsdf type="diffuse" id="{bsdf_id}">{element}'
            f'</bsdf></shape></scene>')


@pytest.mark.parametrize("element, why", [
    ('<srgb name="reflectance" value="nan"/>', "finite"),
    ('<srgb name="reflectance" value="inf, 0, 0"/>', "finite"),
    ('<srgb name="reflectance" value="abc"/>', "not a number"),
    ('<srgb name="reflectance" value="#GGGGGG"/>', "#RRGGBB"),
    ('<srgb name="reflectance" value="#fff"/>', "#RRGGBB"),
    ('<srgb name="reflectance" value="0.1 0.2"/>', "one or three numbers"),
    ('<srgb name="reflectance" value="-0.5"/>', "negative"),
    ('<spectrum name="reflectance" value="1e999 0 0"/>', "finite"),
    ('<spectrum name="reflectance" value="1.2.3 0 0"/>', "not a number"),
])
def test_upgrade_refuses_a_malformed_colour_naming_the_element(tmp_path, capsys, element, why):
    """Item 29: a non-finite or malformed colour is one error line naming the element (tag and
    name), where it is (the BSDF's id) and the value; nothing is written."""
    old = tmp_path / "old.xml"
    old.write_text(colour_scene(element))
    status, _, err = run(["upgrade", str(old), "-o", str(tmp_path / "new.xml")], capsys)
    line = one_error_line(err)
    tag = element.split()[0][1:]
    value = element.split('value="')[1].split('"')[0]
    assert status == 2 and f"<{tag} name='reflectance'>" in line and "diffuse 'paint'" in line, line
    assert f"value={value!r}" in line and why in line and str(old) in line, line
    assert not (tmp_path / "new.xml").exists()


@pytest.mark.parametrize("encoding", ["utf-16", "utf-16-be", "utf-8-sig", "latin-1"])
def test_upgrade_reads_what_mitsuba_reads(tmp_path, capsys, encoding):
    """Item 29: Mitsuba's own reader takes a UTF-16 scene with its byte-order mark (and a UTF-8
    one with a BOM, and one that declares ISO-8859-1): so does ``upgrade``, and its result is UTF-8."""
    declaration = '<?xml version="1.0" encoding="ISO-8859-1"?>\n' if encoding == "latin-1" else ""

    def encoded(text):
        data = (declaration + text).encode(encoding)
        return b"\xfe\xff" + data if encoding == "utf-16-be" else data

    # Mitsuba 3 itself loads a (version 3) scene in this encoding.
    current = tmp_path / "current.xml"
    current.write_bytes(encoded(colour_scene('<rgb name="reflectance" value="1, 0, 0"/>', "café")
                                .replace("0.5.0", "3.0.0")))
    assert [shape.id() for shape in mi.load_file(str(current)).shapes()] == ["ball"]
    old, new = tmp_path / "old.xml", tmp_path / "new.xml"
    old.write_bytes(encoded(colour_scene('<srgb name="reflectance" value="#ff0000"/>', "café")))
    status, _, err = run(["upgrade", str(old), "-o", str(new)], capsys)
    assert status == 0, err
    assert 'id="café"' in new.read_bytes().decode("utf-8")
    scene = mi.load_file(str(new))
    assert scene.shapes()[0].bsdf().id() == "café"
    assert [float(v) for v in np.ravel(mi.traverse(scene.shapes()[0].bsdf())["reflectance.value"])] == [1, 0, 0]


def test_upgrade_refuses_undecodable_bytes_in_one_line(tmp_path, capsys):
    """Item 29: bytes that are not UTF-8 (and no BOM or declaration says otherwise) are one line
    naming the file and the byte, and saying to save it as UTF-8."""
    old = tmp_path / "old.xml"
    old.write_bytes(colour_scene('<srgb name="reflectance" value="0.5"/><!-- caf\xe9 -->').encode("latin-1"))
    status, _, err = run(["upgrade", str(old), "-o", str(tmp_path / "new.xml")], capsys)
    line = one_error_line(err)
    assert status == 2 and str(old) in line and "0xe9" in line and "save it as UTF-8" in line, line


POINT_SCENE = (Path(__file__).resolve().parents[1] / "scenes" / "lecture_point.xml").read_text()


@pytest.mark.slow
def test_a_scene_file_name_that_is_not_utf8_is_one_line_and_the_others_still_render(tmp_path, capsys):
    """Item 13: a scene named with a byte that is not UTF-8 (b"sc\\xe8ne.xml") is refused in one
    line naming it (its repr) by ``render``; in ``report FOLDER`` that scene fails alone and
    the other scenes of the folder still render onto the page."""
    folder = tmp_path / "scenes"
    folder.mkdir()
    bad = folder / os.fsdecode(b"sc\xe8ne.xml")
    bad.write_text(POINT_SCENE)
    (folder / "good.xml").write_text(POINT_SCENE)
    status, _, err = run(["render", str(bad), "--step", "physical", "-o", str(tmp_path / "r.png"),
                          "--spp", "2", "--size", "16"], capsys)
    line = one_error_line(err)
    assert status == 2 and repr(str(bad)) in line and "not valid UTF-8" in line, line
    assert not (tmp_path / "r.png").exists()
    status, _, err = run(["report", str(folder), "-o", str(tmp_path / "report"), "--spp", "2", "--size", "16",
                          "--quiet"], capsys)
    assert status == 1, err
    data = json.loads((tmp_path / "report" / "report.json").read_text(encoding="utf-8"))
    assert [(s["name"], s["status"]) for s in data["scenes"]] == [("good", "ok"), ("sc\\udce8ne", "failed")]
    assert "not valid UTF-8" in data["scenes"][1]["error"] and "good" not in data["failed"][0]
    assert "sc\\udce8ne.xml" in (tmp_path / "report" / "index.html").read_text(encoding="utf-8")


def test_a_garbage_ply_mesh_names_the_scene_the_shape_and_the_mesh_file(tmp_path, capsys):
    """Item 28 (scene half): a PLY file whose header holds bytes that are not UTF-8 is one line
    naming the scene file, the shape's id and the mesh file (not "'utf-8' codec can't decode")."""
    (tmp_path / "bad.ply").write_bytes(b"ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                                       b"\x8c\xbd\xf2\x06 end_header\n\x00\x01")
    scene = tmp_path / "mesh.xml"
    scene.write_text(POINT_SCENE.replace(
        '<shape type="sphere" id="sphere">',
        '<shape type="ply" id="blob"><string name="filename" value="bad.ply"/></shape>'
        '<shape type="sphere" id="sphere">'))
    status, _, err = run(["render", str(scene), "--step", "physical", "-o", str(tmp_path / "r.png"),
                          "--spp", "2", "--size", "16"], capsys)
    line = one_error_line(err)
    assert status == 2 and "codec" not in line, line
    assert str(scene) in line and "shape 'blob' (file 'bad.ply')" in line and "\\x8c" in line, line
    assert line.isprintable(), line


def test_a_zero_area_light_names_the_emitter_without_numpy_reprs(tmp_path, capsys):
    """Item 36: an area light whose to_world has a zero scale is one line naming the emitter
    (its id and plugin) and its shape and saying its area is zero; no NumPy reprs."""
    scene = tmp_path / "zero.xml"
    scene.write_text(POINT_SCENE.replace(
        '<shape type="sphere" id="sphere">',
        '<shape type="rectangle" id="panel"><transform name="to_world"><scale x="0" y="1" z="1"/>'
        '<translate y="3"/></transform><emitter type="area" id="softbox"><rgb name="radiance" value="1"/>'
        '</emitter></shape><shape type="sphere" id="sphere">'))
    status, _, err = run(["render", str(scene), "--step", "lecture", "-o", str(tmp_path / "r.png"),
                          "--spp", "2", "--size", "16"], capsys)
    line = one_error_line(err)
    assert status == 2 and "area emitter 'softbox' on shape 'panel'" in line and "area is zero" in line, line
    assert "np." not in line and not (tmp_path / "r.png").exists()


def test_an_area_light_with_a_zero_half_axis_says_so_in_plain_numbers():
    """Item 36: ``AreaLight``'s own check prints plain floats, even for NumPy inputs."""
    from phongvsphys.lights import AreaLight

    zero = tuple(np.zeros(3))
    with pytest.raises(ValueError) as caught:
        AreaLight(zero, zero, (np.float64(0.0), np.float64(1.0), np.float64(0.0)), 1.0)
    assert str(caught.value) == "half_u must not be the zero vector, got (0.0, 0.0, 0.0)"
    with pytest.raises(ValueError) as caught:
        AreaLight((np.float64("nan"), 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), 1.0)
    assert str(caught.value) == "center must be finite, got nan"


def test_upgrade_reads_an_include_of_another_version_or_of_none(tmp_path, capsys):
    """Item 25: an included Mitsuba 3 file in a 0.5 scene is left to Mitsuba's parser (which
    upgrades each file by its own version), and one without a version takes the scene's."""
    (tmp_path / "current.xml").write_text('<bsdf type="diffuse" id="new" version="3.0.0">'
                                          '<rgb name="reflectance" value="0.25"/></bsdf>')
    (tmp_path / "unversioned.xml").write_text('<bsdf type="diffuse" id="old"><srgb name="reflectance" value="1"/>'
                                              '</bsdf>')
    old = tmp_path / "old.xml"
    old.write_text('<scene version="0.5.0"><include filename="current.xml"/><include filename="unversioned.xml"/>'
                   '<shape type="sphere" id="a"><ref id="new"/></shape>'
                   '<shape type="sphere" id="b"><ref id="old"/></shape></scene>')
    new = tmp_path / "out" / "new.xml"
    status, _, err = run(["upgrade", str(old), "-o", str(new)], capsys)
    assert status == 0, err
    assert "version 3.0.0 (the scene's is 0.5.0), read by Mitsuba's parser" in err
    assert "'unversioned.xml': no version attribute, read as version 0.5.0" in err
    scene = mi.load_file(str(new))
    reflectance = {shape.id(): float(np.ravel(mi.traverse(shape.bsdf())["reflectance.value"])[0])
                   for shape in scene.shapes()}
    assert reflectance == pytest.approx({"a": 0.25, "b": 1.0})


def test_upgrade_and_fit_scene_with_file_names_that_are_not_utf8(tmp_path, capsys):
    """Item 13, the rewrites: ``upgrade`` reads a scene whose name is not UTF-8 (its header
    comment shows the byte escaped), refuses such an output name in one line (Mitsuba could not
    open it) and writes nothing; ``fit --scene``'s rewrite refuses such a scene in one line."""
    old = tmp_path / os.fsdecode(b"l\xe8gacy.xml")
    old.write_text(IDS_SCENE)
    new = tmp_path / "new.xml"
    status, _, err = run(["upgrade", str(old), "-o", str(new)], capsys)
    assert status == 0, err
    assert "Upgraded from l\\udce8gacy.xml" in new.read_text(encoding="utf-8")
    bad_out = tmp_path / os.fsdecode(b"n\xe8w.xml")
    status, _, err = run(["upgrade", str(old), "-o", str(bad_out)], capsys)
    line = one_error_line(err)
    assert status == 2 and repr(str(bad_out)) in line and "not valid UTF-8" in line, line
    assert set(os.listdir(os.fsencode(tmp_path))) - {b"cache"} == {os.fsencode(old.name), b"new.xml"}
    params = PhongParams(diffuse=(0.3, 0.2, 0.1), specular=(0.2, 0.2, 0.2), exponent=20.0, lobe="phong")
    with pytest.raises(UserError, match="not valid UTF-8") as caught:
        scene_xml.replace_bsdf(str(old), "mat", params)
    assert repr(str(old)) in str(caught.value)


def test_a_malformed_colour_in_an_included_file_names_that_file(tmp_path, capsys):
    """Items 25 and 29: the error line of a bad ``<srgb>`` in an included file names that file."""
    (tmp_path / "paint.xml").write_text('<bsdf type="diffuse" id="paint" version="0.5.0">'
                                        '<srgb name="reflectance" value="#12345"/></bsdf>')
    old = tmp_path / "old.xml"
    old.write_text('<scene version="0.5.0"><include filename="paint.xml"/>'
                   '<shape type="sphere"><ref id="paint"/></shape></scene>')
    status, _, err = run(["upgrade", str(old), "-o", str(tmp_path / "new.xml")], capsys)
    line = one_error_line(err)
    assert status == 2 and str(tmp_path / "paint.xml") in line and "value='#12345'" in line, line
    assert not (tmp_path / "new.xml").exists()
