"""Image differences: how far apart two renders of the same scene are, and where.

All inputs are linear-sRGB radiance images as NumPy arrays of shape (H, W, 3). Each
function returns a per-pixel map and a scalar summary, so the report can show both.

- FLIP: Andersson et al., "FLIP: A Difference Evaluator for Alternating Images", HPG 2020,
  and its HDR extension (2021), through NVIDIA's ``flip_evaluator`` package.
- CIEDE2000: Sharma, Wu & Dalal, "The CIEDE2000 color-difference formula", 2005, on CIE Lab
  (linear sRGB -> XYZ -> Lab, D65) with colour-science's matrix and formula, vectorised here
  (:func:`lab`, :func:`ciede2000_lab`) so that each image is converted once (:class:`LabCache`).
- Relative error: ``|test - ref| / ref`` averaged over the pixels the reference lights.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np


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


#: Exposures at which HDR-FLIP evaluates LDR-FLIP, spread evenly over its automatic range.
FLIP_EXPOSURES = 8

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
    reference; here :data:`FLIP_EXPOSURES` exposures evenly spread over that range (instead of
    one per stop), so that every comparison costs the same.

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
    # HDR-FLIP's own range (start/stop exposure from the reference), sampled at FLIP_EXPOSURES
    # exposures: by default it takes one per stop, and a dark background with bright highlights
    # spans 30+ stops, making one comparison take seconds.
    parameters = {"numExposures": FLIP_EXPOSURES}
    if ref_black:
        _, _, used = flip_evaluator.evaluate(test, test, "HDR", applyMagma=False, parameters=parameters)
        parameters = {k: used[k] for k in ("startExposure", "stopExposure", "numExposures") if k in used}
    error_map, mean, _ = flip_evaluator.evaluate(reference, test, "HDR", applyMagma=False, parameters=parameters)
    error_map = np.asarray(error_map, dtype=np.float32)
    if error_map.ndim == 3:
        error_map = error_map[..., 0]
    return error_map, float(mean)


#: Linear sRGB -> CIE XYZ (IEC 61966-2-1 primaries, D65): colour-science's
#: ``colour.models.RGB_COLOURSPACE_sRGB.matrix_RGB_to_XYZ``, which ``colour.RGB_to_XYZ(rgb,
#: "sRGB")`` applies (tests/test_metrics_lab.py checks the two agree). A constant, so that the
#: budget does not import colour-science (3 s: its package imports its plotting).
SRGB_TO_XYZ = np.array([[0.4124, 0.3576, 0.1805],
                        [0.2126, 0.7152, 0.0722],
                        [0.0193, 0.1192, 0.9505]])
#: CIE Lab's reference white: D65 (CIE 1931 2 degree observer, xy = 0.3127, 0.3290) at Y = 1,
#: colour-science's default for ``colour.XYZ_to_Lab``.
D65_XYZ = np.array([0.3127 / 0.3290, 1.0, (1.0 - 0.3127 - 0.3290) / 0.3290])
_LAB_EPSILON, _LAB_KAPPA = 216.0 / 24389.0, 24389.0 / 27.0  # CIE 15:2004, as colour-science


class _NumPy:
    """The array operations of :func:`_lab_of` and :func:`_ciede2000_of`, in NumPy (float64)."""
    where, sqrt, cbrt, atan2 = staticmethod(np.where), staticmethod(np.sqrt), staticmethod(np.cbrt), staticmethod(np.arctan2)
    sin, cos, exp, abs = staticmethod(np.sin), staticmethod(np.cos), staticmethod(np.exp), staticmethod(np.fabs)

    @staticmethod
    def value(number: float):
        return number


class _DrJit:
    """The same operations in Dr.Jit (LLVM, float32, vectorised over the machine's cores)."""

    def __init__(self):
        import drjit as dr
        self.where, self.sqrt, self.cbrt, self.atan2 = dr.select, dr.sqrt, dr.cbrt, dr.atan2
        self.sin, self.cos, self.exp, self.abs = dr.sin, dr.cos, dr.exp, dr.abs

    @staticmethod
    def value(number: float):
        """``number`` as an opaque Dr.Jit value: one kernel for every value of it."""
        import drjit as dr
        from drjit.llvm import Float

        return dr.opaque(Float, number)


def _lab_of(x, r, g, b, white_luminance: float):
    """L*, a*, b* of linear-sRGB channels ``r, g, b`` over ``white_luminance``, with the array
    operations ``x`` (:class:`_NumPy` or :class:`_DrJit`): CIE 15:2004's Lab of
    :data:`SRGB_TO_XYZ` times the colour, D65 white."""
    m = SRGB_TO_XYZ / D65_XYZ[:, None]
    # The white enters as a value, not in the constants: in Dr.Jit a constant is compiled into
    # the kernel, and every white (one per comparison) would compile the kernel again.
    scale = x.value(1.0 / float(white_luminance))
    r, g, b = r * scale, g * scale, b * scale

    def f(t):
        return x.where(t > _LAB_EPSILON, x.cbrt(t), t * (_LAB_KAPPA / 116.0) + 16.0 / 116.0)
    fx, fy, fz = (f(r * float(row[0]) + g * float(row[1]) + b * float(row[2])) for row in m)
    return 116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)


_DEGREES, _RADIANS = 180.0 / np.pi, np.pi / 180.0


def _ciede2000_of(x, l_1, a_1, b_1, l_2, a_2, b_2):
    """CIEDE2000 (Sharma, Wu & Dalal, "The CIEDE2000 color-difference formula: implementation
    notes, supplementary test data, and mathematical observations", 2005, eqs. 1-22,
    k_L = k_C = k_H = 1) of Lab channels, with the array operations ``x``: colour-science's
    ``delta_E_CIE2000``, branch for branch."""
    def hue(b, a):  # degrees in 0..360, 0 where achromatic (eq. 4)
        h = x.atan2(b, a) * _DEGREES
        return x.where((b == 0) & (a == 0), 0.0, x.where(h < 0.0, h + 360.0, h))

    c_bar_7 = (0.5 * (x.sqrt(a_1 * a_1 + b_1 * b_1) + x.sqrt(a_2 * a_2 + b_2 * b_2))) ** 7
    g = 1.5 - 0.5 * x.sqrt(c_bar_7 / (c_bar_7 + 25.0 ** 7))  # 1 + G
    a_1, a_2 = g * a_1, g * a_2
    c_1, c_2 = x.sqrt(a_1 * a_1 + b_1 * b_1), x.sqrt(a_2 * a_2 + b_2 * b_2)
    h_1, h_2 = hue(b_1, a_1), hue(b_2, a_2)
    chroma_product = c_1 * c_2
    achromatic = chroma_product == 0
    dh = h_2 - h_1
    dh = x.where(achromatic, 0.0, x.where(dh > 180.0, dh - 360.0, x.where(dh < -180.0, dh + 360.0, dh)))
    delta_hue = 2.0 * x.sqrt(chroma_product) * x.sin((0.5 * _RADIANS) * dh)
    h_sum = h_1 + h_2
    far = x.abs(h_1 - h_2) > 180.0
    h_bar = x.where(achromatic, h_sum,
                    x.where(far, x.where(h_sum < 360.0, 0.5 * h_sum + 180.0, 0.5 * h_sum - 180.0), 0.5 * h_sum))
    h_rad = _RADIANS * h_bar
    t = (1.0 - 0.17 * x.cos(h_rad - 30.0 * _RADIANS) + 0.24 * x.cos(2.0 * h_rad)
         + 0.32 * x.cos(3.0 * h_rad + 6.0 * _RADIANS) - 0.20 * x.cos(4.0 * h_rad - 63.0 * _RADIANS))
    q = (h_bar - 275.0) * (1.0 / 25.0)
    delta_theta = 30.0 * x.exp(-(q * q))
    c_bar_p = 0.5 * (c_1 + c_2)
    c_bar_p_7 = c_bar_p ** 7
    r_c = 2.0 * x.sqrt(c_bar_p_7 / (c_bar_p_7 + 25.0 ** 7))
    l_mid = 0.5 * (l_1 + l_2) - 50.0
    l_bar_2 = l_mid * l_mid
    s_l = 1.0 + 0.015 * l_bar_2 / x.sqrt(20.0 + l_bar_2)
    s_c = 1.0 + 0.045 * c_bar_p
    s_h = 1.0 + 0.015 * c_bar_p * t
    r_t = -x.sin((2.0 * _RADIANS) * delta_theta) * r_c
    dl, dc, dhue = (l_2 - l_1) / s_l, (c_2 - c_1) / s_c, delta_hue / s_h
    return x.sqrt(dl * dl + dc * dc + dhue * dhue + r_t * dc * dhue)


def lab(rgb, white_luminance: float) -> np.ndarray:
    """CIE 1976 L*a*b* (CIE 15:2004, D65 white) of linear-sRGB colours ``rgb`` (..., 3) divided
    by the luminance ``white_luminance``: ``colour.XYZ_to_Lab(colour.RGB_to_XYZ(rgb / white,
    "sRGB"))`` in one vectorised pass (float64). Negative values are allowed (the cube root's
    linear branch takes them, as in colour-science)."""
    rgb = np.asarray(rgb, dtype=np.float64)
    return np.stack(_lab_of(_NumPy, rgb[..., 0], rgb[..., 1], rgb[..., 2], white_luminance), axis=-1)


def ciede2000_lab(lab_1, lab_2) -> np.ndarray:
    """Per-colour CIEDE2000 (:func:`_ciede2000_of`) of Lab arrays (..., 3), in float64 NumPy."""
    lab_1, lab_2 = np.asarray(lab_1, dtype=np.float64), np.asarray(lab_2, dtype=np.float64)
    return _ciede2000_of(_NumPy, *(lab_1[..., i] for i in range(3)), *(lab_2[..., i] for i in range(3)))


def _to_drjit(array, channels: int):
    """The channels of ``array`` (..., channels) as Dr.Jit arrays: one transfer of the whole
    array and a gather per channel in the kernel that uses them (a NumPy copy of each channel
    cost more than the kernel)."""
    import drjit as dr
    from drjit.llvm import Float, UInt32

    flat = np.ascontiguousarray(array, dtype=np.float32).reshape(-1)
    values = Float(flat)
    first = dr.arange(UInt32, flat.size // channels) * channels
    return [dr.gather(Float, values, first + i) for i in range(channels)]


def ciede2000_fast(first, second, white_luminance: float | None = None) -> np.ndarray:
    """Per-pixel CIEDE2000 of (..., 3) arrays as one Dr.Jit kernel in float32 (about 20x the
    NumPy float64 :func:`ciede2000_lab` on two cores; they agree to about 1e-4): of Lab arrays
    when ``white_luminance`` is ``None``, else of linear-sRGB colours over that white (Lab
    computed in the same kernel, :func:`_lab_of`). The error budget's figures use it; float32
    moves them by rounding, far below their noise."""
    shape = np.shape(first)[:-1]
    if int(np.prod(shape)) == 0:
        return np.zeros(shape)
    x = _DrJit()
    one, two = _to_drjit(first, 3), _to_drjit(second, 3)
    if white_luminance is not None:
        one, two = _lab_of(x, *one, white_luminance), _lab_of(x, *two, white_luminance)
    return np.asarray(_ciede2000_of(x, *one, *two), dtype=np.float64).reshape(shape)


def ciede2000_of_pairs(images, pairs, white_luminance: float) -> list:
    """Per-pixel CIEDE2000 of colour pairs made from ``images`` in one Dr.Jit kernel.

    ``images``: arrays (..., 3) of one shape; ``pairs(*channels)``: from each image's channels
    (lists of three Dr.Jit arrays) the colours to compare, a list of ``(low, high)`` channel
    lists; ``white_luminance``: Lab's white (as :func:`ciede2000_fast`). Returns one float64
    array (...) per pair, in float32 precision."""
    import drjit as dr

    shape = np.shape(images[0])[:-1]
    if int(np.prod(shape)) == 0:
        return [np.zeros(shape) for _ in pairs(*([[0.0] * 3] * len(images)))]
    x = _DrJit()
    out = [_ciede2000_of(x, *_lab_of(x, *low, white_luminance), *_lab_of(x, *high, white_luminance))
           for low, high in pairs(*(_to_drjit(image, 3) for image in images))]
    dr.eval(*out)
    return [np.asarray(d, dtype=np.float64).reshape(shape) for d in out]


class LabCache:
    """Lab of each image computed once (:func:`lab`): ``of(image, white)`` converts an array the
    first time it is asked for at that white and returns the same Lab after. Keyed by the
    array's identity, which it keeps alive; for images that do not change in place."""

    def __init__(self):
        self._labs: dict = {}

    def of(self, image, white: float) -> np.ndarray:
        key = (id(image), float(white))
        if key not in self._labs:
            self._labs[key] = (image, lab(image, white))
        return self._labs[key][1]


def _lab(rgb: np.ndarray, white_luminance: float) -> np.ndarray:
    return lab(rgb, white_luminance)


def ciede2000_of(reference, test, white: float) -> np.ndarray:
    """Per-pixel CIEDE2000 (Sharma, Wu & Dalal 2005) of linear-sRGB colours ``reference`` and
    ``test`` (arrays (..., 3), negative values allowed), both divided by the luminance
    ``white`` (Lab's reference white, D65)."""
    return ciede2000_lab(lab(reference, white), lab(test, white))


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
    lab_ref = _lab(reference[mask], white)
    lab_tests = _lab(np.stack([test[mask] for test in tests]), white)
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
