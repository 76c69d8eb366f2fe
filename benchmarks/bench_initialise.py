"""Off-centre crops: register from each start of liegeo.registration.start, and by default.

2-D: for seeds 0 and 1, six random crops (55–85 % of the size, anywhere) of the CT
slice (256×256 block means of pydicom's head CT, 0.862 mm) and of the MNI T1
slice (197×233, 1 mm) are registered (SE2) to the same slice less a 20-voxel
border. 3-D: six crops of the MNI 2 mm volume (four T1, two of the tissue contrast)
registered (SE3) to the T1 volume less a 6-voxel border. The truth is known from
the crop. Success: error < 1 mm and < 0.5°. Also the cost of a default registration
against the old default start ("identity", "moments"), alternated runs; and crops that
are also turned (:func:`turned_crop_cases`: 60–75 % of each side, turned by 20–120°,
12 per seed of the CT and MNI slices), right or wrong, warned or silent
(:func:`turned_scores`).

    nice -n 10 .venv/bin/python benchmarks/bench_initialise.py      # ≈ 5 min on 2 cores

The latest counts, with the date they were measured, are in docs/PERFORMANCE.md
(section 7). Timing and alternation are :mod:`_harness`'s.
"""

import warnings

import _harness as H
import numpy as np

from liegeo import data, register
from liegeo.data import _block_mean
from liegeo.errors import WrongOptimumWarning
from liegeo.image import Image
from liegeo.registration.start import initial_transform

#: The default start before the "shift" grid (``register(init=...)``), compared.
OLD_DEFAULT = ("identity", "moments")

#: The starts compared, each given as ``init=initial_transform(F, M, how)``; "default"
#: (no ``init``: :data:`liegeo.registration.DEFAULT_INIT`) is run too.
HOWS = ("identity", "moments", "shift", "search")


def crop_cases():
    """The 24 off-centre crops: ``(name, crop size, crop start, fixed, moving, truth t)``.

    For seeds 0 and 1 and each source (CT, MRI slice): the slice less a 20-voxel
    border is fixed; six random crops of 55–85 % of its size, anywhere, are moving;
    ``t`` (mm) is the fixed→moving translation the crop implies.
    """
    raw = data.ct_head(full=True)
    sources = {"ct": (_block_mean(raw.array, 2), 2 * raw.spacing[0]),
               "mri": (data.mri_t1("slice", 1).array, 1.0)}
    for seed in (0, 1):
        rng = np.random.default_rng(seed)
        for name, (a, s) in sources.items():
            fz = tuple(n - 40 for n in a.shape)
            F = Image(a[20:20 + fz[0], 20:20 + fz[1]], s)
            for _ in range(6):
                mz = tuple(int(rng.integers(int(0.55 * n), int(0.85 * n))) for n in fz)
                ms = tuple(int(rng.integers(0, n - m + 1)) for n, m in zip(a.shape, mz,
                                                                            strict=True))
                M = Image(a[ms[0]:ms[0] + mz[0], ms[1]:ms[1] + mz[1]], s)
                t = s * (20 - np.array(ms) + (np.array(fz) - 1) / 2 - (np.array(mz) - 1) / 2)
                yield name, mz, ms, F, M, t


def crop_cases_3d():
    """Off-centre crops in 3-D: ``(name, crop size, crop start, fixed, moving, truth t)``.

    Fixed: the MNI T1 2 mm volume (98×116×94, the whole head) less a 6-voxel
    border; moving: four random crops (seed 0) of 55–85 % of its size, anywhere,
    of the same T1 volume ("t1") and two of the tissue contrast ("tissue",
    :func:`liegeo.data.mri_tissue`, multimodal); ``t`` (mm) as in :func:`crop_cases`.
    """
    b = 6
    sources = {"t1": data.mri_t1("volume", 2).array, "tissue": data.mri_tissue("volume", 2).array}
    a, s = sources["t1"], 2.0
    fz = tuple(n - 2 * b for n in a.shape)
    F = Image(a[b:b + fz[0], b:b + fz[1], b:b + fz[2]], s)
    rng = np.random.default_rng(0)
    for name in ("t1",) * 4 + ("tissue",) * 2:
        mz = tuple(int(rng.integers(int(0.55 * n), int(0.85 * n))) for n in fz)
        ms = tuple(int(rng.integers(0, n - m + 1)) for n, m in zip(a.shape, mz, strict=True))
        M = Image(sources[name][tuple(slice(o, o + m) for o, m in zip(ms, mz, strict=True))], s)
        t = s * (b - np.array(ms) + (np.array(fz) - 1) / 2 - (np.array(mz) - 1) / 2)
        yield name, mz, ms, F, M, t


def score(cases, group: str) -> None:
    """Each start of :data:`HOWS` and the default (no ``init``) on ``cases``: wins and time."""
    d = int(group[-1])
    wins = {how: 0 for how in (*HOWS, "old default", "default")}
    seconds = {how: 0.0 for how in wins}
    total = 0
    for name, mz, ms, F, M, t in cases:
        total += 1
        row = []
        for how in wins:
            init, init_s = H.call_timed(
                lambda how=how, F=F, M=M: {"default": None, "old default": OLD_DEFAULT}[how]
                if "default" in how else initial_transform(F, M, how))
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", WrongOptimumWarning)    # counted elsewhere
                res = register(F, M, group, init=init, progress=False)
            err = float(np.linalg.norm(res.matrix[:d, d] - t))
            ok = _recovered(res.matrix, t)
            wins[how] += ok
            seconds[how] += init_s + res.seconds
            row.append(f"{how} {'ok' if ok else 'FAIL'} {err:5.1f} mm ({init_s:.2f} s)")
        print(f"{name} crop {mz} at {ms}, truth {np.round(t, 1)}: " + " | ".join(row),
              flush=True)
    print(f"{group}: " + ", ".join(f"{how} {wins[how]}/{total} ({seconds[how] / total:.2f} s)"
                                  for how in wins), flush=True)


#: Turned off-centre crops: each side of the crop this fraction of the fixed slice's.
TURNED_FRACTION = (0.60, 0.75)

#: ... and turned by this many degrees (either sense).
TURNED_DEGREES = (20.0, 120.0)


def turned_crop_cases(seeds=(0, 1), per_source: int = 6):
    """Off-centre crops that are also turned: ``(name, fixed, moving, truth T)``.

    For each seed and each source (the CT slice at 0.862·2 mm, the MNI T1 slice at 1 mm):
    fixed is the slice less a 20-voxel border; moving is a crop of
    :data:`TURNED_FRACTION` of each of its sides, anywhere in the slice, zero-padded
    to hold its diagonal and turned by :data:`TURNED_DEGREES` (either sense) about
    its centre. ``T`` (mm) is the fixed→moving rigid motion the crop and the turn
    imply: the crop's translation, then the turn.
    """
    from liegeo import warp

    raw = data.ct_head(full=True)
    sources = {"ct": (_block_mean(raw.array, 2), 2 * raw.spacing[0]),
               "mri": (data.mri_t1("slice", 1).array, 1.0)}
    for seed in seeds:
        rng = np.random.default_rng(1000 + seed)
        for name, (a, s) in sources.items():
            fz = np.array(a.shape) - 40
            F = Image(a[20:20 + fz[0], 20:20 + fz[1]], s, "fixed")
            for _ in range(per_source):
                mz = (rng.uniform(*TURNED_FRACTION, size=2) * fz).astype(int)
                ms = np.array([int(rng.integers(0, n - m + 1)) for n, m in zip(a.shape, mz,
                                                                                strict=True)])
                deg = float(rng.uniform(*TURNED_DEGREES) * rng.choice((-1, 1)))
                crop = np.eye(3)
                crop[:2, 2] = s * (20 - ms + (fz - 1) / 2 - (mz - 1) / 2)
                pad = [int(np.ceil((np.hypot(*mz) - m) / 2)) + 2 for m in mz]
                big = Image(np.pad(a[ms[0]:ms[0] + mz[0], ms[1]:ms[1] + mz[1]],
                                   [(p, p) for p in pad]), s)
                c, sn = np.cos(np.radians(deg)), np.sin(np.radians(deg))
                turn = np.array([[c, -sn, 0.0], [sn, c, 0.0], [0, 0, 1]])
                M = Image(warp(big, np.linalg.inv(turn), fill=0.0)[0].array, s, "turned crop")
                where = f"{tuple(int(n) for n in mz)} at {tuple(int(n) for n in ms)}"
                yield f"{name} {where} by {deg:.0f}°", F, M, turn @ crop


def _rigid_error(found: np.ndarray, truth: np.ndarray) -> tuple[float, float]:
    """(mm, degrees) of ``truth⁻¹ · found`` for a 2-D or 3-D rigid motion."""
    E = np.linalg.inv(truth) @ found
    d = len(E) - 1
    c = np.clip((np.trace(E[:d, :d]) - (d - 2)) / 2, -1, 1)
    return float(np.linalg.norm(E[:d, d])), float(np.degrees(np.arccos(c)))


def turned_scores(cases=None, inits=(None,)) -> dict:
    """Each ``init`` on the turned crops: recovered, wrong and warned, wrong and silent.

    Success: error < 1 mm and < 0.5° (:func:`_recovered`'s bounds). Returns the counts
    per ``init`` (``None``: the default).
    """
    cases = list(turned_crop_cases()) if cases is None else cases
    counts = {init: {"ok": 0, "ok, warned": 0, "wrong, warned": 0, "wrong, silent": 0,
                     "seconds": 0.0} for init in inits}
    for name, F, M, truth in cases:
        row = []
        for init in inits:
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                res = register(F, M, "SE2", init=init, progress=False)
            mm, deg = _rigid_error(res.matrix, truth)
            warned = any(issubclass(w.category, WrongOptimumWarning) for w in caught)
            key = ("ok" if mm < 1 and deg < 0.5 else "wrong") + (", warned" if warned
                                                                  else "" if mm < 1 and
                                                                  deg < 0.5 else ", silent")
            counts[init][key] += 1
            counts[init]["seconds"] += res.seconds
            row.append(f"{init or 'default'} {key} ({mm:.1f} mm, {deg:.1f}°)")
        print(f"turned crop {name}: " + " | ".join(row), flush=True)
    for init, c in counts.items():
        print(f"turned crops, {init or 'default'}: " + ", ".join(
            f"{k} {v}" if k != "seconds" else f"{v / len(cases):.2f} s a case"
            for k, v in c.items()), flush=True)
    return counts


def _recovered(m: np.ndarray, t: np.ndarray) -> bool:
    """Error < 1 mm and < 0.5° for a pure translation ``t`` (mm) of truth."""
    d = len(t)
    c = np.clip((np.trace(m[:d, :d]) - (d - 2)) / 2, -1, 1)     # cos of the angle
    return bool(np.linalg.norm(m[:d, d] - t) < 1 and np.degrees(np.arccos(c)) < 0.5)


def over_seeds(seeds: range = range(10)) -> None:
    """The default on the 3-D crops for each subset seed: how often it recovers them.

    One seed (``score``) is one draw of every level's voxel subset; on these crops of
    small overlap a coarse level of 2¹³ samples can end 7–13° off for one draw and
    not the next, so the count over draws is what says how robust the default is.
    """
    cases = list(crop_cases_3d())
    failed = []
    for seed in seeds:
        for k, (name, _, _, F, M, t) in enumerate(cases):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", WrongOptimumWarning)
                if not _recovered(register(F, M, "SE3", seed=seed, progress=False).matrix, t):
                    failed.append(f"{name} crop {k}, seed {seed}")
    total = len(cases) * len(seeds)
    print(f"SE3 default over subset seeds {seeds.start}–{seeds.stop - 1}: "
          f"{total - len(failed)}/{total}" + (f" (not: {'; '.join(failed)})" if failed else ""),
          flush=True)


def cost(repeats: int = 9) -> None:
    """Seconds of a default registration against the old default start (best and median).

    The CT and MNI slices (SE2) and the MNI crop, T1 against T1 and against the
    tissue contrast (SE3), each moved by 5° and (4, −3[, 2]) mm; check on and off.
    """
    from liegeo import warp

    a = np.radians(5.0)
    T2 = np.array([[np.cos(a), -np.sin(a), 4.0], [np.sin(a), np.cos(a), -3.0], [0, 0, 1]])
    T3 = np.eye(4)
    T3[:2, :2], T3[:3, 3] = T2[:2, :2], [4.0, -3.0, 2.0]
    crop = data.mri_t1("crop", 1)
    cases = [("CT slice", data.ct_head(), data.ct_head(), T2, "SE2"),
             ("MNI slice 1 mm", data.mri_t1("slice", 1), data.mri_t1("slice", 1), T2, "SE2"),
             ("MNI crop", crop, crop, T3, "SE3"),
             ("T1/tissue crop", crop, data.mri_tissue("crop", 1), T3, "SE3")]
    for name, F, src, T, g in cases:
        M = Image(warp(src, np.linalg.inv(T), fill=0.0)[0].array, F.spacing)
        register(F, M, g, progress=False)                                # warm-up
        for check in (False, True):
            runs = {key: (lambda k, init=init, check=check, F=F, M=M, g=g: register(
                        F, M, g, init=init, progress=False, check_optimum=check).seconds)
                    for key, init in (("old", OLD_DEFAULT), ("new", None))}
            s = H.alternate(runs, repeats)          # alternated: the load hits both alike
            extra = np.median(s["new"]) - np.median(s["old"])
            print(f"{name} {g}, check {'on' if check else 'off'}: "
                  + ", ".join(f"{k} {min(v):.3f} / {np.median(v):.3f} s" for k, v in s.items())
                  + f" (best / median); new − old {extra:+.3f} s median", flush=True)


def main() -> None:
    cost()
    score(crop_cases(), "SE2")
    score(crop_cases_3d(), "SE3")
    over_seeds()
    turned_scores(list(turned_crop_cases(seeds=(0, 1, 2, 3))))


if __name__ == "__main__":
    main()
