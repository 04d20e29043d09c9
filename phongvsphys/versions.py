"""Versions of phongvsphys and of the libraries it uses, read from the installed distributions
(``importlib.metadata``: nothing is imported, so this works where mitsuba's backend does not),
and of its own source: :func:`source_hash` keys the caches by the code a cached result depends
on (the package's version number alone would not change when that code does)."""

from __future__ import annotations

import ast
import hashlib
from functools import lru_cache
from importlib import metadata
from pathlib import Path

#: The package's version (``phongvsphys.__version__``), as pyproject.toml states it.
PACKAGE_VERSION = "0.1.0"


def installed_version(name: str, missing: str | None = None) -> str | None:
    """The installed version of the distribution ``name`` (e.g. ``"mitsuba"``), or ``missing``."""
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return missing


def version_line() -> str:
    """``phongvsphys X.Y.Z (mitsuba A, drjit B)``: what ``phongvsphys --version`` prints."""
    def shown(name: str) -> str:
        return installed_version(name, "not installed")

    return f"phongvsphys {PACKAGE_VERSION} (mitsuba {shown('mitsuba')}, drjit {shown('drjit')})"


def _package_modules(package_dir: Path) -> dict[str, Path]:
    """Module name -> source file of every module of the package in ``package_dir``."""
    modules = {}
    for path in sorted(package_dir.rglob("*.py")):
        parts = path.relative_to(package_dir.parent).with_suffix("").parts
        modules[".".join(parts[:-1] if parts[-1] == "__init__" else parts)] = path
    return modules


@lru_cache(maxsize=1024)
def _parsed(path: Path, mtime_ns: int, size: int) -> ast.Module:
    """The syntax tree of ``path``, parsed once per version of the file (its time and size):
    every cache key of a process (fits, albedos, the report's scenes) reads the same files."""
    return ast.parse(path.read_text(encoding="utf-8"))


def import_graph(package_dir: Path | None = None, module_level: bool = False) -> dict[str, set[str]]:
    """Module -> the package's modules it imports, read from the source (an AST walk of every
    import, function-level ones included unless ``module_level``: then only what importing the
    module runs). A name imported from a package counts as its submodule of that name where
    there is one, else as the package. ``package_dir``: the package's folder (default: this
    package's)."""
    package_dir = Path(package_dir) if package_dir is not None else Path(__file__).resolve().parent
    modules = _package_modules(package_dir)
    top = package_dir.name

    def known(name: str) -> str:
        while name and name not in modules:
            name = name.rpartition(".")[0]
        return name

    graph = {}
    for name, path in modules.items():
        here = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
        targets = set()
        tree = _parsed(path, path.stat().st_mtime_ns, path.stat().st_size)
        nodes = [n for top_node in tree.body if not isinstance(top_node, (ast.FunctionDef, ast.AsyncFunctionDef))
                 for n in ast.walk(top_node)] if module_level else ast.walk(tree)
        for node in nodes:
            if isinstance(node, ast.ImportFrom):
                base = ".".join(here[:len(here) - node.level + 1] + ([node.module] if node.module else [])) \
                    if node.level else (node.module or "")
                if base.split(".")[0] == top:
                    targets |= {known(f"{base}.{alias.name}") for alias in node.names}
            elif isinstance(node, ast.Import):
                targets |= {known(alias.name) for alias in node.names if alias.name.split(".")[0] == top}
        graph[name] = {t for t in targets if t and t != name}
    return graph


def source_hash(*roots: str, package_dir: Path | None = None) -> str:
    """A hex digest of the source of the modules ``roots`` (e.g. ``"phongvsphys.albedo"``) and
    of every module of the package they import, directly or not: what a cached result computed
    by that code depends on. Any edit of one of those files changes it; an edit elsewhere
    does not. ``package_dir``: as for :func:`import_graph`."""
    package_dir = Path(package_dir) if package_dir is not None else Path(__file__).resolve().parent
    # The files' sizes and times key the memo: an edit while this process runs is seen too.
    stamp = tuple((str(p), s.st_size, s.st_mtime_ns) for p in sorted(package_dir.rglob("*.py")) for s in [p.stat()])
    return _source_hash(tuple(sorted(roots)), str(package_dir), stamp)


@lru_cache(maxsize=64)
def _source_hash(roots: tuple, package_dir: str, stamp: tuple) -> str:
    every_import = import_graph(Path(package_dir))
    on_import = import_graph(Path(package_dir), module_level=True)
    modules = _package_modules(Path(package_dir))
    unknown = [r for r in roots if r not in modules]
    if unknown:
        raise ValueError(f"no module {', '.join(unknown)} in {package_dir}")
    top = Path(package_dir).name
    seen, expanded, todo = set(), set(), [(root, every_import) for root in roots]
    while todo:
        name, graph = todo.pop()
        if (name, id(graph)) in expanded:
            continue
        seen.add(name)
        expanded.add((name, id(graph)))
        # The root package is imported for a name it holds (``__version__``), not for its lazy exports.
        todo.extend((target, on_import if target == top else every_import) for target in graph.get(name, ()))
        # Importing a module runs its packages' __init__ too: what that runs on import, not
        # what its functions may import later (the root package's lazy exports).
        parent = name.rpartition(".")[0]
        if parent in modules:
            todo.append((parent, on_import))
    digest = hashlib.sha256()
    for name in sorted(seen):
        digest.update(name.encode() + b"\0" + modules[name].read_bytes() + b"\0")
    return digest.hexdigest()[:16]


def inputs_key(source: str, **inputs) -> str:
    """The key of a cached result: a hex digest of ``inputs`` (JSON; other values by ``str``),
    ``source`` (the :func:`source_hash` of the code that computes it), the versions of mitsuba
    and drjit, and the active variant. The fit, analysis and report caches key their entries
    by it, so an edit of their code or an upgrade computes them again."""
    import json

    import mitsuba as mi

    payload = {**inputs, "source": source, "mitsuba": installed_version("mitsuba"),
               "drjit": installed_version("drjit"), "variant": mi.variant()}
    return hashlib.sha256(json.dumps(payload, sort_keys=True, default=str).encode()).hexdigest()[:32]
