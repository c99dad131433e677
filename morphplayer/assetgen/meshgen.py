"""Meshes for the built-in characters: SDF -> marching cubes -> decimation -> skin.

Build-time only.  Needs scikit-image (``measure.marching_cubes``) and
fast-simplification (quadric decimation); neither is needed to *use* the
committed assets.

- The field is sampled on a fine grid (a few mm), each primitive only over
  its own bounding box grown by its blend radius: outside that box it cannot
  change the zero level set (``smin`` equals ``min`` there), so the surface is
  exact and the cost scales with the body's volume, not the grid's.
- Marching cubes on a padded grid gives a closed surface; quadric decimation
  brings it to a few thousand triangles; the result is checked watertight.
- Normals are the field's gradient at each vertex (smooth, no faceting).
- Skin weights: each vertex belongs to the primitives it lies on (a softmin
  of their distances), whose owner joints get the weight; the weights are then
  diffused over the mesh graph so they change smoothly across joints, cut to
  the 4 largest and normalised.
"""
from __future__ import annotations

import numpy as np

from ..core.skeleton import Skeleton
from ..core.skinning import SkinnedMesh
from .sdf import clip_floor, smin, union

__all__ = ["sample_field", "surface_mesh", "field_normals", "skin_weights", "build_skinned_mesh"]

FAR = 1.0  # field value where no primitive reaches: outside, metres


def sample_field(prims, spacing: float, pad: float = 0.03, floor: float | None = 0.0):
    """Sample the smooth union (cut at ``y = floor``) on a grid: ``(field (nx,ny,nz), origin (3,))``."""
    lo = np.min([p.bounds()[0] for p in prims], axis=0) - pad
    hi = np.max([p.bounds()[1] for p in prims], axis=0) + pad
    shape = np.ceil((hi - lo) / spacing).astype(int) + 1
    field = np.full(tuple(shape), FAR, dtype=np.float64)
    axes = [lo[a] + spacing * np.arange(shape[a]) for a in range(3)]
    for pr in prims:
        blo, bhi = pr.bounds()
        grow = pr.k + 2.0 * spacing
        i0 = np.clip(np.floor((blo - grow - lo) / spacing).astype(int), 0, shape - 1)
        i1 = np.clip(np.ceil((bhi + grow - lo) / spacing).astype(int) + 1, 1, shape)
        sl = tuple(slice(i0[a], i1[a]) for a in range(3))
        gx, gy, gz = np.meshgrid(axes[0][sl[0]], axes[1][sl[1]], axes[2][sl[2]], indexing="ij")
        d = pr.dist(np.stack([gx, gy, gz], axis=-1))
        field[sl] = smin(field[sl], d, pr.k)
    field = clip_floor(field, axes[1][None, :, None], floor)
    return field, lo


def surface_mesh(prims, spacing: float, target_faces: int, floor: float | None = 0.0):
    """Closed, outward-facing triangle mesh of the union: ``(verts (V,3), faces (T,3))``."""
    from skimage.measure import marching_cubes
    import fast_simplification
    import trimesh

    field, origin = sample_field(prims, spacing, floor=floor)
    verts, faces, _, _ = marching_cubes(field, level=0.0, spacing=(spacing,) * 3,
                                        gradient_direction="ascent", allow_degenerate=False)
    verts = verts + origin
    v, f = fast_simplification.simplify(verts.astype(np.float64), faces.astype(np.int32),
                                        target_count=int(target_faces), agg=5.0)
    m = trimesh.Trimesh(v, f, process=True)
    m.remove_unreferenced_vertices()
    if m.volume < 0:
        m.invert()
    if not m.is_watertight:
        raise RuntimeError("generated mesh is not watertight; change the grid spacing or target")
    return np.asarray(m.vertices, np.float64), np.asarray(m.faces, np.int64)


def field_normals(prims, verts: np.ndarray, eps: float = 1e-4, floor: float | None = 0.0) -> np.ndarray:
    """Unit outward normals ``(V,3)``: central differences of the field."""
    g = np.empty_like(verts)
    for a in range(3):
        dv = np.zeros(3)
        dv[a] = eps
        g[:, a] = union(prims, verts + dv, floor) - union(prims, verts - dv, floor)
    return g / np.maximum(np.linalg.norm(g, axis=1, keepdims=True), 1e-12)


def _adjacency(faces: np.ndarray, n: int):
    import scipy.sparse as sp
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]])
    e = np.concatenate([e, e[:, ::-1]])
    a = sp.coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n, n)).tocsr()
    a.data[:] = 1.0
    deg = np.asarray(a.sum(axis=1)).ravel()
    return sp.diags(1.0 / np.maximum(deg, 1.0)) @ a


def skin_weights(prims, skel: Skeleton, verts: np.ndarray, faces: np.ndarray, *,
                 sigma: float = 0.01, smooth_iters: int = 12, alpha: float = 0.5, k: int = 4):
    """Per-vertex joint indices ``(V,k)`` and weights ``(V,k)`` (rows sum to 1).

    sigma: softness (metres) of "which primitive is this vertex on";
    smooth_iters / alpha: diffusion over the mesh graph (each step mixes a
    vertex with the mean of its neighbours by ``alpha``).
    """
    V, J = len(verts), skel.num_joints
    D = np.stack([p.dist(verts) for p in prims], axis=1)          # (V, P)
    rel = D - D.min(axis=1, keepdims=True)
    w_p = np.where(rel < 6.0 * sigma, np.exp(-rel / sigma), 0.0)
    owner = np.array([skel.joint(p.owner) for p in prims])
    W = np.zeros((V, J))
    np.add.at(W.T, owner, w_p.T)
    W /= W.sum(axis=1, keepdims=True)
    A = _adjacency(faces, V)
    for _ in range(smooth_iters):
        W = (1.0 - alpha) * W + alpha * (A @ W)
    idx = np.argsort(-W, axis=1, kind="stable")[:, :k]
    w = np.take_along_axis(W, idx, axis=1)
    w = np.where(w < 1e-3, 0.0, w)          # drop specks: they cost GPU work, add nothing
    w /= w.sum(axis=1, keepdims=True)
    idx = np.where(w > 0.0, idx, 0)         # unused slots: joint 0, weight 0 (glTF convention)
    return idx.astype(np.uint16), w


def build_skinned_mesh(skel: Skeleton, prims, *, color, spacing: float, target_faces: int,
                       floor: float | None = 0.0, name: str = "") -> SkinnedMesh:
    """The whole pipeline for one character, bound at the rest pose.

    floor: the ground height in the rest pose; the body is cut there so
    soles and paw pads are flat and never below the ground (None: no cut).
    """
    verts, faces = surface_mesh(prims, spacing, target_faces, floor)
    normals = field_normals(prims, verts, floor=floor)
    joints, weights = skin_weights(prims, skel, verts, faces)
    wr, wp = skel.rest_world()
    from ..core.fk import world_matrices
    inv_bind = np.linalg.inv(world_matrices(wr, wp))
    # Round to what a GLB stores (float32) so the committed files and this
    # object agree exactly, and weights that sum to 1 in float32.
    w32 = weights.astype(np.float32)
    w32[:, 0] += np.float32(1.0) - w32.sum(axis=1, dtype=np.float32)
    return SkinnedMesh(skel, verts.astype(np.float32), faces.astype(np.int32), joints, w32,
                       inv_bind, normals.astype(np.float32), None, np.asarray(color, float), None, name)
