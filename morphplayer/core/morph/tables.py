"""The rig's per-settings tables: what :class:`~.rig.MorphRig` builds once and
every evaluation path reads.

Per side ``s`` (0 = A, 1 = B), in the breadth-first order of
:class:`.layout.TreeLayout` (``M`` meta joints, ``J_s`` clip joints, ``F_s``
frames, ``F_s - 1`` frame pairs; a one-frame clip is doubled):

- rotation slerp tables (``q(a) = q0 cos(a theta) + v sin(a theta)``, per
  frame pair and clip joint, plus an identity column ``J_s``): ``_QV
  (rows, 8)`` ``[q0, v]``, ``_TH (rows,)`` ``theta``, side ``s`` from row
  ``_rbase[s]``, ``_J1[s] = J_s + 1`` rows per frame pair; ``_col (2, M)``
  the column each meta joint reads (the identity where the side lacks it);
- root rows ``_R9 (pairs, 9)`` ``[p0, dp, loop travel]`` per frame pair, B's
  already re-aligned, side ``s`` from row ``_pbase[s]``;
- bone offsets in meta frames: at rest ``_off (2, M, 3)``, ``_len (2, M)``;
  for clips that move joints per frame pair ``_OT (pairs * M, 6)`` ``[o0,
  do]`` (else None), side ``s`` from row ``_obase[s]``;
- the "sandwich" ``_S (2, M, 4, 4)``: the constant left/right quaternion
  products ``tr_rot * l * q`` taking a clip's local rotation into the meta
  frame, B's root carrying the re-alignment yaw;
- skinning (:mod:`.stretch`): ``_sk_nodes``, ``_C``, ``_sig0``, ``_sig1``.
"""
from __future__ import annotations

import math

import numpy as np

from ..meta_skeleton import MetaSkeleton
from ..quat import qidentity, qleft_mat, qright_mat, qrot, qslerp_table
from .layout import TreeLayout
from .output import RigOutput
from .stretch import skin_tables

__all__ = ["RigTables", "yaw_matrix"]


def yaw_matrix(angle: float) -> np.ndarray:
    """``(3, 3)`` rotation by ``angle`` radians about +Y."""
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


class RigTables:
    """The tables of the blend of ``motions = (motion_a, motion_b)`` on ``meta``
    (arguments: :class:`~.rig.MorphRig`); the evaluation paths derive from it."""

    def __init__(self, meta: MetaSkeleton, motions, loops=(False, False), skins=(None, None)):
        self.meta = meta
        self.motions = tuple(motions)
        self.loops = tuple(bool(x) for x in loops)
        for s, (m, sk) in enumerate(zip(self.motions, (meta.a, meta.b))):
            if m.skeleton.num_joints != sk.num_joints or tuple(m.skeleton.names) != tuple(sk.names):
                raise ValueError(f"motion {'AB'[s]} is not on the meta-skeleton's {'AB'[s]} skeleton")
        M = meta.num_joints
        self.M = M
        lay = self.layout = TreeLayout(meta.parents, meta.skeleton.depth)
        order, rank = lay.order, lay.rank
        self.order, self.rank, self.ipar, self.levels, self.jumps = order, rank, lay.ipar, lay.levels, lay.jumps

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

        # ---- skins and the shrink of one-side parts
        sk = skin_tables(meta, skins, rank)
        self.skins, self.rho = sk.skins, sk.rho
        self._K, self._sk_nodes, self._C, self._sig0, self._sig1 = sk.K, sk.nodes, sk.C, sk.sig0, sk.sig1

        self.yaw = 0.0
        self.shift = np.zeros(3)
        self._side_R = np.stack([np.eye(3), np.eye(3)])
        self._side_T = np.zeros((2, 3))
        self._build_sandwich()
        self._cache = {}
        self._ground = {}

    # ------------------------------------------------------------ re-alignment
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
        return self.layout.fk(lm)

    def _frame_coords(self, ta, tb, w):
        """Per side ``s`` the frame coordinates of clip times ``ta``, ``tb`` and
        weights ``w`` (each ``(N,)``), as the table rows the fast paths read:
        yields ``(s, alpha, rowoff, prow, oidx, (cw, cw * alpha, cw * cycles))``,
        each ``(N,)``: the fraction between frames, the first slerp-table row,
        the root row, the bone-offset row, and the root's weights (``cw`` the
        side's weight, ``1 - w`` for A, ``w`` for B)."""
        for s, t in enumerate((ta, tb)):
            i0, a, c = self._coords(t, s)
            cw = (1.0 - w) if s == 0 else w
            yield (s, a, self._rbase[s] + i0 * self._J1[s], self._pbase[s] + i0, self._obase[s] + i0 * self.M,
                   (cw, cw * a, cw * c))
