"""Above ``liegeo/groups/`` nothing decides by a group's class or name.

The layers above the groups ask the vocabulary (``space_dim``, ``has_translation``,
``view``, ``matrix``, ``coord_names``, …). This test parses every module of
``liegeo/`` outside ``liegeo/groups/`` (and the package's export list) and flags:

* ``type(x).__name__`` used outside an f-string message;
* ``isinstance`` / ``issubclass`` against a concrete group class;
* a string naming a group or a group-name prefix (``"SE3"``, ``"SE"``, ``"Rn"``)
  in a comparison, a ``startswith`` / ``endswith``, a subscript or as the key of a
  dict literal (a dispatch table).

A group's name as *data* (e.g. the stages of the "rigid+SL" pipeline, a default
``by_name("SO3")``) is not a decision and is allowed.

``liegeo/reproduce/`` is left out: it reproduces the paper's Section IV, whose
experiments *are* named by group (Table I's SE(3) on the MRI volume, SL(2) on the
CT slice, the paper's numbers per group, the ranges its transforms are drawn
from). Its tables keyed by "SE3"/"SL2"/"SL3" are that experimental design, not a
decision about how a group behaves: the registrations themselves go through
``register`` and the vocabulary like everything else.
"""

import ast
import pathlib
import re

import pytest

import liegeo
from liegeo.groups.base import LieGroup

ROOT = pathlib.Path(liegeo.__file__).parent


def _subclasses(cls):
    for sub in cls.__subclasses__():
        yield sub
        yield from _subclasses(sub)


#: Every group class (private bases too) — Sim(n) and later groups join automatically.
CLASSES = {c.__name__ for c in _subclasses(LieGroup)}
#: Class names and their letter prefixes ("SE3" → "SE"): what a name decision would test.
NAMES = CLASSES | {re.sub(r"\d+$", "", n).lstrip("_") for n in CLASSES if re.search(r"\d$", n)}


def _is_type_name(node):
    return (isinstance(node, ast.Attribute) and node.attr == "__name__"
            and isinstance(node.value, ast.Call) and isinstance(node.value.func, ast.Name)
            and node.value.func.id == "type")


def _group_string(node):
    return isinstance(node, ast.Constant) and isinstance(node.value, str) and node.value in NAMES


def decisions(source: str) -> list[str]:
    """Lines of ``source`` that decide by a group's class or name (see the module docstring)."""
    tree = ast.parse(source)
    in_fstring = {id(n) for f in ast.walk(tree) if isinstance(f, ast.JoinedStr)
                  for n in ast.walk(f)}
    found = []
    for node in ast.walk(tree):
        line = getattr(node, "lineno", 0)
        if _is_type_name(node) and id(node) not in in_fstring:
            found.append(f"{line}: type(...).__name__")
        elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
              and node.func.id in ("isinstance", "issubclass") and len(node.args) == 2):
            kinds = node.args[1].elts if isinstance(node.args[1], ast.Tuple) else [node.args[1]]
            if any(isinstance(k, ast.Name) and k.id in CLASSES for k in kinds):
                found.append(f"{line}: {node.func.id} against a group class")
        elif isinstance(node, ast.Compare) and any(
                _group_string(c) for c in [node.left, *node.comparators]):
            found.append(f"{line}: comparison with a group name")
        elif (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
              and node.func.attr in ("startswith", "endswith")
              and any(_group_string(a) for a in node.args)):
            found.append(f"{line}: {node.func.attr} a group name")
        elif isinstance(node, ast.Subscript) and _group_string(node.slice):
            found.append(f"{line}: subscript by a group name")
        elif isinstance(node, ast.Dict) and any(_group_string(k) for k in node.keys if k):
            found.append(f"{line}: dict keyed by group names")
    return found


#: Decisions copied verbatim from the code before it asked the group: each must be caught.
TODAY = {
    "registration _cost": 'homogeneous = type(g).__name__.startswith("SE")',
    "registration _stages": 'GROUPS = {"SE2": 2, "SL2": 2, "SE3": 3, "SL3": 3, "rigid+SL": None}',
    "warp.to_matrix": "kind = type(group).__name__",
    "viz _VIEWS": '_VIEWS = {"SO2": PlanarSimplexView, "SE2": PlanarSimplexView}',
    "viz view_class": 'if name == "Rn" and group.dim == 2:\n    pass',
    "simplex_planar": "names = CHART_AXES[type(self.group).__name__]",
    "isinstance": "if isinstance(group, SE3):\n    pass",
    "name prefix": 'if group.name.startswith("SL"):\n    pass',
    "subscript": 'x = table["SE3"]',
}


@pytest.mark.parametrize("what", sorted(TODAY))
def test_the_checker_catches_the_decisions_of_the_old_code(what):
    assert decisions(TODAY[what]), what


def test_the_checker_allows_names_as_data_and_in_messages():
    ok = ('PIPELINES = {"rigid+SL": {2: ("SE2", "SL2")}}\n'
          'g = by_name("SO3")\n'
          'raise ValueError(f"{type(err).__name__}: {err}")\n')
    assert decisions(ok) == []


def _modules():
    for path in sorted(ROOT.rglob("*.py")):
        rel = path.relative_to(ROOT)
        if rel.parts[0] in ("groups", "reproduce") or rel == pathlib.Path("__init__.py"):
            continue
        yield rel, path


@pytest.mark.parametrize("rel,path", list(_modules()), ids=[str(r) for r, _ in _modules()])
def test_no_module_above_the_groups_decides_by_group_class(rel, path):
    found = decisions(path.read_text(encoding="utf-8"))
    assert not found, f"liegeo/{rel} decides by group class or name:\n" + "\n".join(found)
