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
        notes.append(f"the sweeps under {out_dir} could not be read: {_one_line(exc)}")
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
        sections["analysis_figures"] = [relative_link("analyze", p.name) for p in sorted(analyze.glob("*.png"))]
    if fit.is_dir():
        sections["fit_figures"] = [relative_link("fit", p.name) for p in sorted(fit.glob("*.png"))]
        table = fit / "fit_table.json"
        data, damage = _read_fit_table(table) if table.is_file() else ({}, None)
        if damage:
            sections["notes"].append(f"{table} is damaged ({damage}); the fit table is left out")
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
