"""The lecture's lights without a surface: ambient, directional, point and spot lights.

The lecture names them: ambient, directional ("a good approximation to sunlight"), point,
and spot lights ("point sources whose intensity falls off directionally"). Every light but
the ambient one carries OpenGL's three colours per light (OpenGL 2.1 specification, section
2.14.1, Table 2.11): ``intensity``, ``ambient`` (default 0, glLight's) and ``specular``
(``None``: equal to ``intensity``).
"""

from __future__ import annotations

from dataclasses import dataclass

import drjit as dr
import mitsuba as mi

from .. import model
from .base import Incidence, Light
from .values import (attenuation, colour, finite_float, light_colours, non_negative, normalize, opaque_point,
                     opaque_vector, store, vector)

#: The largest spot exponent glLight accepts (OpenGL 2.1 specification, section 2.14.2).
OPENGL_MAX_EXPONENT = 128.0


def _positional_incidence(position, points) -> Incidence:
    to_light, distance = model.unit_and_length(mi.Vector3f(opaque_point(position) - points))
    return Incidence(to_light, distance, positional=True)


@dataclass(frozen=True)
class AmbientLight(Light):
    """The lecture's ambient light source: ``I_reflected = k_ambient I_ambient`` everywhere.

    Parameter ``intensity``: the colour ``I_ambient`` (float or RGB), >= 0. In the ``opengl``
    convention it is the light model's global ambient ``a_cs``; in the ``physical`` one, the
    radiance of a constant environment (Mitsuba's ``constant`` emitter).
    """

    intensity: tuple = 0.0

    is_ambient = True

    def __post_init__(self):
        store(self, "intensity", colour(self.intensity, "intensity"))

    def reflected(self, convention, material, surface, context):
        return 0.0  # its term is the convention's ambient term, made from all ambient lights at once


@dataclass(frozen=True)
class DirectionalLight(Light):
    """Parallel light from infinitely far away.

    Parameters: ``direction``, the way the light *travels* (Mitsuba's ``directional``
    convention), so the unit vector towards the light is ``L = -normalize(direction)``;
    ``intensity``, the light's colour ``I_i`` (the irradiance, in the physical convention);
    ``ambient`` and ``specular``, OpenGL's per-light ambient and specular colours
    (``specular=None``: equal to ``intensity``).
    """

    direction: tuple
    intensity: tuple
    ambient: tuple = 0.0
    specular: tuple | None = None

    def __post_init__(self):
        store(self, "direction", vector(self.direction, "direction", nonzero=True))
        store(self, "intensity", colour(self.intensity, "intensity"))
        light_colours(self)

    @property
    def to_light(self) -> tuple[float, float, float]:
        """The unit vector towards the light, ``L = -normalize(direction)``."""
        return tuple(-c for c in normalize(self.direction))

    def incidence(self, points) -> Incidence:
        """The same direction from every point of ``points`` (mi.Point3f), at infinity."""
        width = dr.width(points)
        return Incidence(dr.zeros(mi.Vector3f, width) + opaque_vector(self.to_light),
                         dr.full(mi.Float, dr.inf, width), positional=False)


@dataclass(frozen=True)
class PointLight(Light):
    """A point light, emitting equally in all directions from ``position``.

    Parameters: ``position``; ``intensity`` (the light's colour ``I_i``; W/sr in the physical
    convention, as Mitsuba's ``point`` emitter); ``attenuation``, the lecture's
    ``(c1, c2, c3)`` in ``f_att = 1/(c1 + c2 d + c3 d^2)`` (OpenGL's constant, linear and
    quadratic attenuation; default ``(1, 0, 0)``: none, glLight's default); ``ambient``,
    ``specular``: as for :class:`DirectionalLight`.
    """

    position: tuple
    intensity: tuple
    attenuation: tuple = (1.0, 0.0, 0.0)
    ambient: tuple = 0.0
    specular: tuple | None = None

    def __post_init__(self):
        store(self, "position", vector(self.position, "position"))
        store(self, "intensity", colour(self.intensity, "intensity"))
        store(self, "attenuation", attenuation(self.attenuation))
        light_colours(self)

    def incidence(self, points) -> Incidence:
        """Unit directions and distances from ``points`` (mi.Point3f) to the light."""
        return _positional_incidence(self.position, points)


@dataclass(frozen=True)
class SpotLight(Light):
    """A point light whose intensity falls off with the angle from its axis ``direction``.

    Parameters: ``position``; ``direction``, the spot axis (the way the light travels,
    like Mitsuba's ``spot`` local +z); ``intensity``; ``cutoff_deg``, the cone's half-angle in
    degrees, 0..90, or 180 meaning "not a spotlight" (OpenGL's rule: the factor is then 1
    everywhere); ``exponent``, OpenGL's spot exponent ``e`` (factor ``(cos a)^e`` inside the
    cone); ``beam_width_deg``, Mitsuba's ``beam_width`` (factor 1 inside it, linear in angle
    down to 0 at the cutoff). Give at most one of ``exponent`` and ``beam_width_deg``; with
    neither, the falloff is Mitsuba's with its default ``beam_width = 0.75 cutoff``.
    ``attenuation``, ``ambient``, ``specular``: as for :class:`PointLight`;
    ``lecture_spot_exponent``: the lecture's ``cos^e`` exponent for a spot with Mitsuba's
    falloff (default: :meth:`phongvsphys.model.MitsubaSpotFalloff.lecture_exponent`).

    The falloff is an object of :mod:`phongvsphys.model.falloffs` (:attr:`spot_falloff`); the
    ``opengl`` convention can only express OpenGL's and uses ``exponent`` (default 0) there.
    """

    position: tuple
    direction: tuple
    intensity: tuple
    cutoff_deg: float
    exponent: float | None = None
    beam_width_deg: float | None = None
    attenuation: tuple = (1.0, 0.0, 0.0)
    ambient: tuple = 0.0
    specular: tuple | None = None
    lecture_spot_exponent: float | None = None

    def __post_init__(self):
        store(self, "position", vector(self.position, "position"))
        store(self, "direction", vector(self.direction, "direction", nonzero=True))
        if self.lecture_spot_exponent is not None:
            store(self, "lecture_spot_exponent", non_negative(self.lecture_spot_exponent, "lecture_spot_exponent"))
        store(self, "intensity", colour(self.intensity, "intensity"))
        cutoff = finite_float(self.cutoff_deg, "cutoff_deg")
        if not (0.0 <= cutoff <= 90.0 or cutoff == 180.0):
            raise ValueError(f"cutoff_deg must be in 0..90 or exactly 180 (not a spot), got {self.cutoff_deg!r}")
        store(self, "cutoff_deg", cutoff)
        if self.exponent is not None and self.beam_width_deg is not None:
            raise ValueError(f"give either exponent (OpenGL falloff) or beam_width_deg (Mitsuba falloff), "
                             f"not both: exponent={self.exponent!r}, beam_width_deg={self.beam_width_deg!r}")
        if self.exponent is not None:
            store(self, "exponent", non_negative(self.exponent, "exponent"))
        if self.beam_width_deg is not None:
            beam = non_negative(self.beam_width_deg, "beam_width_deg")
            if beam > cutoff:
                raise ValueError(f"beam_width_deg must be <= cutoff_deg={cutoff!r}, got {self.beam_width_deg!r}")
            store(self, "beam_width_deg", beam)
        store(self, "attenuation", attenuation(self.attenuation))
        light_colours(self)

    def incidence(self, points) -> Incidence:
        """Unit directions and distances from ``points`` (mi.Point3f) to the light."""
        return _positional_incidence(self.position, points)

    @property
    def spot_falloff(self) -> model.SpotFalloff:
        """The light's own falloff: OpenGL's ``cos^e`` when it has an ``exponent``, else Mitsuba's ramp."""
        if self.exponent is not None:
            return model.OpenGLSpotFalloff(self.exponent)
        return model.MitsubaSpotFalloff(self.beam_width)

    @property
    def falloff(self) -> str:
        """The name of :attr:`spot_falloff`'s kind: ``"opengl"`` or ``"mitsuba"``."""
        return "opengl" if self.exponent is not None else "mitsuba"

    @property
    def beam_width(self) -> float:
        """Mitsuba's beam width in degrees: ``beam_width_deg``, or 0.75 of the cutoff (its default)."""
        return self.beam_width_deg if self.beam_width_deg is not None else 0.75 * self.cutoff_deg

    @property
    def lecture_exponent(self) -> float:
        """The exponent ``e`` of the lecture's (OpenGL's) ``cos^e`` falloff for this spot.

        ``exponent`` when the light has one, else ``lecture_spot_exponent`` when given (a
        scene can state the lecture's exponent), else the one rule for a spot with Mitsuba's
        falloff, :meth:`phongvsphys.model.MitsubaSpotFalloff.lecture_exponent` (the ``e``
        closest to it in the mean square over the cone). The lecture's spot keeps the hard cutoff.
        """
        if self.exponent is not None:
            return self.exponent
        if self.lecture_spot_exponent is not None:
            return self.lecture_spot_exponent
        return model.MitsubaSpotFalloff(self.beam_width).lecture_exponent(self.cutoff_deg)

    @property
    def axis(self) -> tuple[float, float, float]:
        """The unit spot axis, ``normalize(direction)``."""
        return normalize(self.direction)

    def _cosine(self, incidence):
        """Cosine of the angle between the spot axis and the direction from the light to the points."""
        return dr.dot(-incidence.to_light, opaque_vector(self.axis))

    def own_falloff(self, incidence):
        return self.spot_falloff.factor(self._cosine(incidence), self.cutoff_deg)

    def lecture_falloff(self, incidence):
        return model.OpenGLSpotFalloff(self.lecture_exponent).factor(self._cosine(incidence), self.cutoff_deg)

    def opengl_falloff(self, incidence):
        return model.OpenGLSpotFalloff(self.exponent or 0.0).factor(self._cosine(incidence), self.cutoff_deg)

    def check_opengl(self, name: str) -> None:
        if (self.exponent or 0.0) > OPENGL_MAX_EXPONENT:
            raise ValueError(f"{name}.exponent must be in 0..128 for the opengl convention, got {self.exponent!r}")

