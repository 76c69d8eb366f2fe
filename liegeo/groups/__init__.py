"""The groups: SO(2), SE(2), SO(3), SE(3), SL(2), SL(3) and Rⁿ, and the injectivity study."""

from liegeo.groups.base import LieGroup
from liegeo.groups.euclidean import Rn
from liegeo.groups.injectivity import InjectivityResult, injectivity_study
from liegeo.groups.rigid import SE2, SE3
from liegeo.groups.rotations import SO2, SO3
from liegeo.groups.special_linear import SL2, SL3, ShootingError

__all__ = ["SE2", "SE3", "SL2", "SL3", "SO2", "SO3", "InjectivityResult", "LieGroup", "Rn",
           "ShootingError", "injectivity_study"]
