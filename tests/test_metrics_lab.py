"""The budget's own Lab and CIEDE2000 (:func:`phongvsphys.metrics.lab`,
:func:`phongvsphys.metrics.ciede2000_lab`) against colour-science, their oracle, and Sharma,
Wu & Dalal's published test data; the Lab cache and the chunked hack renders change no figure."""

from pathlib import Path

import numpy as np
import pytest

from phongvsphys import metrics

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_the_srgb_matrix_and_white_are_colour_sciences():
    colour = pytest.importorskip("colour")
    np.testing.assert_array_equal(metrics.SRGB_TO_XYZ, colour.models.RGB_COLOURSPACE_sRGB.matrix_RGB_to_XYZ)
    white = colour.xyY_to_XYZ(colour.xy_to_xyY(colour.CCS_ILLUMINANTS["CIE 1931 2 Degree Standard Observer"]["D65"]))
    np.testing.assert_allclose(metrics.D65_XYZ, white, rtol=1e-15)


@pytest.mark.slow
def test_lab_is_colour_sciences_rgb_to_xyz_to_lab_with_negative_and_bright_colours():
    colour = pytest.importorskip("colour")
    rng = np.random.default_rng(3)
    rgb = np.concatenate([rng.uniform(-0.05, 3.0, (500, 3)), np.zeros((1, 3)), rng.uniform(0, 1e-4, (20, 3))])
    expected = colour.XYZ_to_Lab(colour.RGB_to_XYZ(rgb / 0.7, "sRGB", apply_cctf_decoding=False))
    np.testing.assert_allclose(metrics.lab(rgb, 0.7), expected, rtol=1e-12, atol=1e-10)


@pytest.mark.slow
def test_ciede2000_lab_is_colour_sciences_formula_branch_for_branch():
    """Random Lab pairs, achromatic ones and hue pairs across 0/360 degrees (every branch of
    Sharma et al.'s eqs. 10 and 14)."""
    colour = pytest.importorskip("colour")
    rng = np.random.default_rng(5)
    first = np.column_stack([rng.uniform(0, 120, 2000), rng.uniform(-100, 100, 2000), rng.uniform(-100, 100, 2000)])
    second = first + rng.normal(0, 5, first.shape) * rng.uniform(0, 4, (2000, 1))
    first[:50, 1:] = 0.0  # achromatic
    second[50:100, 1], second[50:100, 2], first[50:100, 2] = 10.0, -0.5, 0.5  # hues either side of 0
    np.testing.assert_allclose(metrics.ciede2000_lab(first, second),
                               colour.delta_E(first, second, method="CIE 2000"), rtol=1e-12, atol=1e-12)


def test_ciede2000_lab_gives_every_one_of_sharmas_published_values():
    """All 34 pairs of Sharma, Wu & Dalal 2005, Table 1 (values rounded to 1e-4), on Lab directly."""
    from test_report import SHARMA_2005

    table = np.array(SHARMA_2005)
    np.testing.assert_allclose(metrics.ciede2000_lab(table[:, 0:3], table[:, 3:6]), table[:, 6], atol=5e-5)


def test_masked_figures_with_a_shared_lab_cache_are_the_figures_without_one():
    rng = np.random.default_rng(7)
    reference = rng.uniform(0.0, 2.0, (24, 20, 3)).astype(np.float32)
    test = (reference * rng.uniform(0.5, 1.5, reference.shape)).astype(np.float32)
    mask = np.zeros((24, 20), dtype=bool)
    mask[4:20, 3:17] = True
    labs = metrics.LabCache()
    for _ in range(2):  # the second call reads every Lab from the cache
        cached = metrics.masked_figures(reference, test, mask, with_flip=False, labs=labs,
                                        other_masks={"half": mask & (np.arange(20) < 10)})
    plain = metrics.masked_figures(reference, test, mask, with_flip=False, other_masks={"half": mask & (np.arange(20) < 10)})
    assert cached == plain


@pytest.mark.slow
def test_chunked_hack_renders_are_the_one_launch_renders():
    """render_combinations' launches hold at most MAX_LANES lanes; splitting the combinations
    over many launches changes no pixel, not even its rounding (the random numbers are
    keyed by the ray, not the lane)."""
    import phongvsphys
    from phongvsphys.error_budget import HACK_STEPS, _prepare
    from phongvsphys.render.lecture import LectureRenderer

    phongvsphys.set_variant("llvm_ad_rgb")
    prepared = _prepare(str(ROOT / "scenes" / "cornell_box.xml"), 12, 12, 4, 0, None, None, albedo_samples=64)
    chains = [HACK_STEPS[1:k + 1] for k in range(len(HACK_STEPS))]
    renderer = LectureRenderer(prepared.phong_scene, spp=4, seed=3, area_samples=2, env_samples=2,
                               **prepared.lecture)
    whole = np.stack(renderer.render_combinations(chains))
    renderer.MAX_LANES = 300  # fewer lanes than the image has rays: one combination per launch
    chunked = np.stack(renderer.render_combinations(chains))
    assert whole.shape == (len(chains), 12, 12, 3) and whole.max() > 0
    np.testing.assert_array_equal(chunked, whole)


def test_the_budgets_float32_kernel_is_the_float64_formula_to_rounding():
    """ciede2000_fast (Dr.Jit, float32) against ciede2000_lab (NumPy, float64), from Lab and from RGB."""
    rng = np.random.default_rng(11)
    rgb = rng.uniform(0.0, 3.0, (4000, 3))
    other = rgb * rng.uniform(0.7, 1.3, rgb.shape)
    rgb[:20] = 0.0  # black, achromatic
    exact = metrics.ciede2000_lab(metrics.lab(rgb, 0.8), metrics.lab(other, 0.8))
    np.testing.assert_allclose(metrics.ciede2000_fast(rgb, other, 0.8), exact, rtol=1e-4, atol=2e-4)
    np.testing.assert_allclose(metrics.ciede2000_fast(metrics.lab(rgb, 0.8), metrics.lab(other, 0.8)), exact,
                               rtol=1e-4, atol=2e-4)
    assert metrics.ciede2000_fast(rgb[:, None, :], rgb[:, None, :], 0.8).shape == (4000, 1)
    assert not metrics.ciede2000_fast(rgb, rgb, 0.8).any()  # identical colours: exactly 0


def test_the_float32_kernel_stays_finite_for_colours_far_outside_labs_range():
    """A render 10^5-10^7 times brighter than its white (an imported model in large units,
    lit by f_att = 1) and the estimator's colours below zero have chromas whose seventh power
    is infinite in float32: CIEDE2000 saturates there (about 140), it is no NaN, and it is
    colour-science's value (``colour.delta_E``, float64) to float32's rounding."""
    import colour

    rng = np.random.default_rng(5)
    bright = rng.uniform(0.0, 1.0, (500, 3)) * 10.0 ** rng.uniform(3.0, 7.0, (500, 1))
    other = rng.uniform(-0.2, 1.0, (500, 3)) * 10.0 ** rng.uniform(-1.0, 5.0, (500, 1))
    other[:3] = [[0.0, -8049.59, 0.0], [-1e5, 2e4, 3.0], [0.0, 0.0, 0.0]]
    bright[:3] = [[0.0, 179599.9, 0.0], [5e6, 0.0, 0.0], [6.9e6, 6.9e6, 6.9e6]]
    white = 1.03
    fast = metrics.ciede2000_fast(bright.astype(np.float32), other.astype(np.float32), white)
    assert np.all(np.isfinite(fast))
    library = colour.delta_E(metrics.lab(bright, white), metrics.lab(other, white), method="CIE 2000")
    np.testing.assert_allclose(fast, library, rtol=1e-4, atol=2e-4)


def test_flip_of_identical_images_is_the_librarys_zero_without_calling_it(monkeypatch):
    """A step that changes nothing compares two equal images: ``metrics.flip`` answers 0 for
    them without the library, which gives exactly 0 too; one changed pixel goes to the
    library and scores above 0."""
    import flip_evaluator

    image = np.random.default_rng(3).random((24, 24, 3), dtype=np.float32) * 2.0
    library_map, library_mean, _ = flip_evaluator.evaluate(image, image.copy(), "HDR", applyMagma=False,
                                                           parameters={"numExposures": metrics.FLIP_EXPOSURES})
    assert library_mean == 0.0 and not np.asarray(library_map).any()
    calls = []
    monkeypatch.setattr(flip_evaluator, "evaluate", lambda *a, **k: calls.append(a) or (np.ones((24, 24)), 1.0, {}))
    error_map, mean = metrics.flip(image, image.copy())
    assert mean == 0.0 and error_map.shape == (24, 24) and not error_map.any() and not calls
    changed = image.copy()
    changed[5, 5] += 0.5
    monkeypatch.undo()
    assert metrics.flip(image, changed)[1] > 0.0


@pytest.mark.parametrize("dark_share, dark_value", [(0.0, 0.0), (0.3, 1e-4), (0.7, 0.0), (0.7, 1e-9), (0.7, 1e-5)])
def test_hdr_flip_exposure_range_is_the_librarys_own(dark_share, dark_value):
    """Andersson et al. 2021's range (start from the largest luminance, stop from the median, a
    median below epsilon as epsilon) as ``flip_evaluator`` computes it, and its one exposure
    per stop (at least 2, at most FLIP_EXPOSURES): the same comparison as the library's default."""
    import flip_evaluator

    rng = np.random.default_rng(7)
    image = (rng.random((40, 48, 3), dtype=np.float32) ** 4 * 30.0).astype(np.float32)
    image[: int(dark_share * 40)] = dark_value
    test = (image * rng.uniform(0.8, 1.2, image.shape)).astype(np.float32)
    start, stop, count = metrics.hdr_flip_exposures(image)
    _, library_mean, used = flip_evaluator.evaluate(image, test, "HDR", applyMagma=False)
    assert start == pytest.approx(used["startExposure"], abs=1e-5)
    assert stop == pytest.approx(used["stopExposure"], abs=1e-5)
    assert count == min(metrics.FLIP_EXPOSURES, used["numExposures"])
    if used["numExposures"] <= metrics.FLIP_EXPOSURES:  # not capped: HDR-FLIP exactly as the library's default
        assert metrics.flip(image, test)[1] == pytest.approx(library_mean, rel=1e-6)


def test_flip_of_an_image_dimmer_than_epsilon_does_not_end_the_process():
    """Every luminance below float32's epsilon puts the library's own stop exposure before its
    start, which it answers with exit(-1); the range is then one exposure wide."""
    image = np.full((16, 16, 3), 1e-8, dtype=np.float32)
    image[4, 4] = 5e-8
    start, stop, count = metrics.hdr_flip_exposures(image)
    assert stop == start and count == 2
    assert 0.0 <= metrics.flip(image, image * 2.0)[1] <= 1.0
