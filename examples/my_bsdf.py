"""An example of "your own" BSDF for ``phongvsphys verify --plugin``: a Lambertian reflector.

    phongvsphys verify my_bsdf:k=0.4 --plugin examples/my_bsdf.py -o reports/verify

``verify`` runs this file, then loads ``my_bsdf`` with the given parameters in each variant it
tests. Copy it to start a plugin of your own: every method ``verify`` checks is here
(``eval``, ``pdf``, ``eval_pdf``, ``sample``, ``traverse``), with Mitsuba 3's conventions:

- ``eval`` returns f(wi, wo) cos(theta_o), and zero unless both directions are above the
  surface (a one-sided reflector);
- ``sample`` returns the sample's weight f cos(theta_o) / pdf (here exactly ``k``);
- ``traverse`` exposes the differentiable parameters (``verify``'s gradient check).

Parameter (the plugin's ``props``): ``k``, the reflectance (albedo) in [0, 1], default 0.5.
Lambert's law (Lambert 1760): f = k / pi; cosine-weighted sampling (Malley's method) draws
wo with pdf cos(theta_o) / pi.
"""
import math

import drjit as dr
import mitsuba as mi


class MyBSDF(mi.BSDF):
    """Lambertian reflection of albedo ``k``, importance-sampled by the cosine."""

    def __init__(self, props):
        mi.BSDF.__init__(self, props)
        self.k = mi.Float(props.get("k", 0.5))
        self.m_flags = mi.BSDFFlags.DiffuseReflection | mi.BSDFFlags.FrontSide
        self.m_components = [self.m_flags]

    @staticmethod
    def _both_above(si, wo):
        return (mi.Frame3f.cos_theta(si.wi) > 0) & (mi.Frame3f.cos_theta(wo) > 0)

    def eval(self, ctx, si, wo, active=True):
        value = self.k / math.pi * mi.Frame3f.cos_theta(wo)
        return mi.Color3f(dr.select(active & self._both_above(si, wo), value, 0.0))

    def pdf(self, ctx, si, wo, active=True):
        density = mi.warp.square_to_cosine_hemisphere_pdf(wo)
        return dr.select(active & self._both_above(si, wo), density, 0.0)

    def eval_pdf(self, ctx, si, wo, active=True):
        return self.eval(ctx, si, wo, active), self.pdf(ctx, si, wo, active)

    def sample(self, ctx, si, sample1, sample2, active=True):
        bs = dr.zeros(mi.BSDFSample3f)
        bs.wo = mi.warp.square_to_cosine_hemisphere(sample2)
        bs.pdf = self.pdf(ctx, si, bs.wo, active)
        bs.eta = 1.0
        bs.sampled_type = mi.UInt32(+mi.BSDFFlags.DiffuseReflection)
        bs.sampled_component = mi.UInt32(0)
        ok = active & (bs.pdf > 0)
        # f cos / pdf = (k / pi) cos / (cos / pi) = k: the cosines cancel exactly.
        return bs, mi.Color3f(dr.select(ok, self.k, 0.0))

    def traverse(self, callback):
        callback.put("k", self.k, mi.ParamFlags.Differentiable)

    def parameters_changed(self, keys):
        pass

    def to_string(self):
        return f"MyBSDF[k={self.k}]"


mi.register_bsdf("my_bsdf", lambda props: MyBSDF(props))
