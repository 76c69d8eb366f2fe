"""Exceptions raised by liegeo.

The errors are ``ValueError`` subclasses, so code that already catches bad
values keeps working; catching the specific type lets a notebook explain
*what* was wrong (which group, which defect, how large). The warnings are
``UserWarning`` subclasses, one per problem, so each can be filtered or turned
into an error on its own.
"""

from __future__ import annotations


class NotInGroupError(ValueError):
    """An array is not an element of the group it was given to.

    Raised for a wrong shape, non-finite entries, or a matrix that violates
    the group's defining equations (``RᵀR = I``, ``det A = 1``, homogeneous
    last row, ...) by more than the stated tolerance. The message names the
    group, the defect and its size.
    """


class NoRealLogError(ValueError):
    """The matrix has no real logarithm in the group's Lie algebra.

    On SL(2) this happens for ``tr A <= -2`` with ``A != -I``: the exponential
    map is not surjective (MATH.md §2).
    """


class NotAnImageError(ValueError):
    """The path is not an image file of a format :func:`liegeo.load` reads, or its
    contents are not one image (the message says what was expected and found)."""


class LogPrecisionError(ValueError):
    """A matrix has a real logarithm, but its Lie-algebra coordinates cannot carry it.

    Strongly stretched conjugates of a rotation by nearly π have logarithms with
    huge entries that must cancel to a tiny one; rounding the coordinates to
    double precision then moves ``exp(hat v)`` far from the matrix (MATH.md §2).
    ``log`` refuses rather than return such coordinates; the matrix-level
    operations (distance, geodesic) are not affected.
    """


class BlindObjectiveWarning(UserWarning):
    """A registration's objective cannot see the alignment (no overlap, or MI the same
    at every vertex of the start simplex); the result says ``converged=False``."""


class WrongOptimumWarning(UserWarning):
    """A registration ended where a cheap coarse search finds a clearly higher MI: it
    is most likely in a wrong optimum (e.g. an off-centre crop); the result says
    ``converged=False``.

    ``start``: the better point the search found, a ``(d + 1, d + 1)`` matrix in the
    convention of ``register``'s ``init`` (fixed → moving mm about the array centres);
    ``register(..., init=warning.start)`` is the remedy. ``reason``: the message
    without that remedy (the command line names its own).
    """

    def __init__(self, reason: str, start) -> None:
        super().__init__(f"{reason}; register again from there: init=<this warning's .start>")
        self.reason, self.start = reason, start


class FileGeometryWarning(UserWarning):
    """A file's placement in the scanner's frame is missing or irregular; :func:`liegeo.load`
    says what it did about it (the subclasses name the problem)."""


class NoOrientationWarning(FileGeometryWarning):
    """A NIfTI file whose qform and sform codes are both 0: no placement in the scanner.

    :func:`liegeo.load` places it as ITK and 3D Slicer do (origin 0, voxel sizes from
    ``pixdim``, identity direction in LPS), so that a ``.tfm`` written for it is right
    where it is used."""


class MissingSliceWarning(FileGeometryWarning):
    """A DICOM series has gaps of a whole number of slice steps: slices are missing.

    The volume is resampled onto a uniform grid through the slices' true positions;
    the planes in the gaps are interpolated from their neighbours."""


class UnevenSliceSpacingWarning(FileGeometryWarning):
    """A DICOM series' slice positions along the normal are not evenly spaced.

    The volume is resampled onto a uniform grid at the median step, interpolating
    between the slices at their true positions."""


class GantryTiltWarning(FileGeometryWarning):
    """A DICOM series' slice positions do not lie along the slice normal (gantry tilt).

    The volume is resampled onto an orthogonal grid (each slice shifted in its plane to
    where it truly lies); voxels no slice covers are left out of every histogram."""


class ScaleDifferenceWarning(UserWarning):
    """A volume-preserving registration (SE(n), SL(n), rigid+SL) of images that clearly
    differ in scale: the result is the best fit such a group can give, not the images'
    map; ``register(..., "affine")`` (or a Sim(n) group) can fit it. ``scale``: the
    isotropic scale of the fixed image that raised the MI most (about 1.08 for a moving
    image 8 % larger)."""

    def __init__(self, message: str, scale: float) -> None:
        super().__init__(message)
        self.scale = scale
