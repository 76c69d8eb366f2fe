"""Off-centre crops: register from each start of liegeo.registration.start, and by default.

2-D: for seeds 0 and 1, six random crops (55–85 % of the size, anywhere) of the CT
slice (256×256 block means of pydicom's head CT, 0.862 mm) and of the MNI T1
slice (197×233, 1 mm) are registered (SE2) to the same slice less a 20-voxel
border. 3-D: six crops of the MNI 2 mm volume (four T1, two of the tissue contrast)
registered (SE3) to the T1 volume less a 6-voxel border. The truth is known from
the crop. Success: error < 1 mm and < 0.5°. Also the cost of a default registration
against the old default start ("identity", "moments"), alternated runs.

    nice -n 10 .venv/bin/python benchmarks/bench_initialise.py      # ≈ 3 min on 2 cores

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


def turned_crops() -> None:
    """Crops of the MNI slice turned as well (20–120°): the default and "search", warned or not.

    Not solved by either (measured: default 2/12, 8 of the 10 wrong warned; search 8/12):
    a crop moves the
    principal axes and the centre of mass, and the default's grid has no rotation.
    """
    from liegeo import warp

    a = data.mri_t1("slice", 1).array
    fz = tuple(n - 40 for n in a.shape)
    F = Image(a[20:20 + fz[0], 20:20 + fz[1]], 1.0)
    wins = {"default": 0, "search": 0}
    for ms, mz in [((30, 20), (130, 150)), ((0, 15), (104, 107)), ((2, 42), (90, 156))]:
        crop = np.eye(3)
        crop[:2, 2] = 20 - np.array(ms) + (np.array(fz) - 1) / 2 - (np.array(mz) - 1) / 2
        big = Image(np.pad(a[ms[0]:ms[0] + mz[0], ms[1]:ms[1] + mz[1]], 30), 1.0)
        for deg in (20, 45, 70, 120):
            c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
            turn = np.array([[c, -s, 0.0], [s, c, 0.0], [0, 0, 1]])
            M = Image(warp(big, np.linalg.inv(turn), fill=0.0)[0].array, 1.0)
            row = []
            for how in wins:
                with warnings.catch_warnings(record=True) as caught:
                    warnings.simplefilter("always")
                    m = register(F, M, "SE2", init=None if how == "default" else how,
                                 progress=False).matrix
                E = np.linalg.inv(turn @ crop) @ m
                ok = (np.linalg.norm(E[:2, 2]) < 1
                      and abs(np.degrees(np.arctan2(E[1, 0], E[0, 0]))) < 0.5)
                wins[how] += ok
                warned = any(issubclass(w.category, WrongOptimumWarning) for w in caught)
                row.append(f"{how} {'ok' if ok else 'WRONG'}{', warned' if warned else ''}")
            print(f"turned crop {mz} at {ms} by {deg}°: " + " | ".join(row), flush=True)
    print("turned crops: " + ", ".join(f"{h} {n}/12" for h, n in wins.items()), flush=True)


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
    turned_crops()


if __name__ == "__main__":
    main()
