"""The laws every group promises, one suite over one list of all groups (as manif's
``TestCommon`` or Sophus' ``Tests<LieGroup>``).

Each law is compared, where one exists, with a reference that does not use liegeo:
``np.matmul``/``np.linalg.inv`` for the algebra, scipy's ``expm``/``logm`` for exp and
log, scipy's ``Rotation`` for angles and Euler charts, the stated distance formulas.
What a group's metric does *not* promise (e.g. right invariance of SE(n)) is stated
per group in :data:`SPECS` and tested to fail where it should.

Elements are drawn as ``exp_at(I, v)`` with coordinates in the box ``±bounds``
(rotation parts ±2 rad, SO(2) ±4, log-scales ±1, translations ±10 length units,
SL(n) coordinates ±0.8). Tolerances: every quantity is a handful of products,
exps and logs of matrices with entries ≤ ~40, each accurate to a few 1e-16
relative, so 1e-13 relative to max(1, entries) (``TOL``) is ~100× the largest
error seen; scipy's ``expm``/``logm`` are themselves only accurate to ~3e-13 on
these matrices, so comparisons with them use ``REF_TOL``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.linalg import expm, logm
from scipy.spatial.transform import Rotation

from liegeo import NotInGroupError
from liegeo.groups import SE2, SE3, SL2, SL3, SO2, SO3, LieGroup, Rn, Sim2, Sim3

TOL = 1e-13
REF_TOL = 1e-11
#: Keep rotations this far below π where log must invert exp (at π it is two-valued).
MARGIN = 1e-3
#: Examples per law and group: 10 groups × ~25 laws stay within ~60 s.
LAWS = settings(max_examples=20)


@dataclass(frozen=True)
class Spec:
    """A group and what its laws promise.

    ``family``: the stated distance formula; ``rot``: rotation coordinates at the
    front of ``v``; ``bounds``: coordinate box of random elements; ``left_inv`` /
    ``right_inv``: the subgroup under which the distance is invariant (``"all"``,
    ``"rigid"``, ``"rotation"``, ``"rotation+scale"`` or ``None``); ``left_eq`` /
    ``right_eq``: likewise for the equivariance of the mean; ``kinds``: mean kinds;
    ``metric``: the distance obeys the triangle inequality; ``chart_box``: a box of
    the chart's domain.
    """

    g: LieGroup
    family: str
    rot: int
    bounds: tuple[float, ...]
    left_inv: str | None
    right_inv: str | None
    left_eq: str | None
    right_eq: str | None
    kinds: tuple[str, ...]
    metric: bool
    chart_box: tuple[float, ...]

    def __repr__(self) -> str:
        return repr(self.g)


def _spec(g, family, bounds, chart_box, *, left_inv="all", right_inv=None, left_eq="all",
          right_eq=None, kinds=("extrinsic", "intrinsic"), metric=True):
    rot = {"SO": g.dim, "SE": g.dim - getattr(g, "n", 0), "Sim": g.dim - 1 - getattr(g, "n", 0)}
    return Spec(g, family, rot.get(family, 0), tuple(bounds), left_inv, right_inv, left_eq,
                right_eq, kinds, metric, tuple(chart_box))


EULER = (3.0, 1.5, 3.0)            # ψ, φ ∈ (−π, π], θ ∈ [−π/2, π/2]: inside the chart
SPECS = [
    _spec(SO2(), "SO", [4.0], [3.0], right_inv="all", right_eq="all"),
    _spec(SO3(), "SO", [2.0] * 3, EULER, right_inv="all", right_eq="all"),
    _spec(SE2(), "SE", [4.0, 10, 10], [3.0, 10, 10], right_inv="rotation",
          right_eq="rotation"),
    _spec(SE3(), "SE", [2.0] * 3 + [10] * 3, EULER + (10, 10, 10), right_inv="rotation",
          right_eq="rotation"),
    _spec(SE3(length_scale=3.0), "SE", [2.0] * 3 + [10] * 3, EULER + (10, 10, 10),
          right_inv="rotation", right_eq="rotation"),
    # SL(n): ‖log(a⁻¹b)‖ is left-invariant and invariant under right rotations (Frobenius
    # norm under orthogonal conjugation), not a true metric; its extrinsic mean is
    # equivariant under rotations only (the SL docstring).
    _spec(SL2(), "SL", [0.8] * 3, [1.0] * 3, right_inv="rotation", left_eq="rotation",
          right_eq="rotation", kinds=("extrinsic",), metric=False),
    _spec(SL3(), "SL", [0.8] * 8, [1.0] * 8, right_inv="rotation", left_eq="rotation",
          right_eq="rotation", kinds=("extrinsic",), metric=False),
    _spec(Rn(3), "Rn", [10.0] * 3, [10.0] * 3, right_inv="all", right_eq="all"),
    _spec(Sim2(), "Sim", [4.0, 1, 10, 10], [3.0, 1, 10, 10], left_inv="rigid",
          right_inv="rotation+scale", right_eq="rotation+scale"),
    _spec(Sim3(length_scale=3.0), "Sim", [2.0] * 3 + [1] + [10] * 3,
          EULER + (1, 10, 10, 10), left_inv="rigid", right_inv="rotation+scale",
          right_eq="rotation+scale"),
]


def laws(test=None, *, where=None, examples=None):
    """Parametrise ``test`` over the specs (those satisfying ``where``) with LAWS settings."""
    def wrap(t):
        chosen = [s for s in SPECS if where is None or where(s)]
        config = LAWS if examples is None else settings(LAWS, max_examples=examples)
        if not hasattr(t, "hypothesis"):                  # a plain test: no settings
            config = lambda f: f                          # noqa: E731
        return pytest.mark.parametrize("spec", chosen, ids=[repr(s) for s in chosen])(config(t))
    return wrap(test) if test is not None else wrap


# ------------------------------------------------------------ strategies
def coords(spec, scale=1.0, inside=False):
    """Coordinates in ``±scale·bounds``; ``inside``: rotation angle below π − MARGIN."""
    bounds = scale * np.array(spec.bounds)
    k = spec.rot

    def clip(v):
        size = np.linalg.norm(v[:k]) if k else 0.0
        if inside and size > math.pi - MARGIN:
            v = v.copy()
            v[:k] *= (math.pi - MARGIN) / size
        return v
    return st.lists(st.floats(-1.0, 1.0), min_size=spec.g.dim, max_size=spec.g.dim).map(
        lambda u: clip(np.array(u) * bounds))


def element(spec, scale=1.0):
    return coords(spec, scale).map(lambda v: spec.g.exp_at(spec.g.identity(), v))


def subgroup(spec, which):
    """Elements of the subgroup ``which`` (see :class:`Spec`), built without liegeo."""
    g = spec.g
    if which == "all":
        return element(spec)
    n = g.shape[0] - (spec.family in ("SE", "Sim"))
    angles = st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3)

    def build(args):
        w, sigma, t = args
        R = Rotation.from_rotvec(w if n == 3 else [0.0, 0.0, w[0]]).as_matrix()[:n, :n]
        if spec.family == "SL":
            return R
        X = np.eye(n + 1)
        X[:n, :n] = R * (math.exp(sigma) if which == "rotation+scale" else 1.0)
        if which == "rigid":
            X[:n, n] = t[:n]
        return X
    return st.tuples(angles, st.floats(-1.0, 1.0),
                     st.lists(st.floats(-10.0, 10.0), min_size=3, max_size=3)).map(build)


def assert_close(a, b, tol=TOL):
    a, b = np.asarray(a), np.asarray(b)
    np.testing.assert_allclose(a, b, rtol=0, atol=tol * max(1.0, float(np.abs(b).max())))


def is_matrix_group(spec):
    return spec.family != "Rn"


# ----------------------------------------------------- independent references
def rotation_angle(R):
    """Angle (rad) of a 2×2 or 3×3 rotation by scipy (quaternion route, accurate near 0, π)."""
    if len(R) == 2:
        R3 = np.eye(3)
        R3[:2, :2] = R
        R = R3
    return float(Rotation.from_matrix(R).magnitude())


def split(spec, x):
    """(scale, rotation, translation) of an SO/SE/Sim element, by numpy alone."""
    n = x.shape[0] - (spec.family != "SO")
    M = x[:n, :n]
    s = abs(np.linalg.det(M)) ** (1.0 / n)
    t = x[:n, n] if spec.family != "SO" else np.zeros(n)
    return s, M / s, t


def reference_distance(spec, a, b):
    """The distance each group states, from numpy, scipy logm and scipy Rotation."""
    g = spec.g
    if spec.family == "Rn":
        return float(np.linalg.norm(b - a))
    if spec.family == "SL":
        L = logm(np.linalg.solve(a, b))
        assume(np.abs(L.imag).max() < 1e-12)          # a real principal log exists
        return float(np.linalg.norm(L.real))
    (sa, Ra, ta), (sb, Rb, tb) = split(spec, a), split(spec, b)
    L = getattr(g, "length_scale", 1.0)
    d2 = 2.0 * rotation_angle(Ra.T @ Rb) ** 2 + np.sum((tb - ta) ** 2) / L ** 2
    if spec.family == "Sim":
        d2 += len(tb) * math.log(sb / sa) ** 2
    return math.sqrt(d2)


# ------------------------------------------------------------- group axioms
@laws
@given(data=st.data())
def test_compose_and_inverse_are_the_matrix_operations_and_obey_the_axioms(spec, data):
    g = spec.g
    a, b, c = (data.draw(element(spec)) for _ in range(3))
    e = g.identity()
    ref = (lambda x, y: x + y) if spec.family == "Rn" else np.matmul
    ref_inv = (lambda x: -x) if spec.family == "Rn" else np.linalg.inv
    assert_close(g.compose(a, b), ref(a, b))
    assert_close(g.inverse(a), ref_inv(a))
    assert_close(g.compose(g.compose(a, b), c), g.compose(a, g.compose(b, c)))
    assert_close(g.compose(a, e), a, tol=0)
    assert_close(g.compose(e, a), a, tol=0)
    assert_close(g.compose(a, g.inverse(a)), e)
    assert_close(g.compose(g.inverse(a), a), e)
    assert_close(g.inverse(g.compose(a, b)), g.compose(g.inverse(b), g.inverse(a)))
    g.check(g.compose(a, b))


# ---------------------------------------------------------------- exp and log
@laws(where=is_matrix_group)
@given(data=st.data())
def test_exp_is_the_matrix_exponential_of_hat(spec, data):
    g = spec.g
    v = data.draw(coords(spec))
    assert_close(g.exp(v), expm(g.hat(v)), tol=REF_TOL)


@laws
@given(data=st.data())
def test_log_inverts_exp_inside_the_injectivity_domain(spec, data):
    g = spec.g
    v = data.draw(coords(spec, inside=True))
    assert_close(g.log(g.exp(v)), v)
    a = data.draw(element(spec))
    assert_close(g.log_at(a, g.exp_at(a, v)), v)


@laws(where=lambda s: s.family != "SL")
@given(data=st.data())
def test_exp_inverts_log_everywhere(spec, data):
    g = spec.g
    a, b = data.draw(element(spec)), data.draw(element(spec))
    assert_close(g.exp(g.log(b)), b)
    assert_close(g.exp_at(a, g.log_at(a, b)), b)


@laws(where=is_matrix_group, examples=8)       # scipy's logm costs ~20 ms a call
@given(data=st.data())
def test_log_is_scipy_logm_inside_the_domain(spec, data):
    g = spec.g
    x = g.exp(data.draw(coords(spec, scale=0.5, inside=True)))
    L = logm(x)
    assert_close(g.hat(g.log(x)), L.real, tol=REF_TOL)


@laws(where=lambda s: s.family == "SL")
@given(data=st.data())
def test_sl_exp_inverts_log_on_chart_points(spec, data):
    """SL(n) has a real log only on part of the group: its chart points (entries ≤ e²) do."""
    g = spec.g
    q = np.array(data.draw(st.lists(st.floats(-1.0, 1.0), min_size=g.dim, max_size=g.dim)))
    A = g.from_coords(q)
    assert_close(g.exp(g.log(A)), A, tol=2e-14)           # a few dozen ulp


@laws
@given(data=st.data())
def test_hat_vee_round_trip_and_the_norm_is_the_frobenius_norm_of_hat(spec, data):
    g = spec.g
    v, w = data.draw(coords(spec)), data.draw(coords(spec))
    assert_close(g.vee(g.hat(v)), v, tol=1e-15)            # SL's vee halves sums: rounding
    assert_close(g.hat(2.0 * v - w), 2.0 * g.hat(v) - g.hat(w))          # linear
    if spec.family == "Rn":
        assert g.norm(v) == pytest.approx(np.linalg.norm(v), rel=1e-15)
        return
    scaled = v.copy()                      # the metric divides translations by L
    if getattr(g, "has_translation", False):
        n = g.shape[0] - 1
        scaled[-n:] /= g.length_scale
    X = g.hat(scaled)
    assert g.norm(v) == pytest.approx(math.sqrt(np.sum(X * X)), rel=1e-14)


@laws(where=lambda s: s.family in ("SO", "SE", "SL", "Sim"))
def test_vee_refuses_a_matrix_outside_the_algebra(spec):
    g = spec.g
    X = g.hat(np.ones(g.dim))
    bad = X + np.diag(np.r_[1.0, np.zeros(len(X) - 1)])    # breaks skew / traceless / scale
    with pytest.raises(ValueError, match="not in"):
        g.vee(bad)


# ------------------------------------------------------------------- distance
@laws
@given(data=st.data())
def test_distance_is_the_stated_formula(spec, data):
    a, b = data.draw(element(spec)), data.draw(element(spec))
    assert spec.g.distance(a, b) == pytest.approx(reference_distance(spec, a, b), abs=1e-9)


@laws
@given(data=st.data())
def test_distance_axioms(spec, data):
    g = spec.g
    a, b, c = (data.draw(element(spec)) for _ in range(3))
    v = data.draw(coords(spec, scale=0.3, inside=True))
    assert g.distance(a, a) <= 1e-14
    # a point a step v away is exactly |v| away (positive for v ≠ 0): the step is a geodesic
    assert g.distance(a, g.exp_at(a, v)) == pytest.approx(float(g.norm(v)), abs=1e-12)
    assert g.distance(a, b) == pytest.approx(g.distance(b, a), abs=1e-12)
    if spec.metric:
        assert g.distance(a, c) <= g.distance(a, b) + g.distance(b, c) + 1e-12


@laws
@given(data=st.data())
def test_distance_invariances(spec, data):
    g = spec.g
    a, b = data.draw(element(spec)), data.draw(element(spec))
    d = g.distance(a, b)
    if spec.left_inv:
        h = data.draw(subgroup(spec, spec.left_inv))
        assert g.distance(g.compose(h, a), g.compose(h, b)) == pytest.approx(d, abs=1e-12)
    if spec.right_inv:
        h = data.draw(subgroup(spec, spec.right_inv))
        assert g.distance(g.compose(a, h), g.compose(b, h)) == pytest.approx(d, abs=1e-12)


@pytest.mark.parametrize("g, left, right", [
    (SE2(), None, SE2().exp_at(SE2().identity(), [0.0, 5.0, 0.0])),
    (Sim2(), Sim2().from_coords([0.0, 0.7, 0.0, 0.0]), Sim2().from_coords([0.0, 0.0, 5.0, 0.0])),
    (SL2(), None, SL2().exp([0.0, 0.5, 0.3])),
], ids=["SE2", "Sim2", "SL2"])
def test_distance_is_not_invariant_where_the_metric_does_not_promise_it(g, left, right):
    """SE(n) and Sim(n) are not right-invariant under translations, Sim(n) not
    left-invariant under scaling, SL(n) not right-invariant under a stretch."""
    a, b = g.identity(), g.exp_at(g.identity(), 0.4 * np.ones(g.dim))
    d = g.distance(a, b)
    if left is not None:
        assert abs(g.distance(left @ a, left @ b) - d) > 1e-2
    assert abs(g.distance(a @ right, b @ right) - d) > 1e-2


# ------------------------------------------------------------------- geodesic
@laws
@given(data=st.data(), s=st.floats(0.0, 1.0), t=st.floats(0.0, 1.0))
def test_geodesic_end_points_and_constant_speed(spec, data, s, t):
    g = spec.g
    a, b = data.draw(element(spec)), data.draw(element(spec))
    ends = g.geodesic(a, b, [0.0, 1.0])
    assert_close(ends[0], a)
    assert_close(ends[1], b)
    gs, gt = g.geodesic(a, b, s), g.geodesic(a, b, t)
    assert g.distance(gs, gt) == pytest.approx(abs(t - s) * g.distance(a, b), abs=1e-12)


# ---------------------------------------------------------------------- means
@laws
@given(data=st.data(), k=st.integers(1, 5))
def test_mean_of_one_point_repeated_is_that_point(spec, data, k):
    g = spec.g
    x = data.draw(element(spec))
    for kind in spec.kinds:
        assert_close(g.mean(np.stack([x] * k), kind=kind), x)


@laws(where=lambda s: s.family != "SL")
@given(data=st.data())
def test_mean_of_a_symmetric_pair_is_its_centre(spec, data):
    """``exp_at(c, ±v)`` average to c (SL(n)'s extrinsic mean is not the curve's midpoint)."""
    g = spec.g
    c = data.draw(element(spec))
    v = data.draw(coords(spec, scale=0.3))
    pair = np.stack([g.exp_at(c, v), g.exp_at(c, -v)])
    for kind in spec.kinds:
        assert_close(g.mean(pair, kind=kind), c)


def cluster(spec, data, size=4):
    """``size`` points within 0.3 of the box around a random centre (a unique mean)."""
    g = spec.g
    c = data.draw(element(spec))
    return np.stack([g.exp_at(c, data.draw(coords(spec, scale=0.3))) for _ in range(size)])


@laws
@given(data=st.data())
def test_mean_equivariance(spec, data):
    g = spec.g
    xs = cluster(spec, data)
    w = np.array(data.draw(st.lists(st.floats(0.1, 1.0), min_size=len(xs), max_size=len(xs))))
    for kind in spec.kinds:
        m = g.mean(xs, w, kind=kind)
        if spec.left_eq:
            h = data.draw(subgroup(spec, spec.left_eq))
            assert_close(g.mean(g.compose(h, xs), w, kind=kind), g.compose(h, m))
        if spec.right_eq:
            h = data.draw(subgroup(spec, spec.right_eq))
            assert_close(g.mean(g.compose(xs, h), w, kind=kind), g.compose(m, h))


def test_sl_mean_is_not_equivariant_under_a_shear():
    g = SL2()
    xs = g.exp(np.array([[0.5, 0.2, 0.0], [-0.4, 0.0, 0.3], [0.0, -0.3, -0.2]]))
    h = g.exp([0.0, 0.8, 0.6])
    assert np.abs(g.mean(h @ xs) - h @ g.mean(xs)).max() > 1e-3      # clearly, not rounding


@laws(where=lambda s: s.family in ("SO", "SE", "Sim"))
@given(data=st.data())
def test_extrinsic_rotation_mean_is_scipys_chordal_mean(spec, data):
    g = spec.g
    xs = cluster(spec, data)
    m = g.mean(xs)
    Rs = np.stack([split(spec, x)[1] for x in xs])
    n = Rs.shape[-1]
    if n == 2:
        Rs3 = np.tile(np.eye(3), (len(Rs), 1, 1))
        Rs3[:, :2, :2] = Rs
        Rs = Rs3
    ref = Rotation.from_matrix(Rs).mean().as_matrix()[:n, :n]
    assert_close(split(spec, m)[1], ref)


# ----------------------------------------------------------------- projection
@laws
@given(data=st.data())
def test_projection_is_idempotent_and_fixes_members(spec, data):
    g = spec.g
    x = data.draw(element(spec))
    assert_close(g.project(x), x)
    noise = np.array(data.draw(st.lists(st.floats(-0.3, 0.3), min_size=x.size,
                                        max_size=x.size))).reshape(x.shape)
    p = g.project(x + noise)
    g.check(p, tol=1e-12)
    assert_close(g.project(p), p)
    m = np.array(data.draw(st.lists(st.floats(-5.0, 5.0), min_size=x.size,
                                    max_size=x.size))).reshape(x.shape)     # any matrix
    if spec.family == "Sim":            # a similarity is nearest iff σ₁ + … ± σₙ > 0
        block = m[:-1, :-1]
        sv = np.linalg.svd(block, compute_uv=False)
        assume(sv.sum() - 2 * sv[-1] * (np.linalg.det(block) < 0) > 1e-6)
    p = g.project(m)
    g.check(p, tol=1e-12)
    assert_close(g.project(p), p)


# ---------------------------------------------------------------------- check
def non_member(spec, x):
    """``x`` moved off the group by 1e-3 in a defining equation."""
    y = x.copy()
    if spec.family == "Rn":
        y[0] = np.nan
    elif spec.family == "SL":
        y = y * 1.001                                       # det = 1.001ⁿ
    elif spec.family == "SO":
        y[0, 0] += 1e-3                                     # no longer orthogonal
    else:
        y[0, 1] += 1e-3 * abs(np.linalg.det(y[:-1, :-1])) ** (1 / (len(y) - 1))  # a shear
    return y


@laws
@given(data=st.data())
def test_check_accepts_members_and_refuses_non_members(spec, data):
    g = spec.g
    x = data.draw(element(spec))
    np.testing.assert_array_equal(g.check(x), x)
    with pytest.raises(NotInGroupError):
        g.check(non_member(spec, x))
    with pytest.raises(NotInGroupError):
        g.check(np.zeros(g.shape[:-1] + (g.shape[-1] + 1,)))     # wrong shape
    if is_matrix_group(spec) and spec.family != "SO" and spec.family != "SL":
        y = x.copy()
        y[-1, 0] = 1e-3                                          # last row
        with pytest.raises(NotInGroupError, match="last row"):
            g.check(y)


# ------------------------------------------------------------ charts, random
@laws
@given(data=st.data())
def test_chart_round_trips(spec, data):
    g = spec.g
    box = np.array(spec.chart_box)
    q = np.array(data.draw(st.lists(st.floats(-1.0, 1.0), min_size=g.dim,
                                    max_size=g.dim))) * box
    x = g.from_coords(q)
    g.check(x)
    assert_close(g.to_coords(x), q)
    y = data.draw(element(spec))
    assert_close(g.from_coords(g.to_coords(y)), y)
    assert len(g.coord_names()) == g.dim


@laws(where=lambda s: s.family in ("SO", "SE", "Sim") and s.g.dim >= 3 and s.rot == 3)
@given(data=st.data())
def test_euler_chart_is_scipys_zyx(spec, data):
    g = spec.g
    x = data.draw(element(spec))
    q = g.to_coords(x)
    ref = Rotation.from_matrix(split(spec, x)[1]).as_euler("ZYX")
    assume(abs(abs(ref[1]) - math.pi / 2) > 1e-3)          # away from gimbal lock
    gap = np.angle(np.exp(1j * (q[:3] - ref)))              # ψ, φ = ±π are the same angle
    assert_close(gap, np.zeros(3), tol=1e-10)


@pytest.mark.parametrize("spec", SPECS, ids=[repr(s) for s in SPECS])
def test_random_elements_are_distinct_members(spec):
    g = spec.g
    xs = g.random(0, size=5)
    assert xs.shape == (5,) + g.shape
    g.check(xs)
    d = g.distance(xs[:-1], xs[1:])
    assert np.all(d > 1e-3)
    np.testing.assert_array_equal(g.random(7), g.random(7))          # seeded


# ---------------------------------------------------------- acting on space
@laws(where=lambda s: s.g.space_dim is not None)
@given(data=st.data())
def test_matrix_from_matrix_round_trip_and_action_on_points(spec, data):
    g = spec.g
    x = data.draw(element(spec))
    m = g.matrix(x)
    d = g.space_dim
    assert m.shape == (d + 1, d + 1)
    assert_close(g.from_matrix(m), x, tol=0)
    p = np.array([1.5, -2.0, 0.5])[:d]
    moved = x @ np.r_[p, 1.0] if g.has_translation else np.r_[x @ p, 1.0]
    assert_close(m @ np.r_[p, 1.0], moved, tol=1e-15)      # sums in another order


# --------------------------------------------------------------------- batches
@laws
@given(data=st.data())
def test_batched_calls_equal_elementwise_calls(spec, data):
    g = spec.g
    a = data.draw(element(spec))
    xs = np.stack([data.draw(element(spec, scale=0.5)) for _ in range(3)])
    vs = g.log_at(a, xs)
    assert vs.shape == (3, g.dim)
    # SL(n)'s batched log solves its square-root iteration vectorised: last-bit differences
    exact = spec.family != "SL"
    for x, v, dist in zip(xs, vs, g.distance(a, xs), strict=True):
        if exact:
            np.testing.assert_array_equal(v, g.log_at(a, x))
        else:
            assert_close(v, g.log_at(a, x), tol=4 * np.finfo(float).eps)
        # (v·v) @ metric: BLAS gemv (batch) and dot (single) may round the last bit apart
        assert dist == pytest.approx(g.distance(a, x), rel=2 * np.finfo(float).eps)
    np.testing.assert_array_equal(g.exp_at(a, vs), [g.exp_at(a, v) for v in vs])
