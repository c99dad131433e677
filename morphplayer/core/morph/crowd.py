"""The crowd path: the morph of more than :attr:`~.rig.MorphRig.SMALL` characters in float32.

The same blend as :mod:`.small`, laid out joint-major with the characters
last, ``(M, C, N)`` (``M`` meta joints in the breadth-first order, ``C``
components, ``N`` characters), so each numpy call works on all characters
and each per-joint constant matrix (sandwich, quaternion product, rotation
matrix, skinning) is a batched GEMM with the characters as its columns; FK
one depth level at a time.  Temporaries live in a per-size workspace and
results may overwrite an earlier result (``out=``).
"""
from __future__ import annotations

import numpy as np

from ..quat import QMUL_TABLE, QROT_TABLE
from .output import RigOutput
from .tables import RigTables

__all__ = ["CrowdPath", "LazyOutput"]

_LAST_ROW = np.array([0.0, 0.0, 0.0, 1.0], np.float32)[:, None]


class CrowdPath(RigTables):
    """:meth:`_run_large`, the crowd path of :class:`~.rig.MorphRig`."""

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
        for s, a, ro, pr, oi, cws in self._frame_coords(ta, tb, w):
            alpha[s, 0] = a
            rowoff[s, 0] = ro
            prow[s] = pr
            oidx[s, 0] = oi
            coef[s, 0], coef[s, 1], coef[s, 2] = cws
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
        reuse = isinstance(out, LazyOutput) and out._W.shape == (M, 4, 4, N)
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
        return LazyOutput(W, ln, self.rank, out_sk, sig, sk)


class LazyOutput(RigOutput):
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
