"""Speculative evaluation at the finest level: the reflection and a second trial point at
once, one core each, against today's one point at a time on both cores.

Run from the repository root::

    .venv/bin/python benchmarks/bench_speculative.py [--repeats 9] [--cases crop,mni2mm,ct256]

For each case (:func:`bench_registration.build_case`) one default ``register`` records
its finest level: the MI evaluator and cost function it used (``solve._cost``'s
arguments) and, per iteration, the trial points the engine evaluated and the inside
contraction it would have tried. Both schedules are then replayed on exactly those
points, alternating, ``--repeats`` times each (medians):

* **today**: per iteration the reflection, then the second point if the iteration
  needed one, each evaluation spread over the process's threads (2 here);
* **speculative**: the reflection and the inside contraction — the most frequent second
  point at this level — at once, each on one thread
  (:func:`liegeo.parallel.in_parallel` of two tasks), then the outside contraction or
  the expansion where the iteration needed that instead.

Shrink iterations (their extra points) are left out of both. The engine would follow
the same path under either schedule (the values are the same), so the replay's ratio is
the idea's whole effect on the finest level's evaluation time.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import _harness as H  # noqa: E402
import bench_registration as br  # noqa: E402

#: A trial the engine names, as the schedules group them.
SECOND = ("expand", "contract_outside", "contract_inside")


def record_finest(case: br.Case) -> tuple:
    """``(cost, iterations)`` of a default ``register``'s finest level: its cost function
    and, per non-shrink iteration, ``(operation names tried, points by name)``."""
    from liegeo import register
    from liegeo.nelder_mead import NelderMeadOptions
    from liegeo.registration import solve

    made = []
    original = solve._cost

    def spy(*args):
        made.append(args)
        return original(*args)

    solve._cost = spy
    try:
        r = register(case.fixed, case.moving, f"SE{case.fixed.ndim}", progress=False)
    finally:
        solve._cost = original
    cost = original(*made[-1]) if r.runs[-1].stage == 0 else None
    run = r.runs[-1].result
    g = made[-1][1].groups[0]
    t = NelderMeadOptions.for_dimension(g.dim).trial_parameters
    iterations = []
    for rec in run.history:
        if rec.operation == "shrink":
            continue
        points = {tr.name: tr.point for tr in rec.trials}
        inside = g.geodesic(rec.centroid, rec.simplex_before[-1], t)[3]
        # the replay's point is the engine's wherever the engine tried it
        if "contract_inside" in points and not np.allclose(points["contract_inside"], inside,
                                                           rtol=0, atol=1e-12):
            raise AssertionError("the replayed inside contraction is not the engine's")
        points.setdefault("contract_inside", inside)
        iterations.append(([tr.name for tr in rec.trials], points))
    return cost, iterations


def today(cost, iterations) -> float:
    """Seconds of the evaluations as the engine makes them now."""
    t0 = time.perf_counter()
    for names, points in iterations:
        for name in names:
            cost(points[name])
    return time.perf_counter() - t0


def speculative(cost, iterations) -> float:
    """Seconds with the reflection and the inside contraction evaluated at once."""
    from liegeo.parallel import in_parallel

    t0 = time.perf_counter()
    for names, points in iterations:
        in_parallel([lambda p=points: cost(p["reflect"]),
                     lambda p=points: cost(p["contract_inside"])])
        for name in names[1:]:
            if name != "contract_inside":
                cost(points[name])
    return time.perf_counter() - t0


def measure(name: str, repeats: int) -> dict:
    case = br.build_case(name)
    cost, iterations = record_finest(case)
    ops = [names[-1] if len(names) > 1 else "reflect" for names, _ in iterations]
    for _ in range(2):                               # warm both schedules' code paths
        today(cost, iterations), speculative(cost, iterations)
    runs = H.alternate({"today": lambda k: today(cost, iterations),
                        "speculative": lambda k: speculative(cost, iterations)}, repeats)
    row = {"case": name, "iterations": len(iterations),
           **{f"share_{op}": ops.count(op) / len(ops) for op in ("reflect", *SECOND)},
           **{key: statistics.median(v) for key, v in runs.items()}}
    row["ratio"] = row["speculative"] / row["today"]
    return row


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--repeats", type=int, default=9)
    p.add_argument("--cases", default="crop,mni2mm,ct256")
    args = p.parse_args(argv)
    started, load0 = time.time(), H.load()
    rows = [measure(name, args.repeats) for name in args.cases.split(",")]
    print(f"Command: `{H.command('bench_speculative.py', argv or sys.argv[1:])}`; "
          f"load {load0} → {H.load()}; {time.time() - started:.0f} s.\n")
    print("\n".join(H.table(
        ["case", "iterations", "reflect only", "+ inside", "+ outside", "+ expand",
         "today ms", "speculative ms", "speculative / today"],
        [[r["case"], r["iterations"], f"{r['share_reflect']:.0%}",
          f"{r['share_contract_inside']:.0%}", f"{r['share_contract_outside']:.0%}",
          f"{r['share_expand']:.0%}", f"{1e3 * r['today']:.1f}",
          f"{1e3 * r['speculative']:.1f}", f"{r['ratio']:.2f}"] for r in rows])))


if __name__ == "__main__":
    main()
