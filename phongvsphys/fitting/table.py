"""A fit as the rest of the package reads it: a row of the fit table (its Markdown and XML
forms) and a cache entry (written by :func:`to_cache_entry`, read back by
:func:`from_cache_entry`, which raises for an entry of another layout: the cache's miss).
"""

from __future__ import annotations

import re
import textwrap

# What reads a fit (drjit, mitsuba, NumPy) is imported where it is used: the CLI imports this
# module to register ``fit``, and ``phongvsphys -h`` must not pay for them.


def _rgb(values) -> str:
    return "/".join(f"{v:.3g}" for v in values)


def markdown_table(rows: list[dict], seconds: float, image_fit: dict | None) -> str:
    """The fit table as Markdown (one line per target and lobe), with notes."""
    lines = ["# Phong fitted to physically based BSDFs", "",
             "Metric: Ngan et al. 2005 cosine-weighted L2 over both hemispheres, polar angles <= 80 deg; "
             "'rel.' = E(fit, target) / E(0, target). k_d, k_s in [0, 1] per channel (the plugin's domain); "
             "'n free' is the exponent when k may exceed 1 (k_s of that fit in brackets). "
             "Residual shares: specular peak at theta_d <= 60 deg / specular peak at theta_d > 60 deg / "
             "grazing off the peak (view or light > 60 deg) / off-specular. "
             "'k_d + k_s <= 1' is the energy-conserving fit (per channel; max(k_d + k_s) of the fit in its own column). "
             "Which one the stand-ins use: neither; the Phong stand-in of a physical material in the report "
             "(mapping.phong_stand_in) is the analytic mapping ('n analytic', 'rel. err analytic').", "",
             "| target | lobe | k_d | k_s | n fit | max k_d+k_s | n analytic | fit/analytic | n free (k_s) | "
             "k_d + k_s <= 1: k_d, k_s, n | rel. err fit | rel. err k_d + k_s <= 1 | "
             "rel. err analytic | rel. err free | residual spec/spec-grazing/grazing/off | Phong below target |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        ana = r.get("analytic_exponent")
        reg = r["residual_regions"]
        free = r.get("unconstrained_exponent")
        energy = r.get("energy_exponent")
        peak = max(d + s for d, s in zip(r["fitted_diffuse"], r["fitted_specular"]))
        lines.append(
            f"| {r['target']} | {r['lobe']} | {_rgb(r['fitted_diffuse'])} | {_rgb(r['fitted_specular'])} | "
            f"{r['fitted_exponent']:.4g} | {peak:.3g} | {ana:.4g} | {r['exponent_ratio_fit_to_analytic']:.3f} | "
            if ana is not None else
            f"| {r['target']} | {r['lobe']} | {_rgb(r['fitted_diffuse'])} | {_rgb(r['fitted_specular'])} | "
            f"{r['fitted_exponent']:.4g} | {peak:.3g} | - | - | ")
        lines[-1] += (f"{free:.4g} ({_rgb(r['unconstrained_specular'])}) | " if free is not None else "- | ")
        lines[-1] += (f"{_rgb(r['energy_diffuse'])}, {_rgb(r['energy_specular'])}, {energy:.4g} | "
                      if energy is not None else "- | ")
        lines[-1] += (f"{r['fit_relative_error']:.4f} | "
                      + (f"{r['energy_relative_error']:.4f} | " if energy is not None else "- | ")
                      + (f"{r['analytic_relative_error']:.4f} | " if ana is not None else "- | ")
                      + (f"{r['unconstrained_relative_error']:.4f} | " if free is not None else "- | ")
                      + f"{100 * reg['specular']:.0f}% / {100 * reg['specular_grazing']:.0f}% / {100 * reg['grazing']:.0f}% / "
                      f"{100 * reg['off_specular']:.0f}% | "
                      f"{100 * r['residual_underestimated']:.0f}% |")
    if image_fit:
        p, b = image_fit["params"], image_fit.get("brdf_fit_params")
        lines += ["", "## Image-space fit (differentiable rendering, prb)", "",
                  f"Target `{image_fit['target']}`, lobe {p['lobe']}, {image_fit['settings']}.", "",
                  "| parameters | k_d | k_s | n | relative RMSE | mean FLIP |", "|---|---|---|---|---|---|",
                  f"| image-space fit | {_rgb(p['diffuse'])} | {_rgb(p['specular'])} | {p['exponent']:.4g} | "
                  f"{image_fit['relative_rmse']:.4f} | {image_fit['flip']:.4f} |"]
        if b:
            lines.append(f"| BRDF-space fit | {_rgb(b['diffuse'])} | {_rgb(b['specular'])} | {b['exponent']:.4g} | "
                         f"{image_fit['brdf_fit_relative_rmse']:.4f} | {image_fit['brdf_fit_flip']:.4f} |")
        lines.append(f"| (MC noise floor: two renders of the target) | | | | "
                     f"{image_fit['noise_floor_relative_rmse']:.4f} | |")
    lines += ["", f"Run time: {seconds:.1f} s."]
    return "\n".join(lines) + "\n"


def table_row(spec, lobe: str, method: str, fit, analytic, free, energy, residual) -> dict:
    """A row of the fit table (JSON-ready): the target ``spec`` (a
    :class:`~phongvsphys.bsdf_spec.BSDFSpec`), ``lobe``, the fit ``method``; the fits (``fit``,
    and ``free`` with k up to 100, ``energy`` with ``k_d + k_s <= 1``, either ``None``) as
    :class:`~phongvsphys.fitting.PhongFit`; ``analytic`` the mapping's
    :class:`~phongvsphys.fitting.AnalyticComparison`, or the ``ValueError`` saying it has none;
    ``residual`` the fit's :class:`~phongvsphys.fitting.ResidualMap`."""
    row = {"target": spec.label, "spec": spec.text, "type": spec.plugin_type,
           "distribution": spec.params.get("distribution", "beckmann") if spec.plugin_type.startswith("rough") else None,
           "alpha": spec.params.get("alpha"), "material": spec.params.get("material", "none")
           if spec.plugin_type == "roughconductor" else None,
           "lobe": lobe, "fitted_diffuse": list(fit.params.diffuse), "fitted_specular": list(fit.params.specular),
           "fitted_exponent": fit.params.exponent, "fit_error": fit.error,
           "fit_relative_error": fit.relative_error, "fit_conserves_energy": fit.params.conserves_energy,
           "fit_starts": fit.starts, "fit_seconds": fit.seconds, "fit_method": method, "xml": fit.params.to_xml()}
    if not isinstance(analytic, ValueError):
        row.update({"analytic_exponent": analytic.params.exponent, "analytic_lobe": analytic.params.lobe,
                    "analytic_diffuse": list(analytic.params.diffuse),
                    "analytic_specular": list(analytic.params.specular),
                    "analytic_relative_error": analytic.relative_error,
                    "exponent_ratio_fit_to_analytic": fit.params.exponent / max(analytic.params.exponent, 1e-9)})
    else:  # a BSDF the mapping does not know
        row.update({"analytic_exponent": None, "analytic_relative_error": None, "analytic_note": str(analytic)})
    if free is not None:
        row.update({"unconstrained_exponent": free.params.exponent,
                    "unconstrained_specular": list(free.params.specular),
                    "unconstrained_diffuse": list(free.params.diffuse),
                    "unconstrained_relative_error": free.relative_error})
    if energy is not None:  # k_d + k_s <= 1 per channel
        row.update({"energy_exponent": energy.params.exponent, "energy_diffuse": list(energy.params.diffuse),
                    "energy_specular": list(energy.params.specular), "energy_relative_error": energy.relative_error,
                    "energy_xml": energy.params.to_xml()})
    row.update({"residual_regions": residual.regions, "residual_underestimated": residual.underestimated,
                "residual_peak_half_width_deg": residual.peak_half_width_deg})
    return row


def xml_id(text: str) -> str:
    """An XML ``id`` made from ``text``: letters, digits and ``_`` only, not starting with a digit."""
    ident = re.sub(r"[^A-Za-z0-9_]+", "_", text).strip("_")[:60] or "fitted"
    return ident if not ident[0].isdigit() else "bsdf_" + ident


def _row_params(row: dict):
    """The fitted :class:`~phongvsphys.fitting.PhongParams` of a table ``row``."""
    from .params import PhongParams

    return PhongParams(tuple(row["fitted_diffuse"]), tuple(row["fitted_specular"]), row["fitted_exponent"],
                               row["lobe"])


def fit_xml(rows: list[dict], target: str, bsdf_id: str) -> str:
    """The file of ``fit --xml``: one fitted BSDF as ``<bsdf type="phong" id=.. version=..>``, or,
    for several lobes, a ``<scene>`` holding one per lobe (ids ``ID_blinn``, ``ID_phong``); both load
    with ``mi.load_file`` and can be ``<include>``d in a scene. Parameters: ``rows`` of
    :func:`fit_one`; ``target`` the TARGET argument (named in the comment); ``bsdf_id`` the id."""
    from ..scene_xml import SCENE_VERSION, xml_comment

    notes = [xml_comment(f"phongvsphys fit {target}, {r['lobe']} lobe, relative error {r['fit_relative_error']:.4f}")
             for r in rows]
    if len(rows) == 1:
        return notes[0] + "\n" + _row_params(rows[0]).to_xml(bsdf_id, version=SCENE_VERSION)
    body = "".join(note + "\n" + _row_params(r).to_xml(f"{bsdf_id}_{r['lobe']}") for note, r in zip(notes, rows))
    return f'<scene version="{SCENE_VERSION}">\n' + textwrap.indent(body, "    ") + "</scene>\n"


def _to_cache(result: dict) -> tuple[dict, dict]:
    """``fit_one``'s result as a cache entry ``(meta, arrays)``."""
    residual = result["residual"]
    meta = {"row": result["row"], "fit": result["fit"].as_dict(),
            "residual": {"regions": residual.regions, "underestimated": residual.underestimated,
                         "peak_half_width_deg": residual.peak_half_width_deg}}
    arrays = {"loss_history": result["fit"].loss_history, "share": residual.share,
              "theta_h_edges": residual.theta_h_edges, "theta_d_edges": residual.theta_d_edges}
    return meta, arrays


def _from_cache(meta: dict, arrays: dict) -> dict:
    """The inverse of :func:`_to_cache` (without the target BSDF). Raises ``KeyError`` /
    ``TypeError`` / ``ValueError`` for an entry of another layout (the cache's miss)."""
    import numpy as np

    from .brdf_fit import PhongFit
    from .params import PhongParams
    from .residual import ResidualMap

    f, row = meta["fit"], meta["row"]
    if not isinstance(row, dict) or "lobe" not in row:
        raise ValueError("not a table row")
    colour = lambda values: tuple(float(c) for c in values)  # noqa: E731
    params = PhongParams(colour(f["diffuse"]), colour(f["specular"]), float(f["exponent"]), str(f["lobe"]))
    fit = PhongFit(params, float(f["error"]), float(f["relative_error"]), float(f["reference_norm"]),
                           np.asarray(arrays["loss_history"], dtype=float), _starts(f["starts"]), float(f["seconds"]))
    residual = ResidualMap(arrays["theta_h_edges"], arrays["theta_d_edges"], arrays["share"],
                                   meta["residual"]["regions"], meta["residual"]["underestimated"],
                                   meta["residual"]["peak_half_width_deg"])
    return {"row": row, "fit": fit, "residual": residual}


def _starts(starts) -> list:
    """The per-start records of a cached fit (:attr:`~phongvsphys.fitting.PhongFit.starts`)."""
    if not isinstance(starts, list) or not all(isinstance(s, dict) for s in starts):
        raise TypeError("starts must be a list of records")
    return starts


def _image_fit_from_cache(summary: dict, images: dict) -> tuple[dict, dict]:
    """A cached image fit, checked to hold what :func:`run_image_fit` reads (else a miss)."""
    import numpy as np

    for name in ("reference", "fitted", "brdf_fit", "loss_history"):
        if not isinstance(images[name], np.ndarray):
            raise TypeError(name)
    for name in ("relative_rmse", "brdf_fit_relative_rmse", "noise_floor_relative_rmse", "seconds"):
        float(summary[name])
    for name in ("diffuse", "specular", "exponent"):
        summary["params"][name]
    return summary, images
