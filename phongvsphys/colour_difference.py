"""Colour differences of linear-sRGB colours: CIE Lab (CIE 15:2004, D65 white) and CIEDE2000
(Sharma, Wu & Dalal, "The CIEDE2000 color-difference formula: implementation notes,
supplementary test data, and mathematical observations", 2005).

Each formula is written once, over an object that supplies the array operations: NumPy in
float64 (:func:`lab`, :func:`ciede2000_lab`, :func:`ciede2000_of`), or Dr.Jit in float32, one
kernel from RGB to Delta E00 (:func:`ciede2000_fast`, :func:`ciede2000_of_pairs`). The matrix
and formula are colour-science's (``colour.RGB_to_XYZ(rgb, "sRGB")``, ``colour.XYZ_to_Lab``,
``colour.delta_E(method="CIE 2000")``; tests/test_metrics_lab.py checks them against it).
"""

from __future__ import annotations

import numpy as np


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
    minimum = staticmethod(np.minimum)

    @staticmethod
    def value(number: float):
        return number


class _DrJit:
    """The same operations in Dr.Jit (LLVM, float32, vectorised over the machine's cores)."""

    def __init__(self):
        import drjit as dr
        self.where, self.sqrt, self.cbrt, self.atan2 = dr.select, dr.sqrt, dr.cbrt, dr.atan2
        self.sin, self.cos, self.exp, self.abs = dr.sin, dr.cos, dr.exp, dr.abs
        self.minimum = dr.minimum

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
#: Chroma beyond which CIEDE2000's C^7 / (C^7 + 25^7) is 1 to float64's precision ((25 / C)^7
#: = 6e-26) and below which float32's C^7 is finite (1e35): a colour far outside Lab's range
#: (a render 10^5 times brighter than its white, or the estimator's colours below zero) gets
#: the ratio's limit instead of inf / inf.
_CHROMA_CAP = 1e5


def _ciede2000_of(x, l_1, a_1, b_1, l_2, a_2, b_2):
    """CIEDE2000 (Sharma, Wu & Dalal, "The CIEDE2000 color-difference formula: implementation
    notes, supplementary test data, and mathematical observations", 2005, eqs. 1-22,
    k_L = k_C = k_H = 1) of Lab channels, with the array operations ``x``: colour-science's
    ``delta_E_CIE2000``, branch for branch."""
    def hue(b, a):  # degrees in 0..360, 0 where achromatic (eq. 4)
        h = x.atan2(b, a) * _DEGREES
        return x.where((b == 0) & (a == 0), 0.0, x.where(h < 0.0, h + 360.0, h))

    # C^7 / (C^7 + 25^7) with C at most _CHROMA_CAP: the same ratio (1 to float64's precision
    # beyond it), where float32's C^7 would be infinite and the ratio NaN.
    c_bar_7 = x.minimum(0.5 * (x.sqrt(a_1 * a_1 + b_1 * b_1) + x.sqrt(a_2 * a_2 + b_2 * b_2)), _CHROMA_CAP) ** 7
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
    c_bar_p_7 = x.minimum(c_bar_p, _CHROMA_CAP) ** 7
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
    if int(np.prod(shape)) == 0:  # no pixels: as many empty maps as ``pairs`` makes (asked of plain zeros)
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


def ciede2000_of(reference, test, white: float) -> np.ndarray:
    """Per-pixel CIEDE2000 (Sharma, Wu & Dalal 2005) of linear-sRGB colours ``reference`` and
    ``test`` (arrays (..., 3), negative values allowed), both divided by the luminance
    ``white`` (Lab's reference white, D65)."""
    return ciede2000_lab(lab(reference, white), lab(test, white))
