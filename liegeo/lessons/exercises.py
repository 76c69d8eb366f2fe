"""Exercise cells of the course: a prediction is written down before the answer is shown.

A starter cell asks the student for a prediction (``prediction = ...``); the check cell
after it calls :func:`reveal`, which prints the answer *only* once the ``...`` has been
replaced, and says whether the prediction was right. Run as stored (by the tests, or by a
reader who skips ahead) the check cell prints a reminder, never the answer.
"""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["NOT_YET", "reveal", "unanswered"]

#: What a check cell prints while its starter still holds ``...``.
NOT_YET = ("Write your prediction in the cell above first (replace the ...), then run this "
           "cell again: the answer is printed here once you have.")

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
