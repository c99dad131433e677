"""Animated joint scale: Motion.local_scale, fk / fk_affine, skinning matrices.

The reference is the plain product of per-joint ``T(t) R(q) S(s)`` 4x4
matrices down the hierarchy (glTF's node transform), computed joint by joint
here, independently of the level-by-level code under test.
"""
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from morphplayer.core import Motion, MotionError, Skeleton, fk, motion_fk
from morphplayer.core.fk import fk_affine
from morphplayer.core.skinning import (SkinnedMesh, affine_from_linear, pose_skinning_matrices, skin_vertices,
                                       skinning_matrices)
from morphplayer.core.quat import from_scipy


def _tree():
    # root -> a -> b, root -> c -> d (two levels of branching, offsets off-axis)
    return Skeleton(["root", "a", "b", "c", "d"], [-1, 0, 1, 0, 3],
                    [[0.1, 1.0, 0.0], [0.0, 0.5, 0.2], [0.3, 0.7, 0.0], [-0.2, 0.4, 0.1], [0.0, 0.6, -0.3]])


def _reference(skel, lr, rp, ls, lp=None):
    """World 4x4 matrices (F, J, 4, 4) by multiplying T R S joint by joint."""
    F, J = lr.shape[:2]
    out = np.empty((F, J, 4, 4))
    for f in range(F):
        for j in range(J):
            m = np.eye(4)
            m[:3, :3] = Rotation.from_quat(lr[f, j][[1, 2, 3, 0]]).as_matrix() * ls[f, j][None, :]
            t = rp[f] if j == 0 else (skel.offsets[j] if lp is None else lp[f, j])
            m[:3, 3] = t
            p = skel.parents[j]
            out[f, j] = m if p < 0 else out[f, p] @ m
    return out


def _pose(skel, F=6, seed=3):
    rng = np.random.default_rng(seed)
    lr = from_scipy(Rotation.random(F * skel.num_joints, random_state=seed)).reshape(F, skel.num_joints, 4)
    rp = rng.normal(size=(F, 3))
    return lr, rp, rng


@pytest.mark.parametrize("uniform", [True, False])
def test_fk_affine_matches_trs_product(uniform):
    skel = _tree()
    lr, rp, rng = _pose(skel)
    if uniform:
        ls = np.repeat(rng.uniform(0.3, 2.0, size=(6, 5, 1)), 3, axis=2)
    else:
        ls = rng.uniform(0.3, 2.0, size=(6, 5, 3))
    ref = _reference(skel, lr, rp, ls)
    wr, wp, lin = fk_affine(skel, lr, rp, None, ls)
    size = skel.size()
    np.testing.assert_allclose(wp, ref[..., :3, 3], atol=1e-12 * size * 100)
    np.testing.assert_allclose(lin, ref[..., :3, :3], atol=1e-12 * 100)
    # fk with the scale gives the same positions; its rotations are the rigid chain's.
    wr2, wp2 = fk(skel, lr, rp, local_scale=ls)
    np.testing.assert_allclose(wp2, wp, atol=1e-13 * 100)
    np.testing.assert_allclose(wr2, fk(skel, lr, rp)[0], atol=0)
    if uniform:
        # A uniform scale leaves orientations alone: lin = (product of scales) x rotation.
        R = Rotation.from_quat(wr.reshape(-1, 4)[:, [1, 2, 3, 0]]).as_matrix().reshape(lin.shape)
        cum = np.linalg.det(lin) ** (1 / 3)
        np.testing.assert_allclose(lin, R * cum[..., None, None], atol=1e-12 * 100)


def test_no_scale_is_the_rigid_path_exactly():
    skel = _tree()
    lr, rp, _ = _pose(skel)
    wr, wp = fk(skel, lr, rp)
    wr1, wp1, lin = fk_affine(skel, lr, rp, None, None)
    np.testing.assert_array_equal(wr1, wr)
    np.testing.assert_allclose(wp1, wp, atol=1e-14 * 100)
    ones = np.ones((6, 5, 3))
    np.testing.assert_allclose(fk(skel, lr, rp, local_scale=ones)[1], wp, atol=1e-14 * 100)


def test_motion_carries_scale_through_slice_resample_and_fk():
    skel = _tree()
    lr, rp, rng = _pose(skel, F=5)
    ls = rng.uniform(0.5, 1.5, size=(5, 5, 3))
    m = Motion(skel, 10.0, lr, rp, local_scale=ls)
    np.testing.assert_array_equal(m.slice(1, 3).local_scale, ls[1:3])
    assert m.normalized().local_scale is m.local_scale
    np.testing.assert_allclose(m.sample_scale(0.15), 0.5 * (ls[1] + ls[2]))
    r = m.resampled(20.0)
    assert r.local_scale.shape == (r.num_frames, 5, 3)
    np.testing.assert_allclose(r.local_scale[2], ls[1])
    np.testing.assert_allclose(motion_fk(m)[1], _reference(skel, lr, rp, ls)[..., :3, 3], atol=1e-12)
    assert Motion(skel, 10.0, lr, rp).sample_scale(0.1) is None
    with pytest.raises(MotionError, match="local_scale has shape"):
        Motion(skel, 10.0, lr, rp, local_scale=np.ones((5, 4, 3)))
    bad = ls.copy()
    bad[3, 1, 2] = np.inf
    with pytest.raises(MotionError, match="NaN/inf joint scales at frame 3"):
        Motion(skel, 10.0, lr, rp, local_scale=bad)


def test_scaled_skinning_is_the_affine_world_times_inverse_bind():
    skel = _tree()
    lr, rp, rng = _pose(skel, F=3)
    ls = rng.uniform(0.5, 1.5, size=(3, 5, 3))
    V = 40
    pos = rng.normal(size=(V, 3))
    joints = rng.integers(0, 5, size=(V, 4)).astype(np.int32)
    w = rng.uniform(size=(V, 4))
    w /= w.sum(1, keepdims=True)
    wr0, wp0 = fk(skel, skel.rest_rot, skel.offsets[0])
    ib = np.linalg.inv(affine_from_linear(Rotation.from_quat(wr0[:, [1, 2, 3, 0]]).as_matrix(), wp0))
    mesh = SkinnedMesh(skel, pos, np.zeros((0, 3), np.int32), joints, w, ib)
    S = pose_skinning_matrices(mesh, lr, rp, local_scale=ls)
    ref = _reference(skel, lr, rp, ls) @ ib
    np.testing.assert_allclose(S, ref, atol=1e-11)
    # glTF's formula, vertex by vertex: sum_k w_k (M_jk @ IB_jk) v.
    want = np.einsum("vk,fvkij,vj->fvi", w, ref[:, joints][..., :3, :], np.c_[pos, np.ones(V)])
    np.testing.assert_allclose(skin_vertices(mesh, S), want, atol=1e-11)
    # Without a scale: exactly the rigid skinning matrices.
    np.testing.assert_array_equal(pose_skinning_matrices(mesh, lr, rp),
                                  skinning_matrices(*fk(skel, lr, rp), ib))
