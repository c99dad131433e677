"""Composite bones: the direction from a paired joint to its next paired
descendant follows the source, whatever joints in no pair lie between.

The transfer (:mod:`.retarget`) gives each paired target joint its source
partner's world rotation change; joints in no pair keep their rest local
rotation.  A *composite bone* is a paired target joint ``a`` and one of its
references ``c`` (:attr:`.alignment.Alignment.refs`: its nearest paired
descendants), with source partners ``sa``, ``sc``.  Where the source has
joints between ``sa`` and ``sc`` (unpaired, or ``sc`` on another branch, as
an IK-rooted foot), their motion bends the source's bone ``sa -> sc``; the
target, rigid between ``a`` and ``c``, would not follow that bend (a dog's
middle spine joint in no pair: the fox's chest keeps pointing where the
dog's spine pointed).  So, per frame, with everything in ``a``'s frames:

- source: ``e_s(t) = inv(W_sa) (P_sc - P_sa)``, at rest ``e_s0``; its
  bend ``D(t) = between(e_s0, e_s(t))`` (one-to-one pairs only: a joint
  driven by several source joints follows their average rotation, and the
  source has no one bone for it to follow);
- target: the aligned rest bone in ``a``'s frame ``e_t0`` and the same in the
  source partner's rest frame ``g0 = K e_t0`` (``K = inv(Rs_sa) Rt_a``, the
  transfer's constant); the wanted direction in ``a``'s frame is
  ``d(t) = inv(K) D(t) g0``.  Where alignment matched the bone exactly (one
  reference) ``g0`` is along ``e_s0``, so ``d`` is the source's composite
  direction itself; where it could not (a branching joint's least-squares
  fit), the bend is added on top of the rest residual;
- one target joint ``z`` turns by ``B`` (a rotation in ``a``'s frame):
  ``a`` itself when ``c`` is its only reference (``L_a <- L_a B``, ``B =
  between(e_t0, d)``: the direction is then exact), else the first joint on
  the path ``a -> c`` when it is in no pair and leads to no other reference
  of ``a`` (``L_z <- B L_z``, an aim: ``c`` is put on the ray from ``a``
  along ``d`` where the bone lengths reach it, nearest to it where not).  A
  branching joint whose reference is its direct child has no joint to turn
  that would not move its other branches: it keeps the plain transfer.
- paired joints keep their world rotation: a paired ``j`` whose parent ``z``
  carries (``z`` or an unpaired joint below it) gets ``L_j <- (C_j^-1 B^-1
  C_j) L_j``, ``C_j`` the rest rotations from ``a``'s frame to ``j``'s
  parent; joints in no pair keep their rest local rotation.

Everything is local (the source's local rotations along the path, constants
of the rest poses), so the composite bones are independent of one another
and of the target's world pose: no target FK, no order between them.  Bones
whose source partner is the direct child of ``sa`` (one-to-one) have
``D = 1`` and are skipped, so one-to-one chains (the paper's invariant) and
identity maps cost nothing and are bit-for-bit unchanged.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .alignment import Alignment
from .quat import dot3, qbetween3, qconj, qidentity, qmul, qmul1, qrot, qrot3

__all__ = ["CompositePlan", "build_composite_plan", "apply_composite"]


@dataclass(frozen=True)
class _Bone:
    a: int                 # paired target joint (the frame everything is in)
    c: int                 # its reference (next paired descendant)
    z: int                 # the target joint turned (a, or the first joint of the path)
    at_a: bool             # z == a: right-multiply L_a; else left-multiply L_z
    e_t0: np.ndarray       # (3,) z -> c at aligned rest, in a's frame
    w: np.ndarray          # (3,) z's position in a's frame (zero when z == a)
    g0: np.ndarray         # (3,) a -> c at aligned rest, in the source partner's rest frame
    e_s0: np.ndarray       # (3,) source composite bone at rest, in sa's frame
    k_inv: np.ndarray      # (4,) inv(K)
    src_a: int             # source partner of a
    path: tuple | None     # source joints from sc up to (excluding) sa, when sc descends from sa alone
    src_c: int             # source partner of c
    carried: tuple         # ((paired joint j, C_j (4,)), ...): children of z's rigid region


@dataclass(frozen=True)
class CompositePlan:
    """Composite bones to follow (:func:`build_composite_plan`); ``world``: some
    bone needs source world positions (``sc`` not below ``sa``: an IK-rooted foot);
    ``consts``: the bones' constants stacked ``(n, 1, k)`` for one pass over all."""
    bones: tuple
    world: bool
    consts: dict


def _desc_path(S, s_from: int, s_to: int):
    """Source joints from ``s_to`` up to, excluding, ``s_from`` (``s_to`` first),
    or None if ``s_to`` is not below ``s_from``."""
    path, j = [], s_to
    while j >= 0 and j != s_from:
        path.append(j)
        j = int(S.parents[j])
    return tuple(path) if j == s_from else None


def build_composite_plan(al: Alignment) -> CompositePlan | None:
    """The composite bones of an alignment that need following (None: none do)."""
    b = al.bound
    S, T = b.source, b.target
    mapped = (b.tgt_count > 0).tolist()  # Python bools and ints: the loops below index them per joint
    tpar = T.parents.tolist()
    srcs = {}
    for s, t in zip(b.src_idx.tolist(), b.tgt_idx.tolist()):
        srcs.setdefault(t, []).append(s)
    Rs, Ps, Rt, Pt = al.src_rest_rot, al.src_rest_pos, al.tgt_rest_rot, al.tgt_rest_pos
    sub = np.zeros(T.num_joints, bool)
    bones, world = [], False
    for a in b.mapped_tgt.tolist():
        refs = al.refs[a] if al.refs else ()
        for c in map(int, refs):
            tpath = []  # target joints strictly between a and c, c-side first
            j = int(tpar[c])
            while j != a:
                tpath.append(j)
                j = int(tpar[j])
            if any(mapped[j] for j in tpath):
                continue  # through a zero-length paired joint: that joint's own bone covers it
            sa, sc = srcs[a], srcs[c]
            if len(sa) > 1 or len(sc) > 1:
                continue  # many-to-one: the joint follows an average rotation, no one source bone
            if S.parents[sc[0]] == sa[0]:
                continue  # the source bone is rigid: the transfer already follows it
            if sc[0] == sa[0]:
                continue  # one-to-many, both ends on one source joint: no source bone, both follow it
            if len(refs) == 1:
                z, at_a = a, True
            elif tpath:
                z, at_a = tpath[-1], False
                sub[:] = False
                sub[z] = True
                for k in range(z + 1, T.num_joints):  # z's subtree (depth-first order)
                    sub[k] = sub[tpar[k]]
                if any(sub[r] for r in refs if r != c):
                    continue  # z also carries another branch of a
            else:
                continue  # a branching joint with c as its direct child: nothing to turn alone
            ra_inv = qconj(Rt[a])
            e_t0 = qrot(ra_inv, Pt[c] - Pt[z])
            w = qrot(ra_inv, Pt[z] - Pt[a]) if not at_a else np.zeros(3)
            s0 = sa[0]
            K = qmul1(qconj(Rs[s0]), Rt[a])
            g0 = qrot(K, qrot(ra_inv, Pt[c] - Pt[a]))
            e_s0 = qrot(qconj(Rs[s0]), Ps[sc[0]] - Ps[s0])
            path = _desc_path(S, s0, sc[0])
            world |= path is None
            # paired joints whose parent moves rigidly with z: z's region, down to paired joints
            carried = []
            region = {z: qidentity() if at_a else T.rest_rot[z].copy()}  # joint -> rotation from a's frame
            for k in range(z + 1, T.num_joints):
                p = int(tpar[k])
                if p in region:
                    if mapped[k]:
                        carried.append((k, region[p]))
                    else:
                        region[k] = qmul1(region[p], T.rest_rot[k])
            bones.append(_Bone(a, c, z, at_a, e_t0, w, g0, e_s0, qconj(K), s0, path, sc[0], tuple(carried)))
    if not bones:
        return None
    st = {k: np.array([getattr(bn, k) for bn in bones])[:, None, :] for k in ("e_t0", "w", "g0", "e_s0", "k_inv")}
    st["ww_minus_ee"] = np.sum(st["w"] ** 2, axis=-1) - np.sum(st["e_t0"] ** 2, axis=-1)  # (n, 1)
    return CompositePlan(tuple(bones), world, st)


def _source_bones(plan: CompositePlan, S, local_rot, local_pos):
    """``e_s(t)`` of every bone: ``(n_bones, N, 3)``, in its source frame."""
    N = local_rot.shape[0]
    out = np.empty((len(plan.bones), N, 3))
    W = P = None
    if plan.world:
        from .fk import fk
        W, P = fk(S, local_rot, np.zeros(3), local_pos)
    for i, bn in enumerate(plan.bones):
        if bn.path is not None:
            v = S.offsets[bn.path[0]] if local_pos is None else local_pos[:, bn.path[0]]
            for j in bn.path[1:]:  # walk up: v is sc in j's frame, then in j's parent's
                off = S.offsets[j] if local_pos is None else local_pos[:, j]
                out[i] = qrot3(local_rot[:, j], v)
                out[i] += off
                v = out[i]
        else:
            out[i] = qrot3(qconj(W[:, bn.src_a]), P[:, bn.src_c] - P[:, bn.src_a])
    return out


def apply_composite(plan: CompositePlan, S, Lt: np.ndarray, local_rot: np.ndarray,
                    local_pos: np.ndarray | None = None) -> np.ndarray:
    """Turn the target's composite bones by the source's bends (module docstring).

    ``Lt (N, T, 4)``: target local rotations from the transfer (changed in
    place, any strides, and returned); ``local_rot (N, J, 4)`` / ``local_pos
    (N, J, 3) | None``: the source poses they came from.  All bones at once:
    a bone turning its own joint is the aim with ``w = 0``.
    """
    c = plan.consts
    es = _source_bones(plan, S, local_rot, local_pos)     # (n, N, 3)
    D = qbetween3(c["e_s0"], es)                            # the source's bends
    d = qrot3(c["k_inv"], qrot3(D, c["g0"]))                 # wanted a -> c, a's frame
    d /= np.maximum(np.sqrt(dot3(d, d)), 1e-300)[..., None]
    # aim: Q = t d with |Q - w| = |e_t0| (the far root), the nearest point if unreachable
    wd = dot3(d, c["w"])
    t = wd + np.sqrt(np.maximum(wd * wd - c["ww_minus_ee"], 0.0))
    B = qbetween3(c["e_t0"], t[..., None] * d - c["w"])     # (n, N, 4)
    for i, bn in enumerate(plan.bones):
        if bn.at_a:
            Lt[:, bn.a] = qmul(Lt[:, bn.a], B[i])
        else:
            Lt[:, bn.z] = qmul(B[i], Lt[:, bn.z])
        for j, C in bn.carried:
            # inv(C) inv(B) C: B's inverse with its axis taken into j's parent's frame
            X = np.empty_like(B[i])
            X[:, 0] = B[i][:, 0]
            X[:, 1:] = -B[i][:, 1:] if C[0] == 1.0 else -qrot3(qconj(C), B[i][:, 1:])
            Lt[:, j] = qmul(X, Lt[:, j])
    return Lt
