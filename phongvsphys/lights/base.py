"""What every light shares: :class:`Incidence` (where a light is seen from a batch of points)
and :class:`Light`, the defaults of the light-side terms that only some kinds change.

A light answers, for Dr.Jit arrays of shading points: where it is (:meth:`Light.incidence`),
its own directional factor and the lecture's and OpenGL's (spot lights), its distance
attenuation in the lecture's equation, and which term of a convention shades it
(:meth:`Light.reflected`): behaviour on the objects, as pbrt-v4's lights have it.
"""

from __future__ import annotations

import drjit as dr

from .. import model
from .values import opaque_scalar


class Incidence:
    """Where one light (or one point of an area light) is seen from a batch of points.

    Fields: ``to_light`` L (unit vectors); ``distance`` (``dr.inf`` for directional lights);
    ``positional`` (a Python bool: OpenGL's w != 0); for area lights ``cos_emitter``, the
    emitter's cosine ``(n_e . -L)+``, and ``emitter_area``, its area seen along ``-L`` (the
    factor that turns radiance into intensity); both ``None`` for delta lights.
    """

    def __init__(self, to_light, distance, positional, cos_emitter=None, emitter_area=None):
        self.to_light, self.distance, self.positional = to_light, distance, positional
        self.cos_emitter, self.emitter_area = cos_emitter, emitter_area

    def select(self, mask, other):
        """This incidence where ``mask`` is true, ``other``'s elsewhere (a Python bool or a mask)."""
        if isinstance(mask, bool):
            return self if mask else other
        return Incidence(dr.select(mask, self.to_light, other.to_light), dr.select(mask, self.distance, other.distance),
                         self.positional, dr.select(mask, self.cos_emitter, other.cos_emitter),
                         dr.select(mask, self.emitter_area, other.emitter_area))


class Light:
    """Defaults of the light-side terms; the light kinds override what they change."""

    #: Whether the light is the ambient term (not shaded per light).
    is_ambient = False

    def reflected(self, convention, material, surface, context):
        """This light's term of ``convention`` (a :mod:`phongvsphys.render.conventions` object)."""
        return convention.point_light(material, self, surface, context)

    def terms_per_point(self, samples_per_point: int) -> int:
        """The light's terms in the kernel of one shade call: one, unless the convention sums
        samples one by one at the points' width (up to ``samples_per_point`` of them)."""
        return 1

    def own_falloff(self, incidence):
        """The light's own directional factor (a spot's falloff); 1 for lights without one."""
        return 1.0

    def lecture_falloff(self, incidence):
        """The lecture's directional factor (OpenGL's ``cos^e`` for a spot); 1 otherwise."""
        return 1.0

    def opengl_falloff(self, incidence):
        """OpenGL's spot factor with the light's own exponent; 1 for lights that are no spots."""
        return 1.0

    def attenuation_at(self, distance):
        """The lecture's (and OpenGL's) distance attenuation at ``distance``: ``f_att = 1/(c1
        + c2 d + c3 d^2)`` for lights with attenuation constants, 1 for the others (an area
        light, a directional light)."""
        constants = getattr(self, "attenuation", None)
        if constants is None:
            return 1.0
        return model.distance_attenuation(distance, *[opaque_scalar(c) for c in constants])

    def check_opengl(self, name: str) -> None:
        """Raise ``ValueError`` naming ``name`` where OpenGL (glLight) would reject the light."""
