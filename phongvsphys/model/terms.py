"""The lecture's terms, one function each: reflection, the half vector, Lambert's cosine, the
clamped power of a lobe, distance attenuation, spot falloffs, and the cosine-power sampling
the lobes use. Conventions as stated in :mod:`phongvsphys.model`.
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


#: Bits of the integer exponents :func:`clamped_power_bits` takes (exponents 0 .. 255; OpenGL's
#: shininess is at most 128).
POWER_BITS = 8


def exponent_bits(exponent):
    """The binary digits of an integer ``exponent`` in ``0 .. 2^POWER_BITS - 1``, lowest first
    (Python bools), or ``None`` for any other value (then :func:`clamped_power` applies)."""
    value = float(exponent)
    if not (value.is_integer() and 0.0 <= value < 2 ** POWER_BITS):
        return None
    return tuple(bool((int(value) >> i) & 1) for i in range(POWER_BITS))


def clamped_power_bits(cosine, bits):
    """:func:`clamped_power` for an integer exponent ``n = sum_i bits[i] 2^i`` by binary
    exponentiation (Knuth, TAOCP vol. 2, 4.6.3): ``POWER_BITS - 1`` squarings and one
    selected product per bit, about a quarter of the operations of ``dr.power``'s
    ``exp2(n log2 x)``, with the same float32 relative error (about n ulp). ``bits``: per bit a Dr.Jit ``Bool`` (opaque,
    so that every such exponent shares one kernel) or a Python bool.
    """
    c = dr.clip(cosine, 0.0, 1.0)
    result, square = 1.0, c
    for index, bit in enumerate(bits):
        if index:
            square = square * square
        result = result * dr.select(bit, square, 1.0)
    return dr.select(cosine > 0.0, result, 0.0)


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


def square_to_rectangle(u, v):
    """A point of the unit square as offsets ``(a, b)`` in [-1, 1]^2 along a rectangle's two
    half axes: ``2 (u, v) - 1``, uniform in area."""
    return 2.0 * u - 1.0, 2.0 * v - 1.0


def square_to_disk(u, v):
    """A point of the unit square as offsets ``(a, b)`` along a disk's two radii: the polar
    map ``r = sqrt(u)``, ``phi = 2 pi v``, uniform in area (Pharr, Jakob & Humphreys, PBRT
    4th ed., section A.5.1)."""
    radius = dr.sqrt(u)
    sin_phi, cos_phi = dr.sincos(2.0 * math.pi * v)
    return radius * cos_phi, radius * sin_phi



def square_to_triangle(u, v):
    """A point of the unit square as barycentric coordinates ``(b1, b2)`` of a triangle,
    uniform in area: ``t = sqrt(1 - u)``, ``(b1, b2) = (1 - t, t v)`` (Mitsuba 3's
    ``warp.square_to_uniform_triangle``; Pharr, Jakob & Humphreys, PBRT 4th ed., section A.5.5)."""
    t = dr.safe_sqrt(1.0 - u)
    return 1.0 - t, t * v


def unit_and_length(v):
    """``(v / |v|, |v|)`` of a Dr.Jit 3-vector; the zero vector gives ``(0, 0)`` instead of NaN.

    Parameter ``v``: a 3-vector array. It is divided by its largest component first, so that
    no square overflows float32: ``|v|`` is finite (and the direction exact) for every finite
    ``v``, where a plain norm overflows from about the square root of the largest float.
    """
    largest = dr.maximum(dr.maximum(dr.abs(v.x), dr.abs(v.y)), dr.abs(v.z))
    scaled = v * dr.rcp(dr.maximum(largest, 1e-30))
    scaled_length = dr.norm(scaled)  # in [1, sqrt(3)] unless v = 0
    return scaled * dr.rcp(dr.maximum(scaled_length, 1e-30)), scaled_length * largest
