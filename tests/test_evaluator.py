"""The standalone evaluator: the lecture's laws by hand, OpenGL against a spec-transcribed oracle,
the physical convention against Mitsuba's own emitters and the ``phong`` BSDF, and kernel reuse."""

from __future__ import annotations

import math

import drjit as dr
import mitsuba as mi
import numpy as np
import pytest

from phongvsphys import model
from phongvsphys.evaluator import shade
from phongvsphys.evaluator import Factors
from phongvsphys.lights import (AmbientLight, AreaLight, DirectionalLight, Material, PointLight,
                                SpotLight)

UP = (0.0, 0.0, 1.0)


def one_point(position=(0.0, 0.0, 0.0), normal=UP):
    return np.array([position], dtype=np.float64), np.array([normal], dtype=np.float64)


def unit(v):
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v)


# --------------------------------------------------------------------------------------
# Lecture convention against hand-derived values
# --------------------------------------------------------------------------------------

def test_reflection_law():
    rng = np.random.default_rng(1)
    n = mi.Vector3f(rng.normal(size=(3, 64)))
    l = mi.Vector3f(rng.normal(size=(3, 64)))
    n, l = dr.normalize(n), dr.normalize(l)
    r = model.reflect(l, n)
    # Equal angles with N, on the other side of N, coplanar with N and L, and unit length.
    assert np.allclose(np.array(dr.dot(r, n)), np.array(dr.dot(l, n)), atol=1e-6)
    assert np.allclose(np.array(dr.norm(r)), 1.0, atol=1e-6)
    assert np.allclose(np.array(dr.dot(dr.cross(n, l), r)), 0.0, atol=1e-5)
    bisector = np.array(dr.normalize(r + l))
    same_side = np.array(dr.dot(n, l)) > 1e-3
    assert np.allclose(np.abs(np.sum(bisector * np.array(n), axis=0))[same_side], 1.0, atol=1e-5)


def test_lamberts_cosine_law():
    material = Material(ambient=0.0, diffuse=(0.8, 0.5, 0.2), specular=0.0, shininess=1.0)
    angles = np.radians([0.0, 30.0, 60.0, 85.0, 90.0, 120.0])
    colours = []
    for theta in angles:
        light = DirectionalLight((-math.sin(theta), 0.0, -math.cos(theta)), 2.0)  # travels towards the point
        p, n = one_point()
        colours.append(shade(p, n, (0.3, -0.2, 5.0), material, [light])[0])
    expected = [2.0 * np.array([0.8, 0.5, 0.2]) * max(math.cos(t), 0.0) for t in angles]
    assert np.allclose(colours, expected, atol=1e-6)
    # Independent of the viewer.
    p, n = one_point()
    a = shade(p, n, (5, 0, 1), material, [DirectionalLight((0, -1, -1), 1.0)])
    b = shade(p, n, (-1, 3, 0.2), material, [DirectionalLight((0, -1, -1), 1.0)])
    assert np.allclose(a, b)


@pytest.mark.parametrize("c", [(1.0, 0.0, 0.0), (0.0, 0.0, 1.0), (0.5, 0.25, 0.125), (2.0, 1.0, 0.0)])
def test_attenuation_formula(c):
    material = Material(ambient=0.0, diffuse=1.0, specular=0.0, shininess=1.0)
    for d in (0.5, 1.0, 3.0):
        p, n = one_point()
        colour = shade(p, n, (0, 0, 10), material, [PointLight((0, 0, d), 3.0, attenuation=c)])[0]
        assert colour == pytest.approx([3.0 / (c[0] + c[1] * d + c[2] * d * d)] * 3, rel=1e-6)


def test_point_light_direction_is_recomputed_per_point():
    material = Material(ambient=0.0, diffuse=1.0, specular=0.0, shininess=1.0)
    x = np.linspace(-3.0, 3.0, 13)
    position = np.stack([x, np.zeros_like(x), np.zeros_like(x)], axis=1)
    normal = np.tile(UP, (len(x), 1))
    height = 2.0
    point = shade(position, normal, (0, 0, 5), material, [PointLight((0, 0, height), 1.0)])[:, 0]
    assert np.allclose(point, height / np.sqrt(x ** 2 + height ** 2), atol=1e-6)  # N.L with L = (l - p)/|l - p|
    directional = shade(position, normal, (0, 0, 5), material, [DirectionalLight((1, 0, -2), 1.0)])[:, 0]
    assert np.allclose(directional, directional[0]) and directional[0] == pytest.approx(2 / math.sqrt(5), rel=1e-6)


def test_specular_highlight_where_v_equals_r():
    material = Material(ambient=0.0, diffuse=0.0, specular=0.7, shininess=40.0)
    light_height, eye = 2.0, np.array([3.0, 0.0, 1.0])
    x = np.linspace(-1.0, 3.0, 4001)
    position = np.stack([x, np.zeros_like(x), np.zeros_like(x)], axis=1)
    normal = np.tile(UP, (len(x), 1))
    light = PointLight((0.0, 0.0, light_height), 1.0)
    specular = shade(position, normal, tuple(eye), material, [light])[:, 0]
    # The mirror point on the plane z = 0: x* = X h_l / (h_l + h_e).
    mirror_x = eye[0] * light_height / (light_height + eye[2])
    assert x[np.argmax(specular)] == pytest.approx(mirror_x, abs=1e-3)
    assert specular.max() == pytest.approx(0.7, rel=1e-4)  # (V.R)^n = 1 there
    # Elsewhere it is k_s I (V.R)^n with V and R derived by hand.
    i = 1000
    l_dir = unit([0.0 - x[i], 0.0, light_height])
    v_dir = unit(eye - position[i])
    r_dir = 2 * l_dir[2] * np.array(UP) - l_dir
    assert specular[i] == pytest.approx(0.7 * max(np.dot(v_dir, r_dir), 0) ** 40, rel=1e-4)


def test_blinn_lobe_uses_the_half_vector():
    material = Material(ambient=0.0, diffuse=0.0, specular=1.0, shininess=10.0, lobe="blinn")
    p, n = one_point()
    l_dir, v_dir = unit([1.0, 0.0, 1.0]), unit([0.0, 1.0, 2.0])
    colour = shade(p, n, tuple(3.0 * v_dir), material, [DirectionalLight(tuple(-l_dir), 1.0)])[0, 0]
    assert colour == pytest.approx(unit(l_dir + v_dir)[2] ** 10, rel=1e-5)


def test_no_highlight_from_behind_and_no_clamping():
    material = Material(ambient=0.5, diffuse=1.0, specular=1.0, shininess=1.0)
    p, n = one_point()
    # Light below the surface, eye where its mirror image would be seen: no diffuse, no specular.
    colour = shade(p, n, (1.0, 0.0, -1.0), material, [DirectionalLight((1.0, 0.0, 1.0), 1.0), AmbientLight(0.2)])
    assert colour[0] == pytest.approx([0.1] * 3)
    # The lecture's sum is not clamped.
    bright = shade(p, n, (0, 0, 1), material, [DirectionalLight((0, 0, -1), 3.0), AmbientLight(2.0)])
    assert bright[0] == pytest.approx([0.5 * 2.0 + 3.0 * (1.0 + 1.0)] * 3)


def _spot_ring(angles_deg):
    """Points at distance 1 from a spot at the origin pointing +z, each facing the light."""
    a = np.radians(angles_deg)
    position = np.stack([np.sin(a), np.zeros_like(a), np.cos(a)], axis=1)
    return position, -position


def test_spot_cutoff_and_mitsuba_falloff():
    material = Material(ambient=0.0, diffuse=1.0, specular=0.0, shininess=1.0)
    angles = np.array([0.0, 10.0, 29.0, 31.0, 35.0, 39.0, 41.0, 60.0])
    position, normal = _spot_ring(angles)
    spot = SpotLight((0, 0, 0), (0, 0, 1), 1.0, cutoff_deg=40.0, beam_width_deg=30.0)
    own_falloff = Factors(light_shapes=True)  # the spot's own (Mitsuba) falloff, lecture units otherwise
    value = shade(position, normal, (0, 0, 0), material, [spot], own_falloff)[:, 0]
    expected = np.where(angles <= 30, 1.0, np.where(angles < 40, (40 - angles) / 10.0, 0.0))
    assert np.allclose(value, expected, atol=1e-4)
    # Default beam width: 0.75 of the cutoff (Mitsuba's).
    value = shade(position, normal, (0, 0, 0), material, [SpotLight((0, 0, 0), (0, 0, 1), 1.0, 40.0)],
                  own_falloff)[:, 0]
    assert np.allclose(value, np.clip((40 - angles) / 10.0, 0.0, 1.0), atol=1e-4)
    # The lecture's spot is OpenGL's cos^e with the hard cutoff, e the exponent closest to
    # Mitsuba's ramp in the mean square over the cone (evenly spaced in cos a): checked against a
    # brute-force search written here in NumPy, the ramp from its definition (1 inside 30
    # degrees, linear in angle to 0 at 40).
    e = spot.lecture_exponent
    cos_a = np.linspace(math.cos(math.radians(40.0)), 1.0, 401)
    ramp = np.clip((40.0 - np.degrees(np.arccos(cos_a))) / 10.0, 0.0, 1.0)

    def best(candidates):
        losses = np.mean((cos_a[None, :] ** candidates[:, None] - ramp[None, :]) ** 2, axis=1)
        return float(candidates[np.argmin(losses)])

    coarse = best(np.linspace(0.0, 128.0, 1281))  # steps of 0.1, then 1e-4 around the best
    assert e == pytest.approx(best(np.linspace(coarse - 0.1, coarse + 0.1, 2001)), abs=2e-3)
    value = shade(position, normal, (0, 0, 0), material, [spot])[:, 0]
    assert np.allclose(value, np.where(angles < 40, np.cos(np.radians(angles)) ** e, 0.0), atol=1e-5)


def test_spot_cutoff_and_opengl_falloff():
    material = Material(ambient=0.0, diffuse=1.0, specular=0.0, shininess=1.0)
    angles = np.array([0.0, 10.0, 25.0, 39.0, 41.0, 80.0])
    position, normal = _spot_ring(angles)
    spot = SpotLight((0, 0, 0), (0, 0, 2), 1.0, cutoff_deg=40.0, exponent=6.0)
    value = shade(position, normal, (0, 0, 0), material, [spot])[:, 0]
    assert np.allclose(value, np.where(angles < 40, np.cos(np.radians(angles)) ** 6, 0.0), atol=1e-5)
    # Cutoff 180: not a spotlight, even behind it.
    everywhere = SpotLight((0, 0, 0), (0, 0, 1), 1.0, cutoff_deg=180.0, exponent=6.0)
    position, normal = _spot_ring(np.array([0.0, 90.0, 170.0]))
    assert np.allclose(shade(position, normal, (0, 0, 0), material, [everywhere])[:, 0], 1.0, atol=1e-6)


def test_area_light_in_the_lecture_is_a_point_light_and_in_opengl_a_sum_of_point_lights():
    """The lecture simplifies an emitter's geometry to the trivial case: a point light of
    intensity L_e at the centre (unattenuated); OpenGL has S positional lights at the quadrature
    points, each L_e / S; with ``light_shapes`` (lecture units otherwise) those S points too."""
    material = Material(ambient=0.1, diffuse=0.6, specular=0.4, shininess=12.0)
    area = AreaLight.rectangle((0.2, 0.0, 3.0), (2.0, 0.0, 0.0), (0.0, -1.0, 0.0), (1.0, 0.5, 0.25), samples=16)
    points = [PointLight(tuple(q), tuple(c / 16 for c in area.radiance)) for q in area.sample_points()]
    centre = [PointLight(area.center, area.radiance)]
    rng = np.random.default_rng(2)
    position = rng.uniform(-1, 1, size=(50, 3)) * [2, 2, 0.2]
    normal = rng.normal(size=(50, 3)) * [0.3, 0.3, 1.0] + [0, 0, 1.5]
    eye = (0.5, -1.0, 4.0)
    for convention, equivalent in (("lecture", centre), ("opengl", points), (Factors(light_shapes=True), points)):
        a = shade(position, normal, eye, material, [area, AmbientLight(0.2)], convention)
        b = shade(position, normal, eye, material, equivalent + [AmbientLight(0.2)], convention)
        assert np.allclose(a, b, atol=1e-6), convention
    # One-sided: a point above the emitting side gets nothing from it.
    p, n = one_point((0.0, 0.0, 4.0), (0.0, 0.0, -1.0))
    assert np.allclose(shade(p, n, (0, 0, 5), material, [area]), 0.0)


# --------------------------------------------------------------------------------------
# Invalid input, degenerate geometry, output kinds
# --------------------------------------------------------------------------------------

def test_invalid_arguments_raise_value_error_naming_them():
    p, n = one_point()
    material = Material()
    with pytest.raises(ValueError, match="convention"):
        shade(p, n, (0, 0, 1), material, [], convention="pbr")
    with pytest.raises(ValueError, match="material"):
        shade(p, n, (0, 0, 1), {"diffuse": 1}, [])
    with pytest.raises(ValueError, match=r"lights\[1\]"):
        shade(p, n, (0, 0, 1), material, [AmbientLight(1), "sun"])
    with pytest.raises(ValueError, match="position"):
        shade(np.zeros((4, 2)), n, (0, 0, 1), material, [])
    with pytest.raises(ValueError, match="normal"):
        shade(p, np.zeros((2, 3)), (0, 0, 1), material, [])
    with pytest.raises(ValueError, match="eye"):
        shade(p, n, (0, 0, float("nan")), material, [])
    with pytest.raises(ValueError, match="shininess"):
        shade(p, n, (0, 0, 1), Material(shininess=200.0), [], convention="opengl")
    with pytest.raises(ValueError, match=r"lights\[0\].exponent"):
        shade(p, n, (0, 0, 1), material, [SpotLight((0, 0, 1), (0, 0, -1), 1, 30, exponent=300)], "opengl")


ALL_LIGHTS = [AmbientLight(0.3), DirectionalLight((0, 0, -1), 0.5), PointLight((0, 0, 0), 1.0),
              SpotLight((0, 0, 0), (0, 0, 1), 1.0, 30.0), SpotLight((0, 0, 0), (0, 0, 1), 1.0, 30.0, exponent=2),
              AreaLight.disk((0, 0, 0), 0.5, (0, 0, -1), 1.0, samples=8)]


@pytest.mark.parametrize("convention", ["lecture", "opengl", "physical"])
def test_degenerate_input_gives_black_never_nan(convention):
    material = Material(0.2, 0.5, 0.5, 0.0)
    position = np.array([[0, 0, 0], [0, 0, 0], [1, 0, 0], [0, 0, 2], [0, 0, 0]], dtype=float)
    normal = np.array([[0, 0, 0], [0, 0, 1], [0, 0, 0], [0, 0, 1], [1e-30, 0, 0]], dtype=float)
    eye = np.array([[0, 0, 1], [0, 0, 0], [0, 0, 1], [0, 0, 2], [0, 0, 1]], dtype=float)  # eye at the point too
    colour = shade(position, normal, eye, material, ALL_LIGHTS, convention)  # lights at the point itself
    assert np.all(np.isfinite(colour))
    assert np.all(colour[0] == 0.0) and np.all(colour[2] == 0.0)  # zero normals: black


def test_output_kind_follows_input_kind():
    material = Material()
    p, n = one_point()
    numpy_out = shade(p, n, (0, 0, 1), material, [PointLight((0, 0, 1), 1)])
    assert isinstance(numpy_out, np.ndarray) and numpy_out.shape == (1, 3)
    jit_out = shade(mi.Point3f(p.T), mi.Vector3f(n.T), mi.Point3f(0, 0, 1), material, [PointLight((0, 0, 1), 1)])
    assert isinstance(jit_out, mi.Color3f) and dr.width(jit_out) == 1
    assert np.allclose(np.array(jit_out).T, numpy_out)


# --------------------------------------------------------------------------------------
# OpenGL 2.1 fixed-function lighting against a test oracle transcribed from the spec
# --------------------------------------------------------------------------------------

def opengl_reference(position, normal, eye, material, lights, global_ambient):
    """TEST ORACLE: OpenGL 2.1 spec section 2.14.1, the lighting equation as printed, in scalar
    float64 Python, written from the spec text independently of phongvsphys.model:

        c = e_cm + a_cm a_cs + sum_i (att_i)(spot_i)[a_cm a_cli + (n (.) VP_pli) d_cm d_cli
                                                    + (f_i)(n (.) h^_i)^s_rm s_cm s_cli]

    x (.) y = max(x . y, 0); VP_pli unit vector from the vertex to the light (for w = 0, the
    light's xyz direction); h_i = VP_pli + VP_e (local viewer), h^_i its normalisation;
    f_i = 1 if n (.) VP_pli != 0 else 0; att_i = 1/(k0 + k1 |VP_pli| + k2 |VP_pli|^2) for
    w != 0, else 1; spot_i = (P_pli V (.) s^_dli)^s_rli if c_rli != 180 and P_pli V . s^_dli >=
    cos(c_rli), 0 if c_rli != 180 and less, 1 if c_rli = 180; 0^0 = 1 (section 2.1.1); the
    result is clamped to [0, 1] (section 2.14.7 says so for the colour). Only the normalised
    normal is used (GL_NORMALIZE enabled).
    """
    def dot(a, b):
        return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]

    def odot(a, b):
        return max(dot(a, b), 0.0)

    def normalized(a):
        length = math.sqrt(dot(a, a))
        return [x / length for x in a]

    n = normalized(normal)
    vp_e = normalized([eye[k] - position[k] for k in range(3)])
    colour = [material.emission[k] + material.ambient[k] * global_ambient[k] for k in range(3)]
    for light in lights:
        if isinstance(light, AmbientLight):
            continue
        if isinstance(light, DirectionalLight):
            vp = normalized([-c for c in light.direction])  # P_pli = (-direction, 0)
            att, spot = 1.0, 1.0
        else:
            to_light = [light.position[k] - position[k] for k in range(3)]
            distance = math.sqrt(dot(to_light, to_light))
            vp = [c / distance for c in to_light]
            k0, k1, k2 = light.attenuation
            att = 1.0 / (k0 + k1 * distance + k2 * distance * distance)
            spot = 1.0
            if isinstance(light, SpotLight) and light.cutoff_deg != 180.0:
                s_hat = normalized(light.direction)
                pv = [-c for c in vp]
                exponent = light.exponent if light.exponent is not None else 0.0
                if dot(pv, s_hat) >= math.cos(math.radians(light.cutoff_deg)):
                    spot = odot(pv, s_hat) ** exponent
                else:
                    spot = 0.0
        h = normalized([vp[k] + vp_e[k] for k in range(3)])
        f = 1.0 if odot(n, vp) != 0.0 else 0.0
        specular_power = odot(n, h) ** material.shininess  # Python: 0.0 ** 0.0 == 1.0, as the spec
        for k in range(3):
            colour[k] += att * spot * (material.ambient[k] * light.ambient[k]
                                       + odot(n, vp) * material.diffuse[k] * light.intensity[k]
                                       + f * specular_power * material.specular[k] * light.specular[k])
    return [min(max(c, 0.0), 1.0) for c in colour]


def _random_gl_scene(rng):
    def colour():
        return tuple(rng.uniform(0.0, 1.0, 3)) if rng.random() < 0.7 else float(rng.uniform(0, 1))

    def exponent():
        return 0.0 if rng.random() < 0.2 else float(rng.uniform(0.0, 128.0))

    material = Material(colour(), colour(), colour(), exponent(), emission=tuple(rng.uniform(0, 0.2, 3)),
                        lobe=rng.choice(["phong", "blinn"]))
    lights = []
    if rng.random() < 0.6:
        lights.append(AmbientLight(colour()))
    for _ in range(rng.integers(1, 5)):
        kind = rng.integers(0, 3)
        extra = dict(ambient=tuple(rng.uniform(0, 0.3, 3)), specular=colour() if rng.random() < 0.5 else None)
        attenuation = (float(rng.uniform(0.2, 1.5)), float(rng.uniform(0, 0.5)), float(rng.uniform(0, 0.3)))
        if kind == 0:
            lights.append(DirectionalLight(tuple(rng.normal(size=3)), colour(), **extra))
        elif kind == 1:
            lights.append(PointLight(tuple(rng.uniform(-3, 3, 3)), colour(), attenuation=attenuation, **extra))
        else:
            cutoff = 180.0 if rng.random() < 0.2 else float(rng.uniform(5.0, 90.0))
            spot_exponent = None if rng.random() < 0.2 else exponent()
            lights.append(SpotLight(tuple(rng.uniform(-3, 3, 3)), tuple(rng.normal(size=3)), colour(), cutoff,
                                    exponent=spot_exponent, attenuation=attenuation, **extra))
    return material, lights


def test_opengl_matches_the_spec_oracle_on_random_inputs():
    rng = np.random.default_rng(2024)
    count = 400
    worst = 0.0
    for scene in range(12):
        material, lights = _random_gl_scene(rng)
        position = rng.uniform(-1.0, 1.0, size=(count, 3))
        normal = rng.normal(size=(count, 3))
        eye = rng.uniform(-4.0, 4.0, size=(count, 3))
        got = shade(position.astype(np.float32), normal.astype(np.float32), eye.astype(np.float32),
                    material, lights, convention="opengl")
        ambient = [light.intensity for light in lights if isinstance(light, AmbientLight)]
        global_ambient = tuple(np.sum(ambient, axis=0)) if ambient else (0.2, 0.2, 0.2)
        # The oracle sees the same float32-rounded inputs.
        p32, n32, e32 = (a.astype(np.float32).astype(np.float64) for a in (position, normal, eye))
        expected = np.array([opengl_reference(p32[i], n32[i], e32[i], material, lights, global_ambient)
                             for i in range(count)])
        worst = max(worst, float(np.abs(got - expected).max()))
        assert np.abs(got - expected).max() <= 1e-5, f"scene {scene}: {material}, {lights}"
    assert worst > 0.0  # the comparison really compared float32 against float64 values


def test_opengl_defaults_and_clamping():
    p, n = one_point()
    # No AmbientLight: glLightModel's global ambient 0.2; glMaterial defaults: ambient 0.2, diffuse 0.8.
    assert shade(p, n, (0, 0, 1), Material(), [], "opengl")[0] == pytest.approx([0.04] * 3)
    # The sum is clamped to 1; the lecture's is not.
    bright = [DirectionalLight((0, 0, -1), 5.0)]
    assert shade(p, n, (0, 0, 1), Material(), bright, "opengl")[0] == pytest.approx([1.0] * 3)
    assert shade(p, n, (0, 0, 1), Material(), bright, "lecture")[0] == pytest.approx([4.0] * 3)
    # Attenuation also scales the light's ambient term, for positional lights only.
    dark = Material(ambient=1.0, diffuse=0.0, specular=0.0, shininess=0.0)
    point = PointLight((0, 0, -2), 1.0, attenuation=(0.0, 0.0, 1.0), ambient=0.4)
    assert shade(p, n, (0, 0, 1), dark, [AmbientLight(0), point], "opengl")[0] == pytest.approx([0.1] * 3)
    sun = DirectionalLight((0, 0, 1), 1.0, ambient=0.4)
    assert shade(p, n, (0, 0, 1), dark, [AmbientLight(0), sun], "opengl")[0] == pytest.approx([0.4] * 3)


# --------------------------------------------------------------------------------------
# Physical convention against Mitsuba's emitters and the phong BSDF
# --------------------------------------------------------------------------------------

def _mitsuba_direct(bsdf, emitter, position, normal, eye):
    """Mitsuba's one-light direct illumination at given points: emitter sample x BSDF eval."""
    count = position.shape[0]
    si = dr.zeros(mi.SurfaceInteraction3f, count)
    si.p = mi.Point3f(position.T)
    n = dr.normalize(mi.Normal3f(normal.T))
    si.n = n
    si.sh_frame = mi.Frame3f(n)
    si.wi = si.sh_frame.to_local(dr.normalize(mi.Point3f(eye) - si.p))
    ds, emitted = emitter.sample_direction(si, mi.Point2f(0.5, 0.5))
    value = bsdf.eval(mi.BSDFContext(), si, si.sh_frame.to_local(ds.d))
    return np.array(value * emitted).T


@pytest.mark.parametrize("lobe", ["phong", "blinn"])
def test_physical_matches_mitsuba_emitters_and_the_phong_bsdf(lobe):
    rng = np.random.default_rng(7)
    count = 300
    position = rng.uniform(-1, 1, size=(count, 3)) * [1, 1, 0.1]
    normal = rng.normal(size=(count, 3)) * [0.4, 0.4, 1] + [0, 0, 1.2]
    eye = (0.3, -0.5, 3.0)
    kd, ks, n = (0.5, 0.3, 0.2), (0.3, 0.4, 0.45), 25.0  # max(k_d) + max(k_s) <= 1: no plugin rescaling
    material = Material(0.0, kd, ks, n, lobe=lobe)
    bsdf = mi.load_dict({"type": "phong", "diffuse_reflectance": {"type": "rgb", "value": kd},
                         "specular_reflectance": {"type": "rgb", "value": ks}, "exponent": n, "lobe": lobe})
    cases = [
        (PointLight((0.5, 0.2, 2.0), (3.0, 2.0, 1.0), attenuation=(1.0, 2.0, 3.0)),  # attenuation ignored
         {"type": "point", "position": [0.5, 0.2, 2.0], "intensity": {"type": "rgb", "value": [3.0, 2.0, 1.0]}}),
        (DirectionalLight((0.3, 0.2, -1.0), 1.5),
         {"type": "directional", "direction": [0.3, 0.2, -1.0], "irradiance": 1.5}),
        (SpotLight((0.2, 0.1, 2.0), (0.0, 0.0, -1.0), 4.0, 25.0, beam_width_deg=12.0),
         {"type": "spot", "cutoff_angle": 25.0, "beam_width": 12.0, "intensity": 4.0,
          "to_world": mi.ScalarTransform4f().look_at(origin=[0.2, 0.1, 2.0], target=[0.2, 0.1, 0.0], up=[0, 1, 0])}),
    ]
    for light, emitter_dict in cases:
        got = shade(position, normal, eye, material, [light], "physical")
        expected = _mitsuba_direct(bsdf, mi.load_dict(emitter_dict), position, normal, eye)
        assert np.abs(got - expected).max() <= 1e-4 * max(1.0, np.abs(expected).max()), type(light).__name__
        assert np.abs(expected).max() > 0.05  # the case really lights the points


def test_physical_disk_light_matches_the_analytic_irradiance():
    # Under the centre of a parallel disk of radius R at height h: E = pi L R^2 / (h^2 + R^2).
    radius, height, radiance = 1.5, 2.0, 3.0
    material = Material(0.0, 0.6, 0.0, 1.0)
    disk = AreaLight.disk((0, 0, height), radius, (0, 0, -1), radiance, samples=1024)
    p, n = one_point()
    got = shade(p, n, (0, 0, 1), material, [disk], "physical")[0]
    expected = 0.6 / math.pi * math.pi * radiance * radius ** 2 / (height ** 2 + radius ** 2)
    assert got == pytest.approx([expected] * 3, rel=2e-3)


def test_physical_small_area_light_is_a_point_light_of_intensity_radiance_times_area():
    material = Material(0.0, 0.5, 0.5, 10.0)
    rng = np.random.default_rng(3)
    position = rng.uniform(-1, 1, size=(40, 3)) * [1, 1, 0]
    normal = np.tile(UP, (40, 1))
    tilt = unit([0.3, 0.0, -1.0])  # the small panel faces down, tilted: intensity L A cos(theta_e)
    panel = AreaLight.disk((0.2, 0.0, 6.0), 0.02, tuple(tilt), 2.0, samples=16)
    got = shade(position, normal, (1, 1, 3), material, [panel], "physical")
    to_points = position - np.array([0.2, 0.0, 6.0])
    cos_emitter = (to_points @ tilt) / np.linalg.norm(to_points, axis=1)
    point_results = [shade(position[i:i + 1], normal[i:i + 1], (1, 1, 3), material,
                           [PointLight((0.2, 0.0, 6.0), 2.0 * panel.area * cos_emitter[i])], "physical")[0]
                     for i in range(0, 40, 8)]
    assert np.allclose(got[::8], point_results, rtol=1e-3)


def test_physical_constant_environment_is_its_unoccluded_response():
    kd, ks = 0.4, 0.5
    p, n = one_point()
    for lobe in ("phong", "blinn"):
        material = Material(0.9, kd, ks, 30.0, lobe=lobe)  # k_a is not used physically
        # Looking straight down the normal: the normalised lobe's albedo is 1, so L (k_d + k_s).
        assert shade(p, n, (0, 0, 2), material, [AmbientLight(2.0)], "physical")[0] == \
            pytest.approx([2.0 * (kd + ks)] * 3, rel=1e-3)
        # From below the surface: nothing (one-sided BSDF).
        assert np.all(shade(p, n, (0, 0, -2), material, [AmbientLight(2.0)], "physical") == 0.0)
    # At 60 degrees the mirror lobe with n = 1000 loses nothing under the horizon, so its albedo
    # is (n+2)/(2 pi) int cos^n(a) (N.L) dL = E_lobe[(N.L)] (n+2)/(n+1) = cos 60 exactly:
    # the lobe's mean of cos a, (n+1)/(n+2), cancels the normalisation's ratio.
    material = Material(0.0, 0.0, 1.0, 1000.0)
    grazing = shade(p, n, (math.sqrt(3), 0, 1), material, [AmbientLight(1.0)], "physical")[0, 0]
    assert grazing == pytest.approx(0.5, rel=2e-4)


@pytest.mark.slow
@pytest.mark.parametrize("lobe", ["phong", "blinn"])
def test_specular_albedo_matches_a_brute_force_hemisphere_quadrature(lobe):
    n = 8.0
    cos_view = np.array([1.0, 0.8, 0.4, 0.1])
    got = np.array(model.specular_albedo(lobe, mi.Float(cos_view), n))
    # Independent float64 midpoint rule over (theta, phi) of the raw lobe formula.
    theta = (np.arange(1200) + 0.5) / 1200 * (math.pi / 2)
    phi = (np.arange(2400) + 0.5) / 2400 * (2 * math.pi)
    t, f = np.meshgrid(theta, phi, indexing="ij")
    light = np.stack([np.sin(t) * np.cos(f), np.sin(t) * np.sin(f), np.cos(t)])
    d_omega = np.sin(t) * (math.pi / 2 / 1200) * (2 * math.pi / 2400)
    for k, c in enumerate(cos_view):
        view = np.array([math.sqrt(1 - c * c), 0.0, c])
        if lobe == "phong":
            reflected = 2 * light[2] * np.array([0, 0, 1.0])[:, None, None] - light
            cosine = np.einsum("i,ijk->jk", view, reflected)
            norm = (n + 2) / (2 * math.pi)
        else:
            half = light + view[:, None, None]
            cosine = half[2] / np.linalg.norm(half, axis=0)
            norm = (n + 2) * (n + 4) / (8 * math.pi * (2 ** (-n / 2) + n))
        reference = np.sum(norm * np.maximum(cosine, 0) ** n * light[2] * d_omega)
        assert got[k] == pytest.approx(reference, abs=2e-4), (lobe, c)


# --------------------------------------------------------------------------------------
# Visibility and kernel reuse
# --------------------------------------------------------------------------------------

def test_visibility_is_called_once_per_light_with_flattened_area_samples():
    calls = []

    def half_blocked(points, to_light, distance):
        calls.append((dr.width(points), dr.width(to_light), dr.width(distance)))
        return points.x > 0.0  # only points (or point-sample pairs) with x > 0 see the light

    material = Material(0.0, 1.0, 0.0, 1.0)
    position = np.array([[-1.0, 0, 0], [1.0, 0, 0]])
    normal = np.tile(UP, (2, 1))
    lights = [AmbientLight(0.5), PointLight((0, 0, 1), 1.0), DirectionalLight((0, 0, -1), 1.0),
              AreaLight.rectangle((0, 0, 2), (1, 0, 0), (0, -1, 0), 1.0, samples=9)]
    colour = shade(position, normal, (0, 0, 3), material, lights, "physical", visibility=half_blocked)
    assert calls == [(2, 2, 2), (2, 2, 2), (18, 18, 18)]
    ambient_only = shade(position, normal, (0, 0, 3), material, lights[:1], "physical")
    assert np.all(ambient_only > 0.0)
    assert colour[0] == pytest.approx(ambient_only[0], rel=1e-6)  # blocked: the ambient term stays
    unshadowed = shade(position, normal, (0, 0, 3), material, lights, "physical")
    assert colour[1] == pytest.approx(unshadowed[1], rel=1e-6) and np.all(colour[1] > ambient_only[1] + 0.1)


def _jit_kernels():
    """The JIT kernels launched since the last call (reading the history clears it)."""
    return [k for k in dr.kernel_history() if k["type"] == dr.KernelType.JIT]


@pytest.mark.parametrize("convention", ["lecture", "opengl", "physical"])
def test_new_light_and_material_values_reuse_the_compiled_kernels(convention):
    rng = np.random.default_rng(5)
    position = mi.Point3f(rng.uniform(-1, 1, size=(3, 64)))
    normal = mi.Vector3f(rng.normal(size=(3, 64)))

    def scene(k):
        lights = [AmbientLight(0.1 * k), DirectionalLight((0.1 * k, 0.2, -1.0), 0.3 + 0.1 * k),
                  PointLight((k, 1.0, 2.0), (1.0, 0.5 * k, 0.2), attenuation=(1.0, 0.1 * k, 0.0)),
                  SpotLight((0, k, 2), (0.1, 0.0, -1.0), 2.0, 20.0 + k, beam_width_deg=5.0 + k),
                  SpotLight((k, 0, 2), (0.0, 0.1, -1.0), 2.0, 30.0 + k, exponent=1.0 + k),
                  AreaLight.rectangle((0, 0, 1.5 + k), (1, 0, 0), (0, -1 - k, 0), 0.5 * k, samples=8)]
        material = Material(0.1 * k, 0.2 * k, 0.1 + 0.05 * k, 10.0 + k, emission=0.01 * k)
        return lights, material, mi.Point3f(0.5 * k, -1.0, 3.0)

    dr.set_flag(dr.JitFlag.KernelHistory, True)
    try:
        dr.kernel_history_clear()
        lights, material, eye = scene(1)
        first = shade(position, normal, eye, material, lights, convention)
        dr.eval(first)
        first_hashes = {k["hash"] for k in _jit_kernels()}
        lights, material, eye = scene(2)
        second = shade(position, normal, eye, material, lights, convention)
        dr.eval(second)
        kernels = _jit_kernels()
        # The same kernels, found in the in-memory cache: neither compiled nor loaded from disk.
        assert kernels and {k["hash"] for k in kernels} <= first_hashes
        assert all(k["cache_hit"] and not k["cache_disk"] for k in kernels)
        assert not np.allclose(np.array(first), np.array(second))  # the new values were used
        # Control: a structural change (seven directional lights) gives a kernel of another
        # hash, so this check can fail.
        dr.eval(shade(position, normal, eye, material, [DirectionalLight((0, 0, -1), 0.1)] * 7, convention))
        assert not {k["hash"] for k in _jit_kernels()} <= first_hashes
    finally:
        dr.set_flag(dr.JitFlag.KernelHistory, False)


# --------------------------------------------------------------------------------------
# The environment estimator against closed forms
# --------------------------------------------------------------------------------------

def _points_under_the_sky(count=256, seed=3):
    """Points on the plane z = 0 with normal +z, viewed from random directions above."""
    rng = np.random.default_rng(seed)
    position = np.column_stack([rng.uniform(-1, 1, count), rng.uniform(-1, 1, count), np.zeros(count)])
    view = rng.normal(size=(count, 3))
    view[:, 2] = np.abs(view[:, 2]) + 0.3
    eye = position + 3.0 * view / np.linalg.norm(view, axis=1, keepdims=True)
    return position, np.tile(UP, (count, 1)), eye


def _nothing_blocks(points, to_light, distance):
    return dr.full(mi.Bool, True, dr.width(points))


def test_the_occluded_environment_with_nothing_in_the_way_is_the_unoccluded_closed_form():
    """Monte Carlo (the BSDF's mixture sampling) of ``I_a int f (N.L) dL`` with every direction
    visible equals its closed form, ``I_a s (k_d + k_s a(N.V))`` (the tabulated albedo of the
    normalised lobe), to within the estimate's own noise: the estimator is unbiased."""
    position, normal, eye = _points_under_the_sky()
    material = Material(0.3, (0.5, 0.3, 0.2), 0.4, 30.0, lobe="blinn")
    light = [AmbientLight((1.0, 0.8, 0.6))]
    closed = shade(position, normal, eye, material, light, Factors(environment=True))
    estimate = shade(position, normal, eye, material, light, Factors(environment=True, occlusion=True),
                     visibility=_nothing_blocks, seed=1, env_samples=4096)
    # Per point the estimate is within 2.5% (its noise at 4096 samples); over the 256 points
    # its mean is within 3e-4 of the closed form for three seeds (1, 5, 9): 2e-3 leaves room.
    assert np.all(closed > 0.05)
    np.testing.assert_allclose(estimate.mean(axis=0), closed.mean(axis=0), rtol=2e-3)
    assert np.abs(estimate - closed).max() < 0.05 * closed.max()


def test_a_half_space_blocker_leaves_half_of_the_ambient_light():
    """Without the environment factor, occlusion scales ``k_a I_a`` by the visible fraction
    ``(1/pi) int V (N.L) dL``. A blocker of every direction with x > 0 hides exactly half of
    the cosine-weighted hemisphere (by symmetry about the plane x = 0), whatever the BSDF's
    sampling: the fraction is 0.5."""
    position, normal, eye = _points_under_the_sky()
    material = Material(0.3, 0.5, 0.4, 30.0, lobe="phong")
    light = [AmbientLight(1.0)]

    def wall_at_positive_x(points, to_light, distance):
        return to_light.x <= 0.0

    lecture = shade(position, normal, eye, material, light)
    occluded = shade(position, normal, eye, material, light, Factors(occlusion=True),
                     visibility=wall_at_positive_x, seed=2, env_samples=1024)
    np.testing.assert_allclose(lecture, 0.3)  # k_a I_a
    assert float(occluded.mean()) == pytest.approx(0.15, rel=1e-2)
    everything = shade(position, normal, eye, material, light, Factors(occlusion=True),
                       visibility=_nothing_blocks, seed=2, env_samples=1024)
    assert float(everything.mean()) == pytest.approx(0.3, rel=1e-2)


@pytest.mark.parametrize("names", [(), ("radiometric",), ("inverse_square", "shadows"),
                                   ("normalised_lobe", "environment", "light_shapes"), Factors.names()])
def test_factors_switched_in_the_kernel_equal_factors_decided_in_python(names):
    """``traced=True`` switches each factor by a select inside one compiled kernel (what the
    Shapley values' 128 combinations share); it must give what deciding the same factors in
    Python gives, term by term, under every kind of light."""
    rng = np.random.default_rng(11)
    position = rng.uniform(-1, 1, size=(64, 3))
    normal = rng.normal(size=(64, 3))
    material = Material(0.2, (0.6, 0.4, 0.3), 0.3, 25.0, lobe="blinn")
    lights = [AmbientLight(0.3), PointLight((0.5, 2.0, 2.0), 6.0, attenuation=(1.0, 0.1, 0.05)),
              SpotLight((0.0, 3.0, 0.5), (0.0, -1.0, 0.0), 8.0, cutoff_deg=40.0, beam_width_deg=25.0),
              DirectionalLight((-0.3, -1.0, -0.4), 0.8),
              AreaLight.rectangle((0.0, 0.0, 2.5), (0.5, 0.0, 0.0), (0.0, 0.5, 0.0), 3.0, samples=16)]

    def half_blocked(points, to_light, distance):
        return points.x + to_light.y > 0.0

    decided = shade(position, normal, (0.0, 0.5, 4.0), material, lights, Factors.from_names(names),
                    visibility=half_blocked)
    traced = shade(position, normal, (0.0, 0.5, 4.0), material, lights, Factors.from_names(names, traced=True),
                   visibility=half_blocked)
    np.testing.assert_allclose(traced, decided, rtol=1e-5, atol=1e-6)
