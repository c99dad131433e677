"""The retarget's direct path (:meth:`.retarget.Retargeter._direct`): the
products of source local rotations along each mapped target joint's source
path, as a plain loop compiled by :mod:`.plant_kernels` (the numpy lines of
``_direct``, one ``np.take`` and one :func:`.quat.qmul` a path step, are the
fallback and the reference).  Each product is :func:`.quat.qmul`'s
expression on the same operands in the same order, so the two agree bit for
bit; the loop reads each rotation once, where numpy's gathers and strided
component products made temporaries of every step (~0.6 ms onto Fox's
six two-joint paths at 2752 frames).
"""
from __future__ import annotations

__all__ = ["path_products"]


def path_products(L, paths, q):
    """``q (N, n, 4)``: for each frame ``f`` and path ``i``, the product
    ``L[f, paths[i, 0]] * L[f, paths[i, 1]] * ...`` (left to right, as
    ``_direct`` folds :func:`.quat.qmul`).  ``L (N, J, 4)`` local rotations
    (wxyz), ``paths (n, k)`` source joints, ``k >= 1``."""
    N = L.shape[0]
    n, k = paths.shape
    for f in range(N):
        for i in range(n):
            j = paths[i, 0]
            aw, ax, ay, az = L[f, j, 0], L[f, j, 1], L[f, j, 2], L[f, j, 3]
            for s in range(1, k):
                j = paths[i, s]
                bw, bx, by, bz = L[f, j, 0], L[f, j, 1], L[f, j, 2], L[f, j, 3]
                aw, ax, ay, az = (aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                                  aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw)
            q[f, i, 0] = aw
            q[f, i, 1] = ax
            q[f, i, 2] = ay
            q[f, i, 3] = az
