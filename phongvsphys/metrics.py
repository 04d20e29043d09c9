"""Image differences: how far apart two renders of the same scene are, and where.

All inputs are linear-sRGB radiance images as NumPy arrays of shape (H, W, 3). Each
function returns a per-pixel map and a scalar summary, so the report can show both.

- FLIP: Andersson et al., "FLIP: A Difference Evaluator for Alternating Images", HPG 2020,
  and its HDR extension (2021), through NVIDIA's ``flip_evaluator`` package.
- CIEDE2000: Sharma, Wu & Dalal, "The CIEDE2000 color-difference formula", 2005, on CIE Lab
  (linear sRGB -> XYZ -> Lab, D65) with colour-science's matrix and formula
  (:mod:`phongvsphys.colour_difference`), each image converted once (:class:`LabCache`).
- Relative error: ``|test - ref| / ref`` averaged over the pixels the reference lights.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

# The colour formulae live in colour_difference; these names stay importable from here.
from .colour_difference import (D65_XYZ, SRGB_TO_XYZ, LabCache, ciede2000_fast,  # noqa: F401
                                ciede2000_lab, ciede2000_of, lab)


def _clean(image) -> bool:
    """Whether ``image`` is already what :func:`_check_pair` returns: (H, W, 3) float32, finite, >= 0."""
    return (isinstance(image, np.ndarray) and image.dtype == np.float32 and image.ndim == 3
            and image.shape[2] == 3 and bool(np.all(np.isfinite(image))) and bool(image.min(initial=0.0) >= 0.0))


def _check_pair(reference: np.ndarray, test: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    reference = np.asarray(reference, dtype=np.float32)
    test = np.asarray(test, dtype=np.float32)
    if reference.shape != test.shape or reference.ndim != 3 or reference.shape[2] != 3:
        raise ValueError(f"images must both be (H, W, 3); got {reference.shape} and {test.shape}")
    if not (np.all(np.isfinite(reference)) and np.all(np.isfinite(test))):
        raise ValueError("images contain NaN or Inf")
    return np.maximum(reference, 0.0), np.maximum(test, 0.0)


#: Most exposures at which HDR-FLIP evaluates LDR-FLIP: its own count is one per stop of its
#: range (at least 2), which a dark background with bright highlights makes 30 and more.
FLIP_EXPOSURES = 8

#: HDR-FLIP's ACES tone curve, ``(a x^2 + b x + c) / (d x^2 + e x + f)`` with the 0.6 of its
#: pre-exposure folded in (Andersson et al. 2021, and ``ToneMappingCoefficients`` in FLIP.h).
_ACES = (0.6 * 0.6 * 2.51, 0.6 * 0.03, 0.0, 0.6 * 0.6 * 2.43, 0.6 * 0.59, 0.14)


def hdr_flip_exposures(reference: np.ndarray) -> tuple[float, float, int]:
    """HDR-FLIP's exposure range for ``reference`` and the exposures it is sampled at: ``(start,
    stop, count)``.

    Andersson, Nilsson, Shirley & Akenine-Möller, "Visualizing Errors in Rendered High Dynamic
    Range Images", Eurographics 2021 short papers, Sec. 3: ``start = log2(x_max / Y_max)`` and
    ``stop = log2(x_max / Y_median)`` over the reference's luminance ``Y``, where ``x_max`` is the
    input that the ACES tone curve maps to 0.85; one exposure per stop, at least two. As
    ``flip_evaluator`` 1.7 computes it (float32; the upper median; a median below float32's
    epsilon counts as epsilon), with the count capped at :data:`FLIP_EXPOSURES`.
    """
    a, b, c, d, e, f = (np.float32(v) for v in _ACES)
    t = np.float32(0.85)
    qa, qb, qc = a - t * d, b - t * e, c - t * f  # tone(x) = t as qa x^2 + qb x + qc = 0
    half = np.float32(-0.5) * (qb / qa)
    x_max = half + np.sqrt(half * half - qc / qa)
    luminance = _luminance(np.asarray(reference, dtype=np.float32)).reshape(-1)
    middle = luminance.size // 2
    median = max(np.partition(luminance, middle)[middle], np.finfo(np.float32).eps)
    start = float(np.log2(x_max / luminance.max()))
    # An image dimmer than epsilon everywhere would put stop before start, which the library
    # answers by ending the process: one exposure's range, then.
    stop = max(float(np.log2(x_max / np.float32(median))), start)
    # The count from the float32 difference, as the library rounds it (float64 could round a
    # range of a whole number of stops up by one).
    return start, stop, int(min(FLIP_EXPOSURES, max(2, math.ceil(np.float32(stop) - np.float32(start)))))

#: Luminance below which an image counts as black for HDR-FLIP (see :func:`flip`).
BLACK_LUMINANCE = 1e-10


def _luminance(rgb: np.ndarray) -> np.ndarray:
    return rgb @ np.array([0.2126, 0.7152, 0.0722], dtype=np.float32)


def luminance(rgb) -> np.ndarray:
    """Relative luminance Y of linear-sRGB colours (..., 3) (ITU-R BT.709 primaries, as sRGB)."""
    return _luminance(np.asarray(rgb, dtype=np.float32))


def flip(reference: np.ndarray, test: np.ndarray) -> tuple[np.ndarray, float]:
    """HDR-FLIP error map (0 = identical .. 1) and its mean, at the default 67 pixels per degree.

    HDR-FLIP is the largest LDR-FLIP over a range of exposures that it derives from the
    reference, one exposure per stop (:func:`hdr_flip_exposures`); here at most
    :data:`FLIP_EXPOSURES`, evenly spread over that range, so that a wide range does not make
    one comparison take seconds.

    HDR-FLIP derives its exposure range from the reference's luminance, and the library
    aborts the whole process (a C++ ``terminate``) when the reference is black. So: two
    black images are identical (0); a black reference against a lit test takes its
    exposure range from the test image.
    """
    # flip_evaluator's OpenMP threads busy-wait between its parallel loops; on a machine whose
    # cores are taken that makes one 32x32 comparison take 0.4 s instead of 0.01 s. A passive
    # wait keeps the threads and loses nothing. Read by libgomp when the module is first loaded.
    os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")
    import flip_evaluator

    reference, test = _check_pair(reference, test)
    # Identical images: FLIP is 0 everywhere (flip_evaluator returns exactly that). A step that
    # changes nothing in a scene (no environment, no spot light) compares two equal images,
    # a quarter of a budget's comparisons on average, each as slow as any other.
    if np.array_equal(reference, test):
        return np.zeros(reference.shape[:2], dtype=np.float32), 0.0
    ref_black = float(_luminance(reference).max()) <= BLACK_LUMINANCE
    test_black = float(_luminance(test).max()) <= BLACK_LUMINANCE
    if ref_black and test_black:
        return np.zeros(reference.shape[:2], dtype=np.float32), 0.0
    reference, test = np.ascontiguousarray(reference), np.ascontiguousarray(test)
    # HDR-FLIP's own range and its one exposure per stop, at most FLIP_EXPOSURES of them. Passed
    # explicitly: the library would take 30 and more on a dark background with bright highlights.
    start, stop, count = hdr_flip_exposures(test if ref_black else reference)
    parameters = {"startExposure": start, "stopExposure": stop, "numExposures": count}
    error_map, mean, _ = flip_evaluator.evaluate(reference, test, "HDR", applyMagma=False, parameters=parameters)
    error_map = np.asarray(error_map, dtype=np.float32)
    if error_map.ndim == 3:
        error_map = error_map[..., 0]
    return error_map, float(mean)


def ciede2000(reference: np.ndarray, test: np.ndarray) -> tuple[np.ndarray, float]:
    """CIEDE2000 map and mean, after scaling both images by the reference's white.

    Lab needs a reference white: we take the 99th percentile of the reference's luminance
    (so a few hot highlight pixels do not set the exposure) and clip nothing, letting
    brighter-than-white pixels have L* > 100 as colour-science computes it.
    """
    reference, test = _check_pair(reference, test)
    luminance = _luminance(reference)
    white = float(np.percentile(luminance, 99.0))
    white = white if white > 0 else 1.0
    delta = np.asarray(ciede2000_of(reference, test, white), dtype=np.float32)
    return delta, float(delta.mean())


def relative_error(reference: np.ndarray, test: np.ndarray, threshold: float = 1e-3) -> tuple[np.ndarray, float]:
    """Per-pixel ``|test - ref| / ref`` (channel mean) and its mean over lit pixels.

    A pixel is lit when the reference's mean channel exceeds ``threshold`` times the
    reference's maximum; elsewhere the map is 0. Returns ``nan`` for an all-dark reference.
    """
    reference, test = _check_pair(reference, test)
    ref_mean = reference.mean(axis=2)
    lit = ref_mean > threshold * max(float(ref_mean.max()), 1e-30)
    rel = np.zeros_like(ref_mean)
    rel[lit] = np.abs(test - reference).mean(axis=2)[lit] / ref_mean[lit]
    return rel, float(rel[lit].mean()) if lit.any() else float("nan")


@dataclass
class Comparison:
    """All metrics between a reference and a test image, maps included."""

    reference: str
    test: str
    flip_map: np.ndarray
    flip_mean: float
    de2000_map: np.ndarray
    de2000_mean: float
    relative_map: np.ndarray
    relative_mean: float
    mean_ratio: float  # mean(test) / mean(reference): brighter (> 1) or darker overall

    def summary(self) -> dict:
        """The scalar figures, for JSON and tables."""
        return {"reference": self.reference, "test": self.test, "flip": self.flip_mean,
                "ciede2000": self.de2000_mean, "relative_error": self.relative_mean,
                "mean_ratio": self.mean_ratio}


def compare(reference: np.ndarray, test: np.ndarray, reference_name: str = "reference",
            test_name: str = "test") -> Comparison:
    """Every metric of this module for one pair of images."""
    flip_map, flip_mean = flip(reference, test)
    de_map, de_mean = ciede2000(reference, test)
    rel_map, rel_mean = relative_error(reference, test)
    ref_sum = float(np.mean(reference))
    ratio = float(np.mean(test)) / ref_sum if ref_sum > 0 else float("nan")
    return Comparison(reference_name, test_name, flip_map, flip_mean, de_map, de_mean, rel_map, rel_mean, ratio)


# --------------------------------------------------------------------------------------
# Figures over a mask (object pixels), raw and exposure-matched
# --------------------------------------------------------------------------------------

def _masked_mean(values: np.ndarray, mask: np.ndarray):
    """Mean of ``values`` over ``mask``; ``None`` when the mask is empty (undefined)."""
    return float(values[mask].mean()) if mask.any() else None


def exposure_scale(reference: np.ndarray, test: np.ndarray, mask: np.ndarray):
    """The scale ``s`` of ``test`` that minimises the mean squared log-luminance difference
    over ``mask``: ``s = exp(mean(ln Y_ref - ln Y_test))``, over the pixels where both are lit.

    Matching exposure this way separates a brightness offset (the lecture's hack has no
    physical scale) from a change of shape or colour. ``None`` where no pixel is lit in both.
    """
    reference, test = _check_pair(reference, test)
    y_ref, y_test = _luminance(reference), _luminance(test)
    tiny = 1e-8 * max(float(y_ref.max()), float(y_test.max()), 1e-30)
    lit = mask & (y_ref > tiny) & (y_test > tiny)
    if not lit.any():
        return None
    return float(np.exp(np.mean(np.log(y_ref[lit]) - np.log(y_test[lit]))))


def lab_squared_error(reference: np.ndarray, test: np.ndarray, mask: np.ndarray, white: float) -> float:
    """Mean squared CIE Lab difference (Delta E 1976 squared) over ``mask``, both images
    divided by the luminance ``white``. Squared Euclidean, so the Shapley shares of the error
    budget add up to it; 0 for an empty mask."""
    return lab_squared_errors(reference, [test], mask, white)[0]


def lab_squared_errors(reference: np.ndarray, tests, mask: np.ndarray, white: float) -> list:
    """:func:`lab_squared_error` of each image of ``tests`` against ``reference`` (parameters
    as there), with one Lab conversion for all of them."""
    tests = list(tests)
    if not mask.any():
        return [0.0] * len(tests)
    lab_ref = lab(reference[mask], white)
    lab_tests = lab(np.stack([test[mask] for test in tests]), white)
    return [float(v) for v in np.mean(np.sum((lab_tests - lab_ref) ** 2, axis=-1), axis=-1)]


def reference_white(reference: np.ndarray, mask: np.ndarray) -> float:
    """The reference white for Lab: the 99th percentile of the reference's luminance over
    ``mask`` (all pixels if it is empty), 1 where that is black (as :func:`ciede2000`)."""
    luminance = _luminance(np.maximum(np.asarray(reference, dtype=np.float32), 0.0))
    values = luminance[mask] if mask.any() else luminance.reshape(-1)
    white = float(np.percentile(values, 99.0))
    return white if white > 0 else 1.0


def _pair_maps(reference, test, white, with_flip: bool, mask=None, labs: "LabCache | None" = None):
    """Per-pixel FLIP (or ``None``), CIEDE2000 and relative-error maps, and the lit pixels: one
    full-frame comparison, which every mask's figure reduces (:func:`_summary`).

    For FLIP the test image outside ``mask`` is the reference's: FLIP filters over a
    neighbourhood, and a difference in the background must not bleed into object pixels.
    ``labs``: a :class:`LabCache` that holds (or will hold) the Lab of either image at ``white``."""
    if with_flip:
        composite = test if mask is None else np.where(mask[..., None], test, reference)
        flip_map = flip(reference, composite)[0]
    else:
        flip_map = None
    labs = labs if labs is not None else LabCache()
    delta = ciede2000_fast(labs.of(reference, white), labs.of(test, white))
    ref_mean = reference.mean(axis=2)
    lit = ref_mean > 1e-3 * max(float(ref_mean.max()), 1e-30)
    relative = np.zeros_like(ref_mean)
    relative[lit] = np.abs(test - reference).mean(axis=2)[lit] / ref_mean[lit]
    return flip_map, delta, relative, lit


def _summary(maps, mask) -> dict:
    flip_map, delta, relative, lit = maps
    lit = lit & mask
    return {"flip": _masked_mean(flip_map, mask) if flip_map is not None else None,
            "ciede2000": _masked_mean(delta, mask),
            "relative_error": float(relative[lit].mean()) if lit.any() else None}


def masked_figures(reference: np.ndarray, test: np.ndarray, mask: np.ndarray, exposure_match: bool = True,
                   with_flip: bool = True, other_masks: dict | None = None, labs: "LabCache | None" = None) -> dict:
    """HDR-FLIP, CIEDE2000 and relative error of ``test`` against ``reference`` over ``mask``.

    FLIP is computed on the whole frame, with the test's pixels outside the mask replaced by
    the reference's (FLIP's filters see a neighbourhood: background differences must not count
    on the objects), and averaged over the mask; CIEDE2000 uses the reference's white over the mask (:func:`reference_white`);
    the relative error ``|test - ref| / ref`` is averaged over the mask's lit pixels;
    ``mean_ratio`` is the ratio of the two images' sums over the mask. With ``exposure_match``
    the same three after scaling ``test`` by :func:`exposure_scale` are added (keys ending in
    ``_matched``). ``with_flip=False`` leaves FLIP out (``None``; it is the slowest figure).
    ``other_masks`` (name -> mask): the raw figures over each, from the same maps, under the
    key ``"masks"``. An undefined figure (empty mask, black reference) is ``None``, never NaN.
    ``labs``: a :class:`LabCache` shared by the calls that compare the same (finite,
    non-negative float32) arrays, so that each image's Lab is computed once.
    """
    if labs is None or not (_clean(reference) and _clean(test)):  # clean ones stay the cache's keys
        reference, test = _check_pair(reference, test)
    mask = np.asarray(mask, dtype=bool)
    white = reference_white(reference, mask)
    maps = _pair_maps(reference, test, white, with_flip, mask, labs)
    result = _summary(maps, mask)
    ref_sum = float(reference[mask].sum()) if mask.any() else 0.0
    test_sum = float(test[mask].sum()) if mask.any() else 0.0
    result["mean_ratio"] = test_sum / ref_sum if ref_sum > 0 else None
    if exposure_match:
        scale = exposure_scale(reference, test, mask)
        result["exposure_scale"] = scale
        matched = (_summary(_pair_maps(reference, test * scale, white, with_flip, mask, labs), mask) if scale is not None
                   else {"flip": None, "ciede2000": None, "relative_error": None})
        result.update({f"{k}_matched": v for k, v in matched.items()})
    if other_masks:
        result["masks"] = {name: _summary(maps, np.asarray(m, dtype=bool)) for name, m in other_masks.items()}
    return result
