"""liegeo.lessons.groups_lessons: the helpers of notebooks 01–02, against independent references.

References: scipy's Rotation (rotation vectors, angles), hand-built matrices, the shoelace area.
"""

import matplotlib.pyplot as plt
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from liegeo import SE2, SO3, Rn
from liegeo.lessons.groups_lessons import (
    SQUARE,
    draw_unit_square,
    naive_log_so3,
    plot_iwasawa_factors,
    polyline_length,
)


def _area(poly):
    """Shoelace area of a closed polygon ``(m, 2)`` (last point = first)."""
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * abs(np.sum(x[:-1] * y[1:] - x[1:] * y[:-1]))


def test_naive_log_agrees_with_scipy_away_from_pi():
    rng = np.random.default_rng(0)
    w = rng.standard_normal((50, 3))
    w *= rng.uniform(0.01, 3.0, (50, 1)) / np.linalg.norm(w, axis=1, keepdims=True)
    for wk in w:
        R = Rotation.from_rotvec(wk).as_matrix()
        # angles ≤ 3 rad: the textbook formula loses at most ε/(π − 3) ≈ 2e-15 relative
        assert np.allclose(naive_log_so3(R), Rotation.from_matrix(R).as_rotvec(),
                           rtol=0, atol=1e-12)
    assert np.array_equal(naive_log_so3(np.eye(3)), np.zeros(3))


def test_naive_log_loses_its_digits_near_pi():
    axis = np.array([1.0, 2.0, -0.5]) / np.linalg.norm([1.0, 2.0, -0.5])
    w = (np.pi - 1e-9) * axis
    R = Rotation.from_rotvec(w).as_matrix()
    # the documented failure: at π − 1e-9 the textbook error is ε/1e-9 ≈ 1e-7 at best,
    # in practice far worse (arccos near −1 keeps only half the digits)
    assert np.linalg.norm(naive_log_so3(R) - w) > 1e-4
    # while scipy's quaternion route stays at rounding level (a few ulp of π)
    assert np.linalg.norm(Rotation.from_matrix(R).as_rotvec() - w) < 1e-14


@pytest.mark.parametrize("A", [np.array([[1.2, 0.3], [-0.4, 0.9]]),
                               SE2().exp_at(SE2().identity(), [0.4, 2.0, -1.0])])
def test_draw_unit_square_draws_the_image_of_the_corners(A):
    fig, ax = plt.subplots()
    draw_unit_square(ax, A)
    ref, outline = ax.lines[0], ax.lines[1]
    assert np.array_equal(ref.get_xydata(), SQUARE)
    expected = SQUARE @ A[:2, :2].T + (A[:2, 2] if A.shape == (3, 3) else 0.0)
    # a matrix product of entries of order one: rounding ~1e-16
    assert np.allclose(outline.get_xydata(), expected, rtol=0, atol=1e-14)
    plt.close(fig)


def test_iwasawa_factors_end_at_the_element_and_keep_area():
    th, a, b = 0.6, 0.4, 0.5
    fig = plot_iwasawa_factors([th, a, b])
    axes = fig.axes
    assert len(axes) == 3
    K = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    A = K @ np.diag([np.exp(a), np.exp(-a)]) @ np.array([[1.0, b], [0.0, 1.0]])
    last = axes[2].lines[1].get_xydata()
    assert np.allclose(last, SQUARE @ A.T, rtol=0, atol=1e-14)   # rounding of a 2×2 product
    for ax in axes:                                              # det = 1: area kept
        assert _area(ax.lines[1].get_xydata()) == pytest.approx(1.0, abs=1e-14)
    assert ["shear" in axes[0].get_title(), "stretch" in axes[1].get_title(),
            "rotate" in axes[2].get_title()] == [True, True, True]
    plt.close(fig)


def test_polyline_length_on_the_plane_is_the_sum_of_segments():
    pts = np.array([[0.0, 0.0], [3.0, 4.0], [3.0, 0.0], [0.0, 0.0]])
    assert polyline_length(Rn(2), pts) == pytest.approx(5.0 + 4.0 + 3.0, abs=1e-14)


def test_polyline_length_of_an_so3_geodesic_is_sqrt2_times_the_angle():
    g = SO3()
    R1, R2 = g.exp([0.2, -0.4, 1.0]), g.exp([-1.0, 0.5, 0.3])
    samples = g.geodesic(R1, R2, np.linspace(0, 1, 17))
    angle = Rotation.from_matrix(R1.T @ R2).magnitude()
    # the samples lie on the geodesic, so the steps add up exactly, to rounding
    assert polyline_length(g, samples) == pytest.approx(np.sqrt(2) * angle, abs=1e-12)


def test_polyline_length_needs_two_samples():
    with pytest.raises(ValueError, match="at least 2"):
        polyline_length(Rn(2), np.zeros((1, 2)))
