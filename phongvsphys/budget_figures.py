"""The error budget's figures: pixel masks, each step's estimate with its interval and verdict,
the validation's per-block test, the lecture's total distance to the reference.

Every image arrives as two renders of independent seeds (:class:`~phongvsphys.budget_records.Step`);
the estimators and their intervals are those of :mod:`phongvsphys.verdicts`.
"""

from __future__ import annotations

import numpy as np

from . import metrics, verdicts
from .budget_records import VALIDATION_STEP, Masks, Validation


def masks_of(renderer) -> Masks:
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


class Estimator:
    """The estimates of one budget: its object pixels in blocks, its materials, one set of
    bootstrap weights for every interval (:class:`~phongvsphys.verdicts.BootstrapWeights`,
    seeded by the budget's seed, so a budget is reproducible).

    ``masks``: the budget's :class:`Masks`; ``seed``: the bootstrap's seed; ``white``: the
    luminance that Lab's reference white stands for, one for every figure of the budget (every
    image seen at one exposure); ``None``: that of the first image of each comparison.
    """

    def __init__(self, masks: Masks, seed: int, white: float | None = None):
        self.masks = masks
        self.white = white
        self.blocks = verdicts.Blocks.of(masks.objects)
        self.materials = {name: self.blocks.within(mask) for name, mask in masks.materials.items()}
        self.weights = verdicts.BootstrapWeights(np.random.default_rng(seed))

    def pixels(self, renders) -> tuple:
        """The object pixels ((P, 3) arrays) of each render of a pair."""
        return tuple(self.blocks.pixels(np.asarray(r, dtype=np.float32)) for r in renders)

    def distance(self, first, second, exposure_match: bool = False) -> dict:
        """RMS CIEDE2000 and relative RMS of two expected images over the objects, per material.

        ``first``, ``second``: pairs of (H, W, 3) renders of independent seeds; the white of
        Lab is the estimator's (else that of ``first``'s mean, :func:`phongvsphys.metrics.reference_white`);
        ``exposure_match``: ``second`` is first scaled by the exposure that best matches
        ``first`` (:func:`phongvsphys.metrics.exposure_scale`, on the seeds' means). Returns
        ``{"ciede2000": Estimate, "relative": Estimate, "per_material": {id: {"ciede2000":
        Estimate}}}`` (estimates as dicts), with ``"exposure_scale"`` where ``exposure_match``.
        """
        mean_first = 0.5 * (np.asarray(first[0], dtype=np.float32) + first[1])
        scale = None
        if exposure_match:
            scale = metrics.exposure_scale(mean_first, 0.5 * (np.asarray(second[0], dtype=np.float32) + second[1]),
                                           self.masks.objects)
            if scale is None:
                return {"ciede2000": None, "relative": None, "exposure_scale": None, "per_material": {}}
            second = tuple(np.asarray(s, dtype=np.float32) * scale for s in second)
        a, b = self.pixels(first), self.pixels(second)
        white = self.white if self.white is not None else metrics.reference_white(mean_first, self.masks.objects)
        colour = verdicts.estimator_terms(a, b, verdicts.squared_ciede2000(white))
        luminance = metrics.luminance(self.blocks.pixels(mean_first))
        lit = luminance > 1e-3 * max(float(luminance.max(initial=0.0)), 1e-30)
        relative = verdicts.estimator_terms(tuple(x[lit] for x in a), tuple(x[lit] for x in b),
                                            verdicts.squared_relative(luminance[lit]))
        lit_blocks = verdicts.Blocks.of(_scatter(self.masks.objects, lit))
        result = {"ciede2000": self._estimate(colour, self.blocks, verdicts.JUST_NOTICEABLE),
                  "relative": self._estimate(relative, lit_blocks, None), "per_material": {}}
        if exposure_match:  # the raw figures have none (not an undefined one)
            result["exposure_scale"] = scale
        for name, blocks in self.materials.items():
            keep = self.masks.materials[name][self.masks.objects]
            result["per_material"][name] = {"ciede2000": self._estimate(colour.restricted(keep), blocks,
                                                                        verdicts.JUST_NOTICEABLE)}
        return result

    def _estimate(self, terms, blocks, threshold):
        estimate = verdicts.Estimate.from_terms(terms, blocks, self.weights, threshold)
        return None if estimate is None else estimate.as_dict()


def _scatter(mask: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """The pixels of ``mask`` where ``keep`` (a boolean over the mask's pixels) holds."""
    out = np.zeros_like(mask)
    out[mask] = keep
    return out


def verdict_fields(distance: dict) -> dict:
    """The chain record's top-level verdict from a :meth:`Estimator.distance`: ``estimate``
    (RMS CIEDE2000 over the objects), ``low``, ``high``, ``resolved``, ``perceptible`` (only
    where resolved: an unresolved difference is not called perceptible)."""
    colour = distance["ciede2000"]
    if colour is None:
        return {"estimate": None, "low": None, "high": None, "resolved": False, "perceptible": False}
    return {"estimate": colour["value"], "low": colour["low"], "high": colour["high"],
            "resolved": colour["resolved"], "perceptible": bool(colour["resolved"] and colour["perceptible"])}


def chain_records(steps, masks: Masks, estimator: Estimator, validation: Validation) -> list:
    """One record per step after the first: the descriptive figures of the seeds' means
    (``delta``: FLIP, CIEDE2000 and relative error against the previous step, raw and
    exposure-matched; ``to_reference``; ``per_material``; ``background``) and the verdict:
    ``raw`` and ``matched`` estimates (:meth:`Estimator.distance`) with ``estimate``, ``low``,
    ``high``, ``resolved`` and ``perceptible`` from the raw one. The validation step's
    ``resolved`` is the validation's verdict (its test is the stronger one)."""
    # Each step's image (the seeds' mean) made once, so that its Lab is converted once at each
    # white (metrics.LabCache) for every comparison it enters.
    images = [step.image for step in steps]
    reference = images[-1]
    labs = metrics.LabCache()
    others = {f"material:{k}": v for k, v in masks.materials.items()}  # subsets of the objects
    records = []
    for index, (previous, current) in enumerate(zip(steps[:-1], steps[1:])):
        before, after = images[index], images[index + 1]
        delta = metrics.masked_figures(before, after, masks.objects, other_masks=others, labs=labs)
        split = delta.pop("masks")
        to_reference = metrics.masked_figures(reference, after, masks.objects, exposure_match=False,
                                              with_flip=False, labs=labs)
        per_material = {k.split(":", 1)[1]: v for k, v in split.items() if k.startswith("material:")}
        # The background's white is its own (Lab over the background), so not a reduction of the objects' map.
        background = metrics.masked_figures(before, after, masks.background, exposure_match=False,
                                            with_flip=False, labs=labs)
        raw = estimator.distance(previous.renders, current.renders)
        matched = estimator.distance(previous.renders, current.renders, exposure_match=True)
        record = {"step": current.name, "previous": previous.name, "changes": current.changes,
                  **verdict_fields(raw), "raw": raw, "matched": matched,
                  "delta": delta, "to_reference": to_reference, "per_material": per_material,
                  "background": background}
        if current.name == VALIDATION_STEP:
            record["resolved"] = not validation.passed
            record["perceptible"] = bool(record["resolved"] and (record["estimate"] or 0.0) > verdicts.JUST_NOTICEABLE)
            record["verdict_from"] = "the validation's per-block test"
        records.append(record)
    return records


def total_record(steps, estimator: Estimator) -> dict:
    """The lecture's distance to the reference (first step to last), raw and exposure-matched."""
    first, last = steps[0], steps[-1]
    raw = estimator.distance(first.renders, last.renders)
    matched = estimator.distance(first.renders, last.renders, exposure_match=True)
    return {"from": first.name, "to": last.name, **verdict_fields(raw), "raw": raw, "matched": matched,
            "matched_verdict": verdict_fields(matched)}


def validate(hack, direct, masks: Masks, spp: int, figures: dict, floor: dict) -> Validation:
    """The validation: the full hack against Mitsuba ``direct``, per material and over the objects.

    ``hack``, ``direct``: pairs of (H, W, 3) renders of independent seeds (the same seed of
    both draws the same primary rays); ``spp``: their samples per pixel; ``figures``, ``floor``:
    the descriptive FLIP / relative-error figures of the pair and of two ``direct`` seeds. The
    test (:func:`phongvsphys.verdicts.block_test`) runs on the objects and on each material;
    it passes when every p-value exceeds :data:`~phongvsphys.verdicts.VALIDATION_ALPHA` divided
    by the number of tests (Bonferroni), i.e. no set of pixels shows a bias beyond noise.
    """
    blocks = verdicts.Blocks.of(masks.objects)
    sets = {"objects": blocks, **{f"material:{k}": blocks.within(m) for k, m in masks.materials.items()}}
    alpha = verdicts.VALIDATION_ALPHA / len(sets)
    tests = {}
    for name, subset in sets.items():
        tests[name] = verdicts.block_test(tuple(subset.pixels(np.asarray(h, dtype=np.float32)) for h in hack),
                                          tuple(subset.pixels(np.asarray(d, dtype=np.float32)) for d in direct),
                                          subset, alpha).as_dict()
    passed = all(t["p_value"] >= alpha for t in tests.values())
    ratios = {k: _ratio(figures.get(k), floor.get(k)) for k in ("flip", "relative_error")}
    return Validation(passed=bool(passed), figures=figures, floor=floor, ratios=ratios, spp=int(spp), tests=tests,
                      alpha=verdicts.VALIDATION_ALPHA)


def _ratio(value, floor):
    if value is None or floor is None or floor <= 0.0:
        return None
    return value / floor
