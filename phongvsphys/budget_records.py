"""What an error budget holds: its steps (:class:`Step`), the pixel masks its figures are
means over (:class:`Masks`), its validation (:class:`Validation`), the stand-in of each
material (:class:`MaterialStandIn`) and the whole (:class:`Budget`, with :meth:`Budget.as_dict`
the strict-JSON record and :func:`describe` its sentence). Built by
:func:`phongvsphys.error_budget.budget`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

#: The chain's validation step (Mitsuba ``direct`` with the ``phong`` plugin).
VALIDATION_STEP = "phong_direct"
#: Validation passes when FLIP and relative error over objects are each at most this many
#: times those of two Mitsuba renders that differ in their seed only.
VALIDATION_THRESHOLD = 1.5


@dataclass
class Step:
    """One image of the chain: ``name``, ``changes`` (what it changes), ``renders`` (two
    (H, W, 3) float32 linear-radiance renders of independent seeds: the budget's seed and the
    next), ``seconds`` (their render time). ``image`` is their mean."""

    name: str
    changes: str
    renders: tuple
    seconds: float

    @property
    def image(self) -> np.ndarray:
        """The mean of the two renders: the step's image."""
        first, second = self.renders
        return 0.5 * (np.asarray(first, dtype=np.float32) + np.asarray(second, dtype=np.float32))


@dataclass
class Masks:
    """Per-pixel masks from the primary rays: ``objects`` (most rays hit a shape that is not an
    emitter), ``emitters`` (most hit an emitting shape), ``background`` (the rest), and
    ``materials`` (BSDF id -> pixels where most rays hit a shape with that BSDF)."""

    objects: np.ndarray
    emitters: np.ndarray
    background: np.ndarray
    materials: dict


@dataclass
class Validation:
    """The validation step: the full hack (``light_shapes``) against Mitsuba ``direct``.

    ``passed``: the per-block test (:func:`phongvsphys.verdicts.block_test`) finds no bias
    beyond noise on the objects nor on any material; ``tests``: each set of pixels' test
    (``objects``, ``material:ID``) as a dict with its p-value and the smallest relative bias it
    detects (``detectable``); ``alpha``: the significance over all tests; ``spp``: the samples
    per pixel of the renders compared. Descriptive figures: ``figures`` (FLIP / relative error
    / CIEDE2000 over objects between the two), ``floor`` (the same between two Mitsuba
    ``direct`` seeds) and ``ratios`` (figures / floor, with ``threshold`` the old rule's 1.5).
    """

    passed: bool
    figures: dict
    floor: dict
    ratios: dict
    threshold: float = VALIDATION_THRESHOLD
    spp: int = 0
    tests: dict = field(default_factory=dict)
    alpha: float = 0.0

    @property
    def tested(self) -> bool:
        """Whether any set of pixels was tested: where none was (every object pixel black in
        the reference, or too few blocks), ``passed`` says only that nothing was found."""
        return any(t.get("tested", True) for t in self.tests.values())


@dataclass
class MaterialStandIn:
    """A material's stand-in on the other side: ``bsdf_id``, ``shapes`` using it, ``side``
    (``"physical"``: a Phong material's physically based stand-in; ``"phong"``: a physical
    material's Phong stand-in), ``authored`` (plugin of the scene's material), ``stand_in``
    (the albedo-keeping stand-in of the ``microfacet`` step, a ``load_dict`` dictionary or
    ``"scene:ID"`` for one the scene names; ``None`` for a diffuse material, which needs none),
    ``source`` (how it was chosen), ``residual`` (its albedo or BRDF error, if known); for a
    Phong material also ``fresnel`` / ``fresnel_source`` (the reference's stand-in), ``energy``
    (``{"kd_plus_ks", "factor"}`` where the plugin rescales the authored values) and ``albedo``
    (directional albedo of Phong and both stand-ins at :data:`phongvsphys.plausible.ALBEDO_ANGLES`)."""

    bsdf_id: str
    shapes: list
    side: str
    authored: str
    stand_in: object
    source: str
    residual: dict | None = None
    fresnel: object = None
    fresnel_source: str = ""
    energy: dict | None = None
    albedo: dict | None = None


@dataclass
class Budget:
    """The error budget of one scene (see the module docstring).

    Fields: ``scene`` (label), ``width``, ``height``, ``spp``, ``seed``; ``steps`` (ordered
    :class:`Step` list); ``noise_floor`` (figures of the reference against a reseeded
    reference, over objects); ``chain`` (one dict per step after the first: ``step``,
    ``changes``, ``delta`` figures against the previous step, ``to_reference`` figures,
    ``estimate`` / ``low`` / ``high`` (RMS CIEDE2000 of the expected images, noise removed, and its
    interval), ``resolved``, ``perceptible``, ``raw`` and ``matched`` estimates per material,
    ``per_material``,
    ``background``); ``shapley`` (factor -> share of the lecture-to-``light_shapes`` squared
    Lab distance; fractions that add up to 1) with ``shapley_total`` and
    ``shapley_values`` (the absolute values, adding up to the total); ``validation``;
    ``masks``; ``stand_ins``; ``notes`` (changes made to the scene, approximations used);
    ``seconds`` (per step, Shapley, metrics).
    """

    scene: str
    width: int
    height: int
    spp: int
    seed: int
    steps: list
    noise_floor: dict
    chain: list
    shapley: dict
    shapley_values: dict
    shapley_total: float
    shapley_metric: str
    validation: Validation
    masks: Masks
    stand_ins: list
    notes: list
    seconds: dict = field(default_factory=dict)
    total: dict = field(default_factory=dict)
    shapley_detail: dict = field(default_factory=dict)
    seeds: tuple = ()

    @property
    def reference(self) -> Step:
        """The reference: the chain's last step (``fresnel``; for a scene authored with
        physical materials, the scene as authored)."""
        return self.steps[-1]

    def step(self, name: str) -> Step:
        """The step called ``name`` (``physical``: the reference; a ``KeyError`` names the steps)."""
        if name == "physical":
            return self.reference
        for s in self.steps:
            if s.name == name:
                return s
        raise KeyError(f"no step {name!r}; steps: {', '.join(s.name for s in self.steps)}")

    def sentence(self) -> str:
        """The budget in words, from its figures."""
        return describe(self)

    def as_dict(self) -> dict:
        """Every figure (no images), JSON-ready: floats, strings, lists, dicts and ``None``."""
        return {
            "scene": self.scene, "width": self.width, "height": self.height, "spp": self.spp, "seed": self.seed,
            "steps": [{"name": s.name, "changes": s.changes, "seconds": s.seconds} for s in self.steps],
            "noise_floor": self.noise_floor, "chain": self.chain,
            "shapley": self.shapley, "shapley_values": self.shapley_values, "shapley_total": self.shapley_total,
            "shapley_metric": self.shapley_metric,
            "validation": {"passed": self.validation.passed, "tested": self.validation.tested,
                           "figures": self.validation.figures,
                           "floor": self.validation.floor, "ratios": self.validation.ratios,
                           "threshold": self.validation.threshold, "spp": self.validation.spp,
                           "tests": self.validation.tests, "alpha": self.validation.alpha},
            "pixels": {"objects": int(self.masks.objects.sum()), "emitters": int(self.masks.emitters.sum()),
                       "background": int(self.masks.background.sum()),
                       "materials": {k: int(v.sum()) for k, v in self.masks.materials.items()}},
            "stand_ins": [_json_safe(vars(s)) for s in self.stand_ins], "notes": self.notes, "seconds": self.seconds,
            "total": self.total, "shapley_detail": self.shapley_detail, "seeds": list(self.seeds),
            "reference": self.reference.name, "sentence": self.sentence(),
        }


def _json_safe(value):
    """``value`` with anything JSON cannot hold (a bitmap, a transform in a stand-in's
    dictionary) replaced by its one-line description."""
    if isinstance(value, dict):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    if isinstance(value, np.generic):
        return value.item()
    return " ".join(str(value).split())[:200]


#: A Shapley player's name in the sentence, where its identifier does not read.
_SHAPLEY_NAMES = {"radiometric": "the lecture's units (1/pi, light colour, area units)"}


#: The note of a budget whose every object pixel is black in every render (no light reaches
#: what the camera sees): its figures are all 0 and say nothing about the lecture's model.
BLACK_NOTE = ("every object pixel is black in every step, the reference's included: no light reaches what the "
              "camera sees (one-sided surfaces seen from behind, lights facing away, or no light), so every figure "
              "is 0 and says nothing about the lecture's model")


def _named(step: str) -> str:
    return step.replace("_", " ")


def describe(result: Budget) -> str:
    """One or two sentences in words, generated from ``result``'s figures: the lecture's
    distance to the reference, the largest exposure-matched Shapley share, the largest
    resolved and perceptible step, and the validation."""
    if BLACK_NOTE in (getattr(result, "notes", None) or ()):
        return "Every object pixel is black in every step, the reference's included: there is nothing to compare."
    parts = []
    total = result.total or {}
    def interval(record):
        low, high = record.get("low"), record.get("high")
        defined = all(v is not None and math.isfinite(v) for v in (low, high))
        return f" (interval {low:.1f}-{high:.1f})" if defined else " (no interval)"

    if total.get("estimate") is not None:
        verdict = total.get("matched_verdict") or {}
        matched = verdict.get("estimate")
        beyond = f", and {matched:.1f}{interval(verdict)} after matching exposure" if matched is not None else ""
        parts.append(f"The lecture's image is CIEDE2000 {total['estimate']:.1f}{interval(total)} from the "
                     f"reference (RMS over the objects){beyond}")
    shares = (result.shapley_detail.get("matched") or {}) if result.shapley_detail else {}
    if shares.get("total", 0.0) > 0 and shares.get("shares"):
        factor, share = max(shares["shares"].items(), key=lambda kv: kv[1])
        parts.append(f"beyond brightness, {100 * share:.0f}% (interval {100 * shares['low'][factor]:.0f}-"
                     f"{100 * shares['high'][factor]:.0f}%) of what the lecture's model changes up to Mitsuba's direct "
                     f"lighting is {_SHAPLEY_NAMES.get(factor, _named(factor))}")
    elif result.shapley_total > 0 and result.shapley:
        factor, share = max(result.shapley.items(), key=lambda kv: kv[1])
        parts.append(f"the largest Shapley share is {_named(factor)} ({100 * share:.0f}%)")
    def matched(c):
        return (c.get("matched") or {}).get("ciede2000") or {}
    candidates = [c for c in result.chain if c["step"] != VALIDATION_STEP and matched(c).get("value") is not None]
    found = [c for c in candidates if matched(c).get("resolved") and matched(c).get("perceptible")]
    if found:
        largest = max(found, key=lambda c: matched(c)["value"])
        m = matched(largest)
        parts.append(f"the largest step that is resolved and perceptible after matching exposure is "
                     f"{_named(largest['step'])} (CIEDE2000 {m['value']:.2f}, interval {m['low']:.2f}-{m['high']:.2f})")
    elif candidates:
        parts.append(f"after matching exposure no step is both resolved and perceptible at {result.spp} spp")
    verdict = ("the validation had no lit pixels to test" if not getattr(result.validation, "tested", True) else
               "the hack reproduces Mitsuba's direct lighting to within noise on every material"
               if result.validation.passed else "VALIDATION FAILED: the hack differs from Mitsuba's direct "
                                                "lighting by more than noise")
    parts.append(verdict)
    text = "; ".join(parts) + "."
    return text[0].upper() + text[1:]
