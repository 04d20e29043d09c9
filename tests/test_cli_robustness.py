"""Bad input and hostile conditions: one-line errors, exit status 2, no aborts, nothing damaged."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from phongvsphys import backend, cli, metrics, output
from phongvsphys.errors import VariantUnavailableError

ROOT = Path(__file__).resolve().parents[1]
POINT_SCENE = (ROOT / "scenes" / "lecture_point.xml").read_text()
SMALL = ["--spp", "2", "--size", "16"]


def run_cli(*args, env=None):
    """The CLI in a child process (an abort there cannot take the test runner with it)."""
    return subprocess.run([sys.executable, "-m", "phongvsphys.cli", *map(str, args)], capture_output=True,
                          text=True, timeout=600, cwd=ROOT, env={**os.environ, **(env or {})})


def one_error_line(stderr: str) -> str:
    """The one ``phongvsphys: error:`` line of ``stderr`` (progress lines may precede it)."""
    assert "Traceback" not in stderr, stderr
    errors = [line for line in stderr.splitlines() if line.startswith("phongvsphys: error: ")]
    assert len(errors) == 1, stderr
    return errors[0]


def test_flip_of_black_images_does_not_abort():
    """flip_evaluator terminates the process on a black reference; metrics.flip must not let it."""
    code = ("import numpy as np; from phongvsphys import metrics\n"
            "z = np.zeros((8, 8, 3), np.float32); b = z.copy(); b[2, 2] = 0.5\n"
            "print(metrics.flip(z, z)[1], metrics.flip(z, b)[1] > 0, metrics.flip(z + 1e-30, b)[1] > 0)")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["0.0", "True", "True"]


@pytest.mark.slow
def test_scene_without_lights_reports_instead_of_aborting(tmp_path):
    dark = tmp_path / "dark.xml"
    text = POINT_SCENE
    while "<emitter" in text:  # remove every emitter block
        start = text.index("<emitter")
        text = text[:start] + text[text.index("</emitter>", start) + len("</emitter>"):]
    dark.write_text(text)
    proc = run_cli("report", dark, *SMALL, "-o", tmp_path / "out")
    assert proc.returncode == 0, proc.stderr
    data = json.loads((tmp_path / "out" / "report.json").read_text())
    assert all(c["delta"]["flip"] == 0.0 for c in data["scenes"][0]["budget"]["chain"])  # black everywhere


@pytest.mark.parametrize("content, needle", [
    ("", "Parsing of XML file"),  # Mitsuba's parser names the file and the position
    ("<scene version='3.0.0'><shape", "Parsing of XML file"),
    (POINT_SCENE.replace('<float name="exponent"', '<float name="exponent" value="-5"/><!--', 1)
     .replace("</bsdf>", "--></bsdf>", 1), "exponent"),
])
def test_bad_scene_files_give_one_line(tmp_path, content, needle, capsys):
    scene = tmp_path / "bad.xml"
    scene.write_text(content)
    out = tmp_path / "out"
    assert cli.main(["report", str(scene), *SMALL, "--strict", "-o", str(out)]) == 2  # without: exit 1, on the page
    line = one_error_line(capsys.readouterr().err)
    assert needle in line and str(scene) in line
    assert not out.exists()  # a failed first run leaves no folder behind


def test_usage_errors_are_one_line(capsys):
    for argv, needle in ((["report", "--spp", "0"], "--spp"), (["bench", "--lights", "100000"], "--lights"),
                         (["report", "--seed", str(2 ** 40)], "--seed"), (["nosuchcommand"], "nosuchcommand")):
        assert cli.main(argv) == 2, argv
        assert needle in one_error_line(capsys.readouterr().err)


def test_failed_analyze_leaves_the_output_folder_as_it_was(tmp_path, capsys, monkeypatch):
    from phongvsphys import analysis
    out = tmp_path / "analyze"
    with output.staged_folder(out, "analyze") as previous:  # a previous run's output
        (previous / "summary.json").write_text("previous")
    real, calls = analysis.analyze_bsdf, []

    def fails_on_second_bsdf(*args, **kwargs):  # after the first BSDF's data file is written
        calls.append(1)
        if len(calls) == 2:
            raise ValueError("simulated failure half-way")
        return real(*args, **kwargs)

    monkeypatch.setattr(analysis, "analyze_bsdf", fails_on_second_bsdf)
    status = cli.main(["analyze", "--quick", "--out", str(out), "roughplastic:alpha=0.2", "diffuse"])
    assert status == 2 and len(calls) == 2
    one_error_line(capsys.readouterr().err)
    assert sorted(p.name for p in out.iterdir()) == [output.MANIFEST, "summary.json"]
    assert (out / "summary.json").read_text() == "previous"


def test_fit_checks_output_paths_before_fitting_and_keeps_files(tmp_path, capsys):
    keep = tmp_path / "keep.xml"
    keep.write_text("mine")
    folder = tmp_path / "a_folder"
    folder.mkdir()
    assert cli.main(["fit", "--quick", "roughconductor:alpha=0.2", "--xml", str(keep), "--json", str(folder)]) == 2
    assert "folder" in one_error_line(capsys.readouterr().err)
    assert keep.read_text() == "mine"


def test_tools_refuse_scalar_variants_clearly(capsys):
    with pytest.raises(VariantUnavailableError, match="llvm_ad_rgb"):
        backend.set_tool_variant("scalar_rgb")
    assert cli.main(["analyze", "--quick", "diffuse", "--variant", "scalar_rgb"]) == 2
    assert "scalar_rgb" in one_error_line(capsys.readouterr().err)


@pytest.mark.slow
def test_without_a_working_libllvm_commands_say_how_to_fix_it(tmp_path):
    proc = run_cli("analyze", "--quick", "diffuse", "--out", tmp_path / "a",
                   env={"DRJIT_LIBLLVM_PATH": str(tmp_path / "libLLVM-15.so"), "PHONGVSPHYS_VARIANT": "",
                        "XDG_CACHE_HOME": str(tmp_path / "cache")})
    assert proc.returncode == 2, proc.stderr
    # (drjit itself reports that it cannot load the library before phongvsphys says what to do.)
    assert "libllvm19" in one_error_line(proc.stderr)


@pytest.mark.slow
def test_corrupt_probe_cache_is_ignored(tmp_path, monkeypatch):
    cache = tmp_path / "phongvsphys" / "llvm-probe.json"
    cache.parent.mkdir(parents=True)
    for junk in ("[]", '"text"', "{not json", '{"key": "not a bool"}'):
        cache.write_text(junk)
        monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
        assert backend.probe_llvm("/nonexistent/libLLVM-99.so") is False
