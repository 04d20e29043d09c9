"""The `phong` BSDF plugin: sampling (chi2), consistency, reciprocity, energy, renders, gradients."""

import math

import drjit as dr
import mitsuba as mi
import numpy as np
import pytest

from mitsuba.chi2 import BSDFAdapter, ChiSquareTest

from phongvsphys import analysis, model


def phong(**params):
    return mi.load_dict({"type": "phong", **params})


def local_dir(theta_deg, phi_deg=0.0):
    t, p = math.radians(theta_deg), math.radians(phi_deg)
    return [math.sin(t) * math.cos(p), math.sin(t) * math.sin(p), math.cos(t)]


def interaction(wi):
    """A surface interaction of width ``dr.width(wi)`` in the local frame (N = +z)."""
    si = dr.zeros(mi.SurfaceInteraction3f, dr.width(wi))
    si.wi = wi
    si.sh_frame = mi.Frame3f(mi.Vector3f(0, 0, 1))
    return si


def random_directions(n, seed, lower=False):
    """``n`` uniform directions on the sphere (or the upper hemisphere)."""
    rng = mi.PCG32(size=n, initstate=seed)
    u = mi.Point2f(rng.next_float32(), rng.next_float32())
    return mi.warp.square_to_uniform_sphere(u) if lower else mi.warp.square_to_uniform_hemisphere(u)


# --------------------------------------------------------------------------------------
# chi2: sample() is distributed as pdf() says
# --------------------------------------------------------------------------------------

# The bench's domain: pole along +y, so that reflected lobes sit on its equator.
from phongvsphys.verify.chi2 import EquatorialSphericalDomain  # noqa: E402


CHI2_CASES = [(lobe, n, theta, mix)
              for lobe in ("phong", "blinn")
              for n in (1, 10, 100, 1000)
              for theta in (0, 45, 80)
              for mix in ("specular", "mixed")]


@pytest.mark.parametrize("lobe,exponent,theta,mix", CHI2_CASES)
def test_chi2_sampling_matches_pdf(lobe, exponent, theta, mix):
    kd = 0.0 if mix == "specular" else 0.5
    xml = (f'<string name="lobe" value="{lobe}"/><float name="exponent" value="{exponent}"/>'
           f'<float name="diffuse_reflectance" value="{kd}"/><float name="specular_reflectance" value="0.4"/>')
    sample_func, pdf_func = BSDFAdapter("phong", xml, wi=local_dir(theta))
    # Narrow lobes need finer cells and a finer pdf quadrature inside each cell: at n = 1000
    # the mirror lobe is 1.8 degrees wide, and ires = 8 over-estimates the integral in its peak.
    res, ires = (101, 8) if exponent < 1000 else (201, 16)
    chi2 = ChiSquareTest(domain=EquatorialSphericalDomain(), sample_func=sample_func, pdf_func=pdf_func,
                         sample_dim=3, res=res, ires=ires, sample_count=1_000_000)
    assert chi2.run(), chi2.messages


# --------------------------------------------------------------------------------------
# eval / pdf / eval_pdf / sample agree
# --------------------------------------------------------------------------------------

@pytest.mark.parametrize("lobe", ["phong", "blinn"])
def test_eval_pdf_and_sample_weight_agree(lobe):
    bsdf = phong(lobe=lobe, exponent=25.0, diffuse_reflectance=0.3, specular_reflectance=0.5)
    ctx = mi.BSDFContext()
    n = 100_000
    wi = random_directions(n, seed=3)
    si = interaction(wi)
    wo = random_directions(n, seed=4, lower=True)
    value, pdf = bsdf.eval_pdf(ctx, si, wo)
    assert dr.allclose(value, bsdf.eval(ctx, si, wo))
    assert dr.allclose(pdf, bsdf.pdf(ctx, si, wo))

    rng = mi.PCG32(size=n, initstate=5)
    bs, weight = bsdf.sample(ctx, si, rng.next_float32(), mi.Point2f(rng.next_float32(), rng.next_float32()))
    valid = bs.pdf > 0
    assert dr.count(valid) > 0.5 * n
    ratio = bsdf.eval(ctx, si, bs.wo) / dr.select(valid, bs.pdf, 1.0)
    assert dr.allclose(dr.select(valid, weight, 0.0), dr.select(valid, ratio, 0.0), rtol=1e-4, atol=1e-6)
    assert dr.allclose(dr.select(valid, bs.pdf, 0.0), dr.select(valid, bsdf.pdf(ctx, si, bs.wo), 0.0), rtol=1e-4)


def test_component_masks_select_lobes():
    bsdf = phong(exponent=20.0, diffuse_reflectance=0.4, specular_reflectance=0.3)
    si = interaction(mi.Vector3f(*local_dir(30)))
    wo = mi.Vector3f(*local_dir(30, 180))  # the mirror direction
    full = bsdf.eval(mi.BSDFContext(), si, wo)
    glossy_ctx, diffuse_ctx = mi.BSDFContext(), mi.BSDFContext()
    glossy_ctx.component, diffuse_ctx.component = 0, 1
    glossy = bsdf.eval(glossy_ctx, si, wo)
    diffuse = bsdf.eval(diffuse_ctx, si, wo)
    cos_o = math.cos(math.radians(30))
    assert dr.allclose(diffuse, 0.4 / math.pi * cos_o)
    assert dr.allclose(glossy, 0.3 * 22 / (2 * math.pi) * cos_o)
    assert dr.allclose(full, glossy + diffuse)
    assert bsdf.flags() & mi.BSDFFlags.FrontSide
    assert bsdf.component_count() == 2
    # Sampling one component only produces that component.
    rng = mi.PCG32(size=1000, initstate=1)
    si_n = interaction(mi.Vector3f(*[dr.full(mi.Float, c, 1000) for c in local_dir(30)]))
    bs, w = bsdf.sample(diffuse_ctx, si_n, rng.next_float32(), mi.Point2f(rng.next_float32(), rng.next_float32()))
    assert dr.all(bs.sampled_component == 1)
    # Glossy only: component 0, and the weight is the glossy lobe alone over its own pdf.
    bs, w = bsdf.sample(glossy_ctx, si_n, rng.next_float32(), mi.Point2f(rng.next_float32(), rng.next_float32()))
    valid = bs.pdf > 0
    assert dr.count(valid) > 500 and dr.all(bs.sampled_component == 0)
    expected = bsdf.eval(glossy_ctx, si_n, bs.wo) / dr.select(valid, bsdf.pdf(glossy_ctx, si_n, bs.wo), 1.0)
    assert dr.allclose(dr.select(valid, w, 0.0), dr.select(valid, expected, 0.0), rtol=1e-4, atol=1e-6)


def test_matches_modified_phong_formula():
    """With lobe=phong, normalized: f = k_d/pi + k_s (n+2)/(2 pi) max(0, wo.R(wi))^n (Mitsuba 0.6)."""
    kd, ks, n_exp = 0.35, 0.45, 17.0
    bsdf = phong(exponent=n_exp, diffuse_reflectance=kd, specular_reflectance=ks)
    wi = random_directions(2000, seed=10)
    wo = random_directions(2000, seed=11)
    value = bsdf.eval(mi.BSDFContext(), interaction(wi), wo)
    wi_np, wo_np = np.array(wi).T, np.array(wo).T
    refl = wi_np * np.array([-1, -1, 1])
    cos_a = np.maximum((wo_np * refl).sum(1), 0)
    expected = (kd / np.pi + ks * (n_exp + 2) / (2 * np.pi) * cos_a ** n_exp) * wo_np[:, 2]
    assert np.allclose(np.array(value)[0], expected, rtol=2e-5, atol=1e-7)


# --------------------------------------------------------------------------------------
# Reciprocity and robustness
# --------------------------------------------------------------------------------------

@pytest.mark.parametrize("lobe", ["phong", "blinn"])
@pytest.mark.parametrize("normalized", [True, False])
def test_helmholtz_reciprocity(lobe, normalized):
    bsdf = phong(lobe=lobe, normalized=normalized, exponent=40.0, diffuse_reflectance=0.2, specular_reflectance=0.7)
    ctx = mi.BSDFContext()
    n = 100_000
    a, b = random_directions(n, seed=21), random_directions(n, seed=22)
    # eval includes cos(theta_o): divide it out to get the BRDF itself.
    f_ab = bsdf.eval(ctx, interaction(a), b) / mi.Frame3f.cos_theta(b)
    f_ba = bsdf.eval(ctx, interaction(b), a) / mi.Frame3f.cos_theta(a)
    rel = dr.abs(f_ab - f_ba) / dr.maximum(dr.maximum(dr.abs(f_ab), dr.abs(f_ba)), 1e-12)
    max_rel = dr.max(rel, axis=None)
    print(f"max reciprocity error ({lobe}, normalized={normalized}): {float(max_rel[0] if dr.is_array_v(max_rel) else max_rel):.3g}")
    assert dr.all(rel < 1e-5, axis=None)


def test_no_nan_or_inf_on_hostile_queries():
    n = 1_000_000
    wi = random_directions(n, seed=31, lower=True)
    wo = random_directions(n, seed=32, lower=True)
    rng = mi.PCG32(size=n, initstate=33)
    for exponent in (0.0, 1e5):
        for lobe in ("phong", "blinn"):
            for kd, ks in ((0.0, 0.0), (0.5, 0.5), (0.0, 1.0)):
                bsdf = phong(lobe=lobe, exponent=exponent, diffuse_reflectance=kd, specular_reflectance=ks)
                ctx = mi.BSDFContext()
                si = interaction(wi)
                value, pdf = bsdf.eval_pdf(ctx, si, wo)
                bs, weight = bsdf.sample(ctx, si, rng.next_float32(), mi.Point2f(rng.next_float32(), rng.next_float32()))
                for arr in (value, pdf, weight, bs.pdf, bs.wo):
                    assert dr.all(dr.isfinite(arr), axis=None), (exponent, lobe, kd, ks)
                assert dr.all(pdf >= 0) and dr.all(value >= 0, axis=None)
    # Exactly grazing / exactly normal / opposite directions.
    special = mi.Vector3f([0, 1, 0, 0, 1e-8], [0, 0, 1, 0, 0], [1, 0, 0, -1, 1])
    bsdf = phong(exponent=1e5)
    value, pdf = bsdf.eval_pdf(mi.BSDFContext(), interaction(special), mi.Vector3f([0, -1, 0, 0, 0], [0, 0, -1, 0, 0], [1, 0, 0, 1, 1]))
    assert dr.all(dr.isfinite(value), axis=None) and dr.all(dr.isfinite(pdf))


# --------------------------------------------------------------------------------------
# Energy: directional albedo two independent ways
# --------------------------------------------------------------------------------------

def albedo_monte_carlo(bsdf, theta_deg, samples=400_000, seed=0):
    """Directional albedo as E[sample weight] per incidence angle, with its standard error (channel 0)."""
    mean, err = analysis.albedo_monte_carlo(bsdf, theta_deg, n_samples=samples, seed=seed)
    return mean[:, 0], err[:, 0]


def albedo_quadrature(bsdf, theta_deg, res=384):
    """Directional albedo by midpoint quadrature of eval over (theta_o, phi_o) (channel 0)."""
    return analysis.albedo_quadrature(bsdf, theta_deg, n_theta=res, n_phi=2 * res)[:, 0]


ANGLES = np.arange(0, 90, 8).tolist() + [89]


@pytest.mark.slow
@pytest.mark.parametrize("lobe", ["phong", "blinn"])
@pytest.mark.parametrize("exponent", [1.0, 10.0, 100.0])
def test_normalised_lobe_conserves_energy(lobe, exponent):
    bsdf = phong(lobe=lobe, exponent=exponent, diffuse_reflectance=0.0, specular_reflectance=1.0)
    mc, err = albedo_monte_carlo(bsdf, ANGLES)
    quad = albedo_quadrature(bsdf, ANGLES)
    print(f"{lobe} n={exponent}: max albedo MC {mc.max():.4f} quad {quad.max():.4f}")
    # Two independent estimates agree (MC error plus a small quadrature error for narrow lobes).
    assert np.all(np.abs(mc - quad) < 5 * err + 2e-3), (mc, quad)
    assert np.all(mc <= 1.0 + 5 * err)
    assert np.all(quad <= 1.0 + 2e-3)
    # At normal incidence the normalisation is exact for the Phong lobe: albedo = k_s (minus
    # what falls below the horizon, which is nothing at theta = 0 for n >= 1).
    if lobe == "phong":
        assert abs(quad[0] - 1.0) < 2e-3


def test_normalised_mixture_at_most_one():
    bsdf = phong(exponent=5.0, diffuse_reflectance=0.6, specular_reflectance=0.4)
    mc, err = albedo_monte_carlo(bsdf, ANGLES)
    assert np.all(mc <= 1.0 + 5 * err)
    assert abs(mc[0] - 1.0) < 5 * err[0] + 1e-3  # k_d + k_s = 1, nothing lost at normal incidence


@pytest.mark.slow
def test_raw_lecture_lobe_is_not_energy_conserving():
    """The lecture's k_s (V.R)^n used literally as a BRDF: albedo 2 pi k_s/(n+2) at normal incidence."""
    ks = 1.0
    low = phong(normalized=False, exponent=1.0, diffuse_reflectance=0.0, specular_reflectance=ks)
    high = phong(normalized=False, exponent=200.0, diffuse_reflectance=0.0, specular_reflectance=ks)
    low_mc, low_err = albedo_monte_carlo(low, ANGLES)
    high_quad = albedo_quadrature(high, ANGLES, res=512)
    print(f"raw lobe n=1: albedo {low_mc.max():.3f} (max);  n=200: albedo {high_quad.max():.4f} (max)")
    # Gains energy for low n: 2 pi / 3 = 2.09 at normal incidence.
    assert low_mc[0] == pytest.approx(2 * math.pi / 3, abs=5 * low_err[0] + 1e-3)
    assert low_mc.max() > 1.5
    # Loses it for high n: 2 pi / 202 = 0.031.
    assert high_quad[0] == pytest.approx(2 * math.pi / 202, rel=2e-2)
    assert high_quad.max() < 0.05


def test_energy_conservation_is_per_channel_as_in_mitsuba_06():
    """Mitsuba 0.6 scales when some channel has k_d + k_s > 1, not when max(k_d) + max(k_s) > 1."""
    rgb = lambda *v: {"type": "rgb", "value": list(v)}  # noqa: E731
    kept = phong(diffuse_reflectance=rgb(0.9, 0.1, 0.1), specular_reflectance=rgb(0.1, 0.9, 0.1), exponent=1.0)
    wi, wo = mi.Vector3f(0, 0, 1), mi.Vector3f(0.6, 0, 0.8)
    expected = (np.array([0.9, 0.1, 0.1]) / math.pi + np.array([0.1, 0.9, 0.1]) * 3 / (2 * math.pi) * 0.8) * 0.8
    assert np.allclose(np.array(kept.eval(mi.BSDFContext(), interaction(wi), wo)).ravel(), expected, rtol=1e-5)
    scaled = phong(diffuse_reflectance=rgb(0.9, 0.1, 0.1), specular_reflectance=rgb(0.3, 0.9, 0.1), exponent=1.0)
    expected_scaled = (np.array([0.9, 0.1, 0.1]) / math.pi + np.array([0.3, 0.9, 0.1]) * 3 / (2 * math.pi) * 0.8) * 0.8
    assert np.allclose(np.array(scaled.eval(mi.BSDFContext(), interaction(wi), wo)).ravel(),
                       expected_scaled * 0.99 / 1.2, rtol=1e-5)


def test_energy_conservation_scales_parameters():
    bsdf = phong(diffuse_reflectance=0.8, specular_reflectance=0.6, exponent=10.0)
    wi = mi.Vector3f(0, 0, 1)
    value = bsdf.eval(mi.BSDFContext(), interaction(wi), mi.Vector3f(0.6, 0, 0.8))
    scale = 0.99 / 1.4
    expected = scale * (0.8 / math.pi + 0.6 * 12 / (2 * math.pi) * 0.8 ** 10) * 0.8
    assert dr.allclose(value, expected, rtol=1e-5)
    unscaled = phong(diffuse_reflectance=0.8, specular_reflectance=0.6, exponent=10.0,
                     ensure_energy_conservation=False)
    value = unscaled.eval(mi.BSDFContext(), interaction(wi), mi.Vector3f(0.6, 0, 0.8))
    assert dr.allclose(value, expected / scale, rtol=1e-5)


# --------------------------------------------------------------------------------------
# Renders: white furnace, equivalence with `diffuse`
# --------------------------------------------------------------------------------------

def sphere_scene(bsdf, emitter, spp=64, res=32, integrator="path"):
    return mi.load_dict({
        "type": "scene",
        "integrator": {"type": integrator, "max_depth": 64} if integrator == "path" else {"type": integrator},
        "sensor": {"type": "perspective", "fov": 30,
                   "to_world": mi.ScalarTransform4f().look_at(origin=[0, 0, 5], target=[0, 0, 0], up=[0, 1, 0]),
                   "film": {"type": "hdrfilm", "width": res, "height": res, "rfilter": {"type": "box"}},
                   "sampler": {"type": "independent", "sample_count": spp}},
        "sphere": {"type": "sphere", "bsdf": bsdf},
        "light": emitter,
    })


def test_white_furnace():
    scene = sphere_scene({"type": "phong", "diffuse_reflectance": 1.0, "specular_reflectance": 0.0},
                         {"type": "constant", "radiance": 1.0}, spp=256)
    img = np.array(mi.render(scene, seed=1))
    # Every pixel, sphere or background, is 1 up to Monte Carlo noise of the (diffuse) path.
    assert abs(img.mean() - 1.0) < 5e-3
    assert np.abs(img - 1.0).max() < 0.15
    assert np.all(np.isfinite(img))


def _furnace_sphere_prediction(res, k_d, k_s, exponent, sub=8, fov_deg=30.0, distance=5.0):
    """Expected pixels of :func:`sphere_scene` (unit sphere, ``phong`` mirror lobe, normalised)
    under a white constant environment of radiance 1, with a box pixel filter.

    A convex sphere sees only the environment, so each view reflects its directional albedo:
    ``k_d + k_s a(N.V)``, ``a`` the normalised lobe's albedo (:func:`model.specular_albedo`,
    1 head-on, less towards the silhouette, where the lobe dips under the horizon); the
    background is 1. Each pixel is the mean over ``sub`` x ``sub`` rays across its footprint,
    intersected with the sphere in closed form. Returns ``(prediction, coverage)`` of shape
    ``(res, res)``, coverage the fraction of a pixel's rays that hit the sphere.
    """
    tan_half = math.tan(math.radians(fov_deg / 2))
    u = ((np.arange(res * sub) + 0.5) / (res * sub) * 2.0 - 1.0) * tan_half
    y, x = np.meshgrid(u, u, indexing="ij")
    d = np.stack([x, y, np.ones_like(x)], axis=-1)
    d /= np.linalg.norm(d, axis=-1, keepdims=True)  # camera at 0 looking along +z at the sphere
    b = distance * d[..., 2]
    disc = b * b - (distance * distance - 1.0)
    hit = disc > 0.0
    t = b - np.sqrt(np.clip(disc, 0.0, None))
    normal = t[..., None] * d - np.array([0.0, 0.0, distance])
    cos_view = np.clip(-np.sum(d * normal, axis=-1), 0.0, 1.0)
    nodes = np.linspace(0.0, 1.0, 257)
    albedo = np.array(model.specular_albedo("phong", mi.Float(nodes), exponent), dtype=np.float64)
    value = np.where(hit, k_d + k_s * np.interp(cos_view, nodes, albedo), 1.0)
    per_pixel = lambda a: a.reshape(res, sub, res, sub).mean(axis=(1, 3))  # noqa: E731
    return per_pixel(value), per_pixel(hit.astype(np.float64))


def test_white_furnace_with_specular_lobe():
    """k_d + k_s = 1 under a white environment: every pixel is k_d + k_s a(N.V) (see
    :func:`_furnace_sphere_prediction`): 1 head-on, about 0.81 nine pixels from the centre,
    never above 1. The noise sigma of one pixel is measured from two renders' difference."""
    res, k_d, k_s, n_exp = 33, 0.4, 0.6, 20.0
    scene = sphere_scene({"type": "phong", "diffuse_reflectance": k_d, "specular_reflectance": k_s,
                          "exponent": n_exp}, {"type": "constant", "radiance": 1.0}, spp=512, res=res)
    img = np.array(mi.render(scene, seed=3))[..., 0]
    other = np.array(mi.render(scene, seed=4))[..., 0]
    assert np.all(np.isfinite(img))
    predicted, coverage = _furnace_sphere_prediction(res, k_d, k_s, n_exp)
    full = coverage == 1.0
    sigma = np.std((img - other)[full]) / math.sqrt(2.0)
    assert 0.0 < sigma < 0.03
    # Every fully covered pixel within 5 sigma (449 pixels: a Gaussian exceeds that with
    # probability 3e-4), and their mean within 5 sigma / sqrt(449) plus the albedo table's 1e-3.
    assert np.all(np.abs(img - predicted)[full] < 5.0 * sigma)
    assert abs(np.mean((img - predicted)[full])) < 5.0 * sigma / math.sqrt(full.sum()) + 1e-3
    # The rim: four pixels nine from the centre, where the lobe has lost ~30 % of its energy
    # under the horizon; predicted and measured darker than the centre by many sigma.
    centre = (slice(res // 2 - 1, res // 2 + 2),) * 2
    rim = ([res // 2, res // 2, res // 2 - 9, res // 2 + 9], [res // 2 - 9, res // 2 + 9, res // 2, res // 2])
    assert predicted[centre].mean() == pytest.approx(1.0, abs=5e-3)
    assert predicted[centre].mean() - predicted[rim].mean() > 10.0 * sigma
    assert abs(img[rim].mean() - predicted[rim].mean()) < 5.0 * sigma / 2.0 + 1e-3
    assert abs(img[centre].mean() - predicted[centre].mean()) < 5.0 * sigma / 3.0 + 1e-3
    assert img.max() < 1.0 + 5.0 * sigma  # energy conservation, pixel by pixel


def _render_pair(bsdf_a, bsdf_b, spp=256):
    emitter = {"type": "point", "position": [2, 2, 4], "intensity": 60.0}
    a = np.array(mi.render(sphere_scene(bsdf_a, emitter, spp=spp, integrator="direct"), seed=2))
    b = np.array(mi.render(sphere_scene(bsdf_b, emitter, spp=spp, integrator="direct"), seed=2))
    return a, b


def test_equivalent_to_diffuse_without_specular():
    a, b = _render_pair({"type": "phong", "diffuse_reflectance": {"type": "rgb", "value": [0.7, 0.4, 0.2]},
                         "specular_reflectance": 0.0},
                        {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.7, 0.4, 0.2]}})
    assert a.mean() > 0.05
    assert np.abs(a - b).mean() < 1e-3 * max(b.mean(), 1e-3) + 1e-4
    assert np.abs(a - b).max() < 0.02 * b.max()


def test_blinn_exponent_zero_is_lambertian():
    """(n+2)(n+4)/(8 pi (2^(-n/2)+n)) = 1/pi at n = 0: k_s (N.H)^0 normalised is k_s/pi."""
    assert model.blinn_normalization(0.0) == pytest.approx(1 / math.pi)
    a, b = _render_pair({"type": "phong", "lobe": "blinn", "exponent": 0.0,
                         "diffuse_reflectance": 0.0, "specular_reflectance": 0.6},
                        {"type": "diffuse", "reflectance": 0.6})
    assert a.mean() > 0.05
    assert np.abs(a - b).max() < 1e-4 + 1e-5 * b.max()


# --------------------------------------------------------------------------------------
# Parameters: loading, XML, traverse, update, gradients
# --------------------------------------------------------------------------------------

def test_loads_from_xml_with_textures():
    bsdf = mi.load_string("""
        <bsdf version="3.0.0" type="phong">
            <rgb name="diffuse_reflectance" value="0.2, 0.3, 0.4"/>
            <texture type="checkerboard" name="specular_reflectance">
                <rgb name="color0" value="0.1"/><rgb name="color1" value="0.3"/>
            </texture>
            <float name="exponent" value="12"/>
            <string name="lobe" value="blinn"/>
        </bsdf>""")
    params = mi.traverse(bsdf)
    assert "diffuse_reflectance.value" in params
    assert "exponent.value" in params
    assert any(k.startswith("specular_reflectance.") for k in params.keys())


@pytest.mark.parametrize("bad,needle", [
    ({"exponent": -1.0}, "exponent"),
    ({"exponent": float("nan")}, "exponent"),
    ({"lobe": "cook-torrance"}, "lobe"),
    ({"diffuse_reflectance": float("nan")}, "diffuse_reflectance"),
    ({"specular_reflectance": -0.5}, "specular_reflectance"),
    ({"shininess": 3.0}, "shininess"),
])
def test_bad_parameters_fail_at_load(bad, needle):
    with pytest.raises(Exception) as info:
        phong(**bad)
    message = str(info.value)
    assert needle in message
    value = next(iter(bad.values()))
    if isinstance(value, (int, float)) and not math.isnan(value):
        assert str(value) in message


def test_params_update_changes_rendering():
    scene = sphere_scene({"type": "phong", "diffuse_reflectance": 0.5, "specular_reflectance": 0.0},
                         {"type": "point", "position": [2, 2, 4], "intensity": 20.0}, spp=16, integrator="direct")
    before = np.array(mi.render(scene, seed=0)).mean()
    params = mi.traverse(scene)
    params["sphere.bsdf.diffuse_reflectance.value"] = 0.25
    params.update()
    after = np.array(mi.render(scene, seed=0)).mean()
    assert after == pytest.approx(before / 2, rel=1e-3)


@pytest.mark.parametrize("key,value,eps", [
    ("diffuse_reflectance.value", 0.4, 0.02),
    ("specular_reflectance.value", 0.3, 0.02),
    ("exponent.value", 20.0, 1.0),
])
def test_gradient_matches_finite_differences(key, value, eps):
    bsdf = {"type": "phong", "diffuse_reflectance": 0.4, "specular_reflectance": 0.3, "exponent": 20.0}
    scene = mi.load_dict({
        "type": "scene",
        "integrator": {"type": "prb", "max_depth": 2},
        "sensor": {"type": "perspective", "fov": 30,
                   "to_world": mi.ScalarTransform4f().look_at(origin=[0, 0, 5], target=[0, 0, 0], up=[0, 1, 0]),
                   "film": {"type": "hdrfilm", "width": 32, "height": 32, "rfilter": {"type": "box"}},
                   "sampler": {"type": "independent", "sample_count": 16}},
        "sphere": {"type": "sphere", "bsdf": bsdf},
        "light": {"type": "point", "position": [1, 1, 4], "intensity": 20.0},
    })
    params = mi.traverse(scene)
    full_key = f"sphere.bsdf.{key}"

    def mean_image(v):
        params[full_key] = v
        params.update()
        return float(np.array(mi.render(scene, params, seed=7)).mean())

    fd = (mean_image(value + eps) - mean_image(value - eps)) / (2 * eps)
    params[full_key] = mi.Float(value)
    dr.enable_grad(params[full_key])
    params.update()
    # Mitsuba computes the gradient with the samples of `seed_grad` (decorrelated from the
    # primal's): the finite differences above used that seed, so both see the same estimate.
    img = mi.render(scene, params, seed=3, seed_grad=7)
    dr.backward(dr.mean(img, axis=None))
    grad = float(np.array(dr.grad(params[full_key])).sum())
    print(f"{key}: AD {grad:.6g}  FD {fd:.6g}")
    # The image must really depend on the parameter (relative sensitivity above 0.1%).
    assert abs(fd) * value > 1e-3 * mean_image(value)
    assert grad == pytest.approx(fd, rel=0.05)


# --------------------------------------------------------------------------------------
# Other variants
# --------------------------------------------------------------------------------------

def _variant_sphere(variant):
    """Render the small point-lit sphere in ``variant`` (scalar: 8x8 px, 4 spp; Python runs per ray)."""
    scalar = variant.startswith("scalar")
    scene = sphere_scene({"type": "phong", "diffuse_reflectance": 0.5, "specular_reflectance": 0.3, "exponent": 20.0},
                         {"type": "point", "position": [2, 2, 4], "intensity": 20.0},
                         spp=4 if scalar else 16, res=8 if scalar else 24, integrator="direct")
    return np.array(mi.render(scene, seed=0))


def _eval_at_normal_incidence():
    """``eval`` of the default-parameter ``phong`` (k_d 0.5, k_s 0.2, n 10) with wi = wo = N."""
    bsdf = mi.load_dict({"type": "phong", "exponent": 10.0})
    si = mi.SurfaceInteraction3f()
    si.wi = mi.Vector3f(0, 0, 1)
    if mi.is_spectral:
        si.wavelengths = mi.UnpolarizedSpectrum(550.0)
    return np.array(bsdf.eval(mi.BSDFContext(), si, mi.Vector3f(0, 0, 1)))


#: k_d / pi + k_s (n+2)/(2 pi) at wi = wo = N (cos theta_o = 1), for :func:`_eval_at_normal_incidence`.
NORMAL_INCIDENCE_VALUE = 0.5 / math.pi + 0.2 * 12 / (2 * math.pi)


@pytest.mark.parametrize("variant", ["scalar_rgb", "llvm_ad_mono", "llvm_ad_spectral"])
def test_other_variants_render(variant):
    import phongvsphys
    try:
        phongvsphys.set_variant(variant)
        img = _variant_sphere(variant)
        assert np.all(np.isfinite(img)) and img.mean() > 0.01
        assert _eval_at_normal_incidence().ravel()[0] == pytest.approx(NORMAL_INCIDENCE_VALUE, rel=1e-5)
    finally:
        phongvsphys.set_variant("llvm_ad_rgb")


#: The polarized variants this Mitsuba build has (3.9.1's pip wheels have no llvm_ad_rgb_polarized).
POLARIZED_VARIANTS = [v for v in ("llvm_ad_rgb_polarized", "llvm_ad_mono_polarized", "llvm_ad_spectral_polarized")
                      if v in mi.variants()]


def test_a_polarized_variant_is_installed():
    assert POLARIZED_VARIANTS, mi.variants()


@pytest.mark.parametrize("variant", POLARIZED_VARIANTS)
def test_polarized_variants_render_as_their_unpolarized_twin(variant):
    """The plugin is a depolarizer: its Mueller matrix is diag(f cos, 0, 0, 0), so with an
    unpolarized light the intensity (Stokes I) image equals the unpolarized variant's, sample
    for sample (same seed, same random numbers)."""
    import phongvsphys
    twin = variant.replace("_polarized", "")
    try:
        phongvsphys.set_variant(twin)
        expected = _variant_sphere(twin)
        phongvsphys.set_variant(variant)
        img = _variant_sphere(variant)
        mueller = _eval_at_normal_incidence()  # (4, 4, channels, 1)
    finally:
        phongvsphys.set_variant("llvm_ad_rgb")
    assert img.shape == expected.shape and expected.mean() > 0.01
    np.testing.assert_allclose(img, expected, rtol=1e-5, atol=1e-7)
    assert mueller.shape[:2] == (4, 4)
    np.testing.assert_allclose(mueller[0, 0], NORMAL_INCIDENCE_VALUE, rtol=1e-5)
    others = mueller.reshape(16, -1)[1:]
    assert np.all(others == 0.0)


def test_new_parameter_values_reuse_the_compiled_kernel():
    """An optimiser changes k_d / k_s / n every step: that must not compile a new kernel."""
    scene = sphere_scene({"type": "phong", "diffuse_reflectance": 0.5, "specular_reflectance": 0.2},
                         {"type": "point", "position": [2, 2, 4], "intensity": 20.0}, spp=4, res=16,
                         integrator="direct")
    params = mi.traverse(scene)
    dr.eval(mi.render(scene, seed=0))
    dr.set_flag(dr.JitFlag.KernelHistory, True)
    try:
        for kd, ks, n in ((0.3, 0.4, 12.0), (0.6, 0.1, 80.0)):
            dr.kernel_history()  # clears it
            params["sphere.bsdf.diffuse_reflectance.value"] = kd
            params["sphere.bsdf.specular_reflectance.value"] = ks
            params["sphere.bsdf.exponent.value"] = n
            params.update()
            dr.eval(mi.render(scene, seed=0))
            jit = [k for k in dr.kernel_history() if k["type"] == dr.KernelType.JIT]
            assert jit and all(k["cache_hit"] for k in jit), jit
    finally:
        dr.set_flag(dr.JitFlag.KernelHistory, False)


def test_lobe_is_chosen_by_luminance_of_the_reflectances():
    """Mitsuba 0.6: P(specular lobe) = lum(k_s) / (lum(k_d) + lum(k_s)), Rec. 709 luminance."""
    kd, ks = [0.6, 0.1, 0.1], [0.1, 0.1, 0.5]
    bsdf = phong(diffuse_reflectance={"type": "rgb", "value": kd},
                 specular_reflectance={"type": "rgb", "value": ks}, exponent=10.0)
    lum = lambda c: 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]  # noqa: E731
    expected = lum(ks) / (lum(kd) + lum(ks))
    n = 200_000
    rng = mi.PCG32(size=n, initstate=9)
    si = interaction(mi.Vector3f(*[dr.full(mi.Float, c, n) for c in local_dir(20)]))
    bs, _ = bsdf.sample(mi.BSDFContext(), si, rng.next_float32(), mi.Point2f(rng.next_float32(), rng.next_float32()))
    fraction = float(dr.count(bs.sampled_component == 0)[0]) / n
    assert fraction == pytest.approx(expected, abs=4 * math.sqrt(expected * (1 - expected) / n))
    assert abs(expected - (sum(ks) / (sum(kd) + sum(ks)))) > 0.05  # differs from a plain channel mean


# --------------------------------------------------------------------------------------
# Hostile parameters (issue 10): booleans, negative texels, extreme exponents
# --------------------------------------------------------------------------------------

def _mirror_value(bsdf, theta_deg=30.0):
    """eval at the mirror direction of a 30-degree incidence (channel 0)."""
    value = bsdf.eval(mi.BSDFContext(), interaction(mi.Vector3f(*local_dir(theta_deg))),
                      mi.Vector3f(*local_dir(theta_deg, 180)))
    return float(np.array(value).ravel()[0])


@pytest.mark.parametrize("spelling,expected", [("false", False), ("FALSE", False), ("False", False), (False, False),
                                               ("true", True), ("TRUE", True), ("True", True), (True, True)])
def test_boolean_parameters_take_mitsubas_spellings(spelling, expected):
    """Issue 10 item 17a: 'false' was taken as true (bool('false')). At the mirror direction
    the lobe is (n+2)/(2 pi) k_s cos(theta_o) normalised, k_s cos(theta_o) raw; and k_d + k_s =
    1.4 is scaled by 0.99/1.4 only with ensure_energy_conservation on."""
    k_s, n_exp, cos_o = 0.6, 10.0, math.cos(math.radians(30.0))
    bsdf = phong(normalized=spelling, diffuse_reflectance=0.0, specular_reflectance=k_s, exponent=n_exp)
    assert bsdf.phong_parameters().normalized is expected
    lobe = (n_exp + 2) / (2 * math.pi) if expected else 1.0
    assert _mirror_value(bsdf) == pytest.approx(k_s * lobe * cos_o, rel=1e-5)
    energy = phong(ensure_energy_conservation=spelling, diffuse_reflectance=0.8, specular_reflectance=k_s)
    assert energy.phong_parameters().ensure_energy_conservation is expected
    assert energy.phong_parameters().energy_scale == pytest.approx(0.99 / 1.4 if expected else 1.0, rel=1e-6)


def test_boolean_parameters_from_xml():
    for element in ('<boolean name="normalized" value="false"/>', '<string name="normalized" value="False"/>'):
        bsdf = mi.load_string(f'<bsdf version="3.0.0" type="phong">{element}</bsdf>')
        assert bsdf.phong_parameters().normalized is False, element


@pytest.mark.parametrize("name", ["normalized", "ensure_energy_conservation"])
@pytest.mark.parametrize("value", ["yes", "0", "", "off", 1, 0.0])
def test_other_boolean_spellings_are_refused(name, value):
    with pytest.raises(Exception) as info:
        phong(**{name: value})
    message = str(info.value).splitlines()[-1]
    assert f"phong: parameter '{name}' must be a boolean (true or false), got {value!r}" in message


def _bitmap(texels, channels=1):
    """A raw (linear) 2x2 bitmap texture built in memory from 4 texel values."""
    data = np.repeat(np.asarray(texels, dtype=np.float32).reshape(2, 2, 1), channels, axis=2)
    return {"type": "bitmap", "bitmap": mi.Bitmap(data), "raw": True, "filter_type": "nearest"}


@pytest.mark.parametrize("name,texels", [("exponent", [-100.0, 50.0, 50.0, 50.0]),
                                         ("specular_reflectance", [-0.5, 0.2, 0.2, 0.2]),
                                         ("diffuse_reflectance", [0.3, -0.1, 0.3, 0.3]),
                                         ("ambient_reflectance", [0.3, 0.3, 0.3, -0.2]),
                                         ("specular_reflectance", [0.2, float("nan"), 0.2, 0.2])])
def test_negative_texels_are_refused_at_load(name, texels):
    """Issue 10 item 10: a mean of 12.5 hid the texel -100, and eval returned -532. The
    minimum over the texels is checked now, for bitmaps whose mean is positive too."""
    with pytest.raises(Exception) as info:
        phong(**{name: _bitmap(texels, channels=1 if name == "exponent" else 3)})
    message = str(info.value).splitlines()[-1]
    assert f"phong: parameter '{name}' must be finite and >= 0 everywhere" in message
    bad = min(texels) if not any(math.isnan(t) for t in texels) else float("nan")
    assert f"minimum {bad!r}" in message


def test_textured_parameters_with_valid_texels_load_and_stay_non_negative():
    bsdf = phong(exponent=_bitmap([0.0, 5.0, 50.0, 500.0]), specular_reflectance=_bitmap([0.0, 0.1, 0.2, 0.3], 3),
                 diffuse_reflectance=_bitmap([0.5, 0.0, 0.2, 0.4], 3))
    n = 20_000
    si = interaction(random_directions(n, seed=41, lower=True))
    rng = mi.PCG32(size=n, initstate=42)
    si.uv = mi.Point2f(rng.next_float32(), rng.next_float32())
    value, pdf = bsdf.eval_pdf(mi.BSDFContext(), si, random_directions(n, seed=43, lower=True))
    assert dr.all(value >= 0.0, axis=None) and dr.all(pdf >= 0.0) and dr.all(dr.isfinite(pdf))
    assert dr.max(value, axis=None)[0] > 0.0
    params = bsdf.phong_parameters()
    assert params.exponent is None and params.specular_rgb is None and params.diffuse_rgb is None


def test_energy_conservation_of_textures_uses_their_brightest_texel():
    """Mitsuba 0.6 bounds max(k_d + k_s) by max(k_d) + max(k_s) for textures. A specular
    bitmap [0.9, 0.1, 0.1, 0.1] (mean 0.3) with k_d = 0.5 peaks at 1.4 > 1: scaled by 0.99/1.4
    (the mean, 0.8, would hide it). [0.45, 0.1, 0.1, 0.1] peaks at 0.95: not scaled."""
    bright = phong(diffuse_reflectance=0.5, specular_reflectance=_bitmap([0.9, 0.1, 0.1, 0.1], 3))
    assert bright.phong_parameters().energy_scale == pytest.approx(0.99 / 1.4, rel=1e-6)
    dim = phong(diffuse_reflectance=0.5, specular_reflectance=_bitmap([0.45, 0.1, 0.1, 0.1], 3))
    assert dim.phong_parameters().energy_scale == 1.0
    # The diffuse texel under the mirror direction at uv = (0.25, 0.25) (nearest filter: texel
    # [0, 0]) is scaled with it: k_d/pi cos(theta_o) * 0.99/1.4, the specular lobe masked off.
    ctx = mi.BSDFContext()
    ctx.component = 1
    si = interaction(mi.Vector3f(*local_dir(30)))
    si.uv = mi.Point2f(0.25, 0.25)
    value = bright.eval(ctx, si, mi.Vector3f(*local_dir(30, 180)))
    expected = 0.5 / math.pi * math.cos(math.radians(30)) * 0.99 / 1.4
    assert np.allclose(np.array(value).ravel(), expected, rtol=1e-5)


def _negative_texture_class():
    """A texture class (for the active variant: ``mi.Texture`` differs per variant) that returns
    -1 everywhere, claims a mean of 0.5 and traverses no parameter: one whose texels cannot
    be checked, as a user's own Python texture may be."""

    class NegativeTexture(mi.Texture):
        def __init__(self, props):
            mi.Texture.__init__(self, props)

        def eval(self, si, active=True):
            return mi.Color3f(-1.0)

        def eval_1(self, si, active=True):
            return mi.Float(-1.0)

        def mean(self):
            return 0.5

        def is_spatially_varying(self):
            return True

    return NegativeTexture


def _warning_capture():
    """A Mitsuba log appender (for the active variant) that keeps the text of each warning."""

    class WarningCapture(mi.Appender):
        def __init__(self):
            mi.Appender.__init__(self)
            self.warnings = []

        def append(self, level, text):
            if level == mi.LogLevel.Warn:
                self.warnings.append(text)

        def log_progress(self, progress, name, formatted, eta, ptr=None):
            pass

    return WarningCapture()


def test_uncheckable_textures_are_clamped_at_zero_with_one_warning():
    """Where Mitsuba exposes no texels, eval clamps k_s and n at 0 and warns once per
    parameter: k_s = 0 leaves the diffuse k_d/pi cos, n = 0 the pdf's lobe part (1/(2 pi))."""
    negative = _negative_texture_class()
    mi.register_texture("negative_for_test", lambda props: negative(props))
    capture = _warning_capture()
    mi.logger().add_appender(capture)
    try:
        bsdf = phong(specular_reflectance={"type": "negative_for_test"}, exponent={"type": "negative_for_test"},
                     diffuse_reflectance=0.5)
        bsdf.parameters_changed([])  # a second validation warns no more
    finally:
        mi.logger().remove_appender(capture)
    unchecked = [w for w in capture.warnings if "cannot check the texels" in w]
    assert len(unchecked) == 2, capture.warnings
    assert any("'specular_reflectance'" in w for w in unchecked) and any("'exponent'" in w for w in unchecked)
    wi, wo = mi.Vector3f(*local_dir(20)), mi.Vector3f(*local_dir(20, 180))
    value, pdf = bsdf.eval_pdf(mi.BSDFContext(), interaction(wi), wo)
    cos_o = math.cos(math.radians(20))
    assert np.allclose(np.array(value).ravel(), 0.5 / math.pi * cos_o, rtol=1e-5)
    w_s = bsdf.phong_parameters().specular_sampling_weight  # lum(0.5) / (lum(0.5) + mean 0.5)
    assert w_s == pytest.approx(0.5)
    assert float(np.array(pdf)[0]) == pytest.approx(w_s / (2 * math.pi) + (1 - w_s) * cos_o / math.pi, rel=1e-5)


@pytest.mark.parametrize("lobe", ["phong", "blinn"])
def test_extreme_exponents_give_finite_non_negative_values(lobe):
    """Issue 10 item 9: n = 1e20 passed validation and eval was NaN everywhere (Blinn: inf
    times 0). For every n in {0, 1, 1e3, 1e6, 1e20, 3e38}: eval, pdf and sample weights
    finite and >= 0 (pdfs too, up to n = 1e20), and away from the mirror direction the lobe
    of a huge n is 0, leaving k_d/pi cos."""
    n = 20_000
    wi = random_directions(n, seed=51)
    wo = random_directions(n, seed=52)
    rng = mi.PCG32(size=n, initstate=53)
    for exponent in (0.0, 1.0, 1e3, 1e6, 1e20, 3e38):
        bsdf = phong(lobe=lobe, exponent=exponent, diffuse_reflectance=0.3, specular_reflectance=0.5)
        ctx, si = mi.BSDFContext(), interaction(wi)
        value, pdf = bsdf.eval_pdf(ctx, si, wo)
        bs, weight = bsdf.sample(ctx, si, rng.next_float32(), mi.Point2f(rng.next_float32(), rng.next_float32()))
        for array in (value, weight):
            assert dr.all(dr.isfinite(array), axis=None) and dr.all(array >= 0.0, axis=None), (exponent, array)
        # A density may exceed float32 (Blinn: (n+1)/(2 pi) / (4 V.H) > 3.4e38 once n > 1e37
        # V.H): +inf then, never NaN nor negative; Mitsuba's MIS takes a non-finite weight as 0.
        for array in (pdf, bs.pdf):
            assert not dr.any(dr.isnan(array)) and dr.all(array >= 0.0), (exponent, array)
            if lobe == "phong" or exponent <= 1e20:
                assert dr.all(dr.isfinite(array)), (exponent, array)
        if exponent >= 1e6:  # cos^n < 1e-30 wherever the lobe cosine is below 0.9999
            off_lobe = model.lobe(lobe).cosine(mi.Vector3f(0, 0, 1), wo, wi) < 0.9999
            diffuse_only = 0.3 / math.pi * dr.maximum(wo.z, 0.0) * (wi.z > 0)
            assert dr.count(off_lobe) > 0.99 * n
            assert dr.allclose(dr.select(off_lobe, value, 0.0), dr.select(off_lobe, diffuse_only, 0.0),
                               rtol=1e-5, atol=1e-7), exponent


def test_phong_parameters_reads_back_what_was_loaded():
    rgb = lambda *v: {"type": "rgb", "value": list(v)}  # noqa: E731
    bsdf = phong(diffuse_reflectance=rgb(0.6, 0.1, 0.1), specular_reflectance=rgb(0.1, 0.1, 0.5),
                 ambient_reflectance=rgb(0.05, 0.1, 0.2), exponent=12.5, lobe="blinn")
    params = bsdf.phong_parameters()
    np.testing.assert_allclose(params.diffuse_rgb, (0.6, 0.1, 0.1), rtol=1e-6)
    np.testing.assert_allclose(params.specular_rgb, (0.1, 0.1, 0.5), rtol=1e-6)
    np.testing.assert_allclose(params.ambient_rgb, (0.05, 0.1, 0.2), rtol=1e-6)
    assert params.exponent == 12.5 and params.lobe == "blinn" and params.ambient_given
    assert params.normalized and params.ensure_energy_conservation and params.energy_scale == 1.0
    lum = lambda c: 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]  # noqa: E731  Rec. 709
    assert params.specular_sampling_weight == pytest.approx(lum((0.1, 0.1, 0.5)) / (lum((0.6, 0.1, 0.1))
                                                                                   + lum((0.1, 0.1, 0.5))), rel=1e-6)
    assert params.diffuse_reflectance is bsdf.m_diffuse or params.diffuse_reflectance.is_spatially_varying() is False
    with pytest.raises(Exception):  # frozen
        params.exponent = 3.0
    # Without an ambient_reflectance, the ambient texture is the diffuse one.
    default = phong(diffuse_reflectance=0.3, specular_reflectance=0.9, exponent=4.0).phong_parameters()
    assert not default.ambient_given and default.ambient_rgb == default.diffuse_rgb
    assert default.energy_scale == pytest.approx(0.99 / 1.2, rel=1e-6)  # k_d + k_s = 1.2 > 1
    # Through a scene too (the object the scene holds is the Python one).
    scene = mi.load_dict({"type": "scene", "s": {"type": "sphere", "bsdf": {"type": "phong", "lobe": "blinn"}}})
    assert scene.shapes()[0].bsdf().phong_parameters().lobe == "blinn"
    # The lobe name survives in to_string (read by mapping.py until it uses this accessor).
    assert "lobe=blinn" in str(bsdf)


def test_gradient_reaches_a_reflectance_channel_that_is_exactly_zero():
    """d eval / d k_s is the lobe, whatever k_s is: at k_s = 0 (where a fit's projection puts a
    channel) the gradient must still flow, or the fit never leaves 0 (it did, with a
    max(k, 0) clamp whose derivative at the tie went to the constant)."""
    import drjit as dr
    import mitsuba as mi

    bsdf = mi.load_dict({"type": "phong", "exponent": 10.0, "ensure_energy_conservation": False,
                         "diffuse_reflectance": {"type": "rgb", "value": [0.0, 0.3, 0.3]},
                         "specular_reflectance": {"type": "rgb", "value": [0.0, 0.2, 0.2]}})
    params = mi.traverse(bsdf)
    for key in ("diffuse_reflectance.value", "specular_reflectance.value"):
        dr.enable_grad(params[key])
    params.update()
    si = dr.zeros(mi.SurfaceInteraction3f)
    si.wi = mi.Vector3f(0.0, 0.0, 1.0)
    wo = mi.Vector3f(0.0, 0.0, 1.0)
    value = bsdf.eval(mi.BSDFContext(), si, wo)
    dr.backward(value.x)
    # At wi = wo = N: d/dk_d = cos/pi = 1/pi, d/dk_s = (n+2)/(2 pi) (the normalised mirror lobe).
    assert float(dr.grad(params["diffuse_reflectance.value"]).x[0]) == pytest.approx(1 / math.pi, rel=1e-5)
    assert float(dr.grad(params["specular_reflectance.value"]).x[0]) == pytest.approx(12 / (2 * math.pi), rel=1e-5)


def test_the_energy_rescale_is_warned_once_per_process_not_once_per_load(capfd):
    """A tool loads one scene many times (a budget's renderers, convert's fits): each load made
    a new BSDF that warned again, 12 identical lines for one material. Now the warning is
    logged once per process and message; another rescale is still warned."""
    def load(kd):
        return mi.load_dict({"type": "phong", "diffuse_reflectance": {"type": "rgb", "value": kd},
                             "specular_reflectance": {"type": "rgb", "value": 0.5}})

    capfd.readouterr()
    first = [load(0.9123) for _ in range(3)]  # peaks no other test uses: the warnings are the process's
    assert all(b.phong_parameters().energy_scale == pytest.approx(0.99 / 1.4123) for b in first)
    assert capfd.readouterr().out.count("max(k_d + k_s) = 1.412 > 1") == 1
    load(0.9456)
    assert capfd.readouterr().out.count("max(k_d + k_s) = 1.446 > 1") == 1
