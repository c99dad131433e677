"""The morph's skinning and shrink: each character's skinning matrices on the
meta-skeleton and the uniform scale ``sigma`` of its parts (paper 4).

Per character (its mesh's joints, each a meta joint) a skinning matrix is
``world(m) * inv(q) * scale(sigma) * inverse_bind``: the joint's meta world
transform back in the character's own local frame, scaled *uniformly* by
``sigma``: 1 on its own side and ``rho`` on the other, ``rho`` = (rest
length on the other side of the meta path to the joint's children, else of
its own incoming bone, else of its end sites -- its partner's on the other
side) / (the same on its own side), 0 for a one-side joint with no length at
all, its parent's for a paired one; ``sigma = lerp(1, rho, w)`` for A,
``lerp(rho, 1, w)`` for B.  A part that exists on one side only has
``rho = 0``: it shrinks to a point as it vanishes (a uniform scale, unlike a
stretch along the bone, takes its thickness too).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..fk import world_matrices
from ..meta_skeleton import MetaSkeleton
from ..quat import qconj

__all__ = ["SkinTables", "skin_tables", "stretch_ratio"]


@dataclass
class SkinTables:
    """Both sides' skinned joints, stacked A then B (``K = K_A + K_B``).

    skins: per side ``(joints (K_s,), inverse_bind (K_s, 4, 4))`` as used;
    K: ``[K_A, K_B]``; nodes ``(K,)``: each skinned joint's meta joint in
    the breadth-first order; C ``(K, 4, 4)``: ``inv(q) * inverse_bind``, the
    constant right factor of each skinning matrix; sig0, sig1 ``(K,)``:
    ``sigma = sig0 + w * sig1``; rho: per side ``(K_s,)`` the other side's
    scale of each skinned joint.
    """
    skins: list
    K: list
    nodes: np.ndarray
    C: np.ndarray
    sig0: np.ndarray
    sig1: np.ndarray
    rho: list


def skin_tables(meta: MetaSkeleton, skins, rank) -> SkinTables:
    """The :class:`SkinTables` of ``skins`` -- per side ``(joints (K_s,),
    inverse_bind (K_s, 4, 4))`` or None (every joint, the rest pose as bind
    pose) -- on ``meta``, ``rank (M,)`` the breadth-first index of each meta
    joint (:class:`.layout.TreeLayout`)."""
    out_skins = []
    sk_nodes, C, rho = [], [], []
    for s, sk in enumerate(skins):
        skel = (meta.a, meta.b)[s]
        if sk is None:
            joints = np.arange(skel.num_joints)
            wr, wp = skel.rest_world()
            ib = np.linalg.inv(world_matrices(wr, wp))
        else:
            joints, ib = np.asarray(sk[0], np.int64), np.asarray(sk[1], np.float64)
            if ib.shape != (joints.shape[0], 4, 4):
                raise ValueError(f"inverse_bind has shape {ib.shape} for {joints.shape[0]} joints")
        out_skins.append((joints, ib))
        nodes = meta.node_of(s)[joints]
        qinv = qconj(meta.q[s, nodes])
        C.append(np.einsum("kij,kjl->kil", world_matrices(qinv, np.zeros((len(nodes), 3))), ib))
        sk_nodes.append(rank[nodes])
        rho.append(stretch_ratio(meta, s)[joints])
    K = [len(n) for n in sk_nodes]
    return SkinTables(skins=out_skins, K=K, nodes=np.concatenate(sk_nodes), C=np.concatenate(C),
                      sig0=np.concatenate([np.ones(K[0]), rho[1]]),
                      sig1=np.concatenate([rho[0] - 1.0, 1.0 - rho[1]]), rho=rho)


def stretch_ratio(meta: MetaSkeleton, s: int) -> np.ndarray:
    """``rho (J_s,)`` per joint of side ``s`` (module docstring): the other side's
    rest length of the meta path to the joint's side-``s`` children over its own;
    for a joint without such bones, the same for its incoming bone; then its
    end sites (the partner's on the other side; none for a one-side joint);
    last, 0 for a one-side joint and its parent's ``rho`` for a paired one (1
    at a root)."""
    skel = meta.side_skeleton(s)
    oskel = meta.side_skeleton(1 - s)
    node = meta.node_of(s)
    par = meta.parents
    own, other = meta.length[s], meta.length[1 - s]
    eps = 1e-9 * max(skel.size(), 1e-9)

    def path(n_from, n_to):
        """Meta joints on the path ``(n_from, n_to]``."""
        out = []
        while n_to != n_from and n_to >= 0:
            out.append(n_to)
            n_to = par[n_to]
        return out

    def ends(sk, j):
        return float(np.linalg.norm(sk.end_offsets[sk.end_parents == j], axis=-1).sum())

    J = skel.num_joints
    rho = np.ones(J)
    for j in range(J):  # build-time, O(J * depth)
        partner = meta.joint[1 - s, node[j]]
        kids = np.nonzero(skel.parents == j)[0]
        num = den = 0.0
        for c in kids:
            p = path(node[j], node[c])
            num += other[p].sum()
            den += own[p].sum()
        if den > eps:
            rho[j] = num / den
            continue
        pj = skel.parents[j]
        if pj >= 0:
            p = path(node[pj], node[j])
            if own[p].sum() > eps:
                rho[j] = other[p].sum() / own[p].sum()
                continue
        e_own = ends(skel, j)
        e_other = ends(oskel, partner) if partner >= 0 else 0.0
        if e_own > eps and (partner < 0 or e_other > eps):
            rho[j] = e_other / e_own
        elif partner < 0:
            rho[j] = 0.0
        elif pj >= 0:
            rho[j] = rho[pj]
    return rho
