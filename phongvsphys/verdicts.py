"""Verdicts that a sample count cannot change: unbiased estimates of how far apart two
*expected* images are, their confidence intervals, and the validation's per-block test.

Every image of the error budget is rendered twice, with independent seeds. For two images
``A`` and ``B`` (renders ``A1, A2`` and ``B1, B2``) and a squared distance ``q`` between
colours, the per-pixel figure ``q(mean A, mean B)`` is biased upwards by the noise of the
means. With ``D_i = B_i - A_i`` and the noise ``e = (D1 - D2) / 2`` (which has the
distribution of the means' noise), the estimator is

    v = q(M - D_bar / 2, M + D_bar / 2) - q(M - e / 2, M + e / 2),    M = (A_bar + B_bar) / 2,

the distance of the pair minus that of a pair of pure noise about the same middle. For a
quadratic ``q`` it equals the cross-seed product ``D1 . D2`` (expectation
``(mu_B - mu_A)^2``); for any ``q`` its expectation is exactly 0 when the two expected images
are equal (``D_bar`` and ``e`` then have one distribution, independent of ``M``), and for
CIEDE2000 it removes the noise to second order elsewhere. The mean of ``v`` over a mask estimates the mean squared
distance of the expected images; the figure is its root (RMS), 0 where the estimate is
negative.

Its interval is a dependent wild bootstrap over 8x8-pixel blocks (Shao, "The dependent wild
bootstrap", JASA 105, 2010): Monte Carlo noise is the only source of uncertainty (the pixels
are the scene's, not a sample), neighbouring pixels share samples through the
reconstruction filter (hence blocks), and a replicate perturbs each block by
``xi_b * sum_b L + zeta_b * sqrt(rho sum_b N^2)``, where ``L`` (the same distance at
``D_bar + e`` minus at ``D_bar - e``, halved) is the noise's first-order term, ``N`` the noise term above and
``rho`` the block correlation of ``L``. *Resolved*: the interval excludes zero; *perceptible*:
the estimate exceeds :data:`JUST_NOTICEABLE`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from statistics import NormalDist

import numpy as np

#: CIEDE2000 of a just-noticeable difference. CIEDE2000 was fitted so that 1 unit is about
#: one just-perceptible colour difference under the CIE's reference conditions
#: (Luo, Cui & Rigg, "The development of the CIE 2000 colour-difference formula", 2001).
JUST_NOTICEABLE = 1.0
#: Side of the pixel blocks of the intervals and of the validation's test.
BLOCK = 8
#: Two-sided confidence of every interval.
CONFIDENCE = 0.95
#: Bootstrap replicates per interval.
REPLICATES = 2000
#: The validation fails when its test's p-value is below this (over all materials and channels).
VALIDATION_ALPHA = 1e-3
#: Relative differences below this count as agreement in the validation: the two renderers
#: compute in float32, so noise-free pixels differ by rounding.
AGREEMENT = 1e-4
#: Blocks with fewer pixels of the mask than this do not enter the validation's test.
MIN_BLOCK_PIXELS = 8
#: Blocks darker than this fraction of their set's median block (per channel) are not tested.
DARK_FRACTION = 0.05
#: A set of pixels with fewer blocks than this is not tested: from so few blocks neither the
#: noise's block correlation nor its heavy tail (rare bright samples) can be estimated.
MIN_BLOCKS = 8


@dataclass(frozen=True)
class Blocks:
    """The pixels of a mask and the block each lies in: ``mask`` ((H, W) bool), ``index``
    (block of each pixel of the mask, in row-major order of the mask's pixels, 0..count-1),
    ``count`` (blocks holding at least one pixel of the mask), ``cells`` (each block's cell of
    the image's block grid, row-major) and ``grid`` (the grid's cells): every mask of one image
    lies on one grid, so that a cell's bootstrap weight is the same in each of its estimates."""

    mask: np.ndarray
    index: np.ndarray
    count: int
    cells: np.ndarray
    grid: int

    @classmethod
    def of(cls, mask, size: int = BLOCK) -> "Blocks":
        """The blocks of ``mask`` ((H, W) bool), ``size`` x ``size`` pixels each."""
        mask = np.asarray(mask, dtype=bool)
        rows, cols = np.nonzero(mask)
        per_row = -(-mask.shape[1] // size)
        raw = (rows // size) * per_row + cols // size
        cells, index = np.unique(raw, return_inverse=True)
        return cls(mask, index.astype(np.int64), int(cells.size), cells.astype(np.int64),
                   -(-mask.shape[0] // size) * per_row)

    @cached_property
    def flat(self) -> np.ndarray:
        """The mask's pixels as row-major indices into the image's H x W pixels."""
        return np.flatnonzero(self.mask)

    def pixels(self, image) -> np.ndarray:
        """The mask's pixels of ``image`` ((H, W, C) or (H, W)), in the order of ``index``."""
        image = np.asarray(image)
        if image.shape[:2] != self.mask.shape:
            raise ValueError(f"an image of {image.shape[:2]} pixels for a mask of {self.mask.shape}")
        # A take of flat indices: a tenth of the time of boolean indexing, the same values.
        return np.take(image.reshape((-1,) + image.shape[2:]), self.flat, axis=0)

    def within(self, submask) -> "Blocks":
        """The blocks of the pixels of ``submask`` that lie in this mask (same block grid)."""
        keep = np.asarray(submask, dtype=bool)[self.mask]
        kept, index = np.unique(self.index[keep], return_inverse=True)
        return Blocks(self.mask & np.asarray(submask, dtype=bool), index.astype(np.int64), int(kept.size),
                      self.cells[kept], self.grid)

    def sums(self, values) -> np.ndarray:
        """Per-block sums of ``values`` (..., P) -> (..., count)."""
        values = np.asarray(values, dtype=np.float64)
        if values.size == 0:
            return np.zeros(values.shape[:-1] + (self.count,))
        rows = values.reshape(-1, values.shape[-1])
        # One bincount over all rows (each row's blocks offset by count): np.add.at's unbuffered
        # loop was a fifth of the budget's figures; both add each row's pixels in order, in float64.
        index = (self.index[None, :] + self.count * np.arange(len(rows))[:, None]).reshape(-1)
        out = np.bincount(index, weights=rows.reshape(-1), minlength=self.count * len(rows))
        return out.reshape(values.shape[:-1] + (self.count,))


@dataclass(frozen=True)
class Terms:
    """Per-pixel terms of the estimator (module docstring), each (..., P): ``value`` (``v``,
    whose mean is the unbiased mean square), ``linear`` (``L``) and ``noise`` (``N``)."""

    value: np.ndarray
    linear: np.ndarray
    noise: np.ndarray

    def restricted(self, keep) -> "Terms":
        """The terms of the pixels ``keep`` (a boolean over P)."""
        return Terms(self.value[..., keep], self.linear[..., keep], self.noise[..., keep])


class SquaredDistance:
    """A squared distance ``q(x, y)`` between colours, and the estimator's per-pixel terms of it.

    ``distance``: the function ``q`` itself, arrays (..., P, 3) -> (..., P). Subclasses that
    can compute the four distances of :meth:`terms` in one pass override it.
    """

    def __init__(self, distance):
        self.distance = distance

    def __call__(self, x, y) -> np.ndarray:
        return self.distance(x, y)

    def terms(self, a1, a2, b1, b2) -> Terms:
        """The :class:`Terms` of two pairs of renders (float32 arrays (..., P, 3)), from the
        distance at each of :func:`estimator_pairs`."""
        noise, plus, minus, at_difference = (self(low, high) for low, high in estimator_pairs(a1, a2, b1, b2))
        return Terms(at_difference - noise, 0.5 * (plus - minus), noise)


def estimator_pairs(a1, a2, b1, b2) -> list:
    """The four pairs of colours whose distances make the estimator's terms (module
    docstring): two colours ``delta`` apart about the four renders' middle, for ``delta`` the
    noise ``e``, ``difference + e``, ``difference - e`` and the pair's ``difference``, as
    ``(low, high)``. ``a1, a2``, ``b1, b2``: the renders of the two images (any values with
    ``+``, ``-`` and ``*``: colour arrays, or one channel)."""
    middle = 0.25 * (a1 + a2 + b1 + b2)
    difference = 0.5 * ((b1 - a1) + (b2 - a2))
    e = 0.5 * ((b1 - a1) - (b2 - a2))
    return [(middle - 0.5 * delta, middle + 0.5 * delta) for delta in (e, difference + e, difference - e, difference)]


def estimator_terms(first, second, squared) -> Terms:
    """The terms of the estimator of the mean of ``squared`` between two expected images.

    ``first``, ``second``: pairs of renders (arrays (..., P, 3) of the same pixels) of the two
    images, each pair from two independent seeds (the renders of one seed of both images may
    share random numbers); ``squared``: a :class:`SquaredDistance`, or a function ``q(x, y)``,
    the squared distance of each pixel of ``x`` and ``y`` (arrays (..., P, 3) -> (..., P)).
    """
    a1, a2 = (np.asarray(x, dtype=np.float32) for x in first)
    b1, b2 = (np.asarray(x, dtype=np.float32) for x in second)
    squared = squared if isinstance(squared, SquaredDistance) else SquaredDistance(squared)
    return squared.terms(a1, a2, b1, b2)


class SquaredCIEDE2000(SquaredDistance):
    """CIEDE2000 squared (Sharma, Wu & Dalal 2005) of linear-sRGB colours divided by the
    luminance ``white`` (see :func:`phongvsphys.metrics.reference_white`), in Dr.Jit float32
    (rounding, far below the noise). Its :meth:`terms` are one kernel from the four renders to
    the four distances, which each image's terms took four conversions and kernels to do."""

    def __init__(self, white: float):
        from .colour_difference import ciede2000_fast

        self.white = white
        super().__init__(lambda x, y: np.square(ciede2000_fast(x, y, white)))

    def terms(self, a1, a2, b1, b2) -> Terms:
        from .colour_difference import ciede2000_of_pairs

        def pairs(a1, a2, b1, b2):  # Dr.Jit channels in: estimator_pairs per channel, regrouped by pair
            per_channel = [estimator_pairs(*channel) for channel in zip(a1, a2, b1, b2)]
            return [([c[k][0] for c in per_channel], [c[k][1] for c in per_channel]) for k in range(4)]
        noise, plus, minus, at_difference = (np.square(d) for d in
                                             ciede2000_of_pairs((a1, a2, b1, b2), pairs, self.white))
        return Terms(at_difference - noise, 0.5 * (plus - minus), noise)


def squared_ciede2000(white: float) -> SquaredCIEDE2000:
    """``squared`` for :func:`estimator_terms`: CIEDE2000 squared of linear-sRGB colours over the
    luminance ``white`` (:class:`SquaredCIEDE2000`)."""
    return SquaredCIEDE2000(white)


def squared_relative(luminance) -> SquaredDistance:
    """``squared`` for :func:`estimator_terms`: the squared RGB difference, channel
    mean, over the squared luminance ``luminance`` (P,) of the reference pixels."""
    scale = 1.0 / np.maximum(np.asarray(luminance, dtype=np.float64), 1e-30) ** 2

    def squared(x, y):
        return np.mean(np.square(np.asarray(y, dtype=np.float64) - x), axis=-1) * scale
    return SquaredDistance(squared)


@dataclass(frozen=True)
class BlockStatistics:
    """What the bootstrap of :func:`replicate_deviations` needs of some :class:`Terms`, reduced
    over their pixels (so that many images' terms need not be held at once): per leading index,
    ``mean`` (the mean of ``value``), ``linear`` (per-block sums of ``L``, (..., blocks)),
    ``pixel_linear`` (the sum of ``L^2`` over the pixels), ``noise`` (per-block sums of
    ``N^2``), and ``pixels``, how many pixels they reduce."""

    mean: np.ndarray
    linear: np.ndarray
    pixel_linear: np.ndarray
    noise: np.ndarray
    pixels: int

    @classmethod
    def of(cls, terms: Terms, blocks: Blocks) -> "BlockStatistics":
        """The statistics of ``terms`` ((..., P) arrays) over ``blocks``."""
        return cls(mean=np.mean(terms.value, axis=-1, dtype=np.float64), linear=blocks.sums(terms.linear),
                   pixel_linear=np.sum(np.square(terms.linear, dtype=np.float64), axis=-1),
                   noise=blocks.sums(np.square(terms.noise, dtype=np.float64)), pixels=int(terms.value.shape[-1]))

    @classmethod
    def concatenate(cls, parts) -> "BlockStatistics":
        """The statistics of several sets of terms of the same pixels, along the first axis."""
        parts = list(parts)
        return cls(*(np.concatenate([getattr(p, n) for p in parts]) for n in ("mean", "linear", "pixel_linear",
                                                                            "noise")), pixels=parts[0].pixels)


class BootstrapWeights:
    """The dependent wild bootstrap's weights of one budget: per replicate, a Rademacher weight
    ``xi`` (Liu 1988) and a Gaussian one ``zeta`` for every cell of the image's block grid.

    They are drawn once, at the first estimate, and every estimate of the budget reads the
    weights of its own blocks' cells (:attr:`Blocks.cells`). Each interval is therefore the
    same bootstrap as with weights of its own, while the replicates of all of a budget's
    estimates are one joint bootstrap, which keeps their correlations. Drawing the weights once
    for each of a 256 px budget's ~170 estimates took a tenth of its time.

    ``rng``: a :class:`numpy.random.Generator`; ``replicates``: how many replicates.
    """

    def __init__(self, rng, replicates: int = REPLICATES):
        self.rng = rng
        self.replicates = replicates
        self._grid = None
        self._xi = self._zeta = None

    def of_grid(self, grid: int) -> tuple:
        """``(xi, zeta)``, each (replicates, grid) float32, for a block grid of ``grid`` cells."""
        if self._grid is None:
            # float32: half the time of float64; the replicates' own noise is far above its rounding.
            self._xi = self.rng.integers(0, 2, size=(self.replicates, grid), dtype=np.int8).astype(np.float32) * 2 - 1
            self._zeta = self.rng.standard_normal((self.replicates, grid), dtype=np.float32)
            self._grid = grid
        elif grid != self._grid:
            raise ValueError(f"bootstrap weights drawn for a grid of {self._grid} blocks, asked for {grid}")
        return self._xi, self._zeta


def replicate_deviations(terms, blocks: Blocks, weights, replicates: int = REPLICATES) -> np.ndarray:
    """Bootstrap replicates (R, ...) of the noise of the mean of ``terms.value`` over the
    blocks (see the module docstring). One draw of the weights serves every leading index of
    ``terms``, so that functions of several means (the Shapley shares) keep their correlations.
    ``terms``: :class:`Terms`, or their :class:`BlockStatistics`; ``weights``: the budget's
    :class:`BootstrapWeights`, or a :class:`numpy.random.Generator` to draw weights of this
    estimate's own; ``replicates``: how many, where ``weights`` is a generator.
    """
    if not isinstance(weights, BootstrapWeights):
        weights = BootstrapWeights(weights, replicates)
    stats = terms if isinstance(terms, BlockStatistics) else BlockStatistics.of(terms, blocks)
    shape = stats.mean.shape
    if stats.pixels == 0 or blocks.count == 0:
        return np.zeros((weights.replicates,) + shape)
    linear, pixel_linear = stats.linear, stats.pixel_linear
    # How much larger a block's noise is than its pixels' (the filter correlates neighbours).
    rho = np.where(pixel_linear > 0, np.sum(linear ** 2, axis=-1) / np.where(pixel_linear > 0, pixel_linear, 1.0),
                   1.0)
    quadratic = np.sqrt(np.maximum(rho, 1.0)[..., None] * stats.noise)
    xi, zeta = weights.of_grid(blocks.grid)
    # Each block's sums at its cell of the grid (zero elsewhere), so that one product with the
    # grid's weights perturbs every block by its own cell's weights.
    flat_l = np.zeros((linear.size // blocks.count, blocks.grid), np.float32)
    flat_q = np.zeros_like(flat_l)
    flat_l[:, blocks.cells] = linear.reshape(-1, blocks.count)
    flat_q[:, blocks.cells] = quadratic.reshape(-1, blocks.count)
    out = (xi @ flat_l.T + zeta @ flat_q.T) / stats.pixels
    return out.reshape((weights.replicates,) + shape)


@dataclass(frozen=True)
class Estimate:
    """An RMS distance of two expected images with its interval.

    ``value``: the root of the unbiased mean square (0 where that is negative); ``low``,
    ``high``: its interval at :data:`CONFIDENCE`; ``mean_square``: the unbiased mean square
    itself (may be negative: it is an estimate); ``resolved``: the interval of the mean square
    excludes zero; ``perceptible``: ``value`` exceeds ``threshold`` (``None`` when the figure
    has no perceptual threshold); ``pixels``: how many pixels it is a mean over.
    """

    value: float
    low: float
    high: float
    mean_square: float
    resolved: bool
    perceptible: bool | None
    pixels: int

    @classmethod
    def from_terms(cls, terms: Terms, blocks: Blocks, weights, threshold: float | None = None,
                   deviations: np.ndarray | None = None) -> "Estimate | None":
        """The estimate of the 1-D ``terms`` over ``blocks`` (``None`` for no pixels);
        ``weights``: the bootstrap's (:func:`replicate_deviations`); ``threshold``: of
        :attr:`perceptible`; ``deviations``: replicates already drawn (else drawn here)."""
        pixels = terms.value.shape[-1]
        if pixels == 0:
            return None
        mean_square = float(np.mean(terms.value, dtype=np.float64))
        deviations = replicate_deviations(terms, blocks, weights) if deviations is None else deviations
        tail = 50.0 * (1.0 - CONFIDENCE)
        low, high = (mean_square + np.percentile(deviations, [tail, 100.0 - tail])).tolist()
        value = math.sqrt(max(mean_square, 0.0))
        return cls(value=value, low=math.sqrt(max(low, 0.0)), high=math.sqrt(max(high, 0.0)),
                   mean_square=mean_square, resolved=bool(low > 0.0),
                   perceptible=None if threshold is None else bool(value > threshold), pixels=int(pixels))

    def as_dict(self) -> dict:
        """The figures, JSON-ready."""
        return {"value": self.value, "low": self.low, "high": self.high, "mean_square": self.mean_square,
                "resolved": self.resolved, "perceptible": self.perceptible, "pixels": self.pixels}


# --------------------------------------------------------------------------------------
# The validation: a per-block chi-square test of "same expected image"
# --------------------------------------------------------------------------------------

@dataclass(frozen=True)
class BlockTest:
    """The per-block test of two renderers on one set of pixels.

    ``statistic``: per channel, the sum over blocks of (block mean difference / its standard
    error)^2; ``blocks``: blocks tested (the fewest of the three channels); ``p_value``: the smallest channel's p-value of the
    chi-square with ``blocks`` degrees of freedom, times 3 (Bonferroni over the channels);
    ``bias``: per channel, the relative difference of the two renderers' sums; ``detectable``:
    the relative bias of the whole set the test detects half the time at ``alpha``; ``tested``:
    whether the set has :data:`MIN_BLOCKS` blocks lit in the reference (if not, ``p_value`` is
    1: no evidence; a set the reference leaves black is not tested).
    """

    statistic: tuple
    blocks: int
    p_value: float
    bias: tuple
    detectable: float | None
    tested: bool = True

    def as_dict(self) -> dict:
        return {"statistic": list(self.statistic), "blocks": self.blocks, "p_value": self.p_value,
                "bias": list(self.bias), "detectable": self.detectable, "tested": self.tested}


def _chi_square_tail(statistic: float, dof: int) -> float:
    """P(chi^2_dof > statistic), Wilson & Hilferty's cube-root approximation (1931)."""
    if dof <= 0:
        return 1.0
    z = ((statistic / dof) ** (1.0 / 3.0) - (1.0 - 2.0 / (9.0 * dof))) / math.sqrt(2.0 / (9.0 * dof))
    return 1.0 - NormalDist().cdf(z)


def block_test(test, reference, blocks: Blocks, alpha: float) -> BlockTest:
    """Whether two renderers have the same expected image on ``blocks``' pixels.

    ``test``, ``reference``: pairs of renders ((P, 3) arrays; one seed of each may share random
    numbers with the same seed of the other); ``alpha``: the significance for
    :attr:`BlockTest.detectable`. Each block's mean difference is divided by its standard error,
    estimated from the seeds' difference with the block correlation ``rho`` of the whole set
    (as in :func:`replicate_deviations`) and a floor of :data:`AGREEMENT` times its mean.
    """
    t1, t2 = (np.asarray(x, dtype=np.float64) for x in test)
    r1, r2 = (np.asarray(x, dtype=np.float64) for x in reference)
    difference = 0.5 * ((t1 - r1) + (t2 - r2))
    noise = 0.5 * ((t1 - r1) - (t2 - r2))
    counts = blocks.sums(np.ones(len(difference)))
    level = blocks.sums(0.5 * (r1 + r2).T) / np.maximum(counts, 1.0)
    # A block far darker than the set's typical one (a deep penumbra) is lit by rare samples:
    # two seeds cannot estimate its heavy-tailed noise, so it is not tested.
    enough = counts >= MIN_BLOCK_PIXELS
    typical = np.array([np.median(row[enough]) if enough.any() else 0.0 for row in level])
    enough = enough & (level >= DARK_FRACTION * typical[:, None])
    noise_sums = blocks.sums(noise.T)
    pixel_var = blocks.sums(np.square(noise.T))
    rho = np.maximum(np.sum(noise_sums ** 2, axis=-1) / np.maximum(np.sum(pixel_var, axis=-1), 1e-300), 1.0)
    variance = rho[:, None] * pixel_var / np.maximum(counts, 1.0) ** 2
    # Monte Carlo noise is heavy-tailed: a block whose two seeds both missed the rare bright
    # samples has a small seed difference *and* a low mean. No block's variance is taken below
    # the set's typical relative variance (pooled over the blocks) at its level.
    pooled = np.sum(np.where(enough, variance, 0.0), axis=-1) / np.maximum(
        np.sum(np.where(enough, level ** 2, 0.0), axis=-1), 1e-300)
    variance = np.maximum(variance, pooled[:, None] * level ** 2) + (AGREEMENT * level) ** 2
    mean_difference = blocks.sums(difference.T) / np.maximum(counts, 1.0)
    z2 = np.where(enough & (variance > 0), mean_difference ** 2 / np.where(variance > 0, variance, 1.0), 0.0)
    dofs = enough.sum(axis=-1)  # blocks tested, per channel
    # A channel the reference leaves black on every block (green and blue of a pure red) shows
    # no bias and no noise: it neither tests nor limits the others. All three black: no test.
    lit = (level > 0.0).any(axis=-1)
    dof = int(dofs[lit].min()) if lit.any() else 0
    statistic = tuple(float(s) for s in z2.sum(axis=-1))
    p_value = min(1.0, 3.0 * min(_chi_square_tail(s, int(d)) for s, d in zip(statistic, dofs))) if dof else 1.0
    totals = np.sum(0.5 * (r1 + r2), axis=0)
    bias = tuple(float((np.sum(difference[:, c])) / totals[c]) if totals[c] > 0 else 0.0 for c in range(3))
    # Noncentrality of a relative bias beta: beta^2 sum_b (level_b / sd_b)^2; detected half the
    # time when it moves the statistic to the critical value (normal approximation).
    sensitivity = np.where(enough & (variance > 0), level ** 2 / np.where(variance > 0, variance, 1.0), 0.0).sum(-1)
    best = int(np.argmax(sensitivity))
    critical = NormalDist().inv_cdf(1.0 - alpha / 3.0) * math.sqrt(2.0 * dofs[best]) if dof else None
    detectable = math.sqrt(critical / sensitivity[best]) if dof and sensitivity[best] > 0 else None
    if dof < MIN_BLOCKS:
        return BlockTest(statistic, dof, 1.0, bias, None, tested=False)
    return BlockTest(statistic, dof, float(p_value), bias, detectable)
