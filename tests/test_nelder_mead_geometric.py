"""The geometric search on SO(3), SE(3), SL(2), SL(3): convergence, staying on the group,
operation counts on hand-worked cases, and chart mode (the paper's baseline)."""

import numpy as np
import pytest

from liegeo import SE3, SL2, SL3, SO3, Rn, nelder_mead

RUNS = 100
#: Success: the best vertex within 1e-6 of the target in the group's distance (the issue's bar).
SUCCESS = 1e-6
#: On-group tolerance for every vertex ever held (the issue's bar); rounding alone gives ~1e-15.
ON_GROUP = 1e-10


def _defect(group, xs):
    """Largest violation of the defining equations over the stacked elements ``xs``."""
    if isinstance(group, (SL2, SL3)):
        return float(np.max(np.abs(np.linalg.det(xs) - 1.0)))
    R = xs[..., :3, :3]
    orth = np.max(np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3)))
    det = np.max(np.abs(np.linalg.det(R) - 1.0))
    last_row = 0.0 if isinstance(group, SO3) else np.max(np.abs(xs[..., 3, :] - [0, 0, 0, 1]))
    return float(max(orth, det, last_row))


# (group, random scale of start and target, steps, adaptive, objective).
# SE(3) and SL(3) (6 and 8 dimensions) use Gao–Han's adaptive coefficients: with the
# classic ones Nelder–Mead stagnates short of the optimum in a few runs out of 100 in
# these dimensions (seen here: 5/100 on SL(3)), a known weakness the adaptive
# coefficients were designed to fix. On SL(3) the objective is the squared Frobenius
# (extrinsic) distance, which has the same minimiser, because each evaluation of the
# intrinsic distance is a matrix logarithm (~0.3 ms) and 100 runs must stay fast.
CASES = {
    "SO3": (SO3(), 1.0, 0.3, False, "intrinsic"),
    "SE3": (SE3(length_scale=1.0), 0.3, 0.3, True, "intrinsic"),
    "SL2": (SL2(), 0.3, 0.3, False, "intrinsic"),
    "SL3": (SL3(), 0.1, 0.1, True, "frobenius"),
}


@pytest.mark.slow
@pytest.mark.parametrize("name", list(CASES))
def test_converges_to_random_targets_on_the_group(name):
    group, scale, step, adaptive, objective = CASES[name]
    rng = np.random.default_rng(20070901)
    successes, ops = 0, set()
    for run in range(RUNS):
        target = group.random(rng, scale=scale)
        x0 = group.random(rng, scale=scale)
        if objective == "intrinsic":
            def f(x, target=target):
                return float(group.distance(x, target)) ** 2
        else:
            def f(x, target=target):
                return float(np.sum((x - target) ** 2))
        res = nelder_mead(f, x0, group, steps=step, xtol=1e-7, maxiter=3000,
                          adaptive=adaptive)
        successes += float(group.distance(res.x, target)) <= SUCCESS
        ops.update(rec.operation for rec in res.history)
        hist = res.history
        every = np.concatenate([np.stack([r.simplex for r in hist]).reshape((-1,) + group.shape),
                                np.stack([r.centroid for r in hist]),
                                np.stack([t.point for r in hist for t in r.trials])])
        assert _defect(group, every) <= ON_GROUP, f"{name} run {run} left the group"
        if run < 3:  # the recorded diameter is the paper's max_i d(x_1, x_i)
            for rec in hist[:: max(1, len(hist) // 20)]:
                d = group.distance(rec.simplex[0], rec.simplex[1:])
                assert rec.diameter == pytest.approx(float(np.max(d)), rel=1e-9, abs=1e-15)
    assert successes >= 99, f"{name}: {successes}/100 runs reached {SUCCESS}"
    assert {"reflect", "expand", "contract_inside"} <= ops


# ---------------------------------------------------------------------------------------
# Operation counts on hand-worked 2-D cases (coefficients 1, 2, 1/2, 1/2)
# ---------------------------------------------------------------------------------------

def test_hand_worked_quadratic():
    """f(x, y) = x² + y² from the simplex (-4,-4), (-4,-3), (-3,0); worked by hand:

    start   f = 32, 25, 9  → ordered x1=(-3,0) 9, x2=(-4,-3) 25, x3=(-4,-4) 32.  3 calls
    iter 0  c = (-3.5,-1.5); x_r = 2c - x3 = (-3,1), f = 10; 9 ≤ 10 < 25 → reflect.    1 call
            simplex (-3,0) 9, (-3,1) 10, (-4,-3) 25
    iter 1  c = (-3,0.5); x_r = (-2,4), f = 20; 10 ≤ 20 < 25 → outside contraction
            x_oc = 1.5c - 0.5x3 = (-2.5,2.25), f = 6.25+5.0625 = 11.3125 ≤ 20 → accept.  2 calls
            simplex (-3,0) 9, (-3,1) 10, (-2.5,2.25) 11.3125
    iter 2  c = (-3,0.5); x_r = (-3.5,-1.25), f = 13.8125 ≥ 11.3125 → inside contraction
            x_ic = 0.5c + 0.5x3 = (-2.75,1.375), f = 7.5625+1.890625 = 9.453125 < 11.3125
            → accept.                                                                 2 calls
            simplex (-3,0) 9, (-2.75,1.375) 9.453125, (-3,1) 10
    iter 3  c = (-2.875,0.6875); x_r = (-2.75,0.375), f = 7.703125 < 9 → expand
            x_e = 3c - 2x3 = (-2.625,0.0625), f = 6.890625+0.00390625 = 6.89453125 < 7.703125
            → accept the expansion.                                                  2 calls
    """
    sim = np.array([[-4.0, -4.0], [-4.0, -3.0], [-3.0, 0.0]])
    res = nelder_mead(lambda x: float(x @ x), sim[0], Rn(2), initial_simplex=sim,
                      maxiter=4, xtol=0.0)
    assert [r.operation for r in res.history] == ["reflect", "contract_outside",
                                                   "contract_inside", "expand"]
    assert [[(t.name, t.accepted) for t in r.trials] for r in res.history] == [
        [("reflect", True)],
        [("reflect", False), ("contract_outside", True)],
        [("reflect", False), ("contract_inside", True)],
        [("reflect", False), ("expand", True)]]
    expected_points = [[(-3, 1)], [(-2, 4), (-2.5, 2.25)], [(-3.5, -1.25), (-2.75, 1.375)],
                       [(-2.75, 0.375), (-2.625, 0.0625)]]
    for rec, pts in zip(res.history, expected_points, strict=True):
        np.testing.assert_array_equal([t.point for t in rec.trials], pts)  # exact binary values
    np.testing.assert_array_equal(res.history[3].centroid, [-2.875, 0.6875])
    assert res.nfev == 3 + 1 + 2 + 2 + 2
    np.testing.assert_array_equal(res.fvals, [6.89453125, 9.0, 9.453125])
    assert "f(x_e)=6.89453 < f(x_r)=7.70312" in res.history[3].decision


def _table(values, default=10.0):
    """f given by a table of exact points (anything else: ``default``)."""
    return lambda x: values.get(tuple(float(v) for v in x), default)


def test_hand_worked_shrinks_and_rejected_expansion():
    """Table functions on the simplex x1=(0,0) f=0, x2=(1,0) f=1, x3=(0,1) f=2; c = (0.5,0):

    * x_r = (1,-1) f=10 ≥ 2 → inside contraction x_ic = (0.25,0.5) f=10 ≥ 2 → shrink to
      (0.5,0), (0,0.5): 3 + 2 + 2 = 7 calls.
    * x_r = (1,-1) f=1.5, 1 ≤ 1.5 < 2 → outside contraction x_oc = (0.75,-0.5) f=10 > 1.5
      → shrink: again 7 calls.
    * x_r = (1,-1) f=-1 < 0 → expansion x_e = 3c - 2x3 = (1.5,-2) f=10 ≥ -1 → keep x_r
      (operation "reflect" with a rejected expansion trial): 5 calls.
    """
    sim = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    base = {(0.0, 0.0): 0.0, (1.0, 0.0): 1.0, (0.0, 1.0): 2.0}
    kw = dict(initial_simplex=sim, maxiter=1, xtol=0.0)

    inside = nelder_mead(_table(base), sim[0], Rn(2), **kw)
    rec = inside.history[0]
    assert rec.operation == "shrink" and inside.nfev == 7
    assert [(t.name, t.accepted) for t in rec.trials] == [
        ("reflect", False), ("contract_inside", False), ("shrink", True), ("shrink", True)]
    np.testing.assert_array_equal(rec.trials[1].point, [0.25, 0.5])
    np.testing.assert_array_equal(rec.simplex, [[0, 0], [0.5, 0], [0, 0.5]])
    assert "f(x_ic)=10 ≥ f(x_3)=2: shrink" in rec.decision

    outside = nelder_mead(_table({**base, (1.0, -1.0): 1.5}), sim[0], Rn(2), **kw)
    rec = outside.history[0]
    assert rec.operation == "shrink" and outside.nfev == 7
    assert [t.name for t in rec.trials] == ["reflect", "contract_outside", "shrink", "shrink"]
    np.testing.assert_array_equal(rec.trials[1].point, [0.75, -0.5])

    expand = nelder_mead(_table({**base, (1.0, -1.0): -1.0}), sim[0], Rn(2), **kw)
    rec = expand.history[0]
    assert rec.operation == "reflect" and expand.nfev == 5
    assert [(t.name, t.accepted) for t in rec.trials] == [("reflect", True), ("expand", False)]
    np.testing.assert_array_equal(rec.trials[1].point, [1.5, -2.0])
    np.testing.assert_array_equal(rec.simplex[0], [1.0, -1.0])


# ---------------------------------------------------------------------------------------
# Chart mode: the classical algorithm on local coordinates
# ---------------------------------------------------------------------------------------

def test_chart_mode_is_classical_nelder_mead_on_coordinates():
    """chart="euler-zyx" on SE(3) must be exactly nelder_mead on Rn(6) of f∘from_coords,
    step for step, with every point returned as a group element."""
    group = SE3()
    rng = np.random.default_rng(3)
    target = group.random(rng, scale=0.3)

    def f(x):
        return float(group.distance(x, target)) ** 2

    x0 = group.random(rng, scale=0.3)
    steps = np.array([0.1, 0.1, 0.1, 0.2, 0.2, 0.2])
    res = nelder_mead(f, x0, group, steps, chart="euler-zyx", maxiter=150)
    q0 = group.to_coords(x0, "euler-zyx")
    ref = nelder_mead(lambda q: f(group.from_coords(q, "euler-zyx")), q0, Rn(6), steps,
                      maxiter=150)
    assert res.chart == "euler-zyx" and ref.chart is None
    assert (res.nit, res.nfev, res.message) == (ref.nit, ref.nfev, ref.message)
    assert [r.operation for r in res.history] == [r.operation for r in ref.history]
    to_group = [group.from_coords(q, "euler-zyx") for q in ref.simplex]
    np.testing.assert_allclose(res.simplex, to_group, rtol=0, atol=1e-15)
    np.testing.assert_allclose(res.x, group.from_coords(ref.x, "euler-zyx"), rtol=0, atol=1e-15)
    for a, b in zip(res.history, ref.history, strict=True):  # history in group elements
        assert a.simplex.shape == (7, 4, 4) and a.centroid.shape == (4, 4)
        assert all(t.point.shape == (4, 4) for t in a.trials)
        np.testing.assert_allclose(a.centroid, group.from_coords(b.centroid, "euler-zyx"),
                                   rtol=0, atol=1e-15)
        assert a.diameter == b.diameter  # Euclidean, between coordinate vectors
    group.check(res.simplex)
    with pytest.raises(ValueError, match="no chart 'iwasawa'"):
        nelder_mead(f, x0, group, chart="iwasawa")
