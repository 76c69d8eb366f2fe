"""Mutual-information image registration by Nelder–Mead on a Lie group (paper §IV, eq. 48).

:func:`register` finds the fixed→moving transform ``T`` maximising
``I(fixed, moving∘T)`` (conventions: :mod:`liegeo.warp`). It minimises
``−MI`` with :func:`liegeo.nelder_mead` — geometrically on the group
(``method="geometric"``) or, as the paper's baseline, the classical algorithm
on the group's chart (``method="local"``: Euler angles / angle + translation,
Iwasawa coordinates) — with the same start, steps and tolerances.

Units of the search
-------------------
Rotations are in radians, stretch and shear are dimensionless, and the
search measures translations in units of ``L``, the RMS distance of the fixed
image's voxels from its centre (mm). Then a unit of every coordinate moves a
typical voxel by about ``L`` mm, one ``xtol`` and one step size serve all
coordinates, and the chart's Euclidean metric and the group's metric (10)
(with ``length_scale = 1`` in these units) weigh rotation and translation
alike, so the two methods are compared fairly. :attr:`RegistrationResult.transform`
and :attr:`~RegistrationResult.matrix` are in millimetres; the Nelder–Mead
``history`` is in search units (:meth:`RegistrationResult.to_mm` converts).
"""

from __future__ import annotations

import functools
import json
import math
import os
import pathlib
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from liegeo.groups.base import LieGroup

if TYPE_CHECKING:
    from matplotlib.axes import Axes
from liegeo.history import IterationRecord
from liegeo.image import Image, as_image
from liegeo.mutual_information import MutualInformation
from liegeo.nelder_mead import NelderMeadResult, nelder_mead
from liegeo.warp import to_matrix

#: Group names :func:`register` accepts, with the image dimension each needs.
GROUPS = {"SE2": 2, "SL2": 2, "SE3": 3, "SL3": 3, "rigid+SL": None}

#: Default start-simplex step per coordinate (search units: 0.08 rad ≈ 4.6°,
#: 0.08·L of translation, 8 % stretch or shear) — about the size of the
#: offsets the paper starts from.
DEFAULT_STEP = 0.08

#: Default stopping diameter in mm-equivalent (``xtol = XTOL_MM / L``): well
#: below the 0.1 mm accuracy asked of the CT registration.
XTOL_MM = 0.005

#: Fixed voxels sampled per level by default (all of them if fewer): the MI
#: of 2¹⁴ / 2¹⁵ voxels already locates the CT slice / the MRI volume to
#: ~0.01–0.03 mm, at half (2-D) to a thirtieth (3-D) of the cost of all voxels.
DEFAULT_SAMPLES = {2: 2 ** 14, 3: 2 ** 15}

#: Coarse levels only need to hand the next level a start within a fraction of
#: a voxel: they stop at this many (coarse) voxels.
COARSE_XTOL_VOXELS = 0.05

#: Steps of the refinement passes of a pipeline, relative to the first pass.
REFINE_STEP = 0.25


def _make_group(name: str) -> LieGroup:
    from liegeo.groups.rigid import SE2, SE3
    from liegeo.groups.special_linear import SL2, SL3

    return {"SE2": SE2, "SE3": SE3, "SL2": SL2, "SL3": SL3}[name]()


def _stages(group: str | LieGroup, ndim: int) -> list[str]:
    """The list of group names to run in order, checked against the image dimension."""
    name = group if isinstance(group, str) else type(group).__name__
    if name not in GROUPS:
        raise ValueError(f"unknown registration group {group!r}; choose one of {list(GROUPS)}")
    if not isinstance(group, str) and getattr(group, "length_scale", 1.0) != 1.0:
        raise ValueError("pass the group by name: register() sets its own length scale "
                         "(see 'Units of the search')")
    if name == "rigid+SL":
        return [f"SE{ndim}", f"SL{ndim}"]
    if GROUPS[name] != ndim:
        raise ValueError(f"group {name} acts on {GROUPS[name]}-D images but the images are "
                         f"{ndim}-D; use {name[:2]}{ndim} (or 'rigid+SL')")
    return [name]


def rms_radius(image: Image) -> float:
    """RMS distance (mm) of the voxel centres from the image centre: the search's length unit.

    Parameters
    ----------
    image : Image
        2-D or 3-D, spacing in mm.

    Returns
    -------
    float
        ``sqrt(Σ_axes (n² − 1)/12 · s²)`` in mm (the RMS of a uniform grid of ``n``
        points ``s`` apart, summed over the axes).
    """
    var = [((n * n - 1) / 12.0) * s * s for n, s in zip(image.shape, image.spacing, strict=True)]
    return float(math.sqrt(sum(var)))


def _scale(d: int, L: float) -> NDArray:
    s = np.full(d + 1, L)
    s[d] = 1.0
    return np.diag(s)


def downsample(image: Image, factor: int) -> Image:
    """Gaussian-smoothed image on a grid ``factor`` times coarser, with the same centre.

    The coarse voxel centres are fine voxel centres (every ``factor``-th one,
    counted from the centre), so physical coordinates are unchanged; the
    smoothing (σ = factor/2 voxels) avoids aliasing. A coarse voxel is valid
    when its nearest fine voxel is.

    Parameters
    ----------
    image : Image
        Shape ``(n0, n1[, n2])``, spacing ``s`` in mm.
    factor : int
        Downsampling factor ≥ 1 (1 returns ``image`` itself).

    Returns
    -------
    Image
        Shape ``((n − 1) // factor + 1)`` per axis, spacing ``factor · s`` mm.
    """
    from scipy.ndimage import gaussian_filter, map_coordinates

    if factor == 1:
        return image
    shape = [(n - 1) // factor + 1 for n in image.shape]
    starts = [((n - 1) - (m - 1) * factor) / 2 for n, m in zip(image.shape, shape, strict=True)]
    smooth = gaussian_filter(image.array, sigma=factor / 2, mode="nearest")
    # starts are whole or half voxels; linear interpolation at half voxels
    # averages the two neighbours, which the smoothing has made nearly equal
    grids = np.meshgrid(*[s + factor * np.arange(m) for s, m in zip(starts, shape, strict=True)],
                        indexing="ij")
    coarse = map_coordinates(smooth, grids, order=1, mode="nearest")
    valid = None
    if image.valid is not None:
        valid = image.valid[tuple(np.rint(g).astype(np.intp) for g in grids)]
    return Image(coarse, tuple(s * factor for s in image.spacing),
                 f"{image.name} /{factor}", valid=valid)


@dataclass
class RegistrationResult:
    """Outcome of :func:`register`.

    Attributes
    ----------
    matrix : ndarray, shape ``(d+1, d+1)``
        The whole fixed→moving map (mm): ``moving(matrix · x) ≈ fixed(x)``.
    transform : list of ndarray
        The group element of each stage, in mm (one for "SE2" etc., rigid then
        SL for "rigid+SL"); ``matrix`` is their product in that order.
    groups : list of str
        Group name of each stage.
    mi : ndarray, shape ``(nit,)``
        MI (nats) of the best vertex after every iteration, all stages and
        levels in order (coarse levels use smoothed images, so their values
        are not comparable with the finest level's).
    nit, nfev : int
        Iterations and MI evaluations, all runs together.
    history : list of IterationRecord
        The Nelder–Mead records of all runs in order (search units).
    runs : list of dict
        One per (stage, level): ``group``, ``factor`` (downsampling),
        ``result`` (:class:`~liegeo.NelderMeadResult`), ``n_samples``, ``seconds``.
    seconds : float
        Wall-clock time of the whole registration.
    method : str
    length_scale : float
        L in mm (see 'Units of the search').
    """

    matrix: NDArray
    transform: list[NDArray]
    groups: list[str]
    mi: NDArray
    nit: int
    nfev: int
    history: list[IterationRecord]
    runs: list[dict] = field(repr=False)
    seconds: float
    method: str
    length_scale: float

    def to_mm(self, element: ArrayLike) -> NDArray:
        """Homogeneous matrix (mm) of a stage's group element in search units (e.g. from
        ``history``): an SE(d) element ``(d+1, d+1)`` has its translation scaled by L, an
        SL(d) element ``(d, d)`` is embedded."""
        e = np.asarray(element, dtype=float)
        d = len(self.matrix) - 1
        if e.shape == (d, d):
            m = np.eye(d + 1)
            m[:d, :d] = e
            return m
        if e.shape != (d + 1, d + 1):
            raise ValueError(f"expected an element of shape ({d}, {d}) or ({d + 1}, {d + 1}), "
                             f"got {e.shape}")
        s = _scale(d, self.length_scale)
        return s @ e @ np.linalg.inv(s)

    def plot(self, ax: Axes | None = None) -> Axes:
        """MI (nats, left axis) and simplex diameter (search units, right axis, log scale)
        per iteration; dashed vertical lines separate the Nelder–Mead runs.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Where to draw (a twin axis is added for the diameter); default a new figure.

        Returns
        -------
        matplotlib Axes
            The axes of the MI curve.
        """
        import matplotlib.pyplot as plt

        from liegeo.viz.style import OKABE_ITO

        mi_color, diameter_color = OKABE_ITO["blue"], OKABE_ITO["vermillion"]
        if ax is None:
            # constrained layout keeps the x label and the twin axis's label in the figure
            _, ax = plt.subplots(figsize=(6, 3.5), layout="constrained")
        it = np.arange(len(self.mi))
        ax.plot(it, self.mi, color=mi_color, label="MI of the best vertex")
        ax.set_xlabel("iteration")
        ax.set_ylabel("mutual information (nats)", color=mi_color)
        twin = ax.twinx()
        twin.semilogy(it, [max(r.diameter, 1e-12) for r in self.history], color=diameter_color,
                      label="simplex diameter")
        twin.set_ylabel("simplex diameter (search units)", color=diameter_color)
        k = 0
        for run in self.runs[:-1]:
            k += run["result"].nit
            ax.axvline(k - 0.5, color="0.6", lw=0.8, ls="--")
        ax.set_title(f"{'+'.join(self.groups)} ({self.method}): {self.nit} iterations, "
                     f"{self.nfev} evaluations")
        return ax

    def save(self, path: str | os.PathLike) -> None:
        """Write ``path`` (.npz, no pickle) and one ``<path>.run<k>.npz`` per Nelder–Mead run.

        ``path`` must end in ``.npz`` (so that :meth:`load` finds the same file).
        """
        path = pathlib.Path(path)
        if path.suffix != ".npz":
            raise ValueError(f"save to a .npz path, got {str(path)!r}")
        meta = {"kind": "RegistrationResult", "groups": self.groups, "nit": self.nit,
                "nfev": self.nfev, "seconds": self.seconds, "method": self.method,
                "length_scale": self.length_scale,
                "runs": [{k: v for k, v in r.items() if k != "result"} for r in self.runs]}
        arrays = {"matrix": self.matrix, "mi": self.mi,
                  **{f"transform{k}": t for k, t in enumerate(self.transform)}}
        np.savez(path, meta=np.array(json.dumps(meta)), **arrays)
        for k, run in enumerate(self.runs):
            run["result"].save(_run_path(path, k))

    @classmethod
    def load(cls, path: str | os.PathLike) -> RegistrationResult:
        """Read a result written by :meth:`save`."""
        path = pathlib.Path(path)
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["meta"]))
            if meta.get("kind") != "RegistrationResult":
                raise ValueError(f"{str(path)!r} does not hold a RegistrationResult")
            matrix, mi = z["matrix"], z["mi"]
            transform = [z[f"transform{k}"] for k in range(len(meta["groups"]))]
        runs = []
        for k, run in enumerate(meta["runs"]):
            runs.append({**run, "result": NelderMeadResult.load(_run_path(path, k))})
        history = [rec for run in runs for rec in run["result"].history]
        return cls(matrix=matrix, transform=transform, groups=meta["groups"], mi=mi,
                   nit=meta["nit"], nfev=meta["nfev"], history=history, runs=runs,
                   seconds=meta["seconds"], method=meta["method"],
                   length_scale=meta["length_scale"])

    def to_world(self, fixed: Image, moving: Image) -> NDArray:
        """:attr:`matrix` as a map of fixed world points to moving world points (mm; LPS
        for volumes), ``fixed``/``moving`` the images registered: see
        :func:`liegeo.world.world_transform`."""
        from liegeo.world import world_transform

        return world_transform(self.matrix, fixed, moving)

    def save_itk(self, path: str | os.PathLike, fixed: Image, moving: Image) -> pathlib.Path:
        """Write :meth:`to_world` as an ITK ``.tfm`` file (SimpleITK, 3D Slicer): see
        :func:`liegeo.world.write_itk_transform`."""
        from liegeo.world import write_itk_transform

        return write_itk_transform(path, self.to_world(fixed, moving))


def _run_path(path: pathlib.Path, k: int) -> pathlib.Path:
    return path.with_name(f"{path.stem}.run{k}.npz")


def register(fixed: Image | ArrayLike, moving: Image | ArrayLike, group: str | LieGroup, *,
             method: str = "geometric", spacing: float | Sequence[float] | None = None,
             bins: int = 32, order: int = 3, levels: Sequence[int] | None = None,
             sampling: float | int | None = None, init: ArrayLike | None = None,
             steps: float | ArrayLike | None = None, seed: int = 0, progress: bool = True,
             xtol_mm: float = XTOL_MM, maxiter: int | None = None, rounds: int = 3,
             mask: ArrayLike | None = None) -> RegistrationResult:
    """Register ``moving`` to ``fixed`` by maximising mutual information (eq. 48).

    Parameters
    ----------
    fixed, moving : Image or array_like
        Images of the same dimension (2-D or 3-D); plain arrays take ``spacing``.
    group : {"SE2", "SE3", "SL2", "SL3", "rigid+SL"}
        The transforms searched. ``"rigid+SL"`` is the paper's pipeline: SE(n)
        first, then SL(n) from the identity on the rigidly aligned image — the
        total map is ``rigid @ A``, evaluated without resampling twice.
    method : {"geometric", "local"}
        Nelder–Mead on the group, or the classical algorithm on its chart
        (``euler-zyx`` / ``angle`` + translation, ``iwasawa``): the paper's baseline.
    spacing : float or sequence, optional
        Voxel size (mm) of plain-array images.
    bins : int
        Histogram bins per image.
    order : {1, 3}
        Interpolation of the moving image (3: cubic B-spline, as the paper's kernel).
    levels : sequence of int, optional
        Downsampling factors, coarse to fine, each level starting from the
        previous level's answer with steps scaled by ``factor / levels[0]``.
        Default ``(2, 1)``. Coarse levels interpolate linearly and stop at
        :data:`COARSE_XTOL_VOXELS` of their voxel size.
    sampling : float or int, optional
        Fixed-voxel subset per level (fraction or count, see
        :class:`~liegeo.mutual_information.MutualInformation`); default
        :data:`DEFAULT_SAMPLES` (2¹⁴ in 2-D, 2¹⁵ in 3-D). ``1.0`` uses every voxel.
    init : array_like, shape ``(d+1, d+1)``, optional
        Start transform (mm) of the first stage; default the identity. For a
        rigid stage it must be a rigid motion, for SL(n) an SL(n) matrix.
    steps : float or array of shape ``(dim,)``, optional
        Start-simplex steps in search units (default :data:`DEFAULT_STEP`).
    seed : int
        Seed of the voxel subsets.
    progress : bool
        Show a tqdm bar (notebook-aware) with iteration, MI and diameter.
    xtol_mm : float
        Stop the finest level's runs when the simplex diameter is below
        ``xtol_mm / L``.
    maxiter : int, optional
        Iteration cap per run (default: the optimiser's ``200·dim``).
    rounds : int
        Passes over the stages of ``"rigid+SL"``: after the first (coarse to
        fine), each further pass re-runs every stage at the finest level with
        steps × :data:`REFINE_STEP`, the other stage held fixed. The SL stage
        has no translation, so with one pass (the paper's) the rigid stage's
        translation error — about 1.5 mm on the CT slice with a 5 % stretch —
        stays; three passes bring it below 0.02 mm. Ignored for one group.
    mask : array_like of bool, optional
        Fixed-image voxels used for MI (finest level; coarse levels use its
        nearest-voxel subsampling).

    Returns
    -------
    RegistrationResult

    Notes
    -----
    A trial transform under which no sampled voxel lands inside the moving
    image has no MI: it costs ``+inf`` and the search goes on.

    Raises
    ------
    ValueError
        Unknown group or method, group and image dimension disagree, images of
        different dimension, a constant image, a bad ``order``, ``levels``,
        ``rounds``, ``sampling``, ``bins``, ``steps`` or ``mask``.
    NotInGroupError
        ``init`` is not an element of the first stage's group (or has NaN/inf).
    """
    fixed = as_image(fixed, spacing, "fixed")
    moving = as_image(moving, spacing, "moving")
    if fixed.ndim != moving.ndim:
        raise ValueError(f"fixed image {fixed.name!r} is {fixed.ndim}-D but moving image "
                         f"{moving.name!r} is {moving.ndim}-D")
    if method not in ("geometric", "local"):
        raise ValueError(f"method must be 'geometric' or 'local', got {method!r}")
    if order not in (1, 3):                     # coarse levels use 1: check before any work
        raise ValueError(f"order must be 1 (linear) or 3 (cubic B-spline), got {order!r}")
    d = fixed.ndim
    stage_names = _stages(group, d)
    fixed.intensity_range()                     # refuse constant images before any work
    moving.intensity_range()
    levels = (2, 1) if levels is None else tuple(int(f) for f in levels)
    if not levels or min(levels) < 1:
        raise ValueError(f"levels must be positive downsampling factors, got {levels!r}")
    if sampling is None:
        sampling = DEFAULT_SAMPLES[d]
    L = rms_radius(fixed)
    S, S_inv = _scale(d, L), _scale(d, 1.0 / L)
    if int(rounds) != rounds or rounds < 1:
        raise ValueError(f"rounds must be a positive integer, got {rounds!r}")

    start = time.perf_counter()
    groups = [_make_group(name) for name in stage_names]
    x = [g.identity() for g in groups]                       # search units
    if init is not None:
        x[0] = _to_search_units(groups[0], np.asarray(init, dtype=float), S_inv, S, d)
    # The plan: every stage coarse to fine; then, for a pipeline, `rounds - 1`
    # more passes over the stages at the finest level with smaller steps, each
    # stage with the others held fixed (the SL stage cannot move the rigid
    # stage's translation, so one pass leaves its error in place).
    h0 = DEFAULT_STEP if steps is None else np.asarray(steps, dtype=float)
    plan = [(k, f, h0 * f / levels[0]) for k in range(len(groups)) for f in levels]
    if len(groups) > 1:
        plan += [(k, levels[-1], h0 * REFINE_STEP) for _ in range(rounds - 1)
                 for k in range(len(groups))]
    runs = []
    evaluators: dict[int, MutualInformation] = {}
    bar = _progress_bar(progress, f"{'+'.join(stage_names)} {method}")
    try:
        for k, factor, h in plan:
            if factor not in evaluators:
                f_img, m_img = downsample(fixed, factor), downsample(moving, factor)
                evaluators[factor] = MutualInformation(
                    f_img, m_img, bins=bins, order=order if factor == levels[-1] else 1,
                    sampling=sampling,
                    mask=_downsample_mask(mask, fixed, factor), seed=seed + factor)
            mi = evaluators[factor]
            mats = [to_matrix(g, _from_search_units(g, e, S, S_inv)) for g, e in zip(groups, x,
                                                                                    strict=True)]
            left = functools.reduce(np.matmul, mats[:k], np.eye(d + 1))
            right = functools.reduce(np.matmul, mats[k + 1:], np.eye(d + 1))
            g = groups[k]
            t0 = time.perf_counter()
            res = nelder_mead(_cost(mi, g, left, right, S, S_inv), x[k], g, h,
                              chart=g.charts[0] if method == "local" else None,
                              xtol=_xtol(xtol_mm, factor, levels, mi) / L, maxiter=maxiter,
                              callback=_bar_callback(bar, stage_names[k], factor))
            runs.append({"group": stage_names[k], "factor": factor, "result": res,
                         "n_samples": mi.n_samples, "seconds": time.perf_counter() - t0})
            x[k] = res.x
    finally:
        if bar is not None:
            bar.close()
    transforms = [_from_search_units(g, e, S, S_inv) for g, e in zip(groups, x, strict=True)]
    matrix = to_matrix(list(zip(groups, transforms, strict=True)))
    history = [rec for run in runs for rec in run["result"].history]
    return RegistrationResult(
        matrix=matrix, transform=transforms, groups=stage_names,
        mi=np.array([-rec.fvals[0] for rec in history]), nit=len(history),
        nfev=sum(run["result"].nfev for run in runs), history=history, runs=runs,
        seconds=time.perf_counter() - start, method=method, length_scale=L)


def _xtol(xtol_mm: float, factor: int, levels: tuple[int, ...],
          mi: MutualInformation) -> float:
    """Stopping diameter (mm) of a level: ``xtol_mm`` at the finest, else a fraction of a voxel."""
    if factor == levels[-1]:
        return xtol_mm
    return max(xtol_mm, COARSE_XTOL_VOXELS * min(mi.fixed.spacing))


def _cost(mi: MutualInformation, g: LieGroup, left: NDArray, right: NDArray, S: NDArray,
          S_inv: NDArray):
    """``x ↦ −MI(left · T(x) · right)``, ``T(x)`` the element ``x`` (search units) in mm."""
    homogeneous = type(g).__name__.startswith("SE")
    d = len(left) - 1

    def cost(x: NDArray) -> float:
        if homogeneous:
            m = S @ x @ S_inv
        else:
            m = np.eye(d + 1)
            m[:d, :d] = x
        value = mi(left @ m @ right)
        return math.inf if math.isnan(value) else -value

    return cost


def _to_search_units(g: LieGroup, init: NDArray, S_inv: NDArray, S: NDArray, d: int) -> NDArray:
    if type(g).__name__.startswith("SE"):
        if init.shape != (d + 1, d + 1):
            raise ValueError(f"init must be a homogeneous {d + 1}×{d + 1} matrix, "
                             f"got shape {init.shape}")
        return g.check(S_inv @ init @ S)
    if init.shape == (d + 1, d + 1):
        if not np.allclose(init[:d, d], 0) or not np.allclose(init[d, :d], 0):
            raise ValueError("init for an SL(n) registration must have no translation")
        init = init[:d, :d]
    return g.check(init)


def _from_search_units(g: LieGroup, x: NDArray, S: NDArray, S_inv: NDArray) -> NDArray:
    return S @ x @ S_inv if type(g).__name__.startswith("SE") else np.array(x)


def _downsample_mask(mask: ArrayLike | None, fixed: Image, factor: int) -> NDArray | None:
    if mask is None:
        return None
    mask = np.asarray(mask, dtype=bool)
    if mask.shape != fixed.shape:
        raise ValueError(f"mask has shape {mask.shape}, fixed image {fixed.shape}")
    if factor == 1:
        return mask
    coarse = downsample(Image(mask.astype(np.float32), fixed.spacing), factor)
    return coarse.array > 0.5


def _progress_bar(progress: bool, desc: str):
    if not progress:
        return None
    from tqdm.auto import tqdm

    return tqdm(desc=desc, unit="it", leave=True)


def _bar_callback(bar, name: str, factor: int):
    if bar is None:
        return None

    def callback(record: IterationRecord) -> None:
        bar.update(1)
        bar.set_postfix_str(f"{name} /{factor} it {record.iteration} MI {-record.fvals[0]:.4f} "
                            f"diam {record.diameter:.2e}", refresh=False)

    return callback
