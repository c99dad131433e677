"""The untangling's gradient descent (:mod:`.surface_untangle`): after the
smoothing, gradient steps on the turn test itself push each triangle that
turns, or nearly turns, back over, the slivers of a crease whose corners
must cross each other, which the umbrella step cannot do.
"""
from __future__ import annotations

import numpy as np

from .partner_field import PartnerField, corner_sum, cross_rows, few_products, tri_edges

__all__ = ["descend", "DESCENT", "MARGIN", "DESCENT_STEP", "DESCENT_BOUND", "DESCENT_SAMPLES"]

#: gradient rounds after the smoothing (:func:`descend`), the margin they
#: push each tested triangle's normalised turn above, the step (a multiple
#: of the mean gradient) and its bound (a share of the group's longest
#: partner edge); the descent tests more parameters, nearer the ends
DESCENT = 30
MARGIN = 0.05
DESCENT_STEP = 3.0
DESCENT_BOUND = 0.2
DESCENT_SAMPLES = (0.05, 0.2, 0.35, 0.5, 0.65, 0.8, 0.95)


def descend(q, mats, fixed, lweld, ltri1, ltri2, lnop, lother, zone, G, rounds, outside):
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
    recomputed only where a corner's partner data changed (:class:`PartnerField`).
    Returns ``(triangles left turning over + outside, q)`` of the best round
    (round 0: the input)."""
    a1, a2 = np.stack([f[0][0] for f in fixed]), np.stack([f[0][1] for f in fixed])       # (K, T, 3)
    on_sum, sound = np.stack([f[1] for f in fixed]), np.stack([f[2] for f in fixed])
    c0 = cross_rows(a1, a2)
    dot = lambda u, v: np.einsum("...k,...k->...", u, v)
    own = (a1, a2, on_sum, sound, c0, dot(c0, on_sum), dot(a1, a1), dot(a2, a2), dot(on_sum, on_sum),
           cross_rows(a2, on_sum), cross_rows(on_sum, a1))                                     # the states stacked
    q = q.copy()
    field = PartnerField(q, mats, lweld, ltri2, lnop, lother)
    # verdict (K, T), rest-space pushes onto the corners (K, T, 3, 3), pushes per corner (K, T)
    bad_k, push_k, count_k = _terms(own, field, ltri1, np.arange(len(ltri1)))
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
            bad_k[:, rt], push_k[:, rt], count_k[:, rt] = _terms(own, field, ltri1, rt)
    return best


# the sample parameters, and the bases the per-triangle dot products are
# weighted by at each: the cubic turn (:func:`_terms`: own end's c0 . on,
# then c0 . pn, c1 . on, c1 . pn, c2 . on, c2 . pn), the quadratic squared
# lengths (u0 . u0, u0 . u1, u1 . u1 of a blend (1 - t) u0 + t u1), and the
# moments 1, t, t**2 of the gradient weights
_T = np.asarray(DESCENT_SAMPLES, np.float64)
_CUBIC = np.stack([(1 - _T) ** 3, (1 - _T) ** 2 * _T, _T * (1 - _T) ** 2, _T ** 2 * (1 - _T),
                   _T ** 2 * (1 - _T), _T ** 3])
_QUADRATIC = np.stack([(1 - _T) ** 2, 2 * _T * (1 - _T), _T ** 2])
_MOMENTS = np.stack([np.ones_like(_T), _T, _T ** 2], 1)


def _dot(u, v):
    """Row-wise dot product of ``(N, 3)`` arrays."""
    return u[:, 0] * v[:, 0] + u[:, 1] * v[:, 1] + u[:, 2] * v[:, 2]


def _terms(own, field, ltri1, rows):
    """The K states' part of a descent round for the triangles ``rows``:
    ``(turns over (K, R), rest-space pushes onto the corners (K, R, 3, 3),
    flagged samples (K, R))`` (:func:`descend`).  ``own``: the own end's
    edges, normal sums, verdicts and their dot products and crosses, each
    ``(K, T, ...)``; ``field``: the partners (:class:`PartnerField`)."""
    K, R = len(field.m), len(rows)
    a1, a2, on_sum, sound, c0, c0on, a11, a22, onon, x20, x01 = (v[:, rows].reshape(K * R, *v.shape[2:])
                                                                  for v in own)
    lt = ltri1[rows]
    b1, b2 = (e.reshape(-1, 3) for e in tri_edges(field.x, lt))
    pn_sum = corner_sum(field.pn, lt).reshape(-1, 3)
    # f, |e1|, |e2|, |N| at every t from per-triangle dot products: blended
    # edges and normals are linear in t (the cubic of _blend_test, and three
    # quadratics); the own end's are fixed
    c1, c2 = cross_rows(a1, b2) + cross_rows(b1, a2), cross_rows(b1, b2)
    f = few_products(np.stack([c0on, _dot(c0, pn_sum), _dot(c1, on_sum), _dot(c1, pn_sum), _dot(c2, on_sum),
                               _dot(c2, pn_sum)], 1), _CUBIC)                # (K R, S)
    sq = (few_products(np.stack([a11, _dot(a1, b1), _dot(b1, b1)], 1), _QUADRATIC)
          * few_products(np.stack([a22, _dot(a2, b2), _dot(b2, b2)], 1), _QUADRATIC)
          * few_products(np.stack([onon, _dot(on_sum, pn_sum), _dot(pn_sum, pn_sum)], 1), _QUADRATIC))
    sc = np.sqrt(np.maximum(sq, 0.0))
    sc1 = np.where(sc > 0, sc, 1.0)
    g = f / sc1                                                            # (K R, S)
    bad = sound & (g < 0).any(1)
    flag = sound[:, None] & (g < MARGIN) & (sc > 0)
    size = 0.5 * (np.linalg.norm(b1, axis=1) * np.linalg.norm(b2, axis=1)
                  + np.linalg.norm(a1, axis=1) * np.linalg.norm(a2, axis=1))
    k = np.where(flag, (MARGIN - g) * _T * (size[:, None] / sc1), 0.0)
    # the gradients k e2 x N and k N x e1 summed over t: e_i, N are linear
    # in t, so each cross is a quadratic in t and the sum three weighted
    # crosses (weights the moments of k), not one per sample
    k0, k1, k2 = few_products(k, _MOMENTS).T[..., None]
    db1, db2, dn = b1 - a1, b2 - a2, pn_sum - on_sum
    g1 = k0 * x20 + k1 * (cross_rows(a2, dn) + cross_rows(db2, on_sum)) + k2 * cross_rows(db2, dn)   # d g / d b1
    g2 = k0 * x01 + k1 * (cross_rows(on_sum, db1) + cross_rows(dn, a1)) + k2 * cross_rows(dn, db1)   # d g / d b2
    push = np.empty((K, R, 3, 3))
    for c, gc in ((1, g1), (2, g2), (0, -(g1 + g2))):
        # carried to rest space by each corner's blended matrix (transposed)
        push[:, :, c] = np.einsum("kvji,kvj->kvi", field.m[:, lt[:, c], :, :3], gc.reshape(K, R, 3))
    return bad.reshape(K, R), push, flag.sum(1).reshape(K, R).astype(np.float64)
