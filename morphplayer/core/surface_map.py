"""Correspondence of two skinned surfaces through their common skeleton.

Each vertex of mesh A gets a point on mesh B (and each vertex of B one on
A), so the meta-mesh (:mod:`.meta_mesh`) can move every vertex from its own
surface to the other's.  The two meshes are compared *posed on one
meta-skeleton pose* (the morph rig at one time and ``w``), where both ride
the same bones: a vertex's coordinates along and around its bone are then
the same numbers for both figures, and its partner is where the ray from
its foot on the bone, through the vertex, leaves the other mesh's part of
that bone.

Conventions:

- ``region (V,)``: the meta joint a vertex belongs to -- the meta joint of
  its strongest skin influence, lifted to the nearest *paired* meta ancestor
  where that joint exists on one side only (a tail, fingers the other figure
  lacks: those parts shrink onto the parent bone's surface);
- a region's bone is the segment from its meta joint to the mean of its
  paired meta children (a point for a leaf: rays then leave the joint
  radially, as for a head);
- a partner is a triangle of the other mesh and barycentric coordinates
  ``(V, 3)`` on it (so positions, normals, weights, UVs and colours of the
  other side are interpolated from its three corners).

Rays are tested against the other mesh's triangles of the same region and
its paired neighbours (parent, children) with a vectorised ray-plane test
written as matrix products (:func:`ray_triangles`), the first crossing (smallest positive distance) winning.  trimesh's
ray queries need rtree or embree, neither of which this package depends on;
restricted to a region the candidate sets are small and numpy is fast
enough (benchmarks/bench_surface.py).  A ray that hits nothing (a part that
sticks out of the other figure's matching part) takes the nearest vertex of
the other mesh in the same regions.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree

__all__ = ["SurfaceMap", "SideInput", "vertex_regions", "joint_regions", "region_segments", "project_onto",
           "build_surface_map", "ray_triangles"]

#: rays x triangles tested at once (memory bound of one block)
BLOCK = 1 << 20
#: barycentric slack of a hit (relative: u, v are fractions of the edges)
EDGE = 1e-9


@dataclass(frozen=True)
class SurfaceMap:
    """Partners of A's vertices on B (``tri_ab (VA,)``, ``bary_ab (VA, 3)``)
    and of B's on A (``tri_ba (VB,)``, ``bary_ba (VB, 3)``); ``hit_ab`` /
    ``hit_ba`` (bool) tell rays that hit from nearest-vertex fallbacks."""
    tri_ab: np.ndarray
    bary_ab: np.ndarray
    tri_ba: np.ndarray
    bary_ba: np.ndarray
    hit_ab: np.ndarray
    hit_ba: np.ndarray

    def arrays(self) -> dict:
        return {k: getattr(self, k) for k in ("tri_ab", "bary_ab", "tri_ba", "bary_ba", "hit_ab", "hit_ba")}


@dataclass(frozen=True)
class SideInput:
    """One mesh posed on the common meta pose.

    posed ``(V, 3)`` world positions; normals ``(V, 3)`` posed unit normals
    (used where a vertex lies on its bone); triangles ``(T, 3)``;
    region ``(V,)`` meta joints (:func:`vertex_regions`)."""
    posed: np.ndarray
    normals: np.ndarray
    triangles: np.ndarray
    region: np.ndarray


def joint_regions(mesh_to_meta: np.ndarray, meta_parents: np.ndarray, paired: np.ndarray) -> np.ndarray:
    """``(J,)`` region of each mesh joint: its meta joint (``mesh_to_meta``),
    lifted to the nearest paired meta ancestor (``paired (M,)`` bool)."""
    parents = np.asarray(meta_parents, np.int64)
    paired = np.asarray(paired, bool)
    M = len(parents)
    lift = np.arange(M)
    # parents[m] < m: one pass root to leaf resolves every chain.
    for m in range(M):
        if not paired[m] and parents[m] >= 0:
            lift[m] = lift[parents[m]]
    return lift[np.asarray(mesh_to_meta, np.int64)]


def vertex_regions(joints: np.ndarray, weights: np.ndarray, mesh_to_meta: np.ndarray,
                   meta_parents: np.ndarray, paired: np.ndarray) -> np.ndarray:
    """``(V,)`` region of each vertex: that of its strongest influence
    (``joints``/``weights (V, K)`` in mesh joint order), see :func:`joint_regions`."""
    strongest = np.take_along_axis(np.asarray(joints, np.int64),
                                   np.argmax(np.asarray(weights), 1)[:, None], 1)[:, 0]
    return joint_regions(mesh_to_meta, meta_parents, paired)[strongest]


def region_segments(joint_pos: np.ndarray, meta_parents: np.ndarray, paired: np.ndarray):
    """Bone segments ``(s0 (M, 3), s1 (M, 3))`` of the meta joints at the
    common pose: from each joint to the mean of its paired children (its own
    position where it has none)."""
    p = np.asarray(joint_pos, np.float64)
    par = np.asarray(meta_parents, np.int64)
    M = len(par)
    kids = np.nonzero((par >= 0) & np.asarray(paired, bool))[0]
    acc = np.zeros((M, 3))
    cnt = np.zeros(M)
    np.add.at(acc, par[kids], p[kids])
    np.add.at(cnt, par[kids], 1.0)
    s1 = np.where(cnt[:, None] > 0, acc / np.maximum(cnt, 1.0)[:, None], p)
    return p.copy(), s1


def ray_triangles(orig: np.ndarray, dirs: np.ndarray, v0: np.ndarray, v1: np.ndarray, v2: np.ndarray):
    """First crossing of rays ``(R, 3)`` with triangles (corners ``(T, 3)``
    each): ``(tri (R,) index or -1, t (R,), u (R,), v (R,))`` with the hit at
    ``orig + t dirs = (1-u-v) v0 + u v1 + v v2``.  Both faces count.

    Written as matrix products (BLAS) rather than Moller-Trumbore's per-pair
    cross products: per triangle its normal ``n`` and the dual vectors
    ``a1, a2`` of its edges (``(p - v0) . a1 = u`` in its plane), so
    ``t = (v0 - o) . n / (d . n)`` and ``u = (o - v0) . a1 + t (d . a1)``.
    Degenerate (zero-area) triangles never hit; rays are tested in blocks of
    :data:`BLOCK` pairs."""
    R, T = len(orig), len(v0)
    best_t = np.full(R, np.inf)
    best = np.full(R, -1, np.int64)
    bu = np.zeros(R)
    bv = np.zeros(R)
    if R == 0 or T == 0:
        return best, best_t, bu, bv
    e1, e2 = v1 - v0, v2 - v0
    n = np.cross(e1, e2)
    g11, g12, g22 = (np.einsum("tk,tk->t", x, y) for x, y in ((e1, e1), (e1, e2), (e2, e2)))
    det = g11 * g22 - g12 * g12
    ok = det > 1e-30 * np.maximum(g11 * g22, 1e-300)
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    a1 = (g22 * inv)[:, None] * e1 - (g12 * inv)[:, None] * e2
    a2 = (g11 * inv)[:, None] * e2 - (g12 * inv)[:, None] * e1
    basis = np.concatenate([n, a1, a2])                                    # (3T, 3)
    base = np.concatenate([np.einsum("tk,tk->t", v0, x) for x in (n, a1, a2)])
    step = max(1, BLOCK // T)
    for a in range(0, R, step):
        o, d = orig[a:a + step], dirs[a:a + step]
        po = _dots(o, basis) - base                                        # (r, 3T): (o - v0) . x
        pd = _dots(d, basis)
        on, ou, ov = po[:, :T], po[:, T:2 * T], po[:, 2 * T:]
        dn, du, dv = pd[:, :T], pd[:, T:2 * T], pd[:, 2 * T:]
        par = np.abs(dn) > 1e-300
        t = np.where(par, -on / np.where(par, dn, 1.0), -1.0)        # parallel: behind, no hit
        u = ou + t * du
        v = ov + t * dv
        # a hair of slack: a ray through an edge or a corner must hit one of its triangles
        good = par & ok[None] & (u >= -EDGE) & (v >= -EDGE) & (u + v <= 1 + EDGE) & (t > 0)
        t = np.where(good, t, np.inf)
        k = np.argmin(t, 1)
        rows = np.arange(len(k))
        tk = t[rows, k]
        sl = slice(a, a + len(k))
        best[sl] = np.where(np.isfinite(tk), k, -1)
        best_t[sl] = tk
        uk, vk = np.clip(u[rows, k], 0.0, 1.0), np.clip(v[rows, k], 0.0, 1.0)
        over = np.maximum(uk + vk, 1.0)
        bu[sl] = uk / over
        bv[sl] = vk / over
    return best, best_t, bu, bv


def _dots(x, basis):
    """``x @ basis.T`` for 3-vectors as three multiply-adds: a K = 3 product
    gains nothing from BLAS, whose threads only fight other work for cores."""
    out = x[:, 0, None] * basis[None, :, 0]
    out += x[:, 1, None] * basis[None, :, 1]
    out += x[:, 2, None] * basis[None, :, 2]
    return out


def _feet(x, s0, s1):
    """Closest points on segments ``s0 -> s1`` to points ``x`` (broadcast)."""
    d = s1 - s0
    dd = np.einsum("...k,...k->...", d, d)
    t = np.einsum("...k,...k->...", x - s0, d) / np.where(dd > 0, dd, 1.0)
    t = np.where(dd > 0, np.clip(t, 0.0, 1.0), 0.0)
    return s0 + t[..., None] * d


def _neighbours(meta_parents: np.ndarray, m: int) -> np.ndarray:
    par = np.asarray(meta_parents)
    around = [m] + ([int(par[m])] if par[m] >= 0 else []) + list(np.nonzero(par == m)[0])
    return np.asarray(around, np.int64)


def project_onto(src: SideInput, dst: SideInput, seg0: np.ndarray, seg1: np.ndarray,
                 meta_parents: np.ndarray):
    """Partners of ``src``'s vertices on ``dst``: ``(tri (V,), bary (V, 3), hit (V,))``.

    Per region (a loop over meta joints, vectorised inside): each vertex's
    foot on the region's bone segment, the ray from there through the vertex
    (its normal where it sits on the bone), tested against ``dst``'s
    triangles having a corner in the region or a neighbouring one.
    """
    V = len(src.posed)
    tri = np.full(V, -1, np.int64)
    bary = np.zeros((V, 3))
    hit = np.zeros(V, bool)
    dtri = np.asarray(dst.triangles, np.int64)
    corner_region = dst.region[dtri]                                   # (T, 3)
    dp = np.asarray(dst.posed, np.float64)
    for m in np.unique(src.region):
        idx = np.nonzero(src.region == m)[0]
        around = _neighbours(meta_parents, int(m))
        cand = np.nonzero(np.isin(corner_region, around).any(1))[0]
        x = src.posed[idx]
        foot = _feet(x, seg0[m][None], seg1[m][None])
        ray = x - foot
        ln = np.linalg.norm(ray, axis=1)
        tiny = ln < 1e-9 * max(1.0, float(np.abs(x).max()))
        ray = np.where(tiny[:, None], src.normals[idx], ray / np.where(tiny, 1.0, ln)[:, None])
        if len(cand):
            t3 = dtri[cand]
            k, _, u, v = ray_triangles(foot, ray, dp[t3[:, 0]], dp[t3[:, 1]], dp[t3[:, 2]])
            ok = k >= 0
            tri[idx[ok]] = cand[k[ok]]
            bary[idx[ok]] = np.stack([1.0 - u[ok] - v[ok], u[ok], v[ok]], 1)
            hit[idx[ok]] = True
    miss = np.nonzero(~hit)[0]
    if len(miss):
        _nearest_vertex(src, dst, miss, meta_parents, tri, bary)
    return tri, bary, hit


def _nearest_vertex(src, dst, miss, meta_parents, tri, bary) -> None:
    """Fallback partners (in place): the nearest ``dst`` vertex in the
    region's neighbourhood (anywhere if it has none), as a triangle corner."""
    dtri = np.asarray(dst.triangles, np.int64)
    V = len(dst.posed)
    owner = np.full(V, -1, np.int64)             # one triangle per vertex, corner slot
    slot = np.zeros(V, np.int64)
    for c in range(3):
        owner[dtri[:, c]] = np.arange(len(dtri))
        slot[dtri[:, c]] = c
    used = owner >= 0
    for m in np.unique(src.region[miss]):
        idx = miss[src.region[miss] == m]
        pool = np.nonzero(used & np.isin(dst.region, _neighbours(meta_parents, int(m))))[0]
        if len(pool) == 0:
            pool = np.nonzero(used)[0]
        _, j = cKDTree(dst.posed[pool]).query(src.posed[idx])
        v = pool[j]
        tri[idx] = owner[v]
        bary[idx] = 0.0
        bary[idx, slot[v]] = 1.0


def build_surface_map(a: SideInput, b: SideInput, joint_pos: np.ndarray, meta_parents: np.ndarray,
                      paired: np.ndarray) -> SurfaceMap:
    """Both directions of the correspondence (module docstring) at one common
    pose: ``joint_pos (M, 3)`` meta joint positions of that pose."""
    s0, s1 = region_segments(joint_pos, meta_parents, paired)
    tab, bab, hab = project_onto(a, b, s0, s1, meta_parents)
    tba, bba, hba = project_onto(b, a, s0, s1, meta_parents)
    return SurfaceMap(tab, bab, tba, bba, hab, hba)
