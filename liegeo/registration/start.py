"""Start transforms for :func:`liegeo.register`: centres, centres of mass, moments.

Nelder–Mead refines a start; it does not find a pose far away from it. Two
images of the same anatomy taken with different fields of view (an
off-centre crop, a larger scan) or turned by a large angle put the truth
outside the simplex's reach from the identity, and the search then ends,
silently, in a wrong optimum. :func:`initial_transform` gives a start near
the truth from the images alone, the way ITK's ``CenteredTransformInitializer``
(``GEOMETRY`` / ``MOMENTS``) and elastix's ``AutomaticTransformInitialization``
do.

Conventions are those of :mod:`liegeo.warp`: physical coordinates in mm along
the array axes with the origin at each image's array centre, and the returned
matrix ``T`` maps **fixed** coordinates to **moving** ones, so that
``warp(moving, T, reference=fixed)`` is the moving image brought onto the
fixed one and ``register(fixed, moving, "SE2", init=T)`` starts from it.

Moments
-------
With intensity weights ``w(x) ≥ 0`` (the intensity above the image's
background, :func:`image_moments`), the centre of mass is ``c = Σ w x / Σ w`` and the second moments
``C = Σ w (x − c)(x − c)ᵀ / Σ w = U Λ Uᵀ`` (``U`` the principal axes). If the
moving image is the fixed one turned by ``R`` and moved, ``C_m = R C_f Rᵀ``,
so ``R = U_m S U_fᵀ`` for a diagonal ``S`` of signs ±1 — the axes' directions
are not fixed by the moments. Of the ``2^d`` sign choices, the ``2^(d−1)``
with ``det R = +1`` are proper rotations (2 in 2-D, 4 in 3-D); each is tried,
together with the rotation the files give (``how="centre"``'s: ``R = I`` for two
images whose axes lie along the same world directions; the centre of mass alone, the
safe choice when the axes are ill-defined because two moments are nearly equal), and
the one of highest (normalised) mutual information is kept.

Fields of view
--------------
Moments see only what is in the field of view: when the moving image is a
crop of the anatomy the fixed image shows whole, its centre of mass is that
of the part cropped, tens of mm from the anatomy's. ``how="shift"`` does not
rely on it: it ranks a coarse grid of pure translations (± the fixed RMS
radius, 81 points in 2-D, 125 in 3-D, on 4× coarser images) by normalised MI,
in 9 ms on the slices and 52 ms on the 128×128×70 MNI crop. ``how="search"``
ranks a grid of rotations and translations the same way (0.3–0.5 s in 2-D, 2–4 s
in 3-D). Measured (off-centre crops, 55–85 % of the size: 24 of the CT and MRI
slices, 6 of the MNI 2 mm volume; success = registration error < 1 mm and
0.5°, ``benchmarks/bench_initialise.py``), 2-D / 3-D: ``"identity"`` 14/24, 5/6;
``"moments"`` 12/24, 2/6; ``"shift"`` 23/24, 6/6; ``"search"`` 24/24, 2/6 (its
3-D rotation grid picks wrong turns of a crop); :func:`liegeo.register`'s
default, ``("shift", "moments")``, 24/24 and 6/6 (the old default ``("identity",
"moments")``: 17/24, 5/6). With the whole anatomy in both images and large
rotations, ``"moments"`` suffices (60–90° in 2-D and 3-D).
"""

from __future__ import annotations

import itertools

import numpy as np
from numpy.typing import NDArray

from liegeo.image import Image, as_image
from liegeo.mutual_information import MutualInformation, entropies_from_joint
from liegeo.registration.pyramid import downsample, rms_radius
from liegeo.registration.stopping import axis_sums
from liegeo.world import scanner_start

#: Background level of :func:`image_moments`: this percentile of the valid
#: intensities (the image minimum is not robust: a cubic resampling leaves
#: ringing below the background — the MNI T1 volume turned by 90° has 24 % of
#: its voxels below 0, down to −23 — and weights ``I − min`` then gave every
#: background voxel weight 23, doubling the second moments).
BACKGROUND_PERCENTILE = 1.0

#: Voxels within this fraction of the intensity range above the background
#: weigh nothing in :func:`image_moments` (background, noise, ringing).
MASS_FLOOR = 0.05

#: :func:`image_moments` reads every k-th voxel along each axis, the smallest k
#: that leaves at most this many: a start needs the centre and the axes to well
#: under a voxel, not exactly (the registration refines them), and on the
#: 128×128×70 crop (k = 2) that cut the moments from 0.16 to 0.03 s.
MOMENT_VOXELS = 2 ** 18

#: The ways :func:`initial_transform` knows, in increasing order of work (in 3-D
#: "shift" costs more than "moments": 52 against 28 ms on the MNI crop).
HOW = ("identity", "centre", "scanner", "centre-of-mass", "moments", "shift", "search")

#: Fixed voxels sampled to compare candidate starts: the candidates differ by
#: tens of degrees or mm, which 4096 voxels tell apart (the registration itself
#: uses 2¹⁴–2¹⁵), at well under a millisecond a candidate.
CANDIDATE_SAMPLES = 4096

#: Histogram bins of that comparison: half of :func:`liegeo.register`'s 32, so
#: that the ~2000 voxels of a half-overlapping candidate still fill the
#: 16×16 joint histogram (an estimate from few voxels per bin is biased up).
CANDIDATE_BINS = 16

#: Candidates whose overlap with the moving image is below this fraction of the
#: best candidate's are not ranked: MI over a sliver of the image can be high
#: by chance.
MIN_OVERLAP = 0.5

#: ``how="shift"`` ranks translations on images downsampled by this factor (at most;
#: less if an axis would keep fewer than :data:`SHIFT_MIN_VOXELS`): a grid L/4 apart
#: needs a basin that wide, and a 4× coarser image costs 16× (2-D) to 64× (3-D) less.
SHIFT_FACTOR = 4
SHIFT_MIN_VOXELS = 16

#: Fixed voxels sampled to rank the ``how="shift"`` grid: its points are tens of mm
#: apart, and 1024 voxels tell them apart at ~0.1 ms a point (2-D, numpy).
SHIFT_SAMPLES = 1024

#: ``how="shift"``: ``2k+1`` translations per axis, ``L / k`` apart (``L`` the fixed
#: RMS radius, ±L in all): 81 points in 2-D (≈ 18 mm apart on the slices), 125 in 3-D.
SHIFT_STEPS = {2: 4, 3: 2}

#: ``how="shift"`` ranks only translations overlapping the moving image at least this
#: fraction as much as the best-overlapping one: normalised MI rises where background
#: meets background (few voxels, a biased estimate). Measured, ``how="shift"`` alone on
#: the off-centre crops (benchmarks/bench_initialise.py): with :data:`MIN_OVERLAP`
#: (0.5) 21/24 in 2-D, 5/6 in 3-D, each failure a grid point 60–130 mm off at overlap
#: ratio 0.50–0.57; with 0.6 21/24; with 0.7 23/24 and 6/6.
SHIFT_MIN_OVERLAP = 0.7

#: :func:`refine_translation`: grids of half, then a quarter of the coarse spacing
#: (≈ 9 then 4.5 mm on the slices), ``3^d`` points each.
REFINE_ROUNDS = 2

#: ``how="search"``: rotations kept from the first pass for the translation grid.
SEARCH_KEEP = 3

#: ``how="search"``: the translation grid has ``2k+1`` points per axis, ``L / k``
#: apart (``L`` the fixed RMS radius): k = 8 in 2-D (289 points, ≈ 9 mm apart
#: on the 200×200 CT slice), k = 3 in 3-D (343 points). Measured for the whole
#: search: 0.3–0.5 s on 2-D slices, 3–4 s on a 122×140×118 volume.
SEARCH_STEPS = {2: 8, 3: 3}

#: ``how="search"`` ranks on images downsampled (and smoothed) by this factor.
SEARCH_FACTOR = 2

#: ``how="search"`` in 2-D: rotations every 360/36 = 10° about the centres of
#: mass. Half the spacing, 5°, is well inside the registration's capture range.
SEARCH_ANGLES_2D = 36

#: ``how="search"`` in 3-D: this many rotations, the 24 of the cube's symmetry
#: group and the rest uniformly random (seeded), about the centres of mass.
#: Measured: for 400 random rotations the nearest of these 1000 is a median
#: 14°, at most 30°, away (95 % within 23°) — inside the registration's
#: capture range — at about a second for the whole first pass.
SEARCH_ROTATIONS_3D = 1000


def initial_transform(fixed: Image, moving: Image, how: str = "moments", fast: bool = False
                      ) -> NDArray[np.float64]:
    """A fixed→moving start transform for :func:`liegeo.register`, from the images alone.

    Parameters
    ----------
    fixed, moving : Image
        2-D or 3-D images of the same dimension ``d`` (shapes and spacings may
        differ). Intensities are used as mass above each image's minimum, so
        the background should be the darkest tissue (air in CT, MRI).
    how : {"identity", "centre", "scanner", "centre-of-mass", "moments", "shift", "search"}
        * ``"identity"``: ``I`` (the array centres together, the array axes matched).
        * ``"centre"``: the array centres together, the axes turned as the files orient
          them (:func:`liegeo.world.scanner_start`: the rotation nearest
          ``direction_m⁻¹ direction_f``; the identity for axes along the same directions).
        * ``"scanner"``: the files' placement trusted as it is: fixed and moving world
          points coincide (rotation part made orthonormal) — as a viewer overlays them.
        * ``"centre-of-mass"``: the translation taking the fixed image's
          centre of mass to the moving image's, axes as ``"centre"`` turns them.
        * ``"moments"``: centre of mass plus the rotation taking the fixed
          principal axes to the moving ones; the sign ambiguity of the axes
          (2 proper choices in 2-D, 4 in 3-D) and ``"centre"``'s rotation are
          decided by the highest mutual information (module docstring).
        * ``"shift"``: ``"centre"`` with the translation of highest normalised MI
          on a coarse grid spanning ± the fixed RMS radius (:func:`shift_search`) —
          for another field of view, where the centres of mass mislead.
        * ``"search"``: the moments' candidates plus a coarse grid of
          rotations about the centres of mass (every 10° in 2-D,
          :data:`SEARCH_ROTATIONS_3D` rotations in 3-D), the best MI kept —
          for images whose principal axes say nothing (round anatomy) or
          mislead (other fields of view).
    fast : bool
        Rank the candidates by the compiled MI kernel (``MutualInformation(fast=True)``,
        3× faster): worth it once loaded (:func:`liegeo.register` passes it then).

    Returns
    -------
    ndarray, shape ``(d+1, d+1)``
        Homogeneous rigid motion ``[[R, t], [0, 1]]``, ``R`` a proper rotation,
        ``t`` in mm, mapping fixed physical coordinates to moving ones
        (:mod:`liegeo.warp`): pass it as ``register(..., init=T)``.

    Raises
    ------
    ValueError
        Unknown ``how``, images of different dimension, or an image with no mass
        (constant on its valid voxels).

    Examples
    --------
    >>> import numpy as np
    >>> a = np.zeros((40, 40)); a[5:15, 10:30] = 1.0
    >>> b = np.zeros((40, 50)); b[20:30, 12:32] = 1.0
    >>> initial_transform(Image(a), Image(b), "centre-of-mass")[:2, 2]
    array([15., -3.])
    """
    if how not in HOW:
        raise ValueError(f"how must be one of {list(HOW)}, got {how!r}")
    fixed, moving = as_image(fixed, name="fixed"), as_image(moving, name="moving")
    if fixed.ndim != moving.ndim:
        raise ValueError(f"fixed image {fixed.name!r} is {fixed.ndim}-D but moving image "
                         f"{moving.name!r} is {moving.ndim}-D")
    d = fixed.ndim
    if how == "identity":
        return np.eye(d + 1)
    if how == "scanner":
        return scanner_start(fixed, moving, "identity")
    centre = scanner_start(fixed, moving, "centre")
    if how == "centre":
        return centre
    if how == "shift":
        return shift_search(fixed, moving, fast=fast, centre=centre)
    c_f, cov_f = image_moments(fixed)
    c_m, cov_m = image_moments(moving)
    if how == "centre-of-mass":
        return _rigid(centre[:d, :d], c_f, c_m)
    rotations = [centre[:d, :d], *principal_axis_rotations(cov_f, cov_m)]
    if how == "moments":
        return _best_by_mi(fixed, moving, [_rigid(R, c_f, c_m) for R in rotations], fast)
    return coarse_search(fixed, moving, rotations, _rotation_grid(d), c_f, c_m, fast)


def _every_kth(image: Image) -> tuple[NDArray, NDArray[np.bool_], int]:
    """The image read on every k-th voxel along each axis (k the smallest leaving at most
    :data:`MOMENT_VOXELS`), its valid finite voxels, and k."""
    k = 1
    while np.prod([-(-n // k) for n in image.shape]) > MOMENT_VOXELS:
        k += 1
    every = (slice(None, None, k),) * image.ndim
    a = np.asarray(image.array)[every]
    valid = np.isfinite(a) if image.valid is None else image.valid[every] & np.isfinite(a)
    return a, valid, k


def mass_threshold(image: Image) -> tuple[float, float]:
    """The background level ``b`` and the level ``t`` above which a voxel carries mass.

    ``b`` is the :data:`BACKGROUND_PERCENTILE` th percentile of the valid
    intensities (read on every k-th voxel as :func:`image_moments` reads them),
    ``t = b + MASS_FLOOR · (max − b)``.

    Examples
    --------
    >>> img = Image(np.r_[np.zeros(90), np.full(10, 100.0)].reshape(10, 10))
    >>> mass_threshold(img)
    (0.0, 5.0)
    """
    _, hi = image.intensity_range()                  # refuses a constant image, by name
    a, valid, _ = _every_kth(image)
    lo = float(np.percentile(a[valid], BACKGROUND_PERCENTILE))
    return lo, lo + MASS_FLOOR * (hi - lo)


def foreground(image: Image) -> NDArray[np.bool_]:
    """The valid voxels brighter than :func:`mass_threshold`'s ``t``, shape ``image.shape``.

    :func:`liegeo.register` draws its finest level's fixed samples among them.
    """
    _, t = mass_threshold(image)
    with np.errstate(invalid="ignore"):
        inside = np.asarray(image.array) > t                  # NaN: False
    return inside if image.valid is None else inside & image.valid


def image_moments(image: Image) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Centre of mass and second central moments of an image, intensity-weighted.

    Parameters
    ----------
    image : Image
        Weights are ``intensity − b`` over the valid voxels brighter than ``t``
        (:func:`mass_threshold`: ``b`` the background, the
        :data:`BACKGROUND_PERCENTILE` th percentile, ``t = b + MASS_FLOOR · (max − b)``);
        other voxels weigh 0. Images of more than :data:`MOMENT_VOXELS` voxels are
        read on every k-th voxel along each axis.

    Returns
    -------
    centre : ndarray, shape ``(d,)``
        mm, in the image's physical coordinates (:mod:`liegeo.warp`).
    covariance : ndarray, shape ``(d, d)``
        mm², ``Σ w (x − c)(x − c)ᵀ / Σ w``.

    Raises
    ------
    ValueError
        The image is constant on its valid voxels (no mass).

    Notes
    -----
    The sums are separable on the grid (:func:`~liegeo.registration.stopping.axis_sums`):
    the weights summed over the other axis per pair of axes, then the centred
    coordinates of each axis applied to those, with no coordinate array per voxel.
    """
    lo, t = mass_threshold(image)
    a, valid, k = _every_kth(image)
    with np.errstate(invalid="ignore"):
        w = np.where(valid & (a > t), a.astype(np.float64) - lo, 0.0)    # NaN: weight 0
    pairs, lines = axis_sums(w, np.float64)
    total = lines[0].sum()
    if not total > 0:
        raise ValueError(f"image {image.name!r} has no mass above its background "
                         f"({BACKGROUND_PERCENTILE:g}th percentile {lo:g})")
    # mm coordinates of the voxels read along each axis, centred on the centre of mass
    x = [(k * np.arange(m) - (n - 1) / 2) * s
         for m, n, s in zip(a.shape, image.shape, image.spacing, strict=True)]
    centre = np.array([xi @ line for xi, line in zip(x, lines, strict=True)]) / total
    u = [xi - c for xi, c in zip(x, centre, strict=True)]
    covariance = np.empty((image.ndim, image.ndim))
    for (i, j), p in pairs.items():
        covariance[i, j] = covariance[j, i] = u[i] @ p @ u[j] / total
    for i, line in enumerate(lines):
        covariance[i, i] = (u[i] * u[i]) @ line / total
    return centre, covariance


def principal_axis_rotations(cov_fixed: NDArray, cov_moving: NDArray) -> list[NDArray]:
    """The proper rotations ``R = U_m S U_fᵀ`` taking fixed principal axes to moving ones.

    Parameters
    ----------
    cov_fixed, cov_moving : ndarray, shape ``(d, d)``
        Second central moments (symmetric, mm²).

    Returns
    -------
    list of ndarray, shape ``(d, d)``
        The ``2^(d−1)`` sign choices ``S`` with ``det R = +1`` (2 in 2-D, 4 in 3-D).
    """
    _, u_f = np.linalg.eigh(cov_fixed)              # ascending eigenvalues: axes paired
    _, u_m = np.linalg.eigh(cov_moving)
    d = len(cov_fixed)
    out = []
    for signs in itertools.product((1.0, -1.0), repeat=d):
        R = u_m @ np.diag(signs) @ u_f.T
        if np.linalg.det(R) > 0:
            out.append(R)
    return out


def _rigid(R: NDArray, c_fixed: NDArray, c_moving: NDArray) -> NDArray[np.float64]:
    """``x ↦ R (x − c_fixed) + c_moving`` as a homogeneous matrix."""
    d = len(R)
    T = np.eye(d + 1)
    T[:d, :d] = R
    T[:d, d] = c_moving - R @ c_fixed
    return T


def _rotation_grid(d: int) -> list[NDArray]:
    """The coarse rotations of ``how="search"`` (see :data:`SEARCH_ANGLES_2D`, ``..._3D``)."""
    if d == 2:
        out = []
        for a in 2 * np.pi * np.arange(1, SEARCH_ANGLES_2D) / SEARCH_ANGLES_2D:
            c, s = np.cos(a), np.sin(a)
            out.append(np.array([[c, -s], [s, c]]))
        return out
    from scipy.spatial.transform import Rotation

    cube = Rotation.create_group("O").as_matrix()
    rest = Rotation.random(SEARCH_ROTATIONS_3D - len(cube), random_state=0).as_matrix()
    return list(cube) + list(rest)


def _candidate_mi(fixed: Image, moving: Image, fast: bool) -> MutualInformation:
    """The cheap MI used to rank candidate starts (see :data:`CANDIDATE_SAMPLES`), with the
    compiled kernel or numpy."""
    return MutualInformation(fixed, moving, bins=CANDIDATE_BINS, order=1,
                             sampling=CANDIDATE_SAMPLES, seed=0, fast=fast)


def _scores(mi: MutualInformation, candidates: list[NDArray],
            min_overlap: float = MIN_OVERLAP) -> NDArray[np.float64]:
    """Normalised MI ``(H(F) + H(M)) / H(F, M)`` of each candidate (Studholme et al. 1999).

    Candidates overlap the moving image by different amounts, and plain MI
    estimated from fewer voxels is biased upwards, so it favours small
    overlaps; the normalised form is far less sensitive to the overlap.
    Candidates overlapping less than ``min_overlap`` of the largest overlap
    among them score ``−inf``.
    """
    joints = mi.joints(np.stack(candidates))
    # a joint histogram's total is the number of samples inside (each adds 1): the
    # overlap, without a second pass over the samples
    overlap = np.array([j.sum() for j in joints])
    keep = overlap >= min_overlap * overlap.max()
    out = np.full(len(candidates), -np.inf)
    for i in np.flatnonzero(keep):
        ha, hb, hab = entropies_from_joint(joints[i])
        out[i] = (ha + hb) / hab
    return out


def _best_by_mi(fixed: Image, moving: Image, candidates: list[NDArray], fast: bool
                ) -> NDArray[np.float64]:
    """The candidate fixed→moving matrix of highest MI (``fast``: the compiled kernel)."""
    scores = _scores(_candidate_mi(fixed, moving, fast), candidates)
    return np.array(candidates[int(np.argmax(scores))])


def coarse_factor(fixed: Image, moving: Image, factor: int) -> int:
    """``factor``, halved while an axis of either image would keep fewer than
    :data:`SHIFT_MIN_VOXELS` voxels (1 at least)."""
    f = factor
    while f > 1 and min(fixed.shape + moving.shape) < f * SHIFT_MIN_VOXELS:
        f //= 2
    return f


def coarse_mi(fixed: Image, moving: Image, samples: int, *, fast: bool = False,
              mask: NDArray | None = None) -> MutualInformation:
    """The cheap MI that ranks a coarse grid of candidates, on images already downsampled.

    Parameters
    ----------
    fixed, moving : Image
        Coarse images (:func:`liegeo.registration.pyramid.downsample` by :func:`coarse_factor`).
    samples : int
        Fixed voxels sampled (seed 0); :data:`CANDIDATE_BINS` bins, linear interpolation.
    fast : bool
        The compiled kernel (``MutualInformation(fast=True)``): worth it once loaded.
    mask : ndarray of bool, optional
        Fixed voxels eligible, shape ``fixed.shape``.
    """
    return MutualInformation(fixed, moving, bins=CANDIDATE_BINS, order=1, sampling=samples,
                             seed=0, fast=fast, mask=mask)


def shifted_scores(mi: MutualInformation, centres: NDArray, L: float, k: int,
                   min_overlap: float = MIN_OVERLAP
                   ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Normalised MI of each centre matrix with its translation moved over a ``(2k+1)^d`` grid.

    Parameters
    ----------
    mi : MutualInformation
        The ranking MI (:func:`coarse_mi`).
    centres : ndarray, shape ``(d+1, d+1)`` or ``(m, d+1, d+1)``
        Fixed→moving matrices (mm) at the grids' centres.
    L : float
        Half a grid's width (mm); points ``L / k`` apart.
    k : int
        Points each side of the centre, per axis.
    min_overlap : float
        Points overlapping the moving image less than this fraction of the
        best-overlapping point of all grids score ``−inf`` (:func:`_scores`).

    Returns
    -------
    offsets : ndarray, shape ``(n, d)``, ``n = (2k+1)^d``
        The translations added (mm); the centre, 0, is row ``n // 2``.
    scores : ndarray, shape ``(m, n)`` (``(n,)`` for one centre)
        As :func:`_scores`.
    """
    centres = np.asarray(centres, dtype=float)
    one = centres.ndim == 2
    centres = centres.reshape(-1, *centres.shape[-2:])
    d = centres.shape[-1] - 1
    offsets = np.array(list(itertools.product(range(-k, k + 1), repeat=d))) * L / k
    candidates = np.repeat(centres, len(offsets), axis=0)
    candidates[:, :d, d] += np.tile(offsets, (len(centres), 1))
    scores = _scores(mi, list(candidates), min_overlap).reshape(len(centres), len(offsets))
    return offsets, scores[0] if one else scores


def refine_translation(mi: MutualInformation, T: NDArray, step: float,
                       rounds: int = REFINE_ROUNDS) -> tuple[NDArray[np.float64], float]:
    """Hill-climb ``T``'s translation on ``3^d`` grids of halving steps; the best kept.

    Parameters
    ----------
    mi : MutualInformation
        The ranking MI (:func:`coarse_mi`).
    T : ndarray, shape ``(d+1, d+1)``
        Fixed→moving start matrix (mm).
    step : float
        The spacing (mm) of the grid ``T`` was picked from; the rounds use
        ``step / 2``, ``step / 4``, …
    rounds : int
        Grids to climb.

    Returns
    -------
    T : ndarray, shape ``(d+1, d+1)``
        The best point found (``T`` itself if none beats it).
    score : float
        Its normalised MI (:func:`_scores`).
    """
    best = np.asarray(T, dtype=float)
    for r in range(1, rounds + 1):
        offsets, scores = shifted_scores(mi, best, step / 2 ** r, 1)
        best = best_shift(best, offsets, scores)
    return best, float(np.max(scores))


def best_shift(T: NDArray, offsets: NDArray, scores: NDArray) -> NDArray[np.float64]:
    """``T`` ``(d+1, d+1)`` with the offset of highest score added to its translation
    (a new matrix; ``offsets`` and ``scores`` as :func:`shifted_scores` gives them)."""
    B = np.array(T, dtype=float)
    B[:-1, -1] += offsets[int(np.argmax(scores))]
    return B


def shift_search(fixed: Image, moving: Image, coarse: tuple[Image, Image] | None = None,
                 fast: bool = False, centre: NDArray | None = None) -> NDArray[np.float64]:
    """The translation of highest normalised MI on a coarse grid (``how="shift"``).

    A grid of :data:`SHIFT_STEPS` translations spanning ± the fixed RMS radius ``L``,
    ranked on images downsampled by :data:`SHIFT_FACTOR` (:data:`SHIFT_SAMPLES`
    voxels, points overlapping less than :data:`SHIFT_MIN_OVERLAP` of the best
    left out): for another field of view of the same anatomy, where the centres of
    mass mislead, at a few percent of a registration's cost. Its centre point is
    ``centre``.

    Parameters
    ----------
    fixed, moving : Image
        2-D or 3-D, same dimension ``d``.
    coarse : (Image, Image), optional
        Both images already downsampled by ``coarse_factor(fixed, moving, SHIFT_FACTOR)``
        (:func:`liegeo.register` shares them with its wrong-optimum check; the
        smoothing is most of the cost in 3-D).
    fast : bool
        Rank with the compiled MI kernel.
    centre : ndarray, shape ``(d+1, d+1)``, optional
        The grid's centre point, fixed→moving (mm); default the identity
        (:func:`initial_transform` passes its ``"centre"``: the files' rotation).

    Returns
    -------
    ndarray, shape ``(d+1, d+1)``
        ``centre`` with ``t`` (mm) added to its translation (fixed→moving).
    """
    d = fixed.ndim
    centre = np.eye(d + 1) if centre is None else np.asarray(centre, dtype=float)
    if coarse is None:
        f = coarse_factor(fixed, moving, SHIFT_FACTOR)
        coarse = downsample(fixed, f), downsample(moving, f)
    mi = coarse_mi(*coarse, SHIFT_SAMPLES, fast=fast)
    offsets, scores = shifted_scores(mi, centre, rms_radius(fixed), SHIFT_STEPS[d],
                                     SHIFT_MIN_OVERLAP)
    return best_shift(centre, offsets, scores)


def coarse_search(fixed: Image, moving: Image, rotations: list[NDArray], grid: list[NDArray],
                  c_fixed: NDArray, c_moving: NDArray, fast: bool = False
                  ) -> NDArray[np.float64]:
    """Best-MI rigid motion over rotations about the centres of mass and a translation grid.

    1. Every rotation ``R`` of ``grid`` as ``x ↦ R (x − c_fixed) + c_moving``;
       the :data:`SEARCH_KEEP` best by MI are kept, with all of ``rotations``
       (``"centre"``'s rotation and the moments' choices).
    2. For each kept rotation, its translation moved over a grid of
       :data:`SEARCH_STEPS` ``(2k+1)^d`` points spaced ``L / k`` on each side
       (``L`` the fixed image's RMS radius, mm) — the centres of mass of two
       fields of view of the same anatomy can be tens of mm apart.
    3. All rotations again about the best point found, the best kept.

    MI is that of :data:`CANDIDATE_SAMPLES` voxels of both images smoothed and
    downsampled by :data:`SEARCH_FACTOR` (a coarse grid needs a wide basin).

    Parameters
    ----------
    fixed, moving : Image
    rotations : list of ndarray, shape ``(d, d)``
        Rotations that always get the translation grid.
    grid : list of ndarray, shape ``(d, d)``
        Rotations ranked first, the best :data:`SEARCH_KEEP` getting the grid.
    c_fixed, c_moving : ndarray, shape ``(d,)``
        The centres of mass (mm), as :func:`image_moments` gives them.
    fast : bool
        Rank with the compiled MI kernel.

    Returns
    -------
    ndarray, shape ``(d+1, d+1)``
        Fixed→moving rigid motion (mm).
    """
    d = fixed.ndim
    mi = _candidate_mi(downsample(fixed, SEARCH_FACTOR), downsample(moving, SEARCH_FACTOR),
                       fast)
    first = [_rigid(R, c_fixed, c_moving) for R in grid]
    kept = [_rigid(R, c_fixed, c_moving) for R in rotations]
    kept += [first[i] for i in np.argsort(_scores(mi, first))[::-1][:SEARCH_KEEP]]
    offsets, scores = shifted_scores(mi, np.stack(kept), rms_radius(fixed), SEARCH_STEPS[d])
    i = int(np.argmax(scores)) // len(offsets)                  # the kept start of the best
    best = best_shift(kept[i], offsets, scores[i])
    # the point of the moving image the best motion takes the fixed centre of mass to
    c_best = best[:d, :d] @ c_fixed + best[:d, d]
    last = [best] + [_rigid(R, c_fixed, c_best) for R in rotations + grid]
    return np.array(last[int(np.argmax(_scores(mi, last)))])


__all__ = ["HOW", "foreground", "image_moments", "initial_transform", "mass_threshold",
           "principal_axis_rotations"]
