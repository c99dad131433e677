"""Forward kinematics, vectorised over frames (and any other leading axes).

The hierarchy is walked one *depth level* at a time (levels precomputed by
``Skeleton``): every joint of a level is updated at once with fancy indexing,
so a 31-joint CMU skeleton costs ~10 numpy passes regardless of frame count,
and there is no Python loop over frames x joints.
"""
from __future__ import annotations

import numpy as np

from .skeleton import Skeleton
from .transforms import qmul, qrot, quat_to_mat3


def fk(skel: Skeleton, local_rot: np.ndarray, root_pos: np.ndarray,
       local_pos: np.ndarray | None = None, out: tuple | None = None):
    """World rotations and positions of every joint.

    local_rot: ``(..., J, 4)`` wxyz local rotations (absolute, not relative to rest).
    root_pos:  ``(..., 3)`` root translation (replaces the root's offset).
    local_pos: optional ``(..., J, 3)`` per-joint translations replacing the
               rest offsets (animated translations, meta-skeleton bone lengths);
               its root entry is ignored in favour of ``root_pos``.
    out:       optional ``(world_rot (..., J, 4), world_pos (..., J, 3))`` buffers.

    Returns ``(world_rot (..., J, 4), world_pos (..., J, 3))``.
    """
    local_rot = np.asarray(local_rot, dtype=np.float64)
    lead = local_rot.shape[:-2]
    J = skel.num_joints
    if local_rot.shape[-2:] != (J, 4):
        raise ValueError(f"local_rot has shape {local_rot.shape}, expected (..., {J}, 4)")
    if out is None:
        world_rot = np.empty(lead + (J, 4))
        world_pos = np.empty(lead + (J, 3))
    else:
        world_rot, world_pos = out
    trans = skel.offsets if local_pos is None else np.asarray(local_pos, dtype=np.float64)
    world_rot[..., 0, :] = local_rot[..., 0, :]
    world_pos[..., 0, :] = root_pos
    par = skel.parents
    for lvl in skel.levels:
        p = par[lvl]
        pr = world_rot[..., p, :]
        world_rot[..., lvl, :] = qmul(pr, local_rot[..., lvl, :])
        world_pos[..., lvl, :] = world_pos[..., p, :] + qrot(pr, trans[..., lvl, :])
    return world_rot, world_pos


def end_site_positions(skel: Skeleton, world_rot: np.ndarray, world_pos: np.ndarray) -> np.ndarray:
    """World positions ``(..., E, 3)`` of the end sites, from an FK result."""
    e = skel.end_parents
    return world_pos[..., e, :] + qrot(world_rot[..., e, :], skel.end_offsets)


def world_matrices(world_rot: np.ndarray, world_pos: np.ndarray) -> np.ndarray:
    """FK result to row-major ``(..., J, 4, 4)`` world matrices."""
    m = np.zeros(world_rot.shape[:-1] + (4, 4))
    m[..., :3, :3] = quat_to_mat3(world_rot)
    m[..., :3, 3] = world_pos
    m[..., 3, 3] = 1.0
    return m


def motion_fk(motion):
    """FK of every frame of a :class:`Motion`: ``(F,J,4)``, ``(F,J,3)``."""
    return fk(motion.skeleton, motion.local_rot, motion.root_pos, motion.local_pos)
