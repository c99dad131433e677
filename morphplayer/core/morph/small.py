"""The small path: the morph of up to :attr:`~.rig.MorphRig.SMALL` characters in float64.

Per-call overhead dominates there, so numpy calls are few: one gather of
both clips' slerp tables (:mod:`.tables`), one batched 4x4 matmul for all
the sandwiches, local rotation matrices from one outer product and one
matmul, and FK by pointer jumping over the tree (:class:`.layout.TreeLayout`).
Shapes: ``N`` characters, ``M`` meta joints in the breadth-first order,
sides last but one (``(N, 2, M, ...)``).
"""
from __future__ import annotations

import math

import numpy as np

from ..quat import QROT_TABLE
from .output import RigOutput
from .tables import RigTables

__all__ = ["SmallPath"]

_PHASE = np.array([0.5 * np.pi, 0.0])


class SmallPath(RigTables):
    """:meth:`_run_small` and :meth:`evaluate1` of :class:`~.rig.MorphRig`."""

    def _buffers(self, N: int) -> dict:
        """Per-size float64 buffers (kept for the last few sizes): local matrices
        ``lm (N, M, 4, 4)`` and the frame coordinates ``(N, 2, ...)``."""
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

    def _run_small(self, ta, tb, w, skin) -> RigOutput:
        """The :class:`RigOutput` of ``N <= SMALL`` characters at clip times
        ``ta``, ``tb`` and weights ``w`` (each ``(N,)``)."""
        N = ta.shape[0]
        b = self._buffers(N)
        alpha, rowoff, prow, coef = b["alpha"], b["rowoff"], b["prow"], b["coef"]
        for s, a, ro, pr, oi, cws in self._frame_coords(ta, tb, w):
            alpha[:, s, 0] = a
            rowoff[:, s, 0] = ro
            prow[:, s] = pr
            b["oidx"][:, s, 0] = oi
            coef[:, s, 0], coef[:, s, 1], coef[:, s, 2] = cws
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
