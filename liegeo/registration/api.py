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
typical voxel by about ``L`` mm and one step size serves all coordinates. Both
methods stop on one rule, measured on the maps themselves: the largest RMS
displacement (mm) over the fixed image's foreground between the best vertex and
any other (:mod:`liegeo.registration.stopping`), not the group's or the chart's
metric, so the two methods are compared fairly. :attr:`RegistrationResult.transform`
and :attr:`~RegistrationResult.matrix` are in millimetres; the Nelder–Mead
``history`` is in search units (:meth:`RegistrationResult.to_mm` converts).

Scanner frame
-------------
Images placed in the scanner's frame (``direction``, ``origin``, as :func:`liegeo.load`
reads them) are registered there, as ``liegeo register`` does: the search runs with the
moving image's array axes put in the fixed image's order
(:mod:`liegeo.registration.scanner`) and the answer is handed back for ``moving`` as
passed, so ``result.to_world(fixed, moving)`` is the fixed→moving map of scanner points
whatever the order the two files store their axes in.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

from numpy.typing import ArrayLike

from liegeo.groups.base import LieGroup
from liegeo.image import Image
from liegeo.registration import again
from liegeo.registration.options import DEFAULT_HISTOGRAM, XTOL_MM
from liegeo.registration.problem import _check_flag, _prepare
from liegeo.registration.progress import _Progress
from liegeo.registration.result import RegistrationResult, _result
from liegeo.registration.sampling import DEFAULT_FINEST_SAMPLES
from liegeo.registration.solve import _run_plan


def register(fixed: Image | ArrayLike, moving: Image | ArrayLike,
             group: str | LieGroup | type[LieGroup], *,
             method: str = "geometric", spacing: float | Sequence[float] | None = None,
             bins: int | None = None, order: int = 3, levels: Sequence[int] | None = None,
             sampling: float | int | None = None, init: ArrayLike | str | None = None,
             steps: float | ArrayLike | None = None, seed: int = 0, progress: bool = True,
             xtol_mm: float = XTOL_MM, maxiter: int | None = None, rounds: int | None = None,
             mask: ArrayLike | None = None, check_optimum: bool = True,
             histogram: str = DEFAULT_HISTOGRAM, finest_samples: str = DEFAULT_FINEST_SAMPLES
             ) -> RegistrationResult:
    """Register ``moving`` to ``fixed`` by maximising mutual information (eq. 48).

    Parameters
    ----------
    fixed, moving, spacing : Image or array_like; float or sequence, optional
        Images of the same dimension (2-D or 3-D); the voxel size (mm) of plain arrays.
        Placed images are registered in the scanner's frame (see 'Scanner frame').
    group : str, LieGroup or LieGroup class
        A group of :data:`liegeo.groups.GROUPS` acting on images of this
        dimension ("SE2", "SL3", "Sim3", …) or a pipeline of :data:`PIPELINES`:
        ``"rigid+SL"`` (SE(n), then SL(n), the total map ``rigid @ A``), ``"affine"``.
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
        Start (mm) of the first stage: an element's matrix (``result.matrix``'s coordinates),
        a name of :func:`liegeo.registration.start.initial_transform`, or names: the first
        level runs from each, the best MI kept (``result.start``, ``result.init``; all count
        in ``nfev``). Default :data:`DEFAULT_INIT` (the command line's too) if the first
        stage's group translates, else the identity.
    steps, progress : float or array of shape ``(dim,)``, optional; bool
        Start-simplex steps, search units (default :data:`DEFAULT_STEP`); a tqdm bar on a
        terminal or in a notebook, else one line per run.
    xtol_mm, maxiter, rounds : float; int, optional; int
        The finest level stops at a simplex diameter below ``xtol_mm`` (both methods: an RMS
        displacement in mm, :mod:`~liegeo.registration.stopping`); the iteration cap per run
        (default ``200·dim``); passes over a pipeline's stages (default :data:`PIPELINE_ROUNDS`).
    mask, finest_samples : array_like of bool, optional; {"edges", "foreground", "all"}
        Fixed voxels used for MI; the finest level draws from the steeper half of those
        that carry mass, all of those, or all (:func:`liegeo.registration.sampling.finest_mask`).
    check_optimum : bool
        Warn of shifts and turns of higher MI (:class:`~liegeo.errors.WrongOptimumWarning`;
        no ``init``: register again from there, :mod:`liegeo.registration.again`) or of
        a scale (:class:`~liegeo.errors.ScaleDifferenceWarning`, volume-preserving groups).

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
            runs, reason = again._checked(problem, plan, x, runs, bar)
    return _result(problem, runs, x, time.perf_counter() - start, reason)
