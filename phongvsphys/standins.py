"""The stand-ins between Phong materials and physically based Mitsuba BSDFs, both ways.

**Physical -> Phong** (:func:`phong_stand_in`): a physical BSDF's Phong equivalent
(:func:`phongvsphys.bsdf_reading.phong_equivalent`) and how far it is from it in BRDF space
(the metric of Ngan et al. 2005, as the fits use it).

**Phong -> physical** (:func:`stand_in`, :func:`physical_equivalent`): the physically based
BSDF that stands in for a Phong material *and keeps its directional albedo at normal
incidence*, per component (diffuse, specular) and per channel, while reflecting at most
what it receives at every incidence. The albedo is measured through Mitsuba's own
``sample`` (:func:`phongvsphys.albedo.lobe_albedo`), so the stand-in is solved against the
BSDF that renders.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import lru_cache

import numpy as np

from . import model
from .albedo import coated_albedo, conductor_albedo_at_normal
from .bsdf_reading import _is_delta, _rgb, phong_equivalent, plugin_name
from .materials import PhongEquivalent
from .microfacet import ALPHA_RANGE, alpha_from_phong_exponent, dielectric_eta_from_f0


@dataclass(frozen=True)
class PhongStandIn:
    """A physical BSDF's Phong stand-in and its BRDF-space error.

    ``bsdf_id``, ``plugin``: the physical BSDF; ``equivalent``: the :class:`PhongEquivalent`;
    ``error``: Ngan et al.'s cosine-weighted L2 distance between the two (``None`` for delta
    BSDFs, whose ``eval`` is 0: the metric cannot see them); ``relative_error``: ``error``
    divided by the physical BSDF's own size in the metric.
    """

    bsdf_id: str
    plugin: str
    equivalent: PhongEquivalent
    error: float | None
    relative_error: float | None

    def as_dict(self) -> dict:
        """JSON-ready summary for the report."""
        eq = self.equivalent
        return {"bsdf_id": self.bsdf_id, "plugin": self.plugin, "diffuse": list(eq.diffuse),
                "specular": list(eq.specular), "exponent": eq.exponent, "lobe": eq.lobe,
                "ngan_error": self.error, "relative_error": self.relative_error}


def phong_stand_in(bsdf, lobe: str = "blinn", grid=None) -> PhongStandIn:
    """The Phong stand-in of a loaded physical ``bsdf`` with its BRDF-space error.

    Parameters: ``bsdf`` (see :func:`phong_equivalent`); ``lobe`` of the stand-in; ``grid``
    a :class:`phongvsphys.fitting.FitGrid` (default: ``make_grid()``, the fits' own grid;
    coarser ones misjudge narrow lobes). The error is :func:`phongvsphys.fitting.ngan_error`, the
    metric the fits minimise, so analytic stand-ins and fits compare directly.
    """
    import mitsuba as mi

    from .fitting.metric import make_grid, ngan_error, ngan_norm

    equivalent = phong_equivalent(bsdf, lobe)
    name = plugin_name(bsdf)
    error = relative = None
    if not _is_delta(bsdf):
        grid = make_grid() if grid is None else grid
        phong = mi.load_dict(equivalent.as_dict())
        error = ngan_error(phong, bsdf, grid)
        relative = error / max(ngan_norm(bsdf, grid), 1e-30)
    return PhongStandIn(bsdf.id(), name, equivalent, error, relative)


@dataclass(frozen=True)
class StandIn:
    """A physically based stand-in for a Phong material.

    ``bsdf``: the ``mi.load_dict`` dictionary. ``kind``: "diffuse", "conductor", "plastic"
    (``roughplastic``) or "blend" (``blendbsdf`` of ``diffuse`` and ``roughconductor``).
    ``albedo_residual``: stand-in minus Phong albedo at normal incidence, RGB, for the keys
    "diffuse", "specular" and "total" (zero where the stand-in keeps the albedo; the solver's
    own measurements, so accurate to their Monte Carlo error). ``note``: one sentence on the
    choice, for the report.
    """

    bsdf: dict
    kind: str
    albedo_residual: dict = field(default_factory=dict)
    note: str = ""

    @property
    def max_residual(self) -> float:
        """Largest absolute albedo residual over components and channels."""
        return max((float(np.max(np.abs(v))) for v in self.albedo_residual.values()), default=0.0)

    def as_dict(self) -> dict:
        """JSON-ready summary for the report (``report.json``)."""
        return {"kind": self.kind, "bsdf": self.bsdf, "note": self.note,
                "albedo_residual": {k: list(v) for k, v in self.albedo_residual.items()}}


STAND_IN_KINDS = ("auto", "plastic", "blend")


def _rgb_dict(values) -> dict:
    return {"type": "rgb", "value": [float(x) for x in values]}


def _residual(diffuse, specular, kd, ks) -> dict:
    d, s = np.asarray(diffuse) - kd, np.asarray(specular) - ks
    return {"diffuse": tuple(float(x) for x in d), "specular": tuple(float(x) for x in s),
            "total": tuple(float(x) for x in d + s)}


def _plastic(kd, ks, alpha: float):
    """``roughplastic`` keeping ``ks`` exactly and ``kd`` as far as its coat allows.

    The coat's F0 is solved (a fixed-point iteration on the measured specular albedo, which is
    nearly proportional to F0) so that the largest channel of ``specular_reflectance`` is 1:
    the smallest IOR that reaches ``max(k_s)``, hence the least darkening of the diffuse
    layer. The base reflectance is then ``k_d / c``, ``c`` the coated layer's measured diffuse
    albedo per unit reflectance, clipped to 1 where the coat is too dark (the residual).
    """
    target = float(np.max(ks))
    f0 = target
    for _ in range(4):
        specular, _ = coated_albedo(f0, alpha)
        f0 = float(np.clip(f0 * target / max(specular, 1e-9), 1e-4, 0.81))
    specular, per_unit = coated_albedo(f0, alpha)
    tint = np.clip(ks / max(specular, 1e-9), 0.0, 1.0)
    rho = np.clip(kd / max(per_unit, 1e-9), 0.0, 1.0)
    bsdf = {"type": "roughplastic", "distribution": "beckmann", "alpha": alpha,
            "int_ior": float(dielectric_eta_from_f0(f0)), "ext_ior": 1.0, "nonlinear": False,
            "diffuse_reflectance": _rgb_dict(rho), "specular_reflectance": _rgb_dict(tint)}
    return bsdf, _residual(per_unit * rho, specular * tint, kd, ks)


def _blend(kd, ks, alpha: float):
    """``blendbsdf``: weight ``w`` of a Fresnel-1 ``roughconductor``, ``1 - w`` of ``diffuse``.

    Albedos ``(1 - w) rho = k_d`` and ``w R t = k_s`` (``R`` the conductor's measured albedo,
    ``t`` its tint) with ``rho, t <= 1`` need ``max(k_d) + max(k_s)/R <= 1``; then
    ``w = max(k_s)/R``. Otherwise both are scaled down in proportion (the residual). A convex
    mixture of two energy-conserving BSDFs conserves energy at every incidence.
    """
    conductor = conductor_albedo_at_normal(alpha)
    need_s, need_d = float(np.max(ks)) / conductor, float(np.max(kd))
    weight = need_s if need_s + need_d <= 1.0 else need_s / (need_s + need_d)
    rho = np.clip(kd / max(1.0 - weight, 1e-9), 0.0, 1.0)
    tint = np.clip(ks / max(weight * conductor, 1e-9), 0.0, 1.0)
    bsdf = {"type": "blendbsdf", "weight": float(weight),
            "diffuse": {"type": "diffuse", "reflectance": _rgb_dict(rho)},
            "specular": {"type": "roughconductor", "distribution": "beckmann", "alpha": alpha,
                         "specular_reflectance": _rgb_dict(tint)}}
    return bsdf, _residual((1.0 - weight) * rho, weight * conductor * tint, kd, ks)


def normalised_specular(phong: PhongEquivalent, ks):
    """``k_s`` of the normalised lobe equal to ``phong``'s lobe (``ks`` the rendered ``k_s``).

    A raw lobe ``k_s cos^n`` (``normalized=false``) *is* the normalised lobe
    ``k_s' N(n) cos^n`` with ``k_s' = k_s / N(n)``, ``N`` the lobe's normalisation of
    :mod:`phongvsphys.model` (``(n+2)/(2 pi)`` for the mirror lobe, Blinn's exact one): the
    conversion is exact, and ``k_s'`` is the raw lobe's albedo at normal incidence.
    """
    if phong.normalized:
        return ks
    import mitsuba as mi

    norm = model.lobe(phong.lobe).normalization(mi.Float(float(phong.exponent)))
    return ks / float(np.asarray(norm).reshape(-1)[0])


def stand_in(phong: PhongEquivalent, kind: str = "auto") -> StandIn:
    """The physically based BSDF standing in for ``phong`` with its albedo kept (see :class:`StandIn`).

    Parameters: ``phong`` a :class:`PhongEquivalent` (the plugin's energy rescale is applied
    first, as Mitsuba renders it); ``kind``: "auto" (default), "plastic" or "blend".

    Target: the Phong material's directional albedo at normal incidence, ``k_d`` (diffuse)
    and ``k_s`` (specular; the normalised lobes reflect exactly ``k_s`` there), per channel.

    - ``k_s = 0``: ``diffuse`` with ``reflectance = k_d``.
    - ``k_d = 0``: ``roughconductor`` with Fresnel 1 (Mitsuba's ``material="none"``), tinted
      by ``specular_reflectance = k_s / R``: Phong's specular coefficient does not vary with
      angle, so a constant Fresnel changes only the lobe's shape (microfacet D and G), and
      the tint divides out the shadowing loss ``R`` so that the specular albedo is ``k_s``.
      A real metal's Fresnel (``eta``, ``k``) would add a grazing brightening Phong lacks.
    - both: ``roughplastic`` (a rough dielectric coat, Walter et al. 2007, over a diffuse
      base, with Fresnel transmission and internal reflection) when it can keep both albedos, else
      (``kind="auto"``) the ``blend``. The coat's F0 must reach ``max(k_s)`` (its
      ``specular_reflectance`` is at most 1), and a higher IOR darkens the base: measured
      (white base, Beckmann, alpha 0.2) the coated diffuse albedo per unit reflectance is
      0.89 at F0 0.04, 0.47 at F0 0.3, 0.33 at F0 0.4, 0.05 at F0 0.67. So k_s 0.3 allows k_d
      up to 0.47, not the 0.7 energy conservation allows. The ``blend`` (``blendbsdf``: weight
      ``1 - w`` of ``diffuse``, ``w`` of a Fresnel-1 ``roughconductor``) keeps both wherever
      ``max(k_d) + max(k_s)/R <= 1``: every grey energy-conserving Phong material up to the
      shadowing loss ``R``. It has no Fresnel effect, as Phong has none. Fitting the coat's
      parameters to the Phong BRDF instead cannot do better on the albedo: the coat's
      reachable (diffuse, specular) albedos are bounded by the measured curve above, which
      the solve already follows to its end. In BRDF space (Ngan et al.'s relative error
      against the Phong BRDF, the fits' grid, Blinn lobe) the blend is the closer of the two:
      0.17 vs 0.80 (k_d 0.5, k_s 0.04, n 50), 0.60 vs 1.44 (0.3, 0.1, 50), 0.42 vs 2.26
      (0.5, 0.04, 300), 0.79 vs 1.10 (0.2, 0.2, 20); the difference is the coat's Fresnel
      (its specular grows tenfold towards grazing), which is the physics the reference is
      there to show. Hence "auto": ``roughplastic`` where it keeps the albedo (residual
      below 1e-3), the blend elsewhere; the ``note`` says which.
      ``kind="plastic"`` forces the coat (``k_s`` kept, ``k_d`` clipped: the residual);
      ``kind="blend"`` forces the blend.
    - ``nonlinear=false`` for the coat: its diffuse albedo is then linear in the
      reflectance (the solve is exact from one measurement); reflectance 1 gives the same
      largest albedo either way, so the flag does not widen what the coat can reach.
    - ``normalized=false``: the raw lobe is the normalised one with ``k_s / N(n)``
      (:func:`normalised_specular`, exact); where that exceeds ``1 - k_d`` (small ``n``) the
      Phong material reflects more than it receives and the residual says by how much.

    Roughness: Beckmann ``alpha`` from Walter et al. 2007 (:func:`alpha_from_phong_exponent`),
    clipped to :data:`ALPHA_RANGE`. Bad input raises ``ValueError`` with a one-line message.
    """
    if kind not in STAND_IN_KINDS:
        raise ValueError(f"stand-in kind must be one of {STAND_IN_KINDS}, got {kind!r}")
    if phong.lobe not in ("phong", "blinn"):
        raise ValueError(f"lobe must be 'phong' or 'blinn', got {phong.lobe!r}")
    try:
        # Canonical (hashable) form: RGB tuples of floats, so that solves are cached by value.
        canonical = replace(phong, diffuse=_rgb(phong.diffuse), specular=_rgb(phong.specular),
                            exponent=float(phong.exponent))
        values = np.array(canonical.diffuse + canonical.specular + (canonical.exponent,))
    except (TypeError, ValueError):
        values = np.array([np.nan])
    if np.size(phong.diffuse) not in (1, 3) or np.size(phong.specular) not in (1, 3) or \
            not np.all(np.isfinite(values)) or np.any(values < 0.0):
        raise ValueError(f"phong material needs finite, non-negative RGB k_d, k_s and an exponent, got "
                         f"k_d={phong.diffuse}, k_s={phong.specular}, n={phong.exponent}")
    return _solve_stand_in(canonical, kind)


@lru_cache(maxsize=256)
def _solve_stand_in(phong: PhongEquivalent, kind: str) -> StandIn:
    """:func:`stand_in` on a validated, canonical ``phong`` (cached: repeated calls are free)."""
    rendered = phong.rendered()
    kd = np.asarray(rendered.diffuse, dtype=np.float64)
    ks = normalised_specular(phong, np.asarray(rendered.specular, dtype=np.float64))
    if ks.max() <= 0.0:
        return StandIn({"type": "diffuse", "reflectance": _rgb_dict(np.clip(kd, 0.0, 1.0))}, "diffuse",
                       _residual(np.clip(kd, 0.0, 1.0), np.zeros(3), kd, ks), "diffuse: k_s = 0")
    alpha = float(np.clip(alpha_from_phong_exponent(phong.exponent, phong.lobe), *ALPHA_RANGE))
    if kd.max() <= 0.0:
        conductor = conductor_albedo_at_normal(alpha)
        tint = np.clip(ks / conductor, 0.0, 1.0)
        bsdf = {"type": "roughconductor", "distribution": "beckmann", "alpha": alpha,
                "specular_reflectance": _rgb_dict(tint)}
        return StandIn(bsdf, "conductor", _residual(np.zeros(3), conductor * tint, kd, ks),
                       f"roughconductor, Fresnel 1 tinted by k_s / {conductor:.3f} (its shadowing loss)")
    if kind != "blend":
        bsdf, residual = _plastic(kd, ks, alpha)
        miss = max(float(np.max(np.abs(v))) for v in residual.values())
        if kind == "plastic" or miss <= 1e-3:
            return StandIn(bsdf, "plastic", residual,
                           f"roughplastic, coat IOR {bsdf['int_ior']:.3f} (F0 from max k_s), base solved for k_d")
        reason = f": a roughplastic coat reaching k_s would miss the albedo by {miss:.3f}"
    else:
        reason = ""
    bsdf, residual = _blend(kd, ks, alpha)
    return StandIn(bsdf, "blend", residual,
                   f"blend of diffuse and Fresnel-1 roughconductor (weight {bsdf['weight']:.3f}){reason}")


def _texture_colours(texture):
    """(texel colours as an (N, 3) array, rebuild) of a checkerboard or bitmap ``texture``.

    ``rebuild(factor)`` gives the ``load_dict`` dictionary of the same texture with every
    colour multiplied by the RGB ``factor`` (same ``to_uv``). A loaded bitmap texture does
    not expose its filter and wrap modes: the rebuilt one has Mitsuba's defaults (bilinear,
    repeat). Other textures raise ``ValueError``.
    """
    import mitsuba as mi

    params = mi.traverse(texture)
    if "color0.value" in params and "color1.value" in params:
        colours = np.array([_rgb(params["color0.value"]), _rgb(params["color1.value"])])
        return colours, lambda factor: {"type": "checkerboard", "to_uv": params["to_uv"],
                                        "color0": _rgb_dict(colours[0] * factor),
                                        "color1": _rgb_dict(colours[1] * factor)}
    if "data" in params:
        data = np.asarray(params["data"], dtype=np.float64)
        if data.ndim != 3 or data.shape[2] not in (1, 3):
            raise ValueError(f"a bitmap texture of shape {data.shape} is not an RGB or monochrome image")
        rgb = np.repeat(data, 3, axis=2) if data.shape[2] == 1 else data
        return rgb.reshape(-1, 3), lambda factor: {
            "type": "bitmap", "to_uv": params["to_uv"], "raw": True,
            "bitmap": mi.Bitmap(np.ascontiguousarray(rgb * factor, dtype=np.float32))}
    raise ValueError(f"a textured diffuse_reflectance has a stand-in only for checkerboard and bitmap "
                     f"textures, not {texture.class_name()}")


def stand_in_for_bsdf(bsdf, kind: str = "auto") -> StandIn:
    """The stand-in of a loaded ``phong`` BSDF, a textured ``diffuse_reflectance`` included.

    Parameters: ``bsdf`` a ``phong`` BSDF; ``kind`` as for :func:`stand_in`. Constant
    parameters: ``stand_in(phong_equivalent(bsdf).rendered())``. A checkerboard or bitmap
    ``k_d`` (with constant ``k_s`` and exponent): the solve runs on the texture's brightest
    value per channel (what must stay within reach), and the stand-in's diffuse reflectance
    is the same texture times the solved per-channel factor, so every texel keeps its albedo
    (the diffuse albedo of ``diffuse``, the blend and the coat is linear in the reflectance).
    The plugin's energy rescale is applied as the plugin computes it. Residuals are those of
    the brightest texel. Raises ``ValueError`` for other BSDFs or textures.
    """
    if plugin_name(bsdf) != "phong" or not hasattr(bsdf, "phong_parameters"):
        raise ValueError(f"stand_in_for_bsdf needs a phong BSDF, got {plugin_name(bsdf)}")
    held = bsdf.phong_parameters()
    if held.diffuse_rgb is not None:
        return stand_in(phong_equivalent(bsdf), kind)
    if held.specular_rgb is None or held.exponent is None:
        raise ValueError(f"phong BSDF '{bsdf.id()}': only its diffuse_reflectance may be a texture for a "
                         f"stand-in (k_s and the exponent must be constant)")
    colours, rebuild = _texture_colours(held.diffuse_reflectance)
    scale = float(held.energy_scale)
    peak = colours.max(axis=0) * scale
    # The rescale is the plugin's own (it bounds textures by their brightest texel): applied here.
    solved = stand_in(PhongEquivalent(_rgb(peak), _rgb(np.asarray(held.specular_rgb) * scale), held.exponent,
                                      held.lobe, held.normalized, ensure_energy_conservation=False), kind)
    if solved.kind == "conductor":  # k_d = 0 everywhere: nothing to texture
        return solved
    target = solved.bsdf["diffuse"] if solved.kind == "blend" else solved.bsdf
    key = "reflectance" if solved.kind in ("diffuse", "blend") else "diffuse_reflectance"
    factor = np.divide(np.asarray(target[key]["value"]), peak / scale, out=np.zeros(3), where=peak > 0)
    bsdf_dict = {**solved.bsdf}
    if solved.kind == "blend":
        bsdf_dict["diffuse"] = {**target, key: rebuild(factor)}
    else:
        bsdf_dict[key] = rebuild(factor)
    return replace(solved, bsdf=bsdf_dict, note=f"{solved.note}; textured k_d: the texture times {np.round(factor, 4)}")


def physical_equivalent(phong: PhongEquivalent, kind: str = "auto") -> dict:
    """A physically based Mitsuba BSDF (a ``mi.load_dict`` dictionary) standing in for ``phong``.

    ``stand_in(phong, kind).bsdf``: it keeps the Phong material's albedo at normal incidence
    per component where the stand-in can (see :func:`stand_in`, which also reports the
    residual). Parameters: ``phong`` a :class:`PhongEquivalent`; ``kind`` as for :func:`stand_in`.
    """
    return stand_in(phong, kind).bsdf
