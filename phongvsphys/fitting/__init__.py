"""Fitting the ``phong`` BSDF to physically based BSDFs: in BRDF space and in image space.

- :mod:`.metric`: Ngan et al. 2005's cosine-weighted L2 and the hemisphere grid it is summed on.
- :mod:`.params`: :class:`PhongParams`, the ``phong`` plugin built from them, the optimiser state.
- :mod:`.brdf_fit`: :func:`fit_phong` (BRDF space, Adam through the plugin's ``eval``) and
  :func:`analytic_comparison` (the mapping of :mod:`phongvsphys.mapping`, same metric).
- :mod:`.residual`: :func:`residual_map`, where on the hemisphere a fit's residual lies.
- :mod:`.image_fit`: :func:`image_space_fit`, by differentiable rendering.

The names below are re-exported so that ``from phongvsphys import fitting; fitting.fit_phong(...)``
works as before the split. They are imported on first use (PEP 562), so that importing
:mod:`.table` (the CLI's ``fit`` command does) does not import drjit and mitsuba.
"""

__all__ = ["AnalyticComparison", "FitGrid", "FitSettings", "ImageFit", "ImageFitSettings", "MAX_GRID_POINTS",
           "MAX_THETA_DEG", "PhongFit", "PhongParams", "ResidualMap", "analytic_comparison", "fit_phong",
           "image_fit_scene", "image_space_fit", "initial_guesses", "lobe_half_width_deg", "load_phong",
           "make_grid", "ngan_error", "ngan_norm", "residual_map", "squared_error"]


#: The module of each re-exported name.
_HOMES = {**dict.fromkeys(("AnalyticComparison", "FitSettings", "PhongFit", "analytic_comparison", "fit_phong",
                           "initial_guesses"), "brdf_fit"),
          **dict.fromkeys(("ImageFit", "ImageFitSettings", "image_fit_scene", "image_space_fit"), "image_fit"),
          **dict.fromkeys(("MAX_GRID_POINTS", "MAX_THETA_DEG", "FitGrid", "make_grid", "ngan_error", "ngan_norm",
                           "squared_error"), "metric"),
          **dict.fromkeys(("PhongParams", "load_phong"), "params"),
          **dict.fromkeys(("ResidualMap", "lobe_half_width_deg", "residual_map"), "residual")}


def __getattr__(name):
    """The re-exported ``name`` from its module (imported now, on first use)."""
    home = _HOMES.get(name)
    if home is None:
        raise AttributeError(f"module 'phongvsphys.fitting' has no attribute {name!r}")
    # Plain import statements (not importlib): the fit cache's source hash reads them.
    from . import brdf_fit, image_fit, metric, params, residual

    modules = {"brdf_fit": brdf_fit, "image_fit": image_fit, "metric": metric, "params": params,
               "residual": residual}
    return getattr(modules[home], name)
