"""On Rⁿ the engine is scipy's Nelder–Mead: same steps, same ties, same counts.

The reference is ``scipy.optimize.minimize(method="Nelder-Mead")`` itself, run
with the same start simplex and coefficients. scipy's iteration counter starts
at 1 and its loop runs while ``iterations < maxiter``, so scipy's
``maxiter = M + 1`` does M iterations, like ``nelder_mead(maxiter=M)``.
"""

import numpy as np
import pytest
from scipy.optimize import minimize, rosen

from liegeo import Rn, nelder_mead

M = 200
#: The issue asks for agreement to 1e-10; the two in fact agree to the bit
#: (same arithmetic form for every trial point), this only allows a last-bit change
#: should numpy ever reorder a reduction.
TOL = 1e-10


def staircase(x):
    """A piecewise-constant bowl: many exactly tied f values, so the tie-breaking
    of the ordering (np.argsort) and the strict/non-strict comparisons matter."""
    w = np.array([1.0, 3.0, 9.0])
    return float(np.floor(20.0 * np.sum(w * (x - 0.3) ** 2))) / 20.0


def scipy_simplex(x0):
    """scipy's own default start simplex (5 % of each non-zero coordinate)."""
    return np.vstack([x0, x0 + np.diag(np.where(x0 != 0, 0.05 * x0, 0.00025))])


CASES = {
    "rosenbrock-2d": (rosen, np.array([-2.0, 2.0])),
    "rosenbrock-5d": (rosen, np.linspace(-1.0, 1.5, 5)),
    "staircase-3d": (staircase, np.array([1.5, -1.0, 2.0])),
}


class Recorder:
    """Wrap f and log every point it is called with, in order."""

    def __init__(self, f):
        self.f, self.points = f, []

    def __call__(self, x):
        self.points.append(np.array(x, dtype=float))
        return self.f(x)


@pytest.mark.parametrize("adaptive", [False, True], ids=["classic", "adaptive"])
@pytest.mark.parametrize("case", list(CASES))
def test_same_steps_as_scipy(case, adaptive):
    f, x0 = CASES[case]
    sim = scipy_simplex(x0)
    ref_f = Recorder(f)
    calls_per_iteration = []
    ref = minimize(ref_f, x0, method="Nelder-Mead",
                   callback=lambda _: calls_per_iteration.append(len(ref_f.points)),
                   options={"initial_simplex": sim, "xatol": 0, "fatol": 0,
                            "maxiter": M + 1, "adaptive": adaptive, "return_all": True})
    assert ref.nit == M + 1  # scipy really ran all 200 iterations (no collapse to one point)

    ours_f = Recorder(f)
    res = nelder_mead(ours_f, x0, Rn(len(x0)), initial_simplex=sim, xtol=0.0, maxiter=M,
                      adaptive=adaptive, collapse_tol=0.0)  # scipy has no collapse test
    assert res.nit == M and res.message.startswith("maxiter")

    best = np.array([rec.simplex[0] for rec in res.history])
    np.testing.assert_allclose(best, np.array(ref.allvecs[1:]), rtol=0, atol=TOL)
    np.testing.assert_allclose(res.simplex, ref.final_simplex[0], rtol=0, atol=TOL)
    np.testing.assert_allclose(res.fvals, ref.final_simplex[1], rtol=0, atol=TOL)
    assert res.x == pytest.approx(ref.x, abs=TOL) and res.fun == pytest.approx(ref.fun, abs=TOL)
    assert res.nfev == ref.nfev

    # Every point scipy evaluated, in scipy's order, is one of our trial points in the same
    # order; and the number of calls in each iteration matches the record's trials.
    assert len(ours_f.points) == len(ref_f.points)
    np.testing.assert_allclose(np.array(ours_f.points), np.array(ref_f.points), rtol=0, atol=TOL)
    ours_calls = len(x0) + 1 + np.cumsum([len(rec.trials) for rec in res.history])
    np.testing.assert_array_equal(ours_calls, calls_per_iteration)


def test_adaptive_coefficients_are_gao_han():
    """adaptive=True on 5-D must take other steps than the classic coefficients
    (otherwise the adaptive parity case above would test nothing new)."""
    f, x0 = CASES["rosenbrock-5d"]
    kw = dict(initial_simplex=scipy_simplex(x0), xtol=0.0, maxiter=50, collapse_tol=0.0)
    classic = nelder_mead(f, x0, Rn(5), **kw)
    adaptive = nelder_mead(f, x0, Rn(5), adaptive=True, **kw)
    assert not np.allclose(classic.simplex, adaptive.simplex)
    # n = 5: gamma = 1 + 2/5, so the first expansion, if any, lies at t = -1.4 on the
    # geodesic from the centroid to the worst vertex.
    rec = next(r for r in adaptive.history if r.operation == "expand")
    xw = rec.simplex_before[-1]
    np.testing.assert_allclose(rec.trials[1].point, 2.4 * rec.centroid - 1.4 * xw, rtol=1e-14)


def test_evaluation_cap_matches_scipy():
    """maxfev: an iteration that would exceed the cap is abandoned, as in scipy."""
    f, x0 = CASES["rosenbrock-5d"]
    sim = scipy_simplex(x0)
    for cap in (4, 57, 200):
        ref = minimize(f, x0, method="Nelder-Mead",
                       options={"initial_simplex": sim, "xatol": 0, "fatol": 0, "maxfev": cap})
        res = nelder_mead(f, x0, Rn(5), initial_simplex=sim, xtol=0.0, maxfev=cap,
                          collapse_tol=0.0)
        assert res.nfev == ref.nfev == cap
        assert res.message.startswith("maxfev")
        np.testing.assert_allclose(res.simplex, ref.final_simplex[0], rtol=0, atol=TOL)
        np.testing.assert_allclose(res.fvals, ref.final_simplex[1], rtol=0, atol=TOL)
