"""``phongvsphys fit TARGET`` and ``phongvsphys fit --all``: Phong fitted to physical BSDFs.

``fit TARGET`` (TARGET in the syntax of :mod:`phongvsphys.bsdf_spec`) fits the normalised
``phong`` plugin (one or both lobes) by the cosine-weighted L2 of Ngan et al. 2005, prints
the parameters, the error and the analytic mapping's error. ``--xml PATH`` writes a file
that Mitsuba loads (one lobe: ``<bsdf type="phong" id=.. version=..>``; both: a
``<scene>`` holding one BSDF per lobe); ``--json PATH`` the numbers; ``--scene S.xml -o
OUT.xml`` a copy of the scene with the fitted BSDF in place of the target (TARGET
``S.xml#ID``).

``fit --all`` fits every target of :data:`ALL_TARGETS` with both lobes, and writes under
``--out`` (default ``reports/fit``): ``fit_table.json``, ``fit_table.md``, and figures
(exponent vs alpha, errors of fit and mapping, residual maps, lobes of each fit, loss
curves, the image-space fit) as PNG + SVG.

Fits are cached by their inputs (:mod:`phongvsphys.fitting.cache`): a second run with
nothing changed reads them (``cached`` in the progress lines); ``--no-cache`` refits.
Progress goes to stderr (:mod:`phongvsphys.progress`); ``--quiet`` silences it.
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import asdict
from pathlib import Path
from typing import Optional

import typer

from ..errors import UserError, not_a_file
from ..output import check_output_file, check_output_folder, staged_folder, write_json_strict, write_text_atomic
from ..progress import progress
from ..fitting.table import (_from_cache, _image_fit_from_cache, _rgb, _row_params, _to_cache, fit_xml,
                             markdown_table, table_row, xml_id)
from .analyze import slug

ALPHAS = (0.05, 0.1, 0.2, 0.3, 0.5)

#: The targets of ``fit --all``: rough conductors, the metal presets, rough plastics.
ALL_TARGETS = tuple(
    [f"roughconductor:distribution={d},alpha={a:g}" for d in ("beckmann", "ggx") for a in ALPHAS]
    + [f"roughconductor:distribution=beckmann,alpha=0.1,material={m}" for m in ("Au", "Cu", "Al")]
    + [f"roughplastic:distribution=beckmann,alpha={a:g},diffuse_reflectance=0.6/0.3/0.2" for a in (0.1, 0.3)])

#: The target of the image-space fit in ``fit --all``.
IMAGE_FIT_TARGET = "roughplastic:distribution=beckmann,alpha=0.1,diffuse_reflectance=0.6/0.3/0.2"

LOBE_CHOICES = ("blinn", "phong", "both")


def parse_grid(text: str) -> tuple[int, int, int]:
    """``"30x60x120"`` -> (30, 60, 120): theta_v, theta_l, phi_l resolutions of the fit grid."""
    parts = text.lower().split("x")
    try:
        values = tuple(int(p) for p in parts)
    except ValueError:
        values = ()
    if len(values) != 3 or min(values) < 1:
        raise UserError(f"fit: '--grid' must be THETAVxTHETALxPHIL with positive integers (e.g. 30x60x120), got {text!r}")
    return values  # type: ignore[return-value]


def _lobes(lobe: str) -> tuple[str, ...]:
    if lobe not in LOBE_CHOICES:
        raise UserError(f"fit: '--lobe' must be one of {', '.join(LOBE_CHOICES)}, got {lobe!r}")
    return ("blinn", "phong") if lobe == "both" else (lobe,)


def fit_one(spec, lobe: str, settings, grid, unconstrained: bool = True, cache=None) -> dict:
    """Fit, map and locate the residual for one target BSDF spec and lobe.

    Parameters: ``spec`` a :class:`~phongvsphys.bsdf_spec.BSDFSpec`; ``lobe``; ``settings``
    (:class:`~phongvsphys.fitting.FitSettings`); ``grid`` (built from ``settings.grid``);
    ``unconstrained`` also fit with ``k`` free to exceed 1; ``cache`` a
    :class:`~phongvsphys.fitting.cache.FitCache` (``None``: no cache). Returns ``{"row": table
    row, "fit": PhongFit, "residual": ResidualMap, "bsdf": the target, "cached": bool}``.
    """
    bsdf = spec.load()
    key = _fit_key(spec, lobe, settings, grid, unconstrained)
    entry = cache.get(key, read=_from_cache) if cache is not None else None
    if entry is not None:
        return dict(entry, bsdf=bsdf, cached=True)
    result = _fit_one_uncached(spec, bsdf, lobe, settings, grid, unconstrained)
    if cache is not None:
        cache.put(key, *_to_cache(result))
    return dict(result, cached=False)


def _fit_key(spec, lobe: str, settings, grid, unconstrained: bool) -> str:
    """The cache key of :func:`fit_one` with these arguments (see :func:`~phongvsphys.fitting.cache.cache_key`)."""
    from ..fitting.cache import cache_key, target_fingerprint

    return cache_key("brdf_fit", target=target_fingerprint(spec), lobe=lobe, settings=asdict(settings),
                     grid=[grid.size, float(grid.theta_v.max()), float(grid.theta_l.max())],
                     unconstrained=unconstrained)


def _image_fit_settings(quick: bool):
    """The :class:`~phongvsphys.fitting.ImageFitSettings` of ``fit --all`` (tiny with ``quick``).
    It starts from the BRDF-space fit, so 60 iterations reach what 150 from the analytic
    mapping did (relative RMSE 0.070 against 0.068, noise floor 0.050; a third of the time)."""
    from .. import fitting

    return (fitting.ImageFitSettings(resolution=16, spp=4, reference_spp=16, iterations=4) if quick
            else fitting.ImageFitSettings(iterations=60))


def _image_fit_key(spec, settings, grid, img_settings) -> str:
    """The cache key of :func:`run_image_fit`'s fits."""
    from ..fitting.cache import cache_key

    return cache_key("image_fit", target=spec.text, settings=asdict(settings), image_settings=asdict(img_settings),
                     grid=grid.size)


def _table_key(specs, settings, grid, quick: bool, image_fit: bool) -> str:
    """The key of a whole ``fit --all`` output: the keys of all its fits, its options, and the
    source of the code that draws and writes it (an edit of the figures redraws them)."""
    from .. import bsdf_spec, plots
    from ..fitting.cache import cache_key

    keys = [_fit_key(spec, lobe, settings, grid, True) for spec in specs for lobe in ("blinn", "phong")]
    if image_fit:
        keys.append(_image_fit_key(bsdf_spec.parse_bsdf_spec(IMAGE_FIT_TARGET), settings, grid, _image_fit_settings(quick)))
    code = hashlib.sha256(Path(plots.__file__).read_bytes() + Path(__file__).read_bytes()).hexdigest()
    return cache_key("fit_all_table", fits=keys, quick=quick, image_fit=image_fit, code=code)


def _up_to_date(out: Path, key: str) -> dict | None:
    """The table under ``out`` if it was written for ``key`` and every file it lists is there."""
    try:
        table = json.loads((out / "fit_table.json").read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(table, dict) or table.get("inputs_key") != key:
        return None
    return table if all((out / name).is_file() for name in table.get("files", [None])) else None


def _fit_one_uncached(spec, bsdf, lobe: str, settings, grid, unconstrained: bool) -> dict:
    """:func:`fit_one` without the cache: the fits themselves."""
    from .. import fitting

    energy = free = None
    if settings.method == "separable":  # the three fits share their scan
        from ..fitting.brdf_fit import fit_phong_variants

        fits = fit_phong_variants(bsdf, lobe, settings, grid)
        fit, energy, free = fits["fit"], fits["energy"], fits["free"] if unconstrained else None
    else:
        fit = fitting.fit_phong(bsdf, lobe, settings, grid)
        if unconstrained:
            free = fitting.fit_phong(bsdf, lobe, fitting.FitSettings(
                iterations=settings.iterations, restarts=1, learning_rate=settings.learning_rate,
                final_lr_fraction=settings.final_lr_fraction, seed=settings.seed, grid=settings.grid,
                max_reflectance=100.0), grid)
    try:
        analytic = fitting.analytic_comparison(bsdf, lobe, grid)
    except ValueError as exc:  # a BSDF the mapping does not know
        analytic = exc
    residual = fitting.residual_map(bsdf, fit.params, grid)
    row = table_row(spec, lobe, settings.method, fit, analytic, free, energy, residual)
    return {"row": row, "fit": fit, "residual": residual, "bsdf": bsdf}


def _progress_label(spec, lobe: str, result: dict) -> str:
    """The progress line of the fit of ``spec`` with ``lobe``: ``cached``, or its fit time."""
    return f"{spec.label} [{lobe}]" + (" cached" if result["cached"] else f" {result['fit'].seconds:.1f} s")


def _print_row(row: dict, echo) -> None:
    analytic = row.get("analytic_exponent")
    ana = (f"; analytic n = {analytic:.4g}, rel. error {row['analytic_relative_error']:.4f}"
           if analytic is not None else "")
    echo(f"{row['target']} [{row['lobe']}]: k_d = {_rgb(row['fitted_diffuse'])}, k_s = {_rgb(row['fitted_specular'])}, "
         f"n = {row['fitted_exponent']:.4g}, E = {row['fit_error']:.4g}, rel. error {row['fit_relative_error']:.4f}{ana}")


def run_fit_all(out: Path, settings, quick: bool, image_fit: bool, variant: str | None, echo=print,
                quiet: bool = False, cache=None) -> dict:
    """Fit every target of :data:`ALL_TARGETS` with both lobes; write table and figures under ``out``.

    Parameters: ``out`` output folder; ``settings`` (:class:`~phongvsphys.fitting.FitSettings`);
    ``quick`` small lobe plots and image fit; ``image_fit`` run the image-space fit;
    ``variant``; ``echo`` where result lines go; ``quiet`` no progress on stderr; ``cache``
    a :class:`~phongvsphys.fitting.cache.FitCache` or ``None``. Returns the table (dict).
    """
    import phongvsphys
    from .. import bsdf_spec

    specs = [bsdf_spec.parse_bsdf_spec(t) for t in ALL_TARGETS]
    phongvsphys.backend.set_tool_variant(variant)
    from .. import fitting
    from ..fitting.figures import FigureWorkers, plain_residual

    final_out = check_output_folder(out, "fit")
    started = time.perf_counter()
    grid = fitting.make_grid(*settings.grid)
    key = _table_key(specs, settings, grid, quick, image_fit)
    previous = _up_to_date(final_out, key) if cache is not None and cache.enabled else None
    if previous is not None:
        echo(f"{final_out / 'fit_table.json'} and its figures are up to date (same targets, settings and code): "
             f"nothing to do (--no-cache refits)")
        return previous
    # A failed run leaves the previous table as it was; figures are drawn by workers meanwhile.
    with staged_folder(final_out, "fit") as staging, FigureWorkers(0 if quick else None) as figures:
        rows, residuals, histories = [], {"blinn": [], "phong": []}, {}
        lobe_angles = 61 if quick else 361
        with progress(2 * len(specs) + bool(image_fit), "fit", quiet) as step:
            for spec in specs:
                _fit_both_lobes(spec, settings, grid, lobe_angles, cache, rows, residuals, histories, staging,
                                step, echo, figures)
            # The table's figures are drawn while the image-space fit runs.
            figures.draw("plot_exponent_vs_alpha", rows, staging / "exponent_vs_alpha")
            figures.draw("plot_error_bars", rows, staging / "errors")
            for lobe in ("blinn", "phong"):
                figures.draw("plot_residual_maps", [(label, plain_residual(r)) for label, r in residuals[lobe]],
                             staging / f"residual_maps_{lobe}")
            figures.draw("plot_loss_curves", {k: v for k, v in histories.items()
                                              if "roughconductor" in k and "[blinn]" in k}, staging / "loss_curves",
                         "BRDF-space fit, best start (blinn lobe, roughconductor targets)" if settings.method == "adam"
                         else "BRDF-space fit: after the scan, after each refinement (blinn lobe, roughconductor targets)")
            image_summary = (run_image_fit(staging, quick, settings, grid, echo, cache, step, figures)
                             if image_fit else None)
        figures.wait()
        seconds = time.perf_counter() - started
        table = {"rows": rows, "image_fit": image_summary, "seconds": seconds, "grid": list(settings.grid),
                 "settings": {"iterations": settings.iterations, "restarts": settings.restarts,
                              "learning_rate": settings.learning_rate, "seed": settings.seed,
                              "method": settings.method}}
        (staging / "fit_table.md").write_text(markdown_table(rows, seconds, image_summary))
        table.update(inputs_key=key, files=sorted(str(p.relative_to(staging)) for p in staging.rglob("*") if p.is_file()))
        write_json_strict(staging / "fit_table.json", table)
    echo(f"wrote {final_out / 'fit_table.json'}, {final_out / 'fit_table.md'} and figures under {final_out} "
         f"in {seconds:.1f} s")
    return table


def _fit_both_lobes(spec, settings, grid, lobe_angles: int, cache, rows: list, residuals: dict, histories: dict,
                    staging: Path, step, echo, figures) -> None:
    """``fit --all`` for one target ``spec``: both lobes fitted (or read from ``cache``), their rows
    appended to ``rows``, ``residuals`` and loss ``histories`` collected, the lobe figure
    (``lobe_angles`` samples) handed to ``figures`` (:class:`~phongvsphys.fitting.figures.FigureWorkers`)
    to draw under ``staging``; ``settings`` and ``grid`` of the fits; ``step`` advances the
    progress; ``echo`` prints each row."""
    from .. import analysis, fitting
    from ..fitting.figures import plain_lobe

    target_lobe = None
    fitted_lobes = {}
    for lobe in ("blinn", "phong"):
        result = fit_one(spec, lobe, settings, grid, cache=cache)
        row = result["row"]
        rows.append(row)
        _print_row(row, echo)
        step(_progress_label(spec, lobe, result))
        residuals[lobe].append((f"{spec.label} [{lobe}]", result["residual"]))
        histories[f"{spec.label} [{lobe}]"] = result["fit"].loss_history
        if target_lobe is None:
            target_lobe = analysis.in_plane_lobe(result["bsdf"], n_angles=lobe_angles)
        fitted_lobes[f"{lobe} fit (n={row['fitted_exponent']:.3g})"] = analysis.in_plane_lobe(
            fitting.load_phong(result["fit"].params), n_angles=lobe_angles)
        if row.get("analytic_exponent") is not None:
            mapped = fitting.PhongParams(tuple(row["analytic_diffuse"]), tuple(row["analytic_specular"]),
                                         row["analytic_exponent"], lobe)
            fitted_lobes[f"{lobe} analytic (n={mapped.exponent:.3g})"] = analysis.in_plane_lobe(
                fitting.load_phong(mapped), n_angles=lobe_angles)
    figures.draw("plot_fit_lobes", plain_lobe(target_lobe), {k: plain_lobe(v) for k, v in fitted_lobes.items()},
                 staging / "lobes" / f"{len(rows) // 2 - 1:02d}_{slug(spec.label)}", title=spec.label)


def run_image_fit(out: Path, quick: bool, settings, grid, echo=print, cache=None, step=None, figures=None) -> dict:
    """The image-space fit of :data:`IMAGE_FIT_TARGET` (blinn lobe), compared with its BRDF-space fit.

    Parameters: ``out`` folder of its figures; ``quick`` tiny renders; ``settings`` and
    ``grid`` of the BRDF-space fit; ``echo`` where the result line goes; ``cache`` a
    :class:`~phongvsphys.fitting.cache.FitCache` or ``None``; ``step`` the progress callback;
    ``figures`` a :class:`~phongvsphys.fitting.figures.FigureWorkers` (default: drawn here).
    Returns the summary (JSON-ready).
    """
    from .. import bsdf_spec
    from ..fitting.figures import FigureWorkers

    figures = figures if figures is not None else FigureWorkers(0)

    spec = bsdf_spec.parse_bsdf_spec(IMAGE_FIT_TARGET)
    img_settings = _image_fit_settings(quick)
    key = _image_fit_key(spec, settings, grid, img_settings)
    entry = cache.get(key, read=_image_fit_from_cache) if cache is not None else None
    if entry is None:
        summary, images = _image_fit_uncached(spec, settings, grid, img_settings)
        if cache is not None:
            cache.put(key, summary, images)
    else:
        summary, images = entry
    figures.draw("plot_image_fit", {"reference (target BSDF)": images["reference"],
                                    f"image-space fit (rel. RMSE {summary['relative_rmse']:.3f})": images["fitted"],
                                    f"BRDF-space fit (rel. RMSE {summary['brdf_fit_relative_rmse']:.3f})":
                                        images["brdf_fit"]},
                 out / "image_fit", title=f"Image-space fit of phong (blinn) to {spec.label}")
    figures.draw("plot_loss_curves", {"image-space fit": images["loss_history"]}, out / "image_fit_loss",
                 "Image-space fit: relative MSE per iteration (noisy renders)")
    p = summary["params"]
    echo(f"image-space fit of {spec.label}: k_d = {_rgb(p['diffuse'])}, k_s = {_rgb(p['specular'])}, "
         f"n = {p['exponent']:.4g}, relative RMSE {summary['relative_rmse']:.4f} (BRDF-space fit's parameters: "
         f"{summary['brdf_fit_relative_rmse']:.4f}; noise floor {summary['noise_floor_relative_rmse']:.4f})")
    if step is not None:
        step(f"image-space fit of {spec.label}" + (" cached" if entry is not None else f" {summary['seconds']:.1f} s"))
    return summary


def _image_fit_uncached(spec, settings, grid, img_settings) -> tuple[dict, dict]:
    """The fits of :func:`run_image_fit` themselves: ``(summary, images and loss history)``."""
    from .. import fitting

    bsdf = spec.load()
    brdf_fit = fitting.fit_phong(bsdf, "blinn", settings, grid)
    # Refined in image space from the BRDF-space fit (where it differs is what the fit shows).
    result = fitting.image_space_fit(spec.plugin_dict, brdf_fit.params, img_settings, brdf_fit.params)
    summary = dict(result.as_dict(), target=spec.label, settings=(
        f"{img_settings.resolution}x{img_settings.resolution} px, {img_settings.spp} spp per iteration, "
        f"{img_settings.iterations} iterations from the BRDF-space fit, reference {img_settings.reference_spp} spp"))
    images = {"reference": result.reference, "fitted": result.fitted, "brdf_fit": result.brdf_fit_image,
              "loss_history": result.loss_history}
    return summary, images


def run_fit(target: str, lobe: str, settings, xml: Path | None, json_path: Path | None,
            variant: str | None, echo=print, scene: Path | None = None, out: Path | None = None,
            bsdf_id: str | None = None, quiet: bool = False, cache=None) -> list[dict]:
    """Fit one ``target`` (BSDF argument) with ``lobe`` (blinn, phong or both); print and optionally write.

    Parameters: ``settings`` (:class:`~phongvsphys.fitting.FitSettings`); ``xml`` write
    :func:`fit_xml` there; ``json_path`` write the rows there; ``variant``; ``echo`` where
    result lines go; ``scene`` and ``out``: write a copy of ``scene`` with the fitted BSDF in
    place of the target's (``target`` must be ``FILE.xml#ID``) to ``out``; ``bsdf_id`` the id
    in the ``--xml`` file (default: from the target); ``quiet`` no progress; ``cache`` a
    :class:`~phongvsphys.fitting.cache.FitCache` or ``None``. Returns the table rows.
    """
    import phongvsphys
    from .. import bsdf_spec

    spec = bsdf_spec.parse_bsdf_spec(target)
    lobes = _lobes(lobe)
    # Output paths are checked before the (long) fit, and written atomically after it.
    outputs = [check_output_file(p) for p in (xml, json_path, out) if p is not None]
    if len({p.resolve() for p in outputs}) < len(outputs):
        raise UserError("fit: --xml, --json and -o must name different files")
    if (scene is None) != (out is None):
        raise UserError("fit: --scene S.xml and -o OUT.xml go together (a copy of S.xml with the fit in place)")
    if scene is not None:
        if not spec.xml_id:
            raise UserError(f"fit: with --scene, give TARGET as SCENE.xml#ID (the BSDF to replace), got {target!r}")
        if len(lobes) != 1:
            raise UserError("fit: with --scene, fit one lobe (--lobe blinn or --lobe phong), not both")
        if not_a_file(scene, "scene file"):
            raise UserError(f"fit: {not_a_file(scene, 'scene file')}")
        if Path(out).resolve() == Path(scene).resolve():
            raise UserError(f"fit: -o {out} is the scene itself; give another file (the scene is kept)")
    phongvsphys.backend.set_tool_variant(variant)
    from .. import fitting

    grid = fitting.make_grid(*settings.grid)
    rows = []
    with progress(len(lobes), "fit", quiet) as step:
        for name in lobes:
            result = fit_one(spec, name, settings, grid, unconstrained=False, cache=cache)
            rows.append(result["row"])
            _print_row(result["row"], echo)
            step(_progress_label(spec, name, result))
    if xml is not None:
        write_text_atomic(xml, fit_xml(rows, target, bsdf_id or xml_id(spec.xml_id or spec.label)))
        echo(f"wrote {xml}")
    if json_path is not None:
        write_json_strict(json_path, rows)
        echo(f"wrote {json_path}")
    if scene is not None:
        from ..scene_xml import replace_bsdf

        note = f"{Path(scene).name} with BSDF {spec.xml_id!r} replaced by phong fitted by phongvsphys fit " \
               f"({rows[0]['lobe']} lobe, relative error {rows[0]['fit_relative_error']:.4f})"
        write_text_atomic(out, replace_bsdf(str(scene), spec.xml_id, _row_params(rows[0]), note).text)
        echo(f"wrote {out}")
    return rows


def register(app: typer.Typer) -> None:
    """Add the ``fit`` command to ``app``."""

    @app.command()
    def fit(
        target: Optional[str] = typer.Argument(None, metavar="[TARGET]",
                                               help="Target BSDF: inline 'TYPE:KEY=VALUE,...' or PATH.xml[#ID]."),
        all_targets: bool = typer.Option(False, "--all", help="Fit the built-in targets (rough conductors, metal "
                                                              "presets, rough plastics) and write the table and figures."),
        lobe: str = typer.Option("blinn", "--lobe", help="Lobe to fit: blinn, phong or both."),
        method: str = typer.Option("separable", "--method", help="separable (exact k for each exponent, a search over "
                                                                 "n; also the k_d + k_s <= 1 fit) or adam (gradient descent)."),
        iterations: int = typer.Option(150, "--iterations", min=1, max=100_000, help="Adam iterations per start."),
        restarts: int = typer.Option(3, "--restarts", min=1, max=100, help="Number of starts (the best is kept)."),
        learning_rate: float = typer.Option(0.05, "--learning-rate", min=1e-6, max=10.0, help="Initial Adam learning rate."),
        seed: int = typer.Option(0, "--seed", min=0, max=2**32 - 1, help="Seed of the random starts."),
        grid: str = typer.Option("30x60x120", "--grid", help="Fit grid THETAVxTHETALxPHIL."),
        xml: Optional[Path] = typer.Option(None, "--xml", help="Write the fitted BSDF as a Mitsuba file that loads."),
        bsdf_id: Optional[str] = typer.Option(None, "--id", help="id of the BSDF in the --xml file (default: from TARGET)."),
        json_path: Optional[Path] = typer.Option(None, "--json", help="Write the numbers as JSON here."),
        scene: Optional[Path] = typer.Option(None, "--scene", help="With TARGET S.xml#ID and -o: copy S.xml with the fit "
                                                                   "in place of BSDF ID."),
        out: Optional[Path] = typer.Option(None, "--out", "-o", help="With --all: output folder (default reports/fit); "
                                                                     "with --scene: the scene file to write."),
        quick: bool = typer.Option(False, "--quick", help="Tiny grid and few iterations (tests, a first look)."),
        image_fit: bool = typer.Option(True, "--image-fit/--no-image-fit", help="With --all: the image-space fit."),
        use_cache: bool = typer.Option(True, "--cache/--no-cache", help="Reuse fits of the same inputs "
                                                                        "($XDG_CACHE_HOME/phongvsphys/fits)."),
        quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress on stderr."),
        variant: Optional[str] = typer.Option(None, "--variant", help="Mitsuba variant (default: best available)."),
    ) -> None:
        """Fit Phong to a physical BSDF (cosine-weighted L2, Ngan et al. 2005); --all writes the table."""
        from ..fitting import FitSettings
        from ..fitting.cache import FitCache

        if all_targets and target is not None:
            raise UserError(f"fit: give either TARGET or --all, not both (got TARGET {target!r})")
        if not all_targets and target is None:
            raise UserError("fit: give a TARGET BSDF (e.g. 'roughconductor:alpha=0.1') or --all")
        grid_size = parse_grid("8x16x32" if quick and grid == "30x60x120" else grid)
        if quick and iterations == 150:
            iterations = 20
        if quick and restarts == 3:
            restarts = 2
        settings = FitSettings(iterations=iterations, restarts=restarts, learning_rate=learning_rate,
                               seed=seed, grid=grid_size, method=method).validate()
        cache = FitCache(enabled=use_cache)
        if all_targets:
            if xml is not None or json_path is not None or scene is not None:
                raise UserError("fit: --xml, --json and --scene are for one TARGET; --all writes under --out")
            run_fit_all(out or Path("reports/fit"), settings, quick, image_fit, variant, echo=typer.echo,
                        quiet=quiet, cache=cache)
        else:
            run_fit(target, lobe, settings, xml, json_path, variant, echo=typer.echo, scene=scene, out=out,
                    bsdf_id=bsdf_id, quiet=quiet, cache=cache)
