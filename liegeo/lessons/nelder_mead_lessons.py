"""Helpers for notebook 03 (Nelder–Mead step by step): where a run crosses the π-ball's
boundary, an objective on which a shrink is a real decision, and both contractions of an
iteration.

Everything here is for teaching; the optimiser is :func:`liegeo.nelder_mead`. Nothing
asks which group it is given: only ``log``, ``exp``, ``geodesic`` and ``dim``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from liegeo.groups.base import LieGroup

__all__ = ["SHRINK_SIMPLICES", "both_contractions", "double_well", "first_boundary_crossing",
           "shrink_start"]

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
