"""Every course notebook runs top to bottom without an error (``LIEGEO_FAST=1`` sizes),
and keeps the course's promises: objectives first, thin cells, "What to remember" last.

One test per ``notebooks/*.ipynb`` (see tests/notebook_runner.py for how).
"""

import pytest
from notebook_runner import NOTEBOOK_DIR, code_cells, course_outputs, executed

NOTEBOOKS = sorted(p.name for p in NOTEBOOK_DIR.glob("*.ipynb"))


def test_the_course_has_notebooks():
    assert NOTEBOOKS, f"no notebooks found in {NOTEBOOK_DIR}"


@pytest.mark.slow
@pytest.mark.parametrize("name", NOTEBOOKS)
def test_notebook_runs_top_to_bottom(name):
    nb = executed(name)
    assert [c for c in code_cells(nb) if c.source.strip()], f"{name} has no code"
    course_outputs(nb)
