"""SL(2) and SL(3): exp/log against scipy, projection against SLSQP, geodesics, charts."""

import numpy as np
import pytest
import scipy.linalg
import scipy.optimize
from scipy.spatial.transform import Rotation

from liegeo import SL2, SL3, NoRealLogError, NotInGroupError, ShootingError

RNG = np.random.default_rng(20070901)


def rot2(th):
    return np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])


def sl2_with_delta(delta, theta=1.6):
    """A traceless X with −det X = δ: a² + b² − θ² = δ, split between a and b (θ² > −δ)."""
    r = np.sqrt(theta**2 + delta)
    assert np.isfinite(r)
    return np.array([[0.6 * r, 0.8 * r - theta], [0.8 * r + theta, -0.6 * r]])


# ---------------------------------------------------------------- the basis
def test_basis_is_rotation_stretch_shear():
    g = SL2()
    np.testing.assert_allclose(g.exp([0.4, 0, 0]), rot2(0.4), atol=1e-15)  # rounding of cos/sin
    np.testing.assert_allclose(g.exp([0, 0.3, 0]), np.diag([np.exp(0.3), np.exp(-0.3)]),
                               rtol=1e-15)
    # Symmetric shear: eigenvalues e^±b along the diagonals (1, ±1)/√2.
    np.testing.assert_allclose(g.exp([0, 0, 0.5]) @ [1, 1], np.exp(0.5) * np.array([1, 1]),
                               rtol=1e-15)
    h = SL3()
    w = np.array([0.1, -0.2, 0.3])
    np.testing.assert_allclose(h.exp(np.r_[w, np.zeros(5)]),
                               Rotation.from_rotvec(w).as_matrix(), atol=1e-15)
    np.testing.assert_allclose(h.exp([0, 0, 0, 0.2, -0.5, 0, 0, 0]),
                               np.diag(np.exp([0.2, -0.5, 0.3])), rtol=1e-15)
    # Frobenius norms: SL2 basis orthogonal with norm √2 (rounding only).
    v = RNG.standard_normal(3)
    assert g.norm(v) == pytest.approx(np.sqrt(2) * np.linalg.norm(v), rel=1e-15)
    for grp in (g, h):
        v = RNG.standard_normal(grp.dim)
        X = grp.hat(v)
        assert abs(np.trace(X)) < 1e-15                       # exactly traceless but rounding
        np.testing.assert_allclose(grp.vee(X), v, rtol=0, atol=1e-15)


# ------------------------------------------------------------- SL(2) exp/log
@pytest.mark.parametrize("delta", [0.0, 1e-14, -1e-14, 1e-8, -1e-8, 9.99e-5, -9.99e-5,
                                   1.001e-4, -1.001e-4, 0.3, -0.3, 2.0, -2.0])
def test_sl2_exp_closed_form_matches_expm(delta):
    X = sl2_with_delta(delta)
    assert -np.linalg.det(X) == pytest.approx(delta, abs=1e-14)
    v = SL2().vee(X)
    # entries O(1): a few ulps of the coefficients' evaluation.
    np.testing.assert_allclose(SL2().exp(v), scipy.linalg.expm(X), rtol=0, atol=2e-15)


def test_sl2_exp_nilpotent_is_one_plus_x():
    X = np.array([[1.0, -1.0], [1.0, -1.0]])                 # X² = 0: δ = 0 exactly
    np.testing.assert_array_equal(SL2().exp(SL2().vee(X)), np.eye(2) + X)


def test_sl2_log_matches_logm_random():
    g = SL2()
    v = RNG.uniform(-1.2, 1.2, (40, 3))
    A = g.exp(v)
    L = g.log(A)
    for a, l in zip(A, L, strict=True):
        ref = scipy.linalg.logm(a)
        # principal log; both computed from A with entries ≤ e^2: ~20 ulps.
        np.testing.assert_allclose(g.hat(l), ref.real, rtol=0, atol=5e-14)


@pytest.mark.parametrize("delta", [1e-20, -1e-20, 1e-11, -1e-11, 2.1e-5, -2.1e-5, 1.9e-5,
                                   -1.9e-5, 1e-3, -1e-3])
def test_sl2_log_near_identity_and_series_switch(delta):
    # c − 1 ≈ δ/2 sweeps across LOG_SERIES_TOL = 1e-5; X is the exact answer.
    X = sl2_with_delta(delta, theta=1e-3 + 2 * np.sqrt(abs(delta)))
    A = scipy.linalg.expm(X)
    # absolute: rounding of A (1e-16) is all the information there is.
    np.testing.assert_allclose(SL2().hat(SL2().log(A)), X, rtol=0, atol=5e-16)


def test_sl2_log_raises_where_no_real_log():
    g = SL2()
    for A in (np.diag([-2.0, -0.5]),                          # tr < −2
              -np.array([[1.0, 1.0], [0.0, 1.0]]),            # tr = −2, A ≠ −I
              -scipy.linalg.expm([[0.0, 1e-3], [1e-3, 0.0]])):
        assert np.trace(A) <= -2
        with pytest.raises(NoRealLogError, match=r"SL2: 1 of 1 matrices have no real"):
            g.log(A)
    with pytest.raises(NoRealLogError, match="2 of 3"):
        g.log(np.stack([np.eye(2), np.diag([-2.0, -0.5]), -np.array([[1.0, 1], [0, 1]])]))


def test_sl2_log_of_minus_identity_is_rotation_by_pi():
    g = SL2()
    v = g.log(-np.eye(2))
    np.testing.assert_array_equal(v, [np.pi, 0.0, 0.0])
    np.testing.assert_allclose(g.exp(v), -np.eye(2), atol=1e-15)   # cos π, sin π rounding
    # the matrix −I perturbed by rounding only is still −I ...
    np.testing.assert_array_equal(g.log(g.exp([np.pi, 0, 0])), [np.pi, 0.0, 0.0])


# --------------------------------------------------------------- SL(3) exp/log
def test_sl3_exp_matches_expm():
    g = SL3()
    for scale in (1e-9, 0.3, 1.0):
        v = scale * RNG.standard_normal((50, 8))
        E = g.exp(v)
        ref = np.array([scipy.linalg.expm(X) for X in g.hat(v)])
        # relative to the entries; scipy's Padé 13 itself is good to ~1e-13 at ‖X‖ ~ 3.
        np.testing.assert_allclose(E, ref, rtol=0, atol=2e-13 * np.abs(ref).max())


def test_sl3_log_matches_logm_real_and_traceless():
    g = SL3()
    v = 0.5 * RNG.standard_normal((15, 8))
    A = g.exp(v)
    L = g.log(A)
    for a, l in zip(A, L, strict=True):
        ref = scipy.linalg.logm(a)
        assert np.abs(np.imag(ref)).max() < 1e-12               # principal log is real
        assert abs(np.trace(ref.real)) < 1e-12                  # and traceless (det 1)
        np.testing.assert_allclose(g.hat(l), ref.real, rtol=0, atol=1e-12)  # logm's accuracy
    np.testing.assert_allclose(L, v, atol=1e-12)                # injective: |Im λ| < π


def test_sl3_log_near_identity():
    g = SL3()
    for scale in (1e-14, 1e-8, 1e-4):
        v = scale * RNG.standard_normal(8)
        np.testing.assert_allclose(g.log(g.exp(v)), v, rtol=0, atol=1e-15)


def test_sl3_log_raises_where_no_real_log():
    g = SL3()
    jordan = np.eye(3)
    jordan[:2, :2] = -np.array([[1.0, 1.0], [0.0, 1.0]])       # one Jordan block at −1
    for A in (np.diag([-2.0, -0.5, 1.0]), jordan):               # Culver: no real log at all
        with pytest.raises(NoRealLogError, match="SL3: 1 of 1 matrices have no real logarithm"):
            g.log(A)


def test_sl3_log_of_a_rotation_by_pi_is_pi_times_the_axis():
    # Eigenvalues (1, −1, −1): no *principal* log, but the real logs ±π·axis (the two of
    # least norm among the real logs); the sign follows SO3.log (largest component > 0).
    g = SL3()
    for axis in ([0.0, 0.0, 1.0], [1.0, -2.0, 0.5]):
        axis = np.asarray(axis) / np.linalg.norm(axis)
        R = Rotation.from_rotvec(np.pi * axis).as_matrix()
        v = g.log(R)
        expected = np.pi * axis * np.sign(axis[np.abs(axis).argmax()])
        np.testing.assert_allclose(v[:3], expected, rtol=0, atol=1e-7)   # log is ill-conditioned
        np.testing.assert_allclose(v[3:], 0.0, atol=1e-7)            # at π: cond ~ 1/√eps
        np.testing.assert_allclose(scipy.linalg.expm(g.hat(v)), R, rtol=0, atol=1e-14)


# ----------------------------------------------------------------- projection
def slsqp_nearest(A, starts):
    """Brute force: min ‖X − A‖² s.t. det X = 1 by SLSQP from several starts."""
    n = A.shape[0]

    def f(x):
        d = x - A.ravel()
        return d @ d, 2 * d

    cons = {"type": "eq", "fun": lambda x: np.linalg.det(x.reshape(n, n)) - 1.0,
            "jac": lambda x: (np.linalg.det(x.reshape(n, n))
                              * np.linalg.inv(x.reshape(n, n)).T).ravel()}
    best = np.inf
    for X0 in starts:
        r = scipy.optimize.minimize(f, X0.ravel(), jac=True, constraints=[cons],
                                    method="SLSQP", options={"ftol": 1e-15, "maxiter": 500})
        if r.success and abs(np.linalg.det(r.x.reshape(n, n)) - 1) < 1e-9:
            best = min(best, f(r.x)[0])
    return best


def projection_cases(n):
    Q = Rotation.random(random_state=3).as_matrix()[:n, :n] if n == 3 else rot2(0.8)
    flip = np.diag([1.0] * (n - 1) + [-1.0])
    cases = [scale * RNG.standard_normal((n, n))
             for scale in (0.5, 1.0, 2.0, 3.0) for _ in range(4)]
    cases += [1.95 * Q, 10 * Q, 0.1 * Q, 1.95 * Q @ flip, 3.0 * Q @ flip,   # several roots
              np.diag(np.r_[5.0, np.full(n - 1, 1e-3)]), np.zeros((n, n)) + 1e-3 * np.eye(n),
              Q @ np.diag(np.r_[1.0, np.full(n - 1, 0.0)])]                  # det 0
    return cases


@pytest.mark.parametrize("g", [SL2(), SL3()], ids=["SL2", "SL3"])
def test_optimal_projection_beats_slsqp(g):
    n = g.n
    signs = set()
    for A in projection_cases(n):
        P = g.project(A)
        assert abs(np.linalg.det(P) - 1) < 1e-12                # exact by construction
        ours = np.sum((P - A) ** 2)
        rng = np.random.default_rng(0)
        starts = [P, np.eye(n), g.exp(rng.standard_normal(g.dim)),
                  g.exp(rng.standard_normal(g.dim))]
        if np.linalg.det(A) > 1e-6:
            starts.append(A / np.linalg.det(A) ** (1 / n))
        brute = slsqp_nearest(A, starts)
        signs.add(np.sign(np.linalg.det(A)))
        # The acceptance criterion of the projection: never worse than brute force by 1e-10.
        assert ours <= brute + 1e-10, (A, ours, brute)
    assert signs >= {-1.0, 1.0}


def test_optimal_projection_fixes_group_elements_and_batches():
    g = SL3()
    A = g.exp(RNG.standard_normal((4, 8)))
    np.testing.assert_allclose(g.project(A), A, atol=1e-13 * np.abs(A).max())  # rounding of SVD
    M = A + 0.05 * RNG.standard_normal(A.shape)
    np.testing.assert_array_equal(g.project(M), np.array([g.project(m) for m in M]))


def test_normalize_projection():
    g = SL3()
    M = g.exp(RNG.standard_normal((20, 8))) * RNG.uniform(0.2, 5.0, (20, 1, 1))
    P = g.project(M, method="normalize")
    np.testing.assert_allclose(np.linalg.det(P), 1.0, rtol=0, atol=1e-12)
    np.testing.assert_allclose(P * np.cbrt(np.linalg.det(M))[:, None, None], M, rtol=1e-14)
    with pytest.raises(ValueError, match="needs det > 0"):
        g.project(np.diag([-1.0, 1.0, 1.0]), method="normalize")
    with pytest.raises(ValueError, match="method must be"):
        g.project(np.eye(3), method="svd")


@pytest.mark.parametrize("method", ["normalize", "optimal"])
def test_ten_thousand_compositions_stay_on_the_group(method):
    g = SL3()
    rng = np.random.default_rng(1)
    z = rng.standard_normal((10_000, 8)) * np.r_[0.3, 0.3, 0.3, [1e-3] * 5]
    steps = g.exp(z)
    A = np.eye(3)                                               # optimal: ~60 µs a call
    worst = 0.0
    for S in steps:
        A = g.project(A @ S, method=method)
        worst = max(worst, abs(np.linalg.det(A) - 1))
    assert worst <= 1e-12


# ------------------------------------------------------------------- errors
def test_bad_input_raises_not_in_group():
    g = SL3()
    with pytest.raises(NotInGroupError, match=r"SL3: element must have shape \(\.\.\., 3, 3\)"):
        g.check(np.eye(2))
    with pytest.raises(NotInGroupError, match="non-finite"):
        g.log(np.full((3, 3), np.nan))
    with pytest.raises(NotInGroupError, match=r"SL3: not a group element: \|det − 1\| = 1 "):
        g.check(np.diag([2.0, 1.0, 1.0]))
    with pytest.raises(NotInGroupError, match=r"\|det − 1\|"):
        SL2().log(2 * np.eye(2))
    with pytest.raises(NotInGroupError, match="det"):
        SL2().to_coords(np.diag([1.0, 2.0]))
    with pytest.raises(ValueError, match=r"not in sl\(3\)"):
        g.vee(np.eye(3))
    with pytest.raises(ValueError, match="coordinates must have shape"):
        g.exp(np.zeros(3))
    with pytest.raises(ValueError, match="only kind='extrinsic'"):
        g.mean(np.stack([np.eye(3)] * 2), kind="intrinsic")
    with pytest.raises(ValueError, match="no chart"):
        g.to_coords(np.eye(3), chart="euler-zyx")
    with pytest.raises(ValueError, match="kind must be"):
        g.geodesic(np.eye(3), np.eye(3), 0.5, kind="straight")


# ------------------------------------------------------------------- charts
def test_iwasawa_sl2_matches_product_and_qr():
    g = SL2()
    q = RNG.uniform(-1.5, 1.5, (100, 3))
    A = g.from_coords(q)
    for qi, a in zip(q, A, strict=True):
        th, s, b = qi
        ref = rot2(th) @ np.diag([np.exp(s), np.exp(-s)]) @ np.array([[1, b], [0, 1]])
        np.testing.assert_allclose(a, ref, rtol=0, atol=1e-14)  # entries ≤ e^1.5·2.5
        Qm, R = np.linalg.qr(a)
        sgn = np.sign(np.diag(R))
        R = sgn[:, None] * R
        np.testing.assert_allclose(g.to_coords(a), [np.arctan2((Qm * sgn)[1, 0], (Qm * sgn)[0, 0]),
                                                    np.log(R[0, 0]), R[0, 1] / R[0, 0]],
                                   atol=1e-13)
    np.testing.assert_allclose(g.to_coords(A), q, atol=1e-13)    # |θ| < π: unique


def test_iwasawa_sl3_matches_product_and_round_trips():
    g = SL3()
    q = RNG.uniform(-1.0, 1.0, (100, 8))
    A = g.from_coords(q)
    for qi, a in zip(q, A, strict=True):
        K = Rotation.from_rotvec(qi[:3]).as_matrix()
        D = np.diag(np.exp([qi[3], qi[4], -qi[3] - qi[4]]))
        N = np.array([[1, qi[5], qi[6]], [0, 1, qi[7]], [0, 0, 1]])
        np.testing.assert_allclose(a, K @ D @ N, rtol=0, atol=1e-14)
    np.testing.assert_allclose(g.to_coords(A), q, atol=1e-13)    # |w| < π: unique


# ---------------------------------------------------------------- geodesics
@pytest.mark.parametrize("g", [SL2(), SL3()], ids=["SL2", "SL3"])
def test_riemannian_geodesic(g):
    rng = np.random.default_rng(5)
    a = g.exp(0.5 * rng.standard_normal(g.dim))
    b = a @ g.exp(0.7 * rng.standard_normal(g.dim))
    ends = g.geodesic(a, b, [0.0, 1.0], kind="riemannian")
    np.testing.assert_allclose(ends[0], a, atol=1e-14)
    np.testing.assert_allclose(ends[1], b, atol=1e-9)           # SHOOTING_TOL = 1e-10 on ‖·‖_F
    L_riem = g.riemannian_distance(a, b)
    L_sub = float(g.distance(a, b))
    # Length of the subgroup curve by quadrature of ‖A⁻¹Ȧ‖ (it is ‖log(a⁻¹b)‖ exactly).
    assert L_riem <= L_sub + 1e-12
    # Length of the Riemannian curve measured independently: the sum of the
    # lengths ‖log(A_i⁻¹ A_i+1)‖ of 1000 short pieces.
    C = g.geodesic(a, b, np.linspace(0, 1, 1001), kind="riemannian")
    pieces = np.sum(g.distance(C[:-1], C[1:]))
    assert pieces == pytest.approx(L_riem, rel=1e-6)            # O(h²) error, h = 1e-3
    # The geodesic equation Ẋ = XᵀX − XXᵀ with X = A⁻¹Ȧ, by central differences.
    h = 1e-4
    for t in (0.2, 0.5, 0.8):
        A3 = g.geodesic(a, b, [t - 2 * h, t - h, t, t + h, t + 2 * h], kind="riemannian")

        def vel(i, A3=A3):
            return np.linalg.solve(A3[i], (A3[i + 1] - A3[i - 1]) / (2 * h))

        X, dX = vel(2), (vel(3) - vel(1)) / (2 * h)
        # O(h²) truncation (~1e-8) and rounding/h² (~1e-8): 1e-6 separates them from O(1).
        np.testing.assert_allclose(dX, X.T @ X - X @ X.T, atol=1e-6)
        assert abs(np.linalg.norm(X) - L_riem) < 1e-7            # constant speed


def test_riemannian_shooting_failure_is_reported():
    g = SL2()
    a, b = np.eye(2), g.exp([0.3, 0.4, -0.2])
    with pytest.raises(ShootingError, match="did not converge") as err:
        g.riemannian_log(a, b, tol=0.0)
    # tol = 0 cannot be met: the error carries the (rounding-level, positive) residual
    # that its message prints
    assert 0.0 < err.value.residual < 1e-12
    assert f"{err.value.residual:.3g}" in str(err.value)


def test_subgroup_geodesic_reflection_and_shape():
    g = SL3()
    a, b = g.exp(0.3 * RNG.standard_normal(8)), g.exp(0.3 * RNG.standard_normal(8))
    P = g.geodesic(a, b, np.array([-1.0, 0.0, 1.0]))
    assert P.shape == (3, 3, 3)
    np.testing.assert_allclose(P[2], b, atol=1e-14)
    # reflection t = −1 is a · (a⁻¹ b)⁻¹
    np.testing.assert_allclose(P[0], a @ np.linalg.solve(b, a), atol=1e-13)
