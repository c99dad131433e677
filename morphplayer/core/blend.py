"""The morph (paper 4): the per-frame blend of two clips on the meta-skeleton.

Weight curves and the transition's timing (:class:`TransitionPlan`) are
:mod:`.transition_plan`.

The blend (:class:`MorphRig`, built once per settings, evaluated per frame):
for each meta joint (:mod:`.meta_skeleton`) both sides' meta *local*
rotations ``L_A``, ``L_B`` are made from the two sampled clips (a constant
4x4 "sandwich" per joint and side: ``tr_rot * l * q``), then

- rotation: ``slerp(L_A, L_B, w)`` (in the aligned meta frames);
- bone (the offset from the meta parent, in its frame): direction of
  ``lerp(off_A, off_B, w)``, length ``lerp(len_A, len_B, w)`` exactly (a
  side where the joint does not exist has a zero offset, so one-side bones
  grow from / shrink to nothing along their own direction);
- root position: ``lerp(p_A, Y p_B + T, w)``, B's path re-aligned by one rigid
  transform about the vertical axis (:meth:`MorphRig.realign`: ``T`` puts B's
  top pair -- the hips -- on A's horizontally at the window start, and B's
  ground on A's vertically, a clip's ground being the median over its frames
  of its lowest joint or end site (:func:`.retarget.lowest_points`): files
  whose floors lie at different heights -- MakeHuman's root at the origin,
  its feet 0.9 m below; CMU's feet at 0 -- end with B on A's floor, not
  above or under it; ``Y`` is the mean relative heading of the two hips over
  the window), so the figure neither jumps nor turns;
- FK of the meta-skeleton; then per character (its mesh's joints, each a
  meta joint) a skinning matrix ``world(m) * inv(q) * scale(sigma) *
  inverse_bind``: the joint's meta world transform back in the character's
  own local frame, scaled *uniformly* by ``sigma``: 1 on its own side and
  ``rho`` on the other, ``rho`` = (rest length on the other side of the meta
  path to the joint's children, else of its own incoming bone, else of its
  end sites -- its partner's on the other side) / (the same on its own side),
  0 for a one-side joint with no length at all, its parent's for a paired one;
  ``sigma = lerp(1, rho, w)`` for A, ``lerp(rho, 1, w)`` for B.
  A part that exists on one side only has ``rho = 0``: it shrinks to a point
  as it vanishes (a uniform scale, unlike a stretch along the bone, takes its
  thickness too).  The dissolve weights are ``1 - w`` (A) and ``w`` (B).

Evaluation is exact at the ends: with ``w = 0`` the meta joints of A's joints
sit where A's FK puts them, with ``w = 1`` B's where B's does (after ``Y,
T``); clips are sampled by slerp between frames (tabulated per frame pair:
``q(a) = q0 cos(a theta) + v sin(a theta)``).

Three evaluation paths give the same numbers (tests compare them):

- :meth:`MorphRig.pose`, the readable one (:meth:`Motion.sample`,
  :func:`.quat.qslerp`, then :func:`.fk.fk` on the meta local pose):
  the BVH export and the reference;
- :meth:`MorphRig.evaluate` for up to :attr:`MorphRig.SMALL` characters
  (float64), where per-call overhead dominates, so numpy calls are few: one
  gather of both clips' slerp tables, one batched 4x4 matmul for all the
  sandwiches, local rotation matrices from one outer product and one
  matmul, and FK by pointer jumping over the tree -- ``world[j] =
  world[anc[j]] @ world[j]`` with ``anc`` doubling, ``ceil(log2(depth + 1))``
  batched matmuls, joints renumbered breadth first so each step is a
  contiguous slice;
- for crowds (more than ``SMALL``), the same blend in float32 laid out
  joint-major with the characters last, so each call works on all of them
  and each per-joint constant matrix (sandwich, quaternion product,
  rotation matrix, skinning) is a batched GEMM with the characters as its
  columns; FK one depth level at a time; temporaries live in a per-size
  workspace and results may overwrite an earlier result (``out=``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .fk import fk, world_matrices
from .meta_skeleton import MetaSkeleton
from .quat import (QMUL_TABLE, QROT_TABLE, heading_angle, qconj, qidentity, qleft_mat, qmul, qright_mat,
                   qrot, qslerp, qslerp_table)
from .transition_plan import TransitionPlan

__all__ = ["MorphRig", "RigOutput", "yaw_matrix"]


# ----------------------------------------------------------------- small helpers
def yaw_matrix(angle: float) -> np.ndarray:
    """``(3, 3)`` rotation by ``angle`` radians about +Y."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


@dataclass
class RigOutput:
    """One evaluation of N characters (meta joint order; K_s skinned joints of side s).

    world ``(N, M, 4, 4)`` meta world matrices; length ``(N, M)`` bone lengths
    (the root's is 0); skin ``[(N, K_A, 4, 4), (N, K_B, 4, 4)]`` skinning
    matrices; sigma ``[(N, K_A), (N, K_B)]`` the uniform scale in each.
    """
    world: np.ndarray
    length: np.ndarray
    skin: list
    sigma: list


class MorphRig:
    """The per-frame blend of two clips on a meta-skeleton (module docstring).

    meta: the :class:`MetaSkeleton`; motions: ``(motion_a, motion_b)`` on
    ``meta.a`` / ``meta.b``; loops: sample each clip looping (time modulo its
    duration, the root's horizontal travel per cycle accumulated) or clamped;
    skins: per side ``(joints (K,), inverse_bind (K, 4, 4))`` -- the side's
    joint of each skinned joint (a mesh's own joint order) and its inverse
    bind matrix -- or None for every joint with the rest pose as bind pose.
    Re-alignment ``(yaw, shift)``: :meth:`set_realign` / :meth:`realign`.
    """

    SMALL = 8  # up to this many characters the few-calls path (float64), more the crowd path (float32)

    def __init__(self, meta: MetaSkeleton, motions, loops=(False, False), skins=(None, None)):
        self.meta = meta
        self.motions = tuple(motions)
        self.loops = tuple(bool(x) for x in loops)
        for s, (m, sk) in enumerate(zip(self.motions, (meta.a, meta.b))):
            if m.skeleton.num_joints != sk.num_joints or tuple(m.skeleton.names) != tuple(sk.names):
                raise ValueError(f"motion {'AB'[s]} is not on the meta-skeleton's {'AB'[s]} skeleton")
        M = meta.num_joints
        self.M = M
        par = meta.parents
        depth = meta.skeleton.depth
        # breadth-first renumbering: levels are contiguous, parents first
        order = np.lexsort((np.arange(M), depth))
        rank = np.empty(M, np.int64)
        rank[order] = np.arange(M)
        self.order, self.rank = order, rank
        ipar = np.where(par[order] >= 0, rank[np.maximum(par[order], 0)], -1)
        self.ipar = ipar
        dep = depth[order]
        self.levels = [(int(np.searchsorted(dep, d)), int(np.searchsorted(dep, d, side="right")))
                       for d in range(1, int(dep.max()) + 1)]
        # pointer jumping: at step k the nodes of depth >= 2^k (a suffix) take their 2^k-th ancestor
        self.jumps = []
        anc = ipar.copy()
        k = 1
        while k <= dep.max():
            start = int(np.searchsorted(dep, k))
            self.jumps.append((start, anc[start:].copy()))
            nxt = anc.copy()
            ok = anc >= 0
            nxt[ok] = anc[anc[ok]]
            anc = nxt
            k *= 2

        # ---- per side clip tables (rotation slerp tables with an identity column)
        self._fps = np.array([m.fps for m in self.motions])
        self._nfr = np.array([max(m.num_frames, 2) for m in self.motions], np.int64)
        qvs, ths, rps, drps, lps = [], [], [], [], []
        self._rbase = np.zeros(2, np.int64)
        self._pbase = np.zeros(2, np.int64)
        self._obase = np.zeros(2, np.int64)
        self._J1 = np.zeros(2, np.int64)
        self._disp = np.zeros((2, 3))
        rows = prow = 0
        ti_all = meta.trans_in[:, order]
        self._tr_rot = meta.tr_rot[:, order]
        self._q = meta.q[:, order]
        animated = False
        for s, m in enumerate(self.motions):
            lr, rp = m.local_rot, m.root_pos
            if m.num_frames == 1:
                lr, rp = np.concatenate([lr, lr]), np.concatenate([rp, rp])
            q0, v, th = qslerp_table(lr)
            F1, J = q0.shape[:2]
            q0 = np.concatenate([q0, np.broadcast_to(qidentity(), (F1, 1, 4))], axis=1)
            v = np.concatenate([v, np.zeros((F1, 1, 4))], axis=1)
            th = np.concatenate([th, np.zeros((F1, 1))], axis=1)
            qvs.append(np.concatenate([q0, v], axis=-1).reshape(-1, 8))
            ths.append(th.reshape(-1))
            rps.append(rp[:-1])
            drps.append(rp[1:] - rp[:-1])
            self._rbase[s], self._pbase[s], self._J1[s] = rows, prow, J + 1
            self._obase[s] = prow * M
            rows += F1 * (J + 1)
            prow += F1
            if self.loops[s]:
                self._disp[s] = (rp[-1] - rp[0]) * (1.0, 0.0, 1.0)
            # bone offsets per frame in meta frames (constant unless the clip moves joints)
            ti = ti_all[s]
            tr = np.broadcast_to(m.skeleton.offsets, (m.num_frames,) + m.skeleton.offsets.shape)
            if m.local_pos is not None:
                moving = m.translated_joints()
                animated |= bool(np.any(moving[np.maximum(ti, 0)] & (ti >= 0)))
                tr = m.local_pos
            o = np.where((ti >= 0)[None, :, None], qrot(self._tr_rot[s][None], tr[:, np.maximum(ti, 0)]), 0.0)
            if m.num_frames == 1:
                o = np.concatenate([o, o])
            lps.append(np.concatenate([o[:-1], o[1:] - o[:-1]], axis=-1).reshape(-1, 6))
        self._QV, self._TH = np.concatenate(qvs), np.concatenate(ths)
        self._RP0, self._dRP = np.concatenate(rps), np.concatenate(drps)
        self._prow_side = np.concatenate([np.zeros(len(rps[0]), np.int64), np.ones(len(rps[1]), np.int64)])
        rot_in = meta.rot_in[:, order]  # (2, M) internal order
        self._col = np.where(rot_in >= 0, rot_in, (self._J1 - 1)[:, None])  # identity column
        self._animated = animated
        self._OT = np.concatenate(lps) if animated else None
        self._ocol = np.arange(M)

        # ---- bones at rest: offsets (2, M, 3) and lengths per side
        off = meta.offset[:, order]
        self._off = off
        self._dO = off[1] - off[0]
        self._len = np.linalg.norm(off, axis=-1)
        self._dlen = self._len[1] - self._len[0]

        # ---- skins
        self.skins = []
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
            self.skins.append((joints, ib))
            nodes = meta.node_of(s)[joints]
            qinv = qconj(meta.q[s, nodes])
            C.append(np.einsum("kij,kjl->kil", world_matrices(qinv, np.zeros((len(nodes), 3))), ib))
            sk_nodes.append(rank[nodes])
            rho.append(_stretch_ratio(meta, s)[joints])
        self._K = [len(n) for n in sk_nodes]
        self._sk_nodes = np.concatenate(sk_nodes)
        self._C = np.concatenate(C)
        self._sig0 = np.concatenate([np.ones(self._K[0]), rho[1]])
        self._sig1 = np.concatenate([rho[0] - 1.0, 1.0 - rho[1]])
        self.rho = rho

        self.yaw = 0.0
        self.shift = np.zeros(3)
        self._side_R = np.stack([np.eye(3), np.eye(3)])
        self._side_T = np.zeros((2, 3))
        self._build_sandwich()
        self._cache = {}
        self._ground = {}

    # ------------------------------------------------------------ build helpers
    def _build_sandwich(self):
        S = qleft_mat(self._tr_rot) @ qright_mat(self._q)  # (2, M, 4, 4)
        yq = np.array([math.cos(self.yaw / 2), 0.0, math.sin(self.yaw / 2), 0.0])
        S[1, 0] = qleft_mat(yq) @ S[1, 0]  # B's root carries the re-alignment
        self._S = S
        self._yq = yq
        self._large = None  # float32 tables of the crowd path, rebuilt on demand
        self._ws = getattr(self, "_ws", {})
        # root table rows [p0, dp, loop travel] per frame pair, B's already re-aligned
        side = self._prow_side
        R = self._side_R[side]
        T = self._side_T[side]
        p0 = np.einsum("rij,rj->ri", R, self._RP0) + T
        dp = np.einsum("rij,rj->ri", R, self._dRP)
        disp = np.einsum("rij,rj->ri", R, self._disp[side])
        self._R9 = np.concatenate([p0, dp, disp], axis=1)

    def set_realign(self, yaw: float, shift) -> None:
        """Re-align B by a rotation of ``yaw`` radians about +Y, then ``shift (3,)``."""
        self.yaw = float(yaw)
        self.shift = np.asarray(shift, dtype=np.float64).reshape(3).copy()
        self._side_R = np.stack([np.eye(3), yaw_matrix(self.yaw)])
        self._side_T = np.stack([np.zeros(3), self.shift])
        self._build_sandwich()

    def realign(self, plan: TransitionPlan, samples: int = 16) -> tuple:
        """Set and return ``(yaw, shift)`` for ``plan`` (see module docstring)."""
        u = np.linspace(0.0, plan.length, samples)
        ta, tb, _ = plan.times(plan.start + u)
        self.set_realign(0.0, np.zeros(3))
        top = self.meta.top
        wa = self.side_world(0, ta)
        wb = self.side_world(1, tb)
        rel = qmul(wa[0][:, top], qconj(wb[0][:, top]))
        ang = heading_angle(rel)
        yaw = float(np.arctan2(np.sin(ang).mean(), np.cos(ang).mean()))
        pa, pb = wa[1][0, top], wb[1][0, top]
        shift = pa - yaw_matrix(yaw) @ pb
        shift[1] = self.ground(0) - self.ground(1)
        self.set_realign(yaw, shift)
        return self.yaw, self.shift.copy()

    GROUND_FRAMES = 256  # frames a ground is measured on (evenly spaced over longer clips)

    def ground(self, s: int) -> float:
        """Side ``s``'s ground: the median over its clip's frames of its lowest
        joint or end site (module docstring), cached (the clips are fixed)."""
        g = self._ground.get(s)
        if g is None:
            from .retarget import lowest_points
            m = self.motions[s]
            F = m.num_frames
            idx = np.unique(np.linspace(0, F - 1, min(F, self.GROUND_FRAMES)).round().astype(np.int64))
            sc = getattr(m, "local_scale", None)
            wr, wp = fk(m.skeleton, m.local_rot[idx], m.root_pos[idx],
                        None if m.local_pos is None else m.local_pos[idx],
                        local_scale=None if sc is None else sc[idx])
            g = self._ground[s] = float(np.median(lowest_points(m.skeleton, wr, wp)))
        return g

    def side_world(self, s: int, t):
        """Meta world rotations/positions ``((N, M, 4), (N, M, 3))`` of side ``s``
        alone (``w`` = 0 or 1) at its clip times ``t (N,)``."""
        t = np.atleast_1d(np.asarray(t, np.float64))
        lr, rp, lp = self.pose(t, t, np.full(t.shape, float(s)))
        return fk(self.meta.skeleton, lr, rp, lp)

    # ------------------------------------------------------------ sampling
    def _coords(self, t, s):
        """Clip times ``(N,)`` of side ``s`` -> frame ``i0 (N,)``, fraction ``(N,)``, cycles ``(N,)``."""
        F = int(self._nfr[s])
        f = t * self._fps[s]
        if self.loops[s]:
            cyc = np.floor(f / (F - 1))
            f = f - cyc * (F - 1)
        else:
            cyc = np.zeros_like(f)
            f = np.clip(f, 0.0, F - 1)
        i0 = np.minimum(f.astype(np.int64), F - 2)
        return i0, f - i0, cyc

    def sample_times(self, ta, tb):
        """Wrap/clamp clip times as the rig samples them: ``(ta, tb)`` arrays."""
        out = []
        for s, t in enumerate((ta, tb)):
            t = np.asarray(t, np.float64)
            dur = (self._nfr[s] - 1) / self._fps[s]
            out.append(np.mod(t, dur) if self.loops[s] else np.clip(t, 0.0, dur))
        return tuple(out)

    # ------------------------------------------------------------ reference path
    def pose(self, ta, tb, w):
        """Meta pose(s), the readable way: ``(local_rot (N, M, 4), root_pos (N, 3),
        local_pos (N, M, 3))`` in meta joint order (``local_pos[:, 0]`` = root_pos),
        for clip times ``ta``, ``tb`` and weights ``w`` (each ``(N,)``)."""
        ta, tb, w = (np.atleast_1d(np.asarray(x, np.float64)) for x in (ta, tb, w))
        N = max(ta.shape[0], tb.shape[0], w.shape[0])
        ta, tb, w = (np.broadcast_to(x, (N,)) for x in (ta, tb, w))
        Ls, roots, offs = self.side_poses(ta, tb)
        lr = qslerp(Ls[0], Ls[1], w[:, None])
        root = roots[0] + w[:, None] * (roots[1] - roots[0])
        la, lb = (np.linalg.norm(o, axis=-1) for o in offs)
        v = offs[0] + w[:, None, None] * (offs[1] - offs[0])
        n = np.linalg.norm(v, axis=-1, keepdims=True)
        ln = la + w[:, None] * (lb - la)
        lp = v * (ln[..., None] / np.maximum(n, 1e-12))
        lp[:, 0] = root
        return lr, root, lp

    def skin_pose(self, lr, lp, w, skin: bool = True) -> RigOutput:
        """World matrices, bone lengths and skinning matrices of N given meta
        poses -- ``lr (N, M, 4)``, ``lp (N, M, 3)`` (``lp[:, 0]`` the root) in
        meta joint order, as :meth:`pose` returns them -- with the figures'
        scales and dissolve at weights ``w (N,)``: another blend's poses
        (:mod:`.inertialize`) drawn like this one's."""
        lr = np.asarray(lr, np.float64)[:, self.order]
        lp = np.asarray(lp, np.float64)[:, self.order]
        N, M = lr.shape[0], self.M
        w = np.broadcast_to(np.asarray(w, np.float64).reshape(-1), (N,))
        lm = np.zeros((N, M, 4, 4))
        lm[..., 3, 3] = 1.0
        lm[..., :3, 3] = lp
        lm[..., :3, :3] = (np.matmul((lr[..., :, None] * lr[..., None, :]).reshape(N, M, 16), QROT_TABLE)
                           .reshape(N, M, 3, 3))
        ln = np.linalg.norm(lp, axis=-1)
        ln[:, 0] = 0.0
        W = self._fk(lm, N)
        return self._output(W, ln, self._sig0 + w[:, None] * self._sig1 if skin else None)

    def side_poses(self, ta, tb, sides=(0, 1)):
        """Each side alone in meta frames at its clip times ``ta``, ``tb`` (each
        ``(N,)``): ``(L, root, off)``, lists over the sides A, B of meta local
        rotations ``(N, M, 4)``, root positions ``(N, 3)`` (B's re-aligned) and
        bone offsets ``(N, M, 3)`` (zero where the side lacks the joint); a side
        not in ``sides`` is not sampled (None)."""
        meta = self.meta
        Ls, roots, offs = [None, None], [None, None], [None, None]
        for s, (m, t) in enumerate(zip(self.motions, (ta, tb))):
            if s not in sides:
                continue
            N = t.shape[0]
            mode = "loop" if self.loops[s] else "clamp"
            lr, rp, lp = m.sample(t, mode)
            if self.loops[s] and m.num_frames > 1:
                rp = rp + np.floor(t * m.fps / (m.num_frames - 1))[:, None] * self._disp[s]
            x = np.where((meta.rot_in[s] >= 0)[None, :, None], lr[:, np.maximum(meta.rot_in[s], 0)], qidentity())
            L = qmul(qmul(meta.tr_rot[s][None], x), meta.q[s][None])
            if s == 1:
                L[:, 0] = qmul(self._yq, L[:, 0])
            Ls[s] = L
            roots[s] = rp @ self._side_R[s].T + self._side_T[s]
            tr = m.skeleton.offsets if lp is None else lp
            tr = np.broadcast_to(tr, (N,) + m.skeleton.offsets.shape)
            ti = meta.trans_in[s]
            o = np.where((ti >= 0)[None, :, None], qrot(meta.tr_rot[s][None], tr[:, np.maximum(ti, 0)]), 0.0)
            offs[s] = o
        return Ls, roots, offs

    # ------------------------------------------------------------ fast path
    def _buffers(self, N: int) -> dict:
        b = self._cache.get(N)
        if b is None:
            M = self.M
            lm = np.zeros((N, M, 4, 4))
            lm[..., 3, 3] = 1.0
            b = {"lm": lm, "alpha": np.zeros((N, 2, 1)), "rowoff": np.zeros((N, 2, 1), np.int64),
                 "prow": np.zeros((N, 2), np.int64), "coef": np.zeros((N, 2, 3)),
                 "oidx": np.zeros((N, 2, 1), np.int64), "wv": np.zeros((N, 1, 2))}
            if len(self._cache) > 4:
                self._cache.clear()
            self._cache[N] = b
        return b

    def evaluate(self, ta, tb, w, skin: bool = True, out: RigOutput | None = None) -> RigOutput:
        """World matrices, bone lengths and skinning matrices of N characters at
        clip times ``ta``, ``tb`` and weights ``w`` (each ``(N,)`` or scalars).

        More than :attr:`SMALL` characters take the float32 crowd path; there
        ``out`` (an earlier result for the same N) has its arrays overwritten
        instead of new ones allocated, as a renderer that uploads them each
        frame would do."""
        ta = np.asarray(ta, np.float64).reshape(-1)
        tb = np.asarray(tb, np.float64).reshape(-1)
        w = np.asarray(w, np.float64).reshape(-1)
        N = max(ta.shape[0], tb.shape[0], w.shape[0])
        if N == 1:
            return self.evaluate1(float(ta[0]), float(tb[0]), float(w[0]), skin)
        ta, tb, w = (np.broadcast_to(x, (N,)) for x in (ta, tb, w))
        if N > self.SMALL:
            return self._run_large(ta, tb, w, skin, out)
        b = self._buffers(N)
        alpha, rowoff, prow, coef = b["alpha"], b["rowoff"], b["prow"], b["coef"]
        for s, t in enumerate((ta, tb)):
            i0, a, c = self._coords(t, s)
            alpha[:, s, 0] = a
            rowoff[:, s, 0] = self._rbase[s] + i0 * self._J1[s]
            prow[:, s] = self._pbase[s] + i0
            b["oidx"][:, s, 0] = self._obase[s] + i0 * self.M
            cw = (1.0 - w) if s == 0 else w
            coef[:, s, 0] = cw
            coef[:, s, 1] = cw * a
            coef[:, s, 2] = cw * c
        b["wv"][:, 0, 0] = 1.0 - w
        b["wv"][:, 0, 1] = w
        return self._run(b, N, w[:, None], skin)

    def evaluate1(self, ta: float, tb: float, w: float, skin: bool = True) -> RigOutput:
        """:meth:`evaluate` for one character, clip times and weight as floats
        (frame coordinates in plain Python: fewer numpy calls)."""
        b = self._buffers(1)
        alpha, rowoff, prow, coef = b["alpha"], b["rowoff"], b["prow"], b["coef"]
        for s, t in ((0, ta), (1, tb)):
            F1 = int(self._nfr[s]) - 1
            f = t * self._fps[s]
            if self.loops[s]:
                c = math.floor(f / F1)
                f -= c * F1
            else:
                c = 0.0
                f = min(max(f, 0.0), F1)
            i0 = min(int(f), F1 - 1)
            a = f - i0
            alpha[0, s, 0] = a
            rowoff[0, s, 0] = self._rbase[s] + i0 * self._J1[s]
            prow[0, s] = self._pbase[s] + i0
            b["oidx"][0, s, 0] = self._obase[s] + i0 * self.M
            cw = (1.0 - w) if s == 0 else w
            coef[0, s, 0] = cw
            coef[0, s, 1] = cw * a
            coef[0, s, 2] = cw * c
        b["wv"][0, 0, 0] = 1.0 - w
        b["wv"][0, 0, 1] = w
        return self._run(b, 1, w, skin)

    def _run(self, b, N, wc, skin):
        """The shared per-frame body; ``wc`` is ``w`` as a float or ``(N, 1)``."""
        M = self.M
        alpha, prow = b["alpha"], b["prow"]
        # --- sample both clips (slerp tables), then each side's meta local rotations
        idx = b["rowoff"] + self._col  # (N, 2, M)
        ang = self._TH[idx] * alpha
        cs = np.sin(ang[..., None] + _PHASE)  # cos, sin
        x = np.einsum("nsmk,nsmkj->nsmj", cs, self._QV[idx].reshape(N, 2, M, 2, 4))
        L = np.matmul(self._S, x[..., None])[..., 0]  # (N, 2, M, 4)
        # --- root: lerp of A's and re-aligned B's sampled positions
        root = np.einsum("nsk,nskj->nj", b["coef"], self._R9[prow].reshape(N, 2, 3, 3))
        # --- slerp A -> B
        La, Lb = L[:, 0], L[:, 1]
        d = np.einsum("nmk,nmk->nm", La, Lb)
        sg = np.copysign(1.0, d)
        th = np.arccos(np.minimum(np.abs(d), 1.0))
        np.maximum(th, 1e-7, out=th)
        cw = np.sin(th[..., None] * b["wv"])
        cw /= np.sin(th)[..., None]
        cw[..., 1] *= sg
        q = np.einsum("nsmk,nms->nmk", L, cw)
        # --- bones: direction of lerp(off_A, off_B), length lerp(len_A, len_B)
        if self._animated:
            g = self._OT[b["oidx"] + self._ocol]
            o = g[..., :3] + alpha[..., None] * g[..., 3:]  # (N, 2, M, 3)
            lab = np.sqrt(np.einsum("nsmk,nsmk->nsm", o, o))
            v = o[:, 0] + wc[..., None] * (o[:, 1] - o[:, 0]) if N > 1 else o[:, 0] + wc * (o[:, 1] - o[:, 0])
            ln = lab[:, 0] + wc * (lab[:, 1] - lab[:, 0])
        else:
            v = self._off[0] + (wc[..., None] if N > 1 else wc) * self._dO
            ln = self._len[0] + wc * self._dlen
            if N == 1:
                v = v[None]
                ln = ln[None]
        n = np.sqrt(np.einsum("nmk,nmk->nm", v, v))
        np.maximum(n, 1e-12, out=n)
        lm = b["lm"]
        np.multiply(v, (ln / n)[..., None], out=lm[..., :3, 3])
        lm[:, 0, :3, 3] = root
        ln[:, 0] = 0.0
        # --- local matrices, FK
        lm[..., :3, :3] = (np.matmul((q[..., :, None] * q[..., None, :]).reshape(N, M, 16), QROT_TABLE)
                           .reshape(N, M, 3, 3))
        W = self._fk(lm, N)
        sg_ = None
        if skin:
            sg_ = self._sig0 + wc * self._sig1
            if N == 1:
                sg_ = sg_[None]
        return self._output(W, ln, sg_)

    def _output(self, W, ln, sg_):
        """The :class:`RigOutput` of world matrices ``W`` and bone lengths ``ln``
        (breadth-first order); with the skinned joints' shrink ``sg_`` ``(N, K)``
        also each mesh's skinning matrices (one-side parts scaled by it), else
        ``None`` for both meshes."""
        out_sk, sig = [None, None], [None, None]
        if sg_ is not None:
            G = W[:, self._sk_nodes]
            G[..., :3, :3] *= sg_[..., None, None]
            sk = np.matmul(G, self._C)
            ka = self._K[0]
            out_sk = [sk[:, :ka], sk[:, ka:]]
            sig = [sg_[:, :ka], sg_[:, ka:]]
        return RigOutput(W[:, self.rank], ln[:, self.rank], out_sk, sig)

    def _fk(self, lm, N):
        """World matrices ``(N, M, 4, 4)`` (breadth-first order) from local ones."""
        if N <= 4:
            W = lm.copy()
            for start, anc in self.jumps:
                W[:, start:] = np.matmul(W[:, anc], W[:, start:])
            return W
        W = np.empty_like(lm)
        W[:, 0] = lm[:, 0]
        ip = self.ipar
        for a, e in self.levels:
            np.matmul(W[:, ip[a:e]], lm[:, a:e], out=W[:, a:e])
        return W


    # ------------------------------------------------------------ crowd path
    def _large_tables(self):
        """float32 tables of the crowd path (component-major: characters last)."""
        if self._large is None:
            f = np.float32
            t = {"QV": np.ascontiguousarray(self._QV.T, dtype=f), "TH": self._TH.astype(f),
                 "S": self._S.astype(f), "R9": self._R9.astype(f),
                 "col": self._col[:, :, None], "off0": self._off[0][:, :, None].astype(f),
                 "dO": self._dO[:, :, None].astype(f), "len0": self._len[0][:, None].astype(f),
                 "dlen": self._dlen[:, None].astype(f), "E": QMUL_TABLE.astype(f), "KT": QROT_TABLE.T.astype(f),
                 "CT4": np.repeat(self._C.transpose(0, 2, 1), 4, axis=0).astype(f),
                 "sig0": self._sig0[:, None].astype(f), "sig1": self._sig1[:, None].astype(f)}
            if self._animated:
                t["OT"] = np.ascontiguousarray(self._OT.T, dtype=f)
            self._large = t
        return self._large

    def _workspace(self, N: int) -> dict:
        """Preallocated float32 buffers of the crowd path for N characters.

        Every temporary is written with ``out=``: fresh multi-megabyte arrays
        per frame would cost page faults (glibc maps and unmaps them), about
        as much as the arithmetic."""
        ws = self._ws.get(N)
        if ws is None:
            M, K = self.M, self._sk_nodes.shape[0]
            kmax = max(e - a for a, e in self.levels)
            f, i8 = np.float32, np.int64
            shapes = {"alpha": ((2, 1, N), f), "rowoff": ((2, 1, N), i8), "prow": ((2, N), i8),
                      "coef": ((2, 3, N), f), "oidx": ((2, 1, N), i8), "wf": ((N,), f), "w1": ((N,), f),
                      "idx": ((2, M, N), i8), "g": ((8, 2, M, N), f), "ang": ((2, M, N), f),
                      "cs": ((2, M, N), f), "x": ((4, 2, M, N), f), "t4": ((4, 2, M, N), f),
                      "L": ((2, M, 4, N), f), "R9g": ((2, N, 9), f), "root": ((3, N), f),
                      "d": ((M, N), f), "sg": ((M, N), f), "th": ((M, N), f), "inv": ((M, N), f),
                      "c0": ((M, N), f), "c1": ((M, N), f), "q": ((M, 4, N), f), "q2": ((M, 4, N), f),
                      "v": ((M, 3, N), f), "v2": ((M, 3, N), f), "n": ((M, N), f), "o": ((M, 3, N), f),
                      "Qw": ((M, 4, N), f), "outer": ((kmax, 4, 4, N), f), "outer_all": ((M, 4, 4, N), f),
                      "R": ((M, 9, N), f), "Rp": ((M - 1, 9, N), f), "vw": ((M - 1, 3, N), f),
                      "vt": ((M - 1, N), f), "sig": ((K, N), f), "G": ((K, 4, 4, N), f),
                      "X": ((4 * K, 4, N), f)}
            if self._animated:
                shapes.update({"oi": ((2, M, N), i8), "gO": ((6, 2, M, N), f), "oo": ((3, 2, M, N), f),
                               "oo2": ((3, 2, M, N), f), "lab": ((2, M, N), f)})
            ws = {k: np.empty(sh, dt) for k, (sh, dt) in shapes.items()}
            if len(self._ws) > 2:
                self._ws.clear()
            self._ws[N] = ws
        return ws

    def _slerp_large(self, T, ws):
        """slerp(L_A, L_B, w) of the crowd path into ``ws["q"] (M, 4, N)``."""
        f32 = np.float32
        L = ws["L"]
        La, Lb = L[0], L[1]
        d, sg, th, inv, c0, c1 = ws["d"], ws["sg"], ws["th"], ws["inv"], ws["c0"], ws["c1"]
        np.einsum("mkn,mkn->mn", La, Lb, out=d)
        np.copysign(f32(1.0), d, out=sg)
        np.abs(d, out=th)
        np.minimum(th, f32(1.0), out=th)
        np.arccos(th, out=th)
        np.maximum(th, f32(1e-4), out=th)
        np.sin(th, out=inv)
        np.divide(f32(1.0), inv, out=inv)
        np.multiply(th, ws["w1"], out=c0)
        np.sin(c0, out=c0)
        c0 *= inv
        np.multiply(th, ws["wf"], out=c1)
        np.sin(c1, out=c1)
        c1 *= inv
        c1 *= sg
        q, q2 = ws["q"], ws["q2"]
        np.multiply(La, c0[:, None], out=q)
        np.multiply(Lb, c1[:, None], out=q2)
        q += q2
        return q

    def _bones_large(self, T, ws):
        """Bone offsets into ``ws["o"] (M, 3, N)``; lengths ``(M, N)`` (a fresh array: an output)."""
        f32 = np.float32
        M, N = self.M, ws["wf"].shape[0]
        wf = ws["wf"]
        v = ws["v"]
        ln = np.empty((M, N), f32)
        if self._animated:
            oi, gO, oo, oo2, lab = ws["oi"], ws["gO"], ws["oo"], ws["oo2"], ws["lab"]
            np.add(ws["oidx"], self._ocol[None, :, None], out=oi)
            np.take(T["OT"], oi, axis=1, out=gO)  # (6, 2, M, N)
            np.multiply(gO[3:], ws["alpha"], out=oo)
            oo += gO[:3]
            np.multiply(oo, oo, out=oo2)
            np.sum(oo2, axis=0, out=lab)
            np.sqrt(lab, out=lab)
            np.subtract(oo[:, 1], oo[:, 0], out=oo2[:, 0])
            oo2[:, 0] *= wf
            oo2[:, 0] += oo[:, 0]
            v[...] = oo2[:, 0].transpose(1, 0, 2)
            np.subtract(lab[1], lab[0], out=ln)
            ln *= wf
            ln += lab[0]
        else:
            np.multiply(T["dO"], wf, out=v)  # (M, 3, N)
            v += T["off0"]
            np.multiply(T["dlen"], wf, out=ln)
            ln += T["len0"]
        n, o = ws["n"], ws["o"]
        np.multiply(v, v, out=ws["v2"])
        np.sum(ws["v2"], axis=1, out=n)
        np.sqrt(n, out=n)
        np.maximum(n, f32(1e-12), out=n)
        np.divide(ln, n, out=n)
        np.multiply(v, n[:, None], out=o)
        ln[0] = 0.0
        return o, ln

    def _fk_large(self, T, ws, W):
        """World matrices into ``W (M, 4, 4, N)`` (row-major per joint, characters
        last): quaternions level by level, each product one batched GEMM
        ``E @ outer(parent, local)``; then rotation matrices ``K @ outer(q, q)``;
        then positions, prefix sums of the rotated bones."""
        q, o = ws["q"], ws["o"]
        M, N = q.shape[0], q.shape[2]
        Qw = ws["Qw"]
        Qw[0] = q[0]
        ip = self.ipar
        E = T["E"]
        for a_, e_ in self.levels:
            k = e_ - a_
            outer = ws["outer"][:k]
            np.multiply(Qw[ip[a_:e_]][:, :, None], q[a_:e_, None], out=outer)  # (k, 4, 4, N)
            np.matmul(E, outer.reshape(k, 16, N), out=Qw[a_:e_])
        oa = ws["outer_all"]
        np.multiply(Qw[:, :, None], Qw[:, None], out=oa)
        R = ws["R"]
        np.matmul(T["KT"], oa.reshape(M, 16, N), out=R)  # (M, 9, N)
        W[:, :3, :3] = R.reshape(M, 3, 3, N)
        W[:, 3] = _LAST_ROW
        Rp, vw, vt = ws["Rp"], ws["vw"], ws["vt"]
        np.take(R, ip[1:], axis=0, out=Rp)
        for i in range(3):
            np.multiply(Rp[:, 3 * i], o[1:, 0], out=vw[:, i])
            for j in (1, 2):
                np.multiply(Rp[:, 3 * i + j], o[1:, j], out=vt)
                vw[:, i] += vt
        P = W[:, :3, 3]  # (M, 3, N) view
        P[0] = ws["root"]
        for a_, e_ in self.levels:
            np.add(P[ip[a_:e_]], vw[a_ - 1:e_ - 1], out=P[a_:e_])
        return W

    def _skin_large(self, T, ws, W, sk):
        """Skinning matrices into ``sk (N, K, 4, 4)`` float32; returns the scales.
        Per skinned joint and matrix row one small GEMM ``C^T @ W_row`` (the
        characters are its columns), then one 2-D transpose to characters first."""
        N = sk.shape[0]
        nodes = self._sk_nodes
        K = nodes.shape[0]
        sig = np.empty((K, N), np.float32)
        np.multiply(T["sig1"], ws["wf"], out=sig)
        sig += T["sig0"]
        G = ws["G"]
        np.take(W, nodes, axis=0, out=G)  # (K, 4, 4, N)
        G[:, :3, :3] *= sig[:, None, None]
        X = ws["X"]
        np.matmul(T["CT4"], G.reshape(4 * K, 4, N), out=X)  # (K*4 [k, i], 4 [j], N)
        np.copyto(sk.reshape(N, 16 * K), X.reshape(16 * K, N).T)
        return sig

    def _run_large(self, ta, tb, w, skin, out=None):
        """The crowd path: the same blend as :meth:`_run` in float32, laid out
        joint-major with the characters last, ``(M, C, N)``, so each numpy call
        works on all characters at once and each per-joint constant matrix is
        a batched GEMM with the characters as columns (one large GEMM would
        hand the work to OpenBLAS's threads, which on a busy machine costs
        milliseconds).  ``out``: a previous :class:`RigOutput` of this path and
        size whose arrays are reused (else fresh ones)."""
        T = self._large_tables()
        M, N = self.M, ta.shape[0]
        ws = self._workspace(N)
        alpha, rowoff, prow, coef, oidx = ws["alpha"], ws["rowoff"], ws["prow"], ws["coef"], ws["oidx"]
        for s, t in enumerate((ta, tb)):
            i0, a, c = self._coords(t, s)
            alpha[s, 0] = a
            rowoff[s, 0] = self._rbase[s] + i0 * self._J1[s]
            prow[s] = self._pbase[s] + i0
            oidx[s, 0] = self._obase[s] + i0 * M
            cw = (1.0 - w) if s == 0 else w
            coef[s, 0], coef[s, 1], coef[s, 2] = cw, cw * a, cw * c
        ws["wf"][:] = w
        ws["w1"][:] = 1.0 - w
        # --- sample both clips, sandwich into the meta frames: L (2, M, 4, N)
        idx, g, ang, cs, x, t4 = ws["idx"], ws["g"], ws["ang"], ws["cs"], ws["x"], ws["t4"]
        np.add(T["col"], rowoff, out=idx)
        np.take(T["QV"], idx, axis=1, out=g)  # (8, 2, M, N): q0, v
        np.take(T["TH"], idx, out=ang)
        ang *= alpha
        np.cos(ang, out=cs)
        np.multiply(g[:4], cs, out=x)
        np.sin(ang, out=cs)
        np.multiply(g[4:], cs, out=t4)
        x += t4
        np.matmul(T["S"], x.transpose(1, 2, 0, 3), out=ws["L"])
        # --- root (3, N)
        np.take(T["R9"], prow, axis=0, out=ws["R9g"])
        np.einsum("skn,snkc->cn", coef, ws["R9g"].reshape(2, N, 3, 3), out=ws["root"])
        self._slerp_large(T, ws)
        _, ln = self._bones_large(T, ws)
        reuse = isinstance(out, _LazyOutput) and out._W.shape == (M, 4, 4, N)
        W = out._W if reuse else np.empty((M, 4, 4, N), np.float32)
        self._fk_large(T, ws, W)
        out_sk, sig = [None, None], [None, None]
        if skin:
            K = self._sk_nodes.shape[0]
            sk = out._sk if reuse and out._sk is not None else np.empty((N, K, 4, 4), np.float32)
            sg_ = self._skin_large(T, ws, W, sk)
            ka = self._K[0]
            out_sk, sig = [sk[:, :ka], sk[:, ka:]], [sg_[:ka].T, sg_[ka:].T]
        else:
            sk = None
        if reuse:
            out.__init__(W, ln, self.rank, out_sk, sig, sk)
            return out
        return _LazyOutput(W, ln, self.rank, out_sk, sig, sk)


class _LazyOutput(RigOutput):
    """A :class:`RigOutput` whose ``world``/``length`` (meta order, characters
    first) are assembled from the crowd path's layout only when read."""

    def __init__(self, W, ln, rank, skin, sigma, sk=None):
        self._W, self._ln, self._rank, self._sk = W, ln, rank, sk
        self.skin, self.sigma = skin, sigma
        self._world = None

    @property
    def world(self):
        if self._world is None:
            M, N = self._W.shape[0], self._W.shape[3]
            self._world = np.ascontiguousarray(self._W[self._rank].reshape(16 * M, N).T).reshape(N, M, 4, 4)
        return self._world

    @world.setter
    def world(self, value):
        self._world = value

    @property
    def length(self):
        return self._ln[self._rank].T

    @length.setter
    def length(self, value):
        pass


_LAST_ROW = np.array([0.0, 0.0, 0.0, 1.0], np.float32)[:, None]


_PHASE = np.array([0.5 * np.pi, 0.0])


def _stretch_ratio(meta: MetaSkeleton, s: int) -> np.ndarray:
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
