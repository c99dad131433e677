"""Local untangling of a meta-mesh side's partner field.

A vertex of one mesh moves, along the morph, from its own surface to its
partner point on the other (:mod:`.meta_mesh`): at morph parameter ``t``
(``w`` for A's vertices, ``1 - w`` for B's) it sits at
``(1 - t) own + t partner``, both skinned.  Where the partner field folds
(the radial projection of a concave part, an armpit, a hip, or a jump
across a region border) a triangle of the own mesh turns over on its way
although it is sound at its own end.

This module finds those triangles at a few meta poses (states) and morph
parameters (:data:`SAMPLES`), and moves the partner rest positions of their
corners, and of the corners' one-ring, towards the mean of their
neighbours' partners (a Laplacian step on the own mesh's graph, taken on the
partners posed at the first state, so a fold the skinning makes is seen),
and, given the partners' skin weights, those too (the same step on the
dense weights: a triangle whose corners are skinned by unlike matrices
turns against its normals, which no position move undoes), round after
round, until no tested triangle turns over that was sound at the own end.
Moves stay within :data:`ZONE` rings of the folds found first; a round can
also open folds (a coarse part's partners shrink together), so the best
round is kept, and the search stops after :data:`PATIENCE` rounds without a
better one.  Smoothing evens a fold out but cannot move a sliver's corners
across each other (the creases of an ankle, an armpit, an inner thigh), so
then :data:`DESCENT` rounds of gradient steps on the test itself push each
triangle that turns, or nearly turns (:data:`MARGIN`), back over, at more
morph parameters nearer the ends (:func:`_descend`; the weights cut to the
4 the meta-mesh keeps).  Own data is never touched, so ``t = 0`` stays exact.

The test is the one of :func:`.meta_mesh.triangle_health`: a triangle is
inverted where its face normal points against the sum of its blended vertex
normals, the partners' normals being the shader's: the rest normals the
meta-mesh stores (:func:`partner_normals`: the partner surface's own, or
the other mesh's where the two agree) under the cofactor of each partner's
own blended matrix (:func:`cofactor_apply`).  Blended edges are linear in
``t``, so each triangle's test is a cubic in ``t`` (six dot products, then
any number of samples).  Skinning is linear (LBS): a partner's posed
position is an affine map of its rest position, linear in its weights, so
a round costs a few small products, not a re-skinning.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
import scipy.sparse as sp

__all__ = ["untangle_partners", "Untangled", "turned_over", "geometric_normals", "normal_operator", "blend_matrices",
           "cofactor_apply", "partner_normals", "NORMAL_AGREE", "SAMPLES", "ROUNDS", "STEP", "ZONE", "PATIENCE",
           "DESCENT", "MARGIN"]

#: morph parameters ``t`` (distance from the own end) checked
SAMPLES = tuple(np.round(np.linspace(0.1, 0.9, 9), 3))
#: most smoothing rounds, and the Laplacian step of one
ROUNDS = 60
STEP = 0.5
#: rounds without a better state before giving up
PATIENCE = 8
#: rings around the folds found first within which partners may move
ZONE = 4
#: gradient rounds after the smoothing (:func:`_descend`), the margin they
#: push each tested triangle's normalised turn above, the step (a multiple
#: of the mean gradient) and its bound (a share of the group's longest
#: partner edge); the descent tests more parameters, nearer the ends
DESCENT = 30
MARGIN = 0.05
DESCENT_STEP = 3.0
DESCENT_BOUND = 0.2
DESCENT_SAMPLES = (0.05, 0.2, 0.35, 0.5, 0.65, 0.8, 0.95)


def blend_matrices(skin: np.ndarray, joints: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """Per-vertex blended skinning matrices ``(V, 3, 4)`` (LBS) from
    ``skin (J, 4, 4)`` and 4 influences ``joints``/``weights (V, 4)``."""
    m = np.einsum("vk,vkij->vij", np.asarray(weights, np.float64),
                  np.asarray(skin, np.float64)[np.asarray(joints, np.int64)])
    return m[:, :3, :]


def _apply(m, x):
    return np.einsum("vij,vj->vi", m[:, :, :3], x) + m[:, :, 3]


def normal_operator(tri: np.ndarray, weld: np.ndarray, flat: bool):
    """Sparse ``(V, T)`` sum of face normals onto vertices: onto each corner
    of a flat mesh (its copies carry their facet's normal), onto each welded
    group of ``weld (V,)`` otherwise (every copy the group's sum)."""
    tri = np.asarray(tri, np.int64)
    V, T = len(weld), len(tri)
    cols = np.repeat(np.arange(T), 3)
    inc = sp.coo_matrix((np.ones(3 * T), (tri.reshape(-1), cols)), shape=(V, T)).tocsr()
    if flat:
        return inc
    G = int(weld.max()) + 1
    group = sp.coo_matrix((np.ones(V), (weld, np.arange(V))), shape=(G, V)).tocsr()
    return (group.T @ (group @ inc)).tocsr()


def geometric_normals(p: np.ndarray, tri: np.ndarray, op) -> np.ndarray:
    """Unit area-weighted normals of ``p`` over ``tri``, summed by ``op``
    (:func:`normal_operator`, or rows and columns of one): ``(rows, 3)``."""
    n = op @ _cross(*_edges(p, tri))
    ln = np.linalg.norm(n, axis=1, keepdims=True)
    return n / np.where(ln > 0, ln, 1.0)


def turned_over(tri: np.ndarray, p: np.ndarray, n: np.ndarray) -> np.ndarray:
    """``(T,)`` bool: face normal of ``p[tri]`` against the sum of ``n[tri]``."""
    q = p[tri]
    fn = np.cross(q[:, 1] - q[:, 0], q[:, 2] - q[:, 0])
    return np.einsum("tk,tk->t", fn, n[tri].sum(1)) < 0


def _cross(a, b):
    """Row-wise cross product of ``(N, 3)`` arrays (np.cross's axis
    handling costs more than the arithmetic at these sizes)."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def _corner_sum(n, tri):
    """Sum of ``n (..., V, 3)`` over each triangle's corners: ``(..., T, 3)``."""
    return n[..., tri[:, 0], :] + n[..., tri[:, 1], :] + n[..., tri[:, 2], :]


def _edges(p, tri):
    """Both edges from the first corner of ``p (..., V, 3)``: ``(..., T, 3)`` each."""
    o = p[..., tri[:, 0], :]
    return p[..., tri[:, 1], :] - o, p[..., tri[:, 2], :] - o


def _blend_test(a, b, on_sum, pn_sum, samples):
    """``(T,)`` bool: the blend ``(1 - t) own + t partner`` of each triangle
    turns over at some ``t`` of ``samples``.  Edges are linear in ``t``, so
    the face normal is quadratic and its dot with the blended normal sum a
    cubic: six dot products per triangle, then each ``t`` is a weighted sum."""
    (a1, a2), (b1, b2) = a, b
    c = (_cross(a1, a2), _cross(a1, b2) + _cross(b1, a2), _cross(b1, b2))
    d = np.stack([np.einsum("tk,tk->t", ci, n) for ci in c for n in (on_sum, pn_sum)], 1)      # (T, 6)
    t = np.asarray(samples, np.float64)
    ct = np.stack([(1 - t) ** 2, t * (1 - t), t ** 2])                 # (3, S)
    dt = np.stack([1 - t, t])                                          # (2, S)
    return ((d @ (ct[:, None] * dt[None]).reshape(6, -1)) < 0).any(1)


def cofactor_apply(m: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Unit ``cof(A) n`` per row, ``A = m[:, :, :3]`` (``(V, 3, 4)`` or
    ``(V, 3, 3)``): a normal under the blended matrix, as the shader skins it
    (the inverse transpose up to a positive factor, so stretch is right)."""
    a = m[:, :, :3]
    r0, r1, r2 = a[:, 0], a[:, 1], a[:, 2]
    out = np.stack([np.einsum("vk,vk->v", _cross(r1, r2), n), np.einsum("vk,vk->v", _cross(r2, r0), n),
                    np.einsum("vk,vk->v", _cross(r0, r1), n)], 1)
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


class Untangled(NamedTuple):
    """:func:`untangle_partners`'s result: partner rest positions ``(V, 3)``,
    their rest normals ``(V, 3)`` (the ones tested, :func:`untangle_partners`),
    dense partner weights ``(V, J)`` (None when none were given), rounds
    used and triangles still turning over."""
    partner: np.ndarray
    normals: np.ndarray
    weights: np.ndarray | None
    rounds: int
    left: int


def untangle_partners(tri, own_rest, states, partner, flat: bool = False, samples=SAMPLES,
                      rounds: int = ROUNDS, step: float = STEP, weights=None, other_normals=None,
                      descent: int | None = None) -> Untangled:
    """Partner rest positions (and weights) untangled (module docstring).

    tri ``(T, 3)`` the own mesh's triangles; own_rest ``(V, 3)`` own rest
    positions (vertices at one rest position are welded: they keep one
    partner); states: poses to test, each ``(own_posed (V, 3), own_normals
    (V, 3) unit, skin)``: the own side skinned at that meta pose, and the
    partners' skinning there -- with ``weights`` (dense ``(V, J)`` partner
    weights, rows summing to 1) the partner mesh's skinning matrices ``(J, 4,
    4)``, and then the weights are moved too; without, the partners' blended
    matrices ``(V, 3, 4)`` (:func:`blend_matrices`), fixed.  partner ``(V,
    3)`` partner rest positions (the other mesh's bind space); flat: the own
    mesh is flat-shaded; other_normals ``(V, 3)``: the other mesh's normals
    at the partner points (:func:`partner_normals`; None: the partner
    surface's own).  The partner normals in the test are the shader's: those
    rest normals under each partner's blended matrix (:func:`cofactor_apply`),
    so a partner triangle that the skinning turns against its normals is
    seen.  After the smoothing, up to ``descent`` (None: :data:`DESCENT`)
    rounds of gradient steps on the test itself (:func:`_descend`, positions
    only).  Partners outside the folds' neighbourhood (:data:`ZONE` rings)
    are returned as given; the best round (fewest turning over; round 0 is
    the input) is kept."""
    tri = np.asarray(tri, np.int64)
    V = len(partner)
    dense = weights is not None
    descent = DESCENT if descent is None else descent
    if V == 0 or len(tri) == 0 or not states:
        return Untangled(partner, np.zeros((V, 3)), weights, 0, 0)
    _, weld = np.unique(np.asarray(own_rest, np.float64), axis=0, return_inverse=True)
    weld = weld.reshape(-1)
    G = int(weld.max()) + 1
    rep = np.zeros(G, np.int64)
    rep[weld] = np.arange(V)                          # one vertex stands for its group
    gtri = weld[tri]
    i = np.concatenate([gtri[:, 0], gtri[:, 1], gtri[:, 2], gtri[:, 1], gtri[:, 2], gtri[:, 0]])
    j = np.concatenate([gtri[:, 1], gtri[:, 2], gtri[:, 0], gtri[:, 0], gtri[:, 1], gtri[:, 2]])
    keep = i != j
    adj = sp.coo_matrix((np.ones(int(keep.sum())), (i[keep], j[keep])), shape=(G, G)).tocsr()
    adj.data[:] = 1.0
    deg = np.asarray(adj.sum(1)).ravel()
    avg = sp.diags(1.0 / np.maximum(deg, 1.0)) @ adj
    lone = deg == 0
    nop = normal_operator(tri, weld, flat)
    other = None if other_normals is None else np.asarray(other_normals, np.float64)
    skins = [np.asarray(s[2], np.float64) for s in states]
    W = np.asarray(weights, np.float64)[rep].copy() if dense else None

    def mats(k, groups, wg):
        """Partner blended matrices ``(n, 3, 4)`` of ``groups`` at state k
        (dense weights ``wg`` of those groups)."""
        if dense:
            return np.einsum("gj,jab->gab", wg, skins[k][:, :3, :])
        return skins[k][rep[groups]]

    # Tested per vertex (a flat-shaded mesh's copies carry their facet's
    # normal), moved per group.  Triangles already inverted at the own end
    # are the mesh's own (counted there); only those that turn over on the
    # way are folds of the field.
    q = np.asarray(partner, np.float64)[rep].copy()
    allg = np.arange(G)
    rest_n = partner_normals(geometric_normals(q[weld], tri, nop), other)
    if rounds <= 0:
        return Untangled(partner, rest_n, weights, 0, 0)
    # the folds are found at the descent's parameters too (nearer the ends)
    found = tuple(sorted(set(samples) | (set(DESCENT_SAMPLES) if descent > 0 else set())))
    turning = []
    for k, (op, on, _) in enumerate(states):
        m = mats(k, allg, W)[weld]
        x = _apply(m, q[weld])
        turning.append(_turning(tri, np.asarray(op, np.float64), np.asarray(on, np.float64), x,
                                cofactor_apply(m, rest_n), found))
    bad0 = np.logical_or.reduce(turning)
    if not bad0.any():
        return Untangled(partner, rest_n, weights, 0, 0)
    # Work on the fold's neighbourhood only: groups within ZONE rings of the
    # folds move; the triangles touching them are tested, with the normals
    # of their corners from every triangle around those.
    zone = np.zeros(G, bool)
    zone[gtri[bad0].ravel()] = True
    for _ in range(ZONE):
        zone |= (adj @ zone.astype(np.float64)) > 0
    # Moves are made posed, at the first state (the common pose): a fold
    # the skinning makes is undone there, which the rest positions' own
    # Laplacian cannot see; each partner's LBS map carries them back (a
    # partner whose map is singular stays).  Where weights are given they
    # are smoothed alike: corners of one triangle skinned by unlike
    # matrices turn it against its normals, which no position move undoes.
    m0 = mats(0, allg, W)
    det = np.linalg.det(m0[:, :, :3])
    invertible = np.abs(det) > 1e-12 * max(float(np.abs(det).max()), 1e-300)
    zone &= ~lone & invertible
    t1 = np.nonzero(zone[gtri].any(1))[0]
    corner = np.zeros(G, bool)
    corner[gtri[t1].ravel()] = True
    t2 = np.nonzero(corner[gtri].any(1))[0]
    verts = np.unique(tri[t2].ravel())                  # local vertices (every corner of t2)
    local = np.full(V, -1, np.int64)
    local[verts] = np.arange(len(verts))
    ltri2 = local[tri[t2]]
    ltri1 = local[tri[t1]]
    lnop = nop[verts][:, t2]
    lweld = weld[verts]
    lother = None if other is None else other[verts]
    fixed = []
    for op, on, _ in states:
        on_sum = _corner_sum(np.asarray(on, np.float64)[verts], ltri1)
        a = _edges(np.asarray(op, np.float64)[verts], ltri1)
        sound = np.einsum("tk,tk->t", _cross(*a), on_sum) >= 0
        fixed.append((a, on_sum, sound))
    outside = int(np.delete(bad0, t1).sum())            # folds no move can reach
    x0 = _apply(m0, q)
    best = (len(tri) + 1, 0, q, W)
    # The partner side of the test is kept per local vertex and updated only
    # where groups moved (the active set, :class:`_Partners`); each state's
    # verdict per triangle is kept and re-tested only where a corner's
    # partner position, matrix or normal changed.
    field = _Partners(q, [mats(k, lweld, None if W is None else W[lweld]) for k in range(len(states))],
                      lweld, ltri2, lnop, lother)
    # the states stacked: (K, T, 3) own edges and normal sums, (K, T) own verdicts
    own1, own2, own_n, own_ok = (np.stack([f[0][0] for f in fixed]), np.stack([f[0][1] for f in fixed]),
                                 np.stack([f[1] for f in fixed]), np.stack([f[2] for f in fixed]))

    def verdicts(rows):
        """``(K, R)`` bool: the triangles ``rows`` turn over at some state's sample."""
        lt = ltri1[rows]
        b1, b2 = _edges(field.x, lt)
        flat3 = lambda v: v.reshape(-1, 3)
        turn = _blend_test((flat3(own1[:, rows]), flat3(own2[:, rows])), (flat3(b1), flat3(b2)),
                           flat3(own_n[:, rows]), flat3(_corner_sum(field.pn, lt)), samples)
        return own_ok[:, rows] & turn.reshape(len(fixed), -1)

    verdict = verdicts(np.arange(len(t1)))
    for used in range(rounds + 1):
        bad = verdict.any(0)
        left = int(bad.sum()) + outside
        if left < best[0]:
            # a round can open folds of its own (a coarse part's partners
            # shrink together): the best state seen is kept
            best = (left, used, q.copy(), None if W is None else W.copy())
        if left == outside or used == rounds or used - best[1] >= PATIENCE:
            break
        mark = np.zeros(G, bool)
        mark[gtri[t1[bad]].ravel()] = True
        mark |= (adj @ mark.astype(np.float64)) > 0       # and their one-ring
        mark &= zone
        g = np.nonzero(mark)[0]
        x0[g] += step * (avg[g] @ x0 - x0[g])
        reweighted = None
        if dense:
            # rows stay convex (the umbrella operator's rows sum to 1); a
            # group whose new matrix would be singular keeps its weights
            wg = W[g] + step * (avg[g] @ W - W[g])
            mg = mats(0, g, wg)
            ok = np.abs(np.linalg.det(mg[:, :, :3])) > 1e-12 * max(float(np.abs(det).max()), 1e-300)
            W[g[ok]] = wg[ok]
            m0[g[ok]] = mg[ok]
            reweighted = np.zeros(G, bool)
            reweighted[g[ok]] = True
        q[g] = np.linalg.solve(m0[g, :, :3], (x0[g] - m0[g, :, 3])[..., None])[..., 0]
        changed = field.move(q, mark, reweighted, lambda k, rows: mats(k, None, W[lweld[rows]]))
        rt = np.nonzero(changed[ltri1].any(1))[0]
        if len(rt):
            verdict[:, rt] = verdicts(rt)
    left, used, q, W = best
    if descent > 0 and left > outside:
        # The smoothing's best state is where a fold's corners are as even as
        # the umbrella step makes them; slivers in a crease (an ankle, an
        # armpit) need their corners moved *across* each other, which the
        # gradient of the test itself does (:func:`_descend`).
        if W is not None:
            # the meta-mesh keeps each vertex's 4 strongest influences: the
            # descent works on the matrices the shader will blend
            W = _strongest(W, 4)
        dl, q = _descend(q, [mats(k, lweld, None if W is None else W[lweld]) for k in range(len(states))],
                         fixed, lweld, ltri1, ltri2, lnop, lother, zone, G, descent, outside)
        left = min(left, dl)
    out = np.array(partner, np.float64)
    moved = zone[weld]                                  # groups never moved keep their input exactly
    out[moved] = q[weld[moved]]
    wout = None
    if dense:
        wout = np.array(weights, np.float64)
        wout[moved] = W[weld[moved]]
    return Untangled(out, partner_normals(geometric_normals(out, tri, nop), other), wout, used, left)


def _turning(tri, op, on, x, pn, samples):
    """``(T,)`` triangles sound at the own end (``op``, ``on``) whose blend
    with the partners (``x``, ``pn``) turns over at some sample."""
    on_sum, pn_sum = _corner_sum(on, tri), _corner_sum(pn, tri)
    a = _edges(op, tri)
    sound = np.einsum("tk,tk->t", _cross(*a), on_sum) >= 0
    return sound & _blend_test(a, _edges(x, tri), on_sum, pn_sum, samples)


class _Partners:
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
        self.fc = _cross(*_edges(self.lq, ltri2))
        self.ln = self._normals(slice(None))
        self.x = _apply_k(self.m, self.lq)
        self.pn = _cofactor_k(self.m, self.ln)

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
        self.fc[fi] = _cross(*_edges(self.lq, self.ltri2[fi]))
        face = np.zeros(len(self.fc))
        face[fi] = 1.0
        changed = vc | ((self.lnop @ face) > 0)
        ni = np.nonzero(changed)[0]
        self.ln[ni] = self._normals(ni)
        self.x[:, vi] = _apply_k(self.m[:, vi], self.lq[vi])
        self.pn[:, ni] = _cofactor_k(self.m[:, ni], self.ln[ni])
        return changed


def _apply_k(m, x):
    """``m (K, n, 3, 4)`` applied to ``x (n, 3)``: ``(K, n, 3)``."""
    return np.einsum("kvij,vj->kvi", m[..., :3], x) + m[..., 3]


def _cofactor_k(m, n):
    """:func:`cofactor_apply` of ``m (K, v, 3, 4)`` to ``n (v, 3)``: ``(K, v, 3)``."""
    K, v = m.shape[:2]
    return cofactor_apply(m.reshape(K * v, 3, 4), np.broadcast_to(n, (K, v, 3)).reshape(-1, 3)).reshape(K, v, 3)


def _descend(q, mats, fixed, lweld, ltri1, ltri2, lnop, lother, zone, G, rounds, outside):
    """Gradient rounds on the partner rest positions ``q (G, 3)`` (per group)
    of the zone: each tested triangle, state and parameter ``t`` of
    :data:`DESCENT_SAMPLES` whose turn ``g = F(t) . N(t) / (|e1| |e2| |N|)``
    (face normal of the blended edges ``e1, e2`` against the blended corner
    normal sum) is below :data:`MARGIN` pushes its three partner corners
    along the gradient of ``g``, carried to rest space by each partner's
    blended matrix (``mats``: per state ``(local, 3, 4)``, fixed: the
    weights do not move here) and weighted by ``(MARGIN - g)`` and the
    triangle's size; a group moves by the mean of its pushes, at most
    :data:`DESCENT_BOUND` of its longest partner edge.  The partner normals
    are recomputed from the moved positions each round (as the meta-mesh
    stores them).  Each triangle's verdict and pushes are kept per state and
    recomputed only where a corner's partner data changed (:class:`_Partners`).
    Returns ``(triangles left turning over + outside, q)`` of the best round
    (round 0: the input)."""
    a1, a2 = np.stack([f[0][0] for f in fixed]), np.stack([f[0][1] for f in fixed])       # (K, T, 3)
    on_sum, sound = np.stack([f[1] for f in fixed]), np.stack([f[2] for f in fixed])
    c0 = _cross(a1, a2)
    dot = lambda u, v: np.einsum("...k,...k->...", u, v)
    own = (a1, a2, on_sum, sound, c0, dot(c0, on_sum), dot(a1, a1), dot(a2, a2), dot(on_sum, on_sum),
           _cross(a2, on_sum), _cross(on_sum, a1))                                     # the states stacked
    q = q.copy()
    field = _Partners(q, mats, lweld, ltri2, lnop, lother)
    # verdict (K, T), rest-space pushes onto the corners (K, T, 3, 3), pushes per corner (K, T)
    bad_k, push_k, count_k = _descent_terms(own, field, ltri1, np.arange(len(ltri1)))
    best = (None, q.copy())
    for used in range(rounds + 1):
        bad = bad_k.any(0)
        left = int(bad.sum()) + outside
        if best[0] is None or left < best[0]:
            best = (left, q.copy())
        if left == outside or used == rounds:
            break
        push, count = push_k.sum(0), count_k.sum(0)
        Dg = np.stack([sum(np.bincount(lweld[ltri1[:, c]], push[:, c, i], G) for c in range(3)) for i in range(3)], 1)
        Cg = sum(np.bincount(lweld[ltri1[:, c]], count, G) for c in range(3))
        Dg[~zone] = 0.0
        Cg[~zone] = 0.0
        mv = np.nonzero(Cg > 0)[0]
        if not len(mv):
            break
        lq = field.lq
        edge = np.zeros(G)
        le = np.linalg.norm(lq[ltri2[:, 1]] - lq[ltri2[:, 0]], axis=1)
        for c in range(3):
            np.maximum.at(edge, lweld[ltri2[:, c]], le)
        d = DESCENT_STEP * Dg[mv] / Cg[mv, None]
        ln_ = np.linalg.norm(d, axis=1)
        d *= np.minimum(1.0, DESCENT_BOUND * edge[mv] / np.where(ln_ > 0, ln_, 1.0))[:, None]
        q[mv] += d
        moved = np.zeros(G, bool)
        moved[mv] = True
        changed = field.move(q, moved)
        rt = np.nonzero(changed[ltri1].any(1))[0]
        if len(rt):
            bad_k[:, rt], push_k[:, rt], count_k[:, rt] = _descent_terms(own, field, ltri1, rt)
    return best


def _descent_terms(own, field, ltri1, rows):
    """The K states' part of a descent round for the triangles ``rows``:
    ``(turns over (K, R), rest-space pushes onto the corners (K, R, 3, 3),
    flagged samples (K, R))`` (:func:`_descend`).  ``own``: the own end's
    edges, normal sums, verdicts and their dot products and crosses, each
    ``(K, T, ...)``; ``field``: the partners (:class:`_Partners`)."""
    K, R = len(field.m), len(rows)
    a1, a2, on_sum, sound, c0, c0on, a11, a22, onon, x20, x01 = (v[:, rows].reshape(K * R, *v.shape[2:])
                                                                  for v in own)
    lt = ltri1[rows]
    b1, b2 = (e.reshape(-1, 3) for e in _edges(field.x, lt))
    pn_sum = _corner_sum(field.pn, lt).reshape(-1, 3)
    # f, |e1|, |e2|, |N| at every t from per-triangle dot products: blended
    # edges and normals are linear in t (the cubic of _blend_test, and three
    # quadratics); the own end's are fixed
    c1, c2 = _cross(a1, b2) + _cross(b1, a2), _cross(b1, b2)
    d = np.einsum("ptk,ptk->pt", np.stack([c0, c1, c1, c2, c2, a1, b1, a2, b2, on_sum, pn_sum]),
                  np.stack([pn_sum, on_sum, pn_sum, on_sum, pn_sum, b1, b1, b2, b2, pn_sum, pn_sum]))
    t = np.asarray(DESCENT_SAMPLES, np.float64)[:, None]                   # (S, 1)
    cub, lin, quad = ((1 - t) ** 2, t * (1 - t), t ** 2), (1 - t, t), ((1 - t) ** 2, 2 * t * (1 - t), t ** 2)
    f = (cub[0] * (lin[0] * c0on + lin[1] * d[0]) + cub[1] * (lin[0] * d[1] + lin[1] * d[2])
         + cub[2] * (lin[0] * d[3] + lin[1] * d[4]))
    sc = np.sqrt(np.maximum((quad[0] * a11 + quad[1] * d[5] + quad[2] * d[6])
                            * (quad[0] * a22 + quad[1] * d[7] + quad[2] * d[8])
                            * (quad[0] * onon + quad[1] * d[9] + quad[2] * d[10]), 0.0))
    g = f / np.where(sc > 0, sc, 1.0)                                      # (S, K R)
    bad = sound & (g < 0).any(0)
    flag = sound[None] & (g < MARGIN) & (sc > 0)
    size = 0.5 * (np.linalg.norm(b1, axis=1) * np.linalg.norm(b2, axis=1)
                  + np.linalg.norm(a1, axis=1) * np.linalg.norm(a2, axis=1))
    k = np.where(flag, (MARGIN - g) * t * size / np.where(sc > 0, sc, 1.0), 0.0)
    # the gradients k e2 x N and k N x e1 summed over t: e_i, N are linear
    # in t, so each cross is a quadratic in t and the sum three weighted
    # crosses (weights the moments of k), not one per sample
    k0, k1, k2 = k.sum(0)[:, None], (k * t).sum(0)[:, None], (k * t * t).sum(0)[:, None]
    db1, db2, dn = b1 - a1, b2 - a2, pn_sum - on_sum
    g1 = k0 * x20 + k1 * (_cross(a2, dn) + _cross(db2, on_sum)) + k2 * _cross(db2, dn)   # d g / d b1
    g2 = k0 * x01 + k1 * (_cross(on_sum, db1) + _cross(dn, a1)) + k2 * _cross(dn, db1)   # d g / d b2
    push = np.empty((K, R, 3, 3))
    for c, gc in ((1, g1), (2, g2), (0, -(g1 + g2))):
        # carried to rest space by each corner's blended matrix (transposed)
        push[:, :, c] = np.einsum("kvji,kvj->kvi", field.m[:, lt[:, c], :, :3], gc.reshape(K, R, 3))
    return bad.reshape(K, R), push, flag.sum(0).reshape(K, R).astype(np.float64)


def _strongest(w: np.ndarray, k: int) -> np.ndarray:
    """Dense weights ``(n, J)`` cut to each row's ``k`` largest, rows
    renormalised (as :func:`.meta_mesh.influences4` keeps them)."""
    if w.shape[1] <= k:
        return w
    idx = np.argsort(-w, axis=1, kind="stable")[:, :k]
    out = np.zeros_like(w)
    rows = np.arange(len(w))[:, None]
    out[rows, idx] = w[rows, idx]
    tot = out.sum(1, keepdims=True)
    return np.where(tot > 0, out / np.where(tot > 0, tot, 1.0), w)
