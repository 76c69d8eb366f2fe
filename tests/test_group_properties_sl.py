"""hypothesis property tests for SL(2) and SL(3) inside the injectivity domain."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from liegeo import SL2, SL3

GROUPS = {"SL2": SL2(), "SL3": SL3()}


def coords(dim, bound):
    return st.lists(st.floats(-bound, bound), min_size=dim, max_size=dim).map(np.array)


# |coordinates| ≤ 0.8: for SL3 the rotation part has |w| ≤ 1.4 < π, which bounds
# the imaginary parts of the eigenvalues of X (Bendixson), so the principal log
# inverts exp; for SL2 √(θ² − a² − b²) ≤ 0.8 < π likewise.
def element(name):
    g = GROUPS[name]
    return coords(g.dim, 0.8).map(g.exp)


@pytest.mark.parametrize("name", GROUPS)
def test_log_exp_round_trip(name):
    g = GROUPS[name]

    @given(coords(g.dim, 0.8))
    def check(v):
        # entries of exp(v) ≤ e^2.3: a few dozen ulps through the square roots.
        np.testing.assert_allclose(g.log(g.exp(v)), v, rtol=0, atol=1e-13)

    check()


@pytest.mark.parametrize("name", GROUPS)
def test_exp_log_round_trip_on_iwasawa_points(name):
    g = GROUPS[name]

    @given(coords(g.dim, 1.0))
    def check(q):
        A = g.from_coords(q)
        # relative to the entries, which reach e^2 for these coordinates
        np.testing.assert_allclose(g.exp(g.log(A)), A, rtol=0, atol=2e-14 * np.abs(A).max())
        np.testing.assert_allclose(g.to_coords(A), q, rtol=0, atol=1e-13)

    check()


@pytest.mark.parametrize("name", GROUPS)
def test_distance_symmetric_and_left_invariant(name):
    g = GROUPS[name]

    @given(element(name), element(name), coords(g.dim, 0.5).map(g.exp))
    def check(a, b, h):
        d = g.distance(a, b)
        assert g.distance(b, a) == pytest.approx(d, abs=1e-12)   # log(b⁻¹a) = −log(a⁻¹b)
        assert g.distance(h @ a, h @ b) == pytest.approx(d, abs=1e-12)
        assert g.distance(a, a) < 1e-14

    check()


@pytest.mark.parametrize("name", GROUPS)
def test_subgroup_geodesic_end_points_and_constant_speed(name):
    g = GROUPS[name]

    @given(element(name), element(name))
    def check(a, b):
        t = np.linspace(0.0, 1.0, 5)
        P = g.geodesic(a, b, t)
        np.testing.assert_allclose(P[0], a, atol=1e-14)
        np.testing.assert_allclose(P[-1], b, atol=1e-12 * max(1.0, np.abs(b).max()))
        steps = g.distance(P[:-1], P[1:])                       # left-invariant pieces
        np.testing.assert_allclose(steps, 0.25 * g.distance(a, b), rtol=0, atol=1e-12)

    check()


@pytest.mark.parametrize("name", GROUPS)
def test_mean_of_identical_elements_and_projection_idempotent(name):
    g = GROUPS[name]

    @given(element(name), st.integers(1, 5),
           st.lists(st.floats(-0.3, 0.3), min_size=g.n**2, max_size=g.n**2))
    def check(a, k, noise):
        tol = 1e-13 * np.abs(a).max()                            # SVD rounding
        np.testing.assert_allclose(g.mean(np.stack([a] * k)), a, rtol=0, atol=tol)
        np.testing.assert_allclose(g.project(a), a, rtol=0, atol=tol)
        M = a + np.reshape(noise, (g.n, g.n))
        P = g.project(M)
        np.testing.assert_allclose(g.project(P), P, rtol=0, atol=1e-12 * np.abs(P).max())

    check()


@pytest.mark.parametrize("name", GROUPS)
def test_compose_inverse_laws(name):
    g = GROUPS[name]

    @given(element(name), element(name), element(name))
    def check(a, b, c):
        tol = 1e-12 * max(np.abs(a).max(), np.abs(b).max(), np.abs(c).max()) ** 3
        np.testing.assert_allclose(g.compose(g.compose(a, b), c), g.compose(a, g.compose(b, c)),
                                   atol=tol)
        np.testing.assert_allclose(g.compose(a, g.inverse(a)), g.identity(), atol=tol)
        np.testing.assert_allclose(g.inverse(g.compose(a, b)),
                                   g.compose(g.inverse(b), g.inverse(a)), atol=tol)
        np.testing.assert_allclose(g.compose(g.identity(), a), a, atol=0)

    check()


@pytest.mark.parametrize("name", GROUPS)
def test_mean_equivariant_under_rotations(name):
    """mean(Q xs R) = Q mean(xs) R for rotations Q, R: the Frobenius distance is
    invariant under them. Not under a general g ∈ SL(n), which distorts it (below)."""
    g = GROUPS[name]

    @given(st.lists(element(name), min_size=2, max_size=5), st.integers(0, 2**32 - 1))
    def check(xs, seed):
        xs = np.stack(xs)
        if g.n == 2:
            th = np.random.default_rng(seed).uniform(-np.pi, np.pi, 2)
            Q, R = (np.array([[np.cos(x), -np.sin(x)], [np.sin(x), np.cos(x)]]) for x in th)
        else:
            Q, R = Rotation.random(2, random_state=seed).as_matrix()
        m = g.mean(xs)
        tol = 1e-12 * np.abs(xs).max()
        np.testing.assert_allclose(g.mean(Q @ xs @ R), Q @ m @ R, rtol=0, atol=tol)

    check()


def test_mean_not_equivariant_under_a_shear():
    g = SL2()
    xs = g.exp(np.array([[0.5, 0.2, 0.0], [-0.4, 0.0, 0.3], [0.0, -0.3, -0.2]]))
    h = g.exp([0.0, 0.8, 0.6])
    gap = np.abs(g.mean(h @ xs) - h @ g.mean(xs)).max()
    assert gap > 1e-3                                            # clearly, not rounding
