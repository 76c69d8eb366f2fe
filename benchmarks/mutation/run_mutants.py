"""A small mutation-testing run: plant one realistic bug at a time, see if the tests notice.

Each mutant of ``mutants.py`` is applied, alone, to a scratch copy of the
repository (the working tree as it is, uncommitted edits included); only its
named test files run against it (``pytest -x``, browser tests deselected),
with a timeout. A mutant is

* **caught** when the tests fail (or time out: a bug that hangs is noticed),
* **survived** when they pass,
* **stale** when neither its original snippet nor any of its ``VARIANTS``
  (the same bug in rewritten code) is found exactly once (the code moved on;
  not counted).

Before any mutant, every test-file set runs once on the unmutated copy; a set
that fails there makes its mutants "baseline failed" (not counted).

    nice -n 10 .venv/bin/python benchmarks/mutation/run_mutants.py --write

writes ``docs/MUTATION.md``. ``--only ID ...`` runs a few mutants.
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from mutants import FIRST_AUDIT_SURVIVORS, MUTANTS, VARIANTS

REPO = Path(__file__).resolve().parents[2]

#: A mutant's tests may take this many times the unmutated run (at least
#: MIN_TIMEOUT_S) before the mutant counts as caught by a hang.
TIMEOUT_FACTOR = 5
MIN_TIMEOUT_S = 60


def scratch_copy(dest: Path) -> Path:
    """Copy the tracked and untracked-but-not-ignored files of the worktree into ``dest``."""
    files = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"],
                           cwd=REPO, capture_output=True, check=True).stdout.split(b"\0")
    for name in filter(None, files):
        src = REPO / name.decode()
        if src.is_file():
            target = dest / name.decode()
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, target)
    return dest


def run_tests(copy: Path, tests: list[str], timeout: float) -> tuple[str, float]:
    """``("pass" | "fail" | "timeout", seconds)`` of pytest on ``tests`` in ``copy``."""
    env = {**os.environ, "PYTHONPATH": str(copy), "PYTHONDONTWRITEBYTECODE": "1",
           "NUMBA_CACHE_DIR": str(copy / ".numba-cache"), "MPLBACKEND": "Agg"}
    cmd = [sys.executable, "-m", "pytest", "-x", "-q", "-p", "no:cacheprovider",
           "-m", "not browser", *tests]
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, cwd=copy, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        code = proc.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)      # the pytest we started, and its children
        proc.wait()
        return "timeout", time.perf_counter() - t0
    return ("pass" if code == 0 else "fail"), time.perf_counter() - t0


def applicable(copy: Path, variants: list[tuple[str, str, str]]):
    """The first ``(file, original, mutated)`` whose original occurs exactly once, else None."""
    for file, original, mutated in variants:
        path = copy / file
        if path.is_file() and path.read_text().count(original) == 1:
            return file, original, mutated
    return None


def check_import_location(copy: Path) -> None:
    """The copy's liegeo must be the one imported (not the editable install)."""
    out = subprocess.run([sys.executable, "-c", "import liegeo; print(liegeo.__file__)"],
                         cwd=copy, env={**os.environ, "PYTHONPATH": str(copy)},
                         capture_output=True, text=True, check=True).stdout.strip()
    if not Path(out).resolve().is_relative_to(copy.resolve()):
        sys.exit(f"run_mutants: the scratch copy's liegeo is shadowed by {out}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--write", action="store_true", help="write docs/MUTATION.md")
    ap.add_argument("--only", nargs="*", help="mutant ids to run")
    args = ap.parse_args(argv)
    mutants = [m for m in MUTANTS if not args.only or m[0] in args.only]
    # test files that do not exist here (renamed or merged on another branch) are dropped
    mutants = [(*m[:4], [t for t in m[4] if (REPO / t).is_file()], m[5]) for m in mutants]
    started = time.perf_counter()
    state = source_state()                      # of the tree the scratch copy is taken from
    rows = []
    with tempfile.TemporaryDirectory(prefix="liegeo-mutants-") as tmp:
        copy = scratch_copy(Path(tmp))
        check_import_location(copy)
        baseline = {}
        for tests in {tuple(m[4]) for m in mutants if m[4]}:
            baseline[tests] = run_tests(copy, list(tests), timeout=1800)
            print(f"baseline {' '.join(tests)}: {baseline[tests][0]} "
                  f"({baseline[tests][1]:.0f} s)", flush=True)
        for mid, file, original, mutated, tests, note in mutants:
            status, seconds = "stale", 0.0
            found = applicable(copy, [(file, original, mutated), *VARIANTS.get(mid, [])])
            if found is None:
                pass
            elif not tests:
                status = "stale (no tests)"
            elif baseline[tuple(tests)][0] != "pass":
                status = "baseline failed"
            else:
                file, original, mutated = found
                path = copy / file
                text = path.read_text()
                path.write_text(text.replace(original, mutated))
                try:
                    limit = max(MIN_TIMEOUT_S, TIMEOUT_FACTOR * baseline[tuple(tests)][1])
                    result, seconds = run_tests(copy, tests, limit)
                finally:
                    path.write_text(text)
                status = {"fail": "caught", "timeout": "caught (timeout)",
                          "pass": "survived"}[result]
            rows.append((mid, file, note, tests, status, seconds))
            print(f"{status:18s} {mid:32s} {seconds:6.1f} s", flush=True)
    counted = [r for r in rows if r[4].startswith(("caught", "survived"))]
    caught = sum(r[4].startswith("caught") for r in counted)
    score = f"{caught}/{len(counted)}" + (f" = {100 * caught / len(counted):.0f} %"
                                          if counted else "")
    print(f"score: {score} caught; {len(rows) - len(counted)} not counted "
          f"(stale or baseline failed); {time.perf_counter() - started:.0f} s")
    if args.write:
        write_report(rows, score, time.perf_counter() - started, state)
    return 0


def source_state() -> str:
    """``"commit abc1234"``, plus a note when the worktree has uncommitted edits."""
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=REPO,
                            capture_output=True, text=True).stdout.strip()
    dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=REPO,
                           capture_output=True, text=True).stdout.strip()
    return f"commit {commit}" + (" (with uncommitted edits)" if dirty else "")


def write_report(rows, score: str, seconds: float, state: str) -> None:
    lines = [
        "# Mutation testing: do the tests catch realistic bugs?",
        "",
        "The mutation score says how many realistic bugs the test suite notices. Each row",
        "is one hand-written bug (`benchmarks/mutation/mutants.py`), planted alone in a",
        "scratch copy of the repository; only the listed test files run against it",
        "(`pytest -x`, browser tests deselected). *caught*: the tests failed (or hung past",
        f"{TIMEOUT_FACTOR}× their normal time); *survived*: they passed — a real bug the suite",
        "would not notice; *stale*: the original line is no longer in the code (not counted).",
        "Rows marked ◆ are the bugs a first audit of the suite found uncaught; each has",
        "had a test written for it since.",
        "",
        "This file is written by the command below (about 7 minutes on 2 cores); do not",
        "edit it by hand. `--only ID ...` runs only the named mutants (then leave out `--write`).",
        "",
        "```sh",
        "nice -n 10 .venv/bin/python benchmarks/mutation/run_mutants.py --write",
        "```",
        "",
        f"**Score: {score} caught.** Source: {state},"
        f" {datetime.date.today().isoformat()}, python {platform.python_version()},"
        f" {os.cpu_count()} cores, {seconds / 60:.0f} min.",
        "",
        "| mutant | file | the bug | tests run | result | s |",
        "| --- | --- | --- | --- | --- | ---: |",
    ]
    for mid, file, note, tests, status, secs in rows:
        mark = " ◆" if mid in FIRST_AUDIT_SURVIVORS else ""
        short = ", ".join(Path(t).name for t in tests)
        result = f"**{status}**" if status == "survived" else status
        lines.append(f"| `{mid}`{mark} | `{file}` | {note} | {short} | {result} | {secs:.0f} |")
    survivors = [r[0] for r in rows if r[4] == "survived"]
    stale = [r[0] for r in rows if r[4].startswith(("stale", "baseline"))]
    lines += ["", "Survivors: " + (", ".join(f"`{s}`" for s in survivors) or "none") + ".",
              "", "A survivor is a test to write: a bug of that kind would pass `make test`.",
              "A stale mutant no longer matches the code: rewrite its snippet (or add a",
              "variant in `VARIANTS`) so that it plants the same bug in today's code"
              + (" (" + ", ".join(f"`{s}`" for s in stale) + ")." if stale else "."),
              "To add a mutant, append a line to `MUTANTS` in `benchmarks/mutation/mutants.py`",
              "(the original snippet must occur exactly once in its file; avoid equivalent",
              "mutants, which no test can catch)."]
    (REPO / "docs" / "MUTATION.md").write_text("\n".join(lines) + "\n")


if __name__ == "__main__":
    raise SystemExit(main())
