"""Check 5: no NaN, no Inf, no negative value over random and adversarial queries.

A renderer multiplies a path's throughput by every BSDF value it meets: one NaN at a grazing
angle blackens (or whitens) a pixel for good. The queries: random pairs over the whole sphere;
exactly grazing and nearly grazing directions (cos = 0, +-1e-7, 1e-4); directions below the
horizon; degenerate pairs (wi = wo, wi = -wo, both along the normal, both in the tangent
plane); a geometric normal opposite the shading normal; the corners of the sample square;
and each of the BSDF's float parameters (``mi.traverse``) set in turn to 0 and 1 (and 1000
when its value is above 1). On each: ``eval``, ``pdf``, ``eval_pdf`` and ``sample`` (weight,
pdf, direction) must be finite; values, weights and densities >= 0. A sample of weight 0 is
Mitsuba's "no sample": its pdf and direction are not read.
"""

from __future__ import annotations

import time

import drjit as dr
import mitsuba as mi
import numpy as np

from .common import Check, Sizes, Subject, fmt_dir, local_interaction, numpy_float, numpy_rgb, random_sphere, uniforms

#: The largest float32 below 1: the top corner of the sample square.
ONE_MINUS = float(np.nextafter(np.float32(1.0), np.float32(0.0)))


def _vectors(xyz: np.ndarray) -> mi.Vector3f:
    return mi.Vector3f(np.ascontiguousarray(xyz.T, dtype=np.float32))


def _with_z(n: int, seed: int, zs) -> np.ndarray:
    """``n`` directions whose z cycles through ``zs`` (unit length, random azimuth)."""
    rng = np.random.default_rng(seed)
    z = np.resize(np.asarray(zs, dtype=np.float64), n)
    phi = rng.uniform(0.0, 2.0 * np.pi, n)
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def query_sets(n: int, seed: int) -> dict:
    """Named ``(wi, wo, flip_normal)`` query sets of ``n`` directions each (NumPy (n, 3) arrays)."""
    sphere = lambda s: np.asarray(random_sphere(n, s), dtype=np.float64).T  # noqa: E731
    grazing = _with_z(n, seed + 1, (0.0, 1e-7, -1e-7, 1e-4, -1e-4, 1e-3))
    a = sphere(seed + 2)
    mirror = a * np.array([-1.0, -1.0, 1.0])
    special = np.array([[0, 0, 1], [0, 0, 1], [1, 0, 0], [-1, 0, 0], [0, 0, -1], [0, 1, 0], [1, 0, 0], [0, 0, 1]], float)
    partner = np.array([[0, 0, 1], [1, 0, 0], [-1, 0, 0], [1, 0, 0], [0, 0, 1], [0, 1, 0], [1, 0, 0], [0, 0, -1]], float)
    degenerate = np.concatenate([a[: n // 4], np.resize(special, (n // 4, 3))])
    degenerate_partner = np.concatenate([np.where(np.arange(n // 4)[:, None] % 2 == 0, a[: n // 4], -a[: n // 4]),
                                         np.resize(partner, (n // 4, 3))])
    degenerate = np.concatenate([degenerate, a[n // 2:]])
    degenerate_partner = np.concatenate([degenerate_partner, mirror[n // 2:]])
    below = sphere(seed + 3)
    below[:, 2] = -np.abs(below[:, 2])
    return {
        "random pairs over the sphere": (sphere(seed + 4), sphere(seed + 5), False),
        "grazing wi": (grazing, sphere(seed + 6), False),
        "grazing wo": (sphere(seed + 7), grazing, False),
        "wi below the horizon": (below, sphere(seed + 8), False),
        "degenerate pairs (wi = +-wo, normal, tangent, mirror)": (degenerate, degenerate_partner, False),
        "geometric normal opposite the shading normal": (sphere(seed + 9), sphere(seed + 10), True),
    }


def _problems(name: str, arrays: dict, non_negative: set) -> list:
    """``(quantity, kind, count, index)`` for each array of ``arrays`` with NaN, Inf or negative entries."""
    found = []
    for quantity, a in arrays.items():
        # Per query: NaN if any channel is, else Inf if any is, else the smallest channel.
        rows = a if a.ndim == 1 else np.where(np.isnan(a).any(axis=1), np.nan,
                                              np.where(np.isinf(a).any(axis=1), np.inf, a.min(axis=1)))
        for kind, bad in (("NaN", np.isnan(rows)), ("Inf", np.isinf(rows)),
                          ("negative", (rows < 0) if quantity in non_negative else np.zeros(rows.shape, bool))):
            if bad.any():
                found.append((name, quantity, kind, int(np.count_nonzero(bad)), int(np.argmax(bad))))
    return found


def scan(bsdf, wi_np: np.ndarray, wo_np: np.ndarray, flip: bool, seed: int, corners: bool = False) -> dict:
    """Every output of ``bsdf`` on the queries, as NumPy arrays (``eval``, ``pdf``, ``eval_pdf``, ``sample``)."""
    n = len(wi_np)
    wi, wo = _vectors(wi_np), _vectors(wo_np)
    si = local_interaction(wi)
    if flip:
        si.n = mi.Normal3f(0.0, 0.0, -1.0)
    ctx = mi.BSDFContext()
    value, pdf = bsdf.eval(ctx, si, wo), bsdf.pdf(ctx, si, wo)
    both_value, both_pdf = bsdf.eval_pdf(ctx, si, wo)
    if corners:  # the four corners of the square and both ends of the lobe choice, in turn
        k = np.arange(n)
        pick = lambda bit: mi.Float(np.where((k >> bit) & 1, ONE_MINUS, 0.0).astype(np.float32))  # noqa: E731
        sample1, sample2 = pick(0), mi.Point2f(pick(1), pick(2))
    else:
        sample1, sample2 = uniforms(n, seed)
    bs, weight = bsdf.sample(ctx, si, sample1, sample2)
    w = numpy_rgb(weight, n)
    # Mitsuba's convention: a zero weight means "no sample", and its bs.pdf and bs.wo are
    # not read (integrators stop the path); only the samples that carry energy are scanned.
    valid = np.any(w != 0, axis=1)
    wo_s = np.asarray(bs.wo + dr.zeros(mi.Vector3f, n), dtype=np.float64).T
    return {"eval": numpy_rgb(value, n), "pdf": numpy_float(pdf, n), "eval_pdf value": numpy_rgb(both_value, n),
            "eval_pdf pdf": numpy_float(both_pdf, n), "sample weight": w,
            "sample pdf": np.where(valid, numpy_float(bs.pdf, n), 0.0),
            "sample wo": np.where(valid[:, None], wo_s, 0.0)}


NON_NEGATIVE = {"eval", "pdf", "eval_pdf value", "eval_pdf pdf", "sample weight", "sample pdf"}


def _float_parameters(bsdf) -> dict:
    """The BSDF's traversable float parameters: ``{key: value}``."""
    try:
        params = mi.traverse(bsdf)
    except Exception:  # a Python BSDF without traverse(): no parameters to vary
        return None, {}
    # Copies: assigning to ``params[key]`` later may write into the object it returned.
    return params, {k: type(params[k])(params[k]) for k in params.keys() if dr.is_float_v(type(params[k]))}


class FiniteCheck:
    """Count NaN, Inf and negative outputs over :func:`query_sets`, sample corners and parameter extremes."""

    name = "finite"
    varies_parameters = True  # sets parameters through mi.traverse, and restores them

    def run(self, subject: Subject, sizes: Sizes) -> Check:
        """Scan ``sizes.queries`` queries per set (a sixteenth of that per parameter extreme)."""
        started = time.perf_counter()
        bsdf, n = subject.bsdf, int(sizes.queries)
        found, total = [], 0
        sets = query_sets(n, subject.seed + 20)
        where = {}
        for name, (wi, wo, flip) in sets.items():
            found += _problems(name, scan(bsdf, wi, wo, flip, subject.seed + 21), NON_NEGATIVE)
            where[name] = (wi, wo)
            total += n
        wi, wo, _ = sets["random pairs over the sphere"]
        wi = wi * np.where(wi[:, 2:] < 0, -1.0, 1.0)  # corners with wi above the horizon
        found += _problems("corners of the sample square", scan(bsdf, wi, wo, False, 0, corners=True), NON_NEGATIVE)
        where["corners of the sample square"] = (wi, wo)
        total += n
        params, floats = _float_parameters(bsdf)
        small = max(n // 16, 256)
        level = mi.logger().log_level()
        mi.set_log_level(mi.LogLevel.Error)  # the extremes are deliberate: no warnings about them
        try:
            found += self._extremes(bsdf, params, floats, sets, small, subject.seed + 22, where)
        finally:
            mi.set_log_level(level)
        total += small * sum(1 for name in where if " = " in name)
        bad = sum(f[3] for f in found)
        if not found:
            detail = (f"no NaN, Inf or negative value in {total} queries ({len(sets) + 1} query sets, "
                      f"{len(floats)} parameters at extremes)")
        else:
            name, quantity, kind, count, k = max(found, key=lambda f: f[3])  # the most frequent failure
            a, b = where[name]
            others = len({(f[0], f[1], f[2]) for f in found}) - 1
            detail = (f"{quantity} is {kind} on '{name}' ({count} queries), e.g. wi = {fmt_dir(a[k])}, "
                      f"wo = {fmt_dir(b[k])}" + (f"; {others} more kinds of failure" if others else ""))
        check = Check(self.name, not found, float(bad), 0.0, detail,
                      data={"problems": [dict(zip(("queries", "quantity", "kind", "count"), f[:4])) for f in found]})
        check.seconds = time.perf_counter() - started
        return check

    @staticmethod
    def _extremes(bsdf, params, floats: dict, sets: dict, small: int, seed: int, where: dict) -> list:
        """Scan two query sets with each float parameter at 0, 1 (and 1000 if it is above 1),
        the others as loaded; every parameter is restored. Records each scan in ``where``."""
        found = []
        for key, original in floats.items():
            top = float(np.max(np.asarray(original))) if dr.width(original) else 0.0
            try:
                for extreme in (0.0, 1.0) + ((1000.0,) if top > 1.0 else ()):
                    label = f"{key} = {extreme:g}"
                    try:
                        params[key] = original * 0.0 + dr.opaque(mi.Float, extreme)
                        params.update()
                    except Exception:  # the BSDF refuses the value when it is set: that is allowed
                        continue
                    for name in ("random pairs over the sphere", "grazing wi"):
                        a, b, flip = sets[name]
                        found += _problems(f"{name}, {label}", scan(bsdf, a[:small], b[:small], flip,
                                                                     seed), NON_NEGATIVE)
                        where[f"{name}, {label}"] = (a, b)
            finally:
                params[key] = original
                params.update()
        return found
