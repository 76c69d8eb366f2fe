"""liegeo's registration hot path and whole registrations, against SimpleITK and dipy.

Run from the repository root (SimpleITK and dipy come from the ``bench`` extra)::

    .venv/bin/python benchmarks/bench_registration.py          # full: its sections 1–4 of
                                                               # docs/PERFORMANCE.md
    .venv/bin/python benchmarks/bench_registration.py --quick  # short: fewer repeats, cases

Targets: one 3-D MI evaluation at equal settings in at most half SimpleITK's
time; a whole 3-D rigid registration at equal or better accuracy in at most half
SimpleITK Amoeba's time; the 2-D ``rigid+SL`` pipeline on a 256² slice under 1 s.

Parts
-----
1. **One MI evaluation** at the true pose, on a 256² head CT slice, the
   128×128×70 MNI T1 crop and the MNI T1 volume at 2 mm: liegeo's
   :class:`~liegeo.mutual_information.MutualInformation` call against
   SimpleITK's Mattes MI inside its own loop (exhaustive optimiser, cost per
   evaluation = slope over the number of evaluations, see
   :class:`_peers.SitkMattes`) and dipy's dense Parzen MI. Same images, same
   voxels (all of them, or exactly liegeo's default subset — 2¹⁴ voxels in
   2-D, 2¹⁵ in 3-D — as a SimpleITK fixed mask), same interpolation order,
   32 bins.
2. **A whole rigid registration** from a known (5°, 5 mm) offset: liegeo's
   geometric Nelder–Mead (and the paper's chart baseline) against SimpleITK's
   Amoeba with Mattes MI and ``scipy.optimize.minimize(method="Nelder-Mead")``
   on liegeo's own MI, all on one level, the same voxel subset, cubic B-spline,
   the same start simplex (0.08 rad and 0.08·L mm per parameter, L the RMS
   voxel radius) and the same stopping diameter. liegeo's default pyramid is
   reported too. Each run is a subprocess, so its peak memory (``VmHWM``)
   is its own.
3. **The 2-D ``rigid+SL`` pipeline** (liegeo's defaults) on the 256² CT slice
   deformed by a known rigid motion and stretch/shear.
4. **Where liegeo's evaluation spends its time**, and what measured
   alternatives would save (float32 coordinates, float64 coefficients,
   prefiltering every call, ``affine_transform`` on the whole grid, two
   threads, and liegeo's compiled fused kernel, ``liegeo.fused_mi``).

Contenders alternate inside every repeat (:mod:`_harness`); each figure is the
median over the repeats. The machine is shared: the load average is recorded
with the numbers, and CPU seconds are given next to wall seconds. The script
replaces only its own section of the report (between its markers).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage
from scipy.optimize import minimize
from scipy.spatial.transform import Rotation

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

import _harness as H  # noqa: E402

from liegeo import data  # noqa: E402
from liegeo.cases import make_case  # noqa: E402
from liegeo.image import Image  # noqa: E402
from liegeo.mutual_information import (  # noqa: E402
    MutualInformation,
    bin_index,
    entropies_from_indices,
)
from liegeo.registration import (  # noqa: E402
    DEFAULT_SAMPLES,
    DEFAULT_STEP,
    XTOL_MM,
    register,
    rms_radius,
)
from liegeo.warp import moving_indices  # noqa: E402

BINS = 32
#: Fixed voxels per evaluation in liegeo's default, by dimension (2¹⁴ in 2-D, 2¹⁵ in 3-D):
#: every contender of part 2 uses exactly this subset.
SAMPLES = DEFAULT_SAMPLES
#: Seed liegeo's register uses for the finest level's subset (``seed + factor``, seed 0).
SUBSET_SEED = 1
#: Intensity above which a fixed voxel counts as "head" for the displacement error
#: (fraction of the intensity range): excludes the air/background.
HEAD_FRACTION = 0.1


# ====================================================================== cases
@dataclass
class Case:
    """A registration problem with exact ground truth: ``moving(truth · x) = fixed(x)``."""

    name: str
    fixed: Image
    moving: Image
    truth: NDArray
    label: str

    @property
    def head(self) -> NDArray[np.bool_]:
        lo, hi = self.fixed.intensity_range()
        return self.fixed.array > lo + HEAD_FRACTION * (hi - lo)


def rigid_matrix(d: int, degrees: float, mm: float) -> NDArray:
    """Rotation by ``degrees`` about (1, 1, 1)/√3 (3-D) or in the plane, then ``mm`` of translation.

    Built with scipy's Rotation, independently of liegeo's groups.
    """
    m = np.eye(d + 1)
    if d == 3:
        m[:3, :3] = Rotation.from_rotvec(np.deg2rad(degrees) * np.ones(3) / np.sqrt(3)).as_matrix()
        direction = np.array([3.0, -2.0, 4.0])
    else:
        c, s = np.cos(np.deg2rad(degrees)), np.sin(np.deg2rad(degrees))
        m[:2, :2] = [[c, -s], [s, c]]
        direction = np.array([0.6, -0.8])
    m[:d, d] = mm * direction / np.linalg.norm(direction)
    return m


def stretch_shear_2d(a: float, b: float) -> NDArray:
    """The SL(2) element ``diag(eᵃ, e⁻ᵃ) · [[1, b], [0, 1]]`` embedded as a 3×3 matrix."""
    m = np.eye(3)
    m[:2, :2] = np.diag([np.exp(a), np.exp(-a)]) @ np.array([[1.0, b], [0.0, 1.0]])
    return m


def ct_slice_256() -> Image:
    """The real head CT of :func:`liegeo.data.ct_head` at 256×256: 2×2 block means, 0.862 mm."""
    raw = data.ct_head(full=True)
    a = raw.array.reshape(256, 2, 256, 2).mean(axis=(1, 3))
    return Image(a, tuple(2 * s for s in raw.spacing), "ct_head_256")


#: The big case's grid: 27.4 M voxels, a 384×384 matrix of 186 slices.
BIG_SHAPE = (384, 384, 186)


def big_head() -> Image:
    """The MNI T1 1 mm head (197×233×189) resampled linearly onto :data:`BIG_SHAPE`."""
    from scipy import ndimage

    src = data.mri_t1("volume", 1)
    zoom = [n / m for n, m in zip(BIG_SHAPE, src.shape, strict=True)]
    a = ndimage.zoom(src.array, zoom, order=1).astype(np.float32)
    return Image(a, tuple(s / z for s, z in zip(src.spacing, zoom, strict=True)), "head27m")


def build_case(name: str) -> Case:
    """The benchmark cases: 2-D rigid, 2-D rigid+SL, the 3-D crop and the 3-D 2 mm volume."""
    if name == "ct256":
        truth = rigid_matrix(2, 10.0, 8.0)
        img, label = ct_slice_256(), "head CT 256×256, 0.862 mm; truth 10°, 8 mm"
    elif name == "ct256_sl":
        truth = rigid_matrix(2, 10.0, 8.0) @ stretch_shear_2d(0.04, 0.04)
        img = ct_slice_256()
        label = "head CT 256×256, 0.862 mm; truth 10°, 8 mm, then stretch e^0.04, shear 0.04"
    elif name == "crop":
        truth = rigid_matrix(3, 5.0, 5.0)
        img, label = data.mri_t1("crop", 1), "MNI T1 crop 128×128×70, 1 mm; truth 5°, 5 mm"
    elif name == "mni2mm":
        truth = rigid_matrix(3, 5.0, 5.0)
        img, label = data.mri_t1("volume", 2), "MNI T1 volume 98×116×94, 2 mm; truth 5°, 5 mm"
    elif name == "crop_tissue":        # multimodal: T1 fixed, the tissue contrast moving
        fixed, moving, truth = make_case(data.mri_t1("crop", 1), rigid_matrix(3, 5.0, 5.0),
                                         other=data.mri_tissue("crop", 1))
        return Case(name, fixed, moving, truth, "MNI T1 crop 128×128×70, 1 mm, against the "
                    "tissue contrast (GM + 0.45 WM) of the same crop; truth 5°, 5 mm")
    elif name == "head27m":            # big: the 1 mm head on a 384×384×186 grid
        img = big_head()
        truth, label = rigid_matrix(3, 5.0, 5.0), ("MNI T1 1 mm head resampled linearly to "
                                                   "384×384×186 (27.4 M voxels, 0.51×0.61×1.02 "
                                                   "mm); truth 5°, 5 mm")
    elif name == "brainweb":           # multimodal: BrainWeb T1 fixed, PD moving
        fixed, moving, truth = make_case(data.brainweb_t1(), rigid_matrix(2, 10.0, 8.0),
                                         other=data.brainweb_pd())
        return Case(name, fixed, moving, truth, "BrainWeb T1 slice 217×181, 1 mm, against "
                    "the PD slice of the same anatomy; truth 10°, 8 mm")
    else:
        raise KeyError(name)
    fixed, moving, truth = make_case(img, truth)
    return Case(name, fixed, moving, truth, label)


def save_case(case: Case, directory: Path) -> Path:
    path = directory / f"{case.name}.npz"
    np.savez(path, fixed=case.fixed.array, moving=case.moving.array, truth=case.truth,
             spacing=np.asarray(case.fixed.spacing), label=np.array(case.label))
    return path


def load_case(path: Path) -> Case:
    with np.load(path, allow_pickle=False) as z:
        spacing = tuple(z["spacing"])
        return Case(path.stem, Image(z["fixed"], spacing, "fixed"),
                    Image(z["moving"], spacing, "moving"), z["truth"], str(z["label"]))


def displacement_error(case: Case, matrix: NDArray) -> float:
    """Mean ‖(M − T) x‖ in mm over the head voxels x of the fixed image (slab by slab
    along axis 0: a 27 M-voxel grid's coordinates would take 0.6 GB at once)."""
    fixed, d = case.fixed, case.fixed.ndim
    diff = np.asarray(matrix) - case.truth
    head = case.head
    centre = (np.asarray(fixed.shape) - 1) / 2
    rows = max(1, 2 ** 20 // int(np.prod(fixed.shape[1:])))
    total, count = 0.0, 0
    for a in range(0, fixed.shape[0], rows):
        idx = np.argwhere(head[a:a + rows]).astype(float)
        idx[:, 0] += a
        x = (idx - centre) * np.asarray(fixed.spacing)
        total += float(np.linalg.norm(x @ diff[:d, :d].T + diff[:d, d], axis=1).sum())
        count += len(idx)
    return total / count


def subset_indices(mi: MutualInformation, fixed: Image) -> NDArray[np.intp]:
    """Flat (C-order) fixed-voxel indices of a MutualInformation's sample."""
    centre = (np.asarray(fixed.shape) - 1) / 2
    idx = np.rint(mi.points / np.asarray(fixed.spacing)[:, None] + centre[:, None])
    return np.ravel_multi_index(tuple(idx.astype(np.intp)), fixed.shape)


#: The section of docs/PERFORMANCE.md this script owns lies between these lines.
BEGIN, END = H.markers("bench_registration")


def peers_available() -> bool:
    import importlib.util

    return all(importlib.util.find_spec(m) is not None for m in ("SimpleITK", "dipy"))


# ============================================================ part 1: one MI
def part1_mi(cases: list[Case], orders: tuple[int, ...], repeats: int,
             peers: bool) -> list[dict]:
    """One MI evaluation at the true pose: liegeo vs SimpleITK Mattes vs dipy."""
    rows = []
    for case in cases:
        sampled = [None, SAMPLES[case.fixed.ndim]]
        for order in orders:
            for sampling in sampled:
                rows.append(_mi_row(case, order, sampling, repeats, peers))
                print(_mi_line(rows[-1]), flush=True)
    return rows


def _mi_row(case: Case, order: int, sampling: int | None, repeats: int, peers: bool) -> dict:
    mi = MutualInformation(case.fixed, case.moving, bins=BINS, order=order, sampling=sampling,
                           seed=SUBSET_SEED)
    truth = case.truth
    contenders: dict[str, Callable[[], tuple[float, float]]] = {
        "liegeo": lambda: H.timed(lambda: mi(truth))}
    values = {"liegeo": (mi(np.eye(len(truth))), mi(truth))}
    if peers:
        import _peers

        sample = None if sampling is None else subset_indices(mi, case.fixed)
        peers_setups = [(None, sample, "SimpleITK"), (1, sample, "SimpleITK 1 thread")]
        if sampling is not None:
            peers_setups.append((None, sampling, "SimpleITK, own RANDOM points"))
        for threads, smp, label in peers_setups:
            s = _peers.SitkMattes(case.fixed, case.moving, BINS, order, threads, smp)
            contenders[label] = _slope(s, truth, _slope_count(s, truth))
            values[label] = (s.value(np.eye(len(truth))), s.value(truth))
        if order == 1 and sampling is None:
            dp = _peers.DipyMI(case.fixed, case.moving, BINS)
            contenders["dipy"] = lambda: H.timed(lambda: dp.value(truth))
            values["dipy"] = (dp.value(np.eye(len(truth))), dp.value(truth))
    res = H.time_alternated(contenders, repeats, measure=lambda fn: fn(),
                            warm=True)   # warm-up: caches, first-call allocations
    return {"case": case.name, "shape": case.fixed.shape, "order": order,
            "voxels": mi.n_samples, "sampling": sampling, "results": res,
            "values": {k: [float(v) for v in vals] for k, vals in values.items()}}


def _slope_count(s, truth: NDArray, seconds: float = 1.0) -> int:
    """k such that the 2k extra evaluations of a slope take about ``seconds`` (2 ≤ k ≤ 500).

    A slope over a short interval drowns in the noise of SimpleITK's set-up
    (tens of ms); over a long one it costs minutes for the dense cubic 3-D cases.
    """
    per = max(s.seconds_per_evaluation(truth, 5), 1e-4)
    return int(np.clip(seconds / per / 2, 2, 500))


def _slope(s, truth: NDArray, k: int) -> Callable[[], tuple[float, float]]:
    """Wall and CPU seconds per in-loop evaluation: (t(2k+1 evaluations) − t(1)) / 2k."""
    def run() -> tuple[float, float]:
        w1, c1 = H.timed(lambda: s._exhaustive_seconds(truth, 0))
        w2, c2 = H.timed(lambda: s._exhaustive_seconds(truth, k))
        return (w2 - w1) / (2 * k), (c2 - c1) / (2 * k)
    return run


def _mi_line(row: dict) -> str:
    r = row["results"]
    base = r["liegeo"]["wall"]
    parts = [f"{k} {v['wall'] * 1e3:.1f} ms" + ("" if k == "liegeo" else
                                                f" (liegeo/{k} = {base / v['wall']:.2f})")
             for k, v in r.items()]
    return f"[MI] {row['case']} order {row['order']} {row['voxels']} voxels: " + "; ".join(parts)


# ================================================== part 2/3: registrations
#: Search-unit step and stopping diameter shared by every contender (see register()).
STEP = DEFAULT_STEP
#: Function tolerance of SimpleITK's Amoeba and scipy's Nelder–Mead (both their
#: defaults); each also needs the x tolerance. Tighter (1e-5, 1e-7) only added
#: evaluations to SimpleITK's runs, not accuracy (measured on the crop).
FTOL = 1e-4
#: 2-D voxel subset of the fast rigid+SL row (register's 2-D default is all voxels).
SAMPLES_2D_FAST = 2 ** 13


def _search_scales(case: Case) -> tuple[NDArray, float]:
    """Per-parameter steps (rad…, mm…) and the stopping tolerance in units of one step."""
    d = case.fixed.ndim
    L = rms_radius(case.fixed)
    n_rot = 1 if d == 2 else 3
    steps = np.array([STEP] * n_rot + [STEP * L] * d)
    # register() stops at diameter xtol_mm / L in search units; a step is STEP search units.
    return steps, (XTOL_MM / L) / STEP


def run_contender(case: Case, contender: str, seed: int = 0) -> dict:
    """One registration; returns matrix, seconds, nfev, error (mm).

    ``seed``: ``register``'s seed for the ``"liegeo default"`` contenders (its default 0).
    """
    d = case.fixed.ndim
    group = f"SE{d}"
    if contender in ("liegeo geometric", "liegeo local", "liegeo geometric, order 1"):
        method = contender.split()[1].rstrip(",")
        r, seconds = H.call_timed(lambda: register(
            case.fixed, case.moving, group, method=method, levels=(1,), sampling=SAMPLES[d],
            bins=BINS, progress=False, order=1 if contender.endswith("order 1") else 3))
        matrix, nfev = r.matrix, r.nfev
    elif contender in ("liegeo geometric, default pyramid", "liegeo default"):
        r, seconds = H.call_timed(lambda: register(case.fixed, case.moving, group,
                                                   progress=False, seed=seed))
        matrix, nfev = r.matrix, r.nfev
    elif contender.startswith("liegeo default, init "):
        r, seconds = H.call_timed(lambda: register(
            case.fixed, case.moving, group, progress=False, seed=seed,
            init=contender[len("liegeo default, init "):]))
        matrix, nfev = r.matrix, r.nfev
    elif contender in ("elastix rigid", "ANTs Rigid"):
        import _peers

        run = _peers.elastix_rigid if contender == "elastix rigid" else _peers.ants_rigid
        out = run(case.fixed, case.moving)
        seconds, matrix, nfev = out["seconds"], out["matrix"], out["nfev"]
    elif contender.startswith("liegeo rigid+SL"):
        # "liegeo rigid+SL <method>[, sampling <n>]": the defaults, or a 2-D voxel subset.
        head, _, tail = contender.partition(", sampling ")
        method = head.split()[-1]
        r, seconds = H.call_timed(lambda: register(
            case.fixed, case.moving, "rigid+SL", method=method, progress=False,
            sampling=int(tail) if tail else None))
        matrix, nfev = r.matrix, r.nfev
    elif contender.startswith("SimpleITK Amoeba"):
        # "SimpleITK Amoeba[, own RANDOM points][, at most <n> evaluations]"
        import _peers

        steps, xtol = _search_scales(case)
        head, _, cap = contender.partition(", at most ")
        if head.endswith("own RANDOM points"):
            sample = SAMPLES[d]
        else:
            mi = MutualInformation(case.fixed, case.moving, bins=BINS, order=3,
                                   sampling=SAMPLES[d], seed=SUBSET_SEED)
            sample = subset_indices(mi, case.fixed)
        out = _peers.sitk_amoeba(case.fixed, case.moving, steps, bins=BINS, order=3,
                                 sample=sample, xtol=xtol, ftol=FTOL,
                                 max_evaluations=int(cap.split()[0]) if cap else 2000)
        seconds, matrix, nfev = out["seconds"], out["matrix"], out["nfev"]
    elif contender == "scipy Nelder-Mead":
        seconds, matrix, nfev = _scipy_nm(case)
    else:
        raise KeyError(contender)
    return {"seconds": seconds, "nfev": int(nfev), "error_mm": displacement_error(case, matrix),
            "matrix": np.asarray(matrix).tolist()}


def _params_to_matrix(q: NDArray, d: int) -> NDArray:
    """(angle | rotation vector, translation mm) → homogeneous matrix (scipy, not liegeo)."""
    m = np.eye(d + 1)
    if d == 3:
        m[:3, :3] = Rotation.from_rotvec(q[:3]).as_matrix()
    else:
        c, s = np.cos(q[0]), np.sin(q[0])
        m[:2, :2] = [[c, -s], [s, c]]
    m[:d, d] = q[-d:]
    return m


def _scipy_nm(case: Case) -> tuple[float, NDArray, int]:
    """scipy's Nelder–Mead on liegeo's MI, over parameters measured in steps (u = q / h)."""
    d = case.fixed.ndim
    steps, xtol = _search_scales(case)
    mi = MutualInformation(case.fixed, case.moving, bins=BINS, order=3,
                           sampling=SAMPLES[d], seed=SUBSET_SEED)

    def cost(u: NDArray) -> float:
        value = mi(_params_to_matrix(u * steps, d))
        return np.inf if np.isnan(value) else -value

    n = len(steps)
    simplex = np.vstack([np.zeros(n), np.eye(n)])
    res, seconds = H.call_timed(lambda: minimize(
        cost, np.zeros(n), method="Nelder-Mead",
        options={"initial_simplex": simplex, "xatol": xtol, "fatol": FTOL,
                 "maxfev": 5000, "maxiter": 5000}))
    return seconds, _params_to_matrix(res.x * steps, d), int(res.nfev)


def peak_rss_mb() -> float:
    """High-water resident memory of this process in MB (C++ allocations included).

    Linux's ``VmHWM`` belongs to the process's own address space, so unlike
    ``ru_maxrss`` (which survives ``execve`` and so starts at the forking
    parent's size) it is the worker's own peak.
    """
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _worker(spec: dict) -> None:
    """Subprocess entry: one registration, its numbers and peak memory, as one JSON line.

    With ``spec["warm"]``, the contender first runs the same registration once,
    untimed, so the timed run pays no first-call costs: library loading (ITK's
    lazy modules), numba's compiled-code cache. (A warm-up on a smaller image
    is not enough: liegeo picks its MI kernel by the number of voxels.)
    """
    case = load_case(Path(spec["case"]))
    seed = spec["seed"]
    if spec.get("warm"):
        run_contender(case, spec["contender"], seed)
    before = peak_rss_mb()
    out = run_contender(case, spec["contender"], seed)
    out["rss_before_mb"] = before
    out["rss_peak_mb"] = peak_rss_mb()
    print("RESULT " + json.dumps(out), flush=True)


def in_subprocess(case_path: Path, contender: str, warm: bool = False,
                  seed: int = 0) -> dict:
    spec = json.dumps({"case": str(case_path), "contender": contender, "warm": warm,
                       "seed": seed})
    proc = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--worker", spec],
                          capture_output=True, text=True, cwd=ROOT,
                          env={**os.environ, "PYTHONWARNINGS": "ignore"})
    for line in proc.stdout.splitlines():
        if line.startswith("RESULT "):
            return json.loads(line[len("RESULT "):])
    raise RuntimeError(f"worker {contender} on {case_path.name} failed:\n{proc.stderr[-3000:]}")


def registrations(case_paths: dict[str, Path], plan: list[tuple[str, str]],
                  repeats: int, warm: bool = False, seeds: bool = False) -> list[dict]:
    """Alternate the (case, contender) runs of ``plan``, each in its own subprocess
    (``warm``: after a warm-up run, see :func:`_worker`; ``seeds``: repeat ``k`` passes
    ``seed=k`` to liegeo's default ``register``, else every repeat its default 0)."""
    def run(case_name: str, contender: str) -> Callable[[int], dict]:
        # in_subprocess is looked up at each call (the smoke test replaces it)
        return lambda rep: in_subprocess(case_paths[case_name], contender, warm,
                                         rep if seeds else 0)

    def progress(key: tuple[str, str], rep: int, out: dict) -> None:
        print(f"[reg {rep + 1}/{repeats}] {key[0]} {key[1]}: {out['seconds']:.2f} s, "
              f"{out['nfev']} evaluations, error {out['error_mm']:.4f} mm, "
              f"peak {out['rss_peak_mb']:.0f} MB", flush=True)

    runs = H.alternate({key: run(*key) for key in plan}, repeats, progress)
    rows = []
    for (case_name, contender), outs in runs.items():
        med = H.medians(outs, ("seconds", "nfev", "error_mm", "rss_before_mb", "rss_peak_mb"))
        med["error_max_mm"] = max(o["error_mm"] for o in outs)
        rows.append({"case": case_name, "contender": contender, "n": len(outs), **med})
    return rows


# ========================================================== part 4: profile
def profile(case: Case, order: int, sampling: int | None, repeats: int) -> dict:
    """Wall milliseconds of each stage of liegeo's numpy evaluation, and of alternatives."""
    kw = dict(bins=BINS, order=order, sampling=sampling, seed=SUBSET_SEED)
    mi = MutualInformation(case.fixed, case.moving, fast=False, **kw)   # the staged numpy path
    mi_fused = MutualInformation(case.fixed, case.moving, fast=True, **kw)
    m = case.truth
    mv = mi.moving
    j, inside = moving_indices(mi.points, m, mv.shape, mv.spacing)
    ji = j[:, inside]
    ji32 = ji.astype(np.float32)
    vals = ndimage.map_coordinates(mi._coeffs, ji, order=order, mode="mirror", prefilter=False)
    ib = bin_index(vals, *mi.moving_range, BINS)
    ia = mi.fixed_bins[inside]
    coeffs64 = mi._coeffs.astype(np.float64)

    def interp(coords, coeffs=mi._coeffs):
        return ndimage.map_coordinates(coeffs, coords, order=order, mode="mirror",
                                       prefilter=False)

    stages = {
        "whole call": lambda: mi(m),
        "transform points (moving_indices)": lambda: moving_indices(mi.points, m, mv.shape,
                                                                    mv.spacing),
        "select inside points (j[:, inside])": lambda: j[:, inside],
        "interpolate (map_coordinates)": lambda: interp(ji),
        "bin moving values": lambda: bin_index(vals, *mi.moving_range, BINS),
        "select fixed bins": lambda: mi.fixed_bins[inside],
        "joint histogram + entropies": lambda: entropies_from_indices(ia, ib, BINS),
    }
    variants = {
        "interpolate, float32 coordinates": lambda: interp(ji32),
        "interpolate, float64 coefficients": lambda: interp(ji, coeffs64),
        "interpolate, 2 threads over halves": _threaded(interp, ji),
        # Interpolate at every point (mirror mode is defined outside too) and keep the
        # inside values: an (N,) selection instead of the (d, N) coordinate copy.
        "select+interpolate as: interpolate all points, then values[inside]":
            lambda: interp(j)[inside],
    }
    if order == 3:
        variants["interpolate, prefilter every call"] = lambda: ndimage.map_coordinates(
            mv.array, ji, order=3, mode="mirror", prefilter=True)
    if sampling is None:
        variants["affine_transform on the whole grid"] = _affine_variant(case, mi, order)
    variants["liegeo.fused_mi (fast=True): fused transform+interpolate+histogram, whole "
             "call, 1 thread"] = lambda: mi_fused(m)
    timings = H.time_alternated({**stages, **variants}, repeats)
    return {"case": case.name, "order": order, "voxels": mi.n_samples,
            "stages": {k: (timings[k]["wall"] * 1e3, timings[k]["min"] * 1e3) for k in stages},
            "variants": {k: (timings[k]["wall"] * 1e3, timings[k]["min"] * 1e3)
                         for k in variants}}


def _threaded(interp, coords):
    from concurrent.futures import ThreadPoolExecutor

    pool = ThreadPoolExecutor(2)
    half = coords.shape[1] // 2

    def run():
        parts = [pool.submit(interp, coords[:, :half]), pool.submit(interp, coords[:, half:])]
        return np.concatenate([p.result() for p in parts])
    return run


def _affine_variant(case: Case, mi: MutualInformation, order: int):
    """``ndimage.affine_transform`` of the coefficients onto the fixed grid (no point list)."""
    d = case.fixed.ndim
    fs, ms = np.asarray(case.fixed.spacing), np.asarray(case.moving.spacing)
    cf, cm = (np.asarray(case.fixed.shape) - 1) / 2, (np.asarray(case.moving.shape) - 1) / 2
    A = case.truth[:d, :d]
    # fixed index i → physical (i − cf)·fs → moving physical A x + t → moving index / ms + cm
    matrix = (A / ms[:, None]) * fs[None, :]
    offset = (case.truth[:d, d] - A @ (cf * fs)) / ms + cm
    out = np.empty(case.fixed.shape, np.float32)
    return lambda: ndimage.affine_transform(mi._coeffs, matrix, offset, output=out, order=order,
                                            mode="mirror", prefilter=False)


def report(command: str, info: dict, loads: tuple[str, str], cases: list[Case],
           mi_rows: list[dict], reg_rows: list[dict], prof_rows: list[dict],
           seconds: float) -> str:
    """The Markdown of this script's section of docs/PERFORMANCE.md (markers included)."""
    out = [BEGIN, "", "## 1–4. Against SimpleITK and dipy", "",
           "Written by `benchmarks/bench_registration.py`; do not edit by hand (the script "
           "replaces the text between its markers).", "",
           f"Command: `{command}`, {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())} — "
           f"{seconds / 60:.1f} min.", "",
           H.machine_line(info),
           f"Load average (1, 5, 15 min) at the start: {loads[0]}; at the end: {loads[1]} "
           "(the machine is shared; wall times inflate with the load, CPU times less).", "",
           "Cases (`moving(truth · x) = fixed(x)`, built by `liegeo.make_case`, cubic "
           "B-spline):", ""]
    out += [f"- `{c.name}`: {c.label}" for c in cases]
    out += _targets(mi_rows, reg_rows)
    if mi_rows:
        out += _mi_section(mi_rows)
    if reg_rows:
        out += _registration_section(reg_rows)
    if prof_rows:
        out += _profile_section(prof_rows)
    return "\n".join(out).rstrip() + "\n\n" + END + "\n"


def _mi_section(mi_rows: list[dict]) -> list[str]:
    out = ["", "### 1. One MI evaluation at the true pose", "",
           "Wall ms of one evaluation (median and minimum over the repeats; CPU ms: "
           "median, all threads); ratio = liegeo time / peer time (≤ 0.5 meets the 3-D "
           "target). 32 bins. SimpleITK: Mattes MI, "
           "in-loop cost from its exhaustive optimiser (slope over the number of "
           "evaluations, so set-up excluded); 'sampled' rows give SimpleITK exactly "
           "liegeo's voxels as a fixed mask. dipy: dense Parzen MI, linear only, "
           "zero-filling outside voxels. MI values (identity → truth) show each "
           "peaks at the truth; the estimators differ (Parzen windows vs plain bins). "
           "'own RANDOM points' rows: SimpleITK's RANDOM sampling of as many points "
           "(its choice of points; `MetricEvaluate` ignores that sampling, so their MI "
           "values are the dense ones).", ""]
    rows = []
    for row in mi_rows:
        base = row["results"]["liegeo"]
        for k, v in row["results"].items():
            ratio = "" if k == "liegeo" else (f"{H.ratio(base['wall'], v['wall'])} "
                                              f"({H.ratio(base['min'], v['min'])})")
            mi0, mi1 = row["values"][k]
            rows.append([row["case"], row["order"], row["voxels"], k, H.ms(v["wall"]),
                         H.ms(v["min"]), H.ms(v["cpu"]), ratio, f"{mi0:.3f} → {mi1:.3f}"])
    return out + H.table(["case", "order", "voxels", "contender", "ms median", "ms min",
                          "CPU ms", "liegeo/peer median (min)", "MI identity → truth"], rows)


def _registration_section(reg_rows: list[dict]) -> list[str]:
    out = ["", "### 2–3. Whole registrations", "",
           "Medians over the runs (each a fresh subprocess). Error: mean displacement "
           f"‖(T_est − T_true) x‖ over the head voxels (intensity above {HEAD_FRACTION:.0%} "
           "of the range). Peak RSS: `VmHWM` of the run's process (before = after "
           "imports and loading the case). Rigid runs except the pyramid row: one level, "
           f"cubic B-spline, 32 bins, exactly the same {SAMPLES[2]} (2-D) or {SAMPLES[3]} "
           "(3-D) fixed voxels (liegeo's defaults; a fixed mask for SimpleITK), "
           f"start simplex {STEP} rad and {STEP}·L mm per parameter, stopping diameter "
           f"{XTOL_MM} mm-equivalent (SimpleITK and scipy: the same tolerance in units "
           f"of a step, function tolerance {FTOL:g}). SimpleITK and liegeo use both cores, "
           "scipy one. Ratio = liegeo geometric time / contender time. rigid+SL rows: "
           "`register(..., \"rigid+SL\")` defaults (levels (2, 1), 3 rounds, "
           f"{SAMPLES[2]} voxels in 2-D) or with the voxel subset named.", ""]
    base = {r["case"]: r["seconds"] for r in reg_rows if r["contender"] == "liegeo geometric"}
    rows = [[r["case"], r["contender"], r["n"], f"{r['seconds']:.2f}", f"{r['nfev']:.0f}",
             f"{r['error_mm']:.4f} ({r['error_max_mm']:.4f})",
             f"{r['rss_peak_mb']:.0f} ({r['rss_before_mb']:.0f})",
             H.ratio(base[r["case"]], r["seconds"]) if r["case"] in base else ""]
            for r in reg_rows]
    return out + H.table(["case", "contender", "runs", "s", "evaluations", "error mm (max)",
                          "peak MB (before)", "ratio"], rows)


def _profile_section(prof_rows: list[dict]) -> list[str]:
    out = ["", "### 4. Where liegeo's evaluation spends its time", "",
           "Wall ms (median and minimum over the repeats) of each stage of "
           "`MutualInformation.__call__` at the true pose, then of alternatives (same "
           "points). `map_coordinates` releases the GIL (a Python thread keeps running "
           "during a call), so two threads can halve the interpolation when the second "
           "core is free: the minimum shows that case, the median this shared machine's "
           "usual one. The stages are of the readable numpy path (`fast=False`); the "
           "fused row is liegeo's compiled kernel (`liegeo.fused_mi`, the default from "
           "2^12 samples on).", ""]
    for p in prof_rows:
        rows = [[k, f"{v[0]:.2f}", f"{v[1]:.2f}"] for k, v in p["stages"].items()]
        rows += [[f"*alternative:* {k}", f"{v[0]:.2f}", f"{v[1]:.2f}"]
                 for k, v in p["variants"].items()]
        out += [f"**{p['case']}, order {p['order']}, {p['voxels']} voxels**", ""]
        out += H.table(["stage", "median ms", "min ms"], rows) + [""]
    return out


def _targets(mi_rows: list[dict], reg_rows: list[dict]) -> list[str]:
    lines = ["", "### Targets: against SimpleITK", ""]
    for row in mi_rows:
        r = row["results"]
        if row["case"] in ("crop", "mni2mm") and "SimpleITK" in r:
            ratio = r["liegeo"]["wall"] / r["SimpleITK"]["wall"]
            lines.append(f"- One 3-D MI evaluation ≤ 0.5× SimpleITK ({row['case']}, order "
                         f"{row['order']}, {row['voxels']} voxels): {ratio:.2f}× — "
                         f"{H.verdict(ratio <= 0.5)}.")
    by = {(r["case"], r["contender"]): r for r in reg_rows}
    for case in ("crop", "mni2mm"):
        lg, sk = by.get((case, "liegeo geometric")), by.get((case, "SimpleITK Amoeba"))
        if lg and sk:
            ratio = lg["seconds"] / sk["seconds"]
            ok = ratio <= 0.5 and lg["error_mm"] <= sk["error_mm"]
            lines.append(f"- Whole 3-D rigid registration ≤ 0.5× SimpleITK Amoeba at equal or "
                         f"better accuracy ({case}): {ratio:.2f}×, error {lg['error_mm']:.4f} "
                         f"vs {sk['error_mm']:.4f} mm — {H.verdict(ok)}.")
    for (case, contender), r in by.items():
        if case == "ct256_sl":
            lines.append(f"- 2-D rigid+SL on 256² under 1 s ({contender[16:]}): "
                         f"{r['seconds']:.2f} s, error {r['error_mm']:.4f} mm — "
                         f"{H.verdict(r['seconds'] < 1)}.")
    return lines


# ==================================================================== main
def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--quick", action="store_true",
                        help="2 repeats; order 3 only; no MNI 2 mm volume; 2-D registrations only")
    parser.add_argument("--repeats", type=int, default=None, help="runs per figure (default 5)")
    parser.add_argument("--no-peers", action="store_true",
                        help="liegeo and scipy only (no SimpleITK/dipy)")
    parser.add_argument("--parts", default="1234", help="which parts to run, e.g. 23")
    parser.add_argument("--out", default=None,
                        help="Markdown file whose section is replaced (default "
                             "docs/PERFORMANCE.md; 'none' to skip)")
    parser.add_argument("--worker", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.worker:
        _worker(json.loads(args.worker))
        return
    t_start, load_start = time.perf_counter(), H.load()
    repeats = args.repeats or (2 if args.quick else 5)
    peers = not args.no_peers and peers_available()
    if not args.no_peers and not peers:
        print("SimpleITK/dipy not installed (pip install -e '.[bench]'): liegeo and scipy only")
    names_3d = ["crop"] if args.quick else ["crop", "mni2mm"]
    orders = (3,) if args.quick else (1, 3)
    cases = {n: build_case(n) for n in ["ct256", "ct256_sl", *names_3d]}

    mi_rows, reg_rows, prof_rows = [], [], []
    if "1" in args.parts:
        mi_rows = part1_mi([cases[n] for n in ["ct256", *names_3d]], orders, repeats, peers)
    if "2" in args.parts or "3" in args.parts:
        plan = []
        if "2" in args.parts:
            rigid = ["liegeo geometric", "liegeo local", "scipy Nelder-Mead"]
            rigid += ["SimpleITK Amoeba"] if peers else []
            # Whole registrations on the paper's volume only (a SimpleITK run takes a minute).
            reg_3d = [] if args.quick else ["crop"]
            plan += [(n, c) for n in ["ct256", *reg_3d] for c in rigid]
            if peers:
                plan += [(n, "SimpleITK Amoeba, own RANDOM points") for n in ["ct256", *reg_3d]]
            plan += [(n, c) for n in reg_3d
                     for c in ("liegeo geometric, default pyramid", "liegeo geometric, order 1")]
        if "3" in args.parts:
            plan += [("ct256_sl", f"liegeo rigid+SL {m}{extra}") for m in ("geometric", "local")
                     for extra in ("", f", sampling {SAMPLES_2D_FAST}")]
        with tempfile.TemporaryDirectory() as tmp:
            paths = {n: save_case(c, Path(tmp)) for n, c in cases.items()}
            reg_rows = registrations(paths, plan, repeats)
    if "4" in args.parts:
        for name, order, sampling in [("ct256", 1, None), ("ct256", 3, None), ("crop", 1, None),
                                      ("crop", 3, None), ("crop", 3, SAMPLES[3])]:
            if args.quick and (order, sampling) == (1, None):
                continue
            prof_rows.append(profile(cases[name], order, sampling, repeats))
            print("[profile]", json.dumps(prof_rows[-1]), flush=True)
    command = H.command("bench_registration.py", argv if argv is not None else sys.argv[1:],
                        quote=False, pythonpath=True)
    text = report(command, H.machine(), (load_start, H.load()), list(cases.values()), mi_rows,
                  reg_rows, prof_rows, time.perf_counter() - t_start)
    print(text)
    out = args.out or str(ROOT / "docs" / "PERFORMANCE.md")
    if out != "none":       # only this script's section; the rest of the file is kept
        H.write_section(Path(out), text, BEGIN, END)
        print(f"wrote {out}")


if __name__ == "__main__":
    main()
