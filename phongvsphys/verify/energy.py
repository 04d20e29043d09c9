"""Check 4: the white furnace: directional albedo at most 1 at every incidence angle.

The albedo ``a(theta_i) = int f cos(theta_o) dwo`` is estimated as the mean sample weight
(:func:`phongvsphys.analysis.directional_albedo`, the curve ``analyze`` draws), which is
unbiased when ``sample()`` is consistent (check 2); the quadrature of ``eval`` is kept for the
page. A passive surface reflects at most what it receives (Veach 1997, sec. 6.2), so any
``a > 1`` beyond the Monte Carlo error is energy gain (mitsuba3 #1155, PR #1896).
"""

from __future__ import annotations

import time

import numpy as np

from .. import analysis
from .common import Check, Sizes, Subject, judged

#: Standard errors of the Monte Carlo estimate allowed above 1, plus an absolute slack for
#: float32 sums (Sidak-like: 4 sigma over 19 angles x 3 channels leaves ~0.2% false alarms).
SIGMAS, SLACK = 4.0, 1e-3


class EnergyCheck:
    """Directional albedo against incidence; figure: the largest excess over 1 beyond the MC error."""

    name = "energy"

    def run(self, subject: Subject, sizes: Sizes) -> Check:
        """Estimate the albedo at ``sizes.albedo_angles`` angles from 0 to 89 degrees."""
        started = time.perf_counter()
        angles = np.linspace(0.0, 89.0, int(sizes.albedo_angles))
        try:
            albedo = analysis.directional_albedo(subject.bsdf, angles, int(sizes.albedo_samples), subject.seed,
                                                 64, 128)
        except ValueError as exc:  # non-finite sample weights: no albedo to speak of
            check = Check(self.name, False, None, 1.0, f"albedo not measurable: {exc}")
            check.seconds = time.perf_counter() - started
            return check
        excess = albedo.albedo - 1.0 - SIGMAS * albedo.stderr
        i, c = np.unravel_index(int(np.argmax(excess)), excess.shape)
        top = float(albedo.albedo[i, c])
        threshold = 1.0 + SIGMAS * float(albedo.stderr[i, c]) + SLACK
        where = f"theta_i = {angles[i]:.1f} deg, channel {'RGB'[c] if excess.shape[1] == 3 else c}"
        if top <= threshold:
            j, d = np.unravel_index(int(np.argmax(albedo.albedo)), albedo.albedo.shape)
            detail = (f"albedo <= 1 everywhere: largest {albedo.albedo[j, d]:.4f} +- {albedo.stderr[j, d]:.1e} "
                      f"at theta_i = {angles[j]:.1f} deg")
        else:
            detail = (f"energy gain: albedo {top:.4f} +- {albedo.stderr[i, c]:.1e} > 1 at {where} "
                      f"(excess {top - 1.0:.3g}; eval quadrature {albedo.quadrature[i, c]:.4f})")
        check = judged(self.name, top, threshold, detail, albedo=albedo)
        check.seconds = time.perf_counter() - started
        return check
