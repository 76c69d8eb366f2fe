"""Print requirements-lab.lock: the lines of requirements.lock that ``make lab`` needs.

Those are the distributions reachable from liegeo's core dependencies and its
"notebooks" extra (with the extras they ask for), following each installed
distribution's own metadata, for this interpreter and platform. Run it in an
environment where all of requirements.lock is installed (``make lab-lock``);
it needs no network. The lines are copied verbatim, in the lock's order.

Usage: python scripts/lab_lock.py [path/to/requirements.lock] > requirements-lab.lock
"""

from __future__ import annotations

import pathlib
import re
import sys
from importlib.metadata import PackageNotFoundError, requires

from packaging.requirements import Requirement

ROOT = ("liegeo", frozenset({"notebooks"}))


def normalise(name: str) -> str:
    """PEP 503 name: lower case, runs of ``-_.`` as one ``-``."""
    return re.sub(r"[-_.]+", "-", name).lower()


def closure(root: str, extras: frozenset[str]) -> set[str]:
    """Normalised names of every distribution ``root[extras]`` needs, itself excluded."""
    seen: set[tuple[str, frozenset[str]]] = set()
    todo = [(normalise(root), extras)]
    names: set[str] = set()
    while todo:
        name, ex = todo.pop()
        if (name, ex) in seen:
            continue
        seen.add((name, ex))
        try:
            reqs = requires(name) or []
        except PackageNotFoundError:
            sys.exit(f"lab_lock: {name} is not installed; install requirements.lock first")
        for line in reqs:
            req = Requirement(line)
            env_ok = req.marker is None or any(
                req.marker.evaluate({"extra": e}) for e in (ex or {""}))
            if env_ok:
                child = normalise(req.name)
                names.add(child)
                todo.append((child, frozenset(req.extras)))
    names.discard(normalise(root))
    return names


def main(lock_path: str = "requirements.lock") -> None:
    wanted = closure(*ROOT)
    lines = pathlib.Path(lock_path).read_text().splitlines()
    pinned = {normalise(line.split("==")[0]): line for line in lines if "==" in line}
    missing = sorted(wanted - set(pinned))
    if missing:
        sys.exit(f"lab_lock: not pinned in {lock_path}: {missing}")
    for name, line in pinned.items():
        if name in wanted:
            print(line)


if __name__ == "__main__":
    main(*sys.argv[1:])
