"""The report page as a reader meets it: contents that lead somewhere, a caption on every
figure, stand-ins as Mitsuba XML, no machine's paths, output others can read.

Tiny renders (16 px, 4 spp) of one scene: these tests check the page, not image quality.
"""

import os
import re
import shutil
from html.parser import HTMLParser
from pathlib import Path

import mitsuba as mi
import numpy as np
import pytest

import phongvsphys
from phongvsphys.output import staged_folder
from phongvsphys.report import build_report
from phongvsphys.report_sections import describe_residual, stand_in_xml

ROOT = Path(__file__).resolve().parents[1]
SPHERES = ROOT / "scenes" / "phong_spheres.xml"


@pytest.fixture(autouse=True, scope="module")
def _variant():
    phongvsphys.set_variant("llvm_ad_rgb")


class Page(HTMLParser):
    """The page's ids, links, images (with their alt text) and figures (with or without a caption)."""

    def __init__(self, html: str):
        super().__init__()
        self.ids, self.links, self.images, self.figures, self.texts = set(), [], [], [], []
        self._open_figures = []
        self.feed(html)

    def handle_starttag(self, tag, attrs):
        attrs = dict(attrs)
        if "id" in attrs:
            self.ids.add(attrs["id"])
        if tag == "a" and "href" in attrs:
            self.links.append(attrs["href"])
        if tag == "img":
            self.images.append(attrs)
        if tag == "figure":
            self._open_figures.append({"caption": False})
        if tag == "figcaption" and self._open_figures:
            self._open_figures[-1]["caption"] = True

    def handle_endtag(self, tag):
        if tag == "figure" and self._open_figures:
            self.figures.append(self._open_figures.pop())

    def handle_data(self, data):
        self.texts.append(data)


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """A report of the spheres, given by an absolute path outside the working folder, with
    an ``analyze`` and a ``fit`` figure beside it; built under umask 022."""
    base = tmp_path_factory.mktemp("page")
    scene = base / "scenes" / "spheres.xml"
    scene.parent.mkdir()
    shutil.copy(SPHERES, scene)
    out = base / "out"
    with staged_folder(out / "analyze", "analyze") as analyze:
        for name in ("albedo", "lit_sphere"):
            mi.util.write_bitmap(str(analyze / f"{name}.png"), np.zeros((4, 4, 3), np.float32), write_async=False)
    with staged_folder(out / "fit", "fit") as fit:
        mi.util.write_bitmap(str(fit / "errors.png"), np.zeros((4, 4, 3), np.float32), write_async=False)
    old = os.umask(0o022)
    try:
        data = build_report([str(scene)], out, size=16, spp=4)
    finally:
        os.umask(old)
    return {"out": out, "data": data, "base": base, "html": (out / "index.html").read_text(encoding="utf-8")}


@pytest.mark.slow
def test_contents_links_lead_to_sections_that_exist(built):
    page = Page(built["html"])
    anchors = [link[1:] for link in page.links if link.startswith("#")]
    assert {"scenes", "scene-1", "brdf", "fit", "reproduce"} <= set(anchors)
    assert [a for a in anchors if a not in page.ids] == []


@pytest.mark.slow
def test_every_figure_has_a_caption_and_no_image_is_described_by_its_file_name(built):
    page = Page(built["html"])
    assert len(page.figures) >= 3 + 3  # the renders and the compare widget, the analyze and fit figures
    assert all(f["caption"] for f in page.figures)
    for image in page.images:
        alt = image.get("alt", "")
        assert alt.strip() and not re.search(r"\.(png|svg|exr)\b|^\.?/", alt), image
    assert "Lit spheres, one column per BSDF" in built["html"]  # the analyze figure's own caption


@pytest.mark.slow
def test_the_page_holds_no_absolute_path(built):
    html, base = built["html"], built["base"]
    # where the test's folder shows, it is the tail of a relative path (../../tmp/...)
    assert not re.search(r"(?<!\.\.)" + re.escape(str(base)), html)
    page = Page(html)
    for image in page.images:
        assert image["src"].startswith("./"), image
    assert os.path.relpath(built["base"] / "scenes" / "spheres.xml") in html


@pytest.mark.slow
def test_output_is_readable_by_others_unless_the_umask_says_otherwise(built, tmp_path):
    out = built["out"]
    for path in [out, *out.rglob("*")]:
        if path.is_relative_to(out / "analyze") or path.is_relative_to(out / "fit"):
            continue  # the other commands' output (staged here by the test)
        mode = path.stat().st_mode & 0o777
        assert mode == (0o755 if path.is_dir() else 0o644), (path, oct(mode))
    old = os.umask(0o077)
    try:
        build_report([str(SPHERES)], tmp_path / "private", size=8, spp=1)
    finally:
        os.umask(old)
    modes = {p.stat().st_mode & 0o777 for p in [tmp_path / "private", *(tmp_path / "private").rglob("*")]}
    assert modes <= {0o700, 0o600}


def test_a_stand_in_is_the_mitsuba_xml_of_its_dictionary_rounded():
    """The snippet loads in Mitsuba and evaluates as the dictionary it shows (to its rounding)."""
    phongvsphys.set_variant("scalar_rgb")
    plugin = {"type": "blendbsdf", "weight": 0.3000000945590988,
              "diffuse": {"type": "diffuse", "reflectance": {"type": "rgb", "value": [0.857143006989326, 0.1428571, 0.1428571]}},
              "specular": {"type": "roughconductor", "distribution": "beckmann", "alpha": 0.21821789023599236,
                           "specular_reflectance": {"type": "rgb", "value": [1.0, 1.0, 1.0]}}}
    try:
        text = stand_in_xml("phong_red", plugin)
        assert text.startswith('<bsdf type="blendbsdf" id="phong_red"')
        assert not re.search(r"\d\.\d{5,}", text) and "0.8571" in text and "0.2182" in text
        shown = mi.load_string(text.replace(' id="phong_red"', ' version="3.0.0"'))
        original = mi.load_dict(plugin)
        ctx = mi.BSDFContext()
        for theta_i, theta_o in ((10, 20), (45, -40), (70, -70)):
            si = mi.SurfaceInteraction3f()
            si.wi = mi.Vector3f(np.sin(np.radians(theta_i)), 0, np.cos(np.radians(theta_i)))
            si.sh_frame = mi.Frame3f(mi.Vector3f(0, 0, 1))
            wo = mi.Vector3f(np.sin(np.radians(theta_o)), 0, np.cos(np.radians(theta_o)))
            a, b = np.array(shown.eval(ctx, si, wo)), np.array(original.eval(ctx, si, wo))
            assert np.allclose(a, b, rtol=2e-3), (theta_i, theta_o, a, b)
    finally:
        phongvsphys.set_variant("llvm_ad_rgb")
    assert stand_in_xml("x", "scene:x.physical") == "scene:x.physical"  # the scene's own BSDF, by name


def test_a_phong_stand_in_is_written_too_and_loads_as_its_dictionary():
    """A physical material's Phong stand-in: Mitsuba's writer cannot write the Python plugin's
    node (it crashed the report on metal_grazing); the element written from the dictionary
    loads and evaluates as the dictionary does."""
    phongvsphys.set_variant("llvm_ad_rgb")  # the report's variant, where the writer fails on phong
    plugin = {"type": "phong", "diffuse_reflectance": {"type": "rgb", "value": [0.05, 0.04, 0.03]},
              "specular_reflectance": {"type": "rgb", "value": [0.9, 0.7, 0.31234567]}, "exponent": 123.456789,
              "lobe": "blinn", "normalized": True}
    text = stand_in_xml("gold", plugin)
    assert text.startswith('<bsdf type="phong" id="gold"') and "0.3123" in text and "123.5" in text
    shown = mi.load_string(text.replace(' id="gold"', ' version="3.0.0"'))
    original = mi.load_dict(plugin)
    ctx = mi.BSDFContext()
    for theta_i, theta_o in ((10, -12), (45, -40)):
        si = mi.SurfaceInteraction3f()
        si.wi = mi.Vector3f(float(np.sin(np.radians(theta_i))), 0.0, float(np.cos(np.radians(theta_i))))
        si.sh_frame = mi.Frame3f(mi.Vector3f(0.0, 0.0, 1.0))
        wo = mi.Vector3f(float(np.sin(np.radians(theta_o))), 0.0, float(np.cos(np.radians(theta_o))))
        a, b = (np.array(bsdf.eval(ctx, si, wo)).ravel() for bsdf in (shown, original))
        assert np.allclose(a, b, rtol=2e-3), (theta_i, theta_o, a, b)


def test_a_residual_reads_rounded_with_round_off_as_zero():
    text = describe_residual({"albedo": {"diffuse": [0.0, -8.8e-09, 0.0], "total": [0.01234567, 0.5, 1.0]}})
    assert text == "albedo diffuse 0/0/0; albedo total 0.0123/0.5/1"


@pytest.mark.slow
def test_the_recorded_command_writes_the_same_report_again(built, tmp_path, monkeypatch):
    """report.json's command line, run as it is (from the folder it ran in) into another
    folder, gives the same figures: every setting it needs is on it."""
    import shlex

    from phongvsphys import cli

    command = built["data"]["command"]
    assert shlex.split(command["line"]) == command["argv"] and command["argv"][:2] == ["phongvsphys", "report"]
    assert f"<pre class=\"command\">{command['line']}</pre>" in built["html"]
    argv = list(command["argv"][1:])  # after the program name
    argv[argv.index("--out") + 1] = str(tmp_path / "again")
    assert set(argv) >= {"--size", "16", "--spp", "4", "--seed", "0", "--variant", "llvm_ad_rgb"}
    assert cli.main(argv) == 0
    again = __import__("json").loads((tmp_path / "again" / "report.json").read_text())
    first, second = built["data"]["scenes"][0]["budget"], again["scenes"][0]["budget"]
    assert [c["delta"] for c in first["chain"]] == [c["delta"] for c in second["chain"]]
    assert again["settings"] == {**built["data"]["settings"]}


def test_the_licence_and_citation_match_the_package():
    import tomllib

    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert project["license"] == "BSD-3-Clause"
    licence = (ROOT / "LICENSE").read_text()
    assert licence.startswith("BSD 3-Clause License") and "Neither the name of the copyright holder" in licence
    citation = {}
    for line in (ROOT / "CITATION.cff").read_text().splitlines():  # top-level "key: value" lines
        key, sep, value = line.partition(": ")
        if sep and not line.startswith(" "):
            citation[key] = value.strip().strip('"')
    assert citation["cff-version"] == "1.2.0" and citation["license"] == project["license"]
    assert citation["version"] == project["version"] and citation["type"] == "software"
