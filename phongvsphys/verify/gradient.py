"""Check 6: Dr.Jit's gradient of ``eval`` against finite differences, per differentiable parameter.

The loss is the mean of ``eval(wi, wo)`` (all channels) over fixed queries: half random pairs
on the upper hemisphere, half directions drawn by ``sample()`` (so that a narrow lobe is
seen). For each parameter ``p`` that ``mi.traverse`` marks differentiable, the directional
derivative along ``d = 1`` (every channel and texel together) by reverse-mode AD is
compared with the central difference ``(L(p + h d) - L(p - h d)) / 2h``, or the one-sided
second-order ``(-3 L(p) + 4 L(p + h d) - L(p + 2h d)) / 2h`` where ``p - h`` would cross 0
(a parameter near a bound; one exactly 0 is tested at 0.1, see ``_one``). The step is
``h = 1e-3 max(|p|, 0.1)`` and the losses are summed in float64, so that the round-off
(~1e-7 L / h per query, averaged) and the truncation error (~h^2 L''') stay well below the
tolerance.
"""

from __future__ import annotations

import time

import drjit as dr
import mitsuba as mi
import numpy as np

from .common import Check, Sizes, Subject, judged, local_interaction, numpy_rgb, random_sphere, skipped, uniforms
from .weights import incident_directions

#: Relative difference allowed between AD and FD (FD truncation + float32 round-off).
TOLERANCE = 1e-2
#: Finite-difference step, relative to the parameter's magnitude (at least 0.1). At 1e-2 the
#: truncation error of a dielectric's eta (total internal reflection moves with it) is 4%.
STEP = 1e-3
#: Below this fraction of the loss per unit parameter, a derivative counts as zero.
FLOOR = 1e-4


def differentiable_parameters(bsdf):
    """``(params, keys)``: ``mi.traverse(bsdf)`` and its differentiable float parameters (``([], None)`` if none)."""
    try:
        params = mi.traverse(bsdf)
    except Exception:  # a Python BSDF without traverse()
        return None, []
    keys = []
    for key in params.keys():
        value = params[key]
        if not dr.is_float_v(type(value)) or not dr.is_diff_v(type(value)):
            continue
        if params.flags(key) & int(mi.ParamFlags.NonDifferentiable):
            continue
        keys.append(key)
    return params, keys


class GradientCheck:
    """AD against central finite differences for every differentiable parameter; figure: worst relative difference."""

    name = "gradient"
    varies_parameters = True  # sets parameters through mi.traverse, and restores them

    def run(self, subject: Subject, sizes: Sizes) -> Check:
        """Compare at ``sizes.gradient_queries`` queries; skip a BSDF without differentiable parameters."""
        params, keys = differentiable_parameters(subject.bsdf)
        if not keys:
            return skipped(self.name, "no differentiable parameters (mi.traverse)")
        if not dr.is_diff_v(mi.Float):
            return skipped(self.name, f"variant {mi.variant()} has no automatic differentiation")
        started = time.perf_counter()
        bsdf, n = subject.bsdf, int(sizes.gradient_queries)
        ctx = mi.BSDFContext()
        half = n // 2
        wi = incident_directions(n, subject.seed + 31)
        si = local_interaction(wi)
        s1, s2 = uniforms(n, subject.seed + 32)
        with dr.suspend_grad():
            bs, _ = bsdf.sample(ctx, si, s1, s2)
        sampled = dr.detach(bs.wo)
        uniform = random_sphere(n, subject.seed + 33, upper=True)
        pick = dr.arange(mi.UInt32, n) < half
        wo = dr.select(pick, uniform, sampled)
        dr.eval(wi, wo)
        def loss(differentiable: bool):
            """The mean of eval over the queries: a Dr.Jit scalar to differentiate, or a float."""
            value = bsdf.eval(ctx, local_interaction(wi), wo)
            total = dr.mean(dr.sum(value) if dr.size_v(value) != 1 else value, axis=None)
            if differentiable:
                return total
            # Summed in float64: float32 sums would add round-off ~1e-7 L / h to the differences.
            return float(np.mean(np.sum(numpy_rgb(dr.detach(value), n), axis=1)))

        results = [self._one(params, k, loss) for k in keys]
        worst = max(results, key=lambda r: r["relative_error"])
        figure = worst["relative_error"]
        if figure <= TOLERANCE:
            detail = (f"AD matches finite differences for {len(keys)} parameters to {figure:.1e} "
                      f"(worst: {worst['parameter']})")
        else:
            wrong = [r["parameter"] for r in results if r["relative_error"] > TOLERANCE]
            detail = (f"AD gradient wrong for {', '.join(wrong)}: d mean(eval) / d {worst['parameter']} = "
                      f"{worst['ad']:.5g} by AD, {worst['fd']:.5g} by finite differences (step {worst['step']:.2g})")
        check = judged(self.name, figure, TOLERANCE, detail, parameters=results)
        check.seconds = time.perf_counter() - started
        return check

    @staticmethod
    def _one(params, key: str, loss) -> dict:
        """AD and FD of ``loss`` with respect to ``params[key]`` along all-ones; restores the value.

        A parameter exactly 0 everywhere sits on a bound where the code may switch a lobe off
        (``if clearcoat > 0``): AD then gives the branch's derivative, FD the one-sided one, and
        both are right. It is tested at 0.1 instead (said in the result)."""
        p0 = params[key]
        p0 = type(p0)(p0)
        values = np.asarray(p0)
        at_zero = values.size > 0 and bool(np.all(values == 0.0))
        point = p0 + dr.opaque(mi.Float, 0.1) if at_zero else p0
        magnitude = float(np.max(np.abs(values))) if values.size else 0.0
        magnitude = 0.1 if at_zero else magnitude
        low = 0.1 if at_zero else (float(np.min(values)) if values.size else 0.0)
        h = STEP * max(magnitude, 0.1)

        def at(offset):
            params[key] = point + dr.opaque(mi.Float, offset)
            params.update()
            return loss(False)

        try:
            params[key] = type(p0)(point)
            dr.enable_grad(params[key])
            params.update()
            total = loss(True)
            dr.backward(total, flags=dr.ADFlag.Default | dr.ADFlag.AllowNoGrad)
            ad = float(np.sum(np.asarray(dr.grad(params[key]))))
            dr.disable_grad(params[key])
            base = at(0.0)
            if low - h < 0.0:  # near the bound 0: one-sided, second order
                fd = (-3.0 * base + 4.0 * at(h) - at(2.0 * h)) / (2.0 * h)
            else:
                fd = (at(h) - at(-h)) / (2.0 * h)
        finally:
            params[key] = p0
            params.update()
        scale = max(abs(ad), abs(fd), FLOOR * abs(base) / max(magnitude, 0.1), 1e-12)
        rel = abs(ad - fd) / scale if np.isfinite(ad) and np.isfinite(fd) else float("inf")
        return {"parameter": key, "ad": ad, "fd": fd, "relative_error": rel, "step": h,
                "tested_at": "0.1 (its value 0 is a bound)" if at_zero else "its value"}
