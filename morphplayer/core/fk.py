"""Forward kinematics, vectorised over frames (and any other leading axes).

The hierarchy is walked one *depth level* at a time (levels precomputed by
``Skeleton``): every joint of a level is updated at once with fancy indexing,
so a 31-joint CMU skeleton costs ~10 numpy passes regardless of frame count,
and there is no Python loop over frames x joints.
"""
from __future__ import annotations

from typing import Protocol

import numpy as np

from .quat import qchain_step_cm, qrot, quat_to_mat3
from .transforms import compose_trs


class Hierarchy(Protocol):
    """What FK reads of a skeleton (a :class:`~morphplayer.core.skeleton.Skeleton`
    is one): FK sits below the skeleton type, which uses it for its rest pose.

    ``parents (J,)`` with ``parents[0] == -1``; ``levels``: index arrays of the
    joints at each depth below the root, in order; ``offsets (J,3)`` rest
    offsets in the parent's frame; ``end_parents (E,)`` and ``end_offsets
    (E,3)`` the end sites.
    """
    parents: np.ndarray
    offsets: np.ndarray
    end_parents: np.ndarray
    end_offsets: np.ndarray
    levels: tuple[np.ndarray, ...]

    @property
    def num_joints(self) -> int: ...


def _batch(skel, local_rot):
    """``(local_rot float64, lead shape, J, N)``: the rotations checked against
    the skeleton, with the batch's leading shape and its size."""
    local_rot = np.asarray(local_rot, dtype=np.float64)
    lead = local_rot.shape[:-2]
    J = skel.num_joints
    if local_rot.shape[-2:] != (J, 4):
        raise ValueError(f"local_rot has shape {local_rot.shape}, expected (..., {J}, 4)")
    return local_rot, lead, J, (int(np.prod(lead)) if lead else 1)


def fk(skel: Hierarchy, local_rot: np.ndarray, root_pos: np.ndarray,
       local_pos: np.ndarray | None = None, out: tuple | None = None,
       local_scale: np.ndarray | None = None):
    """World rotations and positions of every joint.

    local_rot: ``(..., J, 4)`` wxyz local rotations (absolute, not relative to rest).
    root_pos:  ``(..., 3)`` root translation (replaces the root's offset).
    local_pos: optional ``(..., J, 3)`` per-joint translations replacing the
               rest offsets (animated translations, meta-skeleton bone lengths);
               its root entry is ignored in favour of ``root_pos``.
    out:       optional ``(world_rot (..., J, 4), world_pos (..., J, 3))`` buffers.
    local_scale: optional ``(..., J, 3)`` animated scale of each joint's frame
               (see :class:`~morphplayer.core.motion.Motion`); it moves the
               children (exactly, non-uniform too).  None (the usual case)
               takes the rigid path below unchanged.

    Returns ``(world_rot (..., J, 4), world_pos (..., J, 3))``.  With a
    scale, ``world_rot`` stays the product of the local rotations (the
    frames' orientation, exact for uniform scales); the full affine frames,
    which skinning needs, come from :func:`fk_affine`.

    Internally the data is laid out component-major, ``(4, J, N)`` with the
    leading axes flattened to N: each level then works on contiguous rows,
    which is ~3x faster than gathering ``[..., lvl, :]`` from ``(N, J, 4)``.
    """
    if local_scale is not None:
        wr, wp, _ = fk_affine(skel, local_rot, root_pos, local_pos, local_scale)
        if out is None:
            return wr, wp
        out[0][...] = wr
        out[1][...] = wp
        return out
    local_rot, lead, J, N = _batch(skel, local_rot)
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
        qchain_step_cm(R, P, L, T, p, sl)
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


def fk_affine(skel: Hierarchy, local_rot: np.ndarray, root_pos: np.ndarray,
              local_pos: np.ndarray | None = None, local_scale: np.ndarray | None = None):
    """FK with each joint's frame scaled: ``(world_rot (..., J, 4),
    world_pos (..., J, 3), world_lin (..., J, 3, 3))``.

    A joint's local transform is glTF's ``T(t) R(q) S(s)``: its world linear
    part is ``A_j = A_parent @ R_j @ diag(s_j)`` and a child sits at
    ``p_c = p_j + A_j @ t_c``.  ``world_lin`` is ``A`` (rotation times scale,
    sheared where a non-uniform scale meets a rotation below it), so
    ``[A_j | p_j]`` is the joint's exact affine world matrix; ``world_rot`` is
    the product of the rotations alone.  local_scale None means all ones.

    Level by level over ``(..., level joints, 3, 3)`` blocks: one batched
    matmul per level, no loop over frames (this path is only taken by clips that
    animate scale).
    """
    local_rot, lead, J, N = _batch(skel, local_rot)
    wr, _ = fk(skel, local_rot, root_pos, local_pos)   # rotations: the rigid path's, unchanged
    q = local_rot.reshape(N, J, 4)
    M = quat_to_mat3(q)                                   # (N, J, 3, 3) local rotations
    if local_scale is not None:
        s = np.broadcast_to(np.asarray(local_scale, np.float64), lead + (J, 3)).reshape(N, J, 3)
        M = M * s[:, :, None, :]                          # R @ diag(s): scale the columns
    T = (np.broadcast_to(skel.offsets, (N, J, 3)) if local_pos is None else
         np.broadcast_to(np.asarray(local_pos, np.float64), lead + (J, 3)).reshape(N, J, 3))
    A = np.empty((N, J, 3, 3))
    P = np.empty((N, J, 3))
    A[:, 0] = M[:, 0]
    P[:, 0] = np.broadcast_to(np.asarray(root_pos, np.float64), lead + (3,)).reshape(N, 3)
    par = skel.parents
    for lvl in skel.levels:
        p = par[lvl]
        Ap = A[:, p]
        P[:, lvl] = P[:, p] + np.matmul(Ap, T[:, lvl, :, None])[..., 0]
        A[:, lvl] = np.matmul(Ap, M[:, lvl])
    return wr, P.reshape(lead + (J, 3)), A.reshape(lead + (J, 3, 3))


def fk_single(skel: Hierarchy, local_rot: np.ndarray, root_pos: np.ndarray):
    """:func:`fk` of one pose, ``local_rot (J, 4)``, ``root_pos (3,)``, on
    Python floats, joint by joint in parent order: ``(world_rot (J, 4),
    world_pos (J, 3), end sites (E, 3))``, the same bits as :func:`fk` then
    :func:`end_site_positions` (each product and sum is
    :func:`~.quat.qchain_step_cm`'s / :func:`~.quat.qrot`'s, in their order;
    IEEE rounds a float op as numpy's elementwise loops do).

    Why: a skeleton's rest pose is one frame, where :func:`fk`'s ~40 numpy
    calls a depth level (~1 ms a 31-joint skeleton) cost ten times the
    arithmetic; every first sight of a skeleton pays it.  The two joint
    arrays come back as :func:`fk`'s do, transposed views of component-major
    ``(4, J)`` / ``(3, J)`` buffers (the same strides, so any BLAS product
    of them takes the same path)."""
    J = skel.num_joints
    L = np.asarray(local_rot, np.float64).reshape(J, 4).tolist()
    T = np.asarray(skel.offsets, np.float64).tolist()
    par = skel.parents.tolist()
    R = [None] * J
    P = [None] * J
    R[0] = tuple(L[0])
    P[0] = tuple(np.asarray(root_pos, np.float64).reshape(3).tolist())
    for lvl in skel.levels:
        for j in lvl.tolist():
            p = par[j]
            aw, ax, ay, az = R[p]
            bw, bx, by, bz = L[j]
            R[j] = (aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                    aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw)
            vx, vy, vz = T[j]
            tx = 2.0 * (ay * vz - az * vy)
            ty = 2.0 * (az * vx - ax * vz)
            tz = 2.0 * (ax * vy - ay * vx)
            px, py, pz = P[p]
            P[j] = (px + vx + aw * tx + (ay * tz - az * ty), py + vy + aw * ty + (az * tx - ax * tz),
                    pz + vz + aw * tz + (ax * ty - ay * tx))
    ends = []
    for e, (v0, v1, v2) in zip(skel.end_parents.tolist(), np.asarray(skel.end_offsets, np.float64).tolist()):
        w, x, y, z = R[e]
        t0, t1, t2 = 2.0 * (y * v2 - z * v1), 2.0 * (z * v0 - x * v2), 2.0 * (x * v1 - y * v0)
        p0, p1, p2 = P[e]
        ends.append((p0 + (v0 + w * t0 + (y * t2 - z * t1)), p1 + (v1 + w * t1 + (z * t0 - x * t2)),
                     p2 + (v2 + w * t2 + (x * t1 - y * t0))))
    wr = np.array(list(zip(*R)), np.float64).reshape(4, J).T
    wp = np.array(list(zip(*P)), np.float64).reshape(3, J).T
    return wr, wp, np.array(ends, np.float64).reshape(len(ends), 3)


def end_site_positions(skel: Hierarchy, world_rot: np.ndarray, world_pos: np.ndarray) -> np.ndarray:
    """World positions ``(..., E, 3)`` of the end sites, from an FK result."""
    e = skel.end_parents
    return world_pos[..., e, :] + qrot(world_rot[..., e, :], skel.end_offsets)


def world_matrices(world_rot: np.ndarray, world_pos: np.ndarray) -> np.ndarray:
    """FK result to row-major ``(..., J, 4, 4)`` world matrices."""
    return compose_trs(world_pos, world_rot)


def motion_fk(motion):
    """FK of every frame of a :class:`Motion`: ``(F,J,4)``, ``(F,J,3)`` (its
    animated scale, where it has one, moves the joints)."""
    return fk(motion.skeleton, motion.local_rot, motion.root_pos, motion.local_pos,
              local_scale=motion.local_scale)
