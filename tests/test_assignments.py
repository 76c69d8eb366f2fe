"""The homework: `make assignments` builds it with otter-grader, `make grade` grades it.

Built once per module into a scratch folder (``make ASSIGNMENTS=DIR``), with this
interpreter's environment (``BIN=``; ``STAMP=`` so make installs nothing). Checked: one
release, solution and autograder per instructor notebook; the solutions get full marks
and the untouched release less than half; a submission that passes a question's public
tests but not its hidden ones loses marks; no solution line and no hidden test reaches
the release.
"""

import ast
import csv
import json
import pathlib
import re
import shutil
import subprocess
import sys
import zipfile

import nbformat
import pytest

REPO = pathlib.Path(__file__).resolve().parent.parent
SOURCE = REPO / "assignments" / "source"
SOURCES = sorted(SOURCE.glob("*.ipynb"))
#: The course asks at least this many autograded questions.
MIN_QUESTIONS = 12

pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(shutil.which("make") is None, reason="needs GNU make")]


def _make(*args):
    bindir = pathlib.Path(sys.executable).parent
    done = subprocess.run(["make", "-C", str(REPO), *args, "STAMP=", f"BIN={bindir}"],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr
    return done.stdout


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    out = tmp_path_factory.mktemp("assignments")
    _make("assignments", f"ASSIGNMENTS={out}")
    return out


def _grade(built, folder):
    _make("grade", f"ASSIGNMENTS={built}", f"SUBMISSIONS={folder}")
    with (built / "grades.csv").open() as f:
        reader = csv.DictReader(f)
        assert reader.fieldnames == ["notebook", "question", "score", "max"]
        return [dict(r, score=float(r["score"]), max=float(r["max"])) for r in reader]


def _solution_lines(nb):
    """Stripped code lines between ``# BEGIN SOLUTION`` and ``# END SOLUTION`` that do not
    also occur outside a solution in the instructor notebook."""
    inside, outside = set(), set()
    for c in nb.cells:
        if c.cell_type != "code":
            continue
        on = False
        for line in c.source.splitlines():
            s = line.strip()
            if s in ("# BEGIN SOLUTION", "# END SOLUTION"):
                on = s == "# BEGIN SOLUTION"
                continue
            (inside if on else outside).add(s)
    return {s for s in inside - outside if s and not s.startswith("#")}


def _hidden_tests(nb):
    return [c.source.split('""" # END TEST CONFIG', 1)[1].strip() for c in nb.cells
            if c.cell_type == "code" and "hidden: true" in c.source]


def _normal(code):
    """Code as Python reads it (otter rewrites tests through the ast: 1e-9 becomes 1e-09)."""
    return ast.unparse(ast.parse(code))


def _cases(tests):
    """Every test case's code, normalised, in otter's ``{question: test}`` form."""
    return {_normal(re.sub(r"^(>>>|\.\.\.) ", "", case["code"], flags=re.M))
            for test in tests.values() for suite in test["suites"] for case in suite["cases"]}


def _autograder_tests(path):
    """The test cases of an otter autograder zip (``tests/*.py``, each ``test = {...}``)."""
    tests = {}
    with zipfile.ZipFile(path) as z:
        for name in z.namelist():
            if name.startswith("tests/") and name.endswith(".py"):
                scope = {}
                exec(z.read(name).decode(), scope)
                tests[name] = scope["test"]
    return _cases(tests)


def test_make_assignments_builds_a_release_a_solution_and_an_autograder_each(built):
    assert SOURCES, "no instructor notebooks in assignments/source"
    for sub, ext in (("release", "ipynb"), ("solutions", "ipynb"), ("autograder", "zip")):
        assert sorted(p.stem for p in (built / sub).glob(f"*.{ext}")) == \
            [p.stem for p in SOURCES], sub


def test_the_solutions_get_full_marks_over_at_least_12_questions(built):
    rows = _grade(built, built / "solutions")
    assert len({(r["notebook"], r["question"]) for r in rows}) >= MIN_QUESTIONS
    assert {r["notebook"] for r in rows} == {p.name for p in SOURCES}
    short = [r for r in rows if r["score"] != r["max"] or r["max"] <= 0]
    assert not short, short


def test_the_untouched_release_gets_less_than_half(built):
    rows = _grade(built, built / "release")
    for nb in {r["notebook"] for r in rows}:
        mine = [r for r in rows if r["notebook"] == nb]
        assert sum(r["score"] for r in mine) < 0.5 * sum(r["max"] for r in mine), mine


def test_no_solution_line_and_no_hidden_test_is_handed_out(built):
    for src in SOURCES:
        nb = nbformat.read(src, as_version=4)
        handed_out = nbformat.read(built / "release" / src.name, as_version=4)
        release = "\n".join(c.source for c in handed_out.cells)   # what a student can read
        lines = _solution_lines(nb)
        assert len(lines) >= 3, f"{src.name}: no solution blocks found"
        leaked = [s for s in lines if s in release]
        assert not leaked, f"{src.name}: solution lines in the release: {leaked}"
        hidden = _hidden_tests(nb)
        assert hidden, f"{src.name} has no hidden tests"
        graded = _autograder_tests(built / "autograder" / f"{src.stem}.zip")
        public = _cases(handed_out.metadata["otter"]["tests"])     # the grader.check cells'
        release += "\n".join(public)
        for test in hidden:
            last = test.splitlines()[-1].strip()
            assert last not in release, f"{src.name}: a hidden test is in the release: {last}"
            assert _normal(test) not in public, f"{src.name}: a hidden test is public: {last}"
            assert _normal(test) in graded, f"{src.name}: a hidden test is not graded: {last}"


def test_the_readme_counts_the_questions():
    n = sum(c.source.startswith("# BEGIN QUESTION") for src in SOURCES
            for c in nbformat.read(src, as_version=4).cells)
    assert n >= MIN_QUESTIONS
    assert f"({n} autograded questions" in (REPO / "README.md").read_text()


def test_every_question_has_a_hidden_test():
    for src in SOURCES:
        nb = nbformat.read(src, as_version=4)
        text = [c.source for c in nb.cells]
        names = [re.search(r"name: (\S+)", t).group(1) for t in text
                 if t.startswith("# BEGIN QUESTION")]
        blocks = "\n".join(text).split("# BEGIN QUESTION")[1:]
        assert len(blocks) == len(names) >= 4, src.name
        for name, block in zip(names, blocks, strict=True):
            assert "hidden: true" in block, f"{src.name}: {name} has no hidden test"


def test_passing_the_public_tests_only_is_not_full_marks(built, tmp_path):
    """A hat() that is skew-symmetric (the public test) but not [w]× (the hidden ones)."""
    nb = json.loads((built / "release" / "hw1_groups.ipynb").read_text())
    (answer,) = [c for c in nb["cells"] if "def hat(w):" in "".join(c["source"])]
    answer["source"] = "def hat(w):\n    return np.zeros((3, 3))\n"
    (tmp_path / "hw1_groups.ipynb").write_text(json.dumps(nb))
    (q1,) = [r for r in _grade(built, tmp_path) if r["question"] == "q1_hat"]
    assert 0 < q1["score"] < q1["max"], q1


def test_make_grade_without_a_folder_says_how_to_call_it():
    done = subprocess.run(["make", "-C", str(REPO), "grade", "STAMP="], capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 2 and "usage: make grade SUBMISSIONS=DIR" in done.stderr
