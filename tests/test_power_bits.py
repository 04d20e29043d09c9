"""The lecture's ``((cosine)+)^n`` for an integer n by binary exponentiation
(model.clamped_power_bits), against NumPy's power (float64) and model.clamped_power, and the
evaluator using it: same image, one kernel for every integer shininess."""

import phongvsphys  # noqa: F401  (first: libLLVM choice)

import drjit as dr
import mitsuba as mi
import numpy as np
import pytest

from phongvsphys import model


@pytest.fixture(scope="module", autouse=True)
def variant():
    phongvsphys.set_variant("llvm_ad_rgb")


def test_exponent_bits():
    assert model.exponent_bits(0) == (False,) * model.POWER_BITS
    assert model.exponent_bits(32.0) == tuple(i == 5 for i in range(model.POWER_BITS))
    assert sum(b << i for i, b in enumerate(model.exponent_bits(255))) == 255
    for value in (0.5, 20.25, -1.0, 256.0, float("inf"), float("nan")):
        assert model.exponent_bits(value) is None


@pytest.mark.parametrize("exponent", [0, 1, 2, 7, 32, 100, 128, 255])
def test_binary_power_matches_numpy(exponent):
    cosine = np.concatenate([np.linspace(-1.0, 1.0, 1001), [1e-30, 1e-8, 0.999999, 1.0, 1.5]]).astype(np.float32)
    bits = [dr.opaque(mi.Bool, b) for b in model.exponent_bits(exponent)]
    value = np.asarray(model.clamped_power_bits(mi.Float(cosine), bits), dtype=np.float64)
    c = np.clip(cosine.astype(np.float64), 0.0, 1.0)
    expected = np.where(cosine > 0.0, c ** exponent, 0.0)
    # A float32 power's relative error grows like n ulp (each squaring doubles the error so far;
    # exp2(n log2 x) multiplies log2's by n): the bound is 2 n 2^-24, the same for both methods.
    bound = 2.0 * max(exponent, 1) * 2.0 ** -24
    np.testing.assert_allclose(value, expected, rtol=bound, atol=1e-37)
    # and clamped_power (exp2 / log2) gives the same, to that error and its own few ulp
    reference = np.asarray(model.clamped_power(mi.Float(cosine), mi.Float(float(exponent))), dtype=np.float64)
    np.testing.assert_allclose(value, reference, rtol=2.0 * bound + 8.0 * 2.0 ** -24, atol=1e-33)


def test_evaluator_uses_one_kernel_for_integer_shininess():
    from phongvsphys.lights import Material, PointLight
    from phongvsphys.render.evaluator import shade

    rng = np.random.default_rng(1)
    position = rng.uniform(-1.0, 1.0, (257, 3)).astype(np.float32)
    position[:, 2] = 0.0
    normal = np.tile([0.0, 0.0, 1.0], (257, 1)).astype(np.float32)
    light = PointLight((0.3, 0.2, 2.0), (1.0, 0.9, 0.8), attenuation=(1.0, 0.1, 0.01))
    images = {}
    dr.set_flag(dr.JitFlag.KernelHistory, True)
    try:
        for shininess in (32.0, 7.0, 32.5):
            dr.kernel_history()
            images[shininess] = shade(position, normal, (0.1, -0.2, 3.0),
                                      Material(diffuse=0.5, specular=0.4, shininess=shininess), [light])
            jit = [k for k in dr.kernel_history() if k["type"] == dr.KernelType.JIT]
            images[shininess, "ops"] = jit[-1]["operation_count"]
    finally:
        dr.set_flag(dr.JitFlag.KernelHistory, False)
    # 32 and 7 share the binary kernel (same operation count), 32.5 takes exp2 / log2 (more).
    assert images[32.0, "ops"] == images[7.0, "ops"] < images[32.5, "ops"]
    # The NumPy oracle of the lecture's equation (bench.numpy_lecture) agrees.
    from phongvsphys.bench import numpy_lecture

    for shininess in (32.0, 7.0):
        expected = numpy_lecture(position, normal, (0.1, -0.2, 3.0),
                                 Material(diffuse=0.5, specular=0.4, shininess=shininess), [light])
        np.testing.assert_allclose(images[shininess], expected, rtol=1e-4, atol=1e-6)
