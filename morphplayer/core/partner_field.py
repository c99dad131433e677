"""The partner side of the untangling's test (:mod:`.surface_untangle`):
row-wise geometry on ``(..., N, 3)`` arrays, the shader's partner normals,
and :class:`PartnerField`, the partners of the tested triangles kept per
local vertex and updated only where groups moved (the active set), for
the K tested states stacked.
"""
from __future__ import annotations

import numpy as np
import scipy.sparse as sp

__all__ = ["cross_rows", "corner_sum", "tri_edges", "cofactor_apply", "partner_normals", "NORMAL_AGREE",
           "PartnerField", "apply_stacked", "cofactor_stacked", "few_products"]


def few_products(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a (N, k) @ b (k, S)`` for a handful ``k`` as k broadcast
    multiply-adds: BLAS would start its threads for a large N, and they
    then spin on a shared machine (CPU time that no one gets back)."""
    out = a[:, :1] * b[0]
    for i in range(1, a.shape[1]):
        out += a[:, i:i + 1] * b[i]
    return out


def cross_rows(a, b):
    """Row-wise cross product of ``(N, 3)`` arrays (np.cross's axis
    handling costs more than the arithmetic at these sizes)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def corner_sum(n, tri):
    """Sum of ``n (..., V, 3)`` over each triangle's corners: ``(..., T, 3)``."""
    return n[..., tri[:, 0], :] + n[..., tri[:, 1], :] + n[..., tri[:, 2], :]


def tri_edges(p, tri):
    """Both edges from the first corner of ``p (..., V, 3)``: ``(..., T, 3)`` each."""
    o = p[..., tri[:, 0], :]
    return p[..., tri[:, 1], :] - o, p[..., tri[:, 2], :] - o


def cofactor_apply(m: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Unit ``cof(A) n`` per row, ``A = m[:, :, :3]`` (``(V, 3, 4)`` or
    ``(V, 3, 3)``): a normal under the blended matrix, as the shader skins it
    (the inverse transpose up to a positive factor, so stretch is right)."""
    a = m[:, :, :3]
    r0, r1, r2 = a[:, 0], a[:, 1], a[:, 2]
    out = np.stack([np.einsum("vk,vk->v", cross_rows(r1, r2), n), np.einsum("vk,vk->v", cross_rows(r2, r0), n),
                    np.einsum("vk,vk->v", cross_rows(r0, r1), n)], 1)
    ln = np.linalg.norm(out, axis=1, keepdims=True)
    return out / np.where(ln > 0, ln, 1.0)


#: cosine above which a partner keeps the other mesh's normal (:func:`partner_normals`)
NORMAL_AGREE = 0.7


def partner_normals(geo: np.ndarray, other: np.ndarray | None) -> np.ndarray:
    """Rest normals of partner points: the other mesh's normal there
    (``other (V, 3)``, unit) where it is within ``acos(NORMAL_AGREE)`` of
    the partner surface's own normal ``geo`` (the two dithered surfaces then
    shade alike), ``geo`` elsewhere (a blended normal against its own face
    reads, and shades, as a flip)."""
    if other is None:
        return geo
    keep = np.einsum("vk,vk->v", geo, other) > NORMAL_AGREE
    return np.where(keep[:, None], other, geo)


class PartnerField:
    """The partner side of the tested triangles per local vertex, kept across
    rounds and recomputed only where groups moved (the active set): rest
    positions ``lq (n, 3)``, the partner surface's face normals (over
    ``ltri2``) and vertex rest normals ``ln`` (:func:`partner_normals`),
    and for the K states stacked the blended matrices ``m (K, n, 3, 4)``,
    posed positions ``x (K, n, 3)`` and shader normals ``pn (K, n, 3)``
    (:func:`cofactor_apply`).  A move touches the moved vertices, the faces
    around them and the normals of those faces' corners: a few hundred of
    the thousands a full pass costs."""

    def __init__(self, q, mats, lweld, ltri2, lnop, lother):
        self.lweld, self.ltri2, self.lother = lweld, ltri2, lother
        self.lnop = sp.csr_matrix(lnop)
        self.lq = q[lweld]
        self.m = np.stack([np.asarray(m, np.float64) for m in mats])
        self.fc = cross_rows(*tri_edges(self.lq, ltri2))
        self.ln = self._normals(slice(None))
        self.x = apply_stacked(self.m, self.lq)
        self.pn = cofactor_stacked(self.m, self.ln)

    def _normals(self, rows):
        n = self.lnop[rows] @ self.fc
        ln = np.linalg.norm(n, axis=1, keepdims=True)
        return partner_normals(n / np.where(ln > 0, ln, 1.0), None if self.lother is None else self.lother[rows])

    def move(self, q, moved, reweighted=None, mats=None):
        """Take the groups ``moved (G,)`` bool from ``q (G, 3)``; those of
        ``reweighted`` also get new matrices ``mats(state, rows)`` (local
        vertex rows).  Returns ``(n,)`` bool: local vertices whose posed
        partner or shader normal changed at some state."""
        vc = moved[self.lweld]
        vi = np.nonzero(vc)[0]
        if not len(vi):
            return vc
        self.lq[vi] = q[self.lweld[vi]]
        if reweighted is not None:
            wi = np.nonzero(reweighted[self.lweld])[0]
            if len(wi):
                for k in range(len(self.m)):
                    self.m[k, wi] = mats(k, wi)
        fi = np.nonzero(vc[self.ltri2].any(1))[0]
        self.fc[fi] = cross_rows(*tri_edges(self.lq, self.ltri2[fi]))
        face = np.zeros(len(self.fc))
        face[fi] = 1.0
        changed = vc | ((self.lnop @ face) > 0)
        ni = np.nonzero(changed)[0]
        self.ln[ni] = self._normals(ni)
        self.x[:, vi] = apply_stacked(self.m[:, vi], self.lq[vi])
        self.pn[:, ni] = cofactor_stacked(self.m[:, ni], self.ln[ni])
        return changed


def apply_stacked(m, x):
    """``m (K, n, 3, 4)`` applied to ``x (n, 3)``: ``(K, n, 3)``."""
    return np.einsum("kvij,vj->kvi", m[..., :3], x) + m[..., 3]


def cofactor_stacked(m, n):
    """:func:`cofactor_apply` of ``m (K, v, 3, 4)`` to ``n (v, 3)``: ``(K, v, 3)``."""
    K, v = m.shape[:2]
    return cofactor_apply(m.reshape(K * v, 3, 4), np.broadcast_to(n, (K, v, 3)).reshape(-1, 3)).reshape(K, v, 3)
