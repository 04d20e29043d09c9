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

import drjit as dr
import mitsuba as mi
import numpy as np

from . import model
from .lights import LIGHT_TYPES, AmbientLight, AreaLight, DirectionalLight, Material, PointLight, SpotLight

CONVENTIONS = ("lecture", "opengl", "physical")

#: OpenGL 2.1's default light-model ambient colour (GL_LIGHT_MODEL_AMBIENT, Table 2.11).
OPENGL_DEFAULT_GLOBAL_AMBIENT = (0.2, 0.2, 0.2)
#: The largest shininess and spot exponent glMaterial / glLight accept (spec section 2.14.2).
OPENGL_MAX_EXPONENT = 128.0
#: Samples of the N.V axis of the tabulated specular albedo (physical ambient term).
ALBEDO_TABLE_SIZE = 129

__all__ = ["shade", "CONVENTIONS"]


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
    """``(v / |v|, |v|)``; the zero vector gives ``(0, 0)`` instead of NaN."""
    length = dr.norm(v)
    return v * dr.rcp(dr.maximum(length, 1e-30)), length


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


def _check_inputs(material, lights, convention):
    if convention not in CONVENTIONS:
        raise ValueError(f"convention must be one of {CONVENTIONS}, got {convention!r}")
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
    if convention == "opengl":
        # glMaterial / glLight reject these with GL_INVALID_VALUE; say so instead of extrapolating.
        if material.shininess > OPENGL_MAX_EXPONENT:
            raise ValueError(f"material.shininess must be in 0..128 for the opengl convention, "
                             f"got {material.shininess!r}")
        for index, light in enumerate(lights):
            if isinstance(light, SpotLight) and (light.exponent or 0.0) > OPENGL_MAX_EXPONENT:
                raise ValueError(f"lights[{index}].exponent must be in 0..128 for the opengl convention, "
                                 f"got {light.exponent!r}")
    return lights


# --------------------------------------------------------------------------------------
# Light geometry shared by the conventions
# --------------------------------------------------------------------------------------

class _Incidence:
    """Where one light is seen from a batch of points: direction, distance, factors.

    ``to_light`` L (unit), ``distance`` (``dr.inf`` for directional lights), ``positional``
    (a Python bool: OpenGL's w != 0), ``spot`` (the spot factor of the light's own falloff
    kind, 1 for non-spots), and for area lights the emitter cosine ``cos_emitter``.
    """

    def __init__(self, to_light, distance, positional, spot=1.0, cos_emitter=None):
        self.to_light, self.distance, self.positional = to_light, distance, positional
        self.spot, self.cos_emitter = spot, cos_emitter


def _spot_factor(light: SpotLight, to_light, convention):
    """The spot factor; the opengl convention always uses OpenGL's rule (exponent default 0)."""
    cos_angle = dr.dot(-to_light, _vector(light.axis))  # angle between the axis and light -> point
    cutoff_deg = _scalar(light.cutoff_deg)
    if convention == "opengl" or light.falloff == "opengl":
        return model.spot_falloff_opengl(cos_angle, cutoff_deg, _scalar(light.exponent or 0.0))
    to_rad = math.pi / 180.0
    falloff = model.spot_falloff_mitsuba(cos_angle, cutoff_deg * to_rad, _scalar(light.beam_width) * to_rad)
    return dr.select(cutoff_deg >= 180.0, 1.0, falloff)  # 180: not a spot (OpenGL's rule, kept everywhere)


def _incidence(light, points, convention):
    if isinstance(light, DirectionalLight):
        to_light = dr.zeros(mi.Vector3f, dr.width(points)) + _vector(light.to_light)
        return _Incidence(to_light, dr.full(mi.Float, dr.inf, dr.width(points)), positional=False)
    to_light, distance = _unit_and_length(mi.Vector3f(_point(light.position) - points))
    spot = _spot_factor(light, to_light, convention) if isinstance(light, SpotLight) else 1.0
    return _Incidence(to_light, distance, positional=True, spot=spot)


def _area_incidence(light: AreaLight, position, normal, view):
    """All (point, light sample) pairs of an area light, flattened point-major.

    Returns the gathered position, normal, view (width N*S), the incidence, and S.
    """
    samples = light.sample_points()
    count = dr.width(position)
    sample_count = samples.shape[0]
    sample_points = mi.Point3f(np.ascontiguousarray(samples.T.astype(np.float32)))
    pair = dr.arange(mi.UInt32, count * sample_count)
    per_point = dr.opaque(mi.UInt32, sample_count)
    point_index = pair // per_point
    sample_index = pair - point_index * per_point
    p = dr.gather(mi.Point3f, position, point_index)
    n = dr.gather(mi.Vector3f, normal, point_index)
    v = dr.gather(mi.Vector3f, view, point_index)
    on_light = dr.gather(mi.Point3f, sample_points, sample_index)
    to_light, distance = _unit_and_length(mi.Vector3f(on_light - p))
    # One-sided emitter: it lights only points on the side its normal faces.
    cos_emitter = dr.maximum(dr.dot(_vector(light.normal), -to_light), 0.0)
    return p, n, v, _Incidence(to_light, distance, positional=True, cos_emitter=cos_emitter), sample_count


def _visible(visibility, points, incidence):
    if visibility is None:
        return None
    return mi.Bool(visibility(points, incidence.to_light, incidence.distance))


def _shadowed(value, visible):
    return value if visible is None else dr.select(visible, value, 0.0)


# --------------------------------------------------------------------------------------
# Per-light terms of each convention (scalars per point, multiplied by colours here)
# --------------------------------------------------------------------------------------

class _MaterialValues:
    """The material's values as opaque Dr.Jit constants."""

    def __init__(self, material: Material):
        self.ambient = _colour(material.ambient)
        self.diffuse = _colour(material.diffuse)
        self.specular = _colour(material.specular)
        self.shininess = _scalar(material.shininess)
        self.emission = _colour(material.emission)
        self.lobe = material.lobe


def _light_factor(light, incidence, attenuation_on, weight):
    """``f_att spot weight``: attenuation (positional lights), spot falloff, sample weight,
    and zero behind an area light's emitting side; shared by the lecture and OpenGL terms."""
    factor = incidence.spot * weight
    if attenuation_on:
        factor = factor * model.distance_attenuation(incidence.distance, *[_scalar(c) for c in light.attenuation])
    if incidence.cos_emitter is not None:
        factor = dr.select(incidence.cos_emitter > 0.0, factor, 0.0)
    return factor


def _lecture_term(mat, light, normal, view, incidence, attenuation_on, weight):
    """``f_att spot (I_d k_d (N.L)+ + I_s k_s ((V.R)+)^n [N.L > 0])`` for one light."""
    n_dot_l = dr.dot(normal, incidence.to_light)
    specular = model.specular_brdf(mat.lobe, model.lobe_cosine(mat.lobe, normal, incidence.to_light, view),
                                   mat.shininess, normalized=False)
    specular = dr.select(n_dot_l > 0.0, specular, 0.0)  # the lecture: no highlight from behind
    colour = (_colour(light.intensity) * mat.diffuse * model.lambert(normal, incidence.to_light)
              + _colour(light.specular) * mat.specular * specular)
    return colour * _light_factor(light, incidence, attenuation_on, weight)


def _opengl_term(mat, light, normal, view, incidence, attenuation_on, weight, visible):
    """``att spot (a_m a_i + (N.L)+ d_m d_i + f (N.H)+^s s_m s_i)``; shadows spare the ambient part."""
    n_dot_l = dr.dot(normal, incidence.to_light)
    n_dot_h = model.lobe_cosine("blinn", normal, incidence.to_light, view)  # OpenGL always uses H
    specular = dr.select(n_dot_l > 0.0, model.opengl_power(n_dot_h, mat.shininess), 0.0)  # f_i
    direct = (_colour(light.intensity) * mat.diffuse * model.lambert(normal, incidence.to_light)
              + _colour(light.specular) * mat.specular * specular)
    colour = _colour(light.ambient) * mat.ambient + _shadowed(direct, visible)
    return colour * _light_factor(light, incidence, attenuation_on, weight)


def _physical_brdf_cos(mat, normal, view, to_light):
    """``f(V, L) (N.L)`` of the ``phong`` BSDF (normalised lobe), zero unless both cosines > 0."""
    n_dot_l = dr.dot(normal, to_light)
    n_dot_v = dr.dot(normal, view)
    specular = model.specular_brdf(mat.lobe, model.lobe_cosine(mat.lobe, normal, to_light, view),
                                   mat.shininess, normalized=True)
    brdf = mat.diffuse * model.diffuse_brdf() + mat.specular * specular
    return dr.select((n_dot_l > 0.0) & (n_dot_v > 0.0), brdf * n_dot_l, 0.0)


def _physical_term(mat, light, normal, view, incidence, weight):
    """``f (N.L) E``: E = I spot / d^2 (point, spot), the irradiance (directional), or
    ``L_e cos_e / d^2`` times the area per sample (area lights)."""
    brdf_cos = _physical_brdf_cos(mat, normal, view, incidence.to_light)
    if not incidence.positional:
        return brdf_cos * _colour(light.intensity)
    inverse_square = model.distance_attenuation(dr.maximum(incidence.distance, 1e-15), 0.0, 0.0, 1.0)
    geometry = incidence.spot * inverse_square
    if incidence.cos_emitter is not None:
        geometry = geometry * incidence.cos_emitter
    return brdf_cos * _colour(light.intensity) * (geometry * weight)


def _physical_ambient(mat, normal, view, radiance):
    """The unoccluded response to a constant environment: ``L (k_d + k_s a(N.V))``.

    ``a`` is :func:`model.specular_albedo`, tabulated at ``ALBEDO_TABLE_SIZE`` values of N.V
    in [0, 1] and interpolated linearly (the table costs 129 x 64^2 lanes; a per-point
    quadrature would cost N x 64^2). Zero where N.V <= 0 (the BSDF is one-sided).
    """
    nodes = dr.linspace(mi.Float, 0.0, 1.0, ALBEDO_TABLE_SIZE)
    table = model.specular_albedo(mat.lobe, nodes, mat.shininess, normalized=True)
    dr.eval(table)
    n_dot_v = dr.dot(normal, view)
    position = dr.clip(n_dot_v, 0.0, 1.0) * (ALBEDO_TABLE_SIZE - 1)
    index = mi.UInt32(dr.minimum(dr.floor(position), ALBEDO_TABLE_SIZE - 2))
    frac = position - mi.Float(index)
    albedo = dr.lerp(dr.gather(mi.Float, table, index), dr.gather(mi.Float, table, index + 1), frac)
    response = radiance * (mat.diffuse + mat.specular * albedo)
    return dr.select(n_dot_v > 0.0, response, 0.0)


# --------------------------------------------------------------------------------------
# shade
# --------------------------------------------------------------------------------------

def shade(position, normal, eye, material, lights, convention="lecture", visibility=None):
    """The colour leaving N surface points towards the eye, under ``lights``.

    Parameters:

    - ``position``, ``normal``: NumPy ``(N, 3)`` arrays, or Dr.Jit ``mi.Point3f`` /
      ``mi.Vector3f`` of width N. Normals need not be unit length; a zero (or non-finite)
      normal gives black, never NaN.
    - ``eye``: the camera position, a 3-tuple, or one per point (``(N, 3)`` / Array3f).
    - ``material``: a :class:`~phongvsphys.lights.Material`.
    - ``lights``: a list of lights from :mod:`phongvsphys.lights` (or one light).
    - ``convention``: ``"lecture"``, ``"opengl"`` or ``"physical"`` (below).
    - ``visibility``: optional ``visibility(points, to_light, distance) -> mi.Bool``, True
      where the light is visible from ``points`` along unit ``to_light`` up to ``distance``
      (``dr.inf`` for directional lights); called once per light, for an area light once
      with all (point x sample) pairs flattened point-major into one array. Ambient light
      is never shadowed.

    Returns RGB of the same kind as ``position``: a NumPy ``(N, 3)`` float32 array or an
    (unevaluated) ``mi.Color3f``.

    Notation: ``(x)+ = max(x, 0)``; L the unit vector to the light, V to the eye, N the unit
    normal, ``R = 2 (N.L) N - L``, ``H = normalize(L + V)``; for each light ``I_i`` its
    ``intensity`` (radiance for area lights), ``S_i`` its ``specular`` colour, ``A_i`` its
    ``ambient`` colour; ``I_a`` the sum of the ``AmbientLight`` intensities.

    ``"lecture"``: the seed's equation (``seed/lighting-lecture.txt``), per channel, unclamped::

        I = k_a I_a + sum_i f_att,i spot_i ( I_i k_d (N.L)+ + S_i k_s ((V.R)+)^n [N.L > 0] )

    with ``(N.H)+^n`` instead for ``lobe="blinn"``; ``f_att = 1/(c1 + c2 d + c3 d^2)`` for
    point and spot lights (1 for directional ones); ``spot_i`` the spot's own falloff
    (OpenGL ``cos^e`` or Mitsuba's linear ramp, 1 for other lights). An area light is
    ``samples`` point lights at :meth:`AreaLight.sample_points`, each with the colour
    ``radiance / samples`` (so the whole light has the lecture intensity ``I_i = radiance``),
    no distance attenuation (``f_att = 1``, as the lecture's default point light) and no
    emitter cosine, lighting only points on its emitting side. Material emission and the
    lights' ``ambient`` colours are not in the lecture's equation and are not used.

    ``"opengl"``: OpenGL 2.1 fixed-function lighting (spec section 2.14.1) with a local
    viewer (``GL_LIGHT_MODEL_LOCAL_VIEWER = TRUE``), one-sided (``TWO_SIDE = FALSE``),
    colour material off, per channel::

        c = clamp( e_m + a_m a_global + sum_i att_i spot_i ( a_m A_i + d_m I_i (N.L)+
                   + f_i s_m S_i (N.H)+^s ), 0, 1 ),       f_i = [N.L > 0]

    ``att_i = 1/(k_c + k_l d + k_q d^2)`` for positional lights (point, spot, area samples)
    and 1 for directional ones, scaling the ambient term too; ``spot_i = ((-L.s)+)^e`` inside
    the cutoff, 0 outside, 1 for cutoff 180 or non-spots (a spot's ``exponent`` defaults to
    GL's 0; a Mitsuba ``beam_width`` cannot be expressed and is ignored). The half vector is
    used whatever ``material.lobe`` says (GL has no mirror lobe). ``a_global`` is ``I_a``, or
    glLightModel's default (0.2, 0.2, 0.2) when no ``AmbientLight`` is given. Shininess and
    spot exponents above 128 are rejected (GL_INVALID_VALUE). Area lights are ``samples``
    positional GL lights with colours divided by ``samples`` and attenuation (1, 0, 0), on
    the emitting side only. With ``visibility``, shadows remove a light's diffuse and
    specular terms but keep its ambient term (GL has no shadows; this is the usual choice).

    ``"physical"``: outgoing radiance as Mitsuba's direct illumination computes it for the
    ``phong`` BSDF with the normalised lobe (:func:`model.specular_brdf`), per channel::

        L_o = e_m + L_env (k_d + k_s a(N.V)) + sum_i f(V, L) (N.L) E_i,
        f = k_d/pi + k_s norm(n) lobe(n),  zero unless N.L > 0 and N.V > 0

    with ``E_i = I_i spot_i / d^2`` for point and spot lights (Mitsuba's ``point`` /
    ``spot``; ``spot_i`` Mitsuba's linear falloff, or ``cos^e`` if the light has an
    exponent), ``E_i = I_i`` (the irradiance) for directional lights, and for an area light
    ``(A/S) sum_s L_e (N.L) (n_e.-L)+ / d^2`` over its S stratified points (the Monte Carlo
    estimate of the area integral, deterministic). ``L_env = I_a`` is the constant
    environment (Mitsuba's ``constant`` emitter), taken unoccluded: ``a`` is the lobe's
    directional albedo (:func:`model.specular_albedo`). Attenuation constants, ``k_a`` and
    the lights' ``ambient`` / ``specular`` colours do not apply; ``e_m`` is added where
    N.V > 0 as a one-sided area emitter's radiance. Note that the ``phong`` plugin rescales
    ``k_d`` and ``k_s`` when ``max(k_d + k_s) > 1`` (``ensure_energy_conservation``); pass the
    rescaled values here to match it.
    """
    lights = _check_inputs(material, lights, convention)
    from .backend import require_tool_variant
    require_tool_variant("shade()")
    numpy_in = not dr.is_array_v(position)
    points = _to_array3(position, mi.Point3f, "position")
    count = dr.width(points)
    normal = _to_array3(normal, mi.Vector3f, "normal", count)
    eye_points = _eye_points(eye, count)

    # Degenerate normals: black. Normalising by a guarded length keeps NaN out of every term.
    normal_length_sq = dr.squared_norm(normal)
    valid = (normal_length_sq > 0.0) & dr.isfinite(normal_length_sq)
    unit_normal = dr.select(valid, normal * dr.rsqrt(dr.select(valid, normal_length_sq, 1.0)), 0.0)
    view, _ = _unit_and_length(mi.Vector3f(eye_points - points))
    mat = _MaterialValues(material)

    ambient_lights = [light for light in lights if isinstance(light, AmbientLight)]
    ambient_sum = _sum_colours(light.intensity for light in ambient_lights)
    if convention == "lecture":
        result = mat.ambient * _colour(ambient_sum)
    elif convention == "opengl":
        global_ambient = ambient_sum if ambient_lights else OPENGL_DEFAULT_GLOBAL_AMBIENT
        result = mat.emission + mat.ambient * _colour(global_ambient)
    else:
        result = _physical_ambient(mat, unit_normal, view, _colour(ambient_sum))
        result = result + dr.select(dr.dot(unit_normal, view) > 0.0, mat.emission, 0.0)

    for light in lights:
        if isinstance(light, AmbientLight):
            continue
        if isinstance(light, AreaLight):
            p, n, v, incidence, sample_count = _area_incidence(light, points, unit_normal, view)
            visible = _visible(visibility, p, incidence)
            if convention == "physical":
                term = _physical_term(mat, light, n, v, incidence, _scalar(light.area / sample_count))
            elif convention == "lecture":
                term = _lecture_term(mat, light, n, v, incidence, False, _scalar(1.0 / sample_count))
            else:
                term = _opengl_term(mat, light, n, v, incidence, False, _scalar(1.0 / sample_count), visible)
            if convention != "opengl":
                term = _shadowed(term, visible)
            result = result + dr.block_sum(term, sample_count)
            continue
        incidence = _incidence(light, points, convention)
        visible = _visible(visibility, points, incidence)
        if convention == "physical":
            term = _shadowed(_physical_term(mat, light, unit_normal, view, incidence, 1.0), visible)
        elif convention == "lecture":
            term = _shadowed(_lecture_term(mat, light, unit_normal, view, incidence,
                                           incidence.positional, 1.0), visible)
        else:
            term = _opengl_term(mat, light, unit_normal, view, incidence, incidence.positional, 1.0, visible)
        result = result + term

    if convention == "opengl":
        result = dr.clip(result, 0.0, 1.0)
    result = dr.select(valid, result, 0.0)
    if numpy_in:
        return np.ascontiguousarray(np.asarray(result, dtype=np.float32).T)
    return result
