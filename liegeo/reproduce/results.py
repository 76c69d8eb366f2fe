"""Where an experiment's results go: one CSV of rows, one .npz of MI curves, read back the same.

Rows are written with Python's shortest round-trip float repr, so equal rows
give byte-equal CSVs (``seconds`` aside, which is measured).
"""

from __future__ import annotations

import csv
import math
import pathlib
from collections.abc import Iterable, Sequence

import numpy as np

from liegeo.reproduce.trials import COLUMNS

#: Columns read back as integers, floats and booleans (the rest stay strings).
INTS = ("trial", "nit", "nfev")
FLOATS = ("size", "truth_angle_deg", "seconds", "error", "start_error", "final_diameter_mm",
          "xtol_mm")
BOOLS = ("converged", "success")


def write_rows(path: str | pathlib.Path, rows: Iterable[dict],
               columns: Sequence[str] = COLUMNS) -> pathlib.Path:
    """Write ``rows`` (dicts; keys outside ``columns`` are ignored) as CSV to ``path``."""
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(columns), extrasaction="ignore",
                                lineterminator="\n")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: repr(v) if isinstance(v, float) else v for k, v in row.items()})
    return path


def _parse(key: str, value: str):
    if key in INTS:
        return int(value)
    if key in FLOATS:
        return float(value) if value not in ("", "nan") else math.nan
    if key in BOOLS:
        if value not in ("True", "False"):
            raise ValueError(f"column {key!r} holds {value!r}, expected True or False")
        return value == "True"
    return value


def read_rows(path: str | pathlib.Path) -> list[dict]:
    """The rows of a CSV written by :func:`write_rows`, with typed values."""
    with pathlib.Path(path).open(newline="") as fh:
        return [{k: _parse(k, v) for k, v in row.items()} for row in csv.DictReader(fh)]


def curve_key(row: dict) -> str:
    """The .npz key of a row's MI curve:
    ``group__setting__method__domain__trial__sweep__size__variant__image``."""
    return "__".join(str(row.get(k, "")) for k in ("group", "setting", "method", "domain",
                                                     "trial", "sweep", "size", "variant",
                                                     "image"))


def write_curves(path: str | pathlib.Path, rows: Iterable[dict]) -> pathlib.Path:
    """Save every row's ``"mi"`` curve (nats per iteration) under :func:`curve_key`."""
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, **{curve_key(r): np.asarray(r["mi"], dtype=float) for r in rows})
    return path


def read_curves(path: str | pathlib.Path, rows: Iterable[dict]) -> list[np.ndarray]:
    """The MI curves of ``rows`` from a file of :func:`write_curves`, in row order."""
    with np.load(path, allow_pickle=False) as z:
        return [np.array(z[curve_key(r)]) for r in rows]


def select(rows: Iterable[dict], **equal) -> list[dict]:
    """The rows whose columns equal the given values, e.g. ``select(rows, group="SE3")``."""
    return [r for r in rows if all(r[k] == v for k, v in equal.items())]


def pairs(rows: Sequence[dict], key: str, **equal) -> tuple[np.ndarray, np.ndarray]:
    """``(geometric, local)`` values of column ``key`` on the trials both methods ran, by trial."""
    chosen = select(rows, **equal)
    return pair_by_trial(select(chosen, method="geometric"), select(chosen, method="local"), key)


def pair_by_trial(a_rows: Sequence[dict], b_rows: Sequence[dict],
                  key: str) -> tuple[np.ndarray, np.ndarray]:
    """Values of column ``key`` of two row sets on the trials both have, in trial order."""
    a = {r["trial"]: r[key] for r in a_rows}
    b = {r["trial"]: r[key] for r in b_rows}
    trials = sorted(set(a) & set(b))
    return (np.array([a[t] for t in trials], dtype=float),
            np.array([b[t] for t in trials], dtype=float))
