"""The report: the error budget of every scene (:func:`phongvsphys.budget`) on one HTML page.

:func:`build_report` computes the budget of each scene and writes, under the output folder::

    index.html              the page (Jinja2, autoescaped; plain HTML/CSS/JS, opens from disk)
    report.css, report.js   its style and its comparison / exposure controls (no network)
    report.json             every figure of the page, machine readable (schema: report.schema.json)
    report.schema.json      the JSON Schema of report.json
    SCENE/STEP.exr          each step's linear radiance (mi.Bitmap), for download
    SCENE/STEP@EV.png       sRGB previews at exposure EV stops around the exposure match
    SCENE/STEP.delta.png    false-colour CIEDE2000 map of what the step changes (vs the previous step)
    SCENE/B.vs.A.delta.png  the same for any two steps A before B (the compare widget's map)
    SCENE/STEP.pixels.js    the step's linear RGB (half floats) for the widget's pixel read-out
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

import math
import os
import shlex
import shutil
import subprocess
import time
from importlib import resources
from pathlib import Path

import numpy as np

from .catalogue import default_scenes, scene_files  # noqa: F401  (re-exported: the commands use them)
from . import report_jobs
from .errors import WriteError, exception_line
from .report_images import (DELTA_MAP_MAX, EXPOSURE_STOPS, _budget_chart, _display_size, _write_images,
                            magma_gradient)
from .report_headline import CAUSES, UNITS_NOTE, headline
from .report_overview import overview
from .report_sections import _atlas_section, _brdf_sections, describe_residual, stand_in_xml
from .output import (UNDEFINED, check_output_folder, dumps_strict, foreign_entries, relative_link, staged_folder,
                     strict_json, write_error)

#: Film long side and samples per pixel of ``phongvsphys report`` by default, and of ``--quick``.
DEFAULT_SIZE, DEFAULT_SPP = 256, 16
QUICK_SIZE, QUICK_SPP = 32, 4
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

    from .versions import PACKAGE_VERSION as __version__

    return {"phongvsphys": __version__, "mitsuba": mi.__version__, "drjit": dr.__version__,
            "variant": mi.variant(), "commit": git_commit(), "seed": int(seed)}


# --------------------------------------------------------------------------------------
# Images and the chart
# --------------------------------------------------------------------------------------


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


# --------------------------------------------------------------------------------------
# The report
# --------------------------------------------------------------------------------------

def _printable(path: str) -> str:
    """``path`` as text the page can hold: a name that is not UTF-8 (``os.fsdecode``'s
    surrogate escapes) with each such byte as ``\\udcXX``, as ``repr`` writes it."""
    return path.encode("utf-8", "backslashreplace").decode("utf-8")


def _shown_path(path: str) -> str:
    """``path`` as the page shows it: relative to the working folder (from which the page's
    command line reruns), never a machine's absolute path; its file name where no relative
    path exists (another drive)."""
    try:
        return _printable(os.path.relpath(path))
    except ValueError:
        return _printable(os.path.basename(path))


def reproducing_command(scenes: list[str], out_dir, settings: dict, variant: str) -> list[str]:
    """The ``phongvsphys report`` command line that writes this report again: every setting
    explicit (a default that changes later does not change it), paths relative to the
    working folder (:func:`_shown_path`). ``settings``: the report's ``settings`` entry."""
    from .bsdf_spec import _format_value

    argv = ["phongvsphys", "report", *map(_shown_path, scenes), "--out", _shown_path(str(out_dir))]
    if settings["width"] is not None:  # an exact film size has no CLI option: the Python API's
        argv += ["--size", str(max(settings["width"], settings["height"]))]
    elif settings["size"] is not None:
        argv += ["--size", str(settings["size"])]
    if settings["spp"] is not None:
        argv += ["--spp", str(settings["spp"])]
    argv += ["--seed", str(settings["seed"]), "--variant", variant]
    for bsdf_id, plugin in sorted((settings.get("stand_ins") or {}).items()):
        values = ",".join(f"{k}={_format_value(v)}" for k, v in plugin.items() if k != "type")
        argv += ["--stand-in", f"{bsdf_id}={plugin['type']}" + (f":{values}" if values else "")]
    for name, value in sorted((settings.get("parameters") or {}).items()):
        argv += ["-D", f"{name}={value}"]
    if settings.get("strict"):
        argv.append("--strict")
    return argv


def _validation_word(validation: dict) -> str:
    """The validation's outcome in one word or two: ``passed``, ``FAILED`` or ``not tested``
    (no set of pixels lit in the reference: :attr:`~phongvsphys.budget_records.Validation.tested`)."""
    if not validation.get("tested", True):
        return "not tested"
    return "passed" if validation["passed"] else "FAILED"


def _scene_name(path: str, taken: set) -> str:
    """A folder name for ``path``'s outputs that no other scene (or page file) has taken."""
    base = _printable(Path(path).stem) or "scene"
    name, k = base, 2
    while name in taken:
        name, k = f"{base}-{k}", k + 1
    taken.add(name)
    return name


_one_line = exception_line  # its former name here


def _checked_parameters(parameters: dict | None) -> dict:
    """``parameters`` (name -> value) as a dict of strings, or ``ValueError`` naming a name that
    no ``$name`` attribute can have (letters, digits and ``_``, not first a digit)."""
    from .scene_io import PARAMETER_NAME

    checked = {}
    for name, value in (parameters or {}).items():
        if not isinstance(name, str) or not PARAMETER_NAME.fullmatch(name):
            raise ValueError(f"scene parameter {name!r}: a name of letters, digits and _ (as $name in the scene)")
        checked[name] = value if isinstance(value, str) else str(value)
    return checked


def _check_stand_in_ids(stand_ins: dict | None, scenes, parameters: dict | None = None) -> None:
    """Raise ``ValueError`` naming each ``--stand-in`` id that is the id of no ``phong`` BSDF
    in ``scenes`` (a typo would otherwise leave the built-in stand-in in place, silently).
    A scene that cannot be parsed is left out here: it fails on its own, with its reason."""
    if not stand_ins:
        return
    from .scene_io import PHONG_PLUGINS, open_scene

    ids: set = set()
    for path in scenes:
        try:
            ids |= {b.id for b in open_scene(path, parameters=parameters).bsdfs if b.plugin in PHONG_PLUGINS}
        except (ValueError, OSError):
            continue
    unknown = sorted(set(stand_ins) - ids)
    if unknown:
        raise ValueError(f"--stand-in: no phong BSDF has the id {', '.join(map(repr, unknown))} in the scenes "
                         f"given (their phong BSDFs: {', '.join(sorted(ids)) or 'none'})")


def _render_scene(path: str, folder: Path, name: str, settings: dict, stand_ins: dict | None = None,
                  out_dir: Path | None = None, before_computing=None) -> dict:
    """The budget of one scene, its images and chart written into ``folder``: its page entry.
    ``stand_ins`` (BSDF id -> dict) apply to the scene's ``phong`` BSDFs of those ids;
    ``out_dir``: the report folder, named when writing fails (a
    :class:`~phongvsphys.errors.WriteError`: the whole run's failure, not the scene's);
    ``before_computing``: called (no arguments) when the scene is not in the cache, before its
    budget is computed."""
    from . import error_budget
    from .report_cache import SceneCache, scene_key
    from .scene_io import PHONG_PLUGINS, open_scene

    started = time.perf_counter()
    if stand_ins:
        ids = {b.id for b in open_scene(path, parameters=settings.get("parameters")).bsdfs if b.plugin in PHONG_PLUGINS}
        settings = dict(settings, stand_ins={k: v for k, v in stand_ins.items() if k in ids} or None)
    cache = SceneCache()
    key = scene_key(path, name, settings) if cache.enabled else None
    if key is not None:
        entry = cache.get(key, folder)  # the same inputs computed before: their entry and images
        if entry is not None:
            entry.update(path=path, cached=True, seconds=time.perf_counter() - started)
            return entry
    if before_computing is not None:
        before_computing()
    result = error_budget.budget(path, **settings)
    try:
        folder.mkdir()
        images, pairs = _write_images(folder, name, result)
        _budget_chart(folder / "budget.svg", result)
    except (OSError, RuntimeError) as exc:
        # Writing into the staging folder failed (a full disk): the report cannot be complete,
        # and an image-less page must not replace the previous one.
        error = write_error(exc, out_dir or folder.parent)
        if error is None:
            raise
        raise error from exc
    display_width, display_height = _display_size(result.width, result.height)
    entry = {"name": name, "path": path, "status": "ok", "error": None,
             "budget": _explain_undefined(result.as_dict()), "images": images, "pairs": pairs,
             "chart": relative_link(name, "budget.svg"),
             "display": {"width": display_width, "height": display_height},
             "seconds": time.perf_counter() - started, "cached": False}
    if key is not None:
        cache.put(key, entry, folder)
    return entry


def build_report(scenes: list[str], out_dir: str | os.PathLike = "reports", size: int | None = DEFAULT_SIZE,
                 spp: int | None = DEFAULT_SPP, seed: int = 0, *, width: int | None = None,
                 height: int | None = None, strict: bool = False, stand_ins: dict | None = None,
                 progress=None, jobs: int | None = None, parameters: dict | None = None) -> dict:
    """Compute the error budget of ``scenes`` and write the report to ``out_dir`` (module docstring).

    Parameters: ``scenes``: Mitsuba XML files; ``out_dir``: the report folder; ``size``: film
    long side in pixels, the scene's aspect ratio kept (``None``: the scene's own film);
    ``spp``: samples per pixel of every render (``None``: the scene's own); ``seed``: the
    sample seed; ``width`` / ``height``: an exact film size instead of ``size``;
    ``strict``: stop at the first failing scene (raising its error) instead of showing it
    on the page; ``stand_ins``: BSDF id -> ``load_dict`` dictionary of the physical stand-in
    of the ``phong`` BSDF of that id, in every scene that has one (the page says so);
    ``parameters``: values for the scenes' ``$name`` attributes (name -> value, as ``mitsuba -D``);
    ``progress``: optional callable receiving one line per scene; ``jobs``: processes computing
    scenes at once, 1 or 2 (``None``: two where the scenes are work enough for a second,
    :func:`phongvsphys.report_jobs.worth_a_helper`; the page is the same, :mod:`phongvsphys.report_jobs`).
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
    parameters = _checked_parameters(parameters)
    _check_stand_in_ids(stand_ins, scenes, parameters)
    settings = {"spp": spp, "seed": int(seed)}
    settings.update({"width": width, "height": height} if width is not None else {"size": size})
    if parameters:  # only where given: the settings (and the cache's keys) of a plain report stay as they were
        settings["parameters"] = parameters
    say = progress or (lambda line: None)
    out_dir = check_output_folder(out_dir, "report", sources=scenes)
    start = time.perf_counter()
    # Scene folders never take the name of a page file, or of another command's output here,
    # present or to come (``make report`` runs analyze and fit into these after a report).
    taken = {"index.html", "report.json", *STATIC_FILES, *OTHER_COMMANDS_FOLDERS} | foreign_entries(out_dir, "report")
    with staged_folder(out_dir, "report", sources=scenes) as staging:
        facts = run_facts(seed)
        asked = {"size": size if width is None else None, "width": width, "height": height, "spp": spp,
                 "seed": int(seed), "variant": facts["variant"], "stand_ins": stand_ins or None, "strict": strict,
                 "parameters": parameters or None}
        argv = reproducing_command(scenes, out_dir, asked, facts["variant"])
        data = {"schema": SCHEMA_ID, "facts": facts, "settings": asked,
                "command": {"argv": argv, "line": shlex.join(argv)},
                "steps": dict(error_budget.STEPS), "scenes": [], "failed": []}
        names = [_scene_name(path, taken) for path in scenes]
        # A helper process, started at the first scene to compute (a report read from the cache needs none).
        with report_jobs.SceneSharing(list(zip(scenes, names)), settings, stand_ins, out_dir, facts["variant"],
                                      jobs) as sharing:
            for index, (path, name) in enumerate(zip(scenes, names)):
                try:
                    # A scene the helper process claimed is taken from it; one it failed or did not
                    # finish is computed here, as every scene is without a helper.
                    entry = sharing.take(index, staging / name)
                    if entry is None:
                        entry = _render_scene(path, staging / name, name, settings, stand_ins, out_dir,
                                              before_computing=lambda: sharing.start(index))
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
                    entry["headline"] = headline(b)  # the bar and its sentence, machine readable as on the page
                    say(f"{path}: {b['width']}x{b['height']} px, {b['spp']} spp, "
                        f"validation {_validation_word(b['validation'])}, "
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
                                                         stand_in_xml=stand_in_xml, describe_residual=describe_residual,
                                                         shown_path=_shown_path,
                                                         overview=overview(data["scenes"], list(data["steps"])),
                                                         headline=headline, units_note=UNITS_NOTE, causes=CAUSES,
                                                         log2=math.log2,
                                                         exposure_stops=EXPOSURE_STOPS,
                                                         delta_max=DELTA_MAP_MAX, magma=magma_gradient(),
                                                         link=lambda p: relative_link(*Path(p).parts))
        templates = resources.files("phongvsphys") / "templates"
        for static in STATIC_FILES:
            (staging / static).write_bytes((templates / static).read_bytes())
        (staging / "index.html").write_text(html, encoding="utf-8")
        (staging / "report.json").write_text(text, encoding="utf-8")
    return data
