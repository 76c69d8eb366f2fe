"""SimpleITK, dipy, elastix and ANTs set-ups for the benchmarks, on liegeo's conventions.

Every peer is optional (the ``bench`` extra); this module imports them only
inside the functions, so the liegeo side of the benchmarks runs without them.

Conventions are made identical to liegeo's (:mod:`liegeo.warp`):

* **SimpleITK.** ``GetImageFromArray`` reads numpy axes in reverse order, so
  the array is transposed first: SimpleITK index ``(i0, i1, i2)`` is then
  ``array[i0, i1, i2]``, and with spacing = liegeo's and origin
  ``−(shape − 1)/2 · spacing`` (identity direction) SimpleITK's physical point
  of a voxel is liegeo's physical coordinate. ITK transforms map fixed
  physical points to moving ones, as liegeo's do, so a homogeneous matrix
  carries over unchanged (centre of rotation 0 = the image centre).
* **dipy.** ``grid2world`` is ``diag(spacing)`` with the same centred
  origin; dipy's ``AffineMap`` affine maps static (fixed) world points to
  moving ones, so again the matrix carries over unchanged.

What cannot be made identical is said where it matters: Mattes MI and dipy
estimate the joint density with B-spline Parzen windows (liegeo counts
voxels into plain bins), dipy's dense metric interpolates linearly only and
zero-fills voxels that map outside the moving image instead of leaving them
out, and SimpleITK runs on all cores by default.

Every figure a set-up returns is the wall time of the tool's own call
(:func:`_harness.call_timed`), without converting images or reading results.
"""

from __future__ import annotations

from collections.abc import Sequence

import _harness as H
import numpy as np
from numpy.typing import NDArray

from liegeo.image import Image


# ------------------------------------------------------------------ SimpleITK
def sitk_image(img: Image):
    """The :class:`liegeo.image.Image` as a SimpleITK image with the same physical grid."""
    import SimpleITK as sitk

    out = sitk.GetImageFromArray(np.ascontiguousarray(img.array.T))
    spacing = np.asarray(img.spacing, dtype=float)
    out.SetSpacing(tuple(spacing))
    out.SetOrigin(tuple(-(np.asarray(img.shape) - 1) / 2 * spacing))
    return out


def sitk_mask(shape: Sequence[int], flat_indices: NDArray[np.intp]):
    """A SimpleITK uint8 mask on ``shape`` that is 1 exactly at ``flat_indices`` (C order)."""
    import SimpleITK as sitk

    m = np.zeros(int(np.prod(shape)), np.uint8)
    m[flat_indices] = 1
    return sitk.GetImageFromArray(np.ascontiguousarray(m.reshape(shape).T))


def sitk_affine(matrix: NDArray):
    """A SimpleITK ``AffineTransform`` (centre 0) for a homogeneous fixed→moving matrix."""
    import SimpleITK as sitk

    d = matrix.shape[0] - 1
    t = sitk.AffineTransform(d)
    t.SetMatrix(tuple(np.asarray(matrix[:d, :d], float).ravel()))
    t.SetTranslation(tuple(np.asarray(matrix[:d, d], float)))
    return t


def sitk_matrix(transform, d: int) -> NDArray[np.float64]:
    """Homogeneous ``(d+1, d+1)`` matrix of a SimpleITK matrix-offset transform with centre 0."""
    m = np.eye(d + 1)
    m[:d, :d] = np.reshape(transform.GetMatrix(), (d, d))
    centre = np.asarray(transform.GetCenter())
    m[:d, d] = np.asarray(transform.GetTranslation()) + centre - m[:d, :d] @ centre
    return m


def _sitk_method(fixed: Image, bins: int, order: int, threads: int | None,
                 sample: NDArray[np.intp] | int | None):
    """An ``ImageRegistrationMethod`` with Mattes MI on the fixed voxels chosen by ``sample``.

    ``sample``: None, every voxel; an index array, exactly those voxels (a
    fixed mask; ITK still visits every voxel to test the mask); an int, that
    many points of SimpleITK's own RANDOM sampling (seed 1; not liegeo's voxels).
    """
    import SimpleITK as sitk

    reg = sitk.ImageRegistrationMethod()
    reg.SetMetricAsMattesMutualInformation(numberOfHistogramBins=bins)
    if isinstance(sample, (int, np.integer)):
        reg.SetMetricSamplingStrategy(reg.RANDOM)
        # at most every voxel (ITK refuses a percentage above 1; the warm-up's small images)
        reg.SetMetricSamplingPercentage(min(1.0, float(sample) / float(np.prod(fixed.shape))),
                                        seed=1)
    else:
        reg.SetMetricSamplingStrategy(reg.NONE)
        if sample is not None:
            reg.SetMetricFixedMask(sitk_mask(fixed.shape, sample))
    reg.SetInterpolator({1: sitk.sitkLinear, 3: sitk.sitkBSpline}[order])
    reg.SetShrinkFactorsPerLevel([1])
    reg.SetSmoothingSigmasPerLevel([0])
    if threads is not None:
        reg.SetNumberOfThreads(threads)
    return reg


class SitkMattes:
    """SimpleITK's Mattes MI evaluated inside its own registration loop.

    The in-loop cost of one evaluation is measured with the exhaustive
    optimiser, which evaluates the metric on a grid of ``2k + 1`` parameter
    values along the first parameter and computes no derivative: the cost
    per evaluation is the slope ``(t(2k+1) − t(1)) / 2k``, which removes the
    set-up (interpolator coefficients, histogram allocation) from the figure.

    Parameters
    ----------
    fixed, moving : Image
    bins, order : as liegeo's ``MutualInformation`` (order 3 = ITK's cubic B-spline).
    threads : int or None
        None: SimpleITK's default (all cores).
    sample : flat fixed-voxel indices or int, optional
        Exactly these voxels (a fixed mask, to match a liegeo voxel subset), or
        a count for SimpleITK's own RANDOM sampling (see ``_sitk_method``).
    """

    def __init__(self, fixed: Image, moving: Image, bins: int = 32, order: int = 1,
                 threads: int | None = None, sample: NDArray[np.intp] | int | None = None):
        self.fixed_s, self.moving_s = sitk_image(fixed), sitk_image(moving)
        self.fixed, self.bins, self.order = fixed, bins, order
        self.threads, self.sample = threads, sample

    def value(self, matrix: NDArray) -> float:
        """Mattes MI at ``matrix`` (SimpleITK's sign: negative, lower is better)."""
        reg = _sitk_method(self.fixed, self.bins, self.order, self.threads, self.sample)
        reg.SetInitialTransform(sitk_affine(matrix))
        return float(reg.MetricEvaluate(self.fixed_s, self.moving_s))

    def _exhaustive_seconds(self, matrix: NDArray, k: int) -> float:
        reg = _sitk_method(self.fixed, self.bins, self.order, self.threads, self.sample)
        d = matrix.shape[0] - 1
        steps = [k] + [0] * (d * d + d - 1)
        # Step of 1e-4 in the first matrix entry: the trial points stay at the pose.
        reg.SetOptimizerAsExhaustive(steps, stepLength=1e-4)
        reg.SetInitialTransform(sitk_affine(matrix), inPlace=False)
        return H.call_timed(lambda: reg.Execute(self.fixed_s, self.moving_s))[1]

    def seconds_per_evaluation(self, matrix: NDArray, k: int = 10) -> float:
        """In-loop seconds of one Mattes evaluation at ``matrix`` (see the class docstring)."""
        return (self._exhaustive_seconds(matrix, k) - self._exhaustive_seconds(matrix, 0)) / (2 * k)


def sitk_amoeba(fixed: Image, moving: Image, steps: Sequence[float], *, bins: int = 32,
                order: int = 3, sample: NDArray[np.intp] | int | None = None,
                xtol: float = 0.01,
                ftol: float = 1e-5, max_evaluations: int = 2000,
                threads: int | None = None) -> dict:
    """A rigid Amoeba registration with Mattes MI, from the identity.

    ``Euler2DTransform`` / ``Euler3DTransform`` with centre 0 (the image
    centre); parameters (angles…, translations…) in radians and mm. With
    ``steps = h`` (one per parameter) the optimiser scales are ``1/h`` and the
    simplex delta 1: ITK's Amoeba works on scaled parameters, so the start
    simplex is x0 + h_k e_k — the same degrees and millimetres as liegeo's.
    ``xtol`` is in those scaled units (a fraction of a step), ``ftol`` in MI
    units; ITK stops when both hold (vnl_amoeba).

    Returns a dict: ``matrix`` (fixed→moving), ``seconds``, ``nfev``, ``stop``.
    """
    import SimpleITK as sitk

    d = fixed.ndim
    reg = _sitk_method(fixed, bins, order, threads, sample)
    transform = sitk.Euler2DTransform() if d == 2 else sitk.Euler3DTransform()
    reg.SetInitialTransform(transform, inPlace=False)
    reg.SetOptimizerAsAmoeba(simplexDelta=1.0, numberOfIterations=max_evaluations,
                             parametersConvergenceTolerance=xtol,
                             functionConvergenceTolerance=ftol)
    reg.SetOptimizerScales([1.0 / h for h in steps])
    count = [0]
    reg.AddCommand(sitk.sitkIterationEvent, lambda: count.__setitem__(0, count[0] + 1))
    fixed_s, moving_s = sitk_image(fixed), sitk_image(moving)
    out, seconds = H.call_timed(lambda: reg.Execute(fixed_s, moving_s))
    # Execute returns a composite wrapping the optimised Euler transform.
    inner = sitk.CompositeTransform(out).GetNthTransform(0).Downcast()
    return dict(matrix=sitk_matrix(inner, d), seconds=seconds, nfev=count[0],
                stop=reg.GetOptimizerStopConditionDescription())


def matrix_from_points(apply, d: int) -> NDArray[np.float64]:
    """Homogeneous ``(d+1, d+1)`` matrix of an affine point map, read off by mapping points.

    ``apply`` maps a physical point (sequence of ``d`` floats, mm) to a point;
    column ``d`` is ``apply(0)``, column ``i`` is ``apply(e_i) − apply(0)``.
    """
    m = np.eye(d + 1)
    origin = np.asarray(apply([0.0] * d), dtype=float)
    m[:d, d] = origin
    for i in range(d):
        e = [0.0] * d
        e[i] = 1.0
        m[:d, i] = np.asarray(apply(e), dtype=float) - origin
    return m


# -------------------------------------------------------------------- elastix
def itk_image(img: Image):
    """The :class:`liegeo.image.Image` as an ``itk.Image[itk.F, d]`` on the same physical grid."""
    import itk

    out = itk.image_from_array(np.ascontiguousarray(np.asarray(img.array, np.float32).T))
    spacing = np.asarray(img.spacing, dtype=float)
    out.SetSpacing(tuple(float(s) for s in spacing))
    out.SetOrigin(tuple(float(o) for o in -(np.asarray(img.shape) - 1) / 2 * spacing))
    return out


def elastix_transform_matrix(parameters: Sequence[float], centre: Sequence[float],
                             compute_zyx: bool = False) -> NDArray[np.float64]:
    """Fixed→moving matrix of elastix's Euler transform (its ``TransformParameters``, centre)."""
    import itk

    d = len(centre)
    t = (itk.Euler2DTransform if d == 2 else itk.Euler3DTransform)[itk.D].New()
    t.SetCenter([float(c) for c in centre])
    if d == 3:
        t.SetComputeZYX(bool(compute_zyx))
    p = t.GetParameters()
    for i, v in enumerate(parameters):
        p[i] = float(v)
    t.SetParameters(p)
    return matrix_from_points(lambda x: list(t.TransformPoint([float(v) for v in x])), d)


def elastix_rigid(fixed: Image, moving: Image, threads: int | None = None) -> dict:
    """elastix's default rigid parameter map (ASGD, Mattes MI, random samples, 4 levels).

    The map is ``GetDefaultParameterMap("rigid")`` except ``WriteResultImage
    = false``: liegeo returns no resampled image, so neither does elastix
    (its time would include resampling the whole moving image).

    Returns a dict: ``matrix`` (fixed→moving, mm), ``seconds`` (the
    registration call only), ``nfev`` (iterations, all levels; each is one
    metric derivative on a fresh random sample of 2048 points).
    """
    import itk

    po = itk.ParameterObject.New()
    pm = po.GetDefaultParameterMap("rigid")
    pm["WriteResultImage"] = ["false"]
    po.AddParameterMap(pm)
    f, m = itk_image(fixed), itk_image(moving)
    kw = {} if threads is None else {"number_of_threads": threads}
    (_, tp), seconds = H.call_timed(lambda: itk.elastix_registration_method(
        f, m, parameter_object=po, log_to_console=False, **kw))
    params = [float(v) for v in tp.GetParameter(0, "TransformParameters")]
    centre = [float(v) for v in tp.GetParameter(0, "CenterOfRotationPoint")]
    zyx = tuple(tp.GetParameter(0, "ComputeZYX")) if fixed.ndim == 3 else ()
    nfev = int(pm["MaximumNumberOfIterations"][0]) * int(pm["NumberOfResolutions"][0])
    return dict(matrix=elastix_transform_matrix(params, centre, zyx == ("true",)),
                seconds=seconds, nfev=nfev)


# ----------------------------------------------------------------------- ANTs
def ants_image(img: Image):
    """The :class:`liegeo.image.Image` as an ANTs image on the same physical grid."""
    import ants

    spacing = np.asarray(img.spacing, dtype=float)
    origin = -(np.asarray(img.shape) - 1) / 2 * spacing
    return ants.from_numpy(np.asarray(img.array, np.float32), origin=tuple(origin.tolist()),
                           spacing=tuple(spacing.tolist()))


def ants_rigid(fixed: Image, moving: Image, seed: int | None = None) -> dict:
    """``ants.registration(type_of_transform="Rigid")`` with its defaults.

    Returns a dict: ``matrix`` (fixed→moving, mm), ``seconds`` (the
    registration call only), ``nfev`` 0 (ANTs does not report its iterations).
    """
    import ants

    f, m = ants_image(fixed), ants_image(moving)
    kw = {} if seed is None else {"random_seed": seed}
    out, seconds = H.call_timed(lambda: ants.registration(f, m, type_of_transform="Rigid", **kw))
    tx = ants.read_transform(out["fwdtransforms"][0])
    matrix = matrix_from_points(lambda x: tx.apply_to_point(tuple(x)), fixed.ndim)
    return dict(matrix=matrix, seconds=seconds, nfev=0)


# ---------------------------------------------------------------------- dipy
class DipyMI:
    """dipy.align's dense Parzen MI (``MutualInformationMetric``) with an affine transform.

    dipy interpolates linearly only, on every voxel of the fixed grid
    (zero-filling those that map outside the moving image). ``value(matrix)``
    returns dipy's MI (the negative of its ``distance``).
    """

    def __init__(self, fixed: Image, moving: Image, bins: int = 32):
        from dipy.align.imaffine import MutualInformationMetric
        from dipy.align.transforms import AffineTransform2D, AffineTransform3D

        d = fixed.ndim
        self.d = d
        self.metric = MutualInformationMetric(nbins=bins, sampling_proportion=None)
        transform = AffineTransform2D() if d == 2 else AffineTransform3D()
        self.metric.setup(transform, np.asarray(fixed.array), np.asarray(moving.array),
                          static_grid2world=_grid2world(fixed),
                          moving_grid2world=_grid2world(moving))

    def value(self, matrix: NDArray) -> float:
        return -float(self.metric.distance(np.asarray(matrix[:self.d], float).ravel()))


def _grid2world(img: Image) -> NDArray[np.float64]:
    d = img.ndim
    g = np.eye(d + 1)
    spacing = np.asarray(img.spacing, dtype=float)
    g[:d, :d] = np.diag(spacing)
    g[:d, d] = -(np.asarray(img.shape) - 1) / 2 * spacing
    return g
