"""Local untangling of a partner field (core/surface_untangle.py): exact
invariants on made-up grids."""
from __future__ import annotations

import numpy as np

from morphplayer.core.surface_untangle import (SAMPLES, _blend_test, _edges, geometric_normals, normal_operator,
                                               turned_over, untangle_partners)


def _grid(n=8):
    """A flat n x n grid of unit squares in the xy plane, normals +z."""
    x, y = np.meshgrid(np.arange(n + 1.0), np.arange(n + 1.0), indexing="ij")
    p = np.stack([x.ravel(), y.ravel(), np.zeros(x.size)], 1)
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    tri = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    return p, tri, np.tile([0.0, 0.0, 1.0], (len(p), 1))


def _identity(V):
    return np.tile(np.eye(4)[:3], (V, 1, 1))


def _turning_count(tri, own, own_n, partner, samples=SAMPLES):
    nop = normal_operator(tri, np.arange(len(own)), True)
    pn = geometric_normals(partner, tri, nop)
    bad = np.zeros(len(tri), bool)
    for t in samples:
        bad |= turned_over(tri, (1 - t) * own + t * partner, (1 - t) * own_n + t * pn)
    return int(bad.sum())


def test_blend_test_is_the_turned_over_test_at_each_sample():
    """The cubic in t gives the same answer as blending and testing."""
    rng = np.random.default_rng(3)
    p, tri, n = _grid(6)
    own = p + rng.normal(0, 0.2, p.shape)
    part = 2.0 * p[:, [1, 0, 2]] + rng.normal(0, 0.6, p.shape)          # mirrored, noisy: many turn
    pn = rng.normal(0, 1, p.shape)
    for t in (0.1, 0.3, 0.5, 0.8):
        direct = turned_over(tri, (1 - t) * own + t * part, (1 - t) * n + t * pn)
        on_sum, pn_sum = n[tri].sum(1), pn[tri].sum(1)
        assert np.array_equal(_blend_test(_edges(own, tri), _edges(part, tri), on_sum, pn_sum, [t]), direct)
    assert 0 < turned_over(tri, 0.5 * own + 0.5 * part, 0.5 * n + 0.5 * pn).sum() < len(tri)


def test_a_folded_partner_is_untangled_and_the_rest_kept():
    """Grid onto a copy of itself shifted up, with one interior partner pushed
    across two of its neighbours (a fold): its triangles turn over on the
    way; untangled, none does, and partners far from the fold are exactly
    as given."""
    p, tri, n = _grid(16)
    partner = p + (0.0, 0.0, 1.0)
    k = 8 * 17 + 8                                           # the centre vertex
    partner[k, :2] += (2.2, 1.7)
    assert _turning_count(tri, p, n, partner) > 0
    out, _, _, rounds, left = untangle_partners(tri, p, [(p, n, _identity(len(p)))], partner)
    assert left == 0 and rounds > 0
    assert _turning_count(tri, p, n, out) == 0
    far = np.abs(p[:, :2] - p[k, :2]).max(1) > 7.5           # beyond the moving zone (ZONE rings)
    assert far.any() and np.array_equal(out[far], partner[far])
    # nothing to do: the input comes back as it is
    same, _, _, rounds, left = untangle_partners(tri, p, [(p, n, _identity(len(p)))], p + (0.0, 0.0, 1.0))
    assert rounds == 0 and left == 0 and np.array_equal(same, p + (0.0, 0.0, 1.0))


def test_untangling_sees_the_pose_through_the_skinning_matrices():
    """The partner field is sound in rest space but a pose (its matrices)
    folds it: the test runs on posed partners, and untangles them there."""
    p, tri, n = _grid(8)
    partner = p.copy()
    m = _identity(len(p))
    k = 4 * 9 + 4
    m[k, :2, 3] = (2.2, 1.7)                                 # this partner's matrix shifts it
    out, _, _, _, left = untangle_partners(tri, p, [(p, n, _identity(len(p)))], partner)
    assert np.array_equal(out, partner)                      # at rest nothing folds
    out, _, _, _, left = untangle_partners(tri, p, [(p, n, m)], partner)
    assert left == 0
    posed = np.einsum("vij,vj->vi", m[:, :, :3], out) + m[:, :, 3]
    assert _turning_count(tri, p, n, posed) == 0


def test_welded_copies_keep_one_partner():
    """A UV seam: the grid's middle column duplicated (same rest positions,
    separate vertices); the copies' partners move together."""
    p, tri, n = _grid(8)
    col = np.nonzero(p[:, 0] == 4.0)[0]
    copies = np.arange(len(p), len(p) + len(col))
    p2 = np.concatenate([p, p[col]])
    n2 = np.concatenate([n, n[col]])
    tri2 = tri.copy()
    right = (p[tri][:, :, 0].mean(1) > 4.0)                  # triangles right of the seam use the copies
    remap = np.arange(len(p))
    remap[col] = copies
    tri2[right] = remap[tri[right]]
    partner = p2 + (0.0, 0.0, 1.0)
    k = np.nonzero((p2[:, 0] == 4.0) & (p2[:, 1] == 4.0))[0]
    partner[k, :2] += (2.2, 1.7)                             # both copies folded alike
    out, _, _, _, left = untangle_partners(tri2, p2, [(p2, n2, _identity(len(p2)))], partner)
    assert left == 0
    assert np.array_equal(out[col], out[copies])


def test_the_gradient_descent_alone_untangles_a_fold():
    """With the smoothing's step at 0 (it moves nothing), the gradient steps
    on the test itself undo the fold of the centre partner, at the
    descent's own parameters (nearer the ends) too; without them it stays.
    Far partners are kept exactly."""
    from morphplayer.core.surface_untangle import DESCENT_SAMPLES
    p, tri, n = _grid(16)
    partner = p + (0.0, 0.0, 1.0)
    k = 8 * 17 + 8
    partner[k, :2] += (1.3, 0.9)
    states = [(p, n, _identity(len(p)))]
    assert _turning_count(tri, p, n, partner) > 0
    kept, _, _, _, left = untangle_partners(tri, p, states, partner, step=0.0, descent=0)
    assert left > 0 and np.array_equal(kept, partner)
    out, _, _, _, left = untangle_partners(tri, p, states, partner, step=0.0)
    assert left == 0
    assert _turning_count(tri, p, n, out, samples=DESCENT_SAMPLES) == 0
    far = np.abs(p[:, :2] - p[k, :2]).max(1) > 7.5
    assert np.array_equal(out[far], partner[far])


def test_the_active_set_field_equals_a_full_recompute_after_moves():
    """PartnerField.move recomputes only the moved partners, their faces and
    those faces' corners' normals (and matrices where weights changed): after
    a few moves of scattered groups, on a bumpy welded grid with unlike
    per-vertex matrices at 2 states, every kept array equals a field built
    from scratch on the final state, to the rounding floor, and the changed
    mask covers every vertex whose posed partner or shader normal moved."""
    from morphplayer.core.partner_field import PartnerField
    rng = np.random.default_rng(3)
    p, tri, _ = _grid(6)
    p[:, 2] = 0.3 * np.sin(p[:, 0]) * np.cos(p[:, 1])
    # duplicate the vertices of some triangles (welded copies share a group)
    lweld = np.concatenate([np.arange(len(p)), np.arange(10)])
    tri = tri.copy()
    half = tri[: len(tri) // 2]
    half[half < 10] += len(p)
    nop = normal_operator(tri, lweld, False)
    G = len(p)
    mats = [np.concatenate([np.eye(3) + 0.1 * rng.standard_normal((len(lweld), 3, 3)),
                            rng.standard_normal((len(lweld), 3, 1))], 2) for _ in range(2)]
    q = p + 0.05 * rng.standard_normal(p.shape)
    field = PartnerField(q, mats, lweld, tri, nop, None)
    for _ in range(4):
        moved = rng.random(G) < 0.1
        before_x, before_pn = field.x.copy(), field.pn.copy()
        q = q.copy()
        q[moved] += 0.1 * rng.standard_normal((int(moved.sum()), 3))
        changed = field.move(q, moved)
        touched = (np.abs(field.x - before_x).max((0, 2)) > 0) | (np.abs(field.pn - before_pn).max((0, 2)) > 0)
        assert not (touched & ~changed).any()
    fresh = PartnerField(q, mats, lweld, tri, nop, None)
    for name in ("lq", "fc", "ln", "x", "pn"):
        assert np.allclose(getattr(field, name), getattr(fresh, name), rtol=0, atol=1e-12), name
