"""The primary rays of a Mitsuba scene's sensor (:func:`gbuffer`), exactly as Mitsuba's
integrators draw them, and shadow rays (:func:`make_visibility`) as Mitsuba spawns them.

The *shading* of a pixel's ``spp`` rays is averaged (a box pixel filter: each ray counts for
the pixel it starts in, as Mitsuba's ``box`` rfilter does), not the G-buffer. A ray that hits
an area emitter, or misses everything in a scene with an environment emitter, shows that
emitter's radiance, evaluated by Mitsuba itself (``si.emitter(scene).eval(si)``), exactly as
Mitsuba's integrators do with ``hide_emitters=false``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..scene_io import load_scene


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
    ``SurfaceInteraction3f`` of each ray, where textures are evaluated), ``scene`` (the
    ``mi.Scene`` traced: held, because the interaction's other fields stay lazy and are
    traced in it when first read; a scene freed under them would be a segmentation fault).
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
    scene: object = None

    def evaluated_interaction(self):
        """:attr:`interaction` with every field in memory, evaluated in one kernel the first
        time (a no-op after): a gather of the lazy interaction evaluated its fields one by one,
        each kernel tracing all the rays again (ten kernels, 1.4 s a G-buffer of a textured
        scene at 256 x 192 x 64 on 2 cores)."""
        import drjit as dr

        dr.eval(self.interaction)
        return self.interaction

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
                 width=width, height=height, spp=spp, interaction=si, scene=scene)
    # The geometric normal (every shadow ray leaves along it) in the same kernel: left lazy, it
    # traced all the rays again when first read (0.5 s a G-buffer at 256 x 256 x 64 on 2 cores).
    dr.eval(gb.position, gb.normal, gb.eye, gb.direction, gb.shape_index, gb.emitted, gb.weight, si.n)
    return gb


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


class TracedOnce:
    """Shadow rays traced once per shading point and replayed for every combination of factors.

    The error budget shades each ray under many combinations of factors
    (:meth:`~phongvsphys.render.lecture.LectureRenderer.render_combinations`); only the
    :data:`~phongvsphys.render.factors.RAY_FACTORS` change which shadow rays a combination
    traces. :meth:`record` runs one :func:`~phongvsphys.render.evaluator.shade` over the
    ``width`` points per *variant* (one setting of those factors) with ``visibility`` and keeps
    every visibility it asks for, in call order; :meth:`replay` then answers the same calls of a
    shade over ``combinations x width`` lanes by a gather, each lane from its variant's record.
    Dr.Jit evaluates only what the records need, so :meth:`record` costs the shadow rays alone.

    Parameters: ``visibility``, the tracing callable (:func:`make_visibility`); ``width``, the
    shading points of one combination.
    """

    def __init__(self, visibility, width: int):
        self.visibility, self.width = visibility, int(width)
        self.records: list = []
        self.variants = 0

    def record(self, shade_variants, variants: int):
        """Call ``shade_variants(recorder)`` (a shade over ``variants x width`` lanes, variant-major,
        that passes ``recorder`` as its visibility) and keep what it traces."""
        import drjit as dr
        import mitsuba as mi

        def recorder(points, to_light, distance, normals=None):
            visible = mi.Bool(self.visibility(points, to_light, distance, normals=normals))
            self.records.append(visible)
            return visible

        self.records, self.variants = [], int(variants)
        shade_variants(recorder)
        if self.records:
            dr.eval(*self.records)

    def replay(self, record_lane):
        """A visibility callable for a shade over ``len(record_lane)`` lanes whose lane ``l`` is
        the recorded lane ``record_lane[l]`` (``mi.UInt32``: ``variant * width + point``); its
        calls must be those of :meth:`record`, in order."""
        import drjit as dr
        import mitsuba as mi

        calls = iter(range(len(self.records)))
        lanes = dr.width(record_lane)

        def replayed(points, to_light, distance, normals=None):
            call = next(calls, None)
            entries = dr.width(points)
            per_lane = entries // lanes if lanes else 0  # an area light's samples, the environment's directions
            if call is None or entries != lanes * per_lane or \
                    self.records_width(call) != self.variants * self.width * per_lane:
                raise RuntimeError("a replayed shade asked for other shadow rays than the recorded one")
            entry = dr.arange(mi.UInt32, entries)
            lane = entry // per_lane  # a literal divisor: a multiply and a shift, not a division per entry
            index = dr.gather(mi.UInt32, record_lane, lane) * per_lane + (entry - lane * per_lane)
            return dr.gather(mi.Bool, self.records[call], index)

        return replayed

    def records_width(self, call: int) -> int:
        import drjit as dr

        return dr.width(self.records[call])
