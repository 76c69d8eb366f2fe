"""Sim(2) and Sim(3) against independent references: scipy's expm, quadrature, scipy Rotation,
complex arithmetic and a brute-force minimiser (the laws common to all groups are in
test_group_laws.py)."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad, quad_vec
from scipy.linalg import expm
from scipy.optimize import minimize
from scipy.spatial.transform import Rotation

from liegeo import NotInGroupError, Sim2, Sim3
from liegeo.groups import GROUPS, by_name
from liegeo.groups.similarity import _sim_coefficients, _sim_inverse_coefficients

SIMS = [Sim2(), Sim3(length_scale=4.0)]
IDS = [repr(g) for g in SIMS]
#: scipy's expm is itself only accurate to ~3e-13 relative on these matrices
#: (measured against 40-digit mpmath while writing this test, where our
#: closed form was within 1.2e-15), so comparisons with it use 1e-12.
EXPM_RTOL = 1e-12
#: quad's relative accuracy on the smooth integrands of A, B, C (epsrel below).
QUAD_RTOL = 1e-12


def sims(test):
    return pytest.mark.parametrize("g", SIMS, ids=IDS)(test)


def coords(g, rot=3.0, sigma=3.0, trans=10.0):
    """Coordinates ``(w, σ, u)`` with rotation entries in ±rot, |σ| ≤ sigma, |u| ≤ trans."""
    k = g.rot.dim
    bound = np.r_[np.full(k, rot), sigma, np.full(g.n, trans)]
    return st.lists(st.floats(-1.0, 1.0), min_size=g.dim, max_size=g.dim).map(
        lambda u: np.array(u) * bound)


def rotation(n, v):
    """Rotation matrix of the angle / rotation vector ``v`` by scipy (independent of liegeo)."""
    if n == 2:
        return Rotation.from_rotvec([0.0, 0.0, v[0]]).as_matrix()[:2, :2]
    return Rotation.from_rotvec(v).as_matrix()


def similarity(n, w, sigma, t):
    X = np.eye(n + 1)
    X[:n, :n] = math.exp(sigma) * rotation(n, w)
    X[:n, n] = t
    return X


# --------------------------------------------------------------- the kernel
def integrals(sigma, theta):
    """A, B, C of V = A I + B W + C W² by quadrature of their defining integrals."""
    def integral(f):
        return quad(f, 0.0, 1.0, epsabs=0.0, epsrel=1e-13, limit=200)[0]

    A = integral(lambda u: math.exp(u * sigma))
    # sin(uθ)/θ = u·sinc and (1 − cos uθ)/θ² = u² sinc²/2 with numpy's (normalised) sinc
    B = integral(lambda u: math.exp(u * sigma) * u * np.sinc(u * theta / np.pi))
    C = integral(lambda u: math.exp(u * sigma) * 0.5 * (u * np.sinc(u * theta / (2 * np.pi))) ** 2)
    return A, B, C


@pytest.mark.parametrize("sigma", [-20.0, -3.0, -1.0, -0.999, -1e-3, -1e-12, 0.0, 1e-9, 0.01,
                                   0.7, 1.0, 1.001, 4.0, 20.0])
@pytest.mark.parametrize("theta", [0.0, 1e-150, 1e-8, 1e-3, 0.5, 0.99, 1.01, 2.0,
                                   math.pi - 1e-7, math.pi])
def test_coefficients_of_V_match_quadrature(sigma, theta):
    # both sides of the series / closed-form switch at |σ + iθ| = 1, and σ → 0, θ → 0, θ → π
    got = _sim_coefficients(np.array(sigma), np.array(theta))
    np.testing.assert_allclose(got, integrals(sigma, theta), rtol=QUAD_RTOL, atol=0)


@given(sigma=st.floats(-6.0, 6.0), theta=st.floats(0.0, math.pi))
def test_inverse_coefficients_invert_V(sigma, theta):
    """V⁻¹ V = I for the 3-D matrices built from the coefficients (the axis is arbitrary)."""
    w = theta * np.array([2.0, -1.0, 2.0]) / 3.0
    W = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    A, B, C = _sim_coefficients(np.array(sigma), np.array(theta))
    a, b, c = _sim_inverse_coefficients(A, B, C, np.array(theta))
    V = A * np.eye(3) + B * W + C * W @ W
    V_inv = a * np.eye(3) + b * W + c * W @ W
    # cond(V) ≤ e^6·(1 + 6)/… stays below ~1e3 here: 1e-13 relative to ‖V‖‖V⁻¹‖
    tol = 1e-14 * np.abs(V).max() * np.abs(V_inv).max() * 10
    np.testing.assert_allclose(V_inv @ V, np.eye(3), rtol=0, atol=tol)


# ------------------------------------------------------------ exp and log
@sims
@given(data=st.data())
def test_exp_matches_scipy_expm(g, data):
    v = data.draw(coords(g))
    v = v * data.draw(st.sampled_from([1e-9, 1e-4, 0.1, 1.0]))
    E = expm(g.hat(v))
    np.testing.assert_allclose(g.exp(v), E, rtol=0, atol=EXPM_RTOL * np.abs(E).max())


@given(v=st.lists(st.floats(-3.0, 3.0, allow_subnormal=False), min_size=4, max_size=4))
def test_sim2_exp_is_complex_exponential(v):
    """In the plane the group exponential is ``u ↦ ((e^λ − 1)/λ)·u`` with λ = σ + iθ
    (numpy's complex expm1, accurate near λ = 0; complex division of subnormals overflows,
    hence no subnormal draws)."""
    theta, sigma, ux, uy = v
    lam = complex(sigma, theta)
    z = np.expm1(np.complex128(lam)) / lam if lam != 0 else 1.0
    p = z * complex(ux, uy)
    X = Sim2().exp(v)
    np.testing.assert_allclose(X[:2, 2], [p.real, p.imag], rtol=0, atol=1e-14 * max(1, abs(p)))
    np.testing.assert_allclose(X[:2, :2], math.exp(sigma) * rotation(2, [theta]), rtol=0,
                               atol=1e-14 * math.exp(sigma))


@sims
@given(data=st.data())
def test_log_is_the_real_logarithm_inside_the_injectivity_domain(g, data):
    v = data.draw(coords(g, rot=1.8))            # |w| ≤ 1.8·√3 < π: the principal log
    k = g.rot.dim
    if np.linalg.norm(v[:k]) >= math.pi - 1e-3:
        v[:k] *= (math.pi - 1e-3) / np.linalg.norm(v[:k])
    X = similarity(g.n, v[:k], v[k], v[k + 1:])
    u = g.log(X)
    # independent: the log's exp by scipy, and its rotation/scale parts by scipy Rotation
    np.testing.assert_allclose(expm(g.hat(u)), X, rtol=0, atol=EXPM_RTOL * np.abs(X).max())
    np.testing.assert_allclose(u[:k], v[:k], rtol=0, atol=1e-12)
    assert u[k] == pytest.approx(v[k], abs=1e-14)


@sims
@pytest.mark.parametrize("k", range(1, 10))
@pytest.mark.parametrize("sigma", [-2.0, 0.0, 1e-10, 0.5])
def test_log_near_a_half_turn(g, k, sigma):
    """Rotation by π − 10⁻ᵏ: exp(log X) within 1e-10 of X (the required accuracy), and the
    rotation and scale of log X are the ones X was built from."""
    axis = np.array([1.0, 2.0, 2.0]) / 3.0 if g.n == 3 else np.array([1.0])
    w = (math.pi - 10.0 ** -k) * axis
    X = similarity(g.n, w, sigma, np.array([3.0, -1.0, 2.0])[:g.n])
    u = g.log(X)
    np.testing.assert_allclose(g.exp(u), X, rtol=0, atol=1e-10)
    np.testing.assert_allclose(expm(g.hat(u)), X, rtol=0, atol=1e-10)
    np.testing.assert_allclose(u[:g.rot.dim], w, rtol=0, atol=1e-12)
    assert u[g.rot.dim] == pytest.approx(sigma, abs=1e-15)


@sims
def test_log_at_a_half_turn_exactly_is_a_logarithm(g):
    axis = np.array([0.0, 0.6, 0.8]) if g.n == 3 else np.array([1.0])
    X = similarity(g.n, math.pi * axis, 0.3, np.array([1.0, 2.0, 3.0])[:g.n])
    u = g.log(X)
    assert np.linalg.norm(u[:g.rot.dim]) == pytest.approx(math.pi, abs=1e-12)
    np.testing.assert_allclose(expm(g.hat(u)), X, rtol=0, atol=1e-12)


@sims
@pytest.mark.parametrize("sigma", [-30.0, -1e-14, 1e-14, 30.0])
def test_exp_and_log_at_extreme_scales(g, sigma):
    """At e^±30 scipy's expm itself errs by ~3e-12: the reference is the definition,
    ``e^σ R(w)`` by scipy Rotation and ``V u = ∫₀¹ e^{τσ} R(τw) u dτ`` by quadrature."""
    k = g.rot.dim
    w, u = np.full(k, 0.4), np.arange(1.0, g.n + 1)
    v = np.r_[w, sigma, u]
    X = g.exp(v)
    Vu = quad_vec(lambda tau: math.exp(tau * sigma) * rotation(g.n, tau * w) @ u, 0.0, 1.0,
                  epsabs=0.0, epsrel=1e-14)[0]
    np.testing.assert_allclose(X[:g.n, :g.n], math.exp(sigma) * rotation(g.n, w), rtol=1e-14,
                               atol=0)
    np.testing.assert_allclose(X[:g.n, g.n], Vu, rtol=1e-13, atol=0)
    np.testing.assert_allclose(g.log(X), v, rtol=1e-12, atol=1e-15)


# ------------------------------------------------- metric, mean, projection
@sims
@given(data=st.data())
def test_distance_is_the_stated_product_formula(g, data):
    a = g.exp_at(g.identity(), data.draw(coords(g)))
    b = g.exp_at(g.identity(), data.draw(coords(g)))
    n = g.n
    sa, sb = (abs(np.linalg.det(x[:n, :n])) ** (1 / n) for x in (a, b))
    Ra, Rb = a[:n, :n] / sa, b[:n, :n] / sb
    angle = np.arccos(np.clip((np.trace(Ra.T @ Rb) - (n - 2)) / 2, -1, 1))   # independent
    expected = math.sqrt(2 * angle ** 2 + n * math.log(sb / sa) ** 2
                         + np.sum((b[:n, n] - a[:n, n]) ** 2) / g.length_scale ** 2)
    # arccos loses ~1e-8 near angle 0 and π; the log's quaternion route does not
    assert g.distance(a, b) == pytest.approx(expected, abs=1e-7)


@sims
@given(data=st.data(), kind=st.sampled_from(["extrinsic", "intrinsic"]))
def test_mean_is_rotation_mean_geometric_scale_arithmetic_translation(g, data, kind):
    xs = np.stack([g.exp_at(g.identity(), data.draw(coords(g, rot=0.5))) for _ in range(4)])
    w = np.array(data.draw(st.lists(st.floats(0.1, 1.0), min_size=4, max_size=4)))
    n = g.n
    s = np.abs(np.linalg.det(xs[:, :n, :n])) ** (1 / n)
    R = xs[:, :n, :n] / s[:, None, None]
    m = g.mean(xs, w, kind=kind)
    assert np.abs(np.linalg.det(m[:n, :n])) ** (1 / n) == pytest.approx(
        math.exp(np.average(np.log(s), weights=w)), rel=1e-13)
    np.testing.assert_allclose(m[:n, n], np.average(xs[:, :n, n], axis=0, weights=w), atol=1e-12)
    mean_rotation = m[:n, :n] / np.abs(np.linalg.det(m[:n, :n])) ** (1 / n)
    if kind == "extrinsic" and n == 3:                       # scipy's mean is the chordal one
        ref = Rotation.from_matrix(R).mean(weights=w).as_matrix()
        np.testing.assert_allclose(mean_rotation, ref, atol=1e-12)
    if kind == "intrinsic":
        # the Karcher condition Σ wᵢ log(MᵀRᵢ) = 0 with scipy's logarithm (or atan2 in the
        # plane), met to the iteration's step tolerance 1e-12 (1e-11 for the logs' rounding)
        rel = np.swapaxes(mean_rotation, -1, -2) @ R
        logs = (np.arctan2(rel[:, 1, 0], rel[:, 0, 0])[:, None] if n == 2 else
                Rotation.from_matrix(rel).as_rotvec())
        np.testing.assert_allclose(w @ logs / w.sum(), 0.0, atol=1e-11)


def brute_force_projection(M):
    """argmin over (rotation vector, log s) of ‖M − sR‖_F, from several starts."""
    n = len(M)
    k = 1 if n == 2 else 3

    def cost(p):
        return np.sum((M - math.exp(p[k]) * rotation(n, p[:k])) ** 2)

    best = None
    bounds = [(-4.0, 4.0)] * k + [(-5.0, 5.0)]
    for start in np.random.default_rng(0).uniform(-3, 3, (4, k + 1)):
        res = minimize(cost, start, method="L-BFGS-B", bounds=bounds, options={"gtol": 1e-9})
        if best is None or res.fun < best.fun:
            best = res
    return math.exp(best.x[k]) * rotation(n, best.x[:k]), best.fun


@sims
@settings(max_examples=8)                        # each example runs 4 minimisations
@given(data=st.data())
def test_projection_is_the_frobenius_nearest_similarity(g, data):
    n = g.n
    m = np.array(data.draw(st.lists(st.floats(-3.0, 3.0), min_size=(n + 1) ** 2,
                                    max_size=(n + 1) ** 2))).reshape(g.shape)
    m[:n, :n] += 2.0 * np.eye(n)                 # keep tr(RᵀM) clearly positive
    p = g.project(m)
    _, fun = brute_force_projection(m[:n, :n])
    # The criterion is the objective (the argmin need not be unique): ours is no higher than
    # the best of 4 bounded quasi-Newton runs, whose own optimality gap is ~1e-10 here.
    assert np.sum((m[:n, :n] - p[:n, :n]) ** 2) <= fun + 1e-9
    np.testing.assert_array_equal(p[:n, n], m[:n, n])
    np.testing.assert_array_equal(p[n], np.eye(n + 1)[n])


@sims
def test_projection_refuses_a_zero_or_reflected_block(g):
    with pytest.raises(ValueError, match="no nearest similarity"):
        g.project(np.zeros(g.shape))
    m = np.eye(g.n + 1)
    m[0, 0] = -1.0
    if g.n == 2:        # a scaled reflection in the plane: every rotation is equally far
        with pytest.raises(ValueError, match="no nearest similarity"):
            g.project(m)


@sims
@pytest.mark.parametrize("s", [1e-8, 1.0, 1e8])
def test_check_is_relative_to_the_scale(g, s):
    x = similarity(g.n, np.full(g.rot.dim, 0.3), math.log(s), np.ones(g.n))
    g.check(x)
    bad = x.copy()
    bad[0, 1] += 1e-6 * s                        # a shear of 1e-6 at any scale
    with pytest.raises(NotInGroupError, match="M/s"):
        g.check(bad)


@sims
def test_check_refuses_non_members(g):
    n = g.n
    reflection = np.eye(n + 1)
    reflection[0, 0] = -2.0
    reflection[1, 1] = 2.0
    if n == 3:
        reflection[2, 2] = 2.0
    with pytest.raises(NotInGroupError, match="det"):
        g.check(reflection)
    with pytest.raises(NotInGroupError, match="scale 0"):
        g.check(np.diag(np.r_[np.zeros(n), 1.0]))
    row = np.eye(n + 1)
    row[n, 0] = 0.1
    with pytest.raises(NotInGroupError, match="last row"):
        g.check(row)
    stretch = np.eye(n + 1)
    stretch[0, 0] = 1.5
    with pytest.raises(NotInGroupError):
        g.check(stretch)


# ------------------------------------------------------------------ charts
@given(q=st.lists(st.floats(-1.5, 1.5), min_size=7, max_size=7))
def test_sim3_chart_is_scipy_zyx_euler_log_scale_translation(q):
    g = Sim3()
    X = g.from_coords(q)
    R = Rotation.from_euler("ZYX", q[:3]).as_matrix()
    np.testing.assert_allclose(X[:3, :3], math.exp(q[3]) * R, atol=1e-14 * math.exp(q[3]))
    np.testing.assert_allclose(X[:3, 3], q[4:], atol=0)
    np.testing.assert_allclose(g.to_coords(X), q, atol=1e-13)


def test_chart_names_and_vocabulary():
    assert Sim2().charts == ("angle+log-scale+t",)
    assert Sim3().charts == ("euler-zyx+log-scale+t",)
    for g, d in ((Sim2(), 2), (Sim3(), 3)):
        assert g.space_dim == d and g.has_translation and g.view is None
        assert len(g.coord_names()) == g.dim == d * (d - 1) // 2 + 1 + d
        assert GROUPS[g.name] is type(g) and by_name(g.name) == g
    assert Sim3(length_scale=2.0) != Sim3()


@sims
def test_length_scale_weighs_translation(g):
    t = np.zeros(g.n)
    t[0] = 8.0
    x = similarity(g.n, np.zeros(g.rot.dim), 0.0, t)
    assert g.distance(g.identity(), x) == pytest.approx(8.0 / g.length_scale, rel=1e-15)
    with pytest.raises(ValueError, match="length_scale"):
        type(g)(length_scale=0.0)
