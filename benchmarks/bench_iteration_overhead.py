"""What one Nelder–Mead iteration costs beyond its MI evaluations, geometric and local.

Run from the repository root::

    .venv/bin/python benchmarks/bench_iteration_overhead.py [--repeats 30] [--iterations 150]
    .venv/bin/python benchmarks/bench_iteration_overhead.py --first-call # numba compile / load
    .venv/bin/python benchmarks/bench_iteration_overhead.py --checks     # membership checks
    .venv/bin/python benchmarks/bench_iteration_overhead.py --engine --engine-repeats 11
    .venv/bin/python benchmarks/bench_iteration_overhead.py --methods    # geometric vs local

Measured, each as the median over ``--repeats`` (the machine may be loaded; medians
resist the other processes better than means):

* **MI**: one evaluation of :class:`liegeo.MutualInformation` with ``register``'s
  default estimator (``DEFAULT_HISTOGRAM``, the Parzen window) and default sampling
  (``liegeo.registration.DEFAULT_SAMPLES[3]`` = 2¹⁵ samples)
  on the MNI crop (``liegeo.data.mri_t1("crop", 1)`` against ``mri_tissue("crop", 1)``,
  128×128×70), at a small rigid transform; for the planar groups (SE2, SL2) one 2-D
  evaluation instead (``DEFAULT_SAMPLES[2]`` = 2¹⁴ samples of the 201×201 CT slice
  ``liegeo.data.ct_head()`` against itself, the paper's CT experiment).
* **group ops**: the group calls the engine makes in one iteration — the centroid
  ``mean(X[:-1])``, the trial points ``geodesic(c, x_w, t)`` for the four
  parameters, and the tangent edges ``log_at(x_1, X[1:])`` (the stopping test;
  an upper bound, most iterations need one edge) — on a simplex of the size the
  registration starts with, through the checked group and through ``group.unchecked``.
* **engine**: ``nelder_mead`` on the group with a trivial objective (a few µs),
  ``xtol`` and ``ftol`` off but the collapse test at its default (as ``register``
  runs it), per iteration: the whole cost beyond the objective (group ops,
  ordering, stopping quantities, history record).

* **methods** (``--methods``): the same engine per MI evaluation for the geometric
  method beside the local one (chart mode: every trial point converted from chart
  coordinates to a group element), so that a time comparison of the two methods
  can be read net of the implementation's cost.

The ratio engine / MI is the overhead of one iteration in units of one MI
evaluation (an iteration makes 1–2 evaluations, more on a shrink); the target
is at most 5 % on SE(3) and SL(3), so that a geometric method that saves
iterations also saves time. Timing, medians and tables are :mod:`_harness`'s.
"""

from __future__ import annotations

import argparse
import os

import _harness as H
import numpy as np

import liegeo
from liegeo import nelder_mead


def _median_us(fn, repeats: int, number: int = 1) -> tuple[float, float]:
    """Median wall-clock and CPU (``process_time``: all threads) µs per call of ``fn``."""
    s = H.summary([H.per_call(fn, number) for _ in range(repeats)])
    return 1e6 * s["wall"], 1e6 * s["cpu"]


def mi_cost(repeats: int) -> float:
    from liegeo.data import mri_t1, mri_tissue
    from liegeo.mutual_information import MutualInformation
    from liegeo.registration import DEFAULT_HISTOGRAM, DEFAULT_SAMPLES

    mi = MutualInformation(mri_t1("crop", 1), mri_tissue("crop", 1),
                           sampling=DEFAULT_SAMPLES[3], seed=1, histogram=DEFAULT_HISTOGRAM)
    T = np.eye(4)
    T[:3, :3] = liegeo.SO3().exp([0.02, -0.01, 0.03])
    T[:3, 3] = [1.0, -0.5, 0.7]
    for _ in range(3):
        mi(T)                                           # JIT compile, caches, threads
    return _median_us(lambda: mi(T), repeats)


def mi_cost_2d(repeats: int) -> tuple[float, float]:
    """One 2-D MI evaluation: the CT slice against itself at ``DEFAULT_SAMPLES[2]``."""
    from liegeo.data import ct_head
    from liegeo.mutual_information import MutualInformation
    from liegeo.registration import DEFAULT_HISTOGRAM, DEFAULT_SAMPLES

    ct = ct_head()
    mi = MutualInformation(ct, ct, sampling=DEFAULT_SAMPLES[2], seed=1,
                           histogram=DEFAULT_HISTOGRAM)
    T = np.eye(3)
    T[:2, :2] = liegeo.SO2().exp([0.03])
    T[:2, 2] = [1.0, -0.5]
    for _ in range(3):
        mi(T)
    return _median_us(lambda: mi(T), repeats)


#: The groups of each table, by the dimension of the images they register.
GROUPS = {3: ("SE3", "SL3"), 2: ("SE2", "SL2")}


def mi_costs(repeats: int) -> dict[int, tuple[float, float]]:
    """µs (wall, CPU) of one MI evaluation for 3-D and 2-D images."""
    return {3: mi_cost(repeats), 2: mi_cost_2d(repeats)}


def _groups():
    """``(group, its space dimension)`` for every row of the tables."""
    return [(liegeo.groups.by_name(n), d) for d, names in GROUPS.items() for n in names]


def simplex(group, h: float = 0.05) -> np.ndarray:
    """The start simplex of a run: x0 and exp_at(x0, h e_k)."""
    x0 = group.exp(0.1 * np.linspace(-1.0, 1.0, group.dim))
    return np.concatenate([x0[None], group.exp_at(x0, h * np.eye(group.dim))])


def group_ops(group, repeats: int) -> dict[str, tuple[float, float]]:
    X = simplex(group)
    t = np.array([-1.0, -2.0, -0.5, 0.5])
    c = group.mean(X[:-1])
    ops = {"mean": lambda: group.mean(X[:-1]),
           "geodesic": lambda: group.geodesic(c, X[-1], t),
           "log_at": lambda: group.log_at(X[0], X[1:])}
    out = {k: _median_us(f, repeats, number=20) for k, f in ops.items()}
    out["total"] = tuple(sum(v[i] for v in out.values()) for i in range(2))
    return out


def engine_cost(group, iterations: int, repeats: int, chart: str | None = None,
                per: str = "nit") -> tuple[float, float]:
    """µs (wall, CPU) per iteration (``per="nit"``) or per evaluation (``"nfev"``) of
    ``nelder_mead`` with a trivial objective; ``chart``: the local method on that chart."""
    target = group.exp(0.2 * np.linspace(1.0, -1.0, group.dim))

    def f(x):
        d = x - target
        return float(np.sum(d * d))

    def per_iteration() -> tuple[float, float]:
        res = []
        wall, cpu = H.timed(lambda: res.append(nelder_mead(
            f, group.identity(), group, steps=0.05, xtol=0.0, ftol=0.0, maxiter=iterations,
            maxfev=10**9, chart=chart)))
        if res[0].nit < iterations:
            raise RuntimeError(f"the benchmark run stopped early: {res[0].message}")
        count = getattr(res[0], per)
        return wall / count, cpu / count

    s = H.summary([per_iteration() for _ in range(repeats)])
    return 1e6 * s["wall"], 1e6 * s["cpu"]


#: The groups of the side-by-side table: Table I's, as register runs them.
METHOD_GROUPS = ("SE3", "SL3", "SL2")


def method_rows(iterations: int, repeats: int) -> None:
    """The optimiser's own cost per MI evaluation, geometric beside local (the chart's
    conversions included), with a trivial objective: what a time comparison of the two
    methods measures beyond their evaluations."""
    print("| group | geometric (µs / evaluation) | local (µs / evaluation) | local / geometric |")
    print("|---|---|---|---|")
    for name in METHOD_GROUPS:
        g = liegeo.groups.by_name(name)
        geo = engine_cost(g, iterations, repeats, per="nfev")
        loc = engine_cost(g, iterations, repeats, chart=g.charts[0], per="nfev")
        print(f"| {name} | {geo[0]:.0f} / {geo[1]:.0f} | {loc[0]:.0f} / {loc[1]:.0f} | "
              f"{loc[1] / geo[1]:.2f} |")


_FIRST_CALL = """
import time
t0, c0 = time.perf_counter(), time.process_time()
import numpy as np
import liegeo
t1 = time.perf_counter()
print(f"import liegeo: {t1 - t0:.2f} s")
for group in (liegeo.SE3(), liegeo.SL3()):
    target = group.exp(0.2 * np.linspace(1.0, -1.0, group.dim))
    liegeo.nelder_mead(lambda x: float(np.sum((x - target) ** 2)), group.identity(), group,
                       steps=0.05, maxiter=20)
    t2 = time.perf_counter()
    print(f"first nelder_mead on {group.name}: {t2 - t1:.2f} s")
    t1 = t2
print(f"total: {time.perf_counter() - t0:.2f} s wall, {time.process_time() - c0:.2f} s CPU")
"""


def first_call_cost() -> None:
    """numba's first-call cost of the compiled group kernels, each in a fresh process.

    ``NUMBA_CACHE_DIR`` points at a new empty directory: the first process compiles
    every kernel (what a fresh install pays once), the second loads them from that
    cache (what every later process pays: a notebook kernel, each loky worker).
    """
    import subprocess
    import sys
    import tempfile

    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        for label in ("cold cache (compile)", "warm cache (load)"):
            out = subprocess.run([sys.executable, "-c", _FIRST_CALL], env=env, check=True,
                                 capture_output=True, text=True).stdout
            print(f"{label}:\n  " + out.strip().replace("\n", "\n  "))


def _public_calls(a, b, v, xs) -> dict:
    return {"compose": lambda g: g.compose(a, b), "inverse": lambda g: g.inverse(a),
            "log": lambda g: g.log(a), "exp_at": lambda g: g.exp_at(a, v),
            "log_at": lambda g: g.log_at(a, b), "distance": lambda g: g.distance(a, b),
            "geodesic": lambda g: g.geodesic(a, b, 0.5), "mean (dim points)": lambda g: g.mean(xs)}


def check_costs(repeats: int) -> None:
    """µs (CPU, median) per public call on one element: checked vs ``group.unchecked``."""
    rows = []
    for group in (liegeo.SO3(), liegeo.SE3(), liegeo.SL3()):
        rng = np.random.default_rng(0)
        a, b = group.random(rng, scale=0.3), group.random(rng, scale=0.3)
        xs = group.random(rng, scale=0.3, size=group.dim)
        fast = group.unchecked
        for name, call in _public_calls(a, b, 0.1 * np.ones(group.dim), xs).items():
            c = _median_us(lambda call=call, g=group: call(g), repeats, 50)[1]
            u = _median_us(lambda call=call, g=fast: call(g), repeats, 50)[1]
            rows.append([group.name, name, f"{c:.1f}", f"{u:.1f}", f"{c - u:.1f}"])
    print("\n".join(H.table(["group", "call", "checked (µs)", "unchecked (µs)",
                             "cost of the check (µs)"], rows)))


def engine_rows(mis: dict[int, tuple[float, float]], iterations: int, repeats: int) -> None:
    """The engine columns only, for the group as given and for ``group.unchecked``,
    against one MI evaluation of the group's image dimension."""
    rows = []
    for group, d in _groups():
        mi = mis[d]
        for label, g in (("as given", group), ("unchecked", group.unchecked)):
            eng = engine_cost(g, iterations, repeats)
            rows.append([group.name, label, f"{eng[0]:.0f} / {eng[1]:.0f}",
                         f"{eng[0] / mi[0]:.1%}", f"{eng[1] / mi[1]:.1%}"])
    print("\n".join(H.table(["group", "passed", "engine / iteration", "engine / MI (wall)",
                             "engine / MI (CPU)"], rows)))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=30)
    parser.add_argument("--iterations", type=int, default=150)
    parser.add_argument("--first-call", action="store_true",
                        help="numba's first-call cost, cold and warm cache (subprocesses)")
    parser.add_argument("--checks", action="store_true",
                        help="time checked public calls against group.unchecked")
    parser.add_argument("--engine", action="store_true",
                        help="only MI and the engine rows (seconds, not minutes)")
    parser.add_argument("--methods", action="store_true",
                        help="the optimiser's cost per evaluation, geometric beside local")
    parser.add_argument("--engine-repeats", type=int, default=None,
                        help="runs of the engine per row (default max(3, repeats // 6))")
    args = parser.parse_args()
    if args.first_call:
        first_call_cost()
        return
    if args.checks:
        check_costs(args.repeats)
        return
    if args.methods:
        print("µs per MI evaluation, median; wall / CPU; a trivial objective, "
              f"{args.iterations} iterations per run, {args.repeats} runs.\n")
        method_rows(args.iterations, args.repeats)
        return
    engine_repeats = args.engine_repeats or max(3, args.repeats // 6)
    mis = mi_costs(args.repeats)
    print(f"liegeo from {liegeo.__file__}; load average {os.getloadavg()[0]:.1f} "
          f"on {os.cpu_count()} cores")
    for d, what in ((3, "2^15 samples, MNI crop"), (2, "2^14 samples, 201×201 CT slice")):
        print(f"one {d}-D MI evaluation ({what}): {mis[d][0]:.0f} µs wall, {mis[d][1]:.0f} µs "
              f"CPU (all threads; median of {args.repeats})")
    print()
    print("µs per call, median; wall / CPU. engine: one nelder_mead iteration with a trivial "
          "objective.\n")
    if args.engine:
        engine_rows(mis, args.iterations, engine_repeats)
        return
    rows = []
    for group, d in _groups():
        mi = mis[d]
        variants = [("checked", group)]
        if hasattr(group, "unchecked"):
            variants.append(("unchecked", group.unchecked))
        for label, g in variants:
            ops = group_ops(g, args.repeats)
            eng = engine_cost(g, args.iterations, engine_repeats)
            rows.append([group.name, label, *(f"{ops[k][0]:.0f} / {ops[k][1]:.0f}"
                                              for k in ("mean", "geodesic", "log_at", "total")),
                         f"{eng[0]:.0f} / {eng[1]:.0f}", f"{eng[0] / mi[0]:.1%}",
                         f"{eng[1] / mi[1]:.1%}"])
    print("\n".join(H.table(["group", "calls", "mean", "geodesic", "log_at (n edges)",
                             "group ops", "engine / iteration", "engine / MI (wall)",
                             "engine / MI (CPU)"], rows)))


if __name__ == "__main__":
    main()
