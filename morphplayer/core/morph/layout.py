"""The meta tree laid out for batched FK: breadth-first order and FK from local matrices.

Joints are renumbered breadth first (``order (M,)``: internal index ->
meta joint; ``rank (M,)`` its inverse), so each depth level is one
contiguous slice ``levels[d] = (start, end)`` and parents come first
(``ipar (M,)``, internal parent index, -1 at the root).  FK runs either one
level at a time or, for few characters, by pointer jumping:
``world[j] = world[anc[j]] @ world[j]`` with ``anc`` doubling, so
``ceil(log2(depth + 1))`` batched matmuls (``jumps``: per step the start of
the suffix of joints deep enough and their ``2^k``-th ancestors).
"""
from __future__ import annotations

import numpy as np

__all__ = ["TreeLayout"]


class TreeLayout:
    """Breadth-first layout of a tree of ``M`` joints: ``parents (M,)`` (-1 at
    the root), ``depth (M,)`` (0 at the root)."""

    def __init__(self, parents, depth):
        par = np.asarray(parents)
        depth = np.asarray(depth)
        M = par.shape[0]
        # breadth-first renumbering: levels are contiguous, parents first
        order = np.lexsort((np.arange(M), depth))
        rank = np.empty(M, np.int64)
        rank[order] = np.arange(M)
        self.order, self.rank = order, rank
        ipar = np.where(par[order] >= 0, rank[np.maximum(par[order], 0)], -1)
        self.ipar = ipar
        dep = depth[order]
        self.levels = [(int(np.searchsorted(dep, d)), int(np.searchsorted(dep, d, side="right")))
                       for d in range(1, int(dep.max()) + 1)]
        # pointer jumping: at step k the nodes of depth >= 2^k (a suffix) take their 2^k-th ancestor
        self.jumps = []
        anc = ipar.copy()
        k = 1
        while k <= dep.max():
            start = int(np.searchsorted(dep, k))
            self.jumps.append((start, anc[start:].copy()))
            nxt = anc.copy()
            ok = anc >= 0
            nxt[ok] = anc[anc[ok]]
            anc = nxt
            k *= 2

    def fk(self, lm):
        """World matrices ``(N, M, 4, 4)`` (breadth-first order) from local ones
        ``lm (N, M, 4, 4)`` in that order: pointer jumping up to 4 characters,
        one level at a time beyond (fewer, larger matmuls win there)."""
        N = lm.shape[0]
        if N <= 4:
            W = lm.copy()
            for start, anc in self.jumps:
                W[:, start:] = np.matmul(W[:, anc], W[:, start:])
            return W
        W = np.empty_like(lm)
        W[:, 0] = lm[:, 0]
        ip = self.ipar
        for a, e in self.levels:
            np.matmul(W[:, ip[a:e]], lm[:, a:e], out=W[:, a:e])
        return W

