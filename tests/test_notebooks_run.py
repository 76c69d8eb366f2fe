"""Every course notebook runs top to bottom without an error (``LIEGEO_FAST=1`` sizes),
and keeps the course's promises: objectives first, thin cells, nothing on stderr, "What to
remember" last; every notebook but 00 ends with its References; no link points at a file
the repository does not contain.

One test per ``notebooks/*.ipynb`` (see tests/notebook_runner.py for how).
"""

import re

import nbformat
import pytest
from notebook_runner import NOTEBOOK_DIR, code_cells, course_outputs, ends_with_references, executed

NOTEBOOKS = sorted(p.name for p in NOTEBOOK_DIR.glob("*.ipynb"))
ALL_NOTEBOOKS = sorted(str(p.relative_to(NOTEBOOK_DIR)) for p in NOTEBOOK_DIR.rglob("*.ipynb"))
#: A markdown link's target, without its #anchor.
LINK = re.compile(r"\]\(([^)#\s]+)(?:#[^)]*)?\)")


def test_the_course_has_notebooks():
    assert NOTEBOOKS, f"no notebooks found in {NOTEBOOK_DIR}"


@pytest.mark.slow
@pytest.mark.parametrize("name", NOTEBOOKS)
def test_notebook_runs_top_to_bottom(name):
    nb = executed(name)
    assert [c for c in code_cells(nb) if c.source.strip()], f"{name} has no code"
    course_outputs(nb)


@pytest.mark.parametrize("name", [n for n in NOTEBOOKS if not n.startswith("00_")])
def test_notebook_ends_with_references(name):
    nb = nbformat.read(NOTEBOOK_DIR / name, as_version=4)
    assert ends_with_references(nb), f"{name}: the last markdown cell has no '## References'"


@pytest.mark.parametrize("name", ALL_NOTEBOOKS)
def test_notebook_links_resolve(name):
    path = NOTEBOOK_DIR / name
    nb = nbformat.read(path, as_version=4)
    text = "\n".join(c.source for c in nb.cells if c.cell_type == "markdown")
    targets = [t for t in LINK.findall(text) if not re.match(r"[a-z]+:", t)]
    missing = [t for t in targets if not (path.parent / t).exists()]
    assert not missing, f"{name} links to files the repository does not contain: {missing}"


@pytest.mark.slow
def test_the_stderr_check_catches_vtk_s_x_warning(tmp_path):
    """Without liegeo's off-screen choice a render prints VTK's X warning into the page, and
    the runner's check fails on it; importing liegeo.views3d first keeps the page clean."""
    from notebook_runner import checked_outputs, run

    render = ("import pyvista as pv\npl = pv.Plotter(off_screen=True)\n"
              "pl.add_mesh(pv.Sphere())\n_ = pl.screenshot()")
    bare = run(nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(render)]), tmp_path)
    with pytest.raises(AssertionError, match="bad X server connection"):
        checked_outputs(bare)
    fixed = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(
        "import liegeo.views3d\n" + render)])
    checked_outputs(run(fixed, tmp_path))
