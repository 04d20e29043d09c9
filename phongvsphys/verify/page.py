"""The HTML page of ``phongvsphys verify -o DIR``: every check of every BSDF, with its figures.

Writes, into a folder (the caller's staging folder, see :func:`phongvsphys.output.staged_folder`)::

    index.html        the page (Jinja2, autoescaped; the report's style sheet)
    report.css        that style sheet (phongvsphys/templates/report.css)
    verify.json       every check's figure, threshold, verdict and detail (strict JSON)
    lobes_log.png/svg in-plane lobes of all BSDFs, log scale (phongvsphys.plots.plot_lobes)
    albedo.png/svg    directional albedo against incidence (phongvsphys.plots.plot_albedo)
    NN_LABEL_chi2.png/svg  per BSDF: the chi-square histograms, observed, expected, difference
"""

from __future__ import annotations

import re
import time
from importlib import resources
from pathlib import Path

import numpy as np

from ..analysis import BSDFAnalysis
from ..output import relative_link, write_json_strict, write_text_atomic
from ..versions import PACKAGE_VERSION

TEMPLATE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>phongvsphys verify</title>
<link rel="stylesheet" href="./report.css">
</head>
<body>
<h1>BSDF test bench: {{ results|length }} BSDF(s)</h1>
<p class="meta">phongvsphys {{ facts.phongvsphys }} &middot; Mitsuba {{ facts.mitsuba }} &middot; Dr.Jit {{ facts.drjit }}
 &middot; variant <code>{{ facts.variant }}</code> &middot; seed {{ facts.seed }} &middot; {{ facts.sizes }} sizes
 &middot; {{ "%.1f"|format(facts.seconds) }} s &middot; <a href="./verify.json">verify.json</a></p>
<p>Each check compares a figure with a threshold: chi-square of <code>sample()</code> against <code>pdf()</code>
(smallest p-value, at least the Sidak-corrected 1% level); sample weight against <code>eval()/pdf()</code>
(largest relative difference); reciprocity; white furnace (largest directional albedo, at most 1 plus
4 standard errors); NaN/Inf/negative values (their number); AD gradient against finite differences
(largest relative difference); components and flags against what <code>sample()</code> reports.</p>
<table>
<tr><th class="text">BSDF</th>{% for name in names %}<th class="text">{{ name }}</th>{% endfor %}</tr>
{% for r in results %}
<tr><td class="text"><a href="#bsdf-{{ loop.index }}">{{ r.label }}</a></td>
{% for name in names %}{% set c = r.checks.get(name) %}
<td class="text {{ 'pass' if c and c.passed and not c.skipped else ('fail' if c else '') }}">{{ c.status if c else "-" }}</td>
{% endfor %}</tr>
{% endfor %}
</table>
{% if failures %}
<h2>Failures</h2>
<ul>
{% for label, c in failures %}<li><b>{{ label }}</b>, <code>{{ c.name }}</code>: {{ c.detail }}</li>
{% endfor %}
</ul>
{% endif %}
{% for fig in overview %}
<figure><img class="brdf-figure" src="{{ fig.src }}" alt="{{ fig.caption }}"><figcaption>{{ fig.caption }}</figcaption></figure>
{% endfor %}
{% for r in results %}
<section class="scene" id="bsdf-{{ loop.index }}">
<h2>{{ r.label }}</h2>
<p class="meta">{{ "passed every check" if r.passed else "FAILED" }} &middot; {{ "%.1f"|format(r.seconds) }} s</p>
<table>
<tr><th class="text">check</th><th class="text">verdict</th><th>figure</th><th>threshold</th><th>s</th><th class="text">detail</th></tr>
{% for c in r.checks.values() %}
<tr><td class="text"><code>{{ c.name }}</code></td>
<td class="text {{ 'pass' if c.passed and not c.skipped else ('fail' if not c.passed else '') }}">{{ c.status }}</td>
<td>{{ "%.4g"|format(c.figure) if c.figure is not none else "-" }}</td>
<td>{{ (c.sense ~ " " ~ "%.4g"|format(c.threshold)) if c.threshold is not none else "-" }}</td>
<td>{{ "%.1f"|format(c.seconds) }}</td><td class="text">{{ c.detail }}</td></tr>
{% endfor %}
</table>
{% for c in r.checks.values() if c.data.get("problems") %}
<p>Every failure of <code>{{ c.name }}</code>:</p>
<ul>{% for p in c.data["problems"] %}
<li>{% if p is mapping %}{{ p.quantity }} {{ p.kind }} on &lsquo;{{ p.queries }}&rsquo;: {{ p.count }} queries{% else %}{{ p }}{% endif %}</li>
{% endfor %}</ul>
{% endfor %}
{% if r.chi2 %}
<figure><img class="brdf-figure" src="{{ r.chi2 }}" alt="chi-square histograms of {{ r.label }}">
<figcaption>Chi-square test per incidence angle (rows): sampled directions (observed counts), the pdf
integrated over each cell (expected counts), and their difference; the domain is the sphere in
(cos theta, phi) about +y, so the plane of incidence runs along the middle row.</figcaption></figure>
{% endif %}
</section>
{% endfor %}
</body>
</html>
"""


def _slug(text: str) -> str:
    """A file-name-safe version of ``text`` (letters, digits, ``_-``; no dot, which would read as a suffix)."""
    return re.sub(r"[^A-Za-z0-9_-]+", "_", text).strip("_")[:60] or "bsdf"


def _facts(verifications, seed: int, quick: bool) -> dict:
    import drjit as dr
    import mitsuba as mi

    return {"phongvsphys": PACKAGE_VERSION, "mitsuba": mi.__version__, "drjit": dr.__version__,
            "variant": mi.variant(), "seed": int(seed), "sizes": "quick" if quick else "full",
            "seconds": float(sum(v.seconds for v in verifications))}


def plot_chi2(check, stem) -> list[Path]:
    """The chi-square histograms of a ``chi2`` :class:`~phongvsphys.verify.common.Check`: one row
    per incidence angle, columns observed, expected and observed - expected (PNG + SVG at ``stem``)."""
    from ..plots import plt, save_figure

    tests = check.data["tests"]
    fig, axes = plt.subplots(len(tests), 3, figsize=(12, 2.4 * len(tests) + 0.6), squeeze=False)
    for row, test in zip(axes, tests):
        observed, expected = test["observed"], test["expected"]
        top = max(float(np.max(observed)), float(np.max(expected)), 1e-12)
        diff = observed - expected
        span = max(float(np.max(np.abs(diff))), 1e-12)
        for ax, image, title, cmap, lo, hi in (
                (row[0], observed, "observed", "viridis", 0.0, top),
                (row[1], expected, "expected", "viridis", 0.0, top),
                (row[2], diff, "observed - expected", "coolwarm", -span, span)):
            shown = ax.imshow(image, cmap=cmap, vmin=lo, vmax=hi, aspect="auto", interpolation="nearest")
            fig.colorbar(shown, ax=ax, fraction=0.046)
            verdict = "pass" if test["passed"] else "FAIL"
            ax.set_title(f"theta_i = {test['theta_i_deg']:g} deg: {title} ({verdict}, p = {test['p_value']:.2g})",
                         fontsize=8)
            ax.set_xlabel("phi cell", fontsize=7)
            ax.set_ylabel("cos theta cell", fontsize=7)
    fig.suptitle(f"chi-square test of sample() against pdf(): {check.detail[:110]}", fontsize=9)
    fig.tight_layout()
    return save_figure(fig, stem)


def _analyses(verifications) -> tuple[list, list]:
    """``BSDFAnalysis`` objects (lobe and albedo only) for the plots of :mod:`phongvsphys.plots`."""
    lobes, albedos = [], []
    for v in verifications:
        energy = v.checks.get("energy")
        albedo = energy.data.get("albedo") if energy is not None else None
        item = BSDFAnalysis(v.label, v.analysis, albedo, None, None, None)
        if v.analysis is not None:
            lobes.append(item)
        if albedo is not None:
            albedos.append(item)
    return lobes, albedos


def write_page(verifications, folder: Path, seed: int = 0, quick: bool = False) -> Path:
    """Write the page of ``verifications`` (a list of :class:`~phongvsphys.verify.common.Verification`)
    into ``folder`` (see the module docstring); ``seed``/``quick`` are shown. Returns index.html's path."""
    from jinja2 import Environment, select_autoescape

    from ..plots import plot_albedo, plot_lobes

    folder = Path(folder)
    started = time.perf_counter()
    lobes, albedos = _analyses(verifications)
    overview = []
    if lobes:
        plot_lobes(lobes, folder / "lobes_log", log_scale=True)
        overview.append({"src": relative_link("lobes_log.png"), "caption": "In-plane lobes f [1/sr], log scale"})
    if albedos:
        plot_albedo(albedos, folder / "albedo")
        overview.append({"src": relative_link("albedo.png"),
                         "caption": "Directional albedo (the energy check's estimate): above 1 creates energy"})
    results = []
    for index, v in enumerate(verifications):
        chi2 = v.checks.get("chi2")
        src = None
        if chi2 is not None and chi2.data.get("tests"):
            name = f"{index:02d}_{_slug(v.label)}_chi2"
            plot_chi2(chi2, folder / name)
            src = relative_link(f"{name}.png")
        results.append({"label": v.label, "passed": v.passed, "seconds": v.seconds, "checks": v.checks, "chi2": src})
    names = list(dict.fromkeys(n for v in verifications for n in v.checks))
    failures = [(v.label, c) for v in verifications for c in v.failures]
    env = Environment(autoescape=select_autoescape(default=True, default_for_string=True))
    html = env.from_string(TEMPLATE).render(results=results, names=names, failures=failures, overview=overview,
                                            facts=_facts(verifications, seed, quick))
    css = resources.files("phongvsphys").joinpath("templates", "report.css").read_text(encoding="utf-8")
    write_text_atomic(folder / "report.css", css)
    write_json_strict(folder / "verify.json", {"bsdfs": [v.summary() for v in verifications],
                                               "passed": all(v.passed for v in verifications),
                                               "page_seconds": time.perf_counter() - started})
    return write_text_atomic(folder / "index.html", html)
