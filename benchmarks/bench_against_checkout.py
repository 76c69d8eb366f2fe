"""Today's default ``register`` against another checkout's, side by side.

Run from the repository root, with a checkout of other liegeo code (e.g. ``git worktree
add ../base <commit>``)::

    .venv/bin/python benchmarks/bench_against_checkout.py ../base [--cases crop] [--repeats 5]

Each repeat ``k`` runs, for every case (:func:`bench_registration.build_case`), one fresh
subprocess of each checkout's ``bench_registration.py --worker`` (a warm-up registration,
then the timed one, subset seed ``k``), alternating the two. Printed: the medians, the
median and range of the per-seed time ratios (this code / the other), and each seed's
evaluations and error from both, which should agree when a change is meant to keep
results.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import _harness as H  # noqa: E402
import bench_registration as br  # noqa: E402


def run(root: Path, case: Path, seed: int) -> dict:
    """One warm default registration of ``case`` with ``root``'s code (a fresh process)."""
    spec = json.dumps({"case": str(case), "contender": "liegeo default", "warm": True,
                       "seed": seed})
    proc = subprocess.run([sys.executable, str(root / "benchmarks" / "bench_registration.py"),
                           "--worker", spec], capture_output=True, text=True, cwd=root,
                          env={**os.environ, "PYTHONPATH": str(root), "PYTHONWARNINGS": "ignore"})
    for line in proc.stdout.splitlines():
        if line.startswith("RESULT "):
            return json.loads(line[len("RESULT "):])
    raise RuntimeError(f"{root} on {case.name} failed:\n{proc.stderr[-3000:]}")


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("other", type=Path, help="the other checkout's root folder")
    p.add_argument("--cases", default="crop,mni2mm,crop_tissue,ct256")
    p.add_argument("--repeats", type=int, default=5)
    args = p.parse_args(argv)
    roots = {"this": HERE.parent, "other": args.other.resolve()}
    load0 = H.load()
    with tempfile.TemporaryDirectory() as tmp:
        paths = {c: br.save_case(br.build_case(c), Path(tmp)) for c in args.cases.split(",")}
        runs = H.alternate({(c, who): (lambda k, c=c, who=who: run(roots[who], paths[c], k))
                            for c in paths for who in roots}, args.repeats)
    print(f"Command: `{H.command('bench_against_checkout.py', argv or sys.argv[1:])}`; "
          f"load {load0} → {H.load()}.\n")
    rows = []
    for c in paths:
        this, other = runs[(c, "this")], runs[(c, "other")]
        ratios = [a["seconds"] / b["seconds"] for a, b in zip(this, other, strict=True)]
        same = all(a["nfev"] == b["nfev"] and round(a["error_mm"], 4) == round(b["error_mm"], 4)
                   for a, b in zip(this, other, strict=True))
        rows.append([c, f"{statistics.median(r['seconds'] for r in other):.3f}",
                     f"{statistics.median(r['seconds'] for r in this):.3f}",
                     f"{statistics.median(ratios):.2f} ({min(ratios):.2f}–{max(ratios):.2f})",
                     "yes" if same else "no: " + ", ".join(
                         f"{a['nfev']}/{b['nfev']} {a['error_mm']:.4f}/{b['error_mm']:.4f}"
                         for a, b in zip(this, other, strict=True))])
    print("\n".join(H.table(["case", "other s", "this s", "this / other, per seed",
                             "same evaluations and errors (0.1 µm)"], rows)))


if __name__ == "__main__":
    main()
