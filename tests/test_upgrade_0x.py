"""``phongvsphys upgrade`` on what Mitsuba 0.3-0.6 scenes and exporters hold beyond the 0.5
documentation: camera, luminaire + intensityScale, lambertian, pngfilm / exrfilm, ldsampler,
toWorld matrices, mapSmallerSide, includes with -D parameters, serialized + shapeIndex,
envmap luminaires; and the real multi-file 0.3 scene of tests/data/mitsuba_0.3_cornell.

The rules are Mitsuba 0.4's own upgrade stylesheet (data/schema/upgrade_0.4.0.xsl of
mitsuba-renderer/mitsuba); the serialized meshes are written here from the format of
src/librender/trimesh.cpp (TriMesh::serialize) and read back by Mitsuba 3's loader.
"""

import math
import shutil
import struct
import zlib
from pathlib import Path

import phongvsphys  # noqa: F401  (first: libLLVM choice)

import mitsuba as mi
import numpy as np
import pytest

from helpers import one_error_line
from phongvsphys import cli

CORNELL = Path(__file__).parent / "data" / "mitsuba_0.3_cornell"

pytestmark = pytest.mark.usefixtures("private_cache")


def run(argv, capsys):
    status = cli.main([str(a) for a in argv])
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def serialized(meshes) -> bytes:
    """A Mitsuba 0.x ``.serialized`` file of ``meshes`` ((name, positions (n, 3), triangles (m, 3))):
    per mesh the header 0x041C, version 4, then a zlib stream of flags (single precision), the
    name, the counts and the arrays; at the end the offset of each mesh (uint64) and their count."""
    data, offsets = b"", []
    for name, positions, triangles in meshes:
        offsets.append(len(data))
        body = struct.pack("<I", 0x1000) + name.encode() + b"\0"
        body += struct.pack("<QQ", len(positions), len(triangles))
        body += np.asarray(positions, "<f4").tobytes() + np.asarray(triangles, "<u4").tobytes()
        data += struct.pack("<HH", 0x041C, 4) + zlib.compress(body)
    return data + struct.pack(f"<{len(offsets)}Q", *offsets) + struct.pack("<I", len(offsets))


def cornell_meshes():
    """The three meshes of the test scene: a floor quad, a unit cube, a ceiling light facing down."""
    floor = ("floor", [(-2, 0, 2), (2, 0, 2), (2, 0, -2), (-2, 0, -2)], [(0, 1, 2), (0, 2, 3)])
    corners = [(x, y, z) for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]
    index = {c: i for i, c in enumerate(corners)}
    cube = []
    for axis in range(3):
        for side in (-1, 1):
            quad = [c for c in corners if c[axis] == side]
            a, b, c, d = quad[0], quad[1], quad[3], quad[2]  # around the face
            normal = np.cross(np.subtract(b, a), np.subtract(c, a))
            if np.dot(normal, [side if i == axis else 0 for i in range(3)]) < 0:
                a, b, c, d = a, d, c, b
            cube += [(index[a], index[b], index[c]), (index[a], index[c], index[d])]
    light = ("light", [(-0.3, 1.99, -0.3), (0.3, 1.99, -0.3), (0.3, 1.99, 0.3), (-0.3, 1.99, 0.3)],
             [(0, 1, 2), (0, 2, 3)])
    return [floor, ("cube", corners, cube), light]


def upgraded(tmp_path, capsys, scene, *options):
    new = tmp_path / "new" / "scene.xml"
    status, _, err = run(["upgrade", scene, "-o", new, *options], capsys)
    assert status == 0, err
    return new, [line[len("upgrade: "):] for line in err.splitlines() if line.startswith("upgrade: ")]


def write(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.write_text(text, encoding="utf-8")
    return path


def test_the_serialized_writer_is_what_mitsuba_reads(tmp_path):
    path = tmp_path / "m.serialized"
    path.write_bytes(serialized(cornell_meshes()))
    for index, (name, positions, triangles) in enumerate(cornell_meshes()):
        mesh = mi.load_dict({"type": "serialized", "filename": str(path), "shape_index": index})
        assert mesh.vertex_count() == len(positions) and mesh.face_count() == len(triangles)
        assert np.allclose(np.array(mesh.vertex_positions_buffer()).reshape(-1, 3), positions)
    # The shipped scene's mesh file is this writer's output.
    assert (CORNELL / "meshes" / "cornell.serialized").read_bytes() == path.read_bytes()


@pytest.mark.slow
def test_the_multi_file_0_3_scene_upgrades_loads_and_renders(tmp_path, capsys):
    new, changes = upgraded(tmp_path, capsys, CORNELL / "scene.xml", "-D", "geometry=geometry.xml")
    text = "\n".join(changes)
    for fragment in ("<camera> -> <sensor>", "mapSmallerSide=true -> fovAxis='smaller'", "<scale x=\"-1\"/> put first",
                     "<luminaire> -> <emitter>", "intensity -> radiance", "pngfilm -> hdrfilm",
                     "alpha -> pixelFormat='rgb'", "lambertian -> diffuse", "depth -> dimension",
                     "luminaireSamples -> emitterSamples", "include: filename='$geometry' -> 'geometry.xml' (-D)",
                     "include 'materials.xml': inlined", "include 'geometry.xml': inlined",
                     "scale 2.5 multiplied into radiance", "<lookAt> -> <lookat>", "dropped dimension=4"):
        assert fragment in text, fragment
    scene = mi.load_file(str(new), optimize=False)
    # Three serialized meshes, picked by their shapeIndex; the cube placed by its row-major matrix.
    counts = sorted(shape.face_count() for shape in scene.shapes())
    assert counts == [2, 2, 12]
    cube = next(s for s in scene.shapes() if s.face_count() == 12)
    assert np.allclose([cube.bbox().min, cube.bbox().max], [[0, 0, -1], [1, 1, 0]], atol=1e-6)
    # The area light's 0.3 intensity 4 times intensityScale 2.5; the envmap keeps its scale.
    light = next(s for s in scene.shapes() if s.emitter() is not None)
    assert np.ravel(mi.traverse(light.emitter())["radiance.value"]) == pytest.approx([10, 10, 10])
    envmap = next(e for e in scene.emitters() if "data" in mi.traverse(e).keys())  # the one with a bitmap
    assert float(mi.traverse(envmap)["scale"][0]) == pytest.approx(0.5)
    sensor = scene.sensors()[0]
    assert type(sensor.sampler()).__name__ == "LowDiscrepancySampler" or "LowDiscrepancy" in str(sensor.sampler())
    expected = mi.ScalarTransform4f().look_at(origin=[0, 1, 4.5], target=[0, 1, 0], up=[0, 1, 0]) @ \
        mi.ScalarTransform4f().scale([-1, 1, 1])
    assert np.allclose(np.array(sensor.world_transform().matrix).reshape(4, 4), np.array(expected.matrix), atol=1e-6)
    image = np.array(mi.render(scene, spp=4))
    assert image.shape == (24, 32, 3) and np.isfinite(image).all() and image.max() > 0
    # The included files and the old scene are not changed.
    assert "luminaire" in (CORNELL / "geometry.xml").read_text()


def test_an_include_without_its_parameter_is_one_line_naming_it(tmp_path, capsys):
    status, _, err = run(["upgrade", CORNELL / "scene.xml", "-o", tmp_path / "new.xml"], capsys)
    message = one_error_line(err)
    assert status == 2 and "$geometry" in message and "-D geometry=VALUE" in message
    status, _, err = run(["upgrade", CORNELL / "scene.xml", "-o", tmp_path / "new.xml", "-D", "geometry"], capsys)
    assert status == 2 and "give -D name=value" in one_error_line(err)
    assert not (tmp_path / "new.xml").exists()


@pytest.mark.slow
def test_map_smaller_side_false_is_the_larger_axis_and_exrfilm_is_hdrfilm(tmp_path, capsys):
    old = write(tmp_path, "old.xml", """<scene version="0.3.0">
        <camera type="perspective"><float name="fov" value="30"/><boolean name="mapSmallerSide" value="false"/>
            <film type="exrfilm"><integer name="width" value="16"/><integer name="height" value="8"/>
                <boolean name="alpha" value="true"/></film></camera>
        <luminaire type="point"><point name="position" x="0" y="0" z="5"/>
            <spectrum name="intensity" value="5"/><float name="intensityScale" value="2"/></luminaire>
        <luminaire type="directional"><vector name="direction" x="0" y="0" z="-1"/>
            <spectrum name="intensity" value="1 2 3"/></luminaire>
        <shape type="sphere"><bsdf type="lambertian"/></shape></scene>""")
    new, changes = upgraded(tmp_path, capsys, old)
    assert any("mapSmallerSide=false -> fovAxis='larger'" in c for c in changes)
    assert any("exrfilm -> hdrfilm" in c for c in changes) and any("pixelFormat='rgba'" in c for c in changes)
    scene = mi.load_file(str(new))
    # fovAxis 'larger' on a 16 x 8 film: the 30 degrees span the width.
    params = mi.traverse(scene.sensors()[0])
    assert float(np.ravel(params["x_fov"])[0]) == pytest.approx(30, rel=1e-5)
    point, directional = sorted(scene.emitters(), key=lambda e: type(e).__name__ != "PointLight")
    assert np.ravel(mi.traverse(point)["intensity.value"]) == pytest.approx([10, 10, 10])  # flat, as 0.x's
    assert any("one emitted number as a D65 illuminant" in c for c in changes)
    assert np.ravel(mi.traverse(directional)["irradiance.value"]) == pytest.approx([1, 2, 3])


def test_a_scaled_texture_on_an_emitter_is_one_line(tmp_path, capsys):
    old = write(tmp_path, "old.xml", """<scene version="0.4.0"><shape type="sphere"><emitter type="area">
        <texture name="radiance" type="bitmap"><string name="filename" value="x.png"/></texture>
        <float name="scale" value="2"/></emitter></shape></scene>""")
    status, _, err = run(["upgrade", old, "-o", tmp_path / "new.xml"], capsys)
    assert status == 2 and "Mitsuba 3 has no emitter scale" in one_error_line(err)


@pytest.mark.slow
def test_d_parameters_reach_attributes_and_included_files(tmp_path, capsys):
    write(tmp_path, "mat.xml", '<scene version="0.5.0"><bsdf type="diffuse" id="m">'
                               '<spectrum name="reflectance" value="$albedo"/></bsdf></scene>')
    old = write(tmp_path, "old.xml", '<scene version="0.5.0"><default name="r" value="1"/><include filename="$mats"/>'
                                     '<shape type="sphere"><float name="radius" value="$r"/><ref id="m"/></shape></scene>')
    new, changes = upgraded(tmp_path, capsys, old, "-D", "mats=mat.xml", "-D", "albedo=0.25")
    assert any("value='$albedo' -> '0.25'" in c for c in changes)
    scene = mi.load_file(str(new))
    shape = scene.shapes()[0]
    assert np.ravel(mi.traverse(shape.bsdf())["reflectance.value"]) == pytest.approx(0.25)
    assert shape.bbox().max[0] == pytest.approx(1)  # $r keeps its <default> (Mitsuba 3 resolves it)


def test_0x_plastics_preserve_colors_is_dropped_and_mitsubas_whole_reason_is_said(tmp_path, capsys):
    """0.x's plastic read ``preserveColors`` (mitsuba-renderer/mitsuba's data/tests/test_bsdf.xml):
    Mitsuba 3's plastic refuses it as unreferenced, so the upgrade drops it and says so. Where
    the upgraded scene still fails, the error is Mitsuba's whole reason on one line (its last
    line alone, ``- float "sheen": 1``, does not say what is wrong) naming the output file,
    not the temporary one it was checked in."""
    old = write(tmp_path, "plastic.xml", """<scene version="0.5.0"><shape type="sphere">
        <bsdf type="plastic"><boolean name="preserveColors" value="false"/>
        <srgb name="diffuseReflectance" value="#18455c"/></bsdf></shape></scene>""")
    new, changes = upgraded(tmp_path, capsys, old)
    assert any("dropped preserve_colors" in c and "plastic" in c for c in changes)
    scene = mi.load_file(str(new))
    assert scene.shapes()[0].bsdf().class_name() == "SmoothPlastic"
    bad = write(tmp_path, "conductor.xml", """<scene version="0.5.0"><shape type="sphere">
        <bsdf type="conductor"><float name="sheen" value="1"/></bsdf></shape></scene>""")
    out = tmp_path / "bad_up.xml"
    status, _, err = run(["upgrade", bad, "-o", out], capsys)
    line = one_error_line(err)
    assert status == 2 and not out.exists()
    assert 'unreferenced property in bsdf plugin of type "conductor"' in line and '"sheen"' in line
    assert str(out) in line and ".tmp" not in line
