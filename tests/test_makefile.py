"""The Makefile's install plan, read with ``make -n`` / ``make -q`` in a scratch copy.

``make lab`` installs requirements-lab.lock only (no test tools), ``make test``
the whole lock; both stop at their stamps once done (idempotent) and redo only
what a changed lock needs; an old Python gets the message with the version
pyproject.toml asks for.
"""

import os
import pathlib
import shutil
import subprocess
import time
import tomllib

import pytest

REPO = pathlib.Path(__file__).resolve().parent.parent
MIN = tomllib.loads((REPO / "pyproject.toml").read_text())["project"]["requires-python"][2:]
FILES = ("Makefile", "pyproject.toml", "requirements.lock", "requirements-lab.lock")

pytestmark = pytest.mark.skipif(shutil.which("make") is None, reason="needs GNU make")


@pytest.fixture
def scratch(tmp_path):
    for f in FILES:
        shutil.copy(REPO / f, tmp_path / f)
    (tmp_path / "scripts").mkdir()
    shutil.copy(REPO / "scripts" / "system-deps.sh", tmp_path / "scripts")
    return tmp_path


def _make(where, *args, check=False):
    return subprocess.run(["make", "-C", str(where), *args], capture_output=True, text=True,
                          timeout=60, check=check)


def _stamp(where, *names):
    (where / ".venv" / "bin").mkdir(parents=True, exist_ok=True)
    later = time.time() + 10
    for name in names:
        path = where / ".venv" / name
        path.touch()
        os.utime(path, (later, later))


def test_make_lab_on_a_fresh_machine_installs_the_lab_lock_and_no_test_tools(scratch):
    plan = _make(scratch, "-n", "lab", check=True).stdout
    assert "-r requirements-lab.lock" in plan
    assert "-r requirements.lock" not in plan
    assert "--no-deps --config-settings editable_mode=compat -e ." in plan and "jupyter lab" in plan
    assert f"sys.version_info < ({MIN.replace('.', ', ')})" in plan   # MIN_PYTHON as a tuple


def test_make_test_on_a_fresh_machine_installs_the_lab_lock_then_the_whole_lock(scratch):
    plan = _make(scratch, "-n", "test", check=True).stdout
    lab, full = plan.index("-r requirements-lab.lock"), plan.index("-r requirements.lock")
    assert lab < full < plan.index("-m pytest")


def test_installed_stamps_make_both_targets_install_nothing(scratch):
    _stamp(scratch, ".installed-lab", ".installed")
    assert _make(scratch, "-q", ".venv/.installed").returncode == 0
    for target in ("lab", "test"):
        assert "pip install" not in _make(scratch, "-n", target, check=True).stdout


def test_pins_appended_to_the_lock_reinstall_the_lock_only(scratch):
    _stamp(scratch, ".installed-lab", ".installed")
    later = time.time() + 20
    os.utime(scratch / "requirements.lock", (later, later))
    plan = _make(scratch, "-n", "test", check=True).stdout
    assert "-r requirements.lock" in plan and "-r requirements-lab.lock" not in plan
    assert "pip install" not in _make(scratch, "-n", "lab", check=True).stdout


def test_an_old_python_is_refused_with_the_version_to_use(scratch):
    old = scratch / "python-old"
    old.write_text("#!/bin/sh\nexit 1\n")             # sys.exit(True): version too old
    old.chmod(0o755)
    out = _make(scratch, "lab", f"PYTHON={old}")
    assert out.returncode != 0
    assert f"resolved for Python >= {MIN}" in out.stderr and f"python{MIN}" in out.stderr
    assert not (scratch / ".venv").exists()
