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

ITERS = 5  # fixed-point rounds per start (the cost stops falling after 2-4 on the corpus)


def kabsch_mat(u: np.ndarray, v: np.ndarray):
    """Rotation matrix best taking rows ``v (n,3)`` onto rows ``u (n,3)`` (row
    weights: scale both by their square roots), and the conditioning
    ``sigma2/sigma1`` (near 0: directions nearly collinear)."""
    H = v.T @ u
    U, S, Vt = np.linalg.svd(H)
    d = np.sign(np.linalg.det(Vt.T @ U.T)) or 1.0
    R = (Vt.T * np.array([1.0, 1.0, d])) @ U.T  # = Vt.T @ diag(1, 1, d) @ U.T, exactly
    return R, (S[1] / S[0] if S[0] > 0 else 0.0)


def chain_cost(R, X, Y, wb, V, C, U, wc) -> float:
    """The cost of the module docstring for one rotation matrix ``R (3, 3)``."""
    a = V @ R.T + C
    n = a / np.maximum(np.linalg.norm(a, axis=1, keepdims=True), 1e-300)
    return float(wb @ np.sum((X @ R.T - Y) ** 2, axis=1) + wc @ np.sum((n - U) ** 2, axis=1))


def chain_rotation(X, Y, wb, V, C, U, wc, L1, R0, eps):
    """Rotation matrix minimising :func:`chain_cost` (module docstring).

    ``X, Y (nb, 3)`` unit bone rows and weights ``wb (nb,)``; ``V, C (nc, 3)``,
    unit ``U (nc, 3)`` and weights ``wc (nc,)`` the chain rows; ``L1 (nc,)``
    the second start's chain-end distances; ``R0 (3, 3)`` the plain fit (a
    candidate and the first start); ``eps`` the length below which a
    chain-end distance has no direction."""
    best_f, best = chain_cost(R0, X, Y, wb, V, C, U, wc), R0
    sw = np.sqrt(np.concatenate([wb, wc]))[:, None]
    for L in (np.linalg.norm(V @ R0.T + C, axis=1), L1):
        for _ in range(ITERS):
            L = np.maximum(L, eps)[:, None]
            R, cond = kabsch_mat(np.concatenate([Y, U - C / L]) * sw, np.concatenate([X, V / L]) * sw)
            if cond <= 0.02:  # the rows define no rotation (nearly collinear)
                break
            f = chain_cost(R, X, Y, wb, V, C, U, wc)
            if f < best_f:
                best_f, best = f, R
            L = np.linalg.norm(V @ R.T + C, axis=1)
    return best
