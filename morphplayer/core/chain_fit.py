"""The rotation of a branching joint that places its chains' ends (issue 10, item 2).

:mod:`.alignment` rotates a joint with two or more references (nearest paired
descendants) by one rotation ``R``.  Below each reference ``d_k`` its
single-reference chain is aligned exactly afterwards, so the chain's end lands
at ``p_j + R v_k + c_k`` (``v_k``: target rest vector ``j -> d_k``; ``c_k``:
the chain's target bone lengths times its unit source directions, independent
of ``R``).  :func:`chain_rotation` minimises

    sum_b wb_b |R x_b - y_b|^2  +  sum_k wc_k |unit(R v_k + c_k) - u_k|^2

(unit reference bones ``x_b`` onto the source's ``y_b``; composite directions
``j -> chain end`` onto the source's unit ``u_k``: the squared chord of each
angle).  With the distances ``L_k = |R v_k + c_k|`` held fixed, the second sum
is ``sum wc_k |R v_k / L_k - (u_k - c_k / L_k)|^2``, so both are rows of one
weighted orthogonal Procrustes problem, solved exactly by an SVD (Kabsch).
``L_k`` is then refitted from the new ``R`` (a fixed point: a few rounds).
The cost is not convex in ``R`` (a reversed reference bone gives two basins:
the mech's Body -> Torso), so two starts are run, ``L_k`` from the plain fit
``R0`` and ``L_k`` as if each reference bone pointed as the source's, and the
lowest true cost among ``R0`` and every iterate wins: never worse than ``R0``
on this measure.  Every step is rotation-equivariant, so rotated local frames
give the same pose.
"""
from __future__ import annotations

import numpy as np

__all__ = ["kabsch_mat", "chain_cost", "chain_rotation"]

ITERS = 3  # fixed-point rounds (34 real pairs: a third of the joints converge in 2, the pooled figures move < 0.2 degree past 3)


def kabsch_mat(u: np.ndarray, v: np.ndarray):
    """Rotation matrix best taking rows ``v (n,3)`` onto rows ``u (n,3)`` (row
    weights: scale both by their square roots), and the conditioning
    ``sigma2/sigma1`` (near 0: directions nearly collinear)."""
    H = v.T @ u
    U, S, Vt = np.linalg.svd(H)
    d = np.sign(np.linalg.det(Vt.T @ U.T)) or 1.0
    R = (Vt.T * np.array([1.0, 1.0, d])) @ U.T  # = Vt.T @ diag(1, 1, d) @ U.T, exactly
    return R, (S[1] / S[0] if S[0] > 0 else 0.0)


def chain_cost(R, X, Y, wb, V, C, U, wc):
    """The cost of the module docstring for rotation matrices ``R (..., 3, 3)``: ``(...)``."""
    Rt = R.mT
    a = V @ Rt + C
    n = a / np.maximum(np.sqrt(np.sum(a * a, axis=-1, keepdims=True)), 1e-300)
    b = X @ Rt - Y
    return np.sum(b * b, axis=-1) @ wb + np.sum((n - U) ** 2, axis=-1) @ wc


def chain_rotation(X, Y, wb, V, C, U, wc, L1, R0, eps):
    """Rotation matrix minimising :func:`chain_cost` (module docstring).

    ``X, Y (nb, 3)`` unit bone rows and weights ``wb (nb,)``; ``V, C (nc, 3)``,
    unit ``U (nc, 3)`` and weights ``wc (nc,)`` the chain rows; ``L1 (nc,)``
    the second start's chain-end distances; ``R0 (3, 3)`` the plain fit (a
    candidate and the first start); ``eps`` the length below which a
    chain-end distance has no direction.  Both starts run side by side (one
    stacked SVD a round); the lowest cost among ``R0`` and each start's last
    round wins."""
    sb, sc = np.sqrt(wb)[:, None], np.sqrt(wc)[:, None]
    Hb = (X * sb).T @ (Y * sb)  # the bone rows' share of H = sum w x y^T: the same every round
    Vw, Cw, Uw = V * sc, C * sc, U * sc
    L = np.stack([np.linalg.norm(V @ R0.T + C, axis=1), L1])  # (2, nc)
    R = np.stack([R0, R0])
    # ``.mT`` (a view) rather than ``np.swapaxes``, and the reflection test on
    # floats: the same products, without ~10 wrapper calls a round (this ran
    # ~0.8 ms a joint, most of it numpy's per-call set-up on 3 x 3 matrices).
    for _ in range(ITERS):
        iL = 1.0 / np.maximum(L, eps)[..., None]
        H = Hb + (Vw * iL).mT @ (Uw - Cw * iL)  # (2, 3, 3): rows V / L onto U - C / L
        Us, S, Vt = np.linalg.svd(H)
        Rn = Vt.mT @ Us.mT
        flip = [_det3(r) < 0.0 for r in Rn.tolist()]  # a reflection: the nearest rotation flips the weakest axis
        if flip[0] or flip[1]:
            M = Vt.mT.copy()
            M[np.array(flip), :, 2] *= -1.0
            Rn = M @ Us.mT
        s = S.tolist()
        # else the rows define no rotation (collinear): keep the last
        ok = [s[0][1] > 1e-9 * s[0][0], s[1][1] > 1e-9 * s[1][0]]
        if ok[0] and ok[1]:
            R = Rn
        elif ok[0] or ok[1]:
            R = np.where(np.array(ok)[:, None, None], Rn, R)
        a = V @ R.mT + C
        Ln = np.sqrt(np.sum(a * a, axis=-1))
        done = np.abs(Ln - L).max() <= 1e-9 * L.max()  # the fixed point: another round gives the same R
        L = Ln
        if done or not (ok[0] or ok[1]):
            break
    cand = np.concatenate([R0[None], R])
    return cand[int(np.argmin(chain_cost(cand, X, Y, wb, V, C, U, wc)))]


def _det3(m) -> float:
    """Determinant of one 3 x 3 matrix (nested lists), by cofactors: only its
    sign is read, which for the orthogonal matrices here (det +-1) no
    rounding can change."""
    (a, b, c), (d, e, f), (g, h, i) = m
    return a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
