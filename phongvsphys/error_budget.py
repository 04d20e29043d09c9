"""The error budget: from the lecture's equation to physically based light transport, one cause per step.

:func:`budget` renders a scene as a chain of images. The first is the lecture's equation
taken literally; each next one changes exactly one thing; the last is Mitsuba's path tracer
with a physically based stand-in for every Phong material (the reference):

=================  =========================================================================
step               what it changes (the cause its difference isolates)
=================  =========================================================================
``lecture``        the lecture's equation as written (:class:`~phongvsphys.render.factors.Factors` all off)
``radiometric``    Lambert's 1/pi, one colour per light, area lights in radiometric units
``inverse_square`` 1/d^2 instead of f_att = 1/(c1 + c2 d + c3 d^2)
``normalised_lobe`` the energy-normalised lobe times N.L (and the plugin's energy rescale)
``shadows``        the visibility of each light
``environment``    the ambient term replaced by the environment's unoccluded reflection
``occlusion``      the environment's occlusion (Monte Carlo)
``light_shapes``   sampled area lights, the spot's own (Mitsuba) falloff
``phong_direct``   Mitsuba ``direct`` with the ``phong`` plugin: **validation**, nothing changes
``indirect``       Mitsuba ``path`` with the ``phong`` plugin: interreflection
``physical``       ``path`` with the physically based stand-ins: the reference
=================  =========================================================================

The order follows the lecture: first its units (which change the image's scale, not its
shape), then the geometry of light (distance, visibility), then the environment, then the
shapes of the emitters; at the end the two things only a light-transport simulation has,
indirect light and a physical reflectance model.

Every render uses the same camera, the same primary rays (the hack draws exactly Mitsuba's,
:func:`phongvsphys.render.gbuffer.gbuffer`) and the same seed, so ``light_shapes -> phong_direct``
differs by Monte Carlo noise only: :class:`Validation` checks that on object pixels against
two Mitsuba renders of different seeds. The noise floor of the whole chain is the same
comparison for the reference. Figures are over object pixels (:class:`Masks`), raw and
exposure-matched (:func:`phongvsphys.metrics.masked_figures`).

A chain's attribution depends on its order, so the evaluator-side factors also get their
Shapley values (Shapley 1953): all 2^7 combinations of factors are rendered from one
G-buffer, the value of a set S of factors is how much of the squared Lab distance (Delta
E 1976 squared, mean over object pixels) between the lecture's image and the all-factors
image S removes, and each factor's share is its marginal contribution averaged over all
orders. The shares add up to the total (efficiency) and a factor that changes nothing gets
zero (null player).
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass

import numpy as np

from . import metrics
from .budget_records import (VALIDATION_STEP, VALIDATION_THRESHOLD, Budget, Masks, MaterialStandIn, Step,  # noqa: F401
                             Validation, describe)
from .render.factors import Factors
from .shapley import shapley_values

#: Step name -> what it changes, in chain order.
STEPS = {
    "lecture": "the lecture's equation as written: raw k_s (V.R)^n, k_a I_a, f_att = 1/(c1 + c2 d + c3 d^2), "
               "no shadows, an area light as a point at its centre, OpenGL's cos^e spot",
    "radiometric": "Lambert's 1/pi, one colour per light, area lights in radiometric units (L_e A cos)",
    "inverse_square": "1/d^2 instead of f_att",
    "normalised_lobe": "the energy-normalised lobe times N.L, one-sided (and the plugin's energy rescale)",
    "shadows": "the visibility of each light",
    "environment": "the ambient term replaced by the environment's unoccluded reflection",
    "occlusion": "the environment's occlusion",
    "light_shapes": "sampled area lights and the spot's own (Mitsuba) falloff",
    "phong_direct": "Mitsuba's direct integrator with the phong plugin: validation, nothing physical changes",
    "indirect": "Mitsuba's path integrator with the phong plugin: interreflection",
    "physical": "path tracing with the physically based stand-in of each material (the reference)",
}
HACK_STEPS = ("lecture",) + Factors.names()
#: The validation's renders take at least this many samples per pixel (see :func:`budget`).
VALIDATION_SPP = 64
#: A step is significant when its FLIP or CIEDE2000 exceeds this multiple of the noise floor's.
SIGNIFICANCE = 1.5
PATH_MAX_DEPTH = 16

__all__ = ["budget", "render_step", "Budget", "Step", "Masks", "Validation", "MaterialStandIn", "STEPS", "shapley_values"]


# --------------------------------------------------------------------------------------
# Shapley values
# --------------------------------------------------------------------------------------


# --------------------------------------------------------------------------------------
# Stand-ins
# --------------------------------------------------------------------------------------

def _stand_ins(source, authored_scene, requested: dict | None):
    """The stand-in of each BSDF node: (replacements towards Phong, towards physical, records).

    A ``phong`` material's physical stand-in: one given in ``requested`` (BSDF id -> dict), else
    a sibling node ``ID.physical`` of the scene, else :func:`phongvsphys.standins.stand_in_for_bsdf`
    (the albedo kept, with its residual). A physical material's Phong stand-in: a sibling
    ``ID.phong``, else :func:`phongvsphys.standins.phong_stand_in` (with its BRDF-space error);
    ``diffuse`` needs none (Lambert is Phong with k_s = 0).
    """
    from . import standins
    from .scene_io import PHONG_PLUGINS, node_index

    by_id = {}
    for shape in authored_scene.shapes():
        by_id.setdefault(shape.bsdf().id(), shape.bsdf())
    to_phong, to_physical, records = {}, {}, []
    requested = dict(requested or {})
    for node in source.bsdfs:
        bsdf = by_id.get(node.id)
        record = MaterialStandIn(node.id, node.shapes, "physical" if node.plugin in PHONG_PLUGINS else "phong",
                                 node.plugin, None, "")
        sibling = node_index(source, f"{node.id}.{record.side}")
        if node.plugin in PHONG_PLUGINS and node.id in requested:
            to_physical[node.index] = record.stand_in = requested.pop(node.id)
            record.source = "given (--stand-in)"
        elif sibling is not None:
            (to_physical if record.side == "physical" else to_phong)[node.index] = sibling
            record.stand_in, record.source = f"scene:{node.id}.{record.side}", "named by the scene"
        elif node.plugin in PHONG_PLUGINS:
            chosen = standins.stand_in_for_bsdf(bsdf)
            to_physical[node.index] = record.stand_in = chosen.bsdf
            record.source = f"mapping.stand_in ({chosen.kind}): {chosen.note}"
            record.residual = {"albedo": {k: [float(x) for x in v] for k, v in chosen.albedo_residual.items()}}
        elif node.plugin == "diffuse":
            continue  # Lambert is the Phong model with k_s = 0: nothing to stand in for
        else:
            try:
                chosen = standins.phong_stand_in(bsdf)
            except ValueError as exc:
                raise ValueError(f"{source.label}: {exc}") from None
            to_phong[node.index] = record.stand_in = chosen.equivalent.as_dict()
            record.source = "mapping.phong_stand_in (analytic mapping)"
            record.residual = {"ngan_error": chosen.error, "relative_error": chosen.relative_error}
        records.append(record)
    if requested:
        raise ValueError(f"--stand-in names BSDF(s) {sorted(requested)} that no phong material of "
                         f"{source.label} uses")
    return to_phong, to_physical, records


# --------------------------------------------------------------------------------------
# Masks and figures
# --------------------------------------------------------------------------------------

def _masks(renderer) -> Masks:
    """Object, emitter, background and per-material masks from the G-buffer's shape index."""
    gb = renderer.gbuffer
    index = np.asarray(gb.shape_index).reshape(gb.height, gb.width, gb.spp)
    shapes = renderer.scene.shapes()
    emitting = np.array([s.is_emitter() for s in shapes] + [False], dtype=bool)
    hit = index >= 0
    emitter_rays = hit & emitting[np.where(hit, index, len(shapes))]
    object_rays = hit & ~emitter_rays
    objects = object_rays.mean(axis=-1) >= 0.5
    emitters = ~objects & (emitter_rays.mean(axis=-1) >= 0.5)
    materials: dict = {}
    bsdf_ids = [s.bsdf().id() or f"bsdf of {s.id()}" for s in shapes]
    for bsdf_id in dict.fromkeys(bsdf_ids):
        members = np.array([b == bsdf_id and not e for b, e in zip(bsdf_ids, emitting[:-1])] + [False])
        share = (hit & members[np.where(hit, index, len(shapes))]).mean(axis=-1)
        mask = share >= 0.5
        if mask.any():
            materials[bsdf_id] = mask
    return Masks(objects=objects, emitters=emitters, background=~objects & ~emitters, materials=materials)


def _multiple(value, floor):
    if value is None or floor is None:
        return None
    if floor <= 0.0:
        return None if value <= 0.0 else math.inf
    return value / floor


def _finite_or_none(x):
    return None if x is None or not math.isfinite(x) else x


def _chain_records(steps, masks: Masks, noise_floor: dict) -> list:
    reference = steps[-1].image
    records = []
    for previous, current in zip(steps[:-1], steps[1:]):
        others = {f"material:{k}": v for k, v in masks.materials.items()}  # subsets of the objects
        delta = metrics.masked_figures(previous.image, current.image, masks.objects, other_masks=others)
        split = delta.pop("masks")
        to_reference = metrics.masked_figures(reference, current.image, masks.objects, exposure_match=False,
                                              with_flip=False)
        multiples = {k: _finite_or_none(_multiple(delta[k], noise_floor[k])) for k in ("flip", "ciede2000")}
        raw_multiples = {k: _multiple(delta[k], noise_floor[k]) for k in ("flip", "ciede2000")}
        significant = any(m is not None and m > SIGNIFICANCE for m in raw_multiples.values())
        per_material = {k.split(":", 1)[1]: v for k, v in split.items() if k.startswith("material:")}
        # The background: CIEDE2000 and relative error only (FLIP is the slowest figure, and a
        # step's FLIP is for the objects).
        background = metrics.masked_figures(previous.image, current.image, masks.background, exposure_match=False,
                                            with_flip=False)
        records.append({"step": current.name, "previous": previous.name, "changes": current.changes,
                        "delta": delta, "to_reference": to_reference, "noise_multiple": multiples,
                        "significant": significant, "per_material": per_material, "background": background})
    return records


# --------------------------------------------------------------------------------------
# The budget
# --------------------------------------------------------------------------------------

def _mitsuba_render(scene, integrator: dict, spp: int, seed: int) -> np.ndarray:
    import mitsuba as mi

    image = mi.render(scene, integrator=mi.load_dict(integrator), seed=seed, spp=spp)
    return np.asarray(image, dtype=np.float32)[..., :3]


@dataclass
class _Prepared:
    source: object
    phong_scene: object
    physical_scene: object
    stand_ins: list
    notes: list
    lecture: dict


def _prepare(scene, width, height, spp, seed, size, stand_ins) -> _Prepared:
    """Parse ``scene``, choose the stand-ins, and load its Phong-side and physical-side versions."""
    import mitsuba as mi

    from .scene_io import lecture_constants, open_scene

    if isinstance(scene, mi.Scene):
        raise ValueError("budget() needs the scene as a Mitsuba XML path or a load_dict dictionary, so that "
                         "each BSDF can be swapped for its stand-in; got a loaded mi.Scene")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed < 2 ** 31:
        raise ValueError(f"seed must be an integer in 0..2^31-1, got {seed!r}")
    source = open_scene(scene, width=width, height=height, spp=spp, size=size)
    authored = source.load()
    to_phong, to_physical, records = _stand_ins(source, authored, stand_ins)
    phong_scene = source.load(to_phong) if to_phong else authored
    physical_scene = source.load(to_physical) if to_physical else authored
    notes = list(source.notes)
    environment = authored.environment()
    if environment is not None and environment.class_name() != "ConstantBackgroundEmitter":
        notes.append(f"environment '{environment.id() or environment.class_name()}': the lecture's ambient term "
                     f"uses its mean radiance; the occlusion step samples the map itself")
    from .render.scene_inputs import textured_area_lights
    for name in textured_area_lights(phong_scene):
        notes.append(f"area light '{name}' has a textured radiance: the hack uses its mean over the surface")
    lecture = lecture_constants(source)
    for key, value in lecture.items():
        if value is not None:
            notes.append(f"the lecture's {key.replace('_', ' ')} as the scene states it: {value}")
    return _Prepared(source, phong_scene, physical_scene, records, notes, lecture)


MITSUBA_STEPS = {"phong_direct": ("phong", {"type": "direct"}),
                 "indirect": ("phong", {"type": "path", "max_depth": PATH_MAX_DEPTH}),
                 "physical": ("physical", {"type": "path", "max_depth": PATH_MAX_DEPTH})}


def render_step(scene, step: str, width: int | None = None, height: int | None = None, spp: int = 64,
                seed: int = 0, *, size: int | None = None, stand_ins: dict | None = None,
                area_samples: int = 4, env_samples: int = 4) -> np.ndarray:
    """One step of the chain (a name of :data:`STEPS`) as an (H, W, 3) float32 image, rendered
    exactly as :func:`budget` renders it (same parameters)."""
    from .backend import require_tool_variant
    from .render.lecture import LectureRenderer

    require_tool_variant("render_step()")
    if step not in STEPS:
        raise ValueError(f"unknown step {step!r}; steps: {', '.join(STEPS)}")
    prepared = _prepare(scene, width, height, spp, seed, size, stand_ins)
    if step in MITSUBA_STEPS:
        side, integrator = MITSUBA_STEPS[step]
        target = prepared.phong_scene if side == "phong" else prepared.physical_scene
        return _mitsuba_render(target, integrator, prepared.source.spp, int(seed))
    renderer = LectureRenderer(prepared.phong_scene, spp=prepared.source.spp, seed=int(seed), area_samples=area_samples,
                            env_samples=env_samples, **prepared.lecture)
    return renderer.render_combinations([HACK_STEPS[1:HACK_STEPS.index(step) + 1]])[0]


def budget(scene, width: int | None = None, height: int | None = None, spp: int = 64, seed: int = 0, *,
           size: int | None = None, shapley_spp: int | None = 1, stand_ins: dict | None = None,
           area_samples: int = 4, env_samples: int = 4, validation_spp: int = VALIDATION_SPP,
           progress=None) -> Budget:
    """The error budget of ``scene`` (see the module docstring): a :class:`Budget`.

    Parameters: ``scene``, a path to a Mitsuba XML file or a ``load_dict`` dictionary (an
    ``mi.Scene`` cannot have its BSDFs swapped for stand-ins and is refused); ``width`` /
    ``height`` / ``size`` (long side, aspect kept) / ``spp``: film and sample count of every
    render (``None``: the scene's own); ``seed``: the sample seed (the noise floors use
    ``seed + 1``); ``shapley_spp``: primary rays per pixel of the 128 Shapley renders (``None``:
    ``spp``); ``stand_ins``: BSDF id -> ``load_dict`` dictionary of a ``phong`` material's physical stand-in,
    overriding the mapping; ``area_samples``, ``env_samples``: the hack's area-light points and
    environment directions per ray; ``validation_spp``: the validation's renders take at least
    this many samples per pixel (below, a test against Mitsuba's noise has no power: with one
    light sample per pixel among many lights its reference is mostly black, and FLIP then
    prefers another noisy image to the right one); ``progress``: optional callable receiving a
    line per step.
    """
    from .backend import require_tool_variant
    from .render.lecture import LectureRenderer

    require_tool_variant("budget()")
    say = progress or (lambda line: None)
    timings: dict = {}
    started = time.perf_counter()
    prepared = _prepare(scene, width, height, spp, seed, size, stand_ins)
    source, phong_scene, physical_scene = prepared.source, prepared.phong_scene, prepared.physical_scene
    records, notes = prepared.stand_ins, prepared.notes
    timings["load"] = time.perf_counter() - started

    steps = []
    t0 = time.perf_counter()
    lecture = prepared.lecture
    renderer = LectureRenderer(phong_scene, spp=source.spp, seed=int(seed), area_samples=area_samples,
                            env_samples=env_samples, **lecture)
    timings["gbuffer"] = time.perf_counter() - t0
    masks = _masks(renderer)
    if not masks.objects.any():
        # Every figure is a mean over the object pixels: without one there is nothing to compare.
        raise ValueError(f"no object of {source.label} is visible from its camera (every pixel is background "
                         f"or an emitter): nothing to compare")
    t0 = time.perf_counter()
    # All the hack's steps in one kernel per material, sharing the G-buffer and random numbers.
    images = renderer.render_combinations([HACK_STEPS[1:k + 1] for k in range(len(HACK_STEPS))])
    each = (time.perf_counter() - t0) / len(HACK_STEPS)
    steps.extend(Step(name, STEPS[name], image, each) for name, image in zip(HACK_STEPS, images))
    say(f"{' -> '.join(HACK_STEPS)}: {each * len(HACK_STEPS):.2f} s")
    for name, (side, integrator) in MITSUBA_STEPS.items():
        target = phong_scene if side == "phong" else physical_scene
        t0 = time.perf_counter()
        # direct keeps emitter_samples = 1: in Mitsuba 3.9.1 more multiplies delta lights (Mitsuba issue #1861 on GitHub).
        image = _mitsuba_render(target, integrator, source.spp, int(seed))
        steps.append(Step(name, STEPS[name], image, time.perf_counter() - t0))
        say(f"{name}: {steps[-1].seconds:.2f} s")
    t0 = time.perf_counter()
    physical_reseeded = _mitsuba_render(physical_scene, {"type": "path", "max_depth": PATH_MAX_DEPTH},
                                        source.spp, int(seed) + 1)
    timings["noise_floor_renders"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    noise_floor = metrics.masked_figures(steps[-1].image, physical_reseeded, masks.objects, exposure_match=False)
    direct, full_hack = steps[len(HACK_STEPS)].image, steps[len(HACK_STEPS) - 1].image
    if validation_spp > source.spp:  # the validation's own renders, with enough samples to test
        check = LectureRenderer(phong_scene, spp=int(validation_spp), seed=int(seed), area_samples=area_samples,
                             env_samples=env_samples, **lecture)
        full_hack = check.render_combinations([HACK_STEPS[1:]])[0]
        direct = _mitsuba_render(phong_scene, {"type": "direct"}, int(validation_spp), int(seed))
    direct_reseeded = _mitsuba_render(phong_scene, {"type": "direct"}, max(int(validation_spp), source.spp),
                                      int(seed) + 1)
    validation_figures = metrics.masked_figures(direct, full_hack, masks.objects, exposure_match=False)
    validation_floor = metrics.masked_figures(direct, direct_reseeded, masks.objects, exposure_match=False)
    ratios = {k: _multiple(validation_figures[k], validation_floor[k]) for k in ("flip", "relative_error")}
    passed = all(r is not None and r <= VALIDATION_THRESHOLD for r in ratios.values()) or \
        (validation_figures["flip"] == 0.0 and validation_floor["flip"] == 0.0)
    validation = Validation(passed=bool(passed),
                            figures={k: validation_figures[k] for k in ("flip", "relative_error", "ciede2000")},
                            floor={k: validation_floor[k] for k in ("flip", "relative_error", "ciede2000")},
                            ratios={k: _finite_or_none(v) for k, v in ratios.items()},
                            spp=max(int(validation_spp), source.spp))
    chain = _chain_records(steps, masks, noise_floor)
    timings["metrics"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    shapley_renderer = renderer if shapley_spp in (None, source.spp) else LectureRenderer(
        phong_scene, spp=int(shapley_spp), seed=int(seed), area_samples=area_samples, env_samples=env_samples,
        **lecture)
    shapley_masks = masks if shapley_renderer is renderer else _masks(shapley_renderer)
    coalitions = [frozenset(c) for k in range(len(Factors.names()) + 1)
                  for c in itertools.combinations(Factors.names(), k)]
    images = dict(zip(coalitions, shapley_renderer.render_combinations(coalitions)))
    full = images[frozenset(Factors.names())]
    white = metrics.reference_white(full, shapley_masks.objects)
    distance = dict(zip(images, metrics.lab_squared_errors(full, images.values(), shapley_masks.objects, white)))
    total = distance[frozenset()]
    values = shapley_values(Factors.names(), lambda s: total - distance[s])
    shares = {k: (v / total if total > 0 else 0.0) for k, v in values.items()}
    timings["shapley"] = time.perf_counter() - t0
    timings["total"] = time.perf_counter() - started

    return Budget(scene=source.label, width=source.width, height=source.height, spp=source.spp, seed=int(seed),
                  steps=steps, noise_floor=noise_floor, chain=chain, shapley=shares, shapley_values=values,
                  shapley_total=total,
                  shapley_metric=f"mean squared CIE Lab difference (Delta E 1976 squared) over object pixels, "
                                 f"lecture vs all factors, at {shapley_renderer.gbuffer.spp} spp",
                  validation=validation, masks=masks, stand_ins=records, notes=notes, seconds=timings)
