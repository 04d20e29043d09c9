"""The ``analyze`` and ``fit`` commands: good runs at tiny sizes, bad input -> exit 2, one line."""

import json
import math
import re
import xml.etree.ElementTree as ET

import phongvsphys  # noqa: F401  (first: libLLVM choice)

import mitsuba as mi
import pytest

from phongvsphys import cli


pytestmark = pytest.mark.usefixtures("private_cache")  # conftest: each test its own cache


def run(argv, capsys):
    status = cli.main(argv)
    captured = capsys.readouterr()
    return status, captured.out, captured.err


def _undrawn_figures(analyses, curves, out_dir):
    """:func:`phongvsphys.plots.plot_analyses`' files (two of its names), written without drawing."""
    paths = [out_dir / f"{stem}.{suffix}" for stem in ("lobes_linear", "albedo") for suffix in ("png", "svg")]
    for path in paths:
        path.write_bytes(b"undrawn")
    return paths


@pytest.mark.slow
def test_analyze_overlays_bsdfs_and_writes_figures_and_data(tmp_path, capsys):
    out = tmp_path / "analyze"
    status, stdout, stderr = run(["analyze", "diffuse:reflectance=0.5", "phong:exponent=20,lobe=blinn",
                                  "--quick", "--out", str(out)], capsys)
    assert status == 0, stderr
    for name in ("lobes_linear", "lobes_log_cos", "albedo", "reciprocity", "image_slice", "lit_sphere",
                 "intensity_curves"):
        assert (out / f"{name}.png").stat().st_size > 1000
        assert (out / f"{name}.svg").read_text().lstrip().startswith("<?xml")
    assert len(list(out.glob("*.npz"))) == 2
    summary = json.loads((out / "summary.json").read_text())
    diffuse = summary["bsdfs"][0]
    assert diffuse["max_albedo"] == pytest.approx(0.5, rel=1e-5)
    assert diffuse["reciprocity_max_relative_error"] < 1e-4
    assert "diffuse(reflectance=0.5): albedo" in stdout
    # Not a terminal: one progress line per BSDF, then one for the figures.
    assert re.findall(r"^analyze (\d)/3: (.*) \(", stderr, re.M) == [
        ("1", "diffuse(reflectance=0.5)"), ("2", "phong(exponent=20,lobe=blinn)"), ("3", "figures")]


def test_fit_prints_parameters_and_writes_a_loadable_xml_snippet(tmp_path, capsys):
    xml, data = tmp_path / "fit.xml", tmp_path / "fit.json"
    status, stdout, stderr = run(["fit", "phong:exponent=30,lobe=blinn,diffuse_reflectance=0.2,specular_reflectance=0.3",
                                  "--quick", "--lobe", "both", "--xml", str(xml), "--json", str(data)], capsys)
    assert status == 0, stderr
    assert "[blinn]" in stdout and "[phong]" in stdout and "rel. error" in stdout
    rows = json.loads(data.read_text())
    assert [r["lobe"] for r in rows] == ["blinn", "phong"]
    # The first start of a phong target is its own mapping: the blinn fit is exact.
    assert rows[0]["fitted_exponent"] == pytest.approx(30.0, rel=1e-3)
    assert rows[0]["fit_relative_error"] < 1e-3
    # Both lobes: a <scene> holding one BSDF per lobe, ids ID_blinn and ID_phong; it loads when
    # included in a scene, and each BSDF is the fitted one.
    root = ET.parse(xml).getroot()
    ids = [element.get("id") for element in root.iter("bsdf")]
    assert root.tag == "scene" and [i.rsplit("_", 1)[1] for i in ids] == ["blinn", "phong"]
    scene = mi.load_string(f'<scene version="3.0.0"><include filename="{xml}"/>'
                           + "".join(f'<shape type="sphere"><ref id="{i}"/></shape>' for i in ids) + "</scene>")
    for shape, row in zip(scene.shapes(), rows):
        assert mi.traverse(shape.bsdf())["exponent.value"][0] == pytest.approx(row["fitted_exponent"], rel=1e-4)


@pytest.mark.slow
def test_fit_all_writes_table_and_figures(tmp_path, capsys, monkeypatch):
    """``fit --all`` on six of its fifteen targets (both distributions, a narrow and a wide
    lobe, a metal preset, a plastic: a third of the time; ``make report`` runs all of them)."""
    from phongvsphys.commands import fit as fit_command

    targets = [t for t in fit_command.ALL_TARGETS
               if t.endswith(("beckmann,alpha=0.05", "beckmann,alpha=0.3", "ggx,alpha=0.1", "ggx,alpha=0.5",
                              "material=Au")) or t.startswith("roughplastic:distribution=beckmann,alpha=0.1,")]
    assert len(targets) == 6, targets
    monkeypatch.setattr(fit_command, "ALL_TARGETS", tuple(targets))
    conductors = sum(t.startswith("roughconductor") for t in targets)
    out = tmp_path / "fit"
    status, stdout, stderr = run(["fit", "--all", "--quick", "--out", str(out)], capsys)
    assert status == 0, stderr
    table = json.loads((out / "fit_table.json").read_text())
    assert len(table["rows"]) == 2 * len(targets)
    assert {r["lobe"] for r in table["rows"]} == {"blinn", "phong"}
    for row in table["rows"]:
        if row["type"] != "roughconductor":
            continue
        alpha = row["alpha"]
        # The mapping: Beckmann, Walter et al. 2007, n = 2/alpha^2 - 2; GGX, the peak curvature
        # of its D, n = 4/alpha^2 - 4 (mapping.blinn_exponent_from_alpha). That is for the
        # half-vector lobe; a quarter of it for the mirror lobe ((V.R)^n ~ (N.H)^(4n) near the peak).
        walter = (2.0 / alpha ** 2 - 2.0) * (2.0 if row["distribution"] == "ggx" else 1.0)
        assert row["analytic_exponent"] == pytest.approx(walter if row["lobe"] == "blinn" else walter / 4, rel=1e-6)
        # A conductor's fit starts from the mapping (k_s = F0 > 0.05) and keeps its best
        # iterate: it is never worse than the mapping.
        assert row["fit_relative_error"] <= row["analytic_relative_error"] + 1e-9, row["target"]
        # Held to k_s <= 1, a Blinn fit to a narrow Beckmann lobe narrows the lobe to raise its peak.
        if row["lobe"] == "blinn" and row["distribution"] == "beckmann" and alpha <= 0.3:
            assert row["fitted_exponent"] > row["analytic_exponent"], row["target"]
    image = table["image_fit"]
    # The fitted render and the reference are independent Monte Carlo renders: their difference
    # carries at least the reference's own variance, half of the noise floor's (two renders of
    # the target), so the image fit cannot beat floor / sqrt(2) (0.6: margin for the estimate).
    assert image["noise_floor_relative_rmse"] > 0.0
    assert image["relative_rmse"] > 0.6 * image["noise_floor_relative_rmse"]
    assert math.isfinite(image["flip"]) and 0.0 < image["flip"] < 1.0
    # Not a terminal: one progress line per fit, the BRDF fits and the image fit.
    fits = 2 * len(targets) + 1
    assert len(re.findall(rf"^fit \d+/{fits}: ", stderr, re.M)) == fits
    markdown = (out / "fit_table.md").read_text()
    assert markdown.count("\n| roughconductor") == 2 * conductors and "Image-space fit" in markdown
    for name in ("exponent_vs_alpha", "errors", "residual_maps_blinn", "residual_maps_phong", "loss_curves",
                 "image_fit"):
        assert (out / f"{name}.png").exists() and (out / f"{name}.svg").exists()
    assert len(list((out / "lobes").glob("*.png"))) == len(targets)
    # A second run with nothing changed (what a second `make report` does): the table, every
    # figure and every fit are up to date, so nothing is fitted, drawn or written.
    # Any fit would call one of these two: make them fail, so that the check is of behaviour
    # (nothing is refitted), not of the machine's speed.
    from phongvsphys.commands import fit as fit_command

    def no_refit(*args, **kwargs):
        raise AssertionError("a second fit --all with nothing changed fitted again")

    monkeypatch.setattr(fit_command, "_fit_one_uncached", no_refit)
    monkeypatch.setattr(fit_command, "_image_fit_uncached", no_refit)
    before = {p: p.stat().st_mtime_ns for p in out.rglob("*") if p.is_file()}
    status, stdout, stderr = run(["fit", "--all", "--quick", "--out", str(out)], capsys)
    assert status == 0, stderr
    assert "up to date" in stdout
    assert {p: p.stat().st_mtime_ns for p in out.rglob("*") if p.is_file()} == before
    assert json.loads((out / "fit_table.json").read_text())["rows"] == table["rows"]


@pytest.mark.parametrize("argv, fragment", [
    (["analyze", "velvet:alpha=0.1"], "unknown BSDF type 'velvet'"),
    (["analyze", "diffuse:reflectance=abc"], "'reflectance' must be a number"),
    (["analyze", "missing_file.xml"], "no such file"),
    (["analyze", "diffuse", "--samples", "1"], "'--samples'"),
    (["fit"], "give a TARGET"),
    (["fit", "diffuse", "--all"], "either TARGET or --all"),
    (["fit", "roughconductor:alpha=0.1", "--lobe", "torrance"], "'--lobe' must be one of"),
    (["fit", "roughconductor:alpha=0.1", "--grid", "3x3"], "'--grid'"),
    (["fit", "roughconductor:alpha=-1"], "'alpha' must be > 0"),
    (["fit", "roughconductor:alpha=0.1", "--iterations", "0"], "'--iterations'"),
    (["fit", "--all", "--xml", "x.xml"], "--xml, --json and --scene are for one TARGET"),
])
def test_bad_input_exits_2_with_one_line_and_no_traceback(argv, fragment, capsys):
    status, stdout, stderr = run(argv, capsys)
    assert status == 2
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert len(lines) == 1, stderr
    assert lines[0].startswith("phongvsphys: error: ") and fragment in lines[0], lines[0]
    assert "Traceback" not in stderr + stdout


@pytest.mark.slow
def test_analyze_again_with_the_same_inputs_leaves_its_folder_and_any_change_analyses_again(tmp_path, capsys,
                                                                                          monkeypatch):
    """What a second ``make report`` does: an ``analyze`` whose folder holds the output of the
    same BSDFs, sizes, seed and code does nothing; another seed, a removed figure or
    ``--no-cache`` analyses again."""
    from phongvsphys import analysis, plots

    calls = []
    original = analysis.analyze_bsdf
    monkeypatch.setattr(analysis, "analyze_bsdf", lambda *a, **k: calls.append(1) or original(*a, **k))
    # The figures as files of their own names, undrawn: this test is about when analyze runs
    # (drawing them, 4 s a run, is test_analyze_overlays_bsdfs_and_writes_figures_and_data's).
    monkeypatch.setattr(plots, "plot_analyses", _undrawn_figures)
    out = tmp_path / "analyze"
    argv = ["analyze", "diffuse:reflectance=0.5", "--quick", "--out", str(out)]
    status, _, stderr = run(argv, capsys)
    assert status == 0, stderr
    assert len(calls) == 1
    before = {p: p.stat().st_mtime_ns for p in out.rglob("*") if p.is_file()}
    status, stdout, _ = run(argv, capsys)
    assert status == 0 and "up to date" in stdout and len(calls) == 1
    assert {p: p.stat().st_mtime_ns for p in out.rglob("*") if p.is_file()} == before
    status, _, _ = run(argv + ["--seed", "1"], capsys)
    assert status == 0 and len(calls) == 2
    next(out.glob("*.png")).unlink()
    status, _, _ = run(argv + ["--seed", "1"], capsys)
    assert status == 0 and len(calls) == 3
    status, _, _ = run(argv + ["--seed", "1", "--no-cache"], capsys)
    assert status == 0 and len(calls) == 4
