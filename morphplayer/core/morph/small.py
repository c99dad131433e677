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

from .. import kernels
from ..quat import QROT_TABLE
from .output import RigOutput
from .tables import RigTables

__all__ = ["SmallPath", "KernelOutput"]

_PHASE = np.array([0.5 * np.pi, 0.0])
_NO_SKIN = np.zeros((1, 1, 4, 4))
_NO_SIG = np.zeros((1, 1))


class KernelOutput(RigOutput):
    """A :class:`RigOutput` of the compiled kernel, keeping its whole skinning
    and scale arrays (``_sk (N, K, 4, 4)``, ``_sig (N, K)``; None without
    skinning) so a later frame can overwrite them (``out=``)."""
    _sk = None
    _sig = None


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
        ``ta``, ``tb`` and weights ``w`` (each ``(N,)``): the compiled kernel
        when it is ready (:mod:`..kernels`), else numpy."""
        k = kernels.kernel()
        if k is not None:
            return self._run_kernel(k, np.stack([ta, tb, w], axis=1), skin)
        return self._run_small_numpy(ta, tb, w, skin)

    def _run_small_numpy(self, ta, tb, w, skin) -> RigOutput:
        """:meth:`_run_small` in numpy (the reference of the kernel)."""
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
        """:meth:`evaluate` for one character, clip times and weight as floats:
        the compiled kernel when it is ready (:mod:`..kernels`), else numpy."""
        k = kernels.kernel()
        if k is not None:
            tw = self._kernel_tables()[5]  # reused: the kernel reads it only during the call
            tw[0, 0], tw[0, 1], tw[0, 2] = ta, tb, w
            return self._run_kernel(k, tw, skin)
        return self.evaluate1_numpy(ta, tb, w, skin)

    def evaluate1_numpy(self, ta: float, tb: float, w: float, skin: bool = True) -> RigOutput:
        """:meth:`evaluate1` in numpy (frame coordinates in plain Python: fewer
        numpy calls); the reference of the kernel."""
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

    def _kernel_tables(self) -> tuple:
        """The rig's tables packed as :func:`..kernels.morph_frames` takes them
        (rebuilt when re-alignment replaces the sandwich and root rows)."""
        kt = getattr(self, "_ktab", None)
        if kt is None or kt[0] is not self._S or kt[1] is not self._R9:
            c = np.ascontiguousarray
            f8, i8 = np.float64, np.int64
            ii = np.concatenate([self._nfr, np.array(self.loops, i8), self._rbase, self._pbase, self._obase,
                                 self._J1, [int(self._animated), 1]]).astype(i8)
            jt = c(np.concatenate([self._col, self.ipar[None], self.order[None]]), i8)
            jf = c(np.concatenate([self._off[0], self._off[1], self._dO, self._len[0][:, None],
                                   self._dlen[:, None]], axis=1), f8)
            ks = c(np.concatenate([self._C.reshape(-1, 16), self._sig0[:, None], self._sig1[:, None]], axis=1), f8)
            OT = self._OT if self._animated else np.zeros((1, 6))
            F, I = kernels.pack_tables(self._fps, ii, jt, jf, self._QV, self._TH, self._S, self._R9, OT, ks,
                                       self._sk_nodes)
            I0 = I.copy()
            I0[5 + 13] = 0  # the same tables, skinning off
            kt = self._ktab = (self._S, self._R9, F, I, I0, np.empty((1, 3)))
        return kt

    def _run_kernel(self, k, tw, skin, out=None) -> RigOutput:
        """The morph by the compiled kernel ``k`` for ``tw (N, 3)`` (``ta``,
        ``tb``, ``w`` per character), float64.  Fresh output arrays (a frame
        keeps its own) unless ``out`` is an earlier :class:`KernelOutput` of
        the same size, whose arrays are overwritten."""
        _, _, F, I, I0, _ = self._kernel_tables()
        N, M, K = tw.shape[0], self.M, self._sk_nodes.shape[0]
        reuse = isinstance(out, KernelOutput) and out.world.shape == (N, M, 4, 4) and (out._sk is not None) == skin
        world = out.world if reuse else np.empty((N, M, 4, 4))
        length = out.length if reuse else np.empty((N, M))
        if not skin:
            k(tw, F, I0, world, length, _NO_SKIN, _NO_SIG)
            return out if reuse else KernelOutput(world, length, [None, None], [None, None])
        sk = out._sk if reuse else np.empty((N, K, 4, 4))
        sig = out._sig if reuse else np.empty((N, K))
        k(tw, F, I, world, length, sk, sig)
        if reuse:
            return out
        ka = self._K[0]
        res = KernelOutput(world, length, [sk[:, :ka], sk[:, ka:]], [sig[:, :ka], sig[:, ka:]])
        res._sk, res._sig = sk, sig
        return res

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
