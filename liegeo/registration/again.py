"""The default start's second look: when the wrong-optimum check finds a clearly better
point, :func:`liegeo.register` (with ``init`` not given) registers again from it and keeps
the second result if its normalised MI on the finest level is higher and the check does
not prefer the first.

The default start (:data:`~liegeo.registration.options.DEFAULT_INIT`) has no turn in it:
a crop that is also turned by 20–120° ends in a wrong optimum from every point of it.
The check's grid of turns (:data:`~liegeo.registration.check.ROTATED_ANGLES`) finds such
crops' pose within a few degrees and millimetres; a second registration from there finds
the truth (benchmarks/bench_initialise.turned_scores). A result still reported after
those is registered once more from the rotation-and-translation search (2-D). Ordinary
cases are not beaten by any grid point, so they are never registered twice: their
results and cost are the check's alone.
"""

from __future__ import annotations

import functools
import warnings

import numpy as np
from numpy.typing import NDArray

from liegeo.errors import BlindObjectiveWarning, NotInGroupError
from liegeo.mutual_information import entropies_from_joint
from liegeo.registration import check
from liegeo.registration.plan import Step
from liegeo.registration.problem import _Problem
from liegeo.registration.progress import _Progress
from liegeo.registration.result import Run
from liegeo.registration.solve import _run_plan
from liegeo.registration.start import initial_transform


def _checked(problem: _Problem, plan: list[Step], x: list[NDArray], runs: list[Run],
             bar: _Progress) -> tuple[list[Run], str | None]:
    """The checks of :func:`liegeo.register` (as :func:`~liegeo.registration.check._checks`)
    with the default start's second look: the wrong-optimum check of the result ``x``
    (updated in place if a second start wins), then, if it reports nothing, the scale
    check. The runs kept, and the wrong optimum's message (None: nothing reported)."""
    found = check._wrong_optimum(problem, x)   # looked up here: a benchmark times it
    if found is not None and problem.retry:
        runs, found = _again(problem, plan, x, runs, found, bar)
        if found is not None and problem.fixed.ndim in SEARCH_LAST:
            search = initial_transform(problem.fixed, problem.moving, "search")
            runs, found = _again(problem, plan, x, runs, (*found[:2], [search], found[3]),
                                 bar, "search")
    if found is None:
        check._scale_difference(problem, x)  # only when no wrong optimum is reported
        return runs, None
    return runs, check._warn(problem, found)


#: Image dimensions where a result still reported after the check's points is registered
#: once more from ``initial_transform(how="search")`` (rotations × translations about the
#: centres of mass, 0.3–0.5 s in 2-D): it recovered 2 of the 6 turned crops the check's
#: points did not (docs/PERFORMANCE.md §7). Not 3-D: 2–4 s there, and its grid of SO(3)
#: picks wrong turns of a crop.
SEARCH_LAST = (2,)

#: ``result.init`` of a result registered again from a point of the wrong-optimum check.
CHECK_START = "wrong-optimum check"


def _matrix(problem: _Problem, x: list[NDArray]) -> NDArray:
    return functools.reduce(np.matmul, [problem.to_mm(k, e) for k, e in enumerate(x)])


def _again(problem: _Problem, plan: list[Step], x: list[NDArray], runs: list[Run],
           found: tuple, bar: _Progress, name: str = CHECK_START
           ) -> tuple[list[Run], tuple | None]:
    """The plan run again from each of the check's starts in turn, until a result is
    :func:`_kept` (``x`` updated, the start recorded as ``name``; what the check finds of
    it returned). Every evaluation counts."""
    first = problem.starts, problem.start_names, problem.kept
    for matrix in found[2]:
        try:
            start = problem.from_mm(0, np.asarray(matrix, dtype=float))
        except (NotInGroupError, ValueError):      # not a point of the first stage's group
            continue
        problem.starts, problem.start_names, problem.kept = [start], [name], 0
        y = [g.identity() for g in problem.groups]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", BlindObjectiveWarning)
            second, reason = _run_plan(problem, plan, y, bar)
        again = _kept(problem, x, y, found) if reason is None else False
        if again is not False:
            problem.extra_nfev += sum(run.result.nfev for run in runs)
            x[:] = y
            return second, again
        problem.extra_nfev += sum(run.result.nfev for run in second)
    problem.starts, problem.start_names, problem.kept = first
    return runs, found


#: The wrong-optimum check's margin for a result of the second look: it started from
#: the check's own best point, so it is reported unless it beats every point of the
#: check's grids (margin 0, not :data:`~liegeo.registration.check.OPTIMUM_MARGIN`). A
#: CT crop reaching past the fixed slice's edge, turned −52°, ended 107° off at 1.152
#: with the grid of turns' best point at 1.163: within the margin, and silent.
SECOND_LOOK_MARGIN = 0.0


def _kept(problem: _Problem, x: list[NDArray], y: list[NDArray], found: tuple):
    """What the check finds of ``y`` (None: nothing) if ``y`` is kept over ``x``: its
    normalised MI on the finest level is higher and the check, at
    :data:`SECOND_LOOK_MARGIN`, does not prefer ``x``; else False."""
    if not _nmi(problem, y) > _nmi(problem, x):
        return False
    again = check._wrong_optimum(problem, y, SECOND_LOOK_MARGIN)
    return again if again is None or again[3] > found[3] else False


def _nmi(problem: _Problem, x: list[NDArray]) -> float:
    """The normalised MI ``(H(F) + H(M)) / H(F, M)`` of ``x`` on the finest level (plain
    MI rises as the overlap shrinks: a sliver of a crop can beat the truth), −inf for
    no overlap."""
    joint = problem.evaluator(problem.finest_factor, True).joint(_matrix(problem, x))
    if not joint.any():
        return -np.inf
    ha, hb, hab = entropies_from_joint(joint)
    return (ha + hb) / hab
