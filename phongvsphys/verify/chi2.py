"""Check 1: ``sample()`` is distributed as ``pdf()`` says (Pearson's chi-square, ``mitsuba.chi2``).

For each incidence angle a histogram of the sampled directions is compared with the pdf
integrated over the same cells (Mitsuba's :class:`mitsuba.chi2.ChiSquareTest`, as in
Mitsuba's own test suite; Jakob et al., Mitsuba 3). The tests at the several angles are one
family: the significance level 1% is split by the Sidak correction. Only the non-delta lobes
are tested (a Dirac delta has no density); a purely specular BSDF is skipped.
"""

from __future__ import annotations

import time

import drjit as dr
import mitsuba as mi
import numpy as np
from mitsuba.chi2 import ChiSquareTest, SphericalDomain

from .common import Check, Sizes, Subject, local_interaction, skipped, spherical_direction

#: Significance level of the whole family of tests (one per incidence angle).
SIGNIFICANCE = 0.01


class EquatorialSphericalDomain(SphericalDomain):
    """Mitsuba's (cos theta, phi) sphere domain with its pole along +y instead of +z.

    In the plane of incidence (y = 0) every reflected lobe then sits on the domain's equator,
    where cells are square; at the usual pole (+z) a narrow lobe at normal incidence would fall
    inside one row of cells and the pdf integration would be coarse.
    """

    @staticmethod
    def _swap_yz(v):
        return mi.Vector3f(v.x, v.z, v.y)

    def map_forward(self, p):
        return self._swap_yz(super().map_forward(p))

    def map_backward(self, p):
        return super().map_backward(self._swap_yz(p))


def _adapters(subject: Subject, theta_deg: float):
    """``sample_func`` and ``pdf_func`` of ``ChiSquareTest`` for the loaded BSDF at incidence ``theta_deg``.

    Like ``mitsuba.chi2.BSDFAdapter``, but for an object already loaded (any plugin, a
    Python one too); the incident direction is opaque so each angle reuses the kernels.
    """
    bsdf, ctx = subject.bsdf, subject.smooth_context()
    theta = dr.opaque(mi.Float, np.radians(theta_deg))

    def interaction(n):
        wi = spherical_direction(theta + dr.zeros(mi.Float, n), mi.Float(0.0))
        return local_interaction(wi)

    def sample_func(sample):
        n = dr.width(sample)
        bs, weight = bsdf.sample(ctx, interaction(n), sample[0], mi.Point2f(sample[1], sample[2]))
        # A sample counts when it carries energy (as BSDFAdapter), and was drawn with a density.
        valid = dr.any(dr.abs(weight) > 0) & (bs.pdf > 0)
        return bs.wo, dr.select(valid, mi.Float(1.0), mi.Float(0.0))

    def pdf_func(wo):
        return bsdf.pdf(ctx, interaction(dr.width(wo)), wo)

    return sample_func, pdf_func


class Chi2Check:
    """Chi-square goodness of fit of ``sample()`` against ``pdf()`` over a grid of incidence angles."""

    name = "chi2"

    def run(self, subject: Subject, sizes: Sizes) -> Check:
        """Run one test per angle of ``sizes.chi2_angles`` on ``subject``; figure: the smallest p-value."""
        if not subject.smooth_mask:
            return skipped(self.name, "only Dirac-delta lobes (no density to test)")
        started = time.perf_counter()
        angles = list(sizes.chi2_angles)
        level = 1.0 - (1.0 - SIGNIFICANCE) ** (1.0 / len(angles))  # Sidak
        results = []
        for theta in angles:
            sample_func, pdf_func = _adapters(subject, theta)
            test = ChiSquareTest(domain=EquatorialSphericalDomain(), sample_func=sample_func, pdf_func=pdf_func,
                                 sample_dim=3, res=sizes.chi2_res, ires=sizes.chi2_ires,
                                 sample_count=sizes.chi2_samples, seed=subject.seed)
            ok = test.run(SIGNIFICANCE, test_count=len(angles), quiet=True)  # quiet: writes no chi2_data.py
            shape = (int(test.res.y), int(test.res.x))
            observed = np.asarray(test.histogram, dtype=np.float64).reshape(shape)
            expected = np.asarray(test.pdf, dtype=np.float64).reshape(shape)
            p = _scalar(test.p_value)
            reason = _reason(test.messages)
            # What fraction of sample() calls gave a direction, and what pdf() integrates to: a
            # pdf that is not the density of the samples shows as a difference of the two.
            sums = (_scalar(test.histogram_sum), _scalar(test.pdf_sum))
            if not ok:
                reason += f" (samples kept {sums[0]:.4f}, pdf integral {sums[1]:.4f})"
            results.append({"theta_i_deg": theta, "passed": bool(ok), "p_value": p if np.isfinite(p) else 0.0,
                            "samples_kept": sums[0], "pdf_integral": sums[1],
                            "observed": observed, "expected": expected, "reason": reason})
        worst = min(results, key=lambda r: (r["passed"], r["p_value"]))
        failed = [r for r in results if not r["passed"]]
        figure = min(r["p_value"] for r in results) if not failed else min(r["p_value"] for r in failed)
        where = ", ".join(f"{r['theta_i_deg']:g}" for r in (failed or results))
        if failed:
            detail = f"sample() does not follow pdf() at theta_i = {where} deg: {worst['reason']}"
        else:
            detail = f"sample() follows pdf() at theta_i = {where} deg (smallest p-value {figure:.3g})"
        check = Check(self.name, not failed, figure, level, detail, ">=", data={"tests": results})
        check.seconds = time.perf_counter() - started
        return check


def _scalar(value) -> float:
    """A Dr.Jit value of width 1 (or a Python number) as a float."""
    return float(value[0] if dr.is_array_v(value) else value)


def _reason(messages: str) -> str:
    """The line of ``ChiSquareTest.messages`` that says why it failed, or its verdict."""
    lines = [ln.strip() for ln in messages.splitlines() if ln.strip()]
    for key in ("Failure", "Encountered", "greater", "Rejected"):
        for line in lines:
            if key in line:
                line = line.replace(' Target density and histogram were written to "chi2_data.py".', "")
                return line.replace("***** Rejected ***** the null hypothesis", "null hypothesis rejected").rstrip(".")
    return lines[-1] if lines else "no message"
