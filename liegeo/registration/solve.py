"""Solving the plan: one Nelder–Mead run per step, the others stages held fixed; the first
step from every start at once.
"""

from __future__ import annotations

import functools
import math
import time
import warnings

import numpy as np
from numpy.typing import NDArray

from liegeo.errors import BlindObjectiveWarning
from liegeo.mutual_information import MutualInformation
from liegeo.nelder_mead import INTERRUPTED_MESSAGE, nelder_mead
from liegeo.parallel import in_parallel
from liegeo.registration.check import _blind
from liegeo.registration.options import COARSE_XTOL_VOXELS
from liegeo.registration.plan import Step
from liegeo.registration.problem import _Problem
from liegeo.registration.progress import _Progress
from liegeo.registration.result import Run
from liegeo.registration.stopping import DisplacementDiameter


def _run_plan(problem: _Problem, plan: list[Step], x: list[NDArray], bar: _Progress
              ) -> tuple[list[Run], str | None]:
    """The runs of ``plan`` in order (``x`` updated), stopping at a blind one or at one a
    KeyboardInterrupt ended (the reason)."""
    runs: list[Run] = []
    for k, step in enumerate(plan):
        run = _first_run(problem, step, x, bar) if k == 0 else \
            _solve(problem, step, x, bar, first=sum(r.nit for r in runs))
        runs.append(run)
        x[step.stage] = run.result.x
        if run.result.message == INTERRUPTED_MESSAGE:
            return runs, f"{run.group} ×{run.factor}: interrupted"
        reason = _blind(run, problem)
        if reason is not None:
            warnings.warn(reason, BlindObjectiveWarning, stacklevel=3)
            return runs, reason
    return runs, None


def _first_run(problem: _Problem, step: Step, x: list[NDArray], bar: _Progress) -> Run:
    """The plan's first run from each of ``problem.starts``; the one of highest MI is kept
    (and the only one the progress shows, when there are several).

    The runs are independent, each the very run it would be alone. One after the other
    when an evaluation already keeps the process's threads busy
    (:attr:`MutualInformation.threaded`; 2-D's two slabs): side by side they only shared the
    cores and handed the GIL to each other twice an evaluation (fresh processes against the
    code before, the same bits: CT slice 0.74–0.95×, BrainWeb T1/PD 0.77–0.89×). Else at
    once on the process's threads (:func:`liegeo.parallel.in_parallel`), each evaluating on
    its own: 3-D's single coarse slab one after the other took 1.04–1.10× on the crops.
    """
    if len(problem.starts) == 1:
        x[0] = problem.starts[0]
        return _solve(problem, step, x, bar, first=0)
    runs = [functools.partial(_solve, problem, step, [start, *x[1:]], _Progress(False, ""), 0)
            for start in problem.starts]
    mi = problem.evaluator(step.factor, step.finest)  # built once, before the runs share it
    tried = [run() for run in runs] if mi.threaded else in_parallel(runs)
    problem.kept = min(range(len(tried)), key=lambda i: tried[i].result.fun)
    best = tried[problem.kept]
    problem.extra_nfev = sum(run.result.nfev for run in tried) - best.result.nfev
    bar.replay(best)
    return best


def _solve(problem: _Problem, step: Step, x: list[NDArray], bar: _Progress,
           first: int) -> Run:
    """Run Nelder–Mead on stage ``step.stage`` at level ``step.factor``, the others fixed."""
    mi = problem.evaluator(step.factor, step.finest)
    k = step.stage
    mats = [problem.to_mm(i, e) for i, e in enumerate(x)]
    left = functools.reduce(np.matmul, mats[:k], np.eye(len(mats[0])))
    right = functools.reduce(np.matmul, mats[k + 1:], np.eye(len(mats[0])))
    g = problem.groups[k]
    xtol = problem.xtol_mm if step.finest else max(problem.xtol_mm,
                                                   COARSE_XTOL_VOXELS * min(mi.fixed.spacing))
    # one stopping rule for both methods: the displacement (mm) of the whole map
    diameter = DisplacementDiameter(problem.moment, functools.partial(problem.maps_mm, k),
                                    left, right, batched=True)
    t0 = time.perf_counter()
    res = nelder_mead(_cost(mi, problem, k, left, right), x[k], g, step.steps,
                      chart=g.charts[0] if problem.method == "local" else None,
                      xtol=xtol, diameter=diameter, maxiter=problem.maxiter,
                      callback=bar.callback(g.name, step.factor))
    run = Run(g.name, k, step.factor, res, mi.n_samples, mi.bins, time.perf_counter() - t0,
              first)
    bar.run_done(run)
    return run


def _cost(mi: MutualInformation, problem: _Problem, k: int, left: NDArray, right: NDArray):
    """``x ↦ −MI(left · T(x) · right)``, ``T(x)`` the element ``x`` of stage ``k`` in mm."""

    def cost(x: NDArray) -> float:
        # x comes from the group's own operations in the optimiser: no membership test
        value = mi(left @ problem.to_mm(k, x, check=False) @ right)
        return math.inf if math.isnan(value) else -value

    return cost
