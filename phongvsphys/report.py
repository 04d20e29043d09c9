"""The report: the error budget of every scene (:func:`phongvsphys.budget`) on one HTML page.

:func:`build_report` computes the budget of each scene and writes, under the output folder::

    index.html              the page (Jinja2, autoescaped; plain HTML/CSS/JS, opens from disk)
    report.css, report.js   its style and its comparison / exposure controls (no network)
    report.json             every figure of the page, machine readable (schema: report.schema.json)
    report.schema.json      the JSON Schema of report.json
    SCENE/STEP.exr          each step's linear radiance (mi.Bitmap), for download
    SCENE/STEP@EV.png       sRGB previews at exposure EV stops around the exposure match
    SCENE/STEP.delta.png    false-colour CIEDE2000 map of what the step changes (vs the previous step)
    SCENE/budget.svg        the chain as a bar chart with the noise floor (matplotlib)
    .phongvsphys-manifest.json  what the report wrote (a rerun replaces exactly that)

Previews are exposure-matched: the lecture's equation has no physical scale (its render is
tens of times brighter than the reference), so each step's PNG is scaled by the exposure
(:func:`phongvsphys.metrics.exposure_scale` over the object pixels) that best matches the
reference, and the page says by how much. The EXR files are the unscaled renders.

A scene that fails (bad file, a BSDF with no stand-in, ...) is shown on the page with its
one-line error and the others still render (``strict=False``); ``strict=True`` stops at the
first. The folder is built beside ``out_dir`` and swapped in whole at the end
(:func:`phongvsphys.output.staged_folder`), so an interrupted run leaves the previous report
as it was; ``analyze/`` and ``fit/`` of the other commands are kept and shown. Links are
relative and percent-encoded (:func:`phongvsphys.output.relative_link`); report.json is
strict JSON, with ``null`` and a reason where a figure is undefined.
"""

from __future__ import annotations

import json
import math
import os
import re
import shutil
import subprocess
import time
from importlib import resources
from pathlib import Path

import numpy as np

from . import metrics
from .errors import WriteError
from .output import (UNDEFINED, check_output_folder, dumps_strict, foreign_entries, relative_link, staged_folder,
                     strict_json, write_error)

#: Film long side and samples per pixel of ``phongvsphys report`` by default, and of ``--quick``.
DEFAULT_SIZE, DEFAULT_SPP = 64, 16
QUICK_SIZE, QUICK_SPP = 32, 4
#: The page shows each render at least this many CSS pixels on its long side (integer upscale,
#: ``image-rendering: pixelated``, so a pixel stays a pixel).
DISPLAY_LONG_SIDE = 288
#: Exposures of the PNG previews, in stops around the exposure match.
EXPOSURE_STOPS = (-2, -1, 0, 1, 2)
#: report.json's format; bump when a key changes meaning (report.schema.json describes it).
SCHEMA_ID = "phongvsphys-report/1"
#: Files of the page shipped with the package and copied into the report folder.
STATIC_FILES = ("report.css", "report.js", "report.schema.json")
#: Where ``analyze`` and ``fit --all`` write under a report folder (``make report``), shown by the page.
OTHER_COMMANDS_FOLDERS = ("analyze", "fit")

#: Why a figure of the report can be ``None`` (undefined), said on the page and in report.json.
UNDEFINED_REASONS = {
    "relative_error": "undefined: the reference image has no lit pixels",
    "relative_error_matched": "undefined: the reference image has no lit pixels",
    "mean_ratio": "undefined: the reference image is black",
    "exposure_scale": "undefined: no object pixel is lit in both images",
    "flip_matched": "undefined: no exposure match (no object pixel lit in both images)",
    "ciede2000_matched": "undefined: no exposure match (no object pixel lit in both images)",
    "flip": "undefined: not computed (or no object pixels)",
    "ciede2000": "undefined: no object pixels",
}
#: Why a figure can be NaN: a ratio of two sums that both overflowed float32 (inf / inf).
NAN_REASONS = {"mean_ratio": "undefined: both sums over the objects are infinite (overflow beyond the "
                             "floating-point range)"}


# --------------------------------------------------------------------------------------
# Inputs and the run's facts
# --------------------------------------------------------------------------------------

def default_scenes() -> list[str]:
    """The scenes shipped in ``scenes/`` of the source tree (or the current folder's ``scenes/``)."""
    for base in (Path.cwd() / "scenes", Path(__file__).resolve().parents[1] / "scenes"):
        found = sorted(str(p) for p in base.glob("*.xml"))
        if found:
            return found
    return []


def scene_files(arguments) -> list[str]:
    """The scene files named by ``arguments`` (paths): a folder means its ``*.xml`` (sorted),
    anything else is kept as given (a missing file fails later, as that scene's error).
    No arguments: :func:`default_scenes`. Raises ``ValueError`` when that leaves no scene."""
    if not arguments:
        found = default_scenes()
        if not found:
            raise ValueError("no scenes given and no scenes/*.xml found")
        return found
    paths = []
    for argument in map(str, arguments):
        if os.path.isdir(argument):
            inside = sorted(str(p) for p in Path(argument).glob("*.xml") if p.is_file())
            if not inside:
                raise ValueError(f"folder {argument} holds no *.xml scene")
            paths.extend(inside)
        else:
            paths.append(argument)
    return paths


def git_commit(folder: Path | None = None, timeout: float = 5.0) -> str | None:
    """The commit of the git checkout holding ``folder`` (default: this package), or ``None``
    when it is not in one, git is missing or slow: never raises."""
    folder = folder or Path(__file__).resolve().parent
    try:
        proc = subprocess.run(["git", "rev-parse", "HEAD"], cwd=folder, capture_output=True, text=True,
                              timeout=timeout, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    commit = proc.stdout.strip()
    return commit if proc.returncode == 0 and len(commit) == 40 else None


def run_facts(seed: int) -> dict:
    """What produced the report: versions of phongvsphys, Mitsuba and Dr.Jit, the variant, the
    git commit (``None`` outside a checkout) and the ``seed``."""
    import drjit as dr
    import mitsuba as mi

    from . import __version__

    return {"phongvsphys": __version__, "mitsuba": mi.__version__, "drjit": dr.__version__,
            "variant": mi.variant(), "commit": git_commit(), "seed": int(seed)}


# --------------------------------------------------------------------------------------
# Images and the chart
# --------------------------------------------------------------------------------------

def _write_png(path: Path, image: np.ndarray) -> None:
    import mitsuba as mi

    # Synchronously: the folder is swapped in right after, every file must be complete.
    mi.util.write_bitmap(str(path), np.ascontiguousarray(image), write_async=False)


#: CIEDE2000 at which the delta maps saturate (white): far beyond just noticeable (1).
DELTA_MAP_MAX = 20.0


def _delta_map(previous: np.ndarray, current: np.ndarray, scale) -> np.ndarray:
    """CIEDE2000 map of ``current`` (times its exposure match ``scale``) against ``previous``,
    in magma false colour (0 black .. :data:`DELTA_MAP_MAX` white) as 8-bit RGB: where a step
    changes shape or colour, not brightness. In the chart's metric; a FLIP map cost 3x more."""
    from matplotlib import colormaps

    delta_map, _ = metrics.ciede2000(previous, current * (scale if scale is not None else 1.0))
    rgb = colormaps["magma"](np.clip(delta_map / DELTA_MAP_MAX, 0.0, 1.0))[..., :3]
    return (rgb * 255.0 + 0.5).astype(np.uint8)


def _write_images(folder: Path, name: str, result) -> list[dict]:
    """Every step's EXR, its PNG previews and delta map; one entry per step for the page."""
    import mitsuba as mi

    reference = result.steps[-1].image
    entries, previous = [], None
    for step, record in zip(result.steps, [None] + list(result.chain)):
        exr = f"{step.name}.exr"
        mi.Bitmap(np.ascontiguousarray(step.image, dtype=np.float32), mi.Bitmap.PixelFormat.RGB).write(
            str(folder / exr))
        scale = metrics.exposure_scale(reference, step.image, result.masks.objects)
        shown = step.image * (scale if scale is not None else 1.0)
        previews = {}
        for stop in EXPOSURE_STOPS:
            png = f"{step.name}@{stop:+d}.png"
            _write_png(folder / png, shown * 2.0 ** stop)
            previews[str(stop)] = relative_link(name, png)
        entry = {"step": step.name, "changes": step.changes, "seconds": step.seconds,
                 "display_scale": scale, "exr": relative_link(name, exr), "png": previews, "delta": None}
        if record is not None:
            delta = f"{step.name}.delta.png"
            _write_png(folder / delta, _delta_map(previous, step.image, record["delta"].get("exposure_scale")))
            entry["delta"] = relative_link(name, delta)
        entries.append(entry)
        previous = step.image
    return entries


def _budget_chart(path: Path, result) -> None:
    """The chain as horizontal bars: each step's CIEDE2000 over the objects against the previous
    step, raw and exposure-matched, with the noise floor as a line (SVG)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = [c["step"] for c in result.chain]
    raw = [c["delta"]["ciede2000"] or 0.0 for c in result.chain]
    matched = [c["delta"].get("ciede2000_matched") or 0.0 for c in result.chain]
    y = np.arange(len(names))
    # Plain subplots_adjust, not constrained layout: the layout solver was most of the old
    # report's time (about 0.9 s a figure).
    fig = plt.figure(figsize=(5.6, 0.26 * len(names) + 0.9))
    ax = fig.add_axes((0.27, 0.75 / (0.26 * len(names) + 0.9), 0.70, 1 - 1.0 / (0.26 * len(names) + 0.9)))
    ax.barh(y - 0.2, raw, height=0.4, color="#4477aa", label="raw")
    ax.barh(y + 0.2, matched, height=0.4, color="#ee7733", label="exposure-matched")
    floor = result.noise_floor.get("ciede2000")
    if floor is not None:
        ax.axvline(floor, color="#cc3311", linestyle="--", linewidth=1.2, label=f"noise floor {floor:.2f}")
    ax.set_yticks(y, [n.replace("_", " ") for n in names], fontsize=8)
    ax.invert_yaxis()
    ax.tick_params(axis="x", labelsize=8)
    ax.set_xlabel("ΔE2000 vs the previous step (mean over object pixels)", fontsize=8)
    ax.legend(fontsize=7, loc="lower right", frameon=False)
    # Text as SVG text, not outlines: smaller files, and a third of the drawing time.
    with plt.rc_context({"svg.fonttype": "none"}):
        fig.savefig(path, format="svg")
    plt.close(fig)


def _display_size(width: int, height: int) -> tuple[int, int]:
    """CSS size of a render: an integer multiple of its pixels, at least
    :data:`DISPLAY_LONG_SIDE` on the long side, aspect ratio kept."""
    factor = max(1, math.ceil(DISPLAY_LONG_SIDE / max(width, height)))
    return width * factor, height * factor


# --------------------------------------------------------------------------------------
# Figures for the page
# --------------------------------------------------------------------------------------

def _is_number(value) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _explain_undefined(obj):
    """``obj`` (a budget's ``as_dict()``) with a reason beside each figure that is ``None``:
    every dict holding one of :data:`UNDEFINED_REASONS`' keys as ``None`` gets an
    ``"undefined": {key: reason}`` map (NaNs get theirs from :func:`strict_json`)."""
    if isinstance(obj, list):
        return [_explain_undefined(v) for v in obj]
    if not isinstance(obj, dict):
        return obj
    clean = {k: _explain_undefined(v) for k, v in obj.items()}
    why = {k: UNDEFINED_REASONS[k] for k, v in obj.items() if v is None and k in UNDEFINED_REASONS}
    if why:
        clean[UNDEFINED] = {**why, **clean.get(UNDEFINED, {})}
    return clean


def _figure(values: dict, key: str, fmt: str) -> str:
    """``values[key]`` formatted with ``fmt`` for the page, or why it is missing
    (``values``' ``undefined`` map, see :func:`_explain_undefined` and
    :func:`phongvsphys.output.strict_json`)."""
    value = values.get(key) if isinstance(values, dict) else None
    if _is_number(value):
        return fmt % value
    return (values.get(UNDEFINED, {}) if isinstance(values, dict) else {}).get(key, "n/a")


def _describe_parameters(value) -> str:
    """A stand-in (a ``load_dict`` dictionary, or the ``"scene:ID"`` it names) in one line:
    ``roughplastic: alpha=0.218, diffuse_reflectance=0.6/0.1/0.1, ...``."""
    if not isinstance(value, dict):
        return str(value)

    def show(v):
        if isinstance(v, dict) and "value" in v:
            v = v["value"]
        if isinstance(v, (list, tuple)):
            return "/".join(f"{float(x):.3g}" for x in v)
        return f"{v:.3g}" if _is_number(v) else str(v)

    parameters = ", ".join(f"{k}={show(v)}" for k, v in value.items() if k != "type")
    return f"{value['type']}: {parameters}" if "type" in value else parameters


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


# --------------------------------------------------------------------------------------
# The report
# --------------------------------------------------------------------------------------

def _printable(path: str) -> str:
    """``path`` as text the page can hold: a name that is not UTF-8 (``os.fsdecode``'s
    surrogate escapes) with each such byte as ``\\udcXX``, as ``repr`` writes it."""
    return path.encode("utf-8", "backslashreplace").decode("utf-8")


def _scene_name(path: str, taken: set) -> str:
    """A folder name for ``path``'s outputs that no other scene (or page file) has taken."""
    base = _printable(Path(path).stem) or "scene"
    name, k = base, 2
    while name in taken:
        name, k = f"{base}-{k}", k + 1
    taken.add(name)
    return name


def _one_line(exc: BaseException) -> str:
    """``exc``'s message on one line (:func:`phongvsphys.errors.one_line`). Mitsuba flattens the
    traceback of an exception raised in a Python plugin onto the message's one line: keep its
    context and the final exception only (the part after the last ``File "...", line N, in X``)."""
    from .errors import one_line

    message = str(exc) or type(exc).__name__
    head, traceback, tail = message.partition("Traceback (most recent call last):")
    if traceback and "\n" not in tail.strip():
        final = re.split(r'File "[^"]*", line \d+, in \S+\s*', tail)[-1].strip()
        message = head.rstrip(" :") + (": " + final if final else "")
    return one_line(message)


def _check_stand_in_ids(stand_ins: dict | None, scenes) -> None:
    """Raise ``ValueError`` naming each ``--stand-in`` id that is the id of no ``phong`` BSDF
    in ``scenes`` (a typo would otherwise leave the built-in stand-in in place, silently).
    A scene that cannot be parsed is left out here: it fails on its own, with its reason."""
    if not stand_ins:
        return
    from .scene_io import PHONG_PLUGINS, open_scene

    ids: set = set()
    for path in scenes:
        try:
            ids |= {b.id for b in open_scene(path).bsdfs if b.plugin in PHONG_PLUGINS}
        except (ValueError, OSError):
            continue
    unknown = sorted(set(stand_ins) - ids)
    if unknown:
        raise ValueError(f"--stand-in: no phong BSDF has the id {', '.join(map(repr, unknown))} in the scenes "
                         f"given (their phong BSDFs: {', '.join(sorted(ids)) or 'none'})")


def _render_scene(path: str, folder: Path, name: str, settings: dict, stand_ins: dict | None = None,
                  out_dir: Path | None = None) -> dict:
    """The budget of one scene, its images and chart written into ``folder``: its page entry.
    ``stand_ins`` (BSDF id -> dict) apply to the scene's ``phong`` BSDFs of those ids;
    ``out_dir``: the report folder, named when writing fails (a
    :class:`~phongvsphys.errors.WriteError`: the whole run's failure, not the scene's)."""
    from . import error_budget
    from .scene_io import PHONG_PLUGINS, open_scene

    started = time.perf_counter()
    if stand_ins:
        ids = {b.id for b in open_scene(path).bsdfs if b.plugin in PHONG_PLUGINS}
        settings = dict(settings, stand_ins={k: v for k, v in stand_ins.items() if k in ids} or None)
    result = error_budget.budget(path, **settings)
    try:
        folder.mkdir()
        images = _write_images(folder, name, result)
        _budget_chart(folder / "budget.svg", result)
    except (OSError, RuntimeError) as exc:
        # Writing into the staging folder failed (a full disk): the report cannot be complete,
        # and an image-less page must not replace the previous one.
        error = write_error(exc, out_dir or folder.parent)
        if error is None:
            raise
        raise error from exc
    display_width, display_height = _display_size(result.width, result.height)
    return {"name": name, "path": path, "status": "ok", "error": None,
            "budget": _explain_undefined(result.as_dict()), "images": images,
            "chart": relative_link(name, "budget.svg"),
            "display": {"width": display_width, "height": display_height},
            "seconds": time.perf_counter() - started}


def build_report(scenes: list[str], out_dir: str | os.PathLike = "reports", size: int | None = DEFAULT_SIZE,
                 spp: int | None = DEFAULT_SPP, seed: int = 0, *, width: int | None = None,
                 height: int | None = None, strict: bool = False, stand_ins: dict | None = None,
                 progress=None) -> dict:
    """Compute the error budget of ``scenes`` and write the report to ``out_dir`` (module docstring).

    Parameters: ``scenes``: Mitsuba XML files; ``out_dir``: the report folder; ``size``: film
    long side in pixels, the scene's aspect ratio kept (``None``: the scene's own film);
    ``spp``: samples per pixel of every render (``None``: the scene's own); ``seed``: the
    sample seed; ``width`` / ``height``: an exact film size instead of ``size``;
    ``strict``: stop at the first failing scene (raising its error) instead of showing it
    on the page; ``stand_ins``: BSDF id -> ``load_dict`` dictionary of the physical stand-in
    of the ``phong`` BSDF of that id, in every scene that has one (the page says so);
    ``progress``: optional callable receiving one line per scene.
    Returns the report's data (what ``report.json`` holds); ``data["failed"]`` lists the
    scenes that failed.
    """
    from jinja2 import Environment, PackageLoader, select_autoescape

    from . import error_budget
    from .errors import interrupt_in

    if not scenes:
        raise ValueError("no scenes to render")
    for path in scenes:  # a path that is no file is bad input (exit 2), found before any work
        if os.path.isdir(path):
            raise IsADirectoryError(f"scene path is a folder, not a Mitsuba XML file: {path}")
        if os.path.exists(path) and not os.path.isfile(path):
            raise ValueError(f"scene path is not a regular file (a device, pipe or socket), not a Mitsuba XML "
                             f"file: {path}")
        if not os.path.isfile(path):
            raise FileNotFoundError(f"scene file not found: {path}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed < 2 ** 31:
        raise ValueError(f"seed must be an integer in 0..2^31-1, got {seed!r}")
    for label, value in (("size", size), ("spp", spp), ("width", width), ("height", height)):
        if value is not None and (isinstance(value, bool) or int(value) < 1):
            raise ValueError(f"{label} must be >= 1, got {value}")
    if (width is None) != (height is None):
        raise ValueError("give both width and height, or neither")
    _check_stand_in_ids(stand_ins, scenes)
    settings = {"spp": spp, "seed": int(seed)}
    settings.update({"width": width, "height": height} if width is not None else {"size": size})
    say = progress or (lambda line: None)
    out_dir = check_output_folder(out_dir, "report", sources=scenes)
    start = time.perf_counter()
    # Scene folders never take the name of a page file, or of another command's output here,
    # present or to come (``make report`` runs analyze and fit into these after a report).
    taken = {"index.html", "report.json", *STATIC_FILES, *OTHER_COMMANDS_FOLDERS} | foreign_entries(out_dir, "report")
    with staged_folder(out_dir, "report", sources=scenes) as staging:
        data = {"schema": SCHEMA_ID, "facts": run_facts(seed),
                "settings": {"size": size if width is None else None, "width": width, "height": height,
                             "spp": spp, "seed": int(seed)},
                "steps": dict(error_budget.STEPS), "scenes": [], "failed": []}
        for path in scenes:
            name = _scene_name(path, taken)
            try:
                entry = _render_scene(path, staging / name, name, settings, stand_ins, out_dir)
            except WriteError:
                raise
            except (ValueError, OSError, RuntimeError) as exc:
                if interrupt_in(exc) is not None:
                    raise
                error, shown = _one_line(exc), _printable(path)
                error = error if shown in error else f"{shown}: {error}"  # say which scene, once
                if strict:
                    raise ValueError(error) from None
                shutil.rmtree(staging / name, ignore_errors=True)  # nothing half-written
                entry = {"name": name, "path": shown, "status": "failed", "error": error}
                data["failed"].append(shown)
                say(f"{shown}: FAILED: {entry['error']}")
            else:
                b = entry["budget"]
                say(f"{path}: {b['width']}x{b['height']} px, {b['spp']} spp, "
                    f"validation {'passed' if b['validation']['passed'] else 'FAILED'}, "
                    f"{entry['seconds']:.1f} s")
            data["scenes"].append(entry)
        sections = _brdf_sections(out_dir)
        data["brdf"] = {k: v for k, v in sections.items() if k != "notes"}
        data["notes"] = sections["notes"]
        data["atlas"] = _atlas_section(out_dir, data["notes"])
        data["seconds"] = time.perf_counter() - start
        data = strict_json(data, NAN_REASONS)  # null and a reason where a figure is undefined
        text = dumps_strict(data)
        env = Environment(loader=PackageLoader("phongvsphys", "templates"),
                          autoescape=select_autoescape(["html", "j2"]))
        html = env.get_template("report.html.j2").render(**data, **data["brdf"], figure=_figure, describe=_describe_parameters,
                                                         exposure_stops=EXPOSURE_STOPS,
                                                         link=lambda p: relative_link(*Path(p).parts))
        templates = resources.files("phongvsphys") / "templates"
        for static in STATIC_FILES:
            (staging / static).write_bytes((templates / static).read_bytes())
        (staging / "index.html").write_text(html, encoding="utf-8")
        (staging / "report.json").write_text(text, encoding="utf-8")
    return data
