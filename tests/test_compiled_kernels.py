"""The compiled (numba) small-matrix kernels of liegeo/groups/_kernels_*.py against
independent references: scipy.linalg.expm / logm / solve / polar, numpy's LAPACK det,
scipy's Rotation, and the optimality condition of the nearest SL(n) element.

Each kernel loops over a batch with the formula for one element, so a batch and its
elements must give the same bits; each is tried on batches of 1 and many, on n = 2, 3, 4
where it is generic, and on tiny and large arguments.
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from scipy.spatial.transform import Rotation

from liegeo.groups import _kernels_rotations as KR
from liegeo.groups import _kernels_shared as KS
from liegeo.groups import _kernels_special_linear as K

NS = (2, 3, 4)


def _traceless(rng, n, size, scale):
    X = scale * rng.standard_normal((size, n, n))
    return X - np.trace(X, axis1=1, axis2=2)[:, None, None] * np.eye(n) / n


def _rel(a, b):
    """Largest relative Frobenius error of the matrices ``a`` against ``b``."""
    return float(np.max(np.linalg.norm(a - b, axis=(-2, -1)) / np.linalg.norm(b, axis=(-2, -1))))


@pytest.mark.parametrize("n", NS)
@pytest.mark.parametrize("scale", [1e-300, 1e-12, 1e-3, 0.1, 1.0, 5.0])
def test_expm_matches_scipy(n, scale):
    rng = np.random.default_rng(n)
    X = rng.standard_normal((40, n, n)) * scale / np.sqrt(n)
    ref = np.array([scipy.linalg.expm(x) for x in X])
    # Both are accurate to a few ulp times the condition of exp (≲ e^{2‖X‖} ≈ 1e4 at scale
    # 5 with up to 4 squarings); 1e-13 relative leaves room for that, 1e-15 near 0.
    tol = 1e-15 if scale <= 1e-3 else 1e-13 if scale <= 1.0 else 3e-12
    assert _rel(K._expm(X), ref) <= tol
    np.testing.assert_array_equal(K._expm(X[:1])[0], K._expm(X[0]))   # batch of 1, one
    np.testing.assert_array_equal(K._expm(X)[7], K._expm(X[7]))         # batch = elements


def test_expm_keeps_leading_shapes_and_takes_views():
    X = _traceless(np.random.default_rng(1), 3, 12, 0.3).reshape(3, 4, 3, 3)
    out = K._expm(np.swapaxes(X, -1, -2))                   # a non-contiguous view
    assert out.shape == (3, 4, 3, 3)
    assert _rel(out[2, 1], scipy.linalg.expm(X[2, 1].T)) <= 1e-14
    assert K._expm(np.zeros((0, 3, 3))).shape == (0, 3, 3)


@pytest.mark.parametrize("n", NS)
@pytest.mark.parametrize("scale", [1e-14, 1e-6, 0.05, 0.2])
def test_near_identity_log_matches_scipy_logm(n, scale):
    rng = np.random.default_rng(10 + n)
    A = np.eye(n) + scale * rng.standard_normal((30, n, n)) / n   # ‖A − I‖_F ≤ ~0.3 < 1/2
    X, ok = K._logm_real(A)
    assert ok.all()
    ref = np.array([scipy.linalg.logm(a).real for a in A])
    # The log is well-conditioned near I (condition ~1), but A = I + E already carries
    # its rounding, ~ε‖A‖: both logs are right to ~1e-16 absolute, which for tiny E is
    # all that can be asked (a relative test would fail scipy's own logm there).
    err = np.linalg.norm(X - ref, axis=(-2, -1))
    assert np.all(err <= 1e-13 * np.linalg.norm(ref, axis=(-2, -1)) + 4e-15)
    np.testing.assert_array_equal(K._logm_real(A[:1])[0][0], K._logm_real(A[0])[0])
    np.testing.assert_array_equal(X[3], K._logm_real(A[3])[0])


def test_series_kernel_marks_what_is_beyond_its_radius():
    A = np.stack([np.eye(3) + 0.1, np.eye(3) * 3.0, np.full((3, 3), np.nan)])
    X, done, all_done = K._log_series_many(A, K.ISS_RADIUS)
    np.testing.assert_array_equal(done, [True, False, False])
    assert not all_done
    np.testing.assert_array_equal(X[1:], 0.0)
    # far from I the full log (square roots first) still agrees with scipy
    B = scipy.linalg.expm(_traceless(np.random.default_rng(2), 3, 5, 0.8))
    Xb, ok = K._logm_real(B)
    assert ok.all()
    assert _rel(Xb, np.array([scipy.linalg.logm(b).real for b in B])) <= 1e-12


@pytest.mark.parametrize("n", NS)
def test_left_divide_and_det_match_lapack(n):
    rng = np.random.default_rng(20 + n)
    a = rng.standard_normal((6, n, n)) + 3 * np.eye(n)
    b = rng.standard_normal((6, n, n))
    # Partial pivoting on well-conditioned systems: ~κ·ε; 1e-13 relative is loose.
    assert _rel(KS._left_divide(a, b), np.linalg.solve(a, b)) <= 1e-13
    assert _rel(KS._left_divide(a[0], b), np.linalg.solve(a[0], b)) <= 1e-13     # broadcast a
    assert _rel(KS._left_divide(a, b[0]), np.linalg.solve(a, b[0])) <= 1e-13     # broadcast b
    c = rng.standard_normal((2, 1, n, n)) + 3 * np.eye(n)
    d = rng.standard_normal((1, 3, n, n))
    assert KS._left_divide(c, d).shape == (2, 3, n, n)
    assert _rel(KS._left_divide(c, d), np.linalg.solve(c, d)) <= 1e-13
    for m in a:
        assert abs(KS._det(m) - np.linalg.det(m)) <= 1e-13 * abs(np.linalg.det(m))
    assert KS._det(np.ones((n, n))) == 0.0                 # exactly singular: a zero pivot


@pytest.mark.parametrize("n", (2, 3))
def test_projection_onto_sl_satisfies_the_optimality_condition(n):
    """KKT for min ‖M − A‖_F² s.t. det A = 1: ``M − A = μ cof(A)``, i.e. ``(M − A) Aᵀ = μ I``."""
    rng = np.random.default_rng(30 + n)
    M = np.concatenate([rng.standard_normal((20, n, n)),                       # any det sign
                        np.eye(n) + 0.05 * rng.standard_normal((20, n, n)),     # near SL(n)
                        1e-3 * rng.standard_normal((3, n, n)), np.zeros((1, n, n))])
    A = K._project_sl_many(np.ascontiguousarray(M))
    np.testing.assert_allclose(np.linalg.det(A), 1.0, rtol=0, atol=1e-13)
    G = (M - A) @ np.swapaxes(A, -1, -2)
    mu = np.trace(G, axis1=1, axis2=2) / n
    # The root is found to ~4e-16 relative; G then is μI to ~1e-12 of ‖M‖‖A‖.
    scale = np.linalg.norm(M, axis=(1, 2)) * np.linalg.norm(A, axis=(1, 2)) + 1.0
    assert np.all(np.linalg.norm(G - mu[:, None, None] * np.eye(n), axis=(1, 2)) <= 1e-12 * scale)
    np.testing.assert_array_equal(K._project_sl_many(np.ascontiguousarray(M[5:6]))[0], A[5])


def test_projection_onto_sl_beats_random_elements_nearby():
    """No element near the answer is closer (a brute-force check of the global argmin
    on the sampled neighbourhood; the roots below x* of Proposition 1 included)."""
    rng = np.random.default_rng(40)
    for M in [np.diag([1.95, 1.95, 1.95]), 2.5 * np.eye(3) + 0.3 * rng.standard_normal((3, 3)),
              rng.standard_normal((3, 3))]:
        A = K._project_sl_many(M[None].copy())[0]
        best = np.linalg.norm(M - A)
        for X in _traceless(rng, 3, 400, 0.5):
            B = A @ scipy.linalg.expm(X)
            assert np.linalg.norm(M - B) >= best - 1e-12


def test_projection_onto_so3_matches_scipy_align_vectors():
    """argmax tr(RᵀM) over rotations = scipy's Kabsch solution for a_i = M e_i, b_i = e_i."""
    rng = np.random.default_rng(50)
    M = np.concatenate([rng.standard_normal((20, 3, 3)),
                        Rotation.random(5, random_state=1).as_matrix() @ np.diag([3.0, 2.0, -1.0])])
    # (det < 0 with distinct singular values: the nearest rotation is unique)
    R = KR._project_so(M)
    for m, r in zip(M, R, strict=True):
        ref = Rotation.align_vectors(m.T, np.eye(3))[0].as_matrix()
        np.testing.assert_allclose(r, ref, rtol=0, atol=1e-12)     # SVD-accurate, κ-free
    np.testing.assert_array_equal(KR._project_so(M[3]), R[3])


@pytest.mark.parametrize("n", (2, 3, 4))
def test_projection_onto_so_matches_the_polar_factor(n):
    """For det M > 0 the nearest rotation is the orthogonal polar factor (scipy.linalg.polar)."""
    rng = np.random.default_rng(60 + n)
    M = rng.standard_normal((10, n, n))
    M[np.linalg.det(M) < 0, 0] *= -1.0
    for m, r in zip(M, KR._project_so(M), strict=True):
        np.testing.assert_allclose(r, scipy.linalg.polar(m)[0], rtol=0, atol=1e-12)


def test_so3_exp_log_match_scipy_rotation_at_the_edges():
    rng = np.random.default_rng(70)
    axes = rng.standard_normal((8, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    w = np.concatenate([np.zeros((1, 3)), 1e-300 * axes[:2], 1e-9 * axes[:2],
                        rng.standard_normal((40, 3)) * 1.5, (np.pi - 1e-6) * axes])
    w = w[np.linalg.norm(w, axis=1) <= np.pi - 1e-7]
    np.testing.assert_allclose(KR._exp_so3(w), Rotation.from_rotvec(w).as_matrix(),
                               rtol=0, atol=1e-14)     # Rodrigues, half-angle: a few ulp
    R = Rotation.from_rotvec(w).as_matrix()
    # log: 1e-12 (the logs' accuracy target; ~1e-15 measured) away from π, where the
    # angle is well-posed
    np.testing.assert_allclose(KR._log_so3(R), Rotation.from_matrix(R).as_rotvec(),
                               rtol=0, atol=1e-12)
    # exactly π: ±π·axis, the pivot's component positive
    Rpi = 2.0 * axes[:, :, None] * axes[:, None, :] - np.eye(3)
    v = KR._log_so3(Rpi)
    np.testing.assert_allclose(np.linalg.norm(v, axis=1), np.pi, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.abs(v), np.pi * np.abs(axes), rtol=0, atol=1e-7)
    np.testing.assert_array_equal(KR._exp_so3(w[:1]), KR._exp_so3(w[0])[None])
    np.testing.assert_array_equal(KR._log_so3(R)[9], KR._log_so3(R[9]))
    assert KR._exp_so3(np.zeros((2, 0, 3))).shape == (2, 0, 3, 3)


def test_so2_exp_matches_complex_exponential():
    theta = np.linspace(-7.0, 7.0, 29)[:, None]
    z = np.exp(1j * theta[:, 0])
    R = KR._exp_so2(theta)
    np.testing.assert_allclose(R[:, 0, 0], z.real, rtol=0, atol=4e-16)
    np.testing.assert_allclose(R[:, 1, 0], z.imag, rtol=0, atol=4e-16)
    np.testing.assert_array_equal(R[:, 0, 1], -R[:, 1, 0])
    assert KR._exp_so2(np.array([0.3])).shape == (2, 2)


def test_rigid3_curve_is_exp_at_of_t_log_at():
    """The fused SE(3) trial points equal the base class's ``exp_at(a, t · log_at(a, b))``."""
    from liegeo import SE3
    from liegeo.groups.base import LieGroup

    g = SE3(length_scale=7.0)
    rng = np.random.default_rng(80)
    a, b = g.random(rng, scale=0.8), g.random(rng, scale=0.8)
    t = np.array([-1.0, -2.0, -0.5, 0.5, 0.0, 1.0])
    ref = LieGroup.geodesic(g, a, b, t)                       # the generic composition
    np.testing.assert_allclose(g.geodesic(a, b, t), ref, rtol=0, atol=1e-13)
    np.testing.assert_allclose(g.geodesic(a, b, t)[-1], b, rtol=0, atol=1e-13)
    np.testing.assert_array_equal(g.geodesic(a, b, 0.5), g.geodesic(a, b, t)[3])
    assert g.geodesic(a, b, np.zeros((2, 3))).shape == (2, 3, 4, 4)        # generic path


def test_rigid3_log_at_matches_the_composition_and_scipy():
    from liegeo import SE3

    g = SE3()
    rng = np.random.default_rng(81)
    a, X = g.random(rng, scale=1.0), g.random(rng, scale=1.0, size=5)
    v = g.log_at(a, X)
    Q = np.swapaxes(a[:3, :3], -1, -2) @ X[:, :3, :3]
    np.testing.assert_allclose(v[:, :3], Rotation.from_matrix(Q).as_rotvec(), rtol=0, atol=1e-12)
    np.testing.assert_allclose(v[:, 3:], X[:, :3, 3] - a[:3, 3], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(g.log_at(a, X[2]), v[2])
    np.testing.assert_allclose(g.exp_at(a, v), X, rtol=0, atol=1e-13)
    assert g.log_at(X[:2], X[2:4]).shape == (2, 6)                  # batched base: generic


def test_expm_propagates_nan():
    """A NaN argument gives NaN, not a truncated series that looks finite (the checked
    geodesic turns a NaN curve parameter into a ValueError from this)."""
    assert np.isnan(K._expm(np.full((2, 3, 3), np.nan))).all()
    assert np.isnan(K._expm(np.nan * np.zeros((3, 3)))).all()


def test_sl3_log_at_and_trial_points_near_and_far_from_identity():
    """``log(a⁻¹ b)`` by the one compiled call (near I) and by the square-root path (far),
    and the trial points ``a exp(t X)``, against scipy's logm / expm."""
    from liegeo import SL3

    g = SL3()
    rng = np.random.default_rng(90)
    a = g.random(rng, scale=0.3)
    near = a @ g.exp(0.02 * rng.standard_normal((4, 8)))       # ‖a⁻¹b − I‖ ≈ 0.1
    far = a @ g.exp(0.6 * rng.standard_normal((4, 8)))         # ‖a⁻¹b − I‖ > 1/2
    for b in (near, far):
        Q = np.linalg.solve(a, b)
        ref = np.array([scipy.linalg.logm(q).real for q in Q])
        # well-conditioned logs of moderate matrices: both methods ~1e-15 relative
        assert _rel(g.hat(g.log_at(a, b)), ref) <= 1e-12
        # the logs themselves: batch = elements (vee's BLAS product may differ in one ulp)
        np.testing.assert_array_equal(g._log_quotient(a, b[1]), g._log_quotient(a, b)[1])
    X = scipy.linalg.logm(np.linalg.solve(a, near[0])).real
    t = np.array([-1.0, -2.0, -0.5, 0.5])
    pts = g.geodesic(a, near[0], t)
    assert _rel(pts, np.array([a @ scipy.linalg.expm(s * X) for s in t])) <= 1e-13
    np.testing.assert_array_equal(g.geodesic(a, near[0], 0.5), pts[3])
    batched = g.geodesic(a, near[0], t[:, None])                # t (4, 1): the general path
    assert batched.shape == (4, 1, 3, 3)
    assert _rel(batched[:, 0], pts) <= 1e-14


# ------------------------------------------------------------ SL(2) closed forms
def _rot2(theta):
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])


@pytest.mark.parametrize("scale", [1e-300, 1e-8, 3e-3, 1e-2, 0.3, 3.0])
def test_exp_sl2_matches_scipy_both_discriminant_signs(scale):
    rng = np.random.default_rng(7)
    X = _traceless(rng, 2, 60, scale)
    d = -np.linalg.det(X / scale)                   # (δ itself underflows at 1e-300)
    assert (d > 0).any() and (d < 0).any()          # hyperbolic and elliptic both
    ref = np.array([scipy.linalg.expm(x) for x in X])
    # (19) is exact up to rounding of cosh/sinh or cos/sin and of the series (first
    # omitted term < 3e-21); the condition of exp at ‖X‖ ≈ 4 (scale 3) is ≲ e^{2‖X‖}.
    tol = 1e-15 if scale <= 1e-2 else 4e-15 if scale <= 0.3 else 1e-12
    assert _rel(K._exp_sl2(X), ref) <= tol
    np.testing.assert_array_equal(K._exp_sl2(X[:1])[0], K._exp_sl2(X[0]))
    np.testing.assert_array_equal(K._exp_sl2(X)[11], K._exp_sl2(X[11]))


def test_exp_sl2_across_the_series_switch_and_nan():
    # |δ| just below and above EXP_SERIES_TOL: the series and the closed form agree with
    # scipy to rounding on either side (δ = ±a² for X = [[a, 0], [0, −a]], [[0, −a], [a, 0]])
    for a in np.sqrt(K.EXP_SERIES_TOL) * np.array([0.999, 1.001]):
        for X in (np.diag([a, -a]), np.array([[0.0, -a], [a, 0.0]])):
            assert _rel(K._exp_sl2(X), scipy.linalg.expm(X)) <= 2e-16
    out = K._exp_sl2(np.array([[[np.nan, 0.0], [0.0, 0.0]], [[0.1, 0.2], [0.3, -0.1]]]))
    assert np.isnan(out[0]).all() and np.isfinite(out[1]).all()


# scipy's logm warns of its own ~2e-13 error estimate on a few of the scale-1.5 matrices;
# the comparison still holds at 1e-13 relative there.
@pytest.mark.filterwarnings("ignore:logm result may be inaccurate")
@pytest.mark.parametrize("unimodular", [True, False])
@pytest.mark.parametrize("scale", [1e-12, 1e-3, 0.3, 1.5])
def test_log_2x2_matches_scipy_logm(unimodular, scale):
    rng = np.random.default_rng(21)
    X = _traceless(rng, 2, 60, scale)
    if not unimodular:
        X = X + scale * rng.standard_normal(60)[:, None, None] * np.eye(2)
    B = np.array([scipy.linalg.expm(x) for x in X])
    L, ok = K._log_2x2(B, unimodular=unimodular)
    assert ok.all() and ok.shape == (60,)
    ref = np.array([scipy.linalg.logm(b).real for b in B])
    # log is well-conditioned here (eigenvalue angles ≤ ~2.2 < π, stretches ≤ e^4);
    # B = expm(X) carries ~ε‖B‖ of rounding that both logs see: 1e-13 relative + 1e-15.
    err = np.linalg.norm(L - ref, axis=(-2, -1))
    assert np.all(err <= 1e-13 * np.linalg.norm(ref, axis=(-2, -1)) + 1e-15)
    np.testing.assert_array_equal(K._log_2x2(B[:1], unimodular)[0][0],
                                  K._log_2x2(B[0], unimodular)[0])
    np.testing.assert_array_equal(L[5], K._log_2x2(B[5], unimodular)[0])


@pytest.mark.parametrize("a", [0.5493 - 1e-3, 0.5493 + 1e-3, 1e-9, 12.0])
def test_log_2x2_hyperbolic_atanh_and_log_branches(a):
    # tanh(a) = √q/c for B = R diag(eᵃ, e⁻ᵃ) Rᵀ: the switch at ½ is at a = atanh(½) ≈ 0.5493.
    # Brute-force reference: log B = R diag(a, −a) Rᵀ exactly.
    R = _rot2(0.7)
    B = R @ np.diag([np.exp(a), np.exp(-a)]) @ R.T
    ref = R @ np.diag([a, -a]) @ R.T
    for unimodular in (True, False):
        L, ok = K._log_2x2(B, unimodular)
        assert ok
        # B's entries carry ~ε·e^a of rounding (ε absolute at a ≈ 0, where log B ≈ B − I),
        # which the log passes on at a condition ~1 relative to a (a ≤ 12).
        assert np.linalg.norm(L - ref) <= 1e-14 * a + 1e-15
    # a Jordan block at 1 (q = 0, c = 1): log [[1, b], [0, 1]] = [[0, b], [0, 0]]
    L, ok = K._log_2x2(np.array([[1.0, 2.5], [0.0, 1.0]]), True)
    assert ok
    np.testing.assert_allclose(L, [[0.0, 2.5], [0.0, 0.0]], rtol=0, atol=1e-15)


@pytest.mark.parametrize("k", [1, 4, 8, 12, 15])
def test_log_2x2_near_trace_minus_two(k):
    # conjugated rotations by π − 10⁻ᵏ (tr B → −2): the brute-force log P (θJ) P⁻¹
    theta = np.pi - 10.0 ** -k
    P = np.array([[2.0, 0.3], [0.0, 0.5]])
    Pi = np.linalg.inv(P)
    B = P @ _rot2(theta) @ Pi
    L, ok = K._log_2x2(B, unimodular=True)
    assert ok
    ref = P @ (theta * np.array([[0.0, -1.0], [1.0, 0.0]])) @ Pi
    # The log is ill-conditioned near tr = −2 (~1/sin θ = 10ᵏ), but exp(log B) = B holds
    # to rounding (the logs' accuracy target): the backward error is what is asked; the
    # forward one ≲ 10ᵏ ε.
    assert np.linalg.norm(scipy.linalg.expm(L) - B) <= 1e-14 * np.linalg.norm(B)
    assert np.linalg.norm(L - ref) <= max(1e-13, 10.0 ** k * 4e-15) * np.linalg.norm(ref)


def test_log_2x2_negative_eigenvalues_scalar_and_nan():
    J = np.array([[0.0, -1.0], [1.0, 0.0]])
    B = np.stack([-2.0 * np.eye(2),                          # scalar: log 2 I + π J
                  -np.eye(2) + 1e-14 * np.array([[1.0, 2.0], [-1.0, 0.5]]),   # within tol
                  np.diag([-2.0, -0.5]),                     # distinct negative: none
                  np.array([[-1.0, 1.0], [0.0, -1.0]]),      # negative Jordan block: none
                  np.full((2, 2), np.nan),
                  np.diag([2.0, -0.5])])                     # det < 0: none
    L, ok = K._log_2x2(B)
    np.testing.assert_array_equal(ok, [True, True, False, False, False, False])
    np.testing.assert_allclose(L[0], np.log(2.0) * np.eye(2) + np.pi * J, rtol=0, atol=1e-15)
    np.testing.assert_allclose(L[1], np.pi * J, rtol=0, atol=1e-13)
    # (scipy's expm of a ‖L‖ ≈ 3.2 argument is itself right to ~1e-14 only)
    np.testing.assert_allclose(scipy.linalg.expm(L[0]), B[0], rtol=0, atol=1e-13)
    Lu, oku = K._log_2x2(B[:2], unimodular=True)              # SL(2): the trace term dropped
    assert oku.all()
    np.testing.assert_allclose(Lu[0], np.pi * J, rtol=0, atol=0)
    # a non-contiguous view (the SL(3) real-Schur path passes T[:2, :2])
    T = np.arange(9.0).reshape(3, 3) * 0.01 + np.eye(3)
    np.testing.assert_array_equal(K._log_2x2(T[:2, :2])[0],
                                  K._log_2x2(np.ascontiguousarray(T[:2, :2]))[0])


def test_sl2_log_quotient_and_curve_match_scipy():
    rng = np.random.default_rng(5)
    A = np.array([scipy.linalg.expm(x) for x in _traceless(rng, 2, 8, 0.6)])
    X = _traceless(rng, 2, 8, 0.4)
    B = A @ np.array([scipy.linalg.expm(x) for x in X])
    L, ok, every = K._log_quotient_sl2_many(A, B)
    assert every and ok.all()
    ref = np.array([scipy.linalg.logm(scipy.linalg.solve(a, b)).real
                    for a, b in zip(A, B, strict=True)])
    # log of a well-conditioned quotient (‖X‖ ≲ 1): ~1e-15 either way; 1e-13 relative
    assert _rel(L, ref) <= 1e-13
    L1, _, _ = K._log_quotient_sl2_many(A[2:3], B)          # one base, many points
    assert _rel(L1[4], scipy.linalg.logm(scipy.linalg.solve(A[2], B[4])).real) <= 1e-13
    np.testing.assert_array_equal(L1[2], L[2])
    bad = np.stack([B[0], A[1] @ np.diag([-2.0, -0.5])])
    _, ok, every = K._log_quotient_sl2_many(A[:2], bad)
    np.testing.assert_array_equal(ok, [True, False])
    assert not every
    t = np.array([-1.0, -2.0, -0.5, 0.5, 0.0, 1.0])
    pts = K._curve_sl2(A[0], X[0], t)
    ref = np.array([A[0] @ scipy.linalg.expm(s * X[0]) for s in t])
    assert _rel(pts, ref) <= 1e-14                          # exp at ‖2X‖ ≲ 2: a few ulp
    np.testing.assert_array_equal(pts[4], A[0] @ np.eye(2))
    np.testing.assert_array_equal(K._curve_sl2(A[0], X[0], t[3:4])[0], pts[3])


# ------------------------------------------------------------ SE(2) fused calls
def _angle(R):
    """The angle of 2×2 rotations by complex numbers: ``arg(R₀₀ + i R₁₀)``."""
    return np.angle(R[..., 0, 0] + 1j * R[..., 1, 0])


def test_rigid2_log_at_and_curve_match_complex_arithmetic():
    from liegeo import SE2

    g = SE2(length_scale=5.0)
    rng = np.random.default_rng(82)
    a, X = g.random(rng, scale=1.2), g.random(rng, scale=1.2, size=6)
    v = g.log_at(a, X)
    # reference: the angle of conj(z_a) z_x, z = e^{iθ} of each rotation block
    za, zx = np.exp(1j * _angle(a[:2, :2])), np.exp(1j * _angle(X[:, :2, :2]))
    np.testing.assert_allclose(v[:, 0], np.angle(np.conj(za) * zx), rtol=0, atol=1e-14)
    np.testing.assert_allclose(v[:, 1:], X[:, :2, 2] - a[:2, 2], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(g.log_at(a, X[2]), v[2])                  # batch = element
    assert g.log_at(X[:2], X[2:4]).shape == (2, 3)                          # generic path
    # the half turn: +π, as _log_so2 gives
    half = g.from_coords([np.pi, 0.0, 0.0])
    assert g.log_at(g.identity(), half)[0] == np.pi
    t = np.array([-1.0, -2.0, -0.5, 0.5, 0.0, 1.0])
    b = X[0]
    pts = g.geodesic(a, b, t)
    th = np.angle(np.conj(za) * zx[0])
    ang = np.angle(za * np.exp(1j * t * th))
    np.testing.assert_allclose(_angle(pts[:, :2, :2]), ang, rtol=0, atol=1e-14)
    np.testing.assert_allclose(pts[:, :2, 2], a[:2, 2] + t[:, None] * (b[:2, 2] - a[:2, 2]),
                               rtol=0, atol=1e-14)
    np.testing.assert_allclose(pts[:, :2, :2] @ np.swapaxes(pts[:, :2, :2], 1, 2),
                               np.broadcast_to(np.eye(2), (6, 2, 2)), rtol=0, atol=1e-15)
    np.testing.assert_array_equal(pts[:, 2], np.broadcast_to([0.0, 0.0, 1.0], (6, 3)))
    np.testing.assert_allclose(pts[-1], b, rtol=0, atol=1e-14)
    np.testing.assert_array_equal(g.geodesic(a, b, 0.5), pts[3])
    assert g.geodesic(a, b, np.zeros((2, 3))).shape == (2, 3, 3, 3)        # generic path
