"""A spot light's directional falloff, as objects: OpenGL's ``cos^e`` and Mitsuba's ramp.

Each falloff gives the factor by which a spot light's intensity is scaled in a direction
that makes angle ``a`` with its axis, inside a cone of half-angle ``cutoff``; a cutoff of 180
degrees means "not a spotlight" (factor 1 everywhere, OpenGL's rule, kept for both). The
formulas are :func:`~phongvsphys.model.terms.spot_falloff_opengl` (OpenGL 2.1 specification,
section 2.14.1) and :func:`~phongvsphys.model.terms.spot_falloff_mitsuba` (Mitsuba 3's
``spot`` emitter). :meth:`MitsubaSpotFalloff.lecture_exponent` is the one rule that gives the
lecture's (OpenGL's) exponent for a spot whose falloff is Mitsuba's.
"""

from __future__ import annotations

import functools
import math

import drjit as dr

from .terms import spot_falloff_mitsuba, spot_falloff_opengl

#: Directions at which the lecture's exponent is fitted, evenly spaced in cos(a) inside the cone.
SPOT_FIT_SAMPLES = 401

#: OpenGL's range of spot exponents (glLight, OpenGL 2.1 specification, section 2.14.2).
OPENGL_EXPONENT_RANGE = (0.0, 128.0)


def _like(value, array):
    """``value`` as an opaque scalar of ``array``'s JIT type (a new value then reuses the
    compiled kernel instead of being baked in as a literal), or as itself off the JIT."""
    if dr.is_jit_v(array):
        return dr.opaque(type(array), float(value))
    return value


class SpotFalloff:
    """A spot's directional factor; :meth:`factor` gives it for ``cos a`` in a cone."""

    def factor(self, cos_angle, cutoff_deg):
        """The factor at ``cos_angle`` (a Dr.Jit array: cosine of the angle between the spot
        axis and the direction from the light to the point) for a cone of half-angle
        ``cutoff_deg`` degrees (0..90, or 180: not a spot)."""
        raise NotImplementedError


class OpenGLSpotFalloff(SpotFalloff):
    """OpenGL's spot factor ``((cos a)+)^e`` inside the cone, 0 outside (the lecture's spot).

    Parameter ``exponent``: OpenGL's spot exponent ``e`` (GL_SPOT_EXPONENT, >= 0).
    """

    def __init__(self, exponent: float):
        self.exponent = float(exponent)

    def factor(self, cos_angle, cutoff_deg):
        return spot_falloff_opengl(cos_angle, _like(cutoff_deg, cos_angle), _like(self.exponent, cos_angle))

    def __repr__(self):
        return f"OpenGLSpotFalloff(exponent={self.exponent!r})"


class MitsubaSpotFalloff(SpotFalloff):
    """Mitsuba 3's ``spot`` falloff: 1 inside ``beam_width``, linear in angle to 0 at the cutoff.

    Parameter ``beam_width_deg``: Mitsuba's ``beam_width`` in degrees (<= the cutoff).
    """

    def __init__(self, beam_width_deg: float):
        self.beam_width_deg = float(beam_width_deg)

    def factor(self, cos_angle, cutoff_deg):
        to_rad = math.pi / 180.0
        cutoff = _like(cutoff_deg, cos_angle)
        ramp = spot_falloff_mitsuba(cos_angle, cutoff * to_rad, _like(self.beam_width_deg, cos_angle) * to_rad)
        return dr.select(cutoff >= 180.0, 1.0, ramp)  # 180: not a spot (OpenGL's rule, kept everywhere)

    def mean_squared_difference(self, cutoff_deg: float, exponent: float, samples: int = SPOT_FIT_SAMPLES) -> float:
        """Mean over the cone of ``(OpenGL's cos^e - this falloff)^2``, at ``samples`` directions
        evenly spaced in ``cos a`` (evenly spaced in solid angle) between the cutoff and the axis.

        Parameters: ``cutoff_deg``, the cone's half-angle (0 < cutoff <= 90); ``exponent``, e.
        Needs a JIT Mitsuba variant (the falloffs are evaluated as one Dr.Jit array).
        """
        import mitsuba as mi

        # The cone's edge enters opaque, so that the fit of another spot reuses the kernel.
        edge = dr.opaque(mi.Float, math.cos(math.radians(cutoff_deg)))
        cos_angle = edge + (1.0 - edge) * dr.arange(mi.Float, samples) * (1.0 / (samples - 1))
        difference = OpenGLSpotFalloff(exponent).factor(cos_angle, cutoff_deg) - self.factor(cos_angle, cutoff_deg)
        return float(dr.mean(dr.square(difference))[0])

    def lecture_exponent(self, cutoff_deg: float) -> float:
        """The exponent ``e`` of the lecture's ``cos^e`` (with the same hard cutoff) closest to
        this falloff: ``e`` in OpenGL's range 0..128 minimising :meth:`mean_squared_difference`
        (by golden-section search, Kiefer 1953, to 1e-6). 0 for a cutoff of 0 or 180 degrees
        (no cone, or not a spot). Parameter ``cutoff_deg``: the cone's half-angle."""
        return _fitted_exponent(float(cutoff_deg), self.beam_width_deg)

    def __repr__(self):
        return f"MitsubaSpotFalloff(beam_width_deg={self.beam_width_deg!r})"


@functools.lru_cache(maxsize=256)
def _fitted_exponent(cutoff_deg: float, beam_width_deg: float) -> float:
    """:meth:`MitsubaSpotFalloff.lecture_exponent`, computed once per (cutoff, beam width)."""
    if not 0.0 < cutoff_deg <= 90.0:
        return 0.0
    falloff = MitsubaSpotFalloff(beam_width_deg)
    return _golden_section(lambda e: falloff.mean_squared_difference(cutoff_deg, e), *OPENGL_EXPONENT_RANGE)


def _golden_section(loss, low: float, high: float, tolerance: float = 1e-6) -> float:
    """The minimiser of a unimodal ``loss`` on [``low``, ``high``] to ``tolerance``: golden-section
    search (Kiefer, "Sequential minimax search for a maximum", 1953), one evaluation a step."""
    ratio = (math.sqrt(5.0) - 1.0) / 2.0
    a, b = low, high
    c, d = b - ratio * (b - a), a + ratio * (b - a)
    loss_c, loss_d = loss(c), loss(d)
    while b - a > tolerance:
        if loss_c <= loss_d:
            b, d, loss_d = d, c, loss_c
            c = b - ratio * (b - a)
            loss_c = loss(c)
        else:
            a, c, loss_c = c, d, loss_d
            d = a + ratio * (b - a)
            loss_d = loss(d)
    return 0.5 * (a + b)
