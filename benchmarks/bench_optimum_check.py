"""register's wrong-optimum check: its cost, and what it catches on off-centre crops.

1. Cost: the default register of each image moved by 5° and (4, −3[, 2]) mm, with
   the check off, against the time of the check itself (best of 7, after a warm-up).
2. The off-centre crops of benchmarks/bench_initialise.py (24 in 2-D, 6 in 3-D),
   registered with the default start and with the old one ("identity", "moments"):
   right or wrong (error < 1 mm and < 0.5°) against warned or not, and how much the
   best point of each check grid beats the result (normalised MI, ×4).

    cd benchmarks && nice -n 10 ../.venv/bin/python bench_optimum_check.py   # ≈ 2 min

The latest results, with the date they were measured, are in docs/PERFORMANCE.md
(section 7).
"""

import warnings

import _harness as H
import numpy as np
from bench_initialise import crop_cases, crop_cases_3d  # the same crops (run from benchmarks/)

from liegeo import data, register, warp
from liegeo.errors import WrongOptimumWarning
from liegeo.image import Image
from liegeo.registration import check


def _moved(F, T):
    return Image(warp(F, np.linalg.inv(T), fill=0.0)[0].array, F.spacing)


def cost() -> None:
    a = np.radians(5.0)
    T2 = np.array([[np.cos(a), -np.sin(a), 4.0], [np.sin(a), np.cos(a), -3.0], [0, 0, 1]])
    T3 = np.eye(4)
    T3[:2, :2], T3[:3, 3] = T2[:2, :2], [4.0, -3.0, 2.0]
    cases = [("CT slice SE2", data.ct_head(), T2, "SE2"),
             ("MNI slice 1 mm SE2", data.mri_t1("slice", 1), T2, "SE2"),
             ("MNI crop SE3", data.mri_t1("crop", 1), T3, "SE3"),
             ("MNI 2 mm volume SE3", data.mri_t1("volume", 2), T3, "SE3")]
    wrong_optimum = check._wrong_optimum
    for name, F, T, g in cases:
        M = _moved(F, T)
        register(F, M, g, progress=False, check_optimum=False)          # warm-up
        spent = []

        def timed(problem, x, spent=spent):
            out, seconds = H.call_timed(lambda: wrong_optimum(problem, x))
            spent.append(seconds)
            return out

        check._wrong_optimum = timed
        for _ in range(7):
            register(F, M, g, progress=False)
        check._wrong_optimum = wrong_optimum
        off = min(register(F, M, g, progress=False, check_optimum=False).seconds
                  for _ in range(7))
        print(f"{name}: register {off:.3f} s (check off), check {1e3 * min(spent):.0f} ms "
              f"= {min(spent) / off:.0%}", flush=True)


def _gains():
    """Record, per registration, how far each check grid beats the result (NMI ×4)."""
    found, scores = [], check._optimum_scores

    def recorded(problem, x):
        here, grids = scores(problem, x)
        gains = {}
        for name, top, *_ in grids:
            gains[name] = max(gains.get(name, -np.inf), top - here)
        found.append(gains)
        return here, grids

    return found, recorded


def _right(m, t, d) -> tuple[bool, float]:
    """Within 1 mm and 0.5° of the crop's pure translation ``t``; and the error in mm."""
    err = float(np.linalg.norm(m[:d, d] - t))
    c = np.clip((np.trace(m[:d, :d]) - (d - 2)) / 2, -1, 1)    # cos of the angle
    return bool(err < 1 and np.degrees(np.arccos(c)) < 0.5), err


def crops(init, cases, group) -> None:
    """Right or wrong against warned or silent, with each grid's gain over the result."""
    table = {(ok, w): 0 for ok in (True, False) for w in (True, False)}
    table["again"] = 0
    found, recorded = _gains()
    scores, check._optimum_scores = check._optimum_scores, recorded
    d = int(group[-1])
    try:
        for name, mz, ms, F, M, t in cases:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                m = register(F, M, group, progress=False, init=init).matrix
            starts = [c.message.start for c in caught
                      if issubclass(c.category, WrongOptimumWarning)]
            warned = bool(starts)
            ok, err = _right(m, t, d)
            table[ok, warned] += 1
            gains = ", ".join(f"{k} {v:.3f}" for k, v in found[-1].items())
            again = ""
            if warned and not ok:                   # the remedy the warning names
                fixed = _right(register(F, M, group, progress=False, init=starts[0]).matrix,
                               t, d)[0]
                table["again"] += fixed
                again = f", again from .start: {'ok' if fixed else 'WRONG'}"
            print(f"{name} crop {mz} at {ms}: {'ok' if ok else 'WRONG'} {err:5.1f} mm, "
                  f"{'warned' if warned else 'silent'}, gains: {gains}{again}", flush=True)
    finally:
        check._optimum_scores = scores
    print(f"init={init}: right & silent {table[True, False]}, right & warned "
          f"{table[True, True]}, wrong & warned {table[False, True]}, wrong & silent "
          f"{table[False, False]}; wrong & warned, then right when registered again from "
          f"the warning's .start: {table['again']}", flush=True)


if __name__ == "__main__":
    cost()
    for init in (None, ("identity", "moments")):              # the default, the old default
        crops(init, crop_cases(), "SE2")
        crops(init, crop_cases_3d(), "SE3")
