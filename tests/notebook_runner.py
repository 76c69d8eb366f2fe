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
