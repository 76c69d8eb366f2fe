"""No function body in liegeo/ is longer than 80 lines (the project's rule).

A function is counted from its ``def`` to its last line, signature and docstring
included. Every module of liegeo/ is checked, ``nelder_mead.py`` and ``liegeo/groups/``
included.
"""

import ast
import pathlib

import pytest

import liegeo

ROOT = pathlib.Path(liegeo.__file__).parent

#: The brief's limit on a function body (lines).
MAX_BODY = 80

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


MODULES = sorted(ROOT.rglob("*.py"))


def test_every_module_is_checked():
    names = {str(p.relative_to(ROOT)) for p in MODULES}
    assert {"nelder_mead.py", "groups/_kernels_special_linear.py", "groups/similarity.py",
            "history.py", "registration/api.py"} <= names


@pytest.mark.parametrize("path", MODULES, ids=[str(p.relative_to(ROOT)) for p in MODULES])
def test_no_function_is_longer_than_80_lines(path):
    long = {name: n for name, n in body_lengths(path.read_text(encoding="utf-8")).items()
            if n > MAX_BODY}
    assert not long, f"liegeo/{path.relative_to(ROOT)}: {long}"
