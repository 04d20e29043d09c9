"""Area lights: one-sided Lambertian emitters of constant radiance on a surface.

:class:`SurfaceLight` holds what every area light shares: its quadrature points, where a
point of its surface is seen from the shading points (:meth:`SurfaceLight.emission_at`), and
the lecture's rule of an area light as a point light at its centre
(:meth:`SurfaceLight.centre_emission`). :class:`AreaLight` is a rectangle or an ellipse (the
lecture's "2-D emissive surface, usually a disc or polygon");
:class:`~phongvsphys.lights.mesh.MeshAreaLight` a triangle mesh.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import drjit as dr
import mitsuba as mi
import numpy as np

from .. import model
from .base import Incidence, Light
from .values import (colour, count, cross, finite_float, normalize, opaque_point, opaque_scalar, opaque_vector,
                     store, vector)

#: The shapes of :class:`AreaLight`: the map from the unit square onto each, uniform in area,
#: and the area of each in units of ``|half_u x half_v|``.
AREA_SHAPE_MAPS = {"rectangle": (model.square_to_rectangle, 4.0), "disk": (model.square_to_disk, math.pi)}
AREA_SHAPES = tuple(AREA_SHAPE_MAPS)


def emitter_cosine(normal, to_light):
    """``(n_e . -L)+``: a one-sided emitter lights only the points on the side its normal faces."""
    return dr.maximum(dr.dot(normal, -to_light), 0.0)


class SurfaceLight(Light):
    """What every area light shares (its fields: ``radiance``, ``samples``, ``ambient``,
    ``specular``; its geometry: :meth:`surface_at`, :attr:`area`, :attr:`center`)."""

    def reflected(self, convention, material, surface, context):
        return convention.area_light(material, self, surface, context)

    def terms_per_point(self, samples_per_point: int) -> int:
        return self.samples if self.samples <= samples_per_point else 1

    # The light's "intensity" is its radiance: lets code treat every light's colour alike.
    @property
    def intensity(self) -> tuple[float, float, float]:
        """The light's colour, i.e. its ``radiance``."""
        return self.radiance

    def surface_at(self, u, v):
        """The point of the light at unit-square coordinates ``(u, v)`` (Dr.Jit Floats), uniform
        in area, and the unit normal of its emitting side there: ``(mi.Point3f, mi.Vector3f)``."""
        raise NotImplementedError

    def point_at(self, u, v):
        """The point of the light at unit-square coordinates ``(u, v)``, uniform in area."""
        return self.surface_at(u, v)[0]

    def emission_at(self, u, v, points) -> Incidence:
        """Where the light's point ``(u, v)`` is seen from ``points`` (one ``(u, v)`` per point)."""
        position, normal = self.surface_at(u, v)
        to_light, distance = model.unit_and_length(mi.Vector3f(position - points))
        cosine = emitter_cosine(normal, to_light)
        return Incidence(to_light, distance, True, cosine, cosine * opaque_scalar(self.area))

    def centre_emission(self, points) -> Incidence:
        """The lecture's area light, a point light at :attr:`center`, seen from ``points``: it
        lights the side its :attr:`centre_normal` faces, with the intensity of the whole
        surface, ``L_e A (n . -L)+``."""
        to_light, distance = model.unit_and_length(mi.Vector3f(opaque_point(self.center) - points))
        cosine = emitter_cosine(opaque_vector(self.centre_normal), to_light)
        return Incidence(to_light, distance, True, cosine, cosine * opaque_scalar(self.area))

    @property
    def centre_normal(self) -> tuple[float, float, float]:
        """The normal the lecture's point light at the centre emits along: :attr:`normal`."""
        return self.normal

    def sample_uv(self) -> np.ndarray:
        """The light's ``samples`` quadrature points in its unit square: an (S, 2) array.

        The 2-D Hammersley set ``u_k = (k + 1/2)/S``, ``v_k`` = the base-2 radical inverse of
        ``k`` (shifted by ``1/(2S)``), which puts exactly one point in each of S strips in both
        axes (a (0, m, 2)-net when S is a power of two); Keller, "Quasi-Monte Carlo methods in
        computer graphics", 1995. A random toroidal shift of the whole set (Cranley & Patterson
        1976) keeps that stratification and makes every point uniform: the evaluator's sampled
        area lights use it.
        """
        k = np.arange(self.samples, dtype=np.uint64)
        u = (k + 0.5) / self.samples
        v = np.zeros(self.samples)
        bits, scale = k.copy(), 0.5
        while np.any(bits):  # radical inverse, one binary digit per pass (about log2 S passes)
            v += (bits & 1) * scale
            bits >>= np.uint64(1)
            scale *= 0.5
        return np.stack([u, np.mod(v + 0.5 / self.samples, 1.0)], axis=-1)

    def sample_points(self) -> np.ndarray:
        """:meth:`sample_uv` mapped onto the light by :meth:`point_at`: an (S, 3) array.

        Each point stands for ``area / S`` of the surface. Deterministic, so shading with
        them is noise-free and repeatable.
        """
        u, v = self.sample_uv().T
        return np.asarray(self.point_at(mi.Float(u), mi.Float(v)), dtype=np.float64).T


@dataclass(frozen=True)
class AreaLight(SurfaceLight):
    """A one-sided Lambertian emitter of constant ``radiance`` on a rectangle or an ellipse.

    Parameters: ``center``; ``half_u``, ``half_v``, the half-edge vectors (rectangle: the
    points ``center + s half_u + t half_v``, ``s, t`` in [-1, 1]; disk: ``center +
    r cos(phi) half_u + r sin(phi) half_v``, ``r`` in [0, 1]); ``radiance``, the emitted
    radiance (a colour); ``shape``, ``"rectangle"`` or ``"disk"``; ``samples``, how many
    points :meth:`sample_points` places on it (>= 1); ``ambient``, ``specular``: as for
    :class:`~phongvsphys.lights.DirectionalLight`. It emits on the side of
    ``normalize(cross(half_u, half_v))``.

    This is Mitsuba's ``area`` emitter on its ``rectangle`` / ``disk`` shapes, whose local
    geometry is [-1, 1]^2 / the unit disk at z = 0 with normal +z, mapped by ``to_world``:
    ``half_u``, ``half_v`` are the images of the local x and y axes.
    """

    center: tuple
    half_u: tuple
    half_v: tuple
    radiance: tuple
    shape: str = "rectangle"
    samples: int = 64
    ambient: tuple = 0.0
    specular: tuple | None = None

    def __post_init__(self):
        store(self, "center", vector(self.center, "center"))
        store(self, "half_u", vector(self.half_u, "half_u", nonzero=True))
        store(self, "half_v", vector(self.half_v, "half_v", nonzero=True))
        if math.sqrt(sum(c * c for c in cross(self.half_u, self.half_v))) == 0.0:
            raise ValueError(f"half_u and half_v must not be parallel, got half_u={self.half_u!r}, "
                             f"half_v={self.half_v!r}")
        store(self, "radiance", colour(self.radiance, "radiance"))
        if self.shape not in AREA_SHAPES:
            raise ValueError(f"shape must be one of {AREA_SHAPES}, got {self.shape!r}")
        store(self, "samples", count(self.samples, "samples"))
        store(self, "ambient", colour(self.ambient, "ambient"))
        store(self, "specular", colour(self.radiance if self.specular is None else self.specular, "specular"))

    @property
    def normal(self) -> tuple[float, float, float]:
        """The unit normal of the emitting side, ``normalize(cross(half_u, half_v))``."""
        return normalize(cross(self.half_u, self.half_v))

    @property
    def area(self) -> float:
        """Surface area: ``4 |half_u x half_v|`` (rectangle) or ``pi |half_u x half_v|`` (disk)."""
        parallelogram = math.sqrt(sum(c * c for c in cross(self.half_u, self.half_v)))
        return AREA_SHAPE_MAPS[self.shape][1] * parallelogram

    def offsets(self, u, v):
        """Unit-square coordinates (Dr.Jit Floats) as offsets ``(a, b)`` along the half axes,
        uniform in area: :func:`phongvsphys.model.square_to_rectangle` or ``square_to_disk``."""
        return AREA_SHAPE_MAPS[self.shape][0](u, v)

    def surface_at(self, u, v):
        a, b = self.offsets(u, v)
        point = opaque_point(self.center) + a * opaque_vector(self.half_u) + b * opaque_vector(self.half_v)
        return point, dr.zeros(mi.Vector3f, dr.width(point)) + opaque_vector(self.normal)

    @classmethod
    def rectangle(cls, center, edge_u, edge_v, radiance, samples: int = 64, ambient=0.0, specular=None):
        """A rectangle from its centre and two *full* edge vectors (emitting side
        ``cross(edge_u, edge_v)``); the other parameters as for :class:`AreaLight`."""
        edge_u = vector(edge_u, "edge_u", nonzero=True)
        edge_v = vector(edge_v, "edge_v", nonzero=True)
        return cls(center, tuple(0.5 * c for c in edge_u), tuple(0.5 * c for c in edge_v), radiance,
                   shape="rectangle", samples=samples, ambient=ambient, specular=specular)

    @classmethod
    def disk(cls, center, radius, normal, radiance, samples: int = 64, ambient=0.0, specular=None):
        """A circular disk of ``radius`` (> 0) facing ``normal`` (its emitting side).

        The in-plane axes come from Duff et al., "Building an orthonormal basis, revisited"
        (JCGT 2017), the construction Mitsuba's ``coordinate_system`` uses; the other
        parameters are as for :class:`AreaLight`.
        """
        radius = finite_float(radius, "radius")
        if radius <= 0.0:
            raise ValueError(f"radius must be > 0, got {radius!r}")
        n = normalize(vector(normal, "normal", nonzero=True))
        sign = math.copysign(1.0, n[2])
        a = -1.0 / (sign + n[2])
        b = n[0] * n[1] * a
        s = (1.0 + sign * n[0] * n[0] * a, sign * b, -sign * n[0])
        t = (b, sign + n[1] * n[1] * a, -n[1])
        return cls(center, tuple(radius * c for c in s), tuple(radius * c for c in t), radiance,
                   shape="disk", samples=samples, ambient=ambient, specular=specular)
