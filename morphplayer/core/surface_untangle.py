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
morph parameters nearer the ends (:func:`.surface_descent.descend`; the weights cut to the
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

from .partner_field import (NORMAL_AGREE, PartnerField, cofactor_apply, corner_sum, cross_rows, few_products,
                            partner_normals, tri_edges)
from .surface_descent import DESCENT, DESCENT_SAMPLES, MARGIN, descend

# the row-wise helpers under their short names (the tests use them too)
_cross, _edges, _corner_sum = cross_rows, tri_edges, corner_sum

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
    return (few_products(d, (ct[:, None] * dt[None]).reshape(6, -1)) < 0).any(1)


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
    rounds of gradient steps on the test itself (:func:`.surface_descent.descend`, positions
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
    # where groups moved (the active set, :class:`.partner_field.PartnerField`); each state's
    # verdict per triangle is kept and re-tested only where a corner's
    # partner position, matrix or normal changed.
    field = PartnerField(q, [mats(k, lweld, None if W is None else W[lweld]) for k in range(len(states))],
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
        # gradient of the test itself does (:func:`.surface_descent.descend`).
        if W is not None:
            # the meta-mesh keeps each vertex's 4 strongest influences: the
            # descent works on the matrices the shader will blend
            W = _strongest(W, 4)
        dl, q = descend(q, [mats(k, lweld, None if W is None else W[lweld]) for k in range(len(states))],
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
