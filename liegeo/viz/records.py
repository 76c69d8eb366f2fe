"""Finding iterations in a Nelder–Mead history (for notebooks and exercises)."""

from __future__ import annotations

from collections import Counter
from typing import Any

from liegeo.history import OPERATIONS, IterationRecord


def first_record(result: Any, operation: str, start: int = 0) -> IterationRecord:
    """The first record at or after iteration ``start`` whose operation is ``operation``.

    Parameters
    ----------
    result : NelderMeadResult
        Or anything with a ``history`` list of :class:`~liegeo.history.IterationRecord`.
    operation : str
        One of ``"reflect"``, ``"expand"``, ``"contract_outside"``,
        ``"contract_inside"``, ``"shrink"``.
    start : int
        First iteration to look at.

    Raises
    ------
    ValueError
        Unknown operation name, or the run never did it (the message lists
        what the run did, so another start or objective can be chosen).

    Examples
    --------
    >>> rec = first_record(result, "shrink")  # doctest: +SKIP
    >>> rec.iteration, rec.decision           # doctest: +SKIP
    """
    if operation not in OPERATIONS:
        raise ValueError(f"unknown operation {operation!r}; choose one of {list(OPERATIONS)}")
    for record in result.history[start:]:
        if record.operation == operation:
            return record
    raise ValueError(f"no {operation!r} in iterations {start}..{len(result.history) - 1}; "
                     f"this run did {dict(operation_counts(result))}")


def operation_counts(result: Any) -> Counter:
    """How many iterations of ``result.history`` did each operation (all five keys)."""
    counts = Counter(dict.fromkeys(OPERATIONS, 0))
    counts.update(r.operation for r in result.history)
    return counts
