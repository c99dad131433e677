"""Motion transfer (paper 3.3): a source clip onto a different target skeleton.

For a mapped target joint ``t`` driven by source joint ``s``::

    W_t(frame) = W_s(frame) * inv(Rs_s) * Rt_t = W_s(frame) * K_t

(``W`` world rotations, ``Rs`` the source rest world rotation, ``Rt`` the
target's *aligned* rest world rotation, :mod:`.alignment`): the source's world
rotation change from its rest pose, applied to the aligned target.  Several
source joints driving one target joint: the normalised, sign-aligned average
of their candidates (averaging after the right-multiplication by ``Rt`` is the
same as averaging the changes, since it preserves dot products).  One source
joint driving several target joints (one-to-many: a shark's tail on both of a
man's legs): each of them follows that joint's world rotation change from its
own aligned rest, ``W_t inv(Rt_t) = W_s inv(Rs_s)`` for each, exactly the
formula above per pair; a target joint whose mapped parent has the same source
joint keeps its aligned rest local rotation (both turn together).  Target
joints in no pair keep their rest local rotation.  World rotations go back to
local ones (``L_t = inv(W_parent) * W_t``).

After the transfer, two steps of issue 10 (both skipped where they have
nothing to do, so one-to-one maps of ordinary rigs pay nothing):
- *composite bones* (:mod:`.composite`): where joints in no pair lie between
  a paired joint and its next paired descendant in the source, the target's
  bone between the two partners is turned per frame to follow the source's;
- *IK effectors* (:mod:`.ik_rig`): a target foot hanging from the rig's root
  instead of its leg (Blender game rigs) is placed at the end of its
  retargeted leg (:meth:`Retargeter._place`), and turns as its source
  partner, or rigidly with the leg where it is in no pair.  A source foot of
  that kind needs nothing: it drives its partner by its world rotation, and
  the shin above by its position (a composite bone).

Two evaluation paths give the same numbers (tests compare them):
- *direct* (the common case: one-to-one pairs where the source joint of each
  target joint's nearest mapped ancestor is an ancestor of its own source
  joint): then ``L_t = inv(K_a C) * (L_s1 ... L_sk) * K_t`` with constants
  only (``a`` the mapped ancestor, ``C`` the rest rotations of the unmapped
  target joints between, ``s1..sk`` the source path), i.e. one fixed 4x4
  linear map per joint applied to a product of source *local* rotations.  No
  world rotations are formed, so a clip costs about one pass over its data;
- *general* (many-to-one, or pairs across unrelated branches): source world
  rotations level by level, the averages, target world rotations, locals; in
  a component-major layout (``(4, J, N)``, as :func:`.fk.fk`).

Root translation (DESIGN.md): the *body root* of each skeleton (the pelvis:
the first joint from the root with two or more children, joint 0 for a chain)
carries the path.  The target body root follows the source's, scaled by the
hip-height ratio ``s = h_target / h_source``, ``h`` being the median over
frames of the body root's height above the body's lowest joint or end site
(the target's measured on the retargeted motion, which does not depend on the
root's translation).  Horizontally the path is scaled about the source's start
(the target starts where the source starts); vertically about the source's
ground (the median of its lowest point per frame), then lifted so the output's
median lowest point lies on that ground too.  The translation that puts the
target body root there goes on joint 0 when that is the body root, else on the
body root itself (``local_pos``; joints above it, such as a glTF or Unreal
root on the floor, stay at rest, as the target's own clips have them).  All
of this is measured on poses, never on the rest pose, so it holds for any rest
pose (a quadruped modelled lying along +X) and any depth of the pelvis.
The medians use every frame of clips up to ``stats_frames`` (256) frames and
that many evenly spaced frames of longer ones: on the CMU clips here the hip
height median moves by under 0.05% (0.2% with 64 frames), and it keeps the
statistics, which need the heights of both figures, from costing more than
the transfer itself.  Those heights come from a Y-only FK (:func:`.body_height.pose_heights`:
the same formulas as :func:`.fk.fk`, summed in another order, so equal to
round-off): the root constants may differ from full FK's in the last bits.

:meth:`Retargeter.pose` retargets poses of any leading shape, one pose
included, with the constants measured on the build clip: a live player gets
exactly what :func:`retarget` writes.

Build-time work that depends only on the bound mapping (the alignment, the
per-joint 4x4 maps) is cached on the :class:`BoundMapping` (``bound.cache``), so a
second clip through the same mapping pays only for its own statistics and
transfer.  Constants that depend only on one skeleton (statistics tables,
source chains; alignment's rest geometry) are cached per Skeleton object,
which is immutable.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .alignment import Alignment, align
from .composite import apply_composite, build_composite_plan
from .body_height import body_root, height_tables, hip_height, index_run, lowest_points, pose_heights  # noqa: F401 - body_root, hip_height, lowest_points re-exported
from .correspondence import BoundMapping, ancestor_matrix
from .motion import Motion
from .plant_kernels import kernel
from .retarget_chains import chain_rot, chain_world, chain_world_cached, ik_effectors, root_chain
from .skeleton import Skeleton
from .quat import qconj, qleft_mat, qmul, qmul_cm, qright_mat, qrot, qrot3
from .quat_tuple import QID, qmul4t

__all__ = ["Retargeter", "build_retargeter", "retarget", "body_root", "hip_height", "lowest_points"]

STATS_FRAMES = 256


# ------------------------------------------------------------------------------ retargeter
@dataclass(frozen=True, eq=False)
class Retargeter:
    """Precomputed transfer from one source skeleton onto one target skeleton.

    Build with :func:`build_retargeter`.  :meth:`pose` retargets any number of
    source poses, :meth:`sample` a time of the build clip, :meth:`retarget` a
    clip.  Root constants (``scale``, ``anchor``, ``ground``, ``lift``) come from
    the build clip.
    """
    bound: BoundMapping
    alignment: Alignment
    target: Skeleton          # the target skeleton (output motions use it)
    scale: float              # h_target / h_source
    h_source: float
    h_target: float
    anchor: np.ndarray        # (3,) source body-root position at frame 0 (x, z used)
    ground: float             # source ground height: median lowest point
    lift: float               # vertical correction putting the output on that ground
    src_root: int             # body roots (pelvis) of source and target
    tgt_root: int
    direct: bool              # which evaluation path (see module docstring)
    motion: Motion | None = None
    _plan: dict = None

    # ------------------------------------------------------------ rotations
    def rotations(self, local_rot, local_pos=None) -> np.ndarray:
        """Target local rotations ``(N, T, 4)`` of source local rotations ``(N, J, 4)``
        (and the source's ``local_pos (N, J, 3)`` where it has one): the transfer,
        then the composite bones through joints in no pair (:mod:`.composite`)."""
        Lt = self._direct(local_rot) if self.direct else self._general(local_rot)
        cp = self._plan["composite"]
        if cp is not None:
            Lt = apply_composite(cp, self.bound.source, Lt, local_rot, local_pos)  # in place, a view is fine
        ik = self._plan["ik"]
        if ik:
            for fx in ik:
                if not fx.paired:  # rigid with the leg's last joint, as at rest
                    Wc = chain_rot(Lt, fx.chain_c)
                    Wp = chain_rot(Lt, fx.chain_p)
                    old = qmul(Wp, Lt[:, fx.e])
                    new = qmul(Wc, fx.rot_ec)
                    Lt[:, fx.e] = qmul(qconj(Wp), new)
                    X = qmul(qconj(new), old)
                    for j, C in fx.carried:  # paired joints below it keep their world rotation (a hoof)
                        Lt[:, j] = qmul(qmul(qconj(C), qmul(X, C)), Lt[:, j])
        return Lt

    def _direct(self, L):
        pl = self._plan
        N = L.shape[0]
        # Gather frame-major with np.take (several times faster than fancy
        # indexing or gathering from a transposed view); apply each joint's 4x4
        # map as one matmul, joint-major (n, N, 4), written straight into the
        # output's rows.
        if pl["all_mapped"] and pl["single"] is not None:
            out = np.matmul(np.take(L, pl["single"], axis=1).transpose(1, 0, 2), pl["MT"])
            return out.transpose(1, 0, 2)  # a view: (N, T, 4) without a strided copy
        Lt = np.empty((self.target.num_joints, N, 4))
        un = pl["unmapped"]
        if un.size:
            Lt[un] = self.target.rest_rot[un][:, None]
        fn = kernel("paths")
        for rows, mt, paths in pl["groups"]:  # one group per source path length (depth, at most)
            if fn is not None and paths.shape[1] > 1:  # compiled: qmul's terms, one read a rotation
                q = np.empty((N, len(paths), 4))
                fn(L, paths, q)
            else:
                q = np.take(L, paths[:, 0], axis=1)
                for k in range(1, paths.shape[1]):
                    q = qmul(q, np.take(L, paths[:, k], axis=1))
            Lt[rows] = np.matmul(q.transpose(1, 0, 2), mt)
        return Lt.transpose(1, 0, 2)

    def _general(self, local_rot):
        S, Tk, b, pl = self.bound.source, self.target, self.bound, self._plan
        N = local_rot.shape[0]
        L = np.ascontiguousarray(local_rot.transpose(2, 1, 0))  # (4, J, N)
        R = np.empty((4, S.num_joints, N))
        R[:, 0] = L[:, 0]
        par = S.parents
        for lvl in S.levels:
            sl = index_run(lvl)
            R[:, sl] = qmul_cm(R[:, par[lvl]], L[:, sl])
        cand = qmul_cm(R[:, b.src_idx], pl["K"])  # (4, P, N) candidate target world rotations
        if b.many_to_one:
            ref = cand[:, b.group_first]
            cand = np.where((np.sum(cand * ref, axis=0) < 0.0)[None], -cand, cand)
            cand = np.add.reduceat(cand, b.group_start, axis=1)
            cand /= np.sqrt(np.sum(cand * cand, axis=0, keepdims=True))
        W = np.empty((4, Tk.num_joints, N))
        W[:, b.mapped_tgt] = cand
        rest = Tk.rest_rot.T[:, :, None]
        for joints, parents, rq in pl["unmapped_levels"]:
            W[:, joints] = rest[:, 0] if parents is None else qmul_cm(W[:, parents], rq)
        Lt = np.empty_like(W)
        Lt[:] = rest
        mj, mp = pl["local_mapped"]
        if mj.size:
            conj = W[:, mp]
            conj[1:] *= -1.0
            Lt[:, mj] = qmul_cm(conj, W[:, mj])
        if b.tgt_count[0] > 0:
            Lt[:, 0] = W[:, 0]
        return Lt.transpose(2, 1, 0)

    # ----------------------------------------------------------------- root
    def _body_target(self, src_body):
        """Where the target body root goes ``(N, 3)``, from the source's ``(N, 3)``."""
        s, a = self.scale, self.anchor
        d = np.empty_like(src_body)
        d[:, 0] = a[0] + s * (src_body[:, 0] - a[0])
        d[:, 2] = a[2] + s * (src_body[:, 2] - a[2])
        d[:, 1] = self.ground + s * (src_body[:, 1] - self.ground) + self.lift
        return d

    def _place(self, lr, rp, lp, Lt):
        """Target translations: ``(root_pos (N, 3), local_pos (N, T, 3) | None)``.

        The path goes where the target's own clips put it: on joint 0 when it
        is the body root, else on the body root's translation (joints above it,
        a floor-level glTF/Unreal root, stay at rest), so a clip retargeted
        onto its own skeleton comes back unchanged.  IK effectors of the
        target (:mod:`.ik_rig`: a foot hanging from the root, not from its
        leg) are then put where their leg ends: their rest offset from the
        leg's last joint, carried by that joint's world transform (the rig's
        IK, solved exactly), through their ``local_pos``.
        """
        root, local_pos = self._place_root(lr, rp, lp, Lt)
        ik = self._plan["ik"]
        if ik:
            Tk = self.target
            if local_pos is None:
                local_pos = np.empty((Lt.shape[0], Tk.num_joints, 3))
                local_pos[:] = Tk.offsets
            world = {}  # joint -> (W, P), the chains' shared joints walked once
            for fx in ik:  # the effector where the leg's end is: its chain's end, carried by the leg
                Wc, Pc = chain_world_cached(Tk, Lt, root, local_pos, fx.chain_c, world)
                Wp, Pp = chain_world_cached(Tk, Lt, root, local_pos, fx.chain_p, world)
                local_pos[:, fx.e] = qrot3(qconj(Wp), Pc + qrot3(Wc, fx.off_ec) - Pp)
        return root, local_pos

    def _place_root(self, lr, rp, lp, Lt):
        """The body root's path (:meth:`_place` without the IK effectors)."""
        S, Tk, pl = self.bound.source, self.target, self._plan
        _, src_body = chain_world(S, lr, rp, lp, pl["src_chain"])
        d = self._body_target(src_body)
        N = Lt.shape[0]
        if self.tgt_root == 0:
            return d, None
        chain = pl["tgt_chain"][:-1]
        if pl["tgt_chain_fixed"]:  # joints above the body root in no pair: at rest in every frame
            Wp, Pp = chain_world(Tk, Lt[:1], Tk.offsets[0], None, chain)
        else:
            Wp, Pp = chain_world(Tk, Lt, Tk.offsets[0], None, chain)
        local_pos = np.empty((N, Tk.num_joints, 3))
        local_pos[:] = Tk.offsets
        local_pos[:, self.tgt_root] = qrot(qconj(Wp), d - Pp)
        return np.broadcast_to(Tk.offsets[0], (N, 3)).copy(), local_pos

    # ----------------------------------------------------------------- poses
    def pose(self, local_rot, root_pos, local_pos=None):
        """Retarget source poses: ``local_rot (..., J, 4)``, ``root_pos (..., 3)``,
        optional ``local_pos (..., J, 3)`` -> target ``(local_rot (..., T, 4),
        root_pos (..., 3), local_pos (..., T, 3) or None)``, as
        :meth:`Motion.sample` returns them.  One pose is ``local_rot (J, 4)``."""
        local_rot = np.asarray(local_rot, np.float64)
        lead = local_rot.shape[:-2]
        S, Tk = self.bound.source, self.target
        N = int(np.prod(lead)) if lead else 1
        lr = local_rot.reshape(N, S.num_joints, 4)
        rp = np.broadcast_to(np.asarray(root_pos, np.float64), lead + (3,)).reshape(N, 3)
        lp = None if local_pos is None else \
            np.broadcast_to(np.asarray(local_pos, np.float64), lead + (S.num_joints, 3)).reshape(N, -1, 3)
        Lt = self.rotations(lr, lp)
        root, tlp = self._place(lr, rp, lp, Lt)
        return (Lt.reshape(lead + (Tk.num_joints, 4)), root.reshape(lead + (3,)),
                None if tlp is None else tlp.reshape(lead + (Tk.num_joints, 3)))

    def sample(self, t, mode: str = "clamp"):
        """Retargeted pose(s) of the build clip at time(s) ``t`` (see :meth:`Motion.sample`)."""
        if self.motion is None:
            raise ValueError("this Retargeter was built without a motion; use pose()")
        lr, rp, lp = self.motion.sample(t, mode)
        return self.pose(lr, rp, lp)

    def retarget(self, motion: Motion | None = None, name: str | None = None) -> Motion:
        """A whole clip (default: the build clip) on the target skeleton."""
        m = self.motion if motion is None else motion
        lr, rp, lp = self.pose(m.local_rot, m.root_pos, m.local_pos)
        return Motion(self.target, m.fps, lr, rp, lp, m.name if name is None else name)


# ----------------------------------------------------------------------------- building
def _plan(bound: BoundMapping, al: Alignment, direct: bool):
    S, T = bound.source, bound.target
    Kq = qmul(qconj(al.src_rest_rot[bound.src_idx]), al.tgt_rest_rot[bound.tgt_idx])  # (P, 4)
    mapped = bound.tgt_count > 0
    plan = dict(src_chain=root_chain(S, body_root(S)), tgt_chain=root_chain(T, body_root(T)), K=Kq.T[:, :, None].copy(),
                composite=build_composite_plan(al), ik=ik_effectors(T, mapped))
    plan["tgt_chain_fixed"] = not mapped[list(plan["tgt_chain"][:-1])].any()
    # general-path tables
    ul = [] if mapped[0] else [(0, None, None)]
    for lvl in T.levels:
        u = lvl[~mapped[lvl]]
        if u.size:
            ul.append((index_run(u), T.parents[u], T.rest_rot[u].T[:, :, None]))
    mj = bound.mapped_tgt[bound.mapped_tgt > 0]
    plan.update(unmapped_levels=tuple(ul), local_mapped=(mj, T.parents[mj]))
    # direct-path tables, where the mapping allows
    if direct and not bound.many_to_one:
        anc_s = ancestor_matrix(S)
        # Single quaternions: the scalar product of alignment (the same terms as qmul).
        # On Python floats (quat_tuple: qmul1's terms, conjugates by negation: the same bits).
        K = dict(zip(bound.tgt_idx.tolist(), map(tuple, Kq.tolist())))
        tgt_src, tpar, mapped_l = bound.tgt_src.tolist(), T.parents.tolist(), mapped.tolist()
        chains = height_tables(S)["chains"]
        lefts, rights, paths = [], [], []
        for t in bound.mapped_tgt.tolist():
            s = tgt_src[t]
            C = QID
            a = tpar[t]
            while a >= 0 and not mapped_l[a]:  # unmapped target joints between: their rest rotations
                C = qmul4t(tuple(T.rest_rot[a].tolist()), C)
                a = tpar[a]
            cs = chains[s]
            if a >= 0:
                sa = tgt_src[a]
                if not anc_s[sa, s]:
                    break  # the parent's source joint is on another branch: general path
                C = qmul4t(K[a], C)
                path = list(cs[cs.index(sa) + 1:])
            else:
                path = list(cs)
            left = (C[0], -C[1], -C[2], -C[3])
            lefts.append(left)
            rights.append(K[t])
            paths.append(path)
        else:
            # every joint's 4x4 map in one stacked matmul (each item the 2-D product's own BLAS call)
            M = np.matmul(qleft_mat(np.array(lefts)), qright_mat(np.array(rights)))
            MT = np.ascontiguousarray(M.transpose(0, 2, 1))
            by_len = {}
            for i, p in enumerate(paths):
                by_len.setdefault(len(p), []).append(i)
            groups = tuple((bound.mapped_tgt[ix], MT[ix], np.array([paths[i] for i in ix], np.int64))
                           for ix in map(np.array, by_len.values()))
            single = groups[0][2][:, 0] if len(groups) == 1 and groups[0][2].shape[1] == 1 else None
            plan.update(M=M, MT=MT, single=single, groups=groups, all_mapped=bool(mapped.all()),
                        unmapped=np.nonzero(~mapped)[0])
            return plan, True
    return plan, False


def build_retargeter(bound: BoundMapping, motion: Motion | None = None, *,
                     alignment: Alignment | None = None, scale: float | None = None,
                     stats_frames: int | None = STATS_FRAMES, direct: bool = True) -> Retargeter:
    """Align and measure the root constants on ``motion`` (see module docstring).

    Without a motion the hip heights come from the rest poses (source rest and
    aligned target rest), the anchor is the origin and the ground ``y = 0``.
    ``scale`` overrides the hip-height ratio; ``stats_frames=None`` measures on
    every frame; ``direct=False`` forces the general evaluation path.
    """
    return _build(bound, motion, alignment, scale, stats_frames, direct, keep=False)[0]


def _build(bound, motion, alignment, scale, stats_frames, direct, keep):
    S, T = bound.source, bound.target
    if motion is not None and motion.skeleton is not S:
        if motion.skeleton.names != S.names or not np.array_equal(motion.skeleton.parents, S.parents):
            raise ValueError("the motion's skeleton is not the mapping's source skeleton")
    if alignment is None:
        al = align(bound)  # cached per bound mapping, and so is the plan built on it
        key = ("plan", bool(direct))
        if key not in bound.cache:
            bound.cache[key] = _plan(bound, al, direct)
        plan, is_direct = bound.cache[key]
    else:
        al = alignment
        plan, is_direct = _plan(bound, al, direct)
    tab_s, tab_t = height_tables(S), height_tables(T)  # per skeleton, cached
    base = dict(bound=bound, alignment=al, target=T, src_root=tab_s["root"], tgt_root=tab_t["root"],
                direct=is_direct, motion=motion, _plan=plan)
    r0 = Retargeter(scale=1.0, h_source=1.0, h_target=1.0, anchor=np.zeros(3), ground=0.0, lift=0.0, **base)
    if motion is None:
        lr, rp, lp = S.rest_rot[None], S.offsets[:1], None
    else:
        lr, rp, lp = motion.local_rot, motion.root_pos, motion.local_pos
    F = lr.shape[0]
    idx = np.arange(F) if stats_frames is None or F <= stats_frames else \
        np.unique(np.linspace(0, F - 1, stats_frames).round().astype(np.int64))
    Lt_all = r0.rotations(lr, lp) if keep else None
    Lt = Lt_all[idx] if keep else r0.rotations(lr[idx], None if lp is None else lp[idx])
    # Statistics on the sampled frames: heights of both sides (Y only).
    ys, hs_f, low_s = pose_heights(S, tab_s, lr[idx], rp[idx, 1], None if lp is None else lp[idx])
    yt, ht_f, _ = pose_heights(T, tab_t, Lt, np.zeros(len(idx)), ik=plan["ik"])
    h_s, h_t = float(np.median(hs_f)), float(np.median(ht_f))
    if scale is None:
        if h_s > 1e-9 * np.ptp(ys) and h_t > 1e-9 * np.ptp(yt):
            scale = h_t / h_s
        else:  # a body root at its lowest point (a lying figure): fall back on overall size
            scale = T.height() / S.height()
    if motion is None:
        anchor, ground, lift = np.zeros(3), 0.0, 0.0
    else:
        anchor = chain_world(S, lr[:1], rp[:1], None if lp is None else lp[:1], plan["src_chain"])[1][0]
        ground = float(np.median(low_s))
        out_low = ground + scale * (ys[r0.src_root] - ground) - ht_f  # before the lift
        lift = float(ground - np.median(out_low))
    anchor.setflags(write=False)
    r = Retargeter(scale=float(scale), h_source=h_s, h_target=h_t, anchor=anchor, ground=ground,
                   lift=lift, **base)
    if not keep:
        return r, None, None, None
    return (r, Lt_all) + r._place(lr, rp, lp, Lt_all)


def retarget(motion: Motion, target_skeleton: Skeleton, bound_mapping: BoundMapping, *,
             alignment: Alignment | None = None, scale: float | None = None, name: str | None = None,
             stats_frames: int | None = STATS_FRAMES, direct: bool = True) -> Motion:
    """``motion`` on ``target_skeleton`` through ``bound_mapping``.

    The result has the target skeleton exactly (names, hierarchy, offsets, rest
    rotations) and the source's frame count and fps.  Bone lengths are the
    target's: ``local_pos`` is None, except where the target's body root is
    not joint 0, whose translation then carries the path, or where the target
    has IK effectors, whose translations put them at their legs' ends (see
    :meth:`Retargeter._place`).  Options as :func:`build_retargeter`.
    """
    if target_skeleton is not bound_mapping.target:
        t = bound_mapping.target
        if (target_skeleton.names != t.names or not np.array_equal(target_skeleton.parents, t.parents)
                or not np.allclose(target_skeleton.offsets, t.offsets)):
            raise ValueError("target_skeleton is not the mapping's target skeleton")
    _, Lt, root, lp = _build(bound_mapping, motion, alignment, scale, stats_frames, direct, keep=True)
    return Motion(target_skeleton, motion.fps, Lt, root, lp, motion.name if name is None else name)
