"""The two parts of the hack's sum and the shadow rays traced once (issue 16, item 1).

``render_combinations`` renders the ambient part and the lights' part of each combination of
factors separately, each once per distinct combination of the factors it reads
(:data:`~phongvsphys.render.factors.TERM_FACTORS`), and traces a ray's shadow rays once per
setting of :data:`~phongvsphys.render.factors.RAY_FACTORS`
(:class:`~phongvsphys.render.gbuffer.TracedOnce`). Both are exact only if the tables are
right: these tests fail when a factor reaches a part (or moves a ray) that the tables say it
does not.
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pytest

import phongvsphys
from phongvsphys.lights import AmbientLight, AreaLight, DirectionalLight, Material, PointLight, SpotLight
from phongvsphys.render.evaluator import shade
from phongvsphys.render.factors import RAY_FACTORS, TERM_FACTORS, Factors

ROOT = Path(__file__).resolve().parents[1]


def _points(count=400, seed=4):
    rng = np.random.default_rng(seed)
    position = np.column_stack([rng.uniform(-1, 1, count), rng.uniform(-1, 1, count), np.zeros(count)])
    normal = np.tile([0.0, 0.0, 1.0], (count, 1)) + rng.normal(0, 0.2, (count, 3)) * [1, 1, 0]
    return position, normal


LIGHTS = [AmbientLight(0.3), DirectionalLight((0.2, -0.3, -1.0), (0.5, 0.4, 0.3)),
          PointLight((0.5, 0.2, 1.5), 2.0, attenuation=(1.0, 0.2, 0.1), specular=(1.0, 0.5, 0.2)),
          SpotLight((-0.4, 0.0, 2.0), (0.2, 0.0, -1.0), 3.0, cutoff_deg=40.0, exponent=8.0),
          AreaLight.rectangle((0.0, 0.8, 1.2), (0.6, 0.0, 0.0), (0.0, 0.0, 0.4), (4.0, 3.0, 2.0), samples=4)]
MATERIAL = Material(ambient=(0.3, 0.2, 0.1), diffuse=(0.6, 0.3, 0.2), specular=0.3, shininess=24.0,
                    emission=(0.1, 0.0, 0.0), energy_scale=0.9)


def _visibility(points, to_light, distance, normals=None):
    """A fixed, direction-dependent occluder: the shadows factor changes something."""
    import mitsuba as mi

    return mi.Bool((points.x + 0.3 * to_light.y) < 0.4)


def _shade(factors, part):
    import mitsuba as mi

    position, normal = _points()
    return shade(position, normal, (0.0, -2.0, 3.0), MATERIAL, LIGHTS, convention=factors, visibility=_visibility,
                 seed=7, env_samples=3, part=part)


@pytest.fixture(autouse=True)
def _variant():
    phongvsphys.set_variant("llvm_ad_rgb")


def test_the_parts_add_up_to_the_sum():
    for names in (Factors.names(), (), ("shadows", "occlusion", "light_shapes"), ("environment", "area_units")):
        factors = Factors.from_names(names)
        whole = _shade(factors, "all")
        assert whole.max() > 0
        np.testing.assert_allclose(_shade(factors, "ambient") + _shade(factors, "lights"), whole, rtol=1e-6, atol=1e-7)


@pytest.mark.parametrize("part", sorted(TERM_FACTORS))
def test_a_part_reads_only_its_factors(part):
    """Every factor outside the part's set, switched on or off from every combination of two
    others, leaves the part bit for bit; every factor in it changes it for some combination."""
    reads = TERM_FACTORS[part]
    names = Factors.names()
    changed = set()
    for base in itertools.combinations(names, 2):
        reference = _shade(Factors.from_names(base), part)
        for name in names:
            toggled = set(base) ^ {name}
            image = _shade(Factors.from_names(toggled), part)
            if name not in reads:
                np.testing.assert_array_equal(image, reference, err_msg=f"{name} changes the {part} part")
            elif not np.array_equal(image, reference):
                changed.add(name)
    assert changed == set(reads), f"factors in TERM_FACTORS[{part!r}] that change nothing: {set(reads) - changed}"


def test_the_shade_rejects_a_part_it_does_not_have():
    with pytest.raises(ValueError, match="part must be"):
        _shade(Factors(), "specular")
    position, normal = _points()
    with pytest.raises(ValueError, match="Factors convention"):
        shade(position, normal, (0, 0, 2), MATERIAL, LIGHTS, convention="opengl", part="lights")


def _ray_calls(factors):
    """The shadow rays a shade of ``factors`` asks for: (points, directions) of each call."""
    calls = []

    def record(points, to_light, distance, normals=None):
        import mitsuba as mi

        calls.append((np.asarray(points), np.asarray(to_light)))
        return _visibility(points, to_light, distance)

    position, normal = _points(60)
    shade(position, normal, (0.0, -2.0, 3.0), MATERIAL, LIGHTS, convention=Factors.from_names(factors, traced=True),
          visibility=record, seed=7, env_samples=3)
    return calls


def test_only_the_ray_factors_move_a_shadow_ray():
    reference = _ray_calls(())
    for name in Factors.names():
        calls = _ray_calls((name,))
        same = all(np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1]) for a, b in zip(calls, reference))
        assert len(calls) == len(reference)
        assert same == (name not in RAY_FACTORS), name


@pytest.mark.slow
@pytest.mark.parametrize("scene", ["cornell_box.xml", "environment_occlusion.xml", "lecture_spot.xml"])
def test_rays_traced_once_give_the_images_of_rays_traced_per_lane(scene):
    """The Shapley combinations with each ray's shadow rays traced once and replayed are the
    images with every lane tracing its own, pixel for pixel; and the shadows matter there."""
    from phongvsphys.error_budget import PLAYER_FACTORS, SHAPLEY_PLAYERS, _prepare
    from phongvsphys.render.lecture import LectureRenderer
    from phongvsphys.shapley import shapley_matrix

    prepared = _prepare(str(ROOT / "scenes" / scene), 16, 16, 4, 0, None, None, albedo_samples=64)
    renderer = LectureRenderer(prepared.phong_scene, spp=4, seed=2, area_samples=3, env_samples=2,
                               **prepared.lecture)
    coalitions, _ = shapley_matrix(SHAPLEY_PLAYERS)
    sets = [[f for p in c for f in PLAYER_FACTORS.get(p, (p,))] for c in coalitions]
    once = np.stack(renderer.render_combinations(sets))
    per_lane = np.stack(renderer.render_combinations(sets, trace_once=False))
    np.testing.assert_array_equal(once, per_lane)
    shadows = [i for i, c in enumerate(sets) if "shadows" in c or "occlusion" in c]
    assert len({once[i].tobytes() for i in shadows}) > 1 and once.max() > 0


@pytest.mark.slow
@pytest.mark.parametrize("scene", ["cornell_box.xml", "environment_occlusion.xml", "lecture_spot.xml"])
def test_combinations_sharing_a_kernel_give_the_images_of_one_flag_per_lane(scene, monkeypatch):
    """Large renders shade a batch of combinations in one kernel, one shade call each, sharing
    what no factor changes (``_render_shared``); small ones give every lane its own flags
    (``_render_lanes``). The two must give the same images bit for bit, for every part, with
    an area light's samples, shadow rays replayed, spots and an environment map's occlusion."""
    from phongvsphys import error_budget
    from phongvsphys.render.lecture import LectureRenderer

    prepared = error_budget._prepare(str(ROOT / "scenes" / scene), None, None, 4, 0, 24, None)
    renderer = LectureRenderer(prepared.phong_scene, spp=4, seed=3, area_samples=4, env_samples=4, **prepared.lecture)
    combinations = [(), Factors.names(), ("light_shapes",), ("shadows", "light_shapes", "inverse_square"),
                    ("area_units", "normalised_lobe"), ("environment", "occlusion", "lambert_pi", "light_colour")]
    calls = []
    for path in ("_render_lanes", "_render_shared"):
        monkeypatch.setattr(LectureRenderer, path, lambda self, *a, _f=getattr(LectureRenderer, path), _n=path:
                            calls.append(_n) or _f(self, *a))
    lanes = renderer.render_combinations(combinations)
    monkeypatch.setattr(LectureRenderer, "SHARED_ABOVE_LANES", 0)
    monkeypatch.setattr(LectureRenderer, "MAX_TERMS_PER_KERNEL", 8)  # several batches, of two sizes
    shared = renderer.render_combinations(combinations)
    assert calls == ["_render_lanes"] * 2 + ["_render_shared"] * 2
    for index, (a, b) in enumerate(zip(lanes, shared)):
        assert np.array_equal(a, b), (scene, combinations[index], float(np.abs(a - b).max()))
    assert max(float(np.abs(image).max()) for image in lanes) > 0.0
