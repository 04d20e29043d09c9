"""The environment's light at shading points, reflected by the physical ``phong`` BRDF: its
unoccluded closed form (a tabulated directional albedo) and its occluded Monte Carlo
estimate, with the BSDF's own sampling and, for a map that can sample itself, the map's,
combined by multiple importance sampling (Veach & Guibas 1995).
"""

from __future__ import annotations

import drjit as dr
import mitsuba as mi

from .. import model
from ..lights import Incidence as _Incidence
from .shading import _visible


#: Samples of the N.V axis of the tabulated specular albedo (physical ambient term).
ALBEDO_TABLE_SIZE = 129


def unoccluded_environment(mat, surface, radiance):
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


def occluded_environment(mat, surface, radiance, context):
    """Monte Carlo ``int f (N.L) L_env(L) V(L) dL`` and the visible fraction ``(1/pi) int V (N.L) dL``.

    ``f`` is the physical BRDF (as in :meth:`_unoccluded_environment`). ``env_samples``
    directions per point from the ``phong`` BSDF's own mixture: the lobe with probability
    ``w_s`` (luminance of k_s over k_d + k_s), else a cosine-weighted hemisphere;
    estimator ``f (N.L) L V / pdf`` (pdf of the mixture). ``L_env`` is the scene's
    environment or the constant ``I_a``; an environment that can sample itself
    (``radiance``, ``sample``, ``pdf``: :class:`EnvironmentMap`) adds as many
    directions from its own sampling, combined by multiple importance sampling.
    """
    samples = context.env_samples
    count = surface.count
    # The lobe choice's, the direction's, and the map's own sampling's random streams.
    streams = (context.next_stream(), context.next_stream())
    if context.environment is not None and hasattr(context.environment, "sample"):
        streams = streams + (context.next_stream(),)
    if samples <= SAMPLES_PER_POINT:
        # Sample by sample at the points' width: no (point, sample) array is evaluated, so the
        # estimate stays in the kernel of its shade call (and is shared by the combinations of
        # factors traced beside it, which all use it alike).
        ids = context.point_ids(count) * samples
        estimate = visible_fraction = None
        for k in range(samples):  # a loop over the samples, not the points
            e, f = _environment_samples(mat, surface.position, surface.normal, surface.geometric_normal,
                                        surface.view, ids + k, radiance, context, streams)
            estimate, visible_fraction = (e, f) if estimate is None else (estimate + e, visible_fraction + f)
        per_point, visible_fraction = estimate / samples, visible_fraction / samples
    else:
        pair = dr.arange(mi.UInt32, count * samples)
        point_index = pair // samples  # a literal divisor: no integer division per sample (see _AreaPairs)
        ids = dr.gather(mi.UInt32, context.point_ids(count), point_index) * samples + \
            (pair - point_index * samples)
        estimate, fraction = _environment_samples(
            mat.at(point_index), dr.gather(mi.Point3f, surface.position, point_index),
            dr.gather(mi.Vector3f, surface.normal, point_index),
            dr.gather(mi.Vector3f, surface.geometric_normal, point_index),
            dr.gather(mi.Vector3f, surface.view, point_index), ids, radiance, context, streams)
        per_point = mi.Color3f([dr.block_sum(estimate[c], samples) for c in range(3)]) / samples
        visible_fraction = dr.block_sum(fraction, samples) / samples
    one_sided = dr.dot(surface.normal, surface.view) > 0.0
    return dr.select(one_sided, per_point, 0.0), visible_fraction


#: Environment samples per point up to which :func:`occluded_environment` sums them one by one
#: at the points' width (the error budget's 4) instead of over (point, sample) pairs.
SAMPLES_PER_POINT = 8


def _environment_samples(mat, p, n, geometric_n, v, ids, radiance, context, streams):
    """One sample of :func:`occluded_environment` per entry (of ``ids``, which seed it): the
    estimate ``f (N.L) L V / pdf`` and the visible fraction's ``cos / pdf``; ``streams`` the
    random streams of the lobe choice, the direction and (for a map that samples itself) the
    map's direction, the same for every sample."""
    rng_choice = context.random_1d(ids, stream=streams[0])
    sample = context.random_2d(ids, stream=streams[1])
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
        env_dir, env_radiance, env_pdf = environment.sample(p, context.random_2d(ids, stream=streams[2]))
        env_local = frame.to_local(env_dir)
        env_valid = (mi.Frame3f.cos_theta(env_local) > 0.0) & (env_pdf > 0.0)
        env_visible = env_valid & _visible(context.visibility, p, _Incidence(env_dir, unbounded, False), geometric_n)
        pdf_b = bsdf_pdf(env_local)
        env_term = brdf_cos(env_local) * env_radiance * dr.select(env_visible, dr.rcp(dr.select(env_valid, env_pdf + pdf_b, 1.0)), 0.0)
        estimate = estimate + env_term  # f L V w_e / p_e with w_e = p_e / (p_e + p_b)
    return estimate, cos_pdf * inv_pdf



class EnvironmentMap:
    """A Mitsuba environment emitter (``envmap``, ``sunsky``) as the evaluator's occlusion
    step uses it: the radiance arriving from given directions, and Mitsuba's own importance
    sampling of it (``sample_direction`` / ``pdf_direction``), so that a small bright sun is
    found. Parameter ``emitter``: the scene's environment."""

    def __init__(self, emitter):
        self.emitter = emitter

    def radiance(self, to_light):
        """The radiance arriving along ``-to_light`` (from the direction ``to_light``)."""
        import drjit as dr
        import mitsuba as mi

        si = dr.zeros(mi.SurfaceInteraction3f, dr.width(to_light))
        si.wi = -to_light  # Mitsuba evaluates an environment at -(direction of travel)
        return mi.Color3f(self.emitter.eval(si))

    __call__ = radiance

    def _interaction(self, points):
        import drjit as dr
        import mitsuba as mi

        it = dr.zeros(mi.Interaction3f, dr.width(points))
        it.p = mi.Point3f(points)
        return it

    def sample(self, points, sample2):
        """Directions from the emitter's own sampling: ``(to_light, radiance, pdf)``."""
        import mitsuba as mi

        ds, weight = self.emitter.sample_direction(self._interaction(points), mi.Point2f(sample2))
        return mi.Vector3f(ds.d), mi.Color3f(weight) * ds.pdf, mi.Float(ds.pdf)

    def pdf(self, points, to_light):
        """The density (solid angle) with which :meth:`sample` draws ``to_light``."""
        import drjit as dr
        import mitsuba as mi

        ds = dr.zeros(mi.DirectionSample3f, dr.width(to_light))
        ds.d = mi.Vector3f(to_light)
        return mi.Float(self.emitter.pdf_direction(self._interaction(points), ds))
