"""What other commands left under a report's folder, as sections of its page: the figures of
``phongvsphys analyze``, the table of ``phongvsphys fit --all`` and the atlas of each sweep.
A damaged one becomes a one-line note, never the report's failure.
"""

from __future__ import annotations

import json
from pathlib import Path

from .errors import exception_line as _one_line
from .output import relative_link
from .strict_json import UNDEFINED


def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _fmt_rgb(values) -> str:
    return "/".join(f"{float(v):.3g}" for v in values)


#: Columns of the page's fit table -> their keys in ``fit_table.json`` (numbers or null).
_FIT_COLUMNS = {"n_fit": "fitted_exponent", "n_analytic": "analytic_exponent", "n_free": "unconstrained_exponent",
                "err_fit": "fit_relative_error", "err_analytic": "analytic_relative_error"}


#: Figures of the image-space fit that the page shows.
_IMAGE_FIT_FIGURES = ("relative_rmse", "brdf_fit_relative_rmse", "noise_floor_relative_rmse", "flip", "brdf_fit_flip")


#: What each figure of ``analyze`` and ``fit --all`` shows and how to read it (file stem ->
#: caption), the page's caption and alt text. A figure not named here gets a plain one.
FIGURE_CAPTIONS = {
    "albedo": "Directional albedo: the fraction of light reflected against the angle of incidence, per BSDF "
              "(band: Monte Carlo estimate +-2 standard errors; dashed: quadrature). Above the dotted line at 1 "
              "the BSDF creates energy; well below it, it loses energy a real material would reflect.",
    "lobes_linear": "In-plane lobes, linear scale: the BSDF value f over the outgoing angle, one half-disc per "
                    "incidence angle (dashed: the incoming direction). Where a curve's peak sits and how wide "
                    "it is shows the highlight's position and size.",
    "lobes_linear_cos": "In-plane lobes times cos(theta_o), linear scale: the light actually reflected towards "
                        "each outgoing angle (f cos); compare the areas to compare energies.",
    "lobes_log": "In-plane lobes, log scale (four decades below each panel's peak): the shape of the tails, "
                 "which the linear plots hide, e.g. the Phong lobe's cut-off at the horizon.",
    "lobes_log_cos": "In-plane lobes times cos(theta_o), log scale: the tails of the reflected light.",
    "reciprocity": "Reciprocity error |f(wi, wo) - f(wo, wi)| relative to their mean over the outgoing "
                   "hemisphere (radius theta_o, angle phi_o), per BSDF (columns) and incidence angle (rows), "
                   "one colour scale: black is reciprocal, as physics (Helmholtz) requires.",
    "image_slice": "The (theta_h, theta_d) image slice of each BSDF (log10 f, Burley 2012 / BRDF Explorer): the "
                   "highlight is the band at small theta_h, Fresnel the rise towards theta_d = 90 deg.",
    "lit_sphere": "Lit spheres, one column per BSDF: top, under a directional light (each exposed so that its "
                  "99th percentile is white); bottom, under a constant white environment, where a sphere brighter "
                  "than the background's white creates energy and a darker one loses it.",
    "intensity_curves": "The lecture's intensity curves: left, the specular term (cos phi)^n for several "
                        "exponents n; right, the energy-normalised lobe (n+2)/(2 pi) (cos phi)^n, whose peak grows "
                        "with n where the lecture's stays at 1.",
    "errors": "Relative residual of Phong fitted to each physically based target (top: Blinn lobe, bottom: "
              "Phong lobe), for the fit and for the analytic exponent mapping: lower is a closer Phong.",
    "exponent_vs_alpha": "The fitted Phong exponent against microfacet roughness alpha for rough perfect conductors "
                         "(dots) and the analytic mappings (dashed): where they agree the mapping is enough.",
    "loss_curves": "The fit's loss against Adam iterations for each rough conductor target (best start): a flat "
                   "end means converged.",
    "residual_maps_blinn": "Where the Blinn-lobe fit's residual lies, per (theta_h, theta_d) bin: bright bins are "
                           "what no Phong lobe reproduces (often grazing angles, i.e. Fresnel).",
    "residual_maps_phong": "Where the Phong-lobe fit's residual lies, per (theta_h, theta_d) bin.",
    "image_fit": "The image-space fit by differentiable rendering: the physically based render, Phong with the "
                 "image-fitted parameters, Phong with the BRDF-space fit's parameters, one shared exposure.",
    "image_fit_loss": "The image-space fit's loss against iterations.",
}


def figure_entry(folder: str, png: Path) -> dict:
    """A figure of ``folder`` (``analyze`` or ``fit``) for the page: links to its PNG and SVG
    (when written) and its caption (:data:`FIGURE_CAPTIONS`)."""
    svg = png.with_suffix(".svg")
    caption = FIGURE_CAPTIONS.get(png.stem, f"{png.stem.replace('_', ' ')} (written by phongvsphys {folder})")
    return {"png": relative_link(folder, png.name), "svg": relative_link(folder, svg.name) if svg.is_file() else None,
            "caption": caption}


def _read_fit_table(table: Path) -> tuple[dict | None, str | None]:
    """The contents of ``fit/fit_table.json`` if it has the shape ``fit --all`` writes, else
    ``(None, why)``: a damaged table is left out with a note, never a crash."""
    try:
        data = json.loads(table.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        return None, f"not readable JSON ({type(exc).__name__})"
    if not isinstance(data, dict):
        return None, f"a JSON {type(data).__name__}, not an object"
    rows = data.get("rows", [])
    if not isinstance(rows, list) or not all(isinstance(r, dict) for r in rows):
        return None, "'rows' is not a list of objects"
    for i, row in enumerate(rows):
        for key in _FIT_COLUMNS.values():
            if not (row.get(key) is None or _is_number(row[key])):
                return None, f"row {i}: {key!r} is not a number"
        for key in ("fitted_diffuse", "fitted_specular"):
            if not isinstance(row.get(key, []), list) or not all(_is_number(v) for v in row.get(key, [])):
                return None, f"row {i}: {key!r} is not a list of numbers"
    if not (data.get("seconds") is None or _is_number(data["seconds"])):
        return None, "'seconds' is not a number"
    image_fit = data.get("image_fit")
    if image_fit is not None and not (isinstance(image_fit, dict) and all(
            image_fit.get(k) is None or _is_number(image_fit[k]) for k in _IMAGE_FIT_FIGURES)):
        return None, "'image_fit' is not an object of numbers"
    return data, None


def _atlas_section(out_dir: Path, notes: list) -> list:
    """The sweeps found under the report's folder (``phongvsphys sweep``), with their atlas
    (:func:`phongvsphys.sweep.atlas_section`); a sweep that cannot be read is a note."""
    from .sweep import atlas_section

    try:
        return atlas_section(out_dir, notes)  # a damaged sweep: a note of its own, the others shown
    except (ValueError, OSError) as exc:
        notes.append(f"the sweeps in this report's folder could not be read: {_one_line(exc)}")  # no machine path
        return []


def _brdf_sections(out_dir: Path) -> dict:
    """Figures of ``phongvsphys analyze`` and the table of ``phongvsphys fit --all``, if present.

    Both commands write under the same output folder (``analyze/``, ``fit/``); the page
    shows what they left there, so ``make report`` runs them first. A damaged table is
    treated as absent, with a one-line note in ``notes``.
    """
    sections = {"analysis_figures": [], "fit_figures": [], "fit_rows": [], "image_fit": None, "fit_seconds": None,
                "notes": []}
    analyze, fit = out_dir / "analyze", out_dir / "fit"
    if analyze.is_dir():
        sections["analysis_figures"] = [figure_entry("analyze", p) for p in sorted(analyze.glob("*.png"))]
    if fit.is_dir():
        sections["fit_figures"] = [figure_entry("fit", p) for p in sorted(fit.glob("*.png"))]
        table = fit / "fit_table.json"
        data, damage = _read_fit_table(table) if table.is_file() else ({}, None)
        if damage:
            sections["notes"].append(f"fit/fit_table.json is damaged ({damage}); the fit table is left out")
            data = {}
        for row in data.get("rows", []):
            why = row.get(UNDEFINED) if isinstance(row.get(UNDEFINED), dict) else {}
            sections["fit_rows"].append({
                "target": str(row.get("target", "")), "lobe": str(row.get("lobe", "")),
                "kd": _fmt_rgb(row.get("fitted_diffuse", [])), "ks": _fmt_rgb(row.get("fitted_specular", [])),
                **{column: row.get(key) for column, key in _FIT_COLUMNS.items()},
                UNDEFINED: {column: str(why[key]) for column, key in _FIT_COLUMNS.items() if key in why}})
        image_fit = data.get("image_fit")
        if isinstance(image_fit, dict):
            sections["image_fit"] = {k: image_fit.get(k) for k in _IMAGE_FIT_FIGURES}
            sections["image_fit"]["target"] = str(image_fit.get("target", ""))
        sections["fit_seconds"] = data.get("seconds")
    return sections


def _rounded(value: float, digits: int = 4) -> str:
    """``value`` to ``digits`` significant digits; below 1e-6 of one it is 0 (float32 round-off,
    not a figure: a residual of -8.8e-09 reads as a defect)."""
    return "0" if abs(value) < 1e-6 else f"{value:.{digits}g}"


def stand_in_xml(bsdf_id: str, plugin: dict | str) -> str:
    """The stand-in ``plugin`` (a ``load_dict`` dictionary) as the Mitsuba XML element a scene
    would hold, ``<bsdf type=... id="bsdf_id">``: written by ``mitsuba.parser`` (as every XML
    the project writes), its numbers rounded to 4 significant digits. A string (``"scene:ID"``,
    the scene's own BSDF) is returned as it is."""
    import xml.etree.ElementTree as ET

    import mitsuba as mi

    if not isinstance(plugin, dict):
        return str(plugin)
    try:
        state = mi.parser.parse_dict(mi.parser.ParserConfig(mi.variant()), {"type": "scene", "stand_in": plugin})
        element = ET.fromstring(mi.parser.write_string(state)).find("bsdf")
        element.attrib.pop("name", None)
    except RuntimeError:
        # Mitsuba 3.9's write_string cannot write a Python plugin's node (a physical material's
        # ``phong`` stand-in): the same element, written from the dictionary.
        element = _element_of("bsdf", plugin)
    element.set("id", bsdf_id)
    for node in element.iter():
        if node.tag in ("float", "rgb", "point", "vector", "spectrum") and node.get("value"):
            try:
                node.set("value", " ".join(_rounded(float(v)) for v in node.get("value").replace(",", " ").split()))
            except ValueError:
                pass  # a spectrum file name or "wavelength:value" pairs: as written
    ET.indent(element, space="  ")
    return ET.tostring(element, encoding="unicode")


def _element_of(tag: str, plugin: dict, name: str | None = None):
    """The Mitsuba XML element of a ``load_dict`` dictionary ``plugin`` (``tag``: ``bsdf``,
    ``texture``, ...; ``name``: its property name inside its parent): numbers as ``float`` /
    ``integer``, booleans, strings, ``{"type": "rgb", "value": ...}`` and 3-lists as ``rgb``,
    nested plugins as ``texture`` children."""
    import xml.etree.ElementTree as ET

    element = ET.Element(tag, {"type": str(plugin["type"]), **({"name": name} if name else {})})
    for key, value in plugin.items():
        if key == "type":
            continue
        if isinstance(value, dict) and value.get("type") in ("rgb", "spectrum") and "value" in value:
            values = value["value"] if isinstance(value["value"], (list, tuple)) else [value["value"]]
            ET.SubElement(element, value["type"], name=key, value=" ".join(str(float(v)) for v in values))
        elif isinstance(value, dict) and "type" in value:
            element.append(_element_of("texture", value, key))
        elif isinstance(value, bool):
            ET.SubElement(element, "boolean", name=key, value=str(value).lower())
        elif isinstance(value, int):
            ET.SubElement(element, "integer", name=key, value=str(value))
        elif isinstance(value, float):
            ET.SubElement(element, "float", name=key, value=str(value))
        elif isinstance(value, (list, tuple)):
            ET.SubElement(element, "rgb", name=key, value=" ".join(str(float(v)) for v in value))
        else:
            ET.SubElement(element, "string", name=key, value=str(value))
    return element


def describe_residual(residual, prefix: str = "") -> str:
    """A stand-in's residual (nested dicts of numbers or RGB lists) in one line, rounded:
    ``albedo total 0/0/0, ...``."""
    if isinstance(residual, dict):
        return "; ".join(describe_residual(v, f"{prefix}{k} ") for k, v in residual.items())
    if isinstance(residual, (list, tuple)):
        return prefix + "/".join(_rounded(float(v), 3) for v in residual)
    return prefix + (_rounded(float(residual), 3) if _is_number(residual) else str(residual))
