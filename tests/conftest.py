"""Shared fixtures: every test runs in a known Mitsuba variant with phongvsphys's plugins.

Markers (registered in ``pyproject.toml``) name what a test needs beyond the package:

- ``needs_browser``: Chromium and chromedriver on the PATH, and selenium (tests/test_browser.py);
- ``needs_osmesa``: Mesa's off-screen OpenGL (libOSMesa) and PyOpenGL (tests/test_opengl_mesa.py);
- ``needs_llvm_pair``: a libLLVM that drjit aborts on *and* one it runs on (the probe's checks);
- ``needs_new_llvm``: a libLLVM that drjit runs on (>= 16);
- ``needs_drjit_1_5``: checks written for drjit 1.5's libLLVM requirements;
- ``needs_gpu``: a CUDA device for drjit's CUDA backend (``cuda_*`` variants);
- ``slow``: left out of the fast tier (``make test-fast``);
- ``readme_full``: the README's commands that take minutes, run as written by ``make
  test-readme`` (``pytest --readme-full``; ``.ci/run`` runs it after ``make test``), and left
  out of ``make test`` (deselected, so that the suite stays within its minutes).

A test whose need the machine lacks is skipped with the reason. ``.ci/setup.sh`` installs all
of them but a GPU, so on the README's set-up nothing else skips: ``.ci/run`` sets
``PHONGVSPHYS_NO_SKIPS=1``, which makes a missing need an error instead of a skip (a missing
GPU stays a skip: no set-up can install one).
"""

import ctypes.util
import importlib.util
import os
import shutil

# No test reads a scene another test (or an earlier run) put into the report's scene cache; the
# cache's own tests switch it on (tests/test_report_cache.py). Subprocesses inherit this.
os.environ["PHONGVSPHYS_REPORT_CACHE"] = "0"

import phongvsphys  # first: picks a libLLVM that does not abort drjit  # noqa: E402
from phongvsphys import backend

import pytest


def browser_missing() -> str | None:
    """Why the browser tests cannot run here, or ``None``."""
    missing = [name for name in ("chromium", "chromedriver") if shutil.which(name) is None]
    if importlib.util.find_spec("selenium") is None:
        missing.append("the Python package selenium")
    return f"needs {', '.join(missing)} (.ci/setup.sh installs them)" if missing else None


def osmesa_missing() -> str | None:
    """Why the Mesa reference tests cannot run here, or ``None``."""
    missing = []
    if ctypes.util.find_library("OSMesa") is None:
        missing.append("libOSMesa (Debian libosmesa6)")
    if importlib.util.find_spec("OpenGL") is None:
        missing.append("the Python package PyOpenGL")
    return f"needs {', '.join(missing)} (.ci/setup.sh installs them)" if missing else None


def llvm_pair_missing() -> str | None:
    """Why the checks that need an aborting and a working libLLVM cannot run here, or ``None``."""
    libraries = backend._candidate_libraries()
    bad = [lib for lib in libraries if backend.known_to_fail(lib)]
    good = [lib for lib in libraries if not backend.known_to_fail(lib)]
    if bad and good:
        return None
    return (f"needs a libLLVM that drjit aborts on (< 16) and one it runs on (>= 16); found "
            f"{libraries or 'none'}")


def new_llvm_missing() -> str | None:
    libraries = [lib for lib in backend._candidate_libraries() if not backend.known_to_fail(lib)]
    return None if libraries else "needs a libLLVM >= 16 for drjit's LLVM backend (.ci/setup.sh installs libllvm19)"


def drjit_1_5_missing() -> str | None:
    import drjit

    return None if drjit.__version__.startswith("1.5") else \
        f"written for drjit 1.5's libLLVM requirements, found drjit {drjit.__version__}"


def gpu_missing() -> str | None:
    """Why a test of the ``cuda_*`` variants cannot run here, or ``None``."""
    import drjit

    return None if drjit.has_backend(drjit.JitBackend.CUDA) else "needs a CUDA GPU (drjit finds no CUDA device)"


NEEDS = {"needs_browser": browser_missing, "needs_osmesa": osmesa_missing,
         "needs_llvm_pair": llvm_pair_missing, "needs_new_llvm": new_llvm_missing,
         "needs_drjit_1_5": drjit_1_5_missing, "needs_gpu": gpu_missing}
#: Needs that no set-up installs: skipped with the reason even under ``PHONGVSPHYS_NO_SKIPS=1``.
HARDWARE = {"needs_gpu"}


def pytest_addoption(parser):
    parser.addoption("--readme-full", action="store_true",
                     help="run the README's commands that take minutes (marker readme_full), as written")


def pytest_collection_modifyitems(config, items):
    """Skip a test whose need is missing, with the reason; with ``PHONGVSPHYS_NO_SKIPS=1``
    (what ``.ci/run`` sets: the README's set-up installs every need) refuse to run instead."""
    if not config.getoption("--readme-full"):
        full = [item for item in items if item.get_closest_marker("readme_full") is not None]
        if full:
            config.hook.pytest_deselected(items=full)
            items[:] = [item for item in items if item.get_closest_marker("readme_full") is None]
    reasons = {}
    for item in items:
        for marker, why_missing in NEEDS.items():
            if item.get_closest_marker(marker) is not None:
                if marker not in reasons:
                    reasons[marker] = why_missing()
                if reasons[marker]:
                    item.add_marker(pytest.mark.skip(reason=reasons[marker]))
    missing = {marker: why for marker, why in reasons.items() if why and marker not in HARDWARE}
    if missing and os.environ.get("PHONGVSPHYS_NO_SKIPS") == "1":
        raise pytest.UsageError("PHONGVSPHYS_NO_SKIPS=1 but this machine lacks what tests need: " +
                                "; ".join(f"{marker}: {why}" for marker, why in sorted(missing.items())))


@pytest.fixture(autouse=True)
def llvm_variant():
    """Tests run in ``llvm_ad_rgb`` unless they switch variant themselves."""
    return phongvsphys.set_variant("llvm_ad_rgb")


@pytest.fixture
def private_cache(tmp_path, monkeypatch):
    """A cache folder of the test's own (``$XDG_CACHE_HOME``), so that no test reads fits or
    albedos an earlier run cached: a cached result would test nothing."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    return tmp_path / "cache"
