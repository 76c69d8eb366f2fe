"""Helpers for notebook 03 (Nelder–Mead step by step): the step-through runs on SL(2) and
SO(3), where a run crosses the π-ball's boundary, an objective on which a shrink is a real
decision, and both contractions of an iteration.

Everything here is for teaching; the optimiser is :func:`liegeo.nelder_mead`. Nothing
asks which group it is given: only ``log``, ``exp``, ``geodesic`` and ``dim``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from liegeo.groups import SL2, SO3
from liegeo.groups.base import LieGroup
from liegeo.nelder_mead import nelder_mead

__all__ = ["RIPPLE_AMPLITUDE", "RIPPLE_WAVENUMBER", "SHRINK_SIMPLICES", "StepThrough",
           "both_contractions", "double_well", "first_boundary_crossing", "prediction_answer",
           "rippled_bowl", "shrink_start", "step_through_sl2", "step_through_so3"]

#: Height of the ripple of :func:`rippled_bowl` (units of f). With
#: :data:`RIPPLE_WAVENUMBER` it was chosen, on a grid of amplitudes 0.1–0.8 and wavenumbers
#: 4–12, as the first pair for which both step-through runs of notebook 03 do all five
#: operations, no decision is a tie (not even at the 6 digits a decision prints), and a
#: shrink has both contractions worse than the worst vertex (tests/test_lessons_nelder_mead.py).
RIPPLE_AMPLITUDE = 0.4

#: Wavenumber of the ripple (per unit of a matrix entry): a period of 2π/8 ≈ 0.79.
RIPPLE_WAVENUMBER = 8.0


def rippled_bowl(target: ArrayLike, amplitude: float = RIPPLE_AMPLITUDE,
                 wavenumber: float = RIPPLE_WAVENUMBER):
    """f(x) = ‖x − x*‖²_F + amplitude · Σᵢⱼ (1 − cos(wavenumber · (x − x*)ᵢⱼ)).

    A smooth bowl around the target x* with small hills and hollows on it — as a
    mutual-information estimate has a peak with bumps around it. It is not convex, so a
    simplex that straddles a hill can find both contractions worse than its worst vertex
    (a shrink decided by strict inequalities); being continuous, two points tie only by
    accident. Its minimum is f(x*) = 0; it has local minima too.

    Parameters
    ----------
    target : array, shape ``group.shape``
        x*, a group element (any matrix: the formula is on the entries).
    amplitude, wavenumber : float
        The ripple (:data:`RIPPLE_AMPLITUDE`, :data:`RIPPLE_WAVENUMBER`).

    Returns
    -------
    callable
        ``f(x) -> float`` for ``x`` of the target's shape.
    """
    target = np.array(target, dtype=float)

    def f(x: ArrayLike) -> float:
        e = np.asarray(x, dtype=float) - target
        return float(np.sum(e ** 2) + amplitude * np.sum(1.0 - np.cos(wavenumber * e)))

    return f


@dataclass(frozen=True)
class StepThrough:
    """One step-through run of notebook 03: the group, the objective's target, the start.

    Attributes
    ----------
    group : LieGroup
    target : array, shape ``group.shape``
        x* of :func:`rippled_bowl`.
    start : array, shape ``group.shape``
        x₀ of the run.
    steps : float
        Start-simplex step along each Lie-algebra basis direction.
    maxiter : int
    """

    group: LieGroup
    target: np.ndarray
    start: np.ndarray
    steps: float
    maxiter: int

    @property
    def objective(self):
        """The :func:`rippled_bowl` around :attr:`target`."""
        return rippled_bowl(self.target)

    def run(self) -> Any:
        """``nelder_mead(objective, start, group, steps=…, maxiter=…)``."""
        return nelder_mead(self.objective, self.start, self.group, steps=self.steps,
                           maxiter=self.maxiter)


def step_through_sl2() -> StepThrough:
    """SL(2): from the identity towards Rot(0.8) · diag(e^0.3, e^−0.3) · [[1, −0.5], [0, 1]]."""
    sl2 = SL2()
    return StepThrough(sl2, sl2.from_coords([0.8, 0.3, -0.5]), sl2.identity(), 0.6, 45)


def step_through_so3() -> StepThrough:
    """SO(3): from exp(2.5, 0.5, −0.8) across the π-ball's boundary to exp(−1.9, −0.2, 0.9)."""
    so3 = SO3()
    return StepThrough(so3, so3.exp([-1.9, -0.2, 0.9]), so3.exp([2.5, 0.5, -0.8]), 0.4, 45)

#: Start simplices, in Lie-algebra coordinates (vertex k is ``group.exp(v_k)``; on Rⁿ the
#: point ``v_k``), whose first iteration on :func:`double_well` is a shrink: the vertex
#: values are more than 0.05 apart and *both* contractions are worse than the worst
#: vertex by more than 0.05, so no tie decides it. Found by a seeded random search
#: (numpy default_rng(0), normal(0, 0.6) coordinates rounded to 0.01); the 3-dimensional
#: one serves SO(3) and SL(2). The decisions are checked again, by hand with scipy, in
#: tests/test_lessons_nelder_mead.py.
SHRINK_SIMPLICES = {
    2: np.array([[-0.68, -0.09], [0.65, -0.56], [1.17, -0.54]]),
    3: np.array([[0.47, 0.51, 0.05], [-0.86, -0.08, -0.46], [-0.85, 0.16, -0.34],
                 [-0.62, -0.63, 0.16]]),
}


def double_well(group: LieGroup):
    """f(x) = (v₁² − 1)² + v₂² + … with v = ``group.log(x)``: two valleys, a ridge between.

    The minima are ``exp(±e₁)`` (f = 0) and the ridge v₁ = 0 has f ≥ 1. A simplex
    with vertices in both valleys has its centroid on the ridge, where every
    reflection and contraction is worse: the textbook case of a shrink. A strictly
    convex objective never causes one (a contraction point lies between two points
    no worse than the worst vertex; Lagarias et al. 1998).

    Parameters
    ----------
    group : LieGroup
        Its ``log`` gives the coordinates v (on ``Rn`` the point itself).

    Returns
    -------
    callable
        ``f(x) -> float``.
    """
    def f(x: ArrayLike) -> float:
        v = np.atleast_1d(group.log(x)).ravel()
        return float((v[0] ** 2 - 1.0) ** 2 + np.sum(v[1:] ** 2))

    return f


def shrink_start(group: LieGroup) -> np.ndarray:
    """The start simplex of :data:`SHRINK_SIMPLICES` for ``group``, as group elements.

    Returns
    -------
    array, shape ``(group.dim + 1,) + group.shape``
    """
    if group.dim not in SHRINK_SIMPLICES:
        raise ValueError(f"no shrink example for a {group.dim}-dimensional group "
                         f"(have {sorted(SHRINK_SIMPLICES)})")
    return np.asarray(group.exp(SHRINK_SIMPLICES[group.dim]))


def both_contractions(group: LieGroup, f, record: Any, beta: float = 0.5) -> dict[str, float]:
    """f at the outside and at the inside contraction of one iteration, whichever was tried.

    The trial curve is p(t) = c · exp(−t log(c⁻¹ x_w)) = ``group.geodesic(c, x_w, −t)``;
    x_oc = p(β), x_ic = p(−β) (MATH.md §3).

    Returns
    -------
    dict
        ``{"f(x_w)", "f(x_r)", "f(x_oc)", "f(x_ic)"}`` → value.
    """
    c, worst = np.asarray(record.centroid), np.asarray(record.simplex_before)[-1]
    return {"f(x_w)": float(record.fvals_before[-1]), "f(x_r)": float(record.trials[0].f),
            "f(x_oc)": f(group.geodesic(c, worst, -beta)),
            "f(x_ic)": f(group.geodesic(c, worst, beta))}


def _leaves_ball(group: LieGroup, a: np.ndarray, b: np.ndarray, n_samples: int) -> bool:
    """True when the rotation vector along the geodesic from a to b jumps (≈ 2π): it
    reaches the boundary of the π-ball and re-enters opposite."""
    w = np.asarray(group.log(group.geodesic(a, b, np.linspace(0.0, 1.0, n_samples))))
    w = w.reshape(n_samples, -1)[:, :3]
    return bool(np.any(np.linalg.norm(np.diff(w, axis=0), axis=1) > np.pi))


def first_boundary_crossing(result: Any, n_samples: int = 40) -> int | None:
    """The first iteration of a rotation run whose trial curve leaves the π-ball.

    A trial point's curve is the geodesic from the centroid to it (shrink trials:
    from x₁). ``None`` when no iteration crosses.

    Parameters
    ----------
    result : NelderMeadResult
        A run on SO(3) (rotation vectors are ``group.log``).
    n_samples : int
        Samples per curve; a jump larger than π between two samples is a crossing.
    """
    group = result.group
    for record in result.history:
        c, x1 = np.asarray(record.centroid), np.asarray(record.simplex_before)[0]
        for trial in record.trials:
            start = x1 if trial.name == "shrink" else c
            if _leaves_ball(group, start, np.asarray(trial.point), n_samples):
                return record.iteration
    return None


def prediction_answer(record: Any, stage: str = "next") -> str:
    """The worked answer of a :class:`liegeo.widgets.PredictStep` question, as text.

    The values the question shows, the move after the reflection (``stage="next"``) or
    the operation the iteration did (``stage="final"``), and the inequality that decided
    it (the record's ``decision``). For a page read without a kernel, where the widget's
    "check" cannot be pressed.

    Parameters
    ----------
    record : IterationRecord
    stage : {"next", "final"}
    """
    from liegeo.viz.style import OPERATION_LABELS
    from liegeo.widgets import NEXT_MOVES, move_after_reflection

    if stage not in ("next", "final"):
        raise ValueError(f"stage must be 'next' or 'final', got {stage!r}")
    values = ", ".join(f"{v:.4g}" for v in record.fvals_before)
    text = (f"iteration {record.iteration}: f(x_1..x_{len(record.fvals_before)}) = {values}, "
            f"f(x_r) = {record.trials[0].f:.4g}")
    if stage == "final" and len(record.trials) > 1:
        text += f", then f({record.trials[1].name}) = {record.trials[1].f:.4g}"
    move = (NEXT_MOVES[move_after_reflection(record)] if stage == "next"
            else OPERATION_LABELS[record.operation])
    return f"{text}\n    answer: {move}. Why: {record.decision}"
