"""The analysis figures that the report shows fit its page: at the page's width (a 1024 px
projector leaves about 990 px) none is taller than most of a 900 px screen, whatever the
number of BSDFs. Synthetic analyses (the figures' shapes, not their physics, are checked)."""

from types import SimpleNamespace

import mitsuba as mi
import numpy as np
import pytest

from phongvsphys import plots

PAGE_WIDTH, SCREEN_HEIGHT = 990, 900


def analyses(count: int):
    """``count`` stand-ins of BSDFAnalysis with what the sphere, reciprocity and slice figures read."""
    rng = np.random.default_rng(0)
    out = []
    for k in range(count):
        sphere = SimpleNamespace(directional=rng.random((16, 16, 3)), environment=rng.random((16, 16, 3)),
                                 light_dir=(0.41, 0.41, 0.82))
        reciprocity = SimpleNamespace(theta_i_deg=np.array([15.0, 45.0, 75.0]), phi_o_deg=np.arange(0, 360, 30.0),
                                      theta_o_deg=np.arange(0, 90, 15.0), relative_error=rng.random((3, 6, 12)) * 1e-6,
                                      max_error=1e-6)
        slice_ = SimpleNamespace(brdf=rng.random((9, 9, 3)) + 0.1, phi_d_deg=90.0)
        out.append(SimpleNamespace(label=f"roughconductor(distribution=ggx,alpha=0.{k + 1},material=Au)",
                                   sphere=sphere, reciprocity=reciprocity, slice=slice_))
    return out


@pytest.mark.slow
@pytest.mark.parametrize("draw", [plots.plot_spheres, plots.plot_reciprocity, plots.plot_slices])
def test_a_figure_of_six_bsdfs_fits_the_page(tmp_path, draw):
    png = draw(analyses(6), tmp_path / "figure")[0]
    bitmap = mi.Bitmap(str(png))
    width, height = bitmap.width(), bitmap.height()
    shown = height * min(1.0, PAGE_WIDTH / width)  # the page scales a figure down to its width
    assert shown <= 0.85 * SCREEN_HEIGHT, (draw.__name__, width, height)


def fit_inputs(count: int):
    """``count`` fit-table rows and residual maps of the shape ``fit --all`` draws from."""
    rng = np.random.default_rng(1)
    targets = [f"roughconductor(distribution=beckmann,alpha=0.{k + 1},material=Au)" for k in range(count)]
    rows = [{"target": t, "lobe": lobe, "fit_relative_error": 0.3 + 0.5 * rng.random(),
             "analytic_relative_error": 0.4 + 0.5 * rng.random()} for t in targets for lobe in ("blinn", "phong")]
    maps = [(f"{t} [blinn]", SimpleNamespace(share=rng.random((9, 9)), theta_h_edges=np.linspace(0, 90, 10),
                                             theta_d_edges=np.linspace(0, 90, 10))) for t in targets]
    return rows, maps


@pytest.mark.slow
@pytest.mark.parametrize("which", ["error_bars", "residual_maps"])
def test_the_fit_figures_of_fifteen_targets_fit_the_page(tmp_path, which):
    rows, maps = fit_inputs(15)
    png = (plots.plot_error_bars(rows, tmp_path / "f") if which == "error_bars"
           else plots.plot_residual_maps(maps, tmp_path / "f"))[0]
    bitmap = mi.Bitmap(str(png))
    shown = bitmap.height() * min(1.0, PAGE_WIDTH / bitmap.width())
    assert shown <= 0.85 * SCREEN_HEIGHT, (which, bitmap.width(), bitmap.height())
