"""Steps 3-4 of the planting (:mod:`.foot_plant`) for every planted limb in
one pass over the frames: the desired ankle positions and weights, then the
pelvis drop each limb needs.  Plain loops, compiled by
:mod:`.plant_kernels` (the numpy lines of ``foot_plant.desired_targets`` are the
fallback and the reference): each value is the numpy path's expression on
the same operands, in the same order, so the two agree bit for bit.

``np.maximum`` is written ``a if a >= b or a != a else b`` (its NaN
propagation; the planting's operands are never -0.0 against 0.0, where
numpy's vector and scalar loops may return either zero).
"""
from __future__ import annotations

import math

__all__ = ["targets_pass", "nan_max"]


def nan_max(a, b):
    """``np.maximum`` of two floats (module doc)."""
    return a if (a >= b or a != a) else b


def targets_pass(P, corr, wsum, kcs, kts, t_floor, k, has_k, Pt, sa, sb, sc, D, W, need):
    """Fill ``D (F, n, 3)``, ``W (F, n)`` and ``need (F,)`` (zeros on entry).

    P ``(F, E, 3)``: the retargeted effector positions; corr ``(F, E, 3)``,
    wsum ``(F, E)``: the plants' corrections and weights; per planted limb
    ``i``: ``kcs[i]`` its ankle's column, ``kts[i]`` its tip's (-1 if none),
    ``sa/sb/sc[i]`` the FK rows (``Pt (3, rows, F)``) of its hip, knee and
    ankle; t_floor the floor; k ``(F,)`` the strength where ``has_k``.
    ``D[:, i]``: the ankle's desired position (the ankle's plant, the tip's
    where only it is down, never below the floor plus the ankle's height
    above its tip); ``W[:, i]`` its weight; ``need``: the largest drop of
    the body root any weighted limb needs to reach its target."""
    F = P.shape[0]
    n = kcs.shape[0]
    for i in range(n):
        kc = kcs[i]
        kt = kts[i]
        ra = sa[i]
        rb = sb[i]
        rc = sc[i]
        for f in range(F):
            w = wsum[f, kc]
            dx = P[f, kc, 0] + corr[f, kc, 0]
            dy = P[f, kc, 1] + corr[f, kc, 1]
            dz = P[f, kc, 2] + corr[f, kc, 2]
            ww = w
            lift = 0.0
            if kt >= 0:
                om = 1.0 - w
                dx = dx + om * corr[f, kt, 0]
                dy = dy + om * corr[f, kt, 1]
                dz = dz + om * corr[f, kt, 2]
                ww = nan_max(ww, wsum[f, kt])
                lift = nan_max(P[f, kc, 1] - P[f, kt, 1], 0.0)  # the tip stays above the floor too
            fy = nan_max(dy, t_floor + lift)
            if not has_k or k[f] > 0.0:
                dy = fy
            D[f, i, 0] = dx
            D[f, i, 1] = dy
            D[f, i, 2] = dz
            W[f, i] = ww
            # the pelvis: how far below its reach the target lies (0 where unweighted)
            ax, ay, az = Pt[0, ra, f], Pt[1, ra, f], Pt[2, ra, f]
            bx, by, bz = Pt[0, rb, f], Pt[1, rb, f], Pt[2, rb, f]
            cx, cy, cz = Pt[0, rc, f], Pt[1, rc, f], Pt[2, rc, f]
            ex, ey, ez = bx - ax, by - ay, bz - az
            gx, gy, gz = cx - bx, cy - by, cz - bz
            lmax = (math.sqrt((ex * ex + ey * ey) + ez * ez) + math.sqrt((gx * gx + gy * gy) + gz * gz)) \
                * (1.0 - 1e-9)
            qx, qy, qz = dx - ax, dy - ay, dz - az
            hd2 = qx * qx + qz * qz
            lack = -qy - math.sqrt(nan_max(lmax * lmax - hd2, 0.0))
            need[f] = nan_max(need[f], lack if ww > 0.0 else 0.0)
