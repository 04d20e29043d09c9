"""Area lights on triangle meshes (:class:`phongvsphys.lights.MeshAreaLight`): their geometry
against hand-computed values, their sampling against the triangles' areas, and the lecture's
renderer with them against the rectangle light of the same quad and against Mitsuba ``direct``."""

from __future__ import annotations

import numpy as np
import pytest

from phongvsphys.lights import AreaLight, MeshAreaLight

#: A unit quad at y = 1.5 facing down (-y), as two triangles: the OBJ winding below.
QUAD = np.array([[-0.5, 1.5, -0.5], [0.5, 1.5, -0.5], [0.5, 1.5, 0.5], [-0.5, 1.5, 0.5]])
QUAD_FACES = np.array([[0, 1, 2], [0, 2, 3]])


def test_area_centroid_and_side_of_a_mesh_are_those_computed_by_hand():
    # Two triangles of areas 1/2 (centroid (1/3, 1/3, 0)) and 2 (centroid (2, 4/3, 2/3)), facing +z and +x.
    light = MeshAreaLight([[(0, 0, 0), (1, 0, 0), (0, 1, 0)], [(2, 0, 0), (2, 2, 0), (2, 2, 2)]], 1.0)
    assert light.area == pytest.approx(2.5)
    assert light.center == pytest.approx(((0.5 / 3 + 2 * 2) / 2.5, (0.5 / 3 + 2 * 4 / 3) / 2.5, 2 * (2 / 3) / 2.5))
    assert light.net_normal == pytest.approx((2.0, 0.0, 0.5))
    assert not light.closed
    quad = MeshAreaLight.from_arrays(QUAD, QUAD_FACES, 1.0)
    assert quad.area == pytest.approx(1.0) and quad.center == pytest.approx((0.0, 1.5, 0.0))
    assert quad.centre_normal == pytest.approx((0.0, -1.0, 0.0))
    # A value type: equal (and equally hashed) by value, its arrays its own and read-only.
    again = MeshAreaLight.from_arrays(QUAD.copy(), QUAD_FACES, 1.0)
    assert again == quad and hash(again) == hash(quad) and again != MeshAreaLight.from_arrays(QUAD, QUAD_FACES, 2.0)
    with pytest.raises(ValueError):
        quad.triangles[0, 0, 0] = 5.0


def test_a_closed_mesh_has_no_side_and_bad_meshes_are_named():
    # A tetrahedron: its face normals weighted by area sum to zero.
    corners = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=float)
    tetra = MeshAreaLight.from_arrays(corners, [[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]], 1.0)
    assert tetra.closed and tetra.centre_normal == (0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="area must be > 0"):
        MeshAreaLight([[(0, 0, 0), (1, 0, 0), (2, 0, 0)]], 1.0)
    with pytest.raises(ValueError, match=r"triangles must be a sequence of triangles, three 3-vectors each, got shape \(1, 2, 3\)"):
        MeshAreaLight([[(0, 0, 0), (1, 0, 0)]], 1.0)
    with pytest.raises(ValueError, match=r"triangles\[1\] must be finite"):
        MeshAreaLight([[(0, 0, 0), (1, 0, 0), (0, 1, 0)], [(0, 0, 0), (1, 0, float("nan")), (0, 1, 0)]], 1.0)
    with pytest.raises(ValueError, match="faces must index the 4 vertices"):
        MeshAreaLight.from_arrays(QUAD, [[0, 1, 4]], 1.0)
    with pytest.raises(ValueError, match="radiance must be >= 0"):
        MeshAreaLight.from_arrays(QUAD, QUAD_FACES, -1.0)


def test_points_fall_on_the_triangles_in_proportion_to_their_areas():
    """Triangles of areas 1/2 and 3/2 (one at z = 0, one at z = 5) get a quarter and three
    quarters of the quadrature points, each inside its triangle; the normals are the faces'."""
    import mitsuba as mi

    light = MeshAreaLight([[(0, 0, 0), (1, 0, 0), (0, 1, 0)], [(0, 0, 5), (0, 1, 5), (3, 0, 5)]], 1.0, samples=400)
    points = light.sample_points()
    first = points[:, 2] < 2.5
    assert first.sum() == 100
    assert np.all(points[first, :2].sum(axis=1) <= 1.0 + 1e-6) and np.all(points[~first, 0] / 3 + points[~first, 1] <= 1 + 1e-6)
    assert np.all(points[:, :2] >= -1e-6)
    # Uniform in area inside a triangle: the mean is its centroid (to 0.02 with 100 points).
    assert points[first].mean(axis=0) == pytest.approx((1 / 3, 1 / 3, 0.0), abs=0.02)
    u, v = light.sample_uv().T
    _, normal = light.surface_at(mi.Float(u), mi.Float(v))
    normal = np.asarray(normal).T
    assert np.allclose(normal[first], (0, 0, 1), atol=1e-6) and np.allclose(normal[~first], (0, 0, -1), atol=1e-6)


def _scene(light, size=24, spp=4):
    import mitsuba as mi

    return {"type": "scene",
            "camera": {"type": "perspective", "fov": 40,
                       "to_world": mi.ScalarTransform4f().look_at(origin=[0, 1, 5], target=[0, 0, 0], up=[0, 1, 0]),
                       "film": {"type": "hdrfilm", "width": size, "height": size, "rfilter": {"type": "box"}},
                       "sampler": {"type": "independent", "sample_count": spp}},
            "integrator": {"type": "direct"},
            "ball": {"type": "sphere", "radius": 0.6, "bsdf": {"type": "phong", "exponent": 20.0}},
            "floor": {"type": "rectangle", "bsdf": {"type": "diffuse"},
                      "to_world": mi.ScalarTransform4f().translate([0, -0.6, 0]).rotate([1, 0, 0], -90).scale(3)},
            "light": light}


def _quad_obj(tmp_path) -> str:
    path = tmp_path / "quad.obj"
    path.write_text("".join(f"v {x} {y} {z}\n" for x, y, z in QUAD) + "f 1 2 3 4\n")
    return str(path)


def _rectangle():
    import mitsuba as mi

    return {"type": "rectangle", "emitter": {"type": "area", "radiance": 5.0},
            "to_world": mi.ScalarTransform4f().translate([0, 1.5, 0]).rotate([1, 0, 0], 90).scale(0.5)}


@pytest.mark.slow
def test_a_mesh_light_of_one_quad_renders_as_the_rectangle_light_of_that_quad(tmp_path):
    """The OBJ quad's emitter becomes a MeshAreaLight; the lecture (a point light at the
    centre) gives the rectangle's image exactly; the physical convention samples other points
    (two triangles by area) than the rectangle's, so the images differ by quadrature noise
    only: the difference shrinks as the light samples grow (a bias would stay), to under 1%."""
    import mitsuba as mi
    from phongvsphys.render.lecture import render_hack
    from phongvsphys.render.scene_inputs import lights_from_scene

    mesh = {"type": "obj", "filename": _quad_obj(tmp_path), "emitter": {"type": "area", "radiance": 5.0}}
    (light,) = lights_from_scene(mi.load_dict(_scene(mesh)), 16)
    assert isinstance(light, MeshAreaLight) and light.centre_normal == pytest.approx((0, -1, 0), abs=1e-6)
    flipped = {**mesh, "flip_normals": True}
    assert lights_from_scene(mi.load_dict(_scene(flipped)), 16)[0].centre_normal == pytest.approx((0, 1, 0), abs=1e-6)
    (rectangle,) = lights_from_scene(mi.load_dict(_scene(_rectangle())), 16)
    assert isinstance(rectangle, AreaLight) and light.area == pytest.approx(rectangle.area, rel=1e-6)

    def render(emitter, convention, samples):
        return render_hack(mi.load_dict(_scene(emitter)), convention=convention, shadows=True, spp=4, seed=1,
                           area_samples=samples)

    lecture = render(mesh, "lecture", 16)
    assert lecture.mean() > 0.1
    assert np.allclose(lecture, render(_rectangle(), "lecture", 16), rtol=1e-5, atol=1e-6)
    differences = []
    for samples in (16, 256):
        reference = render(_rectangle(), "physical", samples)
        differences.append(float(np.abs(render(mesh, "physical", samples) - reference).sum() / reference.sum()))
    print(f"\nmesh quad vs rectangle, physical, relative L1 at 16 and 256 light samples: {differences}")
    assert differences[1] < 0.01 and differences[1] < 0.5 * differences[0], differences


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["cube", "obj"])
def test_the_budget_validates_a_scene_lit_by_an_emissive_mesh(tmp_path, kind):
    """light_shapes (the full hack) against Mitsuba direct, as for every shipped scene: within
    the noise floor of two direct renders, for Mitsuba's ``cube`` and an OBJ quad."""
    import mitsuba as mi
    import phongvsphys

    emitter = {"type": "area", "radiance": 5.0}
    light = ({"type": "cube", "to_world": mi.ScalarTransform4f().translate([0, 1.5, 0]).scale(0.25), "emitter": emitter}
             if kind == "cube" else {"type": "obj", "filename": _quad_obj(tmp_path), "emitter": emitter})
    result = phongvsphys.budget(_scene(light, size=24, spp=16), spp=16)
    v = result.validation
    print(f"\n{kind}: flip {v.figures['flip']:.3f} (floor {v.floor['flip']:.3f}), "
          f"rel {v.figures['relative_error']:.3f} (floor {v.floor['relative_error']:.3f}), ratios {v.ratios}")
    assert result.masks.objects.any()
    assert v.passed, (v.figures, v.floor, v.ratios)
