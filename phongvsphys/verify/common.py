"""What every check of the BSDF test bench shares: the result types, the sizes, the subject.

A check is a class with a ``name`` and ``run(subject, sizes) -> Check`` (one class per
check, as in pbrt-v4; :mod:`phongvsphys.verify.bench` lists them in order). Conventions are
Mitsuba 3's (see :mod:`phongvsphys.brdf_eval`): local frame with the normal +z, ``si.wi``
the incident direction, ``bsdf.eval`` returning ``f cos(theta_o)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import mitsuba as mi
import numpy as np

from ..brdf_eval import local_interaction, spherical_direction, to_numpy_rgb  # noqa: F401  (re-exported for the checks)


@dataclass
class Check:
    """The outcome of one check.

    ``name``: the check's name (``chi2``, ``sample_weight``, ...). ``passed``: it passed (a
    skipped check counts as passed). ``figure``: the measured number (``None`` when skipped
    or not measurable). ``threshold``: the limit it is held to; ``sense`` says which side
    passes (``"<="``: figure <= threshold, ``">="``: figure >= threshold). ``detail``: one
    line that says what was found and, on a failure, where. ``skipped``: the check does not
    apply (``detail`` says why). ``data``: arrays for the page (histograms, curves).
    ``seconds``: the check's running time.
    """

    name: str
    passed: bool
    figure: float | None
    threshold: float | None
    detail: str
    sense: str = "<="
    skipped: bool = False
    data: dict = field(default_factory=dict, repr=False)
    seconds: float = 0.0

    @property
    def status(self) -> str:
        """``"pass"``, ``"FAIL"`` or ``"skip"``."""
        return "skip" if self.skipped else ("pass" if self.passed else "FAIL")

    def summary(self) -> dict:
        """The JSON-ready fields (no arrays; the list of problems where the check keeps one)."""
        out = {"name": self.name, "status": self.status, "passed": self.passed, "figure": self.figure,
               "threshold": self.threshold, "sense": self.sense, "detail": self.detail,
               "seconds": round(self.seconds, 3)}
        if "problems" in self.data:  # finite, components: every failure, not only the detail's example
            out["problems"] = self.data["problems"]
        return out


def skipped(name: str, why: str) -> Check:
    """A check that does not apply to the subject, with the reason ``why``."""
    return Check(name, True, None, None, f"skipped: {why}", skipped=True)


def judged(name: str, figure: float, threshold: float, detail: str, sense: str = "<=", **data) -> Check:
    """A check whose verdict is ``figure`` compared with ``threshold`` (``sense``), with ``detail`` and ``data``."""
    ok = bool(np.isfinite(figure)) and (figure <= threshold if sense == "<=" else figure >= threshold)
    return Check(name, ok, float(figure), float(threshold), detail, sense, data=data)


@dataclass
class Verification:
    """All checks of one BSDF: ``label`` names it, ``checks`` maps each check's name to its
    :class:`Check` (in the bench's order), ``seconds`` the total time."""

    label: str
    checks: dict
    seconds: float = 0.0
    analysis: object = field(default=None, repr=False)

    @property
    def passed(self) -> bool:
        """True when every check passed (skipped ones included as passed)."""
        return all(c.passed for c in self.checks.values())

    @property
    def failures(self) -> list:
        """The checks that failed."""
        return [c for c in self.checks.values() if not c.passed]

    def summary(self) -> dict:
        """JSON-ready: label, passed, total seconds, and each check's :meth:`Check.summary`."""
        return {"label": self.label, "passed": self.passed, "seconds": round(self.seconds, 3),
                "checks": {k: c.summary() for k, c in self.checks.items()}}


@dataclass
class Sizes:
    """How much work each check does. ``quick()``: a first look in seconds; the default: the full bench.

    ``chi2_angles``: incidence angles (degrees) of the chi-square tests; ``chi2_samples``,
    ``chi2_res``, ``chi2_ires``: samples, histogram rows, pdf quadrature points per cell side
    (201 x 16: at 101 x 6 the quadrature of a GGX lobe of alpha 0.1 at 85 degrees is biased
    enough for the test to reject Mitsuba's own roughconductor);
    ``queries``: random queries of the consistency, finiteness and component checks;
    ``albedo_angles``/``albedo_samples``: the white furnace; ``reciprocity_grid``: outgoing
    (theta, phi) grid; ``gradient_queries``: directions of the AD/FD comparison;
    ``lobe_angles``: outgoing angles of the page's polar plots.
    """

    chi2_angles: tuple = (0.0, 30.0, 60.0, 80.0, 89.0)
    chi2_samples: int = 1_000_000
    chi2_res: int = 201
    chi2_ires: int = 16
    queries: int = 1 << 20
    albedo_angles: int = 19
    albedo_samples: int = 1 << 18
    reciprocity_grid: tuple = (45, 90)
    gradient_queries: int = 1 << 16
    lobe_angles: int = 361

    @classmethod
    def quick(cls) -> "Sizes":
        """Small sizes: every check still runs, with fewer samples."""
        return cls(chi2_angles=(0.0, 45.0, 85.0), chi2_samples=200_000,
                   queries=1 << 16, albedo_angles=10, albedo_samples=1 << 14, reciprocity_grid=(16, 32),
                   gradient_queries=1 << 12, lobe_angles=121)


@dataclass
class Subject:
    """The BSDF under test and what its flags say about it.

    ``bsdf``: the loaded ``mi.BSDF``; ``label``: its name in tables; ``seed``: of every
    random query.
    """

    bsdf: object
    label: str
    seed: int = 0

    @property
    def flags(self) -> int:
        """The union of the components' ``mi.BSDFFlags`` (an int)."""
        return int(self.bsdf.flags())

    def has(self, flag) -> bool:
        """Whether some component has ``flag`` (an ``mi.BSDFFlags``)."""
        return bool(self.flags & int(flag))

    @property
    def smooth_mask(self) -> int:
        """The lobe types of the subject that are not Dirac deltas (0 if it is purely specular)."""
        return self.flags & int(mi.BSDFFlags.Smooth)

    def smooth_context(self) -> mi.BSDFContext:
        """A context that enables the non-delta lobes only (sampling and pdf of those alone)."""
        return mi.BSDFContext(mi.TransportMode.Radiance, self.smooth_mask)


def random_sphere(n: int, seed: int, upper: bool = False) -> mi.Vector3f:
    """``n`` uniform directions on the sphere (``upper``: the hemisphere z > 0), from PCG32 stream ``seed``."""
    rng = mi.PCG32(size=n, initstate=seed)
    u = mi.Point2f(rng.next_float32(), rng.next_float32())
    return mi.warp.square_to_uniform_hemisphere(u) if upper else mi.warp.square_to_uniform_sphere(u)


def uniforms(n: int, seed: int):
    """A PCG32 stream of width ``n``: ``(sample1, sample2)`` for ``bsdf.sample``."""
    rng = mi.PCG32(size=n, initstate=seed)
    return rng.next_float32(), mi.Point2f(rng.next_float32(), rng.next_float32())


def numpy_rgb(spectrum, n: int) -> np.ndarray:
    """A spectrum of width ``n`` (or a literal of width 1) as a float64 (n, channels) array."""
    a = to_numpy_rgb(spectrum)
    return np.broadcast_to(a, (n, a.shape[1])).copy() if a.shape[0] == 1 and n != 1 else a


def numpy_float(value, n: int) -> np.ndarray:
    """A ``mi.Float`` of width ``n`` (or 1) as a float64 (n,) array."""
    a = np.asarray(value, dtype=np.float64).ravel()
    return np.broadcast_to(a, (n,)).copy() if a.size == 1 and n != 1 else a


def fmt_dir(v) -> str:
    """A direction as ``(x, y, z)`` with 3 significant digits (for a one-line detail)."""
    return "(" + ", ".join(f"{float(c):.3g}" for c in v) + ")"


def degrees_of(cos_theta: float) -> float:
    """The polar angle in degrees of a direction whose z is ``cos_theta``."""
    return math.degrees(math.acos(max(-1.0, min(1.0, float(cos_theta)))))
