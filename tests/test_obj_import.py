"""``phongvsphys import MODEL.obj -o DIR`` and ``.obj`` scenes in report / render / sweep.

The test model is tests/data/obj/cornell_box.obj (written for these tests in the style of
McGuire's archive: quads, groups, usemtl, mtllib, negative indices, normals and UVs on some
faces only, a map_Kd texture); smaller models are written per test. Renders are tiny.
"""

import math
import os
from pathlib import Path

import phongvsphys  # noqa: F401  (first: libLLVM choice)

import mitsuba as mi
import numpy as np
import pytest

from helpers import one_error_line
from phongvsphys import cli, model
from phongvsphys.legacy.obj_mtl import read_obj

DATA = Path(__file__).parent / "data" / "obj"
BOX = DATA / "cornell_box.obj"

pytestmark = pytest.mark.usefixtures("private_cache")


def run(argv, capsys):
    status = cli.main([str(a) for a in argv])
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def write(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.write_text(text, encoding="utf-8")
    return path


def imported(tmp_path, obj, capsys, *options):
    out = tmp_path / "imported"
    status, _, err = run(["import", obj, "-o", out, "--size", "24x16", "--spp", "4", *options], capsys)
    assert status == 0, err
    notes = [line[len("import: "):] for line in err.splitlines() if line.startswith("import: ")]
    return out, notes


def phong_of(scene, shape_id):
    shape = next(s for s in scene.shapes() if s.id() == shape_id)
    return shape.bsdf().phong_parameters()


def render(path, spp=4):
    scene = mi.load_file(str(path), optimize=False)
    return scene, np.array(mi.render(scene, spp=spp), dtype=np.float64)


# ---- the reader --------------------------------------------------------------------------

def test_reader_triangulates_quads_and_resolves_negative_indices():
    obj = read_obj(BOX)
    parts = {p.group: p for p in obj.parts}
    assert list(parts) == ["floor", "ceiling", "backWall", "rightWall", "leftWall", "shortBox", "tallBox"]
    assert {g: len(p.corners) for g, p in parts.items()} == {
        "floor": 2, "ceiling": 2, "backWall": 2, "rightWall": 2, "leftWall": 2, "shortBox": 12, "tallBox": 12}
    # The short box's faces use -8..-1: they must name the 8 vertices written just before them.
    used = np.unique(parts["shortBox"].corners[:, :, 0])
    assert used.tolist() == list(range(20, 28))
    # Texcoords only on the back wall, normals only on the floor; -1 elsewhere.
    assert (parts["backWall"].corners[:, :, 1] >= 0).all() and (parts["ceiling"].corners[:, :, 1:] == -1).all()
    assert (parts["floor"].corners[:, :, 2] == 0).all()
    # Fan triangulation keeps the polygon's area (the floor is 2 x 2).
    p = obj.positions[parts["floor"].corners[:, :, 0]]
    area = 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1).sum()
    assert area == pytest.approx(4.0)
    assert obj.materials["shortBox"].ni == 1.5 and obj.materials["backWall"].maps["map_Kd"][0].name == "checker.png"


def test_a_pentagon_becomes_three_triangles_of_its_area(tmp_path):
    angles = np.radians(np.arange(5) * 72.0)
    vertices = "".join(f"v {math.cos(a):.9f} {math.sin(a):.9f} 0\n" for a in angles)
    obj = read_obj(write(tmp_path, "penta.obj", vertices + "f 1 2 3 4 5\n"))
    corners = obj.parts[0].corners[:, :, 0]
    p = obj.positions[corners]
    area = 0.5 * np.linalg.norm(np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), axis=1).sum()
    assert len(corners) == 3 and area == pytest.approx(5 / 2 * math.sin(math.radians(72)))


# ---- import: the scene ---------------------------------------------------------------------

@pytest.mark.slow
def test_import_writes_a_scene_of_phong_materials_from_the_mtl(tmp_path, capsys):
    out, notes = imported(tmp_path, BOX, capsys)
    assert sorted(p.name for p in (out / "meshes").iterdir()) == sorted(
        f"{g}-{m}.ply" for g, m in (("floor", "floor"), ("ceiling", "floor"), ("backWall", "backWall"),
                                    ("rightWall", "rightWall"), ("leftWall", "leftWall"),
                                    ("shortBox", "shortBox"), ("tallBox", "tallBox")))
    scene = mi.load_file(str(out / "scene.xml"), optimize=False)
    assert len(scene.shapes()) == 7
    short = phong_of(scene, "shortBox-shortBox")
    assert short.diffuse_rgb == pytest.approx((0.725, 0.71, 0.68)) and short.specular_rgb == pytest.approx((0.04,) * 3)
    assert short.ambient_rgb == pytest.approx((0.725, 0.71, 0.68))
    assert short.exponent == pytest.approx(100) and short.lobe == "blinn"  # the MTL spec's (H . Hj)^Ns
    left = phong_of(scene, "leftWall-leftWall")  # illum 1: no specular term
    assert left.specular_rgb == (0.0, 0.0, 0.0)
    assert phong_of(scene, "backWall-backWall").diffuse_rgb is None  # the checker texture
    # The meshes hold the OBJ's geometry: the scene's box is the OBJ's box.
    box = scene.bbox()
    assert np.allclose([box.min, box.max], [[-1, 0, -1], [1, 2, 1]], atol=1e-6)
    assert any("Ni 1.5" in n for n in notes) and any(n.startswith("light: a point light") for n in notes)
    assert (out / "notes.txt").read_text().splitlines() == notes


SQUARES = "".join(f"v {x + dx} {dy} 0\n" for x in range(4) for dx, dy in ((0, 0), (1, 0), (1, 1), (0, 1)))


def test_material_names_that_collide_with_the_scenes_ids_get_ids_of_their_own(tmp_path, capsys):
    """tinyobjloader's and McGuire's Cornell boxes name a material ``light``; the importer's own
    light and camera are ``light`` and ``camera``, and ``Mat A`` and ``Mat_A`` clean up to one
    id: each material gets a unique id (said in a note) and keeps its own colour."""
    write(tmp_path, "m.mtl", "newmtl light\nKd 0.1 0.2 0.3\nnewmtl camera\nKd 0.4 0.4 0.4\n"
                             "newmtl Mat A\nKd 0.5 0.1 0.1\nnewmtl Mat_A\nKd 0.1 0.5 0.1\n")
    faces = "".join(f"usemtl {m}\nf {4 * k + 1} {4 * k + 2} {4 * k + 3} {4 * k + 4}\n"
                    for k, m in enumerate(("light", "camera", "Mat A", "Mat_A")))
    obj = write(tmp_path, "m.obj", "mtllib m.mtl\n" + SQUARES + faces)
    out, notes = imported(tmp_path, obj, capsys)
    scene = mi.load_file(str(out / "scene.xml"), optimize=False)
    colours = sorted(s.bsdf().phong_parameters().diffuse_rgb for s in scene.shapes())
    expected = sorted([(0.1, 0.2, 0.3), (0.4, 0.4, 0.4), (0.5, 0.1, 0.1), (0.1, 0.5, 0.1)])
    assert np.allclose(colours, expected)
    ids = [s.bsdf().id() for s in scene.shapes()] + [s.id() for s in scene.shapes()]
    assert len(set(ids)) == len(ids) and not {"light", "camera"} & set(ids)
    assert any(n.startswith("material 'light': XML id 'light_'") for n in notes)
    assert any(n.startswith("material 'Mat_A': XML id 'Mat_A_'") for n in notes)


def test_a_reflectance_above_1_is_clamped_and_said_naming_the_material(tmp_path, capsys):
    """``Kd 1.5 ..`` and ``Ka 20 20 20`` (an old way of marking a lamp) are no reflectances:
    Mitsuba refuses them. The import clamps each channel to 1 and says so, naming the
    material and its line; an illum 0 material's Kd is a radiance and keeps its value."""
    write(tmp_path, "m.mtl", "newmtl hot\nKd 1.5 0.2 0.2\nKs 0.1 1.2 0.1\nNs 20\nnewmtl lamp\nKa 20 20 20\n"
                             "Kd 0.8 0.8 0.8\nnewmtl glow\nillum 0\nKd 3 2 1\n")
    faces = "".join(f"usemtl {m}\nf {4 * k + 1} {4 * k + 2} {4 * k + 3} {4 * k + 4}\n"
                    for k, m in enumerate(("hot", "lamp", "glow")))
    obj = write(tmp_path, "m.obj", "mtllib m.mtl\n" + SQUARES + faces)
    out, notes = imported(tmp_path, obj, capsys)
    scene = mi.load_file(str(out / "scene.xml"), optimize=False)
    hot = phong_of(scene, "default-hot")
    assert hot.diffuse_rgb == pytest.approx((1.0, 0.2, 0.2)) and hot.specular_rgb == pytest.approx((0.1, 1.0, 0.1))
    assert phong_of(scene, "default-lamp").ambient_rgb == pytest.approx((1.0, 1.0, 1.0))
    said = [n for n in notes if "clamped to" in n]
    assert len(said) == 3 and all("m.mtl:" in n for n in said)
    assert any(n.startswith("material 'hot'") and "Kd 1.5 0.2 0.2 clamped to 1 0.2 0.2" in n for n in said)
    assert any(n.startswith("material 'lamp'") and "Ka 20 20 20 clamped to 1 1 1" in n for n in said)
    glow = next(s for s in scene.shapes() if s.id() == "default-glow")
    assert glow.is_emitter()


@pytest.mark.slow
def test_lobe_and_view_options(tmp_path, capsys):
    out, _ = imported(tmp_path, BOX, capsys, "--lobe", "phong", "--view", "top")
    scene = mi.load_file(str(out / "scene.xml"), optimize=False)
    assert phong_of(scene, "tallBox-tallBox").lobe == "phong"
    origin = np.array(scene.sensors()[0].world_transform() @ mi.ScalarPoint3f(0, 0, 0)).ravel()
    assert origin[0] == pytest.approx(0, abs=1e-5) and origin[2] == pytest.approx(0, abs=1e-5) and origin[1] > 2


@pytest.mark.slow
@pytest.mark.parametrize("size", ["24x16", "16x24"])
def test_the_default_view_frames_the_whole_model(tmp_path, capsys, size):
    # Every corner of the bounding box projects inside the film, whatever its aspect.
    out = tmp_path / size
    assert run(["import", BOX, "-o", out, "--size", size], capsys)[0] == 0
    scene = mi.load_file(str(out / "scene.xml"), optimize=False)
    sensor = scene.sensors()[0]
    to_camera = sensor.world_transform().inverse()
    width, height = (int(v) for v in size.split("x"))
    half = math.tan(math.radians(40 / 2))  # on the smaller side
    low, high = np.array(scene.bbox().min), np.array(scene.bbox().max)
    for corner in np.array(np.meshgrid(*zip(low, high))).reshape(3, -1).T:
        p = np.array(to_camera @ mi.ScalarPoint3f(*corner)).ravel()
        assert p[2] > 0  # in front of the camera (Mitsuba's camera looks down +z)
        x, y = p[0] / p[2], p[1] / p[2]
        scale = half * max(width, height) / min(width, height)
        limits = (scale, half) if width > height else (half, scale)
        assert abs(x) <= limits[0] and abs(y) <= limits[1]
    assert list(sensor.film().size()) == [width, height]


@pytest.mark.slow
def test_an_emitting_material_makes_the_mesh_an_area_light_of_radiance_ke(tmp_path, capsys):
    out, notes = imported(tmp_path, DATA / "cornell_box_lit.obj", capsys, "--size", "96x64")
    scene = mi.load_file(str(out / "scene.xml"), optimize=False)
    # Direct light only: the light's own surface (Kd 0.78) reflects no light of its own onto itself.
    image = np.array(mi.render(scene, spp=4, integrator=mi.load_dict({"type": "direct"})), dtype=np.float64)
    lights = [s for s in scene.shapes() if s.emitter() is not None]
    assert [s.id() for s in lights] == ["light-light"] and len(scene.emitters()) == 1  # no default light
    assert not any(n.startswith("light:") for n in notes)
    # A pixel wholly on the light sees its radiance (a box filter): the MTL's Ke 17 12 4.
    brightest = image.reshape(-1, 3)[np.argmax(image.reshape(-1, 3).sum(axis=1))]
    assert brightest == pytest.approx((17, 12, 4), rel=1e-3)


@pytest.mark.slow
def test_illum_0_shows_its_texture_times_kd_unlit_and_the_right_way_up(tmp_path, capsys):
    # A quad facing the camera, its texture red in the top rows and green in the bottom ones;
    # illum 0 ("color = Kd", the map times Kd): every pixel shows the decoded texture times Kd.
    pixels = np.zeros((16, 16, 3), dtype=np.uint8)
    pixels[:8] = (200, 20, 20)
    pixels[8:] = (20, 200, 20)
    mi.Bitmap(pixels).write(str(tmp_path / "tex.png"))
    write(tmp_path, "flat.mtl", "newmtl flat\nKd 0.5 1 1\nillum 0\nmap_Kd tex.png\n")
    obj = write(tmp_path, "flat.obj", "mtllib flat.mtl\nv -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\n"
                                      "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nusemtl flat\nf 1/1 2/2 3/3 4/4\n")
    out, notes = imported(tmp_path, obj, capsys, "--size", "24x24")
    _, image = render(out / "scene.xml")
    decode = lambda c: ((c / 255 + 0.055) / 1.055) ** 2.4  # IEC 61966-2-1 (the channels here are > 0.04045)
    red, green = decode(np.array([200, 20, 20.0])) * (0.5, 1, 1), decode(np.array([20, 200, 20.0])) * (0.5, 1, 1)
    centre_column = image[:, 12]
    covered = centre_column.sum(axis=1) > 0
    rows = centre_column[covered]  # a quarter from the top and from the bottom: away from the filter's blends
    top, bottom = rows[len(rows) // 4], rows[-1 - len(rows) // 4]
    assert top == pytest.approx(red, rel=2e-3) and bottom == pytest.approx(green, rel=2e-3)
    assert any("illum 0" in n for n in notes) and any("multiplied by its Kd" in n for n in notes)


def test_kd_plus_ks_above_1_is_kept_and_its_rescale_stated(tmp_path):
    from phongvsphys.legacy.obj_materials import phong_material
    from phongvsphys.legacy.obj_mtl import read_mtl

    materials, _ = read_mtl(write(tmp_path, "hot.mtl", "newmtl hot\nKd 0.9 0.5 0.5\nKs 0.4 0.4 0.4\nNs 50\n"))
    result = phong_material(materials["hot"], "hot", None, tmp_path)
    assert result.params["diffuse_reflectance"] == ("rgb", (0.9, 0.5, 0.5))
    assert result.params["specular_reflectance"] == ("rgb", (0.4, 0.4, 0.4))
    [note] = [n for n in result.notes if "Kd + Ks" in n]
    assert "1.3 > 1" in note and f"{0.99 / 1.3:.4g}" in note and model.energy_scale(1.3) == pytest.approx(0.99 / 1.3)


def test_illum_1_drops_ks_and_illum_4_is_named(tmp_path):
    from phongvsphys.legacy.obj_materials import phong_material
    from phongvsphys.legacy.obj_mtl import read_mtl

    materials, _ = read_mtl(write(tmp_path, "m.mtl", "newmtl a\nKd .5 .5 .5\nKs .3 .3 .3\nillum 1\n"
                                                     "newmtl b\nKd .5 .5 .5\nKs .3 .3 .3\nNs 20\nillum 4\nd 0.5\n"))
    a, b = (phong_material(materials[n], n, None, tmp_path) for n in "ab")
    assert a.params["specular_reflectance"] == ("rgb", (0.0, 0.0, 0.0))
    assert b.params["specular_reflectance"] == ("rgb", (0.3, 0.3, 0.3)) and b.params["exponent"] == ("float", 20.0)
    assert any("illum 4 read as illum 2" in n and "glass" in n for n in b.notes)
    assert any("d 0.5" in n and "opaque" in n for n in b.notes)


# ---- bad input -----------------------------------------------------------------------------

@pytest.mark.parametrize("text, line, what", [
    ("v 0 0 0\nv 1 0 0\nv 0 1 zero\nf 1 2 3\n", 3, "not a list of numbers"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n", 4, "vertex 4 does not exist"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 -4\n", 4, "vertex -4 does not exist"),
    ("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", 4, "at least 3 corners"),
    ("v 0 0 0\nv 1 0 0\n\nv 0 1 0\nf 1/x 2 3\n", 5, "not an index"),
])
def test_a_malformed_line_is_one_error_naming_the_file_and_line(tmp_path, capsys, text, line, what):
    obj = write(tmp_path, "bad.obj", text)
    status, _, err = run(["import", obj, "-o", tmp_path / "out"], capsys)
    message = one_error_line(err)
    assert status == 2 and f"{obj}:{line}: " in message and what in message
    assert not (tmp_path / "out").exists()  # nothing written


def test_a_malformed_mtl_line_names_the_mtl_and_its_line(tmp_path, capsys):
    write(tmp_path, "m.mtl", "newmtl a\nKd 0.5 0.5\n")
    obj = write(tmp_path, "m.obj", "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\n")
    status, _, err = run(["import", obj, "-o", tmp_path / "out"], capsys)
    assert status == 2 and f"{tmp_path / 'm.mtl'}:2: Kd takes 1 or 3 numbers" in one_error_line(err)


@pytest.mark.slow
def test_a_missing_mtl_gives_the_default_material_and_a_note(tmp_path, capsys):
    obj = write(tmp_path, "m.obj", "mtllib nowhere/missing.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl red\nf 1 2 3\n")
    out, notes = imported(tmp_path, obj, capsys)
    assert any("'nowhere/missing.mtl' is not a file" in n for n in notes)
    assert any("material 'red' is in no material library" in n for n in notes)
    scene = mi.load_file(str(out / "scene.xml"), optimize=False)
    assert scene.shapes()[0].bsdf().phong_parameters().diffuse_rgb == pytest.approx((0.8, 0.8, 0.8))


@pytest.mark.slow
def test_an_mtllib_path_that_is_wrong_falls_back_to_the_file_beside_the_obj(tmp_path, capsys):
    write(tmp_path, "m.mtl", "newmtl red\nKd 0.7 0.1 0.1\n")
    obj = write(tmp_path, "m.obj", "mtllib C:\\Users\\artist\\m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl red\nf 1 2 3\n")
    out, notes = imported(tmp_path, obj, capsys)
    scene = mi.load_file(str(out / "scene.xml"), optimize=False)
    assert scene.shapes()[0].bsdf().phong_parameters().diffuse_rgb == pytest.approx((0.7, 0.1, 0.1))


def test_a_missing_texture_is_an_error_naming_it(tmp_path, capsys):
    write(tmp_path, "m.mtl", "newmtl a\nKd 1 1 1\nmap_Kd -o 0 0 textures/wood.png\n")
    obj = write(tmp_path, "m.obj", "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\n")
    status, _, err = run(["import", obj, "-o", tmp_path / "out"], capsys)
    message = one_error_line(err)
    assert status == 2 and f"{tmp_path / 'm.mtl'}:3: the map_Kd texture 'textures/wood.png' is not a file" in message


def test_bad_options_are_one_line_errors(tmp_path, capsys):
    for options, what in ((["--view", "sideways"], "unknown view 'sideways'"),
                          (["--lobe", "ward"], "unknown lobe 'ward'"),
                          (["--light", "laser"], "unknown light 'laser'"),
                          (["--size", "big"], "--size must be WIDTHxHEIGHT")):
        status, _, err = run(["import", BOX, "-o", tmp_path / "out", *options], capsys)
        assert status == 2 and what in one_error_line(err)
    status, _, err = run(["import", tmp_path / "none.obj", "-o", tmp_path / "out"], capsys)
    assert status == 2 and "none.obj" in one_error_line(err)


@pytest.mark.slow
def test_a_failed_import_leaves_the_previous_output_as_it_was(tmp_path, capsys):
    out, _ = imported(tmp_path, BOX, capsys)
    before = sorted(p.relative_to(out).as_posix() for p in out.rglob("*"))
    bad = write(tmp_path, "bad.obj", "v 0 0 0\nf 1 1 1 9\n")
    status, _, err = run(["import", bad, "-o", out], capsys)
    assert status == 2 and sorted(p.relative_to(out).as_posix() for p in out.rglob("*")) == before


# ---- .obj where a scene goes ---------------------------------------------------------------

@pytest.mark.slow
@pytest.mark.parametrize("light", ["point", "spot", "directional", "area", "constant"])
def test_each_default_light_gives_irradiance_pi_at_the_centre(tmp_path, capsys, light):
    # A white Lambertian quad at the model's centre, facing the camera (the lights sit just
    # above it): its radiance is E / pi, so about 1 in the middle of the image.
    write(tmp_path, "w.mtl", "newmtl white\nKd 1 1 1\nKs 0 0 0\n")
    obj = write(tmp_path, "w.obj", "mtllib w.mtl\nusemtl white\nv -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nf 1 2 3 4\n")
    out, _ = imported(tmp_path, obj, capsys, "--light", light, "--size", "16x16")
    scene = mi.load_file(str(out / "scene.xml"), optimize=False)
    image = np.array(mi.render(scene, spp=64 if light in ("area", "constant") else 4), dtype=np.float64)
    centre = image[7:9, 7:9].mean()
    # The light is the bounding radius r = sqrt 2 above the camera, which is r / sin 20 deg away:
    # E = pi cos(theta) at the centre, radiance cos(theta) (1 under the constant environment).
    radius = math.sqrt(2)
    distance = radius / math.sin(math.radians(20))
    expected = distance / math.hypot(distance, radius)
    assert centre == pytest.approx(1.0 if light == "constant" else expected, rel=0.12)


@pytest.mark.slow
def test_render_takes_an_obj_and_imports_it_once(tmp_path, capsys, private_cache):
    from phongvsphys.scene_io import open_scene

    source = open_scene(str(BOX), size=16, spp=2)
    assert source.label == str(BOX) and source.path.endswith("scene.xml")
    assert any(n.startswith("imported from cornell_box.obj: light: a point light") for n in source.notes)
    assert len(source.bsdfs) == 6
    folders = list((private_cache / "phongvsphys" / "obj").iterdir())
    assert open_scene(str(BOX)).path == source.path and list((private_cache / "phongvsphys" / "obj").iterdir()) == folders
    status, _, err = run(["render", BOX, "--step", "phong_direct", "--size", "16", "--spp", "2", "-o",
                          tmp_path / "r.exr"], capsys)
    assert status == 0, err
    image = np.array(mi.Bitmap(str(tmp_path / "r.exr")))
    assert image.shape == (12, 16, 3) and image.max() > 0


@pytest.mark.slow
def test_report_takes_an_obj(tmp_path, capsys):
    import json

    status, _, err = run(["report", BOX, "--size", "16", "--spp", "2", "-o", tmp_path / "report"], capsys)
    assert status == 0, err
    record = json.loads((tmp_path / "report" / "report.json").read_text())
    text = json.dumps(record)
    assert "imported from cornell_box.obj" in text and "cornell_box.obj" in text


@pytest.mark.slow
def test_an_edited_mtl_is_imported_anew(tmp_path):
    import shutil

    from phongvsphys.scene_io import open_scene

    for name in ("cornell_box.obj", "cornell_box.mtl", "checker.png"):
        shutil.copy(DATA / name, tmp_path / name)
    first = open_scene(str(tmp_path / "cornell_box.obj"), size=8, spp=1)
    mtl = tmp_path / "cornell_box.mtl"
    mtl.write_text(mtl.read_text().replace("Kd 0.63 0.065 0.05", "Kd 0.1 0.2 0.3"))
    os.utime(mtl, ns=(1, 1))  # another time, whatever the clock's resolution
    second = open_scene(str(tmp_path / "cornell_box.obj"), size=8, spp=1)
    assert first.path != second.path
    scene = second.load()
    left = next(s for s in scene.shapes() if s.id() == "leftWall-leftWall")
    assert left.bsdf().phong_parameters().diffuse_rgb == pytest.approx((0.1, 0.2, 0.3))


@pytest.mark.slow
def test_map_ns_is_data_and_map_ks_colour_each_times_its_value(tmp_path, capsys):
    # The MTL spec multiplies a map by its statement's value: map_Ns (a scalar map: raw data)
    # by Ns, map_Ks (a colour map: sRGB, decoded) by Ks.
    mi.Bitmap(np.full((4, 4, 1), 128, dtype=np.uint8)).write(str(tmp_path / "ns.png"))
    colour = np.full((4, 4, 3), 255, dtype=np.uint8)
    colour[..., 1:] = 64
    mi.Bitmap(colour).write(str(tmp_path / "ks.png"))
    write(tmp_path, "m.mtl", "newmtl a\nKd 0.3 0.3 0.3\nKs 0.5 0.5 0.5\nNs 100\nmap_Ns ns.png\nmap_Ks ks.png\n")
    obj = write(tmp_path, "m.obj", "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\n"
                                   "usemtl a\nf 1/1 2/2 3/3\n")
    out, notes = imported(tmp_path, obj, capsys)
    params = mi.traverse(mi.load_file(str(out / "scene.xml")).shapes()[0].bsdf())
    assert np.ravel(params["exponent.data"]) == pytest.approx(128 / 255 * 100, rel=1e-5)
    decoded = ((64 / 255 + 0.055) / 1.055) ** 2.4  # IEC 61966-2-1
    assert np.array(params["specular_reflectance.data"]).reshape(-1, 3)[0] == pytest.approx(
        (0.5, 0.5 * decoded, 0.5 * decoded), rel=1e-4)
    assert sum("multiplied by its" in n for n in notes) == 2


def test_map_options_are_skipped_and_said_and_a_repeated_material_is_said(tmp_path, capsys):
    """tinyobjloader's colorspace-issue-184.mtl writes ``map_Kd -colorspace sRGB -o 0.1 diffuse.jpg``:
    ``-colorspace`` is no option of the MTL spec, and took the whole line as the file name.
    Options are skipped (an unknown one with its argument), and because ``-o``, ``-s`` or
    ``-clamp`` change the mapping, the import says that they are not applied. A material
    defined twice keeps the later definition, and says so."""
    mi.Bitmap(np.full((4, 4, 3), 200, dtype=np.uint8)).write(str(tmp_path / "diffuse.png"))
    write(tmp_path, "m.mtl", "newmtl a\nKd 0.2 0.2 0.2\nnewmtl a\nKd 0.9 0.9 0.9\n"
                             "map_Kd -colorspace sRGB -o 0.1 -clamp on diffuse.png\n")
    obj = write(tmp_path, "m.obj", "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\n"
                                   "usemtl a\nf 1/1 2/2 3/3\n")
    out, notes = imported(tmp_path, obj, capsys)
    params = mi.traverse(mi.load_file(str(out / "scene.xml")).shapes()[0].bsdf())
    decoded = ((200 / 255 + 0.055) / 1.055) ** 2.4  # the later Kd 0.9 times the texture
    assert np.array(params["diffuse_reflectance.data"]).reshape(-1, 3)[0] == pytest.approx((0.9 * decoded,) * 3, rel=1e-4)
    [options] = [n for n in notes if "not applied" in n]
    assert "m.mtl:5" in options and "-colorspace sRGB, -o 0.1, -clamp on" in options
    [again] = [n for n in notes if "defined again" in n]
    assert "m.mtl:3" in again and "m.mtl:1" in again


def test_a_view_that_sees_no_face_from_its_front_is_said_with_the_view_that_does(tmp_path, capsys):
    """tinyobjloader's usemtl-issue-104.obj is a floor at y = 0: the front view sees it edge-on,
    and its Cornell box from the front sees the outside of the back wall; either renders
    black, which the import said nothing of. It now names the view that sees most; a model
    the front view sees says nothing."""
    floor = write(tmp_path, "floor.obj", "v -1 0 1\nv 1 0 1\nv 1 0 -1\nv -1 0 -1\nf 1 2 3 4\n")  # normal +y
    _, notes = imported(tmp_path, floor, capsys)
    [note] = [n for n in notes if "sees a face from its front" in n]
    assert note.startswith("camera: the front view sees a face from its front in 0.0% of its pixels")
    assert note.endswith("(phongvsphys import --view top)")
    assert "its front" in (tmp_path / "imported" / "notes.txt").read_text()
    # An OBJ given to report, render or sweep is imported on the fly: its notes say it too.
    from phongvsphys.legacy.obj_import import imported_scene

    _, on_the_fly = imported_scene(floor)
    assert any("sees a face from its front in 0.0%" in n and n.endswith("--view top)") for n in on_the_fly)
    # Its budget sees no object, and says which view would.
    with pytest.raises(ValueError, match=r"no object .* is visible.*phongvsphys import --view top"):
        phongvsphys.budget(str(floor), size=16, spp=1)
    wall = write(tmp_path, "wall.obj", "v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nf 1 2 3 4\n")  # normal +z
    status, _, err = run(["import", wall, "-o", tmp_path / "second", "--size", "24x16", "--spp", "4"], capsys)
    assert status == 0 and "sees a face from its front" not in err


def test_a_map_is_multiplied_by_its_clamped_value(tmp_path, capsys):
    """``Kd 2 2 2`` with a ``map_Kd``: the texture is the map times the clamped Kd (1), so that
    no texel reflects more than arrives and the notes agree with the file written."""
    mi.Bitmap(np.full((4, 4, 3), 255, dtype=np.uint8)).write(str(tmp_path / "white.png"))
    write(tmp_path, "m.mtl", "newmtl a\nKd 2 2 2\nmap_Kd white.png\nKa 20 20 20\nmap_Ka white.png\n")
    obj = write(tmp_path, "m.obj", "mtllib m.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 0 1\n"
                                   "usemtl a\nf 1/1 2/2 3/3\n")
    out, notes = imported(tmp_path, obj, capsys)
    params = mi.traverse(mi.load_file(str(out / "scene.xml")).shapes()[0].bsdf())
    textured = [name for name in params.keys() if name.endswith(".data")]
    assert textured
    for name in textured:
        data = np.array(params[name])
        peak = float(data.max()) / (255.0 if data.dtype == np.uint8 else 1.0)  # a PNG copied as it is: 8-bit
        assert peak <= 1.0 + 1e-6
    assert not any("multiplied by its Kd 2" in n or "multiplied by its Ka 20" in n for n in notes)
    assert sum("clamped to 1 1 1" in n for n in notes) == 2
