"""The lecture's lighting "hack" applied to a Mitsuba scene: :func:`render_hack`.

A Mitsuba scene (an XML file or a loaded ``mi.Scene``) is taken apart into what the
lecture's model needs, and then shaded by :func:`phongvsphys.evaluator.shade`:

- **G-buffer** (:func:`gbuffer`): the sensor's primary rays, ``spp`` per pixel with pixel
  jitter from the sensor's own sampler, intersected with ``scene.ray_intersect``. Each ray
  gives a position, the shading normal, the eye (ray origin) and which shape it hit. The
  *shading* of the ``spp`` rays of a pixel is averaged (a box pixel filter: each ray counts
  for the pixel it starts in, as Mitsuba's ``box`` rfilter does), not the G-buffer.
- **Directly seen emitters**: a ray that hits an area emitter, or misses everything in a
  scene with an environment emitter, shows that emitter's radiance, evaluated by Mitsuba
  itself (``si.emitter(scene).eval(si)``), exactly as Mitsuba's integrators do with
  ``hide_emitters=false``; so an area light's front shows its radiance, its back is black,
  and the background is the ``constant`` environment's radiance (black without one). This
  is added in every convention: the lecture's equation is for reflected light only.
- **Materials** (:func:`materials_from_scene`): a ``phong`` BSDF through its accessor
  (``phong_parameters()``: its coefficients as written, its energy scale, and a textured
  ``diffuse_reflectance`` evaluated per ray); ``diffuse``, ``roughconductor``,
  ``roughplastic`` and the other physical BSDFs through their Phong equivalents
  (:func:`phongvsphys.mapping.phong_equivalent`); anything else is a ``ValueError`` naming
  the BSDF and the shape. The ambient reflectance is the ``phong`` BSDF's
  ``ambient_reflectance`` (which defaults to its diffuse one) and the diffuse reflectance
  for other BSDFs.
- **Lights** (:func:`lights_from_scene`): ``point`` -> :class:`~phongvsphys.lights.PointLight`
  (``intensity``), ``spot`` -> :class:`~phongvsphys.lights.SpotLight` (``intensity``,
  ``cutoff_angle``, ``beam_width``: Mitsuba's linear falloff; the axis is the emitter's
  local +z), ``directional`` -> :class:`~phongvsphys.lights.DirectionalLight` (``irradiance``,
  the travel direction is the local +z), ``constant`` -> the ambient term
  :class:`~phongvsphys.lights.AmbientLight` (``radiance``), another environment emitter
  (``envmap``, ``sunsky``) -> an ambient term of its mean radiance (the map itself is
  sampled by the ``occlusion`` factor), an ``area`` emitter on a ``rectangle`` or ``disk``
  shape -> :class:`~phongvsphys.lights.AreaLight` (centre and half axes from the shape's
  ``to_world``, emitting on the side of the shape's normal, which honours ``flip_normals``;
  a textured radiance by its mean). Anything else is a ``ValueError`` naming the emitter.
  Mitsuba's lights have no attenuation constants: the lecture's come from the scene
  (``f_att``, :func:`phongvsphys.scene_io.lecture_constants`), else ``(1, 0, 0)``.
- **Shadows**: a ``visibility`` callable for :func:`shade` that traces one
  ``scene.ray_test`` per (point, light) pair, per (point, area-light sample) pair and per
  environment direction.

With every factor on (``convention="physical"`` and ``shadows=True``) the result is what
Mitsuba's ``direct`` integrator converges to for ``phong`` surfaces; ``tests/test_hack.py``
checks it per light type against Mitsuba on the very same primary rays, and
``tests/test_budget.py`` on every shipped scene with the Monte Carlo factors on.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from .evaluator import CONVENTIONS  # the conventions render_hack accepts: shade's

__all__ = ["render_hack", "HackRenderer", "gbuffer", "GBuffer", "load_scene", "lights_from_scene",
           "materials_from_scene", "make_visibility", "CONVENTIONS", "SUPPORTED_EMITTERS"]

#: Mitsuba emitter plugins that :func:`lights_from_scene` understands (``area`` on these shapes).
SUPPORTED_EMITTERS = ("point", "spot", "directional", "constant", "area")
AREA_SHAPE_CLASSES = {"Rectangle": "rectangle", "Disk": "disk"}

# Mitsuba class names of the supported emitter plugins.
_EMITTER_CLASSES = {"PointLight": "point", "SpotLight": "spot", "DirectionalEmitter": "directional",
                    "ConstantBackgroundEmitter": "constant", "AreaLight": "area"}


# --------------------------------------------------------------------------------------
# Loading
# --------------------------------------------------------------------------------------

def load_scene(scene, **parameters):
    """A loaded ``mi.Scene`` from a path to a Mitsuba XML file, or ``scene`` itself if loaded.

    Parameter ``scene``: a ``str`` / ``os.PathLike`` path or an ``mi.Scene``. ``parameters``:
    ``width`` / ``height`` / ``spp`` for the film and sampler, and values for the file's
    ``<default name=... />`` entries (e.g. ``ambient=0``), paths only. A file is parsed by
    :func:`phongvsphys.scene_io.open_scene` (its pixel filter made a box).
    Raises ``FileNotFoundError`` naming a missing file and ``ValueError`` for anything else.
    """
    import mitsuba as mi
    if isinstance(scene, mi.Scene):
        if parameters:
            raise ValueError(f"scene parameters {sorted(parameters)} apply to a scene file, not a loaded mi.Scene")
        return scene
    if isinstance(scene, (str, os.PathLike)):
        from .scene_io import open_scene

        # Parsed as every renderer of the project parses it: box filter, shapes not merged.
        size = {k: parameters.pop(k) for k in ("width", "height", "spp") if k in parameters}
        return open_scene(scene, **size, **parameters).load()
    raise ValueError(f"scene must be a path to a Mitsuba XML file or a loaded mi.Scene, got {scene!r}")


# --------------------------------------------------------------------------------------
# Reading Mitsuba objects
# --------------------------------------------------------------------------------------

def _rgb(value) -> tuple[float, float, float]:
    """An RGB triple from a Mitsuba scalar / Color3f parameter value (a grey value repeated)."""
    a = np.asarray(value, dtype=np.float64).reshape(-1)
    if a.size == 1:
        a = np.repeat(a, 3)
    if a.size != 3:
        raise ValueError(f"expected a grey value or an RGB colour, got {value!r}")
    return tuple(float(x) for x in a)


def _matrix(transform) -> np.ndarray:
    """A ``mi.AffineTransform4f`` / ``mi.Transform4f`` parameter as a 4x4 NumPy matrix."""
    m = np.asarray(transform.matrix, dtype=np.float64)
    return m.reshape(4, 4, -1)[:, :, 0] if m.ndim == 3 else m.reshape(4, 4)


def _colour_parameter(params, key: str, owner: str) -> tuple[float, float, float]:
    """The uniform colour ``key`` of an emitter, or a ValueError saying a texture is not supported."""
    if key not in params:
        raise ValueError(f"{owner}: its '{key.split('.')[0]}' must be a constant colour (rgb/spectrum "
                         f"value), not a texture; parameters: {', '.join(params.keys())}")
    return _rgb(params[key])


def _name(obj) -> str:
    return obj.id() or obj.class_name()


def _mean_area_radiance(emitter, samples: int = 1 << 12) -> tuple[float, float, float]:
    """The mean radiance of a textured area emitter over its shape (uniform in area), as
    Mitsuba evaluates it: the hack's stated approximation of a textured area light."""
    import drjit as dr
    import mitsuba as mi

    side = int(round(samples ** 0.5))
    index = dr.arange(mi.UInt32, side * side)
    cell = mi.Point2f((mi.Float(index % side) + 0.5) / side, (mi.Float(index // side) + 0.5) / side)
    ps = emitter.get_shape().sample_position(0.0, cell)
    si = mi.SurfaceInteraction3f(ps, dr.zeros(mi.Color0f))
    si.wi = mi.Vector3f(0.0, 0.0, 1.0)  # along the normal, in the local frame: the emitting side
    value = mi.Color3f(emitter.eval(si))
    return tuple(float(np.asarray(dr.mean(c)).reshape(-1)[0]) for c in value)


def textured_area_lights(scene) -> list[str]:
    """The ids of the area emitters whose radiance is a texture (the hack uses their mean)."""
    import mitsuba as mi

    return [_name(e) for e in scene.emitters() if _EMITTER_CLASSES.get(e.class_name()) == "area"
            and "radiance.value" not in mi.traverse(e)]


def _area_light(emitter, area_samples: int):
    """The :class:`~phongvsphys.lights.AreaLight` of an ``area`` emitter on a rectangle or disk."""
    import mitsuba as mi

    from .lights import AreaLight

    shape = emitter.get_shape()
    owner = f"area emitter '{_name(emitter)}' on shape '{_name(shape)}'"
    if shape.class_name() not in AREA_SHAPE_CLASSES:
        raise ValueError(f"{owner}: area lights are supported on {', '.join(AREA_SHAPE_CLASSES.values())} "
                         f"shapes only, not {shape.class_name()}")
    params = mi.traverse(emitter)
    radiance = _rgb(params["radiance.value"]) if "radiance.value" in params else _mean_area_radiance(emitter)
    m = _matrix(mi.traverse(shape)["to_world"])
    # Both shapes are [-1,1]^2 / the unit disk at z = 0 in local space: the images of the
    # local x and y axes are the half axes, the image of the origin is the centre.
    center, half_u, half_v = m[:3, 3], m[:3, 0], m[:3, 1]
    # The emitting side is the shape's normal as Mitsuba has it (inverse-transpose of +z,
    # flipped by flip_normals). A mirroring to_world, or flip_normals, puts it opposite to
    # cross(u, v); flipping half_v covers the same points and puts AreaLight's side right.
    ps = shape.sample_position(0.0, mi.Point2f(0.5, 0.5))
    normal = np.asarray(ps.n, dtype=np.float64).reshape(3, -1)[:, 0]
    if np.linalg.norm(np.cross(half_u, half_v)) == 0.0:
        # A to_world that flattens the shape onto a line or a point (a zero scale): Mitsuba
        # renders it as nothing, the lecture's area light has no surface to sample.
        raise ValueError(f"{owner}: its area is zero (to_world maps the {AREA_SHAPE_CLASSES[shape.class_name()]} "
                         f"onto a line or a point), so it emits nothing; remove it or give it a size")
    if np.dot(np.cross(half_u, half_v), normal) < 0.0:
        half_v = -half_v
    try:
        return AreaLight(tuple(map(float, center)), tuple(map(float, half_u)), tuple(map(float, half_v)), radiance,
                         shape=AREA_SHAPE_CLASSES[shape.class_name()], samples=area_samples)
    except ValueError as exc:
        raise ValueError(f"{owner}: {exc}") from None


def lights_from_scene(scene, area_samples: int = 256, attenuation=None, spot_exponent=None) -> list:
    """The scene's emitters as :mod:`phongvsphys.lights` values (see the module docstring).

    Parameter ``scene``: a loaded ``mi.Scene``. Parameter ``area_samples``: the number of
    quadrature points of each area light (``AreaLight.samples``). Raises ``ValueError``
    naming any emitter that is not ``point``, ``spot``, ``directional``, ``constant``, or
    ``area`` on a ``rectangle`` / ``disk`` shape, or whose colour is a texture.
    ``attenuation`` (c1, c2, c3) and ``spot_exponent``: the lecture's constants for the
    scene's point and spot lights (Mitsuba's lights have neither; default: none, and
    :attr:`~phongvsphys.lights.SpotLight.lecture_exponent`'s fit).
    """
    import mitsuba as mi

    from .lights import AmbientLight, DirectionalLight, PointLight, SpotLight

    lights = []
    for emitter in scene.emitters():
        kind = _EMITTER_CLASSES.get(emitter.class_name())
        if kind is None and emitter.is_environment():
            kind = "environment"
        owner = f"{kind or ''} emitter '{_name(emitter)}'".strip()
        if kind is None:
            raise ValueError(f"emitter '{_name(emitter)}' of class {emitter.class_name()} is not supported by "
                             f"render_hack; supported: {', '.join(SUPPORTED_EMITTERS)} "
                             f"(area on {'/'.join(AREA_SHAPE_CLASSES.values())} shapes)")
        params = mi.traverse(emitter)
        if kind == "point":
            position = np.asarray(params["position"], dtype=np.float64).reshape(3, -1)[:, 0]
            lights.append(PointLight(tuple(position), _colour_parameter(params, "intensity.value", owner),
                                     attenuation=attenuation or (1.0, 0.0, 0.0)))
        elif kind == "spot":
            if any(k.startswith("texture.") and k != "texture.value" for k in params.keys()):
                raise ValueError(f"{owner}: a projected texture is not supported by render_hack")
            m = _matrix(params["to_world"])
            # Mitsuba's spot sits at the local origin and points along its local +z.
            lights.append(SpotLight(tuple(m[:3, 3]), tuple(m[:3, 2]),
                                    _colour_parameter(params, "intensity.value", owner),
                                    cutoff_deg=float(np.asarray(params["cutoff_angle"]).reshape(-1)[0]),
                                    beam_width_deg=float(np.asarray(params["beam_width"]).reshape(-1)[0]),
                                    attenuation=attenuation or (1.0, 0.0, 0.0), lecture_spot_exponent=spot_exponent))
        elif kind == "directional":
            # The travel direction is the emitter's local +z (its 'direction' sets to_world).
            m = _matrix(params["to_world"])
            lights.append(DirectionalLight(tuple(m[:3, 2]), _colour_parameter(params, "irradiance.value", owner)))
        elif kind == "constant":
            lights.append(AmbientLight(_colour_parameter(params, "radiance.value", owner)))
        elif kind == "environment":
            # The lecture's stated approximation of an environment map: its mean radiance as
            # the ambient term (the occlusion factor then samples the map itself).
            lights.append(_environment_light(emitter)[0])
        else:
            lights.append(_area_light(emitter, area_samples))
    return lights


def _texture_mean(texture) -> tuple[float, float, float]:
    return _rgb(float(np.mean(np.asarray(texture.mean()))))


def material_from_bsdf(bsdf, shape_name: str = ""):
    """The :class:`~phongvsphys.lights.Material` of one BSDF and its textures.

    A ``phong`` BSDF is read through its accessor (``phong_parameters()``): its own
    coefficients as written, its energy scale (``Material.energy_scale``) and, when its
    ``diffuse_reflectance`` is a texture, that texture (returned beside the material, whose
    diffuse colour is then the texture's mean; the hack evaluates the texture per ray). Other
    BSDFs go through :func:`phongvsphys.mapping.phong_equivalent`. Returns ``(material,
    normalized, textures)`` with ``textures`` a dict that may hold ``"diffuse"`` and
    ``"ambient"`` textures. Raises ``ValueError`` naming the BSDF and the shape for a BSDF with
    no Phong equivalent, or a textured ``k_s`` / exponent.
    """
    from .lights import Material
    from .mapping import phong_equivalent, plugin_name

    if not hasattr(bsdf, "phong_parameters"):
        equivalent = phong_equivalent(bsdf, shape_name=shape_name)
        return (Material(ambient=equivalent.diffuse, diffuse=tuple(equivalent.diffuse),
                         specular=tuple(equivalent.specular), shininess=equivalent.exponent, lobe=equivalent.lobe),
                True, {})
    held = bsdf.phong_parameters()
    where = f"phong BSDF '{bsdf.id() or plugin_name(bsdf)}' on shape '{shape_name}'"
    if held.specular_rgb is None or held.exponent is None:
        raise ValueError(f"{where}: a textured specular_reflectance or exponent is not supported by the hack "
                         f"(only diffuse_reflectance may be a texture)")
    textures = {}
    diffuse = held.diffuse_rgb
    if diffuse is None:
        textures["diffuse"] = held.diffuse_reflectance
        diffuse = _texture_mean(held.diffuse_reflectance)
    ambient = held.ambient_rgb
    if ambient is None:
        if held.ambient_given:
            textures["ambient"] = held.ambient_reflectance
            ambient = _texture_mean(held.ambient_reflectance)
        else:
            ambient = diffuse
            if "diffuse" in textures:
                textures["ambient"] = textures["diffuse"]
    material = Material(ambient=tuple(ambient), diffuse=tuple(diffuse), specular=tuple(held.specular_rgb),
                        shininess=float(held.exponent), lobe=held.lobe,
                        energy_scale=min(float(held.energy_scale), 1.0))
    return material, bool(held.normalized), textures


def materials_from_scene(scene, convention="lecture", with_textures: bool = False):
    """One :class:`~phongvsphys.lights.Material` per shape of ``scene``, in ``scene.shapes()`` order.

    Parameter ``scene``: a loaded ``mi.Scene``. Parameter ``convention``: as for
    :func:`render_hack`. The coefficients are taken as written in the scene, as the lecture
    does (:func:`material_from_bsdf`); a ``phong`` BSDF's energy-conservation scale goes into
    ``Material.energy_scale``, which the normalised lobe applies. A ``phong`` BSDF with
    ``normalized=false`` is rejected where the normalised lobe is used. ``with_textures``:
    also return, per shape, the dict of its textures. Raises ``ValueError`` naming the BSDF
    and the shape when there is no Phong equivalent.
    """
    from .evaluator import Factors

    normalising = convention == "physical" or (isinstance(convention, Factors)
                                               and (convention.normalised_lobe or convention.traced))
    materials, textures = [], []
    for shape in scene.shapes():
        material, normalized, shape_textures = material_from_bsdf(shape.bsdf(), _name(shape))
        if normalising and not normalized:
            raise ValueError(f"shape '{_name(shape)}': its phong BSDF has normalized=false, which the "
                             f"physical convention (normalised lobe) cannot reproduce")
        materials.append(material)
        textures.append(shape_textures)
    return (materials, textures) if with_textures else materials


# --------------------------------------------------------------------------------------
# G-buffer
# --------------------------------------------------------------------------------------

@dataclass
class GBuffer:
    """What the sensor's primary rays see, one entry per ray (``width * height * spp`` rays).

    Ray ``k`` belongs to pixel ``k // spp``, pixel ``p`` is at column ``p % width``, row
    ``p // width`` (row 0 at the top, as in Mitsuba's films). Fields: ``position``
    (``mi.Point3f``), ``normal`` (the shading normal, ``mi.Vector3f``), ``eye`` (the ray
    origin, ``mi.Point3f``), ``direction`` (the unit ray direction, ``mi.Vector3f``),
    ``shape_index`` (``mi.Int32``: index into ``scene.shapes()``, -1 for a miss),
    ``emitted`` (``mi.Color3f``: radiance of an emitter seen directly, see the module
    docstring), ``weight`` (``mi.Color3f``: the sensor's importance weight, 1 for a
    perspective camera), ``width``, ``height``, ``spp``, ``interaction`` (Mitsuba's
    ``SurfaceInteraction3f`` of each ray, where textures are evaluated).
    """

    position: object
    normal: object
    eye: object
    direction: object
    shape_index: object
    emitted: object
    weight: object
    width: int
    height: int
    spp: int
    interaction: object = None

    @property
    def geometric_normal(self):
        """The geometric normal of each hit (``mi.Vector3f``), which shadow rays leave along."""
        import mitsuba as mi

        return mi.Vector3f(self.interaction.n)


def _check_count(value, name: str) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f"{name} must be an integer >= 1, got {value!r}")
    return int(value)


def _check_seed(seed) -> int:
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be an integer >= 0, got {seed!r}")
    return int(seed)


def gbuffer(scene, spp: int = 1, seed: int = 0) -> GBuffer:
    """Trace the primary rays of ``scene``'s first sensor: a :class:`GBuffer`.

    Parameters: ``scene``, a loaded ``mi.Scene`` (or a path); ``spp``, rays per pixel
    (>= 1); ``seed``, the seed of the sensor's sampler (a copy of it: the scene's own is not
    touched). Pixel ``(x, y)``'s rays start at film positions ``((x, y) + jitter) / size``
    of the film's crop window, as Mitsuba's integrators sample them. Vectorised: one
    ``ray_intersect`` over all ``width * height * spp`` rays.
    """
    import drjit as dr
    import mitsuba as mi

    scene = load_scene(scene)
    spp, seed = _check_count(spp, "spp"), _check_seed(seed)
    sensors = scene.sensors()
    if not sensors:
        raise ValueError("the scene has no sensor (camera)")
    sensor = sensors[0]
    film = sensor.film()
    width, height = (int(c) for c in film.crop_size())
    count = width * height * spp

    sampler = sensor.sampler().fork()
    sampler.set_sample_count(spp)
    sampler.set_samples_per_wavefront(spp)
    sampler.seed(seed, count)

    index = dr.arange(mi.UInt32, count)
    pixel = index // spp
    pixel_xy = mi.Vector2f(mi.Float(pixel % width), mi.Float(pixel // width))
    # The sample dimensions are drawn in the order of Mitsuba's SamplingIntegrator::render_sample
    # (pixel jitter, aperture, time, wavelength), so with the same sampler, seed and spp these
    # are exactly the primary rays of mi.render(scene, seed=seed, spp=spp).
    film_position = (pixel_xy + sampler.next_2d()) * mi.ScalarVector2f(1.0 / width, 1.0 / height)
    aperture = sampler.next_2d() if sensor.needs_aperture_sample() else mi.Point2f(0.5)
    time = mi.Float(sensor.shutter_open())
    if sensor.shutter_open_time() > 0.0:
        time += sampler.next_1d() * sensor.shutter_open_time()
    wavelength_sample = sampler.next_1d() if mi.is_spectral else mi.Float(0.0)
    ray, weight = sensor.sample_ray(time, wavelength_sample, film_position, aperture)
    si = scene.ray_intersect(ray)

    shape_index = dr.full(mi.Int32, -1, count)
    for i, shape in enumerate(scene.shapes()):  # a loop over shapes, not over rays
        shape_index = dr.select(si.is_valid() & (si.shape == mi.ShapePtr(shape)), i, shape_index)
    # Mitsuba's own emitter evaluation: area emitters on hit shapes, the environment on misses.
    emitted = mi.Color3f(si.emitter(scene).eval(si))
    gb = GBuffer(position=mi.Point3f(si.p), normal=mi.Vector3f(si.sh_frame.n), eye=mi.Point3f(ray.o),
                 direction=mi.Vector3f(ray.d), shape_index=shape_index, emitted=emitted, weight=mi.Color3f(weight),
                 width=width, height=height, spp=spp, interaction=si)
    dr.eval(gb.position, gb.normal, gb.eye, gb.direction, gb.shape_index, gb.emitted, gb.weight)
    return gb


# --------------------------------------------------------------------------------------
# Shadows
# --------------------------------------------------------------------------------------

def make_visibility(scene):
    """A ``visibility(points, to_light, distance, normals=None) -> mi.Bool`` callable for :func:`shade`.

    It traces shadow rays with ``scene.ray_test``: True where nothing lies between a point
    and the light. With ``normals`` (the points' geometric normals; :func:`shade` passes
    them) the ray leaves the surface as Mitsuba's ``Interaction::spawn_ray_to`` does: its
    origin is moved ``(1 + max|p|) * RayEpsilon`` along the normal, on the light's side, and
    the ray aims at the light from there, so the origin is a full ray-epsilon off the surface
    whatever N.L is (an offset along L would leave it only ``offset * N.L`` off, and a sphere
    shadows itself at its terminator). Without normals the offset is along ``to_light``.
    The ray stops short of the light by Mitsuba's ``ShadowEpsilon`` (relative), so an area
    light's own surface, where the sample point lies, does not count as an occluder.
    ``distance = inf`` (directional lights, the environment) tests the whole ray.
    """
    import drjit as dr
    import mitsuba as mi

    ray_epsilon, shadow_epsilon = float(mi.math.RayEpsilon), float(mi.math.ShadowEpsilon)

    def visibility(points, to_light, distance, normals=None):
        points, to_light, distance = mi.Point3f(points), mi.Vector3f(to_light), mi.Float(distance)
        magnitude = dr.maximum(dr.maximum(dr.abs(points.x), dr.abs(points.y)), dr.abs(points.z))
        offset = (1.0 + magnitude) * ray_epsilon
        infinite = dr.isinf(distance)
        if normals is None:
            origin = points + offset * to_light
            direction, length = to_light, distance - offset
        else:
            normals = mi.Vector3f(normals)
            origin = points + normals * dr.mulsign(offset, dr.dot(normals, to_light))
            target = points + to_light * dr.select(infinite, 0.0, distance)
            towards = target - origin
            length = dr.norm(towards)
            direction = dr.select(infinite | (length <= 0.0), to_light, towards / length)
        ray = mi.Ray3f(origin, direction)
        ray.maxt = dr.select(infinite, dr.inf, length * (1.0 - shadow_epsilon))
        return ~scene.ray_test(ray, ray.maxt > 0.0)

    return visibility


# --------------------------------------------------------------------------------------
# The renderer
# --------------------------------------------------------------------------------------

def _is_black(material) -> bool:
    return not any(any(c > 0.0 for c in colour) for colour in
                   (material.ambient, material.diffuse, material.specular, material.emission))


class EnvironmentMap:
    """A Mitsuba environment emitter (``envmap``, ``sunsky``) as the evaluator's occlusion
    step uses it: the radiance arriving from given directions, and Mitsuba's own importance
    sampling of it (``sample_direction`` / ``pdf_direction``), so that a small bright sun is
    found. Parameter ``emitter``: the scene's environment."""

    def __init__(self, emitter):
        self.emitter = emitter

    def radiance(self, to_light):
        """The radiance arriving along ``-to_light`` (from the direction ``to_light``)."""
        import drjit as dr
        import mitsuba as mi

        si = dr.zeros(mi.SurfaceInteraction3f, dr.width(to_light))
        si.wi = -to_light  # Mitsuba evaluates an environment at -(direction of travel)
        return mi.Color3f(self.emitter.eval(si))

    __call__ = radiance

    def _interaction(self, points):
        import drjit as dr
        import mitsuba as mi

        it = dr.zeros(mi.Interaction3f, dr.width(points))
        it.p = mi.Point3f(points)
        return it

    def sample(self, points, sample2):
        """Directions from the emitter's own sampling: ``(to_light, radiance, pdf)``."""
        import mitsuba as mi

        ds, weight = self.emitter.sample_direction(self._interaction(points), mi.Point2f(sample2))
        return mi.Vector3f(ds.d), mi.Color3f(weight) * ds.pdf, mi.Float(ds.pdf)

    def pdf(self, points, to_light):
        """The density (solid angle) with which :meth:`sample` draws ``to_light``."""
        import drjit as dr
        import mitsuba as mi

        ds = dr.zeros(mi.DirectionSample3f, dr.width(to_light))
        ds.d = mi.Vector3f(to_light)
        return mi.Float(self.emitter.pdf_direction(self._interaction(points), ds))


def _environment_light(emitter, directions: int = 1 << 16):
    """An environment emitter's mean radiance over the sphere (Monte Carlo, stratified
    directions) as an ambient light, and the :class:`EnvironmentMap` that samples it."""
    import drjit as dr
    import mitsuba as mi

    from .lights import AmbientLight

    environment = EnvironmentMap(emitter)
    side = int(round(directions ** 0.5))
    index = dr.arange(mi.UInt32, side * side)
    cell = mi.Point2f((mi.Float(index % side) + 0.5) / side, (mi.Float(index // side) + 0.5) / side)
    mean = mi.Color3f([dr.mean(c) for c in environment.radiance(mi.warp.square_to_uniform_sphere(cell))])
    return AmbientLight(tuple(float(np.asarray(c).reshape(-1)[0]) for c in mean)), environment


class HackRenderer:
    """The lecture's hack on one loaded scene, set up once and rendered many ways.

    The scene's lights, materials, G-buffer (``spp`` primary rays per pixel with the seed
    ``seed``, exactly Mitsuba's) and shadow-ray callable are made once; :meth:`render` then
    shades them with any convention or :class:`~phongvsphys.evaluator.Factors`. The error
    budget renders every combination of factors this way, from one G-buffer.
    Parameters as for :func:`render_hack`; ``attenuation`` and ``spot_exponent`` as for
    :func:`lights_from_scene`.
    """

    def __init__(self, scene, spp: int = 1, seed: int = 0, area_samples: int = 256, env_samples: int = 4,
                 attenuation=None, spot_exponent=None):
        spp, seed = _check_count(spp, "spp"), _check_seed(seed)
        self.area_samples = _check_count(area_samples, "area_samples")
        self.env_samples = _check_count(env_samples, "env_samples")
        self.scene = load_scene(scene)
        self.seed = seed
        self.lights = lights_from_scene(self.scene, self.area_samples, attenuation, spot_exponent)
        self.environment = None
        environment = self.scene.environment()
        if environment is not None and environment.class_name() != "ConstantBackgroundEmitter":
            self.environment = _environment_light(environment)[1]
        self.gbuffer = gbuffer(self.scene, spp, seed)
        self.visibility = make_visibility(self.scene)
        self._materials = {}

    def materials(self, convention):
        """The scene's materials for ``convention`` (see :func:`materials_from_scene`), cached."""
        from .evaluator import Factors

        key = "normalising" if convention == "physical" or (
            isinstance(convention, Factors) and (convention.normalised_lobe or convention.traced)) else "as_written"
        if key not in self._materials:
            self._materials[key] = materials_from_scene(self.scene, convention, with_textures=True)
        return self._materials[key]

    def _groups(self, convention) -> list:
        """(material, textures, shape indices) of the shapes that are shaded together: those
        that share a material and its textures; black ones are left out."""
        materials, textures = self.materials(convention)
        groups: dict = {}
        for i, (material, shape_textures) in enumerate(zip(materials, textures)):
            if not _is_black(material):
                key = (material, tuple((k, id(v)) for k, v in sorted(shape_textures.items())))
                groups.setdefault(key, (material, shape_textures, []))[2].append(i)
        return list(groups.values())

    def _reflectance(self, textures, rays):
        """The textures evaluated at the hit points of ``rays`` (``None`` when there are none)."""
        import drjit as dr
        import mitsuba as mi

        if not textures:
            return None
        si = dr.gather(type(self.gbuffer.interaction), self.gbuffer.interaction, rays)
        return {name: mi.Color3f(texture.eval(si)) for name, texture in textures.items()}

    def render(self, convention="lecture", shadows: bool = False, monte_carlo: bool = False) -> np.ndarray:
        """The (H, W, 3) float32 image for ``convention`` (``shadows``, ``monte_carlo`` as for
        :func:`render_hack`)."""
        import dataclasses

        import drjit as dr
        import mitsuba as mi

        from .evaluator import PRESETS, Factors, shade

        if isinstance(convention, Factors):
            factors = convention
        elif convention == "opengl":
            factors = None
        elif isinstance(convention, str) and convention in PRESETS:
            factors = dataclasses.replace(PRESETS[convention], shadows=bool(shadows))
        else:
            raise ValueError(f"convention must be one of {CONVENTIONS} or a phongvsphys.evaluator.Factors, "
                             f"got {convention!r}")
        if factors is not None and not isinstance(convention, str):
            # Factors go through the per-ray path, so that a ray's random numbers are the same
            # here as in any combination rendered by render_combinations.
            return self.render_combinations([factors.on()], monte_carlo=monte_carlo)[0]
        gb = self.gbuffer
        groups = self._groups(convention if factors is None else factors)
        needs_rays = shadows if factors is None else (factors.traced or factors.shadows or factors.occlusion)
        visibility = self.visibility if needs_rays else None
        shading = "opengl" if factors is None else factors
        # The Monte Carlo parts draw from their own streams: the pixel jitter's seed, moved on.
        mc_seed = (self.seed * 7919 + 104729) if monte_carlo else None

        radiance = dr.zeros(mi.Color3f, dr.width(gb.shape_index))
        for group, (material, textures, shape_indices) in enumerate(groups):  # a loop over materials, not rays
            mask = dr.zeros(mi.Bool, dr.width(gb.shape_index))
            for i in shape_indices:
                mask |= gb.shape_index == i
            rays = dr.compress(mask)
            if dr.width(rays) == 0:
                continue
            colour = shade(dr.gather(mi.Point3f, gb.position, rays), dr.gather(mi.Vector3f, gb.normal, rays),
                           dr.gather(mi.Point3f, gb.eye, rays), material, self.lights,
                           convention=shading, visibility=visibility,
                           geometric_normal=dr.gather(mi.Vector3f, gb.geometric_normal, rays),
                           seed=None if mc_seed is None else mc_seed + 31 * group, env_samples=self.env_samples,
                           environment=self.environment, reflectance=self._reflectance(textures, rays))
            dr.scatter(radiance, mi.Color3f(colour), rays)
        radiance = (radiance + gb.emitted) * gb.weight

        # Box filter: the mean of each pixel's spp consecutive rays.
        channels = [dr.block_sum(radiance[c], gb.spp) * (1.0 / gb.spp) for c in range(3)]
        image = np.stack([np.asarray(c, dtype=np.float32) for c in channels], axis=-1)
        return image.reshape(gb.height, gb.width, 3)


    def render_combinations(self, combinations, monte_carlo: bool = True) -> list:
        """One image per combination of factors (each a collection of factor names), all
        shaded in one kernel per material: the G-buffer is replicated once per combination and
        each copy carries its own flags (:class:`~phongvsphys.evaluator.FactorLanes`). Copies of
        a ray draw the same random numbers in every combination (common random numbers)."""
        import drjit as dr
        import mitsuba as mi

        from .evaluator import FactorLanes, Factors, shade

        combinations = [Factors.from_names(c) for c in combinations]
        count = len(combinations)
        if count == 0:
            return []
        gb = self.gbuffer
        total = dr.width(gb.shape_index)
        groups = self._groups(Factors(traced=True))
        table = {name: mi.Bool([getattr(c, name) for c in combinations]) for name in Factors.names()}
        mc_seed = (self.seed * 7919 + 104729) if monte_carlo else None

        radiance = dr.zeros(mi.Color3f, total * count)
        for group, (material, textures, shape_indices) in enumerate(groups):  # a loop over materials, not rays
            mask = dr.zeros(mi.Bool, total)
            for i in shape_indices:
                mask |= gb.shape_index == i
            rays = dr.compress(mask)
            width = dr.width(rays)
            if width == 0:
                continue
            lane = dr.arange(mi.UInt32, width * count)
            combination = lane // dr.opaque(mi.UInt32, width)
            ray = dr.gather(mi.UInt32, rays, lane - combination * dr.opaque(mi.UInt32, width))
            lanes = FactorLanes({n: dr.gather(mi.Bool, f, combination) for n, f in table.items()}, ray)
            colour = shade(dr.gather(mi.Point3f, gb.position, ray), dr.gather(mi.Vector3f, gb.normal, ray),
                           dr.gather(mi.Point3f, gb.eye, ray), material, self.lights,
                           convention=Factors(traced=True), visibility=self.visibility,
                           geometric_normal=dr.gather(mi.Vector3f, gb.geometric_normal, ray),
                           seed=None if mc_seed is None else mc_seed + 31 * group, env_samples=self.env_samples,
                           environment=self.environment, lanes=lanes, reflectance=self._reflectance(textures, ray))
            dr.scatter(radiance, mi.Color3f(colour), combination * dr.opaque(mi.UInt32, total) + ray)
        ray_of_lane = dr.arange(mi.UInt32, total * count) % dr.opaque(mi.UInt32, total)
        emitted = dr.gather(mi.Color3f, gb.emitted, ray_of_lane)
        weight = dr.gather(mi.Color3f, gb.weight, ray_of_lane)
        radiance = (radiance + emitted) * weight
        channels = [dr.block_sum(radiance[c], gb.spp) * (1.0 / gb.spp) for c in range(3)]
        images = np.stack([np.asarray(c, dtype=np.float32) for c in channels], axis=-1)
        return list(images.reshape(count, gb.height, gb.width, 3))


def render_hack(scene, convention="lecture", shadows: bool = False, spp: int = 1, seed: int = 0,
                area_samples: int = 256, monte_carlo: bool = False, env_samples: int = 4) -> np.ndarray:
    """Render ``scene`` with the lecture's lighting model: an (H, W, 3) float32 image.

    Parameters:
    ``scene``: a path to a Mitsuba XML file or a loaded ``mi.Scene``; its first sensor gives
    the camera and film, its shapes' BSDFs the materials and its emitters the lights (module
    docstring).
    ``convention``: ``"lecture"``, ``"opengl"`` or ``"physical"``, or a
    :class:`~phongvsphys.evaluator.Factors`, passed to :func:`phongvsphys.evaluator.shade`
    (see there for the formula of each).
    ``shadows``: for the named conventions, trace shadow rays (``scene.ray_test``) to every
    light and area-light sample (it switches the ``shadows`` factor on); with
    :class:`~phongvsphys.evaluator.Factors` the factors decide and this is ignored.
    ``spp``: primary rays per pixel (pixel jitter, as Mitsuba draws them); the shading of a
    pixel's rays is averaged (box filter). ``seed``: seed of the pixel jitter.
    ``area_samples``: points per area light (:class:`~phongvsphys.lights.AreaLight`).
    ``monte_carlo``: sample the occluded environment (``env_samples`` directions per ray) and
    shift each ray's area-light points at random (the ``occlusion`` and ``light_shapes``
    factors); ``False``: the environment unoccluded, area lights at fixed quadrature points.

    The image writes with ``mi.Bitmap`` / ``mi.util.write_bitmap`` as EXR or PNG. Raises
    ``ValueError`` naming a bad ``convention``, ``spp``, ``seed`` or ``area_samples``, an
    unsupported BSDF (and its shape) or emitter; ``FileNotFoundError`` for a missing file.
    """
    from .backend import require_tool_variant
    from .evaluator import PRESETS, Factors

    require_tool_variant("render_hack()")
    if not (isinstance(convention, Factors) or convention == "opengl"
            or (isinstance(convention, str) and convention in PRESETS)):
        raise ValueError(f"convention must be one of {CONVENTIONS} or a phongvsphys.evaluator.Factors, "
                         f"got {convention!r}")
    renderer = HackRenderer(scene, spp=spp, seed=seed, area_samples=area_samples, env_samples=env_samples)
    return renderer.render(convention, shadows=shadows, monte_carlo=monte_carlo)
