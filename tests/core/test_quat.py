"""Quaternion kernels (core/quat.py) checked against scipy's independent
implementation, and the layouts (batched, component-major, single) against
each other bit for bit."""
import numpy as np
from scipy.spatial.transform import Rotation

from morphplayer.core.quat import (from_scipy, mat3_to_quat, qangle, qbetween, qconj, qmul, qnormalize, qrot,
                                   qslerp, quat_to_mat3, to_scipy)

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
    from morphplayer.core.quat import qfrom_axis_angle
    q = qfrom_axis_angle(np.array([0.0, 0, 1]), np.pi / 2)
    assert q.shape == (4,)
    np.testing.assert_allclose(qrot(q, np.array([1.0, 0, 0])), [0, 1, 0], atol=1e-12)
    q = qfrom_axis_angle(np.array([0.0, 1, 0]), np.array([0.0, np.pi]))
    assert q.shape == (2, 4)
    np.testing.assert_allclose(q, [[1, 0, 0, 0], [0, 0, 1, 0]], atol=1e-12)
    q = qfrom_axis_angle(np.eye(3), 0.3)
    assert q.shape == (3, 4)
    assert same_rot(q, from_scipy(Rotation.from_rotvec(np.eye(3) * 0.3)))


def test_small_kernels_match_the_general_ones():
    from morphplayer.core.quat import cross3, qmul1, qrot3
    a, b = rand_q(2)
    assert np.array_equal(qmul1(a, b), qmul(a, b))   # the same terms, in the same order
    q, v = rand_q(5)[:, None], rng.normal(size=(1, 3, 3))   # broadcasting (5, 1) x (1, 3)
    u, w = rng.normal(size=(4, 3)), rng.normal(size=(4, 3))
    assert np.allclose(cross3(u, w), np.cross(u, w), rtol=0, atol=1e-14)
    assert np.allclose(qrot3(q, v), qrot(q, v), rtol=0, atol=1e-14)
    assert qrot3(q, v).shape == (5, 3, 3)
    r = to_scipy(q[:, 0])
    assert np.allclose(qrot3(q, v)[:, 1], r.apply(v[0, 1]), rtol=0, atol=1e-14)


def test_component_major_kernels_are_the_batched_ones_bit_for_bit():
    """The (4, ...) hot-path kernels write qmul's and qrot's formula term for term."""
    from morphplayer.core.quat import qchain_step_cm, qmul_cm, qrot_y_cm
    a, b = rand_q(30), rand_q(30)
    assert np.array_equal(qmul_cm(a.T, b.T).T, qmul(a, b))
    # One FK step: joints 3..5 under parents 0..2, as a slice and as an index array.
    L, N = rand_q(6 * 7).reshape(6, 7, 4).transpose(2, 0, 1).copy(), 7
    T = rng.normal(size=(3, 6, N))
    for sl in (slice(3, 6), np.array([3, 4, 5])):
        R, P = np.zeros((4, 6, N)), np.zeros((3, 6, N))
        R[:, :3], P[:, :3] = L[:, :3], rng.normal(size=(3, 3, N))
        p = np.array([0, 1, 2])
        qchain_step_cm(R, P, L, T, p, sl)
        assert np.array_equal(R[:, 3:], qmul_cm(R[:, p], L[:, 3:]))
        ref = P[:, p].T + qrot(R[:, p].T, T[:, 3:].T)
        np.testing.assert_allclose(P[:, 3:].T, ref, rtol=0, atol=1e-14)
    v = rng.normal(size=(30, 3))
    np.testing.assert_allclose(qrot_y_cm(a.T, v.T), qrot(a, v)[:, 1], rtol=0, atol=1e-14)


def test_product_matrices_and_tables_are_the_product():
    from morphplayer.core.quat import QMUL_TABLE, QROT_TABLE, qleft_mat, qright_mat
    a, b = rand_q(20), rand_q(20)
    np.testing.assert_allclose((qleft_mat(a) @ b[..., None])[..., 0], qmul(a, b), rtol=0, atol=1e-15)
    np.testing.assert_allclose((qright_mat(b) @ a[..., None])[..., 0], qmul(a, b), rtol=0, atol=1e-15)
    assert np.array_equal(qleft_mat(a[0]), qleft_mat(a)[0])           # one quaternion: (4, 4)
    assert qleft_mat(a.astype(np.float32)).dtype == np.float32
    outer = (a[:, :, None] * b[:, None, :]).reshape(-1, 16)
    np.testing.assert_allclose(outer @ QMUL_TABLE.T, qmul(a, b), rtol=0, atol=1e-15)
    np.testing.assert_allclose((a[:, :, None] * a[:, None, :]).reshape(-1, 16) @ QROT_TABLE,
                               quat_to_mat3(a).reshape(-1, 9), rtol=0, atol=1e-15)


def test_single_kernels_are_the_batched_ones():
    from morphplayer.core.quat import (cross1, qbetween1, qbetween3, qfrom_axis_angle, qfrom_axis_angle1,
                                       qmul1, qmul1_rows, qnormalize1, qrot1)
    a, b = rand_q(8), rand_q(8)
    u, v = rng.normal(size=(8, 3)), rng.normal(size=(8, 3))
    assert np.array_equal(qmul1_rows(a[0], b), qmul(a[0], b))    # the same terms, in the same order
    assert np.array_equal(qmul1(a[0], b[0]), qmul1_rows(a[0], b[:1])[0])
    assert np.array_equal(cross1(u[0], v[0]), np.cross(u[0], v[0]))
    np.testing.assert_allclose(qrot1(a[0], u[0]), qrot(a[0], u[0]), rtol=0, atol=1e-14)
    np.testing.assert_allclose(qnormalize1(3.0 * a[0]), a[0], rtol=0, atol=1e-15)
    np.testing.assert_allclose(qfrom_axis_angle1(np.eye(3)[1], 0.7), qfrom_axis_angle(np.eye(3)[1], 0.7),
                               rtol=0, atol=1e-15)
    for k in range(8):
        assert same_rot(qbetween1(u[k], v[k]), qbetween(u[k], v[k]))
    assert same_rot(qbetween3(u, v), qbetween(u, v))
    opposite = np.array([0.0, -2.0, 0.0])
    assert same_rot(qbetween3(np.array([0.0, 1.0, 0.0]), opposite), qbetween(np.array([0.0, 1, 0]), opposite))
    np.testing.assert_allclose(qbetween1(np.zeros(3), v[0]), [1, 0, 0, 0])


def test_rotate_about_axis_is_the_axis_angle_quaternion():
    from morphplayer.core.quat import qfrom_axis_angle, rotate_about_axis
    axis = rng.normal(size=(5, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    angle, v = rng.uniform(-3, 3, size=(4, 5)), rng.normal(size=(4, 5, 3))
    np.testing.assert_allclose(rotate_about_axis(axis, angle, v), qrot(qfrom_axis_angle(axis, angle), v),
                               rtol=0, atol=1e-13)


def test_axis_angle_round_trip():
    from morphplayer.core.quat import qfrom_axis_angle, qto_axis_angle
    q = rand_q(20)
    axis, angle = qto_axis_angle(q)
    assert np.allclose(np.linalg.norm(axis, axis=-1), 1.0, rtol=0, atol=1e-15)
    assert same_rot(qfrom_axis_angle(axis, angle), q)
    axis, angle = qto_axis_angle(np.array([[1.0, 0, 0, 0], [-1.0, 0, 0, 0]]))
    assert np.array_equal(axis, np.zeros((2, 3))) and np.array_equal(angle, [0.0, 0.0])
