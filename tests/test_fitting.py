"""Fitting Phong to BSDFs (phongvsphys.fitting): recovery, convergence, determinism, physics.

Fits here use coarse grids and few iterations; the full table comes from ``phongvsphys fit --all``.
"""

import math

import phongvsphys  # noqa: F401  (first: libLLVM choice)

import mitsuba as mi
import numpy as np
import pytest

from phongvsphys import analysis, bsdf_spec, fitting, mapping
from phongvsphys.errors import UserError

SMALL_GRID = (10, 20, 40)


@pytest.fixture(scope="module")
def grid():
    import phongvsphys as p
    p.set_variant("llvm_ad_rgb")
    return fitting.make_grid(*SMALL_GRID)


def test_grid_weights_integrate_the_two_capped_hemispheres(grid):
    # sum w = (int_0^80deg sin t dt)^2 (2 pi)^2 for the two solid angles.
    exact = (1.0 - math.cos(math.radians(80.0))) ** 2 * (2.0 * math.pi) ** 2
    assert float(np.sum(np.asarray(grid.weight, dtype=np.float64))) == pytest.approx(exact, rel=2e-3)
    assert np.degrees(max(grid.theta_v.max(), grid.theta_l.max())) < 80.0


def test_ngan_error_is_a_distance(grid):
    a = bsdf_spec.load_bsdf("roughconductor:alpha=0.3")
    b = bsdf_spec.load_bsdf("phong:exponent=20,lobe=blinn,diffuse_reflectance=0,specular_reflectance=1")
    assert fitting.ngan_error(a, a, grid) == pytest.approx(0.0, abs=1e-6)
    assert fitting.ngan_error(a, b, grid) == pytest.approx(fitting.ngan_error(b, a, grid), rel=1e-5)
    assert fitting.ngan_error(a, b, grid) > 0.01


@pytest.mark.parametrize("lobe", ["blinn", "phong"])
def test_fitting_phong_to_a_phong_target_recovers_its_parameters(grid, lobe):
    truth = fitting.PhongParams((0.3, 0.2, 0.1), (0.4, 0.5, 0.3), 40.0, lobe)
    target = fitting.load_phong(truth)
    start = fitting.PhongParams((0.6, 0.6, 0.6), (0.1, 0.1, 0.1), 8.0, lobe)
    fit = fitting.fit_phong(target, lobe, fitting.FitSettings(iterations=150, learning_rate=0.05, grid=SMALL_GRID),
                            grid, starts=[start])
    assert fit.params.exponent == pytest.approx(40.0, rel=0.03)
    np.testing.assert_allclose(fit.params.diffuse, truth.diffuse, atol=0.01)
    np.testing.assert_allclose(fit.params.specular, truth.specular, atol=0.01)
    assert fit.relative_error < 0.01


@pytest.mark.slow
def test_loss_decreases_monotonically_on_average(grid):
    target = bsdf_spec.load_bsdf("roughplastic:alpha=0.3,diffuse_reflectance=0.5/0.3/0.2")
    start = fitting.PhongParams((0.1, 0.1, 0.1), (0.5, 0.5, 0.5), 300.0, "blinn")
    fit = fitting.fit_phong(target, "blinn", fitting.FitSettings(iterations=80, grid=SMALL_GRID), grid, starts=[start])
    blocks = fit.loss_history.reshape(8, 10).mean(axis=1)
    assert np.all(np.diff(blocks) < 0.0), blocks
    # The start (n = 300, k_s = 0.5 over a rough lobe of n ~ 20) is far off: the loss falls by
    # more than 10x. A lone start from so narrow a lobe ends in the local optimum of a narrow,
    # faint lobe over the diffuse; its error is within 10% of the multi-start fit, which
    # (starting from the mapping too, and keeping the best start) is no worse.
    assert fit.loss_history[-1] < 0.1 * fit.loss_history[0]
    best = fitting.fit_phong(target, "blinn", fitting.FitSettings(iterations=80, grid=SMALL_GRID), grid)
    assert best.relative_error <= fit.relative_error <= 1.1 * best.relative_error


def test_fit_is_deterministic_for_a_fixed_seed_and_the_seed_matters(grid):
    target = bsdf_spec.load_bsdf("roughconductor:alpha=0.2,material=Cu")
    settings = fitting.FitSettings(iterations=15, restarts=4, seed=7, grid=SMALL_GRID)
    first = fitting.fit_phong(target, "phong", settings, grid)
    second = fitting.fit_phong(target, "phong", settings, grid)
    assert first.params == second.params
    np.testing.assert_array_equal(first.loss_history, second.loss_history)
    assert [s["initial"] for s in first.starts] == [s["initial"] for s in second.starts]
    other = fitting.initial_guesses(target, "phong", 4, seed=8)
    assert other[3] != fitting.initial_guesses(target, "phong", 4, seed=7)[3]
    # The best start is kept.
    assert first.relative_error == pytest.approx(min(s["final_relative_error"] for s in first.starts))


@pytest.mark.slow
@pytest.mark.parametrize("alpha", [0.1, 0.2])
def test_blinn_exponent_matches_the_beckmann_mapping_when_k_s_is_free(grid, alpha):
    # Walter et al. 2007: n = 2/alpha^2 - 2 (198 at alpha 0.1, 48 at 0.2). With k_s free to
    # exceed 1 (the normalised Blinn lobe loses energy off normal, a microfacet lobe does not),
    # the fitted exponent lands on it within 3% (the README's finding: 197 vs 198 at alpha 0.1);
    # held to k_s <= 1, the fit narrows the lobe to raise its peak instead.
    target = bsdf_spec.load_bsdf(f"roughconductor:distribution=beckmann,alpha={alpha}")
    analytic = float(mapping.blinn_exponent_from_alpha(alpha))
    fine = fitting.make_grid(12, 40, 80)
    free = fitting.fit_phong(target, "blinn", fitting.FitSettings(iterations=100, restarts=1, max_reflectance=100.0),
                             fine)
    held = fitting.fit_phong(target, "blinn", fitting.FitSettings(iterations=100, restarts=1), fine)
    assert free.params.exponent == pytest.approx(analytic, rel=0.03)
    assert max(free.params.specular) > 1.0
    assert held.params.exponent > 1.3 * analytic
    assert max(held.params.specular) <= 1.0 + 1e-6
    assert free.relative_error < held.relative_error


def test_analytic_comparison_of_a_phong_target_is_exact_and_of_a_conductor_is_not(grid):
    phong = bsdf_spec.load_bsdf("phong:exponent=25,lobe=blinn,diffuse_reflectance=0.2,specular_reflectance=0.3")
    assert fitting.analytic_comparison(phong, "blinn", grid).relative_error < 1e-5
    conductor = bsdf_spec.load_bsdf("roughconductor:alpha=0.3,material=Au")
    comparison = fitting.analytic_comparison(conductor, "blinn", grid)
    assert comparison.params.exponent == pytest.approx(2.0 / 0.09 - 2.0, rel=1e-5)
    # The mapping puts a lobe of the right width where the target's peak is, so it is closer to
    # the target than no BSDF at all (relative error < 1); but it has no Fresnel term and no
    # shadowing-masking, so it is far from exact (a Blinn lobe misses the grazing rise: > 0.3).
    # The fit starts from the mapping and keeps its best iterate: never worse than the mapping.
    assert 0.3 < comparison.relative_error < 1.0
    fit = fitting.fit_phong(conductor, "blinn", fitting.FitSettings(iterations=30, restarts=1, grid=SMALL_GRID), grid)
    assert fit.relative_error <= comparison.relative_error


def test_residual_map_shares_sum_to_one_and_locate_a_wrong_exponent(grid):
    truth = fitting.PhongParams((0.0,) * 3, (0.8,) * 3, 30.0, "blinn")
    target = fitting.load_phong(truth)
    wrong = fitting.PhongParams((0.0,) * 3, (0.8,) * 3, 60.0, "blinn")
    res = fitting.residual_map(target, wrong, grid, bins=9)
    assert res.share.sum() == pytest.approx(1.0, rel=1e-6)
    assert sum(res.regions.values()) == pytest.approx(1.0, rel=1e-6)
    # A too-narrow lobe of the same energy overshoots at the peak and undershoots around it;
    # all of its error lies near the peak (theta_h small), none at large theta_h.
    assert res.share[:, :4].sum() > 0.9
    assert 0.0 < res.underestimated < 1.0


def test_xml_snippet_loads_as_the_same_bsdf(grid):
    params = fitting.PhongParams((0.25, 0.2, 0.1), (0.3, 0.35, 0.4), 37.5, "phong")
    loaded = mi.load_string(params.to_xml().replace('<bsdf type="phong">', '<bsdf version="3.0.0" type="phong">'))
    assert fitting.ngan_error(loaded, fitting.load_phong(params), grid) < 1e-6
    assert "ensure_energy_conservation" in params.to_xml() and params.conserves_energy


def test_reflectances_above_one_are_loaded_unchanged(grid):
    params = fitting.PhongParams((0.0,) * 3, (1.5, 1.2, 0.5), 20.0, "blinn")
    bsdf = fitting.load_phong(params)
    albedo = analysis.albedo_quadrature(bsdf, [0.0], n_theta=128, n_phi=64)[0]
    assert not params.conserves_energy
    # The exact Blinn normalisation makes the normal-incidence albedo equal to k_s.
    np.testing.assert_allclose(albedo, params.specular, rtol=0.02)


@pytest.mark.parametrize("kwargs, fragment", [
    ({"iterations": 0}, "'iterations'"), ({"restarts": 0}, "'restarts'"),
    ({"learning_rate": -1.0}, "'learning_rate'"), ({"max_reflectance": 0.0}, "'max_reflectance'"),
])
def test_bad_fit_settings_are_user_errors(kwargs, fragment):
    with pytest.raises(UserError, match=fragment):
        fitting.FitSettings(**kwargs).validate()


def test_bad_lobe_and_grid_are_user_errors(grid):
    with pytest.raises(UserError, match="'lobe'"):
        fitting.fit_phong(bsdf_spec.load_bsdf("diffuse"), "torrance", grid=grid)
    with pytest.raises(UserError, match="'n_phi_l'"):
        fitting.make_grid(4, 4, 0)


def test_image_space_fit_moves_towards_the_target_render():
    truth = fitting.PhongParams((0.6, 0.4, 0.2), (0.2, 0.2, 0.2), 30.0, "blinn")
    start = fitting.PhongParams((0.2, 0.2, 0.2), (0.2, 0.2, 0.2), 30.0, "blinn")
    # Few iterations keep the test fast; the diffuse colour still moves clearly.
    settings = fitting.ImageFitSettings(resolution=16, spp=4, reference_spp=64, iterations=10, learning_rate=0.04)
    result = fitting.image_space_fit(truth.plugin_dict(), start, settings, brdf_fit_params=start)
    # The red and green diffuse colour differ from the start, and are what the image shows most:
    # they must move at least half way towards the truth.
    moved = np.abs(np.subtract(result.params.diffuse, truth.diffuse))[:2]
    assert np.all(moved < 0.5 * np.abs(np.subtract(start.diffuse, truth.diffuse))[:2]), result.params
    # Scored on clean renders (reference_spp), the fit beats its own starting point.
    assert result.relative_rmse < result.brdf_fit_relative_rmse
    assert np.all(np.isfinite(result.loss_history))
