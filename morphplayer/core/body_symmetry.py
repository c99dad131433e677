"""Symmetry and limbs of a skeleton's rest pose: the first steps of :mod:`.body_structure`.

:func:`geometry` gathers what every step reads (rest positions, end sites,
the tree, each subtree's reach); :func:`mirror_plane` finds the plane that
reflects most joints onto joints; :func:`sides` marks each joint and subtree
left, right or midline of it; :func:`find_limbs` takes the one-sided subtrees
that reach far enough as limbs, pairs each with its mirror and leaves the
rest *loose* (IK roots, poles, control bones).  No joint name is read.

Conventions: positions are world rest positions ``(J, 3)`` in the file's own
unit and axes; the plane is ``{p : p . n = d0}`` with ``n`` a unit vector and
sides relative to ``+n`` (the caller turns them into left and right once it
knows the facing).  numpy/scipy only.
"""
from __future__ import annotations

import heapq
from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

from .skeleton import Skeleton
from .quat import norm1
from .quat_tuple import dist3t

__all__ = ["Geometry", "Limb", "geometry", "mirror_plane", "plane_candidates", "sides", "find_limbs", "subtree",
           "median_exact", "nearest_distances", "subtree_means"]


@dataclass
class Geometry:
    """A skeleton's rest geometry for the structure steps (arrays ``(J, ...)``):
    ``P`` positions, ``tip`` the farthest end site of a leaf (NaN elsewhere),
    ``children`` lists, ``size`` the largest extent (end sites included),
    ``tol`` the mirror tolerance, ``ext[j]`` the reach of ``j``'s subtree down
    its farthest path and ``nxt[j]`` the child on that path (-1 at its end)."""
    P: np.ndarray
    tip: np.ndarray
    has_tip: np.ndarray
    parents: np.ndarray
    children: list
    size: float
    tol: float
    ext: np.ndarray
    nxt: np.ndarray
    all_points: np.ndarray


def geometry(skel: Skeleton) -> Geometry:
    J = skel.num_joints
    par = np.asarray(skel.parents)
    _, P = skel.rest_world()
    P = np.asarray(P, float)
    par_l = par.tolist()
    children = [[] for _ in range(J)]
    for j in range(1, J):
        if par_l[j] >= 0:
            children[par_l[j]].append(j)
    tip = np.full((J, 3), np.nan)
    if len(skel.end_parents):
        E = skel.rest_end_positions()
        for e, p in enumerate(skel.end_parents):
            if np.isnan(tip[p, 0]) or norm1(E[e] - P[p]) > norm1(tip[p] - P[p]):
                tip[p] = E[e]
    has_tip = ~np.isnan(tip[:, 0])
    # The figure's size leaves out bare leaves hanging off the root (IK
    # targets, trackers), which may stand anywhere in front of it.
    body = np.ones(J, bool)
    body[1:] = ~((par[1:] == 0) & ~has_tip[1:] & np.array([not children[j] for j in range(1, J)], bool))
    body_pts = np.concatenate([P[body], tip[has_tip & body]]) if (has_tip & body).any() else P[body]
    size = float(max(np.ptp(body_pts, axis=0).max(), 1e-300))
    bones = np.linalg.norm(P[1:] - P[par[1:]], axis=1) if J > 1 else np.ones(1)
    bones = bones[bones > 1e-6 * size]
    # Mirror tolerance: a fraction of the figure, but under a quarter of a
    # typical bone (a long tail must not put a narrow body "on the plane").
    tol = min(0.04 * size, 0.25 * float(median_exact(bones))) if len(bones) else 0.04 * size
    # On Python floats (norm1's sum of squares, left to right: the same bits);
    # numpy's per-call set-up on rows was this step's cost.
    ext_l, nxt_l, P_l, tip_on = [0.0] * J, [-1] * J, P.tolist(), has_tip.tolist()
    for j in range(J - 1, -1, -1):
        best = float(norm1(tip[j] - P[j])) if tip_on[j] else 0.0
        pj = P_l[j]
        for c in children[j]:
            v = dist3t(P_l[c], pj) + ext_l[c]
            if v > best + 1e-12:
                best, nxt_l[j] = v, c
        ext_l[j] = best
    ext = np.array(ext_l, float)
    nxt = np.array(nxt_l, np.full(1, -1).dtype)
    return Geometry(P, tip, has_tip, par, children, size, tol, ext, nxt, body_pts)


def subtree(children, j) -> list:
    out, stack = [], [j]
    while stack:
        k = stack.pop()
        out.append(k)
        stack.extend(children[k])
    return out


def _unit(v):
    n = float(norm1(v))
    return v / n if n > 1e-12 else np.zeros_like(v)


@dataclass
class Limb:
    """One limb: ``chain`` from its root (helpers first) out along its main
    path; ``helpers``: how many leading chain joints are midline helpers
    pulled in (CMU's ``LHipJoint`` sits on the pelvis); ``side`` +1 left /
    -1 right; ``cls``: ``"leg"``, ``"arm"`` or ``"minor"``; ``reach``: the
    chain's length; ``partner``: index of the mirror limb or -1."""
    root: int
    chain: list
    helpers: int
    side: int
    reach: float
    cls: str = "minor"
    partner: int = -1
    grounded: bool = False
    small: bool = False


def plane_candidates(g: Geometry):
    """``(size, alike, cands)`` for :func:`mirror_plane`: every joint's
    subtree size ``(J,)``; the sibling pairs alike in size and reach, most
    alike first, as ``(mismatch, -size, a, b)`` (at most ``4 J``); the
    candidate plane normals (the three axes, then the directions between the
    60 most alike pairs where their farthest chains part)."""
    P, children, tol, ext = g.P, g.children, g.tol, g.ext
    J = len(P)
    size_l = [0] * J  # (on a list: numpy's scalar reads and writes were most of this loop)
    for j in range(J - 1, -1, -1):
        size_l[j] = 1 + sum([size_l[c] for c in children[j]])
    size = np.array(size_l, int)
    # Sibling pairs alike in size and reach (within 10%), most alike first.
    # Sorted by (size, reach), a joint's partners follow it until the size
    # changes or the reach grows past 1/0.9 of its own.
    alike = []
    for ch in children:
        if len(ch) < 2:
            continue
        chs = sorted(ch, key=lambda c: (size[c], ext[c]))
        for i, a in enumerate(chs):
            for b in chs[i + 1:]:
                if size[b] != size[a] or ext[b] > ext[a] / 0.9 + 1e-300:
                    break
                alike.append((abs(ext[a] - ext[b]) / max(ext[a], ext[b], 1e-300), -size[a], a, b))
    alike = heapq.nsmallest(4 * J, alike)  # (a joint with a thousand alike children: its best pairs)
    cands = [np.eye(3)[k] for k in range(3)]
    for _, _, a, b in alike[:60]:
        x, y = a, b
        for _ in range(8):
            if norm1(P[x] - P[y]) > 2 * tol or not children[x] or not children[y]:
                break
            x = max(children[x], key=lambda c: ext[c])
            y = max(children[y], key=lambda c: ext[c])
        d = P[x] - P[y]
        if norm1(d) > 2 * tol:
            cands.append(_unit(d))
    return size, alike, cands


def mirror_plane(g: Geometry):
    """``(n, d0)``: the plane reflecting most joints onto joints.

    Candidates: the coordinate axes and the directions between sibling
    subtrees alike in size and reach (a turned rig's own lateral axis), taken
    where their farthest chains part (CMU's hip joints start on one spot).
    A plane scores the off-plane joints it reflects onto joints, a quarter
    for each joint on it, and half the joints of each pair of alike sibling
    subtrees it puts on opposite sides (a body's plane does, however its limbs
    are posed).  Files are modelled on their axes, most with X across the
    body (glTF, Blender, Maya, Z-up BVH alike), so another plane must do
    clearly better.  Cost: joints times candidate planes (at most 63), plus
    the alike sibling pairs (at most 4 J of them are kept)."""
    P, par, tol = g.P, g.parents, g.tol
    J = len(P)
    size, alike, cands = plane_candidates(g)
    # Membership of each alike pair's subtrees (size >= 2), as mean operators.
    sib = [(a, b) for _, _, a, b in alike if size[a] >= 2]
    if sib:
        members = [[j] for j in range(J)]
        for j in range(J - 1, 0, -1):
            members[par[j]].extend(members[j])
        rows = [sorted(members[a]) for a, _ in sib] + [sorted(members[b]) for _, b in sib]
        means = subtree_means(rows, [1.0 / size[a] for a, _ in sib] * 2, J)
        weight = np.array([size[a] for a, _ in sib], float)  # half of both subtrees' joints
    best, best_score = (np.array([1.0, 0.0, 0.0]), float(median_exact(P[:, 0]))), -1.0
    # Every candidate plane (a direction, three offsets) scored at once: one
    # nearest-joint pass for all reflections, the subtree means on all heights together
    # (each column's arithmetic is the single plane's; the loop over ~60
    # planes' numpy calls was most of the body reading's cost).  Then the
    # planes are compared in the order the loop took them.
    N = np.array(cands)                                     # (C, 3)
    H = np.stack([P @ n for n in cands], axis=1)            # (J, C): each plane's own product
    D0 = np.stack([median_exact(H, axis=0), H[0], 0.5 * (H.min(axis=0) + H.max(axis=0))], axis=1)  # (C, 3)
    dev = H.T[:, None, :] - D0[:, :, None]                  # (C, 3, J): h - d0
    R = P - 2.0 * dev[..., None] * N[:, None, None, :]      # (C, 3, J, 3) reflections
    off = np.abs(dev) > tol
    hit = nearest_distances(P, R.reshape(-1, 3)).reshape(off.shape) < tol
    score = ((hit & off).sum(axis=2) + 0.25 * (~off).sum(axis=2)).astype(float)  # (C, 3)
    if sib:
        MH = means(H)                                       # (2 pairs, C): the a rows, then the b rows
        ha = MH[:len(sib)].T[:, None, :] - D0[:, :, None]   # (C, 3, pairs)
        hb = MH[len(sib):].T[:, None, :] - D0[:, :, None]
        split = (ha * hb < 0) & (np.minimum(np.abs(ha), np.abs(hb)) > tol)
        score += (split * weight).sum(axis=2)               # whole subtree sizes: exact in any order
    score /= np.array([1.0 if ci == 0 else 1.15 if ci < 3 else 1.3 for ci in range(len(cands))])[:, None]
    for ci in range(len(cands)):
        for k in range(3):
            if score[ci, k] > best_score + 1e-9:
                best, best_score = (cands[ci], float(D0[ci, k])), float(score[ci, k])
    return best


def median_exact(x, axis=None):
    """``np.median(x)`` (1-D) or ``np.median(x, axis=0)`` bit for bit, without
    its ~30 us of set-up (a first sight's body reading takes three medians of
    a few dozen values): the sorted middle element, or the two middle ones'
    sum halved, as numpy's mean of them is.  Empty or NaN-holding input goes
    to numpy (its NaN and warning)."""
    x = np.asarray(x)
    if x.dtype != np.float64 or x.shape[0] == 0 or axis not in (None, 0) or (axis is None and x.ndim != 1):
        return np.median(x, axis=axis)
    s = np.sort(x, axis=0)
    if np.isnan(s[-1]).any():
        return np.median(x, axis=axis)
    n = s.shape[0]
    m = n // 2
    return s[m] if n % 2 else (s[m - 1] + s[m]) / 2.0


def nearest_distances(P, Q) -> np.ndarray:
    """``(M,)`` distance from each point of ``Q (M, 3)`` to its nearest in
    ``P (J, 3)``: cKDTree's ``query`` bit for bit (its squared distance adds
    the three squares left to right, then one square root; the root of the
    least equals the least root).  Brute force where ``M x J`` is small
    (a first sight's skeletons: the tree's set-up and query cost ~5x more),
    the tree otherwise."""
    if Q.shape[0] * P.shape[0] > 200_000:
        return cKDTree(P).query(Q)[0]
    dx = Q[:, None, 0] - P[None, :, 0]
    dy = Q[:, None, 1] - P[None, :, 1]
    dz = Q[:, None, 2] - P[None, :, 2]
    return np.sqrt((dx * dx + dy * dy + dz * dz).min(axis=1))


def subtree_means(rows, w, J):
    """A function ``H (J, C) -> (len(rows), C)``: each row the mean ``w[i] *
    sum H[rows[i]]``, summed as scipy's CSR product sums (``y += w h`` over
    the row's sorted columns, from zero), so the same bits as the sparse
    mean operators this replaced.  Up to 32 columns a row it runs column
    position by position on numpy (a padded slot adds +0.0, which leaves
    any sum unchanged: a sum from +0.0 is never -0.0); longer rows go to
    scipy, whose ~0.3 ms set-up a matrix is then small beside the work."""
    longest = max(len(r) for r in rows)
    wv = np.array(w, float)
    if longest > 32:
        from scipy.sparse import csr_matrix
        ptr = np.concatenate([[0], np.cumsum([len(r) for r in rows])])
        data = np.concatenate([np.full(len(r), x) for r, x in zip(rows, w)])
        M = csr_matrix((data, np.concatenate(rows), ptr), shape=(len(rows), J))
        return lambda H: np.asarray(M @ H)
    idx = np.array([r + [0] * (longest - len(r)) for r in rows], np.intp)     # (R, longest)
    on = np.array([[True] * len(r) + [False] * (longest - len(r)) for r in rows])

    def means(H):
        y = np.zeros((len(rows), H.shape[1]))
        for k in range(longest):
            y += np.where(on[:, k, None], wv[:, None] * H[idx[:, k]], 0.0)
        return y
    return means


def sides(g: Geometry, n, d0):
    """``(s0, sub_side)``: each joint's side of the plane (+1 along ``n``, -1,
    0 on it within ``tol``) and each subtree's: +-1 when it reaches off the
    plane on one side and no joint strays past half the tolerance to the other
    (small rest-pose asymmetries, an ear posed a little wider, stay midline),
    0 when all of it is on the plane, 2 when it spans both sides."""
    P, par, tol = g.P, g.parents, g.tol
    J = len(P)
    h = P @ n - d0
    s0 = np.where(np.abs(h) > tol, np.sign(h), 0).astype(int)
    hi_l, lo_l, par_l = h.tolist(), h.tolist(), par.tolist()  # (lists: max/min pick a value, exactly)
    for j in range(J - 1, 0, -1):
        p = par_l[j]
        hi_l[p] = max(hi_l[p], hi_l[j])
        lo_l[p] = min(lo_l[p], lo_l[j])
    hi, lo = np.array(hi_l), np.array(lo_l)
    sub_side = np.full(J, 2, int)
    sub_side[(hi <= tol) & (lo >= -tol)] = 0
    sub_side[(hi > tol) & (lo > -0.5 * tol)] = 1
    sub_side[(lo < -tol) & (hi < 0.5 * tol)] = -1
    return s0, sub_side


def find_limbs(g: Geometry, n, d0, s0, sub_side):
    """``(limbs, loose, side)``: mirrored limbs, loose subtree roots, and each
    joint's side (+-1 along ``n``; 0 midline).  ``s0``/``sub_side`` are
    updated in place where a long unmatched chain goes back to the midline."""
    P, par, children, size, has_tip = g.P, g.parents, g.children, g.size, g.has_tip
    J = len(P)
    cands = []  # (root, chain, helpers, side, reach)
    for j in range(J):
        p = par[j]
        if sub_side[j] in (1, -1) and (p < 0 or sub_side[p] == 2 or sub_side[p] == 0):
            chain = [j]
            k = j
            while g.nxt[k] >= 0:
                k = g.nxt[k]
                chain.append(k)
            # Leading joints on the midline are helpers (CMU's LHipJoint at the pelvis).
            helpers = 0
            while helpers < len(chain) - 1 and s0[chain[helpers]] == 0:
                helpers += 1
            cands.append((j, chain, helpers, int(sub_side[j]), float(g.ext[j])))

    def has_bone(chain):
        return len(chain) > 1 or bool(has_tip[chain[0]])

    limbs = [Limb(r, c, hp, sg, rc) for r, c, hp, sg, rc in cands if rc >= 0.12 * size and has_bone(c)]
    _partner(limbs, P, children, n, d0, g.tol)
    if not any(lm.partner >= 0 for lm in limbs):
        # No limb pair at the body's scale (a fish): small mirrored appendages
        # (pectoral fins) are the limbs.
        limbs += [Limb(r, c, hp, sg, rc, small=True) for r, c, hp, sg, rc in cands
                  if 0.03 * size <= rc < 0.12 * size and has_bone(c)]
        _partner(limbs, P, children, n, d0, g.tol)
    # A long one-sided chain with no mirror (a tail or a neck bent aside in the
    # rest pose) belongs to the midline; short unmatched bits are loose.
    keep = [lm for lm in limbs if lm.partner >= 0]
    for lm in limbs:
        if lm.partner < 0 and lm.reach >= 0.12 * size:
            for k in subtree(children, lm.root):
                sub_side[k] = 0
                s0[k] = 0
    limbs = keep
    _partner(limbs, P, children, n, d0, g.tol)
    in_limb = {lm.root for lm in limbs}
    loose = [r for r, c, hp, sg, rc in cands if r not in in_limb and sub_side[r] != 0]
    side = np.zeros(J, int)
    for lm in limbs:
        side[subtree(children, lm.root)] = lm.side
    for r in loose:
        side[subtree(children, r)] = int(sub_side[r])
    # Midline leaves hanging straight off the root (targets, trackers) are loose too.
    for j in range(1, J):
        if s0[j] == 0 and sub_side[j] == 0 and not children[j] and par[j] == 0 and not has_tip[j]:
            loose.append(j)
    return limbs, loose, side


def _partner(limbs, P, children, n, d0, tol):
    """Pair each left limb with its mirror on the right (``Limb.partner``,
    an index into ``limbs``): by where the reflected chain end and root land,
    or, for a limb posed unlike its mirror (one arm raised), by its root and
    the subtree's shape."""
    for lm in limbs:
        lm.partner = -1
    for a, la in enumerate(limbs):
        if la.partner >= 0 or la.side <= 0:
            continue
        end_a = P[la.chain[-1]]
        ref = end_a - 2.0 * (end_a @ n - d0) * n
        ref_root = P[la.root] - 2.0 * (P[la.root] @ n - d0) * n  # (once a limb, not once a pair)
        best, bd = -1, np.inf
        for b, lb in enumerate(limbs):
            if lb.side >= 0 or lb.partner >= 0:
                continue
            d = float(norm1(P[lb.chain[-1]] - ref)) + float(norm1(P[lb.root] - ref_root))
            if d < bd:
                best, bd = b, d
        if best >= 0 and bd < 0.5 * max(la.reach, limbs[best].reach) + 2 * tol:
            la.partner, limbs[best].partner = best, a
            continue
        # A limb posed unlike its mirror (one arm raised in the rest pose): its
        # root still mirrors the other's, and the two subtrees have one shape.
        ra = P[la.root] - 2.0 * (P[la.root] @ n - d0) * n
        for b, lb in enumerate(limbs):
            if lb.side < 0 and lb.partner < 0 and norm1(P[lb.root] - ra) < 2 * tol \
                    and len(subtree(children, lb.root)) == len(subtree(children, la.root)):
                la.partner, lb.partner = b, a
                break
