"""The BRDF-space fit as a separable least-squares problem (variable projection).

The ``phong`` plugin's value is linear in its reflectances::

    eval(k_d, k_s, n) = k_d D + k_s S_n,   D = cos(theta_l) / pi,   S_n = lobe_n cos(theta_l)

(:class:`phongvsphys.model.PhongMixture`, the code the plugin evaluates), so for a fixed
exponent ``n`` Ngan et al.'s squared error ``E^2`` (:mod:`.metric`) is, per RGB channel, a
quadratic in ``(k_d, k_s)`` whose minimum over a convex polygon of allowed values is exact:
the unconstrained minimiser if it is allowed, else the best point of an edge. What is left
is a one-dimensional search over ``log n``: a log-uniform scan of ``[1, EXPONENT_MAX]``, then
parabolic interpolation around its best point. This is Golub and Pereyra's variable projection ("The
differentiation of pseudo-inverses and nonlinear least squares problems whose variables
separate", SIAM J. Numer. Anal. 10, 1973); it finds the global optimum in ``k`` for every
``n`` tried, where a gradient descent from a few starts may stop short of it.

The allowed reflectances (:data:`CONSTRAINTS`): ``"box"`` ``0 <= k_d, k_s <= k_max`` (the
plugin's domain for ``k_max = 1``), and ``"energy"`` ``k_d, k_s >= 0, k_d + k_s <= 1`` per
channel, which conserves energy (the normalised lobe reflects at most ``k_s``).
"""

from __future__ import annotations

import math

import mitsuba as mi
import numpy as np

from ..brdf_eval import to_numpy_rgb
from .. import model
from ..model.phong_bsdf import PhongMixture
from .metric import FitGrid
from .params import EXPONENT_MAX

#: The allowed reflectances of a fit: a box ``[0, k_max]^2`` or the energy-conserving triangle.
CONSTRAINTS = ("box", "energy")

#: Exponents of the scan (log-uniform in [1, EXPONENT_MAX]: about a factor 1.65 apart).
SCAN_POINTS = 24

#: Rounds of parabolic refinement after the scan, and how much closer each round's points lie:
#: the last round's points are 0.5 / 8^3, a 0.1% change of n, apart.
REFINEMENTS = 4
SHRINK = 8.0

#: Exponents summed in one NumPy block (bounds the memory: CHUNK x grid points floats).
CHUNK = 16


def polygon(constraint: str, max_reflectance: float = 1.0) -> np.ndarray:
    """The vertices ``(k_d, k_s)`` of the allowed region, counter-clockwise (shape (V, 2)).

    Parameters: ``constraint`` one of :data:`CONSTRAINTS`; ``max_reflectance`` ``k_max`` of the box.
    """
    if constraint == "box":
        k = float(max_reflectance)
        return np.array([[0.0, 0.0], [k, 0.0], [k, k], [0.0, k]])
    if constraint == "energy":
        return np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    raise ValueError(f"constraint must be one of {', '.join(CONSTRAINTS)}, got {constraint!r}")


def minimise_quadratic(gram, rhs, vertices):
    """The minimiser of ``q(x) = x.G.x - 2 b.x`` over a convex polygon, for many problems at once.

    Parameters: ``gram`` (..., 2, 2) symmetric positive semi-definite ``G``; ``rhs`` (..., 2)
    ``b``; ``vertices`` (V, 2) of the polygon. Returns ``(x, q(x))`` with shapes (..., 2) and
    (...). Exact: a convex quadratic's minimum over a polygon is its free minimum where that is
    inside, else on an edge, where it is the clamped minimum of a quadratic in one variable.
    """
    gram, rhs = np.asarray(gram, dtype=np.float64), np.asarray(rhs, dtype=np.float64)

    def value(x):
        return np.einsum("...i,...ij,...j->...", x, gram, x) - 2.0 * np.einsum("...i,...i->...", rhs, x)

    candidates = []
    det = gram[..., 0, 0] * gram[..., 1, 1] - gram[..., 0, 1] * gram[..., 1, 0]
    safe = np.where(np.abs(det) > 1e-300, det, 1.0)
    free = np.stack([(gram[..., 1, 1] * rhs[..., 0] - gram[..., 0, 1] * rhs[..., 1]) / safe,
                     (gram[..., 0, 0] * rhs[..., 1] - gram[..., 1, 0] * rhs[..., 0]) / safe], axis=-1)
    inside = np.abs(det) > 1e-300
    for a, b in zip(vertices, np.roll(vertices, -1, axis=0)):
        normal = np.array([b[1] - a[1], a[0] - b[0]])  # outward for counter-clockwise vertices
        inside &= (free - a) @ normal <= 1e-12
    candidates.append((free, np.where(inside, value(free), np.inf)))
    for a, b in zip(vertices, np.roll(vertices, -1, axis=0)):
        d = b - a
        curvature = np.einsum("i,...ij,j->...", d, gram, d)
        slope = np.einsum("...ij,j->...i", gram, a) - rhs  # half the gradient at a
        t = np.clip(-(slope @ d) / np.where(curvature > 1e-300, curvature, 1.0), 0.0, 1.0)
        t = np.where(curvature > 1e-300, t, np.where(slope @ d < 0.0, 1.0, 0.0))
        x = a + t[..., None] * d
        candidates.append((x, value(x)))
    values = np.stack([c[1] for c in candidates])
    best = np.argmin(values, axis=0)
    points = np.stack([c[0] for c in candidates])
    x = np.take_along_axis(points, best[None, ..., None], axis=0)[0]
    return x, np.take_along_axis(values, best[None], axis=0)[0]


class SeparableFit:
    """The fit of one target on one grid: the target's and the diffuse term's sums, and the
    lobe's for any exponents (:meth:`solve`).

    Parameters: ``target_eval`` the target's ``eval`` on ``grid`` (``mi.Spectrum``); ``grid``
    (:class:`~.metric.FitGrid`); ``lobe`` ``"blinn"`` or ``"phong"``.
    """

    def __init__(self, target_eval, grid: FitGrid, lobe: str):
        self.grid, self.lobe = grid, lobe
        self.weight = np.asarray(grid.weight, dtype=np.float64)
        self.target = to_numpy_rgb(target_eval)  # (M, 3)
        diffuse = PhongMixture(lobe, 0.0, has_specular=False).eval(1.0, 0.0, grid.wo, grid.wi, 1.0)
        self.diffuse = np.asarray(diffuse, dtype=np.float64).ravel() + np.zeros(grid.size)
        wd = self.weight * self.diffuse
        self.dd = float(wd @ self.diffuse)
        self.dt = wd @ self.target  # (3,)
        self.tt = (self.weight[:, None] * self.target * self.target).sum(axis=0)  # (3,)
        self.evaluations = 0
        # S_n = normalization(n) ((cosine)+)^n h, with h = [cosine > 0] cos(theta_l) [both sides
        # above the surface]: the plugin's lobe term (PhongMixture.eval) with its factors apart,
        # so that only the power depends on n. h is that term at n = 0 without the normalisation.
        lobe = model.lobe(lobe)
        local_normal = mi.Vector3f(0.0, 0.0, 1.0)
        cosine = np.asarray(lobe.cosine(local_normal, grid.wo, grid.wi), dtype=np.float64).ravel()
        h = PhongMixture(lobe, 1.0, has_diffuse=False).eval(0.0, 1.0, grid.wo, grid.wi, 0.0, normalized=False)
        h = np.asarray(h, dtype=np.float64).ravel() + np.zeros(grid.size)
        keep = (h > 0.0) & (cosine > 0.0)
        self._log_cosine = np.log(np.clip(cosine[keep], 1e-30, 1.0)).astype(np.float32)
        wh = self.weight[keep] * h[keep]
        linear = np.concatenate([(wh * self.diffuse[keep])[:, None], wh[:, None] * self.target[keep]], axis=1)
        self._weights = {kind: (linear.astype(kind), (wh * h[keep]).astype(kind)) for kind in (np.float32, np.float64)}

    def lobe_sums(self, exponents, precise: bool = True):
        """The lobe's sums for each of ``exponents`` (K,): ``(sum w D S_n, sum w S_n^2,
        sum w S_n T_c)`` as float64 arrays (K,), (K,), (K, 3), in NumPy blocks of
        :data:`CHUNK` exponents over the pairs where the lobe is not zero; summed in float32
        unless ``precise``."""
        exponents = np.asarray(exponents, dtype=np.float64).ravel()
        norm = np.asarray(model.lobe(self.lobe).normalization(mi.Float(exponents)), dtype=np.float64).ravel()
        parts = []
        for start in range(0, exponents.size, CHUNK):
            # The power in float32 like the plugin (and three times faster than float64 here); the
            # sums in float64 where ``precise``: E^2 = k.G.k - 2 k.b + t.t cancels to ~0 for a
            # near-perfect fit, where float32 sums leave E / E(0) at about 1e-3 (enough for the scan).
            power = np.exp(np.outer(exponents[start:start + CHUNK].astype(np.float32), self._log_cosine))
            kind = np.float64 if precise else np.float32
            power = power.astype(kind, copy=False)
            linear_weights, square_weights = self._weights[kind]
            linear = power @ linear_weights  # (K, 4): sum w h D p, sum w h T_c p
            power *= power
            squares = power @ square_weights
            parts.append(np.concatenate([linear[:, :1], squares[:, None], linear[:, 1:]], axis=1).astype(np.float64))
        self.evaluations += exponents.size
        table = np.concatenate(parts) if parts else np.zeros((0, 5))
        return table[:, 0] * norm, table[:, 1] * norm * norm, table[:, 2:] * norm[:, None]

    def solve(self, sums, vertices):
        """The best reflectances for each exponent, per channel, over the polygon ``vertices``.

        Parameter ``sums``: :meth:`lobe_sums` of the exponents. Returns ``(k, squared_error)``: ``k`` (K, 3, 2) with ``k[..., 0] = k_d`` and
        ``k[..., 1] = k_s``; ``squared_error`` (K,) Ngan's ``E^2`` (the mean over channels).
        """
        ds, ss, st = sums
        k_count = ds.shape[0]
        gram = np.empty((k_count, 3, 2, 2))
        gram[..., 0, 0] = self.dd
        gram[..., 0, 1] = gram[..., 1, 0] = ds[:, None]
        gram[..., 1, 1] = ss[:, None]
        rhs = np.stack([np.broadcast_to(self.dt, (k_count, 3)), st], axis=-1)
        k, q = minimise_quadratic(gram, rhs, vertices)
        return k, np.maximum((q + self.tt).mean(axis=1), 0.0)


def _vertex(x, h, y0, y1, y2):
    """The minimum of the parabola through ``(x - h, y0), (x, y1), (x + h, y2)``, kept within
    ``[x - h, x + h]`` (``x`` itself where the three points are not convex)."""
    curvature = y0 - 2.0 * y1 + y2
    if not curvature > 0.0:
        return x
    return x + h * float(np.clip((y0 - y2) / (2.0 * curvature), -1.0, 1.0))


def search(problem: SeparableFit, polygons: dict) -> dict:
    """For each allowed region, the exponent (and its reflectances) of least ``E^2``.

    A scan of ``log n`` over ``[0, log EXPONENT_MAX]`` (:data:`SCAN_POINTS`), then
    :data:`REFINEMENTS` rounds of successive parabolic interpolation: the vertex of the
    parabola through the best point and its neighbours, and two points :data:`SHRINK` times
    closer around it. The lobe's sums of each round are computed once for all regions (only
    the small quadratic programmes differ). Parameter ``polygons``: name -> vertices
    (:func:`polygon`). Returns name -> ``{"exponent", "diffuse", "specular", "squared_error",
    "history"}``, ``history`` the least ``E^2`` after the scan and after each round.
    """
    top = math.log(EXPONENT_MAX)
    logs = np.linspace(0.0, top, SCAN_POINTS)
    sums = problem.lobe_sums(np.exp(logs), precise=False)
    names = list(polygons)
    state = {}
    for name in names:
        k, sq = problem.solve(sums, polygons[name])
        i = int(np.argmin(sq))
        neighbours = (sq[max(i - 1, 0)], sq[i], sq[min(i + 1, logs.size - 1)])
        h = logs[1] - logs[0]
        state[name] = {"best": (float(logs[i]), k[i], float(sq[i])), "history": [float(sq[i])],
                       "centre": _vertex(float(logs[i]), h, *neighbours) if 0 < i < logs.size - 1 else float(logs[i]),
                       "h": h / SHRINK}
    for _ in range(REFINEMENTS):
        points = {name: np.clip(st["centre"] + np.array([-st["h"], 0.0, st["h"]]), 0.0, top)
                  for name, st in state.items()}
        all_logs = np.concatenate([points[name] for name in names])
        ds, ss, st_sums = problem.lobe_sums(np.exp(all_logs))
        for j, name in enumerate(names):
            st, part = state[name], slice(3 * j, 3 * j + 3)
            k, sq = problem.solve((ds[part], ss[part], st_sums[part]), polygons[name])
            i = int(np.argmin(sq))
            if sq[i] < st["best"][2]:
                st["best"] = (float(points[name][i]), k[i], float(sq[i]))
            st["history"].append(st["best"][2])
            st["centre"], st["h"] = _vertex(float(points[name][1]), st["h"], *sq), st["h"] / SHRINK
    results = {}
    for name, st in state.items():
        log_n, k, sq = st["best"]
        results[name] = {"exponent": float(np.float32(math.exp(log_n))), "diffuse": tuple(float(v) for v in k[:, 0]),
                         "specular": tuple(float(v) for v in k[:, 1]), "squared_error": sq,
                         "history": np.array(st["history"])}
    return results
