"""Specular lobes as objects: cosine, normalisation, BRDF, sampling and density side by side,
as pbrt-v4's BxDFs and Mitsuba 3's BSDFs do (Phong 1975; Blinn 1977; Lafortune & Willems
1994). :func:`lobe` selects one by name; the functions taking a lobe name are thin wrappers.
"""

from __future__ import annotations

import math

import drjit as dr

from .terms import (INV_PI, INV_TWO_PI, _frame_to_world, _local_normal, clamped_power, cosine_power_pdf,
                    half_vector, half_vector_jacobian, reflect, reflect_about, sample_cosine_power)


class SpecularLobe(str):
    """A specular lobe ``k_s ((cosine)+)^n``: what depends on which lobe it is, in one place.

    A lobe is also its name (a ``str`` subclass): a material's ``lobe`` field holds the lobe
    object, which still compares equal to, hashes as, prints and serialises (JSON, CSV) as
    ``"phong"`` / ``"blinn"``, the ``phong`` plugin's ``lobe`` values.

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

    def __new__(cls, name=None):
        if name is not None and name != cls.name:
            raise ValueError(f"{cls.__name__} is the lobe {cls.name!r}, not {name!r}")
        return super().__new__(cls, cls.name)

    def __reduce__(self):
        return lobe, (self.name,)  # unpickled as the one lobe of that name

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

#: The one default lobe of every Phong material type: the lecture's ``(V.R)^n`` (Phong 1975),
#: which is also the ``phong`` plugin's default (Mitsuba 0.6's modified Phong).
DEFAULT_LOBE = _LOBES_BY_NAME["phong"]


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
