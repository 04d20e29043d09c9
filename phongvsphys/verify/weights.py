"""Check 2: ``sample()``'s weight and pdf agree with ``eval()`` and ``pdf()``; ``eval_pdf()`` with both.

Mitsuba's convention (``mi.BSDF.sample``): the weight is ``eval(wo) / pdf(wo)``, where ``eval``
already includes the foreshortening ``cos(theta_o)``; ``bs.pdf`` is ``pdf(wo)`` (the density
of the enabled non-delta lobes, the lobe choice included). The chi-square test cannot see a
weight that is off (mitsuba3 #134: it "won't check the eval function"): this check does.
Samples of Dirac-delta lobes are left out (their eval and pdf are 0 by convention), and so are
samples of weight 0, Mitsuba's "no sample" (their ``bs.pdf`` means nothing).
"""

from __future__ import annotations

import time

import mitsuba as mi
import numpy as np

from .common import (Check, Sizes, Subject, degrees_of, fmt_dir, judged, local_interaction, numpy_float,
                     numpy_rgb, random_sphere, uniforms)

#: Largest relative difference allowed between two float32 computations of the same number.
#: (Mitsuba's built-ins simplify weight = eval/pdf analytically; they agree to ~1e-5.)
TOLERANCE = 1e-3


def incident_directions(n: int, seed: int) -> mi.Vector3f:
    """``n`` incident directions on the upper hemisphere: half uniform, half grazing (85 to 89.9 degrees)."""
    rng = np.random.default_rng(seed)
    half = n // 2
    cos_theta = np.concatenate([rng.uniform(0.0, 1.0, half), np.cos(np.radians(rng.uniform(85.0, 89.9, n - half)))])
    phi = rng.uniform(0.0, 2 * np.pi, n)
    sin_theta = np.sqrt(np.maximum(0.0, 1.0 - cos_theta ** 2))
    xyz = np.stack([sin_theta * np.cos(phi), sin_theta * np.sin(phi), cos_theta]).astype(np.float32)
    return mi.Vector3f(xyz)


def relative_difference(a: np.ndarray, b: np.ndarray, floor: float) -> np.ndarray:
    """Per query, the largest over channels of ``|a - b| / max(|a|, |b|)``; 0 where both are below ``floor``.

    A NaN in either gives ``inf`` (a NaN is never "close")."""
    scale = np.maximum(np.abs(a), np.abs(b))
    rel = np.where(scale > floor, np.abs(a - b) / np.where(scale > floor, scale, 1.0), 0.0)
    rel = np.where(np.isnan(a) | np.isnan(b), np.inf, rel)
    return rel.max(axis=1) if rel.ndim == 2 else rel


class SampleWeightCheck:
    """``sample()`` weight = ``eval()/pdf()`` and ``bs.pdf`` = ``pdf()`` at the sampled directions;
    ``eval_pdf()`` = (``eval()``, ``pdf()``) at random ones."""

    name = "sample_weight"

    def run(self, subject: Subject, sizes: Sizes) -> Check:
        """Compare at ``sizes.queries`` samples and as many random pairs; figure: the largest relative difference."""
        started = time.perf_counter()
        bsdf, ctx, n = subject.bsdf, mi.BSDFContext(), int(sizes.queries)
        wi = incident_directions(n, subject.seed + 11)
        si = local_interaction(wi)
        sample1, sample2 = uniforms(n, subject.seed + 12)
        bs, weight = bsdf.sample(ctx, si, sample1, sample2)
        delta = mi.has_flag(bs.sampled_type, mi.BSDFFlags.Delta) | mi.has_flag(bs.sampled_type, mi.BSDFFlags.Delta1D)
        value, pdf = bsdf.eval(ctx, si, bs.wo), bsdf.pdf(ctx, si, bs.wo)
        w, v = numpy_rgb(weight, n), numpy_rgb(value, n)
        # A zero weight is Mitsuba's "no sample" (e.g. a microfacet reflected below the horizon):
        # its bs.pdf means nothing, as in mitsuba.chi2.BSDFAdapter.
        keep = (numpy_float((bs.pdf > 0) & ~delta, n) > 0) & np.any(w != 0, axis=1)
        p, bs_pdf = numpy_float(pdf, n), numpy_float(bs.pdf, n)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = v / p[:, None]
        ratio = np.where((p[:, None] == 0) & (v == 0), 0.0, ratio)  # 0/0: no energy, no density
        floor = 1e-6 * max(float(np.nanmax(np.abs(w[keep]), initial=0.0)), 1e-12)
        rel_weight = np.where(keep, relative_difference(w, ratio, floor), 0.0)
        rel_pdf = np.where(keep, relative_difference(bs_pdf, p, 1e-6 * max(float(np.max(bs_pdf, initial=0)), 1e-12)),
                           0.0)

        # eval_pdf() against eval() and pdf() on random pairs (both hemispheres: below the horizon too).
        wi2, wo2 = random_sphere(n, subject.seed + 13), random_sphere(n, subject.seed + 14)
        si2 = local_interaction(wi2)
        both_value, both_pdf = bsdf.eval_pdf(ctx, si2, wo2)
        ev, pv = numpy_rgb(bsdf.eval(ctx, si2, wo2), n), numpy_float(bsdf.pdf(ctx, si2, wo2), n)
        bv, bp = numpy_rgb(both_value, n), numpy_float(both_pdf, n)
        rel_eval_pdf = np.maximum(relative_difference(bv, ev, 1e-6 * max(float(np.nanmax(np.abs(ev), initial=0)), 1e-12)),
                                  relative_difference(bp, pv, 1e-6 * max(float(np.nanmax(pv, initial=0)), 1e-12)))

        parts = {"weight vs eval()/pdf()": (rel_weight, wi, bs.wo),
                 "bs.pdf vs pdf()": (rel_pdf, wi, bs.wo),
                 "eval_pdf() vs eval(), pdf()": (rel_eval_pdf, wi2, wo2)}
        worst_name, (worst, where_wi, where_wo) = max(parts.items(), key=lambda kv: float(np.max(kv[1][0])))
        figure = float(np.max(worst))
        count = int(np.count_nonzero(keep))
        if figure <= TOLERANCE:
            detail = (f"weight, bs.pdf and eval_pdf() agree with eval()/pdf() to {figure:.1e} "
                      f"({count} non-delta samples, {n} random pairs)")
        else:
            k = int(np.argmax(worst))
            bad = int(np.count_nonzero(worst > TOLERANCE))
            a, b = np.asarray(where_wi)[:, k], np.asarray(where_wo)[:, k]
            extra = ""
            if worst_name.startswith("weight"):
                extra = f": weight {w[k].max():.4g}, eval/pdf {ratio[k].max():.4g}"
            detail = (f"{worst_name} differ by up to {figure:.3g} (relative) at {bad} of {n} queries, e.g. "
                      f"wi = {fmt_dir(a)} (theta {degrees_of(a[2]):.1f} deg), wo = {fmt_dir(b)}{extra}")
        check = judged(self.name, figure, TOLERANCE, detail, samples=count,
                       **{k.split()[0].replace("()", "").replace(".", "_"): float(np.max(v[0])) for k, v in parts.items()})
        check.seconds = time.perf_counter() - started
        return check
