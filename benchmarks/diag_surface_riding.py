"""Experiment (issue 12, numpy only, the pipeline unchanged): do the surface
morph's remaining flips go away when each partner point *rides* the other
mesh's skinned surface instead of being skinned itself?

    .venv/bin/python benchmarks/diag_surface_riding.py [--samples 39] [--check-closest] [--json OUT]

Today (:func:`.meta_mesh.skin_meta_mesh`) a vertex's partner is skinned by
linear blend skinning with *interpolated* weights at an *interpolated* (then
smoothed and untangled) rest position.  LBS is bilinear in the two, so
``LBS(sum b_k v_k, sum b_k w_k) != sum b_k LBS(v_k, w_k)`` and the partner
end, posed, does not lie on the other mesh's skinned surface.  The riding
variant fixes each partner once at rest to a triangle of the other mesh and
barycentric coordinates ``b`` and, at each pose, takes

    partner = sum_k b_k * (other mesh's own skinned vertex k)
    partner normal = unit(sum_k b_k * other mesh's own skinned unit normal k)

blended with the own skinned vertex by ``w`` exactly as the shader does.
Three ways to fix ``b`` (all by the closest point on the other mesh's rest
surface, except ``raw``):

- ``untangled``: closest point to today's partner (smoothed and untangled);
- ``smoothed``: closest point to the smoothed-field-only partner
  (:func:`.meta_mesh.build_meta_mesh` without poses);
- ``raw``: the surface map's own projection (:class:`.surface_map.SurfaceMap`
  ``tri_ab`` / ``bary_ab``: no smoothing at all).

Flips are counted with ``tests/core/test_surface_flips.py``'s measure (a
triangle inverted in the morph while its own skinning at the same pose has
it sound; visible share: A's weighted ``1 - w``, B's ``w``), at the test's
times; "end" counts the triangles inverted at the partner end (``t = 1``)
while their own skinning has them sound, over the same frames, and
``end of flips`` how many morph flips have their partner end inverted too
(:func:`.surface_flips.morph_flip_records`' ``end``).
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402
from scipy.spatial import cKDTree  # noqa: E402

from benchmarks.common import machine, write_json  # noqa: E402
from benchmarks.diag_surface_flips import sessions  # noqa: E402

#: candidate triangles per query (nearest centroids) for the closest point
CANDIDATES = 256


def closest_on_mesh(x: np.ndarray, p: np.ndarray, tri: np.ndarray, k: int = CANDIDATES):
    """Closest points of queries ``x (Q, 3)`` on triangles ``tri (T, 3)`` over
    vertices ``p``: ``(triangle (Q,), barycentric (Q, 3), distance (Q,))``.
    Exact over the ``k`` triangles with the nearest centroids (a cKDTree; no
    rtree here for trimesh's proximity query): in the triangle's plane where
    the foot falls inside, else on the nearest of its three edges."""
    tri = np.asarray(tri, np.int64)
    k = min(k, len(tri))
    _, cand = cKDTree(p[tri].mean(1)).query(x, k=k)
    cand = cand.reshape(len(x), k)
    a, b, c = (p[tri[cand, i]] for i in range(3))                       # (Q, k, 3)
    q = x[:, None, :]
    v0, v1, v2 = b - a, c - a, q - a
    d00, d01, d11 = (v0 * v0).sum(-1), (v0 * v1).sum(-1), (v1 * v1).sum(-1)
    d20, d21 = (v2 * v0).sum(-1), (v2 * v1).sum(-1)
    den = d00 * d11 - d01 ** 2
    ok = den > 1e-30 * np.maximum(d00 * d11, 1e-300)
    den = np.where(ok, den, 1.0)
    bv, bw = (d11 * d20 - d01 * d21) / den, (d00 * d21 - d01 * d20) / den
    bary = np.stack([1.0 - bv - bw, bv, bw], -1)
    inside = ok & (bary >= 0).all(-1)
    best_b = np.where(inside[..., None], bary, 0.0)
    best_d = np.where(inside, np.linalg.norm(bary[..., 0:1] * a + bary[..., 1:2] * b + bary[..., 2:3] * c - q,
                                             axis=-1), np.inf)
    corners = (a, b, c)
    for i, j in ((0, 1), (1, 2), (2, 0)):
        e = corners[j] - corners[i]
        t = np.clip(((q - corners[i]) * e).sum(-1) / np.maximum((e * e).sum(-1), 1e-300), 0.0, 1.0)
        d = np.linalg.norm(corners[i] + t[..., None] * e - q, axis=-1)
        nb = np.zeros_like(bary)
        nb[..., i], nb[..., j] = 1.0 - t, t
        better = d < best_d
        best_d = np.where(better, d, best_d)
        best_b = np.where(better[..., None], nb, best_b)
    pick = np.argmin(best_d, 1)
    rows = np.arange(len(x))
    return cand[rows, pick], best_b[rows, pick], best_d[rows, pick]


def _unit(v):
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(n > 0, n, 1.0)


class Riding:
    """Partners fixed at rest to the other mesh: for each meta-mesh vertex
    ``v``, ``corners (V, 3)`` (meta-mesh vertex indices of the other side's
    own vertices) and ``bary (V, 3)``."""

    def __init__(self, mm, tri_local, bary):
        """tri_local: ``(VA,)`` B-triangle per A vertex then ``(VB,)`` A-triangle
        per B vertex, each indexing that mesh's own triangles; bary ``(V, 3)``."""
        VA = mm.num_a
        TA = int(np.count_nonzero(mm.side[mm.triangles[:, 0]] == 0))
        own_tri = [mm.triangles[:TA], mm.triangles[TA:]]          # meta-mesh vertex indices
        self.corners = np.concatenate([own_tri[1][tri_local[:VA]], own_tri[0][tri_local[VA:]]])
        #: (V,) the ridden triangle, as an index among its own side's triangles
        self.triangle = np.asarray(tri_local, np.int64)
        self.bary = np.asarray(bary, np.float64)

    def rest(self, mm):
        """``(V, 3)`` the riding partners' rest points (in the other side's bind space)."""
        VA = mm.num_a
        own = np.concatenate([mm.positions[0, :VA], mm.positions[1, VA:]])
        return np.einsum("vk,vkc->vc", self.bary, own[self.corners])

    def sides(self, mm, e0, e1, skins=None):
        """Both sides' posed ``(positions (2, V, 3), normals (2, V, 3))``
        from each side's own skinning ``e0 = (p, n)`` (side 0 at w = 0) and
        ``e1`` (side 1 at w = 1): own vertices as skinned, partners riding."""
        VA = mm.num_a
        own_p = np.concatenate([e0[0][:VA], e1[0][VA:]])
        own_n = np.concatenate([e0[1][:VA], e1[1][VA:]])
        rp = np.einsum("vk,vkc->vc", self.bary, own_p[self.corners])
        rn = _unit(np.einsum("vk,vkc->vc", self.bary, own_n[self.corners]))
        P = np.stack([np.concatenate([own_p[:VA], rp[VA:]]), np.concatenate([rp[:VA], own_p[VA:]])])
        N = np.stack([np.concatenate([own_n[:VA], rn[VA:]]), np.concatenate([rn[:VA], own_n[VA:]])])
        return P, N


def lbs(mm, skin, side, x):
    """``(V, 3)`` points ``x`` skinned with side ``side``'s influences of the
    meta-mesh (the shader's blend of ``skin (J, 4, 4)``)."""
    m = np.einsum("vk,vkij->vij", mm.weights[side].astype(np.float64), np.asarray(skin, np.float64)[mm.joints[side]])
    return np.einsum("vij,vj->vi", m[:, :3, :3], x) + m[:, :3, 3]


class RidingPositions:
    """Riding positions (:class:`Riding`) with today's partner normals (the
    untangling's, skinned by the cofactor of their own blend): splits what
    the positions and the normals each do to the flip measure."""

    def __init__(self, riding):
        self.riding = riding

    def sides(self, mm, e0, e1, skins=None):
        P, _ = self.riding.sides(mm, e0, e1)
        return P, np.stack([e0[1], e1[1]])


class Corrected:
    """Today's partners (skinned with their own, untangled rest positions,
    weights and normals) plus the bilinear term alone: ``sum b_k LBS(v_k,
    w_k) - LBS(r, w_partner)`` with ``r = sum b_k v_k`` the riding rest
    point.  Keeps the untangling's moves; removes only LBS's failure to
    commute with the barycentric blend (the hypothesis under test)."""

    def __init__(self, riding):
        self.riding = riding

    def sides(self, mm, e0, e1, skins):
        VA = mm.num_a
        P_ride, _ = self.riding.sides(mm, e0, e1)
        r = self.riding.rest(mm)
        P, N = np.stack([e0[0], e1[0]]), np.stack([e0[1], e1[1]])
        P = P.copy()
        P[1, :VA] += P_ride[1, :VA] - lbs(mm, skins[1], 1, r)[:VA]
        P[0, VA:] += P_ride[0, VA:] - lbs(mm, skins[0], 0, r)[VA:]
        return P, N


def bilinear_gap(mm, frames, riding):
    """How far, posed, today's partner lies from the other mesh's skinned
    surface beyond its rest offset: ``|sum b_k LBS(v_k, w_k) - LBS(r,
    w_partner)|`` over ``frames`` and all partners, as :func:`_dist` of the
    size.  ``w_partner`` is today's partner weights (smoothed and untangled,
    not ``sum b_k w_k``), so the gap holds LBS's bilinear term and the
    weights' own moves together."""
    VA = mm.num_a
    r = riding.rest(mm)
    gaps = []
    for _, sa, sb in frames:
        P, _ = sides_at(mm, sa, sb, riding)
        gaps.append(np.linalg.norm(P[1, :VA] - lbs(mm, sb, 1, r)[:VA], axis=1))
        gaps.append(np.linalg.norm(P[0, VA:] - lbs(mm, sa, 0, r)[VA:], axis=1))
    return _dist(np.concatenate(gaps), mm.size)


def ride_closest(mm, partner_rest):
    """A :class:`Riding` from the closest points on the other mesh's rest
    surface to ``partner_rest (2, V, 3)`` (the meta-mesh's side-data layout),
    and the distances ``(V,)``."""
    VA = mm.num_a
    TA = int(np.count_nonzero(mm.side[mm.triangles[:, 0]] == 0))
    ta, tb = mm.triangles[:TA], mm.triangles[TA:] - VA
    t1, b1, d1 = closest_on_mesh(partner_rest[1, :VA], mm.positions[1, VA:], tb)
    t0, b0, d0 = closest_on_mesh(partner_rest[0, VA:], mm.positions[0, :VA], ta)
    return Riding(mm, np.concatenate([t1, t0]), np.concatenate([b1, b0])), np.concatenate([d1, d0])


def frames_of(s, samples):
    """``[(w, skin_a, skin_b)]`` at the flip test's ``samples`` times strictly inside the window."""
    start, end = s.window
    out = []
    for u in np.linspace(0.0, 1.0, samples + 2)[1:-1]:
        f = s.evaluate(start + u * (end - start))
        out.append((float(f.w), f.characters[0].skin, f.characters[1].skin))
    return out


def sides_at(mm, sa, sb, riding=None):
    """Both sides' posed ``(positions (2, V, 3), normals (2, V, 3))`` at
    skins ``sa``, ``sb``: today's (``riding`` None) or a variant's."""
    from morphplayer.core.meta_mesh import skin_meta_mesh
    e0, e1 = skin_meta_mesh(mm, sa, sb, 0.0), skin_meta_mesh(mm, sa, sb, 1.0)
    if riding is None:
        return np.stack([e0[0], e1[0]]), np.stack([e0[1], e1[1]])
    return riding.sides(mm, e0, e1, (sa, sb))


def partner_end(mm, P, N, side):
    """``(T_side,)`` bool: side ``side``'s triangles inverted at the partner
    end while their own skinning has them sound."""
    from morphplayer.core.surface_flips import turn
    return (turn(mm, P[1 - side], N[1 - side], side) < 0) & ~(turn(mm, P[side], N[side], side) < 0)


def rest_skins(mm):
    """Identity skinning matrices ``(JA, 4, 4), (JB, 4, 4)``: every side at its rest shape."""
    JA, JB = mm.num_joints
    return np.tile(np.eye(4), (JA, 1, 1)), np.tile(np.eye(4), (JB, 1, 1))


def count(mm, frames, riding=None, under=None):
    """Flip figures over ``frames``: today's blend (``riding`` None) or a
    variant's.  Returns a dict: flips, triangles, worst / mean visible
    share, end (partner-end inversions, own sound, frame x triangle),
    end_of_flips, end_at_rest (at the rest shapes), end_posed_only (end
    inversions whose triangle is sound at the partner end at rest),
    end_sound_under (end inversions where the other mesh's own triangles
    under the three corners -- ``under``, a :class:`Riding` -- are sound
    at that pose, as its own skinning makes them)."""
    from morphplayer.core.surface_flips import turn
    ntri = [int(np.count_nonzero(mm.side[mm.triangles[:, 0]] == s)) for s in (0, 1)]
    P, N = sides_at(mm, *rest_skins(mm), riding)
    rest_end = [partner_end(mm, P, N, side) for side in (0, 1)]
    shares, flips, ends, ends_of_flips, posed_only, sound_under, tris = [], 0, 0, 0, 0, 0, set()
    own_tri = [mm.triangles[mm.side[mm.triangles[:, 0]] == s] for s in (0, 1)]
    for w, sa, sb in frames:
        P, N = sides_at(mm, sa, sb, riding)
        pw, nw = (1.0 - w) * P[0] + w * P[1], (1.0 - w) * N[0] + w * N[1]
        share = 0.0
        for side in (0, 1):
            bad = (turn(mm, pw, nw, side) < 0) & ~(turn(mm, P[side], N[side], side) < 0)
            end = partner_end(mm, P, N, side)
            flips += int(bad.sum())
            ends += int(end.sum())
            ends_of_flips += int((bad & end).sum())
            posed_only += int((end & ~rest_end[side]).sum())
            if under is not None:
                sound = turn(mm, P[1 - side], N[1 - side], 1 - side) >= 0      # the other mesh's own
                ok = sound[under.triangle[own_tri[side]]].all(1)
                sound_under += int((end & ok).sum())
            tris |= {(side, int(i)) for i in np.nonzero(bad)[0]}
            share += (w if side else 1.0 - w) * np.count_nonzero(bad) / ntri[side]
        shares.append(share)
    return {"flips": flips, "triangles": len(tris), "worst_share": float(max(shares)),
            "mean_share": float(np.mean(shares)), "end": ends, "end_of_flips": ends_of_flips,
            "end_at_rest": int(sum(e.sum() for e in rest_end)), "end_posed_only": posed_only, "end_sound_under": sound_under}


def _dist(d, size):
    d = np.asarray(d) / size
    return {"mean": float(d.mean()), "p95": float(np.percentile(d, 95)), "max": float(d.max())}


def check_closest(mm):
    """Largest difference of :func:`closest_on_mesh`'s distances from a brute
    force over all triangles, both sides' partners (0.0: exact)."""
    VA = mm.num_a
    TA = int(np.count_nonzero(mm.side[mm.triangles[:, 0]] == 0))
    worst = 0.0
    for x, p, t in ((mm.positions[1, :VA], mm.positions[1, VA:], mm.triangles[TA:] - VA),
                    (mm.positions[0, VA:], mm.positions[0, :VA], mm.triangles[:TA])):
        d = closest_on_mesh(x, p, t)[2]
        full = np.concatenate([closest_on_mesh(x[i:i + 256], p, t, k=len(t))[2] for i in range(0, len(x), 256)])
        worst = max(worst, float(np.abs(d - full).max()))
    return worst


def run(name, s, samples, check=False):
    from morphplayer.core.meta_mesh import build_meta_mesh
    from morphplayer.core.surface_morph import surface_morph
    meshes = [c.mesh for c in s.characters]
    sm = surface_morph(s.rig, meshes, [c.skin_binding() for c in s.characters], use_cache=False)
    mm = sm.mesh
    frames = frames_of(s, samples)
    VA = mm.num_a
    today_rest = np.concatenate([mm.positions[1, :VA], mm.positions[0, VA:]])
    variants = {"today": (None, None)}
    r, d = ride_closest(mm, mm.positions)
    variants["riding, untangled partner"] = (r, d)
    smoothed = build_meta_mesh(*meshes, sm.map)
    r, d = ride_closest(mm, smoothed.positions)
    variants["riding, smoothed-only partner"] = (r, d)
    raw = Riding(mm, np.concatenate([sm.map.tri_ab, sm.map.tri_ba]),
                 np.concatenate([sm.map.bary_ab, sm.map.bary_ba]))
    variants["riding, raw projection"] = (raw, None)
    variants["riding positions, today's normals"] = (RidingPositions(variants["riding, untangled partner"][0]), None)
    variants["today + bilinear term (untangled)"] = (Corrected(variants["riding, untangled partner"][0]), None)
    print(f"{name}: VA {VA}, VB {mm.num_vertices - VA}, triangles {len(mm.triangles)}, {len(frames)} times")
    out = {"pair": name, "variants": {}}
    gap = bilinear_gap(mm, frames, variants["riding, untangled partner"][0])
    out["bilinear_gap"] = gap
    print(f"  gap |sum b LBS(v, w) - LBS(sum b v, today's partner weights)|: mean {gap['mean']:.2e} p95 "
          f"{gap['p95']:.2e} max {gap['max']:.2e} of the size")
    if check:
        out["closest_vs_brute_force"] = check_closest(mm)
        print(f"  closest points vs brute force: largest distance difference {out['closest_vs_brute_force']:.3g}")
    for label, (rid, d_closest) in variants.items():
        res = count(mm, frames, rid, variants["riding, untangled partner"][0])
        if isinstance(rid, Riding):
            res["moved_from_today_partner"] = _dist(np.linalg.norm(rid.rest(mm) - today_rest, axis=1), mm.size)
            if d_closest is not None:
                res["closest_distance"] = _dist(d_closest, mm.size)
        out["variants"][label] = res
        moved = res.get("moved_from_today_partner")
        mv = (f"; riding rest point from today's partner: mean {moved['mean']:.2e} p95 {moved['p95']:.2e} "
              f"max {moved['max']:.2e} of the size" if moved else "")
        print(f"  {label:32s} flips {res['flips']:4d} ({res['triangles']:3d} tri) worst "
              f"{100 * res['worst_share']:.4f}% mean {100 * res['mean_share']:.4f}%  partner end {res['end']:4d}"
              f" (of flips {res['end_of_flips']}), at rest {res['end_at_rest']}, posed only {res['end_posed_only']}, other mesh sound under {res['end_sound_under']}{mv}")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=39)
    ap.add_argument("--check-closest", action="store_true", help="closest points against a brute force")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    os.environ.setdefault("MORPHPLAYER_CACHE_DIR", tempfile.mkdtemp(prefix="diag_riding_"))
    print(machine())
    res = [run(name, s, args.samples, args.check_closest) for name, s in sessions()]
    if args.json:
        write_json(args.json, res)
    return 0


if __name__ == "__main__":
    sys.exit(main())
