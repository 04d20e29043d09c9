"""Tests of :mod:`phongvsphys.hack`: render_hack on Mitsuba scenes.

The central check (issue 3, section 4): ``render_hack(..., convention="physical",
shadows=True)`` against Mitsuba's own ``direct`` integrator on the same XML, for ``phong``
surfaces under point, spot, directional and area lights. Two ways:

- Delta lights (point, spot, directional): ``render_hack`` draws its primary rays exactly as
  Mitsuba's integrators do (same sampler, seed, spp, sample order), and the ``direct``
  integrator's estimate for a delta light is deterministic given the ray. So the two images
  must agree to float precision, except for the odd shadow-boundary sample (a shadow ray
  grazing an occluder's silhouette, decided differently by a ray-epsilon).
- Area lights: Mitsuba's estimate is noisy. The ``direct`` integrator's own ``sample()`` is
  run on the very primary rays render_hack uses, many times with independent samplers, and
  averaged; what is left is Monte Carlo noise (about 0.3% per pixel here) and the
  deterministic area quadrature of the evaluator.

Run with ``-s`` to see the measured errors.
"""

from __future__ import annotations

import glob
import math
import os

import numpy as np
import pytest

import phongvsphys
from phongvsphys.evaluator import Factors

SCENES_DIR = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "scenes")

# Two phong spheres (mirror lobe n=20, Blinn lobe n=60) on a glossy phong floor: one scene
# per light type, all with a box pixel filter (render_hack averages each pixel's rays).
CHECK_SCENE = """<scene version="3.0.0">
    <default name="spp" value="16"/>
    <default name="width" value="64"/>
    <default name="height" value="48"/>
    <integrator type="direct"/>
    <sensor type="perspective">
        <float name="fov" value="45"/>
        <transform name="to_world"><lookat origin="0, 2.5, 6" target="0, 0.6, 0" up="0, 1, 0"/></transform>
        <sampler type="independent"><integer name="sample_count" value="$spp"/></sampler>
        <film type="hdrfilm">
            <integer name="width" value="$width"/><integer name="height" value="$height"/>
            <rfilter type="box"/>
        </film>
    </sensor>
    <bsdf type="phong" id="mirror_lobe">
        <rgb name="diffuse_reflectance" value="0.6, 0.2, 0.1"/>
        <rgb name="specular_reflectance" value="0.3, 0.3, 0.3"/>
        <float name="exponent" value="20"/>
    </bsdf>
    <bsdf type="phong" id="half_vector_lobe">
        <rgb name="diffuse_reflectance" value="0.1, 0.3, 0.6"/>
        <rgb name="specular_reflectance" value="0.35, 0.35, 0.35"/>
        <float name="exponent" value="60"/>
        <string name="lobe" value="blinn"/>
    </bsdf>
    <bsdf type="phong" id="floor_material">
        <rgb name="diffuse_reflectance" value="0.5, 0.5, 0.5"/>
        <rgb name="specular_reflectance" value="0.1, 0.1, 0.1"/>
        <float name="exponent" value="5"/>
    </bsdf>
    <shape type="sphere" id="left"><point name="center" value="-1.1, 0.9, 0"/><float name="radius" value="0.9"/><ref id="mirror_lobe"/></shape>
    <shape type="sphere" id="right"><point name="center" value="1.1, 0.9, 0"/><float name="radius" value="0.9"/><ref id="half_vector_lobe"/></shape>
    <shape type="rectangle" id="floor">
        <transform name="to_world"><rotate x="1" angle="-90"/><scale value="6"/></transform>
        <ref id="floor_material"/>
    </shape>
    {lights}
</scene>
"""

CHECK_LIGHTS = {
    "point": '<emitter type="point"><point name="position" value="2, 4, 3"/>'
             '<rgb name="intensity" value="20, 18, 16"/></emitter>',
    "spot": '<emitter type="spot"><transform name="to_world"><lookat origin="-1, 5, 2" target="0.5, 0, 0" up="0, 1, 0"/>'
            '</transform><rgb name="intensity" value="40"/><float name="cutoff_angle" value="28"/>'
            '<float name="beam_width" value="15"/></emitter>',
    "directional": '<emitter type="directional"><vector name="direction" value="-0.4, -1, -0.5"/>'
                   '<rgb name="irradiance" value="2, 2, 1.8"/></emitter>',
    # A 2.4 x 1.6 panel, tilted, 3.2 above the floor, emitting downwards: soft shadows.
    "area": '<shape type="rectangle" id="panel"><transform name="to_world"><rotate x="1" angle="90"/>'
            '<scale x="1.2" y="0.8"/><rotate y="1" angle="20"/><translate x="0.5" y="3.2" z="1"/></transform>'
            '<emitter type="area"><rgb name="radiance" value="6, 6, 5"/></emitter></shape>',
}


def _write(tmp_path, text, name="scene.xml"):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


def _check_scene_file(tmp_path, kinds):
    return _write(tmp_path, CHECK_SCENE.format(lights="\n".join(CHECK_LIGHTS[k] for k in kinds)))


def _lit(reference):
    """Pixels whose mean channel exceeds 1% of the image's brightest (relative error means something there)."""
    luminance = reference.mean(axis=-1)
    return luminance > 0.01 * luminance.max()


def _relative_l1(image, reference, lit):
    """Mean relative error over lit pixels: sum |image - reference| / sum reference."""
    return float(np.abs(image - reference)[lit].sum() / reference[lit].sum())


def _relative_bias(image, reference, lit):
    return float((image[lit].sum() - reference[lit].sum()) / reference[lit].sum())


# --------------------------------------------------------------------------------------
# Physical convention against Mitsuba
# --------------------------------------------------------------------------------------

@pytest.mark.parametrize("kind", ["point", "spot", "directional"])
def test_physical_matches_mitsuba_direct_for_delta_lights(tmp_path, kind):
    import mitsuba as mi
    from phongvsphys.hack import render_hack

    path = _check_scene_file(tmp_path, [kind])
    scene = mi.load_file(path)
    spp, seed = 16, 3
    reference = np.asarray(mi.render(scene, spp=spp, seed=seed))  # the file's direct integrator
    image = render_hack(path, convention="physical", shadows=True, spp=spp, seed=seed)
    lit = _lit(reference)
    error = _relative_l1(image, reference, lit)
    per_pixel = np.abs(image - reference).max(axis=-1) / reference.max(axis=-1).clip(1e-6)
    close = float(np.mean(per_pixel[lit] < 1e-4))
    print(f"\n{kind}: mean relative error over {lit.sum()} lit pixels {error:.2e}; "
          f"{100 * close:.1f}% of them within 1e-4")
    assert lit.mean() > 0.3  # the light reaches a good part of the image
    assert error < 1e-3
    assert close > 0.99


@pytest.mark.parametrize("texture", [
    {"type": "checkerboard", "color0": {"type": "rgb", "value": [0.8, 0.2, 0.1]},
     "color1": {"type": "rgb", "value": [0.1, 0.3, 0.7]}, "to_uv": 4},
    # Black squares: a textured material is never left out as black, whatever its mean.
    {"type": "checkerboard", "color0": {"type": "rgb", "value": [0.0, 0.0, 0.0]},
     "color1": {"type": "rgb", "value": [0.2, 0.5, 0.9]}, "to_uv": 4},
    {"type": "bitmap", "filter_type": "nearest", "raw": False}])
def test_a_textured_diffuse_bsdf_is_lambert_with_its_texture(texture):
    """Mitsuba's own scenes put a checkerboard ``diffuse`` under everything (17 of 35 of
    mitsuba-data's docs scenes): the hack shades it as the phong model with a textured k_d and
    k_s = 0, evaluating the BSDF's own reflectance per ray, so that it matches Mitsuba's
    ``direct`` on the same rays pixel for pixel (a point light, no noise), checker and all."""
    import mitsuba as mi
    from phongvsphys.hack import render_hack

    if texture["type"] == "checkerboard":
        texture = dict(texture, to_uv=mi.ScalarTransform4f().scale([texture["to_uv"], texture["to_uv"], 1]))
    else:
        pixels = np.random.default_rng(2).uniform(0.05, 0.95, (8, 8, 3)).astype(np.float32)
        texture = dict(texture, bitmap=mi.Bitmap(pixels))
    scene = mi.load_dict({
        "type": "scene", "integrator": {"type": "direct"},
        "sensor": {"type": "perspective", "fov": 40,
                   "to_world": mi.ScalarTransform4f().look_at([0, 0, 3], [0, 0, 0], [0, 1, 0]),
                   "film": {"type": "hdrfilm", "width": 32, "height": 32, "rfilter": {"type": "box"}}},
        "floor": {"type": "rectangle", "bsdf": {"type": "diffuse", "reflectance": texture}},
        "light": {"type": "point", "position": [0.3, 0.2, 2.0], "intensity": {"type": "rgb", "value": 4.0}}})
    reference = np.asarray(mi.render(scene, spp=4, seed=1))
    image = render_hack(scene, convention="physical", shadows=True, spp=4, seed=1)
    lit = _lit(reference)
    assert lit.mean() > 0.4  # the plane fills most of the frame (half of it black squares at most)
    assert _relative_l1(image, reference, lit) < 1e-4
    # The texture, not its mean: the image has the texture's contrast (its hue, or black squares).
    hue_contrast = np.ptp(reference[lit][:, 2] / reference[lit].sum(axis=-1))
    assert hue_contrast > 0.3 or lit.mean() < 0.7


def test_a_diffuse_bsdf_of_vertex_colours_is_shaded_though_its_uv_mean_is_black():
    """A ``mesh_attribute`` reflectance (vertex colours) has no value away from its mesh's
    interactions, so the texture's nominal mean reads black; the material is textured, so the
    hack shades it per ray all the same, as Mitsuba's ``direct`` does."""
    import mitsuba as mi
    from phongvsphys.hack import render_hack

    props = mi.Properties()
    props["bsdf"] = mi.load_dict({"type": "diffuse", "reflectance": {"type": "mesh_attribute", "name": "vertex_color"}})
    mesh = mi.Mesh("quad", 4, 2, props)
    params = mi.traverse(mesh)
    params["vertex_positions"] = mi.Float(np.array([-1, -1, 0, 1, -1, 0, 1, 1, 0, -1, 1, 0], np.float32))
    params["faces"] = mi.UInt32(np.array([0, 1, 2, 0, 2, 3], np.uint32))
    mesh.add_attribute("vertex_color", 3, mi.Float(np.array([1, 0, 0, 0, 1, 0, 0, 0, 1, 1, 1, 0], np.float32)))
    params.update()
    scene = mi.load_dict({
        "type": "scene", "integrator": {"type": "direct"},
        "sensor": {"type": "perspective", "fov": 40,
                   "to_world": mi.ScalarTransform4f().look_at([0, 0, 3], [0, 0, 0], [0, 1, 0]),
                   "film": {"type": "hdrfilm", "width": 16, "height": 16, "rfilter": {"type": "box"}}},
        "quad": mesh, "light": {"type": "point", "position": [0.3, 0.2, 2.0], "intensity": {"type": "rgb", "value": 4.0}}})
    reference = np.asarray(mi.render(scene, spp=4, seed=1))
    image = render_hack(scene, convention="physical", shadows=True, spp=4, seed=1)
    lit = _lit(reference)
    assert lit.mean() > 0.5 and _relative_l1(image, reference, lit) < 1e-4


def _direct_reference(scene, spp, seed, passes):
    """Mitsuba's ``direct`` integrator on render_hack's own primary rays, averaged over
    ``passes`` independent samplers, box-filtered like render_hack: an (H, W, 3) image."""
    import drjit as dr
    import mitsuba as mi
    from phongvsphys.hack import gbuffer

    gb = gbuffer(scene, spp, seed)
    rays = mi.RayDifferential3f(mi.Ray3f(gb.eye, gb.direction))
    integrator = mi.load_dict({"type": "direct"})
    sampler = mi.load_dict({"type": "independent"})
    count = dr.width(gb.eye)
    total = dr.zeros(mi.Color3f, count)
    for k in range(passes):  # a loop over Monte Carlo passes, each one vectorised kernel
        sampler.seed(10_000 + k, count)
        spectrum, _, _ = integrator.sample(scene, sampler, rays, None, True)
        total += mi.Color3f(spectrum)
        dr.eval(total)
    total = total * gb.weight * (1.0 / passes)
    pixels = [np.asarray(dr.block_sum(total[c], spp)) / spp for c in range(3)]
    return np.stack(pixels, axis=-1).reshape(gb.height, gb.width, 3)


@pytest.mark.slow
@pytest.mark.parametrize("kinds,passes", [(("area",), 1024), (("point", "spot", "directional", "area"), 512)],
                         ids=["area", "all-four"])
def test_physical_matches_mitsuba_direct_for_area_lights(tmp_path, kinds, passes):
    import mitsuba as mi
    from phongvsphys.hack import render_hack

    path = _check_scene_file(tmp_path, kinds)
    scene = mi.load_file(path, width=48, height=36)
    spp, seed = 16, 5
    reference = _direct_reference(scene, spp, seed, passes)
    image = render_hack(scene, convention="physical", shadows=True, spp=spp, seed=seed, area_samples=256)
    lit = _lit(reference)
    error, bias = _relative_l1(image, reference, lit), _relative_bias(image, reference, lit)
    print(f"\n{'+'.join(kinds)}: mean relative error over {lit.sum()} lit pixels {error:.4f}, "
          f"bias of the mean {bias:+.4f} ({spp * passes} Mitsuba light samples per pixel)")
    assert error < 0.01
    assert abs(bias) < 0.003


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["point", "spot", "directional", "area"])
def test_physical_agrees_with_an_independent_mitsuba_render(tmp_path, kind):
    """Independent of the ray matching: plain mi.render with its own seed. Per pixel the two
    differ by Monte Carlo noise (printed next to the noise between two Mitsuba renders);
    the means over the lit pixels agree."""
    import mitsuba as mi
    from phongvsphys.hack import render_hack

    scene = mi.load_file(_check_scene_file(tmp_path, [kind]), width=32, height=24)
    reference = np.asarray(mi.render(scene, spp=1024, seed=11))
    other = np.asarray(mi.render(scene, spp=1024, seed=12))
    image = render_hack(scene, convention="physical", shadows=True, spp=256, seed=13, area_samples=256)
    lit = _lit(reference)
    bias = _relative_bias(image, reference, lit)
    print(f"\n{kind}: independent seeds: mean relative error {_relative_l1(image, reference, lit):.4f} "
          f"(Mitsuba vs Mitsuba: {_relative_l1(other, reference, lit):.4f}), bias of the mean {bias:+.4f}")
    assert abs(bias) < 0.005


@pytest.mark.slow
@pytest.mark.parametrize("lobe,exponent", [("phong", 25.0), ("blinn", 80.0)])
def test_physical_constant_environment_on_a_convex_sphere(lobe, exponent):
    """A lone convex sphere cannot occlude its own upper hemisphere, so Mitsuba's direct
    lighting from a constant environment is exactly the evaluator's unoccluded ambient
    response L (k_d + k_s a(N.V))."""
    from phongvsphys.hack import gbuffer, render_hack

    bsdf = {"type": "phong", "diffuse_reflectance": {"type": "rgb", "value": [0.5, 0.3, 0.2]},
            "specular_reflectance": {"type": "rgb", "value": [0.4, 0.4, 0.4]}, "exponent": exponent, "lobe": lobe}
    sky = {"sky": {"type": "constant", "radiance": {"type": "rgb", "value": [1.0, 0.9, 0.8]}}}
    scene = _lone_sphere_scene(res=32, bsdf=bsdf, emitters=sky)
    spp, seed = 4, 1
    reference = _direct_reference(scene, spp, seed, passes=512)
    image = render_hack(scene, convention="physical", shadows=True, spp=spp, seed=seed)
    sphere = np.all(np.asarray(gbuffer(scene, spp, seed).shape_index).reshape(32, 32, spp) == 0, axis=-1)
    error, bias = _relative_l1(image, reference, sphere), _relative_bias(image, reference, sphere)
    print(f"\nconstant environment, {lobe} lobe n={exponent:g}: mean relative error over "
          f"{sphere.sum()} sphere pixels {error:.4f}, bias {bias:+.4f}")
    assert error < 0.01 and abs(bias) < 0.003


# --------------------------------------------------------------------------------------
# G-buffer
# --------------------------------------------------------------------------------------

def test_gbuffer_is_mitsubas_aov_gbuffer(tmp_path):
    import mitsuba as mi
    from phongvsphys.hack import gbuffer

    scene = mi.load_file(_check_scene_file(tmp_path, ["point"]), width=40, height=30)
    aov = mi.load_dict({"type": "aov", "aovs": "p:position,n:sh_normal,i:shape_index"})
    mitsuba = np.asarray(mi.render(scene, integrator=aov, spp=1, seed=9))
    gb = gbuffer(scene, spp=1, seed=9)
    position = np.asarray(gb.position).T.reshape(30, 40, 3)
    normal = np.asarray(gb.normal).T.reshape(30, 40, 3)
    index = np.asarray(gb.shape_index).reshape(30, 40)
    hit = index >= 0
    np.testing.assert_allclose(position[hit], mitsuba[..., 0:3][hit], atol=1e-5)
    np.testing.assert_allclose(normal[hit], mitsuba[..., 3:6][hit], atol=1e-5)
    # Mitsuba's shape_index AOV is its own registry id (0: miss): one-to-one with ours.
    pairs = set(zip(index.ravel().tolist(), mitsuba[..., 6].ravel().tolist()))
    assert len(pairs) == len({a for a, _ in pairs}) == len({b for _, b in pairs}) == 4
    assert (-1, 0.0) in pairs


def _lone_sphere_scene(radius=1.0, distance=5.0, fov=30.0, res=48, emitters="", bsdf=None):
    import mitsuba as mi
    scene = {
        "type": "scene",
        "sensor": {"type": "perspective", "fov": fov,
                   "to_world": mi.ScalarTransform4f().look_at([0, 0, distance], [0, 0, 0], [0, 1, 0]),
                   "film": {"type": "hdrfilm", "width": res, "height": res, "rfilter": {"type": "box"}}},
        "ball": {"type": "sphere", "radius": radius,
                 "bsdf": bsdf or {"type": "phong", "diffuse_reflectance": {"type": "rgb", "value": [0.5, 0.4, 0.3]},
                                  "specular_reflectance": {"type": "rgb", "value": [0.3, 0.3, 0.3]},
                                  "exponent": 25.0}},
    }
    scene.update(emitters or {})
    return mi.load_dict(scene)


def test_the_gbuffer_traces_its_rays_once_for_the_normals_shadow_rays_leave_along():
    """Every shade reads the geometric normal (shadow rays leave along it): it is evaluated in
    the G-buffer's own kernel, so reading it launches nothing. Left lazy, its first read traced
    every primary ray again (0.5 s a G-buffer at the budget's 256 x 256 x 64)."""
    import drjit as dr

    from phongvsphys.hack import gbuffer

    scene = _lone_sphere_scene(radius=1.2, res=24)  # held: a lazy value would trace in it
    gb = gbuffer(scene, spp=3, seed=1)
    dr.set_flag(dr.JitFlag.KernelHistory, True)
    try:
        dr.kernel_history_clear()
        normal = gb.geometric_normal
        dr.eval(normal)
        assert [k for k in dr.kernel_history() if k.get("operation_count")] == []
    finally:
        dr.set_flag(dr.JitFlag.KernelHistory, False)
    hit = np.asarray(gb.shape_index) == 0
    p, n = np.asarray(gb.position).T[hit], np.asarray(normal).T[hit]
    np.testing.assert_allclose(n, p / 1.2, atol=1e-5)  # the sphere's outward normal, as traced


def test_the_interaction_textures_read_is_evaluated_in_one_kernel_once():
    """A textured material reads the whole interaction (uv and the rest) at its rays: all its
    fields come from one kernel, one trace, the first time and from memory after. A gather of
    the lazy interaction evaluated them one by one, each kernel tracing every ray again."""
    import drjit as dr
    import mitsuba as mi

    from phongvsphys.hack import gbuffer

    scene = _lone_sphere_scene(radius=1.2, res=16)
    gb = gbuffer(scene, spp=2, seed=3)
    dr.set_flag(dr.JitFlag.KernelHistory, True)
    try:
        dr.kernel_history_clear()
        si = gb.evaluated_interaction()
        first = [k for k in dr.kernel_history() if k.get("operation_count")]
        rays = dr.arange(mi.UInt32, 7)
        dr.eval(dr.gather(type(si), gb.evaluated_interaction(), rays))
        again = [k for k in dr.kernel_history() if k.get("operation_count")]
    finally:
        dr.set_flag(dr.JitFlag.KernelHistory, False)
    assert len(first) == 1
    assert len(again) <= 1 and all(k["size"] == 7 for k in again)  # the gather itself, no trace
    hit = np.asarray(gb.shape_index) == 0
    uv = np.asarray(si.uv).T[hit]
    assert uv.size and np.all((uv >= 0.0) & (uv <= 1.0))


def test_a_gbuffer_of_a_scene_no_one_else_holds_can_still_read_its_lazy_fields():
    """The interaction's fields the G-buffer does not evaluate (uv, for textures) are traced in
    its scene when first read: the G-buffer holds the scene, so a scene loaded for it alone
    (here a dictionary's, dropped at once) stays alive for them. Freed, that read was a
    segmentation fault."""
    import gc

    from phongvsphys.hack import gbuffer

    gb = gbuffer(_lone_sphere_scene(radius=1.2, res=16), spp=2, seed=3)
    gc.collect()
    uv = np.asarray(gb.interaction.uv).T[np.asarray(gb.shape_index) == 0]
    assert uv.size and np.all((uv >= 0.0) & (uv <= 1.0))


def test_gbuffer_lies_on_the_sphere_with_outward_normals():
    from phongvsphys.hack import gbuffer

    gb = gbuffer(_lone_sphere_scene(radius=1.2, res=24), spp=3, seed=1)
    assert (gb.width, gb.height, gb.spp) == (24, 24, 3)
    index = np.asarray(gb.shape_index)
    assert index.size == 24 * 24 * 3 and set(np.unique(index)) == {-1, 0}
    p = np.asarray(gb.position).T[index == 0]
    n = np.asarray(gb.normal).T[index == 0]
    np.testing.assert_allclose(np.linalg.norm(p, axis=1), 1.2, atol=1e-5)
    np.testing.assert_allclose(n, p / 1.2, atol=1e-5)
    # The eye is the ray origin: on the near-clip plane (0.01) in front of the camera at z = 5,
    # so the view vector (eye - p) is exactly the reversed ray direction.
    eye, direction = np.asarray(gb.eye).T, np.asarray(gb.direction).T
    np.testing.assert_allclose(eye[:, 2], 5.0 - 0.01, atol=1e-6)
    view = eye[index == 0] - p
    np.testing.assert_allclose(view / np.linalg.norm(view, axis=1, keepdims=True), -direction[index == 0], atol=1e-5)
    assert np.all(np.einsum("ij,ij->i", n, view) > 0.0)  # the visible side


def test_spp_rays_are_averaged_into_pixel_coverage():
    """Ambient only, lecture convention: a pixel is k_a I_a times the fraction of its rays that
    hit the sphere, so the image sums to k_a I_a times the sphere's projected area in pixels."""
    from phongvsphys.hack import render_hack

    radius, distance, fov, res = 1.0, 5.0, 30.0, 48
    scene = _lone_sphere_scene(radius, distance, fov, res,
                               {"env": {"type": "constant", "radiance": {"type": "rgb", "value": [0.5, 0.5, 0.5]}}})
    # Miss pixels show the constant environment's radiance, 0.5: take it out.
    image = render_hack(scene, convention="lecture", spp=64, seed=2) - 0.5
    k_a = np.array([0.5, 0.4, 0.3])  # the phong BSDF's ambient_reflectance defaults to its diffuse
    coverage = image / ((k_a - 1.0) * 0.5)  # hit: k_a I_a, miss: I_a, mixed in proportion
    # A sphere on the optical axis projects to a disc of radius tan(asin(r/d)) on the z=1 plane.
    pixels_per_unit = (res / 2) / math.tan(math.radians(fov / 2))
    disc = math.pi * (math.tan(math.asin(radius / distance)) * pixels_per_unit) ** 2
    np.testing.assert_allclose(coverage.sum(axis=(0, 1)), disc, rtol=0.01)
    partial = (coverage[..., 0] > 0.05) & (coverage[..., 0] < 0.95)
    assert partial.sum() > 0.5 * 2 * math.pi * math.sqrt(disc / math.pi)  # silhouette pixels are mixed


# --------------------------------------------------------------------------------------
# Scene import: lights and materials
# --------------------------------------------------------------------------------------

ALL_EMITTERS = """<scene version="3.0.0">
    <emitter type="point" id="bulb"><point name="position" value="1, 2, 3"/><rgb name="intensity" value="4, 5, 6"/></emitter>
    <emitter type="spot" id="torch">
        <transform name="to_world"><lookat origin="0, 5, 0" target="0, 0, 1" up="0, 0, 1"/></transform>
        <rgb name="intensity" value="7"/><float name="cutoff_angle" value="35"/><float name="beam_width" value="12"/>
    </emitter>
    <emitter type="spot" id="default_beam"><float name="cutoff_angle" value="40"/></emitter>
    <emitter type="directional" id="sun"><vector name="direction" value="0, -2, 0"/><rgb name="irradiance" value="3"/></emitter>
    <emitter type="constant" id="sky"><rgb name="radiance" value="0.1, 0.2, 0.3"/></emitter>
    <shape type="rectangle" id="panel">
        <transform name="to_world"><scale x="2" y="0.5"/><rotate x="1" angle="90"/><translate y="4"/></transform>
        <emitter type="area"><rgb name="radiance" value="8"/></emitter>
    </shape>
    <shape type="rectangle" id="flipped_panel">
        <boolean name="flip_normals" value="true"/>
        <transform name="to_world"><translate z="-3"/></transform>
        <emitter type="area"><rgb name="radiance" value="2"/></emitter>
    </shape>
    <shape type="disk" id="round_lamp">
        <transform name="to_world"><scale value="0.5"/><translate x="3"/></transform>
        <emitter type="area"><rgb name="radiance" value="1, 2, 3"/></emitter>
    </shape>
</scene>
"""


def test_every_supported_emitter_is_imported_with_its_parameters():
    import mitsuba as mi
    from phongvsphys.hack import lights_from_scene
    from phongvsphys.lights import AmbientLight, AreaLight, DirectionalLight, PointLight, SpotLight

    lights = lights_from_scene(mi.load_string(ALL_EMITTERS), area_samples=32)
    kinds = [type(light) for light in lights]
    assert kinds.count(PointLight) == 1 and kinds.count(SpotLight) == 2 and kinds.count(AreaLight) == 3
    assert kinds.count(DirectionalLight) == 1 and kinds.count(AmbientLight) == 1

    point = next(x for x in lights if isinstance(x, PointLight))
    assert point.position == pytest.approx((1, 2, 3)) and point.intensity == pytest.approx((4, 5, 6))
    assert point.attenuation == (1.0, 0.0, 0.0)  # Mitsuba's lights have no attenuation constants

    spots = [x for x in lights if isinstance(x, SpotLight)]
    torch = next(s for s in spots if s.cutoff_deg == pytest.approx(35))
    assert torch.position == pytest.approx((0, 5, 0), abs=1e-6)
    # The spot's axis is its local +z: from its origin towards the lookat target.
    np.testing.assert_allclose(torch.axis, np.array([0, -5, 1]) / math.sqrt(26), atol=1e-6)
    assert torch.beam_width == pytest.approx(12) and torch.falloff == "mitsuba"
    assert torch.intensity == pytest.approx((7, 7, 7))
    default = next(s for s in spots if s.cutoff_deg == pytest.approx(40))
    assert default.beam_width == pytest.approx(30)  # Mitsuba's default: 3/4 of the cutoff
    np.testing.assert_allclose(default.axis, (0, 0, 1), atol=1e-6)

    sun = next(x for x in lights if isinstance(x, DirectionalLight))
    np.testing.assert_allclose(sun.to_light, (0, 1, 0), atol=1e-6)  # it travels down
    assert sun.intensity == pytest.approx((3, 3, 3))
    sky = next(x for x in lights if isinstance(x, AmbientLight))
    assert sky.intensity == pytest.approx((0.1, 0.2, 0.3))

    areas = [x for x in lights if isinstance(x, AreaLight)]
    assert all(a.samples == 32 for a in areas)
    panel = next(a for a in areas if a.radiance == pytest.approx((8, 8, 8)))
    assert panel.shape == "rectangle" and panel.center == pytest.approx((0, 4, 0), abs=1e-6)
    assert panel.area == pytest.approx(4 * 2 * 0.5)
    np.testing.assert_allclose(panel.normal, (0, -1, 0), atol=1e-6)  # rotate x 90: +z -> -y
    flipped = next(a for a in areas if a.radiance == pytest.approx((2, 2, 2)))
    np.testing.assert_allclose(flipped.normal, (0, 0, -1), atol=1e-6)  # flip_normals honoured
    lamp = next(a for a in areas if a.shape == "disk")
    assert lamp.center == pytest.approx((3, 0, 0), abs=1e-6) and lamp.area == pytest.approx(math.pi * 0.25)
    np.testing.assert_allclose(lamp.normal, (0, 0, 1), atol=1e-6)


def test_area_light_emits_on_the_side_mitsuba_does():
    """A panel seen by the camera: its front shows its radiance (Mitsuba's own emitter
    evaluation), and it lights a floor only on its emitting side."""
    import mitsuba as mi
    from phongvsphys.hack import render_hack

    def scene(flip):
        return mi.load_dict({
            "type": "scene",
            "sensor": {"type": "perspective", "fov": 60,
                       "to_world": mi.ScalarTransform4f().look_at([0, 0, 4], [0, 0, 0], [0, 1, 0]),
                       "film": {"type": "hdrfilm", "width": 16, "height": 16, "rfilter": {"type": "box"}}},
            "panel": {"type": "rectangle", "flip_normals": flip, "to_world": mi.ScalarTransform4f().scale(0.5),
                      "emitter": {"type": "area", "radiance": {"type": "rgb", "value": [3, 2, 1]}}},
        })
    front = render_hack(scene(False), convention="lecture")
    back = render_hack(scene(True), convention="lecture")
    np.testing.assert_allclose(front[8, 8], (3, 2, 1))
    np.testing.assert_allclose(back[8, 8], 0.0)


def test_unsupported_emitters_are_named():
    import mitsuba as mi
    from phongvsphys.hack import lights_from_scene

    # An environment map is approximated by its mean radiance (a uniform map: exactly its value).
    envmap = mi.load_dict({"type": "scene", "world": {"type": "envmap",
                                                      "bitmap": mi.Bitmap(np.full((4, 8, 3), 0.5, np.float32))}})
    (ambient,) = lights_from_scene(envmap)
    assert np.allclose(ambient.intensity, 0.5, rtol=1e-4)
    on_sphere = mi.load_dict({"type": "scene", "glowing_ball": {"type": "sphere", "emitter": {"type": "area"}}})
    with pytest.raises(ValueError, match=r"shape 'glowing_ball'.*rectangle, disk.*Sphere"):
        lights_from_scene(on_sphere)
    # A textured area light: the hack's stated approximation is its mean radiance over the surface.
    half = np.ones((2, 2, 3), dtype=np.float32)
    half[:, 1] = 3.0  # one half 1, the other 3: mean 2
    textured = mi.load_dict({"type": "scene", "tv": {"type": "rectangle", "emitter": {
        "type": "area", "radiance": {"type": "bitmap", "bitmap": mi.Bitmap(half), "filter_type": "nearest",
                                     "raw": True}}}})
    (panel,) = lights_from_scene(textured)
    assert np.allclose(panel.radiance, 2.0, rtol=1e-3)


def test_unsupported_bsdf_error_names_the_shape():
    import mitsuba as mi
    from phongvsphys.hack import materials_from_scene, render_hack

    glass = _lone_sphere_scene(bsdf={"type": "dielectric"})
    with pytest.raises(ValueError, match=r"shape 'ball'"):
        materials_from_scene(glass)
    # twosided around a supported BSDF maps to it (mapping.phong_equivalent); around a blend it cannot.
    blend = {"type": "blendbsdf", "weight": 0.5, "a": {"type": "diffuse"}, "b": {"type": "diffuse"}}
    with pytest.raises(ValueError, match=r"\(twosided\) on shape 'ball'.*'blendbsdf'"):
        render_hack(_lone_sphere_scene(bsdf={"type": "twosided", "material": blend}))


def test_materials_from_phong_and_physical_bsdfs():
    import mitsuba as mi
    from phongvsphys.hack import materials_from_scene
    from phongvsphys.mapping import blinn_exponent_from_alpha

    scene = mi.load_dict({
        "type": "scene",
        "a_phong": {"type": "sphere", "center": [0, 0, 0], "bsdf": {
            "type": "phong", "diffuse_reflectance": {"type": "rgb", "value": [0.4, 0.3, 0.2]},
            "specular_reflectance": {"type": "rgb", "value": [0.2, 0.2, 0.2]}, "exponent": 40.0,
            "ambient_reflectance": {"type": "rgb", "value": [0.1, 0.05, 0.0]}, "lobe": "blinn"}},
        "b_default_ambient": {"type": "sphere", "center": [3, 0, 0], "bsdf": {
            "type": "phong", "diffuse_reflectance": {"type": "rgb", "value": [0.5, 0.6, 0.1]}}},
        "c_chalk": {"type": "sphere", "center": [6, 0, 0], "bsdf": {
            "type": "diffuse", "reflectance": {"type": "rgb", "value": [0.7, 0.6, 0.5]}}},
        "d_plastic": {"type": "sphere", "center": [9, 0, 0], "bsdf": {
            "type": "roughplastic", "alpha": 0.2, "diffuse_reflectance": {"type": "rgb", "value": [0.3, 0.3, 0.6]}}},
        "e_too_bright": {"type": "sphere", "center": [12, 0, 0], "bsdf": {
            "type": "phong", "diffuse_reflectance": {"type": "rgb", "value": [0.9, 0.9, 0.9]},
            "specular_reflectance": {"type": "rgb", "value": [0.6, 0.6, 0.6]}}},
    })
    names = [shape.id() for shape in scene.shapes()]
    lecture = dict(zip(names, materials_from_scene(scene, "lecture")))
    physical = dict(zip(names, materials_from_scene(scene, "physical")))
    a = lecture["a_phong"]
    assert a.ambient == pytest.approx((0.1, 0.05, 0.0)) and a.diffuse == pytest.approx((0.4, 0.3, 0.2))
    assert a.specular == pytest.approx((0.2, 0.2, 0.2)) and a.shininess == pytest.approx(40) and a.lobe == "blinn"
    b = lecture["b_default_ambient"]
    assert b.ambient == pytest.approx(b.diffuse) and b.lobe == "phong" and b.shininess == pytest.approx(30)
    c = lecture["c_chalk"]
    assert c.diffuse == pytest.approx((0.7, 0.6, 0.5)) and c.ambient == c.diffuse and c.specular == (0, 0, 0)
    d = lecture["d_plastic"]
    assert d.shininess == pytest.approx(float(blinn_exponent_from_alpha(0.2)), rel=1e-5)
    eta = 1.49 / 1.000277  # roughplastic's default int_ior / ext_ior
    assert d.specular == pytest.approx([((eta - 1) / (eta + 1)) ** 2] * 3, rel=1e-4)
    # The phong plugin rescales k_d + k_s = 1.5 to 0.99: the physical convention follows it.
    e_lecture, e_physical = lecture["e_too_bright"], physical["e_too_bright"]
    assert e_lecture.diffuse == pytest.approx((0.9,) * 3)
    assert e_physical.energy_scale * (e_physical.diffuse[0] + e_physical.specular[0]) == pytest.approx(0.99, rel=1e-5)
    assert e_physical.diffuse == e_lecture.diffuse  # the normalised lobe applies the scale, not the import
    assert physical["a_phong"] == a

    raw = _lone_sphere_scene(bsdf={"type": "phong", "normalized": False})
    with pytest.raises(ValueError, match=r"shape 'ball'.*normalized=false"):
        materials_from_scene(raw, "physical")
    assert materials_from_scene(raw, "lecture")[0].shininess == pytest.approx(30)


# --------------------------------------------------------------------------------------
# Shadows
# --------------------------------------------------------------------------------------

@pytest.mark.parametrize("convention", ["lecture", "physical"])
def test_a_lone_convex_sphere_never_shadows_itself(convention):
    """No shadow acne: a shadow ray leaving the lit side of a sphere never hits it."""
    import mitsuba as mi
    from phongvsphys.hack import render_hack

    lights = {"bulb": {"type": "point", "position": [2.0, 1.5, 3.0], "intensity": {"type": "rgb", "value": [9, 9, 9]}},
              "sun": {"type": "directional", "direction": [1.0, -0.2, -0.3]},
              "panel": {"type": "rectangle", "to_world": mi.ScalarTransform4f().look_at([0, 3, 1], [0, 0, 0], [0, 0, 1]),
                        "emitter": {"type": "area", "radiance": {"type": "rgb", "value": [2, 2, 2]}}}}
    scene = _lone_sphere_scene(res=32, emitters=lights)
    lit = render_hack(scene, convention=convention, shadows=True, spp=2, area_samples=16)
    unshadowed = render_hack(scene, convention=convention, shadows=False, spp=2, area_samples=16)
    assert unshadowed.max() > 0.1
    # Equal up to float rounding (the shadowed kernel fuses differently); an acne sample
    # would remove a whole light's term from a ray, a relative change of 1/spp or more.
    np.testing.assert_allclose(lit, unshadowed, rtol=1e-4, atol=1e-6)


def test_area_light_casts_a_soft_shadow():
    """lecture_area.xml: under the sphere an umbra; around it a penumbra of intermediate values."""
    from phongvsphys.hack import gbuffer, load_scene, render_hack

    scene = load_scene(os.path.join(SCENES_DIR, "lecture_area.xml"), width=64, height=48, ambient=0.0)
    # The lecture's point-light stand-in for the panel casts a hard shadow: the panel's shape does this.
    shadowed = render_hack(scene, Factors(light_shapes=True, shadows=True), spp=4, area_samples=64)
    open_sky = render_hack(scene, Factors(light_shapes=True), spp=4, area_samples=64)
    index = np.asarray(gbuffer(scene, spp=4).shape_index).reshape(48, 64, 4)
    floor_index = [s.id() for s in scene.shapes()].index("floor")
    floor = np.all(index == floor_index, axis=-1)
    ratio = shadowed[..., 0][floor] / open_sky[..., 0][floor]
    assert np.all(ratio <= 1.0 + 1e-6)
    assert np.sum(ratio < 0.05) > 10  # umbra: no point of the panel visible
    assert np.sum((ratio > 0.1) & (ratio < 0.9)) > 2 * np.sum(ratio < 0.05)  # a wider penumbra
    assert np.sum(ratio > 0.999) > floor.sum() / 3  # most of the floor sees the whole panel


# --------------------------------------------------------------------------------------
# The lecture's figures
# --------------------------------------------------------------------------------------

def _lecture_scene(name, **parameters):
    from phongvsphys.hack import load_scene
    return load_scene(os.path.join(SCENES_DIR, f"lecture_{name}.xml"), **parameters)


def test_every_lecture_scene_is_a_real_mitsuba_scene_and_renders():
    import mitsuba as mi
    from phongvsphys.hack import render_hack

    paths = sorted(glob.glob(os.path.join(SCENES_DIR, "lecture_*.xml")))
    names = {os.path.basename(p)[len("lecture_"):-4] for p in paths}
    assert names == {"ambient", "directional", "point", "spot", "area", "lambert_angles", "phong_grid"}
    for path in paths:
        scene = mi.load_file(path, width=24, height=16, spp=2)
        film = scene.sensors()[0].film()
        assert tuple(film.crop_size()) == (24, 16)
        assert film.rfilter().is_box_filter()
        mitsuba = np.asarray(mi.render(scene))
        assert np.isfinite(mitsuba).all() and mitsuba.max() > 0.0
        for convention in ("lecture", "opengl", "physical"):
            image = render_hack(scene, convention=convention, shadows=True, spp=2, area_samples=16)
            assert image.shape == (16, 24, 3) and image.dtype == np.float32
            assert np.isfinite(image).all() and image.max() > 0.0, (path, convention)


def test_ambient_only_scene_is_flat_k_a_times_i_a():
    """'A scene lit only with an ambient light source': every surface point is k_a I_a."""
    from phongvsphys.hack import gbuffer, render_hack

    scene = _lecture_scene("ambient", width=32, height=24, ambient=0.6)
    image = render_hack(scene, convention="lecture", spp=1)
    index = np.asarray(gbuffer(scene, spp=1).shape_index).reshape(24, 32)
    names = [s.id() for s in scene.shapes()]
    np.testing.assert_allclose(image[index == names.index("sphere")], np.tile([0.42, 0.12, 0.09], (np.sum(index == names.index("sphere")), 1)), rtol=1e-6)
    np.testing.assert_allclose(image[index == names.index("floor")], 0.3, rtol=1e-6)
    np.testing.assert_allclose(image[index == -1], 0.6, rtol=1e-6)  # the background is the environment


def test_directional_and_point_scenes_add_to_the_ambient_term():
    from phongvsphys.hack import render_hack

    ambient = render_hack(_lecture_scene("ambient", width=32, height=24, ambient=0.15), spp=2)
    for name in ("directional", "point"):
        lit = render_hack(_lecture_scene(name, width=32, height=24), spp=2)
        assert np.all(lit >= ambient - 1e-6)  # the lecture's sum only adds light
        assert (lit - ambient).max() > 0.5
    # Without shadows, the floor behind the sphere is lit; with them it is back to ambient.
    scene = _lecture_scene("directional", width=32, height=24)
    assert render_hack(scene, shadows=True).sum() < render_hack(scene, shadows=False).sum()


def test_spot_scene_lights_only_inside_its_cone():
    from phongvsphys.hack import gbuffer, render_hack

    scene = _lecture_scene("spot", width=48, height=36, ambient=0.0)
    image = render_hack(scene, convention="lecture", spp=1)
    gb = gbuffer(scene, spp=1)
    position = np.asarray(gb.position).T.reshape(36, 48, 3)
    index = np.asarray(gb.shape_index).reshape(36, 48)
    floor = index == [s.id() for s in scene.shapes()].index("floor")
    apex, target = np.array([1.5, 4.5, 1.5]), np.array([-0.3, 0.0, -0.3])
    axis = (target - apex) / np.linalg.norm(target - apex)
    to_point = position - apex
    angle = np.degrees(np.arccos(np.einsum("ijk,k->ij", to_point, axis) / np.linalg.norm(to_point, axis=-1)))
    assert np.all(image[floor & (angle > 30.01)] == 0.0)  # outside the cutoff: dark
    inside = floor & (angle < 19.0)
    assert inside.sum() > 20 and np.all(image[inside][:, 0] > 0.1)


def test_lambertian_sphere_at_several_lighting_angles():
    """Sphere k is lit from angle a_k off the view direction: the lit part shrinks as a_k grows,
    and its brightest point is k_d I (N.L = 1) while that point is visible (a <= 90)."""
    from phongvsphys.hack import gbuffer, render_hack

    scene = _lecture_scene("lambert_angles", width=160, height=60)
    image = render_hack(scene, convention="lecture", spp=1)
    index = np.asarray(gbuffer(scene, spp=1).shape_index).reshape(60, 160)
    names = [s.id() for s in scene.shapes()]
    lit_fractions = []
    for angle in (0, 30, 60, 90, 120):
        sphere = index == names.index(f"sphere_{angle}deg")
        values = image[..., 0][sphere]
        lit_fractions.append(np.mean(values > 1e-6))
        if angle <= 60:
            assert values.max() == pytest.approx(0.8, abs=0.01)
    assert lit_fractions[0] == pytest.approx(1.0, abs=0.02)
    assert all(a > b for a, b in zip(lit_fractions, lit_fractions[1:]))
    assert lit_fractions[3] == pytest.approx(0.5, abs=0.1)  # lit from above: the upper half


def test_phong_grid_highlights_narrow_as_n_grows():
    """Columns n = 3, 10, 30, 100: the specular highlight (above the diffuse red) shrinks."""
    from phongvsphys.hack import gbuffer, render_hack

    scene = _lecture_scene("phong_grid", width=128, height=96)
    # The spots' own (Mitsuba) falloff, flat inside the beam: the lecture's cos^e dims the rim spheres.
    image = render_hack(scene, Factors(light_shapes=True), spp=1)
    index = np.asarray(gbuffer(scene, spp=1).shape_index).reshape(96, 128)
    names = [s.id() for s in scene.shapes()]
    for row in range(3):
        areas = []
        for n in (3, 10, 30, 100):
            sphere = index == names.index(f"sphere_r{row}_n{n}")
            green = image[..., 1][sphere]  # k_d's green is 0.08: green is mostly highlight
            areas.append(np.sum(green > 0.2))
            assert green.max() > 0.3  # each sphere shows a highlight
        assert all(a > b for a, b in zip(areas, areas[1:])), (row, areas)


# --------------------------------------------------------------------------------------
# Interface
# --------------------------------------------------------------------------------------

def test_image_writes_as_exr_and_png(tmp_path):
    import mitsuba as mi
    from phongvsphys.hack import render_hack

    image = render_hack(_lecture_scene("point", width=20, height=12), spp=2)
    exr, png = str(tmp_path / "hack.exr"), str(tmp_path / "hack.png")
    mi.util.write_bitmap(exr, image, write_async=False)
    mi.util.write_bitmap(png, image, write_async=False)
    back = np.asarray(mi.Bitmap(exr))
    np.testing.assert_allclose(back, image, rtol=1e-3, atol=1e-4)  # EXR may store half floats
    back_png = mi.Bitmap(png)
    assert back_png.pixel_format() == mi.Bitmap.PixelFormat.RGB and np.asarray(back_png).shape == (12, 20, 3)
    mi.Bitmap(image).write(str(tmp_path / "direct.exr"))
    assert os.path.getsize(tmp_path / "direct.exr") > 0


def test_path_and_loaded_scene_give_the_same_image(tmp_path):
    import mitsuba as mi
    from phongvsphys.hack import render_hack

    path = _check_scene_file(tmp_path, ["point"])
    from_path = render_hack(path, convention="lecture", spp=2, seed=4)
    from_scene = render_hack(mi.load_file(path), convention="lecture", spp=2, seed=4)
    np.testing.assert_array_equal(from_path, from_scene)
    assert from_path.shape == (48, 64, 3)
    assert not np.array_equal(from_path, render_hack(path, convention="lecture", spp=2, seed=5))  # jitter


def test_lazy_package_exports():
    from phongvsphys.evaluator import shade
    from phongvsphys.hack import render_hack
    assert phongvsphys.render_hack is render_hack and phongvsphys.shade is shade
    with pytest.raises(AttributeError):
        phongvsphys.no_such_thing  # noqa: B018


def test_bad_arguments_are_named(tmp_path):
    from phongvsphys.hack import render_hack

    missing = str(tmp_path / "nope.xml")
    with pytest.raises(FileNotFoundError, match="nope.xml"):
        render_hack(missing)
    path = _check_scene_file(tmp_path, ["point"])
    with pytest.raises(ValueError, match="convention.*'phsyical'"):
        render_hack(path, convention="phsyical")
    with pytest.raises(ValueError, match="spp.*0"):
        render_hack(path, spp=0)
    with pytest.raises(ValueError, match="seed.*-1"):
        render_hack(path, seed=-1)
    with pytest.raises(ValueError, match="area_samples.*2.5"):
        render_hack(path, area_samples=2.5)
    with pytest.raises(ValueError, match="scene must be"):
        render_hack(42)


@pytest.mark.parametrize("light_kind", ["directional", "point"])
def test_shadow_rays_from_the_terminator_never_hit_their_own_sphere(light_kind):
    """Shadow acne at the terminator (issue 20, item 1): 20,000 of Mitsuba's own hit points on a
    lone sphere where 0 < N.L < 0.02 are all visible from the light. An origin offset along L
    leaves a point only about ``offset * N.L`` off the surface, less than the hit point's own
    rounding there, so the sphere hit itself at some of them; Mitsuba's offset along the
    geometric normal (``spawn_ray_to``) keeps a full ray-epsilon whatever N.L is. The check
    holds for a geometric reason, not for a CPU's rounding: it holds on every point."""
    import drjit as dr
    import mitsuba as mi
    from phongvsphys.hack import make_visibility

    scene = _lone_sphere_scene()
    count = 20_000
    rng = np.random.default_rng(1)
    # Rays along -y onto the sphere's side, aimed at heights z with N.z in (0, 0.02).
    x = rng.uniform(-0.9, 0.9, count)
    z = rng.uniform(1e-6, 0.02, count) * np.sqrt(1.0 - x * x)
    origin = mi.Point3f(mi.Float(x), mi.Float(np.full(count, 5.0)), mi.Float(z))
    si = scene.ray_intersect(mi.Ray3f(origin, mi.Vector3f(0.0, -1.0, 0.0)))
    assert bool(dr.all(si.is_valid()))
    if light_kind == "directional":  # a light straight above: N.L = N.z
        to_light, distance = mi.Vector3f(0.0, 0.0, 1.0) + dr.zeros(mi.Vector3f, count), dr.full(mi.Float, dr.inf, count)
    else:  # a point light far above, N.L close to N.z
        offset = mi.Point3f(0.0, 0.0, 1000.0) - si.p
        distance = dr.norm(offset)
        to_light = offset / distance
    n_dot_l = np.asarray(dr.dot(si.n, to_light))
    lit = n_dot_l > 0.0
    assert lit.sum() > 0.9 * count and np.quantile(n_dot_l[lit], 0.1) < 3e-3
    visible = np.asarray(make_visibility(scene)(si.p, to_light, distance, normals=si.n))
    assert visible[lit].all(), f"{(~visible[lit]).sum()} of {lit.sum()} lit terminator points shadow themselves"


def test_shapes_that_share_a_textured_diffuse_bsdf_are_shaded_together():
    """Each shape's material is read once per BSDF, so two shapes of one textured ``diffuse``
    share its texture object and one group (one kernel per launch), as phong ones do."""
    import mitsuba as mi
    from phongvsphys.render.lecture import LectureRenderer

    scene = mi.load_dict({
        "type": "scene",
        "sensor": {"type": "perspective", "to_world": mi.ScalarTransform4f().look_at([0, 0, 3], [0, 0, 0], [0, 1, 0]),
                   "film": {"type": "hdrfilm", "width": 8, "height": 8}},
        "floor": {"type": "diffuse", "reflectance": {"type": "checkerboard"}},
        "a": {"type": "rectangle", "bsdf": {"type": "ref", "id": "floor"}},
        "b": {"type": "sphere", "radius": 0.3, "bsdf": {"type": "ref", "id": "floor"}},
        "light": {"type": "point", "position": [0, 0, 2]}})
    assert [shapes for _, _, shapes in LectureRenderer(scene)._groups("physical")] == [[0, 1]]
