"""Directional albedo of a Mitsuba BSDF, measured through its own ``sample`` (Monte Carlo),
per component and channel, and the albedos the stand-in solver needs, cached across runs.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .microfacet import ALPHA_RANGE, _check_distribution, dielectric_eta_from_f0
from .versions import source_hash


#: Monte Carlo samples per albedo measurement of the stand-in solver (the sample weights
#: vary little, so the standard error is a small fraction of the albedo; tests bound it).
SOLVER_SAMPLES = 16384


@dataclass
class LobeAlbedo:
    """Directional albedo per component, by Monte Carlo through ``bsdf.sample`` (dimensionless).

    ``theta_i_deg`` (M,); ``diffuse``, ``specular``, ``total`` (M, 3) RGB albedos of the
    diffuse components, the glossy ones and all; ``*_stderr`` (M, 3) their standard errors.
    """

    theta_i_deg: np.ndarray
    diffuse: np.ndarray
    specular: np.ndarray
    total: np.ndarray
    diffuse_stderr: np.ndarray
    specular_stderr: np.ndarray
    total_stderr: np.ndarray


def _albedo_with_mask(bsdf, theta_i_deg, flags, n_samples: int, seed: int, uv=(0.5, 0.5)):
    """Mean and standard error of ``bsdf.sample``'s weights, components limited to ``flags``.

    ``uv``: the surface point's texture coordinates (where textured parameters are read).

    A ``BSDFContext`` whose type mask excludes a component makes ``sample`` return zero weight
    for it (or never pick it), so the mean weight is the albedo of the enabled components.
    """
    from .backend import require_tool_variant
    require_tool_variant("measuring a BSDF's albedo (phongvsphys.mapping)")
    import drjit as dr
    import mitsuba as mi

    from .analysis import local_interaction, spherical_direction, to_numpy_rgb

    theta = np.radians(np.asarray(theta_i_deg, dtype=np.float64).reshape(-1))
    count = theta.size * n_samples
    sampler = mi.load_dict({"type": "independent"})
    sampler.seed(int(seed), count)
    angle = dr.gather(mi.Float, mi.Float(theta.astype(np.float32)), dr.arange(mi.UInt32, count) // n_samples)
    ctx = mi.BSDFContext(mi.TransportMode.Radiance, flags)
    si = local_interaction(spherical_direction(angle, mi.Float(0.0)))
    si.uv = mi.Point2f(float(uv[0]), float(uv[1]))
    _, weight = bsdf.sample(ctx, si, sampler.next_1d(), sampler.next_2d())
    # A BSDF none of whose components the mask enables returns a literal 0 of width 1.
    w = to_numpy_rgb(weight + dr.zeros(mi.Spectrum, count)).reshape(theta.size, n_samples, 3)
    if not np.all(np.isfinite(w)):
        raise ValueError(f"{bsdf.class_name()} (id {bsdf.id()!r}): its sample() returned non-finite weights")
    return w.mean(axis=1), w.std(axis=1, ddof=1) / math.sqrt(n_samples)


def lobe_albedo(bsdf, theta_i_deg=(0.0,), n_samples: int = 8192, seed: int = 0, uv=(0.5, 0.5)) -> LobeAlbedo:
    """Directional albedo of ``bsdf``'s diffuse components, its glossy ones, and all of them.

    Parameters: ``bsdf`` a loaded ``mi.BSDF``; ``theta_i_deg`` incidence angles in degrees;
    ``n_samples`` MC samples per angle and component; ``seed`` of the ``independent`` sampler;
    ``uv`` the texture coordinates of the surface point (for textured BSDFs).
    The Phong plugin's and ``roughplastic``'s lobes are glossy and diffuse components;
    ``blendbsdf`` passes the mask to its nested BSDFs.
    """
    import mitsuba as mi

    if int(n_samples) < 2:
        raise ValueError(f"n_samples must be >= 2, got {n_samples}")
    n = int(n_samples)
    diffuse, d_err = _albedo_with_mask(bsdf, theta_i_deg, mi.BSDFFlags.Diffuse, n, seed, uv)
    specular, s_err = _albedo_with_mask(bsdf, theta_i_deg, mi.BSDFFlags.Glossy | mi.BSDFFlags.Delta, n, seed + 1, uv)
    total, t_err = _albedo_with_mask(bsdf, theta_i_deg, mi.BSDFFlags.All, n, seed + 2, uv)
    return LobeAlbedo(np.asarray(theta_i_deg, dtype=np.float64).reshape(-1),
                      diffuse, specular, total, d_err, s_err, t_err)


def _normal_albedo(bsdf_dict: dict, flags_name: str, bsdf=None) -> float:
    """Albedo at normal incidence of one component class ("Diffuse"/"Glossy") of a grey BSDF
    (``bsdf``, if given, is ``bsdf_dict`` already loaded: some constructors are slow)."""
    import mitsuba as mi
    mean, _ = _albedo_with_mask(mi.load_dict(bsdf_dict) if bsdf is None else bsdf, (0.0,),
                                getattr(mi.BSDFFlags, flags_name), SOLVER_SAMPLES, 0)
    return float(mean[0].mean())


def _white(value: float = 1.0) -> dict:
    return {"type": "rgb", "value": [float(value)] * 3}


class _MeasuredAlbedos:
    """Measured albedos kept across runs (:func:`phongvsphys.backend.cache_dir`, ``albedo.json``):
    each measurement loads a Mitsuba BSDF whose constructor tabulates it, and a report needs
    many. Keyed by what the figure depends on: the quantity, its
    parameters, the Mitsuba version, the variant, the sample count and the source of the code
    that measures it (:func:`phongvsphys.versions.source_hash`). A damaged file counts
    as empty; a damaged entry (not ``count`` finite albedos in [0, 1], give or take the
    measurement's noise) is measured again, with a warning naming the file."""

    #: An albedo measured by Monte Carlo may exceed 1 by its noise, never by this much.
    LARGEST = 1.05

    def __init__(self):
        self._values: dict | None = None

    def _file(self):
        from .backend import cache_dir

        folder = cache_dir()
        return None if folder is None else folder / "albedo.json"

    def _load(self) -> dict:
        if self._values is None:
            self._values = {}
            path = self._file()
            try:
                data = json.loads(path.read_text()) if path is not None and path.is_file() else {}
                if isinstance(data, dict):
                    self._values = data
            except (OSError, ValueError):
                pass
        return self._values

    def _sound(self, entry, count: int) -> bool:
        return (isinstance(entry, list) and len(entry) == count
                and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                        and math.isfinite(x) and 0.0 <= x <= self.LARGEST for x in entry))

    def get(self, key: str, measure, count: int) -> list:
        """The ``count`` albedos stored under ``key``, or ``measure()``'s, then stored."""
        import warnings

        import mitsuba as mi

        full = f"{key}|mitsuba {mi.__version__}|{mi.variant()}|{SOLVER_SAMPLES}|{source_hash('phongvsphys.albedo')}"
        values = self._load()
        if full in values and not self._sound(values[full], count):
            warnings.warn(f"phongvsphys: the albedo cache {self._file()} held a damaged entry "
                          f"({repr(values[full])[:60]}); measuring it again", stacklevel=2)
            del values[full]
        if full not in values:
            values[full] = [float(x) for x in measure()]
            path = self._file()
            if path is not None:
                from .output import write_text_atomic
                try:
                    write_text_atomic(path, json.dumps(values))
                except OSError:  # a read-only cache folder: measure again next time
                    pass
        return values[full]


_MEASURED = _MeasuredAlbedos()


@lru_cache(maxsize=512)
def coated_albedo(f0: float, alpha: float, distribution: str = "beckmann") -> tuple[float, float]:
    """(specular, diffuse) albedo at normal incidence of Mitsuba's coated layer (``roughplastic``).

    Parameters: ``f0`` the coat's Fresnel reflectance at normal incidence (its IOR is
    :func:`dielectric_eta_from_f0`); ``alpha`` (clipped to :data:`ALPHA_RANGE`);
    ``distribution``. ``specular`` is the albedo per unit ``specular_reflectance`` (about
    ``F0``, less the shadowing loss); ``diffuse`` the albedo per unit ``diffuse_reflectance``
    with ``nonlinear=false``, for which Mitsuba's diffuse term is linear in the reflectance,
    so that one measurement at reflectance 1 fixes it. Measured with Mitsuba's ``sample``
    (:data:`SOLVER_SAMPLES` per component) and cached.
    """
    alpha = float(np.clip(alpha, *ALPHA_RANGE))
    coat = {"type": "roughplastic", "distribution": _check_distribution(distribution), "alpha": alpha,
            "int_ior": float(dielectric_eta_from_f0(f0)), "ext_ior": 1.0, "nonlinear": False,
            "diffuse_reflectance": _white(), "specular_reflectance": _white()}
    import mitsuba as mi

    def measure():
        loaded = mi.load_dict(coat)  # once: roughplastic's constructor tabulates its coat (costly)
        return _normal_albedo(coat, "Glossy", loaded), _normal_albedo(coat, "Diffuse", loaded)

    specular, diffuse = _MEASURED.get(f"coat|{coat['distribution']}|{alpha!r}|{f0!r}", measure, count=2)
    return specular, diffuse


@lru_cache(maxsize=256)
def conductor_albedo_at_normal(alpha: float, distribution: str = "beckmann") -> float:
    """Albedo at normal incidence of a ``roughconductor`` with Fresnel 1 (``material="none"``).

    Less than 1 by the energy that the single-scattering microfacet model loses to masking
    and shadowing, more for rougher surfaces (Heitz et al., "Multiple-scattering microfacet
    BSDFs with the Smith model", SIGGRAPH 2016). Measured with Mitsuba's ``sample``; cached.
    """
    alpha = float(np.clip(alpha, *ALPHA_RANGE))
    return _normal_albedo({"type": "roughconductor", "distribution": distribution, "alpha": alpha}, "Glossy")
