"""BRDF-level analysis (phongvsphys.analysis): closed forms and physical checks, small sizes."""

import math

import phongvsphys  # noqa: F401  (first: libLLVM choice)

import drjit as dr
import mitsuba as mi
import numpy as np
import pytest

from phongvsphys import analysis, bsdf_spec
from phongvsphys.errors import UserError


def load(spec):
    return bsdf_spec.load_bsdf(spec)


def raw_phong(n, lobe="phong"):
    """The lecture's raw lobe k_s (V.R)^n as a BRDF: k_s = 1, k_d = 0, not normalised."""
    return load(f"phong:exponent={n},lobe={lobe},diffuse_reflectance=0,specular_reflectance=1,normalized=false")


# ---- directional albedo ------------------------------------------------------------------

def test_diffuse_albedo_is_rho_at_every_angle():
    rho = np.array([0.2, 0.5, 0.8])
    bsdf = load("diffuse:reflectance=0.2/0.5/0.8")
    result = analysis.directional_albedo(bsdf, np.linspace(0, 85, 6), n_samples=256, n_theta=64, n_phi=32)
    # Cosine-weighted sampling of a Lambertian BSDF has weight rho exactly: no MC error.
    np.testing.assert_allclose(result.albedo, np.broadcast_to(rho, result.albedo.shape), rtol=1e-5)
    np.testing.assert_allclose(result.stderr, 0.0, atol=1e-6)
    np.testing.assert_allclose(result.quadrature, np.broadcast_to(rho, result.albedo.shape), rtol=2e-3)


@pytest.mark.parametrize("n", [1.0, 10.0, 50.0])
def test_raw_lobe_albedo_at_normal_incidence_is_two_pi_over_n_plus_two(n):
    # int cos^n(theta) cos(theta) dw = 2 pi / (n + 2): at normal incidence R = N, so V.R = cos(theta_o).
    closed = 2.0 * math.pi / (n + 2.0)
    result = analysis.directional_albedo(raw_phong(n), [0.0], n_samples=20000, n_theta=512, n_phi=16)
    mc, se = result.albedo[0, 0], result.stderr[0, 0]
    assert abs(mc - closed) < 4.0 * se + 1e-6, (mc, se, closed)
    assert result.quadrature[0, 0] == pytest.approx(closed, rel=2e-3)


def test_normalised_phong_albedo_at_normal_incidence_is_ks_and_drops_off_normal():
    bsdf = load("phong:exponent=30,lobe=phong,diffuse_reflectance=0,specular_reflectance=0.7")
    result = analysis.directional_albedo(bsdf, [0.0, 60.0], n_samples=8000, n_theta=256, n_phi=128)
    assert result.quadrature[0, 0] == pytest.approx(0.7, rel=3e-3)
    assert abs(result.albedo[0, 0] - 0.7) < 4 * result.stderr[0, 0] + 1e-6
    # Off normal, part of the lobe around R falls below the horizon: energy is lost.
    assert result.albedo[1, 0] < 0.7 - 10 * result.stderr[1, 0]


def _weight_moments(bsdf, theta_deg, n_samples, seed):
    """Standard deviation and kurtosis ``E[(w - mu)^4] / sigma^4`` of the sample weights of
    ``bsdf`` at incidence ``theta_deg``, per channel, from ``n_samples`` independent samples."""
    sampler = mi.load_dict({"type": "independent"})
    sampler.seed(seed, n_samples)
    wi = analysis.spherical_direction(dr.full(mi.Float, math.radians(theta_deg), n_samples), mi.Float(0.0))
    _, weight = bsdf.sample(mi.BSDFContext(), analysis.local_interaction(wi), sampler.next_1d(), sampler.next_2d())
    centred = analysis.to_numpy_rgb(weight).astype(np.float64)
    centred -= centred.mean(axis=0)
    variance = np.mean(centred ** 2, axis=0)
    return np.sqrt(variance), np.mean(centred ** 4, axis=0) / variance ** 2


def test_mc_error_shrinks_as_one_over_sqrt_n_and_covers_the_quadrature():
    """stderr = s / sqrt(N), s the sample standard deviation of the weights, an estimate of
    their true sigma with relative variance (kappa - 1) / (4 N) (kappa their kurtosis). So
    stderr * sqrt(N) = sigma, and stderr(N1) / stderr(N2) = sqrt(N2 / N1) = 4 for N2 = 16 N1,
    within a relative 5 sqrt((kappa - 1)/4 (1/N1 + 1/N2)). sigma and kappa come from a third,
    independent and larger sample. (This conductor's weights are heavy-tailed, kappa ~ 35:
    at N1 = 2000 the ratio's own spread would be 7 %, so N1 = 32000 here, spread 1.7 %.)"""
    bsdf = load("roughconductor:alpha=0.3,material=Cu")
    n_small, n_large = 32_000, 512_000
    sigma, kappa = _weight_moments(bsdf, 45.0, 1_000_000, seed=3)
    assert np.all(kappa > 1.0) and np.all(sigma > 0.01)
    small = analysis.albedo_monte_carlo(bsdf, [45.0], n_samples=n_small, seed=1)
    large = analysis.albedo_monte_carlo(bsdf, [45.0], n_samples=n_large, seed=2)
    ratio = small[1][0] / large[1][0]
    rtol = 5.0 * np.sqrt((kappa - 1.0) / 4.0 * (1.0 / n_small + 1.0 / n_large))
    assert np.all(rtol < 0.1)
    assert np.all(np.abs(ratio / 4.0 - 1.0) < rtol), (ratio, rtol)
    for (_, stderr), n in ((small, n_small), (large, n_large)):
        spread = 5.0 * np.sqrt((kappa - 1.0) / (4.0 * n) + (kappa - 1.0) / (4.0 * 1_000_000))
        assert np.all(np.abs(stderr[0] * math.sqrt(n) / sigma - 1.0) < spread), (stderr[0] * math.sqrt(n), sigma)
    quad = analysis.albedo_quadrature(bsdf, [45.0], n_theta=256, n_phi=256)
    assert np.all(np.abs(large[0][0] - quad[0]) < 5 * large[1][0] + 2e-3)


# ---- lobes -------------------------------------------------------------------------------

@pytest.mark.parametrize("lobe", ["phong", "blinn"])
def test_lobe_peaks_at_the_mirror_direction(lobe):
    bsdf = load(f"phong:exponent=200,lobe={lobe},diffuse_reflectance=0,specular_reflectance=1")
    result = analysis.in_plane_lobe(bsdf, (0.0, 30.0, 60.0), n_angles=361)
    step = result.theta_o_deg[1] - result.theta_o_deg[0]
    for k, theta_i in enumerate(result.theta_i_deg):
        peak = result.theta_o_deg[np.argmax(result.brdf[k, :, 0])]
        assert abs(peak - theta_i) <= step + 1e-9, (lobe, theta_i, peak)
    # Back-scattering side is dark for a narrow lobe.
    assert result.brdf[2, result.theta_o_deg < -10, 0].max() < 1e-6 * result.brdf[2, :, 0].max()


def test_in_plane_lobe_of_a_lambertian_bsdf_is_its_closed_form():
    """Lambert (1760): ``f = rho / pi`` in every direction above the surface, so in the plane of
    incidence ``f cos(theta_o) = rho cos(theta_o) / pi`` whatever the incidence: both the BRDF
    and its cosine-weighted form against that closed form (not against each other)."""
    result = analysis.in_plane_lobe(load("diffuse:reflectance=0.5"), (0.0, 30.0, 75.0), n_angles=91)
    theta_o = np.radians(result.theta_o_deg)
    above = np.abs(result.theta_o_deg) < 89.9
    np.testing.assert_allclose(result.brdf[:, above], 0.5 / np.pi, rtol=1e-5)
    np.testing.assert_allclose(result.brdf_cos[:, above], (0.5 / np.pi * np.cos(theta_o[above]))[None, :, None]
                               * np.ones((3, 1, 3)), rtol=1e-5, atol=1e-7)


# ---- reciprocity -------------------------------------------------------------------------

@pytest.mark.parametrize("spec", ["diffuse:reflectance=0.5",
                                  "phong:exponent=40,lobe=phong",
                                  "phong:exponent=40,lobe=blinn",
                                  "phong:exponent=5,normalized=false"])
def test_reciprocity_error_of_diffuse_and_phong_is_zero(spec):
    result = analysis.reciprocity_error(load(spec), n_theta=12, n_phi=24)
    assert result.max_error < 1e-4, result.max_error


class _NotReciprocal:
    """A duck-typed BSDF f = (1 + wi.z) / pi that depends on wi only: the check must catch it."""

    def eval(self, ctx, si, wo, active=True):
        value = (1.0 + si.wi.z) / math.pi * dr.maximum(wo.z, 0.0)
        return mi.Color3f(value, value, value)


def test_reciprocity_check_detects_a_non_reciprocal_bsdf():
    result = analysis.reciprocity_error(_NotReciprocal(), theta_i_deg=(10.0, 70.0), n_theta=8, n_phi=8)
    # |(1+cos a) - (1+cos b)| / mean: large where the two polar angles differ.
    assert result.max_error > 0.3


# ---- image slice, lit sphere, intensity curves -------------------------------------------

def test_image_slice_of_diffuse_is_constant_and_blinn_peaks_at_theta_h_zero():
    diffuse = analysis.image_slice(load("diffuse:reflectance=0.6"), 12, 10)
    np.testing.assert_allclose(diffuse.brdf, 0.6 / math.pi, rtol=1e-5)
    blinn = analysis.image_slice(load("phong:exponent=100,lobe=blinn,diffuse_reflectance=0"), 30, 10)
    grey = blinn.brdf[..., 0]
    assert np.all(np.argmax(grey, axis=1) == 0)
    # A Blinn lobe depends on theta_h only: every theta_d row is the same.
    np.testing.assert_allclose(grey, np.broadcast_to(grey[:1], grey.shape), rtol=1e-4, atol=1e-12 * grey.max())


def test_rusinkiewicz_directions_have_the_requested_half_angle():
    th, td = np.radians([10.0, 40.0, 70.0]), np.radians([20.0, 5.0, 60.0])
    wi, wo = analysis.rusinkiewicz_directions(mi.Float(th), mi.Float(td), mi.Float(0.7))
    h = dr.normalize(wi + wo)
    np.testing.assert_allclose(np.degrees(np.arccos(np.asarray(h.z))), np.degrees(th), atol=1e-3)
    np.testing.assert_allclose(np.degrees(np.arccos(np.asarray(dr.dot(wi, h)))), np.degrees(td), atol=1e-3)


def test_lit_diffuse_sphere_follows_lambert_and_reflects_rho_under_the_environment():
    rho, res = 0.4, 24
    sphere = analysis.lit_sphere(load(f"diffuse:reflectance={rho}"), res, light_dir=(0.0, 0.0, 1.0), spp=4)
    coords = (np.arange(res) + 0.5) / res * 2.0 - 1.0
    y, x = np.meshgrid(-coords, coords, indexing="ij")
    inside = x * x + y * y < 1.0
    n_dot_l = np.sqrt(np.clip(1.0 - x * x - y * y, 0.0, 1.0))  # light along the view axis
    np.testing.assert_allclose(sphere.directional[inside][:, 0], rho / math.pi * n_dot_l[inside], rtol=1e-4, atol=1e-6)
    np.testing.assert_allclose(sphere.environment[inside], rho, rtol=1e-5)
    assert np.all(np.isnan(sphere.directional[~inside]))


def test_intensity_curves_are_the_lecture_cosine_powers():
    curves = analysis.intensity_curves((1, 10, 100), n_angles=181)
    expected = np.cos(np.radians(curves.angle_deg))[None, :] ** curves.exponents[:, None]
    np.testing.assert_allclose(curves.raw, np.clip(expected, 0, None), rtol=2e-5, atol=1e-6)  # float32
    np.testing.assert_allclose(curves.normalized, curves.raw * ((curves.exponents[:, None] + 2) / (2 * math.pi)),
                               rtol=1e-5)
    half_widths = [np.ptp(curves.angle_deg[row >= 0.5]) for row in curves.raw]
    assert half_widths[0] > half_widths[1] > half_widths[2]


def test_analyze_bsdf_collects_every_view_at_tiny_sizes():
    result = analysis.analyze_bsdf(load("roughconductor:alpha=0.2,distribution=beckmann"), "beckmann",
                                   analysis.AnalysisSizes.tiny())
    arrays = analysis.analysis_to_arrays(result)
    assert {"lobe.brdf", "albedo.albedo", "reciprocity.relative_error", "slice.brdf", "sphere.environment"} <= set(arrays)
    summary = analysis.analysis_summary(result)
    # A perfect conductor (material none, F = 1) with a narrow Beckmann lobe reflects everything
    # at normal incidence (shadowing-masking costs < 0.1 % there; GGX's long tails lose ~5 %).
    assert summary["albedo_mc"][0][0] == pytest.approx(1.0, abs=0.02)
    assert summary["reciprocity_max_relative_error"] < 1e-3


# ---- the BSDF argument syntax ------------------------------------------------------------

def test_inline_and_xml_specs_load_the_same_bsdf(tmp_path):
    xml = tmp_path / "gold.xml"
    xml.write_text('<scene version="3.0.0"><default name="a" value="0.15"/>'
                   '<bsdf type="diffuse" id="wall"/>'
                   '<shape type="sphere"><bsdf type="roughconductor" id="gold">'
                   '<string name="material" value="Au"/><float name="alpha" value="$a"/></bsdf></shape></scene>')
    inline = load("roughconductor:alpha=0.15,material=Au")
    from_xml = load(f"{xml}#gold")
    assert load(str(xml)).class_name() == "SmoothDiffuse"  # first bsdf of the file
    wi = analysis.spherical_direction(mi.Float([0.3, 0.9]), mi.Float(0.0))
    wo = analysis.spherical_direction(mi.Float([0.35, 0.8]), mi.Float(math.pi))
    np.testing.assert_allclose(analysis.to_numpy_rgb(analysis.eval_cosine(inline, wi, wo)),
                               analysis.to_numpy_rgb(analysis.eval_cosine(from_xml, wi, wo)), rtol=1e-6)


@pytest.mark.parametrize("spec, fragment", [
    ("", "empty"),
    ("velvet:alpha=0.1", "unknown BSDF type 'velvet'"),
    ("diffuse:albedo=0.5", "unknown parameter 'albedo'"),
    ("diffuse:reflectance=red", "'reflectance' must be a number"),
    ("diffuse:reflectance=0.1/0.2", "one number or r/g/b"),
    ("roughconductor:alpha=0", "'alpha' must be > 0"),
    ("roughconductor:material=Unobtainium", "'material' must be one of"),
    ("roughconductor:distribution=phong", "'distribution' must be one of"),
    ("phong:lobe=blinn,lobe=phong", "given twice"),
    ("phong:exponent", "expected KEY=VALUE"),
    ("roughconductor:material=Au,eta=1.5", "not both"),
    ("/nonexistent/file.xml", "no such file"),
])
def test_bad_specs_raise_a_one_line_user_error(spec, fragment):
    with pytest.raises(UserError) as info:
        bsdf_spec.parse_bsdf_spec(spec)
    assert fragment in str(info.value)
    assert "\n" not in str(info.value)


def test_xml_without_the_requested_bsdf_id_is_a_user_error(tmp_path):
    xml = tmp_path / "s.xml"
    xml.write_text('<scene version="3.0.0"><bsdf type="diffuse" id="a"/></scene>')
    with pytest.raises(UserError, match="no <bsdf id='b'>"):
        bsdf_spec.parse_bsdf_spec(f"{xml}#b")
    empty = tmp_path / "e.xml"
    empty.write_text('<scene version="3.0.0"/>')
    with pytest.raises(UserError, match="no <bsdf> element"):
        bsdf_spec.parse_bsdf_spec(str(empty))


def test_an_xml_bsdf_is_read_by_mitsubas_parser_defaults_and_nesting_included(tmp_path):
    """``$name`` references take the file's ``<default>`` values (or those Mitsuba's parser
    gives), a BSDF nested in another is not one of the file's BSDFs, and the chosen BSDF loads
    alone: the reflectance Mitsuba evaluates is the default's value."""
    import drjit as dr
    import mitsuba as mi

    xml = tmp_path / "s.xml"
    xml.write_text('<scene version="3.0.0"><default name="grey" value="0.25"/>'
                   '<shape type="sphere"><bsdf type="twosided" id="outer">'
                   '<bsdf type="diffuse" id="inner"><rgb name="reflectance" value="$grey"/></bsdf></bsdf></shape>'
                   '<bsdf type="diffuse" id="second"><rgb name="reflectance" value="0.5"/></bsdf></scene>')
    first = bsdf_spec.parse_bsdf_spec(str(xml))
    assert (first.xml_id, first.label, first.params) == ("outer", "s#outer", {"type": "twosided"})
    with pytest.raises(UserError, match="no <bsdf id='inner'>.*ids: outer, second"):
        bsdf_spec.parse_bsdf_spec(f"{xml}#inner")
    si = dr.zeros(mi.SurfaceInteraction3f)
    si.wi = mi.Vector3f(0, 0, 1)
    value = bsdf_spec.load_bsdf(first).eval(mi.BSDFContext(), si, mi.Vector3f(0, 0, 1))
    assert np.asarray(value).ravel()[0] == pytest.approx(0.25 / np.pi, rel=1e-5)
    second = bsdf_spec.load_bsdf(f"{xml}#second").eval(mi.BSDFContext(), si, mi.Vector3f(0, 0, 1))
    assert np.asarray(second).ravel()[0] == pytest.approx(0.5 / np.pi, rel=1e-5)
