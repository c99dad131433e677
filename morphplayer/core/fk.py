"""Forward kinematics, vectorised over frames (and any other leading axes).

The hierarchy is walked one *depth level* at a time (levels precomputed by
``Skeleton``): every joint of a level is updated at once with fancy indexing,
so a 31-joint CMU skeleton costs ~10 numpy passes regardless of frame count,
and there is no Python loop over frames x joints.
"""
from __future__ import annotations

import numpy as np

from .skeleton import Skeleton
from .transforms import compose_trs, qrot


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

    Internally the data is laid out component-major, ``(4, J, N)`` with the
    leading axes flattened to N: each level then works on contiguous rows,
    which is ~3x faster than gathering ``[..., lvl, :]`` from ``(N, J, 4)``.
    """
    local_rot = np.asarray(local_rot, dtype=np.float64)
    lead = local_rot.shape[:-2]
    J = skel.num_joints
    if local_rot.shape[-2:] != (J, 4):
        raise ValueError(f"local_rot has shape {local_rot.shape}, expected (..., {J}, 4)")
    N = int(np.prod(lead)) if lead else 1
    L = np.ascontiguousarray(local_rot.reshape(N, J, 4).transpose(2, 1, 0))  # (4, J, N)
    if local_pos is None:
        T = np.broadcast_to(skel.offsets.T[:, :, None], (3, J, N))
    else:
        T = np.ascontiguousarray(np.broadcast_to(np.asarray(local_pos, np.float64), lead + (J, 3))
                                 .reshape(N, J, 3).transpose(2, 1, 0))
    R = np.empty((4, J, N))
    P = np.empty((3, J, N))
    R[:, 0] = L[:, 0]
    P[:, 0] = np.broadcast_to(np.asarray(root_pos, np.float64), lead + (3,)).reshape(N, 3).T
    par = skel.parents
    for lvl in skel.levels:
        p = par[lvl]
        if lvl.size == 1 or (lvl[-1] - lvl[0] + 1 == lvl.size):
            sl = slice(int(lvl[0]), int(lvl[-1]) + 1)  # contiguous run: a view, no gather
        else:
            sl = lvl
        aw, ax, ay, az = R[0, p], R[1, p], R[2, p], R[3, p]
        bw, bx, by, bz = L[0, sl], L[1, sl], L[2, sl], L[3, sl]
        R[0, sl] = aw * bw - ax * bx - ay * by - az * bz
        R[1, sl] = aw * bx + ax * bw + ay * bz - az * by
        R[2, sl] = aw * by - ax * bz + ay * bw + az * bx
        R[3, sl] = aw * bz + ax * by - ay * bx + az * bw
        # v' = v + 2w (u x v) + 2 u x (u x v), u = parent's vector part
        vx, vy, vz = T[0, sl], T[1, sl], T[2, sl]
        tx = 2.0 * (ay * vz - az * vy)
        ty = 2.0 * (az * vx - ax * vz)
        tz = 2.0 * (ax * vy - ay * vx)
        P[0, sl] = P[0, p] + vx + aw * tx + (ay * tz - az * ty)
        P[1, sl] = P[1, p] + vy + aw * ty + (az * tx - ax * tz)
        P[2, sl] = P[2, p] + vz + aw * tz + (ax * ty - ay * tx)
    if out is None:
        # Transposed views, not copies: the ``(..., J, 4)`` shape callers
        # expect over the component-major buffers (a third of FK's time was
        # these two copies).  numpy, the GPU uploads (``astype``/``tobytes``)
        # and slicing all take any strides.
        return (R.transpose(2, 1, 0).reshape(lead + (J, 4)),
                P.transpose(2, 1, 0).reshape(lead + (J, 3)))
    world_rot, world_pos = out
    world_rot.reshape(N, J, 4)[...] = R.transpose(2, 1, 0)
    world_pos.reshape(N, J, 3)[...] = P.transpose(2, 1, 0)
    return world_rot, world_pos


def end_site_positions(skel: Skeleton, world_rot: np.ndarray, world_pos: np.ndarray) -> np.ndarray:
    """World positions ``(..., E, 3)`` of the end sites, from an FK result."""
    e = skel.end_parents
    return world_pos[..., e, :] + qrot(world_rot[..., e, :], skel.end_offsets)


def world_matrices(world_rot: np.ndarray, world_pos: np.ndarray) -> np.ndarray:
    """FK result to row-major ``(..., J, 4, 4)`` world matrices."""
    return compose_trs(world_pos, world_rot)


def motion_fk(motion):
    """FK of every frame of a :class:`Motion`: ``(F,J,4)``, ``(F,J,3)``."""
    return fk(motion.skeleton, motion.local_rot, motion.root_pos, motion.local_pos)
