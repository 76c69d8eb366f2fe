"""The command line's start-up stays light: ``import liegeo.__main__`` (what ``liegeo``
and ``python -m liegeo`` import before reading an argument) leaves out the packages only
some subcommands or outputs need, which cost 0.1-0.6 s each to import."""

import os
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parent.parent

#: Imported later by what needs them: numpy, scipy and numba once the command is known
#: not to go to a running ``liegeo serve`` (whose route needs none of them), matplotlib for
#: the reproduce figures, pyvista and ipywidgets for the notebooks, scipy.spatial for
#: --init search and the reproduce draws, scipy.optimize for the baselines.
HEAVY = ("numpy", "scipy", "numba", "nibabel", "matplotlib", "pyvista", "ipywidgets",
         "scipy.spatial", "scipy.optimize")


def test_starting_the_cli_imports_no_heavy_package():
    code = ("import sys, liegeo.__main__; "
            f"print(' '.join(m for m in {HEAVY!r} if m in sys.modules))")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(ROOT), os.environ.get("PYTHONPATH", "")]).rstrip(os.pathsep))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=env, check=True, timeout=120)
    assert out.stdout.split() == []


def test_the_check_sees_an_import():
    """The same probe reports a heavy package once it is imported (the check can fail)."""
    code = ("import sys, liegeo.__main__, scipy.spatial; "
            f"print(' '.join(m for m in {HEAVY!r} if m in sys.modules))")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=env, check=True, timeout=120)
    assert out.stdout.split() == ["numpy", "scipy", "scipy.spatial"]
