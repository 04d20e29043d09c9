"""What every convention of :func:`phongvsphys.render.evaluator.shade` shares: the shading
points, the material's values, an area light's (point x sample) pairs, visibility, and the
random numbers. Where each light is seen from the points, and its factors, the lights answer
themselves (:mod:`phongvsphys.lights`).

Why everything enters as an opaque Dr.Jit value: a Python float used in a traced expression
is baked into the kernel as a literal, so a new light position or colour would compile a new
kernel. Light and material values therefore enter through ``dr.opaque`` (device memory);
only the *structure* (the convention, the number and kinds of lights, the lobe, a spot's
falloff kind) changes the kernel.
"""

from __future__ import annotations

import drjit as dr
import mitsuba as mi
import numpy as np

from .. import model
from ..lights import Material, SurfaceLight
from ..lights.values import opaque, opaque_colour, opaque_point, opaque_scalar, shared_array

# The opaque helpers under the short names the conventions use.
_colour, _scalar, _point = opaque_colour, opaque_scalar, opaque_point


def _sum_colours(colours):
    total = [0.0, 0.0, 0.0]
    for c in colours:
        total = [a + b for a, b in zip(total, c)]
    return tuple(total)


def _to_array3(value, kind, name, count=None):
    """A NumPy (N, 3) array or a Dr.Jit 3-array as ``kind`` (mi.Point3f / mi.Vector3f)."""
    if dr.is_array_v(value):
        if dr.size_v(value) != 3:
            raise ValueError(f"{name} must be a Dr.Jit 3-vector array, got {type(value).__name__}")
        result = kind(value)
    else:
        array = np.asarray(value, dtype=np.float32)
        if array.ndim != 2 or array.shape[1] != 3:
            raise ValueError(f"{name} must be an (N, 3) array, got shape {array.shape}")
        if array.shape[0] == 0:
            raise ValueError(f"{name} must hold at least one point, got shape {array.shape}")
        if name == "position" and not np.all(np.isfinite(array)):
            bad = int(np.count_nonzero(~np.isfinite(array).all(axis=1)))
            raise ValueError(f"position must be finite; {bad} of {array.shape[0]} points hold NaN or Inf")
        result = kind(np.ascontiguousarray(array.T))
    if count is not None and dr.width(result) != count:
        raise ValueError(f"{name} must have {count} entries like position, got {dr.width(result)}")
    return result


def _eye_points(eye, count):
    """The eye: one 3-tuple (an opaque point, shared by all) or one point per shaded point."""
    if not dr.is_array_v(eye):
        array = np.asarray(eye, dtype=np.float64)
        if array.shape == (3,):
            if not np.all(np.isfinite(array)):
                raise ValueError(f"eye must be finite, got {eye!r}")
            return _point(array.tolist())
    if dr.is_array_v(eye) and dr.width(eye) == 1:
        single = mi.Point3f(eye)
        dr.make_opaque(single)  # a literal eye would be baked into the kernel
        return single
    return _to_array3(eye, mi.Point3f, "eye", count)


class _AreaPairs:
    """All (point, light sample) pairs of an area light, flattened point-major (width N*S):
    the shading points' values gathered per pair."""

    def __init__(self, light: SurfaceLight, surface):
        count, sample_count = surface.count, light.samples
        pair = dr.arange(mi.UInt32, count * sample_count)
        # A literal divisor (one kernel per sample count): a multiply and a shift per pair, where an
        # opaque one is an integer division, which the CPU does not vectorise.
        self.point_index = pair // sample_count
        self.sample_index = pair - self.point_index * sample_count
        self.sample_count = sample_count
        self.position = dr.gather(mi.Point3f, surface.position, self.point_index)
        self.normal = dr.gather(mi.Vector3f, surface.normal, self.point_index)
        self.geometric_normal = dr.gather(mi.Vector3f, surface.geometric_normal, self.point_index)
        self.view = dr.gather(mi.Vector3f, surface.view, self.point_index)

    def quadrature_uv(self, light: SurfaceLight):
        """The light's fixed quadrature points (:meth:`SurfaceLight.sample_uv`) of each pair."""
        uv = light.sample_uv()
        table = shared_array(("sample_uv", uv.shape, uv.tobytes()),
                             lambda: mi.Point2f(np.ascontiguousarray(uv.T.astype(np.float32))))
        return dr.gather(mi.Point2f, table, self.sample_index)


def _visible(visibility, points, incidence, normals):
    """The visibility of each light direction (``None`` without a visibility callable).

    ``normals`` are the points' geometric normals: a shadow ray leaves the surface along the
    normal (Mitsuba's ``spawn_ray_to``), which keeps its origin a full ray-epsilon off the
    surface even where N.L is close to 0 (the terminator)."""
    if visibility is None:
        return None
    if _takes_normals(visibility):
        return mi.Bool(visibility(points, incidence.to_light, incidence.distance, normals=normals))
    return mi.Bool(visibility(points, incidence.to_light, incidence.distance))


def _takes_normals(visibility) -> bool:
    """Whether a visibility callable accepts ``normals=`` (older ones take three arguments)."""
    import inspect

    try:
        parameters = inspect.signature(visibility).parameters.values()
    except (TypeError, ValueError):
        return False
    return any(p.name == "normals" or p.kind is inspect.Parameter.VAR_KEYWORD for p in parameters)


def _shadowed(value, visible):
    return value if visible is None else dr.select(visible, value, 0.0)


class _Surface:
    """The shading points of one :func:`shade` call: positions, unit (shading) normals, unit
    views, and the geometric normals that shadow rays leave along."""

    def __init__(self, position, normal, view, count, geometric_normal=None):
        self.position, self.normal, self.view, self.count = position, normal, view, count
        self.geometric_normal = normal if geometric_normal is None else geometric_normal


class _MaterialValues:
    """The material's values as opaque Dr.Jit constants, or per point where ``reflectance``
    (``"diffuse"`` / ``"specular"`` / ``"ambient"`` -> ``mi.Color3f`` of the points' width, a
    texture evaluated at each point) gives them."""

    def __init__(self, material: Material, reflectance: dict | None = None):
        reflectance = dict(reflectance or {})
        unknown = set(reflectance) - {"diffuse", "specular", "ambient"}
        if unknown:
            raise ValueError(f"reflectance may give 'diffuse', 'specular', 'ambient', got {sorted(unknown)}")
        self.per_point = tuple(reflectance)
        self.ambient = mi.Color3f(reflectance["ambient"]) if "ambient" in reflectance else _colour(material.ambient)
        self.diffuse = mi.Color3f(reflectance["diffuse"]) if "diffuse" in reflectance else _colour(material.diffuse)
        self.specular = (mi.Color3f(reflectance["specular"]) if "specular" in reflectance
                         else _colour(material.specular))
        self.shininess = _scalar(material.shininess)
        # An integer shininess (the lecture's usual case) is raised by binary exponentiation,
        # its bits opaque: one kernel for all of them (model.clamped_power_bits).
        bits = model.exponent_bits(material.shininess)
        self.shininess_bits = None if bits is None else tuple(opaque(mi.Bool, bool(b)) for b in bits)
        self.emission = _colour(material.emission)
        self.energy_scale = _scalar(material.energy_scale)
        self.lobe = material.lobe
        # The phong BSDF's lobe-selection probability (Mitsuba 0.6).
        weight = model.specular_sampling_weight(_luminance(material.diffuse), _luminance(material.specular))
        self.specular_weight = _scalar(weight)

    def at(self, point_index):
        """The values of the points ``point_index`` (for arrays of (point, sample) pairs)."""
        if not self.per_point:
            return self
        view = object.__new__(_MaterialValues)
        view.__dict__.update(self.__dict__)
        for name in self.per_point:
            setattr(view, name, dr.gather(mi.Color3f, getattr(self, name), point_index))
        return view


#: Mitsuba's luminance weights (``mi.luminance``: the Y row of linear sRGB / Rec. 709 to XYZ).
LUMINANCE_WEIGHTS = (0.212671, 0.715160, 0.072169)


def _luminance(rgb) -> float:
    """Mitsuba's luminance of a constant colour, as the phong BSDF's sampling uses it; in Python,
    since a Dr.Jit value read back here would evaluate every kernel queued so far."""
    return float(sum(w * float(c) for w, c in zip(LUMINANCE_WEIGHTS, rgb)))


class _Context:
    """What a convention may use beyond the points: visibility, randomness, the environment."""

    def __init__(self, switches, visibility, seed, env_samples, environment):
        self.switches, self.visibility, self.seed = switches, visibility, seed
        self.env_samples, self.environment = env_samples, environment
        self._stream = 0
        if seed is not None:
            # Opaque, so that a new seed reuses the compiled kernel.
            self._seed_key = opaque(mi.UInt32, int(seed) & 0xFFFFFFFF)

    #: Random streams one term of the sum may draw (the ambient term's, or one light's).
    STREAMS_PER_TERM = 16

    def start_term(self, term: int):
        """The next streams are term ``term``'s own (0 the ambient term, ``i + 1`` light ``i``)."""
        self._stream = term * self.STREAMS_PER_TERM

    def next_stream(self) -> int:
        self._stream += 1
        return self._stream

    def point_ids(self, count):
        """The index that seeds each point's random numbers (its ray, across combinations)."""
        lanes = self.switches.lanes
        return lanes.point_ids if lanes is not None else dr.arange(mi.UInt32, count)

    def _uniform(self, ids, stream, dimension):
        """A uniform number in [0, 1) for each entry of ``ids``: a hash of (seed, stream,
        dimension, id) by the Tiny Encryption Algorithm (Zafar et al., "GPU random numbers via
        the tiny encryption algorithm", HPG 2010). It depends on the id alone, not on an array
        position, so copies of a point in different combinations of factors draw the same
        numbers (common random numbers)."""
        key = self._seed_key * 0x9E3779B9 + mi.UInt32(stream * 64 + dimension)
        return mi.sample_tea_float32(mi.UInt32(ids), key, 6)

    def random_1d(self, ids, stream):
        return self._uniform(ids, stream, 0)

    def random_2d(self, ids, stream):
        return mi.Point2f(self._uniform(ids, stream, 0), self._uniform(ids, stream, 1))
