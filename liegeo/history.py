"""The step-by-step record of a Nelder–Mead run: the raw material of the notebooks.

Every iteration of :func:`liegeo.nelder_mead` leaves one :class:`IterationRecord`
holding the ordered simplex before the step, the centroid, every trial point
with its function value (a :class:`Trial`), the operation that was chosen, the
inequality that decided it (as text, with the numbers), and the simplex after
the step. All points are group elements (also in chart mode), so a plot of the
history never needs to know how the run was made.

:func:`explain` writes that inequality from the record's own numbers.
The helpers :func:`pack_history` / :func:`unpack_history` turn a history into
plain numpy arrays and back, and :func:`write_npz` / :func:`read_npz` store such
arrays with a JSON header in one ``.npz`` file that is read back with
``allow_pickle=False`` (no pickle anywhere).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

#: The five operations of one iteration (MATH.md §3, steps 2–5), in the paper's words.
OPERATIONS = ("reflect", "expand", "contract_outside", "contract_inside", "shrink")

#: Version of the file layout written by :func:`write_npz`.
FORMAT_VERSION = 1

_META_KEY = "__meta__"


@dataclass(frozen=True)
class Trial:
    """One point evaluated during an iteration.

    Attributes
    ----------
    name : str
        One of :data:`OPERATIONS`: which rule produced the point (``"reflect"``
        for x_r, ``"expand"`` for x_e, ``"contract_outside"`` for x_oc,
        ``"contract_inside"`` for x_ic, ``"shrink"`` for a shrunk vertex).
    point : array, shape ``group.shape``
        The group element.
    f : float
        Its function value as the algorithm used it (NaN and ±inf are
        recorded as ``+inf``, see :func:`liegeo.nelder_mead`).
    accepted : bool
        Whether the point entered the simplex.
    """

    name: str
    point: Array
    f: float
    accepted: bool


@dataclass
class IterationRecord:
    """Everything that happened in one Nelder–Mead iteration.

    Attributes
    ----------
    iteration : int
        0-based iteration number.
    simplex_before : array, shape ``(n + 1,) + group.shape``
        The vertices at the start of the iteration, best first
        (f(x_1) ≤ … ≤ f(x_{n+1}), MATH.md §3 step 1).
    fvals_before : array, shape ``(n + 1,)``
        Their function values.
    centroid : array, shape ``group.shape``
        Mean of the n best vertices (step 2).
    operation : str
        One of :data:`OPERATIONS`: the move that changed the simplex.
    trials : list of Trial
        Every point evaluated in the iteration, in evaluation order.
    decision : str
        The inequality that decided the operation, with the numbers: the
        sentence :func:`explain` writes from ``fvals_before``, ``trials`` and
        ``operation``. It is written when first read (the optimiser leaves
        ``decision=None``; formatting it costs more than the rest of the record)
        unless the record was given one (a loaded file, a hand-made record).
    simplex : array, shape ``(n + 1,) + group.shape``
        The vertices after the iteration, best first.
    fvals : array, shape ``(n + 1,)``
        Their function values.
    diameter : float
        ``max_i d(x_1, x_i)`` of the simplex after the iteration, in the
        group's metric (the paper's stopping quantity).
    """

    iteration: int
    simplex_before: Array
    fvals_before: Array
    centroid: Array
    operation: str
    trials: list[Trial] = field(default_factory=list)
    decision: str | None = None
    simplex: Array | None = None
    fvals: Array | None = None
    diameter: float = float("nan")


def _get_decision(record: IterationRecord) -> str:
    """:attr:`IterationRecord.decision`: the given sentence, else :func:`explain`'s, once."""
    text = record.__dict__.get("_decision")
    if text is None:
        text = explain(record.fvals_before, record.trials, record.operation) \
            if record.trials else ""
        record.__dict__["_decision"] = text
    return text


def _set_decision(record: IterationRecord, text: str | None) -> None:
    record.__dict__["_decision"] = text


# After @dataclass has read the field (default None): reading ``decision`` writes it lazily.
IterationRecord.decision = property(_get_decision, _set_decision,
                                    doc="The inequality that decided the operation.")


def _g(value: float) -> str:
    return f"{value:.6g}"


def _ties(fvals_before: Array, trials: list[Trial], operation: str) -> list[str]:
    """The non-strict inequalities of the decision that held with equality, as ``a = b``."""
    m = len(fvals_before)
    f1, fn, fw = fvals_before[0], fvals_before[-2], fvals_before[-1]
    fr = trials[0].f
    pairs = []                              # (left name, left, right name, right) of each ≤ / ≥
    if len(trials) == 1:
        pairs.append(("x_1", f1, "x_r", fr))
    elif trials[1].name == "expand":
        pairs.append(("x_e", trials[1].f, "x_r", fr))
    elif trials[1].name == "contract_outside":
        pairs += [(f"x_{m - 1}", fn, "x_r", fr), ("x_oc", trials[1].f, "x_r", fr)]
    else:
        pairs += [("x_r", fr, f"x_{m}", fw), ("x_ic", trials[1].f, f"x_{m}", fw)]
    return [f"f({a}) = f({b}) = {_g(u)}" for a, u, b, v in pairs if u == v]


def explain(fvals_before: Array, trials: list[Trial], operation: str) -> str:
    """The sentence that says why an iteration made its move, with the numbers.

    It is rebuilt from what the iteration recorded — the ordered values before
    the step, the trials in evaluation order and the chosen operation — by the
    rules of MATH.md §3 (the order of the tests is scipy's). A non-strict
    inequality that held with equality is named: the sentence then ends with
    "— a tie: f(a) = f(b) = v", so a move decided by a tie (a flat step of the
    objective) is never read as a strict decision.

    Parameters
    ----------
    fvals_before : array, shape ``(n + 1,)``
        f(x_1) ≤ … ≤ f(x_{n+1}) at the start of the iteration.
    trials : list of Trial
        The reflection first, then the expansion or a contraction if one was
        tried, then the shrunk vertices if any.
    operation : str
        One of :data:`OPERATIONS`.

    Examples
    --------
    >>> explain(np.array([0.0, 2.0, 3.0]), [Trial("reflect", np.zeros(2), 1.5, True)],
    ...         "reflect")
    'f(x_1)=0 ≤ f(x_r)=1.5 < f(x_2)=2: accept the reflection'
    >>> explain(np.array([0.0, 2.0, 3.0]), [Trial("reflect", np.zeros(2), 0.0, True)],
    ...         "reflect")
    'f(x_1)=0 ≤ f(x_r)=0 < f(x_2)=2: accept the reflection — a tie: f(x_1) = f(x_r) = 0'
    """
    text = _explain_strict(fvals_before, trials, operation)
    ties = _ties(fvals_before, trials, operation)
    return text + (" — a tie: " + "; ".join(ties) if ties else "")


def _explain_strict(fvals_before: Array, trials: list[Trial], operation: str) -> str:
    m = len(fvals_before)
    fr = _g(trials[0].f)
    if len(trials) == 1:
        return (f"f(x_1)={_g(fvals_before[0])} ≤ f(x_r)={fr} < "
                f"f(x_{m - 1})={_g(fvals_before[-2])}: accept the reflection")
    name, fc = trials[1].name, _g(trials[1].f)
    if name == "expand":
        head = (f"f(x_r)={fr} < f(x_1)={_g(fvals_before[0])}: the reflection beats the best "
                f"vertex, so try expanding; ")
        if operation == "expand":
            return head + f"f(x_e)={fc} < f(x_r)={fr}: accept x_e"
        return head + f"f(x_e)={fc} ≥ f(x_r)={fr}: keep x_r"
    fw = _g(fvals_before[-1])
    if name == "contract_outside":
        head = (f"f(x_{m - 1})={_g(fvals_before[-2])} ≤ f(x_r)={fr} < f(x_{m})={fw}: "
                f"contract outside; ")
        if operation == "contract_outside":
            return head + f"f(x_oc)={fc} ≤ f(x_r)={fr}: accept x_oc"
        return head + f"f(x_oc)={fc} > f(x_r)={fr}: shrink"
    head = f"f(x_r)={fr} ≥ f(x_{m})={fw}: contract inside; "
    if operation == "contract_inside":
        return head + f"f(x_ic)={fc} < f(x_{m})={fw}: accept x_ic"
    return head + f"f(x_ic)={fc} ≥ f(x_{m})={fw}: shrink"


_STACKED = ("simplex_before", "fvals_before", "centroid", "simplex", "fvals")


def pack_history(history: list[IterationRecord]) -> dict[str, np.ndarray]:
    """Turn a history into a dictionary of plain (non-object) numpy arrays.

    Parameters
    ----------
    history : list of IterationRecord
        Records of one run (all points of the same shape).

    Returns
    -------
    dict
        Keys ``history_<field>`` for the stacked per-iteration arrays (shape
        ``(K, ...)`` for K records), ``history_operation`` / ``history_decision``
        (unicode arrays), and the flattened trials ``trial_record`` (index of
        the record each trial belongs to), ``trial_name``, ``trial_point``,
        ``trial_f``, ``trial_accepted``. An empty history gives ``{}``.
    """
    if not history:
        return {}
    out: dict[str, np.ndarray] = {
        "history_iteration": np.array([r.iteration for r in history], dtype=np.int64),
        "history_diameter": np.array([r.diameter for r in history], dtype=float),
        "history_operation": np.array([r.operation for r in history], dtype=str),
        "history_decision": np.array([r.decision for r in history], dtype=str),
    }
    for name in _STACKED:
        out[f"history_{name}"] = np.stack([np.asarray(getattr(r, name), dtype=float)
                                           for r in history])
    trials = [(k, t) for k, r in enumerate(history) for t in r.trials]
    point_shape = out["history_centroid"].shape[1:]
    out["trial_record"] = np.array([k for k, _ in trials], dtype=np.int64)
    out["trial_name"] = np.array([t.name for _, t in trials], dtype="<U16")
    out["trial_point"] = (np.stack([np.asarray(t.point, dtype=float) for _, t in trials])
                          if trials else np.zeros((0,) + point_shape))
    out["trial_f"] = np.array([t.f for _, t in trials], dtype=float)
    out["trial_accepted"] = np.array([t.accepted for _, t in trials], dtype=bool)
    return out


def unpack_history(arrays: dict[str, np.ndarray]) -> list[IterationRecord]:
    """Inverse of :func:`pack_history` (missing keys mean an empty history)."""
    if "history_iteration" not in arrays:
        return []
    records = [
        IterationRecord(
            iteration=int(arrays["history_iteration"][k]),
            simplex_before=arrays["history_simplex_before"][k],
            fvals_before=arrays["history_fvals_before"][k],
            centroid=arrays["history_centroid"][k],
            operation=str(arrays["history_operation"][k]),
            trials=[],
            decision=str(arrays["history_decision"][k]),
            simplex=arrays["history_simplex"][k],
            fvals=arrays["history_fvals"][k],
            diameter=float(arrays["history_diameter"][k]),
        )
        for k in range(len(arrays["history_iteration"]))
    ]
    for k, name, point, f, accepted in zip(arrays["trial_record"], arrays["trial_name"],
                                           arrays["trial_point"], arrays["trial_f"],
                                           arrays["trial_accepted"], strict=True):
        records[int(k)].trials.append(Trial(str(name), point, float(f), bool(accepted)))
    return records


def write_npz(path: str | os.PathLike, arrays: dict[str, np.ndarray],
              meta: dict[str, Any]) -> None:
    """Write ``arrays`` and a JSON-serialisable ``meta`` dict to one ``.npz`` file.

    The file is written at exactly ``path`` (numpy's habit of appending
    ``.npz`` is avoided). ``meta`` is stored as JSON text under the key
    ``__meta__`` together with :data:`FORMAT_VERSION`.
    """
    if _META_KEY in arrays:
        raise ValueError(f"array name {_META_KEY!r} is reserved")
    header = json.dumps({"format_version": FORMAT_VERSION, **meta}, allow_nan=False)
    with open(path, "wb") as fh:
        np.savez(fh, **arrays, **{_META_KEY: np.array(header)})


def read_npz(path: str | os.PathLike) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """Read a file written by :func:`write_npz`: ``(arrays, meta)``, without pickle.

    Raises
    ------
    ValueError
        The file has no liegeo header or a format version this code cannot read.
    """
    with np.load(path, allow_pickle=False) as data:
        arrays = {key: data[key] for key in data.files}
    if _META_KEY not in arrays:
        raise ValueError(f"{os.fspath(path)!r} is not a liegeo file (no {_META_KEY!r} entry)")
    meta = json.loads(str(arrays.pop(_META_KEY)))
    version = meta.pop("format_version", None)
    if version != FORMAT_VERSION:
        raise ValueError(f"{os.fspath(path)!r} has format version {version!r}; "
                         f"this liegeo reads version {FORMAT_VERSION}")
    return arrays, meta
