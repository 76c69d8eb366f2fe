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
import itertools
import json
import math
import os
import pathlib
import sys
import time
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from liegeo._notebook_env import redraws_in_place
from liegeo.errors import BlindObjectiveWarning, WrongOptimumWarning
from liegeo.groups import GROUPS, by_name
from liegeo.groups.base import LieGroup
from liegeo.history import IterationRecord
from liegeo.image import Image, as_image
from liegeo.mutual_information import MutualInformation, check_histogram
from liegeo.nelder_mead import NelderMeadResult, nelder_mead
from liegeo.parallel import in_parallel
from liegeo.sampling import DEFAULT_FINEST_SAMPLES, check_finest_samples, finest_mask
from liegeo.validation import (
    check_bins,
    check_levels,
    check_mask,
    check_order,
    check_same_ndim,
    check_sampling,
)

if TYPE_CHECKING:
    from matplotlib.axes import Axes

#: Pipelines :func:`register` runs by name: the group names of their stages,
#: in order, per image dimension (any single group of :data:`liegeo.groups.GROUPS`
#: whose ``space_dim`` is the image dimension is accepted too).
PIPELINES = {"rigid+SL": {2: ("SE2", "SL2"), 3: ("SE3", "SL3")}}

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
#: 3-D: 3·2¹³ since the finest level draws from the foreground's steeper half
#: (:mod:`liegeo.sampling`); mean error over subset seeds 0–9 at 2¹⁵ / 3·2¹³ / 2¹⁴:
#: T1/tissue crop 0.0147 / 0.0160 / 0.0188 mm (largest 0.020 / 0.021 / 0.027), MNI 2 mm
#: volume 0.0031 / 0.0040 / 0.0043, MNI crop 0.0028 / 0.0030 / 0.0032 — 3·2¹³ still
#: better than 2¹⁵ over the whole foreground (0.0259, 0.0049, 0.0048), at 2–23 % less
#: time a registration than 2¹⁵ (9 alternated runs; docs/PERFORMANCE.md §6b).
DEFAULT_SAMPLES = {2: 2 ** 14, 3: 3 * 2 ** 13}

#: Coarse levels only need to hand the next level a start within a fraction of
#: a voxel: they stop at this many (coarse) voxels. 0.5 instead of 0.05, with
#: :data:`FINE_STEP` and the Parzen MI (issue 12): 30–35 % fewer evaluations in
#: all on the five cases of benchmarks/bench_peers.py (e.g. MNI crop 436 → 290,
#: mean of 4 subset seeds), the final error not worse (docs/PERFORMANCE.md §6b).
COARSE_XTOL_VOXELS = 0.5

#: The finest level, when it follows a coarser one, starts its simplex at this
#: fraction of the level-scaled step (:func:`make_plan`): it only refines the
#: coarse answer. With the Parzen MI (smooth in the pose) 0.25 and
#: :data:`COARSE_XTOL_VOXELS` 0.5 cut the evaluations by 30–35 % at the same
#: mean error over 4 seeds; with plain bins the same settings kept the
#: staircase's errors (2 mm volume 0.029 mm, docs/PERFORMANCE.md §6b).
FINE_STEP = 0.25

#: Fixed voxels sampled on the coarse levels when ``sampling`` is not given:
#: their answer is only the next level's start. 3-D: 2¹³ instead of 2¹⁵ cut
#: the whole registration of the MNI crop and the T1/tissue crop by a fifth to
#: a third, the final error unchanged within its run-to-run spread (0.01–0.05
#: mm); 2¹² instead of 2¹³ (with the Parzen MI, 4 subset seeds): MNI crop
#: 0.72 → 0.65 s, error 0.0121 → 0.0115 mm; 2 mm volume 0.58 → 0.56 s, 0.0145 mm
#: both; T1/tissue crop 0.0361 mm both, 318 → 297 evaluations. But 2¹² left the
#: coarse level 16–23° off on 3 of 6 subset seeds of a turned off-centre crop
#: (tests/test_initialise.py), which only a finest level of broad basin climbed
#: out of; 2¹³: at most 7.5° off, and the finest level's edge samples
#: (:mod:`liegeo.sampling`) recover all 6, at ~3–5 % more time. 2-D: unchanged
#: (2¹³ made the CT slice's error 0.012 instead of 0.007 mm).
COARSE_SAMPLES = {2: 2 ** 14, 3: 2 ** 13}

#: Steps of the refinement passes of a pipeline, relative to the first pass.
REFINE_STEP = 0.25

#: Starts of the first stage when ``init`` is not given and that stage's group
#: has a translation part (:func:`liegeo.initialise.initial_transform`): the
#: first level runs from each, the run of highest MI is kept. The moments' start
#: carries the capture range: from the identity alone 26 of 36 random starts of
#: 10–90° were recovered on the MNI volume, with the moments' start 36/36
#: (benchmarks/bench_peers.py). The coarse translation grid ("shift", which holds
#: the identity as its centre point) covers other fields of view, where the centres
#: of mass mislead: on the off-centre crops of benchmarks/bench_initialise.py
#: ("identity", "moments") recovered 17/24 in 2-D and 5/6 in 3-D, ("shift",
#: "moments") 24/24 and 6/6, for ~10 ms (2-D slices) to ~50 ms (3-D crop) more a
#: registration (the grid's 81 or 125 points on 4× coarser images; the wrong-optimum
#: check reuses those images). Groups with no translation start at the identity.
DEFAULT_INIT = ("shift", "moments")

#: Histogram bins per image when :func:`register` is not given ``bins``: the coarse
#: levels' (their answer is only the next level's start; 2¹³ voxels in 3-D fill
#: 32² cells) and the finest level's, per image dimension. Mean error (mm) over
#: subset seeds 0–5 with the finest level sampling the foreground
#: (``finest_samples="foreground"``), finest bins in 3-D 32 / 64 / 96 / 128: MNI 2 mm volume
#: 0.0081 / 0.0053 / 0.0046 / 0.0048, MNI crop 0.0105 / 0.0053 / 0.0043 / 0.0037,
#: T1/tissue crop 0.0333 / 0.0255 / 0.0233 / 0.0218, the same evaluations, each a few
#: % dearer. The window, 4 bins wide, is narrower in intensity and the MI's peak in
#: the pose sharper; so is its basin: from a coarse level left 23° off (a turned
#: off-centre crop, tests/test_initialise.py) 32–96 bins climbed to the truth and 128
#: stayed there, hence 96. 2-D keeps 32: at 128 bins the CT slice gained (0.0041 →
#: 0.0020 mm, seeds 0–3) but the BrainWeb T1/PD pair lost (0.031 → 0.084; 64 bins:
#: 0.052), its 2¹⁴ samples of two contrasts too few for the finer cells. Robustness
#: measured: docs/PERFORMANCE.md §6b.
COARSE_BINS = 32
FINEST_BINS = {2: 32, 3: 96}

#: Joint-histogram estimator of :func:`register`'s MI by default
#: (:data:`liegeo.mutual_information.HISTOGRAMS`): the cubic B-spline Parzen
#: window. Mean error over 4 subset seeds (with :data:`FINE_STEP` and
#: :data:`COARSE_XTOL_VOXELS`; plain bins and the old stops in brackets): MNI
#: 2 mm volume 0.015 (0.033) mm, BrainWeb T1/PD 0.031 (0.060), CT slice 0.004
#: (0.012), T1/tissue crop 0.036 (0.041), MNI crop 0.012 (0.011), at 30–35 %
#: fewer evaluations (docs/PERFORMANCE.md §6b).
DEFAULT_HISTOGRAM = "parzen"


def _stages(group: str | LieGroup | type[LieGroup], ndim: int) -> list[LieGroup]:
    """The groups to run in order, checked against the image dimension ``ndim``."""
    if isinstance(group, str) and group in PIPELINES:
        return [by_name(name) for name in PIPELINES[group][ndim]]
    try:
        g = by_name(group)
    except (ValueError, TypeError) as err:
        raise ValueError(f"unknown registration group {group!r}; choose a group acting on "
                         f"{ndim}-D images ({', '.join(_image_groups(ndim))}) or a pipeline "
                         f"({', '.join(PIPELINES)})") from err
    if g.space_dim is None:
        raise ValueError(f"{g.name} does not act on images (space_dim is None); choose one of "
                         f"{', '.join(_image_groups(ndim))}")
    if g.space_dim != ndim:
        raise ValueError(f"group {g.name} acts on {g.space_dim}-D images but the images are "
                         f"{ndim}-D; use one of {', '.join(_image_groups(ndim))}")
    if g.name in GROUPS and g != by_name(g.name):
        raise ValueError(f"pass the group by name ({g.name!r}): register() sets its own length "
                         "scale (see 'Units of the search')")
    return [g]


def _image_groups(ndim: int) -> list[str]:
    """Names of the registered groups acting on ``ndim``-D images."""
    return [name for name, cls in GROUPS.items() if cls.space_dim == ndim]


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

    Smoothing and linear resampling are both separable, so they run axis by
    axis, each axis subsampled right after its 1-D Gaussian: the result of
    ``gaussian_filter`` then ``map_coordinates(order=1)`` on the coarse grid,
    up to float32 rounding, 2.2–2.4× faster on the 3-D MRI images (×2 and ×4).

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
    from scipy.ndimage import gaussian_filter1d

    if factor == 1:
        return image
    coarse, valid = image.array, image.valid
    for axis, n in enumerate(image.shape):
        m = (n - 1) // factor + 1
        start = ((n - 1) - (m - 1) * factor) / 2     # a whole or a half voxel
        coarse = _every(gaussian_filter1d(coarse, factor / 2, axis=axis, mode="nearest"),
                        axis, start, factor, m)
        if valid is not None:                        # nearest fine voxel: round half to even
            valid = valid.take(np.rint(start + factor * np.arange(m)).astype(np.intp), axis)
    return Image(coarse, tuple(s * factor for s in image.spacing),
                 f"{image.name} /{factor}", valid=valid)


def _downsample_both(fixed: Image, moving: Image, factor: int) -> list[Image]:
    """``[downsample(fixed, factor), downsample(moving, factor)]``, on two threads."""
    return in_parallel([functools.partial(downsample, image, factor)
                        for image in (fixed, moving)])


def _every(a: NDArray, axis: int, start: float, step: int, count: int) -> NDArray:
    """``a`` linearly interpolated along ``axis`` at ``start + step·k``, ``k < count``;
    ``start`` is whole (a plain take) or half (the mean of the two neighbours)."""
    first = int(start)
    take = a.take(first + step * np.arange(count), axis)
    if start == first:
        return take
    # the smoothing has made the two neighbours nearly equal
    return 0.5 * (take + a.take(first + 1 + step * np.arange(count), axis))


@dataclass
class Step:
    """One entry of a registration plan: run stage ``stage`` at downsampling ``factor``.

    Attributes
    ----------
    stage : int
        Index of the group in the pipeline (0 for a single group).
    factor : int
        Downsampling factor of the images (1: full resolution).
    steps : float or ndarray ``(dim,)``
        Start-simplex steps in search units.
    finest : bool
        Whether this is the finest level (cubic interpolation if asked,
        ``xtol_mm``); coarse levels interpolate linearly and stop at
        :data:`COARSE_XTOL_VOXELS` of their voxel.
    """

    stage: int
    factor: int
    steps: float | NDArray
    finest: bool


def make_plan(n_stages: int, levels: Sequence[int], steps: float | NDArray,
              rounds: int = 1, fine: float = 1.0) -> list[Step]:
    """The runs of a registration, in order: every stage coarse to fine, then refinements.

    Each level starts from the previous level's answer, its steps scaled by
    ``factor / levels[0]``, and by ``fine`` more at the finest level when it
    follows a coarser one (:func:`register` passes :data:`FINE_STEP`). For a
    pipeline (``n_stages > 1``), ``rounds − 1`` more passes run every stage at
    the finest level with steps × :data:`REFINE_STEP`, the other stages held
    fixed: the SL stage cannot move the rigid stage's translation, so the
    paper's single pass leaves its error in place (0.40 mm on the CT slice
    with a 5 % stretch; 0.021 mm after two passes, 0.023 mm after three —
    more passes change little).

    Examples
    --------
    >>> [(s.stage, s.factor) for s in make_plan(2, (2, 1), 0.08, rounds=2)]
    [(0, 2), (0, 1), (1, 2), (1, 1), (0, 1), (1, 1)]
    """
    finest = levels[-1]
    plan = [Step(k, f, steps * f / levels[0] * (fine if f == finest and len(levels) > 1
                                                 else 1.0), f == finest)
            for k in range(n_stages) for f in levels]
    if n_stages > 1:
        plan += [Step(k, finest, steps * REFINE_STEP, True) for _ in range(rounds - 1)
                 for k in range(n_stages)]
    return plan


@dataclass
class Run:
    """One Nelder–Mead run of a registration: one stage at one pyramid level.

    Attributes
    ----------
    group : str
        Name of the stage's group.
    stage : int
        Index of the stage in :attr:`RegistrationResult.groups`.
    factor : int
        Downsampling factor of the level.
    result : NelderMeadResult
        The run (search units).
    n_samples : int
        Fixed voxels the MI was computed from.
    bins : int or None
        Histogram bins per image of that MI (``None``: a file saved before it was recorded).
    seconds : float
        Wall-clock time of the run.
    first : int
        Index in :attr:`RegistrationResult.history` (and ``mi``) of the run's
        first iteration.
    """

    group: str
    stage: int
    factor: int
    result: NelderMeadResult
    n_samples: int
    bins: int | None
    seconds: float
    first: int = 0

    @property
    def nit(self) -> int:
        """Iterations of the run (its records in the history)."""
        return len(self.result.history)

    def meta(self) -> dict:
        """The run without its Nelder–Mead result, as JSON-able values."""
        return {"group": self.group, "stage": self.stage, "factor": self.factor,
                "n_samples": self.n_samples, "bins": self.bins, "seconds": self.seconds,
                "first": self.first}


@dataclass
class RegistrationResult:
    """Outcome of :func:`register`.

    Attributes
    ----------
    matrix : ndarray, shape ``(d+1, d+1)``
        The whole fixed→moving map (mm): ``moving(matrix · x) ≈ fixed(x)``.
    transform : list of ndarray
        The group element of each stage, in mm (one for "SE2" etc., rigid then
        SL for "rigid+SL"); ``matrix`` is the product of their ``matrix()`` in
        that order.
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
    runs : list of Run
        One per (stage, level), in the order run.
    seconds : float
        Wall-clock time of the whole registration.
    method : str
    length_scale : float
        L in mm (see 'Units of the search').
    converged : bool
        Every run converged and the objective was not blind (see :func:`register`).
    message : str
        Why not, when ``converged`` is False (else the last run's message).
    """

    matrix: NDArray
    transform: list[NDArray]
    groups: list[str]
    mi: NDArray
    nit: int
    nfev: int
    history: list[IterationRecord]
    runs: list[Run] = field(repr=False)
    seconds: float
    method: str
    length_scale: float
    converged: bool = True
    message: str = ""

    def boundaries(self) -> list[int]:
        """Iteration indices (into :attr:`history`) where a new run starts (not the first)."""
        return [run.first for run in self.runs[1:]]

    def stage_group(self, stage: int) -> LieGroup:
        """The group of stage ``stage`` (the one its runs searched)."""
        for run in self.runs:
            if run.stage == stage:
                return run.result.group
        return by_name(self.groups[stage])

    def to_mm(self, element: ArrayLike, stage: int | None = None) -> NDArray:
        """Homogeneous matrix (mm) of a stage's group element in search units (e.g. from
        ``history``): ``S · matrix(element) · S⁻¹`` with ``S = diag(L, …, L, 1)``, so a
        translation is scaled by L and a linear map is only embedded.

        Parameters
        ----------
        element : array_like
            An element of the group of stage ``stage``, in search units.
        stage : int, optional
            Index into :attr:`groups`; default the first stage whose elements
            have the shape of ``element``.
        """
        e = np.asarray(element, dtype=float)
        if stage is None:
            shaped = [k for k in range(len(self.groups)) if self.stage_group(k).shape == e.shape]
            if not shaped:
                raise ValueError(f"element of shape {e.shape} belongs to no stage of "
                                 f"{self.groups}")
            stage = shaped[0]
        d = len(self.matrix) - 1
        return (_scale(d, self.length_scale) @ self.stage_group(stage).matrix(e)
                @ _scale(d, 1.0 / self.length_scale))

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
        for k in self.boundaries():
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
                "length_scale": self.length_scale, "converged": self.converged,
                "message": self.message, "runs": [run.meta() for run in self.runs]}
        arrays = {"matrix": self.matrix, "mi": self.mi,
                  **{f"transform{k}": t for k, t in enumerate(self.transform)}}
        np.savez(path, meta=np.array(json.dumps(meta)), **arrays)
        for k, run in enumerate(self.runs):
            run.result.save(_run_path(path, k))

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
        runs, first = [], 0
        for k, run in enumerate(meta["runs"]):
            stage = run.get("stage", meta["groups"].index(run["group"]))  # older files
            runs.append(Run(run["group"], stage, run["factor"],
                            NelderMeadResult.load(_run_path(path, k)), run["n_samples"],
                            run.get("bins"), run["seconds"], first))    # bins: older files
            first += runs[-1].nit
        history = [rec for run in runs for rec in run.result.history]
        return cls(matrix=matrix, transform=transform, groups=meta["groups"], mi=mi,
                   nit=meta["nit"], nfev=meta["nfev"], history=history, runs=runs,
                   seconds=meta["seconds"], method=meta["method"],
                   length_scale=meta["length_scale"], converged=meta.get("converged", True),
                   message=meta.get("message", ""))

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


@dataclass
class _Problem:
    """What every level's solve needs: the images, the stages, the units and the options."""

    fixed: Image
    moving: Image
    groups: list[LieGroup]
    method: str
    bins: int                                       # coarse levels
    finest_bins: int
    order: int
    sampling: float | int
    mask: NDArray | None
    seed: int
    xtol_mm: float
    maxiter: int | None
    L: float
    evaluators: dict[int, MutualInformation] = field(default_factory=dict)
    coarse_sampling: float | int | None = None      # None: ``sampling`` on every level
    finest_factor: int = 1                          # the last pyramid level's factor
    histogram: str = "plain"                        # MutualInformation's estimator
    finest_samples: str = DEFAULT_FINEST_SAMPLES    # liegeo.sampling.finest_mask's how
    starts: list[NDArray] = field(default_factory=list)   # of stage 0, search units
    extra_nfev: int = 0                             # evaluations of the starts not kept
    coarse: dict[int, tuple[Image, Image]] = field(default_factory=dict)   # factor → images

    @property
    def S(self) -> NDArray:
        """``diag(L, …, L, 1)``: search units → mm (``S · matrix(x) · S⁻¹``)."""
        return _scale(self.fixed.ndim, self.L)

    def to_mm(self, k: int, x: NDArray, check: bool = True) -> NDArray:
        """Homogeneous matrix (mm) of the element ``x`` (search units) of stage ``k``."""
        return (self.S @ self.groups[k].matrix(x, check=check)
                @ _scale(self.fixed.ndim, 1.0 / self.L))

    def from_mm(self, k: int, m: NDArray) -> NDArray:
        """The element (search units) of stage ``k`` whose matrix in mm is ``m``."""
        d = self.fixed.ndim
        if m.shape == (d + 1, d + 1):
            m = _scale(d, 1.0 / self.L) @ m @ self.S
        return self.groups[k].from_matrix(m)

    def coarse_images(self, factor: int) -> tuple[Image, Image]:
        """Fixed and moving downsampled by ``factor`` (built once; the ``"shift"`` start
        and the wrong-optimum check share them)."""
        if factor not in self.coarse:
            self.coarse[factor] = tuple(_downsample_both(self.fixed, self.moving, factor))
        return self.coarse[factor]

    def evaluator(self, f: int, finest: bool) -> MutualInformation:
        """The MI of the level of factor ``f`` (built once per factor; ``finest``: the last
        level, interpolated at :attr:`order` with :attr:`sampling`, else linear and coarse)."""
        if f not in self.evaluators:
            fixed, moving = _downsample_both(self.fixed, self.moving, f)
            mask = _downsample_mask(self.mask, self.fixed, f)
            self.evaluators[f] = MutualInformation(
                fixed, moving, bins=self.finest_bins if finest else self.bins,
                order=self.order if finest else 1,
                sampling=self.sampling if finest or self.coarse_sampling is None
                else self.coarse_sampling,
                mask=finest_mask(mask, fixed, self.finest_samples, self.sampling) if finest
                else mask,
                seed=self.seed + f, histogram=self.histogram)
        return self.evaluators[f]


def register(fixed: Image | ArrayLike, moving: Image | ArrayLike,
             group: str | LieGroup | type[LieGroup], *,
             method: str = "geometric", spacing: float | Sequence[float] | None = None,
             bins: int | None = None, order: int = 3, levels: Sequence[int] | None = None,
             sampling: float | int | None = None, init: ArrayLike | str | None = None,
             steps: float | ArrayLike | None = None, seed: int = 0, progress: bool = True,
             xtol_mm: float = XTOL_MM, maxiter: int | None = None, rounds: int = 3,
             mask: ArrayLike | None = None, check_optimum: bool = True,
             histogram: str = DEFAULT_HISTOGRAM, finest_samples: str = DEFAULT_FINEST_SAMPLES
             ) -> RegistrationResult:
    """Register ``moving`` to ``fixed`` by maximising mutual information (eq. 48).

    Parameters
    ----------
    fixed, moving, spacing : Image or array_like; float or sequence, optional
        Images of the same dimension (2-D or 3-D); the voxel size (mm) of plain arrays.
    group : str, LieGroup or LieGroup class
        A group of :data:`liegeo.groups.GROUPS` acting on images of this
        dimension ("SE2", "SL3", "Sim3", …) or a pipeline of :data:`PIPELINES`:
        ``"rigid+SL"`` runs SE(n), then SL(n); the total map is ``rigid @ A``.
    method : {"geometric", "local"}
        Nelder–Mead on the group, or the paper's baseline: the classical
        algorithm on the group's first chart (Euler angles, Iwasawa, …).
    bins, histogram : int, optional; {"plain", "parzen"}
        Bins per image on every level (default :data:`COARSE_BINS` on coarse levels,
        :data:`FINEST_BINS` at the finest) and MI's estimator (:data:`DEFAULT_HISTOGRAM`).
    order : {1, 3}
        Interpolation of the moving image at the finest level (3: cubic B-spline).
    levels : sequence of int, optional
        Downsampling factors, coarse to fine (default ``(2, 1)``; :func:`make_plan`),
        each leaving ≥ :data:`liegeo.validation.MIN_LEVEL_VOXELS` voxels per axis.
    sampling, seed : float or int, optional; int
        Fixed voxels per level (fraction or count; default :data:`DEFAULT_SAMPLES` on the
        finest level, :data:`COARSE_SAMPLES` on coarser ones) and their subsets' seed.
    init : array_like, shape ``(d+1, d+1)``, or str, optional
        Start (mm) of the first stage: the matrix of one of its elements, or how
        to compute one from the images (:func:`liegeo.initialise.initial_transform`):
        ``"identity"``, ``"centre"``, ``"centre-of-mass"``, ``"moments"``,
        ``"shift"``, ``"search"``; or a tuple of names: the first level runs from each, the
        run of highest MI is kept (all evaluations count in ``nfev``). Default
        :data:`DEFAULT_INIT` if the first stage's group translates, else the identity.
    steps, progress : float or array of shape ``(dim,)``, optional; bool
        Start-simplex steps, search units (default :data:`DEFAULT_STEP`); a tqdm bar on a
        terminal or in a notebook, else one line per run.
    xtol_mm, maxiter, rounds : float; int, optional; int
        The finest level stops at a simplex diameter of ``xtol_mm / L``; the iteration cap
        per run (default: the optimiser's ``200·dim``); passes over the stages of a
        pipeline (:func:`make_plan`).
    mask, finest_samples : array_like of bool, optional; {"edges", "foreground", "all"}
        Fixed voxels used for MI; the finest level draws from the steeper half of those
        that carry mass, all of those, or all (:func:`liegeo.sampling.finest_mask`).
    check_optimum : bool
        Compare the result's normalised MI with a cheap coarse search — translations
        about the result, about the identity and about the result turned by 180°
        (:func:`_wrong_optimum`) — and warn; never changes the result.

    Returns
    -------
    RegistrationResult
        ``converged=False`` with the reason in ``message``, and a warning, when a
        run was blind at its start simplex (:class:`~liegeo.errors.BlindObjectiveWarning`:
        no overlap, or one MI at every vertex) or ``check_optimum`` finds a clearly
        higher MI elsewhere (:class:`~liegeo.errors.WrongOptimumWarning`).

    Raises
    ------
    ValueError
        Before any work, naming the bad argument (group, method, dimension, a constant
        image, order, levels, …); ``NotInGroupError`` for an ``init`` outside the group.
    """
    start = time.perf_counter()
    _check_flag("check_optimum", check_optimum)
    problem, plan, x = _prepare(fixed, moving, group, method, spacing, bins, order, levels,
                                sampling, init, steps, seed, xtol_mm, maxiter, rounds, mask,
                                histogram, finest_samples)
    with _Progress(progress, f"{'+'.join(g.name for g in problem.groups)} {method}") as bar:
        runs, reason = _run_plan(problem, plan, x, bar)
    if reason is None and check_optimum:
        reason = _wrong_optimum(problem, x)
    return _result(problem, runs, x, time.perf_counter() - start, reason)


def _check_flag(name: str, value: object) -> None:
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False, got {value!r}")


def _run_plan(problem: _Problem, plan: list[Step], x: list[NDArray], bar: _Progress
              ) -> tuple[list[Run], str | None]:
    """The runs of ``plan`` in order (``x`` updated), stopping at a blind one (its reason)."""
    runs: list[Run] = []
    for k, step in enumerate(plan):
        run = _first_run(problem, step, x, bar) if k == 0 else \
            _solve(problem, step, x, bar, first=sum(r.nit for r in runs))
        runs.append(run)
        x[step.stage] = run.result.x
        reason = _blind(run, problem)
        if reason is not None:
            warnings.warn(reason, BlindObjectiveWarning, stacklevel=3)
            return runs, reason
    return runs, None


def _prepare(fixed, moving, group, method, spacing, bins, order, levels, sampling, init,
             steps, seed, xtol_mm, maxiter, rounds, mask, histogram, finest_samples
             ) -> tuple[_Problem, list[Step], list[NDArray]]:
    """Check every argument of :func:`register` by name, before any work; build the plan."""
    fixed = as_image(fixed, spacing, "fixed")
    moving = as_image(moving, spacing, "moving")
    d = check_same_ndim(fixed, moving)
    finest_samples = check_finest_samples(finest_samples)
    histogram = check_histogram(histogram)
    if method not in ("geometric", "local"):
        raise ValueError(f"method must be 'geometric' or 'local', got {method!r}")
    order = check_order(order)                  # coarse levels use 1: check before any work
    bins = (COARSE_BINS, FINEST_BINS[d]) if bins is None else (check_bins(bins),) * 2
    groups = _stages(group, d)
    fixed.intensity_range()                     # refuse constant images before any work
    moving.intensity_range()
    levels = check_levels(levels, [fixed.shape, moving.shape])
    if isinstance(rounds, bool) or int(rounds) != rounds or rounds < 1:
        raise ValueError(f"rounds must be a positive integer, got {rounds!r}")
    if not (isinstance(xtol_mm, (int, float)) and math.isfinite(xtol_mm) and xtol_mm > 0):
        raise ValueError(f"xtol_mm must be a positive length in mm, got {xtol_mm!r}")
    if maxiter is not None and (isinstance(maxiter, bool) or int(maxiter) != maxiter
                                or maxiter < 0):
        raise ValueError(f"maxiter must be None or an integer ≥ 0, got {maxiter!r}")
    coarse = COARSE_SAMPLES[d] if sampling is None else None
    sampling = DEFAULT_SAMPLES[d] if sampling is None else sampling
    check_sampling(sampling)
    problem = _Problem(fixed, moving, groups, method, *bins, order, sampling,
                       check_mask(mask, fixed.shape), seed, float(xtol_mm), maxiter,
                       rms_radius(fixed), coarse_sampling=coarse, finest_factor=levels[-1],
                       histogram=histogram, finest_samples=finest_samples)
    x = [g.identity() for g in groups]                       # search units
    if init is None and groups[0].has_translation:
        init = DEFAULT_INIT
    names = (init,) if isinstance(init, str) else init
    if isinstance(names, (tuple, list)) and names and all(isinstance(n, str) for n in names):
        inits = [_initial_matrix(n, problem) for n in names]
    else:
        inits = [None if init is None else np.asarray(init, dtype=float)]
    problem.starts = [x[0] if m is None else problem.from_mm(0, m) for m in inits]
    h0 = DEFAULT_STEP if steps is None else np.asarray(steps, dtype=float)
    return problem, make_plan(len(groups), levels, h0, int(rounds), FINE_STEP), x


def _initial_matrix(how: str, problem: _Problem) -> NDArray:
    """The start matrix (mm) :func:`liegeo.initialise.initial_transform` computes for ``how``
    (``"shift"`` on the problem's shared coarse images)."""
    from liegeo.initialise import HOW, SHIFT_FACTOR, coarse_factor, initial_transform, shift_search

    fixed, moving = problem.fixed, problem.moving
    if how not in HOW:
        raise ValueError(f"init must be a ({fixed.ndim + 1}, {fixed.ndim + 1}) matrix or one "
                         f"of {', '.join(repr(h) for h in HOW)}, got {how!r}")
    if how == "shift":
        f = coarse_factor(fixed, moving, SHIFT_FACTOR)
        # the compiled kernel when the finest level will load it anyway (3× faster here)
        finest = problem.evaluator(problem.finest_factor, True)
        return shift_search(fixed, moving, problem.coarse_images(f), fast=finest.uses_fused)
    return initial_transform(fixed, moving, how)


def _first_run(problem: _Problem, step: Step, x: list[NDArray], bar: _Progress) -> Run:
    """The plan's first run from each of ``problem.starts``; the one of highest MI is kept
    (and the only one the progress shows, when there are several).

    The runs are independent: they run at once on the process's threads
    (:func:`liegeo.parallel.in_parallel`), each evaluating on its own thread, so
    each is the very run it would be alone.
    """
    if len(problem.starts) == 1:
        x[0] = problem.starts[0]
        return _solve(problem, step, x, bar, first=0)
    problem.evaluator(step.factor, step.finest)  # built once, before the runs share it
    tried = in_parallel([functools.partial(_solve, problem, step, [start, *x[1:]],
                                           _Progress(False, ""), 0)
                         for start in problem.starts])
    best = min(tried, key=lambda run: run.result.fun)
    problem.extra_nfev = sum(run.result.nfev for run in tried) - best.result.nfev
    bar.replay(best)
    return best


def _solve(problem: _Problem, step: Step, x: list[NDArray], bar: _Progress,
           first: int) -> Run:
    """Run Nelder–Mead on stage ``step.stage`` at level ``step.factor``, the others fixed."""
    mi = problem.evaluator(step.factor, step.finest)
    k = step.stage
    mats = [problem.to_mm(i, e) for i, e in enumerate(x)]
    left = functools.reduce(np.matmul, mats[:k], np.eye(len(mats[0])))
    right = functools.reduce(np.matmul, mats[k + 1:], np.eye(len(mats[0])))
    g = problem.groups[k]
    xtol = problem.xtol_mm if step.finest else max(problem.xtol_mm,
                                                   COARSE_XTOL_VOXELS * min(mi.fixed.spacing))
    t0 = time.perf_counter()
    res = nelder_mead(_cost(mi, problem, k, left, right), x[k], g, step.steps,
                      chart=g.charts[0] if problem.method == "local" else None,
                      xtol=xtol / problem.L, maxiter=problem.maxiter,
                      callback=bar.callback(g.name, step.factor))
    run = Run(g.name, k, step.factor, res, mi.n_samples, mi.bins, time.perf_counter() - t0,
              first)
    bar.run_done(run)
    return run


def _cost(mi: MutualInformation, problem: _Problem, k: int, left: NDArray, right: NDArray):
    """``x ↦ −MI(left · T(x) · right)``, ``T(x)`` the element ``x`` of stage ``k`` in mm."""

    def cost(x: NDArray) -> float:
        # x comes from the group's own operations in the optimiser: no membership test
        value = mi(left @ problem.to_mm(k, x, check=False) @ right)
        return math.inf if math.isnan(value) else -value

    return cost


#: MI values (nats) closer than this across a whole start simplex count as "the same":
#: a blind objective (values at a blind start are exactly equal; a real start simplex
#: of 0.08 search units moves MI by 1e-3 nats or more).
BLIND_MI_TOL = 1e-9


def _blind(run: Run, problem: _Problem) -> str | None:
    """Why the run's objective cannot see the alignment at its start, or None."""
    res = run.result                 # no iteration: its start simplex is its final one
    fv = np.asarray(res.history[0].fvals_before if res.history else res.fvals, dtype=float)
    where = (f"{run.group} at downsampling ×{run.factor}: fixed spacing "
             f"{_mm(problem.fixed.spacing)} mm, moving {_mm(problem.moving.spacing)} mm")
    if not np.isfinite(fv).any():
        return (f"blind objective ({where}): no sampled fixed voxel maps into the moving "
                "image at any vertex of the start simplex (no overlap); check init, the "
                "spacings and the fields of view")
    finite = fv[np.isfinite(fv)]
    if np.ptp(finite) <= BLIND_MI_TOL:
        return (f"blind objective ({where}): MI is {-finite[0]:.3g} nats at every vertex of "
                "the start simplex, so the search cannot tell transforms apart; check the "
                "spacings (are both in mm?), the overlap and the intensity ranges")
    return None


#: :func:`_wrong_optimum` scores on images downsampled by this factor (at most; less
#: if an axis would keep fewer than :data:`liegeo.initialise.SHIFT_MIN_VOXELS`): a wide
#: basin for a coarse grid, and cheap; the same images as the ``"shift"`` start, shared
#: (their smoothing was most of the check's cost in 3-D). Measured
#: (benchmarks/bench_optimum_check.py, best of 7, default register of a 5°/4 mm move,
#: load ≈ 1, after one joint histogram per grid point gave its overlap too): 12 ms a
#: check on the CT and MNI slices (SE2, 0.10–0.11 s: 11–12 %), 21–24 ms on the MNI crop
#: and 2 mm volume (SE3, 0.6–0.8 s: 3 %).
OPTIMUM_FACTOR = 4

#: Fixed voxels sampled for that check: the grid points differ by tens of mm.
OPTIMUM_SAMPLES = 1024

#: The check's translation grids: ``2k+1`` points per axis, ``L / k`` apart (``L`` the
#: fixed RMS radius): 81 points in 2-D, 125 in 3-D, each grid.
OPTIMUM_STEPS = {2: 4, 3: 2}

#: The grids about the result turned by 180°: coarser (25 points in 2-D, 27 for each of
#: the 3 half-turns in 3-D), their best point then climbed: the turn is about the
#: overlap's centre, so its translation is near already.
OPTIMUM_TURN_STEPS = {2: 2, 3: 1}

#: The check warns when a grid point's normalised MI exceeds the result's by more
#: than this. Measured on the off-centre crops of benchmarks/bench_optimum_check.py
#: (24 in 2-D, 6 in 3-D), with the old default start ("identity", "moments", which
#: lands 7 and 1 of them wrong) and the default: every right registration (52) was
#: the best point of its own shifted grid (gain 0: a refined optimum beats grid
#: points) and beat the unrotated grid by 0.024 at least, the turned ones by 0.207;
#: every wrong one was beaten by 0.131 at least. Of the 8 wrong, 4 were turned (156°,
#: 159°, −50°, 137°): only the unrotated grid beats those. Crops turned as well
#: (bench_initialise.turned_crops) the default leaves upside down are beaten only by
#: the turned grids (gains 0.05–0.14).
OPTIMUM_MARGIN = 0.02


def _optimum_scores(problem: _Problem, x: list[NDArray]) -> tuple[float, list[tuple]]:
    """The result's normalised MI and the best point of each grid of :func:`_wrong_optimum`.

    Returns
    -------
    here : float
        The result's score (``−inf`` if it overlaps too little to be ranked).
    grids : list of (str, float, str, array)
        Per grid — ``"shifted"``, ``"unrotated"``, then one ``"turned"`` per half-turn —
        its name, its best score, where that point is (for the warning) and the point
        itself, a ``(d + 1, d + 1)`` matrix in ``init``'s convention.
    """
    from liegeo.initialise import coarse_factor, coarse_mi

    fixed, moving = problem.fixed, problem.moving
    d = fixed.ndim
    f = coarse_factor(fixed, moving, OPTIMUM_FACTOR)
    # the compiled kernel if the runs loaded it (1.7× faster here), else numpy (no load)
    fast = any(e.uses_fused for e in problem.evaluators.values())
    mi = coarse_mi(*problem.coarse_images(f), OPTIMUM_SAMPLES, fast=fast,
                   mask=_downsample_mask(problem.mask, fixed, f))
    T = functools.reduce(np.matmul, [problem.to_mm(k, e) for k, e in enumerate(x)])
    _, inside = mi.moving_indices(T)
    # the half-turns about the overlap's centre (fixed mm)
    turns = _half_turns(d, mi.points[:, inside].mean(axis=1)) if inside.any() else []
    here, grids = _about_result(mi, T, problem.L)
    return here, grids + [_turned(mi, T @ A, problem.L, i) for i, A in enumerate(turns)]


def _about_result(mi: MutualInformation, T: NDArray, L: float) -> tuple[float, list[tuple]]:
    """The result's score, and the best points of the grids of translations about the
    result (``"shifted"``) and about the identity (``"unrotated"``, climbed closer)."""
    from liegeo.initialise import best_shift, refine_translation, shifted_scores

    d = T.shape[0] - 1
    k = OPTIMUM_STEPS[d]
    offsets, scores = shifted_scores(mi, np.stack([T, np.eye(d + 1)]), L, k)
    here = float(scores[0, len(offsets) // 2])                # offsets[n // 2] = 0
    S = best_shift(T, offsets, scores[0])
    # the unrotated grid's best point climbed closer (its neighbours L/k apart can lie
    # ~L/2k from the truth, where the coarse NMI has lost most of its peak)
    U, top = refine_translation(mi, best_shift(np.eye(d + 1), offsets, scores[1]), L / k)
    return here, [("shifted", scores[0].max(), "with the translation moved by "
                   f"({_mm_vector(S[:d, d] - T[:d, d])}) mm", S),
                  ("unrotated", max(top, scores[1].max()),
                   f"with no rotation and the translation ({_mm_vector(U[:d, d])}) mm", U)]


def _turned(mi: MutualInformation, TA: NDArray, L: float, i: int) -> tuple:
    """The best point of the grid of translations about the result turned by ``TA``
    (half-turn ``i``), climbed closer."""
    from liegeo.initialise import best_shift, refine_translation, shifted_scores

    d = TA.shape[0] - 1
    kt = OPTIMUM_TURN_STEPS[d]
    off, sc = shifted_scores(mi, TA, L, kt)
    V, top = refine_translation(mi, best_shift(TA, off, sc), L / kt)
    axis = "" if d == 2 else f" about axis {i}"
    return ("turned", max(top, sc.max()), f"with the result turned by 180°{axis}"
            " about the overlap's centre", V)


def _half_turns(d: int, c: NDArray) -> list[NDArray]:
    """The half-turns ``x ↦ S (x − c) + c`` (``S`` diagonal ±1, ``det S = 1``, ``S ≠ I``):
    one in 2-D, three (about the axes) in 3-D."""
    out = []
    for signs in itertools.product((1.0, -1.0), repeat=d):
        if np.prod(signs) > 0 and min(signs) < 0:
            A = np.eye(d + 1)
            A[:d, :d] = np.diag(signs)
            A[:d, d] = c - np.diag(signs) @ c
            out.append(A)
    return out


def _mm_vector(v: NDArray) -> str:
    return ", ".join(f"{x:g}" for x in np.round(v, 1))


def _wrong_optimum(problem: _Problem, x: list[NDArray]) -> str | None:
    """Why the result ``x`` looks like a wrong optimum (and a warning), or None.

    Ranks grids of translations by the normalised MI of
    :func:`liegeo.initialise.shifted_scores` (:data:`OPTIMUM_SAMPLES` voxels,
    downsampling :data:`OPTIMUM_FACTOR`): the result's matrix shifted
    (:data:`OPTIMUM_STEPS`); the unrotated grid about the identity (the ``"shift"``
    start's: a result turned into a wrong optimum is not beaten by shifts of itself);
    and the result turned by 180° about the centre of its overlap
    (:data:`OPTIMUM_TURN_STEPS`; the principal axes' sign ambiguity). The last two
    grids' best points are climbed (:func:`liegeo.initialise.refine_translation`). A
    point higher than the result by :data:`OPTIMUM_MARGIN` is reported. Skipped for a
    first stage with no translation part (its groups cannot reach a shifted point).
    """
    from liegeo.initialise import MIN_OVERLAP

    if not problem.groups[0].has_translation:
        return None
    here, grids = _optimum_scores(problem, x)
    _, top, where, better = max(grids, key=lambda g: g[1])
    if not top > here + OPTIMUM_MARGIN:
        return None
    now = (f"is {here:.3f}" if np.isfinite(here) else f"cannot be ranked (it overlaps the "
           f"moving image less than {MIN_OVERLAP:.0%} as much as other points)")
    reason = (f"wrong optimum? the result's normalised MI {now}, a coarse search "
              f"finds {top:.3f} {where}")
    warning = WrongOptimumWarning(reason, better)
    warnings.warn(warning, stacklevel=3)
    return str(warning)


def _mm(spacing: Sequence[float]) -> str:
    return "×".join(f"{s:g}" for s in spacing)


def _result(problem: _Problem, runs: list[Run], x: list[NDArray], seconds: float,
            reason: str | None) -> RegistrationResult:
    """The :class:`RegistrationResult` of the finished runs."""
    matrices = [problem.to_mm(k, e) for k, e in enumerate(x)]
    transforms = [g.from_matrix(m) for g, m in zip(problem.groups, matrices, strict=True)]
    history = [rec for run in runs for rec in run.result.history]
    failed = [run for run in runs if not run.result.converged]
    if reason is None and failed:
        reason = f"{failed[0].group} ×{failed[0].factor}: {failed[0].result.message}"
    return RegistrationResult(
        matrix=functools.reduce(np.matmul, matrices), transform=transforms,
        groups=[g.name for g in problem.groups],
        mi=np.array([-rec.fvals[0] for rec in history]), nit=len(history),
        nfev=sum(run.result.nfev for run in runs) + problem.extra_nfev, history=history,
        runs=runs,
        seconds=seconds, method=problem.method, length_scale=problem.L,
        converged=reason is None, message=reason or runs[-1].result.message)


def _downsample_mask(mask: NDArray | None, fixed: Image, factor: int) -> NDArray | None:
    if mask is None:
        return None
    if factor == 1:
        return mask
    coarse = downsample(Image(mask.astype(np.float32), fixed.spacing), factor)
    return coarse.array > 0.5


class _Progress:
    """Progress of :func:`register` (issue 13): a tqdm bar on a terminal or in a notebook,
    one plain line per run elsewhere (a log file or a pipe gets no bar redraws)."""

    def __init__(self, enabled: bool, desc: str, stream=None):
        self.desc, self.bar, self.lines = desc, None, None
        if not enabled:
            return
        stream = sys.stderr if stream is None else stream
        if redraws_in_place(stream):
            from tqdm.auto import tqdm

            self.bar = tqdm(desc=desc, unit="it", leave=True, file=stream)
        else:
            self.lines = stream

    def __enter__(self) -> _Progress:
        return self

    def __exit__(self, *exc) -> None:
        if self.bar is not None:
            self.bar.close()

    def callback(self, name: str, factor: int):
        """The per-iteration callback of a run (None without a bar)."""
        if self.bar is None:
            return None
        bar = self.bar

        def callback(record: IterationRecord) -> None:
            bar.update(1)
            bar.set_postfix_str(_postfix(name, factor, record), refresh=False)

        return callback

    def replay(self, run: Run) -> None:
        """Show a finished run that ran without this progress (its iterations, its line)."""
        if self.bar is not None and run.result.history:
            self.bar.set_postfix_str(_postfix(run.group, run.factor, run.result.history[-1]),
                                     refresh=False)
            self.bar.update(run.nit)
        self.run_done(run)

    def run_done(self, run: Run) -> None:
        """One line for the finished run when there is no bar."""
        if self.lines is None:
            return
        res = run.result
        self.lines.write(f"{self.desc}: {run.group} /{run.factor}: {run.nit} it, "
                         f"{res.nfev} evaluations, MI {-res.fun:.4f}, "
                         f"diam {res.history[-1].diameter if res.history else 0.0:.2e}, "
                         f"{run.seconds:.1f} s, {res.message.split(':')[0]}\n")
        self.lines.flush()


def _postfix(name: str, factor: int, record: IterationRecord) -> str:
    return (f"{name} /{factor} it {record.iteration} MI {-record.fvals[0]:.4f} "
            f"diam {record.diameter:.2e}")
