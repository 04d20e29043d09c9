"""The factors between the lecture's equation and Mitsuba's direct illumination, one cause
each (:class:`Factors`), and how a kernel switches them: in Python, or per point inside the
kernel (:class:`FactorLanes`), so that all combinations of the error budget's Shapley values
share one compiled kernel.
"""

from __future__ import annotations

from dataclasses import InitVar, dataclass, field, fields

import drjit as dr
import mitsuba as mi


#: The three changes of units between the lecture's equation and radiometry.
RADIOMETRIC = ("lambert_pi", "light_colour", "area_units")


@dataclass(frozen=True)
class Factors:
    """Which physical corrections of the lecture's equation are switched on; one cause each.

    With every field ``False`` this is the lecture's equation as written (the ``"lecture"``
    convention); with every field ``True`` it is what Mitsuba's direct illumination computes
    for the ``phong`` BSDF (the ``"physical"`` convention). Each field changes one thing:

    - ``lambert_pi``: Lambert's ``1/pi`` in the diffuse term (the BRDF of a Lambertian surface
      of albedo ``k_d`` is ``k_d / pi``; the lecture's ``k_d (N.L)`` reflects ``pi`` times more).
    - ``light_colour``: one colour per light: the lecture's (and OpenGL's) separate specular
      colour of a light is replaced by its intensity.
    - ``area_units``: radiometric light units: an area light (which the lecture treats as a
      point of intensity ``I = L_e``) becomes an emitter of intensity ``L_e A cos(theta_e)``,
      and an emitting surface shows its radiance.
    ``radiometric`` (a constructor argument, and a name for :meth:`from_names`) stands for the
    three together.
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
      centre (a mesh light's: its area-weighted centroid,
      :meth:`~phongvsphys.lights.MeshAreaLight.centre_emission`); a spot light's own falloff (Mitsuba's linear ramp) instead of the lecture's
      (OpenGL) ``cos^e`` (:attr:`~phongvsphys.lights.SpotLight.lecture_exponent`).

    ``traced=True`` switches the factors inside the compiled kernel (as opaque values), so
    that every combination of factors reuses one kernel: the error budget's Shapley values
    render all combinations. ``False`` (default) decides them in Python, so unused
    terms cost nothing.
    """

    lambert_pi: bool = False
    light_colour: bool = False
    area_units: bool = False
    inverse_square: bool = False
    normalised_lobe: bool = False
    shadows: bool = False
    environment: bool = False
    occlusion: bool = False
    light_shapes: bool = False
    traced: bool = field(default=False, compare=False)
    radiometric: InitVar[bool | None] = None

    def __post_init__(self, radiometric):
        if radiometric is not None:  # the three unit changes at once, as before they were split
            for name in RADIOMETRIC:
                object.__setattr__(self, name, bool(radiometric))

    @classmethod
    def names(cls) -> tuple[str, ...]:
        """The factor names, in the error budget's chain order."""
        return tuple(f.name for f in fields(cls) if f.name != "traced")

    @classmethod
    def from_names(cls, names, traced: bool = False) -> "Factors":
        """The factors named in ``names`` on, the others off (a ``ValueError`` names unknown ones;
        ``radiometric`` names the three unit changes)."""
        names = tuple(n for name in names for n in (RADIOMETRIC if name == "radiometric" else (name,)))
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


#: The factors each part of :func:`~phongvsphys.render.evaluator.shade`'s sum reads: its
#: ambient term (with the material's emission: ``area_units`` shows an emitting surface), and
#: the lights' terms. The image of a combination of factors is the sum of the two parts' images,
#: so the error budget renders each part once per distinct combination of the factors it reads
#: (the 128 Shapley combinations become 8 + 32 part images); ``tests/test_render_parts.py``
#: checks that no other factor changes a part.
TERM_FACTORS = {
    "ambient": frozenset({"area_units", "environment", "occlusion"}),
    "lights": frozenset({"lambert_pi", "light_colour", "area_units", "inverse_square", "normalised_lobe",
                         "shadows", "light_shapes"}),
}
#: The factors that move a shadow ray: ``light_shapes`` (an area light's centre or its sample
#: points). No other factor changes which rays are traced, so a combination's visibility is
#: one of 2 traced once per ray (:class:`~phongvsphys.render.gbuffer.TracedOnce`).
RAY_FACTORS = ("light_shapes",)


class FactorLanes:
    """Many combinations of factors in one :func:`shade` call: one flag per point and factor.

    ``flags``: factor name -> ``mi.Bool`` of the points' width (True where that point's
    combination has the factor on); ``point_ids``: ``mi.UInt32``, the index that seeds each
    point's random numbers, so that copies of one point in different combinations draw the
    same samples (common random numbers). Used by
    :meth:`phongvsphys.render.lecture.LectureRenderer.render_combinations`.

    ``flags`` ``None``: every point has the ``Factors`` of the :func:`shade` call (in Python,
    or as opaque values of the call's own with ``traced``), and only the random numbers follow
    ``point_ids``. Several such calls traced into one kernel share every value that no factor
    changes (Dr.Jit's value numbering merges identical operations), which is how the budget
    shades many combinations of a ray at little more than the cost of one.
    """

    def __init__(self, flags: dict | None, point_ids):
        self.flags, self.point_ids = flags, point_ids


class _Switches:
    """Selects between a factor's two versions of a term: in Python, or in the kernel."""

    def __init__(self, factors: Factors, lanes: FactorLanes | None = None):
        self.factors = factors
        self.lanes = lanes
        #: Lanes without flags: the points share the call's factors (Python values, or opaque
        #: ones with ``traced``); every version of a term is built (``needed``), so that the
        #: random streams are numbered as in the per-point kernel.
        self.uniform_lanes = lanes is not None and lanes.flags is None
        if lanes is not None and not self.uniform_lanes:
            self.flags = lanes.flags
        elif factors.traced:
            self.flags = {n: dr.opaque(mi.Float, 1.0 if getattr(factors, n) else 0.0) > 0.5
                          for n in factors.names()}

    @property
    def in_kernel(self) -> bool:
        return self.factors.traced or (self.lanes is not None and not self.uniform_lanes)

    def at(self, point_index):
        """The switches of the points ``point_index`` (for arrays of (point, sample) pairs)."""
        if self.lanes is None or self.uniform_lanes:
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

    def mask(self, name: str):
        """Where factor ``name`` is on: a Python bool, or a mask in the kernel."""
        return self.flags[name] if self.in_kernel else bool(getattr(self.factors, name))

    def needed(self, name: str) -> bool:
        """Whether the ``on`` version of factor ``name`` must be computed at all."""
        return self.in_kernel or self.uniform_lanes or getattr(self.factors, name)


PRESETS = {"lecture": Factors(), "physical": Factors.all()}


CONVENTIONS = ("lecture", "opengl", "physical")
