"""Notebook 03 (Nelder–Mead step by step): objectives first, thin cells, players and exercises.

The executed copy comes from tests/notebook_runner.py (one run per session).
"""

import json

import pytest
from notebook_runner import executed

from liegeo.history import OPERATIONS


@pytest.mark.slow
def test_notebook_03_teaches_with_thin_cells_and_widgets():
    nb = executed("03_nelder_mead_step_by_step.ipynb")
    assert nb.cells[0].cell_type == "markdown" and "What you will learn" in nb.cells[0].source
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert all(c.execution_count for c in code), "some code cells were not executed"
    assert all(len(c.source.splitlines()) <= 15 for c in code), "cells are kept thin"
    outputs = [o for c in code for o in c.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    widgets = [o for o in outputs if "application/vnd.jupyter.widget-view+json"
               in o.get("data", {})]
    assert len(widgets) >= 5, f"expected 3 players and 2 exercises, got {len(widgets)} widgets"
    images = [o for o in outputs if "image/png" in o.get("data", {})]
    assert len(images) >= 11, ("expected the five operations on SL(2) and on SO(3) and a "
                               f"convergence plot: {len(images)}")
    text = json.dumps([o.get("text", "") for o in outputs])
    assert "answer:" in text
    # each of the five operations is found in the SL(2) and in the SO(3) history and
    # printed with its decision, one line per operation, before its picture
    for group in ("result_sl2", "result_so3"):
        cell = next(c for c in code if c.source.startswith("for op in OPERATIONS")
                    and f"first_record({group}, op)" in c.source and "print(" in c.source)
        printed = "".join(o.get("text", "") for o in cell.outputs)
        for op in OPERATIONS:
            assert f"{op:17s} first at iteration" in printed, (group, op)
