"""A clip played on its own: looping poses that keep travelling, and the
skinning matrices of a mesh bound to them.

What a figure that is not morphing shows (the single-clip scenes of
:mod:`morphplayer.io.clip_scene`, drawn by :mod:`morphplayer.render.scene`).
Shapes: ``times (T,)`` seconds; results ``(T, J, ...)`` in the motion's
joint order; quaternions ``w, x, y, z``.
"""
from __future__ import annotations

import numpy as np

from .fk import fk, fk_affine
from .skinning import affine_from_linear, skinning_matrices, skinning_matrices_from_world


def clip_poses(motion, times: np.ndarray, offset=0.0):
    """``(world_rot, world_pos, world_lin | None)`` ``(T, J, ...)`` of ``motion``
    at ``times``, ``offset (3,)`` added to the root (``world_lin`` only where the
    clip animates scale).

    The clip loops; a clip that travels (a walk) keeps travelling: each loop
    adds the clip's horizontal root displacement, so the figure walks on
    instead of jumping back."""
    m = motion
    D = m.duration
    if D > 0:
        n = np.floor(times / D)
        local_t = times - n * D
    else:
        n, local_t = np.zeros_like(times), np.zeros_like(times)
    lr, rp, lp = m.sample(local_t)
    step = m.root_pos[-1] - m.root_pos[0]
    step[1] = 0.0
    rp = rp + n[:, None] * step + offset
    ls = m.sample_scale(local_t)
    if ls is None:
        return fk(m.skeleton, lr, rp, lp) + (None,)
    return fk_affine(m.skeleton, lr, rp, lp, ls)


def clip_skin(mesh, joint_map: np.ndarray, wr, wp, lin):
    """Skinning matrices ``(T, J_mesh, 4, 4)`` of ``mesh`` (``joint_map``: the
    motion joint of each mesh joint) from a :func:`clip_poses` result (affine
    where the clip animates scale, so the mesh scales as the file says)."""
    j = joint_map
    if lin is None:
        return skinning_matrices(wr[:, j], wp[:, j], mesh.inverse_bind)
    return skinning_matrices_from_world(affine_from_linear(lin[:, j], wp[:, j]), mesh.inverse_bind)


def mesh_root(mesh, skin: np.ndarray) -> np.ndarray:
    """``(T, 3)``: where the root joint of ``mesh`` (joint 0 of its skeleton) is
    posed by skinning matrices ``skin (T, J_mesh, 4, 4)``: the matrix applied
    to its bind position (the point a following camera tracks)."""
    bind0 = np.linalg.inv(mesh.inverse_bind[0])[:3, 3]
    return skin[:, 0, :3, :3] @ bind0 + skin[:, 0, :3, 3]
