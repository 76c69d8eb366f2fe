"""Shared test configuration.

* hypothesis: no per-example deadline (these machines are noisy), a fixed
  number of examples so the suite time is predictable.
* ``png_dir``: where tests write the figures they render, kept after the run
  (``test-output/``) so a person can open them.
* matplotlib's non-interactive Agg backend and pyvista's off-screen EGL window.
* ``LIEGEO_NO_SERVER=1``: a developer's running ``liegeo serve`` never runs the
  suite's commands (``tests/test_cli_server.py`` starts its own servers without it).
"""

import os
import pathlib

import matplotlib
import pytest
from hypothesis import settings

matplotlib.use("Agg")
os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
os.environ.setdefault("LIEGEO_FAST", "1")
os.environ["LIEGEO_NO_SERVER"] = "1"

settings.register_profile("liegeo", deadline=None, max_examples=60, derandomize=True)
settings.load_profile("liegeo")

PNG_DIR = pathlib.Path(__file__).resolve().parent.parent / "test-output"


@pytest.fixture(scope="session")
def png_dir() -> pathlib.Path:
    """Folder for rendered figures (kept after the run, ignored by git)."""
    PNG_DIR.mkdir(exist_ok=True)
    return PNG_DIR
