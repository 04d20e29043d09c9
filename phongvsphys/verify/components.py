"""Check 7: components and flags agree with what ``sample()`` returns.

Mitsuba's contract (``mi.BSDF``): ``flags()`` is the union of ``flags(i)`` over the
``component_count()`` components; a sample reports the component it came from
(``bs.sampled_component``) and its lobe type (``bs.sampled_type``, one of that component's
flags); a context with ``ctx.component = i`` samples only component ``i``; a reflection
sample leaves on the side of ``wi``, a transmission sample on the other; and, for the
non-delta components, ``eval`` of the whole BSDF is the sum of ``eval`` per component.
"""

from __future__ import annotations

import time

import drjit as dr
import mitsuba as mi
import numpy as np

from .common import Check, Sizes, Subject, local_interaction, numpy_float, numpy_rgb, random_sphere, uniforms
from .weights import incident_directions, relative_difference

#: Relative difference allowed between eval and the sum of its components' evals (float32 sums).
TOLERANCE = 1e-4
#: Components sampled one by one (a BSDF may declare hundreds; the rest are covered by "all").
MAX_COMPONENTS = 16
_LOBES = int(mi.BSDFFlags.Reflection) | int(mi.BSDFFlags.Transmission)
_REFLECTION, _TRANSMISSION = int(mi.BSDFFlags.Reflection), int(mi.BSDFFlags.Transmission)
_DELTA = int(mi.BSDFFlags.Delta) | int(mi.BSDFFlags.Delta1D)


class ComponentsCheck:
    """Count the queries that break the contract above; figure: their number (threshold 0)."""

    name = "components"

    def run(self, subject: Subject, sizes: Sizes) -> Check:
        """Sample ``sizes.queries`` times with all components and with each one alone."""
        started = time.perf_counter()
        bsdf, n = subject.bsdf, max(int(sizes.queries) // 4, 1024)
        count = int(bsdf.component_count())
        union, problems = 0, []
        component_flags = [int(bsdf.flags(i)) for i in range(count)]
        for f in component_flags:
            union |= f
        if count < 1:
            problems.append(f"component_count() is {count}")
        elif union != subject.flags:
            problems.append(f"flags() = {subject.flags:#x} but the union of flags(i) is {union:#x}")
        wi = incident_directions(n, subject.seed + 41)
        si = local_interaction(wi)
        cos_i = np.asarray(wi.z, dtype=np.float64)
        for component in [None] + list(range(min(count, MAX_COMPONENTS))):
            ctx = mi.BSDFContext()
            if component is not None:
                ctx.component = component
            s1, s2 = uniforms(n, subject.seed + 42 + (component or 0))
            bs, weight = bsdf.sample(ctx, si, s1, s2)
            valid = np.any(numpy_rgb(weight, n) != 0, axis=1)
            if not valid.any():
                continue
            got = numpy_float(mi.UInt32(bs.sampled_component) + dr.zeros(mi.UInt32, n), n).astype(np.int64)[valid]
            kind = numpy_float(mi.UInt32(bs.sampled_type) + dr.zeros(mi.UInt32, n), n).astype(np.int64)[valid]
            cos_o = np.asarray(bs.wo.z + dr.zeros(mi.Float, n), dtype=np.float64)[valid]
            where = "all components" if component is None else f"ctx.component = {component}"
            if component is not None and np.any(got != component):
                problems.append(f"{where}: {int(np.count_nonzero(got != component))} samples report another "
                                f"sampled_component (e.g. {int(got[got != component][0])})")
            out_of_range = (got < 0) | (got >= count)
            if np.any(out_of_range):
                problems.append(f"{where}: sampled_component {int(got[out_of_range][0])} is not in 0..{count - 1}")
                continue
            allowed = np.asarray(component_flags, dtype=np.int64)[got]
            foreign = (kind & ~allowed) != 0
            if np.any(foreign):
                problems.append(f"{where}: {int(np.count_nonzero(foreign))} samples have a sampled_type "
                                f"({int(kind[foreign][0]):#x}) outside flags(sampled_component)")
            side = cos_i[valid] * cos_o
            wrong_side = (((kind & _LOBES) == _REFLECTION) & (side < 0)) | (((kind & _LOBES) == _TRANSMISSION) & (side > 0))
            if np.any(wrong_side):
                problems.append(f"{where}: {int(np.count_nonzero(wrong_side))} samples leave on the wrong side "
                                f"for their sampled_type (reflection below / transmission above)")
        figure_sum = 0.0
        smooth = [i for i in range(count) if not component_flags[i] & _DELTA]
        if count > 1 and smooth and len(smooth) == count:
            wo = random_sphere(n, subject.seed + 49)
            total = numpy_rgb(bsdf.eval(mi.BSDFContext(), si, wo), n)
            parts = np.zeros_like(total)
            for i in smooth:
                ctx = mi.BSDFContext()
                ctx.component = i
                parts += numpy_rgb(bsdf.eval(ctx, si, wo), n)
            floor = 1e-6 * max(float(np.nanmax(np.abs(total), initial=0.0)), 1e-12)
            rel = relative_difference(total, parts, floor)
            figure_sum = float(np.max(rel))
            if figure_sum > TOLERANCE:
                problems.append(f"eval() differs from the sum of its {count} components' evals by up to "
                                f"{figure_sum:.3g} (relative)")
        if problems:
            detail = "; ".join(problems[:3]) + (f"; {len(problems) - 3} more" if len(problems) > 3 else "")
        else:
            detail = (f"{count} component(s) consistent with flags() and with what sample() reports"
                      + (f"; eval = sum of component evals to {figure_sum:.1e}" if count > 1 and figure_sum else ""))
        check = Check(self.name, not problems, float(len(problems)), 0.0, detail,
                      data={"problems": problems, "component_flags": component_flags})
        check.seconds = time.perf_counter() - started
        return check
