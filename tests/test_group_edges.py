"""The groups at their edges: exact at every edge (near a half turn, far from the identity),
and no silent wrong answer (membership, refusals that name their reason).

References are independent of liegeo: rotations from ``scipy.spatial.transform.Rotation``
or written out with cos/sin, ``scipy.linalg.expm``/``logm``, closed forms.
"""

import numpy as np
import pytest
import scipy.linalg
from scipy.spatial.transform import Rotation

from liegeo import SL2, SL3, SO3, NoRealLogError, NotInGroupError

#: Rotations by π − 10⁻ᵏ, k = 1 … 9: ever closer to the half turn where log is singular.
KS = list(range(1, 10))
#: Backward-error target (MATH.md §2): ‖exp(log A) − A‖_F ≤ 1e-10 ‖A‖_F. What the kernels reach
#: is ~1e-15 (rounding of A itself, times cond(S)² ≤ 20 for the conjugates below); the
#: assertion uses the target, the measured size is printed by the benchmark.
BACKWARD = 1e-10

AXES = [np.array([0.0, 0.0, 1.0]), np.array([1.0, 2.0, 3.0]) / np.sqrt(14.0)]


def rot2(th):
    return np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])


#: Conjugating matrices: none, a stretch, a shear (condition numbers 1, 4, ≈ 4.2).
CONJ2 = {"none": np.eye(2), "stretch": np.diag([2.0, 0.5]),
         "shear": np.array([[1.0, 1.5], [0.0, 1.0]])}
CONJ3 = {"none": np.eye(3), "stretch": np.diag([2.0, 0.5, 1.0]),
         "shear": np.array([[1.0, 1.5, 0.0], [0.0, 1.0, -0.7], [0.0, 0.0, 1.0]])}


def conj(S, R):
    return S @ R @ np.linalg.inv(S)


def backward(g, A):
    v = g.log(A)
    return np.linalg.norm(scipy.linalg.expm(g.hat(v)) - A) / np.linalg.norm(A), v


# ------------------------------------------------------------ near a half turn
@pytest.mark.parametrize("k", KS)
@pytest.mark.parametrize("axis", range(len(AXES)))
def test_so3_log_near_pi_is_backward_exact(k, axis):
    theta = np.pi - 10.0 ** -k
    R = Rotation.from_rotvec(theta * AXES[axis]).as_matrix()
    err, w = backward(SO3(), R)
    assert err <= BACKWARD
    # forward: the quaternion route keeps the angle to rounding (cond of θ ↦ R is 1 there)
    np.testing.assert_allclose(np.linalg.norm(w), theta, rtol=0, atol=1e-14)


@pytest.mark.parametrize("k", KS)
@pytest.mark.parametrize("conjugate", list(CONJ3))
@pytest.mark.parametrize("axis", range(len(AXES)))
def test_sl3_log_near_pi_is_backward_exact(k, conjugate, axis):
    theta = np.pi - 10.0 ** -k
    A = conj(CONJ3[conjugate], Rotation.from_rotvec(theta * AXES[axis]).as_matrix())
    err, v = backward(SL3(), A)
    assert err <= BACKWARD, f"‖exp(log A) − A‖/‖A‖ = {err:.2e}"
    if conjugate == "none":
        # the principal log of a rotation is θ·axis (a rotation vector, no symmetric part);
        # log is ill-conditioned near π (cond ≈ 1/(π − θ)), hence the forward bound
        fwd = np.linalg.norm(v - np.r_[theta * AXES[axis], np.zeros(5)])
        assert fwd <= 1e-14 * 10.0 ** k


@pytest.mark.parametrize("k", KS)
@pytest.mark.parametrize("conjugate", list(CONJ2))
def test_sl2_log_near_pi_is_backward_exact(k, conjugate):
    theta = np.pi - 10.0 ** -k
    A = conj(CONJ2[conjugate], rot2(theta))
    err, v = backward(SL2(), A)
    assert err <= BACKWARD, f"‖exp(log A) − A‖/‖A‖ = {err:.2e}"
    if conjugate == "none":
        # at π − 2e-8 the old trace formula gave 2.98 instead of 3.14159
        assert abs(v[0] - theta) <= 1e-15 * 10.0 ** k and np.all(np.abs(v[1:]) <= 1e-15)


def test_sl2_log_at_the_issue_angles():
    for eps in (2e-8, 1e-8):                   # 2.98 and a refusal before
        v = SL2().log(rot2(np.pi - eps))
        np.testing.assert_allclose(v, [np.pi - eps, 0.0, 0.0], rtol=0, atol=1e-8)


@pytest.mark.filterwarnings("ignore:logm result may be inaccurate")   # scipy's own estimate
@pytest.mark.parametrize("k", [2, 4])
@pytest.mark.parametrize("conjugate", list(CONJ3))
def test_sl3_log_near_pi_agrees_with_scipy_logm_where_it_is_well_conditioned(k, conjugate):
    A = conj(CONJ3[conjugate], Rotation.from_rotvec((np.pi - 10.0 ** -k) * AXES[1]).as_matrix())
    ref = scipy.linalg.logm(A)
    assert np.abs(ref.imag).max() < 1e-10
    # Both are backward stable, so they differ by the condition of log at A times rounding:
    # cond ≲ κ(S)² / (π − θ) (the divided difference θ/sin θ of log at e^{±iθ}, seen through
    # the conjugation), times eps·‖X‖ and a small constant (4) for the two computations.
    kappa = np.linalg.cond(CONJ3[conjugate])
    bound = 4 * np.finfo(float).eps * kappa**2 * 10.0**k * np.linalg.norm(ref)
    np.testing.assert_allclose(SL3().hat(SL3().log(A)), ref.real, rtol=0, atol=bound)


# -------------------------------------------------------------- exactly at π
@pytest.mark.parametrize("conjugate", list(CONJ3))
def test_sl3_log_of_a_conjugate_half_turn_is_a_real_log(conjugate):
    # S R_π S⁻¹ has the eigenvalue −1 twice with a 2-D eigenspace: real logs exist (Culver),
    # though no principal one; the one returned must be a real log of A.
    A = conj(CONJ3[conjugate], Rotation.from_rotvec(np.pi * AXES[1]).as_matrix())
    err, v = backward(SL3(), A)
    assert err <= 1e-13
    X = SL3().hat(v)
    assert abs(np.trace(X)) < 1e-12


def test_sl2_log_of_a_conjugate_of_minus_identity_and_near_it():
    A = conj(CONJ2["shear"], -np.eye(2))          # = −I up to rounding
    np.testing.assert_allclose(SL2().log(A), [np.pi, 0.0, 0.0], rtol=0, atol=1e-15)


# ------------------------------------------------------------ named refusals
@pytest.mark.parametrize("conjugate", list(CONJ2))
@pytest.mark.parametrize("B, reason", [
    (np.diag([-2.0, -0.5]), "distinct negative eigenvalues"),
    (-np.array([[1.0, 1.0], [0.0, 1.0]]), "one Jordan block at −1"),
    (-np.diag([1.0 + 1e-6, 1.0 / (1.0 + 1e-6)]), "negative, 1e-6 apart"),
])
def test_no_real_log_is_refused_with_the_reason(B, reason, conjugate):
    A2 = conj(CONJ2[conjugate], B)
    with pytest.raises(NoRealLogError, match="SL2: 1 of 1 matrices have no real logarithm"):
        SL2().log(A2)
    A3 = np.eye(3)
    A3[:2, :2] = B
    with pytest.raises(NoRealLogError, match=r"real eigenvalues ≤ 0 that are not one negative"):
        SL3().log(conj(CONJ3[conjugate], A3))


# ------------------------------------------------------- relative det tolerance
def test_sl2_element_from_its_own_chart_passes_its_own_check():
    g = SL2()
    A = g.from_coords([0.3, 6.0, 1e4])            # entries up to ~3.9e6
    # det A = ad − bc with ad ≈ bc ≈ 1e13: rounding alone moves it by ~1e-7 (> the old 1e-8)
    assert abs(np.linalg.det(A) - 1.0) > 1e-8
    g.check(A)                                    # ... but A is on the group to rounding
    np.testing.assert_allclose(scipy.linalg.expm(g.hat(g.log(A))), A, rtol=0,
                               atol=1e-10 * np.linalg.norm(A))


@pytest.mark.parametrize("g", [SL2(), SL3()], ids=["SL2", "SL3"])
def test_det_tolerance_is_relative_to_the_entries_not_loose(g):
    n = g.shape[0]
    off = np.eye(n) * (1.0 + 1e-6) ** (1.0 / n)   # det 1 + 1e-6, entries of order 1
    with pytest.raises(NotInGroupError, match=r"\|det − 1\| = 1e-06.*project\(x\) gives"):
        g.check(off)
    q = np.zeros(g.dim)
    q[n - 1], q[-1] = 2.5, 300.0                   # a stretch and a long shear: entries ~1e3
    big = g.from_coords(q)
    g.check(big)
    # Move big off the group by a relative distance eps in the most sensitive direction,
    # the gradient of det (the cofactor matrix det(A)·A⁻ᵀ, computed here by numpy's inv).
    grad = np.linalg.det(big) * np.linalg.inv(big).T
    for eps, refused in ((1e-6, True), (1e-10, False)):
        moved = big + eps * np.linalg.norm(big) * grad / np.linalg.norm(grad)
        if refused:
            with pytest.raises(NotInGroupError, match="det"):
                g.check(moved)
        else:
            g.check(moved)


# ---------------------------------------------------- membership: no silent wrong answer
from liegeo import SE2, SE3, SO2, Sim2, Sim3, nelder_mead  # noqa: E402

MEMBER_GROUPS = [SO2(), SO3(), SE2(), SE3(), SL2(), SL3(), Sim2(), Sim3()]


def non_member(g):
    """A matrix of the right shape and finite, but off the group: the linear block doubled
    (a similarity with one axis doubled, since a doubled block is a similarity)."""
    x = g.identity().copy()
    k = x.shape[0] - (1 if g.has_translation else 0)
    if g.name.startswith("Sim"):
        x[0, 0] *= 2.0
    else:
        x[:k, :k] *= 2.0
    return x


def defect(g):
    if g.name.startswith("Sim"):
        return r"‖\(M/s\)ᵀ\(M/s\) − I‖_F"
    return r"‖RᵀR − I‖_F" if g.name[:2] in ("SO", "SE") else r"\|det − 1\|"


def calls(g, bad):
    e, v = g.identity(), np.zeros(g.dim)
    return {
        "compose": lambda: g.compose(e, bad), "compose(b)": lambda: g.compose(bad, e),
        "inverse": lambda: g.inverse(bad), "log": lambda: g.log(bad),
        "exp_at": lambda: g.exp_at(bad, v), "log_at": lambda: g.log_at(e, bad),
        "log_at(base)": lambda: g.log_at(bad, e), "distance": lambda: g.distance(bad, e),
        "distance(b)": lambda: g.distance(e, bad), "geodesic": lambda: g.geodesic(e, bad, 0.5),
        "geodesic(a)": lambda: g.geodesic(bad, e, [0.0, -1.0]),
        "mean": lambda: g.mean(np.stack([e, bad])), "to_coords": lambda: g.to_coords(bad)}


@pytest.mark.parametrize("g", MEMBER_GROUPS, ids=lambda g: g.name)
def test_public_methods_refuse_a_non_member_naming_the_defect(g):
    bad = non_member(g)
    for name, call in calls(g, bad).items():
        with pytest.raises(NotInGroupError,
                           match=rf"{g.name}: not a group element: {defect(g)} = .*project"):
            call()
        assert name


def test_the_issue_examples():
    with pytest.raises(NotInGroupError, match=r"‖RᵀR − I‖_F = 5\.2"):   # √27
        SO3().distance(2 * np.eye(3), np.eye(3))
    with pytest.raises(NotInGroupError, match="SO3"):
        SO3().inverse(2 * np.eye(3))
    R = SO3().exp([0.3, 0.2, 0.1])
    with pytest.raises(NotInGroupError, match=r"SO3\(\)\.project\(x\) gives the nearest"):
        SO3().log(R + 1e-6)
    np.testing.assert_allclose(SO3().log(SO3().project(R + 1e-6)), [0.3, 0.2, 0.1], atol=1e-5)


@pytest.mark.parametrize("g", MEMBER_GROUPS, ids=lambda g: g.name)
def test_unchecked_is_the_same_group_without_the_checks(g):
    u = g.unchecked
    assert u == g and hash(u) == hash(g) and u.unchecked is u and g.unchecked is u
    assert (u.name, u.dim, u.shape, u.charts) == (g.name, g.dim, g.shape, g.charts)
    rng = np.random.default_rng(1)
    a, b = g.random(rng, scale=0.4), g.random(rng, scale=0.4)
    xs = g.random(rng, scale=0.4, size=5)
    v = 0.1 * rng.standard_normal(g.dim)
    for name in ("compose", "log_at", "distance"):
        np.testing.assert_array_equal(getattr(u, name)(a, b), getattr(g, name)(a, b))
    np.testing.assert_array_equal(u.inverse(a), g.inverse(a))
    np.testing.assert_array_equal(u.exp_at(a, v), g.exp_at(a, v))
    np.testing.assert_array_equal(u.log(a), g.log(a))
    np.testing.assert_array_equal(u.geodesic(a, b, [0.5, -1.0]), g.geodesic(a, b, [0.5, -1.0]))
    np.testing.assert_array_equal(u.mean(xs), g.mean(xs))
    np.testing.assert_array_equal(u.project(2 * a), g.project(2 * a))
    np.testing.assert_array_equal(u.norm(v), g.norm(v))
    # it really skips them (documented: trusted elements only) — but check still checks
    u.compose(a, non_member(g))
    with pytest.raises(NotInGroupError):
        u.check(non_member(g))


@pytest.mark.parametrize("g", [SE3(), SL3()], ids=["SE3", "SL3"])
def test_unchecked_is_a_drop_in_for_the_optimiser(g):
    target = g.random(np.random.default_rng(2), scale=0.3)

    def f(x):
        return float(np.sum((x - target) ** 2))

    runs = [nelder_mead(f, g.identity(), space, steps=0.2, maxiter=60)
            for space in (g, g.unchecked)]
    np.testing.assert_array_equal(runs[0].x, runs[1].x)
    assert runs[0].nit == runs[1].nit and runs[0].nfev == runs[1].nfev


@pytest.mark.parametrize("g", [SE3(), SL3(), Sim3()], ids=["SE3", "SL3", "Sim3"])
def test_the_optimiser_checks_its_inputs_once_and_returns_the_users_group(g, tmp_path):
    # the inner loop runs on g.unchecked; x0, the start simplex and the steps are still
    # refused with the checked group's errors, and the result names the user's group.
    def f(x):
        return float(np.sum((x - g.identity()) ** 2))

    with pytest.raises(NotInGroupError, match=rf"{g.name}: not a group element"):
        nelder_mead(f, non_member(g), g)
    simplex = np.concatenate([g.identity()[None], g.random(0, scale=0.2, size=g.dim)])
    simplex[2] = non_member(g)
    with pytest.raises(NotInGroupError, match=rf"{g.name}: not a group element"):
        nelder_mead(f, g.identity(), g, initial_simplex=simplex)
    with pytest.raises(ValueError, match="steps must be finite and non-zero"):
        nelder_mead(f, g.identity(), g, steps=np.r_[np.zeros(1), np.ones(g.dim - 1)])
    res = nelder_mead(f, g.random(1, scale=0.1), g, maxiter=5)
    assert res.group is g and not res.group._trusted
    res.save(tmp_path / "run.npz")
    loaded = type(res).load(tmp_path / "run.npz")
    assert repr(loaded.group) == repr(g) and loaded.group == g and not loaded.group._trusted


@pytest.mark.parametrize("scale", [0.05, 0.5, 1.5])
def test_sl3_log_of_random_elements_is_backward_exact_or_refused_only_without_a_real_log(scale):
    # exp of random sl(3) coordinates (any scale), and products of two such: the batch path.
    g = SL3()
    rng = np.random.default_rng(int(100 * scale))
    A = np.concatenate([g.random(rng, scale=scale, size=40),
                        g.random(rng, scale=scale, size=40) @ g.random(rng, scale=scale, size=40)])
    v, ok = g.try_log(A)
    assert ok.sum() >= len(A) // 2            # mostly logs (scale 1.5: 57 of 80 here)
    for a, w, good in zip(A, v, ok, strict=True):
        if good:
            err = np.linalg.norm(scipy.linalg.expm(g.hat(w)) - a) / np.linalg.norm(a)
            assert err <= BACKWARD
        else:   # refused: then a has a real eigenvalue ≤ 0 (scipy's eigenvalues say so)
            lam = np.linalg.eigvals(a)
            assert np.any((np.abs(lam.imag) < 1e-6 * np.abs(lam)) & (lam.real < 0))


@pytest.mark.parametrize("g", MEMBER_GROUPS + [SE2(), SO2()], ids=lambda g: g.name)
def test_fast_membership_test_agrees_with_the_full_check(g):
    # check(array) takes the 1-µs pure-Python path; check(list) the vectorised numpy one.
    # Perturbations straddle the tolerance 1e-8 so that both verdicts occur.
    rng = np.random.default_rng(7)
    verdicts = set()
    for size in (3e-9, 1e-8, 3e-8, 1e-7):
        for _ in range(25):
            x = g.random(rng, scale=0.8)
            x = x + size * rng.standard_normal(x.shape)
            results = []
            for arg in (x, x.tolist()):
                try:
                    g.check(arg)
                    results.append(True)
                except NotInGroupError:
                    results.append(False)
            assert results[0] == results[1], (size, x)
            verdicts.add(results[0])
    assert verdicts == {True, False}
    batch = g.random(rng, scale=0.5, size=5)
    batch[3] += 1e-6 * rng.standard_normal(g.shape)
    with pytest.raises(NotInGroupError, match=r"element \(3,\) of the batch|det|last row"):
        g.check(batch)


# --------------------------------------------- reproducers of a numerics audit
#: exp of a random sl(3) element whose first square root missed its residual test by a hair
#: (eigenvalues 0.32, 1.64, 1.89, all positive): SL3.log refused it as having no real log.
#: scipy.linalg.logm's backward error on it is 2.8e-11.
AUDIT_SL3 = np.array([[-475.29024448585676, 245.48748667274396, -855.8752374874812],
                      [-79.02941269634555, 42.2913559678185, -141.82850284925584],
                      [242.52078716803905, -124.84805769156547, 436.8518075389117]])


#: scipy's logm warns that its answer "may be inaccurate" on these ill-conditioned matrices,
#: which is why they are here: the reference is used knowing that, the warning is no news.
SCIPY_LOGM_WARNS = pytest.mark.filterwarnings("ignore:logm result may be inaccurate")


@SCIPY_LOGM_WARNS
def test_sl3_log_of_a_strongly_non_normal_matrix_with_positive_eigenvalues():
    g = SL3()
    v = g.log(AUDIT_SL3)                        # raised NoRealLogError before
    ref = scipy.linalg.logm(AUDIT_SL3)
    assert np.abs(ref.imag).max() == 0.0
    # the principal log is unique here: scipy's and ours agree to rounding of entries ~50
    # (measured 2.4e-16 of the largest entry; its condition number allows 1e-12)
    np.testing.assert_allclose(g.hat(v), ref.real, rtol=0, atol=1e-12 * np.abs(ref).max())
    # exp is so ill-conditioned at log A (entries ~1e3) that scipy's own answer has a
    # round trip of 2.8e-11 (its coordinates 3.9e-11): BACKWARD cannot be asked of every
    # log here, only what double precision gives scipy, within a factor 10
    def trip(w):
        return np.linalg.norm(scipy.linalg.expm(g.hat(w)) - AUDIT_SL3) / np.linalg.norm(AUDIT_SL3)
    assert trip(v) <= 10 * trip(g.vee(ref.real))
    assert g.try_log(AUDIT_SL3)[1]


#: What log's coordinates may lose on a round trip where exp is ill-conditioned at log A:
#: liegeo.groups.special_linear.LOG_COORDS_TOL; refused beyond. A refusal is confirmed
#: when scipy's own principal log, in coordinates, misses A by more than a tenth of it
#: (the two logs differ by rounding, which the same conditioning amplifies).
COORDS_TOL = 1e-6


def round_trip(g, w, a):
    return np.linalg.norm(scipy.linalg.expm(g.hat(w)) - a) / np.linalg.norm(a)


def scipy_coords(g, a):
    """Coordinates of scipy's principal log of ``a`` (its traceless part: scipy's trace
    error on these ill-conditioned matrices reaches 4e-6)."""
    ref = scipy.linalg.logm(a).real
    return g.vee(ref - np.trace(ref) / g.n * np.eye(g.n))


@SCIPY_LOGM_WARNS
@pytest.mark.parametrize("sigma, refused_before", [(2.0, 7), (3.0, 196)])
def test_exp_of_random_coordinates_gets_its_log(sigma, refused_before):
    """exp(v) always has a real logarithm (v itself). Of 4000 draws v ~ N(0, σ²) per
    coordinate, try_log used to refuse `refused_before` (seed 0) as having none. Now: no
    refusal for want of a log, except where the computed eigenvalues are not positive
    (e⁻²¹ next to e¹⁸ in one matrix is not resolved in double precision); the returned
    coordinates meet 1e-10 where ‖log A‖_F ≤ 4 and COORDS_TOL beyond; the few refused
    for precision are confirmed by scipy's logm."""
    from liegeo import LogPrecisionError

    g = SL3()
    A = g.exp(np.random.default_rng(0).normal(0.0, sigma, size=(4000, 8)))
    v, ok = g.try_log(A)
    assert (~ok).sum() <= 0.01 * len(A) and (~ok).sum() < refused_before
    for a, w in zip(A[ok], v[ok], strict=True):
        limit = BACKWARD if np.linalg.norm(g.hat(w)) <= 4.0 else COORDS_TOL
        assert round_trip(g, w, a) <= limit
    for a in A[~ok]:
        try:
            g.log(a)
        except LogPrecisionError:
            assert round_trip(g, scipy_coords(g, a), a) > 0.1 * COORDS_TOL
        except NoRealLogError:
            lam = np.linalg.eigvals(a)
            assert np.any((lam.imag == 0) & (lam.real <= 0))


def test_sl2_log_refuses_coordinates_that_cannot_carry_it():
    """A = [[c, 1], [−1e-12, c]], c = −√(1 − 1e-12): a conjugate of a rotation by π − 1e-6
    stretched 1e6 : 1. Its log (entries 3.1e6 and −3.1e-6) is right at the matrix level,
    but its coordinates θ ≈ −b ≈ 1.57e6 must cancel to −3.1e-6: exp(log A) had −111.5
    where A has 1.0. log must refuse, naming why; try_log mark it."""
    from liegeo import LogPrecisionError
    from liegeo.groups._kernels_special_linear import _log_sl2

    c = -np.sqrt(1.0 - 1e-12)
    A = np.array([[c, 1.0], [-1e-12, c]])
    X, ok = _log_sl2(A)                          # the matrix-level log: right
    assert ok and np.linalg.norm(scipy.linalg.expm(X) - A) / np.linalg.norm(A) <= 1e-9
    with pytest.raises(LogPrecisionError, match="coordinates cannot carry it"):
        SL2().log(A)
    v, good = SL2().try_log(A)
    assert not good and np.all(np.isnan(v))


@SCIPY_LOGM_WARNS
@pytest.mark.parametrize("g, stretch", [(SL2(), d) for d in range(9)]
                         + [(SL3(), d) for d in range(9)], ids=lambda x: str(x))
def test_log_near_pi_of_stretched_conjugates_is_accurate_or_refused(g, stretch):
    """Rotations by π − 10⁻ᵏ (k = 1 … 9) conjugated by diag(eˢ, e⁻ˢ[, 1]) and a shear.
    MATH.md claimed 1e-10 for such conjugates; it holds up to stretch e² (measured worst
    2.1e-11 on SL(2), 1.3e-12 on SL(3)), not beyond: the coordinates' round trip grows
    with exp's condition number (SL(2): 9e-9 at e³, 1.5e-3 at e⁵, 1.5e5 at e⁸). Beyond
    COORDS_TOL log refuses, and scipy's logm confirms each refusal."""
    from liegeo import LogPrecisionError

    n = g.n
    S = np.diag([np.exp(stretch), np.exp(-stretch), 1.0][:n])
    S[0, 1] = 0.5 * np.exp(stretch)
    refused = 0
    for k in KS:
        R = rot2(np.pi - 10.0 ** -k) if n == 2 else Rotation.from_rotvec(
            (np.pi - 10.0 ** -k) * AXES[1]).as_matrix()
        A = conj(S, R)
        try:
            err, _ = backward(g, A)
        except LogPrecisionError:
            refused += 1
            assert round_trip(g, scipy_coords(g, A), A) > 0.1 * COORDS_TOL
            continue
        assert err <= (BACKWARD if stretch <= 2 else COORDS_TOL), f"{err:.2e}"
    if stretch <= 2:
        assert refused == 0
    if stretch >= 6:                     # SL(2) 0.34, SL(3) 4e-8 .. 6e-7 at e⁶: see above
        assert refused >= (len(KS) if n == 2 else 0)


@pytest.mark.parametrize("size", [1e-30, 1e-20, 1e-17, 1e-12, 1e-5])
def test_sl3_exp_keeps_a_tiny_shear(size):
    """A shear of 1e-20 gave exactly I (the series stopped at degree 0 below 1e-17); SL(2)
    and scipy's expm keep it. The off-diagonal entries must keep their relative accuracy."""
    for g in (SL3(), SL2()):
        v = np.zeros(g.dim)
        v[-1] = size                                # a symmetric shear
        E, ref = g.exp(v), scipy.linalg.expm(g.hat(v))
        off = ~np.eye(g.n, dtype=bool)
        np.testing.assert_allclose(E[off], ref[off], rtol=1e-14, atol=0)
        assert np.count_nonzero(E[off]) == 2
        # the optimiser's trial points a · exp(t X) go through the same series
        pts = g.geodesic(g.identity(), E, np.array([0.5, 1.0]))
        np.testing.assert_allclose(pts[1][off], ref[off], rtol=1e-12, atol=0)
