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
from .quat import (cross1, mat3_to_quat, mat3_to_quat1, qbetween1, qconj, qfrom_axis_angle1, qidentity, qmul, qmul1,
                   qmul1_rows, qrot, qrot1)

__all__ = ["Alignment", "align", "CHAIN_FIT"]

# Branching joints fit their chains' ends (module docstring), not only the unit
# reference bones.  A switch so that benchmarks/bench_composite.py can compare
# both in one tree (--chain-fit off: the fit before issue 10).
CHAIN_FIT = True

# Twist is taken from a second direction only where it is far enough from the
# bone axis to define a plane: full weight at 30 degrees, none below 15.
_TWIST_FULL = np.sin(np.radians(30.0))
_TWIST_NONE = np.sin(np.radians(15.0))
_ZERO = 1e-5  # bone length, relative to the figure's size, below which a bone has no direction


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
def _norm(v) -> float:
    return math.sqrt(float(v @ v))


def _unit(v):
    n = _norm(v)
    return v / n if n > 0 else v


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


def _extent(skel: Skeleton, wr, wp) -> float:
    """Largest extent of the rest pose (joints and end sites), as Skeleton.height()."""
    pts = np.concatenate([wp, wp[skel.end_parents] + qrot(wr[skel.end_parents], skel.end_offsets)])
    ext = pts.max(0) - pts.min(0)
    return float(max(ext.max(), 1e-9))


def _kabsch(u: np.ndarray, v: np.ndarray):
    """:func:`.chain_fit.kabsch_mat` as a quaternion (for unit rows: the unit-direction fit)."""
    R, cond = kabsch_mat(u, v)
    return mat3_to_quat(R), cond


def _twist_angle(axis: np.ndarray, sec: list) -> float:
    """Angle about unit ``axis`` that best turns the target second directions
    onto the source ones (``sec``: ``[(u_src, v_tgt)]``), faded by how well
    they define a plane (see module docstring)."""
    s_sum = c_sum = 0.0
    wmax = 0.0
    for u2, v2 in sec:
        u2, v2 = _unit(u2), _unit(v2)
        b = u2 - axis * (u2 @ axis)
        c = v2 - axis * (v2 @ axis)
        nb, nc = _norm(b), _norm(c)
        w = min(max(float((min(nb, nc) - _TWIST_NONE) / (_TWIST_FULL - _TWIST_NONE)), 0.0), 1.0)
        if w <= 0.0:
            continue
        b, c = b / nb, c / nc
        s_sum += w * float(cross1(c, b) @ axis)
        c_sum += w * (c @ b)
        wmax = max(wmax, w)
    if wmax == 0.0:
        return 0.0
    return float(wmax * np.arctan2(s_sum, c_sum))


def _tips_all(skel: Skeleton, wr: np.ndarray, wp: np.ndarray) -> np.ndarray:
    """Centroid ``(J, 3)`` of each joint's children and end sites (its own position if none).

    A leg's last joint with neither, whose end an IK effector marks (a game
    rig exported without end sites, :mod:`.ik_rig`), has that end as its tip:
    the shin points at the foot the rig's IK holds there."""
    from .ik_rig import find_ik_rig
    J = skel.num_joints
    acc = np.zeros((J, 3))
    cnt = np.zeros(J)
    np.add.at(acc, skel.parents[1:], wp[1:])
    np.add.at(cnt, skel.parents[1:], 1.0)
    if skel.end_parents.size:
        ends = wp[skel.end_parents] + qrot(wr[skel.end_parents], skel.end_offsets)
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
        tips = _tips_all(skel, wr, wp)
        sub = ancestor_matrix(skel).copy()  # the joint itself is added below
        sub[np.arange(skel.num_joints), np.arange(skel.num_joints)] = True
        r = dict(wr=wr, wp=wp, extent=_extent(skel, wr, wp), tips=tips,
                 tip_local=qrot(qconj(wr), tips - wp), sub=tuple(np.nonzero(row)[0] for row in sub))
        for a in (wr, wp, tips, r["tip_local"]) + r["sub"]:
            a.setflags(write=False)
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
    # A target tip is rigid with its joint (only joints without mapped
    # descendants use one): keep it in the joint's frame.
    t_tip_local = rt["tip_local"]

    mapped = bound.tgt_count > 0
    mpar = np.full(Jt, -1, np.int64)  # nearest mapped strict ancestor
    for j in range(1, Jt):
        p = T.parents[j]
        mpar[j] = p if mapped[p] else mpar[p]
    mkids = [[] for _ in range(Jt)]
    for j in np.nonzero(mapped)[0]:
        if mpar[j] >= 0:
            mkids[mpar[j]].append(int(j))
    sub = rt["sub"]  # subtree of j: sub[j], j and its descendants

    # Which joints are the references of which: fixed by bone lengths, which the
    # rigid rotations below never change, so decided once on the rest geometry.
    def collect(j0, j):
        out = []
        for d in mkids[j]:
            if _norm(ps[d] - ps[j0]) <= eps_s or _norm(tgt_wp[d] - tgt_wp[j0]) <= eps_t:
                out += collect(j0, d)
            else:
                out.append(d)
        return out

    ref_of = {j: collect(j, j) for j in bound.mapped_tgt.tolist()}

    def vectors(j, ds):
        return ps[ds] - ps[j], tgt_wp[ds] - tgt_wp[j]

    def tip_ref(j):
        u, v = ps_tip[j] - ps[j], qrot1(tgt_wr[j], t_tip_local[j])
        if _norm(u) > eps_s and _norm(v) > eps_t:
            return u, v
        return None

    def second(d):
        """Second directions from a reference joint ``d``: its references, else its tip."""
        if ref_of[d]:
            return list(zip(*vectors(d, ref_of[d])))
        t = tip_ref(d)
        return [t] if t is not None else []

    def chain_end(d):
        """``(c, length, e)`` of reference ``d``'s single-reference chain: follow
        ``ref_of`` while a joint has exactly one reference; ``e`` is where it
        stops (no reference, or two or more).  Each bone on the way is aligned
        exactly to its source bone later, so the chain adds ``c`` (target bone
        lengths times unit source directions, whatever the rotation at the joint
        above) to ``d``'s position: the aligned ``e`` lies at ``p_j + R v + c``;
        ``length`` is the sum of those bone lengths."""
        c, length, e = np.zeros(3), 0.0, d
        while len(ref_of[e]) == 1:
            n = ref_of[e][0]
            bl = _norm(tgt_wp[n] - tgt_wp[e])
            c, length, e = c + bl * _unit(ps[n] - ps[e]), length + bl, n
        return c, length, e

    def chain_fit(j, ds, V, q0):
        """Rotation at branching joint ``j`` for its references ``ds`` (``V``:
        target rest vectors to them): the composite directions ``j -> chain
        end`` and, by their share of the chain's reach, the reference bones
        follow the source (module docstring, :mod:`.chain_fit`); None where no
        reference has a chain below it (the plain fit is the answer) or a
        source chain end sits on ``j``."""
        bx, by, bw, cv, cc, cu, cw, l1 = [], [], [], [], [], [], [], []
        for k, d in enumerate(ds):
            c, length, e = chain_end(d)
            u, w = ps[e] - ps[j], ps[d] - ps[j]
            nu, lv = _norm(u), _norm(V[k])
            if nu <= eps_s:
                return None
            m = math.sqrt(float(mapped[sub[d]].sum()))  # what the chain places (its paired joints)
            s2 = (lv / (lv + length)) ** 2  # the bone's share of the chain's reach, squared
            w = w / _norm(w)
            bx.append(V[k] / lv), by.append(w), bw.append(m * s2)
            if length > 0.0:
                cv.append(V[k]), cc.append(c), cu.append(u / nu), cw.append(m * (1.0 - s2))
                l1.append(_norm(lv * w + c))  # the chain end's distance were the bone the source's
        if not cv:
            return None
        R = chain_rotation(np.array(bx), np.array(by), np.array(bw), np.array(cv), np.array(cc), np.array(cu),
                           np.array(cw), np.array(l1), _mat3_1(q0), eps_t)
        return mat3_to_quat1(R)

    method = ["unmapped"] * Jt
    axis_out = np.zeros((Jt, 3))
    for j in bound.mapped_tgt.tolist():
        ds = ref_of[j]
        A = qidentity()
        axis = None
        if len(ds) >= 2:
            U, V = vectors(j, ds)
            uu = U / np.linalg.norm(U, axis=1, keepdims=True)
            vv = V / np.linalg.norm(V, axis=1, keepdims=True)
            q, cond = _kabsch(uu, vv)
            axis = _unit(uu.sum(0)) if _norm(uu.sum(0)) > 1e-6 else uu[0]
            if cond > 0.02:
                qc = chain_fit(j, ds, V, q) if chain else None
                A, method[j] = (q if qc is None else qc), "kabsch"
            else:  # nearly collinear references: their mean is the bone, grandchildren give twist
                A = qbetween1(vv.sum(0), uu.sum(0))
                sec = [(u2, qrot1(A, v2)) for d in ds for u2, v2 in second(d)]
                A = qmul1(qfrom_axis_angle1(axis, _twist_angle(axis, sec)), A)
                method[j] = "direction+twist" if sec else "direction"
        elif len(ds) == 1:
            U, V = vectors(j, ds)
            u, v = U[0], V[0]
            A = qbetween1(v, u)
            axis = _unit(u)
            sec = [(u2, qrot1(A, v2)) for u2, v2 in second(ds[0])]
            tw = _twist_angle(axis, sec)
            if tw != 0.0:
                A = qmul1(qfrom_axis_angle1(axis, tw), A)
            method[j] = "direction+twist" if tw != 0.0 else "direction"
        else:
            t = tip_ref(j)
            if t is not None:
                A, axis, method[j] = qbetween1(t[1], t[0]), _unit(t[0]), "tip"
            else:
                method[j] = "none"
        if bound.twist[j] != 0.0:
            if axis is None:
                name = T.names[j]
                raise MappingError(bound.mapping.path or "<map>",
                                   f"twist for {name!r}: it has no bone (no child or end site) to twist about",
                                   (bound.mapping.twist_lines or {}).get(name))
            A = qmul1(qfrom_axis_angle1(axis, bound.twist[j]), A)
        if axis is not None:
            axis_out[j] = axis
        if A[0] < 1.0 - 1e-15:  # rotate the subtree rigidly about joint j
            k = sub[j]
            tgt_wr[k] = qmul1_rows(A, tgt_wr[k])
            tgt_wp[k] = tgt_wp[j] + (tgt_wp[k] - tgt_wp[j]) @ _mat3_1(A).T

    residual = np.zeros(Jt)
    js = [j for j, ds in ref_of.items() if ds]
    if js:
        jj = np.concatenate([[j] * len(ref_of[j]) for j in js])
        dd = np.concatenate([ref_of[j] for j in js])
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
