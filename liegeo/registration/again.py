"""The default start's second look: when the wrong-optimum check finds a clearly better
point, :func:`liegeo.register` (with ``init`` not given) registers again from it and keeps
the result of higher MI.

The default start (:data:`~liegeo.registration.options.DEFAULT_INIT`) has no turn in it:
a crop that is also turned by 20–120° ends in a wrong optimum from every point of it.
The check's grid of turns (:data:`~liegeo.registration.check.ROTATED_ANGLES`) finds such
crops' pose within a few degrees and millimetres; a second registration from there finds
the truth (benchmarks/bench_initialise.turned_scores). Ordinary cases are not beaten by
any grid point, so they are never registered twice: their results and cost are the
check's alone.
"""

from __future__ import annotations

import functools
import warnings

import numpy as np
from numpy.typing import NDArray

from liegeo.errors import BlindObjectiveWarning, NotInGroupError
from liegeo.mutual_information import MutualInformation, entropies_from_joint
from liegeo.registration import check
from liegeo.registration.plan import Step
from liegeo.registration.problem import _Problem
from liegeo.registration.progress import _Progress
from liegeo.registration.result import Run
from liegeo.registration.solve import _run_plan
from liegeo.registration.start import SHIFT_MIN_OVERLAP


def _checked(problem: _Problem, plan: list[Step], x: list[NDArray], runs: list[Run],
             bar: _Progress) -> tuple[list[Run], str | None]:
    """The wrong-optimum check of the result ``x`` (updated in place if a second start
    wins): the runs kept, and the warning's message (None: nothing found)."""
    found = check._wrong_optimum(problem, x)   # looked up here: a benchmark times it
    if found is not None and problem.retry:
        runs, found = _again(problem, plan, x, runs, found, bar)
    return runs, None if found is None else check._warn(found)


def _matrix(problem: _Problem, x: list[NDArray]) -> NDArray:
    return functools.reduce(np.matmul, [problem.to_mm(k, e) for k, e in enumerate(x)])


def _again(problem: _Problem, plan: list[Step], x: list[NDArray], runs: list[Run],
           found: tuple[str, NDArray], bar: _Progress) -> tuple[list[Run], tuple | None]:
    """The plan run again from the check's better point; its result kept (``x`` updated,
    then checked again) if it is :func:`_better`. Every evaluation counts."""
    try:
        start = problem.from_mm(0, np.asarray(found[1], dtype=float))
    except (NotInGroupError, ValueError):          # not a point of the first stage's group
        return runs, found
    extra = problem.extra_nfev
    problem.starts = [start]
    y = [g.identity() for g in problem.groups]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", BlindObjectiveWarning)
        second, reason = _run_plan(problem, plan, y, bar)
    if reason is None and _better(problem.evaluator(problem.finest_factor, True),
                                  _matrix(problem, y), _matrix(problem, x)):
        problem.extra_nfev = extra + sum(run.result.nfev for run in runs)
        x[:] = y
        return second, check._wrong_optimum(problem, x)
    problem.extra_nfev = extra + sum(run.result.nfev for run in second)
    return runs, found


def _better(mi: MutualInformation, second: NDArray, first: NDArray) -> bool:
    """Whether ``second`` has the higher normalised MI on the finest level, overlapping at
    least :data:`~liegeo.registration.start.SHIFT_MIN_OVERLAP` as much as ``first`` (plain
    MI rises as the overlap shrinks: a sliver of a crop can beat the truth)."""
    j2, j1 = mi.joint(second), mi.joint(first)
    if not j2.any() or j2.sum() < SHIFT_MIN_OVERLAP * j1.sum():
        return False
    if not j1.any():
        return True
    h2, h1 = entropies_from_joint(j2), entropies_from_joint(j1)
    return (h2[0] + h2[1]) / h2[2] > (h1[0] + h1[1]) / h1[2]
