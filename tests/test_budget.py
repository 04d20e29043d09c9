"""The error budget (issue 8): one cause per step, validation at noise, Shapley shares, masks.

Run with ``-s`` to see the measured validation figures of every shipped scene.
"""

from __future__ import annotations

import glob
import itertools
import math
import os

import numpy as np
import pytest

import phongvsphys
from phongvsphys import metrics
from phongvsphys.error_budget import HACK_STEPS, STEPS, VALIDATION_THRESHOLD, shapley_values
from phongvsphys.evaluator import Factors

SCENES = sorted(glob.glob(os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "scenes", "*.xml")))



def _scene(shapes: dict, emitters: dict, size: int = 24, spp: int = 16) -> dict:
    """A load_dict scene: a camera looking down -z at the origin, box filter, the given content."""
    import mitsuba as mi

    return {"type": "scene",
            "camera": {"type": "perspective", "fov": 30,
                       "to_world": mi.ScalarTransform4f().look_at(origin=[0, 0, 5], target=[0, 0, 0], up=[0, 1, 0]),
                       "film": {"type": "hdrfilm", "width": size, "height": size, "rfilter": {"type": "box"}},
                       "sampler": {"type": "independent", "sample_count": spp}},
            **shapes, **emitters}


# ---- Shapley values -------------------------------------------------------------------

def test_shapley_values_are_efficient_symmetric_and_give_null_players_zero():
    """A 3-player game: v(S) = 4 [a in S] + 2 [b in S] + 3 [a, b in S] (c does nothing)."""
    def value(s):
        return 4.0 * ("a" in s) + 2.0 * ("b" in s) + 3.0 * ("a" in s and "b" in s)

    phi = shapley_values(("a", "b", "c"), value)
    assert sum(phi.values()) == pytest.approx(value({"a", "b", "c"}) - value(set()))  # efficiency
    assert phi["c"] == 0.0  # null player
    # The interaction 3 is split equally between a and b (symmetry): 4 + 1.5 and 2 + 1.5.
    assert phi["a"] == pytest.approx(5.5) and phi["b"] == pytest.approx(3.5)
    # Symmetric players get the same value.
    sym = shapley_values(("x", "y"), lambda s: float(len(s) ** 2))
    assert sym["x"] == pytest.approx(sym["y"]) == pytest.approx(2.0)


@pytest.mark.slow
def test_budget_shares_add_up_and_unused_factors_get_zero():
    """phong_spheres: a point light and a constant environment, no area or spot light and a
    convex scene. ``light_shapes`` changes nothing there, so its share is exactly zero; the
    absolute Shapley values add up to the total mean squared CIEDE2000 (efficiency)."""
    from phongvsphys import metrics

    result = phongvsphys.budget(SCENES[[os.path.basename(s) for s in SCENES].index("phong_spheres.xml")],
                                size=24, spp=8, shapley_spp=None)  # the Shapley renders: the chain's rays
    assert result.shapley["light_shapes"] == 0.0
    # The total the shares divide is the chain's own lecture-to-light_shapes distance: the
    # squared Lab distance of the two images over the objects, computed here from the images.
    lecture, full = result.step("lecture").image, result.step("light_shapes").image
    white = metrics.reference_white(full, result.masks.objects)
    # Lecture and full image are far apart (CIEDE2000 ~ 80): the noise the estimator removes
    # is a small part of the squared distance of the two seeds' means.
    objects = result.masks.objects
    naive = np.mean(metrics.ciede2000_of(full[objects], lecture[objects], white) ** 2)
    assert result.shapley_total == pytest.approx(naive, rel=0.02)
    assert sum(result.shapley_values.values()) == pytest.approx(result.shapley_total, rel=1e-6)
    # f_att = 1 and no 1/pi: the lecture's units dominate a scene lit by a Mitsuba point light.
    assert result.shapley["inverse_square"] + result.shapley["radiometric"] > 0.8


@pytest.mark.slow
def test_a_scene_whose_steps_change_nothing_gives_zero_shares():
    """No light at all: every step renders black, every share and the total are zero."""
    scene = _scene({"ball": {"type": "sphere", "bsdf": {"type": "phong"}}}, {})
    result = phongvsphys.budget(scene, spp=4)
    assert result.shapley_total == 0.0
    assert all(share == 0.0 for share in result.shapley.values())
    assert all(np.all(step.image == 0.0) for step in result.steps)


# ---- One cause per step -----------------------------------------------------------------

@pytest.mark.slow
def test_convex_diffuse_unshadowed_scene_under_a_point_light_changes_nothing_after_the_units():
    """A lone diffuse sphere under a point light, no environment: nothing can shadow, occlude,
    or interreflect, and the light has no shape. So from ``shadows`` to ``indirect`` every step
    changes nothing beyond noise: the hack's steps nothing (same rays, no Monte Carlo part is
    active), Mitsuba's within the noise floor."""
    scene = _scene({"ball": {"type": "sphere", "bsdf": {"type": "diffuse"}}},
                   {"light": {"type": "point", "position": [2, 2, 4], "intensity": 20.0}}, size=32, spp=16)
    result = phongvsphys.budget(scene, spp=16)
    steps = {s.name: s.image for s in result.steps}
    for name in ("shadows", "environment", "occlusion", "light_shapes"):
        previous = HACK_STEPS[HACK_STEPS.index(name) - 1]
        # Equal up to float32 rounding (the kernel switches factors by selects).
        np.testing.assert_allclose(steps[name], steps[previous], rtol=1e-5, atol=1e-7, err_msg=name)
    chain = {c["step"]: c for c in result.chain}
    for name in ("phong_direct", "indirect"):
        # Nothing to interreflect and the hack is exact: noise only, so not resolved.
        assert not chain[name]["resolved"], (name, chain[name]["estimate"], chain[name]["low"])
    # The units do change it: 1/pi alone divides the diffuse term by pi (exposure scale pi).
    assert chain["lambert_pi"]["delta"]["mean_ratio"] == pytest.approx(1.0 / math.pi, rel=1e-4)
    assert chain["lambert_pi"]["resolved"] and chain["lambert_pi"]["perceptible"]
    # A point light has no separate specular colour here and is no area light: nothing changes.
    for name in ("light_colour", "area_units"):
        np.testing.assert_array_equal(steps[name], steps[HACK_STEPS[HACK_STEPS.index(name) - 1]])


def test_render_step_gives_the_budgets_own_image_of_a_step():
    """``render_step`` (one step alone) and ``budget`` (all steps in one kernel per material)
    render the same image of a step: same rays, same random numbers."""
    path = SCENES[[os.path.basename(s) for s in SCENES].index("lecture_spot.xml")]
    result = phongvsphys.budget(path, size=20, spp=4)
    assert [s.name for s in result.steps] == list(STEPS)
    for name in ("lecture", "normalised_lobe", "light_shapes"):
        alone = phongvsphys.render_step(path, name, size=20, spp=4)
        np.testing.assert_allclose(result.step(name).renders[0], alone, rtol=1e-5, atol=1e-7)


@pytest.mark.slow
def test_same_seed_same_numbers_and_another_seed_other_noise():
    path = SCENES[[os.path.basename(s) for s in SCENES].index("lecture_area.xml")]
    a = phongvsphys.budget(path, size=16, spp=4, seed=3)
    b = phongvsphys.budget(path, size=16, spp=4, seed=3)
    assert all(np.array_equal(x.image, y.image) for x, y in zip(a.steps, b.steps))
    assert a.as_dict()["chain"] == b.as_dict()["chain"]
    c = phongvsphys.budget(path, size=16, spp=4, seed=4)
    assert not np.array_equal(a.step("physical").image, c.step("physical").image)


@pytest.mark.slow
def test_drjits_freed_buffers_are_handed_back_only_where_memory_is_short(monkeypatch):
    """Dr.Jit keeps freed buffers for the next render; taking memory again from the system
    costs a fresh zeroing of every page. The budget hands them back (before its NumPy terms)
    only where those terms might not fit beside them or the process would grow beyond 1.5 GB,
    and its figures do not depend on it."""
    import drjit as dr

    from phongvsphys import memory

    path = SCENES[[os.path.basename(s) for s in SCENES].index("lecture_point.xml")]
    flushes = []
    real_flush = dr.flush_malloc_cache
    monkeypatch.setattr(dr, "flush_malloc_cache", lambda: (flushes.append(1), real_flush())[1])
    monkeypatch.setattr(memory, "available_memory", lambda: 64 << 30)
    monkeypatch.setattr(memory, "resident_bytes", lambda: 200 << 20)
    kept = phongvsphys.budget(path, size=16, spp=4, seed=3)
    assert flushes == []
    monkeypatch.setattr(memory, "available_memory", lambda: 1 << 10)  # 1 KiB left
    handed_back = phongvsphys.budget(path, size=16, spp=4, seed=3)
    assert len(flushes) == 2  # after each seed's Shapley renders
    assert kept.as_dict()["chain"] == handed_back.as_dict()["chain"]
    assert kept.shapley == handed_back.shapley
    monkeypatch.setattr(memory, "available_memory", lambda: 64 << 30)
    monkeypatch.setattr(memory, "resident_bytes", lambda: 1600 << 20)  # beyond the 1.5 GB it keeps
    phongvsphys.budget(path, size=16, spp=4, seed=3)
    assert len(flushes) == 3  # once, after the second seed's renders (the first's buffers serve the second)
    monkeypatch.setattr(memory, "available_memory", lambda: None)  # nothing says: keep them
    assert memory.room_for(1 << 40)


# ---- Validation at every shipped scene ----------------------------------------------------

@pytest.mark.slow
@pytest.mark.parametrize("path", SCENES, ids=[os.path.basename(p) for p in SCENES])
def test_validation_step_is_at_noise_on_every_shipped_scene(path):
    """light_shapes (the full hack) against Mitsuba direct: FLIP and relative error over the
    object pixels at most 1.5x those of two direct renders that differ in their seed only."""
    result = phongvsphys.budget(path, size=32, spp=16)
    v = result.validation
    print(f"\n{os.path.basename(path)}: flip {v.figures['flip']:.3f} (floor {v.floor['flip']:.3f}), "
          f"rel {v.figures['relative_error']:.3f} (floor {v.floor['relative_error']:.3f}), ratios {v.ratios}")
    assert result.masks.objects.any()
    assert v.passed, (v.figures, v.floor, v.ratios)


# ---- Masks and metrics -------------------------------------------------------------------

def test_background_differences_score_zero_on_the_objects():
    rng = np.random.default_rng(1)
    reference = rng.uniform(0.1, 1.0, size=(32, 32, 3)).astype(np.float32)
    mask = np.zeros((32, 32), dtype=bool)
    mask[8:24, 8:24] = True
    test = reference.copy()
    test[~mask] *= 3.0  # the background is three times brighter, the objects identical
    objects = metrics.masked_figures(reference, test, mask)
    assert objects["flip"] == 0.0 and objects["ciede2000"] == 0.0 and objects["relative_error"] == 0.0
    background = metrics.masked_figures(reference, test, ~mask, exposure_match=False)
    assert background["relative_error"] == pytest.approx(2.0, rel=1e-5) and background["flip"] > 0.1


def test_exposure_match_separates_brightness_from_shape():
    """A test image 50x brighter but otherwise equal: large raw error, none after the match."""
    rng = np.random.default_rng(2)
    reference = rng.uniform(0.05, 1.0, size=(24, 24, 3)).astype(np.float32)
    mask = np.ones((24, 24), dtype=bool)
    figures = metrics.masked_figures(reference, 50.0 * reference, mask)
    assert figures["exposure_scale"] == pytest.approx(1 / 50.0, rel=1e-5)
    assert figures["relative_error"] == pytest.approx(49.0, rel=1e-4)
    assert figures["relative_error_matched"] < 1e-5 and figures["ciede2000_matched"] < 1e-3


@pytest.mark.slow
def test_masks_come_from_the_primary_rays():
    """A sphere seen against an empty background: the object mask is the sphere's disc."""
    scene = _scene({"ball": {"type": "sphere", "radius": 0.5, "bsdf": {"type": "diffuse"}}},
                   {"sky": {"type": "constant", "radiance": 1.0}}, size=32, spp=4)
    result = phongvsphys.budget(scene, spp=4)
    # fov 30 at distance 5: the film spans 2 * 5 tan(15 deg) = 2.68 units; the disc radius
    # (seen from 5 units) covers about 0.5 / 2.68 * 32 = 6 px: area ~ pi 6^2 = 113 px.
    area = int(result.masks.objects.sum())
    assert 90 < area < 140
    assert result.masks.objects[16, 16] and not result.masks.objects[0, 0]
    assert len(result.masks.materials) == 1 and result.masks.materials[next(iter(result.masks.materials))].sum() == area


def test_report_json_figures_are_strict_json():
    """No NaN or Infinity anywhere in the budget's figures: undefined ones are None."""
    import json

    scene = _scene({"ball": {"type": "sphere", "bsdf": {"type": "phong"}}}, {})
    data = phongvsphys.budget(scene, spp=4).as_dict()
    json.dumps(data, allow_nan=False)


def test_bad_input_is_one_line():
    import mitsuba as mi

    with pytest.raises(ValueError, match="mi.Scene"):
        phongvsphys.budget(mi.load_dict(_scene({}, {})))
    with pytest.raises(ValueError, match="seed"):
        phongvsphys.budget(SCENES[0], seed=-1)
    with pytest.raises(ValueError, match="unknown step"):
        phongvsphys.render_step(SCENES[0], "raytracer9000")
    with pytest.raises(ValueError, match="spp"):
        phongvsphys.budget(SCENES[0], spp=0)
    with pytest.raises(ValueError, match="width"):
        phongvsphys.budget(SCENES[0], width=0)
    with pytest.raises(ValueError, match=r"100000 x 100000|width"):
        phongvsphys.budget(SCENES[0], width=100000, height=100000)


# ---- Scenes from either side, lights the lecture lacks -------------------------------------

@pytest.mark.slow
def test_physical_only_and_mixed_scenes_compare_the_other_way(tmp_path):
    """A scene authored with physical materials: each gets a Phong stand-in (listed, with its
    BRDF-space error), and the physical step is the scene as authored, exactly what Mitsuba
    renders from it with the same integrator and seed. Mixed scenes work both ways at once."""
    import mitsuba as mi

    from phongvsphys.error_budget import PATH_MAX_DEPTH

    shapes = {"gold": {"type": "sphere", "center": [-0.6, 0, 0], "radius": 0.5,
                       "bsdf": {"type": "roughconductor", "id": "gold_bsdf", "material": "Au", "alpha": 0.2}},
              "red": {"type": "sphere", "center": [0.6, 0, 0], "radius": 0.5,
                      "bsdf": {"type": "phong", "id": "red_phong",
                               "diffuse_reflectance": {"type": "rgb", "value": [0.6, 0.1, 0.1]},
                               "specular_reflectance": 0.2, "exponent": 40.0}}}
    scene = _scene(shapes, {"light": {"type": "point", "position": [0, 2, 4], "intensity": 20.0},
                            "sky": {"type": "constant", "radiance": 0.1}}, size=24, spp=8)
    result = phongvsphys.budget(scene, spp=8, seed=5)
    sides = {s.bsdf_id: s for s in result.stand_ins}
    assert sides["gold_bsdf"].side == "phong" and sides["gold_bsdf"].stand_in["type"] == "phong"
    assert sides["gold_bsdf"].residual["relative_error"] is not None
    assert sides["red_phong"].side == "physical" and sides["red_phong"].stand_in["type"] != "phong"
    # Only the phong sphere was replaced in the physical step: render that scene plainly.
    plain = dict(scene)
    plain["red"] = dict(shapes["red"], bsdf=dict(sides["red_phong"].fresnel, id="red_phong"))
    authored = mi.render(mi.load_dict(plain), integrator=mi.load_dict({"type": "path", "max_depth": PATH_MAX_DEPTH}),
                         seed=5, spp=8)
    np.testing.assert_array_equal(result.step("physical").renders[0], np.asarray(authored)[..., :3])
    # A physical-only scene: its physical step is the scene itself, rendered by Mitsuba.
    only = _scene({"gold": shapes["gold"]}, {"light": {"type": "point", "position": [0, 2, 4], "intensity": 20.0}},
                  size=16, spp=4)
    only_result = phongvsphys.budget(only, spp=4, seed=2)
    itself = mi.render(mi.load_dict(only), integrator=mi.load_dict({"type": "path", "max_depth": PATH_MAX_DEPTH}),
                       seed=2, spp=4)
    np.testing.assert_array_equal(only_result.step("physical").renders[0], np.asarray(itself)[..., :3])
    # Both physical steps render a physical material as authored: the fresnel step changes nothing.
    np.testing.assert_array_equal(only_result.step("microfacet").renders[0], only_result.step("fresnel").renders[0])
    assert [s.bsdf_id for s in only_result.stand_ins] == ["gold_bsdf"]


@pytest.mark.slow
def test_an_environment_map_renders_through_every_step(tmp_path):
    """An envmap written by the test: the hack's ambient term takes its mean radiance, the
    occlusion step samples the map, and the validation still holds."""
    import mitsuba as mi

    sky = np.ones((16, 32, 3), dtype=np.float32) * 0.2
    sky[:8] = (1.0, 0.9, 0.7)  # a bright upper hemisphere over a dim lower one
    path = tmp_path / "sky.exr"
    mi.Bitmap(sky).write(str(path))
    scene = _scene({"ball": {"type": "sphere", "bsdf": {"type": "phong", "exponent": 20.0}},
                    "floor": {"type": "rectangle", "bsdf": {"type": "diffuse"},
                              "to_world": mi.ScalarTransform4f().translate([0, -1, 0]).rotate([1, 0, 0], -90)
                              .scale(3)}},
                   {"sky": {"type": "envmap", "filename": str(path)}}, size=24, spp=16)
    result = phongvsphys.budget(scene, spp=16)
    assert any("mean radiance" in note for note in result.notes)
    assert all(np.isfinite(s.image).all() and s.image.max() > 0 for s in result.steps)
    assert result.validation.passed, (result.validation.figures, result.validation.floor)
    # The map is brighter above: occlusion (which samples it) brightens the sphere's top
    # relative to the mean-radiance ambient term; the step is resolved.
    assert {c["step"]: c for c in result.chain}["occlusion"]["resolved"]


# ---- Scenes Mitsuba would crash on (issue 10, items 1, 11, 14) ------------------------------

def _written(tmp_path, spp, width, height, defaults: str = "") -> str:
    """A scene file with a literal sample count and film size (no <default> for them)."""
    path = tmp_path / "scene.xml"
    path.write_text(f"""<scene version="3.0.0">{defaults}
        <sensor type="perspective">
            <sampler type="independent"><integer name="sample_count" value="{spp}"/></sampler>
            <film type="hdrfilm"><integer name="width" value="{width}"/><integer name="height" value="{height}"/></film>
        </sensor>
        <shape type="sphere"><bsdf type="diffuse"/></shape>
        <emitter type="point"><point name="position" value="0, 0, 5"/></emitter>
    </scene>""")
    return str(path)


@pytest.mark.parametrize("spp,width,height,what", [(0, 8, 8, "sample count"), (4, 0, 8, "film width"),
                                                   (4, 8, 0, "film height"), (4, 100000, 100000, "film width")])
def test_what_mitsuba_would_divide_by_is_checked_before_rendering(tmp_path, spp, width, height, what):
    """A literal sample_count 0 killed the process with SIGFPE in mi.render; a 0-pixel film
    gave a drjit error, 100000 x 100000 a TypeError: now each is one line naming the value."""
    from phongvsphys.scene_io import open_scene

    with pytest.raises(ValueError, match=what) as info:
        open_scene(_written(tmp_path, spp, width, height))
    assert "\n" not in str(info.value)


def test_overrides_go_to_the_film_and_sampler_not_to_unused_parameters(tmp_path):
    """A scene with <default name="spp"> it does not use, or with no defaults at all: the
    requested size and spp are set on its film and sampler, never passed as $parameters
    (which failed with "Found unused parameters: $spp=4")."""
    from phongvsphys.scene_io import open_scene

    source = open_scene(_written(tmp_path, 16, 40, 30, '<default name="spp" value="4"/>'), spp=2, size=20)
    assert (source.width, source.height, source.spp) == (20, 15, 2)  # aspect ratio kept
    scene = source.load()
    assert list(scene.sensors()[0].film().crop_size()) == [20, 15]
    assert scene.sensors()[0].sampler().sample_count() == 2
    assert any("pixel filter" in note for note in source.notes)  # gaussian by default: made a box


@pytest.mark.slow
def test_a_scene_may_name_its_own_stand_in(tmp_path):
    """A sibling <bsdf id="ID.physical"> is the physical stand-in of phong BSDF ID; the budget
    uses it, says so, and its physical step renders it (a mirror-like conductor here)."""
    path = tmp_path / "own_stand_in.xml"
    path.write_text("""<scene version="3.0.0">
        <sensor type="perspective">
            <transform name="to_world"><lookat origin="0, 0, 5" target="0, 0, 0" up="0, 1, 0"/></transform>
            <sampler type="independent"><integer name="sample_count" value="4"/></sampler>
            <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="16"/>
                <rfilter type="box"/></film>
        </sensor>
        <bsdf type="phong" id="red"><rgb name="diffuse_reflectance" value="0.6, 0.1, 0.1"/></bsdf>
        <bsdf type="roughconductor" id="red.physical"><string name="material" value="Cu"/>
            <float name="alpha" value="0.3"/></bsdf>
        <shape type="sphere"><ref id="red"/></shape>
        <emitter type="point"><point name="position" value="1, 1, 4"/><rgb name="intensity" value="10"/></emitter>
    </scene>""")
    result = phongvsphys.budget(str(path), spp=4)
    (record,) = result.stand_ins
    assert record.bsdf_id == "red" and record.fresnel == "scene:red.physical"
    assert record.fresnel_source == "named by the scene"
    copper = phongvsphys.budget(str(path), spp=4, stand_ins={"red": {"type": "diffuse"}})
    assert copper.stand_ins[0].fresnel_source == "given (--stand-in)"
    # Copper reflects more red than green; the given diffuse stand-in is grey: different images.
    assert not np.allclose(result.step("physical").image, copper.step("physical").image)
    with pytest.raises(ValueError, match="no phong material"):
        phongvsphys.budget(str(path), spp=4, stand_ins={"blue": {"type": "diffuse"}})


@pytest.mark.slow
def test_a_sun_and_sky_validates_because_the_hack_samples_the_map_itself():
    """Mitsuba's sunsky: a small, very bright sun in a sky. The lecture's ambient term takes
    the sky's mean; the occlusion step finds the sun by the map's own importance sampling
    (MIS with the BRDF's), so the full hack still agrees with Mitsuba direct to within noise.
    With BRDF sampling alone it missed the sun: FLIP and relative-error ratios of 14 and 15."""
    import mitsuba as mi

    scene = _scene({"ball": {"type": "sphere", "bsdf": {"type": "phong"}},
                    "floor": {"type": "rectangle", "bsdf": {"type": "diffuse"},
                              "to_world": mi.ScalarTransform4f().translate([0, -1, 0]).rotate([1, 0, 0], -90)
                              .scale(3)}},
                   {"sky": {"type": "sunsky"}}, size=24, spp=16)
    result = phongvsphys.budget(scene, spp=16)
    assert any("mean radiance" in note for note in result.notes)
    assert result.validation.passed, (result.validation.figures, result.validation.floor)


@pytest.mark.slow
def test_the_validations_first_seed_at_the_masks_samples_is_the_fixed_renderers_image(monkeypatch):
    """At the default seed and fewer samples than the validation's, the validation's first
    full-hack image is the fixed (mask) renderer's: the same renderer (samples, seed), so it is
    rendered once, and rendering it again gives the same image bit for bit."""
    from phongvsphys.error_budget import MASK_SEED, MASK_SPP, VALIDATION_SPP, _prepare
    from phongvsphys.render import lecture as lecture_module

    assert (VALIDATION_SPP, 0) == (MASK_SPP, MASK_SEED)  # the premise: the default seed's first is the fixed one
    scene = SCENES[[os.path.basename(s) for s in SCENES].index("lecture_point.xml")]
    made = []
    original = lecture_module.LectureRenderer.__init__

    def counting(self, scene_, spp=1, seed=0, *args, **kwargs):
        made.append((int(spp), int(seed)))
        original(self, scene_, spp, seed, *args, **kwargs)

    monkeypatch.setattr(lecture_module.LectureRenderer, "__init__", counting)
    result = phongvsphys.budget(scene, size=24, spp=8, seed=0)
    assert made.count((MASK_SPP, MASK_SEED)) == 1  # the masks' renderer, reused by the validation
    assert made.count((VALIDATION_SPP, 1)) == 1  # the validation's second seed, its own
    monkeypatch.undo()
    assert result.validation.spp == VALIDATION_SPP and result.validation.passed
    # The premise the reuse rests on: two renderers of the same samples and seed give one image.
    prepared = _prepare(scene, None, None, 8, 0, 24, None)
    twice = [lecture_module.LectureRenderer(prepared.phong_scene, spp=MASK_SPP, seed=MASK_SEED, area_samples=4,
                                            env_samples=4, **prepared.lecture).render_combinations(
                                                [HACK_STEPS[1:]])[0] for _ in range(2)]
    assert np.array_equal(twice[0], twice[1])


@pytest.mark.slow
def test_a_scene_whose_objects_no_light_reaches_is_not_tested_by_the_validation():
    """A plane seen from behind is black in the validation's renders too: the per-block test
    has nothing to see, so the validation is "not tested" (in report.json and the progress
    line), not "passed"; the same plane lit from the front is tested and passes."""
    import mitsuba as mi

    from phongvsphys.report import _validation_word

    phongvsphys.set_variant()
    plane = {"type": "rectangle", "bsdf": {"type": "phong", "diffuse_reflectance": {"type": "rgb", "value": 0.5}}}
    light = {"light": {"type": "point", "position": [0, 0, 3], "intensity": {"type": "rgb", "value": 5.0}}}
    behind = dict(plane, to_world=mi.ScalarTransform4f().rotate([0, 1, 0], 180))
    black = phongvsphys.budget(_scene({"plane": behind}, light, size=32, spp=4))
    assert not black.validation.tested and all(not t["tested"] for t in black.validation.tests.values())
    assert black.as_dict()["validation"]["tested"] is False
    assert _validation_word(black.as_dict()["validation"]) == "not tested"
    lit = phongvsphys.budget(_scene({"plane": plane}, light, size=32, spp=4))
    assert lit.validation.tested and lit.validation.passed
    assert _validation_word(lit.as_dict()["validation"]) == "passed"
    assert "reproduces Mitsuba's direct lighting" in lit.sentence()


@pytest.mark.slow
def test_a_scene_whose_objects_no_light_reaches_says_so_instead_of_passing():
    """A plane seen from behind (one-sided BSDFs: tinyobjloader's Cornell box from the default
    view) is black in every render: the budget's figures are all 0. It says so in a note and in
    its sentence, instead of "0.0 from the reference; the hack reproduces Mitsuba's direct
    lighting": a lit plane seen from the front says neither."""
    import mitsuba as mi

    phongvsphys.set_variant()
    plane = {"type": "rectangle", "bsdf": {"type": "phong", "diffuse_reflectance": {"type": "rgb", "value": 0.5}}}
    light = {"light": {"type": "point", "position": [0, 0, 3], "intensity": {"type": "rgb", "value": 5.0}}}
    behind = dict(plane, to_world=mi.ScalarTransform4f().rotate([0, 1, 0], 180))  # its normal away from the camera
    black = phongvsphys.budget(_scene({"plane": behind}, light, size=16, spp=4))
    assert phongvsphys.error_budget.BLACK_NOTE in black.notes
    assert black.sentence().startswith("Every object pixel is black in every step")
    lit = phongvsphys.budget(_scene({"plane": plane}, light, size=16, spp=4))
    assert phongvsphys.error_budget.BLACK_NOTE not in lit.notes and "black" not in lit.sentence()
    # The raw estimates have no exposure scale (rather than an undefined one, which the page
    # explained as "no object pixel is lit in both images"); the matched ones have theirs.
    for record in lit.chain:
        assert "exposure_scale" not in record["raw"] and record["matched"]["exposure_scale"] > 0.0


def test_a_scene_of_instances_is_refused_naming_them():
    """Mitsuba's <shapegroup> / <instance> (mitsuba-data's tests/scenes/instancing): the hack
    shades a hit by its shape's BSDF, and an instance has none, so the G-buffer would see "no
    object"; the refusal names the instances instead. The same shapes written out load."""
    import mitsuba as mi

    phongvsphys.set_variant()
    group = {"type": "shapegroup", "ball": {"type": "sphere", "bsdf": {"type": "phong"}}}
    light = {"light": {"type": "point", "position": [0, 0, 3], "intensity": {"type": "rgb", "value": 5.0}}}
    scene = _scene({"group": group, "copy": {"type": "instance", "shapegroup": {"type": "ref", "id": "group"}}}, light,
                   size=8, spp=1)
    with pytest.raises(ValueError, match=r"1 <instance> shape\(s\) of a <shapegroup>"):
        phongvsphys.render_hack(mi.load_dict(scene))
    flat = _scene({"ball": group["ball"]}, light, size=8, spp=1)
    assert phongvsphys.render_hack(mi.load_dict(flat)).max() > 0.0
