"""The groups: SO(2), SE(2), SO(3), SE(3), SL(2), SL(3), Sim(2), Sim(3) and Rⁿ; injectivity study.

Layers above this package find a group by its name through :func:`by_name`
(never by importing a concrete class), so a new group is registered here,
once, by adding its class to :data:`GROUPS`.
"""

from __future__ import annotations

from liegeo.groups.base import LieGroup
from liegeo.groups.euclidean import Rn
from liegeo.groups.injectivity import InjectivityResult, injectivity_study
from liegeo.groups.rigid import SE2, SE3
from liegeo.groups.rotations import SO2, SO3
from liegeo.groups.similarity import Sim2, Sim3
from liegeo.groups.special_linear import SL2, SL3, ShootingError

#: Every group that can be made by name without arguments, by its name.
GROUPS: dict[str, type[LieGroup]] = {cls.__name__: cls for cls in (SO2, SE2, SO3, SE3, SL2, SL3,
                                                                 Sim2, Sim3)}


def by_name(name: str | LieGroup | type[LieGroup]) -> LieGroup:
    """The group called ``name`` (``"SE3"``, ``"SL2"``, …), made with its defaults.

    A :class:`LieGroup` instance is returned as it is, and a group class
    (``SO3`` instead of ``SO3()``) is instantiated, so callers can accept all
    three spellings.

    Raises
    ------
    ValueError
        ``name`` names no group; the message lists the names there are.
    TypeError
        ``name`` is neither a string, a group nor a group class.
    """
    if isinstance(name, LieGroup):
        return name
    if isinstance(name, type) and issubclass(name, LieGroup):
        return name()
    if not isinstance(name, str):
        raise TypeError(f"a group must be a LieGroup such as SO3(), or its name such as 'SO3'; "
                        f"got {type(name).__name__}")
    if name not in GROUPS:
        raise ValueError(f"no group named {name!r}; choose one of {sorted(GROUPS)} "
                         "(or pass an instance such as Rn(2))")
    return GROUPS[name]()


__all__ = ["GROUPS", "SE2", "SE3", "SL2", "SL3", "SO2", "SO3", "InjectivityResult", "LieGroup",
           "Rn", "ShootingError", "Sim2", "Sim3", "by_name", "injectivity_study"]
