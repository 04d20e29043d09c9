"""The lecture's lighting model ("the hack") rendered on a Mitsuba scene: :func:`render_hack`
and :class:`LectureRenderer`.

A scene is taken apart into what the lecture's model needs (:mod:`.gbuffer`: the primary rays
and shadow rays; :mod:`.scene_inputs`: its lights and materials) and shaded by
:func:`phongvsphys.render.evaluator.shade`. Directly seen emitters are added in every
convention: the lecture's equation is for reflected light only.

With every factor on (``convention="physical"`` and ``shadows=True``) the result is what
Mitsuba's ``direct`` integrator converges to for ``phong`` surfaces; ``tests/test_hack.py``
checks it per light type against Mitsuba on the very same primary rays, and
``tests/test_budget.py`` on every shipped scene with the Monte Carlo factors on.
"""

from __future__ import annotations

import numpy as np

from ..scene_io import load_scene
from .factors import CONVENTIONS  # the conventions render_hack accepts: shade's
from .gbuffer import _check_count, _check_seed, gbuffer, make_visibility
from .scene_inputs import _environment_light, _is_black, lights_from_scene, materials_from_scene, refuse_instances

__all__ = ["render_hack", "LectureRenderer", "HackRenderer", "CONVENTIONS"]


class LectureRenderer:
    """The lecture's hack on one loaded scene, set up once and rendered many ways.

    The scene's lights, materials, G-buffer (``spp`` primary rays per pixel with the seed
    ``seed``, exactly Mitsuba's) and shadow-ray callable are made once; :meth:`render` then
    shades them with any convention or :class:`~phongvsphys.render.factors.Factors`. The error
    budget renders every combination of factors this way, from one G-buffer.
    Parameters as for :func:`render_hack`; ``attenuation`` and ``spot_exponent`` as for
    :func:`lights_from_scene`.
    """

    def __init__(self, scene, spp: int = 1, seed: int = 0, area_samples: int = 256, env_samples: int = 4,
                 attenuation=None, spot_exponent=None):
        spp, self.seed = _check_count(spp, "spp"), _check_seed(seed)
        self.area_samples = _check_count(area_samples, "area_samples")
        self.env_samples = _check_count(env_samples, "env_samples")
        self.scene = load_scene(scene)
        refuse_instances(self.scene)
        self.lights = lights_from_scene(self.scene, self.area_samples, attenuation, spot_exponent)
        self.environment = None
        environment = self.scene.environment()
        if environment is not None and environment.class_name() != "ConstantBackgroundEmitter":
            self.environment = _environment_light(environment)[1]
        self.gbuffer = gbuffer(self.scene, spp, self.seed)
        self.visibility = make_visibility(self.scene)
        self._materials = {}
        self._members_made = None  # _members(), once

    def materials(self, convention):
        """The scene's materials for ``convention`` (see :func:`materials_from_scene`), cached."""
        from .factors import Factors

        key = "normalising" if convention == "physical" or (
            isinstance(convention, Factors) and (convention.normalised_lobe or convention.traced)) else "as_written"
        if key not in self._materials:
            self._materials[key] = materials_from_scene(self.scene, convention, with_textures=True)
        return self._materials[key]

    def _groups(self, convention) -> list:
        """(material, textures, shape indices) of the shapes shaded together (a material and its
        textures); black ones are left out, never a textured one (its colours are per ray)."""
        materials, textures = self.materials(convention)
        groups: dict = {}
        for i, (material, shape_textures) in enumerate(zip(materials, textures)):
            if shape_textures or not _is_black(material):
                key = (material, tuple((k, id(v)) for k, v in sorted(shape_textures.items())))
                groups.setdefault(key, (material, shape_textures, []))[2].append(i)
        return list(groups.values())

    def _reflectance(self, textures, rays):
        """The textures evaluated at the hit points of ``rays`` (``None`` when there are none)."""
        import drjit as dr
        import mitsuba as mi

        if not textures:
            return None
        si = dr.gather(type(self.gbuffer.interaction), self.gbuffer.evaluated_interaction(), rays)
        return {name: mi.Color3f(texture.eval(si)) for name, texture in textures.items()}

    def render(self, convention="lecture", shadows: bool = False, monte_carlo: bool = False) -> np.ndarray:
        """The (H, W, 3) float32 image for ``convention`` (``shadows``, ``monte_carlo`` as for
        :func:`render_hack`)."""
        import dataclasses

        import drjit as dr
        import mitsuba as mi

        from .conventions import ChainConvention, convention as parse_convention
        from .evaluator import shade

        parsed = parse_convention(convention)  # a ValueError names a bad one
        factors = parsed.factors if isinstance(parsed, ChainConvention) else None  # None: OpenGL's
        if factors is not None and isinstance(convention, str):
            factors = dataclasses.replace(factors, shadows=bool(shadows))  # a name's shadows: the argument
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


    #: Shading lanes (rays x combinations) per launch of :meth:`render_combinations`, at most: it
    #: bounds a launch's memory. 32 Shapley combinations of the Cornell box at 256 x 256 x 16 rays
    #: (2 cores, each lane tracing its own shadow rays): 2^22 lanes 15.5 s, 560 MB; 2^20 12.4 s, 190 MB.
    MAX_LANES = 1 << 20

    def render_combinations(self, combinations, monte_carlo: bool = True, trace_once: bool = True) -> list:
        """One image per combination of factors (each a collection of factor names).

        The image of a combination is the sum of two parts (:data:`~phongvsphys.render.factors.TERM_FACTORS`):
        the ambient term, which reads only the ambient factors, and the lights' terms; each part
        is shaded once per distinct combination of the factors it reads, in one kernel per
        material and batch of combinations: the G-buffer's rays are replicated once per
        combination of the batch and each copy carries its own flags
        (:class:`~phongvsphys.render.factors.FactorLanes`); a batch holds at most
        :attr:`MAX_LANES` lanes (at least one combination). Copies of a ray draw the same random
        numbers in every combination and batch (common random numbers: they are keyed by the
        ray, not the lane), and each pixel is the mean of its ``spp`` consecutive rays (box
        filter) summed in a fixed order, so the images do not depend on the batching.

        ``monte_carlo``: as for :func:`render_hack`; ``trace_once``: trace each ray's shadow rays
        once per setting of the :data:`~phongvsphys.render.factors.RAY_FACTORS` and replay them
        for every combination (:class:`~phongvsphys.render.gbuffer.TracedOnce`; the same
        images); ``False`` traces them in every lane.
        """
        from .factors import TERM_FACTORS, Factors

        combinations = [Factors.from_names(c) for c in combinations]
        if not combinations:
            return []
        parts = []  # (images of the distinct keys, the row of each combination)
        for part, reads in TERM_FACTORS.items():
            keys = [frozenset(c.on()) & reads for c in combinations]
            distinct = list(dict.fromkeys(keys))
            parts.append((self._render_part(part, distinct, monte_carlo, trace_once), [distinct.index(k) for k in keys]))
        # Summed in place onto a part with a row per combination (the lights'): 128 images at 256 x
        # 256 are 100 MB, a copy costs fresh pages. Two parts commute exactly; more keep their order.
        identity = list(range(len(combinations)))
        if len(parts) == 2 and parts[1][1] == identity != parts[0][1]:
            parts.reverse()
        first, *others = parts
        images = first[0] if first[1] == identity else first[0][first[1]]
        for rendered, rows in others:
            for combination, row in enumerate(rows):
                images[combination] += rendered[row]
        return list(images)

    def _members(self):
        """(material, textures, ray indices) of each group of shapes shaded together, with rays:
        made once per renderer (the G-buffer does not change)."""
        import drjit as dr
        import mitsuba as mi

        from .factors import Factors

        if self._members_made is not None:
            return self._members_made
        gb = self.gbuffer
        members = []
        for material, textures, shape_indices in self._groups(Factors(traced=True)):
            mask = dr.zeros(mi.Bool, dr.width(gb.shape_index))
            for i in shape_indices:
                mask |= gb.shape_index == i
            rays = dr.compress(mask)
            if dr.width(rays) > 0:
                members.append((material, textures, rays))
        self._members_made = members
        return members

    def _shade_lanes(self, part, group, member, batch, visibility_of, mc_seed):
        """:func:`shade`'s ``part`` of one material's rays once per combination of ``batch``
        (combination-major lanes): ``(colour, combination, ray)`` per lane; ``visibility_of``
        maps the lanes' flags (factor name -> ``mi.Bool``) and points (index into ``rays``) to the
        visibility callable."""
        import drjit as dr
        import mitsuba as mi

        from .evaluator import shade
        from .factors import FactorLanes, Factors

        material, textures, rays = member
        gb, width = self.gbuffer, dr.width(rays)
        table = {name: mi.Bool([getattr(c, name) for c in batch]) for name in Factors.names()}
        lane = dr.arange(mi.UInt32, width * len(batch))
        combination = lane // dr.opaque(mi.UInt32, width)
        point = lane - combination * dr.opaque(mi.UInt32, width)  # the lane's ray, as an index into rays
        ray = dr.gather(mi.UInt32, rays, point)
        flags = {n: dr.gather(mi.Bool, f, combination) for n, f in table.items()}
        colour = shade(dr.gather(mi.Point3f, gb.position, ray), dr.gather(mi.Vector3f, gb.normal, ray),
                       dr.gather(mi.Point3f, gb.eye, ray), material, self.lights,
                       convention=Factors(traced=True), visibility=visibility_of(flags, point),
                       geometric_normal=dr.gather(mi.Vector3f, gb.geometric_normal, ray),
                       seed=None if mc_seed is None else mc_seed + 31 * group, env_samples=self.env_samples,
                       environment=self.environment, lanes=FactorLanes(flags, ray),
                       reflectance=self._reflectance(textures, ray), part=part)
        return colour, combination, ray

    def _shade_combination(self, part, group, member, combination, visibility, mc_seed):
        """:func:`shade`'s ``part`` of one material's rays under one combination, its factors
        switched by opaque values of its own (``traced``; :class:`~phongvsphys.render.factors.FactorLanes`
        without flags gives the rays' random numbers): traced beside the other combinations
        of a batch, it shares what they compute alike, and the kernel's code does not depend
        on which combinations the batch holds (one compiled kernel serves every batch)."""
        import dataclasses

        import drjit as dr
        import mitsuba as mi

        from .evaluator import shade
        from .factors import FactorLanes

        material, textures, ray = member
        gb = self.gbuffer
        return shade(dr.gather(mi.Point3f, gb.position, ray), dr.gather(mi.Vector3f, gb.normal, ray),
                     dr.gather(mi.Point3f, gb.eye, ray), material, self.lights,
                     convention=dataclasses.replace(combination, traced=True), visibility=visibility,
                     geometric_normal=dr.gather(mi.Vector3f, gb.geometric_normal, ray),
                     seed=None if mc_seed is None else mc_seed + 31 * group, env_samples=self.env_samples,
                     environment=self.environment, lanes=FactorLanes(None, ray),
                     reflectance=self._reflectance(textures, ray), part=part)

    #: Bytes of the per-ray radiance of one batch of combinations (one array of the G-buffer's
    #: rays per combination), at most: it bounds how many combinations share a kernel.
    MAX_BATCH_BYTES = 256 << 20
    #: Light terms (a light, or an area light's sample, times the combinations) in one kernel,
    #: at most: LLVM's compile time grows faster than a kernel's size (measured on 2 cores:
    #: 10,700 operations 0.8 s, 34,900 operations 3.6 s), and a cold kernel cache compiles each.
    MAX_TERMS_PER_KERNEL = 48

    def _terms(self, part) -> int:
        """The light terms one :func:`shade` call of ``part`` traces (the ambient term: one)."""
        from .conventions import ChainConvention

        if part == "ambient":
            return 1
        return max(1, sum(light.terms_per_point(ChainConvention.SAMPLES_PER_POINT)
                          for light in self.lights if not light.is_ambient))

    #: Below this many lanes (rays x combinations) a part is shaded with one flag per lane
    #: (:meth:`_render_lanes`): one kernel for all combinations, compiled once; above, the
    #: combinations share a kernel's work (:meth:`_render_shared`), which costs a larger
    #: kernel to compile but runs many times faster at the error budget's 256 x 256 x 64 rays.
    SHARED_ABOVE_LANES = 1 << 22

    def _render_part(self, part, keys, monte_carlo, trace_once) -> np.ndarray:
        """The (len(keys), H, W, 3) images of one part of the sum for each set of factor names in ``keys``."""
        import drjit as dr

        from .factors import RAY_FACTORS, TERM_FACTORS, Factors

        combinations = [Factors.from_names(k) for k in keys]
        total = dr.width(self.gbuffer.shape_index)
        mc_seed = (self.seed * 7919 + 104729) if monte_carlo else None
        moving = [f for f in RAY_FACTORS if f in TERM_FACTORS[part]]
        variants = [Factors(**{f: bool(v >> k & 1) for k, f in enumerate(moving)}) for v in range(2 ** len(moving))]
        render = self._render_lanes if total * len(combinations) <= self.SHARED_ABOVE_LANES else self._render_shared
        return render(part, combinations, moving, variants, mc_seed, trace_once)

    def _pieces(self, part, chunk, variants, mc_seed, trace_once) -> list:
        """(group, (material, textures, rays of the chunk), tracer) for each material's rays in
        chunks of at most ``chunk``, with their shadow rays recorded (:class:`TracedOnce`)."""
        import drjit as dr
        import mitsuba as mi

        from .gbuffer import TracedOnce

        pieces = []
        for group, (material, textures, rays) in enumerate(self._members()):
            for start in range(0, dr.width(rays), chunk):
                piece = (material, textures, dr.gather(mi.UInt32, rays, dr.arange(
                    mi.UInt32, start, min(start + chunk, dr.width(rays)))))
                tracer = None
                if trace_once and self.visibility is not None:
                    tracer = TracedOnce(self.visibility, dr.width(piece[2]))
                    tracer.record(lambda recorder: self._shade_lanes(part, group, piece, variants,
                                                                     lambda flags, point: recorder, mc_seed),
                                  len(variants))
                pieces.append((group, piece, tracer))
        return pieces

    def _images(self, part, radiance, images, first) -> None:
        """Box-filter the per-ray ``radiance`` of the combinations ``first, first + 1, ...``
        (one array of combination-major rays) into ``images``."""
        import drjit as dr
        import mitsuba as mi

        gb = self.gbuffer
        total = dr.width(gb.shape_index)
        size = dr.width(radiance) // max(total, 1)
        ray_of_lane = dr.arange(mi.UInt32, total * size) % dr.opaque(mi.UInt32, total)
        if part != "lights":  # what the camera sees of emitters belongs with the ambient term
            radiance = radiance + dr.gather(mi.Color3f, gb.emitted, ray_of_lane)
        radiance = radiance * dr.gather(mi.Color3f, gb.weight, ray_of_lane)
        channels = [dr.block_sum(radiance[c], gb.spp) * (1.0 / gb.spp) for c in range(3)]
        dr.eval(channels)
        for c in range(3):  # one conversion per channel and batch
            images[first:first + size, ..., c] = np.asarray(channels[c], dtype=np.float32).reshape(
                size, gb.height, gb.width)

    def _render_lanes(self, part, combinations, moving, variants, mc_seed, trace_once) -> np.ndarray:
        """:meth:`_render_part` with one lane per ray and combination of a batch, each with its
        own flags (:class:`~phongvsphys.render.factors.FactorLanes`), one launch per material and
        chunk; a batch holds at most :attr:`MAX_LANES` lanes (at least one combination)."""
        import drjit as dr
        import mitsuba as mi

        gb = self.gbuffer
        total = dr.width(gb.shape_index)

        def variant_of(flags):
            index = dr.zeros(mi.UInt32, dr.width(next(iter(flags.values()))))
            for k, f in enumerate(moving):
                index += dr.select(flags[f], mi.UInt32(1 << k), mi.UInt32(0))
            return index

        per_batch = max(1, self.MAX_LANES // max(total, 1))
        # A material's rays in chunks, so that a launch holds at most MAX_LANES lanes however
        # many rays the G-buffer has (a chunk's lanes are its rays times the batch's combinations).
        pieces = self._pieces(part, max(1, self.MAX_LANES // min(per_batch, len(combinations))), variants, mc_seed,
                              trace_once)
        images = np.empty((len(combinations), gb.height, gb.width, 3), dtype=np.float32)
        for first in range(0, len(combinations), per_batch):
            batch = combinations[first:first + per_batch]
            radiance = dr.zeros(mi.Color3f, total * len(batch))
            for group, piece, tracer in pieces:  # a loop over materials (and chunks of rays), not rays
                width = dr.opaque(mi.UInt32, dr.width(piece[2]))
                visibility_of = ((lambda flags, point, t=tracer, w=width: t.replay(variant_of(flags) * w + point))
                                 if tracer is not None else (lambda flags, point: self.visibility))
                colour, combination, ray = self._shade_lanes(part, group, piece, batch, visibility_of, mc_seed)
                dr.scatter(radiance, mi.Color3f(colour), combination * dr.opaque(mi.UInt32, total) + ray)
                dr.eval(radiance)  # one launch per chunk: its lanes' memory is freed before the next
            self._images(part, radiance, images, first)
        return images

    def _render_shared(self, part, combinations, moving, variants, mc_seed, trace_once) -> np.ndarray:
        """:meth:`_render_part` with each material's rays (in chunks of at most :attr:`MAX_LANES`)
        shaded for a batch of combinations in one kernel: one :func:`shade` call per
        combination (:meth:`_shade_combination`), all traced before the kernel runs, their constants
        shared (:func:`~phongvsphys.lights.values.shared_constants`), so that Dr.Jit's value
        numbering computes once what no factor changes (the G-buffer's values, the light
        samples, most of the BRDF). A batch holds as many combinations as
        :attr:`MAX_BATCH_BYTES` and :attr:`MAX_TERMS_PER_KERNEL` allow."""
        import drjit as dr
        import mitsuba as mi

        from ..lights.values import shared_constants

        gb = self.gbuffer
        total = dr.width(gb.shape_index)

        def variant_of(combination) -> int:
            return sum(1 << k for k, f in enumerate(moving) if getattr(combination, f))

        pieces = self._pieces(part, self.MAX_LANES, variants, mc_seed, trace_once)
        largest = max(1, min(self.MAX_BATCH_BYTES // max(12 * total, 1), self.MAX_TERMS_PER_KERNEL // self._terms(part)))
        # Batches of equal size (give or take one): each size is a kernel to compile.
        per_batch = -(-len(combinations) // -(-len(combinations) // largest))
        images = np.empty((len(combinations), gb.height, gb.width, 3), dtype=np.float32)
        for first in range(0, len(combinations), per_batch):
            batch = combinations[first:first + per_batch]
            # One array per combination: a second scatter into an array with a pending one
            # would launch the first on its own.
            radiance = [dr.zeros(mi.Color3f, total) for _ in batch]
            for group, piece, tracer in pieces:  # a loop over materials (and chunks of rays), not rays
                width = dr.width(piece[2])
                point = dr.arange(mi.UInt32, width)
                with shared_constants() as constants:
                    for target, combination in zip(radiance, batch):  # traced, then one launch
                        # The record's offset opaque: as a literal, the kernel's code would
                        # depend on which combinations of the batch move the shadow rays.
                        offset = dr.opaque(mi.UInt32, variant_of(combination) * width)
                        visibility = tracer.replay(point + offset) if tracer is not None else self.visibility
                        with constants.call():
                            colour = self._shade_combination(part, group, piece, combination, visibility, mc_seed)
                        dr.scatter(target, mi.Color3f(colour), piece[2])
                    dr.eval(radiance)
            for index, values in enumerate(radiance, start=first):
                self._images(part, values, images, index)
        return images


def render_hack(scene, convention="lecture", shadows: bool = False, spp: int = 1, seed: int = 0,
                area_samples: int = 256, monte_carlo: bool = False, env_samples: int = 4) -> np.ndarray:
    """Render ``scene`` with the lecture's lighting model: an (H, W, 3) float32 image.

    Parameters:
    ``scene``: a path to a Mitsuba XML file or a loaded ``mi.Scene``; its first sensor gives
    the camera and film, its shapes' BSDFs the materials and its emitters the lights (module
    docstring).
    ``convention``: ``"lecture"``, ``"opengl"`` or ``"physical"``, or a
    :class:`~phongvsphys.render.factors.Factors`, passed to :func:`phongvsphys.render.evaluator.shade`
    (see there for the formula of each).
    ``shadows``: for the named conventions, trace shadow rays (``scene.ray_test``) to every
    light and area-light sample (it switches the ``shadows`` factor on); with
    :class:`~phongvsphys.render.factors.Factors` the factors decide and this is ignored.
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
    from ..backend import require_tool_variant
    from .conventions import convention as parse_convention

    require_tool_variant("render_hack()")
    parse_convention(convention)  # before the scene is loaded: a ValueError names a bad convention
    renderer = LectureRenderer(scene, spp=spp, seed=seed, area_samples=area_samples, env_samples=env_samples)
    return renderer.render(convention, shadows=shadows, monte_carlo=monte_carlo)


HackRenderer = LectureRenderer  # its former name
