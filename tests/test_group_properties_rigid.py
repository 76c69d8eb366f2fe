"""Property tests (hypothesis) of SO(2), SO(3), SE(2), SE(3): the laws MATH.md §1 states.

Elements are drawn as ``exp_at(I, v)`` from coordinates v with rotation
components in [−2, 2] (SO(3): any rotation, angles up to 2√3 > π; SO(2):
[−4, 4]) and translations
in [−10, 10]. Tolerances: every quantity below is built from a handful of
3×3 products, exp and log, each accurate to a few 1e-16 per entry, so
rotation-part checks use 1e-13 and translation parts (|p| up to ~40 after a
few compositions) use 1e-12 — roughly 100× the largest errors seen.
"""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from liegeo import SE2, SE3, SO2, SO3

GROUPS = [SO2(), SO3(), SE2(length_scale=3.0), SE3(length_scale=3.0)]
IDS = [repr(g) for g in GROUPS]
ROT_TOL = 1e-13
TOL = 1e-12
#: Keep relative rotations this far below π where the log must be the
#: inverse of exp (at π it is two-valued; rounding could pick either).
MARGIN = 1e-3


def rot_dim(g):
    return g.rot.dim if hasattr(g, "rot") else g.dim


def coords(g, inside=False):
    """Coordinates v (rotation first); ``inside``: rotation angle < π − MARGIN."""
    k = rot_dim(g)
    bounds = [4.0 if k == 1 else 2.0] * k + [10.0] * (g.dim - k)

    def clip(v):
        if inside:
            size = np.linalg.norm(v[:k])
            if size > np.pi - MARGIN:
                v = v.copy()
                v[:k] *= (np.pi - MARGIN) / size
        return v
    return hnp.arrays(float, g.dim, elements=st.floats(-1.0, 1.0)).map(
        lambda u: clip(u * np.array(bounds)))


def element(g):
    return coords(g).map(lambda v: g.exp_at(g.identity(), v))


def cluster(g, size=5):
    """A centre and ``size`` points within 1 rad / 5 length units of it (unique means)."""
    k = rot_dim(g)
    spread = np.array([0.5] * k + [5.0] * (g.dim - k))
    offsets = hnp.arrays(float, (size, g.dim), elements=st.floats(-1.0, 1.0))
    return st.tuples(element(g), offsets).map(
        lambda c: c[0] @ g.exp_at(g.identity(), c[1] * spread))


def assert_close(g, a, b):
    """Elements or coordinates agree: rotation part to ROT_TOL, everything to TOL."""
    np.testing.assert_allclose(a, b, rtol=0, atol=TOL)
    if a.shape[-2:] == g.shape:
        n = g.shape[0] - 1 if hasattr(g, "rot") else g.shape[0]
        np.testing.assert_allclose(a[..., :n, :n], b[..., :n, :n], rtol=0, atol=ROT_TOL)


def groups(test):
    return pytest.mark.parametrize("g", GROUPS, ids=IDS)(test)


# ------------------------------------------------------------ exp and log
@groups
@given(data=st.data())
def test_log_inverts_exp_inside_the_injectivity_domain(g, data):
    v = data.draw(coords(g, inside=True))
    assert_close(g, g.log(g.exp(v)), v)
    a = data.draw(element(g))
    assert_close(g, g.log_at(a, g.exp_at(a, v)), v)


@groups
@given(data=st.data())
def test_exp_inverts_log_everywhere(g, data):
    a, b = data.draw(element(g)), data.draw(element(g))
    assert_close(g, g.exp(g.log(b)), b)
    assert_close(g, g.exp_at(a, g.log_at(a, b)), b)


# --------------------------------------------------------------- distance
@groups
@given(data=st.data())
def test_distance_axioms(g, data):
    a, b, c = (data.draw(element(g)) for _ in range(3))
    assert g.distance(a, a) <= ROT_TOL
    assert g.distance(a, b) >= 0.0
    assert g.distance(a, b) == pytest.approx(g.distance(b, a), abs=TOL)
    assert g.distance(a, c) <= g.distance(a, b) + g.distance(b, c) + TOL


@groups
@given(data=st.data())
def test_distance_is_left_invariant(g, data):
    a, b, h = (data.draw(element(g)) for _ in range(3))
    assert g.distance(g.compose(h, a), g.compose(h, b)) == pytest.approx(g.distance(a, b),
                                                                          abs=TOL)


@pytest.mark.parametrize("g", GROUPS[:2], ids=IDS[:2])
@given(data=st.data())
def test_rotation_distance_is_also_right_invariant(g, data):
    a, b, h = (data.draw(element(g)) for _ in range(3))
    assert g.distance(g.compose(a, h), g.compose(b, h)) == pytest.approx(g.distance(a, b),
                                                                          abs=ROT_TOL)


# --------------------------------------------------------------- geodesic
@groups
@given(data=st.data(), s=st.floats(0.0, 1.0), t=st.floats(0.0, 1.0))
def test_geodesic_end_points_and_constant_speed(g, data, s, t):
    a, b = data.draw(element(g)), data.draw(element(g))
    ends = g.geodesic(a, b, [0.0, 1.0])
    assert_close(g, ends[0], a)
    assert_close(g, ends[1], b)
    gs, gt = g.geodesic(a, b, s), g.geodesic(a, b, t)
    assert g.distance(gs, gt) == pytest.approx(abs(t - s) * g.distance(a, b), abs=TOL)


# ------------------------------------------------------------------ means
@groups
@given(data=st.data(), k=st.integers(1, 6), kind=st.sampled_from(["extrinsic", "intrinsic"]))
def test_mean_of_identical_elements_is_that_element(g, data, k, kind):
    x = data.draw(element(g))
    assert_close(g, g.mean(np.stack([x] * k), kind=kind), x)


@groups
@given(data=st.data(), kind=st.sampled_from(["extrinsic", "intrinsic"]))
def test_mean_is_equivariant_under_left_translation(g, data, kind):
    xs, h = data.draw(cluster(g)), data.draw(element(g))
    w = data.draw(hnp.arrays(float, len(xs), elements=st.floats(0.1, 1.0)))
    assert_close(g, g.mean(g.compose(h, xs), w, kind=kind), g.compose(h, g.mean(xs, w, kind=kind)))


@pytest.mark.parametrize("g", GROUPS[:2], ids=IDS[:2])
@given(data=st.data(), kind=st.sampled_from(["extrinsic", "intrinsic"]))
def test_rotation_mean_is_equivariant_under_right_translation(g, data, kind):
    xs, h = data.draw(cluster(g)), data.draw(element(g))
    assert_close(g, g.mean(g.compose(xs, h), kind=kind), g.compose(g.mean(xs, kind=kind), h))


# ------------------------------------------------------------- projection
@groups
@given(data=st.data())
def test_projection_is_idempotent_and_fixes_the_group(g, data):
    m = data.draw(hnp.arrays(float, g.shape, elements=st.floats(-5.0, 5.0)))
    p = g.project(m)
    g.check(p, tol=1e-13)
    assert_close(g, g.project(p), p)
    x = data.draw(element(g))
    assert_close(g, g.project(x), x)


# ----------------------------------------------------- compose / inverse
@groups
@given(data=st.data())
def test_compose_and_inverse_laws(g, data):
    a, b, c = (data.draw(element(g)) for _ in range(3))
    e = g.identity()
    assert_close(g, g.compose(g.compose(a, b), c), g.compose(a, g.compose(b, c)))
    assert_close(g, g.compose(a, e), a)
    assert_close(g, g.compose(e, a), a)
    assert_close(g, g.compose(a, g.inverse(a)), e)
    assert_close(g, g.compose(g.inverse(a), a), e)
    assert_close(g, g.inverse(g.compose(a, b)), g.compose(g.inverse(b), g.inverse(a)))
    g.check(g.compose(a, b))


@groups
@given(data=st.data())
def test_batched_calls_equal_elementwise_calls(g, data):
    a = data.draw(element(g))
    xs = np.stack([data.draw(element(g)) for _ in range(3)])
    vs = g.log_at(a, xs)
    assert vs.shape == (3, g.dim)
    for x, v, d in zip(xs, vs, g.distance(a, xs), strict=True):
        np.testing.assert_array_equal(v, g.log_at(a, x))
        # (v·v) @ metric: BLAS gemv (batch) and dot (single) may round the
        # last bit differently.
        assert d == pytest.approx(g.distance(a, x), rel=2 * np.finfo(float).eps)
    np.testing.assert_array_equal(g.exp_at(a, vs), [g.exp_at(a, v) for v in vs])
