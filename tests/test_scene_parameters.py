"""``-D NAME=VALUE`` (``parameters=``): a value for ``$NAME`` in the scene file, as ``mitsuba -D``,
through ``render``, ``budget()`` and ``report`` (its settings, its command line, its cache key).

Tiny renders (16 px, 2 spp): the checks are of which scene was rendered, not of its figures.
"""

import json
from pathlib import Path

import mitsuba as mi
import numpy as np
import pytest

import phongvsphys
from phongvsphys import cli
from phongvsphys.report_cache import scene_files, scene_key

from helpers import one_error_line, rendered_step

@pytest.fixture(autouse=True, scope="module")
def _variant():
    phongvsphys.set_variant("llvm_ad_rgb")


#: The lecture's sphere lit by a point light of intensity $intensity and an ambient $ambient.
POINT = Path(__file__).resolve().parents[1] / "scenes" / "lecture_point.xml"
SMALL = ["--size", "16", "--spp", "2"]


def rendered(tmp_path, capsys, *options) -> np.ndarray:
    return rendered_step(tmp_path, capsys, POINT, *SMALL, *options)


@pytest.mark.slow
def test_render_takes_the_scenes_values_from_minus_D(tmp_path, capsys):
    """Without ambient light the lecture's image is linear in the point light's intensity:
    ``-D intensity=1.7`` renders twice ``-D intensity=0.85``, which is the file's default."""
    dark = rendered(tmp_path, capsys, "-D", "ambient=0")
    bright = rendered(tmp_path, capsys, "-D", "ambient=0", "-D", "intensity=1.7")
    assert dark.max() > 0
    np.testing.assert_allclose(bright, 2.0 * dark, rtol=1e-6, atol=1e-7)
    np.testing.assert_array_equal(rendered(tmp_path, capsys, "-D", "ambient=0", "-D", "intensity=0.85"), dark)
    assert not np.array_equal(rendered(tmp_path, capsys), dark)  # the file's own ambient 0.15


@pytest.mark.slow
def test_a_define_may_name_the_film_and_sampler_values_that_options_also_set(tmp_path, capsys):
    """Mitsuba scenes name their sample count and film ``$spp``, ``$width``, ``$height`` (the
    names of ``open_scene``'s own arguments): ``-D spp=3`` is the scene's own count, which
    ``--spp`` overrides."""
    def image(*options):
        return rendered_step(tmp_path, capsys, POINT, "--size", "16", *options)

    three = image("-D", "spp=3")
    np.testing.assert_array_equal(three, image("--spp", "3"))
    assert not np.array_equal(three, image())  # the file's own 16
    np.testing.assert_array_equal(image("-D", "spp=3", "--spp", "5"), image("--spp", "5"))
    own = phongvsphys.budget(str(POINT), size=16, spp=None, shapley_spp=1, validation_spp=2,
                             parameters={"spp": "2", "width": "40", "height": "20"})
    assert (own.spp, own.width, own.height) == (2, 16, 8)  # the 2:1 film of the defines, at --size 16


@pytest.mark.parametrize("define", ["intensity", "1x=2", "=3"])
def test_a_malformed_define_is_one_line_and_writes_nothing(tmp_path, capsys, define):
    path = tmp_path / "x.exr"
    assert cli.main(["render", str(POINT), "--step", "lecture", "-o", str(path), *SMALL, "-D", define]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert "-D" in line and "name=value" in line
    assert not path.exists()


def test_a_scene_value_with_no_default_is_named_and_minus_D_supplies_it(tmp_path, capsys):
    scene = tmp_path / "free.xml"
    scene.write_text(POINT.read_text().replace('<default name="intensity" value="0.85"/>', ""))
    path = tmp_path / "free.exr"
    assert cli.main(["render", str(scene), "--step", "lecture", "-o", str(path), *SMALL]) == 2
    line = one_error_line(capsys.readouterr().err)
    assert "free.xml" in line and "-D intensity=VALUE" in line
    assert not path.exists()
    assert cli.main(["render", str(scene), "--step", "lecture", "-o", str(path), *SMALL, "-D", "intensity=0.85"]) == 0
    np.testing.assert_array_equal(np.asarray(mi.Bitmap(str(path))), rendered(tmp_path, capsys))


@pytest.mark.slow
def test_the_budget_renders_the_scene_its_parameters_make():
    plain = phongvsphys.budget(str(POINT), size=16, spp=2, shapley_spp=1, validation_spp=2,
                               parameters={"ambient": "0"})
    brighter = phongvsphys.budget(str(POINT), size=16, spp=2, shapley_spp=1, validation_spp=2,
                                  parameters={"ambient": "0", "intensity": "1.7"})
    for before, after in zip(plain.steps, brighter.steps):  # every step, Mitsuba's included, is linear in it
        np.testing.assert_allclose(after.image, 2.0 * before.image, rtol=1e-5, atol=1e-7, err_msg=before.name)


def test_the_report_cache_keys_a_scene_by_its_parameters_and_the_files_they_name(tmp_path):
    settings = {"size": 16, "spp": 2, "seed": 0}
    keys = {scene_key(str(POINT), "p", settings), scene_key(str(POINT), "p", dict(settings, parameters={"ambient": "0"})),
            scene_key(str(POINT), "p", dict(settings, parameters={"ambient": "0.5"}))}
    assert len(keys) == 3
    (tmp_path / "a.xml").write_text('<scene version="3.0.0"><bsdf type="phong" id="m"/></scene>')
    (tmp_path / "b.xml").write_text('<scene version="3.0.0"><bsdf type="phong" id="m"/></scene>')
    scene = tmp_path / "scene.xml"
    scene.write_text('<scene version="3.0.0"><include filename="$materials"/>'
                     '<sensor type="perspective"/><shape type="sphere"><ref id="m"/></shape></scene>')
    names = {f.name for f in scene_files(str(scene), {"materials": "b.xml"})}
    assert "b.xml" in names and "a.xml" not in names


@pytest.mark.slow
def test_the_report_states_its_parameters_and_the_command_that_repeats_them(tmp_path, capsys):
    out = tmp_path / "report"
    argv = ["report", str(POINT), "--out", str(out), *SMALL, "-D", "ambient=0", "-D", "intensity=1.7", "-q"]
    assert cli.main(argv) == 0, capsys.readouterr().err
    data = json.loads((out / "report.json").read_text())
    assert data["settings"]["parameters"] == {"ambient": "0", "intensity": "1.7"}
    line = data["command"]["line"]
    assert "-D ambient=0" in line and "-D intensity=1.7" in line
    assert "<code>ambient=0</code>, <code>intensity=1.7</code>" in (out / "index.html").read_text()
    budget = phongvsphys.budget(str(POINT), size=16, spp=2, parameters={"ambient": "0", "intensity": "1.7"})
    assert data["scenes"][0]["budget"]["total"]["estimate"] == pytest.approx(budget.total["estimate"], rel=1e-6)
    plain = tmp_path / "plain"
    assert cli.main(["report", str(POINT), "--out", str(plain), *SMALL, "-q"]) == 0
    assert json.loads((plain / "report.json").read_text())["settings"]["parameters"] is None
    assert cli.main(["report", str(POINT), "--out", str(tmp_path / "bad"), *SMALL, "-D", "no value"]) == 2
    assert "-D" in one_error_line(capsys.readouterr().err) and not (tmp_path / "bad").exists()


def test_the_python_api_refuses_a_name_no_scene_can_have_before_any_work(tmp_path):
    from phongvsphys import report

    with pytest.raises(ValueError, match="'1x'"):
        report.build_report([str(POINT)], tmp_path / "out", size=16, spp=2, parameters={"1x": "2"})
    assert not (tmp_path / "out").exists()
