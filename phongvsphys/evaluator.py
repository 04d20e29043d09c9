"""The standalone Dr.Jit evaluator: the lecture's lighting model at many points at once.

:func:`shade` computes the outgoing colour at N surface points for a material and a list of
lights (:mod:`phongvsphys.lights`) in one of three conventions: the lecture's equation as
written, OpenGL 2.1's fixed-function lighting, or the radiance Mitsuba's direct illumination
computes for the ``phong`` BSDF. All formulas come from :mod:`phongvsphys.model`.

Why everything enters as an opaque Dr.Jit value: a Python float used in a traced
expression is baked into the kernel as a literal, so a new light position or colour would
compile a new kernel. Light and material values therefore enter through ``dr.opaque``
(device memory); only the *structure* (the convention, the number and kinds of lights,
the lobe, a spot's falloff kind) changes the kernel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import drjit as dr
import mitsuba as mi
import numpy as np

from . import model
from .lights import LIGHT_TYPES, AmbientLight, AreaLight, DirectionalLight, Material, PointLight, SpotLight

#: OpenGL 2.1's default light-model ambient colour (GL_LIGHT_MODEL_AMBIENT, Table 2.11).
OPENGL_DEFAULT_GLOBAL_AMBIENT = (0.2, 0.2, 0.2)
#: The largest shininess and spot exponent glMaterial / glLight accept (spec section 2.14.2).
OPENGL_MAX_EXPONENT = 128.0
#: Samples of the N.V axis of the tabulated specular albedo (physical ambient term).
ALBEDO_TABLE_SIZE = 129

__all__ = ["shade", "CONVENTIONS", "Factors", "FactorLanes", "PRESETS"]


# --------------------------------------------------------------------------------------
# Opaque constants and safe vector helpers
# --------------------------------------------------------------------------------------

def _colour(rgb):
    return dr.opaque(mi.Color3f, tuple(rgb))


def _scalar(value):
    return dr.opaque(mi.Float, float(value))


def _vector(xyz):
    return dr.opaque(mi.Vector3f, tuple(xyz))


def _point(xyz):
    return dr.opaque(mi.Point3f, tuple(xyz))


def _unit_and_length(v):
    """``(v / |v|, |v|)``; the zero vector gives ``(0, 0)`` instead of NaN.

    The vector is divided by its largest component first, so that no square overflows
    float32: ``|v|`` is finite (and the direction exact) for every finite ``v``, up to
    3.4e38 / sqrt(3) per component, where a plain norm overflows from about 1.8e19.
    """
    largest = dr.maximum(dr.maximum(dr.abs(v.x), dr.abs(v.y)), dr.abs(v.z))
    scaled = v * dr.rcp(dr.maximum(largest, 1e-30))
    scaled_length = dr.norm(scaled)  # in [1, sqrt(3)] unless v = 0
    return scaled * dr.rcp(dr.maximum(scaled_length, 1e-30)), scaled_length * largest


def _sum_colours(colours):
    total = [0.0, 0.0, 0.0]
    for c in colours:
        total = [a + b for a, b in zip(total, c)]
    return tuple(total)


# --------------------------------------------------------------------------------------
# Inputs and outputs
# --------------------------------------------------------------------------------------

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


# --------------------------------------------------------------------------------------
# The factors between the lecture's equation and Mitsuba's direct illumination
# --------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Factors:
    """Which physical corrections of the lecture's equation are switched on; one cause each.

    With every field ``False`` this is the lecture's equation as written (the ``"lecture"``
    convention); with every field ``True`` it is what Mitsuba's direct illumination computes
    for the ``phong`` BSDF (the ``"physical"`` convention). Each field changes one thing:

    - ``radiometric``: Lambert's ``1/pi`` in the diffuse term, one colour per light (no separate
      specular colour), and radiometric light units: an area light (which the lecture treats
      as a point of intensity ``I = L_e``) becomes an emitter of intensity ``L_e A cos(theta_e)``.
    - ``inverse_square``: ``1/d^2`` instead of ``f_att = 1/(c1 + c2 d + c3 d^2)`` (area lights:
      instead of no attenuation).
    - ``normalised_lobe``: the energy-normalised lobe (:func:`model.specular_brdf`) times
      ``N.L``, the BRDF one-sided (zero where ``N.V <= 0``), and the ``phong`` BSDF's energy
      rescale (``Material.energy_scale``).
    - ``shadows``: the visibility of each light (and of each point of an area light).
    - ``environment``: the ambient term ``k_a I_a`` replaced by the unoccluded reflection of a
      constant environment of radiance ``I_a`` by the physical BRDF: ``I_a int f (N.L) dL``.
    - ``occlusion``: that integral (or, without ``environment``, the ambient term) with the
      environment's visibility: Monte Carlo with the BRDF's own sampling; for an environment
      map also its directional variation (the unoccluded term uses its mean).
    - ``light_shapes``: an area light sampled over its surface instead of a point at its
      centre; a spot light's own falloff (Mitsuba's linear ramp) instead of the lecture's
      (OpenGL) ``cos^e`` (:attr:`~phongvsphys.lights.SpotLight.lecture_exponent`).

    ``traced=True`` switches the factors inside the compiled kernel (as opaque values), so
    that every combination of factors reuses one kernel: the error budget's Shapley values
    render all ``2^7`` combinations. ``False`` (default) decides them in Python, so unused
    terms cost nothing.
    """

    radiometric: bool = False
    inverse_square: bool = False
    normalised_lobe: bool = False
    shadows: bool = False
    environment: bool = False
    occlusion: bool = False
    light_shapes: bool = False
    traced: bool = field(default=False, compare=False)

    @classmethod
    def names(cls) -> tuple[str, ...]:
        """The factor names, in the error budget's chain order."""
        return tuple(f.name for f in fields(cls) if f.name != "traced")

    @classmethod
    def from_names(cls, names, traced: bool = False) -> "Factors":
        """The factors named in ``names`` on, the others off (a ``ValueError`` names unknown ones)."""
        names = tuple(names)
        unknown = [n for n in names if n not in cls.names()]
        if unknown:
            raise ValueError(f"unknown factor(s) {unknown}; known: {', '.join(cls.names())}")
        return cls(**{n: (n in names) for n in cls.names()}, traced=traced)

    @classmethod
    def all(cls, traced: bool = False) -> "Factors":
        """Every factor on: Mitsuba's direct illumination."""
        return cls.from_names(cls.names(), traced)

    def on(self) -> tuple[str, ...]:
        """The names of the factors that are on."""
        return tuple(n for n in self.names() if getattr(self, n))


class FactorLanes:
    """Many combinations of factors in one :func:`shade` call: one flag per point and factor.

    ``flags``: factor name -> ``mi.Bool`` of the points' width (True where that point's
    combination has the factor on); ``point_ids``: ``mi.UInt32``, the index that seeds each
    point's random numbers, so that copies of one point in different combinations draw the
    same samples (common random numbers). Used by
    :meth:`phongvsphys.hack.HackRenderer.render_combinations`.
    """

    def __init__(self, flags: dict, point_ids):
        self.flags, self.point_ids = flags, point_ids


class _Switches:
    """Selects between a factor's two versions of a term: in Python, or in the kernel."""

    def __init__(self, factors: Factors, lanes: FactorLanes | None = None):
        self.factors = factors
        self.lanes = lanes
        if lanes is not None:
            self.flags = lanes.flags
        elif factors.traced:
            self.flags = {n: dr.opaque(mi.Float, 1.0 if getattr(factors, n) else 0.0) > 0.5
                          for n in factors.names()}

    @property
    def in_kernel(self) -> bool:
        return self.factors.traced or self.lanes is not None

    def at(self, point_index):
        """The switches of the points ``point_index`` (for arrays of (point, sample) pairs)."""
        if self.lanes is None:
            return self
        view = _Switches(self.factors)
        view.lanes = self.lanes
        view.flags = {n: dr.gather(mi.Bool, f, point_index) for n, f in self.flags.items()}
        return view

    def pick(self, name: str, on, off):
        """``on`` where factor ``name`` is on, else ``off``."""
        if self.in_kernel:
            return dr.select(self.flags[name], on, off)
        return on if getattr(self.factors, name) else off

    def needed(self, name: str) -> bool:
        """Whether the ``on`` version of factor ``name`` must be computed at all."""
        return self.in_kernel or getattr(self.factors, name)


PRESETS = {"lecture": Factors(), "physical": Factors.all()}
CONVENTIONS = ("lecture", "opengl", "physical")


# --------------------------------------------------------------------------------------
# Light geometry shared by the conventions
# --------------------------------------------------------------------------------------

class _Incidence:
    """Where one light is seen from a batch of points.

    ``to_light`` L (unit), ``distance`` (``dr.inf`` for directional lights), ``positional``
    (a Python bool: OpenGL's w != 0), and for area lights the emitter cosine ``cos_emitter``.
    """

    def __init__(self, to_light, distance, positional, cos_emitter=None):
        self.to_light, self.distance, self.positional = to_light, distance, positional
        self.cos_emitter = cos_emitter


def _incidence(light, points):
    if isinstance(light, DirectionalLight):
        to_light = dr.zeros(mi.Vector3f, dr.width(points)) + _vector(light.to_light)
        return _Incidence(to_light, dr.full(mi.Float, dr.inf, dr.width(points)), positional=False)
    to_light, distance = _unit_and_length(mi.Vector3f(_point(light.position) - points))
    return _Incidence(to_light, distance, positional=True)


def _spot_cosine(light: SpotLight, to_light):
    """Cosine of the angle between the spot axis and the direction from the light to the point."""
    return dr.dot(-to_light, _vector(light.axis))


def _spot_opengl(light: SpotLight, to_light, exponent):
    return model.spot_falloff_opengl(_spot_cosine(light, to_light), _scalar(light.cutoff_deg), _scalar(exponent))


def _spot_own(light: SpotLight, to_light):
    """The spot's own falloff: OpenGL's ``cos^e`` if it has an exponent, else Mitsuba's ramp."""
    if light.falloff == "opengl":
        return _spot_opengl(light, to_light, light.exponent)
    to_rad = math.pi / 180.0
    cutoff_deg = _scalar(light.cutoff_deg)
    falloff = model.spot_falloff_mitsuba(_spot_cosine(light, to_light), cutoff_deg * to_rad,
                                         _scalar(light.beam_width) * to_rad)
    return dr.select(cutoff_deg >= 180.0, 1.0, falloff)  # 180: not a spot (OpenGL's rule, kept everywhere)


def _area_point(light: AreaLight, u, v):
    """The point of ``light`` at unit-square coordinates ``(u, v)``, uniform in area."""
    if light.shape == "rectangle":
        a, b = 2.0 * u - 1.0, 2.0 * v - 1.0
    else:
        radius = dr.sqrt(u)
        sin_phi, cos_phi = dr.sincos(2.0 * math.pi * v)
        a, b = radius * cos_phi, radius * sin_phi
    return _point(light.center) + a * _vector(light.half_u) + b * _vector(light.half_v)


class _AreaPairs:
    """All (point, light sample) pairs of an area light, flattened point-major (width N*S)."""

    def __init__(self, light: AreaLight, surface, on_light_of):
        count, sample_count = surface.count, light.samples
        pair = dr.arange(mi.UInt32, count * sample_count)
        per_point = dr.opaque(mi.UInt32, sample_count)
        self.point_index = pair // per_point
        self.sample_index = pair - self.point_index * per_point
        self.sample_count = sample_count
        self.position = dr.gather(mi.Point3f, surface.position, self.point_index)
        self.normal = dr.gather(mi.Vector3f, surface.normal, self.point_index)
        self.geometric_normal = dr.gather(mi.Vector3f, surface.geometric_normal, self.point_index)
        self.view = dr.gather(mi.Vector3f, surface.view, self.point_index)
        to_light, distance = _unit_and_length(mi.Vector3f(on_light_of(self) - self.position))
        # One-sided emitter: it lights only points on the side its normal faces.
        cos_emitter = dr.maximum(dr.dot(_vector(light.normal), -to_light), 0.0)
        self.incidence = _Incidence(to_light, distance, positional=True, cos_emitter=cos_emitter)

    def quadrature_points(self, light: AreaLight):
        """The light's fixed quadrature points (:meth:`AreaLight.sample_points`) of each pair."""
        points = light.sample_points()
        table = mi.Point3f(np.ascontiguousarray(points.T.astype(np.float32)))
        return dr.gather(mi.Point3f, table, self.sample_index)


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


def _luminance(rgb) -> float:
    """Mitsuba's luminance (Rec. 709 weights) of a constant colour, as the phong BSDF's sampling."""
    return float(np.asarray(mi.luminance(mi.ScalarColor3f(rgb))).reshape(-1)[0])


# --------------------------------------------------------------------------------------
# The conventions: each gives its ambient term and its term per light
# --------------------------------------------------------------------------------------

class OpenGLConvention:
    """OpenGL 2.1 fixed-function lighting (spec section 2.14.1); see :func:`shade`."""

    name = "opengl"

    def check(self, material, lights):
        # glMaterial / glLight reject these with GL_INVALID_VALUE; say so instead of extrapolating.
        if material.shininess > OPENGL_MAX_EXPONENT:
            raise ValueError(f"material.shininess must be in 0..128 for the opengl convention, "
                             f"got {material.shininess!r}")
        for index, light in enumerate(lights):
            if isinstance(light, SpotLight) and (light.exponent or 0.0) > OPENGL_MAX_EXPONENT:
                raise ValueError(f"lights[{index}].exponent must be in 0..128 for the opengl convention, "
                                 f"got {light.exponent!r}")

    def ambient(self, mat, surface, ambient_lights, context):
        ambient_sum = _sum_colours(light.intensity for light in ambient_lights)
        global_ambient = ambient_sum if ambient_lights else OPENGL_DEFAULT_GLOBAL_AMBIENT
        return mat.emission + mat.ambient * _colour(global_ambient)

    def point_light(self, mat, light, surface, context):
        incidence = _incidence(light, surface.position)
        spot = _spot_opengl(light, incidence.to_light, light.exponent or 0.0) if isinstance(light, SpotLight) else 1.0
        visible = _visible(context.visibility, surface.position, incidence, surface.geometric_normal)
        return self._term(mat, light, surface.normal, surface.view, incidence, spot, incidence.positional, 1.0,
                          visible)

    def area_light(self, mat, light, surface, context):
        pairs = _AreaPairs(light, surface, lambda p: p.quadrature_points(light))
        visible = _visible(context.visibility, pairs.position, pairs.incidence, pairs.geometric_normal)
        term = self._term(mat, light, pairs.normal, pairs.view, pairs.incidence, 1.0, False,
                          _scalar(1.0 / pairs.sample_count), visible)
        return dr.block_sum(term, pairs.sample_count)

    @staticmethod
    def _term(mat, light, normal, view, incidence, spot, attenuated, weight, visible):
        """``att spot (a_m a_i + (N.L)+ d_m d_i + f (N.H)+^s s_m s_i)``; shadows spare the ambient part."""
        n_dot_l = dr.dot(normal, incidence.to_light)
        n_dot_h = model.lobe("blinn").cosine(normal, incidence.to_light, view)  # OpenGL always uses H
        specular = dr.select(n_dot_l > 0.0, model.opengl_power(n_dot_h, mat.shininess), 0.0)  # f_i
        direct = (_colour(light.intensity) * mat.diffuse * model.lambert(normal, incidence.to_light)
                  + _colour(light.specular) * mat.specular * specular)
        factor = spot * weight
        if attenuated:
            factor = factor * model.distance_attenuation(incidence.distance, *[_scalar(c) for c in light.attenuation])
        if incidence.cos_emitter is not None:
            factor = dr.select(incidence.cos_emitter > 0.0, factor, 0.0)
        return (_colour(light.ambient) * mat.ambient + _shadowed(direct, visible)) * factor

    def finish(self, result):
        return dr.clip(result, 0.0, 1.0)


class ChainConvention:
    """The lecture's equation with some of its physical corrections (:class:`Factors`) on.

    ``"lecture"`` is every factor off, ``"physical"`` every factor on; see :func:`shade`.
    """

    def __init__(self, factors: Factors, name: str | None = None):
        self.factors = factors
        self.name = name or "+".join(factors.on()) or "lecture"

    def check(self, material, lights):
        pass

    # ---- the BRDF of the current factors ------------------------------------------------

    def _brdf_cos(self, sw, mat, normal, view, to_light):
        """``(diffuse, specular)`` colour factors per unit light colour, times ``N.L``.

        Lecture: ``k_d (N.L)+`` and ``k_s lobe [N.L > 0]``. ``radiometric``: ``k_d/pi``.
        ``normalised_lobe``: ``k_s norm(n) lobe (N.L)+``, zero where ``N.V <= 0``, and both
        reflectances times the energy scale.
        """
        lobe = model.lobe(mat.lobe)
        n_dot_l = dr.dot(normal, to_light)
        cosine = lobe.cosine(normal, to_light, view)
        diffuse = mat.diffuse * model.lambert(normal, to_light) * sw.pick("radiometric", model.diffuse_brdf(), 1.0)
        raw = dr.select(n_dot_l > 0.0, lobe.brdf(cosine, mat.shininess, normalized=False), 0.0)
        if sw.needed("normalised_lobe"):
            normalised = lobe.brdf(cosine, mat.shininess, normalized=True) * model.lambert(normal, to_light)
            one_sided = dr.dot(normal, view) > 0.0
            scale = sw.pick("normalised_lobe", mat.energy_scale, 1.0)
            specular = mat.specular * scale * sw.pick("normalised_lobe", dr.select(one_sided, normalised, 0.0), raw)
            diffuse = diffuse * scale
            diffuse = sw.pick("normalised_lobe", dr.select(one_sided, diffuse, 0.0), diffuse)
        else:
            specular = mat.specular * raw
        return diffuse, specular

    # ---- lights ---------------------------------------------------------------------------

    def _light_term(self, sw, mat, light, normal, view, incidence, spot, emitter_scale, weight, visible, context):
        """One light's (or one area-light sample's) reflected colour under the current factors."""
        diffuse, specular = self._brdf_cos(sw, mat, normal, view, incidence.to_light)
        intensity = _colour(light.intensity)
        specular_colour = sw.pick("radiometric", intensity, _colour(light.specular))
        colour = intensity * diffuse + specular_colour * specular
        factor = spot * weight * emitter_scale
        if incidence.positional:
            if isinstance(light, AreaLight):
                lecture_attenuation = 1.0  # the lecture's area light: no distance attenuation
            else:
                lecture_attenuation = model.distance_attenuation(incidence.distance,
                                                                 *[_scalar(c) for c in light.attenuation])
            inverse_square = model.distance_attenuation(dr.maximum(incidence.distance, 1e-15), 0.0, 0.0, 1.0)
            factor = factor * sw.pick("inverse_square", inverse_square, lecture_attenuation)
        if incidence.cos_emitter is not None:
            factor = dr.select(incidence.cos_emitter > 0.0, factor, 0.0)
        if visible is not None:
            factor = factor * sw.pick("shadows", dr.select(visible, 1.0, 0.0), 1.0)
        return colour * factor

    def point_light(self, mat, light, surface, context):
        sw = context.switches
        incidence = _incidence(light, surface.position)
        spot = 1.0
        if isinstance(light, SpotLight):
            spot = sw.pick("light_shapes", _spot_own(light, incidence.to_light),
                           _spot_opengl(light, incidence.to_light, light.lecture_exponent))
        visible = _visible(context.visibility, surface.position, incidence, surface.geometric_normal) if sw.needed("shadows") else None
        return self._light_term(sw, mat, light, surface.normal, surface.view, incidence, spot, 1.0, 1.0,
                                visible, context)

    def area_light(self, mat, light, surface, context):
        """Lecture: a point light at the centre. ``light_shapes``: ``samples`` points over the
        surface, at the fixed quadrature points, or with a ``seed`` randomly shifted per shading
        point (unbiased, stratified). Each carries ``1/S`` of the light."""
        switches = {}

        def on_light(pairs):
            sw = switches["pairs"] = context.switches.at(pairs.point_index)
            centre = _point(light.center)
            if not sw.needed("light_shapes"):
                return centre + dr.zeros(mi.Point3f, dr.width(pairs.point_index))
            if context.seed is None:
                surface_point = pairs.quadrature_points(light)
            else:
                uv = light.sample_uv()
                table = mi.Point2f(np.ascontiguousarray(uv.T.astype(np.float32)))
                fixed = dr.gather(mi.Point2f, table, pairs.sample_index)
                shift = dr.gather(mi.Point2f, context.random_2d(context.point_ids(surface.count),
                                                                stream=context.next_stream()), pairs.point_index)
                shifted = fixed + shift
                surface_point = _area_point(light, shifted.x - dr.floor(shifted.x), shifted.y - dr.floor(shifted.y))
            return sw.pick("light_shapes", surface_point, centre)

        pairs = _AreaPairs(light, surface, on_light)
        sw = switches["pairs"]
        incidence = pairs.incidence
        # Radiometric units: a patch of A/S of a Lambertian emitter has intensity L_e (A/S) cos(theta_e).
        emitter_scale = sw.pick("radiometric", incidence.cos_emitter * _scalar(light.area), 1.0)
        visible = _visible(context.visibility, pairs.position, incidence, pairs.geometric_normal) if sw.needed("shadows") else None
        term = self._light_term(sw, mat.at(pairs.point_index), light, pairs.normal, pairs.view, incidence, 1.0,
                                emitter_scale, _scalar(1.0 / pairs.sample_count), visible, context)
        return dr.block_sum(term, pairs.sample_count)

    # ---- the ambient term and the environment -------------------------------------------

    def ambient(self, mat, surface, ambient_lights, context):
        """``k_a I_a``; ``environment``: ``I_a (k_d + k_s a(N.V))``; ``occlusion``: with visibility.

        The environment replaces the lecture's ambient term, not its direct terms, so it is
        always reflected by the physical BRDF (``1/pi``, the normalised lobe, the energy scale)
        whatever the direct-light factors are: its step measures the ambient hack alone.
        """
        sw = context.switches
        radiance = _colour(_sum_colours(light.intensity for light in ambient_lights))
        lecture = mat.ambient * radiance
        n_dot_v = dr.dot(surface.normal, surface.view)
        result = lecture
        if sw.needed("environment"):
            result = sw.pick("environment", self._unoccluded_environment(mat, surface, radiance), lecture)
        occluding = ambient_lights and context.visibility is not None and context.seed is not None
        if occluding and sw.needed("occlusion"):
            environment_mc, visible_fraction = self._occluded_environment(mat, surface, radiance, context)
            occluded = sw.pick("environment", environment_mc, lecture * visible_fraction)
            result = sw.pick("occlusion", occluded, result)
        emission = dr.select(n_dot_v > 0.0, mat.emission, 0.0)
        return result + sw.pick("radiometric", emission, 0.0)

    @staticmethod
    def _unoccluded_environment(mat, surface, radiance):
        """``I_a int f (N.L) dL = I_a s (k_d + k_s a(N.V))`` over the hemisphere (``s`` the energy scale).

        ``a`` is the normalised lobe's directional albedo (:meth:`model.SpecularLobe.albedo`),
        tabulated at ``ALBEDO_TABLE_SIZE`` values of N.V in [0, 1] and interpolated linearly
        (the table costs 129 x 64^2 lanes; a per-point quadrature would cost N x 64^2). Zero
        where N.V <= 0 (the BSDF is one-sided).
        """
        nodes = dr.linspace(mi.Float, 0.0, 1.0, ALBEDO_TABLE_SIZE)
        table = model.lobe(mat.lobe).albedo(nodes, mat.shininess, normalized=True)
        dr.eval(table)
        n_dot_v = dr.dot(surface.normal, surface.view)
        position = dr.clip(n_dot_v, 0.0, 1.0) * (ALBEDO_TABLE_SIZE - 1)
        index = mi.UInt32(dr.minimum(dr.floor(position), ALBEDO_TABLE_SIZE - 2))
        frac = position - mi.Float(index)
        albedo = dr.lerp(dr.gather(mi.Float, table, index), dr.gather(mi.Float, table, index + 1), frac)
        response = radiance * mat.energy_scale * (mat.diffuse + mat.specular * albedo)
        return dr.select(n_dot_v > 0.0, response, 0.0)

    @staticmethod
    def _occluded_environment(mat, surface, radiance, context):
        """Monte Carlo ``int f (N.L) L_env(L) V(L) dL`` and the visible fraction ``(1/pi) int V (N.L) dL``.

        ``f`` is the physical BRDF (as in :meth:`_unoccluded_environment`). ``env_samples``
        directions per point from the ``phong`` BSDF's own mixture: the lobe with probability
        ``w_s`` (luminance of k_s over k_d + k_s), else a cosine-weighted hemisphere;
        estimator ``f (N.L) L V / pdf`` (pdf of the mixture). ``L_env`` is the scene's
        environment or the constant ``I_a``; an environment that can sample itself
        (``radiance``, ``sample``, ``pdf``: :class:`phongvsphys.hack.EnvironmentMap`) adds as many
        directions from its own sampling, combined by multiple importance sampling.
        """
        samples = context.env_samples
        count = surface.count
        pair = dr.arange(mi.UInt32, count * samples)
        point_index = pair // dr.opaque(mi.UInt32, samples)
        p = dr.gather(mi.Point3f, surface.position, point_index)
        n = dr.gather(mi.Vector3f, surface.normal, point_index)
        geometric_n = dr.gather(mi.Vector3f, surface.geometric_normal, point_index)
        v = dr.gather(mi.Vector3f, surface.view, point_index)
        ids = dr.gather(mi.UInt32, context.point_ids(count), point_index) * samples + \
            (pair - point_index * dr.opaque(mi.UInt32, samples))
        rng_choice = context.random_1d(ids, stream=context.next_stream())
        sample = context.random_2d(ids, stream=context.next_stream())

        mat = mat.at(point_index)
        # The phong BSDF's own mixture and density, in the local frame (N = +z).
        mixture = model.PhongMixture(mat.lobe, mat.specular_weight)
        frame = mi.Frame3f(n)
        local_view = frame.to_local(v)
        local_light, _ = mixture.sample(rng_choice, sample, local_view, mat.shininess)

        def bsdf_pdf(local):
            return mixture.pdf(local, local_view, mat.shininess)

        cos_light = mi.Frame3f.cos_theta(local_light)
        cos_pdf = mi.warp.square_to_cosine_hemisphere_pdf(local_light)
        pdf = bsdf_pdf(local_light)
        valid = (cos_light > 0.0) & (pdf > 0.0)
        to_light = frame.to_world(local_light)
        unbounded = dr.full(mi.Float, dr.inf, dr.width(p))  # the environment is at infinity
        visible = _visible(context.visibility, p, _Incidence(to_light, unbounded, False), geometric_n)
        inv_pdf = dr.select(valid & visible, dr.rcp(dr.select(valid, pdf, 1.0)), 0.0)

        def brdf_cos(local):  # the physical BRDF (normalised lobe, energy scale), times N.L
            return mixture.eval(mat.diffuse, mat.specular, local, local_view, mat.shininess) * mat.energy_scale

        environment = context.environment
        if environment is None:
            estimate = brdf_cos(local_light) * radiance * inv_pdf
        elif not hasattr(environment, "sample"):
            estimate = brdf_cos(local_light) * environment(to_light) * inv_pdf
        else:
            # A map with a sharp peak (a sun) is found by sampling the map itself: as many
            # directions again from the environment's own importance sampling, both sets
            # weighted by the balance heuristic (Veach & Guibas 1995).
            env_pdf_of_bsdf = environment.pdf(p, to_light)
            weight_bsdf = dr.select(valid, pdf / (pdf + env_pdf_of_bsdf), 0.0)
            estimate = brdf_cos(local_light) * environment.radiance(to_light) * inv_pdf * weight_bsdf
            env_dir, env_radiance, env_pdf = environment.sample(p, context.random_2d(ids, stream=context.next_stream()))
            env_local = frame.to_local(env_dir)
            env_valid = (mi.Frame3f.cos_theta(env_local) > 0.0) & (env_pdf > 0.0)
            env_visible = env_valid & _visible(context.visibility, p, _Incidence(env_dir, unbounded, False), geometric_n)
            pdf_b = bsdf_pdf(env_local)
            env_term = brdf_cos(env_local) * env_radiance * dr.select(env_visible, dr.rcp(dr.select(env_valid, env_pdf + pdf_b, 1.0)), 0.0)
            estimate = estimate + env_term  # f L V w_e / p_e with w_e = p_e / (p_e + p_b)
        per_point = mi.Color3f([dr.block_sum(estimate[c], samples) for c in range(3)]) / samples
        visible_fraction = dr.block_sum(cos_pdf * inv_pdf, samples) / samples
        one_sided = dr.dot(surface.normal, surface.view) > 0.0
        return dr.select(one_sided, per_point, 0.0), visible_fraction

    def finish(self, result):
        return result


def _convention(convention):
    """The convention object for a name (``"lecture"``, ``"opengl"``, ``"physical"``) or :class:`Factors`."""
    if isinstance(convention, Factors):
        return ChainConvention(convention)
    if convention == "opengl":
        return OpenGLConvention()
    if isinstance(convention, str) and convention in PRESETS:
        return ChainConvention(PRESETS[convention], convention)
    raise ValueError(f"convention must be one of {CONVENTIONS} or a phongvsphys.evaluator.Factors, "
                     f"got {convention!r}")


class _Context:
    """What a convention may use beyond the points: visibility, randomness, the environment."""

    def __init__(self, switches, visibility, seed, env_samples, environment):
        self.switches, self.visibility, self.seed = switches, visibility, seed
        self.env_samples, self.environment = env_samples, environment
        self._stream = 0
        if seed is not None:
            # Opaque, so that a new seed reuses the compiled kernel.
            self._seed_key = dr.opaque(mi.UInt32, int(seed) & 0xFFFFFFFF)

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


# --------------------------------------------------------------------------------------
# shade
# --------------------------------------------------------------------------------------

def _check_inputs(material, lights, convention):
    if not isinstance(material, Material):
        raise ValueError(f"material must be a phongvsphys.lights.Material, got {type(material).__name__}")
    if isinstance(lights, LIGHT_TYPES):
        lights = [lights]
    if lights is None or isinstance(lights, (str, bytes)) or not hasattr(lights, "__iter__"):
        raise ValueError(f"lights must be a light or a list of lights, got {type(lights).__name__}")
    lights = list(lights)
    for index, light in enumerate(lights):
        if not isinstance(light, LIGHT_TYPES):
            raise ValueError(f"lights[{index}] must be one of "
                             f"{', '.join(t.__name__ for t in LIGHT_TYPES)}, got {type(light).__name__}")
    convention.check(material, lights)
    return lights


def shade(position, normal, eye, material, lights, convention="lecture", visibility=None, *,
          seed=None, env_samples=4, environment=None, lanes=None, reflectance=None, geometric_normal=None):
    """The colour leaving N surface points towards the eye, under ``lights``.

    Parameters:

    - ``position``, ``normal``: NumPy ``(N, 3)`` arrays, or Dr.Jit ``mi.Point3f`` /
      ``mi.Vector3f`` of width N. Normals need not be unit length; a zero (or non-finite)
      normal gives black, never NaN.
    - ``eye``: the camera position, a 3-tuple, or one per point (``(N, 3)`` / Array3f).
    - ``material``: a :class:`~phongvsphys.lights.Material`.
    - ``lights``: a list of lights from :mod:`phongvsphys.lights` (or one light).
    - ``convention``: ``"lecture"``, ``"opengl"``, ``"physical"`` (below), or a
      :class:`Factors` naming the physical corrections to apply to the lecture's equation.
    - ``visibility``: optional ``visibility(points, to_light, distance[, normals=]) -> mi.Bool``,
      True where the light is visible from ``points`` along unit ``to_light`` up to
      ``distance`` (``dr.inf`` for directional lights and the environment); called once per
      light, for an area light once with all (point x sample) pairs flattened point-major into
      one array. A callable that takes ``normals`` gets the points' geometric normals, to
      offset the shadow ray's origin along them (:func:`phongvsphys.hack.make_visibility`).
    - ``geometric_normal``: optional geometric normals (as ``normal``), passed to
      ``visibility``; default ``normal`` (they differ on meshes with shading normals).
    - ``seed``: an integer switches on the Monte Carlo parts of the ``physical`` factors: the
      occluded environment (``env_samples`` directions per point; needs ``visibility``) and
      randomly shifted area-light samples. ``None`` (default): deterministic; the environment
      unoccluded and area lights at fixed quadrature points.
    - ``environment``: optional ``environment(directions) -> mi.Color3f``, the radiance arriving
      from each direction (an environment map) for the occluded environment, or an object
      with ``radiance(directions)``, ``sample(points, sample2) -> (directions, radiance, pdf)``
      and ``pdf(points, directions)`` (then sampled too, with MIS); default: the constant ``I_a``.
    - ``lanes``: a :class:`FactorLanes` giving each point its own combination of factors
      (with ``convention`` a :class:`Factors` whose fields are then ignored).
    - ``reflectance``: optional per-point ``k_d`` / ``k_s`` / ``k_a`` (``"diffuse"``,
      ``"specular"``, ``"ambient"`` -> ``mi.Color3f`` of width N, e.g. a texture evaluated at
      each point) in place of the material's constants.

    Returns RGB of the same kind as ``position``: a NumPy ``(N, 3)`` float32 array or an
    (unevaluated) ``mi.Color3f``.

    Notation: ``(x)+ = max(x, 0)``; L, V, N, R, H as in :mod:`phongvsphys.model`; for each
    light ``I_i`` its ``intensity`` (radiance for area lights), ``S_i`` its ``specular``
    colour, ``A_i`` its ``ambient`` colour; ``I_a`` the sum of the ``AmbientLight`` intensities.

    ``"lecture"`` (every :class:`Factors` off): the seed's equation, per channel, unclamped::

        I = k_a I_a + sum_i f_att,i spot_i ( I_i k_d (N.L)+ + S_i k_s ((V.R)+)^n [N.L > 0] )

    with ``(N.H)+^n`` for ``lobe="blinn"``; ``f_att = 1/(c1 + c2 d + c3 d^2)`` for point and
    spot lights (1 for directional ones); ``spot_i`` OpenGL's ``cos^e`` with the spot's
    :attr:`~phongvsphys.lights.SpotLight.lecture_exponent`. An area light is a point light of
    intensity ``I_i = radiance`` at its centre, not attenuated, lighting only its emitting side.
    Material emission and the lights' ``ambient`` colours are not in the lecture's equation.

    ``"opengl"``: OpenGL 2.1 fixed-function lighting (spec section 2.14.1) with a local
    viewer, one-sided, colour material off, per channel::

        c = clamp( e_m + a_m a_global + sum_i att_i spot_i ( a_m A_i + d_m I_i (N.L)+
                   + f_i s_m S_i (N.H)+^s ), 0, 1 ),       f_i = [N.L > 0]

    ``att_i = 1/(k_c + k_l d + k_q d^2)`` for positional lights and 1 for directional ones,
    scaling the ambient term too; ``spot_i = ((-L.s)+)^e`` inside the cutoff, 0 outside, 1 for
    cutoff 180 or non-spots. The half vector is used whatever ``material.lobe`` says.
    ``a_global`` is ``I_a``, or glLightModel's default (0.2, 0.2, 0.2) without an
    ``AmbientLight``. Shininess and spot exponents above 128 are rejected (GL_INVALID_VALUE).
    Area lights are ``samples`` positional GL lights (:meth:`AreaLight.sample_points`) with
    colours divided by ``samples`` and no attenuation. With ``visibility``, shadows remove a
    light's diffuse and specular terms but keep its ambient term.

    ``"physical"`` (every :class:`Factors` on): outgoing radiance as Mitsuba's direct
    illumination computes it for the ``phong`` BSDF with the normalised lobe, per channel::

        L_o = e_m + L_env (k_d + k_s a(N.V)) + sum_i f(V, L) (N.L) E_i,
        f = k_d/pi + k_s norm(n) lobe(n),  zero unless N.L > 0 and N.V > 0

    with ``E_i = I_i spot_i / d^2`` for point and spot lights (``spot_i`` the light's own
    falloff), ``E_i = I_i`` (the irradiance) for directional lights, and for an area light
    ``(A/S) sum_s L_e (N.L) (n_e.-L)+ / d^2`` over its S points. ``L_env = I_a`` is a constant
    environment, unoccluded unless ``seed`` and ``visibility`` are given; ``a`` the lobe's
    directional albedo (:func:`model.specular_albedo`). Reflectances are multiplied by
    ``material.energy_scale`` (the ``phong`` BSDF's rescale).
    """
    from .backend import require_tool_variant

    conv = _convention(convention)
    lights = _check_inputs(material, lights, conv)
    require_tool_variant("shade()")
    if seed is not None:
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise ValueError(f"seed must be an integer >= 0 or None, got {seed!r}")
    if isinstance(env_samples, bool) or not isinstance(env_samples, (int, np.integer)) or env_samples < 1:
        raise ValueError(f"env_samples must be an integer >= 1, got {env_samples!r}")
    numpy_in = not dr.is_array_v(position)
    points = _to_array3(position, mi.Point3f, "position")
    count = dr.width(points)
    normal = _to_array3(normal, mi.Vector3f, "normal", count)
    eye_points = _eye_points(eye, count)

    # Degenerate normals: black. Normalising by a guarded length keeps NaN out of every term.
    unit_normal, normal_length = _unit_and_length(normal)
    valid = (normal_length > 0.0) & dr.isfinite(normal_length)
    unit_normal = dr.select(valid, unit_normal, 0.0)
    view, _ = _unit_and_length(mi.Vector3f(eye_points - points))
    if geometric_normal is not None:
        geometric_normal = _to_array3(geometric_normal, mi.Vector3f, "geometric_normal", count)
    surface = _Surface(points, unit_normal, view, count, geometric_normal)
    mat = _MaterialValues(material, reflectance)
    factors = conv.factors if isinstance(conv, ChainConvention) else Factors()
    if lanes is not None and not isinstance(conv, ChainConvention):
        raise ValueError("lanes (one combination of factors per point) need a Factors convention")
    context = _Context(_Switches(factors, lanes), visibility, seed, int(env_samples), environment)

    result = conv.ambient(mat, surface, [light for light in lights if isinstance(light, AmbientLight)], context)
    for light in lights:  # a loop over lights, not over points
        if isinstance(light, AmbientLight):
            continue
        if isinstance(light, AreaLight):
            result = result + conv.area_light(mat, light, surface, context)
        else:
            result = result + conv.point_light(mat, light, surface, context)
    result = dr.select(valid, conv.finish(result), 0.0)
    if numpy_in:
        return np.ascontiguousarray(np.asarray(result, dtype=np.float32).T)
    return result
