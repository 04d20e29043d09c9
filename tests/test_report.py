"""Metrics, the report built from the error budget, and the `report` and `render` commands.

Tiny renders (16 px, 4 spp): these tests check what the page and report.json say and that
they say it truly (the same figures as :func:`phongvsphys.budget`), not image quality.
"""

import json
import shutil
from pathlib import Path

import mitsuba as mi
import numpy as np
import pytest

import phongvsphys
from phongvsphys import cli, metrics, report
from phongvsphys.error_budget import STEPS
from phongvsphys.output import MANIFEST, staged_folder
from phongvsphys.report import build_report

ROOT = Path(__file__).resolve().parents[1]
SPHERES = ROOT / "scenes" / "phong_spheres.xml"
TINY = dict(size=16, spp=4)
TINY_ARGS = ["--size", "16", "--spp", "4"]


@pytest.fixture(autouse=True, scope="module")
def _variant():
    phongvsphys.set_variant("llvm_ad_rgb")


def without_stand_in(text: str) -> str:
    """The spheres scene with its floor a rough dielectric: a BSDF with no Phong stand-in (it fails)."""
    return text.replace('<bsdf type="diffuse" id="floor">\n        <rgb name="reflectance" value="0.4, 0.4, 0.4"/>',
                        '<bsdf type="roughdielectric" id="floor">')


# ---- metrics ---------------------------------------------------------------------------

def test_metrics_are_zero_for_identical_images_and_grow_with_difference():
    rng = np.random.default_rng(0)
    ref = rng.uniform(0.1, 1.0, size=(32, 32, 3)).astype(np.float32)
    same = metrics.compare(ref, ref.copy())
    assert same.flip_mean == pytest.approx(0.0, abs=1e-6)
    assert same.de2000_mean == pytest.approx(0.0, abs=1e-4)
    assert same.relative_mean == 0.0 and same.mean_ratio == pytest.approx(1.0)
    small, large = metrics.compare(ref, ref * 1.05), metrics.compare(ref, ref * 1.5)
    assert 0 < small.flip_mean < large.flip_mean
    assert 0 < small.de2000_mean < large.de2000_mean
    assert small.relative_mean == pytest.approx(0.05, rel=1e-4)
    assert large.mean_ratio == pytest.approx(1.5, rel=1e-5)


SHARMA_2005 = [
    # (L1, a1, b1, L2, a2, b2, dE00): Sharma, Wu & Dalal 2005, Table 1
    (50.0000, 2.6772, -79.7751, 50.0000, 0.0000, -82.7485, 2.0425),
    (50.0000, 3.1571, -77.2803, 50.0000, 0.0000, -82.7485, 2.8615),
    (50.0000, 2.8361, -74.0200, 50.0000, 0.0000, -82.7485, 3.4412),
    (50.0000, -1.3802, -84.2814, 50.0000, 0.0000, -82.7485, 1.0000),
    (50.0000, -1.1848, -84.8006, 50.0000, 0.0000, -82.7485, 1.0000),
    (50.0000, -0.9009, -85.5211, 50.0000, 0.0000, -82.7485, 1.0000),
    (50.0000, 0.0000, 0.0000, 50.0000, -1.0000, 2.0000, 2.3669),
    (50.0000, -1.0000, 2.0000, 50.0000, 0.0000, 0.0000, 2.3669),
    (50.0000, 2.4900, -0.0010, 50.0000, -2.4900, 0.0009, 7.1792),
    (50.0000, 2.4900, -0.0010, 50.0000, -2.4900, 0.0010, 7.1792),
    (50.0000, 2.4900, -0.0010, 50.0000, -2.4900, 0.0011, 7.2195),
    (50.0000, 2.4900, -0.0010, 50.0000, -2.4900, 0.0012, 7.2195),
    (50.0000, -0.0010, 2.4900, 50.0000, 0.0009, -2.4900, 4.8045),
    (50.0000, -0.0010, 2.4900, 50.0000, 0.0010, -2.4900, 4.8045),
    (50.0000, -0.0010, 2.4900, 50.0000, 0.0011, -2.4900, 4.7461),
    (50.0000, 2.5000, 0.0000, 50.0000, 0.0000, -2.5000, 4.3065),
    (50.0000, 2.5000, 0.0000, 73.0000, 25.0000, -18.0000, 27.1492),
    (50.0000, 2.5000, 0.0000, 61.0000, -5.0000, 29.0000, 22.8977),
    (50.0000, 2.5000, 0.0000, 56.0000, -27.0000, -3.0000, 31.9030),
    (50.0000, 2.5000, 0.0000, 58.0000, 24.0000, 15.0000, 19.4535),
    (50.0000, 2.5000, 0.0000, 50.0000, 3.1736, 0.5854, 1.0000),
    (50.0000, 2.5000, 0.0000, 50.0000, 3.2972, 0.0000, 1.0000),
    (50.0000, 2.5000, 0.0000, 50.0000, 1.8634, 0.5757, 1.0000),
    (50.0000, 2.5000, 0.0000, 50.0000, 3.2592, 0.3350, 1.0000),
    (60.2574, -34.0099, 36.2677, 60.4626, -34.1751, 39.4387, 1.2644),
    (63.0109, -31.0961, -5.8663, 62.8187, -29.7946, -4.0864, 1.2630),
    (61.2901, 3.7196, -5.3901, 61.4292, 2.2480, -4.9620, 1.8731),
    (35.0831, -44.1164, 3.7933, 35.0232, -40.0716, 1.5901, 1.8645),
    (22.7233, 20.0904, -46.6940, 23.0331, 14.9730, -42.5619, 2.0373),
    (36.4612, 47.8580, 18.3852, 36.2715, 50.5065, 21.2231, 1.4146),
    (90.8027, -2.0831, 1.4410, 91.1528, -1.6435, 0.0447, 1.4441),
    (90.9257, -0.5406, -0.9208, 88.6381, -0.8985, -0.7239, 1.5381),
    (6.7747, -0.2908, -2.4247, 5.8714, -0.0985, -2.2286, 0.6377),
    (2.0776, 0.0795, -1.1350, 0.9033, -0.0636, -0.5514, 0.9082),
]

#: Pairs that no float32 radiance image holds: a colour outside the sRGB gamut (a negative
#: linear component; pairs 1-6 and 28), or a pair on the hue-angle discontinuity the table
#: tests (9, 10, 15), where float32 rounding of the pixel alone moves Delta E00 by 0.04-0.06.
SHARMA_NOT_AN_IMAGE = {1, 2, 3, 4, 5, 6, 9, 10, 15, 28}


@pytest.mark.parametrize("number", [k for k in range(1, len(SHARMA_2005) + 1) if k not in SHARMA_NOT_AN_IMAGE])
def test_ciede2000_of_two_images_gives_sharmas_published_values(number):
    """The report's CIEDE2000 (RGB images -> Lab -> Delta E00) against the test data of Sharma,
    Wu & Dalal, "The CIEDE2000 color-difference formula: implementation notes, supplementary
    test data, and mathematical observations", Color Res. Appl. 30, 2005, Table 1: each
    pair's colours as linear sRGB pixels beside 99 white ones (so the reference white is
    1). The table is rounded to 1e-4; a float32 pixel moves Delta E00 by up to 1e-4 of it."""
    import colour

    L1, a1, b1, L2, a2, b2, expected = SHARMA_2005[number - 1]

    def image(lab):
        pixels = np.ones((100, 3))
        pixels[0] = colour.XYZ_to_RGB(colour.Lab_to_XYZ(lab), "sRGB", apply_cctf_encoding=False)
        assert pixels[0].min() >= 0.0  # in gamut: a radiance image can hold it
        return pixels.reshape(10, 10, 3).astype(np.float32)

    delta_map, _ = metrics.ciede2000(image((L1, a1, b1)), image((L2, a2, b2)))
    assert float(delta_map[0, 0]) == pytest.approx(expected, rel=1e-4, abs=2e-4)
    assert float(np.abs(delta_map).reshape(-1)[1:].max()) == 0.0  # white against white


@pytest.mark.parametrize("a,b", [(np.zeros((4, 4, 3)), np.zeros((4, 5, 3))),
                                 (np.zeros((4, 4, 3)), np.full((4, 4, 3), np.nan)),
                                 (np.zeros((4, 4)), np.zeros((4, 4)))])
def test_metrics_reject_bad_images(a, b):
    with pytest.raises(ValueError):
        metrics.compare(a, b)


# ---- the report ------------------------------------------------------------------------

@pytest.fixture(scope="module")
def suite(tmp_path_factory):
    """A folder of two scenes, one with a hostile name and one that fails, reported by the CLI."""
    base = tmp_path_factory.mktemp("report")
    scenes = base / "scenes"
    scenes.mkdir()
    good = scenes / "a<b>&.xml"  # autoescape: the name must not become markup
    shutil.copy(SPHERES, good)
    bad = scenes / "bad.xml"
    bad.write_text(without_stand_in(SPHERES.read_text()))
    out = base / "out"
    status = cli.main(["report", str(scenes), *TINY_ARGS, "-o", str(out)])
    return {"status": status, "out": out, "good": good, "bad": bad,
            "data": json.loads((out / "report.json").read_text()), "html": (out / "index.html").read_text()}


@pytest.mark.slow
def test_folder_argument_reports_each_scene_and_a_failure_exits_1(suite, capfd):
    """A folder means its *.xml; the failing scene does not stop the other; exit status 1."""
    assert suite["status"] == 1
    data = suite["data"]
    assert [s["path"] for s in data["scenes"]] == [str(suite["good"]), str(suite["bad"])]
    assert [s["status"] for s in data["scenes"]] == ["ok", "failed"]
    assert data["failed"] == [str(suite["bad"])]
    error = data["scenes"][1]["error"]
    assert "floor" in error and "\n" not in error
    assert "This scene failed" in suite["html"] and "floor" in suite["html"]


def test_page_lists_every_step_and_escapes_hostile_names(suite):
    html = suite["html"]
    for step in STEPS:
        assert f">{step}</option>" in html and f"<code>{step}</code>" in html
    assert "a&lt;b&gt;&amp;" in html and "a<b>" not in html
    assert suite["data"]["scenes"][0]["name"] == "a<b>&"
    assert (suite["out"] / "report.js").is_file() and (suite["out"] / "report.css").is_file()
    assert not [p for p in suite["out"].parent.iterdir() if p.name.startswith(".phongvsphys-")]  # no staging left


@pytest.mark.slow
def test_report_figures_equal_those_of_budget_for_the_same_scene_and_seed(suite):
    """report.json holds the Budget's own figures (same scene, size, spp and seed: same numbers)."""
    shown = suite["data"]["scenes"][0]["budget"]
    expected = phongvsphys.budget(str(suite["good"]), **TINY, seed=0).as_dict()
    assert (shown["width"], shown["height"], shown["spp"], shown["seed"]) == (16, 16, 4, 0)
    assert [s["name"] for s in shown["steps"]] == list(STEPS)
    for got, want in zip(shown["chain"], expected["chain"]):
        assert got["step"] == want["step"]
        for key in ("flip", "ciede2000", "relative_error", "flip_matched", "ciede2000_matched"):
            assert got["delta"][key] == pytest.approx(want["delta"][key], rel=1e-9, abs=1e-12), (got["step"], key)
        assert (got["resolved"], got["perceptible"]) == (want["resolved"], want["perceptible"])
        assert got["estimate"] == pytest.approx(want["estimate"], rel=1e-9)
    assert shown["noise_floor"] == pytest.approx(expected["noise_floor"])
    assert shown["shapley"] == pytest.approx(expected["shapley"], abs=1e-12)
    assert sum(shown["shapley"].values()) == pytest.approx(1.0)
    assert shown["validation"]["passed"] == expected["validation"]["passed"]
    assert shown["sentence"] == expected["sentence"]


def test_report_json_holds_each_scenes_headline_bar(suite):
    """The headline bar of the page is in report.json: the exposure-matched decomposition of the
    lecture -> reference distance, its parts in percent adding up to 100."""
    from phongvsphys.report_headline import headline

    scene = suite["data"]["scenes"][0]
    bar = scene["headline"]
    assert bar == headline(scene["budget"])
    assert [s["cause"] for s in bar["segments"]][-3:] == ["indirect", "microfacet", "fresnel"]
    assert sum(s["percent"] for s in bar["segments"]) == pytest.approx(100.0)
    assert bar["total"]["matched"]["value"] == pytest.approx(scene["budget"]["total"]["matched"]["ciede2000"]["value"])


def test_run_facts_are_the_ones_used(suite):
    facts = suite["data"]["facts"]
    import drjit as dr
    assert facts["mitsuba"] == mi.__version__ and facts["drjit"] == dr.__version__
    assert facts["variant"] == "llvm_ad_rgb" and facts["phongvsphys"] == phongvsphys.__version__
    assert facts["commit"] is None or len(facts["commit"]) == 40  # a checkout's HEAD, or none
    assert report.git_commit(Path("/")) is None  # outside a checkout: none, no error


def test_previews_are_exposure_matched_and_exr_is_the_raw_render(suite):
    """The lecture's equation has no 1/pi and no 1/d^2: on the spheres (light ~5 away) its
    render is over 10x the reference, so its previews are scaled down by more than 10; the
    reference's by 1. Each EV step doubles the linear radiance of a preview."""
    scene = suite["data"]["scenes"][0]
    images = {e["step"]: e for e in scene["images"]}
    assert images["fresnel"]["display_scale"] == pytest.approx(1.0)
    assert images["lecture"]["display_scale"] < 0.1
    folder = suite["out"] / scene["name"]
    lecture = np.asarray(mi.Bitmap(str(folder / "lecture.exr")))
    assert lecture.shape == (16, 16, 3)
    physical = np.asarray(mi.Bitmap(str(folder / "fresnel.exr")))
    assert lecture.mean() > 10 * physical.mean()

    def linear(png):
        bitmap = mi.Bitmap(str(folder / png)).convert(mi.Bitmap.PixelFormat.RGB, mi.Struct.Type.Float32, False)
        return np.asarray(bitmap)

    dim, bright = linear("fresnel@-1.png"), linear("fresnel@+0.png")
    unclipped = (bright < 0.9) & (dim > 0.02)
    assert np.median(bright[unclipped] / dim[unclipped]) == pytest.approx(2.0, rel=0.05)
    assert images["lecture"]["delta"] is None and all(e["delta"] for e in scene["images"][1:])


def test_report_json_follows_its_schema(suite):
    schema = json.loads((suite["out"] / "report.schema.json").read_text())
    validate(suite["data"], schema, "report.json")


def validate(value, schema: dict, where: str) -> None:
    """The keywords report.schema.json uses (type, enum, required, properties, items), checked
    by hand: ``jsonschema`` is not a dependency."""
    kinds = {"object": dict, "array": list, "string": str, "boolean": bool, "null": type(None),
             "integer": int, "number": (int, float)}
    types = schema.get("type")
    if types is not None:
        types = [types] if isinstance(types, str) else types
        ok = any(isinstance(value, kinds[t]) and not (t in ("integer", "number") and isinstance(value, bool))
                 for t in types)
        assert ok, f"{where}: {value!r} is not of type {types}"
    if "enum" in schema:
        assert value in schema["enum"], f"{where}: {value!r} not in {schema['enum']}"
    if isinstance(value, dict):
        for key in schema.get("required", []):
            assert key in value, f"{where}: missing key {key!r}"
        for key, sub in schema.get("properties", {}).items():
            if key in value:
                validate(value[key], sub, f"{where}.{key}")
    if isinstance(value, list) and "items" in schema:
        for i, item in enumerate(value):
            validate(item, schema["items"], f"{where}[{i}]")


def test_the_schema_check_catches_a_missing_figure(suite):
    damaged = json.loads(json.dumps(suite["data"]))
    del damaged["scenes"][0]["budget"]["chain"][0]["delta"]["ciede2000_matched"]
    schema = json.loads((suite["out"] / "report.schema.json").read_text())
    with pytest.raises(AssertionError, match="ciede2000_matched"):
        validate(damaged, schema, "report.json")


def test_strict_stops_at_the_first_failing_scene_with_exit_2(tmp_path, capsys):
    bad = tmp_path / "bad.xml"
    bad.write_text(without_stand_in(SPHERES.read_text()))
    out = tmp_path / "out"
    assert cli.main(["report", str(bad), str(SPHERES), *TINY_ARGS, "--strict", "-o", str(out)]) == 2
    err = capsys.readouterr().err
    errors = [line for line in err.splitlines() if line.startswith("phongvsphys: error: ")]
    assert len(errors) == 1 and "bad.xml" in errors[0] and "floor" in errors[0] and "Traceback" not in err
    assert not out.exists()  # nothing half-written


@pytest.mark.slow
def test_failing_scene_is_named_on_the_last_line(tmp_path, capsys):
    bad = tmp_path / "broken.xml"
    bad.write_text("<scene version='3.0.0'><shape type='sphere'><bsdf type='nonesuch'/></shape></scene>")
    out = tmp_path / "out"
    assert cli.main(["report", str(ROOT / "scenes" / "lecture_point.xml"), str(bad), *TINY_ARGS,
                     "-o", str(out)]) == 1
    last = capsys.readouterr().err.strip().splitlines()[-1]
    assert "1 of 2 scene(s) failed" in last and str(bad) in last
    data = json.loads((out / "report.json").read_text())
    assert "has no sensor" in data["scenes"][1]["error"] and data["scenes"][0]["status"] == "ok"


def test_a_missing_scene_file_is_bad_input_before_any_work(tmp_path, capsys):
    out = tmp_path / "out"
    assert cli.main(["report", str(SPHERES), str(tmp_path / "missing.xml"), *TINY_ARGS, "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert "missing.xml" in err and "not found" in err and "Traceback" not in err
    assert not out.exists()


def test_a_folder_without_scenes_is_bad_input(tmp_path, capsys):
    assert cli.main(["report", str(tmp_path), *TINY_ARGS, "-o", str(tmp_path / "out")]) == 2
    assert "holds no *.xml" in capsys.readouterr().err


def test_failed_report_leaves_previous_report_untouched(tmp_path):
    out = tmp_path / "out"
    with staged_folder(out, "report") as previous:  # a previous report (its manifest lists index.html)
        (previous / "index.html").write_text("previous report")
    bad = tmp_path / "bad.xml"
    bad.write_text(without_stand_in(SPHERES.read_text()))
    with pytest.raises(ValueError, match="floor"):
        build_report([str(bad)], out, **TINY, strict=True)
    assert (out / "index.html").read_text() == "previous report"
    assert sorted(p.name for p in out.iterdir()) == [MANIFEST, "index.html"]


@pytest.mark.slow
def test_report_includes_brdf_analysis_and_fit_table_when_present(tmp_path):
    out = tmp_path / "out"
    with staged_folder(out / "analyze", "analyze") as analyze:  # as `phongvsphys analyze` writes it
        mi.util.write_bitmap(str(analyze / "albedo.png"), np.zeros((4, 4, 3), dtype=np.float32), write_async=False)
    row = {"target": "roughconductor(alpha=0.1)", "lobe": "blinn", "fitted_diffuse": [0.4] * 3,
           "fitted_specular": [1.0] * 3, "fitted_exponent": 347.7, "analytic_exponent": 198.0,
           "unconstrained_exponent": 196.7, "fit_relative_error": 0.71, "analytic_relative_error": 0.74}
    with staged_folder(out / "fit", "fit") as fit:
        (fit / "fit_table.json").write_text(json.dumps({"rows": [row], "seconds": 92.0}))
    data = build_report([str(ROOT / "scenes" / "lecture_point.xml")], out, **TINY)
    html = (out / "index.html").read_text()
    assert 'src="./analyze/albedo.png"' in html
    assert "roughconductor(alpha=0.1)" in html and "347.7" in html and "198" in html
    assert data["brdf"]["fit_rows"][0]["n_fit"] == 347.7  # report.json holds what the page shows
    assert (out / "analyze" / "albedo.png").is_file()  # the report leaves other commands' output alone


# ---- render ----------------------------------------------------------------------------

@pytest.mark.parametrize("suffix", [".exr", ".png"])
def test_render_writes_a_loadable_image_of_the_step(tmp_path, capsys, suffix):
    """`render` gives exactly render_step's image; the lecture's render is over 10x brighter
    than the reference (no 1/pi, no 1/d^2 at a light ~5 away)."""
    path = tmp_path / f"lecture{suffix}"
    assert cli.main(["render", str(SPHERES), "--step", "lecture", "-o", str(path), "--size", "16",
                     "--spp", "2"]) == 0, capsys.readouterr().err
    bitmap = mi.Bitmap(str(path))
    assert (bitmap.width(), bitmap.height()) == (16, 16)
    expected = phongvsphys.render_step(str(SPHERES), "lecture", size=16, spp=2, seed=0)
    if suffix == ".exr":
        np.testing.assert_array_equal(np.asarray(bitmap), expected)
        physical = phongvsphys.render_step(str(SPHERES), "physical", size=16, spp=2, seed=0)
        assert expected.mean() > 10 * physical.mean()
    else:
        assert np.asarray(bitmap).dtype == np.uint8 and np.asarray(bitmap).max() > 0
    assert [p.name for p in tmp_path.iterdir()] == [path.name]  # no temporary file left


def test_render_rejects_an_unknown_step_naming_the_steps(tmp_path, capsys):
    path = tmp_path / "x.exr"
    assert cli.main(["render", str(SPHERES), "--step", "raytracer9000", "-o", str(path)]) == 2
    line = [x for x in capsys.readouterr().err.splitlines() if x.startswith("phongvsphys: error: ")]
    assert len(line) == 1 and "raytracer9000" in line[0] and ", ".join(STEPS) in line[0]
    assert not path.exists()
    assert cli.main(["render", str(SPHERES), "--step", "lecture", "-o", str(tmp_path / "x.jpg")]) == 2
    assert ".exr or .png" in capsys.readouterr().err


def test_a_plugin_traceback_flattened_by_mitsuba_is_cut_to_its_final_exception():
    """Mitsuba puts a Python plugin's traceback on the message's one line; the page and the
    error line keep the context and the exception that says what is wrong."""
    context = 'cannot load scene s.xml: failed to instantiate bsdf plugin of type "phong"'
    message = (f'{context}: Traceback (most recent call last): File "/x/error_budget.py", line 463, in budget '
               f'File "/x/phong.py", line 149, in _check_texture ValueError: phong: parameter \'exponent\' '
               f'must be finite and >= 0 everywhere, got minimum -5.0')
    assert report._one_line(ValueError(message)) == (
        f"{context}: ValueError: phong: parameter 'exponent' must be finite and >= 0 everywhere, got minimum -5.0")
    assert report._one_line(ValueError("plain\n message")) == "plain message"


@pytest.mark.slow
def test_report_takes_a_stand_in_for_a_phong_bsdf(tmp_path):
    """--stand-in ID=SPEC: the scene's phong BSDF of that id gets the given physical stand-in,
    and report.json says where it came from; a malformed one is one line, exit 2."""
    scene = str(SPHERES)
    out = tmp_path / "out"
    assert cli.main(["report", scene, "--size", "16", "--spp", "2", "-q", "-o", str(out),
                     "--stand-in", "phong_red=roughplastic:alpha=0.2"]) == 0
    data = json.loads((out / "report.json").read_text())
    (entry,) = [s for s in data["scenes"][0]["budget"]["stand_ins"] if s["bsdf_id"] == "phong_red"]
    assert entry["fresnel_source"] == "given (--stand-in)" and entry["fresnel"]["type"] == "roughplastic"
    assert cli.main(["report", scene, "-o", str(tmp_path / "bad"), "--stand-in", "no_equals_sign"]) == 2
