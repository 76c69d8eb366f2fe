"""The plan of a registration: which stages (groups) run, at which pyramid levels, in
which order, with which start-simplex steps.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from numpy.typing import NDArray

from liegeo.groups import GROUPS, by_name
from liegeo.groups.base import LieGroup
from liegeo.registration.options import PIPELINES, REFINE_STEP


def _stages(group: str | LieGroup | type[LieGroup], ndim: int) -> list[LieGroup]:
    """The groups to run in order, checked against the image dimension ``ndim``."""
    if isinstance(group, str) and group in PIPELINES:
        return [by_name(name) for name in PIPELINES[group][ndim]]
    try:
        g = by_name(group)
    except (ValueError, TypeError) as err:
        raise ValueError(f"unknown registration group {group!r}; choose a group acting on "
                         f"{ndim}-D images ({', '.join(_image_groups(ndim))}) or a pipeline "
                         f"({', '.join(PIPELINES)})") from err
    if g.space_dim is None:
        raise ValueError(f"{g.name} does not act on images (space_dim is None); choose one of "
                         f"{', '.join(_image_groups(ndim))}")
    if g.space_dim != ndim:
        raise ValueError(f"group {g.name} acts on {g.space_dim}-D images but the images are "
                         f"{ndim}-D; use one of {', '.join(_image_groups(ndim))}")
    if g.name in GROUPS and g != by_name(g.name):
        raise ValueError(f"pass the group by name ({g.name!r}): register() sets its own length "
                         "scale (see 'Units of the search')")
    return [g]


def _image_groups(ndim: int) -> list[str]:
    """Names of the registered groups acting on ``ndim``-D images."""
    return [name for name, cls in GROUPS.items() if cls.space_dim == ndim]



@dataclass
class Step:
    """One entry of a registration plan: run stage ``stage`` at downsampling ``factor``.

    Attributes
    ----------
    stage : int
        Index of the group in the pipeline (0 for a single group).
    factor : int
        Downsampling factor of the images (1: full resolution).
    steps : float or ndarray ``(dim,)``
        Start-simplex steps in search units.
    finest : bool
        Whether this is the finest level (cubic interpolation if asked,
        ``xtol_mm``); coarse levels interpolate linearly and stop at
        :data:`COARSE_XTOL_VOXELS` of their voxel.
    """

    stage: int
    factor: int
    steps: float | NDArray
    finest: bool


def make_plan(n_stages: int, levels: Sequence[int], steps: float | NDArray,
              rounds: int = 1, fine: float = 1.0) -> list[Step]:
    """The runs of a registration, in order: every stage coarse to fine, then refinements.

    Each level starts from the previous level's answer, its steps scaled by
    ``factor / levels[0]``, and by ``fine`` more at the finest level when it
    follows a coarser one (:func:`register` passes :data:`FINE_STEP`). For a
    pipeline (``n_stages > 1``), ``rounds − 1`` more passes run every stage at
    the finest level with steps × :data:`REFINE_STEP`, the other stages held
    fixed: the SL stage cannot move the rigid stage's translation, so the
    paper's single pass leaves its error in place (0.40 mm on the CT slice
    with a 5 % stretch; 0.021 mm after two passes, 0.023 mm after three —
    more passes change little).

    Examples
    --------
    >>> [(s.stage, s.factor) for s in make_plan(2, (2, 1), 0.08, rounds=2)]
    [(0, 2), (0, 1), (1, 2), (1, 1), (0, 1), (1, 1)]
    """
    finest = levels[-1]
    plan = [Step(k, f, steps * f / levels[0] * (fine if f == finest and len(levels) > 1
                                                 else 1.0), f == finest)
            for k in range(n_stages) for f in levels]
    if n_stages > 1:
        plan += [Step(k, finest, steps * REFINE_STEP, True) for _ in range(rounds - 1)
                 for k in range(n_stages)]
    return plan
