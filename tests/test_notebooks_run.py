"""Every course notebook runs top to bottom without an error (``LIEGEO_FAST=1`` sizes).

One test per ``notebooks/*.ipynb``, executed with nbclient in a fresh kernel,
working directory ``notebooks/``; outputs are not written back (the notebooks
stay stored clean). A cell that raises fails the test with its traceback.
"""

import pathlib
import time

import nbformat
import pytest
from nbclient import NotebookClient

NOTEBOOK_DIR = pathlib.Path(__file__).resolve().parent.parent / "notebooks"
NOTEBOOKS = sorted(NOTEBOOK_DIR.glob("*.ipynb"))

#: Seconds one cell may take before the run is declared hung. Cells in fast
#: mode take seconds; 600 s leaves room for a loaded 2-core machine.
CELL_TIMEOUT = 600


def test_the_course_has_notebooks():
    assert NOTEBOOKS, f"no notebooks found in {NOTEBOOK_DIR}"


@pytest.mark.slow
@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_notebook_runs_top_to_bottom(path, monkeypatch):
    monkeypatch.setenv("LIEGEO_FAST", "1")
    nb = nbformat.read(path, as_version=4)
    client = NotebookClient(nb, timeout=CELL_TIMEOUT, kernel_name="python3",
                            resources={"metadata": {"path": str(NOTEBOOK_DIR)}})
    start = time.perf_counter()
    client.execute()  # raises CellExecutionError, naming the cell, on any error
    code = [c for c in nb.cells if c.cell_type == "code" and c.source.strip()]
    assert code, f"{path.name} has no code"
    assert all(c.execution_count for c in code), "some code cells were not executed"
    print(f"{path.name}: {len(code)} code cells in {time.perf_counter() - start:.1f} s")
