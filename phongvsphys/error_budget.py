"""The error budget: from the lecture's equation to physically based light transport, one cause per step.

:func:`budget` renders a scene as a chain of images. The first is the lecture's equation
taken literally; each next one changes exactly one thing; the last is Mitsuba's path tracer
with a physically based stand-in for every Phong material (the reference):

=================  =========================================================================
step               what it changes (the cause its difference isolates)
=================  =========================================================================
``lecture``        the lecture's equation as written (:class:`~phongvsphys.render.factors.Factors` all off)
``lambert_pi``     Lambert's 1/pi
``light_colour``   one colour per light
``area_units``     area lights in radiometric units
``inverse_square`` 1/d^2 instead of f_att = 1/(c1 + c2 d + c3 d^2)
``normalised_lobe`` the energy-normalised lobe times N.L (and the plugin's energy rescale)
``shadows``        the visibility of each light
``environment``    the ambient term replaced by the environment's unoccluded reflection
``occlusion``      the environment's occlusion (Monte Carlo)
``light_shapes``   sampled area lights, the spot's own (Mitsuba) falloff
``phong_direct``   Mitsuba ``direct`` with the ``phong`` plugin: **validation**, nothing changes
``indirect``       Mitsuba ``path`` with the ``phong`` plugin: interreflection
``microfacet``     ``path`` with microfacet stand-ins that keep each material's albedo
``fresnel``        ``path`` with physically plausible stand-ins (Fresnel): the reference
=================  =========================================================================

The order follows the lecture: first its units (which change the image's scale, not its
shape), then the geometry of light (distance, visibility), then the environment, then the
shapes of the emitters; at the end what only a light-transport simulation has: indirect
light, a microfacet reflectance model, and Fresnel.

Every image is rendered twice, with the budget's seed and the next; both renders of one
seed use the same camera and primary rays (the hack draws exactly Mitsuba's,
:func:`phongvsphys.render.gbuffer.gbuffer`). Each step's figure is an unbiased estimate of the
RMS CIEDE2000 between the two *expected* images, with its interval, *resolved* (the interval
excludes zero) and *perceptible* (above a just-noticeable difference), over the object pixels
(:class:`Masks`) and per material, raw and exposure-matched (:mod:`phongvsphys.verdicts`).
``light_shapes -> phong_direct`` should differ by noise only: :class:`Validation` tests it
block by block, on the objects and per material.

A chain's attribution depends on its order, so the evaluator-side factors also get their
Shapley values (Shapley 1953): all 2^7 combinations of the factors (the three unit changes as
one player, ``radiometric``) are rendered from one
G-buffer (twice: two seeds), the value of a set S of factors is how much of the mean
squared CIEDE2000 (noise removed) between the lecture's image and the all-factors image S
removes, and each factor's share is its marginal contribution averaged over all orders;
raw, and with each image exposure-matched first (which leaves out what an exposure setting
undoes: the lecture's units). The shares add up to the total (efficiency) and a factor that
changes nothing gets zero (null player).
"""

from __future__ import annotations

import time

import numpy as np

from . import metrics, verdicts
from .budget_figures import Estimator, chain_records, masks_of, total_record, validate
from .budget_records import (VALIDATION_STEP, VALIDATION_THRESHOLD, Budget, Masks, MaterialStandIn, Step,  # noqa: F401
                             BLACK_NOTE, Validation, describe)
from .render.factors import RADIOMETRIC, Factors
from .shapley import shapley_values, shares_with_intervals, shapley_matrix

#: Step name -> what it changes, in chain order.
STEPS = {
    "lecture": "the lecture's equation as written: raw k_s (V.R)^n, k_a I_a, f_att = 1/(c1 + c2 d + c3 d^2), "
               "no shadows, an area light as a point at its centre, OpenGL's cos^e spot",
    "lambert_pi": "Lambert's 1/pi in the diffuse term",
    "light_colour": "one colour per light (no separate specular colour)",
    "area_units": "area lights in radiometric units (L_e A cos) and emitting surfaces at their radiance",
    "inverse_square": "1/d^2 instead of f_att",
    "normalised_lobe": "the energy-normalised lobe times N.L, one-sided (and the plugin's energy rescale)",
    "shadows": "the visibility of each light",
    "environment": "the ambient term replaced by the environment's unoccluded reflection",
    "occlusion": "the environment's occlusion",
    "light_shapes": "sampled area lights and the spot's own (Mitsuba) falloff",
    "phong_direct": "Mitsuba's direct integrator with the phong plugin: validation, nothing physical changes",
    "indirect": "Mitsuba's path integrator with the phong plugin: interreflection",
    "microfacet": "path tracing with microfacet stand-ins that keep each material's albedo (the lobe's shape)",
    "fresnel": "path tracing with physically plausible stand-ins (Fresnel): the reference",
}
#: Names ``render_step`` also accepts: ``physical`` was the reference's name before Fresnel,
#: ``radiometric`` the three unit steps' before they were split.
STEP_ALIASES = {"physical": "fresnel", "radiometric": "area_units"}
HACK_STEPS = ("lecture",) + Factors.names()
#: The Shapley players: the hack's factors, with the three unit changes as one player (their
#: shares would only split the lecture's units three ways, at 4x the renders).
PLAYER_FACTORS = {"radiometric": RADIOMETRIC}
SHAPLEY_PLAYERS = ("radiometric",) + tuple(f for f in Factors.names() if f not in RADIOMETRIC)
#: The validation's renders take at least this many samples per pixel (see :func:`budget`).
VALIDATION_SPP = 64
#: Primary rays per pixel of the Shapley renders, at most (see :func:`budget`).
SHAPLEY_SPP = 16
PATH_MAX_DEPTH = 16
#: Primary rays per pixel and seed of the G-buffer that decides the masks and Lab's white:
#: fixed, so that the estimand is the same at every sample count and seed.
MASK_SPP, MASK_SEED = 64, 0

__all__ = ["budget", "render_step", "Budget", "Step", "Masks", "Validation", "MaterialStandIn", "STEPS",
           "shapley_values"]


def _mitsuba_render(scene, integrator: dict, spp: int, seed: int) -> np.ndarray:
    import mitsuba as mi

    image = mi.render(scene, integrator=mi.load_dict(integrator), seed=seed, spp=spp)
    return np.asarray(image, dtype=np.float32)[..., :3]


def _seeds(seed: int) -> tuple[int, int]:
    """The two independent seeds of every image: ``seed`` and the next (the previous at the top)."""
    return (seed, seed + 1) if seed < 2 ** 31 - 1 else (seed, seed - 1)


class _Prepared:
    """A scene parsed, its stand-ins chosen, and its versions loaded: ``source``, ``phong_scene``
    (physical materials replaced by Phong stand-ins), ``microfacet_scene``, ``fresnel_scene``,
    ``stand_ins`` (records), ``notes`` and ``lecture`` (the lecture constants the scene states)."""

    def __init__(self, source, phong_scene, microfacet_scene, fresnel_scene, stand_ins, notes, lecture):
        self.source, self.phong_scene = source, phong_scene
        self.microfacet_scene, self.fresnel_scene = microfacet_scene, fresnel_scene
        self.stand_ins, self.notes, self.lecture = stand_ins, notes, lecture

    def scene_of(self, side: str):
        return {"phong": self.phong_scene, "microfacet": self.microfacet_scene, "fresnel": self.fresnel_scene}[side]


def _prepare(scene, width, height, spp, seed, size, stand_ins, albedo_samples: int = 4096,
             parameters: dict | None = None) -> _Prepared:
    """Parse ``scene`` (``parameters``: values for its ``$name`` attributes, as ``mitsuba -D``),
    choose the stand-ins, and load its Phong-side and physical-side versions."""
    import mitsuba as mi

    from .budget_standins import stand_ins as choose_stand_ins
    from .scene_io import lecture_constants, open_scene

    if isinstance(scene, mi.Scene):
        raise ValueError("budget() needs the scene as a Mitsuba XML path or a load_dict dictionary, so that "
                         "each BSDF can be swapped for its stand-in; got a loaded mi.Scene")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed < 2 ** 31:
        raise ValueError(f"seed must be an integer in 0..2^31-1, got {seed!r}")
    source = open_scene(scene, width=width, height=height, spp=spp, size=size, parameters=parameters)
    authored = source.load()
    to_phong, to_microfacet, to_fresnel, records = choose_stand_ins(source, authored, stand_ins, albedo_samples)
    phong_scene = source.load(to_phong) if to_phong else authored
    microfacet_scene = source.load(to_microfacet) if to_microfacet else authored
    fresnel_scene = source.load(to_fresnel) if to_fresnel else authored
    notes = list(source.notes)
    environment = authored.environment()
    if environment is not None and environment.class_name() != "ConstantBackgroundEmitter":
        notes.append(f"environment '{environment.id() or environment.class_name()}': the lecture's ambient term "
                     f"uses its mean radiance; the occlusion step samples the map itself")
    from .render.scene_inputs import textured_area_lights
    for name in textured_area_lights(phong_scene):
        notes.append(f"area light '{name}' has a textured radiance: the hack uses its mean over the surface")
    for record in records:
        if record.energy:
            notes.append(f"material '{record.bsdf_id}': k_d + k_s reaches {record.energy['kd_plus_ks']:.3f}, so the "
                         f"phong plugin scales both by {record.energy['factor']:.3f} (ensure_energy_conservation); "
                         f"every step from normalised_lobe on renders the rescaled material")
    lecture = lecture_constants(source)
    for key, value in lecture.items():
        if value is not None:
            notes.append(f"the lecture's {key.replace('_', ' ')} as the scene states it: {value}")
    return _Prepared(source, phong_scene, microfacet_scene, fresnel_scene, records, notes, lecture)


MITSUBA_STEPS = {"phong_direct": ("phong", {"type": "direct"}),
                 "indirect": ("phong", {"type": "path", "max_depth": PATH_MAX_DEPTH}),
                 "microfacet": ("microfacet", {"type": "path", "max_depth": PATH_MAX_DEPTH}),
                 "fresnel": ("fresnel", {"type": "path", "max_depth": PATH_MAX_DEPTH})}


def render_step(scene, step: str, width: int | None = None, height: int | None = None, spp: int = 64,
                seed: int = 0, *, size: int | None = None, stand_ins: dict | None = None,
                area_samples: int = 4, env_samples: int = 4, parameters: dict | None = None) -> np.ndarray:
    """One render of a step of the chain (a name of :data:`STEPS`, or ``physical`` for the
    reference) as an (H, W, 3) float32 image: the render of seed ``seed`` that :func:`budget`
    makes with the same parameters (the budget's image of a step is the mean of this one and
    the next seed's). ``parameters``: values for the scene file's ``$name`` attributes (``-D``)."""
    from .backend import require_tool_variant
    from .render.lecture import LectureRenderer

    require_tool_variant("render_step()")
    step = STEP_ALIASES.get(step, step)
    if step not in STEPS:
        raise ValueError(f"unknown step {step!r}; steps: {', '.join(STEPS)} (and 'physical', the reference)")
    prepared = _prepare(scene, width, height, spp, seed, size, stand_ins, albedo_samples=256, parameters=parameters)
    if step in MITSUBA_STEPS:
        side, integrator = MITSUBA_STEPS[step]
        return _mitsuba_render(prepared.scene_of(side), integrator, prepared.source.spp, int(seed))
    renderer = LectureRenderer(prepared.phong_scene, spp=prepared.source.spp, seed=int(seed), area_samples=area_samples,
                               env_samples=env_samples, **prepared.lecture)
    return renderer.render_combinations([HACK_STEPS[1:HACK_STEPS.index(step) + 1]])[0]


#: Coalitions whose estimator terms are computed together (a bound on the float64 temporaries
#: of CIEDE2000: 16 x the object pixels x ~30 arrays); each batch is reduced to its block
#: statistics before the next, so the Shapley figures hold no per-pixel terms of all 128.
COALITION_BATCH = 16
#: Bytes of those temporaries per object pixel (float64, ~30 arrays, a batch of coalitions).
TERM_BYTES_PER_PIXEL = COALITION_BATCH * 30 * 8
#: Dr.Jit's freed buffers are kept for the next render while the process, with the Shapley
#: terms, stays within this resident set (issue 16's 1.5 GB): beyond, they are handed back.
KEEP_RESIDENT_BYTES = 1536 << 20


def _shapley(renderers, estimator: Estimator, masks: Masks) -> dict:
    """Shapley shares of the hack's factors, raw and exposure-matched, with intervals.

    ``renderers``: the two seeds' :class:`~phongvsphys.render.lecture.LectureRenderer` (any iterable); every
    combination is rendered by both; a coalition's distance is the unbiased mean squared
    CIEDE2000 of its image to the all-factors image over the objects
    (:func:`phongvsphys.verdicts.estimator_terms`), its noise replicates drawn with one set of
    bootstrap weights for all coalitions (so the shares' intervals keep their correlations).
    """
    import drjit as dr

    from .memory import resident_bytes, room_for

    players = SHAPLEY_PLAYERS
    coalitions, _ = shapley_matrix(players)
    factor_sets = [[f for player in c for f in PLAYER_FACTORS.get(player, (player,))] for c in coalitions]
    images = []
    needed = TERM_BYTES_PER_PIXEL * int(masks.objects.sum())
    for index, renderer in enumerate(renderers):
        images.append([estimator.pixels((image,))[0] for image in renderer.render_combinations(factor_sets)])
        # Dr.Jit keeps the renders' freed buffers for the next render (the second seed's, of the
        # same sizes, and the next scene's): memory handed back to the system and taken again
        # is zeroed again, page by page, which cost 3-11 s of system time per four report
        # scenes on the 2-core VM (README, Benchmarks). Handed back where NumPy's terms below
        # might not fit beside them, and after the second seed where they would take the
        # process beyond KEEP_RESIDENT_BYTES (buffers of other scenes' sizes pile up in the cache).
        if not room_for(needed) or (index == 1 and (resident_bytes() or 0) + needed > KEEP_RESIDENT_BYTES):
            dr.flush_malloc_cache()
    full_index = coalitions.index(frozenset(players))
    target = (images[0][full_index], images[1][full_index])
    full_mean = 0.5 * (target[0] + target[1])
    objects = np.ones(full_mean.shape[0], dtype=bool)  # the pixels are the objects' already
    squared = verdicts.squared_ciede2000(estimator.white)
    out = {}
    for mode in ("raw", "matched"):
        parts = []
        for first in range(0, len(coalitions), COALITION_BATCH):
            a = np.stack(images[0][first:first + COALITION_BATCH])  # (batch, P, 3)
            b = np.stack(images[1][first:first + COALITION_BATCH])
            if mode == "matched":
                scales = np.array([metrics.exposure_scale(full_mean[:, None], 0.5 * (x + y)[:, None], objects[:, None])
                                   or 1.0 for x, y in zip(a, b)], dtype=np.float32)[:, None, None]
                a, b = a * scales, b * scales
            terms = verdicts.estimator_terms((a, b), tuple(np.broadcast_to(t, a.shape) for t in target), squared)
            parts.append(verdicts.BlockStatistics.of(terms, estimator.blocks))
        stats = verdicts.BlockStatistics.concatenate(parts)
        deviations = verdicts.replicate_deviations(stats, estimator.blocks, estimator.weights)
        distance = dict(zip(coalitions, stats.mean.tolist()))
        out[mode] = shares_with_intervals(players, distance, deviations, verdicts.CONFIDENCE)
    return out


def budget(scene, width: int | None = None, height: int | None = None, spp: int = 64, seed: int = 0, *,
           size: int | None = None, shapley_spp: int | None = SHAPLEY_SPP, stand_ins: dict | None = None,
           area_samples: int = 4, env_samples: int = 4, validation_spp: int = VALIDATION_SPP,
           albedo_samples: int = 4096, parameters: dict | None = None, progress=None) -> Budget:
    """The error budget of ``scene`` (see the module docstring): a :class:`Budget`.

    Parameters: ``scene``, a path to a Mitsuba XML file or a ``load_dict`` dictionary (an
    ``mi.Scene`` cannot have its BSDFs swapped for stand-ins and is refused); ``width`` /
    ``height`` / ``size`` (long side, aspect kept) / ``spp``: film and sample count of every
    render (``None``: the scene's own); ``seed``: the first of the two seeds of every image (the
    second is the next); ``shapley_spp``: primary rays per pixel of the 2 x 128 Shapley
    renders, at most ``spp`` (``None``: ``spp``); ``stand_ins``: BSDF id -> ``load_dict``
    dictionary of a ``phong`` material's physical stand-in (the reference), overriding the
    plausible one; ``area_samples``, ``env_samples``: the hack's area-light points and
    environment directions per ray; ``validation_spp``: the validation's renders take at least
    this many samples per pixel (below, one light sample per pixel among many lights leaves its
    reference mostly black and the test without power); ``albedo_samples``: per angle of each
    Phong material's albedo table; ``parameters``: values for the scene file's ``$name``
    attributes (as ``mitsuba -D name=value``; ``None``: its ``<default>`` values);
    ``progress``: optional callable receiving a line per step.
    """
    from .backend import require_tool_variant
    from .render.lecture import LectureRenderer

    require_tool_variant("budget()")
    say = progress or (lambda line: None)
    timings: dict = {}
    started = time.perf_counter()
    prepared = _prepare(scene, width, height, spp, seed, size, stand_ins, albedo_samples, parameters)
    source, phong_scene = prepared.source, prepared.phong_scene
    seeds = _seeds(int(seed))
    timings["load"] = time.perf_counter() - started

    def lecture_renderer(spp_, seed_):
        return LectureRenderer(phong_scene, spp=int(spp_), seed=seed_, area_samples=area_samples,
                               env_samples=env_samples, **prepared.lecture)

    spp_shapley = source.spp if shapley_spp is None else min(int(shapley_spp), source.spp)
    chains = [HACK_STEPS[1:k + 1] for k in range(len(HACK_STEPS))]
    # One seed's renderer at a time: a G-buffer of 256 x 256 x 64 rays holds about 0.8 GB, and
    # after its chain only the Shapley renders (at their own spp, unless it is this one) need it.
    t0 = time.perf_counter()
    first = lecture_renderer(source.spp, seeds[0])
    timings["gbuffer"] = time.perf_counter() - t0
    # The pixels every figure is a mean over depend on the scene only, not on the seeds: a mask
    # that moved with the seed would make the estimates vary by more than their noise.
    # At the budget's default (spp, first seed) that is the first seed's renderer itself (the same
    # G-buffer, bit for bit): made once.
    fixed = first if (source.spp, seeds[0]) == (MASK_SPP, MASK_SEED) else lecture_renderer(MASK_SPP, MASK_SEED)
    masks = masks_of(fixed)
    if not masks.objects.any():
        # Every figure is a mean over the object pixels: without one there is nothing to compare.
        from .legacy.obj_import import VIEW_NOTE_MARK

        hint = next((f"; {note}" for note in prepared.notes if VIEW_NOTE_MARK in note), "")  # an imported OBJ's
        raise ValueError(f"no object of {source.label} is visible from its camera (every pixel is background "
                         f"or an emitter): nothing to compare{hint}")
    # One white for every figure (below), from the fixed seed's full hack: render_combinations' images
    # do not depend on which combinations share a launch, so at the default it is the chain's last image.
    full_fixed = None if fixed is first else fixed.render_combinations([HACK_STEPS[1:]])[0]
    del fixed
    t0 = time.perf_counter()
    # All the hack's steps in one kernel per material and batch, sharing the G-buffer and random numbers.
    hack = [first.render_combinations(chains)]
    renderers = [first] if spp_shapley == source.spp else []
    del first
    started_second = time.perf_counter()
    second = lecture_renderer(source.spp, seeds[1])
    timings["gbuffer"] += time.perf_counter() - started_second
    hack.append(second.render_combinations(chains))
    renderers = renderers + [second] if renderers else []
    del second
    full_fixed = hack[0][-1] if full_fixed is None else full_fixed
    each = (time.perf_counter() - t0) / len(HACK_STEPS)
    steps = [Step(name, STEPS[name], (hack[0][i], hack[1][i]), each) for i, name in enumerate(HACK_STEPS)]
    say(f"{' -> '.join(HACK_STEPS)}: {each * len(HACK_STEPS):.2f} s")
    for name, (side, integrator) in MITSUBA_STEPS.items():
        t0 = time.perf_counter()
        # direct keeps emitter_samples = 1: in Mitsuba 3.9.1 more multiplies delta lights (Mitsuba issue #1861 on GitHub).
        renders = tuple(_mitsuba_render(prepared.scene_of(side), integrator, source.spp, s) for s in seeds)
        steps.append(Step(name, STEPS[name], renders, time.perf_counter() - t0))
        say(f"{name}: {steps[-1].seconds:.2f} s")

    if not any(np.any(np.asarray(render)[masks.objects] > 0.0) for step in steps for render in step.renders):
        prepared.notes.append(BLACK_NOTE)
    t0 = time.perf_counter()
    # One white for every figure: the 99th percentile of the full hack's luminance over the objects,
    # from the fixed seed (a percentile of highlights moves with the seed, and with it every figure);
    # the lecture's brighter units then read above L* 100.
    white = metrics.reference_white(full_fixed, masks.objects)
    estimator = Estimator(masks, int(seed), white)
    reference = steps[-1].renders
    noise_floor = metrics.masked_figures(reference[0], reference[1], masks.objects, exposure_match=False)
    full_hack, direct = steps[len(HACK_STEPS) - 1].renders, steps[len(HACK_STEPS)].renders
    validation_spp_used = max(int(validation_spp), source.spp)
    if validation_spp > source.spp:  # the validation's own renders, with enough samples to test
        # A seed at the masks' samples and seed (the first, at the default seed) is the fixed
        # renderer's full hack, already made: the same renderer's image, bit for bit.
        full_hack = tuple(full_fixed if (validation_spp_used, s) == (MASK_SPP, MASK_SEED) else
                          lecture_renderer(validation_spp_used, s).render_combinations([HACK_STEPS[1:]])[0]
                          for s in seeds)
        direct = tuple(_mitsuba_render(phong_scene, {"type": "direct"}, validation_spp_used, s) for s in seeds)
    keys = ("flip", "relative_error", "ciede2000")
    figures = metrics.masked_figures(direct[0], full_hack[0], masks.objects, exposure_match=False)
    floor = metrics.masked_figures(direct[0], direct[1], masks.objects, exposure_match=False)
    validation = validate(full_hack, direct, masks, validation_spp_used, {k: figures[k] for k in keys},
                          {k: floor[k] for k in keys})
    chain = chain_records(steps, masks, estimator, validation)
    total = total_record(steps, estimator)
    timings["metrics"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    # A generator: each seed's Shapley G-buffer is made when its renders start and freed after.
    shapley_renderers = renderers or (lecture_renderer(spp_shapley, s) for s in seeds)
    shapley = _shapley(shapley_renderers, estimator, masks)
    timings["shapley"] = time.perf_counter() - t0
    timings["total"] = time.perf_counter() - started

    raw = shapley["raw"]
    return Budget(scene=source.label, width=source.width, height=source.height, spp=source.spp, seed=int(seed),
                  steps=steps, noise_floor=noise_floor, chain=chain, shapley=raw["shares"],
                  shapley_values=raw["values"], shapley_total=raw["total"],
                  shapley_metric=f"mean squared CIEDE2000 over object pixels (noise removed), lecture vs all "
                                 f"factors, at {spp_shapley} spp, seeds {seeds[0]} and {seeds[1]}",
                  validation=validation, masks=masks, stand_ins=prepared.stand_ins, notes=prepared.notes,
                  seconds=timings, total=total, shapley_detail=shapley, seeds=seeds)
