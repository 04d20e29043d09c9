"""Check 3: Helmholtz reciprocity, ``f(wi, wo) = f(wo, wi)`` (Veach 1997, ch. 6), for reflection.

Measured with :func:`phongvsphys.analysis.reciprocity_error` (the view ``analyze`` draws) over
a grid of outgoing directions at incidence angles from 15 degrees to grazing. A BSDF with
transmission is skipped: in radiance transport its transmitted part is scaled by
``eta^2`` and is not symmetric (Veach 1997, sec. 5.2); so is a Python BSDF whose class says
``reciprocal = False``. ``roughplastic`` with ``nonlinear=true`` is not skipped: measured, it is
reciprocal to 3.4e-6 (``phongvsphys verify roughplastic:nonlinear=true``).
"""

from __future__ import annotations

import time

import mitsuba as mi
import numpy as np

from .. import analysis
from .common import Check, Sizes, Subject, judged, skipped

#: Largest relative asymmetry allowed: float32 evaluation of the same BRDF both ways round.
TOLERANCE = 1e-3
#: Incidence angles of the grid, degrees.
ANGLES = (15.0, 45.0, 75.0, 88.0)


class ReciprocityCheck:
    """``f(wi, wo)`` against ``f(wo, wi)`` on a grid; figure: the largest relative difference."""

    name = "reciprocity"

    def run(self, subject: Subject, sizes: Sizes) -> Check:
        """Skip transmission (see the module docstring); else compare on ``sizes.reciprocity_grid``."""
        if subject.has(mi.BSDFFlags.Transmission):
            return skipped(self.name, "the BSDF transmits (radiance transport through a boundary is not symmetric)")
        if getattr(subject.bsdf, "reciprocal", True) is False:
            return skipped(self.name, "the BSDF's class declares reciprocal = False")
        started = time.perf_counter()
        n_theta, n_phi = sizes.reciprocity_grid
        result = analysis.reciprocity_error(subject.bsdf, ANGLES, n_theta, n_phi)
        rel = result.relative_error
        figure = float(np.max(rel)) if np.all(np.isfinite(rel)) else float("inf")
        if figure <= TOLERANCE:
            detail = (f"f(wi, wo) = f(wo, wi) to {figure:.1e} (relative) over {rel.size} direction pairs, "
                      f"theta_i up to {ANGLES[-1]:g} deg")
        else:
            i, k, p = np.unravel_index(int(np.nanargmax(np.where(np.isfinite(rel), rel, np.inf))), rel.shape)
            detail = (f"not reciprocal: f(wi, wo) and f(wo, wi) differ by up to {figure:.3g} (relative; "
                      f"{int(np.count_nonzero(rel > TOLERANCE))} of {rel.size} pairs), e.g. at theta_i = "
                      f"{result.theta_i_deg[i]:g} deg, theta_o = {result.theta_o_deg[k]:.1f} deg, "
                      f"phi_o = {result.phi_o_deg[p]:.1f} deg")
        check = judged(self.name, figure, TOLERANCE, detail, reciprocity=result)
        check.seconds = time.perf_counter() - started
        return check
