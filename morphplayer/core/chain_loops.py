""":func:`.chain_fit.chain_rotation` as plain loops, compiled by
:mod:`.plant_kernels` (``kernel("chain")``): the same fixed-point rounds,
starts, reflection and collinearity tests and final choice, with the 3 x 3
products written out and the SVD numba's (LAPACK ``gesdd`` through scipy).
The numpy function is the fallback and the reference; the two agree to
round-off (~1e-15 on the rotation's entries), not bit for bit: OpenBLAS sums
its small products in its own order.  numpy's per-call set-up on 3 x 3
matrices (~60 calls a joint, ~0.45 ms) was the cost this removes.
"""
from __future__ import annotations

import numpy as np

__all__ = ["chain_rotation_loop"]


def _cost(R, X, Y, wb, V, C, U, wc):
    """:func:`.chain_fit.chain_cost` of one ``R (3, 3)``."""
    tot_b = 0.0
    for i in range(X.shape[0]):
        s = 0.0
        for r in range(3):
            b = R[r, 0] * X[i, 0] + R[r, 1] * X[i, 1] + R[r, 2] * X[i, 2] - Y[i, r]
            s += b * b
        tot_b += s * wb[i]
    tot_c = 0.0
    for i in range(V.shape[0]):
        a0 = R[0, 0] * V[i, 0] + R[0, 1] * V[i, 1] + R[0, 2] * V[i, 2] + C[i, 0]
        a1 = R[1, 0] * V[i, 0] + R[1, 1] * V[i, 1] + R[1, 2] * V[i, 2] + C[i, 1]
        a2 = R[2, 0] * V[i, 0] + R[2, 1] * V[i, 1] + R[2, 2] * V[i, 2] + C[i, 2]
        n = max(np.sqrt(a0 * a0 + a1 * a1 + a2 * a2), 1e-300)
        d0, d1, d2 = a0 / n - U[i, 0], a1 / n - U[i, 1], a2 / n - U[i, 2]
        tot_c += (d0 * d0 + d1 * d1 + d2 * d2) * wc[i]
    return tot_b + tot_c


def _lengths(R, V, C, L):
    """``L[i] = |R V_i + C_i|``."""
    for i in range(V.shape[0]):
        a0 = R[0, 0] * V[i, 0] + R[0, 1] * V[i, 1] + R[0, 2] * V[i, 2] + C[i, 0]
        a1 = R[1, 0] * V[i, 0] + R[1, 1] * V[i, 1] + R[1, 2] * V[i, 2] + C[i, 1]
        a2 = R[2, 0] * V[i, 0] + R[2, 1] * V[i, 1] + R[2, 2] * V[i, 2] + C[i, 2]
        L[i] = np.sqrt(a0 * a0 + a1 * a1 + a2 * a2)


def chain_rotation_loop(X, Y, wb, V, C, U, wc, L1, R0, eps, iters, out):
    """:func:`.chain_fit.chain_rotation` (its arguments, ``iters`` its
    ``ITERS``) into ``out (3, 3)``."""
    nb, nc = X.shape[0], V.shape[0]
    Hb = np.zeros((3, 3))
    for i in range(nb):
        w = wb[i]
        for r in range(3):
            for c in range(3):
                Hb[r, c] += w * X[i, r] * Y[i, c]
    sc = np.sqrt(wc)
    L = np.empty((2, nc))
    _lengths(R0, V, C, L[0])
    L[1, :] = L1
    R = np.empty((2, 3, 3))
    R[0] = R0
    R[1] = R0
    Rn = np.empty((2, 3, 3))
    Ln = np.empty((2, nc))
    H = np.empty((3, 3))
    for _ in range(iters):
        ok0 = False
        ok1 = False
        for s in range(2):
            for r in range(3):
                for c in range(3):
                    H[r, c] = Hb[r, c]
            for i in range(nc):
                iL = 1.0 / max(L[s, i], eps)
                w2 = sc[i] * sc[i]
                for r in range(3):
                    vr = V[i, r] * iL
                    for c in range(3):
                        H[r, c] += w2 * vr * (U[i, c] - C[i, c] * iL)
            Us, S, Vt = np.linalg.svd(H)
            for r in range(3):
                for c in range(3):
                    Rn[s, r, c] = Vt[0, r] * Us[c, 0] + Vt[1, r] * Us[c, 1] + Vt[2, r] * Us[c, 2]
            m = Rn[s]
            det = (m[0, 0] * (m[1, 1] * m[2, 2] - m[1, 2] * m[2, 1]) - m[0, 1] * (m[1, 0] * m[2, 2] - m[1, 2] * m[2, 0])
                   + m[0, 2] * (m[1, 0] * m[2, 1] - m[1, 1] * m[2, 0]))
            if det < 0.0:  # a reflection: the nearest rotation flips the weakest axis
                for r in range(3):
                    for c in range(3):
                        Rn[s, r, c] = Vt[0, r] * Us[c, 0] + Vt[1, r] * Us[c, 1] - Vt[2, r] * Us[c, 2]
            ok = S[1] > 1e-9 * S[0]  # else the rows define no rotation (collinear): keep the last
            if ok:
                R[s] = Rn[s]
            if s == 0:
                ok0 = ok
            else:
                ok1 = ok
        dmax = 0.0
        lmax = 0.0
        for s in range(2):
            _lengths(R[s], V, C, Ln[s])
            for i in range(nc):
                dmax = max(dmax, abs(Ln[s, i] - L[s, i]))
                lmax = max(lmax, L[s, i])
        L[:, :] = Ln
        if dmax <= 1e-9 * lmax or not (ok0 or ok1):
            break
    best = _cost(R0, X, Y, wb, V, C, U, wc)
    out[:, :] = R0
    for s in range(2):
        c = _cost(R[s], X, Y, wb, V, C, U, wc)
        if c < best:
            best = c
            out[:, :] = R[s]
