"""Numpy side of GPU skinning: packing joint data for the shaders, the bone
stretch, and the dual-quaternion reference.  No GL here, so the core-level
maths can be tested (and reused) without a context.

Joint texture layouts (see ``shaders/skinned_vert.glsl``), per instance row:
- linear blend: 3 texels per joint, the top 3 rows of the row-major skinning
  matrix (``pack_linear``);
- dual quaternion: 5 texels per joint, the rigid part ``[R|t]`` as a unit dual
  quaternion (real wxyz, dual wxyz) and the remaining 3x3 ``P`` with
  ``M = [R|t] @ P`` (``pack_dual_quat``); ``P`` carries bone stretch and any
  scale in the inverse bind matrices, blended linearly as in Kavan et al.'s
  "DQ skinning with scale".
"""
from __future__ import annotations

import numpy as np

from ..core.quat import mat3_to_quat, qmul, qrot

LINEAR_TEXELS = 3
DQ_TEXELS = 5


def bind_matrices(inverse_bind: np.ndarray) -> np.ndarray:
    """Joint bind-pose world matrices ``(J, 4, 4)``: the inverses of ``inverse_bind``."""
    return np.linalg.inv(np.asarray(inverse_bind, np.float64))


def apply_stretch(skin: np.ndarray, bind: np.ndarray, stretch: np.ndarray | None) -> np.ndarray:
    """``world @ stretch @ inverse_bind`` from ``skin = world @ inverse_bind``.

    skin ``(..., J, 4, 4)``; bind ``(J, 4, 4)`` = ``inv(inverse_bind)``;
    stretch ``(..., J, 4, 4)`` in each joint's local frame, or None.
    """
    if stretch is None:
        return skin
    inv_bind = np.linalg.inv(bind)
    return skin @ bind @ np.asarray(stretch, np.float64) @ inv_bind


def bone_stretch(skeleton, scale: np.ndarray) -> np.ndarray:
    """Per-joint local matrices ``(..., J, 4, 4)`` scaling along each joint's bone.

    scale ``(..., J)``: current / rest bone length.  A joint's bone points to
    the mean of its children's rest offsets (or its end site, for a leaf);
    joints with neither get the identity.  The stretch is about the joint
    itself, so the child end of the bone moves by ``scale`` and the joint end
    stays put, matching an FK whose child offset is scaled the same.
    """
    J = skeleton.num_joints
    d = np.zeros((J, 3))
    np.add.at(d, skeleton.parents[1:], skeleton.offsets[1:])
    if len(skeleton.end_parents):
        has_child = np.zeros(J, bool)
        has_child[skeleton.parents[1:]] = True
        leaf_end = ~has_child[skeleton.end_parents]
        np.add.at(d, skeleton.end_parents[leaf_end], skeleton.end_offsets[leaf_end])
    n = np.linalg.norm(d, axis=1, keepdims=True)
    d = np.where(n > 1e-12, d / np.maximum(n, 1e-12), 0.0)
    scale = np.asarray(scale, np.float64)
    m = np.broadcast_to(np.eye(4), scale.shape + (4, 4)).copy()
    m[..., :3, :3] += (scale[..., None, None] - 1.0) * (d[:, :, None] * d[:, None, :])
    return m


def pack_linear(skin: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """``(N, J, 4, 4)`` skinning matrices -> ``(N, 3J, 4)`` float32 texels."""
    skin = np.asarray(skin)
    N, J = skin.shape[:2]
    if out is None:
        out = np.empty((N, LINEAR_TEXELS * J, 4), np.float32)
    out.reshape(N, J, 3, 4)[...] = skin[..., :3, :]
    return out


def decompose_rigid(skin: np.ndarray):
    """``M = [R|t] @ P`` for skinning matrices ``(..., 4, 4)``.

    R is the rotation of the polar decomposition of M's 3x3 (the closest
    rotation), so P is symmetric and the identity for rigid matrices.
    Returns ``(quat (..., 4) wxyz, t (..., 3), P (..., 3, 3))``.
    """
    a = np.asarray(skin, np.float64)[..., :3, :3]
    u, s, vt = np.linalg.svd(a)
    det = np.linalg.det(u @ vt)
    u[..., :, 2] *= np.sign(det)[..., None]  # a proper rotation even for reflections
    r = u @ vt
    p = np.swapaxes(r, -1, -2) @ a
    return mat3_to_quat(r), np.asarray(skin, np.float64)[..., :3, 3], p


def dual_quat(q: np.ndarray, t: np.ndarray):
    """Unit dual quaternion (real, dual) of rotation ``q`` then translation ``t``."""
    tq = np.concatenate([np.zeros(t.shape[:-1] + (1,)), t], -1)
    return q, 0.5 * qmul(tq, q)


def pack_dual_quat(skin: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """``(N, J, 4, 4)`` skinning matrices -> ``(N, 5J, 4)`` float32 texels."""
    skin = np.asarray(skin, np.float64)
    N, J = skin.shape[:2]
    q, t, p = decompose_rigid(skin)
    real, dual = dual_quat(q, t)
    if out is None:
        out = np.empty((N, DQ_TEXELS * J, 4), np.float32)
    v = out.reshape(N, J, DQ_TEXELS, 4)
    v[:, :, 0] = real
    v[:, :, 1] = dual
    v[:, :, 2:, :3] = p
    v[:, :, 2:, 3] = 0.0
    return out


def skin_vertices_dq(positions: np.ndarray, joints: np.ndarray, weights: np.ndarray,
                     skin: np.ndarray) -> np.ndarray:
    """Numpy reference of the shader's dual-quaternion skinning.

    positions ``(V, 3)``, joints/weights ``(V, K)``, skin ``(J, 4, 4)`` ->
    ``(V, 3)``: blend the joints' dual quaternions (in the first influence's
    hemisphere), normalise, apply to the linearly blended ``P @ position``.
    """
    q, t, p = decompose_rigid(skin)
    real, dual = dual_quat(q, t)
    jr, jd, jp = real[joints], dual[joints], p[joints]          # (V, K, ...)
    w = np.asarray(weights, np.float64)
    sign = np.where(np.sum(jr * jr[:, :1], -1) < 0, -1.0, 1.0)
    br = np.sum((w * sign)[..., None] * jr, 1)
    bd = np.sum((w * sign)[..., None] * jd, 1)
    n = np.linalg.norm(br, axis=-1, keepdims=True)
    br, bd = br / n, bd / n
    ps = np.einsum("vk,vkij,vj->vi", w, jp, np.asarray(positions, np.float64))
    conj = br * np.array([1.0, -1.0, -1.0, -1.0])
    trans = 2.0 * qmul(bd, conj)[:, 1:]
    return qrot(br, ps) + trans


