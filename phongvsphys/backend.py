"""Choosing a Mitsuba variant safely, and registering this package's plugins in it.

Why this module exists: drjit 1.5 (mitsuba 3.9.1) emits the ``llvm.minimum`` /
``llvm.maximum`` intrinsics, which libLLVM 14 and 15 cannot lower on x86; the whole
process then dies with ``LLVM ERROR: Cannot select ... fminimum``. drjit loads libLLVM
once, when it is first imported, from ``DRJIT_LIBLLVM_PATH`` or else the highest
``libLLVM*.so*`` it finds. So, before drjit is imported, :func:`configure_llvm` tries each
candidate library *in a child process* (an abort there costs nothing), caches the verdict
per (drjit version, library file), and points ``DRJIT_LIBLLVM_PATH`` at one that works.

Nothing here imports drjit or mitsuba at module level: ``phongvsphys/__init__.py`` calls
:func:`configure_llvm` first, and only then may drjit be imported.
"""

from __future__ import annotations

import glob
import importlib.util
import json
import os
import re
import subprocess
import sys
import tempfile
import warnings
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

from .errors import UserError
from .output import write_text_atomic

#: Directories searched for libLLVM, besides drjit's own default lookup.
LLVM_SEARCH_DIRS = (
    "/usr/lib/x86_64-linux-gnu", "/usr/lib/aarch64-linux-gnu", "/usr/lib64", "/usr/lib",
    "/usr/local/lib", "/opt/homebrew/opt/llvm/lib", "/usr/local/opt/llvm/lib",
)

# The probe exercises exactly what aborts on old libLLVM (min/max lowering).
_PROBE_SOURCE = r"""
import drjit as dr
if not dr.has_backend(dr.JitBackend.LLVM):
    print("no-llvm-backend"); raise SystemExit(3)
from drjit.llvm import Float
x = Float([1.0, 2.0, 3.0])
y = dr.minimum(x, 1.5) + dr.maximum(x, 2.5) + dr.power(x, 0.5)
dr.eval(y)
ref = [3.5 + 1.0, 4.0 + 2.0 ** 0.5, 4.5 + 3.0 ** 0.5]
assert all(abs(a - b) < 1e-5 for a, b in zip(y.numpy().tolist(), ref)), y
print("ok")
"""


@dataclass
class LLVMStatus:
    """What :func:`configure_llvm` found.

    ``usable``: the LLVM backend can be used without aborting the process.
    ``library``: the libLLVM file in use (``None``: drjit's own default lookup).
    ``reason``: one line saying why not, and how to fix it, when ``usable`` is false.
    """

    usable: bool
    library: str | None
    reason: str = ""


_status: LLVMStatus | None = None


def _home_exists() -> bool:
    home = os.environ.get("HOME")
    return bool(home) and os.path.isdir(home)


def cache_dir(*parts: str) -> Path | None:
    """phongvsphys' cache folder ``$XDG_CACHE_HOME/phongvsphys/PARTS`` (default ``~/.cache``,
    only if the home folder exists: a run must never create a missing home); ``None``: keep
    no cache. The libLLVM probe, the fits and the stand-ins' measured albedos live there.
    A relative ``XDG_CACHE_HOME`` is ignored, as the XDG Base Directory specification says
    (it would name another cache in every folder the tool is run from)."""
    base = os.environ.get("XDG_CACHE_HOME")
    if not base or not os.path.isabs(base):
        if not _home_exists():
            return None
        base = os.path.join(os.environ["HOME"], ".cache")
    return Path(base, "phongvsphys", *parts)


def _cache_file() -> Path | None:
    """Where probe verdicts are kept (:func:`cache_dir`), or ``None``."""
    folder = cache_dir()
    return None if folder is None else folder / "llvm-probe.json"


def _keep_missing_home_missing() -> None:
    """Without an existing home folder, drjit's kernel cache (``~/.drjit``) and matplotlib's
    (``~/.config/matplotlib``) would create it: point them at a per-user temporary folder."""
    if _home_exists():
        return
    base = os.path.join(tempfile.gettempdir(), f"phongvsphys-{os.getuid() if hasattr(os, 'getuid') else 'user'}")
    os.environ.setdefault("DRJIT_CACHE_DIR", os.path.join(base, "drjit"))
    os.environ.setdefault("MPLCONFIGDIR", os.path.join(base, "matplotlib"))


def _drjit_version() -> str:
    try:
        return metadata.version("drjit")
    except metadata.PackageNotFoundError:
        return "unknown"


def _file_identity(path: str) -> str:
    """``real path:size:mtime_ns:inode`` of ``path``, or ``path:missing``: a rebuilt or replaced
    file gets another identity, so a verdict about the old one no longer applies."""
    try:
        real = os.path.realpath(path)
        st = os.stat(real)
    except OSError:
        return f"{path}:missing"
    return f"{real}:{st.st_size}:{st.st_mtime_ns}:{st.st_ino}"


def _drjit_build() -> str:
    """Identity of the installed drjit's native libraries (another build of the same version
    may emit other LLVM intrinsics), found without importing drjit."""
    try:
        spec = importlib.util.find_spec("drjit")
    except (ImportError, ValueError):
        spec = None
    if spec is None or not spec.submodule_search_locations:
        return "no-drjit"
    folder = list(spec.submodule_search_locations)[0]
    natives = sorted(glob.glob(os.path.join(folder, "*.so")) + glob.glob(os.path.join(folder, "*.dylib"))
                     + glob.glob(os.path.join(folder, "*.pyd")))
    return ",".join(_file_identity(p) for p in natives)


def _default_library() -> str | None:
    """The file drjit's own lookup would load: ``libLLVM.so`` on the search path, else the
    highest ``libLLVM*.so*`` (``None`` if there is none to be found)."""
    for d in LLVM_SEARCH_DIRS:
        plain = os.path.join(d, "libLLVM.so")
        if os.path.isfile(plain):
            return plain
    found = _candidate_libraries()
    return found[0] if found else None


def _cache_key(library: str | None) -> str:
    target = library if library is not None else _default_library()
    stamp = _file_identity(target) if target else "none"
    if library is None:
        # drjit's default choice depends on which libraries exist: key on that listing too.
        stamp += "|" + ",".join(_candidate_libraries())
    return f"{_drjit_version()}|{_drjit_build()}|{library}|{stamp}"


def _version_tuple(text: str) -> tuple[int, ...]:
    return tuple(int(p) for p in re.findall(r"\d+", text)[:3])


def known_to_fail(library: str | None) -> bool:
    """Whether ``library`` (``None``: drjit's default choice) is a libLLVM that this drjit is
    known to abort on or refuse: major < 16 with drjit >= 1.5 (it emits ``llvm.minimum`` /
    ``llvm.maximum``, which LLVM 14 and 15 cannot select: "LLVM ERROR: Cannot select ...
    fminimum"), < 15 with drjit >= 1.4 (its minimum supported LLVM)."""
    target = library if library is not None else _default_library()
    if target is None:
        return False
    major = max(_llvm_major(target), _llvm_major(os.path.realpath(target)))
    drjit = _version_tuple(_drjit_version())
    minimum = 16 if drjit >= (1, 5) else 15 if drjit >= (1, 4) else 0
    return 0 < major < minimum


def _checkable(library: str | None) -> bool:
    """Whether a cached "works" verdict about ``library`` can be trusted: it names an
    existing file whose major version is readable from its name."""
    target = library if library is not None else _default_library()
    return target is not None and os.path.isfile(target) and \
        max(_llvm_major(target), _llvm_major(os.path.realpath(target))) > 0


def _load_cache() -> dict:
    path = _cache_file()
    if path is None:
        return {}
    try:
        cache = json.loads(path.read_text())
    except (OSError, ValueError):
        return {}
    # A damaged or foreign file only costs a re-probe.
    return {k: v for k, v in cache.items() if isinstance(v, bool)} if isinstance(cache, dict) else {}


def _store_cache(cache: dict) -> None:
    path = _cache_file()
    if path is None:
        return
    try:
        write_text_atomic(path, json.dumps(cache, indent=1))  # a concurrent reader never sees half a file
    except (OSError, UserError):
        pass  # a read-only home only costs a re-probe next time


def _llvm_major(path: str) -> int:
    m = re.search(r"libLLVM[-.]?(?:so\.)?(\d+)", os.path.basename(path))
    return int(m.group(1)) if m else 0


def _candidate_libraries() -> list[str]:
    """libLLVM files on this machine, newest major version first, one per real file."""
    seen, found = set(), []
    for d in LLVM_SEARCH_DIRS + tuple(sorted(glob.glob("/usr/lib/llvm-*/lib"))):
        for path in glob.glob(os.path.join(d, "libLLVM*.so*")) + glob.glob(os.path.join(d, "libLLVM*.dylib")):
            real = os.path.realpath(path)
            if real in seen or not os.path.isfile(real):
                continue
            seen.add(real)
            found.append(path)
    return sorted(found, key=lambda p: (_llvm_major(p), p), reverse=True)


def probe_llvm(library: str | None, timeout: float = 120.0, use_cache: bool = True) -> bool:
    """Whether drjit's LLVM backend works with ``library`` (``None``: drjit's default).

    Runs a tiny min/max/power kernel in a child Python process, so that an LLVM abort
    kills only the child. The verdict is cached on disk per drjit version and build and
    library file identity (:func:`_cache_key`). A cached "works" is trusted only for a
    library that can be checked and is not known to fail (:func:`known_to_fail`): a stale,
    foreign or edited cache can cost a re-probe, never an abort. Parameters: ``library``;
    ``timeout``: seconds the child may take; ``use_cache``: ``False`` always probes.
    """
    cache = _load_cache()
    key = _cache_key(library)
    if use_cache and key in cache and (cache[key] is False or (_checkable(library) and not known_to_fail(library))):
        return bool(cache[key])
    env = dict(os.environ)
    env.pop("DRJIT_LIBLLVM_PATH", None)
    if library is not None:
        env["DRJIT_LIBLLVM_PATH"] = library
    try:
        proc = subprocess.run([sys.executable, "-c", _PROBE_SOURCE], env=env, timeout=timeout,
                              capture_output=True, text=True)
        ok = proc.returncode == 0 and "ok" in proc.stdout
    except (OSError, subprocess.TimeoutExpired):
        ok = False
    cache[key] = ok
    _store_cache(cache)
    return ok


def configure_llvm() -> LLVMStatus:
    """Make sure that importing drjit will load a libLLVM that works; idempotent.

    Order: a user-set ``DRJIT_LIBLLVM_PATH`` is honoured (and only checked); else drjit's
    default lookup; else every ``libLLVM*.so*`` found, newest first. If drjit was imported
    before phongvsphys, the library is already chosen and is only checked.
    """
    global _status
    if _status is not None:
        return _status
    _keep_missing_home_missing()
    fix = "install libLLVM >= 16 (Debian/Ubuntu: 'apt-get install libllvm19') or set DRJIT_LIBLLVM_PATH to one"
    user_path = os.environ.get("DRJIT_LIBLLVM_PATH")
    if user_path:
        if probe_llvm(user_path):
            _status = LLVMStatus(True, user_path)
        elif not os.path.isfile(user_path):
            _status = LLVMStatus(False, user_path, f"the libLLVM named by DRJIT_LIBLLVM_PATH={user_path} cannot be "
                                                   f"loaded: no such file; unset DRJIT_LIBLLVM_PATH, or {fix}")
        else:
            _status = LLVMStatus(False, user_path,
                                 f"the libLLVM named by DRJIT_LIBLLVM_PATH={user_path} does not work with drjit "
                                 f"{_drjit_version()}; unset DRJIT_LIBLLVM_PATH, or {fix}")
        return _status
    if probe_llvm(None):
        _status = LLVMStatus(True, None)
        return _status
    if "drjit" in sys.modules:
        _status = LLVMStatus(False, None, f"drjit was imported before phongvsphys with a libLLVM that aborts; "
                                          f"import phongvsphys first, or {fix}")
        return _status
    # Cached "fails" verdicts first; if none works, probe afresh (a cached "fails" may be stale).
    for use_cache in (True, False):
        for lib in _candidate_libraries():
            if probe_llvm(lib, use_cache=use_cache):
                os.environ["DRJIT_LIBLLVM_PATH"] = lib
                _status = LLVMStatus(True, lib)
                return _status
    found = ", ".join(os.path.basename(p) for p in _candidate_libraries()) or "none"
    _status = LLVMStatus(False, None, f"no libLLVM that works with drjit {_drjit_version()} (found: {found}); {fix}")
    return _status


def llvm_status() -> LLVMStatus:
    """The verdict of :func:`configure_llvm` (running it if needed)."""
    return configure_llvm()


def cuda_available() -> bool:
    """Whether drjit can use a CUDA GPU (checked in-process: a missing GPU does not abort)."""
    import drjit as dr
    try:
        return bool(dr.has_backend(dr.JitBackend.CUDA))
    except Exception:  # drjit raises if the CUDA driver is broken: treat as absent
        return False


def default_variant(*, warn: bool = True) -> str:
    """The best variant here: CUDA if a GPU works, else ``llvm_ad_rgb``, else ``scalar_rgb``.

    ``PHONGVSPHYS_VARIANT`` overrides it. Falling back to ``scalar_rgb`` warns once, saying why.
    """
    env = os.environ.get("PHONGVSPHYS_VARIANT")
    if env:
        return env
    import mitsuba as mi
    available = mi.variants()
    if "cuda_ad_rgb" in available and cuda_available():
        return "cuda_ad_rgb"
    status = llvm_status()
    if status.usable and "llvm_ad_rgb" in available:
        return "llvm_ad_rgb"
    if warn:
        warnings.warn(f"phongvsphys: using the slow scalar_rgb variant: {status.reason}",
                      RuntimeWarning, stacklevel=3)
    return "scalar_rgb"


_registered: set[str] = set()


def set_variant(name: str | None = None) -> str:
    """Activate a Mitsuba variant, register phongvsphys's plugins for it, return its name.

    Parameter ``name``: a Mitsuba variant such as ``"llvm_ad_rgb"``; ``None`` picks
    :func:`default_variant`. May be called any number of times, switching variants freely:
    ``mi.BSDF`` is a different class in each variant, so the plugins are defined and
    registered once per variant.

    Raises ``ValueError`` for an unknown variant (listing the available ones) and
    :class:`~phongvsphys.errors.VariantUnavailableError` (a ``RuntimeError``) for an LLVM
    variant on a machine whose libLLVM would abort drjit, or a CUDA one without a GPU.
    """
    import mitsuba as mi
    if name is None:
        name = default_variant()
    available = list(mi.variants())
    if name not in available:
        raise ValueError(f"unknown Mitsuba variant {name!r}; available: {', '.join(available)}")
    from .errors import VariantUnavailableError
    if name.startswith("llvm_") and not llvm_status().usable:
        raise VariantUnavailableError(f"variant {name!r} needs drjit's LLVM backend: {llvm_status().reason}")
    if name.startswith("cuda_") and not cuda_available():
        raise VariantUnavailableError(f"variant {name!r} needs a CUDA GPU, and drjit found none")
    mi.set_variant(name)
    if name not in _registered:
        from .plugins import register_all
        register_all()
        _registered.add(name)
    return name


#: Variants of the vectorised tools (evaluator, hack, analysis, fits, benchmark, report):
#: they shade whole arrays at once, in RGB, and the fits differentiate.
TOOL_VARIANTS = ("llvm_ad_rgb", "cuda_ad_rgb")


def is_tool_variant(name: str | None) -> bool:
    """Whether ``name`` is a JIT RGB variant (``llvm_*_rgb`` or ``cuda_*_rgb``)."""
    return bool(name) and name.split("_")[0] in ("llvm", "cuda") and name.endswith("_rgb")


def set_tool_variant(name: str | None = None) -> str:
    """:func:`set_variant` for the command-line tools: ``name`` or the default must be a JIT
    RGB variant with AD (:data:`TOOL_VARIANTS`); otherwise a one-line
    :class:`~phongvsphys.errors.VariantUnavailableError` says why (e.g. no working libLLVM).
    The ``phong`` plugin itself works in every variant; only the vectorised tools need this.
    """
    from .errors import VariantUnavailableError
    chosen = name or default_variant(warn=False)
    if chosen not in TOOL_VARIANTS:
        if name is None and chosen.startswith("scalar") and not llvm_status().usable:
            # The user chose nothing: say what is missing, not the fallback they never asked for.
            raise VariantUnavailableError(f"phongvsphys's tools need drjit's LLVM backend or a CUDA GPU: "
                                          f"{llvm_status().reason}")
        why = f": {llvm_status().reason}" if chosen.startswith("scalar") and not llvm_status().usable else ""
        raise VariantUnavailableError(f"phongvsphys's tools need one of {', '.join(TOOL_VARIANTS)}, "
                                      f"not {chosen!r}{why}")
    return set_variant(chosen)


def require_tool_variant(what: str) -> str:
    """The active variant if the vectorised tool ``what`` can run in it (activating the default
    tool variant when none is active); else a ``VariantUnavailableError`` naming ``what``."""
    import mitsuba as mi
    from .errors import VariantUnavailableError
    active = mi.variant()
    if active is None:
        return set_tool_variant()
    if not is_tool_variant(active):
        raise VariantUnavailableError(f"{what} needs an llvm_*_rgb or cuda_*_rgb variant, not the active "
                                      f"{active!r}; call phongvsphys.set_variant('llvm_ad_rgb') first")
    return active
