"""The formulas of phongvsphys.model against closed forms."""

import math

import drjit as dr
import mitsuba as mi
import numpy as np
import pytest

from phongvsphys import model


def vec(*xyz):
    return mi.Vector3f(*xyz)


def test_reflection_vector_obeys_the_law_of_reflection():
    rng = np.random.default_rng(1)
    n = rng.normal(size=(1000, 3)); n /= np.linalg.norm(n, axis=1, keepdims=True)
    l = rng.normal(size=(1000, 3)); l /= np.linalg.norm(l, axis=1, keepdims=True)
    N, L = vec(*n.T), vec(*l.T)
    R = model.reflect(L, N)
    # Equal angles with N, unit length, coplanar with N and L.
    assert dr.allclose(dr.dot(R, N), dr.dot(L, N), atol=1e-5)
    assert dr.allclose(dr.norm(R), 1.0, atol=1e-5)
    assert dr.allclose(dr.dot(dr.cross(N, L), R), 0.0, atol=1e-5)


def test_blinn_normalization_closed_form_and_limits():
    assert model.blinn_normalization(0.0) == pytest.approx(1 / math.pi)
    # Tends to the (n+8)/(8 pi) approximation for large n.
    for n in (100.0, 1000.0):
        assert model.blinn_normalization(n) == pytest.approx(model.blinn_normalization_approx(n), rel=0.03)
    assert model.phong_normalization(0.0) == pytest.approx(1 / math.pi)


def test_blinn_normalization_integrates_to_one_at_normal_incidence():
    """integral over the hemisphere of (n.h)^n norm cos(theta_o) d omega = 1 for V = N."""
    res = 4000
    theta = (np.arange(res) + 0.5) / res * (math.pi / 2)
    for n in (0.0, 1.0, 10.0, 100.0):
        # V = N: the half vector makes the angle theta/2 with N.
        integrand = np.cos(theta / 2) ** n * np.cos(theta) * np.sin(theta) * 2 * math.pi
        total = integrand.sum() * (math.pi / 2 / res) * float(model.blinn_normalization(n))
        assert total == pytest.approx(1.0, rel=1e-3), n


def test_clamped_power_is_safe():
    c = mi.Float([-1.0, 0.0, 1e-20, 0.5, 1.0])
    for n in (0.0, 1.0, 1e5):
        v = model.clamped_power(c, n)
        assert dr.all(dr.isfinite(v))
        assert v[0] == 0 and v[1] == 0 and v[4] == pytest.approx(1.0)
    assert model.clamped_power(mi.Float(0.5), 0.0)[0] == pytest.approx(1.0)


def test_distance_attenuation():
    d = mi.Float([0.0, 1.0, 2.0, 10.0])
    assert dr.allclose(model.distance_attenuation(d, 1.0, 0.5, 0.25), 1 / (1 + 0.5 * np.array([0, 1, 2, 10.0]) + 0.25 * np.array([0, 1, 4, 100.0])))
    assert dr.allclose(model.distance_attenuation(mi.Float(2.0), 0.0, 0.0, 1.0), 0.25)


def test_spot_falloffs():
    angles = np.radians([0.0, 10.0, 15.0, 19.9, 20.1, 60.0])
    c = mi.Float(np.cos(angles))
    ogl = np.array(model.spot_falloff_opengl(c, 20.0, 2.0))
    assert np.allclose(ogl[:4], np.cos(angles[:4]) ** 2, rtol=1e-5) and np.all(ogl[4:] == 0)
    assert np.all(np.array(model.spot_falloff_opengl(c, 180.0, 2.0)) == 1.0)
    mit = np.array(model.spot_falloff_mitsuba(c, math.radians(20.0), math.radians(15.0)))
    assert np.allclose(mit[:3], 1.0)
    assert mit[3] == pytest.approx((20.0 - 19.9) / 5.0, rel=1e-2)
    assert np.all(mit[4:] == 0)


def test_cosine_power_sampling_density():
    """Mean of cos over samples of the cos^n lobe is (n+1)/(n+2) (closed form)."""
    rng = mi.PCG32(size=200_000, initstate=4)
    for n in (1.0, 10.0, 100.0):
        d, pdf = model.sample_cosine_power(mi.Point2f(rng.next_float32(), rng.next_float32()), n)
        assert dr.allclose(dr.norm(d), 1.0, atol=1e-5)
        mean_cos = float(np.mean(np.array(d.z, dtype=np.float64)))
        assert mean_cos == pytest.approx((n + 1) / (n + 2), abs=2e-3)
        assert dr.allclose(pdf, model.cosine_power_pdf(d.z, n), rtol=1e-4)


def test_half_vector_jacobian():
    assert model.half_vector_jacobian(mi.Float(1.0))[0] == pytest.approx(0.25)
