"""The contacts step's FK of a few joint rows as a compiled kernel (numba),
with :func:`.contacts.chain_world`'s numpy path as fallback and reference.

:func:`chain_fk` is the loop :func:`.contacts.chain_world` runs level by
level in numpy (one :func:`.quat.qchain_step_cm` call per depth level, ~40
numpy calls each on ``(k, F)`` rows: the calls' overhead, not the
arithmetic, was most of the contacts step), written as plain loops over
rows and frames: the same products in the same order, so it equals the
numpy path to rounding (no fast-math: no reassociation, no FMA contraction).

Compilation is never paid by a caller that did not ask for it, as in
:mod:`.kernels`: :func:`warm_up` compiles (or loads from numba's on-disk
cache) in a background thread, or in the caller's with ``block=True``;
until it is done :func:`kernel` returns None and :func:`.contacts.chain_world`
runs numpy.  ``MORPHPLAYER_KERNELS=0`` (or numba missing) keeps numpy.
"""
from __future__ import annotations

import threading

__all__ = ["chain_fk", "warm_up", "wait", "kernel", "status"]


def chain_fk(L, root_pos, T, T_per_frame, order, pslot, W, P):
    """FK of the rows ``order (n,)`` into ``W (4, n, F)`` and ``P (3, n, F)``.

    L ``(F, J, 4)`` local rotations (wxyz), root_pos ``(F, 3)``; T: local
    offsets, ``(F, J, 3)`` when ``T_per_frame`` else ``(1, J, 3)`` (the rest
    offsets); pslot ``(n,)`` each row's parent row (rows sorted so a parent
    comes first; row 0 is the root, whose parent is ignored).  Row ``i`` is
    joint ``order[i]``: ``W_i = W_p L_i``, ``P_i = P_p + W_p T_i W_p*``
    (:func:`.quat.qchain_step_cm`'s expansion, term for term)."""
    F = L.shape[0]
    n = order.shape[0]
    j0 = order[0]
    for f in range(F):
        W[0, 0, f] = L[f, j0, 0]
        W[1, 0, f] = L[f, j0, 1]
        W[2, 0, f] = L[f, j0, 2]
        W[3, 0, f] = L[f, j0, 3]
        P[0, 0, f] = root_pos[f, 0]
        P[1, 0, f] = root_pos[f, 1]
        P[2, 0, f] = root_pos[f, 2]
    for i in range(1, n):
        j = order[i]
        p = pslot[i]
        for f in range(F):
            aw = W[0, p, f]
            ax = W[1, p, f]
            ay = W[2, p, f]
            az = W[3, p, f]
            bw = L[f, j, 0]
            bx = L[f, j, 1]
            by = L[f, j, 2]
            bz = L[f, j, 3]
            W[0, i, f] = aw * bw - ax * bx - ay * by - az * bz
            W[1, i, f] = aw * bx + ax * bw + ay * bz - az * by
            W[2, i, f] = aw * by - ax * bz + ay * bw + az * bx
            W[3, i, f] = aw * bz + ax * by - ay * bx + az * bw
            g = f if T_per_frame else 0
            vx = T[g, j, 0]
            vy = T[g, j, 1]
            vz = T[g, j, 2]
            tx = 2.0 * (ay * vz - az * vy)
            ty = 2.0 * (az * vx - ax * vz)
            tz = 2.0 * (ax * vy - ay * vx)
            P[0, i, f] = P[0, p, f] + vx + aw * tx + (ay * tz - az * ty)
            P[1, i, f] = P[1, p, f] + vy + aw * ty + (az * tx - ax * tz)
            P[2, i, f] = P[2, p, f] + vz + aw * tz + (ax * ty - ay * tx)


_SIG = "void(f8[:, :, ::1], f8[:, ::1], f8[:, :, ::1], b1, i8[::1], i8[::1], f8[:, :, ::1], f8[:, :, ::1])"
_lock = threading.Lock()
_state = {"status": "idle", "fn": None, "thread": None, "error": None}


def _compile():
    try:
        import numba
    except ImportError as e:  # an install without numba: the numpy path
        _state.update(status="unavailable", error=str(e))
        return
    try:
        try:
            fn = numba.njit(_SIG, cache=True, nogil=True, error_model="numpy", boundscheck=False)(chain_fk)
        except RuntimeError:  # no writable cache folder ("no locator available")
            fn = numba.njit(_SIG, cache=False, nogil=True, error_model="numpy", boundscheck=False)(chain_fk)
    except Exception as e:  # noqa: BLE001 - any compiler failure leaves the numpy path
        _state.update(status="failed", error=f"{type(e).__name__}: {e}")
        return
    _state.update(fn=fn, status="ready")


def warm_up(block: bool = False) -> None:
    """Compile (or load) :func:`chain_fk` once, in a background thread
    (``block``: wait for it).  Nothing when kernels are off
    (:func:`.kernels.enabled`)."""
    from .kernels import enabled
    if _state["status"] == "idle" and enabled():
        with _lock:
            if _state["status"] == "idle":
                _state["status"] = "compiling"
                # not a daemon: interpreter exit inside LLVM can crash (as in .kernels)
                th = threading.Thread(target=_compile, name="morphplayer-plant-kernel", daemon=False)
                _state["thread"] = th
                th.start()
    if block:
        wait()


def wait(timeout: float | None = None) -> bool:
    """Wait for a compile started by :func:`warm_up`; True when ready."""
    th = _state["thread"]
    if th is not None:
        th.join(timeout)
    return _state["status"] == "ready"


def kernel():
    """The compiled :func:`chain_fk`, or None (not compiled yet, kernels off,
    or numba unavailable: the numpy path)."""
    from .kernels import enabled
    return _state["fn"] if enabled() else None


def status() -> dict:
    """``{"status": idle|compiling|ready|unavailable|failed, "error": str|None}``."""
    return {k: _state[k] for k in ("status", "error")}
