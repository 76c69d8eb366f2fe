"""The injectivity study of the paper's Fig. 1 (MATH.md §2), for SL(2) and SL(3).

Along lines ``t ↦ t·u`` through the origin of the Iwasawa coordinates (``u``
uniform on the unit sphere, ``t ∈ [−extent, extent]``) build
``A = from_coords(t·u)`` and measure ``‖exp(log A) − A‖_F``; along the same lines
in the Lie-algebra coordinates measure ``‖log(exp X) − X‖_F`` for ``X = hat(t·u)``.
Errors near machine precision mean exp and log are inverse to each other there.
Where ``A`` has no real logarithm the study counts it and records where
(**beyond** the paper), instead of leaving it out silently.
"""

from __future__ import annotations

import pathlib
import time
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from liegeo.groups.base import Array, as_rng
from liegeo.groups.special_linear import SL2, SL3, _SpecialLinear

#: Errors of exactly 0 (at t = 0) are drawn at this height on the log axis.
PLOT_FLOOR = 1e-18


@dataclass
class InjectivityResult:
    """Outcome of :func:`injectivity_study`.

    Attributes
    ----------
    group : str
        ``"SL2"`` or ``"SL3"``.
    t : array ``(n_points,)``
        Line parameter.
    directions : array ``(n_lines, dim)``
        The direction ``u`` of each line (Iwasawa and Lie-algebra coordinates).
    errors : array ``(n_lines, n_points)``
        ``‖exp(log A) − A‖_F``; NaN where log failed.
    algebra_errors : array ``(n_lines, n_points)``
        ``‖log(exp X) − X‖_F`` for ``X = hat(t·u)``; NaN where log failed.
    failed, algebra_failed : bool arrays ``(n_lines, n_points)``
        Where there was no real logarithm.
    seconds : float
        Wall-clock time of the study.
    """

    group: str
    t: Array
    directions: Array
    errors: Array
    algebra_errors: Array
    failed: Array
    algebra_failed: Array
    seconds: float

    @property
    def mean_error(self) -> Array:
        """Mean of :attr:`errors` over the lines where log succeeded, ``(n_points,)``."""
        return _nan_stat(np.nanmean, self.errors)

    @property
    def max_error(self) -> Array:
        """Maximum of :attr:`errors` over the lines where log succeeded, ``(n_points,)``."""
        return _nan_stat(np.nanmax, self.errors)

    @property
    def algebra_mean_error(self) -> Array:
        """Mean of :attr:`algebra_errors` over the lines, ``(n_points,)``."""
        return _nan_stat(np.nanmean, self.algebra_errors)

    @property
    def algebra_max_error(self) -> Array:
        """Maximum of :attr:`algebra_errors` over the lines, ``(n_points,)``."""
        return _nan_stat(np.nanmax, self.algebra_errors)

    @property
    def n_failures(self) -> int:
        """Number of points ``A`` with no real logarithm."""
        return int(np.count_nonzero(self.failed))

    @property
    def failure_t(self) -> Array:
        """Line parameter ``t`` of each failure, ``(n_failures,)``."""
        return self.t[np.nonzero(self.failed)[1]]

    @property
    def failure_directions(self) -> Array:
        """Direction ``u`` of each failure, ``(n_failures, dim)``."""
        return self.directions[np.nonzero(self.failed)[0]]

    @property
    def failure_coords(self) -> Array:
        """Iwasawa coordinates ``t·u`` of each failure, ``(n_failures, dim)``."""
        return self.failure_t[:, None] * self.failure_directions

    def plot(self, ax=None):
        """Semilog plot of the mean and max errors against ``t``, failures marked.

        Parameters
        ----------
        ax : matplotlib Axes, optional
            Drawn into; a new figure is made if omitted.

        Returns
        -------
        matplotlib Axes
        """
        import matplotlib.pyplot as plt

        if ax is None:
            _, ax = plt.subplots(figsize=(7, 4.2), layout="constrained")
        floor = PLOT_FLOOR
        for values, label, style in (
                (self.mean_error, "mean ‖exp(log A) − A‖", "C0-"),
                (self.max_error, "max ‖exp(log A) − A‖", "C0:"),
                (self.algebra_mean_error, "mean ‖log(exp X) − X‖", "C1-"),
                (self.algebra_max_error, "max ‖log(exp X) − X‖", "C1:")):
            ax.semilogy(self.t, np.maximum(values, floor), style, label=label)
        ax.axhline(np.finfo(float).eps, color="0.6", lw=0.8, ls="--", label="machine ε")
        if self.n_failures:
            ts, counts = np.unique(self.failure_t, return_counts=True)
            ax.scatter(ts, np.full(ts.shape, 10 * floor), marker="x", color="C3",
                       s=12 + 30 * counts / counts.max(),
                       label=f"no real log: {self.n_failures} of {self.failed.size} points")
        norms = np.linalg.norm(self.directions, axis=1)
        unit = "|u| = 1" if np.allclose(norms, 1.0) else (
            f"|u| = {norms[0]:.3g}" if np.allclose(norms, norms[0]) else "u as given")
        ax.set_xlabel(f"line parameter t (Iwasawa coordinates t·u, {unit})")
        ax.set_ylabel("round-trip error (Frobenius)")
        n_lines = len(self.directions)
        ax.set_title(f"{self.group}: exp∘log and log∘exp along {n_lines} "
                     f"line{'s' if n_lines > 1 else ''} through the origin")
        ax.legend(fontsize="small", loc="upper left")
        ax.set_ylim(floor / 2, 1e2)
        return ax

    def save_figure(self, path: str | pathlib.Path, dpi: int = 120) -> pathlib.Path:
        """Draw :meth:`plot` into a new figure and save it (PNG, PDF, … by suffix)."""
        import matplotlib.pyplot as plt

        ax = self.plot()
        path = pathlib.Path(path)
        ax.figure.savefig(path, dpi=dpi)
        plt.close(ax.figure)
        return path


def _nan_stat(stat, a: Array) -> Array:
    """``stat`` over axis 0 ignoring NaN; NaN (no warning) where a column is all NaN."""
    out = np.full(a.shape[1], np.nan)
    some = ~np.all(np.isnan(a), axis=0)
    out[some] = stat(a[:, some], axis=0)
    return out


def _resolve(group: str | _SpecialLinear) -> _SpecialLinear:
    if isinstance(group, _SpecialLinear):
        return group
    groups = {"SL2": SL2, "SL3": SL3}
    if group not in groups:
        raise ValueError(f"injectivity_study needs SL2() or SL3() (or 'SL2'/'SL3'), got {group!r}")
    return groups[group]()


def injectivity_study(group: str | _SpecialLinear, n_lines: int = 2000, extent: float = 1.5,
                      n_points: int | None = None, seed: int | np.random.Generator | None = 0,
                      directions: ArrayLike | None = None) -> InjectivityResult:
    """Round-trip errors of exp and log along lines through the origin (Fig. 1).

    Parameters
    ----------
    group : SL2, SL3, "SL2" or "SL3"
    n_lines : int
        Number of random directions, uniform on the unit sphere of R^dim.
    extent : float
        ``t`` runs over ``[−extent, extent]``.
    n_points : int, optional
        Points per line, odd so that ``t = 0`` is included; default 61 (SL2) or
        31 (SL3, whose log is ~100× more expensive per point).
    seed : int or Generator
        For the directions.
    directions : array ``(k, dim)``, optional
        Use these directions as given (not normalised) instead of random ones.
        The paper's single line from (−1.5, −1.5, −1.5) to (1.5, 1.5, 1.5) is
        ``directions=[[1, 1, 1]], extent=1.5``.

    Returns
    -------
    InjectivityResult

    Examples
    --------
    >>> from liegeo import injectivity_study
    >>> r = injectivity_study("SL2", n_lines=200)
    >>> bool(r.max_error.max() < 1e-13), r.n_failures
    (True, 0)
    """
    start = time.perf_counter()
    g = _resolve(group)
    if n_points is None:
        n_points = 61 if g.n == 2 else 31
    if not (int(n_points) == n_points and n_points >= 2):
        raise ValueError(f"n_points must be an integer >= 2, got {n_points!r}")
    if not (np.isfinite(extent) and extent > 0):
        raise ValueError(f"extent must be a positive finite number, got {extent!r}")
    t = np.linspace(-extent, extent, int(n_points))
    if directions is None:
        if not (int(n_lines) == n_lines and n_lines >= 1):
            raise ValueError(f"n_lines must be a positive integer, got {n_lines!r}")
        u = as_rng(seed).standard_normal((int(n_lines), g.dim))
        u /= np.linalg.norm(u, axis=1, keepdims=True)
    else:
        u = np.atleast_2d(np.asarray(directions, dtype=float))
        if u.ndim != 2 or u.shape[1] != g.dim:
            raise ValueError(f"directions must have shape (k, {g.dim}), got {u.shape}")
        if not np.all(np.isfinite(u)) or np.any(np.linalg.norm(u, axis=1) == 0):
            raise ValueError("directions must be finite and non-zero")
    q = t[None, :, None] * u[:, None, :]                   # (n_lines, n_points, dim)

    A = g.from_coords(q)
    v, ok = g.try_log(A)
    v = np.where(ok[..., None], v, 0.0)
    errors = np.linalg.norm(g.exp(v) - A, axis=(-2, -1))
    errors[~ok] = np.nan

    w, ok_alg = g.try_log(g.exp(q))
    algebra_errors = np.linalg.norm(g.hat(np.where(ok_alg[..., None], w, 0.0)) - g.hat(q),
                                    axis=(-2, -1))
    algebra_errors[~ok_alg] = np.nan
    return InjectivityResult(group=g.name, t=t, directions=u, errors=errors,
                             algebra_errors=algebra_errors, failed=~ok,
                             algebra_failed=~ok_alg, seconds=time.perf_counter() - start)
