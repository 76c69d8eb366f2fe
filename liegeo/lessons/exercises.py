"""Exercise cells of the course: predictions written down first, implementations checked.

* Prediction exercises: a starter cell asks for a prediction (``prediction = ...``); the
  check cell after it calls :func:`reveal`, which prints the answer *only* once the ``...``
  has been replaced, and says whether the prediction was right. Run as stored (by the
  tests, or by a reader who skips ahead) the check cell prints a reminder, never the answer.
* Derivation and implementation exercises: a starter cell holds a function that raises
  ``NotImplementedError``; the check cell calls one of the ``check_*`` functions below,
  which runs the student's function on fixed cases and compares it with an independent
  reference (scipy, or liegeo where the exercise says so), printing the largest error and
  a verdict. While the function is not written it prints :data:`NOT_DONE`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["CHECK_TOL", "NOT_DONE", "NOT_YET", "check_cases", "check_exp_sl2",
           "check_extrinsic_mean", "check_left_invariance", "check_se2_reflection",
           "check_sl2_projection", "check_sln_projection", "reveal", "unanswered"]

#: What a check cell prints while its starter still holds ``...``.
NOT_YET = ("Write your prediction in the cell above first (replace the ...), then run this "
           "cell again: the answer is printed here once you have.")

#: What a check cell prints while the function of its starter cell is not written.
NOT_DONE = ("Not done yet: the function in the cell above still raises NotImplementedError. "
            "Write it, run that cell, then run this one again.")

#: Largest error a correct implementation may show: the cases are matrices of size ≤ 3
#: with entries below 10, whose exp, log, SVD or root finding lose at most some 1e-12;
#: 1e-8 leaves room for a student's slower but sound method (a Taylor series, an
#: iterative minimiser stopped at 1e-12).
CHECK_TOL = 1e-8

#: Relative tolerance for a numerical prediction: a student predicts to two or three digits.
PREDICTION_RTOL = 0.02


def unanswered(value: Any) -> bool:
    """True when ``value`` is, or contains, the ``...`` placeholder of a starter cell."""
    if value is Ellipsis:
        return True
    if isinstance(value, dict):
        return any(unanswered(v) for v in value.values())
    if isinstance(value, (list, tuple)):
        return any(unanswered(v) for v in value)
    return False


def _agrees(prediction: Any, actual: Any, atol: float) -> bool:
    if isinstance(actual, (bool, np.bool_, str)):
        return prediction == actual
    return bool(np.allclose(np.asarray(prediction, dtype=float), np.asarray(actual, dtype=float),
                            rtol=PREDICTION_RTOL, atol=atol))


def _show(value: Any) -> str:
    if isinstance(value, (float, np.floating)):
        return f"{float(value):.6g}"
    if isinstance(value, np.ndarray):
        return np.array2string(value, precision=6, suppress_small=True)
    return str(value)


def reveal(prediction: Any, actual: Any, what: str, atol: float = 1e-6) -> bool | None:
    """Print the answer of an exercise and compare it with the student's prediction.

    Parameters
    ----------
    prediction : object
        What the student wrote in the starter cell: a number, an array, a bool, a string,
        or a dict of those (one per question). ``...`` (anywhere inside) means "not yet".
    actual : object
        The computed answer, of the same kind (a dict with the same keys).
    what : str
        What is being predicted, printed before the answer.
    atol : float
        Absolute tolerance for numbers near 0 (the relative one is
        :data:`PREDICTION_RTOL`).

    Returns
    -------
    bool or None
        Whether every prediction agrees; ``None`` (and only the reminder printed) while
        the starter still holds ``...``.
    """
    if unanswered(prediction):
        print(NOT_YET)
        return None
    if isinstance(actual, dict):
        if not isinstance(prediction, dict) or set(prediction) != set(actual):
            got = sorted(prediction) if isinstance(prediction, dict) else repr(prediction)
            raise ValueError(f"predict one value for each of {sorted(actual)}, got {got}")
        ok = True
        print(f"{what}:")
        for key, value in actual.items():
            right = _agrees(prediction[key], value, atol)
            ok &= right
            print(f"  {key}: {_show(value)}  (you: {_show(prediction[key])}, "
                  f"{'right' if right else 'not quite'})")
        return ok
    right = _agrees(prediction, actual, atol)
    print(f"{what}: {_show(actual)}  (you: {_show(prediction)}, "
          f"{'right' if right else 'not quite'})")
    return right


def check_cases(candidate: Any, reference: Any, cases: list, what: str,
                tol: float = CHECK_TOL) -> bool | None:
    """Run ``candidate(*args)`` on each case, compare with ``reference(*args)``, print a verdict.

    Parameters
    ----------
    candidate, reference : callable
        The student's function and an independent one; they return arrays (or numbers).
    cases : list of (str, tuple)
        A label and the arguments of each case.
    what : str
        What is checked, for the printed verdict.
    tol : float
        Largest absolute error (entries) counted as right.

    Returns
    -------
    bool or None
        Whether every case is within ``tol``; ``None`` (and :data:`NOT_DONE` printed)
        while ``candidate`` raises ``NotImplementedError``.
    """
    errors = []
    for label, args in cases:
        try:
            got = np.asarray(candidate(*args), dtype=float)
        except NotImplementedError:
            print(NOT_DONE)
            return None
        want = np.asarray(reference(*args), dtype=float)
        if got.shape != want.shape:
            print(f"{label}: your result has shape {got.shape}, expected {want.shape}")
            return False
        errors.append(float(np.max(np.abs(got - want))))
        print(f"{label:34s} largest error {errors[-1]:.1e}")
    ok = max(errors) <= tol
    print(f"{what}: {'right' if ok else 'not yet right'} (largest error {max(errors):.1e}, "
          f"tolerance {tol:.0e})")
    return ok


def _sl2_cases() -> list:
    rng = np.random.default_rng(19)
    cases = [("δ > 0 (stretch and shear)", (np.array([[0.8, 0.3], [0.3, -0.8]]),)),
             ("δ < 0 (rotation)", (np.array([[0.1, -1.3], [1.1, -0.1]]),)),
             ("δ = 0 (nilpotent)", (np.array([[0.0, 0.7], [0.0, 0.0]]),)),
             ("δ = 1e-14 (almost nilpotent)", (np.array([[1e-7, 0.7], [0.0, -1e-7]]),))]
    for k in range(4):
        X = rng.normal(0.0, 0.8, (2, 2))
        cases.append((f"random traceless X, {k + 1}", (X - np.trace(X) / 2 * np.eye(2),)))
    return cases


def check_exp_sl2(coefficients: Any) -> bool | None:
    """Check ``coefficients(delta) -> (c0, c1)`` with exp X = c0 I + c1 X (eq. 19) against scipy's
    ``expm`` on traceless 2×2 matrices: δ > 0, δ < 0, δ = 0, δ tiny, random."""
    from scipy.linalg import expm

    def mine(X):
        c0, c1 = coefficients(-np.linalg.det(X))
        return c0 * np.eye(2) + c1 * X

    return check_cases(mine, expm, _sl2_cases(), "exp X = c0(δ) I + c1(δ) X (eq. 19)")


def check_left_invariance(distance: Any) -> bool | None:
    """Check ``distance(A, B)`` = ‖log(A⁻¹B)‖_F (scipy's ``logm``) and d(GA, GB) = d(A, B)
    on SL(2) elements built with scipy's ``expm``, for left factors G that stretch and shear."""
    from scipy.linalg import expm, logm

    rng = np.random.default_rng(6)

    def element():
        X = rng.normal(0.0, 0.4, (2, 2))
        return expm(X - np.trace(X) / 2 * np.eye(2))

    def reference(A, B, G):
        return np.linalg.norm(np.real(logm(np.linalg.solve(A, B))))

    def mine(A, B, G):
        d = distance(A, B)
        moved = distance(G @ A, G @ B)
        if not np.isclose(moved, d, rtol=0.0, atol=CHECK_TOL):
            print(f"d(GA, GB) = {moved:.12g} but d(A, B) = {d:.12g}: not left-invariant")
        return moved

    cases = [(f"A, B, G random in SL(2), {k + 1}", (element(), element(), element()))
             for k in range(5)]
    return check_cases(mine, reference, cases, "d(GA, GB) = d(A, B) = ‖log(A⁻¹B)‖")


def _prop1_reference(A: np.ndarray) -> np.ndarray:
    """Nearest det-1 matrix by a brute-force constrained minimiser (scipy's SLSQP)."""
    from scipy.optimize import minimize

    n = len(A)
    start = A / np.cbrt(np.linalg.det(A)) if n == 3 else A / np.sqrt(abs(np.linalg.det(A)))
    if np.linalg.det(start) < 0:
        start = start @ np.diag([1.0] * (n - 1) + [-1.0])
    best = None
    for x0 in (start, np.eye(n)):
        res = minimize(lambda x: np.sum((x - A.ravel()) ** 2), x0.ravel(), method="SLSQP",
                       constraints=[{"type": "eq",
                                     "fun": lambda x: np.linalg.det(x.reshape(n, n)) - 1.0}],
                       options={"ftol": 1e-15, "maxiter": 1000})
        if best is None or res.fun < best.fun:
            best = res
    return best.x.reshape(n, n)


def check_sl2_projection(project: Any) -> bool | None:
    """Check ``project(A)`` (Proposition 1 for n = 2, det A > 0, by the quartic (21)) against a
    brute-force constrained minimiser (SLSQP) on 2×2 matrices with det A > 0."""
    rng = np.random.default_rng(21)
    cases = [("diag(2.5, 1)", (np.diag([2.5, 1.0]),)),
             ("a stretched rotation", (np.array([[1.2, -0.9], [0.6, 1.4]]),))]
    while len(cases) < 5:
        A = rng.normal(0.0, 1.0, (2, 2))
        if np.linalg.det(A) > 0.2:
            cases.append((f"random, det A = {np.linalg.det(A):.2f}", (A,)))
    # SLSQP stops at ftol 1e-15 on ‖X − A‖²: the minimiser is known to about 1e-7
    return check_cases(project, _prop1_reference, cases, "Proposition 1, n = 2", tol=1e-6)


def check_sln_projection(project: Any, group: Any) -> bool | None:
    """Check ``project(A)`` (Proposition 1, any n, either sign of det A) against
    ``group.project(A)`` (liegeo) on matrices of ``group.n`` × ``group.n``."""
    rng = np.random.default_rng(27)
    n = group.n
    cases = [("c · I, c = 2", (2.0 * np.eye(n),)),
             ("a reflection, det A < 0", (np.diag([1.5] + [0.8] * (n - 1)) @
                                          np.diag([1.0] * (n - 1) + [-1.0]),))]
    for k in range(4):
        cases.append((f"random, {k + 1}", (rng.normal(0.0, 1.0, (n, n)),)))
    # an iterative minimiser of Σ (σᵢ − sᵢdᵢ)² stopped at a gradient of 1e-12 places d to
    # about 1e-8 (liegeo solves the stationarity equations to rounding)
    return check_cases(project, group.project, cases, f"Proposition 1 on SL({n})", tol=1e-6)


def check_extrinsic_mean(mean: Any) -> bool | None:
    """Check ``mean(Rs)`` (the extrinsic mean, eq. 13) against scipy's ``Rotation.mean``."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(13)
    cases = []
    for spread in (0.05, 0.3, 1.0):
        centre = Rotation.from_rotvec(rng.normal(0.0, 1.0, 3))
        Rs = (centre * Rotation.from_rotvec(rng.normal(0.0, spread, (20, 3)))).as_matrix()
        cases.append((f"20 rotations, spread {spread} rad", (Rs,)))
    return check_cases(mean, lambda Rs: Rotation.from_matrix(Rs).mean().as_matrix(), cases,
                       "extrinsic mean (13) = scipy's Rotation.mean")


def check_se2_reflection(reflect: Any, record: Any) -> bool | None:
    """Check ``reflect(c, x_w)`` (the geometric reflection on SE(2), product geometry) against
    the reflected point a run recorded: ``record.trials[0].point`` of a ``res.history`` record."""
    c, worst = np.asarray(record.centroid), np.asarray(record.simplex_before)[-1]
    if record.trials[0].name != "reflect":
        raise ValueError(f"iteration {record.iteration} does not start with a reflection")
    recorded = np.asarray(record.trials[0].point)
    return check_cases(reflect, lambda c, w: recorded,
                       [(f"iteration {record.iteration} of the run", (c, worst))],
                       "x_r = reflection of x_w through c on SE(2)")
