"""The standalone Dr.Jit evaluator: the lecture's lighting model at many points at once.

:func:`shade` computes the outgoing colour at N surface points for a material and a list of
lights (:mod:`phongvsphys.lights`) in one of three conventions: the lecture's equation as
written, OpenGL 2.1's fixed-function lighting, or the radiance Mitsuba's direct illumination
computes for the ``phong`` BSDF (:mod:`phongvsphys.render.conventions`). All formulas come
from :mod:`phongvsphys.model`.
"""

from __future__ import annotations

import drjit as dr
import mitsuba as mi
import numpy as np

from ..lights import LIGHT_TYPES, Material
from .conventions import ChainConvention, convention as _convention
from .factors import Factors, _Switches
from .. import model
from .shading import _Context, _eye_points, _MaterialValues, _Surface, _to_array3

__all__ = ["shade"]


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
          seed=None, env_samples=4, environment=None, lanes=None, reflectance=None, geometric_normal=None,
          part="all"):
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
      offset the shadow ray's origin along them (:func:`phongvsphys.render.gbuffer.make_visibility`).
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
    - ``part``: ``"all"`` (default) the whole sum; ``"ambient"`` its ambient term (with the
      material's emission) alone, ``"lights"`` the lights' terms alone (a :class:`Factors`
      convention only: its two parts add up to the whole, and each reads only the factors of
      :data:`~phongvsphys.render.factors.TERM_FACTORS`).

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
    from ..backend import require_tool_variant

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
    unit_normal, normal_length = model.unit_and_length(normal)
    valid = (normal_length > 0.0) & dr.isfinite(normal_length)
    unit_normal = dr.select(valid, unit_normal, 0.0)
    view, _ = model.unit_and_length(mi.Vector3f(eye_points - points))
    if geometric_normal is not None:
        geometric_normal = _to_array3(geometric_normal, mi.Vector3f, "geometric_normal", count)
    surface = _Surface(points, unit_normal, view, count, geometric_normal)
    mat = _MaterialValues(material, reflectance)
    factors = conv.factors if isinstance(conv, ChainConvention) else Factors()
    if lanes is not None and not isinstance(conv, ChainConvention):
        raise ValueError("lanes (one combination of factors per point) need a Factors convention")
    if part not in ("all", "ambient", "lights"):
        raise ValueError(f"part must be 'all', 'ambient' or 'lights', got {part!r}")
    if part != "all" and not isinstance(conv, ChainConvention):
        raise ValueError("a part of the sum needs a Factors convention (OpenGL's clamps the whole sum)")
    context = _Context(_Switches(factors, lanes), visibility, seed, int(env_samples), environment)

    result = dr.zeros(mi.Color3f, count)
    if part != "lights":
        context.start_term(0)
        result = conv.ambient(mat, surface, [light for light in lights if light.is_ambient], context)
    for index, light in enumerate(lights if part != "ambient" else ()):  # a loop over lights, not points
        context.start_term(index + 1)  # each term's random streams are its own, whichever parts are shaded
        result = result + light.reflected(conv, mat, surface, context)
    result = dr.select(valid, conv.finish(result), 0.0)
    if numpy_in:
        return np.ascontiguousarray(np.asarray(result, dtype=np.float32).T)
    return result
