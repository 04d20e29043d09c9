"""Verdicts that mean physics (issue 15): unbiased estimates with intervals, resolved vs
perceptible, the validation's per-block test, the Fresnel reference, nothing changed silently.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import phongvsphys
from phongvsphys import verdicts
from phongvsphys.budget_figures import Estimator
from phongvsphys.budget_records import Masks


def _scene(shapes: dict, emitters: dict, size: int = 32, spp: int = 16) -> dict:
    import mitsuba as mi

    return {"type": "scene",
            "camera": {"type": "perspective", "fov": 35,
                       "to_world": mi.ScalarTransform4f().look_at(origin=[0, 1.5, 5], target=[0, 0, 0], up=[0, 1, 0]),
                       "film": {"type": "hdrfilm", "width": size, "height": size, "rfilter": {"type": "box"}},
                       "sampler": {"type": "independent", "sample_count": spp}},
            **shapes, **emitters}


def _two_spheres(size=32, spp=16) -> dict:
    """Two spheres on a floor, lit by a spot and a directional light, under a constant sky."""
    import mitsuba as mi

    phong = {"type": "phong", "exponent": 30.0, "diffuse_reflectance": {"type": "rgb", "value": [0.6, 0.3, 0.2]},
             "specular_reflectance": {"type": "rgb", "value": [0.25, 0.25, 0.25]}}
    floor = mi.ScalarTransform4f().translate([0, -0.5, 0]).rotate([1, 0, 0], -90).scale(4)
    return _scene({"a": {"type": "sphere", "center": [-0.6, 0, 0], "radius": 0.5, "bsdf": phong},
                   "b": {"type": "sphere", "center": [0.6, 0, 0], "radius": 0.5, "bsdf": dict(phong, exponent=80.0)},
                   "floor": {"type": "rectangle", "to_world": floor,
                             "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.5, 0.5, 0.5]}}}},
                  {"spot": {"type": "spot", "cutoff_angle": 40.0, "intensity": 40.0,
                            "to_world": mi.ScalarTransform4f().look_at(origin=[1, 4, 2], target=[0, 0, 0], up=[0, 1, 0])},
                   "sun": {"type": "directional", "direction": [-0.3, -1, -0.4], "irradiance": 1.5},
                   "sky": {"type": "constant", "radiance": 0.2}}, size=size, spp=spp)


def _render(scene_dict, spp, seed, integrator="direct"):
    import mitsuba as mi

    scene = mi.load_dict(scene_dict)
    return np.asarray(mi.render(scene, integrator=mi.load_dict({"type": integrator}), spp=spp, seed=seed))[..., :3]


def _all_objects(shape) -> Masks:
    ones = np.ones(shape[:2], dtype=bool)
    return Masks(objects=ones, emitters=~ones, background=~ones, materials={})


# ---- the estimator on synthetic images ---------------------------------------------------

def test_the_estimator_removes_the_noise_of_any_metric_exactly_when_nothing_changes():
    """Pure noise (four independent draws of one expected image): the mean of the estimator is
    0 for CIEDE2000 (a metric far from quadratic at 7% noise); its raw mean square is not."""
    rng = np.random.default_rng(0)
    base = np.full((20000, 3), 0.3, np.float32)
    draws = [base + rng.normal(0.0, 0.02, base.shape).astype(np.float32) for _ in range(4)]
    terms = verdicts.estimator_terms(draws[:2], draws[2:], verdicts.squared_ciede2000(0.5))
    raw = float(np.mean(terms.value + terms.noise))
    standard_error = float(np.std(terms.value) / math.sqrt(terms.value.size))
    assert raw > 20.0  # the naive mean squared CIEDE2000 of two noisy images of one thing
    assert abs(float(np.mean(terms.value))) < 4.0 * standard_error


def test_for_a_quadratic_metric_the_estimator_is_the_cross_seed_product():
    rng = np.random.default_rng(1)
    a1, a2, b1, b2 = (rng.random((50, 3)).astype(np.float32) for _ in range(4))
    terms = verdicts.estimator_terms((a1, a2), (b1, b2), lambda x, y: np.sum(np.square(y - x), axis=-1))
    np.testing.assert_allclose(terms.value, np.sum((b1 - a1) * (b2 - a2), axis=-1), rtol=1e-4, atol=1e-6)


# ---- on renders ------------------------------------------------------------------------------

@pytest.mark.slow
def test_a_pure_noise_step_is_not_resolved_and_its_interval_covers_zero():
    """Two pairs of Mitsuba renders of the same scene (four seeds): nothing changes."""
    scene = _two_spheres()
    a = (_render(scene, 16, 0), _render(scene, 16, 1))
    b = (_render(scene, 16, 2), _render(scene, 16, 3))
    estimate = Estimator(_all_objects(a[0].shape), 0).distance(a, b)["ciede2000"]
    assert not estimate["resolved"] and estimate["low"] == 0.0, estimate
    assert not estimate["perceptible"] or not estimate["resolved"]


@pytest.mark.slow
def test_the_noise_free_shadows_step_is_resolved_at_16_spp():
    """The issue's scene: the shadows of a spot and a directional light under a constant
    environment, a step that the old noise floor called "below noise" at 16 spp."""
    result = phongvsphys.budget(_two_spheres(size=32, spp=16), spp=16, shapley_spp=1, albedo_samples=256)
    shadows = {c["step"]: c for c in result.chain}["shadows"]
    assert shadows["resolved"] and shadows["low"] > 0.0, shadows
    assert shadows["perceptible"]


@pytest.mark.slow
def test_a_resolved_step_stays_resolved_at_4x_spp_and_its_interval_shrinks():
    """Every step resolved at 16 spp is resolved at 64; the environment step's interval (its
    noise: the primary rays' jitter) shrinks by about 1/sqrt(4) = 0.5, and its estimate (the
    masks and Lab's white come from a fixed G-buffer) moves by less than the interval."""
    records = {}
    for spp in (16, 64):
        result = phongvsphys.budget(_two_spheres(size=32, spp=spp), spp=spp, shapley_spp=1, albedo_samples=256)
        records[spp] = {c["step"]: c for c in result.chain}
    for name, record in records[16].items():
        if record["resolved"]:
            assert records[64][name]["resolved"], name
    low, high = records[16]["environment"], records[64]["environment"]
    ratio = (high["high"] - high["low"]) / (low["high"] - low["low"])
    assert 0.3 < ratio < 0.8, ratio
    assert abs(high["estimate"] - low["estimate"]) < 2 * (low["high"] - low["low"])


def test_the_validation_detects_a_5_percent_bias_on_one_object():
    """Synthetic renders of two objects with noise: unbiased, the test passes; 5% more
    radiance on the small one (10% of the pixels), it fails, and says which material."""
    from phongvsphys.budget_figures import validate

    rng = np.random.default_rng(3)
    h = w = 64
    expected = np.full((h, w, 3), 0.4, np.float32)
    small = np.zeros((h, w), bool)
    small[8:28, 8:28] = True
    masks = Masks(objects=np.ones((h, w), bool), emitters=np.zeros((h, w), bool), background=np.zeros((h, w), bool),
                  materials={"big": ~small, "small": small})

    def noisy(image):
        return image + rng.normal(0.0, 0.04, image.shape).astype(np.float32)

    direct = (noisy(expected), noisy(expected))
    fine = validate((noisy(expected), noisy(expected)), direct, masks, 64, {}, {})
    assert fine.passed, fine.tests
    biased = expected.copy()
    biased[small] *= 1.05
    found = validate((noisy(biased), noisy(biased)), direct, masks, 64, {}, {})
    assert not found.passed
    assert found.tests["material:small"]["p_value"] < found.alpha / 3
    assert found.tests["material:big"]["p_value"] > 0.01
    # It states its power: a 5% bias on the small material is above what it detects.
    assert found.tests["material:small"]["detectable"] < 0.05


# ---- the Fresnel reference ----------------------------------------------------------------

def test_gulbrandsen_conductor_reflects_its_colour_at_normal_incidence():
    from phongvsphys.plausible import conductor_f0_of, gulbrandsen_eta_k

    r = np.array([0.95, 0.64, 0.54])  # about gold's reflectivity
    for g in (0.0, 0.5, 1.0):
        n, k = gulbrandsen_eta_k(r, g)
        np.testing.assert_allclose(conductor_f0_of(n, k), r, rtol=1e-12)
    # With g = 0 the mapping is the dielectric one: k = 0 and n from F0 = ((n-1)/(n+1))^2.
    n, k = gulbrandsen_eta_k(0.04, 0.0)
    assert k == pytest.approx(0.0, abs=1e-6) and n == pytest.approx(1.5)


@pytest.mark.slow
def test_the_plausible_coat_reflects_4_percent_at_normal_and_more_at_grazing():
    """The lecture sphere (k_d 0.7/0.2/0.15, k_s 0.25, n 30): Phong's specular albedo falls
    towards grazing, the albedo-keeping stand-in's stays near 0.25, a dielectric coat of IOR 1.5
    reflects about F0 = 0.04 at normal incidence and rises towards grazing."""
    import mitsuba as mi

    from phongvsphys.albedo import lobe_albedo
    from phongvsphys.plausible import ALBEDO_ANGLES, plausible_stand_in

    phongvsphys.set_variant()
    coat = plausible_stand_in([0.7, 0.2, 0.15], 0.25, 30.0)
    assert coat.kind == "dielectric coat" and coat.bsdf["int_ior"] == 1.5
    albedo = lobe_albedo(mi.load_dict(coat.bsdf), ALBEDO_ANGLES, n_samples=16384)
    specular = albedo.specular.mean(axis=-1)
    assert 0.03 < specular[0] < 0.045
    assert specular[-1] > 5 * specular[0]
    # Its base is solved so that the diffuse albedo at normal incidence is k_d.
    np.testing.assert_allclose(albedo.diffuse[0], [0.7, 0.2, 0.15], atol=0.01)


@pytest.mark.slow
def test_every_phong_material_with_ks_gets_a_fresnel_reference_and_every_material_is_listed():
    """A lecture sphere, a rescaled Phong material (k_d + k_s = 1.3) and a diffuse floor."""
    scene = _two_spheres(size=16, spp=4)
    scene["b"]["bsdf"] = {"type": "phong", "exponent": 20.0, "diffuse_reflectance": {"type": "rgb", "value": 0.8},
                          "specular_reflectance": {"type": "rgb", "value": 0.5}, "id": "hot"}
    result = phongvsphys.budget(scene, spp=4, shapley_spp=1, albedo_samples=256)
    assert [s.name for s in result.steps][-2:] == ["microfacet", "fresnel"]
    assert result.reference.name == "fresnel" and result.step("physical") is result.reference
    assert len(result.stand_ins) == 3  # the diffuse floor is listed too
    records = {r.bsdf_id: r for r in result.stand_ins}
    diffuse = [r for r in result.stand_ins if r.authored == "diffuse"]
    assert len(diffuse) == 1 and diffuse[0].stand_in is None and "Lambert" in diffuse[0].source
    hot = records["hot"]
    assert hot.fresnel["type"] == "roughplastic" and hot.fresnel["int_ior"] == 1.5
    assert hot.energy["kd_plus_ks"] == pytest.approx(1.3) and hot.energy["factor"] == pytest.approx(0.99 / 1.3)
    assert any("'hot'" in note and "0.762" in note for note in result.notes)
    assert hot.albedo["theta"][0] == 0.0 and len(hot.albedo["fresnel"]) == len(hot.albedo["theta"])
    as_dict = result.as_dict()
    assert as_dict["reference"] == "fresnel" and as_dict["total"]["estimate"] > 0
    for key in ("raw", "matched"):
        shares = as_dict["shapley_detail"][key]
        assert sum(shares["values"].values()) == pytest.approx(shares["total"], rel=1e-6)
        assert all(shares["low"][f] <= shares["high"][f] for f in shares["shares"])
    for record in as_dict["chain"]:
        assert {"estimate", "low", "high", "resolved", "perceptible"} <= set(record)


# ---- the bootstrap's weights, drawn once per budget -----------------------------------------

def test_shared_bootstrap_weights_keep_each_intervals_spread_and_tie_estimates_by_their_blocks():
    """One draw of weights over the block grid serves every estimate of a budget. Each
    estimate's replicates keep the dependent wild bootstrap's spread (variance
    ``(sum_b L_b^2 + sum_b rho N2_b) / P^2``, here rho = 1); two estimates on the same blocks
    move together, on disjoint blocks independently, and a block's weight is that of its cell
    of the image's grid in every subset of the pixels; a grid of another size is refused."""
    rng = np.random.default_rng(4)
    mask = np.zeros((64, 64), bool)
    mask[4:60, 4:60] = True
    blocks = verdicts.Blocks.of(mask)
    left = blocks.within(np.broadcast_to(np.arange(64)[None, :] < 32, (64, 64)))
    right = blocks.within(np.broadcast_to(np.arange(64)[None, :] >= 32, (64, 64)))
    assert left.grid == right.grid == blocks.grid == 64 and not set(left.cells) & set(right.cells)
    weights = verdicts.BootstrapWeights(np.random.default_rng(5), replicates=4000)

    def terms_on(b):
        pixels = int(b.mask.sum())
        # One value per pixel, so that each block's L sum is a sum of independent pixels (rho = 1).
        linear = rng.normal(0.0, 1.0, pixels)
        return verdicts.Terms(np.zeros(pixels), linear, np.zeros(pixels))

    whole = terms_on(blocks)
    d = verdicts.replicate_deviations(whole, blocks, weights)
    stats = verdicts.BlockStatistics.of(whole, blocks)
    expected = math.sqrt(float(np.sum(stats.linear ** 2))) / stats.pixels
    assert d.std() == pytest.approx(expected, rel=0.05)
    again = verdicts.replicate_deviations(whole, blocks, weights)
    np.testing.assert_array_equal(d, again)  # the same blocks, the same weights
    a = verdicts.replicate_deviations(terms_on(left), left, weights)
    b = verdicts.replicate_deviations(terms_on(right), right, weights)
    assert abs(np.corrcoef(a, b)[0, 1]) < 0.1  # no cell in common: independent replicates
    # One pixel's L alone (row 40, column 50: cell 5 * 8 + 6 of the 8 x 8 grid of 8 px blocks)
    # moves the replicates by that cell's Rademacher weight, in the right half and in the whole.
    for subset in (right, blocks):
        single = np.zeros(int(subset.mask.sum()))
        single[np.flatnonzero((np.argwhere(subset.mask) == (40, 50)).all(axis=1))[0]] = 3.0
        moved = verdicts.replicate_deviations(verdicts.Terms(single * 0, single, single * 0), subset, weights)
        np.testing.assert_allclose(moved * subset.mask.sum() / 3.0, weights.of_grid(64)[0][:, 5 * 8 + 6], rtol=1e-5)
    smaller = verdicts.Blocks.of(np.ones((32, 32), bool))
    with pytest.raises(ValueError, match="grid"):
        verdicts.replicate_deviations(terms_on(smaller), smaller, weights)


def test_the_pixels_of_a_mask_need_an_image_of_its_size():
    """``Blocks.pixels`` takes flat indices (a tenth of boolean indexing's time): an image of
    another size would give other pixels without a word, so it is refused, as boolean
    indexing refused it."""
    from phongvsphys.verdicts import Blocks

    mask = np.zeros((4, 6), dtype=bool)
    mask[1:3, 2:5] = True
    blocks = Blocks.of(mask)
    image = np.arange(4 * 6 * 3, dtype=np.float32).reshape(4, 6, 3)
    assert np.array_equal(blocks.pixels(image), image[mask])
    assert np.array_equal(blocks.pixels(np.asfortranarray(image)), image[mask])
    with pytest.raises(ValueError, match="for a mask of"):
        blocks.pixels(image.reshape(6, 4, 3))


def _noisy_pair(rng, mean, pixels, relative_noise=0.1):
    """Two seeds' renders (P, 3) of an expected colour ``mean`` with independent relative noise."""
    mean = np.asarray(mean, dtype=np.float64)
    return tuple(mean * (1.0 + relative_noise * rng.standard_normal((pixels, 3))) for _ in range(2))


def test_the_validation_test_has_nothing_to_see_where_the_reference_is_black_and_ignores_only_black_channels():
    """The per-block test (Blocks of 8 x 8 pixels) of two renders that are black everywhere is
    not a pass: it is not tested (p-value 1, no evidence). A pure red material, whose green and
    blue are black, is tested on its red channel with every block, and a 5% bias in that red is
    found; the same material without the bias agrees."""
    rng = np.random.default_rng(11)
    mask = np.zeros((64, 64), bool)
    mask[:, :] = True
    blocks = verdicts.Blocks.of(mask)
    pixels = int(mask.sum())
    black = tuple(np.zeros((pixels, 3)) for _ in range(2))
    none = verdicts.block_test(black, black, blocks, 1e-3)
    assert not none.tested and none.p_value == 1.0 and none.detectable is None

    red = (0.6, 0.0, 0.0)
    agreeing = verdicts.block_test(_noisy_pair(rng, red, pixels), _noisy_pair(rng, red, pixels), blocks, 1e-3)
    assert agreeing.tested and agreeing.blocks == 64 and agreeing.p_value > 1e-3
    biased = verdicts.block_test(_noisy_pair(rng, (0.63, 0.0, 0.0), pixels), _noisy_pair(rng, red, pixels),
                                 blocks, 1e-3)
    assert biased.tested and biased.p_value < 1e-6 and biased.bias[0] == pytest.approx(0.05, abs=0.01)
