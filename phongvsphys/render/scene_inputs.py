"""What the lecture's renderer reads from a Mitsuba scene: its lights and its materials.

- **Materials** (:func:`materials_from_scene`): a ``phong`` BSDF through its accessor
  (``phong_parameters()``: its coefficients as written, its energy scale, and a textured
  ``diffuse_reflectance`` evaluated per ray); ``diffuse``, ``roughconductor``,
  ``roughplastic`` and the other physical BSDFs through their Phong equivalents
  (:func:`phongvsphys.bsdf_reading.phong_equivalent`); anything else is a ``ValueError`` naming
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
  sampled by the ``occlusion`` factor, :class:`~phongvsphys.render.environment.EnvironmentMap`),
  an ``area`` emitter on a ``rectangle`` or ``disk`` shape ->
  :class:`~phongvsphys.lights.AreaLight` (centre and half axes from the shape's ``to_world``,
  emitting on the side of the shape's normal, which honours ``flip_normals``; a textured
  radiance by its mean), on a triangle mesh (``ply``, ``obj``, ``cube``, ...) ->
  :class:`~phongvsphys.lights.MeshAreaLight` (its world-space triangles and vertex normals). Anything else is a ``ValueError`` naming the emitter. Mitsuba's
  lights have no attenuation constants: the lecture's come from the scene (``f_att``,
  :func:`phongvsphys.scene_io.lecture_constants`), else ``(1, 0, 0)``.
"""

from __future__ import annotations

import math

import numpy as np

from .factors import Factors
from .environment import EnvironmentMap


#: Mitsuba emitter plugins that :func:`lights_from_scene` understands (``area`` on these shapes).
SUPPORTED_EMITTERS = ("point", "spot", "directional", "constant", "area")


AREA_SHAPE_CLASSES = {"Rectangle": "rectangle", "Disk": "disk"}


# Mitsuba class names of the supported emitter plugins.
_EMITTER_CLASSES = {"PointLight": "point", "SpotLight": "spot", "DirectionalEmitter": "directional",
                    "ConstantBackgroundEmitter": "constant", "AreaLight": "area"}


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


def refuse_instances(scene) -> None:
    """A ``ValueError`` for a scene with ``<instance>`` shapes (of a ``<shapegroup>``): the hack
    shades each hit by its shape's own BSDF, and an instance's hits name the instance, which
    has none (the G-buffer would see no object). Parameter ``scene``: a loaded ``mi.Scene``."""
    instances = [shape for shape in scene.shapes() if shape.class_name() == "Instance"]
    if instances:
        raise ValueError(f"the scene has {len(instances)} <instance> shape(s) of a <shapegroup>, which the lecture's "
                         f"hack does not follow: write the group's shapes into the scene themselves")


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

    from ..lights import AreaLight

    shape = emitter.get_shape()
    owner = f"area emitter '{_name(emitter)}' on shape '{_name(shape)}'"
    if shape.class_name() not in AREA_SHAPE_CLASSES and not shape.is_mesh():
        raise ValueError(f"{owner}: area lights are supported on {', '.join(AREA_SHAPE_CLASSES.values())} "
                         f"and triangle-mesh shapes (ply, obj, cube, ...) only, not {shape.class_name()}")
    params = mi.traverse(emitter)
    radiance = _rgb(params["radiance.value"]) if "radiance.value" in params else _mean_area_radiance(emitter)
    if shape.class_name() not in AREA_SHAPE_CLASSES:
        return _mesh_light(shape, radiance, area_samples, owner)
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


def _mesh_light(shape, radiance, area_samples: int, owner: str):
    """The :class:`~phongvsphys.lights.MeshAreaLight` of an area emitter on a triangle mesh.

    Mitsuba stores a mesh's vertices in world space. Its emitting side is that of the vertex
    normals where it has them and of the winding where not, both reversed by ``flip_normals``
    (``Shape::has_flipped_normals``).
    """
    import mitsuba as mi

    from ..lights import MeshAreaLight

    params = mi.traverse(shape)
    positions = np.asarray(params["vertex_positions"], dtype=np.float64).reshape(-1, 3)
    faces = np.asarray(params["faces"], dtype=np.int64).reshape(-1, 3)
    normals = np.asarray(params["vertex_normals"], dtype=np.float64).reshape(-1, 3) if "vertex_normals" in params else None
    if normals is not None and normals.shape != positions.shape:
        normals = None  # a mesh without vertex normals: the face normals
    if shape.has_flipped_normals():
        faces = faces[:, ::-1]
        normals = None if normals is None else -normals
    try:
        return MeshAreaLight.from_arrays(positions, faces, radiance, normals=normals, samples=area_samples)
    except ValueError as exc:
        raise ValueError(f"{owner}: {exc}") from None


def lights_from_scene(scene, area_samples: int = 256, attenuation=None, spot_exponent=None) -> list:
    """The scene's emitters as :mod:`phongvsphys.lights` values (see the module docstring).

    Parameter ``scene``: a loaded ``mi.Scene``. Parameter ``area_samples``: the number of
    quadrature points of each area light (``AreaLight.samples``). Raises ``ValueError``
    naming any emitter that is not ``point``, ``spot``, ``directional``, ``constant``, an
    environment, or ``area`` on a ``rectangle`` / ``disk`` / triangle-mesh shape, or whose
    colour is a texture.
    ``attenuation`` (c1, c2, c3) and ``spot_exponent``: the lecture's constants for the
    scene's point and spot lights (Mitsuba's lights have neither; default: none, and
    :attr:`~phongvsphys.lights.SpotLight.lecture_exponent`'s fit).
    """
    import mitsuba as mi

    from ..lights import AmbientLight, DirectionalLight, PointLight, SpotLight

    lights = []
    for emitter in scene.emitters():
        kind = _EMITTER_CLASSES.get(emitter.class_name())
        if kind is None and emitter.is_environment():
            kind = "environment"
        owner = f"{kind or ''} emitter '{_name(emitter)}'".strip()
        if kind is None:
            raise ValueError(f"emitter '{_name(emitter)}' of class {emitter.class_name()} is not supported by "
                             f"render_hack; supported: {', '.join(SUPPORTED_EMITTERS)} "
                             f"(area on {'/'.join(AREA_SHAPE_CLASSES.values())} and triangle-mesh shapes)")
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


class DiffuseReflectance:
    """A ``diffuse`` BSDF's textured reflectance as a texture of the hack (``eval(si)``,
    ``mean()``), read through the BSDF's own ``eval_diffuse_reflectance``: Mitsuba exposes a
    C++ BSDF's texture only through its traversed parameters, and its reflectance at a hit
    through that method, which is what its ``eval`` multiplies by 1 / pi.

    Parameter ``bsdf``: a loaded ``diffuse`` BSDF whose ``reflectance`` is a texture (a bitmap,
    a checkerboard, a mesh attribute)."""

    #: Jittered strata of the unit UV square over which :meth:`mean` averages the reflectance.
    MEAN_SAMPLES = 4096

    def __init__(self, bsdf):
        self.bsdf = bsdf

    def eval(self, si):
        return self.bsdf.eval_diffuse_reflectance(si)

    def mean(self):
        """The reflectance's mean over the unit UV square (fixed jittered strata): the
        material's nominal colour only, as a phong texture's mean is; the hack evaluates the
        texture per ray. A mesh attribute, which needs the mesh's own interactions, reads 0."""
        import drjit as dr
        import mitsuba as mi

        side = int(math.isqrt(self.MEAN_SAMPLES))
        jitter = np.random.default_rng(0).random((2, side * side))
        u = (np.arange(side * side) % side + jitter[0]) / side
        v = (np.arange(side * side) // side + jitter[1]) / side
        si = dr.zeros(mi.SurfaceInteraction3f, side * side)
        si.uv = mi.Point2f(u.astype(np.float32), v.astype(np.float32))
        si.wi = mi.Vector3f(0.0, 0.0, 1.0)
        return float(np.mean(np.asarray(mi.Color3f(self.eval(si)), dtype=np.float64)))


def _textured_diffuse(bsdf) -> bool:
    """Whether ``bsdf`` is a ``diffuse`` BSDF with a textured reflectance (no constant ``reflectance.value``)."""
    import mitsuba as mi

    from ..bsdf_reading import plugin_name

    return plugin_name(bsdf) == "diffuse" and "reflectance.value" not in mi.traverse(bsdf).keys()


def material_from_bsdf(bsdf, shape_name: str = ""):
    """The :class:`~phongvsphys.lights.Material` of one BSDF and its textures.

    A ``phong`` BSDF is read through its accessor (``phong_parameters()``): its own
    coefficients as written, its energy scale (``Material.energy_scale``) and, when its
    ``diffuse_reflectance`` is a texture, that texture (returned beside the material, whose
    diffuse colour is then the texture's mean; the hack evaluates the texture per ray). Other
    BSDFs go through :func:`phongvsphys.bsdf_reading.phong_equivalent`. Returns ``(material,
    normalized, textures)`` with ``textures`` a dict that may hold ``"diffuse"`` and
    ``"ambient"`` textures. Raises ``ValueError`` naming the BSDF and the shape for a BSDF with
    no Phong equivalent, or a textured ``k_s`` / exponent.
    """
    from ..lights import Material
    from ..bsdf_reading import phong_equivalent, plugin_name

    if _textured_diffuse(bsdf):  # Lambert with a texture: the phong model with a textured k_d and k_s = 0
        from ..materials import PhongEquivalent

        texture = DiffuseReflectance(bsdf)
        mean = _texture_mean(texture)
        return (Material.from_phong(PhongEquivalent(mean, (0.0, 0.0, 0.0), 1.0, "blinn")), True,
                {"diffuse": texture, "ambient": texture})
    if not hasattr(bsdf, "phong_parameters"):
        equivalent = phong_equivalent(bsdf, shape_name=shape_name)
        return Material.from_phong(equivalent), True, {}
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
    material = Material.from_phong(held.equivalent(diffuse=diffuse), ambient=tuple(ambient),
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
    normalising = convention == "physical" or (isinstance(convention, Factors)
                                               and (convention.normalised_lobe or convention.traced))
    materials, textures, made = [], [], {}
    for shape in scene.shapes():
        bsdf = shape.bsdf()
        # Once per BSDF: shapes that share one share its textures, so they are shaded together.
        if id(bsdf) not in made:
            made[id(bsdf)] = (bsdf, material_from_bsdf(bsdf, _name(shape)))  # the BSDF kept: its id stays its own
        material, normalized, shape_textures = made[id(bsdf)][1]
        if normalising and not normalized:
            raise ValueError(f"shape '{_name(shape)}': its phong BSDF has normalized=false, which the "
                             f"physical convention (normalised lobe) cannot reproduce")
        materials.append(material)
        textures.append(shape_textures)
    return (materials, textures) if with_textures else materials


def _is_black(material) -> bool:
    return not any(any(c > 0.0 for c in colour) for colour in
                   (material.ambient, material.diffuse, material.specular, material.emission))


def _environment_light(emitter, directions: int = 1 << 16):
    """An environment emitter's mean radiance over the sphere (Monte Carlo, stratified
    directions) as an ambient light, and the :class:`EnvironmentMap` that samples it."""
    import drjit as dr
    import mitsuba as mi

    from ..lights import AmbientLight

    environment = EnvironmentMap(emitter)
    side = int(round(directions ** 0.5))
    index = dr.arange(mi.UInt32, side * side)
    cell = mi.Point2f((mi.Float(index % side) + 0.5) / side, (mi.Float(index // side) + 0.5) / side)
    mean = mi.Color3f([dr.mean(c) for c in environment.radiance(mi.warp.square_to_uniform_sphere(cell))])
    return AmbientLight(tuple(float(np.asarray(c).reshape(-1)[0]) for c in mean)), environment
