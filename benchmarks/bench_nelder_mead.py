"""Per-iteration overhead of liegeo.nelder_mead, next to scipy's Nelder–Mead on R².

Run from the repository root::

    .venv/bin/python benchmarks/bench_nelder_mead.py [--repeats 15] [--iterations 300]

For each space the objective is trivial (the squared chordal distance to a
fixed element, a few microseconds), so the time per iteration is the engine's
own overhead: centroid, trial points, ordering, stopping quantities and the
full history record (always on). Runs of the contenders alternate, and each
figure is the median over the repeats of (wall time of a run) / (iterations).
Stopping tests are switched off (``xtol=0``, ``collapse_tol=0``; scipy
``xatol=fatol=-1``) so that every run does exactly ``--iterations`` steps.

``--clock cpu`` measures the process's CPU time instead of wall time: on a
loaded machine (here 2 cores shared by several jobs) wall times of the same
code vary by ±30 % between runs while CPU times vary by a few per cent, so
compare versions with ``OPENBLAS_NUM_THREADS=1 ... --clock cpu`` (OpenBLAS
threads spinning on a busy machine also slow tiny LAPACK calls down).

Targets: on R², no more than 3× scipy's time per iteration; on SE(3), under
0.2 ms per iteration (history recording on). The alternation, medians and the
table are :mod:`_harness`'s; the table is Markdown, as in docs/PERFORMANCE.md.
"""

from __future__ import annotations

import argparse
import time

import _harness as H
import numpy as np
from scipy.optimize import minimize

import liegeo
from liegeo import Rn, nelder_mead


def _spaces():
    """(label, group) pairs; the matrix groups are included when liegeo provides them."""
    out = [("R^2", Rn(2))]
    for name in ("SO3", "SE3", "SL3"):
        if hasattr(liegeo, name):
            out.append((name[:2] + "(3)", getattr(liegeo, name)()))
    return out


#: The clock of the timings, set from ``--clock``.
CLOCK = time.perf_counter


def _time_liegeo(group, iterations, rng):
    target = group.random(rng, scale=0.5)
    x0 = group.identity()

    def f(x):
        d = x - target
        return float(np.sum(d * d))

    t = CLOCK()
    res = nelder_mead(f, x0, group, steps=0.3, xtol=0.0, collapse_tol=0.0,
                      maxiter=iterations, maxfev=10**9)
    elapsed = CLOCK() - t
    assert res.nit == iterations, res.message
    return elapsed / res.nit


def _time_scipy(iterations, rng):
    target = rng.standard_normal(2) * 0.5

    def f(x):
        d = x - target
        return float(np.sum(d * d))

    sim = np.array([[0.0, 0.0], [0.3, 0.0], [0.0, 0.3]])
    t = CLOCK()
    res = minimize(f, np.zeros(2), method="Nelder-Mead",
                   options={"initial_simplex": sim, "xatol": -1, "fatol": -1,
                            "maxiter": iterations + 1, "maxfev": 10**9})
    elapsed = CLOCK() - t
    assert res.nit - 1 == iterations, res.message  # scipy's counter starts at 1
    return elapsed / (res.nit - 1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--iterations", type=int, default=300)
    parser.add_argument("--clock", choices=("wall", "cpu"), default="wall",
                        help="wall time (default) or this process's CPU time")
    args = parser.parse_args()
    global CLOCK
    CLOCK = time.process_time if args.clock == "cpu" else time.perf_counter
    spaces = _spaces()
    rng = np.random.default_rng(0)
    runs = {"scipy R^2": lambda k: _time_scipy(args.iterations, rng)}
    runs |= {label: (lambda k, g=group: _time_liegeo(g, args.iterations, rng))
             for label, group in spaces}
    times = H.alternate(runs, args.repeats)   # the contenders in turn inside every repeat
    med = H.median_each(times)
    print(f"median {args.clock} time per iteration over {args.repeats} runs of "
          f"{args.iterations} iterations\n")
    base = med["scipy R^2"]
    rows = [["R²", "scipy", f"{base * 1e3:.4f}", "1.00×"]]
    rows += [[label.replace("R^2", "R²"), "liegeo", f"{med[label] * 1e3:.4f}",
              H.ratio(med[label], base) + "×"] for label, _ in spaces]
    print("\n".join(H.table(["space", "engine", "ms/iter", "vs scipy R²"], rows)))
    ratio = med["R^2"] / base
    print(f"\nR^2 ratio liegeo/scipy = {ratio:.2f} (target <= 3)")
    if "SE(3)" in med:
        print(f"SE(3) = {med['SE(3)'] * 1e3:.3f} ms/iter (target < 0.2)")


if __name__ == "__main__":
    main()
