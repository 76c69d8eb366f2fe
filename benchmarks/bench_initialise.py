"""Capture of off-centre crops: register with no init, with "moments", with "search".

For seeds 0 and 1, six random crops (55–85 % of the size, anywhere) of the CT
slice (256×256 block means of pydicom's head CT, 0.862 mm) and of the MNI T1
slice (197×233, 1 mm) are registered (SE2) to the same slice less a 20-voxel
border; the truth is known from the crop. Success: error < 1 mm and < 0.5°.

    nice -n 10 .venv/bin/python benchmarks/bench_initialise.py      # ≈ 1 min on 2 cores

Result (commit of liegeo/initialise.py): no init 14/24, moments 12/24, search 24/24.
"""

import time

import numpy as np

from liegeo import data, register
from liegeo.data import _block_mean
from liegeo.image import Image
from liegeo.initialise import initial_transform

HOWS = ("identity", "moments", "search")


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


def main() -> None:
    wins = {how: 0 for how in HOWS}
    total = 0
    for name, mz, ms, F, M, t in crop_cases():
        total += 1
        row = []
        for how in HOWS:
            t0 = time.perf_counter()
            T0 = initial_transform(F, M, how)
            init_s = time.perf_counter() - t0
            m = register(F, M, "SE2", init=T0, progress=False).matrix
            err = float(np.linalg.norm(m[:2, 2] - t))
            ang = abs(np.degrees(np.arctan2(m[1, 0], m[0, 0])))
            ok = err < 1 and ang < 0.5
            wins[how] += ok
            row.append(f"{how} {'ok' if ok else 'FAIL'} {err:5.1f} mm ({init_s:.2f} s)")
        print(f"{name} crop {mz} at {ms}, truth {np.round(t, 1)}: " + " | ".join(row),
              flush=True)
    print(", ".join(f"{how} {wins[how]}/{total}" for how in HOWS))


if __name__ == "__main__":
    main()
