"""Variant selection and the libLLVM guard: never an abort, always a clear choice."""

import os
import subprocess
import sys
import textwrap

import mitsuba as mi
import pytest

import phongvsphys
from phongvsphys import backend


def run_child(code, **env):
    """Run Python code in a fresh interpreter with extra environment variables."""
    full_env = {**os.environ, **env}
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], env=full_env,
                          capture_output=True, text=True, timeout=300)


def test_set_variant_returns_name_and_registers_phong():
    assert phongvsphys.set_variant("llvm_ad_rgb") == "llvm_ad_rgb"
    assert mi.variant() == "llvm_ad_rgb"
    assert mi.load_dict({"type": "phong"}) is not None


def test_switching_variants_back_and_forth_keeps_phong_working():
    for name in ("scalar_rgb", "llvm_ad_rgb", "llvm_ad_mono", "scalar_rgb", "llvm_ad_rgb"):
        assert phongvsphys.set_variant(name) == name
        bsdf = mi.load_dict({"type": "phong", "exponent": 5.0})
        assert bsdf.variant_name() == name


def test_unknown_variant_lists_available_ones():
    with pytest.raises(ValueError) as info:
        phongvsphys.set_variant("llvm_ad_rgbb")
    message = str(info.value)
    assert "llvm_ad_rgbb" in message and "llvm_ad_rgb" in message and "scalar_rgb" in message


def test_environment_variable_overrides_default(monkeypatch):
    monkeypatch.setenv("PHONGVSPHYS_VARIANT", "llvm_ad_mono")
    assert backend.default_variant() == "llvm_ad_mono"
    assert phongvsphys.set_variant() == "llvm_ad_mono"


@pytest.mark.needs_new_llvm
def test_default_variant_here_is_a_jit_variant():
    # This machine has a working libLLVM (the set-up installs libllvm19): the default must use it.
    assert backend.llvm_status().usable, backend.llvm_status().reason
    assert backend.default_variant(warn=False) in ("llvm_ad_rgb", "cuda_ad_rgb")


def test_probe_rejects_a_missing_library_without_dying():
    assert backend.probe_llvm("/nonexistent/libLLVM-99.so") is False


@pytest.mark.needs_drjit_1_5
@pytest.mark.needs_llvm_pair
def test_probe_verdicts_match_drjit_requirements():
    """drjit 1.5 aborts on libLLVM 14/15: the probe must reject those and accept a newer one."""
    verdicts = {lib: backend.probe_llvm(lib) for lib in backend._candidate_libraries()}
    assert any(verdicts.values()), verdicts
    for lib, ok in verdicts.items():
        if backend._llvm_major(lib) in (14, 15):
            assert ok is False, lib


@pytest.mark.slow
def test_bad_user_libllvm_falls_back_to_scalar_with_warning(tmp_path):
    bogus = tmp_path / "libLLVM-15.so"
    bogus.write_bytes(b"not a library")
    proc = run_child("""
        import warnings
        warnings.simplefilter("always")
        import phongvsphys
        with warnings.catch_warnings(record=True) as caught:
            name = phongvsphys.set_variant()
        print("VARIANT", name)
        print("WARN", [str(w.message) for w in caught])
        import mitsuba as mi
        print("OK", mi.load_dict({"type": "phong"}) is not None)
        try:
            phongvsphys.set_variant("llvm_ad_rgb")
        except RuntimeError as e:
            print("REFUSED", e)
    """, DRJIT_LIBLLVM_PATH=str(bogus), XDG_CACHE_HOME=str(tmp_path / "cache"), PHONGVSPHYS_VARIANT="")
    assert proc.returncode == 0, proc.stderr
    assert "VARIANT scalar_rgb" in proc.stdout
    assert "DRJIT_LIBLLVM_PATH" in proc.stdout and "libllvm19" in proc.stdout
    assert "OK True" in proc.stdout
    assert "REFUSED" in proc.stdout


def test_aborting_libllvm_is_never_loaded():
    """With only a libLLVM that aborts drjit named, the process survives and refuses LLVM."""
    bad = [lib for lib in backend._candidate_libraries() if backend._llvm_major(lib) in (14, 15)]
    target = bad[0] if bad else "/nonexistent/libLLVM-15.so"
    proc = run_child("""
        import phongvsphys
        print("VARIANT", phongvsphys.set_variant())
    """, DRJIT_LIBLLVM_PATH=target, PHONGVSPHYS_VARIANT="")
    assert proc.returncode == 0, proc.stderr
    assert "VARIANT scalar_rgb" in proc.stdout
    assert "LLVM ERROR" not in proc.stderr


@pytest.mark.slow
@pytest.mark.needs_new_llvm
def test_automatic_choice_skips_aborting_default(tmp_path):
    """Without DRJIT_LIBLLVM_PATH the package finds a working libLLVM and renders in llvm_ad_rgb."""
    proc = run_child("""
        import os, phongvsphys
        name = phongvsphys.set_variant()
        import mitsuba as mi, drjit as dr
        x = mi.Float([1.0, 2.0, 3.0])
        print("VARIANT", name, dr.minimum(x, 1.5))
    """, XDG_CACHE_HOME=str(tmp_path / "cache"), PHONGVSPHYS_VARIANT="", DRJIT_LIBLLVM_PATH="")
    assert proc.returncode == 0, proc.stderr
    assert "VARIANT llvm_ad_rgb [1, 1.5, 1.5]" in proc.stdout
