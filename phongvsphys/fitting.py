"""Fitting the ``phong`` BSDF to physically based BSDFs: in BRDF space and in image space.

**BRDF-space fit.** The parameters of the ``phong`` plugin (``k_d`` and ``k_s`` per RGB
channel, exponent ``n``; one lobe, energy-normalised) minimise the cosine-weighted L2 of
Ngan, Matusik and Durand 2005 ("Experimental analysis of BRDF models", EGSR), with
grazing angles above 80 degrees left out::

    E(model, ref) = sqrt( int int sum_c [ (f_model - f_ref) cos(theta_l) ]^2 dw_l dw_v / 3 )

``theta_l`` is the angle of the *light* direction, which is Mitsuba's ``wo`` in radiance
transport, so that ``f cos(theta_l)`` is exactly what ``bsdf.eval`` returns: the metric is
the L2 distance between the two BSDFs' ``eval``. The integral over the two hemispheres is a
midpoint sum over (theta_v, theta_l, phi_l); it carries the ``sin(theta_v) sin(theta_l)``
solid-angle factors of Ngan's formula, and the azimuth of the view direction is fixed at 0
(the BSDFs compared here are isotropic, so it only contributes a factor 2 pi). The
optimiser minimises ``E^2 / E(0, ref)^2`` with Dr.Jit's AD through the plugin's ``eval``
and ``mi.ad.Adam``, ``n`` in log space, ``0 <= k <= 1`` by projection, from a few starts.

**Image-space fit.** :func:`image_space_fit` renders one small scene with the target BSDF
(reference) and with the ``phong`` plugin, and fits the Phong parameters by differentiable
rendering (``mi.render`` with the ``prb`` integrator) to the reference image.

The analytic mapping of :mod:`phongvsphys.mapping` is evaluated with the same metric
(:func:`analytic_comparison`), and :func:`residual_map` says where on the hemisphere the
residual of a fit lies.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import drjit as dr
import mitsuba as mi
import numpy as np

from . import mapping, model
from .analysis import eval_cosine, spherical_direction, to_numpy_rgb
from .errors import UserError

#: Ngan et al. leave out directions more grazing than this.
MAX_THETA_DEG = 80.0


# --------------------------------------------------------------------------------------
# The hemisphere grid and the metric
# --------------------------------------------------------------------------------------

@dataclass
class FitGrid:
    """Midpoint grid over (theta_v, theta_l, phi_l) with the Ngan et al. solid-angle weights.

    ``wi``/``wo``: ``mi.Vector3f`` view and light directions (Mitsuba's ``si.wi`` and ``wo``).
    ``weight``: ``sin(theta_v) sin(theta_l) dtheta_v dtheta_l dphi_l`` times 2 (phi_l is
    sampled over [0, pi]; isotropic BSDFs are even in it) times 2 pi (the view azimuth).
    ``theta_v``, ``theta_l``, ``phi_l``: the same grid as NumPy arrays (radians).
    """

    wi: object
    wo: object
    weight: object
    theta_v: np.ndarray
    theta_l: np.ndarray
    phi_l: np.ndarray

    @property
    def size(self) -> int:
        """Number of (view, light) pairs."""
        return int(self.theta_v.size)


#: Largest fit grid accepted (direction pairs); the default 30x60x120 has 216,000.
MAX_GRID_POINTS = 20_000_000


def make_grid(n_theta_v: int = 30, n_theta_l: int = 60, n_phi_l: int = 120,
              max_theta_deg: float = MAX_THETA_DEG) -> FitGrid:
    """The fit grid: ``n_theta_v`` x ``n_theta_l`` x ``n_phi_l`` midpoints, polar angles up to ``max_theta_deg``."""
    for name, value in (("n_theta_v", n_theta_v), ("n_theta_l", n_theta_l), ("n_phi_l", n_phi_l)):
        if int(value) < 1:
            raise UserError(f"fit grid: '{name}' must be >= 1, got {value}")
    points = int(n_theta_v) * int(n_theta_l) * int(n_phi_l)
    if points > MAX_GRID_POINTS:
        raise UserError(f"fit grid: {n_theta_v}x{n_theta_l}x{n_phi_l} = {points} direction pairs is more "
                        f"than {MAX_GRID_POINTS} (the memory of a fit grows with it)")
    if not 0.0 < max_theta_deg <= 90.0:
        raise UserError(f"fit grid: 'max_theta_deg' must be in (0, 90], got {max_theta_deg}")
    t_max = math.radians(max_theta_deg)
    d_v, d_l, d_p = t_max / n_theta_v, t_max / n_theta_l, math.pi / n_phi_l
    theta_v = (np.arange(n_theta_v) + 0.5) * d_v
    theta_l = (np.arange(n_theta_l) + 0.5) * d_l
    phi_l = (np.arange(n_phi_l) + 0.5) * d_p
    tv, tl, pl = (a.ravel() for a in np.meshgrid(theta_v, theta_l, phi_l, indexing="ij"))
    weight = np.sin(tv) * np.sin(tl) * d_v * d_l * d_p * 2.0 * (2.0 * math.pi)
    f32 = lambda a: mi.Float(np.ascontiguousarray(a, dtype=np.float32))  # noqa: E731
    wi = spherical_direction(f32(tv), mi.Float(0.0))
    wo = spherical_direction(f32(tl), f32(pl))
    return FitGrid(wi, wo, f32(weight), tv, tl, pl)


def _squared_error(eval_model, eval_ref, grid: FitGrid):
    """``sum w sum_c (eval_model - eval_ref)^2 / 3`` on ``grid`` (a Dr.Jit Float of width 1)."""
    diff = eval_model - eval_ref
    return dr.sum(grid.weight * dr.sum(diff * diff) / 3.0)


def ngan_error(bsdf_model, bsdf_ref, grid: FitGrid) -> float:
    """Ngan et al.'s cosine-weighted L2 distance ``E`` between two BSDFs (see the module docstring)."""
    sq = _squared_error(eval_cosine(bsdf_model, grid.wi, grid.wo), eval_cosine(bsdf_ref, grid.wi, grid.wo), grid)
    return math.sqrt(max(float(sq[0]), 0.0))


def ngan_norm(bsdf_ref, grid: FitGrid) -> float:
    """``E(0, ref)``: the metric's size of the reference itself (the denominator of relative errors)."""
    value = eval_cosine(bsdf_ref, grid.wi, grid.wo)
    return math.sqrt(max(float(_squared_error(value, dr.zeros(type(value), dr.width(value)), grid)[0]), 0.0))


# --------------------------------------------------------------------------------------
# Phong parameters
# --------------------------------------------------------------------------------------

@dataclass
class PhongParams:
    """Phong parameters: RGB ``diffuse`` (k_d) and ``specular`` (k_s), ``exponent`` n, ``lobe``."""

    diffuse: tuple[float, float, float]
    specular: tuple[float, float, float]
    exponent: float
    lobe: str

    def plugin_dict(self) -> dict:
        """A ``mi.load_dict`` dictionary of the normalised ``phong`` plugin with these values.

        ``ensure_energy_conservation`` is off so that the fitted values are used as they are
        (a fit may prefer ``k_d + k_s > 1``; see :attr:`conserves_energy`).
        """
        return {"type": "phong", "lobe": self.lobe, "normalized": True, "ensure_energy_conservation": False,
                "exponent": float(self.exponent),
                "diffuse_reflectance": {"type": "rgb", "value": [float(v) for v in self.diffuse]},
                "specular_reflectance": {"type": "rgb", "value": [float(v) for v in self.specular]}}

    @property
    def conserves_energy(self) -> bool:
        """Whether ``k_d + k_s <= 1`` in every channel (the normalised lobes then conserve energy)."""
        return bool(np.max(np.add(self.diffuse, self.specular)) <= 1.0 + 1e-6)

    def to_xml(self, bsdf_id: str = "") -> str:
        """A Mitsuba XML ``<bsdf type="phong">`` snippet with these parameters."""
        rgb = lambda v: ", ".join(f"{x:.6g}" for x in v)  # noqa: E731
        ident = f' id="{bsdf_id}"' if bsdf_id else ""
        energy = "true" if self.conserves_energy else "false"
        lines = [f'<bsdf type="phong"{ident}>',
                 f'    <string name="lobe" value="{self.lobe}"/>',
                 f'    <float name="exponent" value="{self.exponent:.6g}"/>',
                 f'    <rgb name="diffuse_reflectance" value="{rgb(self.diffuse)}"/>',
                 f'    <rgb name="specular_reflectance" value="{rgb(self.specular)}"/>',
                 '    <boolean name="normalized" value="true"/>']
        if not self.conserves_energy:
            lines.append("    <!-- k_d + k_s > 1 in some channel: keep the fitted values as they are -->")
        lines.append(f'    <boolean name="ensure_energy_conservation" value="{energy}"/>')
        lines.append("</bsdf>")
        return "\n".join(lines) + "\n"

    def as_dict(self) -> dict:
        """JSON-ready."""
        return {"lobe": self.lobe, "diffuse": list(map(float, self.diffuse)),
                "specular": list(map(float, self.specular)), "exponent": float(self.exponent)}


def load_phong(params: PhongParams):
    """The ``phong`` BSDF (active variant) with ``params``.

    Mitsuba's ``rgb`` reflectance texture refuses values above 1 at load time, so such
    values (possible with ``FitSettings.max_reflectance`` above 1) are loaded clipped and
    then set through ``mi.traverse``, which does not check them.
    """
    bsdf = mi.load_dict(_clipped(params).plugin_dict())
    if max(max(params.diffuse), max(params.specular)) > 1.0:
        values = mi.traverse(bsdf)
        values["diffuse_reflectance.value"] = mi.Color3f(*params.diffuse)
        values["specular_reflectance.value"] = mi.Color3f(*params.specular)
        values.update()
    return bsdf


def _clipped(params: PhongParams) -> PhongParams:
    clip = lambda v: tuple(min(float(x), 1.0) for x in v)  # noqa: E731
    return PhongParams(clip(params.diffuse), clip(params.specular), params.exponent, params.lobe)


# --------------------------------------------------------------------------------------
# BRDF-space fit
# --------------------------------------------------------------------------------------

@dataclass
class FitSettings:
    """Settings of :func:`fit_phong`.

    ``iterations`` Adam steps per start; ``restarts`` number of starts (the first three
    are the analytic mapping and its exponent times 4 and divided by 4, further ones are
    random from ``seed``); ``learning_rate`` of ``k`` and ``log n`` at the start, decayed
    geometrically to ``final_lr_fraction`` of it; ``grid`` (n_theta_v, n_theta_l, n_phi_l);
    ``max_reflectance``: ``k_d`` and ``k_s`` are projected onto ``[0, max_reflectance]``
    after each step. 1 is the plugin's domain (Mitsuba's ``rgb`` reflectances must be <= 1);
    a larger value shows what an unconstrained fit would want.
    """

    iterations: int = 200
    restarts: int = 3
    learning_rate: float = 0.05
    final_lr_fraction: float = 0.1
    seed: int = 0
    grid: tuple[int, int, int] = (30, 60, 120)
    max_reflectance: float = 1.0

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
        return {**self.params.as_dict(), "error": self.error, "relative_error": self.relative_error,
                "reference_norm": self.reference_norm, "starts": self.starts, "seconds": self.seconds,
                "final_loss": float(self.loss_history[-1]) if len(self.loss_history) else None}


def initial_guesses(target_bsdf, lobe: str, count: int, seed: int) -> list[PhongParams]:
    """Starting points of a fit: the analytic mapping, its exponent x4 and /4, then random ones.

    Parameters: ``target_bsdf`` the target (its mapping gives the first guess; a target the
    mapping does not know starts from k_d = k_s = 0.3, n = 20); ``lobe``; ``count``; ``seed``
    of the NumPy generator used for the random guesses (log-uniform n in [1, 10^4]).
    """
    try:
        eq = mapping.phong_equivalent(target_bsdf, lobe=lobe)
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
    opt = mi.ad.Adam(lr=settings.learning_rate)
    opt["diffuse"] = mi.Color3f(*start.diffuse)
    opt["specular"] = mi.Color3f(*start.specular)
    opt["log_exponent"] = mi.Float(math.log(start.exponent))
    inv_norm = 1.0 / max(norm_sq, 1e-30)
    history = np.empty(settings.iterations)
    decay = settings.final_lr_fraction ** (1.0 / max(settings.iterations - 1, 1))
    for it in range(settings.iterations):
        opt.set_learning_rate(settings.learning_rate * decay ** it)
        params["diffuse_reflectance.value"] = opt["diffuse"]
        params["specular_reflectance.value"] = opt["specular"]
        params["exponent.value"] = dr.exp(opt["log_exponent"])
        params.update()
        loss = _squared_error(eval_cosine(bsdf, grid.wi, grid.wo), target_eval, grid) * inv_norm
        dr.backward(loss)
        history[it] = float(loss[0])
        if it == 0 or history[it] < best_loss:
            # Adam takes steps of about the learning rate even at the optimum: keep the best iterate.
            best_loss, best = history[it], _current(opt, start.lobe)
        opt.step()
        # Projection onto 0 <= k <= max_reflectance (Adam's state is kept: same shape).
        opt["diffuse"] = dr.clip(opt["diffuse"], 0.0, settings.max_reflectance)
        opt["specular"] = dr.clip(opt["specular"], 0.0, settings.max_reflectance)
        opt["log_exponent"] = dr.clip(opt["log_exponent"], 0.0, math.log(1e5))
    return best, _current(opt, start.lobe), history


def _current(opt, lobe: str) -> PhongParams:
    """The optimiser's current values as :class:`PhongParams`."""
    return PhongParams(tuple(float(v) for v in np.asarray(opt["diffuse"]).ravel()),
                       tuple(float(v) for v in np.asarray(opt["specular"]).ravel()),
                       float(np.exp(np.asarray(opt["log_exponent"]).ravel()[0])), lobe)


def fit_phong(target_bsdf, lobe: str = "blinn", settings: FitSettings | None = None,
              grid: FitGrid | None = None, starts: list[PhongParams] | None = None) -> PhongFit:
    """Fit the normalised ``phong`` plugin with ``lobe`` to ``target_bsdf`` (see the module docstring).

    Parameters: ``target_bsdf`` a loaded ``mi.BSDF``; ``lobe`` ``"blinn"`` or ``"phong"``;
    ``settings`` (:class:`FitSettings`); ``grid`` (default: from ``settings.grid``);
    ``starts`` explicit starting points (default: :func:`initial_guesses`, ``settings.restarts`` of them).
    Deterministic for fixed settings (the grid is fixed, random starts come from ``seed``).
    """
    if lobe not in model.LOBES:
        raise UserError(f"fit: 'lobe' must be one of {', '.join(model.LOBES)}, got {lobe!r}")
    settings = (settings or FitSettings()).validate()
    grid = grid or make_grid(*settings.grid)
    started = time.perf_counter()
    target_eval = eval_cosine(target_bsdf, grid.wi, grid.wo)
    dr.eval(target_eval)
    zero = dr.zeros(type(target_eval), dr.width(target_eval))
    norm_sq = float(_squared_error(target_eval, zero, grid)[0])
    if not norm_sq > 0.0:
        raise UserError("fit: the target BSDF is zero on the whole fit grid (nothing to fit)")
    best = None
    records = []
    if starts is None:
        starts_used = initial_guesses(target_bsdf, lobe, settings.restarts, settings.seed)
    else:
        starts_used = [PhongParams(p.diffuse, p.specular, max(float(p.exponent), 1.0), lobe) for p in starts]
    for guess in starts_used:
        best_seen, last, history = _optimise(target_eval, norm_sq, grid, guess, settings)
        # The history's losses precede each step: measure the last iterate too, keep the better.
        last_sq = float(_squared_error(eval_cosine(load_phong(last), grid.wi, grid.wo), target_eval, grid)[0])
        params, final_sq = (last, last_sq) if last_sq <= history.min() * norm_sq else \
            (best_seen, float(history.min()) * norm_sq)
        rel = math.sqrt(max(final_sq, 0.0) / norm_sq)
        records.append({"initial": guess.as_dict(), "final_relative_error": rel})
        if best is None or rel < best[0]:
            best = (rel, params, history, final_sq)
    rel, params, history, final_sq = best
    return PhongFit(params, math.sqrt(max(final_sq, 0.0)), rel, math.sqrt(norm_sq), history, records,
                    time.perf_counter() - started)


# --------------------------------------------------------------------------------------
# The analytic mapping, measured the same way
# --------------------------------------------------------------------------------------

@dataclass
class AnalyticComparison:
    """The analytic mapping's parameters and their error on the fit grid (``relative_error`` = E / E(0, ref))."""

    params: PhongParams
    error: float
    relative_error: float


def analytic_comparison(target_bsdf, lobe: str, grid: FitGrid) -> AnalyticComparison:
    """Evaluate :func:`phongvsphys.mapping.phong_equivalent` of ``target_bsdf`` with ``lobe`` on ``grid``."""
    eq = mapping.phong_equivalent(target_bsdf, lobe=lobe)
    params = PhongParams(eq.diffuse, eq.specular, float(eq.exponent), eq.lobe)
    err = ngan_error(load_phong(params), target_bsdf, grid)
    return AnalyticComparison(params, err, err / max(ngan_norm(target_bsdf, grid), 1e-30))


# --------------------------------------------------------------------------------------
# Where the residual lies
# --------------------------------------------------------------------------------------

@dataclass
class ResidualMap:
    """Distribution of a fit's squared residual over the half/difference angles and regions.

    ``share`` (D, H): fraction of ``sum w (d eval)^2`` in each (theta_d, theta_h) bin, with
    bin edges ``theta_h_edges``/``theta_d_edges`` in degrees. ``regions``: fractions in the
    specular peak (theta_h below twice the fitted lobe's half-width at half maximum), split
    into ``specular`` (theta_d <= 60 degrees) and ``specular_grazing`` (theta_d > 60: at the
    peak theta_d is the angle of incidence); ``grazing`` (off the peak, view or light beyond
    60 degrees) and ``off_specular`` (the rest). ``underestimated``: fraction of the residual where Phong is below the target.
    ``peak_half_width_deg``: the lobe half-width used, in theta_h.
    """

    theta_h_edges: np.ndarray
    theta_d_edges: np.ndarray
    share: np.ndarray
    regions: dict
    underestimated: float
    peak_half_width_deg: float


def lobe_half_width_deg(params: PhongParams) -> float:
    """Half-width at half maximum of the fitted lobe, as an angle between the half vector and N.

    ``cos^n a = 1/2`` gives ``a = acos(2^(-1/n))``; for the mirror lobe ``a`` is the angle
    from R, about twice the half-vector angle, so it is halved.
    """
    a = math.degrees(math.acos(2.0 ** (-1.0 / max(params.exponent, 1e-6))))
    return a if params.lobe == "blinn" else 0.5 * a


def residual_map(target_bsdf, params: PhongParams, grid: FitGrid, bins: int = 18,
                 grazing_deg: float = 60.0) -> ResidualMap:
    """Where the residual of Phong ``params`` against ``target_bsdf`` lies on ``grid``.

    Parameters: ``bins`` per axis of the (theta_h, theta_d) histogram (0..90 degrees);
    ``grazing_deg`` the polar angle beyond which a pair counts as grazing.
    """
    fit_eval = to_numpy_rgb(eval_cosine(load_phong(params), grid.wi, grid.wo))
    ref_eval = to_numpy_rgb(eval_cosine(target_bsdf, grid.wi, grid.wo))
    weight = np.asarray(grid.weight, dtype=np.float64)
    diff = fit_eval - ref_eval
    contribution = weight * np.mean(diff * diff, axis=1)
    total = max(float(contribution.sum()), 1e-300)
    wi = np.stack([np.asarray(c, dtype=np.float64) for c in (grid.wi.x, grid.wi.y, grid.wi.z)], axis=1)
    wo = np.stack([np.asarray(c, dtype=np.float64) for c in (grid.wo.x, grid.wo.y, grid.wo.z)], axis=1)
    h = wi + wo
    h /= np.linalg.norm(h, axis=1, keepdims=True)
    theta_h = np.degrees(np.arccos(np.clip(h[:, 2], -1.0, 1.0)))
    theta_d = np.degrees(np.arccos(np.clip(np.sum(wi * h, axis=1), -1.0, 1.0)))
    edges = np.linspace(0.0, 90.0, bins + 1)
    hist, _, _ = np.histogram2d(theta_d, theta_h, bins=(edges, edges), weights=contribution)
    half = lobe_half_width_deg(params)
    peak = theta_h < 2.0 * half
    peak_grazing = peak & (theta_d > grazing_deg)
    grazing = ~peak & (np.maximum(grid.theta_v, grid.theta_l) > math.radians(grazing_deg))
    off = ~peak & ~grazing
    regions = {name: float(contribution[mask].sum() / total)
               for name, mask in (("specular", peak & ~peak_grazing), ("specular_grazing", peak_grazing),
                                  ("grazing", grazing), ("off_specular", off))}
    under = float(contribution[np.mean(diff, axis=1) < 0.0].sum() / total)
    return ResidualMap(edges, edges, hist / total, regions, under, half)


# --------------------------------------------------------------------------------------
# Image-space fit by differentiable rendering
# --------------------------------------------------------------------------------------

@dataclass
class ImageFitSettings:
    """Settings of :func:`image_space_fit`: image ``resolution``, ``spp`` per iteration,
    ``reference_spp``, ``iterations``, ``learning_rate``, ``seed``."""

    resolution: int = 64
    spp: int = 16
    reference_spp: int = 512
    iterations: int = 150
    learning_rate: float = 0.03
    seed: int = 0


@dataclass
class ImageFit:
    """The result of :func:`image_space_fit`.

    ``params``: fitted Phong parameters. ``reference``/``fitted``/``brdf_fit_image``: renders
    (H, W, 3) of the target, of the image-space fit and (if given) of the BRDF-space fit's
    parameters, all at ``reference_spp``. ``relative_rmse``: ``sqrt(mean (a-b)^2 / mean b^2)``
    against the reference; ``flip``: mean HDR FLIP. ``loss_history``: per iteration.
    ``noise_floor_relative_rmse``: the same measure between two renders of the *target*
    with different seeds (the part of any image error that is Monte Carlo noise).
    """

    params: PhongParams
    reference: np.ndarray
    fitted: np.ndarray
    loss_history: np.ndarray
    relative_rmse: float
    flip: float
    brdf_fit_params: PhongParams | None = None
    brdf_fit_image: np.ndarray | None = None
    brdf_fit_relative_rmse: float | None = None
    brdf_fit_flip: float | None = None
    noise_floor_relative_rmse: float = 0.0
    seconds: float = 0.0

    def as_dict(self) -> dict:
        """JSON-ready (without images)."""
        out = {"params": self.params.as_dict(), "relative_rmse": self.relative_rmse, "flip": self.flip,
               "seconds": self.seconds, "final_loss": float(self.loss_history[-1]),
               "noise_floor_relative_rmse": self.noise_floor_relative_rmse}
        if self.brdf_fit_params is not None:
            out.update({"brdf_fit_params": self.brdf_fit_params.as_dict(),
                        "brdf_fit_relative_rmse": self.brdf_fit_relative_rmse,
                        "brdf_fit_flip": self.brdf_fit_flip})
        return out


def image_fit_scene(bsdf_dict: dict, resolution: int, integrator: str = "prb") -> dict:
    """The image-fit scene: a unit sphere seen from the front, a directional key light and a dim
    constant environment, so that the highlight, the diffuse falloff and grazing views all show.

    Parameters: ``bsdf_dict`` the sphere's BSDF (a ``mi.load_dict`` dictionary);
    ``resolution`` pixels per side; ``integrator`` plugin name (``prb`` for the fit).
    """
    return {
        "type": "scene",
        "integrator": {"type": integrator, "max_depth": 2},
        "sensor": {"type": "perspective", "fov": 30.0,
                   "to_world": mi.ScalarTransform4f().look_at(origin=[0, 0, 4.2], target=[0, 0, 0], up=[0, 1, 0]),
                   "film": {"type": "hdrfilm", "width": int(resolution), "height": int(resolution),
                            "rfilter": {"type": "box"}, "pixel_format": "rgb"},
                   "sampler": {"type": "independent"}},
        "sphere": {"type": "sphere", "radius": 1.0, "bsdf": bsdf_dict},
        "sun": {"type": "directional", "direction": [-0.5, -0.6, -1.0], "irradiance": {"type": "rgb", "value": 3.0}},
        "sky": {"type": "constant", "radiance": {"type": "rgb", "value": 0.15}},
    }


def _render(scene, spp: int, seed: int, params=None) -> np.ndarray:
    image = mi.render(scene, params, spp=int(spp), seed=int(seed))
    return np.asarray(image, dtype=np.float64)


def _image_errors(image: np.ndarray, reference: np.ndarray) -> tuple[float, float]:
    import flip_evaluator

    rel = math.sqrt(float(np.mean((image - reference) ** 2)) / max(float(np.mean(reference ** 2)), 1e-30))
    _, flip, _ = flip_evaluator.evaluate(np.ascontiguousarray(reference, dtype=np.float32),
                                         np.ascontiguousarray(np.maximum(image, 0.0), dtype=np.float32), "HDR")
    return rel, float(flip)


def image_space_fit(target_dict: dict, start: PhongParams, settings: ImageFitSettings | None = None,
                    brdf_fit_params: PhongParams | None = None) -> ImageFit:
    """Fit ``phong`` to the render of ``target_dict`` by differentiable rendering.

    Parameters: ``target_dict`` the target BSDF as a ``mi.load_dict`` dictionary; ``start``
    the initial Phong parameters (its ``lobe`` is kept); ``settings``; ``brdf_fit_params``
    optional parameters from the BRDF-space fit, rendered and scored the same way for
    comparison. The loss is the relative mean squared difference to a reference rendered
    at ``reference_spp``; each iteration renders with a new seed (``prb``, ``spp``).
    """
    s = settings or ImageFitSettings()
    started = time.perf_counter()
    ref_scene = mi.load_dict(image_fit_scene(target_dict, s.resolution, "path"))
    reference = _render(ref_scene, s.reference_spp, s.seed + 1_000_003)
    ref_tensor = mi.TensorXf(np.ascontiguousarray(reference, dtype=np.float32))
    ref_power = float(np.mean(reference ** 2))

    scene = mi.load_dict(image_fit_scene(start.plugin_dict(), s.resolution, "prb"))
    params = mi.traverse(scene)
    prefix = "sphere.bsdf."
    opt = mi.ad.Adam(lr=s.learning_rate)
    opt["diffuse"] = mi.Color3f(*start.diffuse)
    opt["specular"] = mi.Color3f(*start.specular)
    opt["log_exponent"] = mi.Float(math.log(max(start.exponent, 1.0)))
    history = np.empty(s.iterations)
    for it in range(s.iterations):
        params[prefix + "diffuse_reflectance.value"] = opt["diffuse"]
        params[prefix + "specular_reflectance.value"] = opt["specular"]
        params[prefix + "exponent.value"] = dr.exp(opt["log_exponent"])
        params.update()
        image = mi.render(scene, params, spp=s.spp, seed=s.seed + it)
        loss = dr.mean(dr.square(image - ref_tensor), axis=None) / ref_power
        dr.backward(loss)
        history[it] = float(np.asarray(loss).ravel()[0])
        opt.step()
        opt["diffuse"] = dr.clip(opt["diffuse"], 0.0, 1.0)
        opt["specular"] = dr.clip(opt["specular"], 0.0, 1.0)
        opt["log_exponent"] = dr.clip(opt["log_exponent"], 0.0, math.log(1e5))
    fitted = PhongParams(tuple(float(v) for v in np.asarray(opt["diffuse"]).ravel()),
                         tuple(float(v) for v in np.asarray(opt["specular"]).ravel()),
                         float(np.exp(np.asarray(opt["log_exponent"]).ravel()[0])), start.lobe)

    def final_render(p: PhongParams) -> np.ndarray:
        return _render(mi.load_dict(image_fit_scene(p.plugin_dict(), s.resolution, "path")),
                       s.reference_spp, s.seed + 2_000_003)

    fitted_image = final_render(fitted)
    rel, flip = _image_errors(fitted_image, reference)
    result = ImageFit(fitted, reference, fitted_image, history, rel, flip)
    rerender = _render(ref_scene, s.reference_spp, s.seed + 2_000_003)
    result.noise_floor_relative_rmse = _image_errors(rerender, reference)[0]
    if brdf_fit_params is not None:
        brdf_image = final_render(brdf_fit_params)
        result.brdf_fit_params = brdf_fit_params
        result.brdf_fit_image = brdf_image
        result.brdf_fit_relative_rmse, result.brdf_fit_flip = _image_errors(brdf_image, reference)
    result.seconds = time.perf_counter() - started
    return result
