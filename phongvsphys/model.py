"""The lecture's lighting model, as Dr.Jit functions: the one place where its formulas live.

Every formula of the empirical model and of its energy-normalised BRDF form is written
here once, and the ``phong`` BSDF plugin, the standalone evaluator, the fits and the plots
all call these functions. They are generic over Dr.Jit array types: the same code runs on
Python floats, scalar variants, and JIT (LLVM / CUDA) arrays, with or without AD.

Conventions, stated once (the rest of the package refers here):

- **Direction convention.** All direction vectors are unit length and point *away* from
  the surface point: ``L`` (``light_dir``) towards the light, ``V`` (``view_dir``)
  towards the viewer, ``N`` the surface normal. In Mitsuba's BSDF interface ``si.wi`` is
  ``V`` and ``wo`` is ``L``, both in the local shading frame, where ``N = +z``.
- ``(x)+ = max(x, 0)``.
- Angles passed in are in radians unless a name ends in ``_deg``.
- The lecture's total, per light ``i`` and per colour channel::

      I = k_a I_a + sum_i f_att,i I_i ( k_d (N.L)+ + k_s ((V.R)+)^n ),   R = 2 (N.L) N - L

- A specular lobe is an object (:class:`PhongLobe`, :class:`BlinnLobe`, chosen once by
  :func:`lobe`) holding its cosine, normalisation, BRDF, sampling and density side by
  side, as pbrt-v4's BxDFs and Mitsuba 3's BSDFs do; the module-level functions taking a
  lobe name (:func:`lobe_cosine`, :func:`specular_brdf`, :func:`specular_albedo`) are thin
  wrappers around it.

Sources: Phong, "Illumination for computer generated pictures", CACM 1975; Blinn,
"Models of light reflection for computer synthesized pictures", SIGGRAPH 1977;
Lafortune & Willems, "Using the modified Phong reflectance model for physically based
rendering", 1994; the OpenGL 2.1 specification, section 2.14.1; Mitsuba 0.6 ``phong``.
"""

from __future__ import annotations

import math

import drjit as dr

INV_PI = 1.0 / math.pi
INV_TWO_PI = 0.5 / math.pi


def _vector3(x, y, z):
    """A 3-vector of the active Mitsuba variant's type (scalar or JIT array)."""
    import mitsuba as mi
    return mi.Vector3f(x, y, z)


def _local_normal():
    """The normal of the local shading frame, ``+z``, in the active variant's vector type."""
    return _vector3(0.0, 0.0, 1.0)


def _frame_to_world(axis, local):
    """The vector ``local``, given in a frame whose ``+z`` is the unit ``axis``, in the coordinates of ``axis``."""
    import mitsuba as mi
    return mi.Frame3f(axis).to_world(local)


# --------------------------------------------------------------------------------------
# Geometry
# --------------------------------------------------------------------------------------

def reflect(light_dir, normal):
    """Mirror ``light_dir`` about ``normal``: ``R = 2 (N.L) N - L``.

    Parameter ``light_dir``: unit vector L towards the light. Parameter ``normal``: unit N.
    Returns R, which makes the same angle with N as L, in the plane of N and L.
    """
    return 2.0 * dr.dot(normal, light_dir) * normal - light_dir


def half_vector(light_dir, view_dir):
    """Blinn's half vector ``H = (L + V) / |L + V|`` (zero when L = -V)."""
    h = light_dir + view_dir
    return h * dr.rsqrt(dr.maximum(dr.squared_norm(h), 1e-30))


def lambert(normal, light_dir):
    """Lambert's cosine law: ``(N.L)+``, the cosine of the angle of incidence, clamped."""
    return dr.maximum(dr.dot(normal, light_dir), 0.0)


def clamped_power(cosine, exponent):
    """``((cosine)+)^exponent``, defined as 0 where ``cosine <= 0`` (even for exponent 0).

    Written with a select so that ``0^0``, ``log(0)`` and huge exponents never give NaN.
    """
    c = dr.clip(cosine, 0.0, 1.0)
    return dr.select(cosine > 0.0, dr.power(dr.maximum(c, 1e-30), exponent), 0.0)


def phong_lobe(view_dir, reflected_dir, exponent):
    """Phong's specular lobe ``((V.R)+)^n`` (Phong 1975)."""
    return clamped_power(dr.dot(view_dir, reflected_dir), exponent)


def blinn_lobe(normal, half_dir, exponent):
    """Blinn's specular lobe ``((N.H)+)^n`` (Blinn 1977)."""
    return clamped_power(dr.dot(normal, half_dir), exponent)


# --------------------------------------------------------------------------------------
# Lights: distance attenuation and spotlight falloff
# --------------------------------------------------------------------------------------

def distance_attenuation(distance, c1=1.0, c2=0.0, c3=0.0):
    """The lecture's ``f_att = 1/(c1 + c2 d + c3 d^2)`` (OpenGL: k_c, k_l, k_q).

    ``(0, 0, 1)`` is the physical inverse-square law.
    """
    return dr.rcp(c1 + c2 * distance + c3 * distance * distance)


def spot_falloff_opengl(cos_angle, cutoff_deg, exponent):
    """OpenGL's spotlight factor: ``(cos a)^e`` inside the cone, 0 outside, 1 if not a spot.

    Parameter ``cos_angle``: cosine of the angle between the spot axis and the direction
    from the light to the point (``-L.s`` in the spec). ``cutoff_deg``: the cutoff angle in
    degrees, 0..90, or 180 meaning "not a spotlight" (factor 1 everywhere). ``exponent``: e.
    """
    cos_cutoff = dr.cos(cutoff_deg * (math.pi / 180.0))
    cone = dr.select(cos_angle >= cos_cutoff, dr.power(dr.maximum(cos_angle, 1e-30), exponent), 0.0)
    return dr.select(cutoff_deg >= 180.0, 1.0, cone)


def spot_falloff_mitsuba(cos_angle, cutoff, beam_width):
    """Mitsuba 3's ``spot`` falloff: 1 inside ``beam_width``, linear in angle to 0 at ``cutoff``.

    Parameters: ``cos_angle`` as in :func:`spot_falloff_opengl`; ``cutoff`` and
    ``beam_width`` in radians, ``beam_width < cutoff``.
    """
    angle = dr.acos(dr.clip(cos_angle, -1.0, 1.0))
    ramp = (cutoff - angle) / (cutoff - beam_width)
    inside = dr.select(cos_angle >= dr.cos(beam_width), 1.0, ramp)
    return dr.select(cos_angle > dr.cos(cutoff), inside, 0.0)


# --------------------------------------------------------------------------------------
# Sampling the lobes (local frames: the lobe axis is +z)
# --------------------------------------------------------------------------------------

def sample_cosine_power(sample, exponent):
    """Sample a direction around +z with density proportional to ``cos^n`` (Lafortune 1994).

    ``cos a = u1^(1/(n+1))``, ``phi = 2 pi u2``. Parameter ``sample``: a 2D uniform sample.
    Returns ``(direction, pdf)`` with ``pdf = (n+1)/(2 pi) cos^n a`` per unit solid angle.
    """
    cos_a = dr.power(dr.maximum(sample.x, 1e-30), dr.rcp(exponent + 1.0))
    sin_a = dr.safe_sqrt(1.0 - cos_a * cos_a)
    sin_phi, cos_phi = dr.sincos(2.0 * math.pi * sample.y)
    direction = _vector3(sin_a * cos_phi, sin_a * sin_phi, cos_a)
    return direction, cosine_power_pdf(cos_a, exponent)


def cosine_power_pdf(cosine, exponent):
    """Density of :func:`sample_cosine_power`: ``(n+1)/(2 pi) ((cos)+)^n``."""
    return (exponent + 1.0) * INV_TWO_PI * clamped_power(cosine, exponent)


def reflect_about(direction, axis):
    """Mirror ``direction`` about the unit ``axis``: ``2 (d.a) a - d`` (same as :func:`reflect`)."""
    return reflect(direction, axis)


def half_vector_jacobian(cos_view_half):
    """``d omega_h / d omega_o = 1 / (4 |V.H|)``: converts a half-vector pdf to one over L."""
    return dr.rcp(4.0 * dr.maximum(dr.abs(cos_view_half), 1e-30))


# --------------------------------------------------------------------------------------
# Specular lobes as objects: cosine, normalisation, BRDF, sampling and density side by side
# --------------------------------------------------------------------------------------

class SpecularLobe:
    """A specular lobe ``k_s ((cosine)+)^n``: what depends on which lobe it is, in one place.

    Each subclass provides ``cosine(normal, light_dir, view_dir)`` (the cosine raised to the
    power n), ``normalization(exponent)`` (the factor that makes it an energy-conserving
    BRDF), ``sample(sample2, view_dir, exponent)`` and ``pdf(light_dir, view_dir, exponent)``
    (its importance sampling); :meth:`brdf`, :meth:`eval` and :meth:`albedo` follow from
    them here. As in pbrt-v4's BxDFs and Mitsuba 3's BSDFs, ``sample`` and ``pdf`` work in
    the local shading frame (``N = +z``); ``cosine`` and ``eval`` take any normal. Directions
    follow the module's direction convention. Select a lobe with :func:`lobe`.
    """

    #: The name :func:`lobe` selects the lobe by (the ``phong`` plugin's ``lobe`` value).
    name = ""

    def brdf(self, cosine, exponent, normalized=True):
        """The lobe as a BRDF value per unit ``k_s``, from its cosine.

        Parameter ``cosine``: from :meth:`cosine`. Parameter ``exponent``: n >= 0.
        Parameter ``normalized``: multiply by :meth:`normalization`; ``False`` gives the
        lecture's raw ``((cosine)+)^n`` used as a BRDF.
        """
        value = clamped_power(cosine, exponent)
        return value * self.normalization(exponent) if normalized else value

    def eval(self, normal, light_dir, view_dir, exponent, normalized=True):
        """The lobe as a BRDF value per unit ``k_s``, from directions (no cosine factor).

        Parameters ``normal``, ``light_dir``, ``view_dir``: unit N, L, V (the module's
        direction convention). ``exponent`` and ``normalized``: as for :meth:`brdf`.
        """
        return self.brdf(self.cosine(normal, light_dir, view_dir), exponent, normalized)

    def albedo(self, cos_theta_view, exponent, normalized=True, resolution=64):
        """Directional albedo of the lobe per unit ``k_s``: ``int f_s(V, L) (N.L)+ dL``.

        The integral runs over the upper hemisphere of directions L; ``f_s`` is
        :meth:`brdf` (zero unless both cosines are positive), so the result is what a
        white, unoccluded constant environment of radiance 1 reflects through the specular
        lobe towards V. With ``normalized=True`` it is exactly 1 at normal incidence for
        both lobes (that is what the normalisations are designed for) and falls below 1
        elsewhere, as the lobe loses energy under the horizon.

        Parameter ``cos_theta_view``: ``N.V``, a Dr.Jit Float of width K (or a Python float);
        values <= 0 give 0 (one-sided, as the ``phong`` BSDF). Parameter ``exponent``: n >= 0,
        width 1 or K. Parameter ``normalized``: as for :meth:`brdf`. Parameter ``resolution``:
        the quadrature uses ``resolution^2`` stratified points (cell centres) per view direction.

        Quadrature: the lobe's own importance sampling, :meth:`sample`, the same warp as the
        ``phong`` BSDF's (Lafortune & Willems 1994). The estimator ``f_s (N.L) / pdf`` is then
        nearly constant (``(n+2)/(n+1) (N.L)`` for the normalised mirror lobe); ``u1 = s^2``
        with ``s`` and ``u2`` at the centres of a ``resolution^2`` grid (weight ``2 s``) makes
        it smooth at ``u1 = 0`` too. Measured against 1024^2 points, the default 64^2 give an
        absolute error below 1e-4 for n >= 5 and up to 1.6e-3 for n < 5 (wide lobes, cut off
        by the horizon: there the integrand jumps). All K x resolution^2 terms are one
        vectorised Dr.Jit expression, summed per view direction with ``dr.block_sum``.
        Returns a Float of width K.
        """
        import mitsuba as mi

        resolution = int(resolution)
        if resolution < 1:
            raise ValueError(f"resolution must be >= 1, got {resolution}")
        cos_view = mi.Float(cos_theta_view)
        exponent = mi.Float(exponent)
        views = dr.width(cos_view)
        per_view = resolution * resolution

        index = dr.arange(mi.UInt32, views * per_view)
        view_index = index // per_view
        cell = index - view_index * per_view
        row = cell // resolution
        # u = s^2 with s at cell centres: the estimator behaves like u^(1/(n+1)) near u = 0,
        # whose infinite slope would make the midpoint rule first order; in s it is smooth.
        s = (mi.Float(cell - row * resolution) + 0.5) / resolution
        sample = mi.Point2f(dr.square(s), (mi.Float(row) + 0.5) / resolution)
        cos_v = dr.gather(mi.Float, cos_view, view_index)
        if dr.width(exponent) > 1:
            exponent = dr.gather(mi.Float, exponent, view_index)

        view = mi.Vector3f(dr.safe_sqrt(1.0 - dr.square(cos_v)), 0.0, cos_v)
        light, pdf = self.sample(sample, view, exponent)
        cos_l = light.z
        value = self.eval(_local_normal(), light, view, exponent, normalized) * cos_l
        valid = (cos_v > 0.0) & (cos_l > 0.0) & (pdf > 0.0)
        estimate = dr.select(valid, 2.0 * s * value / dr.select(valid, pdf, 1.0), 0.0)  # 2s = du/ds
        return dr.block_sum(estimate, per_view) / per_view

    def __repr__(self):
        return f"{type(self).__name__}()"


class PhongLobe(SpecularLobe):
    """Phong's mirror lobe ``((V.R)+)^n`` (Phong 1975), normalised as Lafortune & Willems 1994."""

    name = "phong"

    def cosine(self, normal, light_dir, view_dir):
        """``V.R`` with ``R`` the mirror image of ``L`` about ``N`` (equal to ``L.R(V)``)."""
        return dr.dot(view_dir, reflect(light_dir, normal))

    def normalization(self, exponent):
        """Lafortune & Willems' factor ``(n+2)/(2 pi)`` for the mirror lobe ``cos^n a``.

        With it, ``k_s (n+2)/(2 pi) cos^n a`` reflects exactly ``k_s`` at normal incidence
        (cosine weighted) and less elsewhere, so ``k_d + k_s <= 1`` conserves energy.
        Parameter ``exponent``: n >= 0 (finite for every finite float32 n).
        """
        return (exponent + 2.0) * INV_TWO_PI

    def sample(self, sample2, view_dir, exponent):
        """A light direction from ``cos^n`` around the mirror direction ``R(V)`` (Lafortune 1994).

        Parameters: ``sample2``, a 2D uniform sample; ``view_dir``, V in the local frame;
        ``exponent``, n. Returns ``(L, pdf)``, the pdf per unit solid angle of L (it may lie
        below the horizon: callers reject those).
        """
        local, pdf = sample_cosine_power(sample2, exponent)
        return _frame_to_world(reflect(view_dir, _local_normal()), local), pdf

    def pdf(self, light_dir, view_dir, exponent):
        """Density of :meth:`sample` at ``light_dir`` (local frame): ``(n+1)/(2 pi) ((L.R(V))+)^n``."""
        return cosine_power_pdf(self.cosine(_local_normal(), light_dir, view_dir), exponent)


class BlinnLobe(SpecularLobe):
    """Blinn's half-vector lobe ``((N.H)+)^n`` (Blinn 1977), with its exact normalisation."""

    name = "blinn"

    def cosine(self, normal, light_dir, view_dir):
        """``N.H`` with ``H`` the half vector of ``L`` and ``V``."""
        return dr.dot(normal, half_vector(light_dir, view_dir))

    def normalization(self, exponent):
        """Exact BRDF normalisation of the Blinn lobe ``(N.H)^n`` at normal incidence::

            (n+2)(n+4) / (8 pi (2^(-n/2) + n))

        It is ``1/pi`` at ``n = 0`` (the lobe becomes Lambertian) and tends to ``(n+8)/(8 pi)``
        for large ``n`` (see :func:`blinn_normalization_approx`). Derivation: F. Giesen,
        "The Blinn-Phong normalization zoo", 2009. Parameter ``exponent``: n >= 0.

        Evaluated as ``(n+2)/(8 pi) * ((n+4) / (2^(-n/2) + n))``: the product ``(n+2)(n+4)``
        overflows float32 for n > 1.8e19 (inf / inf, then NaN), while the second factor lies
        in [1, 4] for every n >= 0, so this is finite for every finite float32 n.
        """
        n = exponent
        return (n + 2.0) * (0.125 * INV_PI) * ((n + 4.0) / (dr.exp2(-0.5 * n) + n))

    def sample(self, sample2, view_dir, exponent):
        """A light direction by reflecting V about a half vector drawn from ``cos^n`` around N.

        Parameters as for :meth:`PhongLobe.sample`. Returns ``(L, pdf)`` with the pdf of
        :meth:`pdf`: where ``V.H < 0`` the reflected L lies below the horizon and its own half
        vector is ``-H``, so no half vector above the horizon leads there and its pdf is 0.
        """
        half, _ = sample_cosine_power(sample2, exponent)
        light = reflect_about(view_dir, half)
        return light, self.pdf(light, view_dir, exponent)

    def pdf(self, light_dir, view_dir, exponent):
        """Density of :meth:`sample` at ``light_dir`` (local frame): ``(n+1)/(2 pi) (N.H)^n / (4 L.H)``,
        the half vector's density times the Jacobian ``d omega_h / d omega_L`` (Walter et al. 2007).

        It exceeds float32 (and is +inf) only where ``(n+1)/(8 pi V.H) > 3.4e38``: for n
        beyond 1e37 V.H, a lobe far narrower than float32 directions resolve."""
        cosine = self.cosine(_local_normal(), light_dir, view_dir)
        return cosine_power_pdf(cosine, exponent) * \
            half_vector_jacobian(dr.dot(light_dir, half_vector(light_dir, view_dir)))


#: The lobes by name, in the order the command line and the plugin document them.
_LOBES_BY_NAME = {each.name: each for each in (PhongLobe(), BlinnLobe())}
LOBES = tuple(_LOBES_BY_NAME)


def lobe(name):
    """The specular lobe called ``name``: :class:`PhongLobe` for ``"phong"``, :class:`BlinnLobe`
    for ``"blinn"``. Parameter ``name``: a lobe name, or a lobe object (returned as it is).
    Raises ``ValueError`` naming the choices for anything else."""
    if isinstance(name, SpecularLobe):
        return name
    try:
        return _LOBES_BY_NAME[name]
    except (KeyError, TypeError):  # TypeError: an unhashable value
        raise ValueError(f"lobe must be one of {LOBES}, got {name!r}") from None


_as_lobe = lobe  # for the wrappers below, whose parameter called ``lobe`` hides the function


def lobe_cosine(lobe, normal, light_dir, view_dir):
    """The cosine a specular lobe is raised to: ``V.R`` for ``"phong"``, ``N.H`` for ``"blinn"``.

    Parameter ``lobe``: a name or object for :func:`lobe`; the others as for
    :meth:`SpecularLobe.eval`.
    """
    return _as_lobe(lobe).cosine(normal, light_dir, view_dir)


def phong_normalization(exponent):
    """:meth:`PhongLobe.normalization`, ``(n+2)/(2 pi)``, of the exponent ``exponent``."""
    return _LOBES_BY_NAME["phong"].normalization(exponent)


def blinn_normalization(exponent):
    """:meth:`BlinnLobe.normalization`, ``(n+2)(n+4)/(8 pi (2^(-n/2)+n))``, of ``exponent``."""
    return _LOBES_BY_NAME["blinn"].normalization(exponent)


def blinn_normalization_approx(exponent):
    """The common approximation ``(n+8)/(8 pi)`` of :func:`blinn_normalization`."""
    return (exponent + 8.0) / (8.0 * math.pi)


def specular_brdf(lobe, cosine, exponent, normalized=True):
    """The specular lobe as a BRDF value per unit ``k_s``: :meth:`SpecularLobe.brdf`.

    Parameter ``lobe``: a name or object for :func:`lobe`. Parameter ``cosine``: from
    :func:`lobe_cosine`. Parameters ``exponent`` and ``normalized``: as for
    :meth:`SpecularLobe.brdf`.
    """
    return _as_lobe(lobe).brdf(cosine, exponent, normalized)


def specular_albedo(lobe, cos_theta_view, exponent, normalized=True, resolution=64):
    """Directional albedo of the specular lobe per unit ``k_s``: :meth:`SpecularLobe.albedo`.

    Parameter ``lobe``: a name or object for :func:`lobe`; the others as for
    :meth:`SpecularLobe.albedo`.
    """
    return _as_lobe(lobe).albedo(cos_theta_view, exponent, normalized, resolution)


def diffuse_brdf():
    """The Lambertian BRDF per unit ``k_d``: ``1/pi`` (so that albedo = k_d)."""
    return INV_PI


def opengl_power(base, exponent):
    """OpenGL's ``(x (.) 1)^e`` as the fixed-function lighting equation uses it: ``(max(x, 0))^e``
    with the spec's rule ``0^0 = 1`` (OpenGL 2.1 spec, section 2.1.1).

    It differs from :func:`clamped_power` only at ``exponent == 0`` where ``x <= 0``: there
    this gives 1 (GL's shininess-0 highlight covers the whole lit side), that gives 0.
    """
    return dr.select(exponent == 0.0, 1.0, clamped_power(base, exponent))


# --------------------------------------------------------------------------------------
# The phong BSDF: its energy rule and its two-lobe mixture
# --------------------------------------------------------------------------------------

#: ``k_d + k_s`` rounded up in float32 from exactly 1 is no violation of energy conservation.
ENERGY_TOLERANCE = 1e-6


def energy_scale(peak_reflectance, ensure_energy_conservation=True):
    """The factor Mitsuba 0.6's ``phong`` applies to both ``k_d`` and ``k_s``: ``0.99 / peak``
    where ``peak = max over channels of (k_d + k_s)`` exceeds 1, else 1.

    Parameters: ``peak_reflectance`` (a Python float); ``ensure_energy_conservation`` (the
    plugin's parameter of that name: ``False`` keeps the reflectances as they are).
    """
    peak = float(peak_reflectance)
    if ensure_energy_conservation and peak > 1.0 + ENERGY_TOLERANCE:
        return 0.99 / peak
    return 1.0


def specular_sampling_weight(diffuse_luminance, specular_luminance):
    """The probability that the ``phong`` BSDF samples its specular lobe (Mitsuba 0.6): the
    luminance of ``k_s`` over that of ``k_d + k_s``, clipped to [0, 1]; 0.5 for a black BSDF.

    Parameters: the two luminances, Python floats (Rec. 709 weights, as ``mi.luminance``).
    """
    total = float(diffuse_luminance) + float(specular_luminance)
    if total <= 0.0:
        return 0.5
    return min(max(float(specular_luminance) / total, 0.0), 1.0)


class PhongMixture:
    """The ``phong`` BSDF in its local frame (``N = +z``): ``k_d/pi + k_s lobe`` and its
    importance sampling, the lobe with probability ``w_s``
    (:func:`specular_sampling_weight`), else a cosine-weighted hemisphere (Lafortune &
    Willems 1994; Mitsuba 0.6 ``phong``). The plugin and the evaluator's environment
    estimator both use it, so that they sample and weigh the same distribution.

    Parameters: ``lobe`` (a name or object for :func:`lobe`); ``specular_weight`` ``w_s``
    (a Python float or Dr.Jit Float in [0, 1]); ``has_specular`` / ``has_diffuse``: which
    components are on (Python bools; with one off the other is sampled always).
    Directions follow the module's direction convention: ``wi`` is V, ``wo`` is L.
    """

    def __init__(self, lobe, specular_weight, has_specular=True, has_diffuse=True):
        self.lobe = _as_lobe(lobe)
        self.has_specular, self.has_diffuse = bool(has_specular), bool(has_diffuse)
        if self.has_specular and self.has_diffuse:
            self.specular_weight = specular_weight
        else:
            self.specular_weight = 1.0 if self.has_specular else 0.0

    def eval(self, diffuse, specular, wo, wi, exponent, normalized=True):
        """``f(wi, wo) cos(theta_o)`` for reflectances ``diffuse`` (k_d) and ``specular`` (k_s);
        zero unless both directions are above the surface (one-sided)."""
        import mitsuba as mi

        cos_i, cos_o = mi.Frame3f.cos_theta(wi), mi.Frame3f.cos_theta(wo)
        value = 0.0
        if self.has_specular:
            value = specular * self.lobe.eval(_local_normal(), wo, wi, exponent, normalized)
        if self.has_diffuse:
            value = value + diffuse * diffuse_brdf()
        return dr.select((cos_i > 0.0) & (cos_o > 0.0), value * cos_o, 0.0)

    def pdf(self, wo, wi, exponent):
        """The mixture's density of ``wo`` (per unit solid angle); zero below the horizon."""
        import mitsuba as mi

        pdf = 0.0
        if self.has_specular:
            pdf = self.specular_weight * self.lobe.pdf(wo, wi, exponent)
        if self.has_diffuse:
            pdf = pdf + (1.0 - self.specular_weight) * mi.warp.square_to_cosine_hemisphere_pdf(wo)
        valid = (mi.Frame3f.cos_theta(wi) > 0.0) & (mi.Frame3f.cos_theta(wo) > 0.0)
        return dr.select(valid, pdf, 0.0)

    def sample(self, sample1, sample2, wi, exponent):
        """A direction ``wo`` from the mixture: ``(wo, chose_specular)``.

        ``sample1`` (a uniform number) picks the component, ``sample2`` (a 2D uniform
        sample) the direction; :meth:`pdf` is the density of the result (the lobe's own
        density alone is not: both components may produce a direction).
        """
        import mitsuba as mi

        chose_specular = sample1 < self.specular_weight
        wo_diffuse = mi.warp.square_to_cosine_hemisphere(sample2)
        if not self.has_specular:
            return wo_diffuse, chose_specular & False
        wo_specular, _ = self.lobe.sample(sample2, wi, exponent)
        if not self.has_diffuse:
            return wo_specular, chose_specular | True
        return dr.select(chose_specular, wo_specular, wo_diffuse), chose_specular
