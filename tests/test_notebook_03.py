"""Notebook 03 (Nelder–Mead step by step) runs top to bottom (LIEGEO_FAST=1), shows widgets.

Executed with nbclient in a fresh python3 kernel, working directory
``notebooks/``; outputs are not written back (the notebook stays stored clean).
"""

import json
import pathlib

import nbformat
from nbclient import NotebookClient

NOTEBOOK = (pathlib.Path(__file__).resolve().parent.parent / "notebooks"
            / "03_nelder_mead_step_by_step.ipynb")

#: Seconds one cell may take before the run is declared hung: cells take at most a
#: few seconds in fast mode; 300 s leaves room for a loaded 2-core machine.
CELL_TIMEOUT = 300


def test_notebook_03_runs_top_to_bottom(monkeypatch):
    monkeypatch.setenv("LIEGEO_FAST", "1")
    nb = nbformat.read(NOTEBOOK, as_version=4)
    assert nb.cells[0].cell_type == "markdown" and "What you will learn" in nb.cells[0].source
    client = NotebookClient(nb, timeout=CELL_TIMEOUT, kernel_name="python3",
                            resources={"metadata": {"path": str(NOTEBOOK.parent)}})
    client.execute()   # raises CellExecutionError, naming the cell, on any error
    code = [c for c in nb.cells if c.cell_type == "code"]
    assert all(c.execution_count for c in code), "some code cells were not executed"
    assert all(len(c.source.splitlines()) <= 15 for c in code), "cells are kept thin"
    outputs = [o for c in code for o in c.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    widgets = [o for o in outputs if "application/vnd.jupyter.widget-view+json"
               in o.get("data", {})]
    assert len(widgets) >= 5, f"expected 3 players and 2 exercises, got {len(widgets)} widgets"
    images = [o for o in outputs if "image/png" in o.get("data", {})]
    assert len(images) >= 6, f"expected the five operations and a convergence plot: {len(images)}"
    text = json.dumps([o.get("text", "") for o in outputs])
    assert "answer:" in text
