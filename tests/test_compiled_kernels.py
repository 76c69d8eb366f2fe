"""The compiled (numba) small-matrix kernels of liegeo/groups/_kernels.py against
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

from liegeo.groups import _kernels as K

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
    assert _rel(K._left_divide(a, b), np.linalg.solve(a, b)) <= 1e-13
    assert _rel(K._left_divide(a[0], b), np.linalg.solve(a[0], b)) <= 1e-13     # broadcast a
    assert _rel(K._left_divide(a, b[0]), np.linalg.solve(a, b[0])) <= 1e-13     # broadcast b
    c = rng.standard_normal((2, 1, n, n)) + 3 * np.eye(n)
    d = rng.standard_normal((1, 3, n, n))
    assert K._left_divide(c, d).shape == (2, 3, n, n)
    assert _rel(K._left_divide(c, d), np.linalg.solve(c, d)) <= 1e-13
    for m in a:
        assert abs(K._det(m) - np.linalg.det(m)) <= 1e-13 * abs(np.linalg.det(m))
    assert K._det(np.ones((n, n))) == 0.0                 # exactly singular: a zero pivot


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
    R = K._project_so(M)
    for m, r in zip(M, R, strict=True):
        ref = Rotation.align_vectors(m.T, np.eye(3))[0].as_matrix()
        np.testing.assert_allclose(r, ref, rtol=0, atol=1e-12)     # SVD-accurate, κ-free
    np.testing.assert_array_equal(K._project_so(M[3]), R[3])


@pytest.mark.parametrize("n", (2, 3, 4))
def test_projection_onto_so_matches_the_polar_factor(n):
    """For det M > 0 the nearest rotation is the orthogonal polar factor (scipy.linalg.polar)."""
    rng = np.random.default_rng(60 + n)
    M = rng.standard_normal((10, n, n))
    M[np.linalg.det(M) < 0, 0] *= -1.0
    for m, r in zip(M, K._project_so(M), strict=True):
        np.testing.assert_allclose(r, scipy.linalg.polar(m)[0], rtol=0, atol=1e-12)


def test_so3_exp_log_match_scipy_rotation_at_the_edges():
    rng = np.random.default_rng(70)
    axes = rng.standard_normal((8, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    w = np.concatenate([np.zeros((1, 3)), 1e-300 * axes[:2], 1e-9 * axes[:2],
                        rng.standard_normal((40, 3)) * 1.5, (np.pi - 1e-6) * axes])
    w = w[np.linalg.norm(w, axis=1) <= np.pi - 1e-7]
    np.testing.assert_allclose(K._exp_so3(w), Rotation.from_rotvec(w).as_matrix(),
                               rtol=0, atol=1e-14)     # Rodrigues, half-angle: a few ulp
    R = Rotation.from_rotvec(w).as_matrix()
    # log: 1e-12 (issue 11; ~1e-15 measured) away from π, where the angle is well-posed
    np.testing.assert_allclose(K._log_so3(R), Rotation.from_matrix(R).as_rotvec(),
                               rtol=0, atol=1e-12)
    # exactly π: ±π·axis, the pivot's component positive
    Rpi = 2.0 * axes[:, :, None] * axes[:, None, :] - np.eye(3)
    v = K._log_so3(Rpi)
    np.testing.assert_allclose(np.linalg.norm(v, axis=1), np.pi, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.abs(v), np.pi * np.abs(axes), rtol=0, atol=1e-7)
    np.testing.assert_array_equal(K._exp_so3(w[:1]), K._exp_so3(w[0])[None])
    np.testing.assert_array_equal(K._log_so3(R)[9], K._log_so3(R[9]))
    assert K._exp_so3(np.zeros((2, 0, 3))).shape == (2, 0, 3, 3)


def test_so2_exp_matches_complex_exponential():
    theta = np.linspace(-7.0, 7.0, 29)[:, None]
    z = np.exp(1j * theta[:, 0])
    R = K._exp_so2(theta)
    np.testing.assert_allclose(R[:, 0, 0], z.real, rtol=0, atol=4e-16)
    np.testing.assert_allclose(R[:, 1, 0], z.imag, rtol=0, atol=4e-16)
    np.testing.assert_array_equal(R[:, 0, 1], -R[:, 1, 0])
    assert K._exp_so2(np.array([0.3])).shape == (2, 2)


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
