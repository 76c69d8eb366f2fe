"""SO(2) and SO(3): numerics against scipy.spatial.transform, scipy.linalg and brute force.

Tolerances are stated with their reason. "eps" is 2.2e-16; a 3×3 rotation
built from an axis and an angle carries ~1e-16 error per entry, so a round
trip through exp and log that is accurate should land within a few 1e-16 in
Frobenius norm.
"""

import warnings

import numpy as np
import pytest
from scipy.linalg import expm
from scipy.optimize import minimize, minimize_scalar
from scipy.spatial.transform import Rotation, Slerp

from liegeo import SO2, SO3, NotInGroupError
from liegeo.groups import _kernels_rotations as rot

SO3_ = SO3()
SO2_ = SO2()

#: Angles near 0 and π, where the log is delicate, up to and including π.
ANGLES = [0.0, 1e-12, 1e-8, 1e-4, 1.0, np.pi - 1e-4, np.pi - 1e-8, np.pi - 1e-12, np.pi]


def fro(E):
    return np.sqrt(np.sum(np.square(E), axis=(-2, -1)))


def unit_axes(n, seed=0):
    a = np.random.default_rng(seed).standard_normal((n, 3))
    return a / np.linalg.norm(a, axis=1, keepdims=True)


# ------------------------------------------------------------- exp ∘ log
@pytest.mark.parametrize("angle", ANGLES)
@pytest.mark.parametrize("batched", [True, False], ids=["batch", "single"])
def test_exp_log_round_trip_to_1e14_at_every_angle(angle, batched):
    # R from scipy's quaternion route: an independent, accurate construction.
    axes = unit_axes(100, seed=1)
    R = Rotation.from_rotvec(angle * axes).as_matrix()
    if batched:      # one compiled call over the batch
        back = SO3_.exp(SO3_.log(R))
    else:            # one call per element
        back = np.array([SO3_.exp(SO3_.log(r)) for r in R])
    # Required 1e-14; measured ≤ 1.5e-15 at every angle.
    assert fro(back - R).max() <= 1e-14


@pytest.mark.parametrize("angle", ANGLES[:-1])
def test_log_recovers_the_rotation_vector(angle):
    axes = unit_axes(100, seed=2)
    R = Rotation.from_rotvec(angle * axes).as_matrix()
    # An accurate log is ulp-close to angle·axis, up to R's own rounding (~1e-16
    # per entry). Measured over 10,000 axes: at most 2 ulp of π (8.9e-16).
    np.testing.assert_allclose(SO3_.log(R), angle * axes, rtol=0, atol=2 * np.spacing(np.pi))


def test_log_at_exactly_pi_is_deterministic():
    # R = 2aaᵀ − I is exactly symmetric: the half turn about a, where +πa and
    # −πa are both logarithms. Documented choice: the axis component of the
    # largest pivot (largest |a_i|) is positive.
    axes = unit_axes(50, seed=3)
    R = 2.0 * axes[:, :, None] * axes[:, None, :] - np.eye(3)
    sign = np.sign(axes[np.arange(50), np.argmax(np.abs(axes), axis=1)])
    expected = np.pi * axes * sign[:, None]
    # π·(a with rounding ~1e-16): 1e-15 covers π·eps·few.
    np.testing.assert_allclose(SO3_.log(R), expected, rtol=0, atol=1e-15)
    np.testing.assert_allclose([SO3_.log(r) for r in R], expected, rtol=0, atol=1e-15)
    assert fro(SO3_.exp(SO3_.log(R)) - R).max() <= 1e-14   # the accuracy asked of exp∘log
    # The classic trace-based formula would divide by sin π = 0 here.
    half_turn_z = np.diag([-1.0, -1.0, 1.0])
    np.testing.assert_array_equal(SO3_.log(half_turn_z), [0.0, 0.0, np.pi])


def test_log_just_past_pi_returns_the_principal_vector():
    # A rotation by π + δ about a is the rotation by π − δ about −a.
    a = unit_axes(1, seed=4)[0]
    R = Rotation.from_rotvec((np.pi + 1e-3) * a).as_matrix()
    np.testing.assert_allclose(SO3_.log(R), -(np.pi - 1e-3) * a, rtol=0, atol=1e-14)


def test_tiny_and_subnormal_angles_have_no_0_over_0():
    for scale in (1e-300, 1e-160, 1e-20):
        w = scale * np.array([0.3, -0.4, 0.5])
        R = SO3_.exp(w)
        # First order is exact at these sizes: I + hat(w) (second order < 1e-40).
        np.testing.assert_array_equal(R, np.eye(3) + rot._hat_so3(w))
        np.testing.assert_allclose(SO3_.log(R), w, rtol=1e-15, atol=0)


# --------------------------------------------------- agreement with scipy
def random_rotvecs(n, max_angle, seed):
    rng = np.random.default_rng(seed)
    return unit_axes(n, seed) * rng.uniform(0.0, max_angle, (n, 1))


@pytest.mark.parametrize("n", [5, 400], ids=["small-batch", "large-batch"])
def test_exp_log_agree_with_scipy_away_from_pi(n):
    w = random_rotvecs(n, np.pi - 1e-3, seed=5)
    R = Rotation.from_rotvec(w).as_matrix()
    # Required: 1e-12 (measured ~1e-15).
    np.testing.assert_allclose(SO3_.exp(w), R, rtol=0, atol=1e-12)
    np.testing.assert_allclose(SO3_.log(R), Rotation.from_matrix(R).as_rotvec(),
                               rtol=0, atol=1e-12)


def test_exp_agrees_with_the_matrix_exponential():
    for w in random_rotvecs(20, 3.0, seed=6):
        # expm (Padé) is accurate to ~1e-15 on these small matrices.
        np.testing.assert_allclose(SO3_.exp(w), expm(SO3_.hat(w)), rtol=0, atol=1e-14)


def test_batch_shapes_are_kept():
    w = random_rotvecs(70, 3.0, seed=9).reshape(2, 35, 3)
    assert SO3_.exp(w).shape == (2, 35, 3, 3)
    assert SO3_.log(SO3_.exp(w)).shape == (2, 35, 3)
    assert SO3_.exp(w[:1, :3]).shape == (1, 3, 3, 3)          # looped path
    assert SO3_.distance(SO3_.identity(), SO3_.exp(w)).shape == (2, 35)
    assert SO2_.exp(np.zeros((4, 5, 1))).shape == (4, 5, 2, 2)


def test_hat_is_the_cross_product_and_vee_inverts_it():
    w, u = np.array([0.3, -1.2, 2.0]), np.array([1.0, 0.5, -0.7])
    np.testing.assert_allclose(SO3_.hat(w) @ u, np.cross(w, u), rtol=0, atol=1e-15)
    np.testing.assert_array_equal(SO3_.vee(SO3_.hat(w)), w)
    np.testing.assert_array_equal(SO2_.hat([0.7]), [[0.0, -0.7], [0.7, 0.0]])
    np.testing.assert_array_equal(SO2_.vee(SO2_.hat([0.7])), [0.7])


# ---------------------------------------------------------------- distance
def test_distance_is_sqrt2_times_the_relative_angle():
    w1, w2 = random_rotvecs(30, 3.0, seed=10), random_rotvecs(30, 3.0, seed=11)
    R1, R2 = Rotation.from_rotvec(w1), Rotation.from_rotvec(w2)
    angle = (R1.inv() * R2).magnitude()
    # √2·angle, both accurate to ~1e-15.
    np.testing.assert_allclose(SO3_.distance(R1.as_matrix(), R2.as_matrix()),
                               np.sqrt(2.0) * angle, rtol=0, atol=1e-14)
    np.testing.assert_allclose(SO3_.norm(w1), np.sqrt(2.0) * np.linalg.norm(w1, axis=1),
                               rtol=1e-15)


def test_so2_distance_wraps_the_angle_difference():
    a, b = SO2_.exp([3.0]), SO2_.exp([-3.0])
    # The short way round is 2π − 6 rad; atan2 accurate to eps.
    assert SO2_.distance(a, b) == pytest.approx(np.sqrt(2.0) * (2 * np.pi - 6.0), abs=1e-15)


def test_geodesic_follows_scipy_slerp():
    w = random_rotvecs(2, 3.0, seed=12)
    R = Rotation.from_rotvec(w)
    t = np.linspace(0.0, 1.0, 7)
    # Slerp is the same great-circle curve computed through quaternions.
    np.testing.assert_allclose(SO3_.geodesic(R[0].as_matrix(), R[1].as_matrix(), t),
                               Slerp([0.0, 1.0], R)(t).as_matrix(), rtol=0, atol=1e-14)


# ------------------------------------------------------------------- means
@pytest.mark.parametrize("spread", [0.1, 1.0, 2.5])
def test_extrinsic_mean_equals_scipy_rotation_mean(spread):
    rng = np.random.default_rng(13)
    centre = Rotation.from_rotvec([0.4, -2.0, 1.0])
    Rs = centre * Rotation.from_rotvec(spread * rng.standard_normal((11, 3)))
    weights = rng.uniform(0.1, 2.0, 11)
    # Required 1e-12: SVD vs quaternion eigenvector, same minimiser.
    np.testing.assert_allclose(SO3_.mean(Rs.as_matrix()), Rs.mean().as_matrix(),
                               rtol=0, atol=1e-12)
    np.testing.assert_allclose(SO3_.mean(Rs.as_matrix(), weights),
                               Rs.mean(weights).as_matrix(), rtol=0, atol=1e-12)


def test_intrinsic_mean_minimises_the_sum_of_squared_distances():
    rng = np.random.default_rng(14)
    Rs = SO3_.exp(0.8 * rng.standard_normal((9, 3)))
    weights = rng.uniform(0.5, 1.5, 9)
    M = SO3_.mean(Rs, weights, kind="intrinsic")
    # Karcher condition: the weighted sum of logs vanishes (step tol 1e-12).
    np.testing.assert_allclose(weights @ SO3_.log(M.T @ Rs), 0.0, atol=1e-11)

    # Independent check: brute-force minimisation over M = M0 exp(u).
    def cost(u):
        C = Rotation.from_rotvec(u).as_matrix()
        rel = Rotation.from_matrix(np.swapaxes(C, -1, -2) @ Rs).magnitude()
        return weights @ (2.0 * rel ** 2)
    best = minimize(cost, np.zeros(3), method="BFGS", options={"gtol": 1e-12})
    # BFGS stops at ‖∇‖ ~ 1e-10; the minimiser is then known to ~1e-8.
    assert SO3_.distance(M, Rotation.from_rotvec(best.x).as_matrix()) < 1e-7
    assert cost(SO3_.log(M)) <= best.fun + 1e-12


def test_intrinsic_mean_warns_when_it_does_not_converge():
    # Widely spread points: the Karcher iteration needs ~20 steps to 1e-12.
    Rs = SO3_.exp(np.array([[2.9, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 0.3, 2.5], [1, 1, 1]]))
    with pytest.warns(RuntimeWarning, match="did not converge in 5 steps"):
        early = SO3_.mean(Rs, kind="intrinsic", maxiter=5)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        M = SO3_.mean(Rs, kind="intrinsic")
    # the value too, not only the silence: the Karcher condition with scipy's logarithm
    # (Rotation.as_rotvec), met to the iteration's step tolerance 1e-12 (1e-11 for the
    # logs' rounding), and the brute-force minimiser of Σ θ(MᵀRᵢ)², from scipy's chordal
    # mean (BFGS to ‖∇‖ ~ 1e-10: the minimiser known to ~1e-8)
    def residual(X):
        return Rotation.from_matrix(X.T @ Rs).as_rotvec().mean(axis=0)

    np.testing.assert_allclose(residual(M), 0.0, atol=1e-11)
    assert np.linalg.norm(residual(early)) > 1e-6         # the warning's "last step" is real

    def cost(u):
        return np.sum((Rotation.from_rotvec(u).inv() * Rotation.from_matrix(Rs)).magnitude()
                      ** 2)

    start = Rotation.from_matrix(Rs).mean().as_rotvec()
    best = minimize(cost, start, method="BFGS", options={"gtol": 1e-12})
    assert SO3_.distance(M, Rotation.from_rotvec(best.x).as_matrix()) < 1e-7


def test_so2_means_against_the_circular_mean():
    theta = np.array([2.8, -2.9, 3.1, 2.5])
    weights = np.array([1.0, 2.0, 0.5, 1.0])
    Rs = SO2_.exp(theta[:, None])
    circ = np.arctan2(weights @ np.sin(theta), weights @ np.cos(theta))
    # Extrinsic mean of planar rotations = direction of Σ wᵢ e^{iθᵢ}.
    assert SO2_.log(SO2_.mean(Rs, weights))[0] == pytest.approx(circ, abs=1e-15)

    def cost(t):          # Σ wᵢ (wrapped angle difference)²
        return weights @ np.angle(np.exp(1j * (theta - t))) ** 2
    best = minimize_scalar(cost, bounds=(2.0, 4.0), method="bounded",
                           options={"xatol": 1e-12})
    karcher = SO2_.log(SO2_.mean(Rs, weights, kind="intrinsic"))[0]
    # Brent's bounded search is accurate to its xatol (1e-12) plus ~1e-9
    # from the flat minimum of a quadratic.
    assert np.angle(np.exp(1j * (karcher - best.x))) == pytest.approx(0.0, abs=1e-8)


def test_mean_rejects_bad_arguments():
    Rs = SO3_.random(0, 0.5, size=3)
    with pytest.raises(ValueError, match="kind must be"):
        SO3_.mean(Rs, kind="median")
    with pytest.raises(ValueError, match=r"weights must have shape \(3,\)"):
        SO3_.mean(Rs, weights=[1.0, 2.0])
    with pytest.raises(ValueError, match="non-negative"):
        SO3_.mean(Rs, weights=[1.0, -1.0, 1.0])
    with pytest.raises(NotInGroupError, match=r"SO3.mean needs points of shape \(N, 3, 3\)"):
        SO3_.mean(Rs[0])


# -------------------------------------------------------------- projection
@pytest.mark.parametrize("sign", [1.0, -1.0], ids=["det>0", "det<0"])
def test_projection_is_the_nearest_rotation(sign):
    rng = np.random.default_rng(15)
    for _ in range(5):
        M = rng.standard_normal((3, 3))
        if np.sign(np.linalg.det(M)) != sign:
            M[0] *= -1.0
        P = SO3_.project(M)
        SO3_.check(P, tol=1e-14)     # orthogonal to rounding

        def cost(u, M=M):
            return np.sum((Rotation.from_rotvec(u).as_matrix() - M) ** 2)
        # Brute force: the best of BFGS runs from 8 random starts.
        best = min((minimize(cost, u0, method="BFGS", options={"gtol": 1e-10})
                    for u0 in rng.uniform(-3.0, 3.0, (8, 3))), key=lambda r: r.fun)
        # Never worse than the brute force minimum (BFGS converges to ~1e-12).
        assert np.sum((P - M) ** 2) <= best.fun + 1e-10


def test_so2_projection():
    M = np.array([[2.0, -1.0], [1.5, 0.5]])
    t = minimize_scalar(lambda t: np.sum((SO2_.exp([t]) - M) ** 2), bounds=(-np.pi, np.pi),
                        method="bounded", options={"xatol": 1e-12}).x
    # Brent to 1e-12 in the angle moves the matrix by ~1e-12.
    np.testing.assert_allclose(SO2_.project(M), SO2_.exp([t]), atol=1e-9)


def test_ten_thousand_compositions_stay_on_the_group_when_projected_as_documented():
    rng = np.random.default_rng(16)
    w = 0.5 * rng.standard_normal((10_000, 3))
    steps = SO3_.exp(w)
    P_end = np.eye(3)                     # compose, project once at the end
    P_every = np.eye(3)                   # compose, project every 1000 products
    for k, step in enumerate(steps, 1):
        P_end = SO3_.compose(P_end, step)
        P_every = SO3_.compose(P_every, step)
        if k % 1000 == 0:
            P_every = SO3_.project(P_every)
    drift = fro(P_end.T @ P_end - np.eye(3))
    assert 0.0 < drift < 1e-12            # documented: ~k·1e-16 without projection
    reference = np.prod(Rotation.from_rotvec(w)).as_matrix()  # quaternion products
    for P in (SO3_.project(P_end), P_every):
        assert fro(P.T @ P - np.eye(3)) <= 1e-12            # the accuracy asked of the projection
        assert abs(np.linalg.det(P) - 1.0) <= 1e-12
        # Same product: 10⁴ roundings of ~1e-16 in each chain, ~1e-14 apart.
        assert SO3_.distance(P, reference) < 1e-12


# --------------------------------------------------------------- bad input
def test_bad_input_raises_not_in_group_error_naming_the_defect():
    with pytest.raises(NotInGroupError, match=r"SO3: element must have shape \(\.\.\., 3, 3\)"):
        SO3_.check(np.eye(4))
    with pytest.raises(NotInGroupError, match="SO3: element has 1 non-finite entry"):
        SO3_.check(np.diag([1.0, 1.0, np.nan]))
    with pytest.raises(NotInGroupError, match="non-finite"):
        SO3_.log(np.diag([np.inf, 1.0, 1.0]))
    with pytest.raises(NotInGroupError, match=r"‖RᵀR − I‖_F = 0\.3 exceeds tolerance 1e-08"):
        SO3_.check(np.diag([1.0, 1.0, np.sqrt(1.3)]))
    with pytest.raises(NotInGroupError, match=r"det R = -1 < 0, a reflection"):
        SO3_.log(np.diag([1.0, 1.0, -1.0]))
    batch = np.stack([np.eye(3), np.eye(3), 1.01 * np.eye(3)])
    with pytest.raises(NotInGroupError, match=r"element \(2,\) of the batch"):
        SO3_.check(batch)
    with pytest.raises(NotInGroupError, match=r"SO2: not a group element: det R = -1"):
        SO2_.check(np.diag([1.0, -1.0]))
    with pytest.raises(NotInGroupError, match="SO2: element must have shape"):
        SO2_.to_coords(np.eye(3))
    with pytest.raises(ValueError, match=r"coordinates must have shape \(\.\.\., 3\)"):
        SO3_.exp([1.0, 2.0])
    with pytest.raises(ValueError, match="no chart"):
        SO3_.to_coords(np.eye(3), chart="quaternion")
    # Loose tolerance accepts a slightly drifted matrix, tight one rejects it.
    drifted = np.diag([1.0, 1.0, 1.0 + 1e-10])
    SO3_.check(drifted)
    with pytest.raises(NotInGroupError):
        SO3_.check(drifted, tol=1e-12)


# ------------------------------------------------------------ Euler chart
def test_euler_zyx_matches_scipy_intrinsic_zyx():
    rng = np.random.default_rng(17)
    q = np.column_stack([rng.uniform(-np.pi, np.pi, 200), rng.uniform(-1.5, 1.5, 200),
                         rng.uniform(-np.pi, np.pi, 200)])
    R = Rotation.from_euler("ZYX", q).as_matrix()
    # Both evaluate products of sines and cosines: a few ulp.
    np.testing.assert_allclose(SO3_.from_coords(q), R, rtol=0, atol=1e-15)
    # atan2 on entries accurate to ~1e-16, |cos pitch| ≥ cos 1.5 = 0.07.
    np.testing.assert_allclose(SO3_.to_coords(R), q, rtol=0, atol=1e-13)
    np.testing.assert_allclose(SO3_.to_coords(R), Rotation.from_matrix(R).as_euler("ZYX"),
                               rtol=0, atol=1e-13)
    # Convention spelled out: yaw about z, then pitch about y, then roll about x.
    Rz, Ry, Rx = (Rotation.from_rotvec(a * e).as_matrix()
                  for a, e in zip(q[0], np.eye(3)[::-1], strict=True))
    np.testing.assert_allclose(SO3_.from_coords(q[0]), Rz @ Ry @ Rx, atol=1e-15)


def test_euler_gimbal_lock_warns_and_still_reconstructs_the_rotation():
    for pitch in (np.pi / 2, -np.pi / 2):
        R = Rotation.from_euler("ZYX", [0.7, pitch, -0.4]).as_matrix()
        with pytest.warns(UserWarning, match="gimbal lock"):
            q = SO3_.to_coords(R)
        assert q[2] == 0.0
        # Yaw ± roll is carried entirely by yaw; entries accurate to ~1e-16.
        np.testing.assert_allclose(SO3_.from_coords(q), R, rtol=0, atol=1e-15)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        SO3_.to_coords(Rotation.from_euler("ZYX", [0.7, 1.5, -0.4]).as_matrix())


def test_so2_angle_chart():
    assert SO2_.to_coords(SO2_.from_coords([np.pi]))[0] == np.pi     # (−π, π]
    # The exact half turn, even with a negative zero, is +π on both kernel paths.
    half = np.array([[-1.0, 0.0], [-0.0, -1.0]])
    assert SO2_.log(half)[0] == np.pi
    np.testing.assert_array_equal(SO2_.log(np.stack([half] * 40)), np.pi)
    assert SO2_.to_coords(SO2_.from_coords([5.0]))[0] == pytest.approx(5.0 - 2 * np.pi,
                                                                         abs=1e-15)
    np.testing.assert_allclose(SO2_.from_coords([0.3]),
                               [[np.cos(0.3), -np.sin(0.3)], [np.sin(0.3), np.cos(0.3)]],
                               atol=0)


# ------------------------------------------------------------------ random
def test_random_without_scale_is_haar_uniform():
    from scipy.stats import kstest
    R = SO3_.random(18, scale=None, size=3000)
    SO3_.check(R, tol=1e-13)
    angle = Rotation.from_matrix(R).magnitude()
    # Haar measure on SO(3): the angle has density (1 − cos θ)/π on [0, π].
    p = kstest(angle, lambda t: (t - np.sin(t)) / np.pi).pvalue
    assert p > 0.01            # fixed seed: deterministic, not a flaky check
    # A concentrated sample must fail the same test (the test has power).
    near = Rotation.from_matrix(SO3_.random(18, scale=0.5, size=3000)).magnitude()
    assert kstest(near, lambda t: (t - np.sin(t)) / np.pi).pvalue < 1e-6
    SO2_.check(SO2_.random(0, scale=np.inf, size=10))


def test_random_with_scale_is_exp_of_scaled_normals():
    rng = np.random.default_rng(19)
    z = np.random.default_rng(19).standard_normal(3)
    np.testing.assert_array_equal(SO3_.random(rng, scale=0.1), SO3_.exp(0.1 * z))
