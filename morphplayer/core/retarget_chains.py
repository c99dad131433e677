"""Walking root-first joint chains, and the target's IK effectors as the
transfer places them (:mod:`.retarget`, :meth:`~.retarget.Retargeter._place`).

``chain_world`` and friends form the world rotation (and position) of the
last joint of one path only (not the whole skeleton's FK): the transfer needs
them for a few legs.  Arrays are ``(N, 4)`` quaternions ``w, x, y, z`` and
``(N, 3)`` positions.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .body_height import body_and_rig
from .correspondence import ancestor_matrix
from .quat import qconj, qidentity, qmul, qmul1, qrot, qrot3
from .skeleton import Skeleton


def chain_world(skel: Skeleton, local_rot, root_pos, local_pos, chain):
    """World rotation ``(N, 4)`` and position ``(N, 3)`` of the last joint of
    ``chain`` (a root-first path), walking only that path."""
    R = local_rot[:, chain[0]]
    P = np.array(np.broadcast_to(root_pos, (local_rot.shape[0], 3)), dtype=np.float64)
    for j in chain[1:]:
        off = skel.offsets[j] if local_pos is None else local_pos[:, j]
        P = P + qrot(R, off)
        R = qmul(R, local_rot[:, j])
    return R, P


def chain_world_cached(skel: Skeleton, local_rot, root_pos, local_pos, chain, world: dict):
    """As :func:`chain_world` (``local_pos`` given), keeping every joint's result in
    ``world`` so that chains sharing a stem walk it once."""
    k = len(chain)
    while k > 0 and chain[k - 1] not in world:
        k -= 1
    if k == 0:
        j = chain[0]
        world[j] = (local_rot[:, j], np.broadcast_to(np.asarray(root_pos, np.float64), (local_rot.shape[0], 3)))
        k = 1
    R, P = world[chain[k - 1]]
    for j in chain[k:]:
        P = P + qrot3(R, local_pos[:, j])
        R = qmul(R, local_rot[:, j])
        world[j] = (R, P)
    return R, P


def chain_rot(local_rot, chain):
    """World rotation ``(N, 4)`` of the last joint of ``chain`` (root-first)."""
    R = local_rot[:, chain[0]]
    for j in chain[1:]:
        R = qmul(R, local_rot[:, j])
    return R


@dataclass(frozen=True)
class Effector:
    """A target IK effector (:func:`.ik_rig.find_ik_rig`) as the transfer places it."""
    e: int                 # the effector joint
    c: int                 # the last joint of the leg it belongs at the end of
    off_ec: np.ndarray     # (3,) the chain's end (c's end site) in c's frame: where e goes
    rot_ec: np.ndarray     # (4,) e's rest rotation in c's frame (unpaired e stays rigid with c)
    paired: bool           # a paired e keeps its transferred rotation
    chain_c: tuple         # root-first paths to c and to e's parent
    chain_p: tuple
    sub: np.ndarray        # e and its descendants
    carried: tuple         # ((paired joint j, C_j), ...) below e's rigid part, C_j: e's frame to j's parent's


def ik_effectors(T: Skeleton, mapped) -> tuple:
    rig = body_and_rig(T)[1]
    if not rig:
        return ()
    wr, wp = T.rest_world()
    anc = ancestor_matrix(T)
    out = []
    for e, c in rig.effectors.items():
        sub = np.concatenate([[e], np.nonzero(anc[e])[0]]).astype(np.int64)
        # at the chain's end site (the rig's rest gap, a rounding, is not kept)
        carried, region = [], {e: qidentity()}
        for k in sub[1:].tolist():
            p = int(T.parents[k])
            if p in region:
                if mapped[k]:
                    carried.append((k, region[p]))
                else:
                    region[k] = qmul1(region[p], T.rest_rot[k])
        out.append(Effector(e, c, rig.end[e], qmul(qconj(wr[c]), wr[e]),
                             bool(mapped[e]), root_chain(T, c), root_chain(T, int(T.parents[e])), sub, tuple(carried)))
    return tuple(out)


def root_chain(skel: Skeleton, j: int) -> tuple:
    c = [j]
    while skel.parents[c[-1]] >= 0:
        c.append(int(skel.parents[c[-1]]))
    return tuple(reversed(c))
