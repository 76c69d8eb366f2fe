"""The other ways in — conda's environment.yml and Binder's binder/ — stay in step
with pyproject.toml, requirements.lock and scripts/system-deps.sh."""

import os
import pathlib
import re
import subprocess
from importlib.metadata import requires

import yaml

REPO = pathlib.Path(__file__).resolve().parent.parent


def _name(requirement: str) -> str:
    """Normalised distribution name of a requirement string ('trame_vtk>=2' -> 'trame-vtk')."""
    return re.split(r"[<>=!~ \[;]", requirement.strip(), maxsplit=1)[0].lower().replace("_", "-")


def test_conda_environment_has_the_core_and_notebook_packages():
    # liegeo's installed metadata (from pyproject.toml): core, and the "notebooks" extra
    wanted = {_name(r) for r in requires("liegeo")
              if "extra ==" not in r or 'extra == "notebooks"' in r}
    env = yaml.safe_load((REPO / "environment.yml").read_text())
    assert env["channels"] == ["conda-forge"]
    conda = {_name(d) for d in env["dependencies"] if isinstance(d, str)}
    assert "python=3.11" in env["dependencies"]
    pip = next(d["pip"] for d in env["dependencies"] if isinstance(d, dict))
    assert pip == ["trame-pyvista[jupyter]", "-e ."]
    # trame-pyvista is not on conda-forge, so it comes through the pip section
    have = conda | {_name(d) for d in pip}
    assert wanted <= have, f"missing from environment.yml: {sorted(wanted - have)}"


def test_binder_installs_the_lock_and_the_proxy():
    lines = [line.strip() for line in (REPO / "binder" / "requirements.txt").read_text()
             .splitlines() if line.strip() and not line.startswith("#")]
    assert "-r ../requirements.lock" in lines
    assert (REPO / "binder" / "../requirements.lock").resolve().exists()
    lock = (REPO / "requirements.lock").read_text().splitlines()
    names = {_name(line) for line in lock if line.strip() and not line.startswith("#")}
    assert {"jupyter-server-proxy", "trame-pyvista"} <= names
    assert (REPO / "binder" / "runtime.txt").read_text().strip() == "python-3.11"
    for script in ("postBuild", "start"):
        assert os.access(REPO / "binder" / script, os.X_OK), f"binder/{script} not executable"


def test_binder_apt_packages_are_the_gl_group_of_system_deps():
    apt = {line.strip() for line in (REPO / "binder" / "apt.txt").read_text().splitlines()
           if line.strip() and not line.startswith("#")}
    script = (REPO / "scripts" / "system-deps.sh").read_text()
    gl = set(re.search(r'\[gl\]="([^"]*)"', script).group(1).split())
    assert apt == gl


def test_binder_start_sets_the_proxy_prefix_and_runs_the_command():
    out = subprocess.run([str(REPO / "binder" / "start"), "sh", "-c",
                          "echo $PYVISTA_TRAME_SERVER_PROXY_PREFIX $VTK_DEFAULT_OPENGL_WINDOW"],
                         capture_output=True, text=True, check=True, env={"PATH": "/usr/bin:/bin"})
    assert out.stdout.split() == ["/proxy/", "vtkEGLRenderWindow"]


def test_system_deps_rejects_an_unknown_group():
    out = subprocess.run([str(REPO / "scripts" / "system-deps.sh"), "gpu"],
                         capture_output=True, text=True)
    assert out.returncode == 2 and "unknown group 'gpu'" in out.stderr
