"""``phongvsphys convert SCENE_OR_OBJ --to physical -o DIR``: legacy Phong materials as the
physically based scene the budget's reference renders, with how far each roughness rule lands.

For each ``phong`` material the stand-in is :func:`phongvsphys.standins.stand_in_for_bsdf`'s
(the budget's reference: albedo kept per component). Where it has a specular lobe, its
Beckmann ``alpha`` is chosen among:

- each community formula of :mod:`phongvsphys.model.legacy_roughness` (a perceptual
  roughness ``r``, taken as ``alpha = r^2``, clipped to :data:`~phongvsphys.microfacet.ALPHA_RANGE`);
- Walter et al. 2007's mapping (``alpha = sqrt(2 / (n + 2))``, the stand-in's own);
- this tool's fit: the ``alpha`` of least BRDF-space error (a log-spaced scan, then a
  golden-section search on ``log alpha``).

Only ``alpha`` changes between candidates ("the same microfacet model"); each is measured by
the fits' metric (Ngan et al. 2005's cosine-weighted L2 against the Phong BRDF, relative to
the Phong BRDF's own norm, :mod:`phongvsphys.fitting.metric`) and by a probe render (a
sphere under a point light and a dim environment, Mitsuba's ``direct`` integrator; mean
CIEDE2000 over the sphere against the Phong material). The one chosen is the one of least
BRDF-space error (candidates narrower than the metric's grid can see, :func:`min_alpha`, are
not chosen; where the Phong lobe itself is, Walter's mapping is kept and the sentence says
so). Written: ``DIR/scene.xml`` (the stand-ins as Mitsuba XML), ``DIR/source.xml`` (the
scene converted: an OBJ's import, or a copy), ``DIR/materials.mtl`` (the MTL PBR extension:
``Kd``, ``Pr``, ``Pm``, ``Ps``), ``DIR/conversion.md`` and ``DIR/conversion.json`` (a table
per material).

``--to phong`` goes the other way (:func:`phong_conversion`): each physical BSDF becomes
its Phong stand-in (:func:`phongvsphys.standins.phong_stand_in`, Blinn lobe, with its
relative BRDF-space error), and the MTL is a classic one (``Kd``, ``Ks``, ``Ns``, ``illum 2``).
"""

from __future__ import annotations

import copy
import json
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import UserError

#: Golden ratio's conjugate, for the golden-section search.
_GOLDEN = (math.sqrt(5.0) - 1.0) / 2.0


@dataclass
class Candidate:
    """One roughness rule for one material: ``name``, ``label`` (who uses it), ``roughness`` (r),
    ``alpha``, ``brdf_error`` (relative), ``probe_ciede2000``, ``resolved`` (``False``: the lobe is
    narrower than the metric's grid can see, :func:`min_alpha`, so its error is not a measurement)."""

    name: str
    label: str
    roughness: float
    alpha: float
    brdf_error: float = math.nan
    probe_ciede2000: float = math.nan
    resolved: bool = True


@dataclass
class MaterialConversion:
    """A material's conversion: ``id``, ``phong`` (k_d, k_s, n), ``kind`` of stand-in,
    ``candidates`` (empty without a specular lobe), ``chosen`` (a name), ``bsdf`` (the
    stand-in dictionary written), ``sentence``, ``notes``."""

    id: str
    phong: dict
    kind: str
    bsdf: dict
    candidates: list = field(default_factory=list)
    chosen: str | None = None
    sentence: str = ""
    notes: list = field(default_factory=list)


def with_alpha(bsdf: dict, alpha: float) -> dict:
    """A copy of the stand-in dictionary ``bsdf`` with every microfacet ``alpha`` set to ``alpha``."""
    result = {}
    for key, value in bsdf.items():
        result[key] = with_alpha(value, alpha) if isinstance(value, dict) else (
            float(alpha) if key == "alpha" else copy.copy(value))
    return result


def _alpha_of(bsdf: dict) -> float | None:
    for key, value in bsdf.items():
        if key == "alpha":
            return float(value)
        if isinstance(value, dict) and _alpha_of(value) is not None:
            return _alpha_of(value)
    return None


def min_alpha(grid) -> float:
    """The narrowest lobe the metric can measure on ``grid``: two of its angular steps (in
    radians). A Beckmann lobe of ``alpha`` is about ``alpha`` wide around the half vector; a
    narrower one falls between the grid's directions, and its error is that of no lobe at all."""
    steps = [np.diff(np.unique(values)) for values in (grid.theta_l, grid.phi_l)]
    return 2.0 * max(float(step.min()) if step.size else math.pi / 2 for step in steps)


class BrdfDistance:
    """The relative Ngan error of stand-in variants against one Phong BSDF.

    Parameters: ``phong`` the :class:`~phongvsphys.materials.PhongEquivalent`; ``base`` the
    stand-in dictionary whose ``alpha`` varies; ``grid`` a :class:`~phongvsphys.fitting.metric.FitGrid`.
    """

    def __init__(self, phong, base: dict, grid):
        import mitsuba as mi

        from ..fitting.metric import ngan_norm

        self.base, self.grid = base, grid
        self.phong_bsdf = mi.load_dict(phong.as_dict())
        self.norm = ngan_norm(self.phong_bsdf, grid)

    def __call__(self, alpha: float) -> float:
        import mitsuba as mi

        from ..fitting.metric import ngan_error

        return ngan_error(mi.load_dict(with_alpha(self.base, alpha)), self.phong_bsdf, self.grid) / self.norm

    def fit(self, scan: int = 10, refine: int = 10) -> tuple[float, float]:
        """The ``alpha`` of least error from :func:`min_alpha` to the top of
        :data:`~phongvsphys.microfacet.ALPHA_RANGE`, and its error: ``scan`` log-spaced values,
        then ``refine`` golden-section steps around the best."""
        from ..microfacet import ALPHA_RANGE

        lowest = max(ALPHA_RANGE[0], min(min_alpha(self.grid), ALPHA_RANGE[1] / 2))
        logs = np.linspace(math.log(lowest), math.log(ALPHA_RANGE[1]), scan)
        errors = [self(math.exp(v)) for v in logs]
        best = int(np.argmin(errors))
        low, high = logs[max(best - 1, 0)], logs[min(best + 1, scan - 1)]
        a, b = high - _GOLDEN * (high - low), low + _GOLDEN * (high - low)
        fa, fb = self(math.exp(a)), self(math.exp(b))
        for _ in range(refine):
            if fa < fb:
                high, b, fb = b, a, fa
                a = high - _GOLDEN * (high - low)
                fa = self(math.exp(a))
            else:
                low, a, fa = a, b, fb
                b = low + _GOLDEN * (high - low)
                fb = self(math.exp(b))
        found = [(errors[best], logs[best]), (fa, a), (fb, b)]
        error, log_alpha = min(found)
        return math.exp(log_alpha), error


def probe_image(bsdf: dict, size: int, spp: int) -> np.ndarray:
    """The probe: a unit sphere with ``bsdf`` seen from (0, 0, 4), a point light up and to the
    right and a dim constant environment (hidden), Mitsuba's ``direct`` integrator."""
    import mitsuba as mi

    scene = mi.load_dict({
        "type": "scene", "integrator": {"type": "direct", "hide_emitters": True},
        "sensor": {"type": "perspective", "fov": 36.0,
                   "to_world": mi.ScalarTransform4f().look_at(origin=[0, 0, 4], target=[0, 0, 0], up=[0, 1, 0]),
                   "film": {"type": "hdrfilm", "width": size, "height": size, "rfilter": {"type": "box"}},
                   "sampler": {"type": "independent", "sample_count": spp}},
        "sphere": {"type": "sphere", "bsdf": bsdf},
        "light": {"type": "point", "position": [2.0, 2.0, 3.0], "intensity": {"type": "rgb", "value": [15.0] * 3}},
        "ambient": {"type": "constant", "radiance": {"type": "rgb", "value": [0.05] * 3}},
    })
    return np.array(mi.render(scene, spp=spp, seed=0), dtype=np.float64)


def probe_distance(reference: np.ndarray, test: np.ndarray) -> float:
    """Mean CIEDE2000 of ``test`` against ``reference`` over the pixels the sphere covers."""
    from ..metrics import ciede2000

    delta, _ = ciede2000(reference, test)
    mask = (reference.sum(axis=-1) > 0) | (test.sum(axis=-1) > 0)
    return float(np.asarray(delta)[mask].mean())


def convert_material(material_id: str, bsdf, grid, probe: tuple) -> MaterialConversion:
    """The conversion of the loaded ``phong`` BSDF ``bsdf`` (id ``material_id``), measured on
    ``grid`` and with the probe at ``probe`` = (size, spp)."""
    from ..bsdf_reading import phong_equivalent
    from ..microfacet import ALPHA_RANGE
    from ..model.legacy_roughness import FORMULAS
    from ..standins import stand_in_for_bsdf

    base = stand_in_for_bsdf(bsdf)
    held = bsdf.phong_parameters()
    summary = {"k_d": held.diffuse_rgb, "k_s": held.specular_rgb, "n": held.exponent, "lobe": held.lobe}
    result = MaterialConversion(material_id, summary, base.kind, base.bsdf, notes=[base.note])
    if base.kind == "diffuse":
        result.sentence = f"{material_id}: k_s = 0, a diffuse stand-in: no roughness to choose."
        return result
    if held.diffuse_rgb is None:
        result.sentence = f"{material_id}: a textured k_d: the stand-in uses Walter's mapping (no table)."
        return result
    phong = phong_equivalent(bsdf)
    ns, ks = float(phong.exponent), tuple(phong.specular)
    candidates = []
    for name, (formula, label) in FORMULAS.items():
        r = float(formula(ns, ks))
        candidates.append(Candidate(name, label, r, float(np.clip(r * r, *ALPHA_RANGE))))
    walter = _alpha_of(base.bsdf)
    candidates.append(Candidate("walter", "Walter's mapping", math.sqrt(walter), walter))
    distance = BrdfDistance(phong, base.bsdf, grid)
    alpha, error = distance.fit()
    candidates.append(Candidate("fit", "this tool's fit", math.sqrt(alpha), alpha, error))
    reference = probe_image(phong.as_dict(), *probe)
    narrowest = min_alpha(grid)
    for candidate in candidates:
        candidate.resolved = candidate.alpha >= narrowest * (1 - 1e-9)
        if math.isnan(candidate.brdf_error):
            candidate.brdf_error = distance(candidate.alpha)
        candidate.probe_ciede2000 = probe_distance(reference, probe_image(with_alpha(base.bsdf, candidate.alpha),
                                                                          *probe))
    result.candidates = candidates
    if walter < narrowest:  # the Phong lobe itself falls between the grid's directions
        chosen = candidates[-2]
        by_probe = min((c for c in candidates if c.name in FORMULAS), key=lambda c: c.probe_ciede2000)
        result.chosen, result.bsdf = chosen.name, base.bsdf
        result.sentence = (f"For {material_id} (n = {ns:g}, k_s = {max(ks):.3g}) the Phong lobe is narrower than the "
                           f"BRDF metric's grid sees (Walter's alpha {walter:.4f} < {narrowest:.4f}): no BRDF-space "
                           f"ranking; the stand-in keeps Walter's mapping (probe CIEDE2000 {chosen.probe_ciede2000:.2f}; "
                           f"the closest formula on the probe is {by_probe.label}, {by_probe.probe_ciede2000:.2f}).")
        return result
    chosen = min((c for c in candidates if c.resolved), key=lambda c: c.brdf_error)
    result.chosen = chosen.name
    result.bsdf = with_alpha(base.bsdf, chosen.alpha)
    worst = max((c for c in candidates if c.name in FORMULAS and c.resolved), key=lambda c: c.brdf_error,
                default=chosen)
    result.sentence = (f"For {material_id} (n = {ns:g}, k_s = {max(ks):.3g}) {worst.label} is "
                       f"{worst.brdf_error / chosen.brdf_error:.1f}x further from the Phong lobe than "
                       f"{chosen.label} (relative BRDF error {worst.brdf_error:.3f} vs {chosen.brdf_error:.3f}).")
    return result


def phong_conversion(material_id: str, bsdf, grid) -> MaterialConversion:
    """The Phong stand-in of the loaded physical BSDF ``bsdf`` (id ``material_id``), its error on ``grid``."""
    from ..standins import phong_stand_in

    stand_in = phong_stand_in(bsdf, "blinn", grid)
    eq = stand_in.equivalent
    error = (f"relative BRDF error {stand_in.relative_error:.3f}" if stand_in.relative_error is not None
             else "a smooth BSDF, which the BRDF metric cannot see")
    return MaterialConversion(material_id, {"k_d": tuple(eq.diffuse), "k_s": tuple(eq.specular), "n": eq.exponent,
                                            "lobe": eq.lobe}, "phong", eq.as_dict(),
                              sentence=f"{material_id} ({stand_in.plugin}) -> Blinn-Phong k_d "
                                       f"{', '.join(f'{v:.3g}' for v in eq.diffuse)}, k_s "
                                       f"{', '.join(f'{v:.3g}' for v in eq.specular)}, n {eq.exponent:.4g} ({error}).",
                              notes=[f"relative_error={stand_in.relative_error}"])


def bsdf_element(value: dict, name: str | None = None, ident: str | None = None, save_bitmap=None) -> ET.Element:
    """The Mitsuba XML element of the ``load_dict`` dictionary ``value`` (a BSDF or texture).

    ``save_bitmap(bitmap)``: writes an in-memory ``mi.Bitmap`` (a textured stand-in's) beside the
    scene and returns its file name; an ``to_uv`` transform is written as its matrix (omitted
    when it is the identity)."""
    import mitsuba as mi

    tag = "texture" if value["type"] in ("bitmap", "checkerboard") else "bsdf"
    element = ET.Element(tag, type=value["type"])
    if ident:
        element.set("id", ident)
    if name:
        element.set("name", name)
    for key, item in value.items():
        if key == "type":
            continue
        if isinstance(item, dict) and item.get("type") == "rgb":
            ET.SubElement(element, "rgb", name=key, value=", ".join(f"{float(v):.9g}" for v in item["value"]))
        elif isinstance(item, dict):
            element.append(bsdf_element(item, key, save_bitmap=save_bitmap))
        elif isinstance(item, mi.Bitmap) and save_bitmap is not None:
            ET.SubElement(element, "string", name="filename", value=save_bitmap(item))
        elif key == "to_uv" and hasattr(item, "matrix"):
            matrix = np.array(item.matrix, dtype=np.float64).reshape(3, 3)
            if not np.allclose(matrix, np.eye(3)):
                transform = ET.SubElement(element, "transform", name=key)
                ET.SubElement(transform, "matrix", value=" ".join(f"{v:.9g}" for v in matrix.ravel()))
        elif isinstance(item, bool):
            ET.SubElement(element, "boolean", name=key, value="true" if item else "false")
        elif isinstance(item, (int, float)):
            ET.SubElement(element, "float", name=key, value=f"{float(item):.9g}")
        elif isinstance(item, str):
            ET.SubElement(element, "string", name=key, value=item)
        else:
            raise UserError(f"convert: cannot write the stand-in's {key!r} ({type(item).__name__}) as XML")
    return element


def mtl_text(conversions, source: str) -> str:
    """The MTL file (PBR extension: ``Kd`` base colour as authored, ``Pr`` perceptual roughness,
    ``Pm`` metallic, ``Ps`` sheen; Exocortex's "Extending Wavefront MTL for PBR", as Blender and
    tinyobjloader read it) of ``conversions``."""
    if conversions and all(c.kind == "phong" for c in conversions):
        lines = [f"# Phong stand-ins of {source}, written by phongvsphys convert --to phong"]
    else:
        lines = [f"# Physically based stand-ins of {source}, written by phongvsphys convert (MTL PBR extension)"]
    for conversion in conversions:
        if conversion.kind == "phong":  # --to phong: the classic statements (illum 2: Blinn, as the spec's)
            p = conversion.phong
            lines += ["", f"newmtl {conversion.id}", "Kd " + " ".join(f"{v:.6g}" for v in p["k_d"]),
                      "Ks " + " ".join(f"{v:.6g}" for v in p["k_s"]), f"Ns {p['n']:.6g}", "illum 2"]
            continue
        alpha = _alpha_of(conversion.bsdf)
        kd = conversion.phong["k_d"] or (0.8, 0.8, 0.8)
        ks = conversion.phong["k_s"] or (0.0, 0.0, 0.0)
        lines += ["", f"newmtl {conversion.id}", "Kd " + " ".join(f"{v:.6g}" for v in kd),
                  "Ks " + " ".join(f"{v:.6g}" for v in ks),
                  f"Pr {math.sqrt(alpha) if alpha is not None else 1.0:.6g}",
                  f"Pm {1.0 if conversion.kind == 'conductor' else 0.0:g}", "Ps 0"]
        if conversion.kind == "plastic":
            lines.append(f"Ni {conversion.bsdf['int_ior']:.6g}")
    return "\n".join(lines) + "\n"


def markdown(conversions) -> str:
    """The table per material (``conversion.md``)."""
    lines = []
    for conversion in conversions:
        lines += [f"### {conversion.id} ({conversion.kind})", "", conversion.sentence, ""]
        lines += [f"- {note}" for note in conversion.notes if note.startswith("the MTL's Ni")]
        lines += [""] if any(note.startswith("the MTL's Ni") for note in conversion.notes) else []
        if not conversion.candidates:
            continue
        lines += ["| rule | r | alpha | BRDF error (relative) | probe CIEDE2000 |", "|---|---|---|---|---|"]
        for c in sorted(conversion.candidates, key=lambda c: c.brdf_error):
            mark = " (chosen)" if c.name == conversion.chosen else ("" if c.resolved else " (narrower than the grid)")
            lines.append(f"| {c.label}{mark} | {c.roughness:.3f} | {c.alpha:.4f} | {c.brdf_error:.3f} | "
                         f"{c.probe_ciede2000:.2f} |")
        lines.append("")
    return "\n".join(lines)


def as_json(conversions) -> dict:
    """``conversion.json``: every figure of :func:`markdown`."""
    return {"materials": [{"id": c.id, "phong": c.phong, "kind": c.kind, "chosen": c.chosen, "sentence": c.sentence,
                           "stand_in": c.bsdf, "notes": c.notes,
                           "candidates": [vars(candidate) for candidate in c.candidates]} for c in conversions]}


def physical_scene(phong_xml: Path, conversions) -> str:
    """The text of ``phong_xml`` (the source scene) with each converted ``<bsdf id=...>`` replaced by its stand-in
    (a textured stand-in's image written under ``textures/`` beside it)."""
    def save_bitmap(bitmap, counter=[0]):
        counter[0] += 1
        (phong_xml.parent / "textures").mkdir(exist_ok=True)
        name = f"textures/stand_in_{counter[0]}.exr"
        bitmap.write(str(phong_xml.parent / name))
        return name

    root = ET.parse(phong_xml, parser=ET.XMLParser(target=ET.TreeBuilder(insert_comments=True))).getroot()
    by_id = {c.id: c for c in conversions}
    for parent in list(root.iter()):
        for position, child in enumerate(list(parent)):
            if child.tag == "bsdf" and child.get("id") in by_id:
                replacement = bsdf_element(by_id[child.get("id")].bsdf, ident=child.get("id"), save_bitmap=save_bitmap)
                replacement.tail = child.tail
                parent.remove(child)
                parent.insert(position, replacement)
    ET.indent(root, "    ")
    return ET.tostring(root, encoding="unicode") + "\n"


def write_outputs(out: Path, conversions, source: str) -> None:
    """Write ``materials.mtl``, ``conversion.md`` and ``conversion.json`` of ``conversions`` into ``out``."""
    (out / "materials.mtl").write_text(mtl_text(conversions, source), encoding="utf-8")
    (out / "conversion.md").write_text(markdown(conversions), encoding="utf-8")
    (out / "conversion.json").write_text(json.dumps(as_json(conversions), indent=1, allow_nan=False, default=str),
                                         encoding="utf-8")
