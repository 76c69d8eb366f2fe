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


@pytest.mark.slow
@pytest.mark.parametrize("name", NOTEBOOKS)
def test_prediction_exercises_show_no_answer_before_a_prediction(name):
    """A check cell (``reveal(...)``) run on the stored starter, which holds ``...``, prints
    the reminder and nothing else: the answer appears only after a prediction."""
    from liegeo.lessons.exercises import NOT_YET
    checks = [c for c in code_cells(executed(name)) if "reveal(" in c.source]
    for c in checks:
        printed = "".join(o.get("text", "") for o in c.outputs).strip()
        assert printed == NOT_YET, (name, c.source.splitlines()[0], printed)


@pytest.mark.slow
@pytest.mark.parametrize("name", ALL_NOTEBOOKS)
def test_every_widget_cell_leaves_a_still_picture(name):
    """A page rendered from the executed notebook without a kernel (nbconvert, nbviewer, a
    PDF, a site) shows what a widget shows: every cell with a widget output also has an
    image/png output (liegeo.widgets.StillPicture puts one beside the widget view)."""
    from notebook_runner import PNG, WIDGET, count
    missing = [c.source.splitlines()[0] for c in code_cells(executed(name))
               if count(c, WIDGET) and not count(c, PNG)]
    assert not missing, f"{name}: widget cells without a still picture: {missing}"


#: A check cell of an implementation exercise (liegeo.lessons.exercises.check_*).
CHECK_CALL = re.compile(r"^check_\w+\(", re.M)


@pytest.mark.slow
@pytest.mark.parametrize("name", ALL_NOTEBOOKS)
def test_implementation_exercises_are_checked(name):
    """Course notebooks: each check cell, run on the stored starter (NotImplementedError),
    says so. Solutions: each check cell passes, and prints its largest error."""
    from liegeo.lessons.exercises import NOT_DONE
    checks = [c for c in code_cells(executed(name)) if CHECK_CALL.search(c.source)]
    for c in checks:
        printed = "".join(o.get("text", "") for o in c.outputs)
        if name.startswith("solutions/"):
            assert re.search(r": right \(largest error \d\.\de-\d\d,", printed), (name, printed)
        else:
            assert printed.strip() == NOT_DONE, (name, c.source, printed)


def test_the_course_has_its_implementation_exercises():
    """01b: eq. (19); 02: left-invariance, Proposition 1 for n = 2, the extrinsic mean, the
    SL(n) projection; 03: the SE(2) reflection — each in the course and in its solution."""
    expected = {"01b": ["check_exp_sl2"], "02": ["check_left_invariance", "check_sl2_projection",
                                                 "check_extrinsic_mean", "check_sln_projection"],
                "03": ["check_se2_reflection"]}
    for nn, checks in expected.items():
        course = next(NOTEBOOK_DIR.glob(f"{nn}_*.ipynb"))
        for path in (course, NOTEBOOK_DIR / "solutions" / f"{nn}_solutions.ipynb"):
            code = "\n".join(c.source for c in nbformat.read(path, as_version=4).cells
                             if c.cell_type == "code")
            for check in checks:
                assert re.search(rf"^{check}\(", code, re.M), (path.name, check)


@pytest.mark.slow
def test_an_interactive_3d_view_carries_a_still_picture(tmp_path):
    """views3d.show with the trame backend (a student's full-mode kernel) leaves the widget
    view and a PNG of the same view in one output: a page without a kernel shows the PNG."""
    import base64

    from notebook_runner import PNG, WIDGET, checked_outputs, run
    source = ("import liegeo.views3d as v\nfrom liegeo import SL3\n"
              "v.show(v.sl3_cube(SL3().identity()), backend='trame')")
    nb = run(nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(source)]), tmp_path)
    outputs = checked_outputs(nb)
    both = [o for o in outputs if WIDGET in o.get("data", {}) and PNG in o.get("data", {})]
    assert len(both) == 1, outputs
    assert base64.b64decode(both[0]["data"][PNG]).startswith(b"\x89PNG")
