"""The light and material value types: storage conventions, geometry, and rejection of bad values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from phongvsphys.lights import (AmbientLight, AreaLight, DirectionalLight, Material, PointLight,
                                SpotLight)


def test_colours_are_stored_as_rgb_triples():
    assert AmbientLight(0.5).intensity == (0.5, 0.5, 0.5)
    assert AmbientLight((0.1, 0.2, 0.3)).intensity == (0.1, 0.2, 0.3)
    light = PointLight((0, 0, 1), 2)
    assert light.position == (0.0, 0.0, 1.0) and all(isinstance(c, float) for c in light.position)
    assert light.intensity == (2.0, 2.0, 2.0)


def test_per_light_colours_default_as_opengl():
    light = PointLight((0, 0, 1), (1.0, 0.5, 0.25))
    assert light.specular == (1.0, 0.5, 0.25)  # specular = intensity unless given
    assert light.ambient == (0.0, 0.0, 0.0)
    assert light.attenuation == (1.0, 0.0, 0.0)
    light = DirectionalLight((0, 0, -1), 1.0, ambient=0.1, specular=(0.0, 1.0, 0.0))
    assert light.ambient == (0.1, 0.1, 0.1) and light.specular == (0.0, 1.0, 0.0)


def test_directional_light_direction_is_the_way_light_travels():
    light = DirectionalLight((0.0, 0.0, -2.0), 1.0)
    assert light.to_light == (0.0, 0.0, 1.0)


def test_spot_falloff_kind_and_mitsuba_default_beam():
    assert SpotLight((0, 0, 0), (0, 0, 1), 1.0, 40.0).falloff == "mitsuba"
    assert SpotLight((0, 0, 0), (0, 0, 1), 1.0, 40.0).beam_width == pytest.approx(30.0)
    assert SpotLight((0, 0, 0), (0, 0, 1), 1.0, 40.0, beam_width_deg=10).beam_width == 10.0
    assert SpotLight((0, 0, 0), (0, 0, 1), 1.0, 40.0, exponent=8).falloff == "opengl"
    assert SpotLight((0, 0, 0), (0, 0, 1), 1.0, 180.0).cutoff_deg == 180.0


def test_material_defaults_are_glmaterial_defaults():
    m = Material()
    assert (m.ambient, m.diffuse, m.specular, m.shininess, m.emission, m.lobe) == \
        ((0.2,) * 3, (0.8,) * 3, (0.0,) * 3, 0.0, (0.0,) * 3, "phong")
    assert Material(0.1, 0.5, 0.3, 20.0, lobe="blinn").lobe == "blinn"


@pytest.mark.parametrize("make, name", [
    (lambda: AmbientLight(-0.1), "intensity"),
    (lambda: AmbientLight(float("nan")), "intensity"),
    (lambda: PointLight((0, 0, 1), (1, -1, 1)), "intensity"),
    (lambda: PointLight((0, float("inf"), 1), 1), "position"),
    (lambda: PointLight((0, 0, 1), 1, attenuation=(1, -0.5, 0)), "attenuation"),
    (lambda: PointLight((0, 0, 1), 1, attenuation=(0, 0, 0)), "attenuation"),
    (lambda: PointLight((0, 0, 1), 1, specular=-1), "specular"),
    (lambda: PointLight((0, 0, 1), 1, ambient=(1, 1)), "ambient"),
    (lambda: DirectionalLight((0, 0, 0), 1), "direction"),
    (lambda: DirectionalLight((0, float("nan"), 1), 1), "direction"),
    (lambda: SpotLight((0, 0, 0), (0, 0, 0), 1, 30), "direction"),
    (lambda: SpotLight((0, 0, 0), (0, 0, 1), 1, 95), "cutoff_deg"),
    (lambda: SpotLight((0, 0, 0), (0, 0, 1), 1, -1), "cutoff_deg"),
    (lambda: SpotLight((0, 0, 0), (0, 0, 1), 1, float("nan")), "cutoff_deg"),
    (lambda: SpotLight((0, 0, 0), (0, 0, 1), 1, 30, exponent=-2), "exponent"),
    (lambda: SpotLight((0, 0, 0), (0, 0, 1), 1, 30, beam_width_deg=40), "beam_width_deg"),
    (lambda: SpotLight((0, 0, 0), (0, 0, 1), 1, 30, exponent=2, beam_width_deg=10), "exponent"),
    (lambda: AreaLight((0, 0, 0), (1, 0, 0), (2, 0, 0), 1), "half_u"),
    (lambda: AreaLight((0, 0, 0), (1, 0, 0), (0, 1, 0), 1, shape="triangle"), "shape"),
    (lambda: AreaLight((0, 0, 0), (1, 0, 0), (0, 1, 0), 1, samples=0), "samples"),
    (lambda: AreaLight((0, 0, 0), (1, 0, 0), (0, 1, 0), -1), "radiance"),
    (lambda: AreaLight.disk((0, 0, 0), 0.0, (0, 0, 1), 1), "radius"),
    (lambda: Material(0.1, 0.5, 0.3, -1.0), "shininess"),
    (lambda: Material(0.1, 0.5, 0.3, float("nan")), "shininess"),
    (lambda: Material(0.1, (0.5, -0.1, 0.2), 0.3, 10), "diffuse"),
    (lambda: Material(0.1, 0.5, 0.3, 10, lobe="cook"), "lobe"),
])
def test_invalid_values_raise_value_error_naming_the_argument(make, name):
    with pytest.raises(ValueError, match=name):
        make()


def test_lights_are_frozen_values():
    light = PointLight((0, 0, 1), 1)
    with pytest.raises(AttributeError):
        light.position = (1, 1, 1)
    assert light == PointLight((0.0, 0.0, 1.0), (1.0, 1.0, 1.0))
    hash(light)


def test_area_light_geometry():
    rect = AreaLight.rectangle((0, 0, 2), (2, 0, 0), (0, 4, 0), 1.0)
    assert rect.half_u == (1.0, 0.0, 0.0) and rect.half_v == (0.0, 2.0, 0.0)
    assert rect.area == pytest.approx(8.0)
    assert rect.normal == pytest.approx((0.0, 0.0, 1.0))
    disk = AreaLight.disk((1, 2, 3), 0.5, (0, 0, -3), 1.0)
    assert disk.area == pytest.approx(math.pi * 0.25)
    assert disk.normal == pytest.approx((0.0, 0.0, -1.0))  # emits towards the given normal
    for n in [(1, 0, 0), (0, 1, 0), (0.3, -0.4, 0.1), (0, 0, 1)]:
        d = AreaLight.disk((0, 0, 0), 2.0, n, 1.0)
        assert d.normal == pytest.approx(tuple(np.asarray(n) / np.linalg.norm(n)))
        assert np.linalg.norm(d.half_u) == pytest.approx(2.0)
        assert np.dot(d.half_u, d.half_v) == pytest.approx(0.0, abs=1e-12)


def test_area_light_samples_are_on_the_surface_and_stratified():
    rect = AreaLight((1, 2, 3), (1, 0, 0), (0, 0.5, 0), 1.0, samples=64)
    points = rect.sample_points()
    assert points.shape == (64, 3)
    s = points[:, 0] - 1.0
    t = (points[:, 1] - 2.0) / 0.5
    assert np.all(np.abs(s) < 1) and np.all(np.abs(t) < 1) and np.allclose(points[:, 2], 3.0)
    # Stratified in both axes: one point in each of the 64 strips along s and along t.
    assert sorted(np.floor((s + 1) / 2 * 64).astype(int)) == list(range(64))
    assert sorted(np.floor((t + 1) / 2 * 64).astype(int)) == list(range(64))
    # Uniform in area on the disk: the mean of r^2 over the unit disk is 1/2.
    disk = AreaLight.disk((0, 0, 0), 1.0, (0, 0, 1), 1.0, samples=256)
    p = disk.sample_points()
    r2 = np.sum(p ** 2, axis=1)
    assert np.all(r2 <= 1.0) and np.mean(r2) == pytest.approx(0.5, abs=2e-3)
    assert np.allclose(p.mean(axis=0), 0.0, atol=1e-2)


def test_every_phong_material_type_holds_the_lobe_object_and_has_one_default_lobe():
    """Material, PhongEquivalent, PhongParams and the plugin's PhongParameters: the lobe field
    holds the lobe object (which is also its name, for JSON and tables); one default lobe."""
    import json
    import pickle

    import mitsuba as mi
    from phongvsphys import fitting, model
    from phongvsphys.materials import PhongEquivalent

    held = mi.load_dict({"type": "phong"}).phong_parameters()
    defaults = [Material().lobe, PhongEquivalent((0.5,) * 3, (0.1,) * 3, 10.0).lobe,
                fitting.PhongParams((0.5,) * 3, (0.1,) * 3, 10.0).lobe, held.lobe]
    assert all(lobe is model.lobe("phong") for lobe in defaults)
    blinn = Material(lobe="blinn").lobe
    assert blinn is model.lobe("blinn") and blinn == "blinn" and isinstance(blinn, model.BlinnLobe)
    assert json.loads(json.dumps({"lobe": blinn})) == {"lobe": "blinn"}
    assert pickle.loads(pickle.dumps(blinn)) is blinn
    # The conversions, in one place: the lecture's material from a Phong material and back.
    phong = PhongEquivalent((0.5, 0.4, 0.3), (0.2,) * 3, 30.0, "blinn")
    lecture = Material.from_phong(phong)
    assert (lecture.ambient, lecture.diffuse, lecture.shininess, lecture.lobe) == ((0.5, 0.4, 0.3),) * 2 + (30.0, blinn)
    assert lecture.phong(ensure_energy_conservation=True) == phong
    assert held.equivalent() == PhongEquivalent(held.diffuse_rgb, held.specular_rgb, held.exponent)


def test_a_phong_material_as_xml_is_read_back_by_mitsuba_as_written():
    """``PhongEquivalent.to_xml``: Mitsuba's parser reads the element back (an id with XML's
    special characters included) with the material's values, to the six digits written."""
    import mitsuba as mi
    from phongvsphys.materials import PhongEquivalent

    phong = PhongEquivalent((0.9, 0.4, 0.3), (0.6, 0.2, 0.1), 31.25, "blinn", ensure_energy_conservation=False)
    text = phong.to_xml('gold & "brass" <1>', version="3.0.0")
    assert "keep the values as they are" in text  # k_d + k_s > 1, kept: said in a comment
    bsdf = mi.load_string(text)
    assert bsdf.id() == 'gold & "brass" <1>'
    read = bsdf.phong_parameters().equivalent()
    assert (read.lobe, read.exponent, read.normalized, read.ensure_energy_conservation) == ("blinn", 31.25, True, False)
    assert read.diffuse == pytest.approx(phong.diffuse, rel=1e-6) and read.specular == pytest.approx(phong.specular, rel=1e-6)
