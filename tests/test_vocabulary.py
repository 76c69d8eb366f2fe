"""The vocabulary the layers above the groups use: space_dim, has_translation, view,
matrix / from_matrix and coord_names, for every registered group.

References are independent of liegeo: points moved by scipy's Rotation and by
hand-written homogeneous matrices.
"""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from liegeo.errors import NotInGroupError
from liegeo.groups import GROUPS, Rn, by_name
from liegeo.viz import VIEWS

ALL = sorted(GROUPS)


@pytest.mark.parametrize("name", ALL)
def test_every_registered_group_answers_the_vocabulary(name):
    g = by_name(name)
    assert g.space_dim in (2, 3)
    assert isinstance(g.has_translation, bool)
    assert g.view is None or g.view in VIEWS
    names = g.coord_names()
    assert len(names) == g.dim and all(isinstance(n, str) and n for n in names)
    assert len(set(names)) == g.dim                     # one label per coordinate
    with pytest.raises(ValueError, match="chart"):
        g.coord_names("no-such-chart")


@pytest.mark.parametrize("name", ALL)
def test_matrix_is_the_action_on_points_and_from_matrix_inverts_it(name):
    g = by_name(name)
    d = g.space_dim
    rng = np.random.default_rng(3)
    xs = g.random(rng, scale=0.5, size=4)
    m = g.matrix(xs)
    assert m.shape == (4, d + 1, d + 1)
    np.testing.assert_array_equal(m[:, d, :d], 0.0)
    np.testing.assert_array_equal(m[:, d, d], 1.0)
    p = rng.standard_normal((4, d))
    # independent action of an element on a point: linear part (and translation) by hand
    if g.has_translation:
        expected = np.einsum("kij,kj->ki", xs[:, :d, :d], p) + xs[:, :d, d]
    else:
        expected = np.einsum("kij,kj->ki", xs, p)
        np.testing.assert_array_equal(m[:, :d, d], 0.0)
    moved = np.einsum("kij,kj->ki", m, np.c_[p, np.ones(4)])[:, :d]
    np.testing.assert_allclose(moved, expected, rtol=0, atol=1e-14)
    np.testing.assert_allclose(g.from_matrix(m), xs, rtol=0, atol=0)
    np.testing.assert_allclose(g.from_matrix(m[0]), xs[0], rtol=0, atol=0)


def test_so3_and_se3_matrices_rotate_points_as_scipy_does():
    rng = np.random.default_rng(0)
    w = rng.standard_normal(3)
    p = rng.standard_normal(3)
    expected = Rotation.from_rotvec(w).apply(p)
    so3, se3 = by_name("SO3"), by_name("SE3")
    np.testing.assert_allclose((so3.matrix(so3.exp(w)) @ np.r_[p, 1])[:3], expected, atol=1e-14)
    t = np.array([1.0, -2.0, 0.5])
    x = np.eye(4)
    x[:3, :3] = Rotation.from_rotvec(w).as_matrix()
    x[:3, 3] = t
    np.testing.assert_allclose((se3.matrix(x) @ np.r_[p, 1])[:3], expected + t, atol=1e-14)


@pytest.mark.parametrize("name", [n for n in ALL if not by_name(n).has_translation])
def test_a_translation_given_to_a_linear_group_is_refused_by_name(name):
    g = by_name(name)
    d = g.space_dim
    m = np.eye(d + 1)
    m[0, d] = 2.5
    with pytest.raises(NotInGroupError, match=f"{g.name} has no translation part.*2.5"):
        g.from_matrix(m)


@pytest.mark.parametrize("name", ALL)
def test_from_matrix_names_the_defect(name):
    g = by_name(name)
    d = g.space_dim
    with pytest.raises(NotInGroupError, match="shape"):
        g.from_matrix(np.eye(d + 2))
    bad_row = np.eye(d + 1)
    bad_row[d, 0] = 0.3
    with pytest.raises(NotInGroupError, match="last row"):
        g.from_matrix(bad_row)
    stretched = np.eye(d + 1)
    stretched[0, 0] = 2.0                                   # det 2: in none of these groups
    with pytest.raises(NotInGroupError, match=g.name):
        g.from_matrix(stretched)
    with pytest.raises(NotInGroupError, match=g.name):
        g.matrix(stretched[:d, :d] if not g.has_translation else stretched)


def test_rn_does_not_act_on_space():
    assert Rn(2).space_dim is None and Rn(2).view == "r2" and Rn(3).view is None
    with pytest.raises(ValueError, match="R2 elements do not act on space"):
        Rn(2).matrix(np.zeros(2))
    with pytest.raises(ValueError, match="space_dim is None"):
        Rn(2).from_matrix(np.eye(3))
    assert Rn(3).coord_names() == ("$x_{1}$", "$x_{2}$", "$x_{3}$")


def test_views_follow_the_group_not_its_class():
    expected = {"SE2": "planar", "SL2": "planar", "SO2": "planar", "SE3": "rotation",
                "SO3": "rotation", "SL3": None}
    assert {n: by_name(n).view for n in expected} == expected


@pytest.mark.parametrize("name", ALL)
def test_non_finite_matrices_are_named(name):
    g = by_name(name)
    m = np.eye(g.space_dim + 1)
    m[0, 0] = np.nan
    with pytest.raises(NotInGroupError, match=f"{g.name}: matrix has 1 non-finite entry"):
        g.from_matrix(m)


@pytest.mark.parametrize("name", ALL)
def test_matrix_without_the_membership_test_is_the_same_matrix(name):
    g = by_name(name)
    x = g.random(5, scale=0.4)
    np.testing.assert_array_equal(g.matrix(x, check=False), g.matrix(x))
    d = g.space_dim
    off = np.eye(d + 1) * 2.0 if g.has_translation else np.eye(d) * 2.0
    off[-1, -1] = 1.0 if g.has_translation else 2.0
    with pytest.raises(NotInGroupError):
        g.matrix(off)                                   # checked by default
    g.matrix(off, check=False)                          # trusted when told to
