"""Build the homework from its instructor notebooks, and grade submissions, with otter-grader.

    python scripts/assignments.py build [--out DIR]          # make assignments
    python scripts/assignments.py grade SUBMISSIONS [--out DIR]   # make grade SUBMISSIONS=…

``build`` runs ``otter assign`` on every ``assignments/source/*.ipynb`` (one instructor
notebook per homework: questions, solutions between ``# BEGIN SOLUTION`` and ``# END
SOLUTION``, public and hidden tests) and lays out, under DIR (default ``assignments/``):

* ``release/NAME.ipynb``: what students get — starters (``...`` where the solutions
  were) with the public tests, run by each ``grader.check`` cell;
* ``solutions/NAME.ipynb``: the filled-in notebooks;
* ``autograder/NAME.zip``: otter's autograder (every test, hidden ones included).

``grade`` runs ``otter run`` (locally, no container) on every ``*.ipynb`` in SUBMISSIONS,
picking the autograder by the assignment name otter stored in the notebook, and writes
``DIR/grades.csv`` with one row per question: ``notebook, question, score, max``.
A submission whose assignment has no autograder is an error, named.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import io
import json
import pathlib
import shutil
import sys
import tempfile

import nbformat

REPO = pathlib.Path(__file__).resolve().parent.parent
SOURCE = REPO / "assignments" / "source"
#: The columns of grades.csv (what a lecturer's spreadsheet imports).
COLUMNS = ("notebook", "question", "score", "max")


@contextlib.contextmanager
def _quiet(what: str):
    """Keep otter's own printing (logo, tables) off the terminal unless it fails.

    otter is called in this process (its Python API, the same code as its command line):
    importing it once, not once per notebook, saves seconds a notebook.
    """
    out = io.StringIO()
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
            yield
    except BaseException:
        sys.stderr.write(f"otter failed on {what}:\n{out.getvalue()}")
        raise


def _assign(src: pathlib.Path, dist: pathlib.Path) -> None:
    from otter.assign import main as otter_assign

    with _quiet(str(src)):
        otter_assign(str(src), str(dist), no_pdfs=True)


def _run(path: pathlib.Path, zipfile: pathlib.Path, tmp: str) -> None:
    from otter.run import main as otter_run

    with _quiet(str(path)):
        otter_run(str(path.resolve()), autograder=str(zipfile), output_dir=tmp, no_logo=True)


def build(out: pathlib.Path) -> list[str]:
    """Run ``otter assign`` on every instructor notebook; lay out release/, solutions/ and
    autograder/ under ``out``. Returns the assignment names."""
    sources = sorted(SOURCE.glob("*.ipynb"))
    if not sources:
        sys.exit(f"no instructor notebooks in {SOURCE}")
    for sub in ("release", "solutions", "autograder"):
        shutil.rmtree(out / sub, ignore_errors=True)
        (out / sub).mkdir(parents=True)
    names = []
    for src in sources:
        with tempfile.TemporaryDirectory() as tmp:
            dist = pathlib.Path(tmp) / "dist"
            _assign(src, dist)
            shutil.copy(dist / "student" / src.name, out / "release" / src.name)
            shutil.copy(dist / "autograder" / src.name, out / "solutions" / src.name)
            (zipfile,) = (dist / "autograder").glob("*.zip")       # otter stamps the time
            shutil.copy(zipfile, out / "autograder" / f"{src.stem}.zip")
        names.append(src.stem)
        print(f"assignments: {src.stem}: release, solution and autograder built")
    return names


def _assignment_name(path: pathlib.Path) -> str:
    nb = nbformat.read(path, as_version=4)
    name = nb.metadata.get("otter", {}).get("assignment_name")
    if not name:
        sys.exit(f"{path}: not an otter notebook from `make assignments` (no assignment name)")
    return name


def grade_one(path: pathlib.Path, autograder: pathlib.Path) -> list[dict]:
    """Grade one notebook with ``otter run``; one row per question (hidden tests counted)."""
    name = _assignment_name(path)
    zipfile = autograder / f"{name}.zip"
    if not zipfile.exists():
        sys.exit(f"{path}: no autograder {zipfile} for assignment {name!r} (make assignments)")
    with tempfile.TemporaryDirectory() as tmp:
        _run(path, zipfile, tmp)
        results = json.loads((pathlib.Path(tmp) / "results.json").read_text())
    return [{"notebook": path.name, "question": t["name"], "score": float(t["score"]),
             "max": float(t["max_score"])}
            for t in results["tests"] if "max_score" in t]     # not the "Public Tests" summary


def grade(submissions: pathlib.Path, out: pathlib.Path) -> pathlib.Path:
    """Grade every ``*.ipynb`` in ``submissions``; write and return ``out/grades.csv``."""
    notebooks = sorted(submissions.glob("*.ipynb"))
    if not notebooks:
        sys.exit(f"no notebooks to grade in {submissions}")
    rows = []
    for path in notebooks:
        mine = grade_one(path, out / "autograder")
        rows += mine
        print(f"graded {path.name}: {sum(r['score'] for r in mine):g} / "
              f"{sum(r['max'] for r in mine):g}")
    target = out / "grades.csv"
    with target.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
    print(f"wrote {target}")
    return target


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)
    b = sub.add_parser("build", help="otter assign every instructor notebook")
    g = sub.add_parser("grade", help="otter run every submitted notebook; write grades.csv")
    g.add_argument("submissions", type=pathlib.Path)
    for p in (b, g):
        p.add_argument("--out", type=pathlib.Path, default=REPO / "assignments")
    args = parser.parse_args(argv)
    if args.command == "build":
        build(args.out)
    else:
        grade(args.submissions, args.out)


if __name__ == "__main__":
    main()
