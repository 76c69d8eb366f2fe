"""Every way in agrees with the one source of truth.

pyproject.toml declares the dependencies (with lower bounds) and the minimum
Python; requirements.lock pins exact versions of core + "notebooks" + "test";
requirements-lab.lock is the part of it the course needs. Everything else —
the Makefile, the README, conda's environment.yml, Binder's binder/ — is
checked here against those, and the lock against the metadata of the
packages it pins (what pip itself would check).
"""

import os
import pathlib
import re
import subprocess
import sys
import tomllib
from importlib.metadata import PackageNotFoundError, distribution

import pytest
import yaml
from packaging.requirements import Requirement
from packaging.specifiers import SpecifierSet
from packaging.version import Version

REPO = pathlib.Path(__file__).resolve().parent.parent
PYPROJECT = tomllib.loads((REPO / "pyproject.toml").read_text())
#: Extras the full lock must pin (``make lock`` resolves exactly these).
LOCKED_EXTRAS = ("notebooks", "test")
#: Test tools that ``make lab`` must not install.
TEST_TOOLS = {"pytest", "hypothesis", "ruff", "playwright", "nbstripout"}


def _name(requirement: str) -> str:
    """PEP 503 name of a requirement string ('trame_vtk>=2' -> 'trame-vtk')."""
    return re.sub(r"[-_.]+", "-", Requirement(requirement).name).lower()


def _lock(path: str) -> dict[str, str]:
    """``{name: version}`` of a lock file (``name==version`` lines)."""
    out = {}
    for line in (REPO / path).read_text().splitlines():
        line = line.split("#")[0].strip()
        if line:
            name, sep, version = line.partition("==")
            assert sep and version, f"{path}: not an exact pin: {line!r}"
            out[_name(name)] = version
    return out


def _declared(*groups: str) -> list[Requirement]:
    """pyproject.toml's requirements: ``"core"`` and/or extras by name.

    An extra that names liegeo's own extras (``liegeo[parallel]``) brings theirs.
    """
    out = []
    for g in groups:
        lines = (PYPROJECT["project"]["dependencies"] if g == "core"
                 else PYPROJECT["project"]["optional-dependencies"][g])
        for r in map(Requirement, lines):
            out += _declared(*sorted(r.extras)) if r.name == "liegeo" else [r]
    return out


def _min_python() -> Version:
    spec = SpecifierSet(PYPROJECT["project"]["requires-python"])
    (clause,) = list(spec)                  # one ">=X.Y" clause, nothing else to keep in step
    assert clause.operator == ">="
    return Version(clause.version)


def _requirements_of(name: str, extras=frozenset()) -> list[Requirement]:
    """The installed distribution's requirements that apply here (markers, ``extras``)."""
    out = []
    for line in distribution(name).requires or []:
        r = Requirement(line)
        if r.marker is None or any(r.marker.evaluate({"extra": e}) for e in (extras or {""})):
            out.append(r)
    return out


def _closure(roots: list[Requirement]) -> set[str]:
    """Names of every distribution the requirements ``roots`` pull in (by installed metadata)."""
    seen, names, todo = set(), set(), list(roots)
    while todo:
        r = todo.pop()
        key = (_name(str(r)), frozenset(r.extras))
        if key in seen:
            continue
        seen.add(key)
        names.add(key[0])
        todo += _requirements_of(key[0], key[1])
    return names


# ------------------------------------------------------------------ Python version
def test_the_minimum_python_is_the_same_everywhere():
    v = _min_python()
    mm = f"{v.major}.{v.minor}"
    assert PYPROJECT["tool"]["ruff"]["target-version"] == f"py{v.major}{v.minor}"
    assert re.search(r"^MIN_PYTHON := (\S+)$", (REPO / "Makefile").read_text(), re.M).group(1) == mm
    readme = (REPO / "README.md").read_text()
    assert re.search(r"only `python3` \((\d+\.\d+) or\s+newer", readme).group(1) == mm
    env = yaml.safe_load((REPO / "environment.yml").read_text())
    assert f"python={mm}" in env["dependencies"]
    assert (REPO / "binder" / "runtime.txt").read_text().strip() == f"python-{mm}"
    assert sys.version_info >= (v.major, v.minor)


def test_every_locked_package_installs_on_the_minimum_python():
    v = _min_python()
    for name, version in _lock("requirements.lock").items():
        try:
            meta = distribution(name).metadata
        except PackageNotFoundError:
            continue                         # not installed here: nothing to read
        if meta["Version"] != version or not meta.get("Requires-Python"):
            continue
        assert v in SpecifierSet(meta["Requires-Python"]), \
            f"{name}=={version} needs Python {meta['Requires-Python']}, pyproject says >={v}"


# ------------------------------------------------------------------ the locks
def test_every_declared_dependency_is_pinned_within_its_bounds():
    lock = _lock("requirements.lock")
    for r in _declared("core", *LOCKED_EXTRAS):
        name = _name(str(r))
        assert name in lock, f"{r} (pyproject.toml) is not pinned in requirements.lock"
        assert r.specifier.contains(lock[name], prereleases=True), \
            f"requirements.lock pins {name}=={lock[name]}, pyproject.toml asks {r}"
    # other extras (bench) need not be locked; where they are, the pin must fit
    for extra in set(PYPROJECT["project"]["optional-dependencies"]) - set(LOCKED_EXTRAS):
        for r in _declared(extra):
            name = _name(str(r))
            if name in lock:
                assert r.specifier.contains(lock[name], prereleases=True), (name, lock[name], r)


def test_the_lock_satisfies_the_requirements_of_every_package_it_pins():
    lock = _lock("requirements.lock")
    checked = 0
    for name, version in lock.items():
        try:
            if distribution(name).version != version:
                continue                     # another version installed here: no metadata
        except PackageNotFoundError:
            continue
        checked += 1
        for r in _requirements_of(name):
            dep = _name(str(r))
            assert dep in lock, f"{name}=={version} needs {r}, not in requirements.lock"
            assert r.specifier.contains(lock[dep], prereleases=True), \
                f"{name}=={version} needs {r}; requirements.lock pins {dep}=={lock[dep]}"
    assert checked > 0.9 * len(lock), "most of the lock should be installed where tests run"


def test_the_lab_lock_is_the_course_part_of_the_lock_and_no_test_tools():
    full_lines = set((REPO / "requirements.lock").read_text().splitlines())
    lab_lines = [x for x in (REPO / "requirements-lab.lock").read_text().splitlines()
                 if x.strip() and not x.startswith("#")]
    stray = [x for x in lab_lines if x not in full_lines]
    assert not stray, f"requirements-lab.lock lines not in requirements.lock: {stray}"
    lab = set(_lock("requirements-lab.lock"))
    needed = _closure(_declared("core", "notebooks")) - {"liegeo"}
    assert needed - lab == set(), f"make lab would miss {sorted(needed - lab)} " \
        "(append the lines from requirements.lock, or run `make lab-lock`)"
    assert lab - needed == set(), f"requirements-lab.lock has what the course does not " \
        f"need: {sorted(lab - needed)} (run `make lab-lock`)"
    assert not lab & TEST_TOOLS


# ------------------------------------------------------------------ conda
def _implies(spec: SpecifierSet, clause) -> bool:
    """Every version ``spec`` admits also meets ``clause`` (judged clause by clause:
    ``>=8`` implies ``>=7.6``, ``<4`` implies ``<4.0.1``; anything else must appear as is)."""
    v = Version(clause.version) if "*" not in clause.version else None
    for c in spec:
        if str(c) == str(clause):
            return True
        if v is None or "*" in c.version:
            continue
        w = Version(c.version)
        if clause.operator in (">=", ">") and (c.operator in (">=", "==") and w > v
                                                or c.operator == ">" and w >= v):
            return True
        if clause.operator in ("<=", "<") and (c.operator in ("<=", "==", "<") and w < v
                                                or c.operator == "<" and w <= v):
            return True
    return False


def _conda_env():
    env = yaml.safe_load((REPO / "environment.yml").read_text())
    conda = {}
    for d in env["dependencies"]:
        if isinstance(d, str) and not d.startswith(("python=", "pip")):
            conda[_name(d)] = Requirement(d)
    pip = next(d["pip"] for d in env["dependencies"] if isinstance(d, dict))
    return env, conda, pip


def test_conda_environment_has_the_core_and_notebook_packages_with_their_bounds():
    env, conda, pip = _conda_env()
    assert env["channels"] == ["conda-forge"]
    assert pip[-1] == "-e ."
    pip_reqs = {_name(p): Requirement(p) for p in pip[:-1]}
    lock = _lock("requirements-lab.lock")
    for r in _declared("core", "notebooks"):
        name = _name(str(r))
        assert (name in conda) != (name in pip_reqs), f"{name}: once in environment.yml"
        if name in conda:      # pyproject's bounds, maybe tighter, and the tested version fits
            assert all(_implies(conda[name].specifier, c) for c in r.specifier), \
                f"environment.yml {conda[name]} is looser than pyproject.toml's {r}"
            assert conda[name].specifier.contains(lock[name]), (conda[name], lock[name])
    for name, r in pip_reqs.items():   # pip packages: exactly the lock's versions and extras
        assert str(r.specifier) == f"=={lock[name]}", f"environment.yml pip: {r} vs lock"
    assert pip_reqs["trame-pyvista"].extras == {"jupyter"}


def test_pip_in_conda_replaces_no_conda_package():
    """What the pip section pulls in, and needs from conda, conda already satisfies."""
    _, conda, pip = _conda_env()
    todo = [Requirement(p) for p in pip[:-1]]
    seen = set()
    while todo:
        r = todo.pop()
        name = _name(str(r))
        if name in conda:
            # every bound pip would enforce is one of conda's own bounds
            assert all(_implies(conda[name].specifier, c) for c in r.specifier), \
                f"pip needs {r}; environment.yml has {conda[name]}: pip may replace it"
            continue
        if (name, frozenset(r.extras)) in seen:
            continue
        seen.add((name, frozenset(r.extras)))
        todo += _requirements_of(name, frozenset(r.extras))


# ------------------------------------------------------------------ Binder
def test_binder_installs_the_lab_lock_and_the_proxy():
    lines = [line.strip() for line in (REPO / "binder" / "requirements.txt").read_text()
             .splitlines() if line.strip() and not line.startswith("#")]
    assert lines == ["-r ../requirements-lab.lock"]
    assert {"jupyter-server-proxy", "trame-pyvista"} <= set(_lock("requirements-lab.lock"))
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


@pytest.mark.parametrize("path", ["requirements.lock", "requirements-lab.lock"])
def test_locks_have_one_pin_per_package(path):
    names = [_name(x.split("==")[0]) for x in (REPO / path).read_text().splitlines()
             if x.strip() and not x.startswith("#")]
    assert len(names) == len(set(names)), \
        f"{path}: pinned twice: {sorted({n for n in names if names.count(n) > 1})}"
