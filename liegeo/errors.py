"""Exceptions raised by liegeo.

Both are ``ValueError`` subclasses, so code that already catches bad values
keeps working; catching the specific type lets a notebook explain *what* was
wrong (which group, which defect, how large).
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


class ScaleDifferenceWarning(UserWarning):
    """A volume-preserving registration (SE(n), SL(n), rigid+SL) of images that clearly
    differ in scale: the result is the best fit such a group can give, not the images'
    map; ``register(..., "affine")`` (or a Sim(n) group) can fit it. ``scale``: the
    isotropic scale of the fixed image that raised the MI most (about 1.08 for a moving
    image 8 % larger)."""

    def __init__(self, message: str, scale: float) -> None:
        super().__init__(message)
        self.scale = scale
