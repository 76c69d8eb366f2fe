"""Rⁿ: the flat group that makes the classical Nelder–Mead a special case."""

import numpy as np
import pytest

from liegeo import NotInGroupError, Rn


def test_vocabulary_is_vector_arithmetic():
    g = Rn(3)
    a, b = np.array([1.0, 2.0, 3.0]), np.array([-1.0, 0.5, 4.0])
    np.testing.assert_array_equal(g.compose(a, b), a + b)
    np.testing.assert_array_equal(g.inverse(a), -a)
    np.testing.assert_array_equal(g.exp_at(a, b), a + b)
    np.testing.assert_array_equal(g.log_at(a, b), b - a)
    assert g.distance(a, b) == pytest.approx(np.linalg.norm(b - a), rel=1e-15)
    np.testing.assert_array_equal(g.geodesic(a, b, [0.0, 1.0]), [a, b])
    np.testing.assert_allclose(g.mean([a, b], weights=[3, 1]), 0.75 * a + 0.25 * b, rtol=1e-15)


def test_bad_input_names_the_defect():
    with pytest.raises(NotInGroupError, match=r"R3: element must have shape \(\.\.\., 3\)"):
        Rn(3).check(np.zeros(2))
    with pytest.raises(NotInGroupError, match="non-finite"):
        Rn(2).check([np.nan, 0.0])
    with pytest.raises(ValueError, match="positive integer"):
        Rn(0)
    with pytest.raises(ValueError, match="no chart"):
        Rn(2).to_coords([0.0, 0.0], chart="euler-zyx")


def test_public_methods_refuse_a_non_finite_or_misshapen_vector():
    g = Rn(3)
    bad, wrong = np.array([0.0, np.nan, 1.0]), np.zeros(4)
    for call in (lambda x: g.compose(np.zeros(3), x), lambda x: g.inverse(x),
                 lambda x: g.log(x), lambda x: g.exp_at(x, np.zeros(3)),
                 lambda x: g.log_at(np.zeros(3), x), lambda x: g.mean(np.stack([x, x]))):
        with pytest.raises(NotInGroupError, match=r"R3: (points|element) has \d non-finite"):
            call(bad)
        with pytest.raises(NotInGroupError, match=r"R3: (points|element) must have shape"):
            call(wrong)
    # the unchecked view does the same arithmetic without the tests
    np.testing.assert_array_equal(g.unchecked.log_at(np.ones(3), np.arange(3.0)),
                                  np.arange(3.0) - 1.0)
