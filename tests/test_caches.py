"""The caches are keyed by the source of the code that fills them (issue 21, item 7): an edit of
that code is a miss, an edit elsewhere is not; the package's version number, which never
changes between commits, decides nothing."""

import shutil
from pathlib import Path

import pytest

from phongvsphys import versions

PACKAGE = Path(__file__).resolve().parents[1] / "phongvsphys"


@pytest.fixture
def package_copy(tmp_path):
    copy = tmp_path / "phongvsphys"
    shutil.copytree(PACKAGE, copy, ignore=shutil.ignore_patterns("__pycache__"))
    return copy


def _append(path: Path, text: str) -> None:
    path.write_text(path.read_text(encoding="utf-8") + text, encoding="utf-8")


@pytest.mark.slow
def test_the_source_hash_follows_the_code_a_module_imports_and_nothing_else(package_copy):
    before = versions.source_hash("phongvsphys.albedo", package_dir=package_copy)
    assert versions.source_hash("phongvsphys.albedo", package_dir=package_copy) == before
    # The report is no part of what measures an albedo: editing it changes nothing.
    _append(package_copy / "report.py", "\n# an edit of the report\n")
    assert versions.source_hash("phongvsphys.albedo", package_dir=package_copy) == before
    # The albedo's own code and what it imports (microfacet) do.
    _append(package_copy / "microfacet.py", "\n# an edit of the roughness maths\n")
    after = versions.source_hash("phongvsphys.albedo", package_dir=package_copy)
    assert after != before
    _append(package_copy / "albedo.py", "\n# an edit of the measurement\n")
    assert versions.source_hash("phongvsphys.albedo", package_dir=package_copy) not in (before, after)


@pytest.mark.slow
def test_a_function_level_import_counts_and_a_lazy_export_of_the_root_does_not(package_copy):
    """The fits import the plugin's model inside functions: that counts. The root package's
    lazy exports (``phongvsphys.budget``) do not make every module part of every hash."""
    fits = versions.source_hash("phongvsphys.fitting", package_dir=package_copy)
    _append(package_copy / "model" / "lobes.py", "\n# an edit of a lobe\n")
    assert versions.source_hash("phongvsphys.fitting", package_dir=package_copy) != fits
    albedo = versions.source_hash("phongvsphys.albedo", package_dir=package_copy)
    _append(package_copy / "error_budget.py", "\n# an edit of the budget\n")
    assert versions.source_hash("phongvsphys.albedo", package_dir=package_copy) == albedo


def test_an_unknown_module_is_an_error():
    with pytest.raises(ValueError, match="phongvsphys.nothing"):
        versions.source_hash("phongvsphys.nothing")


def test_the_fit_cache_key_changes_with_the_fits_source(monkeypatch):
    from phongvsphys.fitting import cache

    monkeypatch.setattr(cache, "source_hash", lambda *roots: "one")
    first = cache.cache_key("fit", target="diffuse")
    monkeypatch.setattr(cache, "source_hash", lambda *roots: "two")
    assert cache.cache_key("fit", target="diffuse") != first


def test_a_measured_albedo_is_measured_again_after_its_code_changed(tmp_path, monkeypatch):
    from phongvsphys import albedo

    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    calls = []

    def measure():
        calls.append(1)
        return 0.25, 0.5

    monkeypatch.setattr(albedo, "source_hash", lambda *roots: "one")
    assert albedo._MeasuredAlbedos().get("probe", measure, count=2) == [0.25, 0.5]
    assert albedo._MeasuredAlbedos().get("probe", measure, count=2) == [0.25, 0.5] and len(calls) == 1
    monkeypatch.setattr(albedo, "source_hash", lambda *roots: "two")
    assert albedo._MeasuredAlbedos().get("probe", measure, count=2) == [0.25, 0.5] and len(calls) == 2


def test_a_sweep_point_is_keyed_by_the_budgets_source(tmp_path, monkeypatch):
    """A sweep's points are keyed by the source of the code that computes them: the same spec
    gives other keys once that code changed, so a rerun recomputes instead of reusing."""
    import phongvsphys.sweep.spec as sweep_spec
    from phongvsphys.sweep import load_spec

    path = tmp_path / "spec.toml"
    path.write_text('[base]\nprobe = "sphere_on_floor"\nmaterial = "roughconductor"\n[axes]\nalpha = [0.1, 0.2]\n')
    spec = load_spec(path)
    assert versions.source_hash(*sweep_spec.POINT_SOURCES)  # the modules it names exist
    keys = {}
    for code in ("one", "two"):
        monkeypatch.setattr(versions, "source_hash", lambda *roots, code=code: code)
        keys[code] = [p.key for p in spec.points()]
    assert len(set(keys["one"])) == 2 and set(keys["one"]).isdisjoint(keys["two"])
