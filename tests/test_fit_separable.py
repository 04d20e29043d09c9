"""The BRDF-space fit by variable projection (phongvsphys.fitting.separable): its quadratic
programme against brute force, its sums against the plugin's own ``eval``, recovery of a
Phong target, and the order of its fits (free <= box <= energy-conserving)."""

import itertools

import phongvsphys  # noqa: F401  (first: libLLVM choice)

import mitsuba as mi
import numpy as np
import pytest

from phongvsphys import bsdf_spec, fitting
from phongvsphys.brdf_eval import eval_cosine
from phongvsphys.errors import UserError
from phongvsphys.fitting.brdf_fit import fit_phong_variants
from phongvsphys.fitting.separable import SeparableFit, minimise_quadratic, polygon

SMALL_GRID = (8, 16, 32)
SEPARABLE = fitting.FitSettings(method="separable", grid=SMALL_GRID)


@pytest.fixture(scope="module")
def grid():
    phongvsphys.set_variant("llvm_ad_rgb")
    return fitting.make_grid(*SMALL_GRID)


@pytest.mark.parametrize("constraint", ["box", "energy"])
def test_quadratic_programme_matches_brute_force(constraint):
    rng = np.random.default_rng(3)
    vertices = polygon(constraint)
    # A fine grid of the allowed region is the oracle.
    t = np.linspace(0.0, 1.0, 201)
    points = np.array([(x, y) for x, y in itertools.product(t, t) if constraint == "box" or x + y <= 1.0 + 1e-12])
    for _ in range(20):
        a = rng.normal(size=(2, 2))
        gram = a @ a.T + 1e-3 * np.eye(2)
        rhs = rng.normal(size=2)
        x, q = minimise_quadratic(gram[None], rhs[None], vertices)
        brute = np.einsum("ni,ij,nj->n", points, gram, points) - 2.0 * points @ rhs
        assert q[0] <= brute.min() + 1e-12
        assert q[0] == pytest.approx(x[0] @ gram @ x[0] - 2.0 * rhs @ x[0])
        assert np.all(x[0] >= -1e-12) and (x[0].max() <= 1.0 + 1e-12 if constraint == "box" else x[0].sum() <= 1.0 + 1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("lobe", ["blinn", "phong"])
def test_sums_give_the_plugins_squared_error(grid, lobe):
    """Ngan's E^2 from the sums (quadratic in k) equals the one the plugin's eval gives."""
    target = bsdf_spec.load_bsdf("roughconductor:alpha=0.2,material=Cu")
    target_eval = eval_cosine(target, grid.wi, grid.wo)
    problem = SeparableFit(target_eval, grid, lobe)
    for kd, ks, n in [((0.2, 0.1, 0.05), (0.9, 0.6, 0.5), 37.0), ((0.0, 0.5, 1.0), (1.0, 0.0, 0.3), 3.5)]:
        ds, ss, st = problem.lobe_sums([n])
        kd_, ks_ = np.array(kd), np.array(ks)
        from_sums = np.mean(kd_ ** 2 * problem.dd + 2 * kd_ * ks_ * ds[0] + ks_ ** 2 * ss[0]
                            - 2 * kd_ * problem.dt - 2 * ks_ * st[0] + problem.tt)
        params = fitting.PhongParams(kd, ks, n, lobe)
        plugin = float(fitting.squared_error(eval_cosine(fitting.load_phong(params), grid.wi, grid.wo),
                                             target_eval, grid)[0])
        assert from_sums == pytest.approx(plugin, rel=1e-4)


@pytest.mark.slow
@pytest.mark.parametrize("lobe", ["blinn", "phong"])
def test_separable_fit_recovers_a_phong_target(grid, lobe):
    truth = fitting.PhongParams((0.3, 0.2, 0.1), (0.4, 0.5, 0.3), 40.0, lobe)
    fit = fitting.fit_phong(fitting.load_phong(truth), lobe, SEPARABLE, grid)
    assert fit.relative_error < 2e-3
    assert fit.params.exponent == pytest.approx(40.0, rel=0.01)
    np.testing.assert_allclose(fit.params.diffuse, truth.diffuse, atol=3e-3)
    np.testing.assert_allclose(fit.params.specular, truth.specular, atol=3e-3)


@pytest.mark.slow
def test_variants_order_and_energy_constraint(grid):
    """More freedom never fits worse; the energy-conserving fit conserves energy; and the
    separable fit is at least as good as Adam's and as the analytic mapping on the same grid."""
    target = bsdf_spec.load_bsdf("roughconductor:alpha=0.2")
    fits = fit_phong_variants(target, "blinn", SEPARABLE, grid)
    assert fits["free"].relative_error <= fits["fit"].relative_error + 1e-5
    assert fits["fit"].relative_error <= fits["energy"].relative_error + 1e-5
    energy = fits["energy"].params
    assert np.max(np.add(energy.diffuse, energy.specular)) <= 1.0 + 1e-6 and energy.conserves_energy
    # The conductor's free fit wants k_d + k_s above 1 (the 1.2-1.4): the constraint binds.
    assert np.max(np.add(fits["fit"].params.diffuse, fits["fit"].params.specular)) > 1.05
    assert fits["energy"].relative_error > fits["fit"].relative_error
    adam = fitting.fit_phong(target, "blinn", fitting.FitSettings(iterations=60, restarts=2, grid=SMALL_GRID), grid)
    assert fits["fit"].relative_error <= adam.relative_error + 1e-4
    assert fits["fit"].relative_error <= fitting.analytic_comparison(target, "blinn", grid).relative_error


def test_energy_conserving_needs_the_separable_method():
    with pytest.raises(UserError, match="energy-conserving"):
        fitting.FitSettings(energy_conserving=True).validate()
    with pytest.raises(UserError, match="'method'"):
        fitting.FitSettings(method="newton").validate()
