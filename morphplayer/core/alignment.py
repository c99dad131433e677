"""Initial pose alignment (paper 3.2), with twist solved where geometry allows.

Root to leaf, each mapped target joint is rotated (in world space, about its
own position, carrying its subtree) so its bone points like the source bone of
its partner in the source rest pose; each rotation is applied before the next
one is computed.  Everything is computed from world *geometry* (joint and end
site positions), never from local frames, so two skeletons with the same rest
geometry but different local frames align to the same world pose.

Reference directions of a mapped target joint ``j`` (source side: the mean
position of the joints that drive it):
- its *mapped children*: the nearest mapped descendants; where such a bone
  has zero length on either side (CMU's ``LHipJoint`` sits on ``Hips``) the
  child's own mapped children stand in for it;
- with one reference, its *second* directions are the references of that
  child, measured from the child (a mapped grandchild: the bend plane of a
  limb); the bone direction is matched exactly and the twist about it is the
  angle that best matches the second directions projected on the plane normal
  to the bone.  A second direction nearly parallel to the bone defines no
  plane: its weight fades from 1 at 30 degrees to 0 at 15 degrees, so twist is
  only taken from geometry that defines it;
- with two or more references the rotation is their least-squares (Kabsch)
  fit, which fixes twist too; bone directions then match exactly only where
  the two skeletons' angles between those bones agree;
- *chain-aware* (:data:`CHAIN_FIT`, on by default, issue 10): a branching
  joint ``j`` whose references have chains below them is fitted to where its
  chains end up too.  Every joint with one reference below it is aligned
  exactly (its bone to the source's), so the end ``e_k`` of reference
  ``d_k``'s single-reference chain (follow the references while a joint has
  exactly one) lands at ``p_j + R v_k + c_k`` (``v_k``: target rest vector
  ``j -> d_k``; ``c_k``: the chain's target bone lengths times its unit source
  directions, independent of ``R``).  ``R`` minimises
  ``sum_k m_k (s_k^2 |b_k - w_k|^2 + (1 - s_k^2) |n_k - u_k|^2)``: the
  reference bone ``b_k = unit(R v_k)`` against its source ``w_k`` and the
  composite direction ``n_k = unit(R v_k + c_k)`` against the source's
  ``u_k = unit(j -> e_k)``, shared by the bone's part of the chain's reach
  ``s_k = |v_k| / (|v_k| + chain length)`` (a short leg root or a steep
  first spine bone says little about where its chain goes; a reference with
  no chain below it, ``s_k = 1``, is a bone term alone), each reference
  weighted by ``m_k``, the square root of the paired joints in ``d_k``'s
  subtree (what that chain places; the square root so that a spine carrying
  the upper body does not silence the legs).  A joint none of whose
  references has a chain keeps the plain fit.  Solved in closed form by
  weighted Kabsch rounds (:mod:`.chain_fit`), never worse on that cost than
  the plain fit.  Single-reference joints are untouched (the paper's
  invariant stays exact).  Measured in BENCHMARKS.md (issue 10, composite
  directions);
- a mapped joint without mapped descendants aligns its *tip* (the centroid of
  its children and end sites) to its partner's, without twist;
- joints in no pair keep their rest local rotation.
Each joint's ``twist`` offset from the map (degrees, right-handed about its
aligned bone axis, which points from the joint to its references' mean) is
applied with the joint's own rotation: it turns the joint's frame and its
unmapped descendants (a man's hand with its unmapped fingers, the paper's
example); mapped descendants are aligned after it, so their bones still point
as the source's.

Output (:class:`Alignment`): the aligned target rest pose (new rest local
rotations) and the world rest rotations of source and aligned target that the
transfer (:mod:`.retarget`) uses.
"""
from __future__ import annotations

import math
import weakref
from dataclasses import dataclass

import numpy as np

from .chain_fit import chain_rotation, kabsch_mat
from .correspondence import BoundMapping, MappingError, ancestor_matrix
from .skeleton import Skeleton
from .quat import qconj, qmul, qmul1_rows, qrot
from .quat_tuple import (QID, dist3t, mat3_to_quat_exact1, norm3t, qaxis_angle_t, qbetween3t, qmul4t, qrot3t, sub3t,
                         unit3t)

__all__ = ["Alignment", "align", "CHAIN_FIT"]

# Branching joints fit their chains' ends (module docstring), not only the unit
# reference bones.  A switch so that benchmarks/bench_composite.py can compare
# both in one tree (--chain-fit off: the fit before issue 10).
CHAIN_FIT = True

# Twist is taken from a second direction only where it is far enough from the
# bone axis to define a plane: full weight at 30 degrees, none below 15.
_TWIST_FULL = float(np.sin(np.radians(30.0)))
_TWIST_NONE = float(np.sin(np.radians(15.0)))
_ZERO = 1e-5  # bone length, relative to the figure's size, below which a bone has no direction
# Up to this many rows a subtree's rotations are turned on floats, past it by
# numpy's column products (the same terms either way; numpy's per-call set-up
# costs as much as ~60 rows on floats).
_ROWS_PY = 64


@dataclass(frozen=True, eq=False)
class Alignment:
    """Result of :func:`align`.

    - ``target``: the target skeleton with the aligned rest pose (same names,
      hierarchy and offsets; new ``rest_rot``);
    - ``src_rest_rot (J, 4)`` / ``src_rest_pos (J, 3)``: source rest pose, world;
    - ``tgt_rest_rot (T, 4)`` / ``tgt_rest_pos (T, 3)``: aligned target rest, world;
    - ``method (T,)``: how each target joint was aligned: ``"kabsch"``,
      ``"direction+twist"``, ``"direction"``, ``"tip"``, ``"none"`` (mapped but
      no bone to align) or ``"unmapped"``;
    - ``residual_deg (T,)``: the largest angle left between a reference bone
      of the joint and its source bone (0 where the bone was matched exactly);
    - ``bone_axis (T, 3)``: the aligned bone axis (world, unit; zero if none),
      the axis user twist turns about;
    - ``refs (T,)``: each target joint's reference joints (a tuple of target
      joint indices: its nearest mapped descendants, past zero-length bones;
      empty for unmapped joints and chain ends): the *composite bones* the
      alignment matched, which :mod:`.composite` keeps following the source
      through the joints in no pair between.
    """
    bound: BoundMapping
    target: Skeleton
    src_rest_rot: np.ndarray
    src_rest_pos: np.ndarray
    tgt_rest_rot: np.ndarray
    tgt_rest_pos: np.ndarray
    method: tuple
    residual_deg: np.ndarray
    bone_axis: np.ndarray
    refs: tuple = ()


# Build-time code on single 3-vectors: plain float math, since numpy's per-call
# overhead (norm, cross) on tiny arrays dominated alignment time.
def _mat3_1(q) -> np.ndarray:
    """``quat.quat_to_mat3`` of one quaternion ``(4,)``, its terms on
    Python floats (the same double arithmetic without numpy's per-element
    set-up: the alignment asks once per mapped joint)."""
    w, x, y, z = (float(c) for c in q)
    xx, yy, zz = x * x, y * y, z * z
    xy, xz, yz = x * y, x * z, y * z
    wx, wy, wz = w * x, w * y, w * z
    return np.array([[1 - 2 * (yy + zz), 2 * (xy - wz), 2 * (xz + wy)],
                     [2 * (xy + wz), 1 - 2 * (xx + zz), 2 * (yz - wx)],
                     [2 * (xz - wy), 2 * (yz + wx), 1 - 2 * (xx + yy)]])


def _kabsch(u: np.ndarray, v: np.ndarray):
    """:func:`.chain_fit.kabsch_mat` as a quaternion (for unit rows: the unit-direction fit;
    :func:`.quat_tuple.mat3_to_quat_exact1`: scipy's numbers without its set-up, a fifth of the loop)."""
    R, cond = kabsch_mat(u, v)
    return mat3_to_quat_exact1(R), cond


def _twist_angle(axis, sec: list) -> float:
    """Angle about unit ``axis`` that best turns the target second directions
    onto the source ones (``sec``: ``[(u_src, v_tgt)]``, 3-tuples), faded by
    how well they define a plane (see module docstring)."""
    a0, a1, a2 = axis
    s_sum = c_sum = 0.0
    wmax = 0.0
    for u2, v2 in sec:
        u0, u1, u2_ = unit3t(u2)
        v0, v1, v2_ = unit3t(v2)
        du = u0 * a0 + u1 * a1 + u2_ * a2
        dv = v0 * a0 + v1 * a1 + v2_ * a2
        b = (u0 - a0 * du, u1 - a1 * du, u2_ - a2 * du)
        c = (v0 - a0 * dv, v1 - a1 * dv, v2_ - a2 * dv)
        nb, nc = norm3t(b), norm3t(c)
        w = min(max((min(nb, nc) - _TWIST_NONE) / (_TWIST_FULL - _TWIST_NONE), 0.0), 1.0)
        if w <= 0.0:
            continue
        b0, b1, b2 = b[0] / nb, b[1] / nb, b[2] / nb
        c0, c1, c2 = c[0] / nc, c[1] / nc, c[2] / nc
        s_sum += w * ((c1 * b2 - c2 * b1) * a0 + (c2 * b0 - c0 * b2) * a1 + (c0 * b1 - c1 * b0) * a2)
        c_sum += w * (c0 * b0 + c1 * b1 + c2 * b2)
        wmax = max(wmax, w)
    if wmax == 0.0:
        return 0.0
    return wmax * math.atan2(s_sum, c_sum)


def _tips_all(skel: Skeleton, wr: np.ndarray, wp: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """Centroid ``(J, 3)`` of each joint's children and end sites (its own position if none).

    A leg's last joint with neither, whose end an IK effector marks (a game
    rig exported without end sites, :mod:`.ik_rig`), has that end as its tip:
    the shin points at the foot the rig's IK holds there.  ``ends (E, 3)``:
    the end sites' rest positions."""
    from .ik_rig import find_ik_rig
    J = skel.num_joints
    acc = np.zeros((J, 3))
    cnt = np.zeros(J)
    np.add.at(acc, skel.parents[1:], wp[1:])
    np.add.at(cnt, skel.parents[1:], 1.0)
    if skel.end_parents.size:
        np.add.at(acc, skel.end_parents, ends)
        np.add.at(cnt, skel.end_parents, 1.0)
    rig = find_ik_rig(skel)
    for e, c in rig.effectors.items():
        if cnt[c] == 0:
            acc[c] = wp[c] + qrot(wr[c], rig.end[e])
            cnt[c] = 1.0
    return np.where(cnt[:, None] > 0, acc / np.maximum(cnt, 1.0)[:, None], wp)


_REST = weakref.WeakKeyDictionary()  # Skeleton -> its rest geometry (see _rest)


def _rest(skel: Skeleton) -> dict:
    """Rest geometry of one skeleton that :func:`_align` needs, computed once
    per skeleton (skeletons are immutable; a changed rest pose is a new
    Skeleton): world rotations and positions (read-only), the figure's
    extent, each joint's tip (:func:`_tips_all`), the tip in the joint's frame,
    and each joint's subtree (``sub[j]``: ``j`` and its descendants, ascending)."""
    r = _REST.get(skel)
    if r is None:
        wr, wp = skel.rest_world()
        ends = skel.rest_end_positions()  # cached on the skeleton, as its rest FK and extent
        tips = _tips_all(skel, wr, wp, ends)
        sub = ancestor_matrix(skel).copy()  # the joint itself is added below
        sub[np.arange(skel.num_joints), np.arange(skel.num_joints)] = True
        rows, cols = np.nonzero(sub)  # one call, cut into rows (ascending within each)
        ends_at = np.cumsum(np.bincount(rows, minlength=skel.num_joints)).tolist()
        sub = [cols[a:b] for a, b in zip([0] + ends_at[:-1], ends_at)]  # np.split's views, without its set-up
        # the figure's largest extent (Skeleton.size's), joints and end sites
        r = dict(wr=wr, wp=wp, extent=float(max(skel.rest_extent().max(), 1e-9)), tips=tips,
                 tip_local=qrot(qconj(wr), tips - wp), sub=tuple(sub))
        for a in (wr, wp, tips, r["tip_local"]) + r["sub"]:
            a.setflags(write=False)
        # Python-float copies for the per-joint loop (tuples: read-only too).
        r.update(parents=tuple(skel.parents.tolist()), wp_l=tuple(map(tuple, wp.tolist())),
                 tip_local_l=tuple(map(tuple, r["tip_local"].tolist())))
        _REST[skel] = r
    return r


def align(bound: BoundMapping, *, chain_fit: bool | None = None) -> Alignment:
    """Align the target's rest pose to the source's (see module docstring).

    ``chain_fit``: fit branching joints to their chains' ends (the default,
    :data:`CHAIN_FIT`, for retargeting) or to the unit reference bones alone
    (``False``: the morph's meta-skeleton, whose unpaired joints are meta-joints
    of their own, blended bone by bone, so that per-bone agreement is what its
    blend needs; DESIGN.md item 3).

    The result depends on the bound mapping and the fit alone; the mapping is
    immutable, so it is computed once per bound mapping and fit and cached (a
    changed twist or pair is a new mapping, hence a new bound mapping).
    """
    chain = CHAIN_FIT if chain_fit is None else bool(chain_fit)
    key = ("alignment", chain)
    al = bound.cache.get(key)
    if al is None:
        al = bound.cache[key] = _align(bound, chain)
    return al


def _align(bound: BoundMapping, chain: bool) -> Alignment:
    S, T = bound.source, bound.target
    rs, rt = _rest(S), _rest(T)
    src_wr, src_wp = rs["wr"], rs["wp"]
    tgt_wr, tgt_wp = rt["wr"].copy(), rt["wp"].copy()
    eps_s = _ZERO * rs["extent"]
    eps_t = _ZERO * rt["extent"]

    # Source side of each mapped target joint: the mean over the joints driving it.
    Jt = T.num_joints
    cnt = np.maximum(bound.tgt_count, 1)[:, None]
    ps = np.zeros((Jt, 3))
    ps_tip = np.zeros((Jt, 3))
    if bound.many_to_one:
        np.add.at(ps, bound.tgt_idx, src_wp[bound.src_idx])
        np.add.at(ps_tip, bound.tgt_idx, rs["tips"][bound.src_idx])
        ps /= cnt
        ps_tip /= cnt
    else:  # one source joint each: the same numbers without the unbuffered sums
        ps[bound.tgt_idx] = src_wp[bound.src_idx]
        ps_tip[bound.tgt_idx] = rs["tips"][bound.src_idx]
    # The per-joint work below is on Python floats (3-tuples), the same
    # operations in the same order as numpy's on 3-vectors (so the same
    # bits), without numpy's per-call set-up; the subtree updates stay numpy.
    P = ps.tolist()
    P_tip = ps_tip.tolist()
    # A target tip is rigid with its joint (only joints without mapped
    # descendants use one): keep it in the joint's frame.
    t_tip_local = rt["tip_local_l"]

    mapped = bound.tgt_count > 0
    mapped_l = mapped.tolist()
    mapped_tgt = bound.mapped_tgt.tolist()
    par = rt["parents"]
    mpar = [-1] * Jt  # nearest mapped strict ancestor
    for j in range(1, Jt):
        p = par[j]
        mpar[j] = p if mapped_l[p] else mpar[p]
    mkids = [[] for _ in range(Jt)]
    for j in mapped_tgt:
        if mpar[j] >= 0:
            mkids[mpar[j]].append(j)
    sub = rt["sub"]  # subtree of j: sub[j], j and its descendants
    W0 = rt["wp_l"]  # target rest positions: bone lengths, which the rigid rotations keep

    # Which joints are the references of which: fixed by bone lengths, which the
    # rigid rotations below never change, so decided once on the rest geometry.
    def collect(j0, j):
        out = []
        a, b = P[j0], W0[j0]
        for d in mkids[j]:
            if dist3t(P[d], a) <= eps_s or dist3t(W0[d], b) <= eps_t:
                out += collect(j0, d)
            else:
                out.append(d)
        return out

    ref_of = {j: collect(j, j) for j in mapped_tgt}

    def tip_ref(j):
        u, v = sub3t(P_tip[j], P[j]), qrot3t(tgt_wr[j].tolist(), t_tip_local[j])
        if norm3t(u) > eps_s and norm3t(v) > eps_t:
            return u, v
        return None

    def second(d, wd):
        """Second directions from a reference joint ``d`` (``wd``: its current
        position): its references, else its tip."""
        ds = ref_of[d]
        if ds:
            pd = P[d]
            return [(sub3t(P[e], pd), sub3t(we, wd)) for e, we in zip(ds, tgt_wp[ds].tolist())]
        t = tip_ref(d)
        return [t] if t is not None else []

    def chain_end(d, Wl):
        """``(c, length, e)`` of reference ``d``'s single-reference chain: follow
        ``ref_of`` while a joint has exactly one reference; ``e`` is where it
        stops (no reference, or two or more).  Each bone on the way is aligned
        exactly to its source bone later, so the chain adds ``c`` (target bone
        lengths times unit source directions, whatever the rotation at the joint
        above) to ``d``'s position: the aligned ``e`` lies at ``p_j + R v + c``;
        ``length`` is the sum of those bone lengths (``Wl``: the target's
        current positions, as lists)."""
        c, length, e = (0.0, 0.0, 0.0), 0.0, d
        while len(ref_of[e]) == 1:
            n = ref_of[e][0]
            bl = dist3t(Wl[n], Wl[e])
            s = unit3t(sub3t(P[n], P[e]))
            c, length, e = (c[0] + bl * s[0], c[1] + bl * s[1], c[2] + bl * s[2]), length + bl, n
        return c, length, e

    def chain_fit(j, ds, V, q0):
        """Rotation at branching joint ``j`` for its references ``ds`` (``V``:
        target rest vectors to them): the composite directions ``j -> chain
        end`` and, by their share of the chain's reach, the reference bones
        follow the source (module docstring, :mod:`.chain_fit`); None where no
        reference has a chain below it (the plain fit is the answer) or a
        source chain end sits on ``j``."""
        bx, by, bw, cv, cc, cu, cw, l1 = [], [], [], [], [], [], [], []
        pj = P[j]
        Wl = tgt_wp.tolist()
        for k, d in enumerate(ds):
            c, length, e = chain_end(d, Wl)
            u, w = sub3t(P[e], pj), sub3t(P[d], pj)
            vk = V[k]
            nu, lv = norm3t(u), norm3t(vk)
            if nu <= eps_s:
                return None
            m = math.sqrt(float(mapped[sub[d]].sum()))  # what the chain places (its paired joints)
            s2 = (lv / (lv + length)) ** 2  # the bone's share of the chain's reach, squared
            nw = norm3t(w)
            w = (w[0] / nw, w[1] / nw, w[2] / nw)
            bx.append((vk[0] / lv, vk[1] / lv, vk[2] / lv)), by.append(w), bw.append(m * s2)
            if length > 0.0:
                cv.append(vk), cc.append(c), cu.append((u[0] / nu, u[1] / nu, u[2] / nu))
                cw.append(m * (1.0 - s2))
                # the chain end's distance were the bone the source's
                l1.append(norm3t((lv * w[0] + c[0], lv * w[1] + c[1], lv * w[2] + c[2])))
        if not cv:
            return None
        R = chain_rotation(np.array(bx), np.array(by), np.array(bw), np.array(cv), np.array(cc), np.array(cu),
                           np.array(cw), np.array(l1), _mat3_1(q0), eps_t)
        return mat3_to_quat_exact1(R)

    method = ["unmapped"] * Jt
    axis_out = np.zeros((Jt, 3))
    twist = bound.twist.tolist()
    for j in mapped_tgt:
        ds = ref_of[j]
        A = QID
        axis = None
        if len(ds) >= 2:
            U = ps[ds] - ps[j]
            Vn = tgt_wp[ds] - tgt_wp[j]
            uu = U / np.linalg.norm(U, axis=1, keepdims=True)
            vv = Vn / np.linalg.norm(Vn, axis=1, keepdims=True)
            q, cond = _kabsch(uu, vv)
            su = uu.sum(0).tolist()
            axis = unit3t(su) if norm3t(su) > 1e-6 else tuple(uu[0].tolist())
            if cond > 0.02:
                qc = chain_fit(j, ds, Vn.tolist(), q) if chain else None
                A, method[j] = (q if qc is None else qc), "kabsch"
            else:  # nearly collinear references: their mean is the bone, grandchildren give twist
                A = qbetween3t(vv.sum(0).tolist(), su)
                W = tgt_wp[ds].tolist()
                sec = [(u2, qrot3t(A, v2)) for d, wd in zip(ds, W) for u2, v2 in second(d, wd)]
                A = qmul4t(qaxis_angle_t(axis, _twist_angle(axis, sec)), A)
                method[j] = "direction+twist" if sec else "direction"
        elif len(ds) == 1:
            d = ds[0]
            wj, wd = tgt_wp[[j, d]].tolist()
            u, v = sub3t(P[d], P[j]), sub3t(wd, wj)
            A = qbetween3t(v, u)
            axis = unit3t(u)
            sec = [(u2, qrot3t(A, v2)) for u2, v2 in second(d, wd)]
            tw = _twist_angle(axis, sec)
            if tw != 0.0:
                A = qmul4t(qaxis_angle_t(axis, tw), A)
            method[j] = "direction+twist" if tw != 0.0 else "direction"
        else:
            t = tip_ref(j)
            if t is not None:
                A, axis, method[j] = qbetween3t(t[1], t[0]), unit3t(t[0]), "tip"
            else:
                method[j] = "none"
        if twist[j] != 0.0:
            if axis is None:
                name = T.names[j]
                raise MappingError(bound.mapping.path or "<map>",
                                   f"twist for {name!r}: it has no bone (no child or end site) to twist about",
                                   (bound.mapping.twist_lines or {}).get(name))
            A = qmul4t(qaxis_angle_t(axis, twist[j]), A)
        if axis is not None:
            axis_out[j] = axis
        if A[0] < 1.0 - 1e-15:  # rotate the subtree rigidly about joint j
            k = sub[j]
            if len(k) <= _ROWS_PY:  # a small subtree: one read and one write instead of qmul1_rows' ~30 calls
                tgt_wr[k] = [qmul4t(A, b) for b in tgt_wr[k].tolist()]
            else:
                tgt_wr[k] = qmul1_rows(A, tgt_wr[k])
            if len(k) > 1:  # (j alone: a rotation about itself leaves its position as it is)
                tgt_wp[k] = tgt_wp[j] + (tgt_wp[k] - tgt_wp[j]) @ _mat3_1(A).T

    residual = np.zeros(Jt)
    js = [j for j, ds in ref_of.items() if ds]
    if js:
        jj = [j for j in js for _ in ref_of[j]]  # one array from flat lists, not a concatenate of small ones
        dd = [d for j in js for d in ref_of[j]]
        U, V = ps[dd] - ps[jj], tgt_wp[dd] - tgt_wp[jj]
        c = np.sum(U * V, axis=1) / (np.linalg.norm(U, axis=1) * np.linalg.norm(V, axis=1))
        deg = np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))
        starts = np.cumsum([0] + [len(ref_of[j]) for j in js[:-1]])
        residual[js] = np.maximum.reduceat(deg, starts)
    local = tgt_wr.copy()
    local[1:] = qmul(qconj(tgt_wr[T.parents[1:]]), tgt_wr[1:])
    # Unmapped joints keep their rest local rotation exactly (not a round-off copy of it).
    local[~mapped] = T.rest_rot[~mapped]
    aligned = T.with_rest_rot(local)
    for a in (src_wr, src_wp, tgt_wr, tgt_wp, residual, axis_out):
        a.setflags(write=False)
    refs = tuple(tuple(ref_of.get(j, ())) for j in range(Jt))
    return Alignment(bound, aligned, src_wr, src_wp, tgt_wr, tgt_wp, tuple(method), residual, axis_out, refs)
