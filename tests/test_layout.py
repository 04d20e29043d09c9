"""The package's layering, read from its source (an AST walk of every import, function-level
ones included): the data flow scenes -> renderers -> metrics -> budget -> report -> CLI has
no way back.

- no import cycles between the package's modules;
- nothing but the CLI imports :mod:`phongvsphys.cli` or :mod:`phongvsphys.commands`;
- :mod:`phongvsphys.model` (a package), where the formulas live, and :mod:`phongvsphys.materials`
  import nothing of the package but the model.
"""

from __future__ import annotations

from pathlib import Path

from phongvsphys import versions

PACKAGE = Path(__file__).resolve().parents[1] / "phongvsphys"


def _modules() -> dict[str, Path]:
    return versions._package_modules(PACKAGE)


def import_graph() -> dict[str, set[str]]:
    """Module -> the package's modules it imports (:func:`phongvsphys.versions.import_graph`)."""
    return versions.import_graph(PACKAGE)


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan 1972)."""
    index, low, stack, on_stack, found = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_the_checker_finds_a_cycle():
    assert _cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert _cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_cycles():
    assert _cycles(import_graph()) == []


def test_only_the_cli_imports_the_cli():
    cli = ("phongvsphys.cli", "phongvsphys.commands")
    offenders = {module: sorted(t for t in targets if t.startswith(cli))
                 for module, targets in import_graph().items() if not module.startswith(cli)}
    assert {m: t for m, t in offenders.items() if t} == {}


def _in_model(name: str) -> bool:
    return name == "phongvsphys.model" or name.startswith("phongvsphys.model.")


def test_the_model_and_the_material_type_are_leaves():
    graph = import_graph()
    model = {m: sorted(t for t in targets if not _in_model(t)) for m, targets in graph.items() if _in_model(m)}
    assert set(model) >= {"phongvsphys.model", "phongvsphys.model.terms", "phongvsphys.model.lobes"}
    assert {m: t for m, t in model.items() if t} == {}
    assert all(_in_model(t) for t in graph["phongvsphys.materials"])


#: A module of more lines holds more than one concept (issue 21): split it by concept.
MAX_MODULE_LINES = 450


def test_no_module_is_over_the_size_of_one_concept():
    sizes = {name: len(path.read_text(encoding="utf-8").splitlines()) for name, path in _modules().items()}
    assert {name: n for name, n in sizes.items() if n > MAX_MODULE_LINES} == {}


def _readme_layout_names() -> set[str]:
    """The paths the README's layout table names, relative to ``phongvsphys/`` (a first cell
    names its first entry ``phongvsphys/NAME`` and the others ``NAME`` beside it)."""
    import re

    text = (PACKAGE.parent / "README.md").read_text(encoding="utf-8")
    section = text.split("## Layout", 1)[1]
    table = next(block for block in section.split("\n\n") if block.startswith("| module"))
    names = set()
    for row in table.splitlines()[2:]:
        first_cell = row.split("|")[1]
        for name in re.findall(r"`([^`]+)`", first_cell):
            names.add(name.removeprefix("phongvsphys/").rstrip("/"))
    return names


def test_the_readme_layout_table_names_every_module_and_nothing_else():
    """Each top-level module and package of ``phongvsphys/`` is in the README's layout table,
    but the package's ``__init__`` and the thin re-exporting modules the text below it names;
    each name in the table exists."""
    shims = {"evaluator.py", "hack.py", "mapping.py"}
    tree = {p.name for p in PACKAGE.iterdir()
            if (p.suffix == ".py" and p.name != "__init__.py") or (p.is_dir() and not p.name.startswith(("_", ".")))}
    names = _readme_layout_names()
    assert tree - shims - {n.split("/")[0] for n in names} == set()
    assert {n for n in names if not (PACKAGE / n).exists()} == set()
