"""An area light on a triangle mesh: Mitsuba's ``area`` emitter on a ``ply`` / ``obj`` mesh
or on its ``cube``, as OBJ files bring emissive geometry.

It is sampled as Mitsuba samples a mesh emitter (``Mesh::sample_position``): a triangle
chosen with probability proportional to its area (Mitsuba's ``DiscreteDistribution``), then
a point uniform in that triangle (:func:`phongvsphys.model.square_to_triangle`), so every
point of the surface is equally likely; the emitting side is the interpolated vertex normal
where the mesh has vertex normals and the face normal ``(p1 - p0) x (p2 - p0)`` where not.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import drjit as dr
import mitsuba as mi
import numpy as np

from .. import model
from .area import SurfaceLight
from .base import Incidence
from .values import colour, count, opaque_point, opaque_scalar, opaque_vector, store

#: Below this fraction of the area, the mesh's net normal ``sum_f A_f n_f`` counts as zero:
#: the mesh is closed (or nearly), and the lecture's point light at its centre has no side.
CLOSED_FRACTION = 1e-6


def _triangles(value, name: str) -> np.ndarray:
    """An (F, 3, 3) read-only float64 array of triangles of finite corners."""
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a sequence of triangles, three 3-vectors each, got {value!r}") from None
    if array.ndim != 3 or array.shape[1:] != (3, 3):
        raise ValueError(f"{name} must be a sequence of triangles, three 3-vectors each, got shape {array.shape}")
    finite = np.isfinite(array).all(axis=(1, 2))
    if not finite.all():
        index = int(np.argmin(finite))
        raise ValueError(f"{name}[{index}] must be finite, got {array[index].tolist()!r}")
    array = np.array(array)  # a copy of its own, which nobody else can change
    array.flags.writeable = False
    return array


@dataclass(frozen=True, eq=False)
class MeshAreaLight(SurfaceLight):
    """A one-sided Lambertian emitter of constant ``radiance`` on a triangle mesh.

    Parameters: ``triangles``, a sequence of triangles, each three corner points (the face
    normal ``(p1 - p0) x (p2 - p0)`` is the emitting side); ``radiance``, the emitted radiance
    (a colour); ``normals``, optional per-corner unit normals of the same shape (then the
    emitting side is their interpolation, as Mitsuba's for meshes with vertex normals);
    ``samples``, how many quadrature points :meth:`sample_points` places on it (>= 1);
    ``ambient``, ``specular``: as for :class:`~phongvsphys.lights.DirectionalLight`. The
    mesh must have a positive area; degenerate triangles are never sampled.

    ``triangles`` and ``normals`` are stored as read-only (F, 3, 3) NumPy arrays (a mesh may
    have many triangles); equality and hashing compare their values.
    """

    triangles: np.ndarray = field(repr=False)
    radiance: tuple
    normals: np.ndarray | None = field(default=None, repr=False)
    samples: int = 64
    ambient: tuple = 0.0
    specular: tuple | None = None

    def __post_init__(self):
        store(self, "triangles", _triangles(self.triangles, "triangles"))
        if not len(self.triangles):
            raise ValueError("triangles must hold at least one triangle, got none")
        if self.normals is not None:
            store(self, "normals", _triangles(self.normals, "normals"))
            if len(self.normals) != len(self.triangles):
                raise ValueError(f"normals must give three corner normals for each of the {len(self.triangles)} "
                                 f"triangles, got {len(self.normals)}")
        if not self.area > 0.0:
            raise ValueError(f"the mesh's area must be > 0 (its {len(self.triangles)} triangles are all degenerate)")
        store(self, "radiance", colour(self.radiance, "radiance"))
        store(self, "samples", count(self.samples, "samples"))
        store(self, "ambient", colour(self.ambient, "ambient"))
        store(self, "specular", colour(self.radiance if self.specular is None else self.specular, "specular"))

    @classmethod
    def from_arrays(cls, positions, faces, radiance, normals=None, samples: int = 64, ambient=0.0, specular=None):
        """A mesh light from vertex ``positions`` (V, 3), vertex indices ``faces`` (F, 3) and
        optional vertex ``normals`` (V, 3), as Mitsuba's meshes store them; the other
        parameters as for :class:`MeshAreaLight`."""
        positions = np.asarray(positions, dtype=np.float64).reshape(-1, 3)
        faces = np.asarray(faces, dtype=np.int64).reshape(-1, 3)
        if faces.size and (faces.min() < 0 or faces.max() >= len(positions)):
            raise ValueError(f"faces must index the {len(positions)} vertices, got indices "
                             f"{faces.min()}..{faces.max()}")
        corner_normals = None
        if normals is not None:
            corner_normals = np.asarray(normals, dtype=np.float64).reshape(-1, 3)[faces]
        return cls(positions[faces], radiance, normals=corner_normals, samples=samples,
                   ambient=ambient, specular=specular)

    def _key(self) -> tuple:
        normals = None if self.normals is None else self.normals.tobytes()
        return (self.triangles.shape, self.triangles.tobytes(), normals, self.radiance, self.samples, self.ambient,
                self.specular)

    def __eq__(self, other):
        return type(other) is type(self) and self._key() == other._key()

    def __hash__(self):
        return hash(self._key())

    def __repr__(self):
        return (f"MeshAreaLight({len(self.triangles)} triangles, area={self.area!r}, radiance={self.radiance!r}, "
                f"normals={'per corner' if self.normals is not None else 'of the faces'}, samples={self.samples!r})")

    @functools.cached_property
    def _geometry(self):
        """NumPy views: corners (F, 3, 3), face areas (F,), unit face normals (F, 3) oriented
        as the corner normals where given, and corner normals (F, 3, 3) or ``None``."""
        corners = self.triangles
        doubled = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
        length = np.linalg.norm(doubled, axis=1)
        face_normals = doubled / np.maximum(length, 1e-300)[:, None]
        corner_normals = self.normals
        if corner_normals is not None:  # the emitting side follows the vertex normals
            side = np.sign(np.einsum("fj,fj->f", face_normals, corner_normals.sum(axis=1)))
            face_normals = face_normals * np.where(side == 0.0, 1.0, side)[:, None]
        return corners, 0.5 * length, face_normals, corner_normals

    @property
    def area(self) -> float:
        """Surface area: the sum of the triangles' ``|(p1 - p0) x (p2 - p0)| / 2``."""
        return float(self._geometry[1].sum())

    @property
    def center(self) -> tuple[float, float, float]:
        """The area-weighted centroid ``sum_f A_f c_f / sum_f A_f`` (``c_f`` a triangle's centroid)."""
        corners, areas, _, _ = self._geometry
        return tuple(float(c) for c in (areas[:, None] * corners.mean(axis=1)).sum(axis=0) / areas.sum())

    @property
    def net_normal(self) -> tuple[float, float, float]:
        """``sum_f A_f n_f``: its length along a direction ``w`` is the area that the mesh shows
        along ``w`` where all its faces face ``w`` (all of a flat mesh's area along its normal)."""
        _, areas, normals, _ = self._geometry
        return tuple(float(c) for c in (areas[:, None] * normals).sum(axis=0))

    @property
    def closed(self) -> bool:
        """Whether the net normal vanishes (a closed mesh such as a cube): no side to emit on."""
        return math.sqrt(sum(c * c for c in self.net_normal)) <= CLOSED_FRACTION * self.area

    @property
    def centre_normal(self) -> tuple[float, float, float]:
        """The unit net normal (:attr:`net_normal`); ``(0, 0, 0)`` for a closed mesh."""
        net = self.net_normal
        length = math.sqrt(sum(c * c for c in net))
        return (0.0, 0.0, 0.0) if self.closed else tuple(c / length for c in net)

    def centre_emission(self, points) -> Incidence:
        """The lecture's point light at the area-weighted centroid, seen from ``points``.

        A mesh with a side emits on it with the area it shows, ``(n . -L)+ |sum_f A_f n_f|``
        (the whole area for a flat mesh, as :class:`~phongvsphys.lights.AreaLight`); a closed
        mesh emits to every side with its mean projected area ``A / 4`` (Cauchy's formula for
        a convex body).
        """
        to_light, distance = model.unit_and_length(mi.Vector3f(opaque_point(self.center) - points))
        if self.closed:
            ones = dr.full(mi.Float, 1.0, dr.width(points))
            return Incidence(to_light, distance, True, ones, ones * opaque_scalar(0.25 * self.area))
        cosine = dr.maximum(dr.dot(opaque_vector(self.centre_normal), -to_light), 0.0)
        net = math.sqrt(sum(c * c for c in self.net_normal))
        return Incidence(to_light, distance, True, cosine, cosine * opaque_scalar(net))

    def surface_at(self, u, v):
        corners, areas, face_normals, corner_normals = self._geometry
        triangle, u_within = mi.DiscreteDistribution(mi.Float(areas.astype(np.float32))).sample_reuse(u)
        b1, b2 = model.square_to_triangle(u_within, v)
        b0 = 1.0 - b1 - b2

        def corner(table, k, kind):
            return dr.gather(kind, kind(np.ascontiguousarray(table[:, k].T.astype(np.float32))), triangle)

        point = (corner(corners, 0, mi.Point3f) * b0 + corner(corners, 1, mi.Point3f) * b1
                 + corner(corners, 2, mi.Point3f) * b2)
        if corner_normals is None:
            normal = dr.gather(mi.Vector3f, mi.Vector3f(np.ascontiguousarray(face_normals.T.astype(np.float32))),
                               triangle)
        else:
            normal = dr.normalize(corner(corner_normals, 0, mi.Vector3f) * b0 + corner(corner_normals, 1, mi.Vector3f)
                                  * b1 + corner(corner_normals, 2, mi.Vector3f) * b2)
        return mi.Point3f(point), normal
