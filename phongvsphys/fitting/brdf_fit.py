"""The BRDF-space fit of the normalised ``phong`` plugin to a target BSDF, and the analytic
mapping measured the same way.

The parameters (``k_d`` and ``k_s`` per RGB channel, exponent ``n``; one lobe) minimise
``E^2 / E(0, ref)^2`` of :mod:`.metric` (Ngan et al. 2005), by one of two methods
(:attr:`FitSettings.method`):

- ``"separable"``: variable projection (:mod:`.separable`): for each exponent tried, the
  exact best ``k`` (the error is quadratic in them), over ``log n`` a scan and zooms. It
  also fits under ``k_d + k_s <= 1`` per channel (:attr:`FitSettings.energy_conserving`).
- ``"adam"``: Dr.Jit's AD through the plugin's ``eval`` and ``mi.ad.Adam``, ``n`` in log
  space, ``0 <= k <= k_max`` by projection, from a few starts; the best start is kept.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import drjit as dr
import mitsuba as mi
import numpy as np

from .. import model
from ..bsdf_reading import phong_equivalent
from ..brdf_eval import eval_cosine
from ..errors import UserError
from .metric import FitGrid, make_grid, ngan_error, ngan_norm, squared_error
from .params import PhongParams, apply_optimizer, current_params, load_phong, make_optimizer, project


#: The fit methods of :attr:`FitSettings.method`.
METHODS = ("adam", "separable")


@dataclass
class FitSettings:
    """Settings of :func:`fit_phong`.

    ``iterations`` Adam steps per start; ``restarts`` number of starts (the first three
    are the analytic mapping and its exponent times 4 and divided by 4, further ones are
    random from ``seed``); ``learning_rate`` of ``k`` and ``log n`` at the start, decayed
    geometrically to ``final_lr_fraction`` of it; ``grid`` (n_theta_v, n_theta_l, n_phi_l);
    ``max_reflectance``: ``k_d`` and ``k_s`` are projected onto ``[0, max_reflectance]``
    after each step. 1 is the plugin's domain (Mitsuba's ``rgb`` reflectances must be <= 1);
    a larger value shows what an unconstrained fit would want. ``method``: ``"adam"`` (the
    settings above apply) or ``"separable"`` (:mod:`.separable`; iterations, restarts,
    learning rate and seed do not apply). ``energy_conserving``: fit under ``k_d + k_s <= 1``
    per channel instead of the box (``"separable"`` only).
    """

    iterations: int = 200
    restarts: int = 3
    learning_rate: float = 0.05
    final_lr_fraction: float = 0.1
    seed: int = 0
    grid: tuple[int, int, int] = (30, 60, 120)
    max_reflectance: float = 1.0
    method: str = "adam"
    energy_conserving: bool = False

    def validate(self) -> "FitSettings":
        """Raise :class:`UserError` naming a bad setting."""
        if self.iterations < 1:
            raise UserError(f"fit: 'iterations' must be >= 1, got {self.iterations}")
        if self.restarts < 1:
            raise UserError(f"fit: 'restarts' must be >= 1, got {self.restarts}")
        if not self.learning_rate > 0.0:
            raise UserError(f"fit: 'learning_rate' must be > 0, got {self.learning_rate}")
        if not self.max_reflectance > 0.0:
            raise UserError(f"fit: 'max_reflectance' must be > 0, got {self.max_reflectance}")
        if not 0.0 < self.final_lr_fraction <= 1.0:
            raise UserError(f"fit: 'final_lr_fraction' must be in (0, 1], got {self.final_lr_fraction}")
        if self.method not in METHODS:
            raise UserError(f"fit: 'method' must be one of {', '.join(METHODS)}, got {self.method!r}")
        if self.energy_conserving and self.method != "separable":
            raise UserError("fit: the energy-conserving fit (k_d + k_s <= 1) needs method 'separable'")
        return self


@dataclass
class PhongFit:
    """The result of :func:`fit_phong`.

    ``params``: the best Phong parameters. ``error``: Ngan's ``E`` of the fit;
    ``relative_error``: ``E / E(0, ref)``. ``loss_history``: relative squared error per
    iteration of the best start. ``starts``: per start, the initial parameters and final
    relative error. ``seconds``: wall time of the whole fit.
    """

    params: PhongParams
    error: float
    relative_error: float
    reference_norm: float
    loss_history: np.ndarray
    starts: list[dict] = field(default_factory=list)
    seconds: float = 0.0

    def as_dict(self) -> dict:
        """JSON-ready (without the loss history)."""
        return {**self.params.summary(), "error": self.error, "relative_error": self.relative_error,
                "reference_norm": self.reference_norm, "starts": self.starts, "seconds": self.seconds,
                "final_loss": float(self.loss_history[-1]) if len(self.loss_history) else None}


def initial_guesses(target_bsdf, lobe: str, count: int, seed: int) -> list[PhongParams]:
    """Starting points of a fit: the analytic mapping, its exponent x4 and /4, then random ones.

    Parameters: ``target_bsdf`` the target (its mapping gives the first guess; a target the
    mapping does not know starts from k_d = k_s = 0.3, n = 20); ``lobe``; ``count``; ``seed``
    of the NumPy generator used for the random guesses (log-uniform n in [1, 10^4]).
    """
    try:
        eq = phong_equivalent(target_bsdf, lobe=lobe)
        base = PhongParams(eq.diffuse, eq.specular, max(float(eq.exponent), 1.0), lobe)
    except ValueError:
        base = PhongParams((0.3,) * 3, (0.3,) * 3, 20.0, lobe)
    # A zero k_s would make the exponent's gradient zero: start every lobe visible.
    spec = tuple(max(v, 0.05) for v in base.specular)
    guesses = [PhongParams(base.diffuse, spec, base.exponent, lobe),
               PhongParams(base.diffuse, spec, base.exponent * 4.0, lobe),
               PhongParams(base.diffuse, spec, max(base.exponent / 4.0, 1.0), lobe)]
    rng = np.random.default_rng(seed)
    while len(guesses) < count:
        guesses.append(PhongParams(tuple(float(v) for v in rng.uniform(0.0, 0.6, 3)),
                                   tuple(float(v) for v in rng.uniform(0.05, 1.0, 3)),
                                   float(10.0 ** rng.uniform(0.0, 4.0)), lobe))
    return guesses[:count]


def _optimise(target_eval, norm_sq: float, grid: FitGrid, start: PhongParams, settings: FitSettings):
    """One Adam run from ``start``; returns (best iterate, last iterate, loss history)."""
    bsdf = load_phong(start)
    params = mi.traverse(bsdf)
    opt = make_optimizer(start, settings.learning_rate)
    inv_norm = 1.0 / max(norm_sq, 1e-30)
    history = np.empty(settings.iterations)
    decay = settings.final_lr_fraction ** (1.0 / max(settings.iterations - 1, 1))
    for it in range(settings.iterations):
        opt.set_learning_rate(settings.learning_rate * decay ** it)
        apply_optimizer(opt, params)
        loss = squared_error(eval_cosine(bsdf, grid.wi, grid.wo), target_eval, grid) * inv_norm
        dr.backward(loss)
        history[it] = float(loss[0])
        if it == 0 or history[it] < best_loss:
            # Adam takes steps of about the learning rate even at the optimum: keep the best iterate.
            best_loss, best = history[it], current_params(opt, start.lobe)
        opt.step()
        project(opt, settings.max_reflectance)
    return best, current_params(opt, start.lobe), history


def fit_phong(target_bsdf, lobe: str = "blinn", settings: FitSettings | None = None,
              grid: FitGrid | None = None, starts: list[PhongParams] | None = None) -> PhongFit:
    """Fit the normalised ``phong`` plugin with ``lobe`` to ``target_bsdf`` (see the module docstring).

    Parameters: ``target_bsdf`` a loaded ``mi.BSDF``; ``lobe`` ``"blinn"`` or ``"phong"``;
    ``settings`` (:class:`FitSettings`); ``grid`` (default: from ``settings.grid``);
    ``starts`` explicit starting points of ``"adam"`` (default: :func:`initial_guesses`,
    ``settings.restarts`` of them; ``"separable"`` needs none).
    Deterministic for fixed settings (the grid is fixed, random starts come from ``seed``).
    """
    if lobe not in model.LOBES:
        raise UserError(f"fit: 'lobe' must be one of {', '.join(model.LOBES)}, got {lobe!r}")
    settings = (settings or FitSettings()).validate()
    grid = grid or make_grid(*settings.grid)
    started = time.perf_counter()
    target_eval, norm_sq = _target(target_bsdf, grid)
    if settings.method == "separable":
        return _fit_separable(target_eval, norm_sq, grid, lobe, settings, started)
    best = None
    records = []
    if starts is None:
        starts_used = initial_guesses(target_bsdf, lobe, settings.restarts, settings.seed)
    else:
        starts_used = [PhongParams(p.diffuse, p.specular, max(float(p.exponent), 1.0), lobe) for p in starts]
    for guess in starts_used:
        best_seen, last, history = _optimise(target_eval, norm_sq, grid, guess, settings)
        # The history's losses precede each step: measure the last iterate too, keep the better.
        last_sq = float(squared_error(eval_cosine(load_phong(last), grid.wi, grid.wo), target_eval, grid)[0])
        params, final_sq = (last, last_sq) if last_sq <= history.min() * norm_sq else \
            (best_seen, float(history.min()) * norm_sq)
        rel = math.sqrt(max(final_sq, 0.0) / norm_sq)
        records.append({"initial": guess.summary(), "final_relative_error": rel})
        if best is None or rel < best[0]:
            best = (rel, params, history, final_sq)
    rel, params, history, final_sq = best
    return PhongFit(params, math.sqrt(max(final_sq, 0.0)), rel, math.sqrt(norm_sq), history, records,
                    time.perf_counter() - started)


#: The fits :func:`fit_phong_variants` makes: the box ``[0, k_max]``, the energy-conserving
#: triangle ``k_d + k_s <= 1``, and the box ``[0, FREE_REFLECTANCE]`` (what a fit would want).
VARIANTS = ("fit", "energy", "free")
FREE_REFLECTANCE = 100.0


def _fit_separable(target_eval, norm_sq: float, grid: FitGrid, lobe: str, settings: FitSettings,
                   started: float, variants=None) -> PhongFit | dict:
    """:func:`fit_phong` by variable projection (:mod:`.separable`); the error reported is the
    plugin's own (its ``eval`` with the fitted values), as for ``"adam"``. ``loss_history``:
    the relative squared error after the scan and after the refinement. With ``variants``
    (names of :data:`VARIANTS`): a dict name -> :class:`PhongFit`, sharing the scan."""
    from .separable import SeparableFit, polygon, search

    regions = {"fit": polygon("energy" if settings.energy_conserving else "box", settings.max_reflectance),
               "energy": polygon("energy"), "free": polygon("box", FREE_REFLECTANCE)}
    names = ("fit",) if variants is None else tuple(variants)
    problem = SeparableFit(target_eval, grid, lobe)
    found = search(problem, {name: regions[name] for name in names})
    fits = {}
    for name in names:
        result = found[name]
        params = PhongParams(result["diffuse"], result["specular"], result["exponent"], lobe)
        final_sq = max(float(squared_error(eval_cosine(load_phong(params), grid.wi, grid.wo), target_eval,
                                           grid)[0]), 0.0)
        rel = math.sqrt(final_sq / norm_sq)
        record = {"method": "separable", "region": name, "exponents_tried": problem.evaluations,
                  "final_relative_error": rel}
        fits[name] = PhongFit(params, math.sqrt(final_sq), rel, math.sqrt(norm_sq), result["history"] / norm_sq,
                              [record], time.perf_counter() - started)
    return fits["fit"] if variants is None else fits


def fit_phong_variants(target_bsdf, lobe: str, settings: FitSettings, grid: FitGrid) -> dict:
    """The fits of :data:`VARIANTS` of ``target_bsdf`` with ``lobe`` (``settings.method``
    ``"separable"``), sharing their scan: name -> :class:`PhongFit`. ``"fit"`` is
    :func:`fit_phong`'s result with ``settings``."""
    settings = settings.validate()
    if settings.method != "separable":
        raise UserError("fit: fit_phong_variants needs method 'separable'")
    started = time.perf_counter()
    target_eval, norm_sq = _target(target_bsdf, grid)
    return _fit_separable(target_eval, norm_sq, grid, lobe, settings, started, VARIANTS)


def _target(target_bsdf, grid: FitGrid):
    """The target's ``eval`` on ``grid`` (evaluated) and its squared size ``E(0, ref)^2``."""
    target_eval = eval_cosine(target_bsdf, grid.wi, grid.wo)
    dr.eval(target_eval)
    zero = dr.zeros(type(target_eval), dr.width(target_eval))
    norm_sq = float(squared_error(target_eval, zero, grid)[0])
    if not norm_sq > 0.0:
        raise UserError("fit: the target BSDF is zero on the whole fit grid (nothing to fit)")
    return target_eval, norm_sq


@dataclass
class AnalyticComparison:
    """The analytic mapping's parameters and their error on the fit grid (``relative_error`` = E / E(0, ref))."""

    params: PhongParams
    error: float
    relative_error: float


def analytic_comparison(target_bsdf, lobe: str, grid: FitGrid) -> AnalyticComparison:
    """Evaluate :func:`phongvsphys.bsdf_reading.phong_equivalent` of ``target_bsdf`` with ``lobe`` on ``grid``."""
    eq = phong_equivalent(target_bsdf, lobe=lobe)
    params = PhongParams(eq.diffuse, eq.specular, float(eq.exponent), eq.lobe)
    err = ngan_error(load_phong(params), target_bsdf, grid)
    return AnalyticComparison(params, err, err / max(ngan_norm(target_bsdf, grid), 1e-30))
