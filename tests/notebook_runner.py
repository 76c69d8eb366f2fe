"""Execute a course notebook once per test session and share the result.

Both the all-notebooks runner (tests/test_notebooks_run.py) and the content
checks of single notebooks (tests/test_notebook_03.py) read the executed
copy, so each notebook runs once per session. Executed with nbclient in a
fresh python3 kernel, working directory ``notebooks/``, ``LIEGEO_FAST=1``
(set in conftest.py, inherited by the kernel); outputs are not written back,
so the stored notebooks stay clean.
"""

import functools
import pathlib

import nbformat
from nbclient import NotebookClient

NOTEBOOK_DIR = pathlib.Path(__file__).resolve().parent.parent / "notebooks"

#: Seconds one cell may take before the run is declared hung. Cells in fast
#: mode take seconds; 600 s leaves room for a loaded 2-core machine.
CELL_TIMEOUT = 600


@functools.cache
def executed(name: str) -> nbformat.NotebookNode:
    """The notebook ``notebooks/<name>`` after a top-to-bottom run.

    Raises nbclient's ``CellExecutionError``, naming the cell, on any error.
    """
    nb = nbformat.read(NOTEBOOK_DIR / name, as_version=4)
    NotebookClient(nb, timeout=CELL_TIMEOUT, kernel_name="python3",
                   resources={"metadata": {"path": str(NOTEBOOK_DIR)}}).execute()
    return nb


def code_cells(nb: nbformat.NotebookNode) -> list:
    """The code cells of an executed notebook."""
    return [c for c in nb.cells if c.cell_type == "code"]


def cell(nb: nbformat.NotebookNode, marker: str):
    """The one executed code cell whose source contains ``marker``."""
    cells = [c for c in code_cells(nb) if marker in c.source]
    assert len(cells) == 1, f"{len(cells)} cells contain {marker!r}"
    return cells[0]


def text(cells) -> str:
    """Everything the given cells (or one cell) printed, joined."""
    cells = [cells] if hasattr(cells, "outputs") else cells
    return "\n".join(o.get("text", "") for c in cells for o in c.outputs)


def count(outputs, mime: str) -> int:
    """How many of the outputs (or of one cell's outputs) carry ``mime``."""
    outputs = outputs.outputs if hasattr(outputs, "outputs") else outputs
    return sum(mime in o.get("data", {}) for o in outputs)


PNG = "image/png"
WIDGET = "application/vnd.jupyter.widget-view+json"


def course_outputs(nb: nbformat.NotebookNode) -> list:
    """Check what every course notebook promises, and return all its code-cell outputs.

    Learning objectives first ("What you will learn"), "What to remember" in the
    last cell, every code cell executed and at most 15 lines (thin cells: the
    logic lives in liegeo), no error output.
    """
    assert nb.cells[0].cell_type == "markdown" and "What you will learn" in nb.cells[0].source
    assert "What to remember" in nb.cells[-1].source
    code = code_cells(nb)
    assert all(c.execution_count for c in code), "some code cells were not executed"
    assert all(len(c.source.splitlines()) <= 15 for c in code), "cells are kept thin"
    outputs = [o for c in code for o in c.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    return outputs
