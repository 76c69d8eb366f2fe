"""How the notebooks are being run: full size for students, small for tests; and a quiet
off-screen 3-D setup.

``LIEGEO_FAST=1`` (set by ``tests/conftest.py`` and by the notebook runners)
asks the notebooks for small sizes and static 3-D pictures; it never skips a cell.

Importing this module (``liegeo.views3d`` does, before it draws anything) also
chooses VTK's off-screen window on a machine without a display: VTK otherwise
tries an X server first and prints "bad X server connection" into the
notebook — a setup warning no student should see (:func:`configure_offscreen_vtk`).
"""

import ctypes.util
import importlib.util
import os
import sys

#: VTK window classes for rendering without a display, best first, with the
#: shared library each needs: Mesa EGL (PRACTICE.md: 0.9–2.2 s a render here),
#: then OSMesa (software).
OFFSCREEN_WINDOWS = (("vtkEGLRenderWindow", "EGL"), ("vtkOSOpenGLRenderWindow", "OSMesa"))

#: Modules pyvista's interactive ``trame`` Jupyter backend needs.
TRAME_MODULES = ("trame", "trame_vtk", "trame_vuetify", "trame_pyvista")


def fast_mode() -> bool:
    """True when the environment variable ``LIEGEO_FAST`` is set to ``1``.

    Examples
    --------
    In a notebook cell::

        n_trials = 5 if fast_mode() else 50
    """
    return os.environ.get("LIEGEO_FAST", "0") == "1"


def has_display() -> bool:
    """True when an X or Wayland display is available (or the platform is not Linux)."""
    if not sys.platform.startswith("linux"):
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def configure_offscreen_vtk() -> str | None:
    """On a Linux machine without a display, tell VTK which off-screen window to use.

    Sets ``VTK_DEFAULT_OPENGL_WINDOW`` (unless the user already set it) to the
    first window of :data:`OFFSCREEN_WINDOWS` whose library is installed. It
    must happen before VTK creates its first render window; VTK reads the
    variable then.

    Returns
    -------
    str or None
        The window class in use, or None when there is a display or no
        off-screen library (VTK then chooses itself).
    """
    if "VTK_DEFAULT_OPENGL_WINDOW" in os.environ:
        return os.environ["VTK_DEFAULT_OPENGL_WINDOW"]
    if has_display():
        return None
    for window, library in OFFSCREEN_WINDOWS:
        if ctypes.util.find_library(library):
            os.environ["VTK_DEFAULT_OPENGL_WINDOW"] = window
            return window
    return None


def interactive_3d_available() -> bool:
    """True when pyvista's interactive ``trame`` backend can be imported.

    Without it the 3-D views fall back to still pictures (``"static"``).
    """
    return all(importlib.util.find_spec(m) is not None for m in TRAME_MODULES)


def backend_3d() -> tuple[str, str]:
    """The pyvista Jupyter backend the notebooks use, and why.

    Returns
    -------
    (backend, reason)
        ``"static"`` under ``LIEGEO_FAST=1`` or when trame is missing,
        else ``"trame"`` (turn the view with the mouse).
    """
    if fast_mode():
        return "static", "LIEGEO_FAST=1: still pictures"
    if not interactive_3d_available():
        missing = [m for m in TRAME_MODULES if importlib.util.find_spec(m) is None]
        return "static", f"interactive backend missing ({', '.join(missing)}): still pictures"
    return "trame", "interactive (trame): drag to turn, scroll to zoom"


configure_offscreen_vtk()


def redraws_in_place(stream) -> bool:
    """Whether ``stream`` redraws a bar in place: a terminal, or a Jupyter kernel's output."""
    try:
        if stream.isatty():
            return True
    except (AttributeError, ValueError):
        return False
    shell = sys.modules.get("IPython")
    if shell is None:
        return False
    ip = shell.get_ipython()
    return ip is not None and "IPKernelApp" in getattr(ip, "config", {})
