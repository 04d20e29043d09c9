"""The ``opengl`` convention against a real OpenGL implementation: Mesa's fixed-function
lighting, run headless through OSMesa (Debian ``libosmesa6``) and PyOpenGL.

Every point is drawn as a GL_POINT in feedback mode (``GL_3D_COLOR``), which hands back
the lit vertex colour as floats, before any framebuffer quantisation. Everything is given
in eye space (modelview = identity, so the eye is the origin with a local viewer),
``GL_NORMALIZE`` off with unit normals, one-sided, single colour, colour material off;
the projection is a large glOrtho so that no point is clipped out of the feedback.

Mesa deviates from the spec in one corner, excluded from the random comparison and pinned
down by :func:`test_mesa_shininess_zero_with_attenuated_light_is_a_mesa_bug`: material
shininess exactly 0 together with a light that Mesa calls "attenuated" (attenuation not
(1, 0, 0), or spot cutoff not 180). There the spec (OpenGL 2.1, section 2.14.1, with
0^0 = 1 from section 2.1.1) gives the specular factor ``f_i (N.H)+^0 = 1`` wherever
N.L > 0; Mesa's generated vertex program (``ffvertex_prog.c``, ``build_lighting``: with
``material_shininess_is_zero`` it writes ``DP3 dots, N, VPpli`` to all four components,
then the attenuated path runs ``LIT`` on ``dots``, whose w is meant to hold the shininess)
gives ``(N.L)^(N.L)`` instead. phongvsphys follows the spec there (see the spec-oracle
test in test_evaluator.py).

Mesa runs in a child process (``tests/mesa_worker.py``): libOSMesa links libLLVM 15 while
drjit runs on libLLVM 19, and two LLVMs in one process clash.

Mesa and PyOpenGL are needed: without them this module is skipped with the reason (marker
``needs_osmesa``; ``.ci/setup.sh`` installs libosmesa6, the ``test`` extra PyOpenGL).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from phongvsphys.evaluator import shade
from phongvsphys.lights import AmbientLight, DirectionalLight, Material, PointLight, SpotLight

#: Both sides are float32: with exponents near 128 and colours above 1, each is a few 1e-6
#: from the exact (float64) answer (Mesa's llvmpipe pow more so), so 1e-5 is not loose.
TOLERANCE = 1e-5
#: Points this close to a discontinuity (N.L = 0, a spot's cutoff, N.H = 0 for a shininess
#: below 1) are left out: float32 rounding may put the two sides on different branches.
MARGIN = 1e-3
pytestmark = [pytest.mark.needs_osmesa, pytest.mark.slow]

FEEDBACK_FLOATS_PER_POINT = 8  # GL_POINT_TOKEN, x, y, z, r, g, b, a


# --------------------------------------------------------------------------------------
# Mesa
# --------------------------------------------------------------------------------------

WORKER = Path(__file__).with_name("mesa_worker.py")


def _rgb(colour):
    return [float(c) for c in np.broadcast_to(np.asarray(colour, dtype=np.float64), (3,))]


def mesa_job(position, normal, material, lights):
    """The GL state for one batch of points (see ``mesa_worker.py``), from phongvsphys's types."""
    # As evaluator.shade: the global ambient is the sum of the AmbientLights, GL's default without one.
    ambients = [light.intensity for light in lights if isinstance(light, AmbientLight)]
    sources = [light for light in lights if not isinstance(light, AmbientLight)]
    assert len(sources) <= 8, "OpenGL 2.1 guarantees 8 lights"
    gl_lights = []
    for light in sources:
        entry = {"ambient": _rgb(light.ambient), "diffuse": _rgb(light.intensity), "specular": _rgb(light.specular),
                 "spot_direction": [0.0, 0.0, -1.0], "spot_exponent": 0.0, "spot_cutoff": 180.0}
        if isinstance(light, DirectionalLight):
            entry.update(position=[*map(float, light.to_light), 0.0], attenuation=[1.0, 0.0, 0.0])  # w = 0
        else:
            entry.update(position=[*map(float, light.position), 1.0], attenuation=list(map(float, light.attenuation)))
        if isinstance(light, SpotLight):
            entry.update(spot_direction=list(map(float, light.direction)), spot_exponent=float(light.exponent or 0.0),
                         spot_cutoff=float(light.cutoff_deg))
        gl_lights.append(entry)
    return {"global_ambient": _rgb(np.sum(ambients, axis=0)) if ambients else [0.2] * 3,
            "material": {"ambient": _rgb(material.ambient), "diffuse": _rgb(material.diffuse),
                         "specular": _rgb(material.specular), "emission": _rgb(material.emission),
                         "shininess": float(material.shininess)},
            "lights": gl_lights,
            "position": np.asarray(position, np.float32).tolist(), "normal": np.asarray(normal, np.float32).tolist()}


def mesa_shade_many(jobs):
    """Mesa's lit colours, one (N, 3) array per job, computed in one child process."""
    proc = subprocess.run([sys.executable, str(WORKER)], input=json.dumps(jobs), capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    return [np.asarray(colours, dtype=np.float64) for colours in json.loads(proc.stdout)]


def mesa_shade(position, normal, material, lights):
    """Mesa's lit colours (N, 3) at eye-space points, eye at the origin, local viewer."""
    return mesa_shade_many([mesa_job(position, normal, material, lights)])[0]


# --------------------------------------------------------------------------------------
# Random scenes (eye space, eye at the origin)
# --------------------------------------------------------------------------------------

def _unit(v):
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _mesa_attenuated(light):
    """Mesa's ``light_attenuated || !light_spotcutoff_is_180`` (the corner of its bug)."""
    if isinstance(light, DirectionalLight):
        return False
    return tuple(light.attenuation) != (1.0, 0.0, 0.0) or (isinstance(light, SpotLight) and light.cutoff_deg != 180.0)


def random_scene(rng, bright):
    """A material and up to 8 lights of every kind the opengl convention maps to one GL light."""
    scale = 1.5 if bright else 0.4  # bright scenes clamp often
    shininess = float(rng.choice([0.0, 1.0, 128.0, rng.uniform(0.0, 2.0), rng.uniform(0.0, 128.0)]))
    material = Material(ambient=rng.uniform(0, scale, 3), diffuse=rng.uniform(0, scale, 3),
                        specular=rng.uniform(0, scale, 3), shininess=shininess,
                        emission=rng.uniform(0, 0.1, 3))
    lights = [AmbientLight(rng.uniform(0, scale, 3))] if rng.random() < 0.8 else []  # else GL's default
    for _ in range(int(rng.integers(1, 9))):
        colours = dict(intensity=rng.uniform(0, scale, 3), ambient=rng.uniform(0, 0.3, 3),
                       specular=rng.uniform(0, scale, 3))
        kind = int(rng.integers(3))
        if kind == 0:
            lights.append(DirectionalLight(tuple(rng.normal(size=3)), **colours))
            continue
        position = (rng.uniform(-6, 6), rng.uniform(-6, 6), rng.uniform(-12, 4))
        attenuation = tuple(np.array([0.2, 0.0, 0.0]) + rng.uniform(0, 1, 3) * [1.0, 0.3, 0.05])
        if kind == 1:
            light = PointLight(position, attenuation=attenuation, **colours)
        else:
            target = np.array([rng.uniform(-3, 3), rng.uniform(-3, 3), -6.0])
            light = SpotLight(position, tuple(target - np.array(position)),
                              cutoff_deg=float(rng.choice([180.0, 90.0, rng.uniform(5, 90)])),
                              exponent=float(rng.choice([0.0, 128.0, rng.uniform(0, 2), rng.uniform(0, 128)])),
                              attenuation=attenuation, **colours)
        if shininess == 0.0 and _mesa_attenuated(light):
            # Mesa's bug corner (module docstring): keep the light, minus what triggers it.
            light = PointLight(position, attenuation=(1.0, 0.0, 0.0), **colours)
        lights.append(light)
    return material, lights


def random_points(rng, count):
    position = np.c_[rng.uniform(-4, 4, (count, 2)), rng.uniform(-10, -2, count)].astype(np.float32)
    normal = _unit(rng.normal(size=(count, 3))).astype(np.float32)
    return position, normal


def away_from_discontinuities(position, normal, material, lights):
    """A mask of the points at least MARGIN from every light's N.L = 0, spot cutoff, and
    (for shininess < 1, where (N.H)^s is steep near 0) N.H = 0."""
    p, n = position.astype(np.float64), normal.astype(np.float64)
    view = _unit(-p)
    keep = np.ones(len(p), dtype=bool)
    for light in lights:
        if isinstance(light, AmbientLight):
            continue
        if isinstance(light, DirectionalLight):
            to_light = np.broadcast_to(np.array(light.to_light), p.shape)
        else:
            to_light = _unit(np.array(light.position) - p)
        keep &= np.abs(np.sum(n * to_light, axis=1)) > MARGIN
        if 0.0 < material.shininess < 1.0:
            keep &= np.abs(np.sum(n * _unit(to_light + view), axis=1)) > MARGIN
        if isinstance(light, SpotLight) and light.cutoff_deg != 180.0:
            cos_angle = -to_light @ np.array(light.axis)
            keep &= np.abs(cos_angle - math.cos(math.radians(light.cutoff_deg))) > MARGIN
    return keep


# --------------------------------------------------------------------------------------
# Tests
# --------------------------------------------------------------------------------------

@pytest.mark.slow
def test_opengl_convention_matches_mesa_on_random_scenes():
    rng = np.random.default_rng(20240521)
    scenes = []
    for scene in range(24):
        material, lights = random_scene(rng, bright=(scene % 4 == 0))
        position, normal = random_points(rng, 200)
        scenes.append((material, lights, position, normal))
    mesa_colours = mesa_shade_many([mesa_job(p, n, m, ls) for m, ls, p, n in scenes])
    worst, compared = 0.0, 0
    for scene, ((material, lights, position, normal), expected) in enumerate(zip(scenes, mesa_colours)):
        # phongvsphys takes any eye: shade a translated copy (eye = offset) in half of the scenes.
        offset = np.array([0.0, 0.0, 0.0]) if scene % 2 else np.array([1.5, -2.0, 3.0])
        moved = []
        for light in lights:
            if isinstance(light, (PointLight, SpotLight)):
                fields = {k: getattr(light, k) for k in light.__dataclass_fields__}
                fields["position"] = tuple(np.array(light.position) + offset)
                light = type(light)(**fields)
            moved.append(light)
        got = shade(position + offset.astype(np.float32), normal, tuple(offset), material, moved,
                    convention="opengl").astype(np.float64)
        keep = away_from_discontinuities(position, normal, material, lights)
        assert keep.mean() > 0.8
        difference = np.abs(got - expected)[keep]
        worst, compared = max(worst, float(difference.max())), compared + int(keep.sum())
        assert difference.max() <= TOLERANCE, (
            f"scene {scene}: max |phongvsphys - Mesa| = {difference.max():.3g} (material {material}, lights {lights})")
    assert compared > 4000
    print(f"max |phongvsphys - Mesa| = {worst:.3g} over {compared} points")


@pytest.mark.slow
def test_corners_that_agree_with_mesa():
    """Shininess 0 with N.H <= 0 on the lit side (viewer behind the surface: 0^0 = 1, full
    highlight), no highlight where N.L <= 0, clamping, emission and GL's default global
    ambient, under unattenuated point and directional lights."""
    rng = np.random.default_rng(7)
    position, normal = random_points(rng, 400)
    sun = DirectionalLight((-0.3, -0.5, -1.0), 0.3, specular=0.6, ambient=0.1)
    lamp = PointLight((1.0, 2.0, -1.0), 0.2, specular=0.5)
    for shininess in (0.0, 0.5, 3.0):
        for material, lights in [
                (Material(ambient=0.3, diffuse=0.4, specular=(0.5, 0.3, 0.2), shininess=shininess), [sun, lamp]),
                (Material(ambient=0.9, diffuse=0.9, specular=0.9, shininess=shininess, emission=(0.3, 0.0, 0.1)),
                 [sun, lamp, AmbientLight(0.5)])]:
            got = shade(position, normal, (0, 0, 0), material, lights, convention="opengl")
            expected = mesa_shade(position, normal, material, lights)
            keep = away_from_discontinuities(position, normal, material, lights)
            assert np.abs(got - expected)[keep].max() <= TOLERANCE
    # The corner cases were hit: points lit from the front but seen from behind.
    p = position.astype(np.float64)
    behind = 0
    for to_light in (_unit(np.array(lamp.position) - p), np.broadcast_to(np.array(sun.to_light), p.shape)):
        n_dot_h = np.sum(normal * _unit(to_light - _unit(p)), axis=1)
        behind += np.sum((np.sum(normal * to_light, axis=1) > MARGIN) & (n_dot_h < -MARGIN))
    assert behind > 10


def test_mesa_shininess_zero_with_attenuated_light_is_a_mesa_bug():
    """The excluded corner (module docstring): Mesa's result there is exactly phongvsphys's
    (the spec's, f_i (N.H)+^0 = 1) with that light's specular factor replaced by
    (N.L)^(N.L), and nothing else differs. Unclamped colours, so the difference is linear."""
    rng = np.random.default_rng(3)
    position, normal = random_points(rng, 400)
    material = Material(ambient=0.1, diffuse=0.2, specular=(0.3, 0.2, 0.1), shininess=0.0)
    lights = [AmbientLight(0.05),
              PointLight((1.0, 2.0, -1.0), 0.2, specular=0.5, attenuation=(0.5, 0.1, 0.01)),
              SpotLight((-1.0, 1.0, 0.0), (0.3, -0.3, -1.0), 0.2, 60.0, exponent=2.0, specular=0.4)]
    got = shade(position, normal, (0, 0, 0), material, lights, convention="opengl").astype(np.float64)
    expected = mesa_shade(position, normal, material, lights)
    p = position.astype(np.float64)
    mesa_minus_spec = np.zeros_like(p)
    for light in lights[1:]:
        to_light, distance = _unit(np.array(light.position) - p), np.linalg.norm(np.array(light.position) - p, axis=1)
        factor = 1.0 / (light.attenuation[0] + light.attenuation[1] * distance + light.attenuation[2] * distance ** 2)
        if isinstance(light, SpotLight):
            cos_angle = -to_light @ np.array(light.axis)
            factor *= np.where(cos_angle >= math.cos(math.radians(light.cutoff_deg)),
                               np.maximum(cos_angle, 0.0) ** light.exponent, 0.0)
        n_dot_l = np.sum(normal * to_light, axis=1)
        mesa_specular = np.where(n_dot_l > 0, np.maximum(n_dot_l, 1e-30) ** n_dot_l, 0.0)
        spec_specular = (n_dot_l > 0).astype(np.float64)
        mesa_minus_spec += ((factor * (mesa_specular - spec_specular))[:, None]
                            * np.array(material.specular) * np.array(light.specular))
    keep = away_from_discontinuities(position, normal, material, lights) & np.all(expected < 0.999, axis=1)
    assert keep.sum() > 300
    assert np.abs(expected - (got + mesa_minus_spec))[keep].max() <= TOLERANCE
    assert np.abs(expected - got)[keep].max() > 0.01  # the deviation is real, not noise
