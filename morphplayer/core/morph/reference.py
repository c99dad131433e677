"""The reference path: the morph the readable way, and poses drawn like the morph's.

:meth:`ReferencePath.pose` samples each clip with :meth:`Motion.sample`,
takes it into the meta frames by quaternion products, blends by
:func:`.quat.qslerp` and lerps, and leaves FK to :func:`.fk.fk`: the BVH
export and the reference the fast paths (:mod:`.small`, :mod:`.crowd`) are
tested against.  :meth:`ReferencePath.skin_pose` draws any meta pose
(another blend's, :mod:`..inertialize`) with the morph's scales and dissolve.
Shapes: ``N`` samples, ``M`` meta joints in meta joint order.
"""
from __future__ import annotations

import numpy as np

from ..fk import fk
from ..quat import QROT_TABLE, qidentity, qmul, qrot, qslerp
from .output import RigOutput
from .tables import RigTables

__all__ = ["ReferencePath"]


class ReferencePath(RigTables):
    """:meth:`pose`, :meth:`side_poses`, :meth:`side_world` and :meth:`skin_pose`
    of :class:`~.rig.MorphRig`."""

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


    def side_world(self, s: int, t):
        """Meta world rotations/positions ``((N, M, 4), (N, M, 3))`` of side ``s``
        alone (``w`` = 0 or 1) at its clip times ``t (N,)``."""
        t = np.atleast_1d(np.asarray(t, np.float64))
        lr, rp, lp = self.pose(t, t, np.full(t.shape, float(s)))
        return fk(self.meta.skeleton, lr, rp, lp)
