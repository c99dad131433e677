"""The body of a skeleton and its heights: what retargeting measures on poses.

The *body root* (the pelvis: the first joint from the root with two or more
children, not counting IK effectors and poles) and the body below it; the
lowest point of each pose's body; the hip height (median of the body root's
height above that lowest point); and a Y-only FK (:func:`pose_heights`) that
gives those heights for many poses at a fraction of full FK's cost (same
formulas as :func:`.fk.fk`, summed in another order: equal to round-off).
Used by :mod:`.retarget` (root translation, DESIGN.md), the contacts, the
joint limits and the frame matching.  Per-skeleton constants are cached per
Skeleton object, which is immutable.
"""
from __future__ import annotations

import weakref

import numpy as np

from .correspondence import ancestor_matrix
from .ik_rig import find_ik_rig
from .motion import Motion
from .world_rows import chain_world
from .quat import qrot_y_cm
from .skeleton import Skeleton


_BODY = weakref.WeakKeyDictionary()  # Skeleton -> (body root, IK rig), skeletons are immutable


def body_and_rig(skel: Skeleton):
    """``(body root, IK rig)`` of ``skel`` (:func:`.ik_rig.find_ik_rig`), cached."""
    r = _BODY.get(skel)
    if r is None:
        rig = find_ik_rig(skel)
        control = set(rig.effectors) | set(rig.poles)
        j = 0
        while True:
            kids = [k for k in np.nonzero(skel.parents == j)[0].tolist() if k not in control]
            if len(kids) != 1:
                j = j if len(kids) >= 2 else 0
                break
            j = kids[0]
        r = _BODY[skel] = (j, rig)
    return r


def body_root(skel: Skeleton) -> int:
    """The pelvis: first joint from the root with two or more children (0 for a
    chain), not counting IK effectors and poles (:mod:`.ik_rig`), which hang
    from a rig's floor-level root but are no part of its body."""
    return body_and_rig(skel)[0]


def body_mask(skel: Skeleton):
    """Joints ``(J,)`` and end sites ``(E,)`` of the body: the body root and below,
    and the IK effectors (feet hanging from the root) with their subtrees.

    Joints above the pelvis (a glTF or Unreal root on the floor, which carries
    no geometry) are not part of the body and must not count as its lowest point.
    """
    r, rig = body_and_rig(skel)
    if r == 0:
        return np.ones(skel.num_joints, bool), np.ones(skel.end_parents.shape[0], bool)
    anc = ancestor_matrix(skel)
    below = anc[r].copy()
    below[r] = True
    for e in rig.effectors:
        below[e] = True
        below |= anc[e]
    return below, below[skel.end_parents]


def lowest_points(skel: Skeleton, world_rot: np.ndarray, world_pos: np.ndarray) -> np.ndarray:
    """Lowest Y ``(...,)`` of each pose's body joints and end sites, from an FK
    result (the body: the body root and its descendants, see :func:`body_root`)."""
    from .fk import end_site_positions
    jm, em = body_mask(skel)
    y = world_pos[..., jm, 1]
    if em.any():
        ends = end_site_positions(skel, world_rot, world_pos)[..., em, 1]
        y = np.concatenate([y, ends], axis=-1)
    return y.min(axis=-1)


def hip_height(motion: Motion) -> float:
    """DESIGN.md's hip height over every frame: median of the body root's height
    above the body's lowest joint or end site (:func:`lowest_points`)."""
    from .fk import motion_fk
    wr, wp = motion_fk(motion)
    return float(np.median(wp[:, body_root(motion.skeleton), 1] - lowest_points(motion.skeleton, wr, wp)))




_STATS = weakref.WeakKeyDictionary()  # Skeleton -> height_tables (skeletons are immutable)


def height_tables(skel: Skeleton):
    """Per-skeleton constants of :func:`pose_heights`: the body's joints and
    end sites, the body root, each joint's root-first chain, the joints in
    order; computed once per skeleton."""
    tab = _STATS.get(skel)
    if tab is None:
        tab = _STATS[skel] = _height_tables_new(skel)
    return tab


def _height_tables_new(skel: Skeleton):
    J = skel.num_joints
    jm, em = body_mask(skel)
    e = skel.end_parents[em]
    eoff = skel.end_offsets[em].T[:, :, None]
    chains = []  # root-first path to each joint (as root_chain)
    for j, p in enumerate(skel.parents.tolist()):
        chains.append((j,) if p < 0 else chains[p] + (j,))
    return dict(jm=np.nonzero(jm)[0], e=e, root=body_root(skel), eoff=eoff, chains=tuple(chains),
                order=np.arange(J, dtype=np.int64))


def pose_heights(skel: Skeleton, tab, local_rot, root_y, local_pos=None, ik=()):
    """Heights of the poses ``(N, J, 4)`` (root heights ``root_y (N,)``):
    ``(Y (J, N) of the joints, body root height above the body's lowest joint
    or end site (N,), that lowest point (N,))``: the numbers :func:`.fk.fk`
    and :func:`lowest_points` give, to round-off (same formulas, other order).
    The rotations and heights are :func:`.world_rows.chain_world`'s FK of
    every joint (its compiled pass once :func:`.plant_kernels.warm_up` is
    done, else its numpy levels: the same bits either way): each joint's Y
    its parent's plus its own term, where this function once summed its
    ancestors' terms by one matmul (BLAS's order), so heights differ from
    that by round-off (~1e-16 of the figure's size).
    """
    N, J = local_rot.shape[:2]
    rp = np.zeros((N, 3))
    rp[:, 1] = root_y
    W, P, order, slot = chain_world(skel, local_rot, rp, local_pos, tab["order"])
    if np.array_equal(order, tab["order"]):  # already in joint order (no gather)
        R, Y = W, P[1]
    else:
        R, Y = W[:, slot], P[1][slot]
    for fx in ik:  # IK effectors sit at their leg's end (:meth:`.retarget.Retargeter._place`), their subtrees with them
        Y[fx.sub] += (Y[fx.c] + qrot_y_cm(R[:, fx.c], fx.off_ec)) - Y[fx.e]
    Yb = Y[tab["jm"]]
    e = tab["e"]
    if e.size:
        Yb = np.concatenate([Yb, Y[e] + qrot_y_cm(R[:, e], tab["eoff"])])
    low = Yb.min(axis=0)
    return Y, Y[tab["root"]] - low, low


def index_run(idx):
    """A slice for an ascending contiguous index run (a view, no gather), else the array."""
    idx = np.asarray(idx)
    if idx.size and idx[-1] - idx[0] + 1 == idx.size:
        return slice(int(idx[0]), int(idx[-1]) + 1)
    return idx
