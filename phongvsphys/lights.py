"""Lights and materials of the lecture's lighting model, as plain validated value types.

These are frozen dataclasses holding Python floats only (no Dr.Jit arrays), so they can be
built, compared, printed and hashed anywhere; :func:`phongvsphys.render.evaluator.shade` turns them
into opaque Dr.Jit values when it shades. Conventions, stated once:

- A *colour* is a float (grey) or an RGB triple; it is stored as a 3-tuple of floats.
- A *vector* is a 3-tuple of floats. Directions need not be unit length (they are
  normalised where they are used) but must not be zero.
- Every light may carry separate ``ambient`` and ``specular`` colours, as OpenGL keeps three
  colours per light (OpenGL 2.1 spec, section 2.14.1, Table 2.11): ``specular=None`` means
  the specular colour equals ``intensity``, and ``ambient`` defaults to 0 (glLight's default).
- Invalid values (negative colours or shininess, a zero-length direction, a spot cutoff
  outside 0..90 and not 180, NaN or infinity) raise ``ValueError`` naming the argument and
  the value.

The lecture on lighting names the light kinds: ambient, directional,
point, spot ("point sources whose intensity falls off directionally") and area lights
("a 2-D emissive surface, usually a disc or polygon").
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .model import LOBES  # the lobes are defined once, beside their formulas

__all__ = ["AmbientLight", "DirectionalLight", "PointLight", "SpotLight", "AreaLight", "Material",
           "LIGHT_TYPES", "AREA_SHAPES", "LOBES"]

AREA_SHAPES = ("rectangle", "disk")


# --------------------------------------------------------------------------------------
# Validation helpers (each returns the normalised value or raises ValueError)
# --------------------------------------------------------------------------------------

def _finite_float(value, name: str) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(number):
        raise ValueError(f"{name} must be finite, got {number!r}")  # a plain float, not NumPy's repr
    return number


def _triple(value, name: str, what: str) -> tuple[float, float, float]:
    """Three finite floats from a 3-sequence, or a ``ValueError`` saying ``name`` must be ``what``."""
    try:
        components = tuple(value)
    except TypeError:
        raise ValueError(f"{name} must be {what}, got {value!r}") from None
    if len(components) != 3:
        raise ValueError(f"{name} must be {what}, got {value!r}")
    return tuple(_finite_float(c, name) for c in components)


def _colour(value, name: str) -> tuple[float, float, float]:
    """A colour: a float or an RGB triple of finite values >= 0, as a 3-tuple."""
    if isinstance(value, (int, float, np.floating, np.integer)):
        value = (value, value, value)
    result = _triple(value, name, "a number or an RGB triple")
    if any(c < 0.0 for c in result):
        raise ValueError(f"{name} must be >= 0 in every channel, got {value!r}")
    return result


def _vector(value, name: str, nonzero: bool = False) -> tuple[float, float, float]:
    """A 3-vector of finite floats; ``nonzero`` rejects the zero vector (a direction)."""
    result = _triple(value, name, "a 3-vector")
    if nonzero and math.sqrt(sum(c * c for c in result)) == 0.0:
        raise ValueError(f"{name} must not be the zero vector, got {result!r}")  # plain floats, not NumPy's reprs
    return result


def _non_negative(value, name: str) -> float:
    number = _finite_float(value, name)
    if number < 0.0:
        raise ValueError(f"{name} must be >= 0, got {value!r}")
    return number


def _attenuation(value, name: str = "attenuation") -> tuple[float, float, float]:
    """OpenGL's (k_c, k_l, k_q): each >= 0 (glLight rejects negatives), not all zero."""
    result = tuple(_non_negative(c, name) for c in _triple(value, name, "a triple (c1, c2, c3)"))
    if not any(result):
        raise ValueError(f"{name} must not be all zero (1/(c1 + c2 d + c3 d^2) would divide by zero), got {value!r}")
    return result


def _set(obj, name: str, value) -> None:
    object.__setattr__(obj, name, value)  # frozen dataclasses store validated values this way


def _normalize(v) -> tuple[float, float, float]:
    length = math.sqrt(sum(c * c for c in v))
    return tuple(c / length for c in v)


def _cross(a, b) -> tuple[float, float, float]:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _light_colours(light) -> None:
    """Validate the three colours every light but the ambient one carries."""
    _set(light, "ambient", _colour(light.ambient, "ambient"))
    specular = light.intensity if light.specular is None else light.specular
    _set(light, "specular", _colour(specular, "specular"))


# --------------------------------------------------------------------------------------
# Lights
# --------------------------------------------------------------------------------------

@dataclass(frozen=True)
class AmbientLight:
    """The lecture's ambient light source: ``I_reflected = k_ambient I_ambient`` everywhere.

    Parameter ``intensity``: the colour ``I_ambient`` (float or RGB), >= 0. In the ``opengl``
    convention it is the light model's global ambient ``a_cs``; in the ``physical`` one, the
    radiance of a constant environment (Mitsuba's ``constant`` emitter).
    """

    intensity: tuple = 0.0

    def __post_init__(self):
        _set(self, "intensity", _colour(self.intensity, "intensity"))


@dataclass(frozen=True)
class DirectionalLight:
    """Parallel light from infinitely far away, "a good approximation to sunlight".

    Parameters: ``direction``, the way the light *travels* (Mitsuba's ``directional``
    convention), so the unit vector towards the light is ``L = -normalize(direction)``;
    ``intensity``, the light's colour ``I_i`` (the irradiance, in the physical convention);
    ``ambient`` and ``specular``, OpenGL's per-light ambient and specular colours
    (``specular=None``: equal to ``intensity``).
    """

    direction: tuple
    intensity: tuple
    ambient: tuple = 0.0
    specular: tuple | None = None

    def __post_init__(self):
        _set(self, "direction", _vector(self.direction, "direction", nonzero=True))
        _set(self, "intensity", _colour(self.intensity, "intensity"))
        _light_colours(self)

    @property
    def to_light(self) -> tuple[float, float, float]:
        """The unit vector towards the light, ``L = -normalize(direction)``."""
        return tuple(-c for c in _normalize(self.direction))


@dataclass(frozen=True)
class PointLight:
    """A point light, emitting equally in all directions from ``position``.

    Parameters: ``position``; ``intensity`` (the light's colour ``I_i``; W/sr in the physical
    convention, as Mitsuba's ``point`` emitter); ``attenuation``, the lecture's
    ``(c1, c2, c3)`` in ``f_att = 1/(c1 + c2 d + c3 d^2)`` (OpenGL's constant, linear and
    quadratic attenuation; default ``(1, 0, 0)``: none, glLight's default); ``ambient``,
    ``specular``: as for :class:`DirectionalLight`.
    """

    position: tuple
    intensity: tuple
    attenuation: tuple = (1.0, 0.0, 0.0)
    ambient: tuple = 0.0
    specular: tuple | None = None

    def __post_init__(self):
        _set(self, "position", _vector(self.position, "position"))
        _set(self, "intensity", _colour(self.intensity, "intensity"))
        _set(self, "attenuation", _attenuation(self.attenuation))
        _light_colours(self)


@dataclass(frozen=True)
class SpotLight:
    """A point light whose intensity falls off with the angle from its axis ``direction``.

    Parameters: ``position``; ``direction``, the spot axis (the way the light travels,
    like Mitsuba's ``spot`` local +z); ``intensity``; ``cutoff_deg``, the cone's half-angle in
    degrees, 0..90, or 180 meaning "not a spotlight" (OpenGL's rule: the factor is then 1
    everywhere); ``exponent``, OpenGL's spot exponent ``e`` (factor ``(cos a)^e`` inside the
    cone); ``beam_width_deg``, Mitsuba's ``beam_width`` (factor 1 inside it, linear in angle
    down to 0 at the cutoff). Give at most one of ``exponent`` and ``beam_width_deg``; with
    neither, the falloff is Mitsuba's with its default ``beam_width = 0.75 cutoff``.
    ``attenuation``, ``ambient``, ``specular``: as for :class:`PointLight`;
    ``lecture_spot_exponent``: the lecture's ``cos^e`` exponent for a spot with Mitsuba's
    falloff (default: :attr:`lecture_exponent`'s fit).

    The falloff kind is a property of the light (see :attr:`falloff`); the ``opengl``
    convention can only express OpenGL's and uses ``exponent`` (default 0) there.
    """

    position: tuple
    direction: tuple
    intensity: tuple
    cutoff_deg: float
    exponent: float | None = None
    beam_width_deg: float | None = None
    attenuation: tuple = (1.0, 0.0, 0.0)
    ambient: tuple = 0.0
    specular: tuple | None = None
    lecture_spot_exponent: float | None = None

    def __post_init__(self):
        _set(self, "position", _vector(self.position, "position"))
        _set(self, "direction", _vector(self.direction, "direction", nonzero=True))
        if self.lecture_spot_exponent is not None:
            _set(self, "lecture_spot_exponent", _non_negative(self.lecture_spot_exponent, "lecture_spot_exponent"))
        _set(self, "intensity", _colour(self.intensity, "intensity"))
        cutoff = _finite_float(self.cutoff_deg, "cutoff_deg")
        if not (0.0 <= cutoff <= 90.0 or cutoff == 180.0):
            raise ValueError(f"cutoff_deg must be in 0..90 or exactly 180 (not a spot), got {self.cutoff_deg!r}")
        _set(self, "cutoff_deg", cutoff)
        if self.exponent is not None and self.beam_width_deg is not None:
            raise ValueError(f"give either exponent (OpenGL falloff) or beam_width_deg (Mitsuba falloff), "
                             f"not both: exponent={self.exponent!r}, beam_width_deg={self.beam_width_deg!r}")
        if self.exponent is not None:
            _set(self, "exponent", _non_negative(self.exponent, "exponent"))
        if self.beam_width_deg is not None:
            beam = _non_negative(self.beam_width_deg, "beam_width_deg")
            if beam > cutoff:
                raise ValueError(f"beam_width_deg must be <= cutoff_deg={cutoff!r}, got {self.beam_width_deg!r}")
            _set(self, "beam_width_deg", beam)
        _set(self, "attenuation", _attenuation(self.attenuation))
        _light_colours(self)

    @property
    def falloff(self) -> str:
        """``"opengl"`` (``(cos a)^e``, when ``exponent`` was given) or ``"mitsuba"`` (linear)."""
        return "opengl" if self.exponent is not None else "mitsuba"

    @property
    def beam_width(self) -> float:
        """Mitsuba's beam width in degrees: ``beam_width_deg``, or 0.75 of the cutoff (its default)."""
        return self.beam_width_deg if self.beam_width_deg is not None else 0.75 * self.cutoff_deg

    @property
    def lecture_exponent(self) -> float:
        """The exponent ``e`` of the lecture's (OpenGL's) ``cos^e`` falloff for this spot.

        ``exponent`` when the light has one, else ``lecture_spot_exponent`` when given (a
        scene can state the lecture's exponent). For a spot with Mitsuba's linear falloff, the
        ``e`` whose ``cos^e`` falls to one half where Mitsuba's does, half-way between the
        beam width and the cutoff: ``e = ln(1/2) / ln(cos((beam + cutoff)/2))`` (0 for a
        cutoff of 180 degrees: not a spot). The lecture's spot keeps the hard cutoff.
        """
        if self.exponent is not None:
            return self.exponent
        if self.lecture_spot_exponent is not None:
            return self.lecture_spot_exponent
        if self.cutoff_deg >= 180.0:
            return 0.0
        half_way = math.radians(0.5 * (self.beam_width + self.cutoff_deg))
        cosine = math.cos(half_way)
        return math.log(0.5) / math.log(cosine) if 0.0 < cosine < 1.0 else 0.0

    @property
    def axis(self) -> tuple[float, float, float]:
        """The unit spot axis, ``normalize(direction)``."""
        return _normalize(self.direction)


@dataclass(frozen=True)
class AreaLight:
    """A one-sided Lambertian emitter of constant ``radiance`` on a rectangle or an ellipse.

    Parameters: ``center``; ``half_u``, ``half_v``, the half-edge vectors (rectangle: the
    points ``center + s half_u + t half_v``, ``s, t`` in [-1, 1]; disk: ``center +
    r cos(phi) half_u + r sin(phi) half_v``, ``r`` in [0, 1]); ``radiance``, the emitted
    radiance (a colour); ``shape``, ``"rectangle"`` or ``"disk"``; ``samples``, how many
    points :meth:`sample_points` places on it (>= 1); ``ambient``, ``specular``: as for
    :class:`DirectionalLight`. It emits on the side of ``normalize(cross(half_u, half_v))``.

    This is Mitsuba's ``area`` emitter on its ``rectangle`` / ``disk`` shapes, whose local
    geometry is [-1, 1]^2 / the unit disk at z = 0 with normal +z, mapped by ``to_world``:
    ``half_u``, ``half_v`` are the images of the local x and y axes.
    """

    center: tuple
    half_u: tuple
    half_v: tuple
    radiance: tuple
    shape: str = "rectangle"
    samples: int = 64
    ambient: tuple = 0.0
    specular: tuple | None = None

    def __post_init__(self):
        _set(self, "center", _vector(self.center, "center"))
        _set(self, "half_u", _vector(self.half_u, "half_u", nonzero=True))
        _set(self, "half_v", _vector(self.half_v, "half_v", nonzero=True))
        if math.sqrt(sum(c * c for c in _cross(self.half_u, self.half_v))) == 0.0:
            raise ValueError(f"half_u and half_v must not be parallel, got half_u={self.half_u!r}, "
                             f"half_v={self.half_v!r}")
        _set(self, "radiance", _colour(self.radiance, "radiance"))
        if self.shape not in AREA_SHAPES:
            raise ValueError(f"shape must be one of {AREA_SHAPES}, got {self.shape!r}")
        if isinstance(self.samples, bool) or not isinstance(self.samples, (int, np.integer)) or self.samples < 1:
            raise ValueError(f"samples must be an integer >= 1, got {self.samples!r}")
        _set(self, "samples", int(self.samples))
        _set(self, "ambient", _colour(self.ambient, "ambient"))
        _set(self, "specular", _colour(self.radiance if self.specular is None else self.specular, "specular"))

    # The lights' "intensity" is its radiance: lets code treat every light's colour alike.
    @property
    def intensity(self) -> tuple[float, float, float]:
        """The light's colour, i.e. its ``radiance``."""
        return self.radiance

    @property
    def normal(self) -> tuple[float, float, float]:
        """The unit normal of the emitting side, ``normalize(cross(half_u, half_v))``."""
        return _normalize(_cross(self.half_u, self.half_v))

    @property
    def area(self) -> float:
        """Surface area: ``4 |half_u x half_v|`` (rectangle) or ``pi |half_u x half_v|`` (disk)."""
        parallelogram = math.sqrt(sum(c * c for c in _cross(self.half_u, self.half_v)))
        return (4.0 if self.shape == "rectangle" else math.pi) * parallelogram

    def sample_uv(self) -> np.ndarray:
        """The light's ``samples`` quadrature points in its unit square: an (S, 2) array.

        The 2-D Hammersley set ``u_k = (k + 1/2)/S``, ``v_k`` = the base-2 radical inverse of
        ``k`` (shifted by ``1/(2S)``), which puts exactly one point in each of S strips in both
        axes (a (0, m, 2)-net when S is a power of two); Keller, "Quasi-Monte Carlo methods in
        computer graphics", 1995. A random toroidal shift of the whole set (Cranley & Patterson
        1976) keeps that stratification and makes every point uniform: the evaluator's sampled
        area lights use it.
        """
        count = self.samples
        k = np.arange(count, dtype=np.uint64)
        u = (k + 0.5) / count
        v = np.zeros(count)
        bits, scale = k.copy(), 0.5
        while np.any(bits):  # radical inverse, one binary digit per pass (about log2 S passes)
            v += (bits & 1) * scale
            bits >>= np.uint64(1)
            scale *= 0.5
        return np.stack([u, np.mod(v + 0.5 / count, 1.0)], axis=-1)

    def offsets(self, u, v):
        """Unit-square coordinates (Dr.Jit Floats) as offsets ``(a, b)`` along the half axes,
        uniform in area: :func:`phongvsphys.model.square_to_rectangle` or ``square_to_disk``."""
        from . import model

        return (model.square_to_rectangle if self.shape == "rectangle" else model.square_to_disk)(u, v)

    def sample_points(self) -> np.ndarray:
        """:meth:`sample_uv` mapped onto the light, uniform in area: an (S, 3) array.

        Rectangle: ``(s, t) = 2(u, v) - 1``. Disk: ``r = sqrt(u)``, ``phi = 2 pi v`` (uniform
        in area). Each point stands for ``area / S`` of the surface. Deterministic, so shading
        with them is noise-free and repeatable.
        """
        import mitsuba as mi

        u, v = self.sample_uv().T
        a, b = (np.asarray(c, dtype=np.float64) for c in self.offsets(mi.Float(u), mi.Float(v)))
        return (np.asarray(self.center)[None, :] + a[:, None] * np.asarray(self.half_u)[None, :]
                + b[:, None] * np.asarray(self.half_v)[None, :])

    @classmethod
    def rectangle(cls, center, edge_u, edge_v, radiance, samples: int = 64, ambient=0.0, specular=None):
        """A rectangle from its centre and two *full* edge vectors (emitting side
        ``cross(edge_u, edge_v)``); the other parameters as for :class:`AreaLight`."""
        edge_u = _vector(edge_u, "edge_u", nonzero=True)
        edge_v = _vector(edge_v, "edge_v", nonzero=True)
        return cls(center, tuple(0.5 * c for c in edge_u), tuple(0.5 * c for c in edge_v), radiance,
                   shape="rectangle", samples=samples, ambient=ambient, specular=specular)

    @classmethod
    def disk(cls, center, radius, normal, radiance, samples: int = 64, ambient=0.0, specular=None):
        """A circular disk of ``radius`` (> 0) facing ``normal`` (its emitting side).

        The in-plane axes come from Duff et al., "Building an orthonormal basis, revisited"
        (JCGT 2017), the construction Mitsuba's ``coordinate_system`` uses; the other
        parameters are as for :class:`AreaLight`.
        """
        radius = _finite_float(radius, "radius")
        if radius <= 0.0:
            raise ValueError(f"radius must be > 0, got {radius!r}")
        n = _normalize(_vector(normal, "normal", nonzero=True))
        sign = math.copysign(1.0, n[2])
        a = -1.0 / (sign + n[2])
        b = n[0] * n[1] * a
        s = (1.0 + sign * n[0] * n[0] * a, sign * b, -sign * n[0])
        t = (b, sign + n[1] * n[1] * a, -n[1])
        return cls(center, tuple(radius * c for c in s), tuple(radius * c for c in t), radiance,
                   shape="disk", samples=samples, ambient=ambient, specular=specular)


LIGHT_TYPES = (AmbientLight, DirectionalLight, PointLight, SpotLight, AreaLight)


# --------------------------------------------------------------------------------------
# Material
# --------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Material:
    """Surface reflectances of the lecture's model (and OpenGL's glMaterial).

    Parameters: ``ambient`` ``k_a``, ``diffuse`` ``k_d``, ``specular`` ``k_s`` (colours >= 0);
    ``shininess``, the exponent ``n_shiny`` (>= 0; OpenGL accepts 0..128, which the ``opengl``
    convention enforces); ``emission``, OpenGL's ``e_m`` (emitted radiance in the physical
    convention); ``lobe``, ``"phong"`` for the lecture's ``(V.R)^n`` or ``"blinn"`` for
    ``(N.H)^n``; ``energy_scale``, in [0, 1], the factor by which the ``phong`` BSDF scales
    ``k_d`` and ``k_s`` when ``max(k_d + k_s) > 1`` (Mitsuba 0.6's energy rescale): applied
    with the energy-normalised lobe only, as the lecture takes the coefficients as written.
    The defaults are glMaterial's (ambient 0.2, diffuse 0.8, specular 0, shininess 0,
    emission 0; OpenGL 2.1 spec, Table 2.11) and no rescale.
    """

    ambient: tuple = 0.2
    diffuse: tuple = 0.8
    specular: tuple = 0.0
    shininess: float = 0.0
    emission: tuple = 0.0
    lobe: str = field(default="phong")
    energy_scale: float = 1.0

    def __post_init__(self):
        _set(self, "ambient", _colour(self.ambient, "ambient"))
        _set(self, "diffuse", _colour(self.diffuse, "diffuse"))
        _set(self, "specular", _colour(self.specular, "specular"))
        _set(self, "shininess", _non_negative(self.shininess, "shininess"))
        _set(self, "emission", _colour(self.emission, "emission"))
        if self.lobe not in LOBES:
            raise ValueError(f"lobe must be one of {LOBES}, got {self.lobe!r}")
        scale = _non_negative(self.energy_scale, "energy_scale")
        if scale > 1.0:
            raise ValueError(f"energy_scale must be in [0, 1], got {self.energy_scale!r}")
        _set(self, "energy_scale", scale)
