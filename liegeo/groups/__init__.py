"""The groups: SO(2), SE(2), SO(3), SE(3), SL(2), SL(3), Sim(2), Sim(3) and Rⁿ; injectivity study.

Layers above this package find a group by its name through :func:`by_name`
(never by importing a concrete class), so a new group is registered here,
once, by adding its class to :data:`GROUPS`.
"""

from __future__ import annotations

import ast
from collections.abc import Callable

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


#: The groups a saved file (``repr(group)``) can name: the registry, plus Rn (it needs
#: its dimension).
LOADABLE: dict[str, Callable[..., LieGroup]] = {**GROUPS, "Rn": Rn}


def from_repr(text: str) -> LieGroup:
    """Rebuild a group from ``repr(group)`` without evaluating code.

    The name is looked up in :data:`liegeo.groups.GROUPS` (or is ``Rn``) and
    called with the repr's literal arguments (``Rn(3)``,
    ``SE3(length_scale=10.0)``), read by :func:`ast.literal_eval`.
    """
    try:
        call = ast.parse(text, mode="eval").body
        if not (isinstance(call, ast.Call) and isinstance(call.func, ast.Name)):
            raise ValueError("not a call")
        args = [ast.literal_eval(a) for a in call.args]
        kwargs = {k.arg: ast.literal_eval(k.value) for k in call.keywords}
    except (SyntaxError, ValueError) as err:
        raise ValueError(f"cannot rebuild a group from {text!r}") from err
    if call.func.id not in LOADABLE:
        raise ValueError(f"no group named {call.func.id!r} (from {text!r}); liegeo knows "
                         f"{sorted(LOADABLE)}")
    try:
        group = LOADABLE[call.func.id](*args, **kwargs)
    except (TypeError, ValueError) as err:
        raise ValueError(f"cannot rebuild a group from {text!r}: {err}") from err
    if repr(group) != text:
        raise ValueError(f"rebuilding {text!r} gave {group!r}")
    return group


__all__ = ["GROUPS", "SE2", "SE3", "SL2", "SL3", "SO2", "SO3", "InjectivityResult", "LieGroup",
           "Rn", "ShootingError", "Sim2", "Sim3", "by_name", "from_repr", "injectivity_study"]
