"""What a registration returns: one :class:`Run` per (stage, level) and the
:class:`RegistrationResult`, with its plot, ``.npz`` save/load and world/ITK export.
"""

from __future__ import annotations

import functools
import json
import os
import pathlib
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from liegeo.groups import by_name
from liegeo.groups.base import LieGroup
from liegeo.history import IterationRecord
from liegeo.image import Image
from liegeo.nelder_mead import NelderMeadResult
from liegeo.registration.pyramid import _scale

if TYPE_CHECKING:
    from matplotlib.axes import Axes

    from liegeo.registration.problem import _Problem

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
        The whole fixed→moving map (mm): ``moving(matrix · x) ≈ fixed(x)``, in the
        centred coordinates of the images as passed (:mod:`liegeo.warp`).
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
    start : ndarray, shape ``(d+1, d+1)``, or None
        The start of the run kept (mm, the same coordinates as :attr:`matrix`).
    init : str
        How it was made: a name of ``register``'s ``init`` (``"shift"``, …), or
        ``"matrix"`` for a matrix given.
    reorder : ndarray, shape ``(d+1, d+1)``, or None
        Centred coordinates of the moving image as the search saw it, its axes put in the
        fixed image's order (:mod:`liegeo.registration.scanner`), → the moving image's
        own: ``matrix = reorder · ∏ transform``; :attr:`transform`, :attr:`history` and
        :meth:`to_mm` are in the search's coordinates. ``None``: the identity.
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
    start: NDArray | None = None
    init: str = ""
    reorder: NDArray | None = None

    @property
    def moving_axes(self) -> tuple[tuple[int, ...], tuple[int, ...]]:
        """``(axes, signs)``: the search's moving axis ``k`` is the moving image's axis
        ``axes[k]``, flipped where ``signs[k] == -1`` (:attr:`reorder`)."""
        from liegeo.registration.scanner import axes_of

        d = len(self.matrix) - 1
        return axes_of(np.eye(d + 1) if self.reorder is None else self.reorder)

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
        return _plot(self, ax)

    def save(self, path: str | os.PathLike) -> None:
        """Write ``path`` (.npz, no pickle) and one ``<path>.run<k>.npz`` per Nelder–Mead run.

        ``path`` must end in ``.npz`` (so that :meth:`load` finds the same file).
        """
        _save(self, path)

    @classmethod
    def load(cls, path: str | os.PathLike) -> RegistrationResult:
        """Read a result written by :meth:`save`."""
        return _load(cls, path)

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


def _plot(result: RegistrationResult, ax: Axes | None) -> Axes:
    """:meth:`RegistrationResult.plot`."""
    import matplotlib.pyplot as plt

    from liegeo.viz.style import OKABE_ITO

    mi_color, diameter_color = OKABE_ITO["blue"], OKABE_ITO["vermillion"]
    if ax is None:
        # constrained layout keeps the x label and the twin axis's label in the figure
        _, ax = plt.subplots(figsize=(6, 3.5), layout="constrained")
    it = np.arange(len(result.mi))
    ax.plot(it, result.mi, color=mi_color, label="MI of the best vertex")
    ax.set_xlabel("iteration")
    ax.set_ylabel("mutual information (nats)", color=mi_color)
    twin = ax.twinx()
    twin.semilogy(it, [max(r.diameter, 1e-12) for r in result.history], color=diameter_color,
                  label="simplex diameter")
    twin.set_ylabel("simplex diameter (search units)", color=diameter_color)
    for k in result.boundaries():
        ax.axvline(k - 0.5, color="0.6", lw=0.8, ls="--")
    ax.set_title(f"{'+'.join(result.groups)} ({result.method}): {result.nit} iterations, "
                 f"{result.nfev} evaluations")
    return ax


def _save(result: RegistrationResult, path: str | os.PathLike) -> None:
    """:meth:`RegistrationResult.save`."""
    path = pathlib.Path(path)
    if path.suffix != ".npz":
        raise ValueError(f"save to a .npz path, got {str(path)!r}")
    meta = {"kind": "RegistrationResult", "groups": result.groups, "nit": result.nit,
            "nfev": result.nfev, "seconds": result.seconds, "method": result.method,
            "length_scale": result.length_scale, "converged": result.converged,
            "message": result.message, "runs": [run.meta() for run in result.runs],
            "init": result.init}
    arrays = {"matrix": result.matrix, "mi": result.mi,
              **{f"transform{k}": t for k, t in enumerate(result.transform)},
              **{name: m for name in ("start", "reorder")
                 if (m := getattr(result, name)) is not None}}
    np.savez(path, meta=np.array(json.dumps(meta)), **arrays)
    for k, run in enumerate(result.runs):
        run.result.save(_run_path(path, k))


def _load(cls: type[RegistrationResult], path: str | os.PathLike) -> RegistrationResult:
    """:meth:`RegistrationResult.load`."""
    path = pathlib.Path(path)
    with np.load(path, allow_pickle=False) as z:
        meta = json.loads(str(z["meta"]))
        if meta.get("kind") != "RegistrationResult":
            raise ValueError(f"{str(path)!r} does not hold a RegistrationResult")
        matrix, mi = z["matrix"], z["mi"]
        transform = [z[f"transform{k}"] for k in range(len(meta["groups"]))]
        start, reorder = (z[k] if k in z.files else None for k in ("start", "reorder"))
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
               message=meta.get("message", ""), start=start, init=meta.get("init", ""),
               reorder=reorder)


def _run_path(path: pathlib.Path, k: int) -> pathlib.Path:
    return path.with_name(f"{path.stem}.run{k}.npz")


def _result(problem: _Problem, runs: list[Run], x: list[NDArray], seconds: float,
            reason: str | None) -> RegistrationResult:
    """The :class:`RegistrationResult` of the finished runs (:attr:`~RegistrationResult.matrix`
    and ``start`` in the moving image's own coordinates: ``problem.reorder`` applied)."""
    matrices = [problem.to_mm(k, e) for k, e in enumerate(x)]
    P = problem.reorder
    if P is not None and np.array_equal(P, np.eye(len(P))):
        P = None

    def own(m: NDArray) -> NDArray:
        return m if P is None else P @ m
    transforms = [g.from_matrix(m) for g, m in zip(problem.groups, matrices, strict=True)]
    history = [rec for run in runs for rec in run.result.history]
    failed = [run for run in runs if not run.result.converged]
    if reason is None and failed:
        reason = f"{failed[0].group} ×{failed[0].factor}: {failed[0].result.message}"
    return RegistrationResult(
        matrix=own(functools.reduce(np.matmul, matrices)), transform=transforms,
        groups=[g.name for g in problem.groups],
        mi=np.array([-rec.fvals[0] for rec in history]), nit=len(history),
        nfev=sum(run.result.nfev for run in runs) + problem.extra_nfev, history=history,
        runs=runs,
        seconds=seconds, method=problem.method, length_scale=problem.L,
        converged=reason is None, message=reason or runs[-1].result.message,
        start=own(problem.to_mm(0, problem.starts[problem.kept])),
        init=problem.start_names[problem.kept], reorder=P)
