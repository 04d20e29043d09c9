"""The conventions of :func:`phongvsphys.render.evaluator.shade`: each gives its ambient term
and its term per light. :class:`OpenGLConvention` is OpenGL 2.1's fixed-function lighting;
:class:`ChainConvention` the lecture's equation with some of its physical corrections
(:class:`~phongvsphys.render.factors.Factors`) on. :func:`convention` is the one parser of a
convention's name.
"""

from __future__ import annotations

import drjit as dr
import mitsuba as mi
import numpy as np

from .. import model
from ..lights.delta import OPENGL_MAX_EXPONENT
from .environment import occluded_environment, unoccluded_environment
from .factors import CONVENTIONS, PRESETS, Factors
from .shading import _AreaPairs, _colour, _scalar, _shadowed, _sum_colours, _visible


#: OpenGL 2.1's default light-model ambient colour (GL_LIGHT_MODEL_AMBIENT, Table 2.11).
OPENGL_DEFAULT_GLOBAL_AMBIENT = (0.2, 0.2, 0.2)


class OpenGLConvention:
    """OpenGL 2.1 fixed-function lighting (spec section 2.14.1); see :func:`shade`."""

    name = "opengl"

    def check(self, material, lights):
        # glMaterial / glLight reject these with GL_INVALID_VALUE; say so instead of extrapolating.
        if material.shininess > OPENGL_MAX_EXPONENT:
            raise ValueError(f"material.shininess must be in 0..128 for the opengl convention, "
                             f"got {material.shininess!r}")
        for index, light in enumerate(lights):
            light.check_opengl(f"lights[{index}]")

    def ambient(self, mat, surface, ambient_lights, context):
        ambient_sum = _sum_colours(light.intensity for light in ambient_lights)
        global_ambient = ambient_sum if ambient_lights else OPENGL_DEFAULT_GLOBAL_AMBIENT
        return mat.emission + mat.ambient * _colour(global_ambient)

    def point_light(self, mat, light, surface, context):
        incidence = light.incidence(surface.position)
        visible = _visible(context.visibility, surface.position, incidence, surface.geometric_normal)
        return self._term(mat, light, surface.normal, surface.view, incidence, light.opengl_falloff(incidence), 1.0,
                          visible)

    def area_light(self, mat, light, surface, context):
        """``samples`` positional GL lights at the light's quadrature points, ``1/S`` of it each."""
        pairs = _AreaPairs(light, surface)
        uv = pairs.quadrature_uv(light)
        incidence = light.emission_at(uv.x, uv.y, pairs.position)
        visible = _visible(context.visibility, pairs.position, incidence, pairs.geometric_normal)
        term = self._term(mat, light, pairs.normal, pairs.view, incidence, 1.0, _scalar(1.0 / pairs.sample_count),
                          visible)
        return dr.block_sum(term, pairs.sample_count)

    @staticmethod
    def _term(mat, light, normal, view, incidence, spot, weight, visible):
        """``att spot (a_m a_i + (N.L)+ d_m d_i + f (N.H)+^s s_m s_i)``; shadows spare the ambient part."""
        n_dot_l = dr.dot(normal, incidence.to_light)
        n_dot_h = model.lobe("blinn").cosine(normal, incidence.to_light, view)  # OpenGL always uses H
        specular = dr.select(n_dot_l > 0.0, model.opengl_power(n_dot_h, mat.shininess), 0.0)  # f_i
        direct = (_colour(light.intensity) * mat.diffuse * model.lambert(normal, incidence.to_light)
                  + _colour(light.specular) * mat.specular * specular)
        factor = spot * weight
        if incidence.positional:
            factor = factor * light.attenuation_at(incidence.distance)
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

        Lecture: ``k_d (N.L)+`` and ``k_s lobe [N.L > 0]``. ``lambert_pi``: ``k_d/pi``.
        ``normalised_lobe``: ``k_s norm(n) lobe (N.L)+``, zero where ``N.V <= 0``, and both
        reflectances times the energy scale.
        """
        lobe = model.lobe(mat.lobe)
        n_dot_l = dr.dot(normal, to_light)
        cosine = lobe.cosine(normal, to_light, view)
        diffuse = mat.diffuse * model.lambert(normal, to_light) * sw.pick("lambert_pi", model.diffuse_brdf(), 1.0)
        raw = lobe.brdf(cosine, mat.shininess, normalized=False) if mat.shininess_bits is None else \
            model.clamped_power_bits(cosine, mat.shininess_bits)  # the same ((cosine)+)^n, fewer operations
        raw = dr.select(n_dot_l > 0.0, raw, 0.0)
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
        specular_colour = sw.pick("light_colour", intensity, _colour(light.specular))
        colour = intensity * diffuse + specular_colour * specular
        factor = spot * weight * emitter_scale
        if incidence.positional:
            lecture_attenuation = light.attenuation_at(incidence.distance)  # 1 for the lecture's area light
            inverse_square = model.distance_attenuation(dr.maximum(incidence.distance, 1e-15), 0.0, 0.0, 1.0)
            factor = factor * sw.pick("inverse_square", inverse_square, lecture_attenuation)
        if incidence.cos_emitter is not None:
            factor = dr.select(incidence.cos_emitter > 0.0, factor, 0.0)
        if visible is not None:
            factor = factor * sw.pick("shadows", dr.select(visible, 1.0, 0.0), 1.0)
        return colour * factor

    def point_light(self, mat, light, surface, context):
        sw = context.switches
        incidence = light.incidence(surface.position)
        spot = sw.pick("light_shapes", light.own_falloff(incidence), light.lecture_falloff(incidence))
        visible = (_visible(context.visibility, surface.position, incidence, surface.geometric_normal)
                   if sw.needed("shadows") else None)
        return self._light_term(sw, mat, light, surface.normal, surface.view, incidence, spot, 1.0, 1.0,
                                visible, context)

    #: Area lights of at most this many samples are summed sample by sample at the points'
    #: width (the error budget's 4), instead of over (point, sample) pairs: no array of pairs
    #: is evaluated, so every term of a :func:`shade` call, and of several calls traced
    #: together (one per combination of factors), stays in one kernel.
    SAMPLES_PER_POINT = 8

    def area_light(self, mat, light, surface, context):
        """Lecture: a point light at the centre (:meth:`~phongvsphys.lights.SurfaceLight.centre_emission`).
        ``light_shapes``: ``samples`` points over the surface, at the fixed quadrature points,
        or with a ``seed`` randomly shifted per shading point (unbiased, stratified). Each
        carries ``1/S`` of the light."""
        if light.samples <= self.SAMPLES_PER_POINT:
            return self._area_light_per_point(mat, light, surface, context)
        pairs = _AreaPairs(light, surface)
        sw = context.switches.at(pairs.point_index)
        incidence = light.centre_emission(pairs.position)
        if sw.needed("light_shapes"):
            uv = pairs.quadrature_uv(light)
            if context.seed is not None:
                shift = dr.gather(mi.Point2f, context.random_2d(context.point_ids(surface.count),
                                                                stream=context.next_stream()), pairs.point_index)
                uv = uv + shift
                uv = uv - dr.floor(uv)
            incidence = light.emission_at(uv.x, uv.y, pairs.position).select(sw.mask("light_shapes"), incidence)
        # Radiometric units: a patch of A/S of a Lambertian emitter has intensity L_e (A/S) cos(theta_e).
        emitter_scale = sw.pick("area_units", incidence.emitter_area, 1.0)
        visible = (_visible(context.visibility, pairs.position, incidence, pairs.geometric_normal)
                   if sw.needed("shadows") else None)
        term = self._light_term(sw, mat.at(pairs.point_index), light, pairs.normal, pairs.view, incidence, 1.0,
                                emitter_scale, _scalar(1.0 / pairs.sample_count), visible, context)
        return dr.block_sum(term, pairs.sample_count)

    def _area_light_per_point(self, mat, light, surface, context):
        """:meth:`area_light` as a sum over its samples, each at the points' width: the same
        samples, random shift, shadow rays and weights, the samples added in their order."""
        sw = context.switches
        centre = light.centre_emission(surface.position)
        shift = None
        if sw.needed("light_shapes") and context.seed is not None:
            shift = context.random_2d(context.point_ids(surface.count), stream=context.next_stream())
        weight = _scalar(1.0 / light.samples)
        total = None
        for u, v in light.sample_uv().astype(np.float32).tolist():  # a loop over S samples, not points
            incidence = centre
            if sw.needed("light_shapes"):
                uv = mi.Point2f(u, v) if shift is None else mi.Point2f(u, v) + shift
                if shift is not None:
                    uv = uv - dr.floor(uv)
                incidence = light.emission_at(uv.x, uv.y, surface.position).select(sw.mask("light_shapes"), centre)
            emitter_scale = sw.pick("area_units", incidence.emitter_area, 1.0)
            visible = (_visible(context.visibility, surface.position, incidence, surface.geometric_normal)
                       if sw.needed("shadows") else None)
            term = self._light_term(sw, mat, light, surface.normal, surface.view, incidence, 1.0, emitter_scale,
                                    weight, visible, context)
            total = term if total is None else total + term
        return total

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
            result = sw.pick("environment", unoccluded_environment(mat, surface, radiance), lecture)
        occluding = ambient_lights and context.visibility is not None and context.seed is not None
        if occluding and sw.needed("occlusion"):
            environment_mc, visible_fraction = occluded_environment(mat, surface, radiance, context)
            occluded = sw.pick("environment", environment_mc, lecture * visible_fraction)
            result = sw.pick("occlusion", occluded, result)
        emission = dr.select(n_dot_v > 0.0, mat.emission, 0.0)
        return result + sw.pick("area_units", emission, 0.0)

    def finish(self, result):
        return result


def convention(convention):
    """The convention object for a name (``"lecture"``, ``"opengl"``, ``"physical"``) or :class:`Factors`."""
    if isinstance(convention, Factors):
        return ChainConvention(convention)
    if isinstance(convention, str) and convention == "opengl":
        return OpenGLConvention()
    if isinstance(convention, str) and convention in PRESETS:
        return ChainConvention(PRESETS[convention], convention)
    raise ValueError(f"convention must be one of {CONVENTIONS} or a phongvsphys.evaluator.Factors, "
                     f"got {convention!r}")

