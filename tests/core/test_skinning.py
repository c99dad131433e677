"""Numpy reference of linear blend skinning: checked against explicit loops and geometry."""
from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from morphplayer.core.fk import fk, world_matrices
from morphplayer.core.skeleton import Skeleton
from morphplayer.core.skinning import (SkinnedMesh, blend_matrices, pose_skinning_matrices, skin_points,
                                       skin_vertices, skinning_matrices, skinning_matrices_from_world,
                                       world_affine)

rng = np.random.default_rng(7)


def rand_quat(*shape):
    q = rng.normal(size=shape + (4,))
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def rand_affine(*shape):
    m = np.zeros(shape + (4, 4))
    m[..., :3, :] = rng.normal(size=shape + (3, 4))
    m[..., 3, 3] = 1.0
    return m


def test_skinning_matrices_equal_world_times_inverse_bind():
    F, J = 5, 7
    wr, wp = rand_quat(F, J), rng.normal(size=(F, J, 3))
    ib = rand_affine(J)
    got = skinning_matrices(wr, wp, ib)
    want = np.empty((F, J, 4, 4))
    for f in range(F):
        for j in range(J):
            w = np.eye(4)
            w[:3, :3] = Rotation.from_quat(wr[f, j][[1, 2, 3, 0]]).as_matrix()
            w[:3, 3] = wp[f, j]
            want[f, j] = w @ ib[j]
    np.testing.assert_allclose(got, want, atol=1e-12)
    # out= is filled and returned; one pose (no frame axis) works too.
    buf = np.zeros((F, J, 4, 4))
    assert skinning_matrices(wr, wp, ib, out=buf) is buf
    np.testing.assert_allclose(buf, want, atol=1e-12)
    np.testing.assert_allclose(skinning_matrices(wr[2], wp[2], ib), want[2], atol=1e-12)
    np.testing.assert_allclose(skinning_matrices_from_world(world_affine(wr, wp), ib), want, atol=1e-12)
    with pytest.raises(ValueError):
        skinning_matrices(wr, wp, ib[:-1])


def test_skin_points_matches_per_vertex_loop():
    V, K, J, F = 40, 4, 6, 3
    pos = rng.normal(size=(V, 3))
    nrm = rng.normal(size=(V, 3))
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    joints = rng.integers(0, J, size=(V, K))
    w = rng.random((V, K))
    w /= w.sum(1, keepdims=True)
    S = rand_affine(F, J)
    got_p, got_n = skin_points(pos, joints, w, S, nrm)
    for f in range(F):
        for v in range(V):
            m = sum(w[v, k] * S[f, joints[v, k]] for k in range(K))
            np.testing.assert_allclose(got_p[f, v], (m @ np.r_[pos[v], 1.0])[:3], atol=1e-12)
            n = np.linalg.inv(m[:3, :3]).T @ nrm[v]
            n *= np.sign(np.linalg.det(m[:3, :3])) / np.linalg.norm(n)
            np.testing.assert_allclose(got_n[f, v], n, atol=1e-9)
    assert blend_matrices(joints, w, S).shape == (F, V, 3, 4)


def test_normals_stay_perpendicular_under_stretch():
    """A non-uniform (bone-stretch-like) matrix: normals remain normal to the surface."""
    tri = np.array([[0.0, 0, 0], [1, 0.2, 0], [0.3, 1, 0.5]])
    n = np.cross(tri[1] - tri[0], tri[2] - tri[0])
    n /= np.linalg.norm(n)
    stretch = np.eye(4)
    stretch[:3, :3] = Rotation.from_euler("xyz", [10, 40, -30], degrees=True).as_matrix() @ np.diag([3.0, 0.5, 1.0])
    stretch[:3, 3] = [1, 2, 3]
    S = stretch[None]
    j = np.zeros((3, 1), int)
    w = np.ones((3, 1))
    p, nn = skin_points(tri, j, w, S, np.repeat(n[None], 3, 0))
    e1, e2 = p[1] - p[0], p[2] - p[0]
    assert abs(np.dot(nn[0], e1)) < 1e-12 and abs(np.dot(nn[0], e2)) < 1e-12
    want = np.cross(e1, e2)
    np.testing.assert_allclose(nn[0], want / np.linalg.norm(want), atol=1e-12)


def _two_bone_mesh():
    """Bone 0 at the origin, bone 1 one unit up +Y; 3 vertices: on bone 0,
    half-half, on bone 1."""
    skel = Skeleton(("a", "b"), [-1, 0], [[0, 0, 0], [0, 1, 0]])
    wr, wp = fk(skel, skel.rest_rot, skel.offsets[0])
    ib = np.linalg.inv(world_matrices(wr, wp))
    pos = np.array([[1.0, 0.5, 0], [1.0, 1.0, 0], [1.0, 1.5, 0]], np.float32)
    mesh = SkinnedMesh(skel, pos, np.array([[0, 1, 2]], np.int32), np.array([[0, 1], [0, 1], [1, 0]], np.int32),
                       np.array([[1, 0], [0.5, 0.5], [1, 0]], np.float32), ib,
                       normals=np.array([[1, 0, 0]] * 3, np.float32))
    return skel, mesh


def test_two_bone_bend_exact_values():
    skel, mesh = _two_bone_mesh()
    # Rest: the vertices come back.
    S = pose_skinning_matrices(mesh, skel.rest_rot, skel.offsets[0])
    np.testing.assert_allclose(skin_vertices(mesh, S), mesh.positions, atol=1e-7)
    # Bend joint b by 90 degrees about Z: the point on b at (1, 1.5) -> b's
    # origin (0, 1) + Rz90 (1, 0.5) = (-0.5, 2); the half-half vertex (1, 1)
    # averages (1, 1) and (0, 2) -> (0.5, 1.5); the vertex on a stays.
    lr = skel.rest_rot.copy()
    lr[1] = Rotation.from_euler("z", 90, degrees=True).as_quat()[[3, 0, 1, 2]]
    S = pose_skinning_matrices(mesh, lr, skel.offsets[0])
    p, n = skin_vertices(mesh, S, with_normals=True)
    np.testing.assert_allclose(p, [[1, 0.5, 0], [0.5, 1.5, 0], [-0.5, 2, 0]], atol=1e-12)
    np.testing.assert_allclose(n[2], [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(n[1], np.array([1, 1, 0]) / np.sqrt(2), atol=1e-12)
    # Several frames at once equal frame by frame.
    frames = np.stack([skel.rest_rot, lr])
    Sf = pose_skinning_matrices(mesh, frames, np.zeros((2, 3)))
    np.testing.assert_allclose(skin_vertices(mesh, Sf)[1], p, atol=1e-12)
    with pytest.raises(ValueError):
        skin_vertices(mesh, S[:1])


def test_without_normals():
    skel, mesh = _two_bone_mesh()
    mesh.normals = None
    S = pose_skinning_matrices(mesh, skel.rest_rot, skel.offsets[0])
    p, n = skin_vertices(mesh, S, with_normals=True)
    assert n is None and p.shape == (3, 3)
