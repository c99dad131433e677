"""Euler angles (core/transforms.py) checked against scipy's independent implementation."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from morphplayer.core.quat import from_scipy, qmul
from morphplayer.core.transforms import quat_from_euler, quat_to_euler
from tests.core.test_quat import same_rot

rng = np.random.default_rng(7)


ALL_ORDERS = ["ZYX", "XYZ", "YZX", "ZXY", "XZY", "YXZ", "ZXZ", "XYX", "XXY", "XY", "YX", "ZY", "XZ", "Z"]


@pytest.mark.parametrize("order", [o for o in ALL_ORDERS if o != "XXY"])  # scipy refuses repeats in a row
def test_euler_matches_scipy_intrinsic(order):
    ang = rng.uniform(-180, 180, size=(25, len(order)))
    ours = quat_from_euler(order, ang)
    ref = from_scipy(Rotation.from_euler(order, ang, degrees=True))
    assert same_rot(ours, ref)
    if len(order) == 3:
        back = quat_to_euler(order, ours)
        assert same_rot(quat_from_euler(order, back), ours)


@pytest.mark.parametrize("order", ALL_ORDERS)
def test_euler_is_the_elementary_product_sign_and_all(order):
    """The closed forms must equal the plain product e0 * e1 * e2 exactly,
    sign included (BVH quaternions are compared to 1e-6 after a round trip)."""
    ang = rng.uniform(-400, 400, size=(40, len(order)))
    ref = None
    for k, ax in enumerate(order):
        h = np.radians(ang[:, k]) / 2
        e = np.zeros((len(ang), 4))
        e[:, 0] = np.cos(h)
        e[:, 1 + "XYZ".index(ax)] = np.sin(h)
        ref = e if ref is None else qmul(ref, e)
    np.testing.assert_allclose(quat_from_euler(order, ang), ref, atol=1e-15, rtol=0)


@pytest.mark.parametrize("order", ["XYZ", "ZYX", "XX", "XXY", "Y"])
def test_euler_of_one_rotation_is_the_row_of_many(order):
    """1-D angles (one rotation) give what the batched call gives for that
    row; the in-place composition must not lose writes to numpy scalars."""
    ang = rng.uniform(-180, 180, size=(3, len(order)))
    batch = quat_from_euler(order, ang)
    for k in range(3):
        np.testing.assert_allclose(quat_from_euler(order, ang[k]), batch[k], atol=1e-15)
    # Two rotations composed against one closed form: equal in exact arithmetic
    # only (cos a cos b - sin a sin b vs cos(a + b), each libm call within an ulp
    # that differs between CPUs); 1 ulp here, so 16 ulps of 1 (3.6e-15), not 1e-15.
    np.testing.assert_allclose(quat_from_euler("XX", [10.0, 20.0]),
                               [np.cos(np.radians(15)), np.sin(np.radians(15)), 0, 0],
                               atol=16 * np.finfo(np.float64).eps)