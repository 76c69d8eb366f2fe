"""SE(2) and SE(3): the group exponential vs scipy.linalg, the product geometry of eq. (10)."""

import numpy as np
import pytest
from scipy.linalg import expm, logm
from scipy.optimize import minimize
from scipy.spatial.transform import Rotation, Slerp

from liegeo import SE2, SE3, SO3, NotInGroupError
from liegeo.groups.rigid import TAYLOR_ANGLE

G3 = SE3(length_scale=5.0)
G2 = SE2(length_scale=5.0)


def rigid(rotvec, p):
    """Homogeneous SE(3) matrix from scipy's rotation (independent of liegeo)."""
    T = np.eye(4)
    T[:3, :3] = Rotation.from_rotvec(rotvec).as_matrix()
    T[:3, 3] = p
    return T


def twists(n, max_angle, seed, dim=6):
    rng = np.random.default_rng(seed)
    k = dim - (3 if dim == 6 else 2)
    w = rng.standard_normal((n, k))
    w *= rng.uniform(0.0, max_angle, (n, 1)) / np.linalg.norm(w, axis=1, keepdims=True)
    return np.hstack([w, 10.0 * rng.standard_normal((n, dim - k))])


# ----------------------------------------------------- group exponential
@pytest.mark.parametrize("group,dim", [(G3, 6), (G2, 3)], ids=["SE3", "SE2"])
def test_group_exp_and_log_agree_with_expm_and_logm(group, dim):
    for v in twists(20, 3.0, seed=1, dim=dim):
        T = group.exp(v)
        # expm/logm (Padé, Schur) on 4×4 twists with |t| ~ 10: ~1e-14 absolute.
        np.testing.assert_allclose(T, expm(group.hat(v)), rtol=0, atol=1e-13)
        np.testing.assert_allclose(group.log(T), group.vee(np.real(logm(T))), rtol=0, atol=1e-12)


@pytest.mark.parametrize("angle", [0.0, 1e-9, 0.5 * TAYLOR_ANGLE, TAYLOR_ANGLE,
                                   2.0 * TAYLOR_ANGLE, 1.0, np.pi - 1e-6, np.pi])
def test_V_is_accurate_on_both_sides_of_the_taylor_switch(angle):
    w = angle * np.array([0.6, 0.0, 0.8])
    v = np.concatenate([w, [3.0, -1.0, 2.0]])
    # expm is accurate to ~1e-15 here; the Taylor tail and the cancellation
    # are both below ~eps (see TAYLOR_ANGLE), so agreement to 4e-15.
    np.testing.assert_allclose(G3.exp(v), expm(G3.hat(v)), rtol=0, atol=4e-15)
    if angle < np.pi:
        np.testing.assert_allclose(G3.log(G3.exp(v)), v, rtol=0, atol=4e-15)
    # SE(2): V = (sin θ/θ) I + ((1 − cos θ)/θ) J, V⁻¹ = (θ/2)cot(θ/2) I − (θ/2) J.
    u = np.array([angle, 3.0, -1.0])
    np.testing.assert_allclose(G2.exp(u), expm(G2.hat(u)), rtol=0, atol=4e-15)
    np.testing.assert_allclose(G2.log(G2.exp(u)), u, rtol=0, atol=4e-15)


def test_group_exponential_differs_from_the_product_step():
    # Teaching point: exp(v) is a screw motion, exp_at(I, v) rotates and
    # translates independently. They agree for a translation along the axis.
    v = np.array([0.0, 0.0, np.pi / 2, 1.0, 0.0, 0.0])
    I = G3.identity()
    np.testing.assert_allclose(G3.exp_at(I, v)[:3, 3], [1.0, 0.0, 0.0], atol=0)
    np.testing.assert_allclose(G3.exp(v)[:3, 3], [2 / np.pi, 2 / np.pi, 0.0], atol=1e-15)
    np.testing.assert_allclose(G3.exp(v)[:3, :3], G3.exp_at(I, v)[:3, :3], atol=0)
    along = np.array([0.0, 0.0, 0.7, 0.0, 0.0, 2.0])
    np.testing.assert_allclose(G3.exp(along), G3.exp_at(I, along), atol=1e-15)


# ---------------------------------------------------- product geometry
def test_exp_at_is_rotation_step_times_straight_line():
    base = rigid([0.3, -0.2, 1.1], [1.0, 2.0, 3.0])
    v = np.array([0.1, 0.5, -0.4, 4.0, -2.0, 0.5])
    T = G3.exp_at(base, v)
    # Rotation: R_base exp(w) (scipy composition); translation: p_base + v_p.
    expected_R = (Rotation.from_matrix(base[:3, :3]) * Rotation.from_rotvec(v[:3])).as_matrix()
    np.testing.assert_allclose(T[:3, :3], expected_R, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(T[:3, 3], base[:3, 3] + v[3:])
    np.testing.assert_array_equal(T[3], [0.0, 0.0, 0.0, 1.0])
    np.testing.assert_allclose(G3.log_at(base, T), v, rtol=0, atol=1e-15)


def test_distance_is_equation_10_with_the_length_scale():
    rng = np.random.default_rng(2)
    for _ in range(10):
        a = rigid(rng.standard_normal(3), 10.0 * rng.standard_normal(3))
        b = rigid(rng.standard_normal(3), 10.0 * rng.standard_normal(3))
        rot_part = np.linalg.norm(np.real(logm(a[:3, :3].T @ b[:3, :3])))   # Frobenius
        expected = np.sqrt(rot_part ** 2 + np.sum((b[:3, 3] - a[:3, 3]) ** 2) / 5.0 ** 2)
        # logm accurate to ~1e-14 on 3×3 rotations.
        assert G3.distance(a, b) == pytest.approx(expected, rel=1e-12)
    # SE(2) example: a pure shift of 3·L is at distance 3.
    assert G2.distance(G2.identity(), G2.from_coords([0.0, 9.0, 12.0])) == pytest.approx(3.0,
                                                                                            rel=1e-15)


def test_distance_is_left_but_not_right_invariant():
    a, b = rigid([0.1, 0.2, 0.3], [1.0, 0.0, 0.0]), rigid([0.0, -0.4, 0.2], [0.0, 2.0, 1.0])
    g = rigid([1.0, -0.5, 0.2], [5.0, 5.0, -5.0])
    d = G3.distance(a, b)
    assert G3.distance(g @ a, g @ b) == pytest.approx(d, rel=1e-13)   # rounding of products
    # Right translation moves the origins by different rotations of p_g.
    assert abs(G3.distance(a @ g, b @ g) - d) > 0.1


def test_geodesic_is_slerp_times_the_straight_line():
    a, b = rigid([0.1, 2.0, 0.3], [1.0, 0.0, 0.0]), rigid([-1.0, 0.4, 0.2], [0.0, 2.0, 1.0])
    t = np.linspace(-1.0, 2.0, 7)          # extrapolation included (reflection: t < 0)
    path = G3.geodesic(a, b, t)
    assert path.shape == (7, 4, 4)
    np.testing.assert_allclose(path[:, :3, 3], (1 - t)[:, None] * a[:3, 3] + t[:, None] * b[:3, 3],
                               rtol=0, atol=1e-14)
    inside = (t >= 0) & (t <= 1)
    slerp = Slerp([0.0, 1.0], Rotation.from_matrix([a[:3, :3], b[:3, :3]]))(t[inside])
    # Same great circle through quaternions: ~1e-15.
    np.testing.assert_allclose(path[inside, :3, :3], slerp.as_matrix(), rtol=0, atol=1e-14)
    # Nelder–Mead reflection of b through a: rotation a exp(−log(aᵀb)), origin 2a − b.
    refl = G3.geodesic(a, b, -1.0)
    np.testing.assert_allclose(refl[:3, :3], a[:3, :3] @ b[:3, :3].T @ a[:3, :3],
                               rtol=0, atol=1e-14)
    np.testing.assert_allclose(refl[:3, 3], 2 * a[:3, 3] - b[:3, 3], rtol=0, atol=1e-14)


# ------------------------------------------------------------------- means
def test_extrinsic_mean_is_scipy_chordal_mean_times_translation_mean():
    rng = np.random.default_rng(3)
    Ts = G3.random(rng, scale=0.7, size=7)
    weights = rng.uniform(0.2, 1.0, 7)
    M = G3.mean(Ts, weights, kind="extrinsic")
    np.testing.assert_allclose(M[:3, 3], np.average(Ts[:, :3, 3], axis=0, weights=weights),
                               rtol=1e-14, atol=1e-14)
    # scipy's Rotation.mean is the chordal (extrinsic) mean, by the quaternion eigenvector:
    # an oracle independent of liegeo's SVD route (both exact to ~1e-15; 1e-12 for the two
    # routes' rounding of an eigenvector of a 4×4 matrix).
    np.testing.assert_allclose(M[:3, :3],
                               Rotation.from_matrix(Ts[:, :3, :3]).mean(weights).as_matrix(),
                               rtol=0, atol=1e-12)
    np.testing.assert_array_equal(M[3], [0.0, 0.0, 0.0, 1.0])


def test_intrinsic_mean_is_the_brute_force_minimiser_of_the_squared_distances():
    # Karcher mean in the product geometry (10): argmin Σ wᵢ (2 θ(RᵀRᵢ)² + |p − pᵢ|²/L²).
    # Oracle: BFGS over (rotation vector, translation) with the distance computed by scipy's
    # Rotation (magnitude of the relative rotation), started at scipy's chordal mean.
    rng = np.random.default_rng(5)
    Ts = G3.random(rng, scale=0.8, size=8)
    weights = rng.uniform(0.3, 1.0, 8)
    Rs = Rotation.from_matrix(Ts[:, :3, :3])
    L = G3.length_scale

    def cost(z):
        angle = (Rotation.from_rotvec(z[:3]).inv() * Rs).magnitude()
        return weights @ (2.0 * angle ** 2 + np.sum((z[3:] - Ts[:, :3, 3]) ** 2, axis=1) / L**2)

    z0 = np.r_[Rs.mean(weights).as_rotvec(), np.zeros(3)]
    best = minimize(cost, z0, method="BFGS", options={"gtol": 1e-11})
    M = G3.mean(Ts, weights, kind="intrinsic")
    oracle = rigid(best.x[:3], best.x[3:])
    # BFGS stops at ‖∇‖ ~ 1e-10 with a Hessian ~ 4Σw: the minimiser is known to ~1e-8.
    assert G3.distance(M, oracle) < 1e-7
    z = np.r_[Rotation.from_matrix(M[:3, :3]).as_rotvec(), M[:3, 3]]
    assert cost(z) <= best.fun + 1e-12
    # and it differs from the extrinsic mean here (the test can tell the two apart)
    assert G3.distance(M, G3.mean(Ts, weights)) > 1e-4


def test_se2_mean():
    Ts = G2.from_coords([[0.1, 0.0, 0.0], [0.3, 2.0, 4.0], [-0.1, 1.0, -1.0]])
    # Planar: mean angle is the circular mean, exact here up to rounding.
    expected = G2.from_coords([np.arctan2(np.sin([0.1, 0.3, -0.1]).sum(),
                                          np.cos([0.1, 0.3, -0.1]).sum()), 1.0, 1.0])
    np.testing.assert_allclose(G2.mean(Ts), expected, rtol=0, atol=1e-15)


# -------------------------------------------------------------- projection
def test_project_fixes_rotation_block_and_last_row_keeps_translation():
    rng = np.random.default_rng(4)
    M = rng.standard_normal((4, 4))
    P = G3.project(M)
    np.testing.assert_allclose(P[:3, :3], SO3().project(M[:3, :3]), atol=0)
    np.testing.assert_array_equal(P[:3, 3], M[:3, 3])
    np.testing.assert_array_equal(P[3], [0.0, 0.0, 0.0, 1.0])
    G3.check(P, tol=1e-14)


# --------------------------------------------------------------- bad input
def test_bad_input_raises_not_in_group_error_naming_the_defect():
    T = rigid([0.1, 0.2, 0.3], [1.0, 2.0, 3.0])
    with pytest.raises(NotInGroupError, match=r"SE3: element must have shape \(\.\.\., 4, 4\)"):
        G3.check(np.eye(3))
    bad = T.copy()
    bad[3, 0] = 0.5
    with pytest.raises(NotInGroupError,
                       match=r"SE3: .*last row deviates from \[0, 0, 0, 1\] by 0\.5"):
        G3.log(bad)
    bad = T.copy()
    bad[:3, :3] *= -1.0
    with pytest.raises(NotInGroupError, match=r"SE3: not a group element: det R = -1 < 0"):
        G3.to_coords(bad)
    bad = T.copy()
    bad[0, 0] += 1e-3
    with pytest.raises(NotInGroupError, match=r"SE3: .*‖RᵀR − I‖_F = 0\.00\d+ exceeds"):
        G3.check(bad)
    bad = T.copy()
    bad[1, 3] = np.nan
    with pytest.raises(NotInGroupError, match="SE3: element has 1 non-finite entry"):
        G3.check(bad)
    with pytest.raises(NotInGroupError, match="SE2: not a group element"):
        G2.check(np.diag([1.0, -1.0, 1.0]))
    with pytest.raises(ValueError, match="length_scale must be a positive finite"):
        SE3(length_scale=0.0)
    with pytest.raises(ValueError, match="needs a finite scale"):
        G3.random(0, scale=None)
    with pytest.raises(ValueError, match=r"coordinates must have shape \(\.\.\., 6\)"):
        G3.exp(np.zeros(3))


def test_groups_compare_by_length_scale():
    assert SE3(2.0) == SE3(length_scale=2.0)
    assert SE3(2.0) != SE3(1.0)
    assert SE2() != SE3()
    assert repr(SE3(2.5)) == "SE3(length_scale=2.5)"


# ---------------------------------------------------------------- charts
def test_euler_chart_matches_scipy_then_translation():
    q = np.array([[0.4, -0.3, 2.0, 10.0, -20.0, 30.0], [-2.5, 1.2, -0.1, 0.0, 1.0, 2.0]])
    T = G3.from_coords(q)
    # scipy's intrinsic ZYX; sines and cosines, a few ulp.
    np.testing.assert_allclose(T[:, :3, :3], Rotation.from_euler("ZYX", q[:, :3]).as_matrix(),
                               rtol=0, atol=1e-15)
    np.testing.assert_array_equal(T[:, :3, 3], q[:, 3:])
    np.testing.assert_allclose(G3.to_coords(T), q, rtol=0, atol=1e-14)
    assert G3.charts == ("euler-zyx",) and G2.charts == ("angle",)


def test_se2_angle_chart():
    T = G2.from_coords([0.5, 3.0, -4.0])
    c, s = np.cos(0.5), np.sin(0.5)
    np.testing.assert_array_equal(T, [[c, -s, 3.0], [s, c, -4.0], [0.0, 0.0, 1.0]])
    np.testing.assert_allclose(G2.to_coords(T), [0.5, 3.0, -4.0], rtol=0, atol=1e-15)


def test_random_is_isotropic_in_the_metric():
    Ts = G3.random(5, scale=0.3, size=4000)   # angles stay far below π: log is exact
    G3.check(Ts, tol=1e-13)
    v = G3.log_at(G3.identity(), Ts)
    # Coordinates (w, t/L) are 0.3·standard normal: sample std within 3.5 %
    # (3 standard errors of a std from 4000 samples, 1/√8000 = 1.1 %).
    np.testing.assert_allclose(np.std(v[:, :3], axis=0), 0.3, rtol=0.035)
    np.testing.assert_allclose(np.std(v[:, 3:] / 5.0, axis=0), 0.3, rtol=0.035)
