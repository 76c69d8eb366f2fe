"""The compiled chart conversions of one element (Euler z-y-x, Iwasawa) agree with the batch
(numpy) formulas and with independent references: scipy's Euler angles and a QR decomposition."""

import numpy as np
import pytest
from scipy.linalg import expm
from scipy.spatial.transform import Rotation

from liegeo import SE3, SL2, SL3, SO3

GROUPS = [SO3(), SE3(), SL2(), SL3()]


@pytest.mark.parametrize("g", GROUPS, ids=lambda g: g.name)
def test_one_element_equals_the_batch_formula_both_ways(g):
    rng = np.random.default_rng(3)
    xs = g.random(rng, scale=0.6, size=20)
    q_batch = g.to_coords(xs)                        # numpy path (a batch)
    for x, q in zip(xs, q_batch, strict=True):
        # same formulas, compiled vs numpy: agreement to rounding of O(1) entries
        np.testing.assert_allclose(g.to_coords(x), q, atol=1e-12)
        np.testing.assert_allclose(g.from_coords(q), g.from_coords(q[None])[0], atol=1e-13)
        np.testing.assert_allclose(g.from_coords(g.to_coords(x)), x, atol=1e-12)
        np.testing.assert_allclose(g.unchecked.from_coords(q), g.from_coords(q), atol=0)


def test_euler_zyx_against_scipy():
    rng = np.random.default_rng(4)
    for q in rng.uniform(-1.4, 1.4, size=(20, 3)):
        ref = Rotation.from_euler("ZYX", q).as_matrix()        # intrinsic z, y', x''
        np.testing.assert_allclose(SO3().from_coords(q), ref, atol=1e-14)
        np.testing.assert_allclose(SO3().to_coords(ref), q, atol=1e-12)


def test_iwasawa3_against_a_qr_decomposition():
    rng = np.random.default_rng(5)
    A = expm(0.3 * (lambda m: m - np.trace(m) / 3 * np.eye(3))(rng.normal(size=(3, 3))))
    q = SL3().to_coords(A)
    Q, R = np.linalg.qr(A)
    s = np.sign(np.diag(R))
    K, R = Q * s, s[:, None] * R                     # positive-diagonal QR: A = K R
    np.testing.assert_allclose(Rotation.from_rotvec(q[:3]).as_matrix(), K, atol=1e-12)
    np.testing.assert_allclose(np.exp([q[3], q[4]]), np.diag(R)[:2], rtol=1e-12)
    np.testing.assert_allclose(q[5:], [R[0, 1] / R[0, 0], R[0, 2] / R[0, 0], R[1, 2] / R[1, 1]],
                               atol=1e-12)


def test_gimbal_lock_and_half_turn_still_take_the_numpy_path():
    R = Rotation.from_euler("ZYX", [0.3, np.pi / 2, 0.2]).as_matrix()
    with pytest.warns(UserWarning, match="gimbal lock"):
        q = SO3().to_coords(R)
    assert q[2] == 0.0
    half = np.diag([-1.0, -1.0, 1.0])                 # a half turn about z
    np.testing.assert_allclose(SL3().from_coords(SL3().to_coords(half)), half, atol=1e-12)


def test_checked_single_coordinates_still_refuse_nan():
    with pytest.raises(ValueError, match="NaN"):
        SE3().from_coords([np.nan, 0, 0, 0, 0, 0])
