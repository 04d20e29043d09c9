"""Stand-ins between Phong and physically based BSDFs keep the albedo; the roughness mapping.

Every albedo here is measured by Monte Carlo through the BSDFs' own ``sample`` (the Phong
plugin's and the stand-in's), with the standard error of the estimate in the tolerance.
"""

import math

import mitsuba as mi
import numpy as np
import pytest

from phongvsphys import mapping
from phongvsphys.fitting import make_grid
from phongvsphys.mapping import PhongEquivalent

SAMPLES = 16384
#: Incidence angles of the energy-conservation check, degrees.
ANGLES = (0.0, 30.0, 60.0, 75.0, 85.0, 89.0)


def _measure(bsdf_dict, angles=(0.0,)):
    return mapping.lobe_albedo(mi.load_dict(bsdf_dict), angles, SAMPLES, seed=3)


def _assert_albedo_close(measured, err, target, target_err, what, rel=0.02):
    """|measured - target| within 2% of the target plus 3 combined standard errors."""
    tolerance = rel * np.abs(target) + 3.0 * np.hypot(err, target_err) + 1e-6
    assert np.all(np.abs(measured - target) <= tolerance), (
        f"{what}: stand-in {np.round(measured, 4)} vs Phong {np.round(target, 4)} (tolerance {np.round(tolerance, 4)})")


def _check_keeps_albedo(phong: PhongEquivalent, achievable: bool = True):
    """The stand-in of ``phong`` reflects what the Phong plugin reflects at normal incidence, per
    component and channel (plus the residual it reports, zero if ``achievable``), and at most
    what it receives at 0..89 degrees."""
    standin = mapping.stand_in(phong)
    ours = _measure(standin.bsdf, ANGLES)
    ref = _measure(phong.as_dict())
    for part in ("diffuse", "specular", "total"):
        target = getattr(ref, part)[0] + np.asarray(standin.albedo_residual[part])
        _assert_albedo_close(getattr(ours, part)[0], getattr(ours, f"{part}_stderr")[0],
                             target, getattr(ref, f"{part}_stderr")[0], f"{part} albedo of {standin.kind} for {phong}")
    # Energy conservation: a(theta_i) <= 1 at every incidence, up to the MC error.
    assert np.all(ours.total <= 1.0 + 3.0 * ours.total_stderr + 1e-6), (standin.kind, ours.total)
    if achievable:
        assert standin.max_residual < 2e-3, standin
    return standin


# --------------------------------------------------------------------------------------
# Roughness mapping
# --------------------------------------------------------------------------------------

def _fitted_peak_exponent(microfacet_type, alpha):
    """The exponent n of the Phong distribution cos^n t with the same curvature of ln D at the
    peak as Mitsuba's distribution: the slope of ln D against ln cos t near t = 0."""
    theta = np.linspace(0.0, 0.1 * alpha, 41)
    m = mi.Vector3f(np.sin(theta), np.zeros_like(theta), np.cos(theta))
    ln_d = np.log(np.asarray(mi.MicrofacetDistribution(microfacet_type, alpha).eval(m), dtype=np.float64))
    return np.polyfit(np.log(np.cos(theta)), ln_d, 2)[1]


@pytest.mark.parametrize("alpha", [0.05, 0.1, 0.2, 0.4])
def test_ggx_exponent_matches_a_numeric_fit_of_the_peak(alpha):
    # Taylor expansion at theta_m = 0: ln D_GGX ~ -(2/alpha^2 - 2) t^2, ln D_Beckmann ~
    # -(1/alpha^2 - 2) t^2, ln cos^n t ~ -(n/2) t^2: GGX's peak matches n = 4/alpha^2 - 4.
    ggx = _fitted_peak_exponent(mi.MicrofacetType.GGX, alpha)
    beckmann = _fitted_peak_exponent(mi.MicrofacetType.Beckmann, alpha)
    assert mapping.blinn_exponent_from_alpha(alpha, "ggx") == pytest.approx(ggx, rel=1e-3)
    assert mapping.blinn_exponent_from_alpha(alpha, "ggx") == pytest.approx(4.0 / alpha**2 - 4.0)
    # Beckmann's peak curvature is 2/alpha^2 - 4; Walter's mapping (equal peak height) is 2 more.
    assert beckmann == pytest.approx(2.0 / alpha**2 - 4.0, rel=1e-3)
    assert mapping.blinn_exponent_from_alpha(alpha, "beckmann") - beckmann == pytest.approx(2.0, abs=0.05)
    # So GGX's 1 - D/D(0) grows about twice as fast as Beckmann's at equal alpha.
    assert ggx / beckmann == pytest.approx(2.0, rel=0.2 if alpha < 0.3 else 1.5)
    # The mirror lobe takes a quarter of the Blinn exponent.
    assert mapping.phong_exponent_from_alpha(alpha, "phong", "ggx") == pytest.approx(ggx / 4.0, rel=1e-3)


@pytest.mark.parametrize("distribution", ["beckmann", "ggx"])
@pytest.mark.parametrize("lobe", ["phong", "blinn"])
def test_alpha_from_exponent_inverts_the_mapping(distribution, lobe):
    alpha = np.array([0.01, 0.1, 0.3, 0.9])
    n = mapping.phong_exponent_from_alpha(alpha, lobe, distribution)
    np.testing.assert_allclose(mapping.alpha_from_phong_exponent(n, lobe, distribution), alpha, rtol=1e-12)


def test_unknown_distribution_or_lobe_is_a_clear_error():
    with pytest.raises(ValueError, match="distribution must be one of .*'trowbridge'"):
        mapping.phong_exponent_from_alpha(0.1, "blinn", "trowbridge")
    with pytest.raises(ValueError, match="lobe must be 'phong' or 'blinn', got 'cook'"):
        mapping.alpha_from_phong_exponent(10.0, "cook")


# --------------------------------------------------------------------------------------
# Phong -> physical: the albedo is kept
# --------------------------------------------------------------------------------------

#: (k_d, k_s) grey pairs with k_d + k_s <= 0.99, from a plastic-like 0.04 to a metal-like 0.9.
GRID = [(0.5, 0.04), (0.2, 0.3), (0.5, 0.3), (0.7, 0.25), (0.3, 0.6), (0.05, 0.9)]


@pytest.mark.parametrize("lobe", ["phong", "blinn"])
@pytest.mark.parametrize("exponent", [5.0, 200.0])
def test_stand_in_keeps_the_albedo_of_each_component(lobe, exponent):
    # The normalised lobes reflect exactly k_s at normal incidence and the diffuse term k_d:
    # the stand-in must reflect the same, per component, and never more than it receives.
    # Achievable wherever k_d + k_s / R <= 1, R < 1 the single-scattering microfacet
    # conductor's albedo (its shadowing loss); beyond, both shrink by 1 / (k_d + k_s / R).
    conductor = mapping.conductor_albedo_at_normal(float(mapping.alpha_from_phong_exponent(exponent, lobe)))
    assert 0.9 < conductor <= 1.0
    kinds = set()
    for kd, ks in GRID:
        need = kd + ks / conductor
        standin = _check_keeps_albedo(PhongEquivalent((kd,) * 3, (ks,) * 3, exponent, lobe), need <= 1.0)
        kinds.add(standin.kind)
        if need > 1.0:
            expected = (kd + ks) * (1.0 / need - 1.0)
            assert standin.albedo_residual["total"] == pytest.approx((expected,) * 3, abs=2e-3)
    # The coat keeps a plastic's 4% (at F0 0.04 it passes 89% of the base); larger k_s with
    # large k_d is beyond it and the blend takes over.
    assert kinds == {"plastic", "blend"}


def test_roughplastic_coat_cannot_keep_a_large_k_s_with_a_large_k_d():
    # Measured coat: diffuse albedo per unit reflectance 0.47 at F0 0.3 (Beckmann, alpha 0.2):
    # k_d 0.5 is out of reach, and the forced plastic reports the missing diffuse albedo.
    phong = PhongEquivalent((0.6,) * 3, (0.3,) * 3, 48.0, "blinn")
    forced = mapping.stand_in(phong, "plastic")
    assert forced.kind == "plastic" and forced.bsdf["diffuse_reflectance"]["value"] == [1.0] * 3
    shortfall = np.asarray(forced.albedo_residual["diffuse"])
    assert np.all(shortfall < -0.1) and np.all(shortfall > -0.2)
    assert forced.albedo_residual["specular"] == pytest.approx((0.0,) * 3, abs=1e-3)
    measured = _measure(forced.bsdf)
    np.testing.assert_allclose(measured.diffuse[0], 0.6 + shortfall, atol=3 * measured.diffuse_stderr[0].max() + 2e-3)
    auto = mapping.stand_in(phong)
    assert auto.kind == "blend" and "miss the albedo by" in auto.note and auto.max_residual < 1e-3


def test_coat_diffuse_albedo_is_linear_in_the_base_without_nonlinear():
    # The solve's premise: with nonlinear=false Mitsuba's coated diffuse albedo is c * rho, so
    # one measurement at rho = 1 fixes the base; nonlinear=true reaches the same c at rho = 1
    # (rho / (1 - F rho) and rho / (1 - F) agree there), so it could not keep more albedo.
    def diffuse_albedo(rho, nonlinear):
        coat = {"type": "roughplastic", "alpha": 0.2, "int_ior": 2.0, "ext_ior": 1.0, "nonlinear": nonlinear,
                "diffuse_reflectance": {"type": "rgb", "value": [rho] * 3}}
        return _measure(coat).diffuse[0, 0]
    full = diffuse_albedo(1.0, False)
    assert diffuse_albedo(0.5, False) == pytest.approx(full / 2.0, rel=1e-3)
    assert diffuse_albedo(1.0, True) == pytest.approx(full, rel=1e-3)
    assert diffuse_albedo(0.5, True) < full / 2.0 - 0.05  # the nonlinear curve differs below 1
    _, per_unit = mapping.coated_albedo(float(mapping.dielectric_f0(2.0)), 0.2)
    assert per_unit == pytest.approx(full, rel=0.01)


def test_zero_specular_gives_diffuse_and_zero_diffuse_gives_a_fresnel_one_conductor():
    diffuse = mapping.stand_in(PhongEquivalent((0.7, 0.6, 0.5), (0.0,) * 3, 30.0, "phong"))
    assert diffuse.kind == "diffuse" and diffuse.bsdf == {"type": "diffuse",
                                                         "reflectance": {"type": "rgb", "value": [0.7, 0.6, 0.5]}}
    metal = PhongEquivalent((0.0,) * 3, (0.9, 0.7, 0.4), 30.0, "blinn")
    conductor = _check_keeps_albedo(metal)
    assert conductor.kind == "conductor" and conductor.bsdf["type"] == "roughconductor"
    assert "material" not in conductor.bsdf and "eta" not in conductor.bsdf  # Fresnel 1 (material none)
    # The tint divides out the shadowing loss: slightly above k_s, never above 1.
    tint = np.asarray(conductor.bsdf["specular_reflectance"]["value"])
    assert np.all(tint >= np.asarray(metal.specular)) and np.all(tint <= 1.0)


def test_coloured_specular_gives_a_valid_stand_in():
    # k_s / mean(k_s) = (1.29, 1.07, 0.64) once gave a specular_reflectance Mitsuba refuses.
    standin = _check_keeps_albedo(PhongEquivalent((0.2, 0.3, 0.4), (0.6, 0.5, 0.3), 20.0, "phong"))
    for component in ("diffuse", "specular"):
        colour = np.asarray(standin.bsdf[component]["reflectance" if component == "diffuse"
                                                    else "specular_reflectance"]["value"])
        assert np.all((colour >= 0.0) & (colour <= 1.0))
    mi.load_dict(mapping.physical_equivalent(PhongEquivalent((0.5,) * 3, (0.6, 0.5, 0.3), 20.0, "phong")))
    # A coloured k_s on a plastic-like material stays a coat, tinted.
    coat = _check_keeps_albedo(PhongEquivalent((0.5, 0.4, 0.3), (0.05, 0.04, 0.02), 80.0, "blinn"))
    assert coat.kind == "plastic" and max(coat.bsdf["specular_reflectance"]["value"]) == pytest.approx(1.0, abs=1e-3)


def test_energy_rescale_is_honoured():
    # The plugin scales k_d = 0.9, k_s = 0.6 by 0.99/1.5: it renders k_d 0.594 and k_s 0.396.
    phong = PhongEquivalent((0.9,) * 3, (0.6,) * 3, 40.0, "blinn")
    assert phong.energy_scale == pytest.approx(0.66)
    assert phong.rendered().diffuse == pytest.approx((0.594,) * 3)
    standin = _check_keeps_albedo(phong)
    measured = _measure(standin.bsdf)
    np.testing.assert_allclose(measured.total[0], 0.99, atol=3 * measured.total_stderr[0].max() + 0.02 * 0.99)
    # Without the rescale the Phong material reflects 1.5 at normal incidence: the stand-in
    # stays energy conserving and reports the shortfall.
    raw = mapping.stand_in(PhongEquivalent((0.9,) * 3, (0.6,) * 3, 40.0, "blinn", ensure_energy_conservation=False))
    assert raw.kind == "blend"
    assert np.all(np.asarray(raw.albedo_residual["total"]) < -0.45)
    assert np.all(_measure(raw.bsdf, ANGLES).total <= 1.0 + 0.02)


@pytest.mark.parametrize("lobe", ["phong", "blinn"])
def test_unnormalised_lobe_becomes_the_normalised_one_it_equals(lobe):
    # Raw k_s cos^n = (k_s / N(n)) N(n) cos^n: at n = 50 the raw mirror lobe reflects
    # k_s 2 pi / 52 = 0.06 at normal incidence. The stand-in matches the plugin's own raw lobe.
    phong = PhongEquivalent((0.4,) * 3, (0.5,) * 3, 50.0, lobe, normalized=False)
    standin = _check_keeps_albedo(phong)
    if lobe == "phong":
        assert np.asarray(standin.albedo_residual["specular"]) == pytest.approx(0.0, abs=1e-3)
        assert mapping._normalised_specular(phong, np.array([0.5]))[0] == pytest.approx(0.5 * 2 * math.pi / 52)
    # At n = 1 the raw lobe reflects 2 pi / 3 k_s = 1.26 > 1: more than it receives.
    bright = mapping.stand_in(PhongEquivalent((0.1,) * 3, (0.6,) * 3, 1.0, "phong", normalized=False))
    assert np.all(np.asarray(bright.albedo_residual["total"]) < -0.3)
    assert np.all(_measure(bright.bsdf, ANGLES).total <= 1.0 + 0.02)


def test_phong_equivalent_reads_the_plugin_flags_and_rendered_is_what_it_renders():
    bsdf = mi.load_dict({"type": "phong", "lobe": "blinn", "exponent": 20.0,
                         "diffuse_reflectance": {"type": "rgb", "value": [0.8, 0.7, 0.6]},
                         "specular_reflectance": {"type": "rgb", "value": [0.5, 0.5, 0.5]}})
    eq = mapping.phong_equivalent(bsdf)
    assert eq.diffuse == pytest.approx((0.8, 0.7, 0.6)) and eq.normalized and eq.ensure_energy_conservation
    # The plugin renders 0.99/1.3 of the written values: its albedo at normal incidence.
    measured = mapping.lobe_albedo(bsdf, (0.0,), SAMPLES)
    expected = np.asarray(eq.rendered().diffuse) + np.asarray(eq.rendered().specular)
    np.testing.assert_allclose(measured.total[0], expected, atol=3 * measured.total_stderr[0].max() + 1e-3)
    raw = mapping.phong_equivalent(mi.load_dict({"type": "phong", "normalized": False,
                                                 "ensure_energy_conservation": False}))
    assert not raw.normalized and not raw.ensure_energy_conservation and raw.lobe == "phong"


def test_bad_phong_input_is_a_one_line_error():
    with pytest.raises(ValueError, match="non-negative RGB k_d, k_s and an exponent"):
        mapping.stand_in(PhongEquivalent((-0.1,) * 3, (0.2,) * 3, 10.0))
    with pytest.raises(ValueError, match="non-negative"):
        mapping.stand_in(PhongEquivalent((0.1,) * 3, (0.2,) * 3, float("nan")))
    with pytest.raises(ValueError, match="non-negative RGB"):
        mapping.stand_in(PhongEquivalent((0.1, 0.2), (0.2,) * 3, 10.0))
    with pytest.raises(ValueError, match="non-negative RGB"):
        mapping.stand_in(PhongEquivalent(("red",) * 3, (0.2,) * 3, 10.0))
    with pytest.raises(ValueError, match="stand-in kind must be one of"):
        mapping.stand_in(PhongEquivalent((0.1,) * 3, (0.2,) * 3, 10.0), "metal")
    with pytest.raises(ValueError, match="lobe must be one of \\('phong', 'blinn'\\), got 'ward'"):
        mapping.physical_equivalent(PhongEquivalent((0.1,) * 3, (0.2,) * 3, 10.0, "ward"))


def test_physical_equivalent_is_the_cached_stand_in():
    phong = PhongEquivalent((0.3,) * 3, (0.2,) * 3, 64.0, "blinn")
    first = mapping.physical_equivalent(phong)
    hits = mapping._solve_stand_in.cache_info().hits
    # Lists and a scalar colour are the same material: solved once, then read from the cache.
    assert mapping.physical_equivalent(phong) == first == mapping.stand_in(phong).bsdf
    assert mapping.physical_equivalent(PhongEquivalent([0.3] * 3, 0.2, 64, "blinn")) == first
    assert mapping._solve_stand_in.cache_info().hits >= hits + 3
    mi.load_dict(first)


@pytest.mark.parametrize("specular", [0.2, 0.03, 0.0])
def test_textured_diffuse_keeps_every_texels_albedo(specular):
    # scenes/textured_phong.xml's sphere: red / cream checks. The stand-in's diffuse albedo is
    # linear in its reflectance, so the texture times one solved factor keeps every check's k_d.
    texture = {"type": "checkerboard", "color0": {"type": "rgb", "value": [0.7, 0.1, 0.08]},
               "color1": {"type": "rgb", "value": [0.75, 0.7, 0.55]}, "to_uv": mi.ScalarTransform4f().scale([4, 2, 1])}
    phong = mi.load_dict({"type": "phong", "lobe": "blinn", "exponent": 40.0, "diffuse_reflectance": texture,
                          "specular_reflectance": {"type": "rgb", "value": [specular] * 3}})
    standin = mapping.stand_in_for_bsdf(phong)
    assert standin.max_residual < 2e-3 and "textured k_d" in standin.note
    stand = mi.load_dict(standin.bsdf)
    seen = []
    for uv in ((0.05, 0.05), (0.2, 0.05), (0.05, 0.3)):
        ours = mapping.lobe_albedo(stand, (0.0,), SAMPLES, seed=1, uv=uv)
        ref = mapping.lobe_albedo(phong, (0.0,), SAMPLES, seed=2, uv=uv)
        for part in ("diffuse", "specular"):
            _assert_albedo_close(getattr(ours, part)[0], getattr(ours, f"{part}_stderr")[0], getattr(ref, part)[0],
                                 getattr(ref, f"{part}_stderr")[0], f"{part} at uv {uv}")
        seen.append(tuple(np.round(ref.diffuse[0], 2)))
    assert len(set(seen)) == 2  # both checks were looked at
    # (A phong BSDF with a mesh_attribute k_d does not load: the plugin needs the texture's mean.)
    with pytest.raises(ValueError, match="checkerboard and bitmap textures, not MeshAttribute"):
        mapping._texture_colours(mi.load_dict({"type": "mesh_attribute", "name": "vertex_color"}))
    with pytest.raises(ValueError, match="needs a phong BSDF, got roughplastic"):
        mapping.stand_in_for_bsdf(mi.load_dict({"type": "roughplastic"}))


def test_bitmap_diffuse_with_the_plugins_energy_rescale_keeps_the_albedo():
    # Brightest texel 0.9 with k_s 0.3: the plugin scales both by 0.99/1.2, the stand-in follows.
    texels = np.array([[[0.9, 0.2, 0.1], [0.1, 0.5, 0.3]], [[0.3, 0.3, 0.3], [0.05, 0.1, 0.9]]], dtype=np.float32)
    phong = mi.load_dict({"type": "phong", "lobe": "phong", "exponent": 20.0,
                          "diffuse_reflectance": {"type": "bitmap", "bitmap": mi.Bitmap(texels), "raw": True},
                          "specular_reflectance": {"type": "rgb", "value": [0.3] * 3}})
    assert phong.phong_parameters().energy_scale == pytest.approx(0.99 / 1.2, rel=1e-5)
    stand = mi.load_dict(mapping.stand_in_for_bsdf(phong).bsdf)
    for uv in ((0.25, 0.25), (0.75, 0.75)):  # texel centres
        ours = mapping.lobe_albedo(stand, (0.0,), SAMPLES, seed=1, uv=uv)
        ref = mapping.lobe_albedo(phong, (0.0,), SAMPLES, seed=2, uv=uv)
        _assert_albedo_close(ours.total[0], ours.total_stderr[0], ref.total[0], ref.total_stderr[0], f"total at {uv}")
        _assert_albedo_close(ours.diffuse[0], ours.diffuse_stderr[0], ref.diffuse[0], ref.diffuse_stderr[0], f"at {uv}")


# --------------------------------------------------------------------------------------
# Physical -> Phong
# --------------------------------------------------------------------------------------

def test_phong_equivalents_of_physical_bsdfs_keep_their_albedo_at_normal_incidence():
    # A coated BSDF's k_d is its diffuse albedo (the coat's Fresnel transmission in and out
    # darkens diffuse_reflectance 0.5, measured to 0.465 rough and 0.482 smooth at eta 1.49);
    # k_s its Fresnel F0 = 0.039. The Phong material then reflects
    # what the BSDF reflects at normal incidence: k_d + k_s.
    for spec in ({"type": "roughplastic", "alpha": 0.15}, {"type": "plastic"},
                 {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.2, 0.4, 0.6]}}):
        bsdf = mi.load_dict(spec)
        eq = mapping.phong_equivalent(bsdf)
        measured = mapping.lobe_albedo(bsdf, (0.0,), SAMPLES, seed=11)
        phong_total = np.asarray(eq.diffuse) + np.asarray(eq.specular)
        np.testing.assert_allclose(measured.total[0], phong_total, rtol=0.02, atol=3 * measured.total_stderr[0].max())
        if spec["type"] != "diffuse":
            assert eq.diffuse[0] < 0.5 - 0.01  # darkened by the coat
            assert eq.specular[0] == pytest.approx(((1.49 / 1.000277 - 1) / (1.49 / 1.000277 + 1)) ** 2, rel=1e-4)


def test_phong_stand_ins_of_every_supported_plugin_with_their_brdf_error():
    specs = {"diffuse": {"type": "diffuse"},
             "roughconductor": {"type": "roughconductor", "distribution": "ggx", "alpha": 0.2, "material": "Au"},
             "conductor": {"type": "conductor", "material": "Cu"},
             "roughplastic": {"type": "roughplastic", "alpha": 0.2},
             "plastic": {"type": "plastic"},
             "principled": {"type": "principled", "base_color": {"type": "rgb", "value": [0.8, 0.2, 0.1]},
                            "metallic": 1.0, "roughness": 0.4},
             "phong": {"type": "phong", "lobe": "blinn", "exponent": 25.0}}
    grid = make_grid(10, 20, 40)
    results = {name: mapping.phong_stand_in(mi.load_dict(spec), "blinn", grid) for name, spec in specs.items()}
    assert {name: r.plugin for name, r in results.items()} == {name: name for name in specs}
    # GGX maps by its peak curvature: alpha 0.2 -> n = 96.
    assert results["roughconductor"].equivalent.exponent == pytest.approx(96.0, rel=1e-5)
    # Smooth BSDFs: the exponent of MIRROR_ALPHA; delta lobes are invisible to the metric.
    assert results["conductor"].equivalent.exponent == pytest.approx(19998.0)
    assert results["conductor"].error is None and results["plastic"].error is None
    # The phong BSDF is its own stand-in; the others differ by a visible, finite amount.
    assert results["phong"].relative_error < 1e-5
    for name in ("diffuse", "roughconductor", "roughplastic", "principled"):
        assert 0.0 <= results[name].relative_error < 1.0, (name, results[name])
    assert results["diffuse"].relative_error < 1e-5
    # A metallic principled's F0 is its base colour.
    assert results["principled"].equivalent.specular == pytest.approx((0.8, 0.2, 0.1), rel=1e-5)
    assert results["principled"].equivalent.diffuse == pytest.approx((0.0,) * 3)
    # A dielectric one: k_d its base colour, F0 = 0.08 specular = 0.04 at the default 0.5.
    plastic_like = mapping.phong_equivalent(mi.load_dict({"type": "principled", "metallic": 0.0, "base_color": {
        "type": "rgb", "value": [0.3, 0.6, 0.2]}}))
    assert plastic_like.diffuse == pytest.approx((0.3, 0.6, 0.2))
    assert plastic_like.specular == pytest.approx((0.04,) * 3)
    assert set(results["roughplastic"].as_dict()) >= {"bsdf_id", "plugin", "exponent", "ngan_error"}


def test_twosided_bsdf_has_the_equivalent_of_its_nested_bsdf():
    # Mitsuba's Cornell box wraps its walls in twosided: seen from the front, the same BSDF.
    for inner in ({"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.2, 0.5, 0.7]}},
                  {"type": "phong", "lobe": "blinn", "exponent": 12.0, "normalized": False},
                  {"type": "roughplastic", "alpha": 0.3}, {"type": "roughconductor", "alpha": 0.1, "material": "Au"}):
        wrapped = mapping.phong_equivalent(mi.load_dict({"type": "twosided", "bsdf": inner}))
        bare = mapping.phong_equivalent(mi.load_dict(inner))
        assert wrapped.specular == pytest.approx(bare.specular) and wrapped.exponent == pytest.approx(bare.exponent)
        assert wrapped.diffuse == pytest.approx(bare.diffuse, rel=0.01)
        assert (wrapped.lobe, wrapped.normalized) == (bare.lobe, bare.normalized)


def test_unsupported_bsdf_is_named_by_id_and_plugin():
    with pytest.raises(ValueError, match=r"^BSDF 'glass' \(roughdielectric\) on shape 'ball': "
                                         r"no Phong equivalent for plugin 'roughdielectric'"):
        mapping.phong_equivalent(mi.load_dict({"type": "roughdielectric", "id": "glass"}), shape_name="ball")
    with pytest.raises(ValueError, match=r"BSDF of plugin 'twosided'.*different front and back"):
        mapping.phong_equivalent(mi.load_dict({"type": "twosided", "a": {"type": "diffuse"},
                                               "b": {"type": "roughconductor"}}))
    blend = {"type": "blendbsdf", "weight": 0.5, "a": {"type": "diffuse"}, "b": {"type": "diffuse"}}
    with pytest.raises(ValueError, match=r"BSDF 'wall' \(twosided\): no Phong equivalent for plugin 'blendbsdf'"):
        mapping.phong_equivalent(mi.load_dict({"type": "twosided", "id": "wall", "b": blend}))
    with pytest.raises(ValueError, match=r"anisotropic roughness"):
        mapping.phong_equivalent(mi.load_dict({"type": "roughconductor", "alpha_u": 0.1, "alpha_v": 0.3}))
    with pytest.raises(ValueError, match=r"'checks' \(diffuse\) has a textured parameter"):
        mapping.phong_equivalent(mi.load_dict({"type": "diffuse", "id": "checks",
                                               "reflectance": {"type": "checkerboard"}}))
    assert mapping.plugin_name(mi.load_dict({"type": "phong"})) == "phong"


def test_measuring_in_a_scalar_variant_is_a_clear_error():
    import phongvsphys
    phongvsphys.set_variant("scalar_rgb")
    bsdf = mi.load_dict({"type": "roughplastic"})
    with pytest.raises(ValueError, match=r"needs an llvm_\*_rgb or cuda_\*_rgb variant, not the active 'scalar_rgb'"):
        mapping.phong_equivalent(bsdf)


def test_measured_albedos_are_kept_across_runs_and_a_damaged_cache_is_ignored(tmp_path, monkeypatch):
    """The coat's albedos are measured once per parameters and read back from
    $XDG_CACHE_HOME/phongvsphys/albedo.json; a damaged file is measured afresh."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    cache = mapping._MeasuredAlbedos()
    calls = []
    measure = lambda: calls.append(1) or (0.25, 0.5)  # noqa: E731
    assert cache.get("probe", measure, count=2) == [0.25, 0.5]
    assert mapping._MeasuredAlbedos().get("probe", measure, count=2) == [0.25, 0.5] and len(calls) == 1
    (tmp_path / "phongvsphys" / "albedo.json").write_text("{not json")
    assert mapping._MeasuredAlbedos().get("probe", measure, count=2) == [0.25, 0.5] and len(calls) == 2


class _Described:
    """A stand-in for a Mitsuba object whose description (``to_string``) is all we know."""

    def __init__(self, text):
        self.text = text

    def __str__(self):
        return self.text

    def id(self):
        return "odd"

    def class_name(self):
        return "RoughConductor"


@pytest.mark.parametrize("reader, text", [
    ("_distribution", "RoughConductor[alpha = 0.1]"),
    ("_described_phong", "PhongBSDF[exponent=20]"),
])
def test_a_description_that_does_not_say_is_an_error_not_a_default(reader, text):
    """Issue 21, item 2: where only a BSDF's description tells a value, a pattern that does not
    match raises, naming the BSDF and what it looked for; it used to return ``beckmann`` (a GGX
    conductor would then get Beckmann's exponent) or the ``phong`` lobe."""
    from phongvsphys import bsdf_reading

    with pytest.raises(ValueError, match="odd"):
        getattr(bsdf_reading, reader)(_Described(text))


@pytest.mark.parametrize("distribution", ["beckmann", "ggx"])
def test_the_distribution_is_read_from_a_real_rough_conductor(distribution):
    from phongvsphys import bsdf_reading

    bsdf = mi.load_dict({"type": "roughconductor", "distribution": distribution, "alpha": 0.2})
    assert bsdf_reading._distribution(bsdf) == distribution
