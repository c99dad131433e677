"""Quaternion helpers checked against scipy's independent implementation."""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from morphplayer.core.transforms import (mat3_to_quat, qangle, qbetween, qconj, qmul, qnormalize,
                                         qrot, qslerp, quat_from_euler, quat_to_euler, quat_to_mat3,
                                         from_scipy, to_scipy)

rng = np.random.default_rng(7)


def rand_q(n):
    return from_scipy(Rotation.random(n, random_state=3))


def same_rot(a, b, tol=1e-12):
    return np.all(1.0 - np.abs(np.sum(a * b, axis=-1)) < tol)


def test_qmul_matches_matrix_product():
    a, b = rand_q(50), rand_q(50)
    np.testing.assert_allclose(quat_to_mat3(qmul(a, b)), quat_to_mat3(a) @ quat_to_mat3(b), atol=1e-12)


def test_qrot_matches_scipy():
    q = rand_q(40)
    v = rng.normal(size=(40, 3))
    np.testing.assert_allclose(qrot(q, v), to_scipy(q).apply(v), atol=1e-12)
    np.testing.assert_allclose(qrot(qconj(q), qrot(q, v)), v, atol=1e-12)


def test_matrix_round_trip():
    q = rand_q(30)
    assert same_rot(mat3_to_quat(quat_to_mat3(q)), q)
    np.testing.assert_allclose(quat_to_mat3(q), to_scipy(q).as_matrix(), atol=1e-12)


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


def test_slerp_endpoints_midpoint_and_short_way():
    a, b = rand_q(20), rand_q(20)
    assert same_rot(qslerp(a, b, 0.0), a) and same_rot(qslerp(a, b, 1.0), b)
    m = qslerp(a, b, 0.5)
    np.testing.assert_allclose(qangle(a, m), qangle(m, b), atol=1e-6)
    np.testing.assert_allclose(qangle(a, m) * 2, qangle(a, b), atol=1e-6)
    # -b is the same rotation: slerp must take the short way and give the same result.
    assert same_rot(qslerp(a, -b, 0.3), qslerp(a, b, 0.3))
    # Nearly equal inputs: no NaN.
    assert np.all(np.isfinite(qslerp(a, a, 0.5)))


def test_qbetween():
    u = rng.normal(size=(30, 3))
    v = rng.normal(size=(30, 3))
    q = qbetween(u, v)
    r = qrot(q, u / np.linalg.norm(u, axis=1, keepdims=True))
    np.testing.assert_allclose(r, v / np.linalg.norm(v, axis=1, keepdims=True), atol=1e-12)
    # Opposite and degenerate vectors.
    q = qbetween(np.array([0.0, 1, 0]), np.array([0.0, -1, 0]))
    np.testing.assert_allclose(qrot(q, np.array([0.0, 1, 0])), [0, -1, 0], atol=1e-12)
    np.testing.assert_allclose(qbetween(np.zeros(3), np.ones(3)), [1, 0, 0, 0])


def test_normalize_zero_is_identity():
    np.testing.assert_allclose(qnormalize(np.zeros((2, 4))), [[1, 0, 0, 0]] * 2)


def test_axis_angle_shapes_and_values():
    from morphplayer.core.transforms import qfrom_axis_angle
    q = qfrom_axis_angle(np.array([0.0, 0, 1]), np.pi / 2)
    assert q.shape == (4,)
    np.testing.assert_allclose(qrot(q, np.array([1.0, 0, 0])), [0, 1, 0], atol=1e-12)
    q = qfrom_axis_angle(np.array([0.0, 1, 0]), np.array([0.0, np.pi]))
    assert q.shape == (2, 4)
    np.testing.assert_allclose(q, [[1, 0, 0, 0], [0, 0, 1, 0]], atol=1e-12)
    q = qfrom_axis_angle(np.eye(3), 0.3)
    assert q.shape == (3, 4)
    assert same_rot(q, from_scipy(Rotation.from_rotvec(np.eye(3) * 0.3)))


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


def test_small_kernels_match_the_general_ones():
    from morphplayer.core.transforms import cross3, qmul1, qrot3
    a, b = rand_q(2)
    assert np.array_equal(qmul1(a, b), qmul(a, b))   # the same terms, in the same order
    q, v = rand_q(5)[:, None], rng.normal(size=(1, 3, 3))   # broadcasting (5, 1) x (1, 3)
    u, w = rng.normal(size=(4, 3)), rng.normal(size=(4, 3))
    assert np.allclose(cross3(u, w), np.cross(u, w), rtol=0, atol=1e-14)
    assert np.allclose(qrot3(q, v), qrot(q, v), rtol=0, atol=1e-14)
    assert qrot3(q, v).shape == (5, 3, 3)
    r = to_scipy(q[:, 0])
    assert np.allclose(qrot3(q, v)[:, 1], r.apply(v[0, 1]), rtol=0, atol=1e-14)
