"""The groups: SO(2), SE(2), SO(3), SE(3), SL(2), SL(3) and Rⁿ."""

from liegeo.groups.base import LieGroup
from liegeo.groups.euclidean import Rn

__all__ = ["LieGroup", "Rn"]
