"""The registration problem: every argument of :func:`liegeo.register` checked by name
before any work (:func:`_prepare`), and :class:`_Problem`, what every level's solve needs
(images, stages, units, the MI of each level, built once).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from liegeo.groups.base import LieGroup
from liegeo.image import Image, as_image
from liegeo.mutual_information import MutualInformation, check_histogram
from liegeo.registration.options import (
    COARSE_BINS,
    COARSE_SAMPLES,
    DEFAULT_INIT,
    DEFAULT_SAMPLES,
    DEFAULT_STEP,
    FINE_STEP,
    FINEST_BINS,
    PIPELINE_ROUNDS,
)
from liegeo.registration.plan import Step, _stages, make_plan
from liegeo.registration.pyramid import _downsample_both, _downsample_mask, _scale, rms_radius
from liegeo.registration.sampling import DEFAULT_FINEST_SAMPLES, check_finest_samples, finest_mask
from liegeo.registration.scanner import reorder_to_scanner
from liegeo.registration.start import (
    HOW,
    SHIFT_FACTOR,
    coarse_factor,
    foreground,
    initial_transform,
    shift_search,
)
from liegeo.registration.stopping import foreground_moment
from liegeo.validation import (
    check_bins,
    check_levels,
    check_mask,
    check_order,
    check_same_ndim,
    check_sampling,
)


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
    finest_samples: str = DEFAULT_FINEST_SAMPLES    # liegeo.registration.sampling.finest_mask's how
    starts: list[NDArray] = field(default_factory=list)   # of stage 0, search units
    start_names: list[str] = field(default_factory=list)  # how each start was made
    kept: int = 0                                   # index of the start whose run was kept
    reorder: NDArray | None = None                  # reordered → own moving coordinates
    extra_nfev: int = 0                             # evaluations of the starts not kept
    coarse: dict[int, tuple[Image, Image]] = field(default_factory=dict)   # factor → images
    retry: bool = False                             # the default start: a second look

    @functools.cached_property
    def moment(self) -> NDArray:
        """Second moment (mm, homogeneous) of the voxels over which the stopping diameter
        averages displacements: the mask if one is given, else the fixed image's foreground
        (:func:`liegeo.registration.start.foreground`; :mod:`liegeo.registration.stopping`)."""
        region = self.mask if self.mask is not None else foreground(self.fixed)
        return foreground_moment(region, self.fixed.spacing)

    def maps_mm(self, k: int, elements: NDArray) -> NDArray:
        """Homogeneous matrices (mm) of several elements (search units) of stage ``k``, from
        the optimiser (no membership test): ``S · matrix(x) · S⁻¹``, a scaled translation."""
        m = np.array(self.groups[k].matrix(elements, check=False), dtype=float)
        d = self.fixed.ndim
        m[..., :d, d] *= self.L
        return m

    @functools.cached_property
    def S(self) -> NDArray:
        """``diag(L, …, L, 1)``: search units → mm (``S · matrix(x) · S⁻¹``; made once, as
        ``S⁻¹``: :meth:`to_mm` runs at every evaluation)."""
        return _scale(self.fixed.ndim, self.L)

    @functools.cached_property
    def S_inv(self) -> NDArray:
        """``diag(1/L, …, 1/L, 1)``: mm → search units."""
        return _scale(self.fixed.ndim, 1.0 / self.L)

    def to_mm(self, k: int, x: NDArray, check: bool = True) -> NDArray:
        """Homogeneous matrix (mm) of the element ``x`` (search units) of stage ``k``."""
        return self.S @ self.groups[k].matrix(x, check=check) @ self.S_inv

    def from_mm(self, k: int, m: NDArray) -> NDArray:
        """The element (search units) of stage ``k`` whose matrix in mm is ``m``."""
        d = self.fixed.ndim
        if m.shape == (d + 1, d + 1):
            m = self.S_inv @ m @ self.S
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


def _check_flag(name: str, value: object) -> None:
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be True or False, got {value!r}")


def _prepare(fixed, moving, group, method, spacing, bins, order, levels, sampling, init,
             steps, seed, xtol_mm, maxiter, rounds, mask, histogram, finest_samples
             ) -> tuple[_Problem, list[Step], list[NDArray]]:
    """Check every argument of :func:`register` by name, before any work; build the plan."""
    fixed = as_image(fixed, spacing, "fixed")
    moving = as_image(moving, spacing, "moving")
    d = check_same_ndim(fixed, moving)
    moving, reorder = reorder_to_scanner(fixed, moving)      # the search's moving image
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
    if rounds is None:                          # a single group makes one pass
        rounds = PIPELINE_ROUNDS.get(group, 1) if isinstance(group, str) else 1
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
                       histogram=histogram, finest_samples=finest_samples, reorder=reorder)
    x = [g.identity() for g in groups]                       # search units
    if init is None and groups[0].has_translation:
        init, problem.retry = DEFAULT_INIT, True
    names = (init,) if isinstance(init, str) else init
    if isinstance(names, (tuple, list)) and names and all(isinstance(n, str) for n in names):
        inits = [_initial_matrix(n, problem) for n in names]
        problem.start_names = list(names)
    else:     # a matrix in the moving image's own coordinates, as RegistrationResult.matrix
        inits = [None if init is None else _in_search_frame(init, reorder)]
        problem.start_names = ["identity" if init is None else "matrix"]
    problem.starts = [x[0] if m is None else problem.from_mm(0, m) for m in inits]
    h0 = DEFAULT_STEP if steps is None else np.asarray(steps, dtype=float)
    return problem, make_plan(len(groups), levels, h0, int(rounds), FINE_STEP), x


def _initial_matrix(how: str, problem: _Problem) -> NDArray:
    """The start matrix (mm) :func:`~liegeo.registration.start.initial_transform` computes
    for ``how`` (``"shift"`` on the problem's shared coarse images), its candidates ranked
    with the compiled kernel when the finest level will load it anyway (3× faster here)."""
    fixed, moving = problem.fixed, problem.moving
    if how not in HOW:
        raise ValueError(f"init must be a ({fixed.ndim + 1}, {fixed.ndim + 1}) matrix or one "
                         f"of {', '.join(repr(h) for h in HOW)}, got {how!r}")
    fast = how in RANKED and problem.evaluator(problem.finest_factor, True).uses_fused
    if how == "shift":
        f = coarse_factor(fixed, moving, SHIFT_FACTOR)
        return shift_search(fixed, moving, problem.coarse_images(f), fast=fast,
                            centre=initial_transform(fixed, moving, "centre"))
    return initial_transform(fixed, moving, how, fast=fast)


#: The starts of :func:`~liegeo.registration.start.initial_transform` that rank candidates
#: by MI: only these look up the finest level's backend (building that level first).
RANKED = ("moments", "shift", "search")


def _in_search_frame(init: object, reorder: NDArray) -> NDArray:
    """A start matrix given in the moving image's own centred coordinates, in those of the
    reordered moving image the search runs on (:mod:`liegeo.registration.scanner`)."""
    m = np.asarray(init, dtype=float)
    n = len(reorder)
    if np.array_equal(reorder, np.eye(n)) or m.shape not in ((n, n), (n - 1, n - 1)):
        return m                                   # not reordered, or refused by from_mm
    return reorder.T[:len(m), :len(m)] @ m        # a signed permutation: P⁻¹ = Pᵀ
