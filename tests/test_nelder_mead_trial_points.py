"""Every point the geometric search evaluates on Rⁿ, SO(3), SE(3), SL(2) is the one MATH.md §3
prescribes, recomputed here with independent references (numpy vector arithmetic,
scipy.spatial.transform, scipy.linalg.expm/logm, and a constrained minimiser for the SL(2)
mean): the start simplex x0·exp(h_k E_k), the centroid, the trial points
p(t) = c·exp(−t·log(c⁻¹x_w)) at t = α, αγ, αβ, −β and the shrink x_1·exp(δ·log(x_1⁻¹x_i)),
for the paper's coefficients and for α ≠ 1 (where p(γ) and p(αγ) differ); and the xtol stop."""

import numpy as np
import pytest
from scipy.linalg import expm, logm
from scipy.optimize import minimize
from scipy.spatial.transform import Rotation

from liegeo import SE3, SL2, SO3, Rn, nelder_mead

#: (α, γ, β, δ): the paper's, and a set with α ≠ 1 in which every product αγ, αβ differs
#: from γ, β (a code that wrote p(γ) for the expansion would put x_e elsewhere).
COEFFICIENTS = {"paper": (1.0, 2.0, 0.5, 0.5), "alpha1.5": (1.5, 2.5, 0.3, 0.4)}
#: scipy's expm/logm (Padé, Schur) on these well-conditioned 2×2/3×3 matrices are accurate
#: to ~1e-14; after a few products 1e-11 still separates rounding from a wrong point (≥1e-3).
TOL = 1e-11


def t_of(name, alpha, gamma, beta):
    """MATH.md §3: x_r = p(α), x_e = p(αγ), x_oc = p(αβ), x_ic = p(−β)."""
    return {"reflect": alpha, "expand": alpha * gamma, "contract_outside": alpha * beta,
            "contract_inside": -beta}[name]


def sl2_hat(v):
    """The documented sl(2) basis: θ rotation, a stretch, b symmetric shear."""
    th, a, b = v
    return np.array([[a, b - th], [b + th, -a]])


def curve(group, c, x, t):
    """c·exp(t·log(c⁻¹x)) by scipy (expm/logm; SO(3): Rotation's rotation vectors); SE(3):
    rotation by that rule, translation straight; Rⁿ: the straight line c + t (x − c)."""
    if isinstance(group, Rn):
        return c + t * (x - c)
    if isinstance(group, SO3):      # the quaternion route of scipy's Rotation
        rel = Rotation.from_matrix(c.T @ x).as_rotvec()
        return (Rotation.from_matrix(c) * Rotation.from_rotvec(t * rel)).as_matrix()
    if isinstance(group, SE3):
        out = np.eye(4)
        out[:3, :3] = curve(SO3(), c[:3, :3], x[:3, :3], t)
        out[:3, 3] = c[:3, 3] + t * (x[:3, 3] - c[:3, 3])
        return out
    return c @ np.real(expm(t * logm(np.linalg.solve(c, x))))


def sl2_nearest(M):
    """argmin ‖X − M‖_F over det X = 1 (2×2), without the Proposition 1 solver under test.

    SLSQP on the constraint from several starts, each polished by Newton's method on the
    Lagrange conditions X − M = μ·cof(X), det X = 1 (cof(X) = ∂det/∂X) to machine precision;
    the nearest stationary point wins.
    """
    m = M.ravel()

    def cof(v):
        return np.array([v[3], -v[2], -v[1], v[0]])

    det_con = {"type": "eq", "fun": lambda v: v[0] * v[3] - v[1] * v[2] - 1.0, "jac": cof}
    dcof = np.array([[0, 0, 0, 1], [0, 0, -1, 0], [0, -1, 0, 0], [1, 0, 0, 0]], dtype=float)
    best = None
    for start in (m / np.sqrt(abs(np.linalg.det(M))), np.eye(2).ravel(), m):
        v = minimize(lambda v: np.sum((v - m) ** 2), start, jac=lambda v: 2 * (v - m),
                     method="SLSQP", constraints=[det_con],
                     options={"ftol": 1e-12, "maxiter": 200}).x
        mu = (v - m) @ cof(v) / (cof(v) @ cof(v))
        for _ in range(20):                       # Newton on the 5 Lagrange equations
            r = np.append(v - m - mu * cof(v), v[0] * v[3] - v[1] * v[2] - 1.0)
            J = np.zeros((5, 5))
            J[:4, :4], J[:4, 4], J[4, :4] = np.eye(4) - mu * dcof, -cof(v), cof(v)
            step = np.linalg.solve(J, -r)
            v, mu = v + step[:4], mu + step[4]
            if np.max(np.abs(step)) < 1e-16:
                break
        if np.max(np.abs(v - m - mu * cof(v))) < 1e-13 and abs(np.linalg.det(v.reshape(2, 2))
                                                                - 1) < 1e-13:
            if best is None or np.sum((v - m) ** 2) < np.sum((best - m) ** 2):
                best = v
    assert best is not None
    return best.reshape(2, 2)


def centroid(group, xs):
    """The extrinsic mean of MATH.md §1–2, each from a reference that is not liegeo's."""
    if isinstance(group, Rn):
        return np.add.reduce(xs, 0) / len(xs)
    if isinstance(group, SL2):      # eq. (27): the projection of the arithmetic mean
        return sl2_nearest(np.mean(xs, axis=0))
    R = Rotation.from_matrix(xs[..., :3, :3]).mean().as_matrix()
    if isinstance(group, SO3):
        return R
    out = np.eye(4)
    out[:3, :3], out[:3, 3] = R, xs[:, :3, 3].mean(axis=0)
    return out


def start_vertices(group, x0, h):
    if isinstance(group, Rn):
        return [x0] + [x0 + hk * e for hk, e in zip(h, np.eye(group.dim), strict=True)]
    if isinstance(group, SO3):
        return [x0] + [x0 @ Rotation.from_rotvec(hk * e).as_matrix()
                       for hk, e in zip(h, np.eye(3), strict=True)]
    if isinstance(group, SL2):
        return [x0] + [x0 @ expm(sl2_hat(hk * e)) for hk, e in zip(h, np.eye(3), strict=True)]
    out = [x0]
    for k in range(6):
        T = x0.copy()
        if k < 3:
            T[:3, :3] = x0[:3, :3] @ Rotation.from_rotvec(h[k] * np.eye(3)[k]).as_matrix()
        else:
            T[k - 3, 3] += h[k]
        out.append(T)
    return out


CASES = {"R2": Rn(2), "SO3": SO3(), "SE3": SE3(length_scale=2.0), "SL2": SL2()}


@pytest.mark.parametrize("coefs", list(COEFFICIENTS))
@pytest.mark.parametrize("name", list(CASES))
def test_every_trial_point_follows_the_geometric_rules(name, coefs):
    group = CASES[name]
    alpha, gamma, beta, delta = COEFFICIENTS[coefs]
    rng = np.random.default_rng(7)
    target, x0 = group.random(rng, scale=0.5), group.random(rng, scale=0.5)
    h = np.linspace(0.2, 0.4, group.dim)

    def f(x):
        return float(np.sum((x - target) ** 2))

    res = nelder_mead(f, x0, group, steps=h, maxiter=40, xtol=0.0, alpha=alpha, gamma=gamma,
                      beta=beta, delta=delta)
    ops = {r.operation for r in res.history}
    assert {"reflect", "contract_inside"} <= ops, ops      # the run exercises the rules
    assert {t.name for r in res.history for t in r.trials} >= {"expand", "contract_outside"}

    first = res.history[0].simplex_before
    for v in start_vertices(group, x0, h):
        assert min(np.abs(first - v).reshape(len(first), -1).max(axis=1)) < 1e-14

    for rec in res.history:
        X = rec.simplex_before
        c = centroid(group, X[:-1])
        np.testing.assert_allclose(rec.centroid, c, rtol=0, atol=TOL)
        shrunk = iter(X[1:])
        for trial in rec.trials:
            if trial.name == "shrink":
                expected = curve(group, X[0], next(shrunk), delta)
            else:
                expected = curve(group, c, X[-1], -t_of(trial.name, alpha, gamma, beta))
            np.testing.assert_allclose(trial.point, expected, rtol=0, atol=TOL,
                                       err_msg=f"{name} iteration {rec.iteration} {trial.name}")
            assert trial.f == f(trial.point)
        # The accepted point replaces the worst vertex; the recorded simplex is sorted.
        assert np.all(np.diff(rec.fvals) >= 0)
        np.testing.assert_array_equal(rec.fvals, [f(x) for x in rec.simplex])


def _table(values, default):
    """f given by a table of points (matched to 1e-14); anything else: ``default``."""
    def f(x):
        key = min(values, key=lambda k: np.hypot(*np.subtract(k, x)))
        return values[key] if np.allclose(key, x, rtol=0, atol=1e-14) else default
    return f


def test_trial_points_on_r2_with_alpha_not_one_by_hand():
    """x_1=(0,0) f=0, x_2=(1,0) f=1, x_3=(0,1) f=2; c = (0.5, 0), c − x_3 = (0.5, −1).
    With α=1.5, γ=2.5, β=0.3, δ=0.4 (αγ = 3.75, αβ = 0.45) the trial points are
    x_r = c + 1.5(c − x_3) = (1.25, −1.5), x_e = c + 3.75(c − x_3) = (2.375, −3.75),
    x_oc = c + 0.45(c − x_3) = (0.725, −0.45), x_ic = c − 0.3(c − x_3) = (0.35, 0.3), and the
    shrink x_1 + 0.4(x_i − x_1) gives (0.4, 0), (0, 0.4). Tables of f make each branch happen
    once (the default −3 accepts any other contraction point, and the point check catches it)."""
    sim = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    base = {(0.0, 0.0): 0.0, (1.0, 0.0): 1.0, (0.0, 1.0): 2.0}
    x_r, x_e, x_oc, x_ic = (1.25, -1.5), (2.375, -3.75), (0.725, -0.45), (0.35, 0.3)
    cases = {"expand": ({x_r: -1.0, x_e: -2.0}, x_e), "contract_outside": ({x_r: 1.5}, x_oc),
             "contract_inside": ({x_r: 5.0}, x_ic), "shrink": ({x_r: 5.0, x_ic: 10.0}, x_ic)}
    for operation, (table, point) in cases.items():
        res = nelder_mead(_table({**base, **table}, -3.0), sim[0], Rn(2), initial_simplex=sim,
                          maxiter=1, xtol=0.0, alpha=1.5, gamma=2.5, beta=0.3, delta=0.4)
        rec = res.history[0]
        assert rec.operation == operation, rec.decision
        # ~1 ulp of these values: the arithmetic form (1 − t)c + t x_w rounds differently
        np.testing.assert_allclose(rec.trials[0].point, x_r, rtol=0, atol=1e-15)
        np.testing.assert_allclose(rec.trials[1].point, point, rtol=0, atol=1e-15)
    shrunk = [t.point for t in rec.trials if t.name == "shrink"]
    np.testing.assert_allclose(shrunk, [[0.4, 0], [0, 0.4]], rtol=0, atol=1e-15)


def test_default_steps_and_the_xtol_stop_in_the_papers_metric():
    """Default start edges have length 0.1 in the metric (√2·angle on SO(3)); the run stops at
    the first iteration where max_i d(x_1, x_i) < xtol, measured here with scipy."""
    group = SO3()
    target = group.random(3, scale=1.0)
    res = nelder_mead(lambda x: float(np.sum((x - target) ** 2)), group.identity(), group,
                      xtol=1e-5)

    def diameter(S):
        return np.sqrt(2) * np.max(Rotation.from_matrix(S[0].T @ S[1:]).magnitude())

    start = res.history[0].simplex_before
    # Every vertex is at distance 0.1 (= √2·0.1/√2) from the identity, to rounding.
    dist = np.sqrt(2) * Rotation.from_matrix(start).magnitude()
    np.testing.assert_allclose(np.sort(dist)[1:], 0.1, rtol=1e-14)
    assert res.converged and res.message.startswith("xtol")
    # scipy's magnitude (quaternion route) vs ours: ~1e-16 absolute on angles ~1e-5.
    assert diameter(res.simplex) < 1e-5
    assert diameter(res.history[-2].simplex) >= 1e-5 * (1 - 1e-9)
    assert res.history[-1].diameter == pytest.approx(diameter(res.simplex), rel=1e-9)
