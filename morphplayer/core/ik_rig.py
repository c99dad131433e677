"""IK-rooted effectors and poles in a rig, found from its rest geometry.

Game rigs exported from Blender often keep a foot out of its leg's chain: the
foot (or an IK control holding the hoof) hangs from the root or a control
bone, and the rig's IK solver pulls the leg after it.  The exported clips bake
that IK into the leg's rotations, but a clip *retargeted onto* such a rig has
no solver: the foot stays where its own parent puts it, away from the leg.
This module finds those joints so that retargeting can put them back at the
leg's end (:mod:`.retarget`), and so that correspondence can leave the
controls unpaired.

An *effector* is a joint ``e`` whose rest position coincides, within
``tol`` of the figure's size, with the end of a chain it is not part of:

- the chain ends at a joint ``c`` with no child joints, and its end is one of
  ``c``'s end sites (the tip the exporter wrote for the last bone);
- ``e`` is neither an ancestor nor a descendant of ``c``;
- ``e`` hangs from the root or a control bone: its parent is the body root
  (the pelvis-level joint, :func:`.retarget.body_root`: the first joint from
  the root with two or more children) or above it, and so above the chain;
  a spine segment or a face joint that happens to start where another
  chain's tip ends hangs from the body, not from the root;
- ``e``'s subtree is a chain (a foot and its toes, an IK control and its
  hoof), not a branching part of the body (a snake's mouth rig).

Each chain end takes its nearest such joint, and a joint is the effector of
one chain end at most (its nearest).  A *pole* is a joint with no child
joints, in no effector's chain, hanging from the top of an effector's chain
or above it (the top: the joint below where the effector's and the chain's
paths to the root meet), that lies outside the box of the other joints' rest
positions: the knee/elbow targets Blender's IK constraints aim the bend
plane at sit in front of the figure, away from the body, where no joint of
the body is (a childless helper inside the body, as a frog's tail stub, is
no pole).

A chain whose last joint has no end site (Quaternius' astronaut and mech
write none) has no recorded end; there ``e`` must lie on ``c``'s bone axis
(within ``tol``), at most :data:`MAX_REACH` times ``c``'s parent bone from
``c``, and that point is taken as the chain's end.  The bone axis is the one
signed axis of a joint's frame along which this file's bones run
(:func:`bone_axis`, read from its single-child joints: Blender's +Y); a
file with no such axis gets no effectors on ends without end sites.
"""
from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np

from .correspondence import ancestor_matrix
from .skeleton import Skeleton
from .quat import norm1
from .quat_tuple import qrot3t

__all__ = ["IKRig", "find_ik_rig", "bone_axis", "DEFAULT_TOL"]

DEFAULT_TOL = 0.01  # coincidence, relative to the figure's size (Skeleton.size())
# A chain end with no end site reaches at most this many parent-bone lengths
# along its axis (a shin is about as long as its thigh; a pole, in front of
# the knee, is off every axis of the shin anyway).
MAX_REACH = 2.5


@dataclass(frozen=True)
class IKRig:
    """Result of :func:`find_ik_rig`.

    - ``effectors``: ``{effector joint: chain joint}``, the chain joint being
      the last joint of the chain whose end the effector belongs at;
    - ``poles``: pole joints, ascending;
    - ``gap``: ``{effector joint: rest distance to its chain's end}``
      (in the skeleton's units; 0 for an exact rig);
    - ``end``: ``{effector joint: its chain's end, (3,) in the chain joint's
      frame}`` (the end site it coincides with).
    """
    effectors: dict
    poles: tuple
    gap: dict
    end: dict

    def __bool__(self) -> bool:
        return bool(self.effectors)


_RIGS = weakref.WeakKeyDictionary()  # Skeleton -> {tol: IKRig}; skeletons are immutable


def find_ik_rig(skel: Skeleton, tol: float = DEFAULT_TOL) -> IKRig:
    """IK effectors and poles of ``skel`` (see module docstring).  Computed
    once per skeleton and tolerance (the body reading, the alignment, the
    body root and the contacts each ask; treat the result as read-only)."""
    hit = _RIGS.setdefault(skel, {})
    rig = hit.get(float(tol))
    if rig is None:
        rig = hit[float(tol)] = _find_ik_rig(skel, tol)
        for v in rig.end.values():
            v.setflags(write=False)
    return rig


def _find_ik_rig(skel: Skeleton, tol: float) -> IKRig:
    J = skel.num_joints
    par = skel.parents
    if J < 3:
        return IKRig({}, (), {}, {})
    wr, wp = skel.rest_world()
    anc = ancestor_matrix(skel)  # anc[a, b]: a is a strict ancestor of b
    has_child = np.zeros(J, bool)
    has_child[par[1:]] = True
    ends = skel.rest_end_positions()  # the rest FK's end sites (the same formula, cached)
    lim = tol * skel.size()
    n_kids = np.bincount(par[1:], minlength=J)
    # a joint's subtree is a chain: it and every descendant have at most one child
    chain_sub = n_kids <= 1
    for j in range(J - 1, 0, -1):  # children come after parents: fold upwards
        chain_sub[par[j]] &= chain_sub[j]
    root = _body_root(par, n_kids)
    above_root = anc[:, root].copy()
    above_root[root] = True  # the body root itself, or one of its ancestors
    # candidate (distance, chain end c, joint e) for each end site of a childless joint
    cand = []
    joints = np.arange(1, J)
    wp_j = wp[1:]
    free = above_root[par[1:]] & chain_sub[1:]  # what every candidate below asks of the joint
    for k, c in enumerate(skel.end_parents.tolist()):
        if has_child[c]:
            continue
        d = np.linalg.norm(wp_j - ends[k], axis=1)
        ok = (d <= lim) & ~anc[1:, c] & ~anc[c, 1:] & (joints != c) & free
        for e in joints[ok].tolist():
            cand.append((float(d[e - 1]), c, e, k))
    # chain ends with no end site: the end lies on the file's bone axis of c
    ax = bone_axis(skel, lim)
    no_site = np.ones(J, bool)
    no_site[skel.end_parents] = False
    no_site[0] = False  # the root is no chain's end, nor a control hanging from it
    no_site[above_root[par]] = False
    ends_c = np.nonzero(~has_child & no_site)[0].tolist() if ax is not None else []
    if ends_c:
        # Every chain end at once (one gemv each: the products BLAS rounded
        # before), the rest elementwise over (chain ends, joints): the same
        # numbers as one end at a time, without ~12 numpy calls an end.  The
        # axis in each end's frame by qrot's terms on floats (quat_tuple).
        wr_l, ax_l = wr.tolist(), ax.tolist()
        A = np.array([qrot3t(wr_l[c], ax_l) for c in ends_c])          # (C, 3)
        V = wp_j[None] - wp[ends_c][:, None]                              # (C, J-1, 3)
        T = np.array([V[i] @ A[i] for i in range(len(ends_c))])           # (C, J-1) along the axis
        D = np.linalg.norm(V - T[:, :, None] * A[:, None, :], axis=2)    # off the axis
        bone = np.array([norm1(skel.offsets[c]) for c in ends_c])[:, None]  # the parent bones' lengths
        OK = ((D <= lim) & (T > lim) & (T <= MAX_REACH * bone) & ~anc[1:, ends_c].T & ~anc[ends_c, 1:]
              & (joints[None] != np.array(ends_c)[:, None]) & free)
        for i, c in enumerate(ends_c):
            for k in np.nonzero(OK[i])[0].tolist():
                cand.append((float(D[i, k]), c, int(joints[k]), ax * T[i, k]))
    cand.sort(key=lambda x: (x[0], x[1], x[2]))
    effectors, gap, end, used_c = {}, {}, {}, set()
    for d, c, e, k in cand:  # nearest first: each end and each joint once
        if c in used_c or e in effectors:
            continue
        effectors[e] = c
        gap[e] = d
        end[e] = skel.end_offsets[k].copy() if not isinstance(k, np.ndarray) else k
        used_c.add(c)
    if not effectors:
        return IKRig({}, (), {}, {})
    poles = []
    eff = set(effectors)
    in_chain = np.zeros(J, bool)
    tops = {}
    for e, c in effectors.items():
        in_chain |= anc[:, c]
        in_chain[c] = True
        t = c  # the chain's top: below the meeting point of e's and c's paths
        while not anc[par[t], e]:
            t = int(par[t])
        tops[e] = t
    cand = [p for p in range(1, J) if not (has_child[p] or p in eff or in_chain[p])
            and any(par[p] == t or anc[par[p], t] for t in tops.values())]
    rest = np.ones(J, bool)
    rest[cand] = False
    lo, hi = wp[rest].min(0) - lim, wp[rest].max(0) + lim
    poles = [p for p in cand if np.any((wp[p] < lo) | (wp[p] > hi))]
    return IKRig(dict(sorted(effectors.items())), tuple(poles), gap, end)


def bone_axis(skel: Skeleton, tol: float) -> np.ndarray | None:
    """``(3,)`` the signed unit axis of a joint's frame its bone runs along in
    this file (Blender's exporter: +Y), or None when the file keeps none.

    Read from the bones whose joint has exactly one child (the child's offset,
    in the joint's frame, is the bone): one signed axis must hold for at least
    90% of them (within ``tol`` of the figure's size, relative to each bone),
    and for three bones at least."""
    par = skel.parents
    n_kids = np.bincount(par[1:], minlength=skel.num_joints)
    kids = np.nonzero(n_kids[np.maximum(par, 0)] == 1)[0]
    kids = kids[kids > 0]
    off = skel.offsets[kids]
    n = np.linalg.norm(off, axis=1)
    off, n = off[n > tol], n[n > tol]
    if n.size < 3:
        return None
    u = off / n[:, None]
    k = np.argmax(np.abs(u), axis=1)
    sign = np.sign(u[np.arange(u.shape[0]), k])
    code = k + 3 * (sign < 0)
    best = np.bincount(code, minlength=6).argmax()
    on = (code == best) & (np.abs(u[np.arange(u.shape[0]), k]) >= 1.0 - 0.5 * (tol / n) ** 2)
    if on.sum() < max(3, 0.9 * u.shape[0]):
        return None
    axis = np.zeros(3)
    axis[best % 3] = -1.0 if best >= 3 else 1.0
    return axis


def _body_root(par, n_kids) -> int:
    """First joint from the root with two or more children (0 for a chain), as
    :func:`.retarget.body_root` (not imported: retarget imports this module)."""
    j = 0
    while n_kids[j] == 1:
        j = int(np.nonzero(par == j)[0][0])
    return j if n_kids[j] >= 2 else 0
