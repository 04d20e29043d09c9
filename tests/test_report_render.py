"""``phongvsphys render --exposure EV --match reference``: the report's slide image from the CLI.

Tiny renders (16 px, 2 spp): the checks are of the scale applied, against the report's own.
"""

from pathlib import Path

import numpy as np
import pytest

import phongvsphys
from phongvsphys import cli, metrics

from helpers import rendered_step

ROOT = Path(__file__).resolve().parents[1]
SPHERES = ROOT / "scenes" / "phong_spheres.xml"
SMALL = ["--size", "16", "--spp", "2"]


@pytest.fixture(autouse=True, scope="module")
def _variant():
    phongvsphys.set_variant("llvm_ad_rgb")


def rendered(tmp_path, capsys, *options, step="lecture") -> np.ndarray:
    return rendered_step(tmp_path, capsys, SPHERES, *SMALL, *options, step=step)


@pytest.mark.slow
def test_each_stop_of_exposure_doubles_the_radiance(tmp_path, capsys):
    plain = rendered(tmp_path, capsys)
    np.testing.assert_array_equal(rendered(tmp_path, capsys, "--exposure", "1"), plain * 2)
    np.testing.assert_allclose(rendered(tmp_path, capsys, "--exposure", "-2.5"), plain * 2.0 ** -2.5, rtol=1e-6)


@pytest.mark.slow
def test_match_reference_scales_as_the_report_previews_do(tmp_path, capsys):
    """The scale is the budget's exposure match of the step to the reference over its own
    object pixels (the report's preview factor, ``display_scale``)."""
    plain = rendered(tmp_path, capsys)
    matched = rendered(tmp_path, capsys, "--match", "reference")
    result = phongvsphys.budget(str(SPHERES), size=16, spp=2, seed=0)
    expected = metrics.exposure_scale(result.steps[-1].image, result.steps[0].image, result.masks.objects)
    assert expected < 0.1  # the lecture's units: tens of times the reference
    lit = plain > 0
    np.testing.assert_allclose(matched[lit] / plain[lit], expected, rtol=1e-5)
    assert "scaled by" in capsys.readouterr().err
    # with two stops more on top
    np.testing.assert_allclose(rendered(tmp_path, capsys, "--match", "reference", "--exposure", "2")[lit],
                               matched[lit] * 4, rtol=1e-6)
    # the reference matched to itself is itself
    physical = rendered(tmp_path, capsys, step="physical")
    np.testing.assert_array_equal(rendered(tmp_path, capsys, "--match", "reference", step="physical"), physical)


def test_a_bad_match_is_one_line_and_writes_nothing(tmp_path, capsys):
    path = tmp_path / "x.exr"
    assert cli.main(["render", str(SPHERES), "--step", "lecture", "--match", "mirror", "-o", str(path)]) == 2
    lines = [x for x in capsys.readouterr().err.splitlines() if x.startswith("phongvsphys: error: ")]
    assert len(lines) == 1 and "mirror" in lines[0] and "reference" in lines[0]
    assert not path.exists()
