"""The checks of a finished run: a blind objective (:func:`_blind`), a wrong optimum
(:func:`_wrong_optimum`, coarse grids of translations about the result, the identity
and the result turned by 180°, and in 2-D a grid of turns) and a scale a
volume-preserving group cannot fit (:func:`_scale_difference`).
"""

from __future__ import annotations

import functools
import itertools
import warnings
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from liegeo.errors import ScaleDifferenceWarning, WrongOptimumWarning
from liegeo.mutual_information import MutualInformation
from liegeo.registration.problem import _Problem
from liegeo.registration.pyramid import _downsample_mask
from liegeo.registration.result import Run
from liegeo.registration.start import (
    MIN_OVERLAP,
    SHIFT_MIN_OVERLAP,
    best_shift,
    coarse_factor,
    coarse_mi,
    image_moments,
    refine_translation,
    shifted_scores,
)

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
#: if an axis would keep fewer than :data:`liegeo.registration.start.SHIFT_MIN_VOXELS`): a wide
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
#: 159°, −50°, 137°): only the unrotated grid beats those. Crops turned as well that
#: the shift and moments starts leave upside down (benchmarks/bench_initialise.py) are
#: beaten only by the half-turn grids (gains 0.05–0.14).
OPTIMUM_MARGIN = 0.02

#: The grid of turns (2-D): rotations every 360°/n about the fixed origin, each with the
#: translations of :data:`ROTATED_STEPS` (``2k+1`` per axis, ``L / k`` apart, ±L), the
#: unrotated one left to its own grid; the :data:`ROTATED_KEEP` best (distinct turns)
#: climbed :data:`ROTATED_ROUNDS` rounds of turns ±360°/(n·2^r) and shifts ±L/(k·2^r).
#: It sees a result turned into a wrong optimum by any angle, which neither shifts of
#: the result, nor the unrotated grid, nor the half-turn see (off-centre crops turned
#: by 20–120°, benchmarks/bench_initialise.turned_scores). 3-D has no such grid (a grid
#: of SO(3) as fine is ~100× larger).
ROTATED_ANGLES = {2: 24}
ROTATED_STEPS = 4
ROTATED_KEEP = 8
ROTATED_ROUNDS = 3

#: The grid of turns runs only when the result beats the unrotated and the half-turn
#: grids by less than this (normalised MI): every right result measured beat them by
#: 0.021 or more (off-centre crops), the ordinary cases by 0.099 (BrainWeb T1/PD) to
#: 0.36 (CT, MNI slices, whole slices turned by 20–90°), every wrong one by +0.006 at
#: most (turned off-centre crops). So the ordinary cases never pay for it.
ROTATED_GATE = 0.05

#: When the grid of turns has run, a result that beats the unrotated and half-turn grids
#: by less than this is reported too, even if no point beats it by
#: :data:`OPTIMUM_MARGIN`: measured on 48 turned and 24 unturned off-centre crops
#: (benchmarks/bench_initialise.py), every right result beat them by 0.021 or more,
#: every wrong one by −0.001 at most (one by +0.006 before the second start).
OPTIMUM_TIE = 0.01

#: The points :func:`liegeo.register`'s default start may register again from, best
#: first, until one is kept (:mod:`liegeo.registration.again`): the grid of turns' best
#: point was near the truth (< 5 mm, 5°) on 43 of 48 turned crops, one of its next two
#: on most of the others.
SECOND_STARTS = 3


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
    grids += [_turned(mi, T @ A, problem.L, i) for i, A in enumerate(turns)]
    if d in ROTATED_ANGLES and here < max(g[1] for g in grids[1:]) + ROTATED_GATE:
        grids += _rotated(mi, problem.L, ROTATED_ANGLES[d])
    return here, grids


def _nmi(joints: NDArray, min_overlap: float = SHIFT_MIN_OVERLAP) -> NDArray[np.float64]:
    """Normalised MI ``(H(F) + H(M)) / H(F, M)`` of joint histograms ``(m, b, b)``, as
    :func:`liegeo.registration.start.shifted_scores` ranks (``−inf`` below
    ``min_overlap`` of the largest overlap), all at once."""
    def entropy(c):                                        # rows of counts, nats
        n = c.sum(axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            clogc = np.where(c > 0, c * np.log(np.where(c > 0, c, 1.0)), 0.0).sum(axis=1)
            return np.log(n) - clogc / n
    m = len(joints)
    overlap = joints.reshape(m, -1).sum(axis=1)
    ha, hb = entropy(joints.sum(axis=2)), entropy(joints.sum(axis=1))
    with np.errstate(divide="ignore", invalid="ignore"):
        out = (ha + hb) / entropy(joints.reshape(m, -1))
    out[~(overlap >= min_overlap * overlap.max()) | ~np.isfinite(out)] = -np.inf
    return out


def _turn(a: float) -> NDArray:
    """The 2-D rotation by ``a`` radians about the origin, homogeneous ``(3, 3)``."""
    T = np.eye(3)
    T[:2, :2] = [[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]
    return T


def _rotated(mi: MutualInformation, L: float, n: int) -> list[tuple]:
    """The grid of turns (:data:`ROTATED_ANGLES`): its best points, climbed, as grids of
    one point each (``"rotated"``), best first, each pose once."""
    k = ROTATED_STEPS
    step, da = L / k, 2 * np.pi / n
    offsets = np.array(list(itertools.product(range(-k, k + 1), repeat=2))) * step
    turns = np.stack([_turn(a) for a in da * np.arange(1, n)])
    grid = np.repeat(turns, len(offsets), axis=0)
    grid[:, :2, 2] += np.tile(offsets, (len(turns), 1))
    scores = _nmi(mi.joints(grid)).reshape(len(turns), len(offsets))
    best = [grid[i * len(offsets) + int(np.argmax(scores[i]))]
            for i in np.argsort(scores.max(axis=1))[::-1][:ROTATED_KEEP]]
    moves = list(itertools.product((-1, 0, 1), repeat=3))   # turn, shift 0, shift 1
    for r in range(1, ROTATED_ROUNDS + 1):
        tries = []
        for B in best:
            for a, dx, dy in moves:
                C = _turn(a * da / 2 ** r) @ B
                C[:2, 2] += np.array([dx, dy]) * step / 2 ** r
                tries.append(C)
        sc = _nmi(mi.joints(np.stack(tries))).reshape(len(best), len(moves))
        best = [tries[i * len(moves) + int(np.argmax(sc[i]))] for i in range(len(best))]
    final = _nmi(mi.joints(np.stack(best)), 0.0)
    out: list[tuple] = []
    for i in np.argsort(final)[::-1]:                  # best first, each pose once
        V = best[i]
        deg = np.degrees(np.arctan2(V[1, 0], V[0, 0]))
        if any(abs((deg - o[4] + 180) % 360 - 180) < 360 / n / 2
               and np.linalg.norm(V[:2, 2] - o[3][:2, 2]) < step / 2 for o in out):
            continue
        out.append(("rotated", float(final[i]), f"turned by {deg:.0f}° and moved to "
                    f"({_mm_vector(V[:2, 2])}) mm", V, deg))
    return [o[:4] for o in out]


def _about_result(mi: MutualInformation, T: NDArray, L: float) -> tuple[float, list[tuple]]:
    """The result's score, and the best points of the grids of translations about the
    result (``"shifted"``) and about the identity (``"unrotated"``, climbed closer)."""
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


def _wrong_optimum(problem: _Problem, x: list[NDArray], margin: float = OPTIMUM_MARGIN
                   ) -> tuple[str, NDArray, NDArray, float] | None:
    """Why the result ``x`` looks like a wrong optimum, the point the warning names, the
    starts a second registration may take (the best point found, then the grid of turns'
    next ones, at most :data:`SECOND_STARTS`) and the result's own score; or None.

    Ranks grids of translations by the normalised MI of
    :func:`liegeo.registration.start.shifted_scores` (:data:`OPTIMUM_SAMPLES` voxels,
    downsampling :data:`OPTIMUM_FACTOR`): the result's matrix shifted
    (:data:`OPTIMUM_STEPS`); the unrotated grid about the identity (the ``"shift"``
    start's: a result turned into a wrong optimum is not beaten by shifts of itself);
    the result turned by 180° about the centre of its overlap
    (:data:`OPTIMUM_TURN_STEPS`; the principal axes' sign ambiguity); and in 2-D the
    grid of turns (:data:`ROTATED_ANGLES`). The last three grids' best points are
    climbed (:func:`liegeo.registration.start.refine_translation`). A point higher than
    the result by ``margin`` (:data:`OPTIMUM_MARGIN`) is reported (:func:`_warn` warns).
    Skipped for a first stage with no translation part (its groups cannot reach a
    shifted point).
    """
    if not problem.groups[0].has_translation:
        return None
    here, grids = _optimum_scores(problem, x)
    best = max(grids, key=lambda g: g[1])
    far = [g for g in grids if g[0] != "shifted"]
    tie = (any(g[0] == "rotated" for g in grids)
           and here < max(g[1] for g in far if g[0] != "rotated") + OPTIMUM_TIE)
    if not (best[1] > here + margin or tie):
        return None
    # the warning names the grids of translations first (their points are remedies
    # too), the grid of turns when only it beats the result; a second start takes the best
    _, top, where, better = max([g for g in grids if g[0] != "rotated"], key=lambda g: g[1])
    if not top > here + margin:
        _, top, where, better = best if best[1] > here + margin else max(
            far, key=lambda g: g[1])
    now = (f"is {here:.3f}" if np.isfinite(here) else f"cannot be ranked (it overlaps the "
           f"moving image less than {MIN_OVERLAP:.0%} as much as other points)")
    finds = ("finds" if top > here + margin
             else f"finds as much (within {OPTIMUM_TIE:g}) far from it:")
    starts = [g[3] for g in sorted(grids, key=lambda g: -g[1])
              if g is best or g[0] == "rotated"][:SECOND_STARTS]
    return (f"wrong optimum? the result's normalised MI {now}, a coarse search "
            f"{finds} {top:.3f} {where}"), better, starts, here


def _warn(problem: _Problem, found: tuple) -> str:
    """Warn (:class:`~liegeo.errors.WrongOptimumWarning`) of what :func:`_wrong_optimum`
    found, its point in ``init``'s coordinates; the message."""
    warning = WrongOptimumWarning(found[0], problem.reorder @ found[1])
    warnings.warn(warning, stacklevel=4)     # register → _checks or again._checked → here
    return str(warning)


def _mm(spacing: Sequence[float]) -> str:
    return "×".join(f"{s:g}" for s in spacing)


#: The scales :func:`_scale_difference` tries a volume-preserving result at: ±12 % in
#: 3 % steps, 16 evaluations of the finest level's MI at most. Measured with the fixed
#: image's moments: 4–9 ms on the 197×233 MNI slice, 20–32 ms on the MNI 2 mm volume, about
#: 5 % of an SE(n) registration. A scale change under ~1.5 % falls between the steps.
SCALE_STEPS = np.exp(np.linspace(-0.12, 0.12, 9))

#: :func:`_scale_difference` warns when a scaled candidate raises the finest level's MI
#: above the result's by this fraction of it. Measured (register's defaults; the CT, MNI T1
#: and BrainWeb T1 slices, T1/tissue and BrainWeb T1/PD pairs, moved by 5° and (3, −2) mm
#: and scaled by 1, 1.03, 1.05, 0.93): the 10 rigid pairs gain 0 (the result itself is the
#: best candidate), the 30 scaled ones 14–200 % with SE(2) and rigid+SL alike (an MNI
#: 2 mm crop: rigid 0, 5 % larger 213–232 % with SE(3), rigid+SL; the CT slice 5 % larger,
#: SE(2) on one level ×2 only: 8 %). rigid+SL's
#: SL stage stretches one axis and shrinks another; the isotropic scalings of that result
#: alone gained 0 on the CT slice, hence the second family of candidates. A result in a
#: wrong optimum can gain too (an SE(2) run left 88° off: 14 %), so the check runs only
#: when the wrong-optimum check finds nothing; it then warns of a scale all the same.
SCALE_MARGIN = 0.05


def _volume_preserving(groups: Sequence) -> bool:
    """Whether every stage's group preserves volume: ``det exp(X) = exp(tr X)``, so iff the
    generator of every coordinate (the group's ``hat`` of a unit vector) is traceless."""
    return all(abs(np.trace(g.hat(e))) <= 1e-12 for g in groups for e in np.eye(g.dim))


def _scaled_candidates(T: NDArray, c: NDArray) -> list[tuple[float, NDArray]]:
    """``(s, x ↦ s L (x − c) + T c)`` for each ``s ≠ 1`` of :data:`SCALE_STEPS`, with ``L``
    the result's linear part and, when that is not a rotation, also its nearest rotation
    (a similarity in place of a stretch that took up part of the scale)."""
    d = len(c)
    M = T[:d, :d]
    u, _, vt = np.linalg.svd(M)
    linear = [M] + ([u @ vt] if not np.allclose(u @ vt, M, atol=1e-9) else [])
    out = []
    for L in linear:
        for s in SCALE_STEPS[np.abs(np.log(SCALE_STEPS)) > 1e-12]:
            A = np.eye(d + 1)
            A[:d, :d] = s * L
            A[:d, d] = T[:d, :d] @ c + T[:d, d] - s * L @ c
            out.append((float(s), A))
    return out


def _scale_difference(problem: _Problem, x: list[NDArray]) -> str | None:
    """A warning naming ``affine`` (and its text) when a volume-preserving result ``x`` is
    clearly improved by a scale: the finest level's MI at :func:`_scaled_candidates` (about
    the fixed image's centre of mass), the best higher than the result's by
    :data:`SCALE_MARGIN` of it. None for groups that can scale."""
    if not _volume_preserving(problem.groups):
        return None
    mi = problem.evaluator(problem.finest_factor, True)
    T = functools.reduce(np.matmul, [problem.to_mm(k, e) for k, e in enumerate(x)])
    candidates = _scaled_candidates(T, image_moments(problem.fixed)[0])
    values = np.array([mi(A) for _, A in candidates])
    here, k = mi(T), int(np.nanargmax(values)) if np.isfinite(values).any() else 0
    if not (np.isfinite(here) and values[k] > here + SCALE_MARGIN * abs(here)):
        return None
    names, scale = "+".join(g.name for g in problem.groups), candidates[k][0]
    message = (f"the images differ in scale: the {names} result's MI {here:.3f} rises to "
               f"{values[k]:.3f} nats with the fixed image scaled by {scale:.3f}, which "
               f"{names} cannot do (it preserves volume); register with group 'affine' "
               "(every orientation-preserving affine map) or a Sim group")
    warnings.warn(ScaleDifferenceWarning(message, scale), stacklevel=4)
    return message


def _checks(problem: _Problem, x: list[NDArray]) -> str | None:
    """The checks with no second start (:func:`liegeo.registration.again._checked` is
    :func:`register`'s): :func:`_wrong_optimum` (warned, its reason; or None),
    then, if that finds nothing, :func:`_scale_difference` (a warning only: the result is
    the best map of the volume-preserving group asked for, and ``converged`` stays)."""
    found = _wrong_optimum(problem, x)   # a module global: a benchmark swaps in a timer
    if found is None:
        _scale_difference(problem, x)
        return None
    return _warn(problem, found)
