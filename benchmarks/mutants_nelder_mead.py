"""A small mutation-testing run for the Nelder–Mead engine and its history file.

Each mutant is one realistic bug, applied alone to a copy of the repository; the engine's
tests are then run against it. A mutant is *caught* when a test fails. Run from the
repository root (about a minute on 2 cores)::

    .venv/bin/python benchmarks/mutants_nelder_mead.py

Score when written: 13/13 caught.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

NM, HISTORY = "liegeo/nelder_mead.py", "liegeo/history.py"
TRIALS = "return np.array([-a, -(a * g), -(a * b), b])"
#: (file, text, replacement, the bug in words).
MUTANTS = [
    (NM, TRIALS, "return np.array([-a, -g, -(a * b), b])", "x_e = p(γ) instead of p(αγ)"),
    (NM, TRIALS, "return np.array([-a, -(a * g), -b, b])", "x_oc = p(β) instead of p(αβ)"),
    (NM, TRIALS, "return np.array([-a, -(a * g), -(a * b), a * b])", "x_ic = p(−αβ)"),
    (NM, "g.exp_at(X[0], self.o.delta * g.log_at(X[0], X[1:]))",
     "g.exp_at(X[0], 0.5 * g.log_at(X[0], X[1:]))", "shrink ignores δ"),
    (NM, "if f_oc <= f_r:", "if f_oc < f_r:", "outside contraction test strict"),
    (NM, "c = g.mean(X[:-1])", "c = g.mean(X[1:])", "centroid of the wrong n vertices"),
    (NM, "if math.isfinite(fvals[0]) or nfev == 0:", "if True:",
     "NaN everywhere reported as converged"),
    (NM, "if type(out) is float:", "if isinstance(out, (float, str)):",
     "f returning a str accepted"),
    (NM, "return by_name(group)", "return group", "group class/name not resolved"),
    (NM, '"restarts": int(self.restarts)}', '"restarts": 0}', "restarts not saved"),
    (HISTORY, 'out["trial_f"] = np.array([t.f for _, t in trials], dtype=float)',
     'out["trial_f"] = np.array([min(t.f, 1e300) for _, t in trials], dtype=float)',
     "+inf trial values clipped in the file"),
    (HISTORY, 'head = f"f(x_r)={fr} ≥ f(x_{m})={fw}: contract inside; "',
     'head = f"f(x_r)={fr} ≥ f(x_{m - 1})={fw}: contract inside; "',
     "decision sentence names the wrong vertex"),
    ("liegeo/groups/special_linear.py",
     'kind: str = "extrinsic", method: str = "optimal") -> Array:',
     'kind: str = "extrinsic", method: str = "normalize") -> Array:',
     "SL(n) centroid by the cheap projection (24)-(25), not Proposition 1 (an oracle that "
     "called group.mean could not see it)"),
]
TESTS = ["tests/test_nelder_mead_scipy_parity.py", "tests/test_nelder_mead_trial_points.py",
         "tests/test_nelder_mead_robustness.py", "tests/test_history.py",
         "tests/test_nelder_mead_geometric.py"]


def run_mutant(root: Path, path: str, old: str, new: str) -> str | None:
    """The first failing test with the mutant applied, or None if it survived."""
    with tempfile.TemporaryDirectory() as tmp:
        copy = Path(tmp) / "repo"
        shutil.copytree(root, copy, ignore=shutil.ignore_patterns(
            ".venv", ".git", "__pycache__", "*.egg-info", "demo-output"))
        text = (copy / path).read_text()
        if text.count(old) != 1:
            raise RuntimeError(f"mutant text not found exactly once in {path}: {old!r}")
        (copy / path).write_text(text.replace(old, new))
        env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "PYTHONPATH": str(copy)}
        proc = subprocess.run([sys.executable, "-m", "pytest", "-x", "-q", "-m", "not slow",
                               "-p", "no:cacheprovider", *TESTS], cwd=copy, env=env,
                              capture_output=True, text=True)
        failed = [line for line in proc.stdout.splitlines() if line.startswith("FAILED")]
        return (failed[0][7:] if failed else "error") if proc.returncode else None


def main() -> None:
    root = Path(__file__).resolve().parents[1]
    caught = 0
    for path, old, new, label in MUTANTS:
        by = run_mutant(root, path, old, new)
        caught += by is not None
        print(f"{'caught  ' if by else 'SURVIVED'} {label}" + (f"  ← {by[:90]}" if by else ""),
              flush=True)
    print(f"\n{caught}/{len(MUTANTS)} mutants caught")


if __name__ == "__main__":
    main()
