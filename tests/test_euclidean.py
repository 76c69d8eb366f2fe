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
