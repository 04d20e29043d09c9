"""The BSDF test bench (`phongvsphys.verify`, `phongvsphys verify`): the phong plugin passes it;
each deliberately broken BSDF below fails the check that guards against its bug, with a
message that says what is wrong, and passes the others; Mitsuba's built-ins run through it;
the CLI's exit codes are 0 / 1 / 2.

The broken BSDFs are a Lambertian reflector ``f = k / pi`` (its own exact oracle: cosine
sampling, albedo k, reciprocal, gradient cos/pi) with one bug each.
"""

import json
import math
from pathlib import Path

import phongvsphys  # noqa: F401  (first: libLLVM choice)

import drjit as dr
import mitsuba as mi
import pytest

from phongvsphys import cli
from phongvsphys.verify import CHECK_NAMES, Sizes, Verification, verify
from phongvsphys.verify.specs import parse_spec

pytestmark = pytest.mark.usefixtures("private_cache")


# --------------------------------------------------------------------------------------
# A Lambertian Python BSDF, and its broken variants
# --------------------------------------------------------------------------------------

def lambert_class(bug: str | None = None):
    """A Lambertian ``mi.BSDF`` of reflectance ``k`` for the active variant, with ``bug``:
    ``wrong_pdf`` (pdf() and bs.pdf say uniform, sample() draws cosine-weighted),
    ``weight_without_cos`` (the weight is f / pdf, missing Mitsuba's cos(theta_o)),
    ``non_reciprocal`` (f grows with cos(theta_i)), ``nan_at_grazing`` (eval is NaN for
    cos(theta_i) < 1e-4), ``wrong_gradient`` (AD sees d f / d k twice too large)."""

    class Lambert(mi.BSDF):
        def __init__(self, props):
            mi.BSDF.__init__(self, props)
            self.k = mi.Float(props.get("k", 0.5))
            self.m_flags = mi.BSDFFlags.DiffuseReflection | mi.BSDFFlags.FrontSide
            self.m_components = [self.m_flags]

        def _brdf(self, si):
            k = dr.replace_grad(self.k, 2.0 * self.k) if bug == "wrong_gradient" else self.k
            f = k / math.pi * (dr.zeros(mi.Float, dr.width(si.wi)) + 1.0)
            if bug == "non_reciprocal":
                f = f * (0.5 + mi.Frame3f.cos_theta(si.wi))
            if bug == "nan_at_grazing":
                f = dr.select(mi.Frame3f.cos_theta(si.wi) < 1e-4, dr.nan, f)
            return f

        def _density(self, wo):
            if bug == "wrong_pdf":
                return mi.warp.square_to_uniform_hemisphere_pdf(wo)
            return mi.warp.square_to_cosine_hemisphere_pdf(wo)

        def eval(self, ctx, si, wo, active=True):
            up = (mi.Frame3f.cos_theta(si.wi) > 0) & (mi.Frame3f.cos_theta(wo) > 0)
            return mi.Color3f(dr.select(up, self._brdf(si) * mi.Frame3f.cos_theta(wo), 0.0))

        def pdf(self, ctx, si, wo, active=True):
            up = (mi.Frame3f.cos_theta(si.wi) > 0) & (mi.Frame3f.cos_theta(wo) > 0)
            return dr.select(up, self._density(wo), 0.0)

        def eval_pdf(self, ctx, si, wo, active=True):
            return self.eval(ctx, si, wo, active), self.pdf(ctx, si, wo, active)

        def sample(self, ctx, si, sample1, sample2, active=True):
            bs = dr.zeros(mi.BSDFSample3f)
            bs.wo = mi.warp.square_to_cosine_hemisphere(sample2)
            bs.pdf = self.pdf(ctx, si, bs.wo)
            bs.eta = 1.0
            bs.sampled_type = mi.UInt32(+mi.BSDFFlags.DiffuseReflection)
            bs.sampled_component = mi.UInt32(0)
            ok = active & (bs.pdf > 0)
            value = self.eval(ctx, si, bs.wo)
            if bug == "weight_without_cos":
                value = value / dr.maximum(mi.Frame3f.cos_theta(bs.wo), 1e-6)
            return bs, dr.select(ok, value / dr.select(ok, bs.pdf, 1.0), 0.0)

        def traverse(self, callback):
            callback.put("k", self.k, mi.ParamFlags.Differentiable)

        def parameters_changed(self, keys):
            pass

        def to_string(self):
            return f"Lambert[k={self.k}, bug={bug}]"

    return Lambert


def broken(bug: str | None, k: float = 0.5):
    """A ``lambert_class(bug)`` BSDF registered as ``verify_test_BUG`` and loaded with ``k``."""
    cls = lambert_class(bug)
    name = f"verify_test_{bug or 'lambert'}"
    mi.register_bsdf(name, lambda props: cls(props))
    return mi.load_dict({"type": name, "k": k})


def failed(result: Verification) -> set:
    return {name for name, check in result.checks.items() if not check.passed}


# --------------------------------------------------------------------------------------
# The phong plugin and the correct Lambertian pass every check
# --------------------------------------------------------------------------------------

@pytest.mark.slow
@pytest.mark.parametrize("lobe", ["phong", "blinn"])
def test_phong_plugin_passes_every_check(lobe):
    result = verify({"type": "phong", "lobe": lobe, "exponent": 40.0, "diffuse_reflectance": 0.3,
                     "specular_reflectance": 0.6})
    assert list(result.checks) == list(CHECK_NAMES)
    assert result.passed, [c.detail for c in result.failures]
    assert not any(c.skipped for c in result.checks.values())  # every check applies to phong
    assert result.checks["gradient"].data["parameters"][0]["parameter"] == "diffuse_reflectance.value"
    # The figures are what the checks claim: the normalised lobe conserves energy.
    assert result.checks["energy"].figure <= 1.0
    assert result.checks["chi2"].figure >= result.checks["chi2"].threshold


@pytest.mark.slow
def test_a_correct_python_bsdf_passes_and_its_albedo_is_k():
    result = verify(broken(None, k=0.7), quick=True)
    assert result.passed, [c.detail for c in result.failures]
    assert result.checks["energy"].figure == pytest.approx(0.7, abs=1e-5)  # cosine sampling: weight = k exactly


# --------------------------------------------------------------------------------------
# Each bug fails its own check, with its own message
# --------------------------------------------------------------------------------------

@pytest.mark.slow
@pytest.mark.parametrize("bug,k,check,words", [
    ("wrong_pdf", 0.5, "chi2", "sample() does not follow pdf()"),
    ("weight_without_cos", 0.3, "sample_weight", "weight vs eval()/pdf() differ"),
    ("non_reciprocal", 0.5, "reciprocity", "not reciprocal"),
    (None, 1.5, "energy", "energy gain: albedo 1.5"),
    ("nan_at_grazing", 0.5, "finite", "is NaN on 'grazing wi'"),
    ("wrong_gradient", 0.5, "gradient", "AD gradient wrong for k"),
])
def test_each_bug_fails_its_own_check(bug, k, check, words):
    result = verify(broken(bug, k), quick=True)
    assert not result.passed
    assert check in failed(result)
    assert words in result.checks[check].detail, result.checks[check].detail
    assert "\n" not in result.checks[check].detail
    # The other checks see nothing wrong, but for two knock-on effects: the weight without cos
    # (k / cos) may push the albedo estimate up, and a NaN weight is not eval/pdf either.
    allowed = {check} | {"weight_without_cos": {"energy"}, "nan_at_grazing": {"sample_weight"}}.get(bug, set())
    assert failed(result) <= allowed, [c.detail for c in result.failures]


@pytest.mark.slow
def test_the_failures_say_where():
    gain = verify(broken(None, 1.5), quick=True, checks=["energy"]).checks["energy"]
    assert gain.figure == pytest.approx(1.5, abs=1e-5) and gain.threshold < 1.01
    assert "theta_i = " in gain.detail
    grad = verify(broken("wrong_gradient"), quick=True, checks=["gradient"]).checks["gradient"]
    (param,) = grad.data["parameters"]
    assert param["ad"] == pytest.approx(2.0 * param["fd"], rel=1e-3)  # d/dk of k/pi cos, doubled
    pdf = verify(broken("wrong_pdf"), quick=True, checks=["chi2"]).checks["chi2"]
    assert pdf.figure < pdf.threshold and all(not t["passed"] for t in pdf.data["tests"])


@pytest.mark.slow
def test_a_raising_bsdf_fails_without_stopping_the_bench():
    class Raising(lambert_class()):
        def eval_pdf(self, ctx, si, wo, active=True):
            raise RuntimeError("eval_pdf exploded")

    mi.register_bsdf("verify_test_raising", lambda props: Raising(props))
    result = verify({"type": "verify_test_raising"}, quick=True, checks=["sample_weight", "chi2"])
    detail = result.checks["sample_weight"].detail
    assert not result.checks["sample_weight"].passed and "raised" in detail and "eval_pdf exploded" in detail
    assert result.checks["chi2"].passed  # sample() and pdf() do not call eval_pdf


# --------------------------------------------------------------------------------------
# Mitsuba's built-ins
# --------------------------------------------------------------------------------------

@pytest.mark.slow
@pytest.mark.parametrize("spec", ["diffuse", "roughconductor:alpha=0.2", "roughplastic", "principled"])
def test_mitsuba_builtins_run_through_the_bench(spec):
    result = verify(spec, quick=True)
    assert list(result.checks) == list(CHECK_NAMES)
    for check in result.checks.values():
        assert check.detail and "\n" not in check.detail
        assert check.skipped or check.figure is not None, check.detail
    # The BSDFs the bench finds nothing wrong with (see README, "Verify a BSDF").
    if spec in ("diffuse", "roughconductor:alpha=0.2"):
        assert result.passed, [c.detail for c in result.failures]
    # What every one of them gets right: reciprocity, energy, eval vs sample weight.
    for name in ("sample_weight", "reciprocity", "energy"):
        assert result.checks[name].passed, result.checks[name].detail


@pytest.mark.slow
def test_transmission_skips_reciprocity_with_the_reason():
    result = verify({"type": "roughdielectric", "alpha": 0.3}, quick=True, checks=["reciprocity"])
    check = result.checks["reciprocity"]
    assert check.skipped and check.passed and "transmits" in check.detail


def test_the_package_is_callable_as_the_issue_asks():
    assert phongvsphys.verify.verify is verify
    assert callable(phongvsphys.verify)


def test_spec_syntax_for_any_plugin():
    spec = parse_spec("principled:roughness=0.3,base_color=0.8/0.2/0.1,metallic=1")
    assert spec.plugin_dict == {"type": "principled", "roughness": 0.3,
                                "base_color": {"type": "rgb", "value": [0.8, 0.2, 0.1]}, "metallic": 1.0}
    assert parse_spec("roughconductor:alpha=0.2").plugin_dict["alpha"] == 0.2  # the checked inline form
    with pytest.raises(ValueError, match="'alpha' must be > 0"):
        parse_spec("roughconductor:alpha=-1")
    with pytest.raises(ValueError, match="expected KEY=VALUE"):
        parse_spec("principled:roughness")
    with pytest.raises(ValueError, match="neither a plugin name"):
        parse_spec("not a name:x=1")


# --------------------------------------------------------------------------------------
# The command
# --------------------------------------------------------------------------------------

def run(argv, capsys):
    status = cli.main(argv)
    captured = capsys.readouterr()
    return status, captured.out, captured.err


PLUGIN = '''
import mitsuba as mi
import sys
sys.path.insert(0, {folder!r})
from test_verify import lambert_class
cls = lambert_class({bug!r})
mi.register_bsdf("cli_test_bsdf", lambda props: cls(props))
'''


@pytest.mark.slow
def test_cli_exit_0_when_everything_passes_and_the_page(capsys, tmp_path):
    status, out, err = run(["verify", "diffuse:reflectance=0.6", "--quick", "-q", "-o", str(tmp_path / "v")], capsys)
    assert status == 0, err
    assert "1 of 1 BSDF(s) passed every check" in out
    for name in CHECK_NAMES:
        assert f"  {name}" in out
    page = (tmp_path / "v" / "index.html").read_text()
    assert "diffuse(reflectance=0.6)" in page and "chi-square" in page
    assert (tmp_path / "v" / "report.css").is_file() and (tmp_path / "v" / "albedo.png").is_file()
    data = json.loads((tmp_path / "v" / "verify.json").read_text())
    assert data["passed"] is True and set(data["bsdfs"][0]["checks"]) == set(CHECK_NAMES)


@pytest.mark.slow
def test_the_page_escapes_what_it_shows_and_lists_every_failure(tmp_path):
    from phongvsphys.verify.page import write_page

    nan = verify(broken("nan_at_grazing"), quick=True, label="<b>bold</b>", checks=["finite", "chi2"])
    write_page([nan], tmp_path)
    page = (tmp_path / "index.html").read_text()
    assert "<b>bold</b>" not in page and "&lt;b&gt;bold&lt;/b&gt;" in page
    assert "Every failure of <code>finite</code>" in page
    assert page.count("<li>") >= len(nan.checks["finite"].data["problems"]) >= 2


@pytest.mark.slow
def test_cli_exit_1_when_a_plugin_bsdf_fails_and_json(capsys, tmp_path):
    plugin = tmp_path / "plugin.py"
    plugin.write_text(PLUGIN.format(folder=str(Path(__file__).parent), bug="non_reciprocal"))
    status, out, err = run(["verify", "cli_test_bsdf:k=0.4", "--plugin", str(plugin), "--quick", "-q", "--json"],
                           capsys)
    assert status == 1, err
    data = json.loads(out)
    checks = data["bsdfs"][0]["checks"]
    assert data["passed"] is False and checks["reciprocity"]["status"] == "FAIL"
    assert checks["chi2"]["status"] == "pass" and data["bsdfs"][0]["spec"] == "cli_test_bsdf:k=0.4"


@pytest.mark.parametrize("argv,words", [
    (["verify", "roughconductor:alpha=-1"], "'alpha' must be > 0"),
    (["verify", "no_such_plugin_xyz:a=1", "--quick"], "no_such_plugin_xyz"),
    (["verify", "diffuse", "--plugin", "/nonexistent/plugin.py"], "--plugin '/nonexistent/plugin.py'"),
    (["verify", "missing_file.xml"], "missing_file.xml"),
])
def test_cli_bad_input_exits_2_with_one_line(argv, words, capsys):
    status, out, err = run(argv, capsys)
    assert status == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("phongvsphys: error: ") and words in lines[0], err
    assert "Traceback" not in err


def test_cli_a_raising_plugin_file_exits_2(capsys, tmp_path):
    plugin = tmp_path / "bad.py"
    plugin.write_text("raise ImportError('no such module: mylib')\n")
    status, out, err = run(["verify", "diffuse", "--plugin", str(plugin)], capsys)
    assert status == 2 and "raised ImportError: no such module: mylib" in err and len(err.strip().splitlines()) == 1


def test_sizes_quick_are_smaller():
    quick, full = Sizes.quick(), Sizes()
    assert quick.chi2_samples < full.chi2_samples and quick.queries < full.queries
    assert min(full.chi2_angles) == 0.0 and max(full.chi2_angles) >= 85.0  # a grazing angle


@pytest.mark.slow
def test_a_bsdf_of_a_scene_file_parses_before_any_variant_is_set():
    """``verify FILE.xml#ID`` parses its specs before it sets a variant: a BSDF with colour
    properties among the file's nodes must not be read as the (absent) variant's colour type
    (it raised std::bad_cast, a traceback, on the README's own command)."""
    import subprocess
    import sys

    code = ("from phongvsphys.bsdf_spec import parse_bsdf_spec\n"
            "import mitsuba as mi\n"
            "assert mi.variant() is None\n"
            "spec = parse_bsdf_spec('scenes/phong_spheres.xml#phong_red')\n"
            "print(spec)\n")
    done = subprocess.run([sys.executable, "-c", code], cwd=Path(__file__).resolve().parents[1],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "phong" in done.stdout
