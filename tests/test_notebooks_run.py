"""Every course notebook runs top to bottom without an error (``LIEGEO_FAST=1`` sizes).

One test per ``notebooks/*.ipynb`` (see tests/notebook_runner.py for how).
"""

import pytest
from notebook_runner import NOTEBOOK_DIR, executed

NOTEBOOKS = sorted(p.name for p in NOTEBOOK_DIR.glob("*.ipynb"))


def test_the_course_has_notebooks():
    assert NOTEBOOKS, f"no notebooks found in {NOTEBOOK_DIR}"


@pytest.mark.slow
@pytest.mark.parametrize("name", NOTEBOOKS)
def test_notebook_runs_top_to_bottom(name):
    nb = executed(name)
    code = [c for c in nb.cells if c.cell_type == "code" and c.source.strip()]
    assert code, f"{name} has no code"
    assert all(c.execution_count for c in code), "some code cells were not executed"
    errors = [o for c in code for o in c.outputs if o.output_type == "error"]
    assert not errors, errors
