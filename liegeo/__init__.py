"""liegeo — geometric optimisation on Lie groups, and its use in image registration.

A teaching toolkit after S. Lee, M. Choi, H. Kim & F. C. Park, *Geometric Direct
Search Algorithms for Image Registration* (IEEE TIP 16(9), 2215–2224, 2007). Data flows
group → optimiser → registration → plots/widgets → notebooks; see the
README's architecture section. ``liegeo.viz``, ``liegeo.widgets`` and
``liegeo.views3d`` are imported on demand (they load matplotlib,
ipywidgets and pyvista).
"""

import importlib
import sys
import types

#: Where each name of :data:`__all__` is defined: imported on first use (PEP 562), so that
#: ``import liegeo`` (and the command line's start, which a ``liegeo serve`` process then
#: answers) costs no numpy, scipy or numba until a name is asked for.
_HOMES = {
    "data": None,
    "make_case": "liegeo.cases",
    **dict.fromkeys(("LogPrecisionError", "NoRealLogError", "NotInGroupError"), "liegeo.errors"),
    **dict.fromkeys(("SE2", "SE3", "SL2", "SL3", "SO2", "SO3", "InjectivityResult", "LieGroup",
                     "Rn", "ShootingError", "Sim2", "Sim3", "injectivity_study"),
                    "liegeo.groups"),
    **dict.fromkeys(("IterationRecord", "Trial"), "liegeo.history"),
    "Image": "liegeo.image",
    "load": "liegeo.io",
    "mutual_information": "liegeo.mutual_information",
    **dict.fromkeys(("NelderMeadResult", "nelder_mead"), "liegeo.nelder_mead"),
    **dict.fromkeys(("RegistrationResult", "register"), "liegeo.registration"),
    "warp": "liegeo.warp",
}


def __getattr__(attribute: str):
    """A name of :data:`__all__` from its module, or a submodule (``liegeo.viz``), imported
    now and kept."""
    if attribute in _HOMES:
        home = _HOMES[attribute]
        value = (importlib.import_module(f"liegeo.{attribute}") if home is None
                 else getattr(importlib.import_module(home), attribute))
    elif not attribute.startswith("_"):
        try:
            value = importlib.import_module(f"liegeo.{attribute}")
        except ModuleNotFoundError as err:
            if err.name != f"liegeo.{attribute}":
                raise
            raise AttributeError(f"module 'liegeo' has no attribute {attribute!r}") from None
    else:
        raise AttributeError(f"module 'liegeo' has no attribute {attribute!r}")
    globals()[attribute] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


class _Package(types.ModuleType):
    """``liegeo`` itself: ``liegeo.warp``, ``liegeo.nelder_mead`` and
    ``liegeo.mutual_information`` stay the functions of :data:`__all__` after their
    modules are imported (the import system sets a package's attribute to each submodule
    it loads)."""

    def __setattr__(self, name: str, value) -> None:
        if isinstance(value, types.ModuleType) and _HOMES.get(name) == value.__name__:
            value = getattr(value, name)
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package


__all__ = [
    "SE2",
    "SE3",
    "SL2",
    "SL3",
    "SO2",
    "SO3",
    "Image",
    "InjectivityResult",
    "IterationRecord",
    "LieGroup",
    "LogPrecisionError",
    "NelderMeadResult",
    "NoRealLogError",
    "NotInGroupError",
    "RegistrationResult",
    "Rn",
    "ShootingError",
    "Sim2",
    "Sim3",
    "Trial",
    "data",
    "injectivity_study",
    "load",
    "make_case",
    "mutual_information",
    "nelder_mead",
    "register",
    "warp",
]
__version__ = "0.1.0"
