"""Notebook 03 (Nelder–Mead step by step): objectives first, thin cells, players and exercises.

The executed copy comes from tests/notebook_runner.py (one run per session).
"""

import pytest
from notebook_runner import PNG, WIDGET, code_cells, count, course_outputs, executed, text

from liegeo.history import OPERATIONS


@pytest.mark.slow
def test_notebook_03_teaches_with_thin_cells_and_widgets():
    nb = executed("03_nelder_mead_step_by_step.ipynb")
    outputs = course_outputs(nb)
    widgets, images = count(outputs, WIDGET), count(outputs, PNG)
    assert widgets >= 5, f"expected 3 players and 2 exercises, got {widgets} widgets"
    assert images >= 11, ("expected the five operations on SL(2) and on SO(3) and a "
                          f"convergence plot: {images}")
    assert "answer:" in text(code_cells(nb))
    # each of the five operations is found in the SL(2) and in the SO(3) history and
    # printed with its decision, one line per operation, before its picture
    for group in ("result_sl2", "result_so3"):
        cell = next(c for c in code_cells(nb) if c.source.startswith("for op in OPERATIONS")
                    and f"first_record({group}, op)" in c.source and "print(" in c.source)
        for op in OPERATIONS:
            assert f"{op:17s} first at iteration" in text(cell), (group, op)
