"""What an error budget holds: its steps (:class:`Step`), the pixel masks its figures are
means over (:class:`Masks`), its validation (:class:`Validation`), the stand-in of each
material (:class:`MaterialStandIn`) and the whole (:class:`Budget`, with :meth:`Budget.as_dict`
the strict-JSON record and :func:`describe` its sentence). Built by
:func:`phongvsphys.error_budget.budget`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

#: The chain's validation step (Mitsuba ``direct`` with the ``phong`` plugin).
VALIDATION_STEP = "phong_direct"
#: Validation passes when FLIP and relative error over objects are each at most this many
#: times those of two Mitsuba renders that differ in their seed only.
VALIDATION_THRESHOLD = 1.5


@dataclass
class Step:
    """One render of the chain: ``name``, ``changes`` (what it changes), ``image`` ((H, W, 3)
    float32 linear radiance), ``seconds`` (its render time)."""

    name: str
    changes: str
    image: np.ndarray
    seconds: float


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

    ``figures``: FLIP / relative error over objects between the two; ``floor``: the same
    between two Mitsuba ``direct`` renders of different seeds; ``ratios``: figures / floor;
    ``passed``: every ratio at most ``threshold``; ``spp``: the samples per pixel of the
    three renders compared (at least :data:`VALIDATION_SPP`).
    """

    passed: bool
    figures: dict
    floor: dict
    ratios: dict
    threshold: float = VALIDATION_THRESHOLD
    spp: int = 0


@dataclass
class MaterialStandIn:
    """A material's stand-in on the other side: ``bsdf_id``, ``shapes`` using it, ``side``
    (``"physical"``: a Phong material's physically based stand-in; ``"phong"``: a physical
    material's Phong stand-in), ``authored`` (plugin of the scene's material), ``stand_in``
    (the stand-in, a ``load_dict`` dictionary or ``"scene:ID"`` for one the scene names),
    ``source`` (how it was chosen) and ``residual`` (its albedo or BRDF error, if known)."""

    bsdf_id: str
    shapes: list
    side: str
    authored: str
    stand_in: object
    source: str
    residual: dict | None = None


@dataclass
class Budget:
    """The error budget of one scene (see the module docstring).

    Fields: ``scene`` (label), ``width``, ``height``, ``spp``, ``seed``; ``steps`` (ordered
    :class:`Step` list); ``noise_floor`` (figures of the reference against a reseeded
    reference, over objects); ``chain`` (one dict per step after the first: ``step``,
    ``changes``, ``delta`` figures against the previous step, ``to_reference`` figures,
    ``noise_multiple`` of FLIP and CIEDE2000, ``significant``, ``per_material``,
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

    def step(self, name: str) -> Step:
        """The step called ``name`` (a ``KeyError`` names the steps)."""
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
            "validation": {"passed": self.validation.passed, "figures": self.validation.figures,
                           "floor": self.validation.floor, "ratios": self.validation.ratios,
                           "threshold": self.validation.threshold, "spp": self.validation.spp},
            "pixels": {"objects": int(self.masks.objects.sum()), "emitters": int(self.masks.emitters.sum()),
                       "background": int(self.masks.background.sum()),
                       "materials": {k: int(v.sum()) for k, v in self.masks.materials.items()}},
            "stand_ins": [_json_safe(vars(s)) for s in self.stand_ins], "notes": self.notes, "seconds": self.seconds,
            "sentence": self.sentence(),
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


def describe(result: Budget) -> str:
    """One or two sentences in words, generated from ``result``'s figures."""
    parts = []
    if result.shapley_total > 0 and result.shapley:
        factor, share = max(result.shapley.items(), key=lambda kv: kv[1])
        parts.append(f"Of the difference between the lecture's equation and Mitsuba's direct lighting, "
                     f"the largest part is {factor.replace('_', ' ')}: {100 * share:.0f}% of it (Shapley share)")
    candidates = [c for c in result.chain if c["step"] != VALIDATION_STEP and c["delta"]["ciede2000"] is not None]
    if candidates:
        largest = max(candidates, key=lambda c: c["delta"]["ciede2000"])
        multiple = largest["noise_multiple"]["ciede2000"]
        times = f"{multiple:.0f}x the noise floor" if multiple is not None else "above a zero noise floor"
        parts.append(f"the largest step of the chain is {largest['step'].replace('_', ' ')} "
                     f"(CIEDE2000 {largest['delta']['ciede2000']:.2f} over the objects, {times})")
    verdict = ("the hack reproduces Mitsuba's direct lighting to within noise"
               if result.validation.passed else "VALIDATION FAILED: the hack differs from Mitsuba's direct "
                                                "lighting by more than noise")
    parts.append(verdict)
    return "; ".join(parts) + "."
