"""No function body in liegeo/ is longer than 80 lines (issue 11).

A function is counted as issue 11 counts it ("``register`` (151 lines)"): from
its ``def`` to its last line, signature and docstring included.
``nelder_mead.py`` and ``liegeo/groups/`` are being rewritten by other work of
issue 11 (the Nelder–Mead step, the group kernels) and are left out here until
then; every other module is checked.
"""

import ast
import pathlib

import pytest

import liegeo

ROOT = pathlib.Path(liegeo.__file__).parent

#: The brief's limit on a function body (lines).
MAX_BODY = 80

#: Modules another part of issue 11 is rewriting (see the module docstring).
NOT_YET = {pathlib.Path("nelder_mead.py")}


def body_lengths(source: str) -> dict[str, int]:
    """``{qualified name: lines from def to end}`` of every function in ``source``."""
    out = {}

    def visit(node, prefix):
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                out[prefix + child.name] = child.end_lineno - child.lineno + 1
                visit(child, prefix + child.name + ".")
            elif isinstance(child, ast.ClassDef):
                visit(child, prefix + child.name + ".")

    visit(ast.parse(source), "")
    return out


def test_the_counter_counts_whole_definitions():
    src = 'def f():\n    """doc\n\n    more"""\n    a = 1\n    return a\n\nclass C:\n' \
          '    def g(self):\n        pass\n'
    assert body_lengths(src) == {"f": 6, "C.g": 2}


MODULES = [p for p in sorted(ROOT.rglob("*.py"))
           if p.relative_to(ROOT).parts[0] != "groups" and p.relative_to(ROOT) not in NOT_YET]


@pytest.mark.parametrize("path", MODULES, ids=[str(p.relative_to(ROOT)) for p in MODULES])
def test_no_function_is_longer_than_80_lines(path):
    long = {name: n for name, n in body_lengths(path.read_text(encoding="utf-8")).items()
            if n > MAX_BODY}
    assert not long, f"liegeo/{path.relative_to(ROOT)}: {long}"
