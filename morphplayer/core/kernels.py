"""The morph's per-frame evaluation as one compiled kernel (numba), with the
numpy paths as fallback and reference.

:func:`morph_frames` is the whole of :meth:`MorphRig.evaluate`'s small path
(:mod:`.morph.small`) for N characters in one call: sample both clips from
their slerp tables, take them into the meta frames, slerp / lerp, bones, FK,
skinning matrices.  Written as plain Python loops over joints so numba can
compile it; one numpy frame costs ~100 calls (~250 us at one character), the
compiled one a few microseconds.

Compilation is never paid by a frame:

- :func:`warm_up` compiles (or loads from numba's on-disk cache, ``cache=True``)
  in a background thread; until it is done :func:`kernel` returns None and
  the callers use their numpy path;
- the cache lives next to this file (``__pycache__``) or, for a read-only
  install, in numba's user-wide cache (``NUMBA_CACHE_DIR`` when set, else
  the user's cache folder); when no folder is writable it compiles without
  a cache (each start, still in the background);
- ``MORPHPLAYER_KERNELS=0`` (or numba missing) keeps the numpy paths;
- a process that exits while the kernel loads waits for the load to end
  (cached: well under a second; a first compile: a few seconds).

Shapes and conventions are those of :mod:`.morph.tables` (breadth-first
joint order inside, meta order out).  Quaternions are wxyz.
"""
from __future__ import annotations

import contextlib
import math
import os
import threading

import numpy as np

__all__ = ["morph_frames", "pack_tables", "kernel", "warm_up", "wait", "status", "enabled", "numpy_only", "start_compile", "wait_for"]


def morph_frames(tw, F, I, world, length, sk, sigma):
    """N characters' morph into the given output arrays (nothing returned).

    The tables of :class:`~.morph.tables.RigTables` come packed in one float
    and one int array (:func:`pack_tables`), so that a call unboxes few
    arguments (each costs ~0.2 us; ``M`` meta joints, breadth-first inside;
    ``K`` skinned joints).  tw ``(N, 3)``: per character A's clip time, B's,
    the weight ``w``.  Out: world ``(N, M, 4, 4)`` and length ``(N, M)`` in
    meta order; sk ``(N, K, 4, 4)`` and sigma ``(N, K)`` when skinning is on
    (else they are not touched).
    """
    M, K, nq, nr, no = I[0], I[1], I[2], I[3], I[4]
    ii = I[5:19]
    jt = I[19:19 + 4 * M].reshape(4, M)
    ki = I[19 + 4 * M:19 + 4 * M + K]
    o0 = 2
    fi = F[0:2]
    jf = F[o0:o0 + 11 * M].reshape(M, 11)
    o0 += 11 * M
    QV = F[o0:o0 + 8 * nq].reshape(nq, 8)
    o0 += 8 * nq
    TH = F[o0:o0 + nq]
    o0 += nq
    S = F[o0:o0 + 32 * M].reshape(2, M, 4, 4)
    o0 += 32 * M
    R9 = F[o0:o0 + 9 * nr].reshape(nr, 9)
    o0 += 9 * nr
    OT = F[o0:o0 + 6 * no].reshape(no, 6)
    o0 += 6 * no
    ks = F[o0:o0 + 18 * K].reshape(K, 18)
    W = np.empty((M, 4, 4))
    N = tw.shape[0]
    animated = ii[12] != 0
    skin = ii[13] != 0
    L = np.empty((2, M, 4))
    o = np.empty((2, M, 3))
    lab = np.empty((2, M))
    coef = np.empty((2, 3))
    prow = np.empty(2, np.int64)
    lm = np.empty((4, 4))
    for n in range(N):
        wn = tw[n, 2]
        # --- frame coordinates of both clips (as RigTables._coords)
        for s in range(2):
            F1 = ii[s] - 1
            f = tw[n, s] * fi[s]
            if ii[2 + s] != 0:
                c = math.floor(f / F1) * 1.0
                f = f - c * F1
            else:
                c = 0.0
                f = min(max(f, 0.0), F1 * 1.0)
            # clamped even where f is: int() of a NaN or an overflow is undefined,
            # and numba does not check bounds (the numpy paths raise there instead)
            i0 = min(max(int(f), 0), F1 - 1)
            a = f - i0
            rowoff = ii[4 + s] + i0 * ii[10 + s]
            prow[s] = ii[6 + s] + i0
            cw = (1.0 - wn) if s == 0 else wn
            coef[s, 0] = cw
            coef[s, 1] = cw * a
            coef[s, 2] = cw * c
            # sample (slerp tables) and sandwich into the meta frames; a side
            # whose weight is exactly 0 is not read (the slerp below returns
            # the other side's rotation as is), an identity column needs no trig
            if cw != 0.0:
                for m in range(M):
                    r = rowoff + jt[s, m]
                    ang = TH[r] * a
                    if ang == 0.0:
                        ca, sa = 1.0, 0.0
                    elif abs(ang) <= 0.25:
                        # a frame pair's (half) angle is small: Taylor series to
                        # below an ulp (next terms x^13/13!, x^14/14! < 3e-18),
                        # a few multiplies instead of two libm calls
                        x2 = ang * ang
                        sa = ang * (1.0 - x2 / 6.0 * (1.0 - x2 / 20.0 * (1.0 - x2 / 42.0 * (
                            1.0 - x2 / 72.0 * (1.0 - x2 / 110.0)))))
                        ca = 1.0 - x2 / 2.0 * (1.0 - x2 / 12.0 * (1.0 - x2 / 30.0 * (1.0 - x2 / 56.0 * (
                            1.0 - x2 / 90.0 * (1.0 - x2 / 132.0)))))
                    else:
                        ca, sa = math.cos(ang), math.sin(ang)
                    x0 = QV[r, 0] * ca + QV[r, 4] * sa
                    x1 = QV[r, 1] * ca + QV[r, 5] * sa
                    x2 = QV[r, 2] * ca + QV[r, 6] * sa
                    x3 = QV[r, 3] * ca + QV[r, 7] * sa
                    for i in range(4):
                        L[s, m, i] = S[s, m, i, 0] * x0 + S[s, m, i, 1] * x1 + S[s, m, i, 2] * x2 + S[s, m, i, 3] * x3
            if animated:
                g0 = ii[8 + s] + i0 * M
                for m in range(M):
                    g = g0 + m
                    q = 0.0
                    for i in range(3):
                        v = OT[g, i] + a * OT[g, 3 + i]
                        o[s, m, i] = v
                        q += v * v
                    lab[s, m] = math.sqrt(q)
        # --- root: lerp of A's and re-aligned B's sampled positions
        for i in range(3):
            acc = 0.0
            for s in range(2):
                pr = prow[s]
                acc += coef[s, 0] * R9[pr, i] + coef[s, 1] * R9[pr, 3 + i] + coef[s, 2] * R9[pr, 6 + i]
            lm[i, 3] = acc
        w1 = 1.0 - wn
        for j in range(M):
            # --- slerp A -> B (at w = 0 / 1 exactly one side, as the slerp gives
            # it: sin(th) / sin(th) = 1, sin(0) = 0; B's sign flip leaves its
            # rotation matrix unchanged)
            if wn == 0.0 or wn == 1.0:
                s1 = 0 if wn == 0.0 else 1
                qw, qx, qy, qz = L[s1, j, 0], L[s1, j, 1], L[s1, j, 2], L[s1, j, 3]
            else:
                d = (L[0, j, 0] * L[1, j, 0] + L[0, j, 1] * L[1, j, 1] + L[0, j, 2] * L[1, j, 2]
                     + L[0, j, 3] * L[1, j, 3])
                sg = 1.0 if d >= 0.0 else -1.0
                ad = min(abs(d), 1.0)
                th = math.acos(ad)
                if th > 1e-7:
                    st = math.sqrt((1.0 - ad) * (1.0 + ad))  # sin(acos(ad)); 1 - ad is exact
                else:
                    th = 1e-7
                    st = math.sin(th)
                c0 = math.sin(th * w1) / st
                c1 = math.sin(th * wn) / st * sg
                qw = c0 * L[0, j, 0] + c1 * L[1, j, 0]
                qx = c0 * L[0, j, 1] + c1 * L[1, j, 1]
                qy = c0 * L[0, j, 2] + c1 * L[1, j, 2]
                qz = c0 * L[0, j, 3] + c1 * L[1, j, 3]
            # --- bone: direction of lerp(off_A, off_B), length lerp(len_A, len_B)
            if animated:
                v0 = o[0, j, 0] + wn * (o[1, j, 0] - o[0, j, 0])
                v1 = o[0, j, 1] + wn * (o[1, j, 1] - o[0, j, 1])
                v2 = o[0, j, 2] + wn * (o[1, j, 2] - o[0, j, 2])
                ln = lab[0, j] + wn * (lab[1, j] - lab[0, j])
            else:
                v0 = jf[j, 0] + wn * jf[j, 6]
                v1 = jf[j, 1] + wn * jf[j, 7]
                v2 = jf[j, 2] + wn * jf[j, 8]
                ln = jf[j, 9] + wn * jf[j, 10]
            if j == 0:
                ln = 0.0  # the root's position is the lerp above
            else:
                k = ln / max(math.sqrt(v0 * v0 + v1 * v1 + v2 * v2), 1e-12)
                lm[0, 3] = v0 * k
                lm[1, 3] = v1 * k
                lm[2, 3] = v2 * k
            mj = jt[3, j]
            length[n, mj] = ln
            # --- local rotation matrix (QROT_TABLE's homogeneous form)
            ww, xx, yy, zz = qw * qw, qx * qx, qy * qy, qz * qz
            lm[0, 0] = ww + xx - yy - zz
            lm[0, 1] = 2.0 * (qx * qy - qw * qz)
            lm[0, 2] = 2.0 * (qx * qz + qw * qy)
            lm[1, 0] = 2.0 * (qx * qy + qw * qz)
            lm[1, 1] = ww - xx + yy - zz
            lm[1, 2] = 2.0 * (qy * qz - qw * qx)
            lm[2, 0] = 2.0 * (qx * qz - qw * qy)
            lm[2, 1] = 2.0 * (qy * qz + qw * qx)
            lm[2, 2] = ww - xx - yy + zz
            # --- FK (parents come first in the breadth-first order)
            p = jt[2, j]
            if p < 0:
                for r in range(3):
                    for c in range(4):
                        W[j, r, c] = lm[r, c]
            else:
                for r in range(3):
                    a0, a1, a2, a3 = W[p, r, 0], W[p, r, 1], W[p, r, 2], W[p, r, 3]
                    for c in range(3):
                        W[j, r, c] = a0 * lm[0, c] + a1 * lm[1, c] + a2 * lm[2, c]
                    W[j, r, 3] = a0 * lm[0, 3] + a1 * lm[1, 3] + a2 * lm[2, 3] + a3
            W[j, 3, 0] = 0.0
            W[j, 3, 1] = 0.0
            W[j, 3, 2] = 0.0
            W[j, 3, 3] = 1.0
            for r in range(4):
                for c in range(4):
                    world[n, mj, r, c] = W[j, r, c]
        # --- skinning: (world with its rotation scaled by sigma) @ C
        if skin:
            for k in range(K):
                sgk = ks[k, 16] + wn * ks[k, 17]
                sigma[n, k] = sgk
                g = ki[k]
                for r in range(3):
                    a0, a1, a2, a3 = W[g, r, 0] * sgk, W[g, r, 1] * sgk, W[g, r, 2] * sgk, W[g, r, 3]
                    for c in range(4):
                        sk[n, k, r, c] = a0 * ks[k, c] + a1 * ks[k, 4 + c] + a2 * ks[k, 8 + c] + a3 * ks[k, 12 + c]
                for c in range(4):
                    sk[n, k, 3, c] = ks[k, 12 + c]


def pack_tables(fi, ii, jt, jf, QV, TH, S, R9, OT, ks, ki):
    """``(F, I)``: the float and int arrays :func:`morph_frames` reads.

    fi ``(2,)``: each clip's fps; ii ``(14,)`` int: frames (>= 2) of A and B,
    their loop flags, then ``rbase``, ``pbase``, ``obase``, ``J1`` (two each),
    animated (0/1), skin (0/1); jt ``(4, M)`` int: ``col`` (2 rows),
    ``ipar``, ``order`` (internal -> meta joint); jf ``(M, 11)``: ``off`` of
    A, of B, ``dO``, A's rest length, ``dlen``; QV ``(rows, 8)``, TH
    ``(rows,)``, S ``(2, M, 4, 4)``, R9 ``(pairs, 9)``, OT ``(pairs * M, 6)``
    (read when animated); ks ``(K, 18)``: ``C`` row-major, ``sig0``,
    ``sig1``; ki ``(K,)`` the skinned joints' breadth-first nodes."""
    M, K = jt.shape[1], ki.shape[0]
    head = np.array([M, K, QV.shape[0], R9.shape[0], OT.shape[0]], np.int64)
    Iarr = np.concatenate([head, np.asarray(ii, np.int64), np.asarray(jt, np.int64).ravel(),
                           np.asarray(ki, np.int64)])
    Farr = np.concatenate([np.asarray(x, np.float64).ravel() for x in (fi, jf, QV, TH, S, R9, OT, ks)])
    return Farr, Iarr


# ------------------------------------------------------------------ compiling
# Explicit types: the kernel is compiled once, for exactly these, and a call
# with anything else is a TypeError rather than a compile inside a frame.
_SIG = "void(f8[:, ::1], f8[::1], i8[::1], f8[:, :, :, ::1], f8[:, ::1], f8[:, :, :, ::1], f8[:, ::1])"

_lock = threading.Lock()
_state = {"status": "idle", "fn": None, "thread": None, "cached": None, "error": None, "off": 0}


def enabled() -> bool:
    """False when ``MORPHPLAYER_KERNELS=0`` (the numpy paths only)."""
    return os.environ.get("MORPHPLAYER_KERNELS", "1").strip().lower() not in ("0", "no", "off", "false")


def _compile():
    try:
        import numba
    except ImportError as e:  # an install without numba: the numpy paths
        _state.update(status="unavailable", error=str(e))
        return
    try:
        try:
            fn = numba.njit(_SIG, cache=True, nogil=True, error_model="numpy")(morph_frames)
            cached = True
        except RuntimeError:  # no writable cache folder ("no locator available")
            fn = numba.njit(_SIG, cache=False, nogil=True, error_model="numpy")(morph_frames)
            cached = False
    except Exception as e:  # noqa: BLE001 - any compiler failure leaves the numpy path
        _state.update(status="failed", error=f"{type(e).__name__}: {e}")
        return
    _state.update(fn=fn, cached=cached, status="ready")


def start_compile(state: dict, lock, target, name: str, block: bool = False) -> None:
    """Run ``target`` (a compile that settles ``state["status"]``) once, in a
    background thread, when ``state`` is idle and kernels are on (``block``:
    wait for it) -- the one loader of :func:`warm_up` and
    :func:`.plant_kernels.warm_up`.  ``state``: ``{"status", "thread", ...}``."""
    if state["status"] == "idle" and enabled():
        with lock:
            if state["status"] == "idle":
                state["status"] = "compiling"
                # not a daemon: a process that ends while LLVM is still at work waits
                # for it (a daemon thread inside LLVM at interpreter exit can crash it)
                th = threading.Thread(target=target, name=name, daemon=False)
                state["thread"] = th
                th.start()
    if block:
        wait_for(state)


def wait_for(state: dict, timeout: float | None = None) -> bool:
    """Wait for the compile :func:`start_compile` began; True when it is ready."""
    th = state["thread"]
    if th is not None:
        th.join(timeout)
    return state["status"] == "ready"


def warm_up(block: bool = False) -> None:
    """Compile (or load) the kernel in a background thread, once; ``block``:
    wait for it.  Does nothing when kernels are off (:func:`enabled`)."""
    start_compile(_state, _lock, _compile, "morphplayer-kernels", block)


def wait(timeout: float | None = None) -> bool:
    """Wait for a compile started by :func:`warm_up`; True when the kernel is ready."""
    return wait_for(_state, timeout)


def kernel():
    """The compiled :func:`morph_frames`, or None (not compiled yet, off or
    unavailable: use the numpy path)."""
    return None if _state["off"] else _state["fn"]


@contextlib.contextmanager
def numpy_only():
    """``with numpy_only():`` -- :func:`kernel` returns None inside (tests run
    the numpy paths with it; nests)."""
    _state["off"] += 1
    try:
        yield
    finally:
        _state["off"] -= 1


def status() -> dict:
    """``{"status": idle|compiling|ready|unavailable|failed, "cached": bool|None,
    "error": str|None}``."""
    return {k: _state[k] for k in ("status", "cached", "error")}
