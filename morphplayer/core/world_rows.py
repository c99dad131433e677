"""FK of a few joint rows (:func:`chain_world`): what the contacts step and
the retarget's statistics (:func:`.body_height.pose_heights`) read, level by
level in numpy or in one compiled pass (:func:`.plant_kernels.chain_fk`),
the same bits either way.  Its own module so that :mod:`.body_height` can use
it without importing the contacts (which import the retarget)."""
from __future__ import annotations

import numpy as np

from .plant_kernels import kernel
from .quat import qchain_step_cm
from .skeleton import Skeleton

__all__ = ["chain_world"]


def chain_world(skel: Skeleton, local_rot, root_pos, local_pos, joints):
    """World rotations ``(4, n, F)`` and positions ``(3, n, F)`` (component
    major, as :func:`.fk.fk` lays them out) of ``joints`` and their ancestors:
    ``(W, P, order, slot)``, ``order (n,)`` the joints of the rows, ``slot
    (J,)`` each joint's row (-1 if not computed).

    FK of the few joints contacts need (a limb's chain and the spine above
    it): the rows are sorted by depth, so each level is one contiguous run
    and one :func:`.quat.qchain_step_cm` call, FK's own step, so the result
    equals :func:`.fk.fk` to rounding.  Once :func:`.plant_kernels.warm_up`
    has compiled it, the same loop runs compiled in one call (equal to the
    numpy path to rounding).  Animated scale is not read (the retarget's
    output has none)."""
    par = skel.parents
    need = np.zeros(skel.num_joints, bool)
    need[np.asarray(joints, np.int64)] = True
    need |= skel.ancestors()[:, need].any(axis=1)
    idx = np.nonzero(need)[0]
    order = idx[np.lexsort((idx, skel.depth[idx]))]    # by depth, then index: the root first
    slot = np.full(skel.num_joints, -1, np.int64)
    slot[order] = np.arange(len(order))
    F = root_pos.shape[0]
    n = len(order)
    fn = kernel()
    if fn is not None and F:  # compiled: the same products, one pass (.plant_kernels)
        W = np.empty((4, n, F))
        P = np.empty((3, n, F))
        T = skel.offsets[None] if local_pos is None else local_pos
        ps = slot[par[order]]
        ps[0] = 0
        c = lambda x: np.asarray(x, np.float64)  # noqa: E731 - any strides, read-only taken as is
        fn(c(local_rot), c(root_pos), c(T), local_pos is not None, order.astype(np.int64), ps, W, P)
        return W, P, order, slot
    L = np.asarray(local_rot).transpose(2, 1, 0)[:, order]   # (4, n, F): one gather
    if local_pos is None:
        T = np.broadcast_to(skel.offsets[order].T[:, :, None], (3, n, F))
    else:
        T = np.asarray(local_pos).transpose(2, 1, 0)[:, order]
    W = np.empty((4, n, F))
    P = np.empty((3, n, F))
    W[:, 0], P[:, 0] = L[:, 0], np.asarray(root_pos).T
    depth = skel.depth[order]
    starts = np.searchsorted(depth, np.arange(1, int(depth[-1]) + 2))
    for d in range(len(starts) - 1):
        lo, hi = int(starts[d]), int(starts[d + 1])
        if hi > lo:
            qchain_step_cm(W, P, L, T, slot[par[order[lo:hi]]], slice(lo, hi))
    return W, P, order, slot
