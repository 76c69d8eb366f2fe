"""Execute a course notebook once per test session and share the result.

Both the all-notebooks runner (tests/test_notebooks_run.py) and the content
checks of single notebooks (tests/test_notebook_0N.py) read the executed
copy, so each notebook runs once per session. Executed with nbclient in a
fresh python3 kernel, working directory the notebook's folder, ``LIEGEO_FAST=1``
(set in conftest.py, inherited by the kernel); outputs are not written back,
so the stored notebooks stay clean.

The kernel gets the environment a student's kernel would: conftest.py's
``VTK_DEFAULT_OPENGL_WINDOW`` and pytest's ``PYTEST_CURRENT_TEST`` are removed
(see TEST_ONLY_ENV), so a notebook that does not choose
its own off-screen window (``liegeo._notebook_env``) prints VTK's "bad X server
connection" into its outputs, and :func:`course_outputs` fails on it.
"""

import functools
import os
import pathlib
import re

import nbformat
from nbclient import NotebookClient

NOTEBOOK_DIR = pathlib.Path(__file__).resolve().parent.parent / "notebooks"
SOLUTION_DIR = NOTEBOOK_DIR / "solutions"
#: Set by the test session only; a student's kernel does not have them. With
#: PYTEST_CURRENT_TEST set, ipykernel does not forward what C libraries write to the
#: process's stderr (VTK's warnings among them) into the notebook, so the check below
#: would be blind to them.
TEST_ONLY_ENV = ("VTK_DEFAULT_OPENGL_WINDOW", "PYTEST_CURRENT_TEST")

#: Seconds one cell may take before the run is declared hung. Cells in fast
#: mode take seconds; 600 s leaves room for a loaded 2-core machine.
CELL_TIMEOUT = 600


@functools.cache
def executed(name: str) -> nbformat.NotebookNode:
    """The notebook ``notebooks/<name>`` after a top-to-bottom run.

    ``name`` may name a sub-folder, e.g. ``"solutions/01_solutions.ipynb"``; the
    kernel's working directory is the notebook's folder. Raises nbclient's
    ``CellExecutionError``, naming the cell, on any error.
    """
    path = NOTEBOOK_DIR / name
    return run(nbformat.read(path, as_version=4), path.parent)


def run(nb: nbformat.NotebookNode, folder: pathlib.Path) -> nbformat.NotebookNode:
    """Execute ``nb`` in place in a student's environment (no TEST_ONLY_ENV), cwd ``folder``."""
    env = {k: v for k, v in os.environ.items() if k not in TEST_ONLY_ENV}
    NotebookClient(nb, timeout=CELL_TIMEOUT, kernel_name="python3",
                   resources={"metadata": {"path": str(folder)}}).execute(env=env)
    return nb


def code_cells(nb: nbformat.NotebookNode) -> list:
    """The code cells of an executed notebook."""
    return [c for c in nb.cells if c.cell_type == "code"]


def cell(nb: nbformat.NotebookNode, marker: str):
    """The one executed code cell whose source contains ``marker``."""
    cells = [c for c in code_cells(nb) if marker in c.source]
    assert len(cells) == 1, f"{len(cells)} cells contain {marker!r}"
    return cells[0]


def numbers(s: str) -> list[float]:
    """The decimal numbers (with a point or an exponent) printed in ``s``, in order."""
    return [float(x) for x in re.findall(r"[-+]?\d+\.\d*(?:e[-+]?\d+)?|[-+]?\d+e[-+]?\d+", s)]


def text(cells) -> str:
    """Everything the given cells (or one cell) printed, joined."""
    cells = [cells] if hasattr(cells, "outputs") else cells
    # A cell's stream outputs are chunks of one stream (the kernel may split one print
    # into several under load): joined as they are; cells are joined by a newline.
    return "\n".join("".join(o.get("text", "") for o in c.outputs) for c in cells)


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
    logic lives in liegeo), no error output, and nothing on stderr (a warning
    of the setup, such as VTK's "bad X server connection", must not reach a
    student's page).
    """
    assert nb.cells[0].cell_type == "markdown" and "What you will learn" in nb.cells[0].source
    assert "What to remember" in nb.cells[-1].source
    return checked_outputs(nb)


def checked_outputs(nb: nbformat.NotebookNode) -> list:
    """Thin, executed code cells with no error and no stderr output; all their outputs."""
    code = code_cells(nb)
    assert all(c.execution_count for c in code), "some code cells were not executed"
    thick = [c.source.splitlines()[0] for c in code if len(c.source.splitlines()) > 15]
    assert not thick, f"cells are kept thin (≤ 15 lines): {thick}"
    outputs = [o for c in code for o in c.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    stderr = [o.text for o in outputs if o.output_type == "stream" and o.name == "stderr"]
    assert not stderr, f"stderr reached the page: {stderr}"
    return outputs


def ends_with_references(nb: nbformat.NotebookNode) -> bool:
    """True when the notebook's last markdown cell has a ``## References`` heading."""
    last = [c for c in nb.cells if c.cell_type == "markdown"][-1]
    return any(line.strip().lower() == "## references" for line in last.source.splitlines())
