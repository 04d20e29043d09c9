"""Matplotlib figures of the BRDF analyses and fits (Agg backend; every figure as PNG and SVG).

Each function takes results of :mod:`phongvsphys.analysis` or :mod:`phongvsphys.fitting`,
overlays several BSDFs where that makes sense, labels its axes with units, and writes
``STEM.png`` and ``STEM.svg``, returning both paths. Colour curves are drawn for the mean
of the R, G, B channels (a neutral summary; the arrays keep all three channels).
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only, no display (and safe in tests / on servers)
import matplotlib.pyplot as plt  # noqa: E402
import matplotlib.ticker  # noqa: E402,F401  (plot_lobes' radial ticks)
import numpy as np  # noqa: E402

from .microfacet import phong_exponent_from_alpha  # noqa: E402

#: Dynamic range of the log-scale polar plots, in decades below the largest value.
LOG_DECADES = 4


#: Resolution of every PNG (SVG is resolution-free).
PNG_DPI = 150


def save_figure(fig, stem) -> list[Path]:
    """Write ``fig`` as ``stem.png`` (:data:`PNG_DPI`) and ``stem.svg``, both cropped to the
    figure's tight bounding box padded by :rc:`savefig.pad_inches`; close it; return both paths.

    Why not ``savefig(bbox_inches="tight")`` once per format: each such call lays out all the
    figure's text three times (a layout pass, the bounding box, the drawing), and text layout
    is most of what a figure costs (about 1.4 s for a four-panel lobe figure on 2 cores, more
    than the fit it shows). Here the figure is drawn once on the Agg canvas, the PNG is that
    drawing cropped to the bounding box measured on it (where an artist leaves the canvas,
    matplotlib's own crop of one more drawing: the canvas lacks it), and the SVG is drawn once
    with the layout that drawing found (the layout engine is switched off so that it is not redone).
    """
    stem = Path(stem)
    stem.parent.mkdir(parents=True, exist_ok=True)
    paths = [stem.with_suffix(".png"), stem.with_suffix(".svg")]
    fig.set_dpi(PNG_DPI)
    fig.canvas.draw()
    tight = fig.get_tightbbox(fig.canvas.get_renderer())
    box = tight.padded(plt.rcParams["savefig.pad_inches"])
    # The positions stay where the drawing's layout put them. None means "as the rcParams say",
    # which could install a fresh engine that lays the figure out again: no engine, whatever they say.
    with plt.rc_context({"figure.autolayout": False, "figure.constrained_layout.use": False}):
        fig.set_layout_engine(None)
    if not _write_cropped_png(fig, tight, box, paths[0]):
        fig.savefig(paths[0], dpi=PNG_DPI, bbox_inches=box)
    fig.savefig(paths[1], bbox_inches=box)
    plt.close(fig)
    return paths


def _write_cropped_png(fig, tight, box, path) -> bool:
    """Write the part of ``fig``'s Agg drawing inside ``box`` (inches; the padding beyond the
    canvas in the figure's face colour) as a PNG at ``path``; ``False`` (nothing written) when
    the ``tight`` bounding box of the artists leaves the canvas, whose drawing then lacks them,
    or when ``savefig`` would paint the page otherwise than the canvas (a ``savefig.facecolor``,
    ``edgecolor`` or ``transparent`` of the rcParams, or a face that is not opaque)."""
    from PIL import Image

    rc = plt.rcParams
    face = matplotlib.colors.to_rgba(fig.get_facecolor())
    if (rc["savefig.transparent"] or any(not (isinstance(rc[k], str) and rc[k] == "auto")
                                         for k in ("savefig.facecolor", "savefig.edgecolor")) or face[3] < 1.0):
        return False
    canvas = np.asarray(fig.canvas.buffer_rgba())
    height, width = canvas.shape[:2]
    dpi = fig.dpi
    x0, x1 = int(round(box.x0 * dpi)), int(round(box.x1 * dpi))
    top, bottom = height - int(round(box.y1 * dpi)), height - int(round(box.y0 * dpi))
    inside = (tight.x0 * dpi >= -1 and tight.y0 * dpi >= -1 and tight.x1 * dpi <= width + 1
              and tight.y1 * dpi <= height + 1)
    if not inside or x1 <= x0 or bottom <= top:
        return False
    out = np.empty((bottom - top, x1 - x0, 4), dtype=np.uint8)
    out[...] = [round(255 * c) for c in face]
    cy0, cy1, cx0, cx1 = max(top, 0), min(bottom, height), max(x0, 0), min(x1, width)
    out[cy0 - top:cy1 - top, cx0 - x0:cx1 - x0] = canvas[cy0:cy1, cx0:cx1]
    Image.fromarray(out, "RGBA").save(path, dpi=(dpi, dpi))
    return True


def short_label(label: str) -> str:
    """A BSDF label shortened for panel titles (the full one is in legends and data files)."""
    for long, short in (("distribution=", ""), ("roughconductor", "rcond"), ("roughplastic", "rplastic"),
                        ("diffuse_reflectance", "kd"), ("specular_reflectance", "ks"), ("material=", "")):
        label = label.replace(long, short)
    return label


def _grey(rgb: np.ndarray) -> np.ndarray:
    return np.mean(rgb, axis=-1)


def _colors(count: int):
    cmap = plt.get_cmap("tab10")
    return [cmap(i % 10) for i in range(count)]


# --------------------------------------------------------------------------------------
# Analysis views
# --------------------------------------------------------------------------------------

def plot_lobes(analyses, stem, log_scale: bool = False, with_cosine: bool = False) -> list[Path]:
    """Polar plots of the in-plane lobes, one panel per incidence angle, all BSDFs overlaid.

    Parameters: ``analyses`` list of :class:`~phongvsphys.analysis.BSDFAnalysis`; ``stem``
    output path without suffix; ``log_scale`` radial axis in decades (``LOG_DECADES`` shown);
    ``with_cosine`` plot ``f cos(theta_o)`` instead of ``f``.
    """
    first = analyses[0].lobe
    n_panels = len(first.theta_i_deg)
    # Half-discs: a short figure; room between panels so that one's 90 deg label does not
    # meet the next one's -90 deg.
    fig, axes = plt.subplots(1, n_panels, subplot_kw={"projection": "polar"}, figsize=(3.6 * n_panels, 3.0))
    axes = np.atleast_1d(axes)
    fig.subplots_adjust(wspace=0.35, left=0.04, right=0.98, top=0.80)
    quantity = "f cos(theta_o) [1/sr]" if with_cosine else "f [1/sr]"
    for panel, ax in enumerate(axes):
        values = [_grey((a.lobe.brdf_cos if with_cosine else a.lobe.brdf)[panel]) for a in analyses]
        top = max(float(np.nanmax(v)) for v in values) or 1.0
        for a, v, color in zip(analyses, values, _colors(len(analyses))):
            theta = np.radians(a.lobe.theta_o_deg)
            if log_scale:
                r = np.clip(np.log10(np.maximum(v, 1e-30) / top) + LOG_DECADES, 0.0, None)
            else:
                r = v
            ax.plot(theta, r, color=color, label=a.label, linewidth=1.3)
        theta_i = first.theta_i_deg[panel]
        ax.plot([-math.radians(theta_i)] * 2, [0, LOG_DECADES if log_scale else top], "k--", linewidth=0.8)
        ax.set_theta_zero_location("N")
        ax.set_theta_direction(-1)
        ax.set_thetamin(-90)
        ax.set_thetamax(90)
        if log_scale:
            ax.set_rlim(0, LOG_DECADES)
            ticks = np.arange(0, LOG_DECADES + 1, 2)  # every other decade: labels must not overlap
            ax.set_rticks(ticks)
            ax.set_yticklabels([f"{top * 10.0 ** (t - LOG_DECADES):.1g}" for t in ticks], fontsize=7)
        if not log_scale:  # three radial labels: the default six ran together along the baseline
            ax.yaxis.set_major_locator(matplotlib.ticker.MaxNLocator(3))
        ax.set_thetagrids(np.arange(-90, 91, 30), [f"{t:d}" for t in np.arange(-90, 91, 30)], fontsize=7)
        ax.tick_params(axis="y", labelsize=7)
        ax.set_title(f"theta_i = {theta_i:g} deg (dashed: incident)", fontsize=9)
    # one radial label, left of the first panel only (beside each, it ran into the next panel)
    axes[0].set_ylabel(quantity + (" (log)" if log_scale else ""), fontsize=8, labelpad=22)
    axes[0].legend(loc="upper left", bbox_to_anchor=(0.0, 0.05), fontsize=7)
    # the angle's name in the title: under each half-disc it ran into the radial tick labels
    fig.suptitle(f"In-plane lobes: {quantity}, {'log' if log_scale else 'linear'} scale, against theta_o [deg] "
                 f"(+ on the mirror side)", y=0.99)
    return save_figure(fig, stem)


def plot_albedo(analyses, stem) -> list[Path]:
    """Directional albedo versus incidence angle: MC with a 2-sigma band, quadrature dashed."""
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    for a, color in zip(analyses, _colors(len(analyses))):
        alb = a.albedo
        mean, err = _grey(alb.albedo), _grey(alb.stderr)
        ax.plot(alb.theta_i_deg, mean, color=color, label=f"{a.label} (MC)")
        ax.fill_between(alb.theta_i_deg, mean - 2 * err, mean + 2 * err, color=color, alpha=0.25)
        ax.plot(alb.theta_i_deg, _grey(alb.quadrature), color=color, linestyle="--", linewidth=0.9)
    ax.axhline(1.0, color="k", linewidth=0.8, linestyle=":")
    ax.set_xlabel("incidence angle theta_i [deg]")
    ax.set_ylabel("directional albedo [dimensionless]")
    ax.set_title("Directional albedo (band: MC +-2 s.e.; dashed: quadrature; >1 creates energy)", fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    return save_figure(fig, stem)


def plot_reciprocity(analyses, stem) -> list[Path]:
    """Relative reciprocity error over the outgoing hemisphere, per BSDF (rows) and theta_i (columns)."""
    n_i = len(analyses[0].reciprocity.theta_i_deg)
    # BSDFs across, incidence angles down: as wide as the page, never taller than a screen.
    fig, axes = plt.subplots(n_i, len(analyses), subplot_kw={"projection": "polar"}, layout="constrained",
                             figsize=(2.4 * len(analyses) + 1.0, 2.5 * n_i), squeeze=False)
    vmax = max(max(a.reciprocity.max_error for a in analyses), 1e-7)
    for row, a in enumerate(analyses):
        rec = a.reciprocity
        phi = np.radians(np.append(rec.phi_o_deg - 0.5 * (rec.phi_o_deg[1] - rec.phi_o_deg[0]), 360.0))
        theta = np.append(rec.theta_o_deg - 0.5 * (rec.theta_o_deg[1] - rec.theta_o_deg[0]), 89.0)
        for col in range(n_i):
            ax = axes[col, row]
            mesh = ax.pcolormesh(phi, theta, rec.relative_error[col], vmin=0.0, vmax=vmax, cmap="magma", shading="flat",
                                 rasterized=True)  # 2000+ polar cells: one image in the SVG, not a path each
            ax.set_title(f"{short_label(a.label)}\ntheta_i = {rec.theta_i_deg[col]:g} deg, "
                         f"max {rec.relative_error[col].max():.1e}",
                         fontsize=7)
            # few ticks: the default eight angle labels and four radii collided at this size
            # angle labels on the first panel only: beside each, one's 180 met the next one's 0
            ax.set_xticks(np.radians([0, 90, 180, 270]), ["0", "90", "180", "270"] if row == col == 0 else [])
            ax.set_yticks([30, 60], ["30", "60"] if row == col == 0 else [])
            ax.tick_params(labelsize=6)
            if row == 0:
                ax.set_ylabel("theta_o [deg] (radius)\nphi_o [deg] (angle)", fontsize=7, labelpad=18)
    fig.colorbar(mesh, ax=axes, label="relative error [1]", shrink=0.6)  # one scale (vmin, vmax shared)
    fig.suptitle("Reciprocity error |f(wi,wo) - f(wo,wi)| / mean(|f(wi,wo)|, |f(wo,wi)|)")
    return save_figure(fig, stem)


def plot_slices(analyses, stem) -> list[Path]:
    """BRDF Explorer image slices: log10 f over (theta_h, theta_d), one panel per BSDF."""
    count = len(analyses)
    # constrained: the suptitle and the colour bars had overlapped the panel titles
    # three across at most: six in a row were too small to read on a page
    cols = min(count, 3)
    rows = int(math.ceil(count / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.4 * cols, 3.0 * rows), squeeze=False, layout="constrained")
    for ax in axes.flat[count:]:
        ax.set_visible(False)
    for ax, a in zip(axes.flat, analyses):
        sl = a.slice
        grey = _grey(sl.brdf)
        img = np.log10(np.maximum(grey, 1e-6))
        im = ax.imshow(img, origin="lower", aspect="auto", cmap="inferno",
                       extent=(0.0, 90.0, 0.0, 90.0), vmin=np.nanmax(img) - LOG_DECADES, vmax=np.nanmax(img))
        ax.set_xlabel("theta_h [deg]")
        ax.set_ylabel("theta_d [deg]")
        ax.set_title(f"{short_label(a.label)}\nphi_d = {sl.phi_d_deg:g} deg", fontsize=8)
        fig.colorbar(im, ax=ax, label="log10 f [log10 1/sr]")
    fig.suptitle("Image slice (theta_h, theta_d)")
    return save_figure(fig, stem)


def _tonemap(radiance: np.ndarray, exposure: float) -> np.ndarray:
    """Linear radiance to displayable sRGB-ish values (scale, clip, gamma 2.2); NaN (off the object) -> dark blue."""
    img = np.clip(radiance * exposure, 0.0, 1.0) ** (1.0 / 2.2)
    off = ~np.isfinite(img).all(axis=-1)
    img[off] = (0.1, 0.1, 0.25)
    return img


def plot_spheres(analyses, stem) -> list[Path]:
    """Lit spheres: rows directional light and constant environment, one column per BSDF
    (across, so that the figure stays as short as the page whatever the number of BSDFs).

    Under the light each image is exposed so that its 99th-percentile radiance maps to white;
    under the environment white is the environment's own radiance 1 (a sphere brighter than
    that creates energy).
    """
    fig, axes = plt.subplots(2, len(analyses), figsize=(1.9 * len(analyses) + 0.6, 4.4), squeeze=False,
                             layout="constrained")
    for col, a in enumerate(analyses):
        for row, (image, what) in enumerate(((a.sphere.directional, "directional light, E = 1"),
                                             (a.sphere.environment, "constant environment, L = 1"))):
            ax = axes[row, col]
            finite = image[np.isfinite(image)]
            level = (float(np.percentile(finite, 99)) if finite.size else 1.0) if row == 0 else 1.0
            ax.imshow(_tonemap(image, 1.0 / max(level, 1e-6)), extent=(-1, 1, -1, 1))
            ax.set_title((f"{short_label(a.label)}\n" if row == 0 else "") + f"white = {level:.3g} W/(m^2 sr)",
                         fontsize=6)
            ax.set_xticks([])
            ax.set_yticks([])
            if col == 0:
                ax.set_ylabel(what, fontsize=7)
    fig.suptitle(f"Lit sphere (light towards {tuple(round(c, 2) for c in analyses[0].sphere.light_dir)})", fontsize=9)
    return save_figure(fig, stem)


def plot_intensity_curves(curves, stem) -> list[Path]:
    """The lecture's intensity plots: ``(cos phi)^n`` and its normalised form against phi."""
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.0))
    for n, raw, norm, color in zip(curves.exponents, curves.raw, curves.normalized, _colors(len(curves.exponents))):
        axes[0].plot(curves.angle_deg, raw, color=color, label=f"n = {n:g}")
        axes[1].semilogy(curves.angle_deg, np.maximum(norm, 1e-6), color=color, label=f"n = {n:g}")
    axes[0].set_ylabel("(cos phi)^n [dimensionless, k_s = 1]")
    axes[0].set_title("Lecture: specular term k_s (V.R)^n")
    axes[1].set_ylabel("(n+2)/(2 pi) (cos phi)^n [1/sr]")
    axes[1].set_ylim(1e-3, None)
    axes[1].set_title("Energy-normalised lobe (Lafortune & Willems 1994)")
    for ax in axes:
        ax.set_xlabel("angle phi between V and R [deg]")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    return save_figure(fig, stem)


def plot_analyses(analyses, curves, out_dir) -> list[Path]:
    """Every analysis figure for ``analyses`` (overlaid) and the lecture's ``curves`` under ``out_dir``."""
    out = Path(out_dir)
    paths: list[Path] = []
    for log_scale in (False, True):
        for with_cosine in (False, True):
            name = f"lobes_{'log' if log_scale else 'linear'}{'_cos' if with_cosine else ''}"
            paths += plot_lobes(analyses, out / name, log_scale, with_cosine)
    paths += plot_albedo(analyses, out / "albedo")
    paths += plot_reciprocity(analyses, out / "reciprocity")
    paths += plot_slices(analyses, out / "image_slice")
    paths += plot_spheres(analyses, out / "lit_sphere")
    paths += plot_intensity_curves(curves, out / "intensity_curves")
    return paths


# --------------------------------------------------------------------------------------
# Fits
# --------------------------------------------------------------------------------------

def plot_fit_lobes(target_lobe, fit_lobes, stem, title: str = "") -> list[Path]:
    """In-plane lobes of a target and of Phong fits/mappings (``fit_lobes``: {label: InPlaneLobe}), log scale."""
    n_panels = len(target_lobe.theta_i_deg)
    fig, axes = plt.subplots(1, n_panels, figsize=(4.0 * n_panels, 3.4), squeeze=False)
    for panel, ax in enumerate(axes[0]):
        ax.semilogy(target_lobe.theta_o_deg, np.maximum(_grey(target_lobe.brdf_cos[panel]), 1e-6), "k",
                    linewidth=2.0, label="target")
        for (label, lobe), color in zip(fit_lobes.items(), _colors(len(fit_lobes))):
            ax.semilogy(lobe.theta_o_deg, np.maximum(_grey(lobe.brdf_cos[panel]), 1e-6), color=color,
                        linewidth=1.1, label=label)
        top = float(np.max(_grey(target_lobe.brdf_cos[panel])))
        ax.set_ylim(max(top * 10.0 ** -LOG_DECADES, 1e-6), top * 3.0)
        ax.set_xlabel("theta_o [deg], + on the mirror side")
        ax.set_ylabel("f cos(theta_o) [1/sr]")
        # y=1: where matplotlib would place it (x labels below, no offset text on a log axis), without
        # its search over the tick labels on every drawing (a third of this figure's cost).
        ax.set_title(f"theta_i = {target_lobe.theta_i_deg[panel]:g} deg", fontsize=9, y=1.0)
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(title, fontsize=9)
    return save_figure(fig, stem)


def plot_residual_maps(residuals, stem) -> list[Path]:
    """Where the fit residual concentrates: its share per (theta_h, theta_d) bin, one panel per fit.

    ``residuals``: list of (label, :class:`~phongvsphys.fitting.ResidualMap`).
    """
    count = len(residuals)
    # Five across, small panels, axis labels on the outer panels only: a page shows the
    # figure about 1000 px wide, where 4-across panels with every label ran taller than a screen.
    cols = min(count, 5)
    rows = int(math.ceil(count / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(2.6 * cols, 2.2 * rows), squeeze=False, layout="constrained")
    for ax in axes.ravel()[count:]:
        ax.axis("off")
    for k, (ax, (label, res)) in enumerate(zip(axes.ravel(), residuals)):
        share = 100.0 * res.share
        im = ax.imshow(share, origin="lower", aspect="auto", cmap="viridis",
                       extent=(res.theta_h_edges[0], res.theta_h_edges[-1], res.theta_d_edges[0], res.theta_d_edges[-1]))
        if k // cols == rows - 1 or k + cols >= count:
            ax.set_xlabel("theta_h [deg]", fontsize=7)
        if k % cols == 0:
            ax.set_ylabel("theta_d [deg]", fontsize=7)
        ax.set_title(short_label(label), fontsize=6)
        ax.tick_params(labelsize=6)
        bar = fig.colorbar(im, ax=ax)
        bar.ax.tick_params(labelsize=6)
        if k % cols == cols - 1 or k == count - 1:
            bar.set_label("share of residual [%]", fontsize=6)
    fig.suptitle("Where the cosine-weighted squared residual of the fit lies")
    return save_figure(fig, stem)


def plot_exponent_vs_alpha(rows, stem) -> list[Path]:
    """Fitted exponents against alpha, with the analytic mapping, per lobe and distribution.

    ``rows``: fit-table rows (dicts with ``distribution``, ``alpha``, ``lobe``,
    ``fitted_exponent``, ``analytic_exponent``) of the ``roughconductor`` targets.
    """
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for ax, lobe in zip(axes, ("blinn", "phong")):
        for dist, color in zip(("beckmann", "ggx"), _colors(2)):
            sel = sorted((r for r in rows if r["lobe"] == lobe and r.get("distribution") == dist
                          and r.get("material") == "none"), key=lambda r: r["alpha"])
            if not sel:
                continue
            alpha = np.array([r["alpha"] for r in sel])
            ax.loglog(alpha, [r["fitted_exponent"] for r in sel], "o-", color=color, label=f"fit, {dist}")
        alpha = np.geomspace(0.04, 0.6, 50)
        analytic = phong_exponent_from_alpha(alpha, lobe)
        ax.loglog(alpha, analytic, "k--",
                  label="2/alpha^2 - 2" if lobe == "blinn" else "(2/alpha^2 - 2)/4")
        ax.set_xlabel("microfacet roughness alpha [dimensionless]")
        ax.set_ylabel("exponent n [dimensionless]")
        ax.set_title(f"{lobe} lobe", fontsize=9)
        ax.grid(alpha=0.3, which="both")
        ax.legend(fontsize=7)
    fig.suptitle("Fitted Phong exponent vs roughness (roughconductor with reflectance 1: Mitsuba's perfect conductor)")
    return save_figure(fig, stem)


def plot_error_bars(rows, stem) -> list[Path]:
    """Relative residual of the fit and of the analytic mapping, per target and lobe (bars)."""
    labels = sorted({r["target"] for r in rows}, key=lambda t: [r["target"] for r in rows].index(t))
    # Short target names, one y label for both panels, plain tick numbers: the long names
    # took half the figure and the two panels' y labels ran into each other.
    fig, axes = plt.subplots(2, 1, figsize=(max(8.0, 0.45 * len(labels)), 5.6), sharex=True, layout="constrained")
    x = np.arange(len(labels))
    for ax, lobe in zip(axes, ("blinn", "phong")):
        by_target = {r["target"]: r for r in rows if r["lobe"] == lobe}
        fit = [100.0 * by_target[t]["fit_relative_error"] if t in by_target else np.nan for t in labels]
        ana = [100.0 * by_target[t]["analytic_relative_error"] if t in by_target else np.nan for t in labels]
        ax.bar(x - 0.2, fit, 0.4, label="BRDF-space fit")
        ax.bar(x + 0.2, ana, 0.4, label="analytic mapping")
        ax.set_yscale("log")
        ax.yaxis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
        ax.yaxis.set_minor_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
        ax.tick_params(axis="y", which="both", labelsize=7)
        ax.set_title(f"{lobe} lobe", fontsize=9)
        ax.grid(alpha=0.3, axis="y", which="both")
        ax.legend(fontsize=7)
    fig.supylabel("relative cosine-weighted L2 error [%]", fontsize=9)
    axes[-1].set_xticks(x)
    axes[-1].set_xticklabels([short_label(t) for t in labels], rotation=60, ha="right", fontsize=7)
    axes[-1].set_xlabel("target BSDF")
    return save_figure(fig, stem)


def plot_loss_curves(histories, stem, title: str = "") -> list[Path]:
    """Loss against iteration for several runs (``histories``: {label: 1-D array})."""
    fig, ax = plt.subplots(figsize=(6.5, 4.0))
    for (label, loss), color in zip(histories.items(), _colors(len(histories))):
        ax.semilogy(np.arange(len(loss)), loss, color=color, label=label, linewidth=1.0)
    ax.set_xlabel("iteration")
    ax.set_ylabel("loss [relative squared error]")
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    return save_figure(fig, stem)


def plot_image_fit(images, stem, title: str = "") -> list[Path]:
    """Renders side by side (``images``: {label: (H, W, 3) linear radiance}), shared exposure."""
    count = len(images)
    fig, axes = plt.subplots(1, count, figsize=(3.3 * count, 3.4), squeeze=False)
    first = next(iter(images.values()))
    level = float(np.percentile(first, 99.5)) or 1.0
    for ax, (label, img) in zip(axes[0], images.items()):
        ax.imshow(_tonemap(img, 1.0 / level))
        ax.set_title(label, fontsize=7)
        ax.set_xlabel("x [pixels]", fontsize=7)
        ax.set_ylabel("y [pixels]", fontsize=7)
        ax.tick_params(labelsize=6)
    fig.suptitle(title, fontsize=9)
    return save_figure(fig, stem)
