"""register's wrong-optimum check: its cost, and what it catches on off-centre crops.

1. Cost: the default register of each image moved by 5° and (4, −3[, 2]) mm, with
   the check off, against the time of the check itself (best of 7, after a warm-up).
2. The 24 off-centre crops of benchmarks/bench_initialise.py, default register:
   right or wrong (error < 1 mm and < 0.5°) against warned or not.

    nice -n 10 .venv/bin/python benchmarks/bench_optimum_check.py      # ≈ 30 s on 2 cores

Result (commit of the check, load ≈ 2): check 9 ms on the CT/MNI slices (SE2 register
0.09–0.10 s: 9–10 %), 53 ms on the MNI crop / 2 mm volume (SE3 0.64–0.73 s: 7–8 %);
crops: right & silent 17, right & warned 0, wrong & warned 4, wrong & silent 3.
"""

import time
import warnings

import numpy as np
from bench_initialise import crop_cases  # the same 24 crops (run from benchmarks/)

from liegeo import data, register, warp
from liegeo import registration as R
from liegeo.errors import WrongOptimumWarning
from liegeo.image import Image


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
    check = R._wrong_optimum
    for name, F, T, g in cases:
        M = _moved(F, T)
        register(F, M, g, progress=False, check_optimum=False)          # warm-up
        spent = []

        def timed(problem, x, spent=spent):
            t0 = time.perf_counter()
            out = check(problem, x)
            spent.append(time.perf_counter() - t0)
            return out

        R._wrong_optimum = timed
        for _ in range(7):
            register(F, M, g, progress=False)
        R._wrong_optimum = check
        off = min(register(F, M, g, progress=False, check_optimum=False).seconds
                  for _ in range(7))
        print(f"{name}: register {off:.3f} s (check off), check {1e3 * min(spent):.0f} ms "
              f"= {min(spent) / off:.0%}", flush=True)


def crops() -> None:
    table = {(ok, w): 0 for ok in (True, False) for w in (True, False)}
    for name, mz, ms, F, M, t in crop_cases():
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            m = register(F, M, "SE2", progress=False).matrix
        warned = any(issubclass(c.category, WrongOptimumWarning) for c in caught)
        err = float(np.linalg.norm(m[:2, 2] - t))
        ok = err < 1 and abs(np.degrees(np.arctan2(m[1, 0], m[0, 0]))) < 0.5
        table[ok, warned] += 1
        print(f"{name} crop {mz} at {ms}: {'ok' if ok else 'WRONG'} {err:5.1f} mm, "
              f"{'warned' if warned else 'silent'}", flush=True)
    print(f"right & silent {table[True, False]}, right & warned {table[True, True]}, "
          f"wrong & warned {table[False, True]}, wrong & silent {table[False, False]}")


if __name__ == "__main__":
    cost()
    crops()
