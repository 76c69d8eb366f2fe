"""Every point the geometric search evaluates on SO(3), SE(3), SL(2) is the one MATH.md §3
prescribes, recomputed here with independent references (scipy.spatial.transform and
scipy.linalg.expm/logm): the start simplex x0·exp(h_k E_k), the centroid, the trial points
p(t) = c·exp(−t·log(c⁻¹x_w)) and the shrink x_1·exp(δ·log(x_1⁻¹x_i)), and the xtol stop."""

import numpy as np
import pytest
from scipy.linalg import expm, logm
from scipy.spatial.transform import Rotation

from liegeo import SE3, SL2, SO3, nelder_mead

#: Curve parameter of each trial, for the default coefficients α=1, γ=2, β=δ=1/2:
#: reflection p(α), expansion p(αγ), outside contraction p(αβ), inside p(−β).
T_OF = {"reflect": 1.0, "expand": 2.0, "contract_outside": 0.5, "contract_inside": -0.5}
#: scipy's expm/logm (Padé, Schur) on these well-conditioned 2×2/3×3 matrices are accurate
#: to ~1e-14; after a few products 1e-11 still separates rounding from a wrong point (≥1e-3).
TOL = 1e-11


def sl2_hat(v):
    """The documented sl(2) basis: θ rotation, a stretch, b symmetric shear."""
    th, a, b = v
    return np.array([[a, b - th], [b + th, -a]])


def curve(group, c, x, t):
    """c·exp(t·log(c⁻¹x)) by scipy; SE(3): rotation by that rule, translation straight."""
    if isinstance(group, SE3):
        out = np.eye(4)
        out[:3, :3] = curve(SO3(), c[:3, :3], x[:3, :3], t)
        out[:3, 3] = c[:3, 3] + t * (x[:3, 3] - c[:3, 3])
        return out
    return c @ np.real(expm(t * logm(np.linalg.solve(c, x))))


def centroid(group, xs):
    if isinstance(group, SL2):      # the projection itself is checked against SLSQP elsewhere
        return group.mean(xs)
    R = Rotation.from_matrix(xs[..., :3, :3]).mean().as_matrix()
    if isinstance(group, SO3):
        return R
    out = np.eye(4)
    out[:3, :3], out[:3, 3] = R, xs[:, :3, 3].mean(axis=0)
    return out


def start_vertices(group, x0, h):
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


CASES = {"SO3": SO3(), "SE3": SE3(length_scale=2.0), "SL2": SL2()}


@pytest.mark.parametrize("name", list(CASES))
def test_every_trial_point_follows_the_geometric_rules(name):
    group = CASES[name]
    rng = np.random.default_rng(7)
    target, x0 = group.random(rng, scale=0.5), group.random(rng, scale=0.5)
    h = np.linspace(0.2, 0.4, group.dim)

    def f(x):
        return float(np.sum((x - target) ** 2))

    res = nelder_mead(f, x0, group, steps=h, maxiter=30, xtol=0.0)
    ops = {r.operation for r in res.history}
    assert {"reflect", "contract_inside"} <= ops, ops      # the run exercises the rules

    first = res.history[0].simplex_before
    for v in start_vertices(group, x0, h):
        assert min(np.abs(first - v).max(axis=(1, 2))) < 1e-14   # products of a few roundings

    for rec in res.history:
        X = rec.simplex_before
        c = centroid(group, X[:-1])
        np.testing.assert_allclose(rec.centroid, c, rtol=0, atol=TOL)
        shrunk = iter(X[1:])
        for trial in rec.trials:
            if trial.name == "shrink":
                expected = curve(group, X[0], next(shrunk), 0.5)
            else:
                expected = curve(group, c, X[-1], -T_OF[trial.name])
            np.testing.assert_allclose(trial.point, expected, rtol=0, atol=TOL,
                                       err_msg=f"{name} iteration {rec.iteration} {trial.name}")
            assert trial.f == f(trial.point)
        # The accepted point replaces the worst vertex; the recorded simplex is sorted.
        assert np.all(np.diff(rec.fvals) >= 0)
        np.testing.assert_array_equal(rec.fvals, [f(x) for x in rec.simplex])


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
