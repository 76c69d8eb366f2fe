"""Notebook 00 (start here): objectives first, thin cells, every link resolves, the setup
check shows what it promises (versions, a slider, a figure, a 3-D view), and the numbers
it prints are checked independently (importlib.metadata, numpy's own functions).

The executed copy comes from tests/notebook_runner.py (one run per session), in a kernel
without conftest.py's VTK window setting, as a student's kernel would be.
"""

import importlib.metadata
import re

import numpy as np
import pytest
from notebook_runner import NOTEBOOK_DIR, PNG, WIDGET, cell, count, course_outputs, executed, text

NAME = "00_start_here.ipynb"
LINK = re.compile(r"\]\(([^)#\s]+)(?:#[^)]*)?\)")


def _markdown(nb) -> str:
    return "\n".join(c.source for c in nb.cells if c.cell_type == "markdown")


def _numbers(s: str) -> list[float]:
    return [float(x) for x in re.findall(r"[-+]?\d+\.\d+(?:e[-+]?\d+)?", s)]


def test_notebook_00_links_resolve_and_map_every_notebook():
    import nbformat

    nb = nbformat.read(NOTEBOOK_DIR / NAME, as_version=4)
    links = LINK.findall(_markdown(nb))
    missing = [t for t in links if not t.startswith("http") and not (NOTEBOOK_DIR / t).exists()]
    assert not missing, f"links to files the repository does not contain: {missing}"
    course = sorted(p.name for p in NOTEBOOK_DIR.glob("[0-9][0-9]*_*.ipynb"))
    assert set(course) <= set(links), f"not in the map: {set(course) - set(links)}"
    assert "../docs/GLOSSARY.md" in links
    # the map gives every notebook a time (a table row per notebook, last column minutes/hours)
    rows = [ln for ln in _markdown(nb).splitlines() if ln.startswith("| [")]
    assert len(rows) == len(course)
    assert all(re.search(r"\d+ ?(min|h)", r.rsplit("|", 2)[1]) for r in rows), rows


def test_angle_slider_rewrites_its_text_in_the_kernel():
    from liegeo.lessons.start_here import angle_slider

    slider, label = angle_slider().children
    slider.value = 2.0
    printed = _numbers(label.value)
    # θ, then the four entries to 3 decimals, then det
    assert printed[0] == pytest.approx(2.0)
    np.testing.assert_allclose(printed[1:5], [np.cos(2), -np.sin(2), np.sin(2), np.cos(2)],
                               atol=5e-4)
    assert printed[5] == pytest.approx(1.0)


@pytest.mark.slow
def test_notebook_00_setup_check_shows_everything():
    nb = executed(NAME)
    outputs = course_outputs(nb)       # includes: nothing on stderr (no VTK X warning)
    assert count(outputs, WIDGET) >= 1, "the slider"
    assert count(outputs, PNG) >= 4, "a figure, a 3-D view, two primer pictures"
    assert count(cell(nb, "show(sl3_cube("), PNG) == 1, "the 3-D view as a still picture"
    assert "3-D views: LIEGEO_FAST=1: still pictures" in text(cell(nb, "backend_3d()"))
    assert "fast mode: True" in text(cell(nb, 'print("fast mode:"'))


@pytest.mark.slow
def test_notebook_00_versions_are_the_installed_ones():
    lines = text(cell(executed(NAME), "versions().items()")).splitlines()
    printed = dict(line.split(maxsplit=1) for line in lines)
    for name in ("numpy", "scipy", "matplotlib", "ipywidgets", "pyvista", "vtk"):
        assert printed[name] == importlib.metadata.version(name), name
    import platform

    assert printed["python"] == platform.python_version()


@pytest.mark.slow
def test_notebook_00_primer_numbers():
    out = text(cell(executed(NAME), "so2.exp([4.2])"))
    wrapped = _numbers(out.split("log(exp(4.2)) =")[1])
    # log of a turn by 4.2 rad is 4.2 − 2π (in (−π, π]); liegeo's printed as a numpy
    # array (8 decimals), the difference as a float (repr)
    assert wrapped[0] == pytest.approx(4.2 - 2 * np.pi, abs=5e-9)
    assert wrapped[-1] == pytest.approx(4.2 - 2 * np.pi, abs=1e-12)
    out = text(cell(executed(NAME), "A B = B A ?"))
    assert "A B = B A ? False" in out
    from scipy.spatial.transform import Rotation

    ab = Rotation.from_rotvec([0.5, 0, 0]) * Rotation.from_rotvec([0, 0, 0.5])
    logab = _numbers(out.split("log(A B)      :")[1].splitlines()[0])
    np.testing.assert_allclose(logab, ab.as_rotvec(), atol=5e-5)   # printed to 4 decimals


def test_3d_backend_falls_back_to_static_when_trame_is_missing(monkeypatch):
    import importlib.util

    from liegeo import _notebook_env as env

    monkeypatch.setenv("LIEGEO_FAST", "1")
    assert env.backend_3d()[0] == "static"
    monkeypatch.setenv("LIEGEO_FAST", "0")
    installed = all(importlib.util.find_spec(m) for m in env.TRAME_MODULES)
    assert env.backend_3d()[0] == ("trame" if installed else "static")
    monkeypatch.setattr(env, "TRAME_MODULES", env.TRAME_MODULES + ("no_such_trame_module",))
    backend, why = env.backend_3d()
    assert backend == "static" and "no_such_trame_module" in why


def test_offscreen_vtk_window_is_chosen_only_without_a_display(monkeypatch):
    import ctypes.util

    from liegeo import _notebook_env as env

    monkeypatch.setattr(env.sys, "platform", "linux")
    monkeypatch.delenv("VTK_DEFAULT_OPENGL_WINDOW", raising=False)
    monkeypatch.setenv("DISPLAY", ":0")
    assert env.configure_offscreen_vtk() is None
    monkeypatch.delenv("DISPLAY")
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    expected = next((w for w, lib in env.OFFSCREEN_WINDOWS if ctypes.util.find_library(lib)), None)
    assert env.configure_offscreen_vtk() == expected
    monkeypatch.setenv("VTK_DEFAULT_OPENGL_WINDOW", "vtkOSOpenGLRenderWindow")   # the user's
    assert env.configure_offscreen_vtk() == "vtkOSOpenGLRenderWindow"
