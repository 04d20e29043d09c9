"""The lecture's lighting model, as Dr.Jit functions: the one place where its formulas live.

Every formula of the empirical model and of its energy-normalised BRDF form is written
here once, and the ``phong`` BSDF plugin, the standalone evaluator, the fits and the plots
all call these functions. They are generic over Dr.Jit array types: the same code runs on
Python floats, scalar variants, and JIT (LLVM / CUDA) arrays, with or without AD.

Conventions, stated once:

- All direction vectors are unit length and point *away* from the surface point:
  ``L`` towards the light, ``V`` towards the viewer, ``N`` the surface normal.
  (Mitsuba's ``si.wi`` is ``V`` and the BSDF's ``wo`` is ``L`` in local coordinates.)
- ``(x)+ = max(x, 0)``.
- Angles passed in are in radians unless a name ends in ``_deg``.
- The lecture's total, per light ``i`` and per colour channel::

      I = k_a I_a + sum_i f_att,i I_i ( k_d (N.L)+ + k_s ((V.R)+)^n ),   R = 2 (N.L) N - L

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

LOBES = ("phong", "blinn")


def _vector3(x, y, z):
    """A 3-vector of the active Mitsuba variant's type (scalar or JIT array)."""
    import mitsuba as mi
    return mi.Vector3f(x, y, z)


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


def lobe_cosine(lobe, normal, light_dir, view_dir):
    """The cosine a specular lobe is raised to: ``V.R`` for ``"phong"``, ``N.H`` for ``"blinn"``."""
    if lobe == "phong":
        return dr.dot(view_dir, reflect(light_dir, normal))
    if lobe == "blinn":
        return dr.dot(normal, half_vector(light_dir, view_dir))
    raise ValueError(f"lobe must be one of {LOBES}, got {lobe!r}")


# --------------------------------------------------------------------------------------
# Energy normalisations of the specular lobe, as a BRDF
# --------------------------------------------------------------------------------------

def phong_normalization(exponent):
    """Lafortune & Willems' factor ``(n+2)/(2 pi)`` for the mirror lobe ``cos^n a``.

    With it, ``k_s (n+2)/(2 pi) cos^n a`` reflects exactly ``k_s`` at normal incidence
    (cosine weighted) and less elsewhere, so ``k_d + k_s <= 1`` conserves energy.
    """
    return (exponent + 2.0) * INV_TWO_PI


def blinn_normalization(exponent):
    """Exact BRDF normalisation of the Blinn lobe ``(N.H)^n`` at normal incidence::

        (n+2)(n+4) / (8 pi (2^(-n/2) + n))

    It is ``1/pi`` at ``n = 0`` (the lobe becomes Lambertian) and tends to ``(n+8)/(8 pi)``
    for large ``n`` (see :func:`blinn_normalization_approx`). Derivation: F. Giesen,
    "The Blinn-Phong normalization zoo", 2009.
    """
    n = exponent
    return (n + 2.0) * (n + 4.0) / (8.0 * math.pi * (dr.exp2(-0.5 * n) + n))


def blinn_normalization_approx(exponent):
    """The common approximation ``(n+8)/(8 pi)`` of :func:`blinn_normalization`."""
    return (exponent + 8.0) / (8.0 * math.pi)


def specular_brdf(lobe, cosine, exponent, normalized=True):
    """The specular lobe as a BRDF value per unit ``k_s``.

    Parameter ``lobe``: ``"phong"`` (cosine = V.R) or ``"blinn"`` (cosine = N.H).
    Parameter ``cosine``: from :func:`lobe_cosine`. Parameter ``exponent``: n >= 0.
    Parameter ``normalized``: multiply by the lobe's energy normalisation; ``False`` gives the
    lecture's raw ``((cosine)+)^n`` used as a BRDF.
    """
    value = clamped_power(cosine, exponent)
    if not normalized:
        return value
    if lobe == "phong":
        return value * phong_normalization(exponent)
    if lobe == "blinn":
        return value * blinn_normalization(exponent)
    raise ValueError(f"lobe must be one of {LOBES}, got {lobe!r}")


def diffuse_brdf():
    """The Lambertian BRDF per unit ``k_d``: ``1/pi`` (so that albedo = k_d)."""
    return INV_PI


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
# Directional albedo of the specular lobe (appended for the evaluator and BRDF analysis)
# --------------------------------------------------------------------------------------

def specular_albedo(lobe, cos_theta_view, exponent, normalized=True, resolution=64):
    """Directional albedo of the specular lobe per unit ``k_s``: ``int f_s(V, L) (N.L)+ dL``.

    The integral runs over the upper hemisphere of directions L; ``f_s`` is
    :func:`specular_brdf` (zero unless both cosines are positive), so the result is what a
    white, unoccluded constant environment of radiance 1 reflects through the specular
    lobe towards V. With ``normalized=True`` it is exactly 1 at normal incidence for both
    lobes (that is what the normalisations are designed for) and falls below 1 elsewhere,
    as the lobe loses energy under the horizon.

    Parameter ``lobe``: ``"phong"`` or ``"blinn"``. Parameter ``cos_theta_view``: ``N.V``, a
    Dr.Jit Float of width K (or a Python float); values <= 0 give 0 (one-sided, as the
    ``phong`` BSDF). Parameter ``exponent``: n >= 0, width 1 or K. Parameter ``normalized``:
    as for :func:`specular_brdf`. Parameter ``resolution``: the quadrature uses
    ``resolution^2`` stratified points (cell centres) per view direction.

    Quadrature: the lobe's own importance sampling (Lafortune & Willems 1994), the same
    warp as the ``phong`` BSDF's: ``cos a = u1^(1/(n+1))``, ``phi = 2 pi u2`` around R for the mirror lobe, and
    around N for the half vector H of the Blinn lobe (``L = reflect(V about H)``, pdf times
    the Jacobian ``1/(4 V.H)``). The estimator ``f_s (N.L) / pdf`` is then nearly constant
    (``(n+2)/(n+1) (N.L)`` for the normalised mirror lobe); ``u1 = s^2`` with ``s`` and ``u2``
    at the centres of a ``resolution^2`` grid (weight ``2 s``) makes it smooth at ``u1 = 0``
    too. Measured against 1024^2 points, the default 64^2 give an absolute error below 1e-4
    for n >= 5 and up to 1.6e-3 for n < 5 (wide lobes, cut off by the horizon: there the
    integrand jumps). All K x resolution^2 terms are one vectorised Dr.Jit
    expression, summed per view direction with ``dr.block_sum``. Returns a Float of width K.
    """
    import mitsuba as mi

    if lobe not in LOBES:
        raise ValueError(f"lobe must be one of {LOBES}, got {lobe!r}")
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

    normal = mi.Vector3f(0.0, 0.0, 1.0)
    view = mi.Vector3f(dr.safe_sqrt(1.0 - dr.square(cos_v)), 0.0, cos_v)
    local, pdf = sample_cosine_power(sample, exponent)
    if lobe == "phong":
        light = mi.Frame3f(reflect(view, normal)).to_world(local)
    else:
        light = reflect_about(view, local)
        pdf = pdf * half_vector_jacobian(dr.dot(view, local))
    cos_l = light.z
    value = specular_brdf(lobe, lobe_cosine(lobe, normal, light, view), exponent, normalized) * cos_l
    valid = (cos_v > 0.0) & (cos_l > 0.0) & (pdf > 0.0)
    estimate = dr.select(valid, 2.0 * s * value / dr.select(valid, pdf, 1.0), 0.0)  # 2s = du/ds
    return dr.block_sum(estimate, per_view) / per_view


def opengl_power(base, exponent):
    """OpenGL's ``(x (.) 1)^e`` as the fixed-function lighting equation uses it: ``(max(x, 0))^e``
    with the spec's rule ``0^0 = 1`` (OpenGL 2.1 spec, section 2.1.1).

    It differs from :func:`clamped_power` only at ``exponent == 0`` where ``x <= 0``: there
    this gives 1 (GL's shininess-0 highlight covers the whole lit side), that gives 0.
    """
    return dr.select(exponent == 0.0, 1.0, clamped_power(base, exponent))
