"""Mutual information of two images from their joint intensity histogram (MATH.md §4).

With ``bins`` equal-width bins over each image's intensity range, the joint
histogram of the voxel pairs gives probabilities ``p(a, b)`` and marginals
``p(a)``, ``p(b)``; then (paper eqs. 43–47, natural logarithms, so in nats)

* ``H(A) = −Σ p(a) log p(a)``                      (43)
* ``H(A, B) = −Σ p(a, b) log p(a, b)``
* ``I(A, B) = H(A) + H(B) − H(A, B)``              (44)–(47)
* normalised MI (Studholme): ``(H(A) + H(B)) / H(A, B)``, between 1 and 2.

The histogram is one :func:`numpy.bincount` of the fused bin index
``bins · i_a + i_b`` (5–6× faster than :func:`numpy.histogram2d`). Voxels
outside ``mask`` or with a non-finite value in either image are left out,
so a warped image whose outside voxels are NaN (:func:`liegeo.warp.warp`)
can be passed directly.

:class:`MutualInformation` is the registration hot path: it bins the fixed
image once, and each call only resamples the moving image at the chosen
voxels and counts.
"""

from __future__ import annotations

import functools
import warnings
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from liegeo.image import Image, NonFiniteVoxelsWarning, as_image
from liegeo.parallel import in_parallel, threads
from liegeo.validation import (
    check_bins,
    check_mask,
    check_matrix,
    check_order,
    check_same_ndim,
    check_sampling,
)


def bin_index(values: NDArray, lo: float, hi: float, bins: int) -> NDArray[np.intp]:
    """Equal-width bin of each value over ``[lo, hi]``, clipped to ``0 … bins − 1``.

    Values outside the range (cubic interpolation overshoots a little) go to
    the first or last bin.
    """
    scale = bins / (hi - lo)
    idx = ((values - lo) * scale).astype(np.intp)
    np.clip(idx, 0, bins - 1, out=idx)
    return idx


#: Names of the joint-histogram estimators of :class:`MutualInformation`.
HISTOGRAMS = ("plain", "parzen")


def check_histogram(histogram: object) -> str:
    """``histogram`` if it names an estimator of :data:`HISTOGRAMS`, else ``ValueError``."""
    if not isinstance(histogram, str) or histogram not in HISTOGRAMS:
        raise ValueError(f"histogram must be one of {', '.join(map(repr, HISTOGRAMS))}, "
                         f"got {histogram!r}")
    return histogram


def parzen_weights(values: NDArray, lo: float, hi: float, bins: int
                   ) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
    """Cubic B-spline Parzen window of each value over ``bins`` equal bins of ``[lo, hi]``.

    With the bin coordinate ``x = (v − lo) · bins / (hi − lo)`` and bin ``k``
    centred at ``k + ½``, value ``v`` puts ``β³(x − k − ½)`` into bin ``k``
    (``β³`` the cubic B-spline, support ``(−2, 2)``, partition of unity);
    the taps beyond either end go to the end bin, so each value adds exactly
    1 in all. The weights are C² in ``v`` (Thévenaz & Unser 2000; Mattes et
    al. 2003), so a histogram of them is smooth in the pose, where plain
    bins make a staircase.

    Parameters
    ----------
    values : ndarray, shape ``(N,)``
    lo, hi : float
        The intensity range; ``lo`` and ``bins / (hi − lo)`` are rounded to
        float32 first, as the plain bins and the fused kernel do.
    bins : int

    Returns
    -------
    idx : ndarray of intp, shape ``(4, N)``
        The four bins each value reaches (clipped to ``0 … bins − 1``).
    weights : ndarray of float64, shape ``(4, N)``
        Their weights; each column sums to 1.
    """
    lo32, scale32 = np.float32(lo), np.float32(bins / (hi - lo))
    x = (np.asarray(values, np.float32).astype(np.float64) - float(lo32)) * float(scale32)
    u = np.clip(np.nan_to_num(x, nan=-2.0), -2.0, bins + 2.0) - 0.5   # beyond: all in an end bin
    f = np.floor(u)
    t = u - f
    s = 1.0 - t
    weights = np.stack([s ** 3 / 6.0, (3.0 * t ** 3 - 6.0 * t ** 2 + 4.0) / 6.0,
                        (-3.0 * t ** 3 + 3.0 * t ** 2 + 3.0 * t + 1.0) / 6.0, t ** 3 / 6.0])
    idx = f.astype(np.intp)[None, :] + np.arange(-1, 3)[:, None]
    np.clip(idx, 0, bins - 1, out=idx)
    return idx, weights


def parzen_joint_histogram(ia: NDArray[np.intp], values: NDArray, lo: float, hi: float,
                           bins: int) -> NDArray[np.float64]:
    """Joint histogram ``(bins, bins)``: fixed bins ``ia`` × the Parzen window of ``values``.

    The fixed image's side is its plain bin (zero-order window: the fixed
    samples do not move); the moving side is :func:`parzen_weights`.
    """
    idx, weights = parzen_weights(values, lo, hi, bins)
    flat = (np.asarray(ia, np.intp)[None, :] * bins + idx).ravel()
    return np.bincount(flat, weights=weights.ravel(), minlength=bins * bins).reshape(bins, bins)


def _entropy(counts: NDArray) -> float:
    """Entropy in nats of a histogram of counts or weights (zero bins contribute nothing)."""
    c = counts[counts > 0].astype(float, copy=False)
    n = c.sum()
    return float(np.log(n) - np.dot(c, np.log(c)) / n)


def joint_histogram(ia: NDArray[np.intp], ib: NDArray[np.intp], bins: int) -> NDArray[np.intp]:
    """Joint histogram ``(bins, bins)`` of paired bin indices, one fused ``bincount``."""
    return np.bincount(ia * bins + ib, minlength=bins * bins).reshape(bins, bins)


def entropies_from_joint(joint: NDArray) -> tuple[float, float, float]:
    """``(H(A), H(B), H(A, B))`` in nats, eq. (43), from a joint histogram of counts."""
    if not joint.any():
        raise ValueError("no voxel pairs to build a histogram from (empty overlap)")
    return _entropies(joint)


def _entropies(joint: NDArray) -> tuple[float, float, float]:
    """:func:`entropies_from_joint` of a joint histogram known to hold a sample."""
    return _entropy(joint.sum(axis=1)), _entropy(joint.sum(axis=0)), _entropy(joint)


def entropies_from_indices(ia: NDArray[np.intp], ib: NDArray[np.intp],
                           bins: int) -> tuple[float, float, float]:
    """``(H(A), H(B), H(A, B))`` in nats from paired bin indices ``(N,)`` each."""
    return entropies_from_joint(joint_histogram(ia, ib, bins))


def _pairs(a: Image | ArrayLike, b: Image | ArrayLike,
           mask: ArrayLike | None) -> tuple[NDArray, NDArray]:
    """The valid voxel pairs of ``a`` and ``b`` as two flat float arrays."""
    a_arr = a.array if isinstance(a, Image) else np.asarray(a, dtype=float)
    b_arr = b.array if isinstance(b, Image) else np.asarray(b, dtype=float)
    if a_arr.shape != b_arr.shape:
        raise ValueError(f"images must have the same shape, got {a_arr.shape} and {b_arr.shape}")
    keep = np.isfinite(a_arr) & np.isfinite(b_arr)
    if not keep.all():  # only plain arrays get here with NaN: an Image masks them itself
        warnings.warn(f"{keep.size - int(keep.sum())} of {keep.size} voxel pairs are NaN or "
                      "inf; they are left out of the histogram", NonFiniteVoxelsWarning,
                      stacklevel=3)
    for img in (a, b):
        if isinstance(img, Image) and img.valid is not None:
            keep &= img.valid
    mask = check_mask(mask, a_arr.shape, "images have shape")
    if mask is not None:
        keep &= mask
    if not keep.any():
        raise ValueError("no voxel is valid in both images (and the mask)")
    return a_arr[keep], b_arr[keep]


def _range(values: NDArray, which: str) -> tuple[float, float]:
    lo, hi = float(values.min()), float(values.max())
    if not hi > lo:
        raise ValueError(f"image {which} is constant ({lo:g}) over the voxels used; "
                         "mutual information carries no information")
    return lo, hi


def entropies(a: Image | ArrayLike, b: Image | ArrayLike, bins: int = 32,
              mask: ArrayLike | None = None) -> tuple[float, float, float]:
    """Marginal and joint entropies ``(H(A), H(B), H(A, B))`` in nats, eq. (43).

    Parameters
    ----------
    a, b : Image or array_like, same shape
        The two images; each is binned over its own intensity range on the
        voxels used.
    bins : int
        Number of equal-width intensity bins per image.
    mask : array_like of bool, optional
        Voxels to use (others, and non-finite voxels, are left out).

    Raises
    ------
    ValueError
        Different shapes, no voxel left, or an image constant on the voxels used.
    """
    bins = check_bins(bins)
    va, vb = _pairs(a, b, mask)
    ia = bin_index(va, *_range(va, "A"), bins)
    ib = bin_index(vb, *_range(vb, "B"), bins)
    return entropies_from_indices(ia, ib, bins)


def mutual_information(a: Image | ArrayLike, b: Image | ArrayLike, bins: int = 32,
                       mask: ArrayLike | None = None, normalized: bool = False) -> float:
    """Mutual information ``I(A, B) = H(A) + H(B) − H(A, B)`` in nats, eqs. (44)–(47).

    Parameters
    ----------
    a, b : Image or array_like, same shape
    bins : int
        Equal-width bins per image, over each image's range on the voxels used.
    mask : array_like of bool, optional
        Voxels to use; non-finite voxels are always left out.
    normalized : bool
        Return the normalised MI ``(H(A) + H(B)) / H(A, B)`` instead (1 for
        independent images, 2 for identical ones).

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> a = rng.random((64, 64))
    >>> round(mutual_information(a, a, bins=8), 3) == round(entropies(a, a, bins=8)[0], 3)
    True
    """
    ha, hb, hab = entropies(a, b, bins, mask)
    if normalized:
        return (ha + hb) / hab
    return ha + hb - hab


class MutualInformation:
    """MI between a fixed image and a moving image resampled by a transform (the hot path).

    Built once per registration level: the fixed image's voxel sample, their
    physical coordinates and bin indices, and the moving image's spline
    coefficients are computed here, and the backend that counts the joint
    histogram is chosen here, once (as scipy's ``Rotation`` picks its backend
    once and delegates): the readable numpy reference (:class:`NumpyJoint`:
    one matrix product, one :func:`scipy.ndimage.map_coordinates`, one
    bincount) or the compiled kernel of :mod:`liegeo.fused_mi`
    (:class:`FusedJoint`), which does all three per voxel in one pass. Both
    sit behind :meth:`joint`; their timings are in ``docs/PERFORMANCE.md``
    ("MI backends").

    Parameters
    ----------
    fixed, moving : Image
        Same dimension; spacings and shapes may differ.
    bins : int
        Equal-width bins over each *whole* image's valid intensity range (not
        the overlap's), so the binning does not change with the transform;
        2 … :data:`liegeo.validation.MAX_BINS`.
    order : {1, 3}
        Interpolation of the moving image: linear or cubic B-spline.
    sampling : float or int or None
        ``None``: every valid fixed voxel. A float in (0, 1]: that fraction of
        them; an int: that many. The subset is drawn once with ``seed`` and
        then fixed, so the objective is deterministic (Nelder–Mead needs that).
    mask : array_like of bool, optional
        Fixed-image voxels eligible for sampling.
    seed : int
        Seed of the voxel subset.
    histogram : {"plain", "parzen"}
        How a sample enters the joint histogram. ``"plain"``: one count in the
        bin of its moving value, so MI is a fine staircase in the pose.
        ``"parzen"``: the moving value spread over four bins by a cubic
        B-spline window (:func:`parzen_weights`; the fixed side stays a plain
        bin), so MI is C¹ in the pose (Mattes et al. 2003), at ~10 % more
        time per sample.
    fast : bool or None
        The backend. ``False``: the numpy reference. ``True``: the fused
        kernel (numba), tested against the reference in
        ``tests/test_fused_mi.py`` (same counts except a handful of voxels
        within float rounding of a bin edge; MI within 1e-4 nats). ``None``
        (default): the fused kernel from :data:`FUSED_SAMPLES` samples on,
        where it was measured ≥ 2× faster, else the numpy path.

    Attributes
    ----------
    backend : str
        ``"numpy"`` or ``"fused"``: the one chosen.
    uses_fused : bool
        ``backend == "fused"``.

    Calling ``mi(matrix)`` with a homogeneous ``(d+1, d+1)`` fixed→moving
    matrix returns I(fixed, moving∘T) over the sampled voxels whose image
    lies inside the moving image, or ``nan`` when none does (zero overlap).
    ``mi.overlap(matrix)`` gives the fraction of samples inside.
    """

    def __init__(self, fixed: Image, moving: Image, bins: int = 32, order: int = 3,
                 sampling: float | int | None = None, mask: ArrayLike | None = None,
                 seed: int = 0, fast: bool | None = None, histogram: str = "plain"):
        from liegeo.warp import spline_coefficients

        fixed, moving = as_image(fixed), as_image(moving)
        self.ndim = check_same_ndim(fixed, moving)
        self.bins, self.order = check_bins(bins), check_order(order)
        self.histogram = check_histogram(histogram)
        if fast not in (None, True, False):
            raise ValueError(f"fast must be None, True or False, got {fast!r}")
        self.fixed, self.moving = fixed, moving
        mask = check_mask(mask, fixed.shape)
        keep = fixed.valid if mask is None else mask if fixed.valid is None \
            else fixed.valid & mask                              # None: every voxel
        flat = _subset(keep, fixed.array.size, sampling, seed)
        if flat.size == 0:
            raise ValueError("no fixed voxel to sample (mask or sampling left none)")
        idx = np.stack(np.unravel_index(flat, fixed.shape))          # (d, N) voxel indices
        centre_f = (np.asarray(fixed.shape) - 1) / 2
        #: Physical coordinates (mm) of the sampled fixed voxels, shape (d, N).
        self.points = (idx - centre_f[:, None]) * np.asarray(fixed.spacing)[:, None]
        self.fixed_bins = bin_index(fixed.array[tuple(idx)], *fixed.intensity_range(),
                                    self.bins)
        self.moving_range = moving.intensity_range()
        self._coeffs = spline_coefficients(moving.interpolation_array(), self.order)
        fused = bool(fast) if fast is not None else self.n_samples >= FUSED_SAMPLES
        self._backend = FusedJoint(self) if fused else NumpyJoint(self)
        self.backend = self._backend.name

    @property
    def coefficients(self) -> NDArray[np.float32]:
        """The moving image's interpolation coefficients, shape ``moving.shape``:
        ``spline_coefficients(moving.interpolation_array(), order)`` (for
        :func:`liegeo.warp.warp`'s ``coefficients``; not to be modified)."""
        return self._coeffs

    @property
    def uses_fused(self) -> bool:
        """Whether calls use the compiled fused kernel (see the ``fast`` parameter)."""
        return self.backend == "fused"

    @property
    def threaded(self) -> bool:
        """Whether one call here already keeps the process's threads busy: the fused kernel
        on numba's own threads with a slab for each thread (calls side by side would only
        share those cores). A single slab's call is short: two side by side measured faster."""
        return self._backend.native() and len(self._backend.slabs) >= threads()

    @property
    def n_samples(self) -> int:
        """Number of fixed voxels the histogram is built from."""
        return int(self.fixed_bins.size)

    def moving_indices(self, matrix: NDArray, part: slice = slice(None)
                       ) -> tuple[NDArray, NDArray[np.bool_]]:
        """Moving voxel indices ``(d, n)`` of the samples ``part`` and which are usable.

        Usable: inside the moving grid and, with a ``valid`` mask, nearest a valid voxel.
        """
        from liegeo.warp import moving_indices

        j, inside = moving_indices(self.points[:, part], matrix, self.moving.shape,
                                   self.moving.spacing)
        if self.moving.valid is not None and inside.any():
            near = np.rint(j[:, inside]).astype(np.intp)
            inside[np.flatnonzero(inside)[~self.moving.valid[tuple(near)]]] = False
        return j, inside

    def overlap(self, matrix: NDArray) -> float:
        """Fraction of the sampled fixed voxels that ``matrix`` maps inside the moving image."""
        return float(self.moving_indices(matrix)[1].mean())

    def joint(self, matrix: NDArray) -> NDArray:
        """Joint histogram ``(bins, bins)`` of fixed and moving∘T over the overlap.

        Integer counts (``histogram="plain"``) or float64 window weights
        (``"parzen"``, each sample adding 1). The matrix is checked (shape
        ``(d+1, d+1)``, finite) once, then the backend chosen at construction counts.
        """
        return self._backend.joint(check_matrix(matrix, self.ndim))

    def joints(self, matrices: NDArray) -> NDArray:
        """Joint histograms ``(m, bins, bins)`` of ``m`` matrices ``(m, d+1, d+1)``.

        With the fused backend one compiled call for all (a grid of candidate starts
        in a few ms); with numpy, :meth:`joint` of each. Counts as :meth:`joint`'s
        (float64 here).
        """
        m = np.asarray(matrices, dtype=float)
        d = self.ndim
        if m.ndim != 3 or m.shape[1:] != (d + 1, d + 1):
            raise ValueError(f"expected m homogeneous {d + 1}×{d + 1} matrices, "
                             f"got shape {m.shape}")
        if not np.all(np.isfinite(m)):
            raise ValueError("a transform matrix contains NaN or inf")
        if self.uses_fused:
            return self._backend.kernel.joints(self.points, self.fixed_bins, m)
        return np.array([self._backend.joint(T) for T in m], dtype=float)

    def entropies(self, matrix: NDArray) -> tuple[float, float, float]:
        """``(H(fixed), H(moving∘T), H(fixed, moving∘T))`` over the overlap, in nats.

        Raises ``ValueError`` when no sampled voxel maps inside the moving image.
        """
        return entropies_from_joint(self.joint(matrix))

    def __call__(self, matrix: NDArray) -> float:
        joint = self.joint(matrix)
        if not joint.any():
            return float("nan")
        ha, hb, hab = _entropies(joint)
        return ha + hb - hab


class NumpyJoint:
    """The readable reference backend of :meth:`MutualInformation.joint`.

    Per slab of samples: moving indices (one matrix product), values
    (:func:`scipy.ndimage.map_coordinates`), bins and one ``bincount``. The
    slabs (:data:`SLAB_SAMPLES` each) run in threads (numpy and scipy release
    the GIL there) and their histograms are added in slab order, as the fused
    backend's.
    """

    name = "numpy"

    def __init__(self, mi: MutualInformation):
        self.mi = mi
        #: The sample slices (:func:`_slab_parts`).
        self.parts = _slab_parts(mi.n_samples)

    def native(self) -> bool:
        """False: the slabs run on the pool, one slab a thread (a single slab on one)."""
        return False

    def joint(self, matrix: NDArray) -> NDArray[np.intp]:
        """Joint histogram ``(bins, bins)`` of all samples (matrix already checked)."""
        return _sum_in_threads(lambda part: self.slab(matrix, part), self.parts)

    def slab(self, matrix: NDArray, part: slice) -> NDArray[np.intp]:
        """Joint histogram ``(bins, bins)`` of the samples ``part`` that map inside."""
        from scipy.ndimage import map_coordinates

        mi = self.mi
        j, inside = mi.moving_indices(matrix, part)
        everywhere = bool(inside.all())         # the common case: skip two copies
        values = map_coordinates(mi._coeffs, j if everywhere else j[:, inside],
                                 order=mi.order, mode="mirror", prefilter=False)
        fixed_bins = mi.fixed_bins[part]
        fixed_bins = fixed_bins if everywhere else fixed_bins[inside]
        if mi.histogram == "parzen":
            return parzen_joint_histogram(fixed_bins, values, *mi.moving_range, mi.bins)
        return joint_histogram(fixed_bins, bin_index(values, *mi.moving_range, mi.bins), mi.bins)


class FusedJoint:
    """The compiled backend of :meth:`MutualInformation.joint` (:mod:`liegeo.fused_mi`).

    The samples are cut once into contiguous slabs of about
    :data:`SLAB_SAMPLES` (:func:`_slab_parts`); each slab is one GIL-free
    kernel call, the slabs run on the process's threads (:mod:`liegeo.parallel`) and their
    histograms are added in slab order.
    """

    name = "fused"

    def __init__(self, mi: MutualInformation):
        from liegeo.fused_mi import FusedKernel  # imports numba: only when the kernel is used

        self.kernel = FusedKernel(mi._coeffs, mi.moving.spacing, mi.moving.valid, mi.order,
                                  mi.moving_range, mi.bins, mi.histogram == "parzen")
        self.points, self.fixed_bins = np.ascontiguousarray(mi.points), mi.fixed_bins
        parts = _slab_parts(mi.n_samples)
        #: ``(points (d, n), fixed_bins (n,))`` of each slab: views of the samples.
        self.slabs = [(self.points[:, part], self.fixed_bins[part]) for part in parts]
        #: The slabs' first sample and, last, ``n``.
        self.edges = np.array([part.start for part in parts] + [mi.n_samples], np.int64)
        #: :func:`liegeo.fused_mi.count_tasks` per thread count (the fixed bins never change).
        self.tasks: dict[int, NDArray[np.int64]] = {}

    def native(self) -> bool:
        """Whether a call here runs on numba's own threads (two or more, where
        :func:`liegeo.fused_mi.native_ready`): every part of it then shares out its work."""
        from liegeo.fused_mi import native_ready

        return threads() >= 2 and native_ready()

    def joint(self, matrix: NDArray) -> NDArray[np.intp]:
        """Joint histogram ``(bins, bins)`` of all samples (matrix already checked).

        On two or more threads, numba's own when :func:`liegeo.fused_mi.native_ready`,
        else the pool's; either way each slab is the same compiled loop and the slabs'
        histograms are added in slab order: the same bits.
        """
        from liegeo.fused_mi import count_tasks

        voxels = self.kernel.voxel_map(matrix)
        if not self.native():
            return _sum_in_threads(lambda slab: self.kernel.joint(*slab, voxels), self.slabs)
        count = threads()
        if count not in self.tasks:
            self.tasks[count] = count_tasks(self.fixed_bins, self.edges, self.kernel.bins, count)
        hists = self.kernel.slab_joints(self.points, self.fixed_bins, self.edges,
                                        self.tasks[count], voxels, count)
        total = hists[0].copy()
        for h in hists[1:]:                  # slab order, as _sum_in_threads adds them
            total += h
        total = total.reshape(self.kernel.bins, self.kernel.bins)
        return total if self.kernel.parzen else total.astype(np.int64)


#: Samples per slab: a sample set is cut into ``ceil(N / SLAB_SAMPLES)``
#: contiguous slabs (one more if that is odd and above 1), whose histograms
#: are added in slab order. The cut depends on ``N`` only, never on the
#: machine, so the Parzen sums (float64) and hence every registration path are
#: the same bits on any number of cores. 2¹³, measured when the 3-D finest
#: level drew 2¹⁵ cubic samples: four slabs of ~0.8–1.1 ms each, against
#: ~0.02–0.16 ms to start the other thread; slabs of 2¹², 2¹³ and 2¹⁴ gave the
#: same whole-registration times (MNI crop 0.73 s, CT slice 0.20–0.22 s, 5 runs).
SLAB_SAMPLES = 2 ** 13

#: With ``fast=None``, from this many samples on the compiled fused kernel is
#: used (measured ≥ 2× faster than the numpy path there; see MutualInformation).
FUSED_SAMPLES = 2 ** 12


def _slab_parts(n: int) -> list[slice]:
    """The ``n`` samples cut into contiguous slices of about :data:`SLAB_SAMPLES` each,
    an even number of them when more than one: two threads (the common 2-core machine)
    then get equal shares — 3·2¹³ samples as three slabs left one thread doing two
    (a finest 3-D evaluation as long as with 2¹⁵ samples), as four it is 3/4 of that."""
    count = max(1, -(-n // SLAB_SAMPLES))
    count += count % 2 if count > 1 else 0
    edges = np.linspace(0, n, count + 1).astype(int)
    return [slice(a, b) for a, b in zip(edges[:-1], edges[1:], strict=True)]


def _sum_in_threads(histogram, parts: list) -> NDArray:
    """``histogram(parts[0]) + histogram(parts[1]) + …``, added in that order, the parts
    computed on the process's threads (:func:`liegeo.parallel.in_parallel`)."""
    if len(parts) == 1:                 # the common small case: no task to hand out
        return histogram(parts[0])
    return functools.reduce(np.add, in_parallel([functools.partial(histogram, p)
                                                 for p in parts]))


def sample_count(sampling: float | int | None, available: int) -> int:
    """How many of ``available`` voxels ``sampling`` draws (see MutualInformation):
    all for ``None``, a count as given, a fraction of ``available`` rounded."""
    sampling = check_sampling(sampling)
    if sampling is None:
        return available
    n = sampling if isinstance(sampling, int) else int(round(sampling * available))
    if n < 1:
        raise ValueError(f"sampling={sampling!r} keeps no voxel")
    return n


#: :func:`_subset` lists a mask's voxels this many at a time: the positions of a
#: 27 M-voxel mask at once are 220 MB of int64.
SUBSET_CHUNK = 2 ** 20


def _subset(keep: NDArray[np.bool_] | None, size: int, sampling: float | int | None,
            seed: int) -> NDArray[np.intp]:
    """A fixed, sorted random subset of the flat indices of the voxels ``keep`` marks
    (``None``: all ``size`` voxels; see MutualInformation).

    The same subset as ``np.sort(rng.choice(np.flatnonzero(keep), n, replace=False))``
    (numpy's ``choice`` of an array draws positions in it, then takes them), without
    listing every voxel: the positions are drawn in ``range(count)`` and mapped to flat
    indices :data:`SUBSET_CHUNK` voxels at a time.
    """
    available = size if keep is None else int(np.count_nonzero(keep))
    n = sample_count(sampling, available)
    if n >= available:
        return np.arange(size) if keep is None else np.flatnonzero(keep)
    rng = np.random.default_rng(seed)
    picked = np.sort(rng.choice(available, size=n, replace=False))
    if keep is None:
        return picked
    flat = keep.ravel()
    out = np.empty(n, np.intp)
    done = seen = 0                            # samples mapped; marked voxels passed
    for lo in range(0, flat.size, SUBSET_CHUNK):
        where = np.flatnonzero(flat[lo:lo + SUBSET_CHUNK])
        upto = np.searchsorted(picked, seen + where.size)
        out[done:upto] = lo + where[picked[done:upto] - seen]
        done, seen = upto, seen + where.size
    return out


__all__: Sequence[str] = ["FusedJoint", "HISTOGRAMS", "MutualInformation", "NumpyJoint",
                          "bin_index", "check_histogram", "entropies", "entropies_from_indices",
                          "mutual_information", "parzen_joint_histogram", "parzen_weights",
                          "sample_count"]
