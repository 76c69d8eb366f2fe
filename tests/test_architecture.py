"""The shape of the package: imports one way (no cycle among liegeo's modules), no module
over ~800 lines.

Imports are read with ``ast`` from every module of liegeo/, those inside functions
included (a deferred import is still a dependency), those under ``if TYPE_CHECKING:``
left out (they never run). ``from a.b import c`` is an edge to the module ``a.b.c``
when that is a module of liegeo, else to ``a.b``; relative imports are resolved
against the importing module's package. A submodule's import of a sibling is an edge
to the sibling only, not to their package's ``__init__`` (the usual reading of a
layered package: the ``__init__`` re-exports the layers, the layers never import it).
"""

from __future__ import annotations

import ast
import pathlib

import pytest

import liegeo

ROOT = pathlib.Path(liegeo.__file__).parent

#: The limit on a module's length (lines), from the project's rules.
MAX_MODULE_LINES = 800


def module_name(path: pathlib.Path, root: pathlib.Path = ROOT) -> str:
    """``liegeo.a.b`` for ``root/a/b.py`` (``liegeo.a`` for ``root/a/__init__.py``)."""
    parts = ("liegeo", *path.relative_to(root).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _runtime_nodes(tree: ast.AST):
    """Every node of ``tree`` except those under an ``if TYPE_CHECKING:``."""
    stack = [tree]
    while stack:
        node = stack.pop()
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            stack.extend(node.orelse)
            continue
        yield node
        stack.extend(ast.iter_child_nodes(node))


def imports_of(source: str, name: str, is_package: bool, modules: set[str]) -> set[str]:
    """The modules of ``modules`` that the module ``name`` (its ``source``) imports."""
    package = name if is_package else name.rpartition(".")[0]
    out = set()
    for node in _runtime_nodes(ast.parse(source)):
        if isinstance(node, ast.Import):
            targets = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                anchor = package.split(".")
                anchor = anchor[:len(anchor) - (node.level - 1)]
                base = ".".join(anchor + ([base] if base else []))
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base
                       for a in node.names]
        else:
            continue
        for target in targets:
            # "import a.b.c" needs a.b.c; keep the longest prefix that is a liegeo module
            while target and target not in modules:
                target = target.rpartition(".")[0]
            if target and target != name:
                out.add(target)
    return out


def import_graph(root: pathlib.Path = ROOT) -> dict[str, set[str]]:
    """``{module: modules of liegeo it imports}`` for every module under ``root``."""
    paths = sorted(root.rglob("*.py"))
    names = {module_name(p, root): p for p in paths}
    modules = set(names)
    return {name: imports_of(p.read_text(encoding="utf-8"), name, p.name == "__init__.py",
                             modules) for name, p in names.items()}


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle ``[a, b, …, a]`` of ``graph``, or None (depth-first search)."""
    state: dict[str, int] = {}                     # 1: on the current path, 2: done
    path: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return path[path.index(nxt):] + [nxt]
            if nxt not in state and (found := visit(nxt)):
                return found
        state[node] = 2
        path.pop()
        return None

    for node in sorted(graph):
        if node not in state and (found := visit(node)):
            return found
    return None


def test_the_cycle_finder_finds_a_deferred_relative_cycle_and_ignores_type_checking(tmp_path):
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from liegeo.b import f\n")
    (pkg / "b.py").write_text("def f():\n    from . import c\n")
    (pkg / "c.py").write_text("import liegeo.a.x\n")            # a prefix that is a module
    (pkg / "d.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n"
                              "    import liegeo.e\n")
    (pkg / "e.py").write_text("import liegeo.d\n")
    graph = import_graph(pkg)
    assert graph["liegeo.b"] == {"liegeo.c"} and graph["liegeo.d"] == set()
    assert find_cycle(graph) == ["liegeo.a", "liegeo.b", "liegeo.c", "liegeo.a"]
    (pkg / "c.py").write_text("import numpy\n")
    assert find_cycle(import_graph(pkg)) is None


def test_no_import_cycle_among_liegeo_modules():
    graph = import_graph()
    assert {"liegeo.nelder_mead", "liegeo.groups.base", "liegeo.registration"} <= set(graph)
    cycle = find_cycle(graph)
    assert cycle is None, "import cycle: " + " → ".join(cycle)


MODULES = sorted(ROOT.rglob("*.py"))


@pytest.mark.parametrize("path", MODULES, ids=[str(p.relative_to(ROOT)) for p in MODULES])
def test_no_module_is_longer_than_800_lines(path):
    n = len(path.read_text(encoding="utf-8").splitlines())
    assert n <= MAX_MODULE_LINES, f"liegeo/{path.relative_to(ROOT)}: {n} lines"
